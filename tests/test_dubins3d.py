"""3D Dubins (thesis ch. 3): primitives, the initial-arc construction, the family.

Expected values come from closed forms, numerical differentiation/integration of
sampled positions, or an independent 2D Dubins computation written here from the
formulas of curves.md (not from planners/dubins.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from unison.planners import Limits, NoPathError
from unison.planners import dubins3d as d3

R = 5.0


# --------------------------------------------------------------------------- helpers


def tangent_of(pose) -> np.ndarray:
    h, c = pose[3], pose[4]
    return np.array([math.cos(c) * math.cos(h), math.cos(c) * math.sin(h), math.sin(c)])


def tangent_of_pose_tuple(p) -> np.ndarray:
    c = p[4] if len(p) > 4 else 0.0
    return tangent_of((0, 0, 0, p[3], c))


def angle_between(a, b) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b)))


def polyline_length(path, n: int = 20000) -> float:
    """Richardson-extrapolated polyline length of sampled positions (error O(h^4))."""
    def chord(m):
        p = path.positions(np.linspace(0.0, path.length, m + 1))
        return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    l1, l2 = chord(n // 2), chord(n)
    return l2 + (l2 - l1) / 3.0


def fd_curvature(path, n: int = 4001) -> np.ndarray:
    """|r''| by central differences on the positions, away from the joints."""
    h = path.length / (n - 1)
    s = np.linspace(h, path.length - h, n - 2)
    joints = np.array([0.0] + list(np.cumsum([p.length for p in path.parts])))
    keep = np.min(np.abs(s[:, None] - joints[None, :]), axis=1) > 2.5 * h
    s = s[keep]
    rp, r0, rm = path.positions(s + h), path.positions(s), path.positions(s - h)
    return np.linalg.norm(rp - 2 * r0 + rm, axis=1) / h**2


def check_joints(path, tol_pos=1e-9, tol_ang=1e-9):
    for a, b in zip(path.parts[:-1], path.parts[1:]):
        pa, pb = a.pose(a.length)[0], b.pose(0.0)[0]
        assert np.linalg.norm(pa[:3] - pb[:3]) <= tol_pos
        assert angle_between(tangent_of(pa), tangent_of(pb)) <= tol_ang


def check_closure(path, start, goal, tol=1e-9):
    s, e = path.start, path.end
    assert np.linalg.norm(s[:3] - np.array(start[:3])) <= tol
    assert np.linalg.norm(e[:3] - np.array(goal[:3])) <= tol
    assert angle_between(tangent_of(s), tangent_of_pose_tuple(start)) <= tol
    assert angle_between(tangent_of(e), tangent_of_pose_tuple(goal)) <= tol


# Independent 2D Dubins (curves.md): CSC from the circle geometry, CCC from the
# two middle circles tangent to both end circles (the min over both is the optimum).

def _m2p(a):
    r = math.fmod(a, 2 * math.pi)
    r = r + 2 * math.pi if r < 0 else r
    return 0.0 if r < 1e-12 or 2 * math.pi - r < 1e-12 else r


def csc_2d(a, b, word, r):
    s0, s1 = (1 if word[0] == "L" else -1), (1 if word[2] == "L" else -1)
    c0 = np.array([a[0] - s0 * r * math.sin(a[2]), a[1] + s0 * r * math.cos(a[2])])
    c1 = np.array([b[0] - s1 * r * math.sin(b[2]), b[1] + s1 * r * math.cos(b[2])])
    D = float(np.linalg.norm(c1 - c0))
    k = (s1 - s0) * r
    if D * D < k * k:
        return math.inf
    l = math.sqrt(D * D - k * k)
    th = math.atan2(*(c1 - c0)[::-1]) - math.atan2(k, l)
    return r * _m2p(s0 * (th - a[2])) + l + r * _m2p(s1 * (b[2] - th))


def ccc_2d(a, b, word, r):
    s = 1 if word[0] == "L" else -1
    c0 = np.array([a[0] - s * r * math.sin(a[2]), a[1] + s * r * math.cos(a[2])])
    c1 = np.array([b[0] - s * r * math.sin(b[2]), b[1] + s * r * math.cos(b[2])])
    D = float(np.linalg.norm(c1 - c0))
    if D > 4 * r or D < 1e-12:  # no middle circle (coincident centres: measure zero)
        return math.inf
    mid = 0.5 * (c0 + c1)
    u = (c1 - c0) / D
    hgt = math.sqrt(4 * r * r - D * D / 4)
    best = math.inf
    for side in (1, -1):
        cm = mid + side * hgt * np.array([-u[1], u[0]])
        q1, q2 = 0.5 * (c0 + cm), 0.5 * (cm + c1)
        h1 = math.atan2(*(q1 - c0)[::-1]) + s * math.pi / 2
        h2 = math.atan2(*(q2 - cm)[::-1]) - s * math.pi / 2
        L = r * (_m2p(s * (h1 - a[2])) + _m2p(-s * (h2 - h1)) + _m2p(s * (b[2] - h2)))
        best = min(best, L)
    return best


def dubins_2d_min(a, b, r, words=("LSL", "RSR", "LSR", "RSL", "LRL", "RLR")):
    return min(csc_2d(a, b, w, r) if w[1] == "S" else ccc_2d(a, b, w, r) for w in words)


def random_pair(rng, box=30.0, climb=0.5):
    a = (*rng.uniform(-box, box, 3), rng.uniform(-math.pi, math.pi), rng.uniform(-climb, climb))
    b = (*rng.uniform(-box, box, 3), rng.uniform(-math.pi, math.pi), rng.uniform(-climb, climb))
    return a, b


# --------------------------------------------------------------------------- primitives


def test_arc3d_lies_on_its_circle_and_matches_derivatives():
    k = np.array([1.0, 2.0, 2.0]) / 3.0
    c = np.array([1.0, -2.0, 3.0])
    u = np.cross(k, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    arc = d3.Arc3D(c, 2.5, k, 4.0, c + 2.5 * u)
    s = np.linspace(0.0, arc.length, 501)
    p = arc.positions(s)
    assert np.allclose(np.linalg.norm(p - c, axis=1), 2.5, atol=1e-12)
    assert np.allclose((p - c) @ k, 0.0, atol=1e-12)
    # Tangent of the pose equals the numerical derivative of the positions.
    h = 1e-6
    ss = s[1:-1]
    fd = (arc.positions(ss + h) - arc.positions(ss - h)) / (2 * h)
    tg = np.array([tangent_of(q) for q in arc.pose(ss)])
    assert np.max(np.abs(fd - tg)) < 1e-8
    # Rotation is counter-clockwise about the axis: (p - c) x t is along +k.
    assert np.all(np.cross(p[1:-1] - c, tg) @ k > 0)
    assert arc.length == pytest.approx(2.5 * 4.0, rel=1e-15)
    assert polyline_length(arc) == pytest.approx(10.0, rel=1e-10)
    assert np.allclose(arc.curvature(s), 1 / 2.5) and np.all(arc.torsion(s) == 0)


def test_arc3d_max_climb_closed_form_vs_dense_sampling():
    rng = np.random.default_rng(3)
    for _ in range(50):
        k = rng.normal(size=3)
        t = rng.normal(size=3)
        arc = d3.Arc3D.from_pose(rng.normal(size=3), t, 1.7, k, rng.uniform(0, 2 * math.pi))
        dense = np.max(np.abs(arc.pose(arc.grid(20001))[:, 4]))
        assert arc.max_climb == pytest.approx(dense, abs=1e-7)
        assert arc.max_climb >= dense - 1e-12


def test_line3d_pose():
    ln = d3.Line3D([1.0, 2.0, 3.0], [0.0, 3.0, 4.0], 10.0)
    e = ln.end
    assert np.allclose(e[:3], [1.0, 8.0, 11.0], atol=1e-14)
    assert e[3] == pytest.approx(math.pi / 2) and e[4] == pytest.approx(math.asin(0.8))
    assert ln.max_climb == pytest.approx(math.asin(0.8))


@pytest.mark.parametrize("make, name", [
    (lambda: d3.Arc3D([0, 0, 0], -1.0, [0, 0, 1], 1.0, [1, 0, 0]), "radius"),
    (lambda: d3.Arc3D([0, 0, 0], 1.0, [0, 0, 0], 1.0, [1, 0, 0]), "axis"),
    (lambda: d3.Arc3D([0, 0, 0], 1.0, [0, 0, 1], -1.0, [1, 0, 0]), "angle"),
    (lambda: d3.Arc3D([0, 0, 0], 1.0, [0, 0, 1], 1.0, [2, 0, 0]), "start"),
    (lambda: d3.Arc3D([0, 0, math.nan], 1.0, [0, 0, 1], 1.0, [1, 0, 0]), "centre"),
    (lambda: d3.Line3D([0, 0, 0], [0, 0, 0], 1.0), "direction"),
    (lambda: d3.Line3D([0, 0, 0], [1, 0, 0], -1.0), "length"),
    (lambda: d3.shortest((0, 0, 0, 0, 0), (9, 0, 0, 0, 0), -2.0), "radius"),
    (lambda: d3.shortest((0, 0, 0), (9, 0, 0, 0, 0), 2.0), "start"),
    (lambda: d3.shortest((0, 0, 0, 0, 0), (9, 0, 0, 0, 2.0), 2.0), "climb"),
    (lambda: d3.path((0, 0, 0, 0, 0), (9, 0, 0, 0, 0), "LXL", 2.0), "word"),
    (lambda: d3.path((0, 0, 0, 0, 0), (9, 0, 0, 0, 0), "LSL"), "radius"),
    (lambda: d3.path((0, 0, 0, 0, 0), (9, 0, 0, 0, 0), "LSL", radii=(1.0,)), "radii"),
    (lambda: d3.FAMILY.build((0, 0, 0, 0, 0), (9, 0, 0, 0, 0), {}, Limits(1.0)), "params"),
    (lambda: d3.FAMILY.build((0, 0, 0, 0, 0), (9, 0, 0, 0, 0),
                             {"word": "LSL", "radius": 0.5}, Limits(1.0)), "radius"),
    (lambda: d3.FAMILY.lengthen((0, 0, 0, 0, 0), (9, 0, 0, 0, 0), -3.0, Limits(1.0)),
     "length"),
])
def test_bad_input_names_the_argument(make, name):
    with pytest.raises(ValueError, match=name):
        make()


# --------------------------------------------------------------------------- construction


def test_random_pairs_close_smoothly_with_exact_length_and_bounded_curvature():
    rng = np.random.default_rng(11)
    for _ in range(12):
        a, b = random_pair(rng)
        p = d3.shortest(a, b, R)
        check_closure(p, a, b)
        check_joints(p)
        assert p.length == pytest.approx(polyline_length(p), rel=1e-8)
        assert np.max(p.curvature(p.grid(2001))) <= 1 / R + 1e-12
        assert np.max(fd_curvature(p)) <= (1 / R) * (1 + 1e-4)
        assert np.all(p.torsion(p.grid(101)) == 0.0)
        # Thesis eq. 3.5.1: initial arc + 2D manoeuvre.
        assert p.length == pytest.approx(R * p.params["initial_angle"] + p.params["length_2d"],
                                         rel=1e-12)
        assert p.params["max_climb"] == pytest.approx(
            np.max(np.abs(p.pose(p.grid(20001))[:, 4])), abs=1e-6)


def test_initial_arc_ends_coplanar_with_goal_tangent():
    """det[p(a) - pf, t(a), tf] = 0 (the coplanarity condition), for every branch."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        a, b = random_pair(rng)
        for w in d3.CSC_WORDS:
            try:
                p = d3.path(a, b, w, R)
            except NoPathError:
                continue
            q = p.pose(R * p.params["initial_angle"])[0]
            m = np.array([q[:3] - np.array(b[:3]), tangent_of(q), tangent_of_pose_tuple(b)])
            assert abs(np.linalg.det(m)) <= 1e-9 * max(1.0, np.linalg.norm(q[:3] - b[:3]))


def test_planar_input_reduces_to_2d_dubins():
    rng = np.random.default_rng(7)
    for _ in range(40):
        z = rng.uniform(-10, 10)
        a = (*rng.uniform(-20, 20, 2), z, rng.uniform(-math.pi, math.pi), 0.0)
        b = (*rng.uniform(-20, 20, 2), z, rng.uniform(-math.pi, math.pi), 0.0)
        a2, b2 = (a[0], a[1], a[3]), (b[0], b[1], b[3])
        p = d3.shortest(a, b, R)
        assert p.params["initial_angle"] == 0.0
        assert p.length == pytest.approx(dubins_2d_min(a2, b2, R), rel=1e-12, abs=1e-12)
        assert np.allclose(p.pose(p.grid(50))[:, 2], z, atol=1e-12)
        for w in d3.CSC_WORDS:
            expect = csc_2d(a2, b2, w, R)
            if math.isinf(expect):
                with pytest.raises(NoPathError):
                    d3.path(a, b, w, R)
            else:
                assert d3.path(a, b, w, R).length == pytest.approx(expect, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("b2", [(-10.0, 0.0, 0.0), (10.0, 0.0, math.pi), (0.0, 0.0, math.pi),
                                (-10.0, 0.0, math.pi), (3.0, 0.0, 0.0)])
def test_planar_collinear_pairs_stay_level(b2):
    """Start, goal and both tangents on one line: the level plane, not a vertical loop."""
    a = (0.0, 0.0, 5.0, 0.0, 0.0)
    b = (b2[0], b2[1], 5.0, b2[2], 0.0)
    p = d3.shortest(a, b, 2.0)
    assert p.length == pytest.approx(dubins_2d_min((0.0, 0.0, 0.0), b2, 2.0), rel=1e-12)
    assert np.allclose(p.pose(p.grid(200))[:, 2], 5.0, atol=1e-12)
    check_closure(p, a, b)


def test_planar_words_keep_their_horizontal_sense():
    # LSL on the level turns left (counter-clockwise seen from above) first.
    p = d3.path((0, 0, 0, 0, 0), (0, 30, 0, math.pi, 0), "LSL", R)
    q = p.pose(np.array([0.0, 1.0]))
    assert q[1, 3] > q[0, 3] and q[1, 1] > 0


def test_tilted_plane_reduces_to_2d_in_that_plane():
    """A coplanar pair in a tilted plane: no initial arc, the 2D length in the plane."""
    ang = 0.4
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.array([0.0, math.cos(ang), math.sin(ang)])

    def lift(x, y, h):
        p = x * e1 + y * e2
        t = math.cos(h) * e1 + math.sin(h) * e2
        return (*p, math.atan2(t[1], t[0]), math.asin(t[2]))

    a2, b2 = (0.0, 0.0, 0.3), (25.0, 12.0, 2.0)
    p = d3.shortest(lift(*a2), lift(*b2), R)
    assert p.params["initial_angle"] == 0.0
    assert p.length == pytest.approx(dubins_2d_min(a2, b2, R), rel=1e-10)


@pytest.mark.parametrize("a, b", [
    ((0, 0, 0, 0, 0), (0, 0, 0, 0, 0)),                      # coincident
    ((0, 0, 0, 0, 0), (0, 0, 0, math.pi, 0)),                # turn back in place
    ((0, 0, 0, 0, 0), (40, 0, 0, 0, 0)),                     # straight ahead
    ((0, 0, 0, 0, 0.3), (10, 0, 10 * math.tan(0.3), 0, 0.3)),  # straight, climbing
    ((0, 0, 0, 0, 1.4), (0, 0, 30, 0, -1.4)),                # near-vertical, above
    ((0, 0, 0, 0, 0), (0, 0, 20, 0, 0)),                     # straight above, level
    ((0, 0, 0, 1.0, 0.2), (1e-13, 0, 0, 1.0, 0.2)),          # a hair apart
])
def test_degenerate_pairs(a, b):
    p = d3.shortest(a, b, R)
    assert math.isfinite(p.length)
    check_closure(p, a, b, tol=1e-8)
    check_joints(p, tol_ang=1e-8)
    assert p.length + 1e-9 >= math.dist(a[:3], b[:3])


def test_straight_ahead_is_a_line():
    p = d3.shortest((0, 0, 0, 0.0, 0.3), (10 * math.cos(0.3), 0, 10 * math.sin(0.3), 0, 0.3), R)
    assert p.length == pytest.approx(10.0, rel=1e-12)


def test_branches_are_alternatives_of_one_word():
    rng = np.random.default_rng(2)
    a, b = random_pair(rng)
    best = d3.path(a, b, "LSL", R)
    lengths = []
    for key in [(1, 0), (1, 1), (-1, 0), (-1, 1)]:
        try:
            q = d3.path(a, b, "LSL", R, branch=key)
        except NoPathError:
            continue
        check_closure(q, a, b)
        lengths.append(q.length)
    assert best.length == pytest.approx(min(lengths), rel=1e-15)


def test_distinct_radii_use_the_first_for_the_initial_arc():
    a, b = (0, 0, 0, 0, 0.2), (30, 20, 8, 1.0, -0.1)
    p = d3.path(a, b, "LSR", radii=(4.0, 7.0))
    check_closure(p, a, b)
    check_joints(p)
    assert p.parts[0].radius == pytest.approx(4.0)
    assert p.max_curvature == pytest.approx(1 / 4.0)


_coord = st.floats(-50, 50, allow_nan=False)
_head = st.floats(-4, 4, allow_nan=False)
_climb = st.sampled_from([0.0, 0.5, -0.5, 1.5, -1.5]) | st.floats(-1.55, 1.55)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=st.tuples(_coord, _coord, _coord, _head, _climb),
       b=st.tuples(_coord, _coord, _coord, _head, _climb),
       same_pos=st.booleans(), r=st.floats(0.5, 20))
def test_property_valid_path_or_no_path(a, b, same_pos, r):
    if same_pos:
        b = (*a[:3], *b[3:])
    try:
        p = d3.shortest(a, b, r)
    except NoPathError:
        return
    assert math.isfinite(p.length) and p.length >= 0
    poses = p.pose(p.grid(64))
    assert np.all(np.isfinite(poses))
    check_closure(p, a, b, tol=1e-8)
    assert p.max_curvature <= 1 / r * (1 + 1e-12)


# --------------------------------------------------------------------------- family


def test_family_interface_and_shortest():
    lim = Limits(kappa_max=1 / R)
    fam = d3.FAMILY
    assert fam.name == "dubins3d" and fam.dim == 3 and fam.param_names == ("radius",)
    assert set(fam.words) == {"LSL", "RSR", "LSR", "RSL"}
    assert fam.param_bounds(lim) == {"radius": (R, lim.radius_max)}
    a, b = (0, 0, 0, 0, 0), (30, 10, 12, 1.0, 0.2)
    sh = fam.shortest(a, b, lim)
    built = [fam.build(a, b, {"word": w, "radius": R}, lim) for w in fam.words]
    assert sh.length == pytest.approx(min(p.length for p in built), rel=1e-14)
    assert sh.is_flyable(lim)


def test_family_lengthen_hits_the_target():
    lim = Limits(kappa_max=1 / R, radius_max=8 * R)
    rng = np.random.default_rng(21)
    done = 0
    for _ in range(6):
        a, b = random_pair(rng)
        target = 1.4 * d3.FAMILY.shortest(a, b, lim).length
        try:
            p = d3.FAMILY.lengthen(a, b, target, lim)
        except NoPathError:
            continue
        done += 1
        assert abs(p.length - target) <= 1e-9 * target
        check_closure(p, a, b)
        assert p.is_flyable(lim)
        assert R * (1 - 1e-12) <= p.params["radius"] <= lim.radius_max * (1 + 1e-12)
    assert done >= 4


def test_family_lengthen_refuses_below_the_chord():
    lim = Limits(kappa_max=1 / R)
    a, b = (0, 0, 0, 0, 0), (30, 10, 12, 1.0, 0.2)
    with pytest.raises(NoPathError):
        d3.FAMILY.lengthen(a, b, 0.5 * math.dist(a[:3], b[:3]), lim)
