"""Tests of the spatial PH quintic family (planners/ph3d.py).

Every expected value comes from a computation written here, independent of the
module: Hamilton products from the scalar/vector rule, de Casteljau evaluation of
the Bezier control points and of their difference polygons (thesis eq. 3.7.3),
Frenet formulas on those derivatives, scipy quadrature and optimization, finite
differences of the arc-length poses, and the planar PH construction of curves.md
in complex arithmetic.
"""

from __future__ import annotations

import cmath
import importlib
import math
from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import minimize_scalar
from unison.envs.actions import ActionCodec
from unison.planners import Limits, NoPathError, get_family, ph3d
from unison.planners.chains import ChainPath
from unison.planners.ph3d import FAMILY, PH3DPath, flyable, hermite
from unison.planners.scenarios import generate, named
from unison.planners.waypoints import via

# --------------------------------------------------------------------------- references


def hamilton(a, b):
    """(s1 s2 - v1.v2, s1 v2 + s2 v1 + v1 x v2)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = a[0] * b[0] - a[1:] @ b[1:]
    v = a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:])
    return np.concatenate([[s], v])


def conj(a):
    return np.array([a[0], -a[1], -a[2], -a[3]])


I_Q = np.array([0.0, 1.0, 0.0, 0.0])


def a_i_astar(a):
    q = hamilton(hamilton(a, I_Q), conj(a))
    assert abs(q[0]) <= 1e-12 * max(1.0, float(a @ a))
    return q[1:]


def casteljau(points, t):
    """Point of the Bezier curve with control points ``points`` at ``t``."""
    p = np.array(points, dtype=float)
    while len(p) > 1:
        p = (1.0 - t) * p[:-1] + t * p[1:]
    return p[0]


def bezier_derivs(cp, t):
    """r', r'', r''' of the quintic with control points ``cp`` (thesis eq. 3.7.3)."""
    d1 = 5.0 * np.diff(cp, axis=0)
    d2 = 4.0 * np.diff(d1, axis=0)
    d3 = 3.0 * np.diff(d2, axis=0)
    return casteljau(d1, t), casteljau(d2, t), casteljau(d3, t)


def frenet(cp, t):
    """Curvature and torsion from the Bezier derivatives."""
    r1, r2, r3 = bezier_derivs(cp, t)
    c = np.cross(r1, r2)
    k = np.linalg.norm(c) / np.linalg.norm(r1) ** 3
    tau = float(c @ r3) / float(c @ c)
    return k, tau


def angle(a, b):
    """Angle between vectors, accurate for small angles."""
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b)))


def tangent(heading, climb):
    return np.array([math.cos(climb) * math.cos(heading), math.cos(climb) * math.sin(heading),
                     math.sin(climb)])


def preimage_bezier(path, t):
    """A(t) from the path's A0, A1, A2 (quadratic Bernstein form, thesis eq. 3.6.6)."""
    u = 1.0 - t
    return u * u * path.A[0] + 2.0 * u * t * path.A[1] + t * t * path.A[2]


START = (1.0, -2.0, 0.5, 0.3, 0.15)
GOAL = (12.0, 6.0, 4.0, 2.0, -0.25)


@pytest.fixture(scope="module")
def path():
    return hermite(START, GOAL, 1.3, 0.8)


# --------------------------------------------------------------------------- quaternions


def test_qmul_follows_hamilton_rules():
    one, i, j, k = np.eye(4)
    assert np.array_equal(ph3d.qmul(i, j), k)
    assert np.array_equal(ph3d.qmul(j, k), i)
    assert np.array_equal(ph3d.qmul(k, i), j)
    assert np.array_equal(ph3d.qmul(j, i), -k)
    for q in (i, j, k):
        assert np.array_equal(ph3d.qmul(q, q), -one)
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(2, 7, 4))
    ref = np.array([hamilton(x, y) for x, y in zip(a, b)])
    assert np.allclose(ph3d.qmul(a, b), ref, atol=1e-14)
    assert np.allclose(ph3d.qconj(a[0]), conj(a[0]))


def test_qiq_is_vector_part_of_a_i_bstar():
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(2, 6, 4))
    for x, y in zip(a, b):
        ref = hamilton(hamilton(x, I_Q), conj(y))[1:]
        assert np.allclose(ph3d.qiq(x, y), ref, atol=1e-14)
        assert np.allclose(ph3d.qiq(x), a_i_astar(x), atol=1e-14)
    # Thesis eq. 3.6.5 for A = (u, v, p, q).
    u, v, p, q = a[0]
    assert np.allclose(ph3d.qiq(a[0]), [u * u + v * v - p * p - q * q, 2 * (u * q + v * p),
                                        2 * (v * q - u * p)], atol=1e-14)


def test_qrotate_matches_q_v_qstar():
    rng = np.random.default_rng(3)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    v = rng.normal(size=3)
    ref = hamilton(hamilton(q, np.concatenate([[0.0], v])), conj(q))[1:]
    assert np.allclose(ph3d.qrotate(q, v), ref, atol=1e-14)


def preimage_curves_md(d, phi):
    """curves.md's A(d, phi), valid away from lambda = -1."""
    n = np.linalg.norm(d)
    lam, mu, nu = d / n
    f = math.sqrt((1 + lam) * n / 2)
    return f * np.array([-math.sin(phi), math.cos(phi),
                         (mu * math.cos(phi) + nu * math.sin(phi)) / (1 + lam),
                         (nu * math.cos(phi) - mu * math.sin(phi)) / (1 + lam)])


def test_preimage_solves_a_i_astar_and_matches_the_formula():
    rng = np.random.default_rng(4)
    for _ in range(50):
        d = rng.normal(size=3) * rng.uniform(0.1, 10)
        phi = rng.uniform(-4, 4)
        A = ph3d.preimage(d, phi)
        assert np.allclose(a_i_astar(A), d, rtol=0, atol=1e-13 * np.linalg.norm(d))
        if d[0] / np.linalg.norm(d) > -0.9:
            assert np.allclose(A, preimage_curves_md(d, phi), atol=1e-13 * np.linalg.norm(d))


@pytest.mark.parametrize("d", [(-1.0, 0.0, 0.0), (-2.0, 1e-9, 0.0), (-2.0, 0.0, -1e-12),
                               (-1.0, 1e-160, 1e-160), (3.0, 0.0, 0.0), (0.0, 0.0, 1.0)])
def test_preimage_near_and_at_the_singular_direction(d):
    d = np.array(d)
    A = ph3d.preimage(d)
    assert np.all(np.isfinite(A))
    assert np.allclose(a_i_astar(A), d, atol=1e-14 * np.linalg.norm(d))


def test_preimage_of_zero_is_zero():
    assert np.array_equal(ph3d.preimage(np.zeros(3)), np.zeros(4))


# --------------------------------------------------------------------------- the curve


def test_hodograph_is_a_i_astar_and_the_bezier_derivative(path):
    cp = path.control_points
    for t in np.linspace(0, 1, 11):
        bez = 5.0 * casteljau(np.diff(cp, axis=0), t)
        quat = a_i_astar(preimage_bezier(path, t))
        assert np.allclose(bez, quat, atol=1e-12 * path.length)
        assert np.allclose(path.hodograph_t(t)[0], quat, atol=1e-12 * path.length)
        assert np.allclose(path.point_t(t)[0], casteljau(cp, t), atol=1e-12 * path.length)


def test_speed_polynomial_is_the_hodograph_norm(path):
    t = np.linspace(0, 1, 21)
    ref = [np.linalg.norm(a_i_astar(preimage_bezier(path, x))) for x in t]
    assert np.allclose(path.speed_t(t), ref, rtol=1e-13)


def test_exact_length_matches_quadrature(path):
    cp = path.control_points
    ref, err = quad(lambda t: np.linalg.norm(bezier_derivs(cp, t)[0]), 0, 1,
                    epsabs=0, epsrel=1e-13, limit=200)
    assert abs(path.length - ref) <= 1e-10 * ref


def test_endpoints_interpolate_positions_and_tangents(path):
    p = path.pose([0.0, path.length])
    for row, pose in zip(p, (START, GOAL)):
        assert np.allclose(row[:3], pose[:3], atol=1e-9)
        assert angle(tangent(row[3], row[4]), tangent(pose[3], pose[4])) <= 1e-9
    # The end derivatives have the scaled magnitudes m |p5 - p0| (eq. 3.7.19).
    chord = np.linalg.norm(np.subtract(GOAL[:3], START[:3]))
    h = path.hodograph_t([0.0, 1.0])
    assert np.isclose(np.linalg.norm(h[0]), 1.3 * chord, rtol=1e-12)
    assert np.isclose(np.linalg.norm(h[1]), 0.8 * chord, rtol=1e-12)


def test_arc_length_parametrization_against_quadrature(path):
    cp = path.control_points
    for t in (0.05, 0.3, 0.61, 0.97):
        s = quad(lambda x: np.linalg.norm(bezier_derivs(cp, x)[0]), 0, t, epsabs=0,
                 epsrel=1e-13)[0]
        pose = path.pose(s)[0]
        assert np.allclose(pose[:3], casteljau(cp, t), atol=1e-10 * path.length)
        assert abs(path.param(s)[0] - t) <= 1e-10
        r1 = bezier_derivs(cp, t)[0]
        assert angle(tangent(pose[3], pose[4]), r1) <= 1e-10


def test_pose_is_unit_speed_in_s(path):
    s = np.linspace(0, path.length, 2001)
    pts = path.positions(s)
    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    # Chord lengths of small arc steps equal the step to second order in the step.
    assert np.allclose(chords, np.diff(s), rtol=1e-4)
    assert abs(chords.sum() - path.length) <= 1e-5 * path.length


def test_curvature_and_torsion_match_frenet_formulas(path):
    cp = path.control_points
    t = np.linspace(0, 1, 41)
    ref = np.array([frenet(cp, x) for x in t])
    assert np.allclose(path.curvature_t(t), ref[:, 0], rtol=1e-9, atol=1e-12)
    assert np.allclose(path.torsion_t(t), ref[:, 1], rtol=1e-8, atol=1e-10)
    s = path.arclength_t(t)
    assert np.allclose(path.curvature(s), ref[:, 0], rtol=1e-8, atol=1e-12)
    assert np.allclose(path.torsion(s), ref[:, 1], rtol=1e-7, atol=1e-10)


def test_curvature_and_torsion_match_finite_differences(path):
    L = path.length
    h = 1e-3 * L

    def unit_t(s):
        p = path.pose(s)
        return np.array([tangent(a, b) for a, b in p[:, 3:5]])

    s = np.linspace(0.1 * L, 0.9 * L, 9)
    dT = (unit_t(s + h) - unit_t(s - h)) / (2 * h)
    kappa_fd = np.linalg.norm(dT, axis=1)
    assert np.allclose(path.curvature(s), kappa_fd, rtol=1e-5)

    def binormal(s):
        T = unit_t(s)
        N = (unit_t(s + h) - unit_t(s - h)) / (2 * h)
        N /= np.linalg.norm(N, axis=1, keepdims=True)
        return np.cross(T, N), N

    Bp, _ = binormal(s + h)
    Bm, _ = binormal(s - h)
    _, N = binormal(s)
    tau_fd = -np.sum((Bp - Bm) / (2 * h) * N, axis=1)
    assert np.allclose(path.torsion(s), tau_fd, rtol=1e-3, atol=1e-5)


def test_max_curvature_torsion_climb_are_the_true_maxima(path):
    cp = path.control_points
    t = np.linspace(0, 1, 4001)
    vals = np.array([frenet(cp, x) for x in t])
    r1 = np.array([bezier_derivs(cp, x)[0] for x in t])
    climb = np.abs(np.arcsin(r1[:, 2] / np.linalg.norm(r1, axis=1)))
    for q, got, f in ((0, path.max_curvature, lambda x: -frenet(cp, x)[0]),
                      (1, path.max_torsion, lambda x: -abs(frenet(cp, x)[1])),
                      (2, path.max_climb, None)):
        col = vals[:, q] if q < 2 else climb
        col = np.abs(col)
        i = int(np.argmax(col))
        if f is None:
            def f(x):
                r = bezier_derivs(cp, x)[0]
                return -abs(math.asin(r[2] / np.linalg.norm(r)))
        lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
        res = minimize_scalar(f, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-13})
        ref = max(col[i], -res.fun)
        assert got <= ref * (1 + 1e-9)
        assert got >= ref * (1 - 1e-9)


def test_tube_points_lie_on_the_normal_circle(path):
    s = np.linspace(0, path.length, 37)
    R = 0.7
    tube = path.tube(R, s, n_around=16)
    assert tube.shape == (37, 16, 3)
    pose = path.pose(s)
    centre = pose[:, None, :3]
    T = np.array([tangent(a, b) for a, b in pose[:, 3:5]])[:, None, :]
    off = tube - centre
    assert np.allclose(np.linalg.norm(off, axis=-1), R, rtol=1e-12)
    assert np.allclose(np.sum(off * T, axis=-1), 0.0, atol=1e-12)
    # The ring is a full circle: opposite points are a diameter apart.
    assert np.allclose(np.linalg.norm(off[:, 0] - off[:, 8], axis=-1), 2 * R, rtol=1e-12)


def test_tube_is_at_distance_r_from_the_whole_curve(path):
    R = 0.2 / path.max_curvature
    dense = path.positions(np.linspace(0, path.length, 40001))
    tube = path.tube(R, np.linspace(0.05, 0.95, 7) * path.length, n_around=8).reshape(-1, 3)
    d = np.min(np.linalg.norm(tube[:, None, :] - dense[None, ::4, :], axis=-1), axis=1)
    assert np.allclose(d, R, rtol=1e-3)


def test_straight_line_has_zero_curvature_torsion_and_a_defined_tube():
    p = hermite((0, 0, 0, 0.4, 0.3), (10 * math.cos(0.3) * math.cos(0.4),
                                       10 * math.cos(0.3) * math.sin(0.4), 10 * math.sin(0.3),
                                       0.4, 0.3), 1.0, 1.0)
    s = p.grid(101)
    assert abs(p.length - 10.0) <= 1e-12
    assert np.all(p.curvature(s) <= 1e-12)
    assert np.array_equal(p.torsion(s), np.zeros_like(s))
    tube = p.tube(1.0, s, 12)
    assert np.all(np.isfinite(tube))
    assert np.allclose(np.linalg.norm(tube - p.positions(s)[:, None, :], axis=-1), 1.0)
    assert p.max_torsion == 0.0


# --------------------------------------------------------------------------- planar reduction


def planar_ph_control_points(start, goal, c0, c5):
    """curves.md's planar PH quintic (principal roots, '+' branch) in the chord frame."""
    p0, p5 = complex(start[0], start[1]), complex(goal[0], goal[1])
    ch = p5 - p0
    d0 = c0 * abs(ch) * cmath.exp(1j * start[2]) / ch
    d1 = c5 * abs(ch) * cmath.exp(1j * goal[2]) / ch
    w0, w2 = cmath.sqrt(d0), cmath.sqrt(d1)
    w1 = -0.75 * (w0 + w2) + 0.25 * cmath.sqrt(120 - 15 * (d0 + d1) + 10 * w0 * w2)
    P = [0j]
    P.append(P[-1] + w0 * w0 / 5)
    P.append(P[-1] + w0 * w1 / 5)
    P.append(P[-1] + (2 * w1 * w1 + w0 * w2) / 15)
    P.append(P[-1] + w1 * w2 / 5)
    P.append(P[-1] + w2 * w2 / 5)
    assert abs(P[-1] - 1) <= 1e-12
    return np.array([[z.real, z.imag] for z in (p0 + ch * np.array(P))])


def planar_cases(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        s = (*rng.uniform(-20, 20, 2), rng.uniform(-math.pi, math.pi))
        g = (*rng.uniform(-20, 20, 2), rng.uniform(-math.pi, math.pi))
        yield s, g, rng.uniform(0.3, 3), rng.uniform(0.3, 3)


def test_planar_data_reproduce_the_planar_ph_curve():
    z = 3.25
    for s, g, c0, c5 in planar_cases(40, 5):
        p = hermite((s[0], s[1], z, s[2], 0.0), (g[0], g[1], z, g[2], 0.0), c0, c5)
        ref = planar_ph_control_points(s, g, c0, c5)
        cp = p.control_points
        assert np.allclose(cp[:, :2], ref, atol=1e-11 * p.length)
        assert np.all(cp[:, 2] == z)
        grid = p.grid(201)
        assert np.all(p.positions(grid)[:, 2] == z)
        assert np.all(p.torsion(grid) == 0.0)
        assert np.all(p.pose(grid)[:, 4] == 0.0)
        assert p.max_torsion == 0.0 and p.max_climb == 0.0


def test_planar_reduction_agrees_with_the_planar_family():
    try:
        ph = importlib.import_module("unison.planners.ph")
    except ImportError:
        pytest.skip("unison.planners.ph is not available")
    compared = 0
    for s, g, c0, c5 in planar_cases(60, 6):
        p2 = ph.hermite(s, g, c0, c5)
        if p2.params.get("solution", 0) != 0:
            continue  # the planar family picked another of its four branches
        compared += 1
        p3 = hermite((s[0], s[1], 0.0, s[2], 0.0), (g[0], g[1], 0.0, g[2], 0.0), c0, c5)
        assert abs(p3.length - p2.length) <= 1e-10 * p2.length
        sg = p2.grid(101)
        a, b = p2.pose(sg), p3.pose(sg)
        assert np.allclose(a[:, :2], b[:, :2], atol=1e-9 * p2.length)
        assert np.allclose(np.abs(p2.curvature(sg)), p3.curvature(sg), rtol=1e-7, atol=1e-9)
    assert compared >= 20


def test_singular_case_tangent_opposite_the_chord():
    # lambda = -1: the start tangent points straight back along the chord.
    start, goal = (0.0, 0.0, 0.0, math.pi, 0.0), (10.0, 0.0, 0.0, 0.0, 0.0)
    p = hermite(start, goal, 1.0, 1.0)
    e = p.pose([0, p.length])
    assert np.allclose(e[0, :3], start[:3], atol=1e-12)
    assert np.allclose(e[1, :3], goal[:3], atol=1e-12)
    assert angle(tangent(e[0, 3], e[0, 4]), tangent(math.pi, 0)) <= 1e-12
    assert angle(tangent(e[1, 3], e[1, 4]), tangent(0, 0)) <= 1e-12
    assert np.all(np.isfinite(p.pose(p.grid(501))))
    assert math.isfinite(p.max_curvature) and p.max_curvature > 0
    # It is the limit from the side the singular formula documents (mu > 0).
    q = hermite((0.0, 0.0, 0.0, math.pi - 1e-9, 0.0), goal, 1.0, 1.0)
    assert np.allclose(p.control_points, q.control_points, atol=1e-6)
    # The same geometry in 3D, with the chord and the singular tangent oblique.
    u = np.array([1.0, 2.0, 2.0]) / 3.0
    hd, cl = math.atan2(-u[1], -u[0]), math.asin(-u[2])
    p3 = hermite((0, 0, 0, hd, cl), (*(9 * u), 0.2, 0.1))
    e3 = p3.pose([0, p3.length])
    assert angle(tangent(e3[0, 3], e3[0, 4]), -u) <= 1e-9
    assert np.allclose(e3[1, :3], 9 * u, atol=1e-12)


def test_curve_is_covariant_under_rigid_motions():
    rng = np.random.default_rng(7)
    base = hermite(START, GOAL, 1.1, 0.9)
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        shift = rng.normal(size=3) * 10

        def move(pose, q=q, shift=shift):
            p = ph3d.qrotate(q, np.array(pose[:3])) + shift
            t = ph3d.qrotate(q, tangent(pose[3], pose[4]))
            return (*p, math.atan2(t[1], t[0]), math.asin(t[2]))

        moved = hermite(move(START), move(GOAL), 1.1, 0.9)
        ref = ph3d.qrotate(q, base.control_points) + shift
        assert np.allclose(moved.control_points, ref, atol=1e-10)
        assert abs(moved.length - base.length) <= 1e-12 * base.length


def test_planar_data_in_a_tilted_plane_have_no_torsion():
    # Parallel end tangents and a chord span a tilted plane: the curve lies in it.
    a, b = (0.0, 0.0, 1.0, 1.0, 0.0), (0.0, 3.0, 0.0, 1.0, 0.0)
    p = hermite(a, b, 1.0, 1.0)
    normal = np.cross(tangent(1.0, 0.0), np.subtract(b[:3], a[:3]))
    normal /= np.linalg.norm(normal)
    pts = p.positions(p.grid(501))
    assert np.allclose((pts - a[:3]) @ normal, 0.0, atol=1e-12)
    assert p.max_torsion <= 1e-6 / p.length
    assert p.max_curvature > 0.1


def test_free_angles_common_shift_and_length_dependence():
    base = hermite(START, GOAL, 1.3, 0.8)
    # A common shift of the three angles multiplies A(t) by a unit quaternion on the
    # right, which A i A* does not see.
    same = hermite(START, GOAL, 1.3, 0.8, phi=(0.7, 0.7, 0.7))
    assert np.allclose(same.control_points, base.control_points, atol=1e-12)
    # The length depends on phi2 - phi0 only (Farouki et al. 2002), the shape on all.
    a = hermite(START, GOAL, 1.3, 0.8, phi=(0.3, 1.2, 0.8))
    b = hermite(START, GOAL, 1.3, 0.8, phi=(0.3, -0.7, 0.8))
    assert abs(a.length - b.length) <= 1e-12 * a.length
    assert not np.allclose(a.control_points, b.control_points, atol=1e-3)
    for p in (a, b):
        e = p.pose([0, p.length])
        assert np.allclose(e[0, :3], START[:3], atol=1e-12)
        assert angle(tangent(*e[1, 3:5]), tangent(*GOAL[3:5])) <= 1e-12


# --------------------------------------------------------------------------- properties

coord = st.floats(-1e3, 1e3, allow_nan=False)
heading = st.floats(-math.pi, math.pi)
climb = st.floats(-1.5, 1.5)
scale = st.floats(0.05, 20.0)


@st.composite
def poses(draw):
    return (draw(coord), draw(coord), draw(coord), draw(heading), draw(climb))


@st.composite
def degenerate_pairs(draw):
    """Pairs with tangents along or against the chord, vertical chords, tiny or huge
    chords, and steep climbs."""
    kind = draw(st.sampled_from(["along", "against", "vertical", "tiny", "huge", "steep"]))
    p0 = np.array([draw(coord), draw(coord), draw(coord)])
    u = np.array([draw(st.floats(-1, 1)), draw(st.floats(-1, 1)), draw(st.floats(-1, 1))])
    assume(np.linalg.norm(u) > 1e-3)
    u /= np.linalg.norm(u)
    n = draw(st.floats(1e-3, 1e3))
    if kind == "vertical":
        u = np.array([0.0, 0.0, draw(st.sampled_from([-1.0, 1.0]))])
    if kind == "tiny":
        n = draw(st.floats(1e-9, 1e-6))
    if kind == "huge":
        n = draw(st.floats(1e5, 1e7))
    p5 = p0 + n * u
    hd, cl = math.atan2(u[1], u[0]), math.asin(np.clip(u[2], -0.999999, 0.999999))
    if kind == "against":
        hd, cl = hd + math.pi, -cl
    if kind == "steep":
        cl = draw(st.sampled_from([-1.5707, 1.5707]))
    g = (draw(heading), draw(climb)) if draw(st.booleans()) else (hd, cl)
    return (*p0, hd, cl), (*p5, *g)


def check_valid(p: PH3DPath, a, b):
    s = np.linspace(-1.0, p.length + 1.0, 301)
    pose = p.pose(s)
    assert np.all(np.isfinite(pose))
    assert np.all(np.isfinite(p.curvature(s))) and np.all(np.isfinite(p.torsion(s)))
    assert np.all(np.isfinite([p.max_curvature, p.max_torsion, p.max_climb, p.length]))
    scale = max(1.0, np.max(np.abs(a[:3])), np.max(np.abs(b[:3])))
    e = p.pose([0.0, p.length])
    assert np.allclose(e[0, :3], a[:3], atol=1e-9 * scale)
    assert np.allclose(e[1, :3], b[:3], atol=1e-9 * scale)
    assert angle(tangent(e[0, 3], e[0, 4]), tangent(a[3], a[4])) <= 1e-7
    assert angle(tangent(e[1, 3], e[1, 4]), tangent(b[3], b[4])) <= 1e-7


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(poses(), poses(), scale, scale)
def test_random_data_give_a_valid_path_or_nopatherror(a, b, m0, m5):
    try:
        p = hermite(a, b, m0, m5)
    except NoPathError as e:
        assert "coincide" in str(e) or "cusp" in str(e)
        return
    check_valid(p, a, b)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(degenerate_pairs(), scale, scale)
def test_degenerate_data_give_a_valid_path_or_nopatherror(pair, m0, m5):
    a, b = pair
    try:
        p = hermite(a, b, m0, m5)
    except NoPathError:
        return
    check_valid(p, a, b)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(poses(), poses(), st.floats(1e-3, 1.0), st.one_of(st.none(), st.floats(1e-3, 1.0)))
def test_flyable_gives_a_flyable_path_or_nopatherror(a, b, kmax, tmax):
    try:
        p = flyable(a, b, kmax, tmax)
    except NoPathError as e:
        assert "no PH quintic" in str(e) or "coincide" in str(e)
        return
    check_valid(p, a, b)
    k, tau, _ = dense_extrema(p, 4001)
    assert k <= kmax * (1 + 1e-9)
    assert tmax is None or tau <= tmax * (1 + 1e-9)


@pytest.mark.parametrize("goal", [(1.0, 2.0, 3.0, 0.5, 0.1), (1.0 + 1e-15, 2.0, 3.0, 0.0, 0.0)])
def test_coincident_positions_raise_nopatherror(goal):
    with pytest.raises(NoPathError, match="coincide"):
        hermite((1.0, 2.0, 3.0, 0.0, 0.0), goal)


# --------------------------------------------------------------------------- flyable


def dense_extrema(p, n=20001):
    cp = p.control_points
    t = np.linspace(0, 1, n)
    d1 = 5.0 * np.diff(cp, axis=0)
    d2 = 4.0 * np.diff(d1, axis=0)
    d3 = 3.0 * np.diff(d2, axis=0)

    def bern(ctrl):
        m = len(ctrl) - 1
        k = np.arange(m + 1)
        B = np.array([math.comb(m, j) for j in k]) * t[:, None] ** k * (1 - t[:, None]) ** (m - k)
        return B @ ctrl

    r1, r2, r3 = bern(d1), bern(d2), bern(d3)
    c = np.cross(r1, r2)
    n1, n2, n3 = (np.linalg.norm(r, axis=1) for r in (r1, r2, r3))
    k = np.linalg.norm(c, axis=1) / n1 ** 3
    c2 = np.sum(c * c, axis=1)
    # Torsion counts only where the rounding of its numerator (eps S^3, S the largest
    # Bezier coefficient of the derivatives) leaves it determined to 1e-6 / |r'| or
    # to 1e-6 relative: the module's documented definition. S here bounds the
    # module's S (degree elevation only averages), so these points are a subset.
    S = max(np.linalg.norm(d, axis=1).max() for d in (d1, d2, d3))
    eps = np.finfo(float).eps
    num = np.sum(c * r3, axis=1)
    det = ((c2 > 1e6 * eps * S ** 3 * n1)
           | ((np.abs(num) > 1e6 * eps * S ** 3) & (c2 > 4e12 * (eps * S * S) ** 2)))
    tau = np.where(det, num / np.where(det, c2, 1.0), 0.0)
    cl = np.arcsin(np.abs(r1[:, 2]) / np.linalg.norm(r1, axis=1))
    return k.max(), np.abs(tau).max(), cl.max()


FLY_CASES = [
    ((0, 0, 0, 0.0, 0.0), (40, 30, 10, 2.5, 0.1), 0.1, 0.1, None),
    ((5, -3, 2, 1.0, 0.2), (-20, 25, -6, -2.0, -0.1), 0.15, None, 0.5),
    ((0, 0, 0, 0.0, 0.0), (30, 20, 0, math.pi / 2, 0.0), 0.2, None, None),
]


@pytest.mark.parametrize("a, b, kmax, tmax, cmax", FLY_CASES)
def test_flyable_meets_the_bounds_under_dense_sampling(a, b, kmax, tmax, cmax):
    p = flyable(a, b, kmax, tmax, cmax)
    k, tau, cl = dense_extrema(p)
    assert k <= kmax * (1 + 1e-9)
    if tmax is not None:
        assert tau <= tmax * (1 + 1e-9)
    if cmax is not None:
        assert cl <= cmax + 1e-9
    check_valid(p, a, b)
    assert p.is_flyable(Limits(kappa_max=kmax, tau_max=tmax, climb_max=cmax))


def test_flyable_is_near_the_shortest_on_an_independent_grid():
    a, b, kmax, tmax = (0, 0, 0, 0.0, 0.0), (40, 30, 10, 2.5, 0.1), 0.1, 0.1
    p = flyable(a, b, kmax, tmax)
    best = math.inf
    for m0 in np.geomspace(ph3d.M_MIN, 4.0, 14):
        for m5 in np.geomspace(ph3d.M_MIN, 4.0, 14):
            q = hermite(a, b, m0, m5)
            if q.length >= best:
                continue
            k, tau, _ = dense_extrema(q, 2001)
            if k <= kmax and tau <= tmax:
                best = q.length
    assert math.isfinite(best)
    assert p.length <= best * (1 + 1e-3)


def test_flyable_raises_naming_the_range_when_impossible():
    with pytest.raises(NoPathError, match=r"\[0\.25, 4\]"):
        flyable((0, 0, 0, 0, 0), (3, 0, 0, math.pi, 0), kappa_max=0.05)


def test_flyable_free_angle_search_is_a_fallback():
    a, b = (0, 0, 0, 0.0, 0.0), (40, 30, 10, 2.5, 0.1)
    assert flyable(a, b, 0.1, search_phi=True).params["phi"] == (0.0, 0.0, 0.0)
    # Torsion bounds are hard for the default angles; other angles may still work.
    rng = np.random.default_rng(11)
    rescued = 0
    for _ in range(6):
        a = (*rng.uniform(-30, 30, 3), rng.uniform(-3, 3), rng.uniform(-0.5, 0.5))
        b = (*rng.uniform(-30, 30, 3), rng.uniform(-3, 3), rng.uniform(-0.5, 0.5))
        try:
            flyable(a, b, 0.2, 0.2)
            continue
        except NoPathError:
            pass
        try:
            p = flyable(a, b, 0.2, 0.2, search_phi=True)
        except NoPathError:
            continue
        rescued += 1
        k, tau, _ = dense_extrema(p, 4001)
        assert k <= 0.2 * (1 + 1e-6) and tau <= 0.2 * (1 + 1e-6)
        assert p.params["word"] != FAMILY.words[0]
        q = FAMILY.build(a, b, {k: p.params[k] for k in ("word", "m0", "m5")},
                         Limits(kappa_max=0.2))
        assert np.array_equal(q.control_points, p.control_points)
    assert rescued >= 1


# --------------------------------------------------------------------------- family


LIM = Limits(kappa_max=0.1, tau_max=0.3)
A3, B3 = (0.0, 0.0, 0.0, 0.3, 0.05), (35.0, 25.0, 8.0, 1.9, -0.1)


def test_family_attributes_and_registry():
    assert get_family("ph3d") is FAMILY
    assert FAMILY.name == "ph3d" and FAMILY.dim == 3
    assert FAMILY.words == tuple(ph3d.PHI_WORDS) and FAMILY.words[0] == "phi0/0"
    assert FAMILY.param_names == ("m0", "m5")
    lim = Limits(kappa_max=0.2, scale_max=6.0)
    assert FAMILY.param_bounds(lim) == {"m0": (ph3d.M_MIN, 6.0), "m5": (ph3d.M_MIN, 6.0)}


def test_family_build_and_shortest():
    p = FAMILY.build(A3, B3, {"m0": 1.5, "m5": 2.0}, LIM)
    q = hermite(A3, B3, 1.5, 2.0)
    assert np.array_equal(p.control_points, q.control_points)
    assert p.kind == "ph3d" and p.params["m0"] == 1.5 and p.params["m5"] == 2.0
    s = FAMILY.shortest(A3, B3, LIM)
    assert s.is_flyable(LIM)
    k, tau, _ = dense_extrema(s)
    assert k <= LIM.kappa_max * (1 + 1e-9) and tau <= LIM.tau_max * (1 + 1e-9)
    lo, hi = FAMILY.param_bounds(LIM)["m0"]
    assert lo <= s.params["m0"] <= hi and lo <= s.params["m5"] <= hi
    assert FAMILY.build(A3, B3, s.params, LIM).length == s.length
    # Without a word: the default angles, the first word.
    assert p.params["word"] == FAMILY.words[0] and p.params["phi"] == (0.0, 0.0, 0.0)


def test_words_are_the_free_angles_the_search_uses():
    # "phi<a>/<b>": phi0 = 0 (a common shift changes nothing), phi1 = a, phi2 = b deg.
    names = ("phi0/0", "phi0/45", "phi0/-45", "phi0/135", "phi0/-135", "phi180/180")
    assert FAMILY.words == names
    want = {}
    for w in names:
        a, b = w[3:].split("/")
        want[w] = (0.0, math.radians(float(a)), math.radians(float(b)))
        assert np.allclose(ph3d.PHI_WORDS[w], want[w], rtol=0, atol=1e-15)
    assert ph3d.PHI_WORDS["phi0/0"] == (0.0, 0.0, 0.0)
    # The fallback searches of flyable and lengthen run over exactly the table.
    assert ph3d._PHI_SET == tuple(ph3d.PHI_WORDS.values())
    # Every word is its own curve on spatial data (no redundant word), and build
    # with a word is hermite with its angles.
    cps = []
    for w in FAMILY.words:
        p = FAMILY.build(A3, B3, {"word": w, "m0": 1.1, "m5": 0.9}, LIM)
        q = hermite(A3, B3, 1.1, 0.9, phi=want[w])
        assert np.allclose(p.control_points, q.control_points, rtol=0, atol=1e-12)
        assert p.params["word"] == w and p.params["phi"] == ph3d.PHI_WORDS[w]
        cps.append(p.control_points)
    for i in range(len(cps)):
        for j in range(i):
            assert np.max(np.abs(cps[i] - cps[j])) > 1e-3
    # A word and angles that contradict it are refused, angles alone still work.
    with pytest.raises(ValueError, match="contradicts"):
        FAMILY.build(A3, B3, {"word": "phi0/45", "phi": (0.0, 0.0, 0.0)}, LIM)
    off = FAMILY.build(A3, B3, {"m0": 1.1, "m5": 0.9, "phi": (0.0, 0.3, 0.2)}, LIM)
    assert "word" not in off.params


@pytest.mark.parametrize("lim, factor", [(LIM, 1.0), (LIM, 1.03), (LIM, 1.08),
                                         (Limits(kappa_max=0.1), 1.3)])
def test_family_lengthen_hits_the_target(lim, factor):
    base = FAMILY.shortest(A3, B3, lim)
    target = base.length * factor
    p = FAMILY.lengthen(A3, B3, target, lim)
    assert abs(p.length - target) <= 1e-9 * target
    # The exact length, recomputed by quadrature.
    cp = p.control_points
    ref = quad(lambda t: np.linalg.norm(bezier_derivs(cp, t)[0]), 0, 1, epsabs=0,
               epsrel=1e-13, limit=200)[0]
    assert abs(ref - target) <= 1e-9 * target
    assert p.is_flyable(lim)
    k, tau, _ = dense_extrema(p)
    assert k <= lim.kappa_max * (1 + 1e-9)
    if lim.tau_max is not None:
        assert tau <= lim.tau_max * (1 + 1e-9)
    check_valid(p, A3, B3)


def test_family_lengthen_unreachable_raises():
    base = FAMILY.shortest(A3, B3, LIM)
    with pytest.raises(NoPathError, match="below the shortest"):
        FAMILY.lengthen(A3, B3, base.length * 0.9, LIM)
    with pytest.raises(NoPathError, match="no flyable PH path"):
        FAMILY.lengthen(A3, B3, base.length * 10.0, LIM)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("call, name", [
    (lambda: hermite(A3, B3, -1.0), "m0"),
    (lambda: hermite(A3, B3, 1.0, float("nan")), "m5"),
    (lambda: hermite(A3, B3, 1e9), "m0"),
    (lambda: hermite((0, 0, 0), B3), "start"),
    (lambda: hermite(A3, (1, 2, 3, 0.0, 1.6)), "climb"),
    (lambda: hermite(A3, "goal"), "goal"),
    (lambda: hermite(A3, (1e13, 0, 0, 0, 0)), "goal"),
    (lambda: hermite(A3, B3, phi=(0.0, 1.0)), "phi"),
    (lambda: flyable(A3, B3, 0.0), "kappa_max"),
    (lambda: flyable(A3, B3, 0.1, tau_max=-1.0), "tau_max"),
    (lambda: flyable(A3, B3, 0.1, climb_max=2.0), "climb_max"),
    (lambda: flyable(A3, B3, 0.1, m_range=(2.0, 1.0)), "m_range"),
    (lambda: flyable(A3, B3, 0.1, n_grid=1), "n_grid"),
    (lambda: hermite(A3, B3).tube(0.0, [0.0]), "radius"),
    (lambda: hermite(A3, B3).tube(1.0, [0.0], n_around=2), "n_around"),
    (lambda: hermite(A3, B3).pose([0.0, float("nan")]), "s"),
    (lambda: PH3DPath([0, 0, 0], [1, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]), "A0"),
    (lambda: PH3DPath([0, 0, 0], [1, 0, 0, 0], np.ones((2, 4)), [1, 0, 0, 0]), "A1"),
    (lambda: PH3DPath([[0, 0, 0]], [1, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]), "p0"),
    (lambda: FAMILY.build(A3, B3, [1.0, 2.0], LIM), "params"),
    (lambda: FAMILY.build(A3, B3, {"word": "LSL"}, LIM), "word"),
    (lambda: FAMILY.build(A3, B3, {"word": "phi0/0", "phi": (0.0, 1.0)}, LIM), "phi"),
    (lambda: FAMILY.lengthen(A3, B3, -5.0, LIM), "length"),
])
def test_bad_input_raises_valueerror_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_zero_preimage_raises_nopatherror():
    z = np.zeros(4)
    with pytest.raises(NoPathError):
        PH3DPath([0, 0, 0], z, z, z)


def test_cusp_raises_nopatherror():
    # A(t) = (1 - 2t) i vanishes at t = 1/2: A0 = i, A1 = 0, A2 = -i.
    i = np.array([0.0, 1.0, 0.0, 0.0])
    with pytest.raises(NoPathError, match="cusp"):
        PH3DPath([0, 0, 0], i, np.zeros(4), -i)


def exact_torsion(cp, t):
    """Torsion of the Bezier curve with the (float) control points ``cp`` at ``t`` in
    exact rational arithmetic."""
    P = [[Fraction(float(v)) for v in row] for row in cp]
    t = Fraction(float(t))

    def diff(Q, k):
        return [[k * (Q[i + 1][j] - Q[i][j]) for j in range(3)] for i in range(len(Q) - 1)]

    def cast(Q):
        while len(Q) > 1:
            Q = [[(1 - t) * Q[i][j] + t * Q[i + 1][j] for j in range(3)]
                 for i in range(len(Q) - 1)]
        return Q[0]

    d1 = diff(P, 5)
    d2 = diff(d1, 4)
    d3 = diff(d2, 3)
    r1, r2, r3 = cast(d1), cast(d2), cast(d3)
    c = [r1[1] * r2[2] - r1[2] * r2[1], r1[2] * r2[0] - r1[0] * r2[2],
         r1[0] * r2[1] - r1[1] * r2[0]]
    return float(sum(c[i] * r3[i] for i in range(3)) / sum(x * x for x in c))


def test_torsion_spike_near_an_almost_inflection_is_found():
    # Almost planar data (found by the property test): r' x r'' nearly vanishes near
    # t = 0.50912 and the torsion peaks there over a width (~1.5e-6 in t) far below
    # the sample spacing.
    a, b = (-151.0, 333.0, 0.0, 1.5, 0.0), (7.0, 0.0, 0.00390625, 1.0, 0.0)
    p = hermite(a, b, 0.25, 0.25)
    cp = p.control_points
    t = np.linspace(0.5091244 - 3e-7, 0.5091244 + 3e-7, 61)
    ref = max(abs(exact_torsion(cp, x)) for x in t)
    assert ref > 100.0
    assert abs(p.max_torsion - ref) <= 1e-4 * ref
    with pytest.raises(NoPathError):
        flyable(a, b, 1.0, 0.125)


def test_euler_rodrigues_frame_is_orthonormal_with_the_tangent_first(path):
    s = np.linspace(0, path.length, 51)
    fr = path.frame(s)
    assert np.allclose(fr @ np.swapaxes(fr, 1, 2), np.eye(3), atol=1e-13)
    assert np.allclose(np.linalg.det(fr), 1.0, atol=1e-13)
    pose = path.pose(s)
    T = np.array([tangent(a, b) for a, b in pose[:, 3:5]])
    assert np.allclose(fr[:, 0], T, atol=1e-12)
    # Rotation-minimizing it is not, but continuous: neighbours turn by small angles.
    turn = [angle(fr[i, 1], fr[i + 1, 1]) for i in range(50)]
    assert max(turn) < 0.5


FALLBACK_LIM = Limits(kappa_max=0.2, tau_max=0.2)


def rebuilt(start, goal, path, limits):
    """``path`` made again from its word and scalings alone (a chain from its guide
    radius and legs); a waypoint path as ``planners.waypoints.via`` makes it, the
    first leg the family's shortest."""
    names = ("guide_radius", "legs") if "legs" in path.params else ("word", "m0", "m5")
    keys = {k: path.params[k] for k in names}
    if "waypoint" not in path.params:
        return FAMILY.build(start, goal, keys, limits)
    return via(FAMILY, start, path.params["waypoint"], goal, keys, limits)


def same_path(p, q, n=401, atol=1e-9):
    assert abs(p.length - q.length) <= 1e-12 * p.length
    s = np.linspace(0.0, p.length, n)
    assert np.max(np.abs(q.positions(s) - p.positions(s))) <= atol


def replayed(start, goal, path, limits):
    """``path`` encoded as an env action, decoded and built by the env's codec."""
    c = ActionCodec(FAMILY, limits, 3, waypoint_scale=1.5, vertical_scale=1.0)
    a = c.encode(path.params, start, goal)
    d = c.decode(a)
    assert d.params["word"] == path.params["word"]
    return c.build(start, goal, d)


def check_family_paths_rebuild(n_pairs, seed, min_fallbacks):
    """Shortest and lengthened paths of random pose pairs whose torsion bound often
    needs the fallback angles: each is rebuilt exactly from ``word, m0, m5``, by
    ``build`` and through the env's action codec."""
    rng = np.random.default_rng(seed)
    words = []
    for _ in range(n_pairs):
        a = (*rng.uniform(-30, 30, 3), rng.uniform(-3, 3), rng.uniform(-0.5, 0.5))
        b = (*rng.uniform(-30, 30, 3), rng.uniform(-3, 3), rng.uniform(-0.5, 0.5))
        paths = []
        try:
            paths.append(FAMILY.shortest(a, b, FALLBACK_LIM))
            paths.append(FAMILY.lengthen(a, b, 1.1 * paths[0].length, FALLBACK_LIM))
        except NoPathError:
            pass
        for p in paths:
            if isinstance(p, ChainPath):   # no single quintic: no env action names it
                same_path(p, rebuilt(a, b, p, FALLBACK_LIM))
                with pytest.raises(ValueError, match="chain"):
                    replayed(a, b, p, FALLBACK_LIM)
                continue
            assert p.params["word"] in FAMILY.words
            assert p.params["phi"] == ph3d.PHI_WORDS[p.params["word"]]
            q = rebuilt(a, b, p, FALLBACK_LIM)
            assert np.array_equal(q.control_points, p.control_points)
            same_path(p, q)
            same_path(p, replayed(a, b, p, FALLBACK_LIM))
            words.append(p.params["word"])
    assert len(words) >= n_pairs
    assert sum(w != FAMILY.words[0] for w in words) >= min_fallbacks
    return words


def test_family_paths_rebuild_from_their_word_and_scalings():
    check_family_paths_rebuild(24, 11, 3)


@pytest.mark.slow
def test_family_paths_rebuild_from_their_word_and_scalings_many():
    check_family_paths_rebuild(300, 12, 30)


def in_reach(u, p) -> bool:
    """Whether the env's actions reach ``p``'s waypoint offsets (``replayed``'s
    waypoint_scale 1.5, vertical_scale 1 times the horizontal chord)."""
    chord = math.hypot(u.target.x - u.start.x, u.target.y - u.start.y)
    return (abs(p.params.get("waypoint_offset", 0.0)) <= 1.5 * chord
            and abs(p.params.get("waypoint_vertical", 0.0)) <= chord)


def check_plan_rebuilds(sc):
    from unison.envs.arrival_env import _cached_plan

    pl = _cached_plan(sc, "ph3d")
    for u, p in zip(sc.uavs, pl.paths):
        assert p is not None
        same_path(p, rebuilt(u.start, u.target, p, u.limits), n=1001)
        if "legs" in p.params:   # the leg from the waypoint is a chain: no action
            continue
        if in_reach(u, p):
            # A chain's arc legs are symmetric data whose two mirror-image scalings
            # (m0, m5) and (m5, m0) tie in length: the waypoint the codec recomputes
            # from its offsets, one rounding away, may pick the other; the path then
            # stays within 1e-3 of a unit-scale chord and has the same length.
            chained = any(isinstance(q, ChainPath) for q in getattr(p, "parts", ()))
            same_path(p, replayed(u.start, u.target, p, u.limits), n=1001,
                      atol=1e-3 if chained else 1e-9)
    return pl


def torsion_bounded(seed, n_threats=0):
    """A generated 3D scenario with tau_max = kappa_max, whose plans use fallback
    words, with and without waypoints."""
    sc = generate(3, dim=3, seed=seed, n_threats=n_threats, safety_radius=0.5,
                  sensor_radius=6.0, heading_spread=1.2, pairing="random")
    return replace(sc, uavs=tuple(replace(u, tau_max=u.kappa_max) for u in sc.uavs))


def test_thesis_plan_rebuilds_from_its_words():
    # Its two paths go through waypoints and fly the word phi0/45 on the second leg,
    # which m0, m5 alone could not express.
    pl = check_plan_rebuilds(named("thesis-ph-3d"))
    assert pl.ok


def test_generated_plans_rebuild_from_their_words():
    # A waypoint leg with a fallback word, the default elsewhere.
    sc = torsion_bounded(5)
    pl = check_plan_rebuilds(sc)
    assert pl.ok and all(in_reach(u, p) for u, p in zip(sc.uavs, pl.paths))
    check_plan_rebuilds(generate(3, dim=3, seed=1, safety_radius=0.5, sensor_radius=6.0))


@pytest.mark.slow
@pytest.mark.parametrize("seed, n_threats", [(0, 0), (3, 0), (4, 0), (7, 0), (3, 2), (7, 2)])
def test_generated_plans_rebuild_from_their_words_many(seed, n_threats):
    check_plan_rebuilds(torsion_bounded(seed, n_threats))


def test_env_replays_the_thesis_plan_through_its_actions():
    from unison.agents import PlannerAgent
    from unison.agents.base import run_episode
    from unison.envs import parallel_env

    # Starting on the shortest paths, the planner's first actions switch every UAV
    # to its planned path: the arrival is simultaneous only if the actions rebuild
    # the plan exactly.
    env = parallel_env(scenario=named("thesis-ph-3d"), family="ph3d", dim=3,
                       initial_plan="shortest", max_steps=700)
    r = run_episode(env, PlannerAgent(env), seed=0)
    s = r["summary"]
    assert env.plan.ok and s["arrived"] == 2
    assert all(n >= 1 for n in s["replans"])
    assert s["spread"] < 1e-6
