"""Tests of the planar PH quintic family against independent computation: de
Casteljau evaluation of the Bezier form, scipy quadrature, finite differences,
hand-computed cases and an independent Dubins length (curves.md formulas)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import brentq
from unison.planners import Limits, NoPathError, ph
from unison.planners.ph import FAMILY, PHPath, flyable, hermite

TWO_PI = 2.0 * math.pi

# --------------------------------------------------------------------------- independent helpers


def decasteljau(ctrl: np.ndarray, t: float) -> np.ndarray:
    """Point of the Bezier curve with control points ``ctrl`` (m, 2) at t."""
    p = np.array(ctrl, dtype=float)
    while len(p) > 1:
        p = (1.0 - t) * p[:-1] + t * p[1:]
    return p[0]


def bezier_derivative(ctrl: np.ndarray, t: float) -> np.ndarray:
    """r'(t) of a degree-n Bezier curve: n * Bezier of the differences."""
    n = len(ctrl) - 1
    return n * decasteljau(np.diff(ctrl, axis=0), t)


def preimage_at(path: PHPath, t: float) -> complex:
    w0, w1, w2 = path.preimage
    return w0 * (1 - t) ** 2 + 2 * w1 * (1 - t) * t + w2 * t * t


def speed_indep(path: PHPath, t: float) -> float:
    return float(np.hypot(*bezier_derivative(path.control_points, t)))


def t_of_s(path: PHPath, s: float) -> float:
    """Parameter of arc length s by quadrature of |r'| and root finding."""
    if s <= 0.0:
        return 0.0
    if s >= path.length:
        return 1.0

    def f(t):
        return quad(lambda u: speed_indep(path, u), 0.0, t, epsabs=1e-14, epsrel=1e-13)[0] - s

    return brentq(f, 0.0, 1.0, xtol=1e-15)


def ang_diff(a, b):
    return abs(math.remainder(a - b, TWO_PI))


def mod2pi(a):
    r = math.fmod(a, TWO_PI)
    r = r + TWO_PI if r < 0 else r
    return 0.0 if r < 1e-12 or TWO_PI - r < 1e-12 else r


def dubins_min(start, goal, r: float) -> float:
    """Shortest Dubins length over the six words (CSC as in curves.md, CCC from the
    three-circle geometry), written here independently of the project."""
    x0, y0, t0 = start
    x1, y1, t1 = goal
    best = math.inf
    for s0 in (1, -1):
        for s1 in (1, -1):
            c0 = (x0 - s0 * r * math.sin(t0), y0 + s0 * r * math.cos(t0))
            c1 = (x1 - s1 * r * math.sin(t1), y1 + s1 * r * math.cos(t1))
            dx, dy = c1[0] - c0[0], c1[1] - c0[1]
            D2 = dx * dx + dy * dy
            k = s1 * r - s0 * r
            if D2 < k * k:
                continue
            line = math.sqrt(D2 - k * k)
            th = math.atan2(dy, dx) - math.atan2(k, line)
            L = r * mod2pi(s0 * (th - t0)) + line + r * mod2pi(s1 * (t1 - th))
            best = min(best, L)
    for m in (1, -1):  # LRL, and RLR as the mirror image of LRL
        a = (x0, m * y0, m * t0)
        b = (x1, m * y1, m * t1)
        c0 = np.array([a[0] - r * math.sin(a[2]), a[1] + r * math.cos(a[2])])
        c1 = np.array([b[0] - r * math.sin(b[2]), b[1] + r * math.cos(b[2])])
        v = c1 - c0
        D = float(np.hypot(*v))
        if D > 4 * r or D < 1e-15:
            if D < 1e-15:
                continue
            continue
        psi = math.atan2(v[1], v[0])
        for sg in (1, -1):
            beta = psi + sg * math.acos(D / (4 * r))
            cm = c0 + 2 * r * np.array([math.cos(beta), math.sin(beta)])
            u = c1 - cm
            gamma = math.atan2(u[1], u[0])
            L = r * (mod2pi(beta + math.pi / 2 - a[2]) + mod2pi(beta - gamma + math.pi)
                     + mod2pi(b[2] - (gamma - math.pi / 2)))
            best = min(best, L)
    return best


def energy_indep(w0, w1, w2) -> float:
    """Bending energy int kappa^2 ds by quadrature, kappa from the curve's Bezier
    derivatives (not from the preimage formula)."""

    def integrand(t):
        w = w0 * (1 - t) ** 2 + 2 * w1 * (1 - t) * t + w2 * t * t
        dw = 2 * ((w1 - w0) * (1 - t) + (w2 - w1) * t)
        r1, r2 = w * w, 2 * w * dw
        cross = r1.real * r2.imag - r1.imag * r2.real
        sp = abs(r1)
        return cross * cross / sp**5 if sp > 0 else math.inf

    return quad(integrand, 0.0, 1.0, limit=400)[0]


CASES = [
    ((0.0, 0.0, 0.0), (10.0, 5.0, math.pi / 2)),
    ((1.0, -2.0, 0.3), (12.0, 4.0, -1.0)),
    ((0.0, 0.0, math.pi / 2), (8.0, 0.0, -math.pi / 2)),
    ((5.0, 5.0, 2.5), (-7.0, 1.0, 2.0)),
    ((100.0, 200.0, -2.0), (130.0, 180.0, 1.2)),
]


# --------------------------------------------------------------------------- Bezier form


@pytest.mark.parametrize("start,goal", CASES)
@pytest.mark.parametrize("c", [(1.0, 1.0), (0.5, 2.0), (2.5, 0.7)])
def test_control_points_reproduce_the_hodograph(start, goal, c):
    p = hermite(start, goal, *c)
    for t in np.linspace(0.0, 1.0, 11):
        w = preimage_at(p, t)
        d = bezier_derivative(p.control_points, t)
        assert abs(complex(*d) - w * w) <= 1e-11 * (1 + abs(w * w))
        # and a numerical derivative of the Bezier curve itself
        h = 1e-6
        lo, hi = max(t - h, 0.0), min(t + h, 1.0)
        fd = (decasteljau(p.control_points, hi) - decasteljau(p.control_points, lo)) / (hi - lo)
        assert np.allclose(fd, d, rtol=1e-5, atol=1e-5 * (1 + np.hypot(*d)))
        # point evaluation agrees with de Casteljau
        assert np.allclose(p.point(t)[0], decasteljau(p.control_points, t), rtol=0, atol=1e-10)


@pytest.mark.parametrize("start,goal", CASES)
def test_speed_is_the_norm_of_the_bezier_derivative(start, goal):
    p = hermite(start, goal, 1.3, 0.8)
    ts = np.linspace(0.0, 1.0, 23)
    expect = np.array([speed_indep(p, t) for t in ts])
    assert np.allclose(p.speed(ts), expect, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("start,goal", CASES)
@pytest.mark.parametrize("c", [(1.0, 1.0), (0.3, 3.5), (4.0, 4.0)])
def test_exact_length_equals_quadrature(start, goal, c):
    p = hermite(start, goal, *c)
    val, err = quad(lambda t: speed_indep(p, t), 0.0, 1.0, epsabs=0, epsrel=1e-13, limit=200)
    assert abs(p.length - val) <= 1e-10 * val
    assert abs(p.arc_length(1.0)[0] - val) <= 1e-10 * val


@pytest.mark.parametrize("start,goal", CASES)
@pytest.mark.parametrize("c", [(1.0, 1.0), (0.4, 2.0)])
def test_endpoints_interpolate_positions_and_tangents(start, goal, c):
    p = hermite(start, goal, *c)
    P = p.control_points
    chord = math.hypot(goal[0] - start[0], goal[1] - start[1])
    assert np.allclose(P[0], start[:2], atol=1e-9)
    assert np.allclose(P[5], goal[:2], atol=1e-9)
    d0, d1 = bezier_derivative(P, 0.0), bezier_derivative(P, 1.0)
    assert ang_diff(math.atan2(d0[1], d0[0]), start[2]) <= 1e-9
    assert ang_diff(math.atan2(d1[1], d1[0]), goal[2]) <= 1e-9
    # scale-free tangent magnitudes (thesis eq. 2.4.16): |d0| = c0 |chord|
    assert abs(np.hypot(*d0) - c[0] * chord) <= 1e-9 * chord
    assert abs(np.hypot(*d1) - c[1] * chord) <= 1e-9 * chord
    ends = p.pose([0.0, p.length])
    assert np.allclose(ends[:, :2], [start[:2], goal[:2]], atol=1e-9)
    assert abs(ends[0, 2] - start[2]) <= 1e-12  # the start heading's own branch
    assert ang_diff(ends[1, 2], goal[2]) <= 1e-9
    assert p.params["c0"] == pytest.approx(c[0], rel=1e-12)
    assert p.params["c5"] == pytest.approx(c[1], rel=1e-12)


def test_straight_hand_computed_control_points():
    p = hermite((0.0, 0.0, 0.0), (10.0, 0.0, 0.0))
    # c0 = c5 = 1: uniform speed, control points equally spaced on the chord
    assert np.allclose(p.control_points, [[2.0 * k, 0.0] for k in range(6)], atol=1e-12)
    assert p.length == pytest.approx(10.0, rel=1e-14)


@pytest.mark.parametrize("c", [(1.0, 1.0), (0.5, 2.0), (3.0, 0.3), (2.0, 2.0)])
@pytest.mark.parametrize("ang", [0.0, 0.7, -2.9])
def test_collinear_data_give_a_straight_segment(c, ang):
    u = np.array([math.cos(ang), math.sin(ang)])
    start = (3.0, -1.0, ang)
    goal = (3.0 + 12.0 * u[0], -1.0 + 12.0 * u[1], ang)
    p = hermite(start, goal, *c)
    pts = p.positions(p.grid(201)) - np.array(start[:2])
    normal = np.array([-u[1], u[0]])
    assert np.max(np.abs(pts @ normal)) <= 1e-9
    assert p.length == pytest.approx(12.0, rel=1e-12)
    assert p.max_curvature <= 1e-9
    along = pts @ u
    assert np.all(np.diff(along) > 0)


def test_selected_solution_has_least_bending_energy():
    for start, goal in CASES:
        p = hermite(start, goal, 1.2, 0.9)
        z0 = complex(start[0], start[1])
        chord = complex(goal[0], goal[1]) - z0
        scale = np.sqrt(chord + 0j)
        # the four Farouki-Neff solutions in the canonical frame, rebuilt here
        phi = math.atan2(chord.imag, chord.real)
        d0 = 1.2 * np.exp(1j * (start[2] - phi))
        d1 = 0.9 * np.exp(1j * (goal[2] - phi))
        energies = []
        for s2 in (1, -1):
            for s1 in (1, -1):
                w0 = np.sqrt(d0)
                w2 = s2 * np.sqrt(d1)
                w1 = -0.75 * (w0 + w2) + 0.25 * s1 * np.sqrt(120 - 15 * (d0 + d1) + 10 * w0 * w2)
                energies.append(energy_indep(scale * w0, scale * w1, scale * w2))
        chosen = energy_indep(*p.preimage)
        assert chosen <= min(energies) * (1 + 1e-6)


# --------------------------------------------------------------------------- arc length


@pytest.mark.parametrize("start,goal", CASES[:3])
def test_pose_is_parametrized_by_arc_length(start, goal):
    p = hermite(start, goal, 1.5, 0.6)
    ss = np.array([0.0, 0.1, 0.37, 0.5, 0.81, 1.0]) * p.length
    got = p.pose(ss)
    for s, row in zip(ss, got):
        t = t_of_s(p, s)
        assert np.allclose(row[:2], decasteljau(p.control_points, t), atol=1e-9)
        d = bezier_derivative(p.control_points, t)
        assert ang_diff(row[2], math.atan2(d[1], d[0])) <= 1e-9
    # distances along the sampled curve between s values
    fine = np.linspace(0.0, p.length, 20001)
    pts = p.positions(fine)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    assert np.allclose(seg, fine[1] - fine[0], rtol=1e-6)
    assert abs(seg.sum() - p.length) <= 1e-7 * p.length


def test_pose_clips_and_vectorizes():
    p = hermite(*CASES[0])
    out = p.pose(np.array([-5.0, 0.0, p.length, p.length + 3]))
    assert out.shape == (4, 3)
    assert np.allclose(out[0], out[1]) and np.allclose(out[2], out[3])
    assert p.pose(np.linspace(0, p.length, 1000)).shape == (1000, 3)


@pytest.mark.parametrize("start,goal", CASES)
def test_curvature_matches_finite_differences_of_heading(start, goal):
    p = hermite(start, goal, 0.9, 1.4)
    h = 1e-4 * p.length
    ss = np.linspace(2 * h, p.length - 2 * h, 41)
    hp = p.pose(ss + h)[:, 2]
    hm = p.pose(ss - h)[:, 2]
    fd = np.array([math.remainder(a - b, TWO_PI) for a, b in zip(hp, hm)]) / (2 * h)
    k = p.curvature(ss)
    assert np.allclose(k, fd, rtol=1e-5, atol=1e-6 * (1 + np.max(np.abs(k))))


@pytest.mark.parametrize("start,goal", CASES)
def test_max_curvature_against_dense_sampling(start, goal):
    p = hermite(start, goal, 0.7, 1.1)
    t = np.linspace(0.0, 1.0, 200001)
    w0, w1, w2 = p.preimage
    w = w0 * (1 - t) ** 2 + 2 * w1 * (1 - t) * t + w2 * t * t
    dw = 2 * ((w1 - w0) * (1 - t) + (w2 - w1) * t)
    r1, r2 = w * w, 2 * w * dw
    k = np.abs(r1.real * r2.imag - r1.imag * r2.real) / np.abs(r1) ** 3
    dense = k.max()
    assert dense <= p.max_curvature * (1 + 1e-12)
    assert p.max_curvature <= dense * (1 + 1e-8)


@pytest.mark.parametrize("d", [0.5, -0.5, 1.5, -2.0])
def test_offset_points_lie_at_distance_d_along_the_normal(d):
    p = hermite((0.0, 0.0, 0.2), (15.0, 6.0, 1.0), 1.0, 1.0)
    ss = np.linspace(0.0, p.length, 15)
    pts = p.offset(d, ss)
    for s, o in zip(ss, pts):
        t = t_of_s(p, s) if 0 < s < p.length else s / p.length
        r = decasteljau(p.control_points, t)
        tan = bezier_derivative(p.control_points, t)
        tan = tan / np.hypot(*tan)
        v = o - r
        assert abs(np.hypot(*v) - abs(d)) <= 1e-9
        assert abs(v @ tan) <= 1e-9
        # positive d to the right of the direction of travel
        cross = tan[0] * v[1] - tan[1] * v[0]
        assert np.sign(cross) == -np.sign(d)


# --------------------------------------------------------------------------- degenerate data


def test_preimage_through_zero_is_refused():
    with pytest.raises(ValueError, match="vanishes"):
        PHPath(0j, 1.0, 0.0, -1.0)  # w(t) = 1 - 2t, zero at t = 1/2
    with pytest.raises(ValueError, match="vanishes"):
        PHPath(0j, 0.0, 1.0, 1.0)  # zero at t = 0


@given(t0=st.floats(0.0, 1.0), a=st.complex_numbers(max_magnitude=10, allow_nan=False,
                                                    allow_infinity=False))
@settings(max_examples=60, deadline=None)
def test_any_preimage_with_a_zero_on_the_unit_interval_is_refused(t0, a):
    assume(abs(a) > 1e-3)
    # w(t) = (t - t0)(a t + 1): Bernstein coefficients of a quadratic with root t0
    c, b, q = -t0, 1 - a * t0, a  # c + b t + q t^2
    w0, w1, w2 = c, c + b / 2, c + b + q
    with pytest.raises(ValueError):
        PHPath(0j, w0, w1, w2)


poses = st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-10, 10))
special_headings = st.sampled_from([0.0, math.pi / 2, math.pi, -math.pi, 3 * math.pi / 2])


@given(start=poses, goal=poses, c0=st.floats(1e-3, 50), c5=st.floats(1e-3, 50))
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_hermite_random_data_valid_or_nopath(start, goal, c0, c5):
    try:
        p = hermite(start, goal, c0, c5)
    except NoPathError:
        return
    assert math.isfinite(p.length) and p.length > 0
    pts = p.pose(p.grid(50))
    assert np.all(np.isfinite(pts))
    assert np.all(np.isfinite(p.curvature(p.grid(50))))
    assert math.isfinite(p.max_curvature)
    assert np.all(np.isfinite(p.offset(1.0, p.grid(20))))
    assert np.allclose(pts[-1, :2], goal[:2], atol=1e-8 * (1 + abs(goal[0]) + abs(goal[1])))


@given(x=st.floats(-20, 20), y=st.floats(-20, 20), h0=special_headings, h1=special_headings,
       dist=st.sampled_from([1e-9, 1e-6, 1.0, 1e6]), ang=special_headings,
       c0=st.sampled_from([1e-6, 0.25, 1.0, 8.0, 1e6]),
       c5=st.sampled_from([1e-6, 0.25, 1.0, 8.0, 1e6]))
@settings(max_examples=150, deadline=None)
def test_hermite_degenerate_data_valid_or_nopath(x, y, h0, h1, dist, ang, c0, c5):
    start = (x, y, h0)
    goal = (x + dist * math.cos(ang), y + dist * math.sin(ang), h1)
    try:
        p = hermite(start, goal, c0, c5)
    except NoPathError:
        return
    assert math.isfinite(p.length)
    for arr in (p.pose(p.grid(30)), p.curvature(p.grid(30)), p.offset(0.1, p.grid(5))):
        assert np.all(np.isfinite(arr))
    assert math.isfinite(p.max_curvature)


def test_coincident_positions_raise_nopath():
    with pytest.raises(NoPathError, match="coincide"):
        hermite((1.0, 2.0, 0.0), (1.0, 2.0, 1.0))
    with pytest.raises(NoPathError):
        flyable((1.0, 2.0, 0.0), (1.0, 2.0, 1.0), 1.0)


def test_opposite_collinear_headings():
    # heading reversal along the chord: the straight candidates all have a cusp
    p = hermite((0.0, 0.0, 0.0), (10.0, 0.0, math.pi))
    assert np.all(np.isfinite(p.pose(p.grid(100))))
    assert ang_diff(p.end[2], math.pi) <= 1e-9


# --------------------------------------------------------------------------- flyable


FLY_CASES = [
    ((0.0, 0.0, 0.0), (20.0, 10.0, math.pi / 2), 0.5),
    ((0.0, 0.0, 0.0), (30.0, 0.0, 0.0), 0.2),
    ((0.0, 0.0, 1.0), (25.0, -5.0, -2.0), 0.4),
    ((10.0, 10.0, math.pi), (-15.0, 20.0, 0.5), 0.3),
    ((0.0, 0.0, math.pi / 2), (30.0, 0.0, -math.pi / 2), 0.25),
]


@pytest.mark.parametrize("start,goal,kmax", FLY_CASES)
def test_flyable_respects_curvature_and_exceeds_dubins(start, goal, kmax):
    p = flyable(start, goal, kmax)
    t = np.linspace(0.0, 1.0, 100001)
    dense = np.max(np.abs(p.kappa_t(t)))
    assert dense <= kmax * (1 + 1e-9)
    assert p.is_flyable(Limits(kappa_max=kmax))
    L_dub = dubins_min(start, goal, 1.0 / kmax)
    assert p.length >= L_dub * (1 - 1e-12)
    # the thesis's observation: close to the Dubins length, not far above it
    assert p.length <= 1.5 * L_dub
    assert np.allclose(p.end[:2], goal[:2], atol=1e-9)


def _near_best_of_scan(n):
    start, goal, kmax = (0.0, 0.0, 0.5), (20.0, 8.0, 2.0), 0.4
    p = flyable(start, goal, kmax)
    best = math.inf
    for c0 in np.geomspace(ph.C_LO, 4.0, n):
        for c5 in np.geomspace(ph.C_LO, 4.0, n):
            q = hermite(start, goal, c0, c5)
            if q.max_curvature <= kmax:
                best = min(best, q.length)
    assert p.length <= best * (1 + 1e-3)


def test_flyable_is_near_the_best_of_a_scan():
    _near_best_of_scan(17)


@pytest.mark.slow
def test_flyable_is_near_the_best_of_a_dense_scan():
    _near_best_of_scan(61)


@given(h0=st.floats(-math.pi, math.pi), h1=st.floats(-math.pi, math.pi),
       dist=st.floats(0.5, 60.0), ang=st.floats(-math.pi, math.pi),
       kmax=st.sampled_from([0.1, 0.5, 1.0, 3.0]))
@settings(max_examples=30, deadline=None)
def test_flyable_random_data_flyable_or_nopath(h0, h1, dist, ang, kmax):
    start = (1.0, -2.0, h0)
    goal = (1.0 + dist * math.cos(ang), -2.0 + dist * math.sin(ang), h1)
    try:
        p = flyable(start, goal, kmax)
    except NoPathError:
        return
    t = np.linspace(0.0, 1.0, 20001)
    assert np.max(np.abs(p.kappa_t(t))) <= kmax * (1 + 1e-9)
    assert p.length >= dubins_min(start, goal, 1.0 / kmax) * (1 - 1e-12)
    assert np.all(np.isfinite(p.pose(p.grid(50))))


def test_flyable_straight_is_the_chord():
    p = flyable((0.0, 0.0, 0.0), (10.0, 0.0, 0.0), 1.0)
    assert p.length == pytest.approx(10.0, rel=1e-9)


def test_flyable_impossible_raises_with_the_range():
    # a U-turn within one turning radius: no PH path with tangents in range
    with pytest.raises(NoPathError, match=r"\[0.25, 4\]"):
        flyable((0.0, 0.0, 0.0), (0.0, 1.0, math.pi), 1.0)


def test_dubins_helper_sanity():
    # same position, opposite heading: CCC 7 pi / 3 r (curves.md)
    assert dubins_min((0, 0, 0), (0, 0, math.pi), 2.0) == pytest.approx(14 * math.pi / 3)
    assert dubins_min((0, 0, 0), (10, 0, 0), 1.0) == pytest.approx(10.0)
    # a quarter turn onto a line one radius over: L then S
    assert dubins_min((0, 0, 0), (1, 5, math.pi / 2), 1.0) == pytest.approx(math.pi / 2 + 4)


# --------------------------------------------------------------------------- family


def test_family_interface():
    lim = Limits(kappa_max=0.5)
    assert FAMILY.name == "ph" and FAMILY.dim == 2 and FAMILY.words == ()
    assert FAMILY.param_names == ("c0", "c5")
    b = FAMILY.param_bounds(lim)
    assert b == {"c0": (ph.C_LO, 4.0), "c5": (ph.C_LO, 4.0)}
    from unison.planners import get_family
    assert get_family("ph") is FAMILY
    p = FAMILY.build((0, 0, 0), (10, 3, 1.0), {"c0": 2.0, "c5": 0.5}, lim)
    q = hermite((0, 0, 0), (10, 3, 1.0), 2.0, 0.5)
    assert np.allclose(p.control_points, q.control_points)
    assert p.kind == "ph"
    s = FAMILY.shortest((0, 0, 0), (20, 10, 1.0), lim)
    assert s.is_flyable(lim)
    r = FAMILY.build((0, 0, 0), (20, 10, 1.0), s.params, lim)
    assert r.length == pytest.approx(s.length, rel=1e-12)


@pytest.mark.parametrize("start,goal,kmax", [FLY_CASES[i] for i in (0, 2, 3, 4)])
@pytest.mark.parametrize("factor", [1.02, 1.1, 1.3])
def test_lengthen_hits_the_target(start, goal, kmax, factor):
    lim = Limits(kappa_max=kmax)
    L0 = FAMILY.shortest(start, goal, lim).length
    target = factor * L0
    try:
        p = FAMILY.lengthen(start, goal, target, lim)
    except NoPathError as e:
        pytest.fail(f"lengthen to {factor} x shortest failed: {e}")
    assert abs(p.length - target) <= 1e-9 * target
    val = quad(lambda t: speed_indep(p, t), 0.0, 1.0, epsrel=1e-13)[0]
    assert abs(val - target) <= 1e-9 * target
    t = np.linspace(0.0, 1.0, 50001)
    assert np.max(np.abs(p.kappa_t(t))) <= kmax * (1 + 1e-9)
    # the parameters replay through build, as the env's action codec does
    q = FAMILY.build(start, goal, p.params, lim)
    assert abs(q.length - target) <= 1e-9 * target


def test_collinear_data_cannot_be_lengthened():
    # every Hermite solution with c0, c5 <= 4 is the straight chord (w real:
    # 120 - 15 (c0 + c5) + 10 sqrt(c0 c5) > 0) or has a cusp, so no longer path
    lim = Limits(kappa_max=0.2)
    with pytest.raises(NoPathError, match="reach"):
        FAMILY.lengthen((0.0, 0.0, 0.0), (30.0, 0.0, 0.0), 31.0, lim)


def test_lengthen_out_of_reach():
    lim = Limits(kappa_max=0.5)
    start, goal = (0.0, 0.0, 0.0), (20.0, 5.0, 0.5)
    L0 = FAMILY.shortest(start, goal, lim).length
    with pytest.raises(NoPathError, match="shorter"):
        FAMILY.lengthen(start, goal, 0.9 * L0, lim)
    with pytest.raises(NoPathError, match="reach"):
        FAMILY.lengthen(start, goal, 50 * L0, lim)
    assert FAMILY.lengthen(start, goal, L0, lim).length == pytest.approx(L0, rel=1e-9)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("call,name", [
    (lambda: hermite((0, 0), (1, 1, 0)), "start"),
    (lambda: hermite((0, 0, 0), "goal", 1, 1), "goal"),
    (lambda: hermite((0, 0, 0), (1, 1, 0), -1.0, 1.0), "c0"),
    (lambda: hermite((0, 0, 0), (1, 1, 0), 1.0, float("nan")), "c5"),
    (lambda: hermite((0, 0, 0), (1, 1, 0), 1e9, 1.0), "c0"),
    (lambda: hermite((0, 0, float("inf")), (1, 1, 0)), "heading"),
    (lambda: flyable((0, 0, 0), (1, 1, 0), 0.0), "kappa_max"),
    (lambda: flyable((0, 0, 0), (1, 1, 0), 1.0, c_lo=2.0, c_hi=1.0), "c_hi"),
    (lambda: flyable((0, 0, 0), (1, 1, 0), 1.0, grid=1), "grid"),
    (lambda: hermite((0, 0, 0), (1, 1, 0)).pose([float("nan")]), "s"),
    (lambda: hermite((0, 0, 0), (1, 1, 0)).offset(float("inf"), [0.0]), "d"),
    (lambda: hermite((0, 0, 0), (1, 1, 0)).speed([1.5]), "t"),
    (lambda: PHPath(0j, float("nan"), 1, 1), "w0"),
    (lambda: PHPath("x", 1, 1, 1), "p0"),
    (lambda: PHPath(0j, 1, 1, 1, heading0=1.0), "heading0"),
    (lambda: FAMILY.build((0, 0, 0), (1, 1, 0), [1, 2], Limits(1.0)), "params"),
    (lambda: FAMILY.lengthen((0, 0, 0), (9, 1, 0), -3.0, Limits(1.0)), "length"),
])
def test_bad_input_raises_valueerror_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_subnormal_angles_do_not_overflow():
    # cmath.phase raises OverflowError when atan2 underflows (a heading or chord
    # angle below ~1e-308); the env only catches ValueError and NoPathError
    p = hermite((0.0, 1.0, 5e-324), (1.0, 1.0, 0.0), 4.0, 1.0)
    assert p.length == pytest.approx(1.0) and p.pose([0.0])[0, 2] == 5e-324
    q = flyable((0.0, 1.0, 0.0), (5.0, 1.0 + 5e-324, 0.0), 1.0)
    assert q.length == pytest.approx(5.0)
    r = PHPath(0j, complex(2.0, 5e-324), 1.0 + 0j, 1.0 + 0j)
    assert math.isfinite(r.length)
