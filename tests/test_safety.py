"""Safety tests against closed forms, hand-computed cases and independent searches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import Arc, Line, line_between
from scipy.optimize import minimize, minimize_scalar
from unison.planners import safety as S
from unison.planners.scenario import Box, Circle, Cylinder, Rect

# --------------------------------------------------------------------------- references


def seg_seg_distance(p, u, La, q, w, Lb):
    """Closed-form min of |p + u s - q - w t| over [0, La] x [0, Lb] (unit u, w):
    the interior critical point of the quadratic, else the best of the four edges,
    each a clamped 1-D quadratic."""
    r = p - q
    c = float(u @ w)
    best = math.inf
    det = 1.0 - c * c
    if det > 1e-14:
        s = (-(r @ u) + c * (r @ w)) / det
        t = ((r @ w) - c * (r @ u)) / det
        if 0 <= s <= La and 0 <= t <= Lb:
            best = float(np.linalg.norm(r + u * s - w * t))
    for t in (0.0, Lb):  # edges t fixed: s = clamp(-(r - w t).u)
        s = min(max(-float((r - w * t) @ u), 0.0), La)
        best = min(best, float(np.linalg.norm(r + u * s - w * t)))
    for s in (0.0, La):
        t = min(max(float((r + u * s) @ w), 0.0), Lb)
        best = min(best, float(np.linalg.norm(r + u * s - w * t)))
    return best


def point_seg_distance(x, q, w, L, t0):
    """min over t in [t0, L] of |x - (q + w t)|."""
    t = min(max(float((x - q) @ w), t0), L)
    return float(np.linalg.norm(x - q - w * t))


def equal_time_min_lines(p, u, La, q, w, Lb):
    """Relative motion of two constant-velocity points (unit speeds), the shorter
    one parked at its end: closed form on [0, min L], then point to segment."""
    r, dv = p - q, u - w
    Lm = min(La, Lb)
    nn = float(dv @ dv)
    s = 0.0 if nn < 1e-300 else min(max(-float(r @ dv) / nn, 0.0), Lm)
    best = float(np.linalg.norm(r + dv * s))
    if La < Lb:
        best = min(best, point_seg_distance(p + u * La, q, w, Lb, La))
    elif Lb < La:
        best = min(best, point_seg_distance(q + w * Lb, p, u, La, Lb))
    return best


def random_line(rng, dim, box=10.0, lmin=2.0, lmax=15.0):
    p = rng.uniform(-box, box, dim)
    u = rng.normal(size=dim)
    u /= np.linalg.norm(u)
    L = rng.uniform(lmin, lmax)
    return p, u, L


def make_line(p, u, L):
    return line_between(p, p + u * L)


# --------------------------------------------------------------------------- geometric


@pytest.mark.parametrize("dim", [2, 3])
def test_min_distance_lines_closed_form(rng, dim):
    for _ in range(60):
        a, b = random_line(rng, dim), random_line(rng, dim)
        d, sa, sb = S.min_distance(make_line(*a), make_line(*b))
        ref = seg_seg_distance(*a, *b)
        assert d == pytest.approx(ref, abs=1e-9)
        # the reported arc lengths realize the reported distance
        pa, pb = a[0] + a[1] * sa, b[0] + b[1] * sb
        assert np.linalg.norm(pa - pb) == pytest.approx(d, abs=1e-9)


def test_min_distance_parallel_and_hand_cases():
    a = line_between((0, 0), (10, 0))
    b = line_between((3, 1), (13, 5))  # starts 1 above a
    assert S.min_distance(a, b)[0] == pytest.approx(1.0, abs=1e-12)
    c = line_between((-5, 2), (20, 2))  # parallel, 2 above
    assert S.min_distance(a, c)[0] == pytest.approx(2.0, abs=1e-12)
    e = line_between((12, 0), (20, 0))  # collinear, 2 beyond the end
    d, sa, sb = S.min_distance(a, e)
    assert (d, sa, sb) == pytest.approx((2.0, 10.0, 0.0), abs=1e-12)


def test_min_distance_arc_line_closed_form():
    # circle of radius 2 about the origin and the line y = 5: distance 3, at the top
    arc = Arc((0, 0), 2.0, 0.0, 2 * math.pi * 2.0)
    line = line_between((-10, 5), (10, 5))
    d, sa, sb = S.min_distance(arc, line)
    assert d == pytest.approx(3.0, abs=1e-9)
    assert sa == pytest.approx(math.pi, abs=1e-6)   # angle pi/2 on radius 2
    assert sb == pytest.approx(10.0, abs=1e-6)
    # two concentric arcs: the radii differ by 1.5
    inner = Arc((1, 1), 3.0, 0.3, 5.0)
    outer = Arc((1, 1), 4.5, 2.5, 9.0, turn=-1)   # angles 2.5 down to 0.5
    assert S.min_distance(inner, outer)[0] == pytest.approx(1.5, abs=1e-9)


# --------------------------------------------------------------------------- equal time


@pytest.mark.parametrize("dim", [2, 3])
def test_equal_time_lines_closed_form(rng, dim):
    for _ in range(60):
        a, b = random_line(rng, dim), random_line(rng, dim)
        d, s_at = S.min_equal_time_separation(make_line(*a), make_line(*b))
        assert d == pytest.approx(equal_time_min_lines(*a, *b), abs=1e-9)
        pa = a[0] + a[1] * min(s_at, a[2])
        pb = b[0] + b[1] * min(s_at, b[2])
        assert np.linalg.norm(pa - pb) == pytest.approx(d, abs=1e-9)


def test_equal_time_separation_profile_and_parking():
    a = line_between((0, 0), (10, 0))
    b = line_between((0, 3), (4, 3))   # arrives at s = 4 and stays at (4, 3)
    s = np.array([0.0, 2.0, 4.0, 8.0, 12.0])
    got = S.equal_time_separation(a, b, s)
    x_a = np.minimum(s, 10.0)
    x_b = np.minimum(s, 4.0)
    assert got == pytest.approx(np.hypot(x_a - x_b, 3.0), abs=1e-14)
    sep = S.separation_at([a, b], s)
    assert sep.shape == (2, 2, 5)
    assert sep[0, 1] == pytest.approx(got) and sep[1, 0] == pytest.approx(got)
    assert np.all(sep[0, 0] == 0.0)


def test_equal_time_crossing_lines_meet_only_when_synchronous():
    # both reach (5, 0) at s = 5: a collision although the thesis's crossing gap is 0
    a = line_between((0, 0), (10, 0))
    b = line_between((5, -5), (5, 5))
    d, s_at = S.min_equal_time_separation(a, b)
    assert d == pytest.approx(0.0, abs=1e-9) and s_at == pytest.approx(5.0, abs=1e-6)
    # b starts 4 further back: relative velocity (1, -1), offset (-9, 5) ... closed form
    b2 = line_between((5, -9), (5, 5))
    ref = equal_time_min_lines(np.zeros(2), np.array([1.0, 0.0]), 10.0,
                               np.array([5.0, -9.0]), np.array([0.0, 1.0]), 14.0)
    assert S.min_equal_time_separation(a, b2)[0] == pytest.approx(ref, abs=1e-9)
    assert ref == pytest.approx(4 / math.sqrt(2), abs=1e-12)


def test_equal_time_arcs_against_independent_search():
    # concentric arcs at equal speed: angles s/3 and s/5 drift apart; separation
    # d(s)^2 = 9 + 25 - 30 cos(s/3 - s/5) has its minimum 2 at s = 0 and again at
    # s = 2 pi / (1/3 - 1/5) = 15 pi when the inner UAV laps the outer one
    a = Arc((0, 0), 3.0, 0.0, 60.0)
    b = Arc((0, 0), 5.0, 0.0, 60.0)
    d, s_at = S.min_equal_time_separation(a, b)
    assert d == pytest.approx(2.0, abs=1e-9)
    # an arc against a line, checked by a bounded scalar search on a fine bracket
    c = Arc((0, 0), 4.0, -math.pi / 2, 20.0)
    line = line_between((-3, 6), (9, -2))
    d, s_at = S.min_equal_time_separation(c, line)

    def f(s):
        return float(S.equal_time_separation(c, line, [s])[0])

    grid = np.linspace(0, 20, 20001)
    vals = S.equal_time_separation(c, line, grid)
    k = int(np.argmin(vals))
    ref = minimize_scalar(f, bounds=(grid[max(k - 1, 0)], grid[min(k + 1, 20000)]),
                          method="bounded", options={"xatol": 1e-12})
    assert d == pytest.approx(ref.fun, abs=1e-9)


def test_equal_time_with_speeds_closed_form_and_parking():
    # a at speed 2 along y = 0, b at speed 1 along y = 3 from x = 6: at time t
    # they are 6 - t apart in x, closest at t = 6 (distance 3); with b's path only
    # 4 long it parks at x = 10 from t = 4 and a passes it at t = 5
    a = line_between((0, 0), (40, 0))
    b = line_between((6, 3), (30, 3))
    d, t_at = S.min_equal_time_separation(a, b, speed_a=2.0, speed_b=1.0)
    assert d == pytest.approx(3.0, abs=1e-9) and t_at == pytest.approx(6.0, abs=1e-6)
    short = line_between((6, 3), (10, 3))
    d, t_at = S.min_equal_time_separation(a, short, speed_a=2.0, speed_b=1.0)
    assert d == pytest.approx(3.0, abs=1e-9) and t_at == pytest.approx(5.0, abs=1e-6)
    # equal speeds v: the equal-arc-length minimum, reached at time s / v
    c = Arc((0, 0), 4.0, -math.pi / 2, 20.0)
    line = line_between((-3, 6), (9, -2))
    d1, s1 = S.min_equal_time_separation(c, line)
    d2, t2 = S.min_equal_time_separation(c, line, speed_a=2.0, speed_b=2.0)
    assert d2 == pytest.approx(d1, abs=1e-9) and t2 == pytest.approx(0.5 * s1, abs=1e-6)
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="speed_a"):
            S.min_equal_time_separation(a, b, speed_a=bad, speed_b=1.0)
        with pytest.raises(ValueError, match="speed_b"):
            S.min_equal_time_separation(a, b, speed_a=1.0, speed_b=bad)
    with pytest.raises(ValueError, match="path_a"):
        S.min_equal_time_separation("a", b, speed_a=1.0, speed_b=1.0)


# --------------------------------------------------------------------------- crossings


def test_crossings_hand_made():
    a = Line((0.0, 0.0), 0.0, 10.0)
    b = Line((3.0, -4.0), math.pi / 2, 10.0)
    (cr,) = S.crossings(a, b)
    assert cr == pytest.approx((3.0, 4.0), abs=1e-9)
    # the two diagonals of a 10 x 10 square meet at their middles
    d1, d2 = line_between((0, 0), (10, 10)), line_between((0, 10), (10, 0))
    (cr,) = S.crossings(d1, d2)
    assert cr == pytest.approx((math.sqrt(50), math.sqrt(50)), abs=1e-9)
    assert S.crossings(a, line_between((0, 1), (10, 2))) == []


def test_crossings_of_a_path_doubling_back_within_a_step():
    # a circle of radius hypot(0.15, 1) about (10.15, 1) dips below the x-axis
    # between x = 10 and 10.3; an arc of it from the bottom, counter-clockwise,
    # crosses the axis at x = 10.3 at once and at x = 10 a full turn later: two
    # crossings 0.3 apart on the line but 6 apart on the arc, which one basin of
    # the sampled distance at a coarse step used to merge into one
    a = line_between((0, 0), (20, 0))
    r = math.hypot(0.15, 1.0)
    b = Arc((10.15, 1.0), r, -math.pi / 2, 6.3)
    s_first = r * math.asin(0.15 / r)
    want = [(10.0, r * (2 * math.pi - math.asin(0.15 / r))), (10.3, s_first)]
    for step in (None, 0.2, 0.375, 0.5):
        got = S.crossings(a, b, step=step)
        assert np.allclose(got, want, atol=1e-9, rtol=0.0), (step, got)
    (pr,) = S.check([a, b], 0.5, step=0.375).pairs
    assert np.allclose(pr.crossings, want, atol=1e-9, rtol=0.0), pr.crossings


def test_crossings_arc_line_two_points():
    # circle radius 2 about the origin, full turn from angle 0; the line y = 1
    arc = Arc((0, 0), 2.0, 0.0, 4 * math.pi)
    line = line_between((-10, 1), (10, 1))
    cr = S.crossings(arc, line)
    assert len(cr) == 2
    x = math.sqrt(3.0)
    assert cr[0] == pytest.approx((2.0 * math.pi / 6, 10 + x), abs=1e-9)
    assert cr[1] == pytest.approx((2.0 * 5 * math.pi / 6, 10 - x), abs=1e-9)


def test_crossings_3d_closest_approach_tolerance():
    a = line_between((0, 0, 0), (10, 10, 0))
    b = line_between((0, 10, 1), (10, 0, 1))   # skew, 1 apart at the middles
    assert S.crossings(a, b) == []
    assert S.crossings(a, b, tol=0.5) == []
    (cr,) = S.crossings(a, b, tol=1.5)
    assert cr == pytest.approx((math.sqrt(50), math.sqrt(50)), abs=1e-9)


# --------------------------------------------------------------------------- threats


def test_threat_clearance_hand_cases():
    line = line_between((-10, 5), (10, 5))
    cl, s = S.threat_clearance(line, Circle((0, 0), 2.0), 1.0)
    # the value is exact; its place only to ~sqrt(tolerance), the minimum is flat
    assert cl == pytest.approx(2.0, abs=1e-12) and s == pytest.approx(10.0, abs=1e-6)
    through = line_between((-5, 1), (9, 1))            # along the middle of the rect
    cl, s = S.threat_clearance(through, Rect((0, 0), (4, 2)), 0.5)
    assert cl == pytest.approx(-1.5, abs=1e-9)
    assert 6.0 - 1e-6 <= s <= 8.0 + 1e-6              # x in [1, 3], where depth is 1
    past = line_between((-5, -3), (9, -3))
    cl, s = S.threat_clearance(past, Rect((0, 0), (4, 2)), 0.5)
    assert cl == pytest.approx(2.5, abs=1e-9)
    # diagonal line past a corner: the nearest corner (4, 0) is 2 / sqrt 2 from x - y = 6
    diag = line_between((0, -6), (12, 6))
    cl, _ = S.threat_clearance(diag, Rect((0, 0), (4, 2)), 1.0)
    assert cl == pytest.approx(2 / math.sqrt(2) - 1.0, abs=1e-9)
    l3 = line_between((-10, 0, 5), (10, 0, 5))
    cl, _ = S.threat_clearance(l3, Box((-1, -1, 0), (1, 1, 2)), 1.0)
    assert cl == pytest.approx(2.0, abs=1e-9)
    cl, _ = S.threat_clearance(l3, Cylinder((0, 3), 1.0, 0.0, 2.0), 0.5)
    assert cl == pytest.approx(math.hypot(2.0, 3.0) - 0.5, abs=1e-9)


# --------------------------------------------------------------------------- check


def random_scene(rng, n, dim, box):
    lines = [random_line(rng, dim, box=box, lmin=3.0, lmax=20.0) for _ in range(n)]
    return lines, [make_line(*x) for x in lines]


@pytest.mark.parametrize("dim", [2, 3])
def test_check_pruning_never_changes_the_verdict(rng, dim):
    for _ in range(30):
        n = int(rng.integers(2, 10))
        lines, paths = random_scene(rng, n, dim, box=12.0)
        R = rng.uniform(0.3, 1.5, n)
        rep = S.check(paths, R)
        recorded = {(p.i, p.j): p for p in rep.pairs}
        for i in range(n):
            for j in range(i + 1, n):
                req = R[i] + R[j]
                ref = equal_time_min_lines(*lines[i], *lines[j])
                if abs(ref - req) < 1e-7:
                    continue
                if (i, j) in recorded:
                    p = recorded[(i, j)]
                    assert p.safe == (ref >= req)
                    if ref < req:
                        assert p.equal_time_min == pytest.approx(ref, abs=1e-9)
                    assert p.required == pytest.approx(req)
                else:
                    assert ref >= req, (i, j)
        assert rep.safe == all(
            equal_time_min_lines(*lines[i], *lines[j]) >= R[i] + R[j]
            for i in range(n) for j in range(i + 1, n))
        assert rep.n_pruned_pairs == n * (n - 1) // 2 - len(rep.pairs)


def test_check_report_fields_and_conflicts():
    a = line_between((0, 0), (10, 0))
    b = line_between((5, -5), (5, 5))          # synchronous crossing: conflict
    c = line_between((0, 20), (10, 20))        # far away: pruned
    rep = S.check([a, b, c], 1.0)
    assert not rep.safe
    assert [(p.i, p.j) for p in rep.pairs] == [(0, 1)]
    (p,) = rep.pairs
    assert p.geometric_min == pytest.approx(0.0, abs=1e-9)
    assert p.equal_time_min == pytest.approx(0.0, abs=1e-9)
    assert p.s_at == pytest.approx(5.0, abs=1e-6)
    assert p.required == 2.0 and not p.safe
    assert p.crossings == [pytest.approx((5.0, 5.0), abs=1e-9)]
    assert p.crossing_gaps == [pytest.approx(0.0, abs=1e-9)] and not p.thesis_safe
    assert rep.conflicts() == [p]
    # b leaves 6 later: the crossing gap 6 >= 2 satisfies the thesis, and so does the
    # exact test (relative motion, closed form)
    b_late = line_between((5, -11), (5, 5))
    assert S.check([a, b_late], 1.0).pairs == []      # pruned by the time windows
    rep = S.check([a, b_late], 1.0, window=10**6)     # one window: the record is kept
    ref = equal_time_min_lines(np.zeros(2), np.array([1.0, 0]), 10.0,
                               np.array([5.0, -11.0]), np.array([0, 1.0]), 16.0)
    assert rep.safe == (ref >= 2.0) and rep.safe
    (p,) = rep.pairs
    assert p.thesis_safe and p.crossing_gaps == [pytest.approx(6.0, abs=1e-9)]


def test_check_thesis_test_can_miss_a_meeting():
    # the crossing gap is 2.5 >= 2 but the UAVs pass 0.5 from each other elsewhere:
    # a runs along y = 0 while b comes down on a slant
    a = line_between((0, 0), (20, 0))
    b = line_between((2.0, 3.0), (12.0, -3.0))
    rep = S.check([a, b], 1.0)
    (p,) = rep.pairs
    ref = equal_time_min_lines(np.zeros(2), np.array([1.0, 0]), 20.0, np.array([2.0, 3.0]),
                               np.array([10.0, -6.0]) / math.hypot(10, 6), math.hypot(10, 6))
    assert p.equal_time_min == pytest.approx(ref, abs=1e-9)
    assert p.safe == (ref >= 2.0)


def test_check_threats_known_only_and_indices():
    a = line_between((-10, 1), (10, 1))
    threats = [Circle((0, 20), 1.0), Rect((-1, 0), (1, 2), known=False),
               Circle((11.0, -0.5), 1.2)]
    rep = S.check([a], 0.5, threats)
    # the first circle's box is far from the path's: pruned, no record
    assert [t.threat_index for t in rep.threats] == [2]
    (t,) = rep.threats
    # nearest point of the path: its end (10, 1); boxes overlap, the discs do not
    assert t.clearance == pytest.approx(math.hypot(1.0, 1.5) - 1.2 - 0.5, abs=1e-9)
    assert t.clear and rep.safe
    rep = S.check([a], 0.5, threats, known_only=False)
    bad = [t for t in rep.threats if t.threat_index == 1]
    assert len(bad) == 1 and not bad[0].clear
    assert bad[0].clearance == pytest.approx(-1.5, abs=1e-9)
    assert rep.conflicts() == bad and not rep.safe


def test_check_speeds_turn_arc_length_into_time():
    # a flies at speed 2: it reaches (5, 0) at t = 2.5, b (at speed 1) gets there at 5
    a = line_between((0, 0), (10, 0))
    b = line_between((5, -5), (5, 5))
    rep = S.check([a, b], 1.0, speeds=[2.0, 1.0])
    (p,) = rep.pairs
    # relative motion: a(t) = (2t, 0) until t = 5, b(t) = (5, t - 5)
    t = np.linspace(0, 10, 200001)
    ax = np.minimum(2 * t, 10.0)
    d = np.hypot(ax - 5, -5 + np.minimum(t, 10.0))
    assert p.equal_time_min == pytest.approx(d.min(), abs=1e-6)


@pytest.mark.parametrize("n", [40, pytest.param(200, marks=pytest.mark.slow)])
def test_check_many_parallel_uavs(n):
    # equal lines 4 apart in y: laterally 4 cos(atan 0.4) = 3.71 apart, but at equal
    # s always exactly 4 apart
    paths = [line_between((0, 4.0 * i), (50, 4.0 * i + 20)) for i in range(n)]
    lateral = 4 * math.cos(math.atan(0.4))
    rep = S.check(paths, 1.5)   # 3 < 3.71: the geometric test suffices
    assert rep.safe
    # above the threshold the figure may be a sampled one: an upper bound within a step
    near = [p for p in rep.pairs if p.j == p.i + 1]
    assert len(near) == n - 1
    assert all(lateral - 1e-9 <= p.geometric_min <= lateral + rep.step for p in near)
    rep = S.check(paths, 1.9)   # 3.71 < 3.8 <= 4: only the equal-time test passes
    assert rep.safe
    near = [p for p in rep.pairs if p.j == p.i + 1]
    assert all(p.geometric_min == pytest.approx(lateral, abs=1e-9) for p in near)
    assert all(p.equal_time_min == pytest.approx(4.0, abs=1e-9) for p in near)
    rep = S.check(paths, 2.1)   # 4 < 4.2: every neighbour pair fails
    assert not rep.safe
    assert sorted((c.i, c.j) for c in rep.conflicts()) == [(i, i + 1) for i in range(n - 1)]


# --------------------------------------------------------------------------- real families


def test_dubins_paths_against_independent_minimizer():
    dubins = pytest.importorskip("unison.planners.dubins")
    from unison.planners.base import Limits
    from unison.planners.families import get_family

    del dubins
    fam = get_family("dubins")
    lim = Limits(kappa_max=1.0)
    rng = np.random.default_rng(7)
    for _ in range(3):
        s0 = (*rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi))
        g0 = (*rng.uniform(-5, 5, 2) + [12, 0], rng.uniform(-math.pi, math.pi))
        s1 = (*rng.uniform(-5, 5, 2) + [0, 3], rng.uniform(-math.pi, math.pi))
        g1 = (*rng.uniform(-5, 5, 2) + [12, 3], rng.uniform(-math.pi, math.pi))
        a, b = fam.shortest(s0, g0, lim), fam.shortest(s1, g1, lim)
        d, sa, sb = S.min_distance(a, b)
        # independent: dense grid, then Nelder-Mead polish of the best few cells
        ga, gb = np.linspace(0, a.length, 800), np.linspace(0, b.length, 800)
        pa, pb = a.positions(ga), b.positions(gb)
        D = np.linalg.norm(pa[:, None] - pb[None], axis=2)
        best = D.min()

        def f(x, a=a, b=b):
            u = np.clip(x, 0, [a.length, b.length])
            return float(np.linalg.norm(a.positions([u[0]])[0] - b.positions([u[1]])[0]))

        for k in np.argsort(D, axis=None)[:3]:
            i, j = np.unravel_index(k, D.shape)
            r = minimize(f, [ga[i], gb[j]], method="Nelder-Mead",
                         options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 4000})
            best = min(best, r.fun)
        assert d <= best + 1e-9
        assert d == pytest.approx(best, abs=1e-7)
        et, s_at = S.min_equal_time_separation(a, b)
        g = np.linspace(0, max(a.length, b.length), 200001)
        assert et <= S.equal_time_separation(a, b, g).min() + 1e-12
        assert et == pytest.approx(S.equal_time_separation(a, b, g).min(), abs=1e-6)


def test_dubins_mirror_pair_check():
    pytest.importorskip("unison.planners.dubins")
    from unison.planners.base import Limits
    from unison.planners.families import get_family

    fam = get_family("dubins")
    lim = Limits(kappa_max=1.0)
    # mirror images about y = 0: at equal s the separation is 2 |y(s)|
    a = fam.shortest((0, 1.5, 0.6), (15, 0.5, -0.3), lim)
    b = fam.shortest((0, -1.5, -0.6), (15, -0.5, 0.3), lim)
    g = np.linspace(0, a.length, 400001)
    ref = 2 * np.abs(a.positions(g)[:, 1]).min()
    rep = S.check([a, b], 0.4 * ref)
    assert rep.safe
    rep = S.check([a, b], 0.6 * ref)
    assert not rep.safe
    (p,) = rep.pairs
    assert p.equal_time_min == pytest.approx(ref, abs=1e-7)


# --------------------------------------------------------------------------- bad input


def test_bad_inputs_name_the_argument():
    a = line_between((0, 0), (1, 0))
    a3 = line_between((0, 0, 0), (1, 0, 0))
    with pytest.raises(ValueError, match="path_a"):
        S.min_distance("x", a)
    with pytest.raises(ValueError, match="path_b"):
        S.min_distance(a, a3)
    with pytest.raises(ValueError, match="step"):
        S.min_equal_time_separation(a, a, step=-1)
    with pytest.raises(ValueError, match="path_b"):
        S.equal_time_separation(a, None, [0.0])
    with pytest.raises(ValueError, match="s must"):
        S.equal_time_separation(a, a, [np.nan])
    with pytest.raises(ValueError, match="tol"):
        S.crossings(a, a, tol=0.0)
    with pytest.raises(ValueError, match="radius"):
        S.threat_clearance(a, Circle((0, 0), 1), 0.0)
    with pytest.raises(ValueError, match="threat"):
        S.threat_clearance(a, Box((0, 0, 0), (1, 1, 1)), 1.0)
    with pytest.raises(ValueError, match="path"):
        S.threat_clearance(None, Circle((0, 0), 1), 1.0)
    with pytest.raises(ValueError, match="paths"):
        S.check([], 1.0)
    with pytest.raises(ValueError, match=r"paths\[1\]"):
        S.check([a, a3], 1.0)
    with pytest.raises(ValueError, match="radii"):
        S.check([a, a], -1.0)
    with pytest.raises(ValueError, match="radii"):
        S.check([a, a], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="radii"):
        S.check([a, a], "big")
    with pytest.raises(ValueError, match="speeds"):
        S.check([a, a], 1.0, speeds=[1.0, 0.0])
    with pytest.raises(ValueError, match=r"threats\[0\]"):
        S.check([a], 1.0, [Box((0, 0, 0), (1, 1, 1))])
    with pytest.raises(ValueError, match="known_only"):
        S.check([a], 1.0, known_only="yes")
    with pytest.raises(ValueError, match="window"):
        S.check([a], 1.0, window=0)
    with pytest.raises(ValueError, match="paths"):
        S.separation_at([a, "b"], [0.0])


# --------------------------------------------------------------------------- named scenarios


@pytest.mark.parametrize("name", ["thesis-dubins-2d", "thesis-clothoid-2d", "thesis-ph-2d",
                                  "thesis-ph-cluttered", "thesis-dubins-3d", "thesis-ph-3d"])
def test_check_on_shortest_paths_against_dense_sampling(name):
    """check() on the scenario's shortest paths against a dense, unrefined
    evaluation: every refined minimum lies at or below the dense minimum and close
    to it, and pruned pairs are safe on the dense grid."""
    from unison.planners.families import get_family
    from unison.planners.scenarios import named

    sc = named(name)
    pytest.importorskip(f"unison.planners.{sc.family}")
    fam = get_family(sc.family)
    paths = [fam.shortest(u.start, u.target, u.limits) for u in sc.uavs]
    R = sc.safety_radii
    rep = S.check(paths, R, sc.threats)
    rec = {(p.i, p.j): p for p in rep.pairs}
    Lmax = max(p.length for p in paths)
    g = np.linspace(0.0, Lmax, 40_001)
    hg = 2.0 * (g[1] - g[0])  # a dense minimum is within this of the truth
    for i in range(len(paths)):
        for j in range(i + 1, len(paths)):
            dense = S.equal_time_separation(paths[i], paths[j], g).min()
            req = R[i] + R[j]
            if (i, j) not in rec:
                assert dense >= req
                continue
            p = rec[(i, j)]
            if p.equal_time_min < req:  # refined
                assert p.equal_time_min <= dense + 1e-12
                assert p.equal_time_min == pytest.approx(dense, abs=hg)
            else:  # possibly a sampled value: an upper bound within one grid step
                assert dense - 1e-9 <= p.equal_time_min <= dense + rep.step
            if p.geometric_min < req:  # refined: compare with a dense point cloud
                ga = paths[i].positions(np.linspace(0, paths[i].length, 3000))
                gb = paths[j].positions(np.linspace(0, paths[j].length, 3000))
                from scipy.spatial import cKDTree

                dg = cKDTree(gb).query(ga)[0].min()
                assert p.geometric_min <= dg + 1e-12
                assert p.geometric_min == pytest.approx(dg, abs=0.02)
                for sa, sb in p.crossings:
                    pa, pb = paths[i].positions([sa])[0], paths[j].positions([sb])[0]
                    assert np.linalg.norm(pa - pb) <= (1e-8 if sc.dim == 2 else req)
            assert p.safe == (p.geometric_min >= req or p.equal_time_min >= req)
    for t in rep.threats:
        th = sc.threats[t.threat_index]
        s = np.linspace(0, paths[t.uav].length, 40_001)
        dense = (th.distance(paths[t.uav].positions(s)) - R[t.uav]).min()
        if t.clearance < 0.0:  # refined
            assert t.clearance <= dense + 1e-12
            assert t.clearance == pytest.approx(dense, abs=2 * (s[1] - s[0]))
        else:
            assert dense - 1e-9 <= t.clearance <= dense + rep.step
