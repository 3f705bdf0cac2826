"""Dubins airplane: the helix primitive, the low/medium/high cases, the family.

Expected values: the worked example of curves.md, closed-form helix curvature and
torsion against finite-difference Frenet formulas, lengths against numerical
integration of sampled positions, and an independent 2D CSC length written here
from curves.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from unison.planners import Limits, NoPathError
from unison.planners import airplane as ap

G30 = math.radians(30.0)


# --------------------------------------------------------------------------- helpers


def tangent_of(pose) -> np.ndarray:
    h, c = pose[3], pose[4]
    return np.array([math.cos(c) * math.cos(h), math.cos(c) * math.sin(h), math.sin(c)])


def angle_between(a, b) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b)))


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def polyline_length(path, n: int = 20000) -> float:
    """Richardson-extrapolated polyline length of sampled positions."""
    def chord(m):
        p = path.positions(np.linspace(0.0, path.length, m + 1))
        return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    l1, l2 = chord(n // 2), chord(n)
    return l2 + (l2 - l1) / 3.0


def interior(path, n: int, h: float) -> np.ndarray:
    """Arc lengths at least 2.5 h away from every joint."""
    s = np.linspace(h, path.length - h, n)
    joints = np.array([0.0] + list(np.cumsum([p.length for p in path.parts])))
    return s[np.min(np.abs(s[:, None] - joints[None, :]), axis=1) > 2.5 * h]


def check_path(p, a, b, r, gamma, tol=1e-9):
    """Closure (position, horizontal heading), joints, length, curvature, climb."""
    s, e = p.start, p.end
    assert np.linalg.norm(s[:3] - np.array(a[:3])) <= tol
    assert np.linalg.norm(e[:3] - np.array(b[:3])) <= tol
    assert abs(wrap(s[3] - a[3])) <= tol and abs(wrap(e[3] - b[3])) <= tol
    for u, v in zip(p.parts[:-1], p.parts[1:]):
        pu, pv = u.pose(u.length)[0], v.pose(0.0)[0]
        assert np.linalg.norm(pu[:3] - pv[:3]) <= tol
        assert angle_between(tangent_of(pu), tangent_of(pv)) <= tol
    assert p.length == pytest.approx(polyline_length(p), rel=1e-8)
    assert np.max(p.curvature(p.grid(2001))) <= 1 / r * (1 + 1e-12)
    h = p.length / 4000
    ss = interior(p, 4000, h)
    if ss.size:
        d2 = p.positions(ss + h) - 2 * p.positions(ss) + p.positions(ss - h)
        assert np.max(np.linalg.norm(d2, axis=1) / h**2) <= (1 / r) * (1 + 1e-4)
        dz = (p.positions(ss + h)[:, 2] - p.positions(ss - h)[:, 2]) / (2 * h)
        assert np.max(np.abs(dz)) <= math.sin(gamma) + 1e-7
    assert p.max_climb <= gamma + 1e-12
    assert np.max(np.abs(p.pose(p.grid(2001))[:, 4])) <= gamma + 1e-12


def _m2p(a):
    r = math.fmod(a, 2 * math.pi)
    r = r + 2 * math.pi if r < 0 else r
    return 0.0 if r < 1e-12 or 2 * math.pi - r < 1e-12 else r


def csc_min(a, b, r):
    """Shortest horizontal CSC length (curves.md formula), poses (x, y, heading)."""
    best = math.inf
    for s0 in (1, -1):
        for s1 in (1, -1):
            c0 = np.array([a[0] - s0 * r * math.sin(a[2]), a[1] + s0 * r * math.cos(a[2])])
            c1 = np.array([b[0] - s1 * r * math.sin(b[2]), b[1] + s1 * r * math.cos(b[2])])
            D = float(np.linalg.norm(c1 - c0))
            k = (s1 - s0) * r
            if D * D < k * k:
                continue
            l = math.sqrt(D * D - k * k)
            th = math.atan2(*(c1 - c0)[::-1]) - math.atan2(k, l)
            best = min(best, r * _m2p(s0 * (th - a[2])) + l + r * _m2p(s1 * (b[2] - th)))
    return best


# --------------------------------------------------------------------------- helix


def test_helix_curvature_and_torsion_match_frenet_formulas():
    for turn in (1.0, -1.0):
        for climb in (0.0, 0.4, -0.7):
            hx = ap.Helix([1.0, 2.0, 3.0], 0.3, 2.0, turn, climb, 15.0)
            h = 1e-3
            s = np.linspace(0.5, 14.5, 15)
            P = [hx.positions(s + k * h) for k in (-2, -1, 0, 1, 2)]
            d1 = (P[3] - P[1]) / (2 * h)
            d2 = (P[3] - 2 * P[2] + P[1]) / h**2
            d3 = (P[4] - 2 * P[3] + 2 * P[1] - P[0]) / (2 * h**3)
            cr = np.cross(d1, d2)
            kappa = np.linalg.norm(cr, axis=1) / np.linalg.norm(d1, axis=1) ** 3
            tau = np.einsum("ij,ij->i", cr, d3) / np.linalg.norm(cr, axis=1) ** 2
            assert np.allclose(kappa, hx.curvature(s), atol=1e-6)
            assert np.allclose(tau, hx.torsion(s), atol=1e-4)
            assert np.allclose(np.linalg.norm(d1, axis=1), 1.0, atol=1e-6)  # unit speed
            assert hx.max_climb == pytest.approx(abs(climb))
            assert np.allclose(hx.curvature(s), math.cos(climb) ** 2 / 2.0, rtol=1e-15)


def test_helix_left_turn_is_counter_clockwise_and_rises():
    hx = ap.Helix([0.0, 0.0, 0.0], 0.0, 1.0, 1.0, 0.5, 2 * math.pi / math.cos(0.5))
    e = hx.end
    assert np.allclose(e[:2], [0.0, 0.0], atol=1e-12)  # one full turn
    assert e[2] == pytest.approx(2 * math.pi * math.tan(0.5))
    assert hx.pose(0.1)[0, 1] > 0.0  # left of the x axis


@pytest.mark.parametrize("make, name", [
    (lambda: ap.Helix([0, 0, 0], 0.0, 1.0, 0.5, 0.1, 1.0), "turn"),
    (lambda: ap.Helix([0, 0, 0], 0.0, -1.0, 1.0, 0.1, 1.0), "radius"),
    (lambda: ap.Helix([0, 0, 0], 0.0, 1.0, 1.0, 2.0, 1.0), "climb"),
    (lambda: ap.Helix([0, 0, 0], 0.0, 1.0, 1.0, 0.1, -1.0), "length"),
    (lambda: ap.Helix([0, 0], 0.0, 1.0, 1.0, 0.1, 1.0), "point"),
    (lambda: ap.shortest((0, 0, 0, 0), (9, 0, 1, 0), 0.0), "radius"),
    (lambda: ap.shortest((0, 0, 0, 0), (9, 0, 1, 0), 1.0, 1.7), "max_climb"),
    (lambda: ap.shortest((0, 0, 0, 0), (9, 0, 1, 0), 1.0, -0.1), "max_climb"),
    (lambda: ap.shortest((0, 0), (9, 0, 1, 0), 1.0), "start"),
    (lambda: ap.shortest((0, 0, 0, 0), (9, 0, math.inf, 0), 1.0), "goal"),
    (lambda: ap.shortest((0, 0, 0, 0), (9, 0, 1, 0), 1.0, words=("LQL",)), "words"),
    (lambda: ap.path((0, 0, 0, 0), (9, 0, 1, 0), "SSS", 1.0), "word"),
    (lambda: ap.FAMILY.build((0, 0, 0, 0), (9, 0, 1, 0), {"radius": 1.0}, Limits(1.0)),
     "params"),
    (lambda: ap.FAMILY.build((0, 0, 0, 0), (9, 0, 1, 0), {"word": "LSL", "radius": 0.2},
                             Limits(1.0)), "radius"),
    (lambda: ap.FAMILY.lengthen((0, 0, 0, 0), (9, 0, 1, 0), 0.0, Limits(1.0)), "length"),
])
def test_bad_input_names_the_argument(make, name):
    with pytest.raises(ValueError, match=name):
        make()


# --------------------------------------------------------------------------- cases


EX_A, EX_L2D = (0.0, 0.0, 0.0, 0.0, 0.0), 11.419654


@pytest.mark.parametrize("dz, length, case", [
    (0.0, 11.419654, "low"), (5.0, 12.466295, "low"), (8.0, 16.0, "medium"),
    (20.0, 40.0, "high"), (-8.0, 16.0, "medium"), (-20.0, 40.0, "high"),
])
def test_worked_examples(dz, length, case):
    b = (10.0, 5.0, dz, math.pi / 2, 0.0)
    p = ap.shortest(EX_A, b, 1.0, G30)
    assert p.length == pytest.approx(length, abs=5e-7)
    assert p.params["case"] == case
    check_path(p, EX_A, b, 1.0, G30)
    l2d = csc_min((0, 0, 0), (10, 5, math.pi / 2), 1.0)
    assert l2d == pytest.approx(EX_L2D, abs=5e-7)
    if case == "low":
        assert p.length == pytest.approx(math.hypot(l2d, dz), rel=1e-13)
    else:
        assert p.length == pytest.approx(abs(dz) / math.sin(G30), rel=1e-12)
        assert p.max_climb == pytest.approx(G30, rel=1e-15)


def test_case_boundaries_follow_the_horizontal_length():
    """low iff |dz| <= L2D tan g; high iff |dz| >= (L2D + 2 pi r) tan g."""
    a2, b2 = (0, 0, 0), (10, 5, math.pi / 2)
    l2d = csc_min(a2, b2, 1.0)
    for dz in np.linspace(0.0, 25.0, 26):
        p = ap.shortest(EX_A, (10, 5, dz, math.pi / 2), 1.0, G30, words=("LSL", "RSR",
                                                                         "LSR", "RSL"))
        t = math.tan(G30)
        want = ("low" if dz <= l2d * t else "medium" if dz < (l2d + 2 * math.pi) * t
                else "high")
        assert p.params["case"] == want
        assert p.length == pytest.approx(max(math.hypot(l2d, dz), dz / math.sin(G30)),
                                         rel=1e-12)


def test_random_pairs_all_cases():
    rng = np.random.default_rng(4)
    seen = set()
    for _ in range(15):
        a = (*rng.uniform(-20, 20, 3), rng.uniform(-math.pi, math.pi), rng.uniform(-0.5, 0.5))
        b = (*rng.uniform(-20, 20, 2), a[2] + rng.choice([1, -1]) * rng.uniform(0, 60),
             rng.uniform(-math.pi, math.pi), rng.uniform(-0.5, 0.5))
        r, g = rng.uniform(1.0, 4.0), rng.uniform(0.2, 0.6)
        p = ap.shortest(a, b, r, g, words=("LSL", "RSR", "LSR", "RSL"))
        seen.add(p.params["case"])
        check_path(p, a, b, r, g)
        l2d = csc_min((a[0], a[1], a[3]), (b[0], b[1], b[3]), r)
        dz = b[2] - a[2]
        assert p.length == pytest.approx(max(math.hypot(l2d, dz), abs(dz) / math.sin(g)),
                                         rel=1e-11)
    assert seen == {"low", "medium", "high"}


@pytest.mark.parametrize("a, b", [
    ((0, 0, 0, 0), (0, 0, 0, 0)),             # coincident
    ((0, 0, 0, 0), (0, 0, 10, 0)),            # straight above: pure helix climb
    ((0, 0, 0, 0), (30, 0, 0.5, 0)),          # straight ahead, slight climb
    ((0, 0, 0, 0), (30, 0, 12, 0)),           # straight ahead, medium: turns needed
    ((0, 0, 0, 0), (0, 0, -3, math.pi)),      # turn back in place, descending
    ((0, 0, 0, 0), (0, 0, -30, math.pi)),     # the same, high altitude
    ((0, 0, 0, 0, 1.4), (5, 5, 100, 2.0, -1.4)),  # end climbs ignored
])
def test_degenerate_pairs(a, b):
    p = ap.shortest(a, b, 2.0, G30, words=("LSL", "RSR", "LSR", "RSL"))
    check_path(p, a, b, 2.0, G30)
    l2d = csc_min((a[0], a[1], a[3]), (b[0], b[1], b[3]), 2.0)
    dz = b[2] - a[2]
    assert p.length == pytest.approx(max(math.hypot(l2d, dz), abs(dz) / math.sin(G30)),
                                     rel=1e-11, abs=1e-12)


_c = st.floats(-40, 40, allow_nan=False)
_h = st.floats(-4, 4, allow_nan=False)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=st.tuples(_c, _c, _c, _h), b=st.tuples(_c, _c, st.floats(-200, 200), _h),
       same_xy=st.booleans(), r=st.floats(0.3, 10), g=st.floats(0.05, 1.4))
def test_property_valid_path_or_no_path(a, b, same_xy, r, g):
    if same_xy:
        b = (a[0], a[1], *b[2:])
    try:
        p = ap.shortest(a, b, r, g)
    except NoPathError:
        return
    assert math.isfinite(p.length)
    assert np.all(np.isfinite(p.pose(p.grid(64))))
    assert np.linalg.norm(p.end[:3] - np.array(b[:3])) <= 1e-8 * max(1.0, p.length)
    assert abs(wrap(p.end[3] - b[3])) <= 1e-8
    assert p.max_curvature <= 1 / r * (1 + 1e-12)
    assert p.max_climb <= g + 1e-12


# --------------------------------------------------------------------------- family


def test_loop_fallback_where_no_exact_medium_path_is_found():
    """A close pair whose every extension jumps past |dz| / tan g: a flyable, longer
    path that climbs below the limit."""
    a = (12.25908881479452, 50.11473867168619, 0.0, -2.819426745196422)
    b = (0.517497793409869, 53.50760315330611, 12.2122, -3.003811023345718)
    p = ap.shortest(a, b, 5.0, G30)
    assert p.params["pre_turn"] == "loop" and p.params["case"] == "medium"
    check_path(p, a, b, 5.0, G30)
    assert p.length > 12.2122 / math.sin(G30)
    l2d = csc_min((a[0], a[1], a[3]), (b[0], b[1], b[3]), 5.0)
    assert p.length == pytest.approx(math.hypot(l2d + 2 * math.pi * 5.0, 12.2122), rel=1e-12)


def test_ccc_words_when_allowed():
    """Same position, opposite heading: the horizontal RLR/LRL is 7 pi/3 r (curves.md)."""
    b = (0, 0, 1.0, math.pi)
    p = ap.shortest((0, 0, 0, 0), b, 2.0, G30)
    assert p.params["word"] in ("RLR", "LRL") and p.params["case"] == "low"
    assert p.length == pytest.approx(math.hypot(7 * math.pi / 3 * 2.0, 1.0), rel=1e-12)
    check_path(p, (0, 0, 0, 0), b, 2.0, G30)


def test_family_defaults_and_shortest():
    fam = ap.FAMILY
    assert fam.name == "airplane" and fam.dim == 3 and fam.param_names == ("radius",)
    assert set(fam.words) == {"LSL", "RSR", "LSR", "RSL"}
    lim = Limits(kappa_max=1.0)  # climb_max None: 30 deg by default
    assert ap.DEFAULT_MAX_CLIMB == pytest.approx(G30)
    p = fam.shortest(EX_A, (10, 5, 20, math.pi / 2), lim)
    assert p.length == pytest.approx(40.0, rel=1e-12)
    assert p.max_climb == pytest.approx(G30)
    lim2 = Limits(kappa_max=1.0, climb_max=0.4)
    q = fam.build(EX_A, (10, 5, 3, math.pi / 2), {"word": "RSL", "radius": 1.5}, lim2)
    check_path(q, EX_A, (10, 5, 3, math.pi / 2), 1.5, 0.4)


@pytest.mark.parametrize("b, factor", [
    ((25, 10, 4, 1.0), 1.1),          # low altitude: radius lengthening
    ((25, 10, 4, 1.0), 1.3),          # beyond what the radius reaches
    ((25, 10, 30, 1.0), 1.2),         # already at the climb limit
    ((30, 0, 0, 0), 1.5),             # straight ahead: the radius cannot help
    ((-5, 20, -12, 3.0), 2.0),
])
def test_family_lengthen_hits_the_target_or_says_it_cannot_express_it(b, factor):
    # The family's lengthened paths must be rebuilt by build(word, radius) (the env's
    # actions): a length only an inserted turn or extra loops reach is refused.
    lim = Limits(kappa_max=0.5, climb_max=0.5)
    a = (0, 0, 0, 0)
    target = factor * ap.FAMILY.shortest(a, b, lim).length
    try:
        p = ap.FAMILY.lengthen(a, b, target, lim)
    except NoPathError as e:
        assert "cannot express" in str(e) or "reaches" in str(e) or "found" in str(e)
        return
    assert abs(p.length - target) <= 1e-9 * target
    check_path(p, a, b, 2.0, 0.5)
    again = ap.FAMILY.build(a, b, {"word": p.params["word"], "radius": p.params["radius"]}, lim)
    assert abs(again.length - p.length) <= 1e-9 * target


def test_family_lengthen_reaches_low_altitude_targets_by_radius():
    lim = Limits(kappa_max=0.5, climb_max=0.5)
    a, b = (0, 0, 0, 0), (20, 15, 4, 2.5)
    target = 1.3 * ap.FAMILY.shortest(a, b, lim).length
    p = ap.FAMILY.lengthen(a, b, target, lim)
    assert abs(p.length - target) <= 1e-9 * target and p.params["radius"] > lim.r_min


@pytest.mark.parametrize("b", [(30, 0, 0, 0), (30, 0, 10, 0), (25, 10, 4, 1.0)])
def test_family_lengthen_beyond_the_radius_range_is_refused(b):
    lim = Limits(kappa_max=0.5, climb_max=0.5, radius_max=2.5)
    with pytest.raises(NoPathError):
        ap.FAMILY.lengthen((0, 0, 0, 0), b, 90.0, lim)


def test_family_lengthen_refuses_what_cannot_climb():
    lim = Limits(kappa_max=0.5, climb_max=0.5)
    a, b = (0, 0, 0, 0), (25, 10, 30, 1.0)
    with pytest.raises(NoPathError, match="climb"):
        ap.FAMILY.lengthen(a, b, 0.9 * 30 / math.sin(0.5), lim)
