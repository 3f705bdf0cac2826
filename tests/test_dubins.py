"""Tests of the planar Dubins family against closed forms, numerical integration,
hand-computed cases and an independent Shkel & Lumelsky implementation."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from geometry import EPS, geometry_gap, is_path_between, within
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from unison.planners import Limits, NoPathError
from unison.planners import dubins as D
from unison.planners.base import Family

PI = math.pi


def wrap(a):
    return (np.asarray(a) + PI) % (2 * PI) - PI


def closure(p, goal) -> float:
    e = p.end
    return max(abs(e[0] - goal[0]), abs(e[1] - goal[1]), abs(float(wrap(e[2] - goal[2]))))


def random_pairs(n, seed, box=10.0):
    rng = np.random.default_rng(seed)
    S = np.column_stack([rng.uniform(-box, box, (n, 2)), rng.uniform(-PI, PI, n)])
    G = np.column_stack([rng.uniform(-box, box, (n, 2)), rng.uniform(-PI, PI, n)])
    return S, G


# ------------------------------------------------------- independent reference
# Shkel & Lumelsky (2001) normalized form: d = D/r, alpha, beta relative to the
# chord, as in the classic dubins.c; written here independently of the module.


def _m(a):
    return a % (2 * PI)


def sl_lengths(start, goal, r):
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / r
    th = math.atan2(dy, dx) if d > 0 else 0.0
    a, b = _m(start[2] - th), _m(goal[2] - th)
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    out = {}
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= 0:
        t1 = math.atan2(cb - ca, d + sa - sb)
        out["LSL"] = _m(t1 - a) + math.sqrt(p2) + _m(b - t1)
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= 0:
        t1 = math.atan2(ca - cb, d - sa + sb)
        out["RSR"] = _m(a - t1) + math.sqrt(p2) + _m(t1 - b)
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        t0 = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out["LSR"] = _m(t0 - a) + p + _m(t0 - b)
    p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        t0 = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out["RSL"] = _m(a - t0) + p + _m(b - t0)
    tmp = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(tmp) <= 1:
        ph = math.atan2(ca - cb, d - sa + sb)
        p = _m(2 * PI - math.acos(tmp))
        t = _m(a - ph + _m(p / 2))
        out["RLR"] = t + p + _m(a - b - t + _m(p))
    tmp = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
    if abs(tmp) <= 1:
        ph = math.atan2(ca - cb, d + sa - sb)
        p = _m(2 * PI - math.acos(tmp))
        t = _m(-a - ph + p / 2)
        out["LRL"] = t + p + _m(_m(b) - a - t + _m(p))
    return {w: r * v for w, v in out.items()}


# ------------------------------------------------------------------ primitives


def test_line_closed_form():
    ln = D.Line2D((1.0, 2.0, PI / 6), 4.0)
    assert ln.kind == "line" and ln.length == 4.0 and ln.max_curvature == 0.0
    p = ln.pose([0.0, 2.0, 4.0, 9.0])  # 9 is clipped to the end
    np.testing.assert_allclose(p[2], [1 + 4 * math.cos(PI / 6), 2 + 2.0, PI / 6], atol=1e-14)
    np.testing.assert_allclose(p[3], p[2])
    np.testing.assert_allclose(ln.curvature([0.5, 1.0]), 0.0)


def test_arc_closed_form():
    # quarter left turn of radius 2 from the origin ends at (2, 2) heading pi/2
    arc = D.Arc2D((0.0, 0.0, 0.0), 2.0, +1, PI / 2)
    assert arc.kind == "arc" and math.isclose(arc.length, PI)
    np.testing.assert_allclose(arc.end, [2.0, 2.0, PI / 2], atol=1e-14)
    # right half turn of radius 1 heading north ends 2 to the east heading south
    arc = D.Arc2D((0.0, 0.0, PI / 2), 1.0, -1, PI)
    np.testing.assert_allclose(arc.end, [2.0, 0.0, -PI / 2], atol=1e-14)
    s = np.linspace(0, arc.length, 101)
    pts = arc.positions(s)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 1.0, pts[:, 1]), 1.0, atol=1e-14)
    np.testing.assert_allclose(arc.curvature(s), -1.0)
    assert arc.max_curvature == 1.0
    np.testing.assert_allclose(arc.centre, [1.0, 0.0], atol=1e-15)


def test_arcs_and_lines_match_pyclothoids():
    # an independent library: a clothoid with zero sharpness is an arc (k0 != 0)
    # or a line (k0 = 0)
    pc = pytest.importorskip("pyclothoids")
    rng = np.random.default_rng(0)
    for _ in range(50):
        x, y, th = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-PI, PI)
        r, turn, ang = rng.uniform(0.2, 5), int(rng.choice([1, -1])), rng.uniform(0, 2 * PI)
        parts = [D.Arc2D((x, y, th), r, turn, ang), D.Line2D((x, y, th), r * ang)]
        for part, k0 in zip(parts, (turn / r, 0.0)):
            ref = pc.Clothoid.StandardParams(x, y, th, k0, 0.0, part.length)
            s = np.linspace(0, part.length, 7)
            got = part.pose(s)
            want = np.array([[ref.X(v), ref.Y(v), ref.Theta(v)] for v in s])
            np.testing.assert_allclose(got, want, atol=1e-10)


def test_chains_of_arcs_and_lines_match_pyclothoids():
    """A PiecewisePath of primitives is sampled by the compiled chain sampler, over
    sorted and unsorted arc lengths: each pose against pyclothoids on its segment."""
    from unison.planners.base import PiecewisePath

    pc = pytest.importorskip("pyclothoids")
    rng = np.random.default_rng(1)
    for _ in range(20):
        pose, parts, refs = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-PI, PI)), [], []
        for _ in range(int(rng.integers(1, 6))):
            if rng.random() < 0.5:
                r, turn = rng.uniform(0.2, 5), int(rng.choice([1, -1]))
                part, k0 = D.Arc2D(pose, r, turn, rng.uniform(0, 2 * PI)), turn / r
            else:
                part, k0 = D.Line2D(pose, rng.uniform(0, 5)), 0.0
            parts.append(part)
            refs.append((pc.Clothoid.StandardParams(*pose, k0, 0.0, part.length), k0))
            pose = tuple(part.end_pose())
        path = PiecewisePath(parts, kind="chain")
        assert path._chain_table() is not None  # the compiled sampler is what runs
        s = rng.permutation(np.linspace(0.0, path.length, 41))
        got, kappa = path.sample(s)
        starts = np.concatenate([[0.0], np.cumsum([p.length for p in parts])])
        for v, g, k in zip(s, got, kappa):
            i = min(int(np.searchsorted(starts, v, side="right")) - 1, len(parts) - 1)
            (ref, k0), u = refs[i], v - starts[i]
            assert g == pytest.approx([ref.X(u), ref.Y(u), ref.Theta(u)], abs=1e-9)
            assert k == pytest.approx(k0, abs=1e-12)


@pytest.mark.parametrize("bad", [
    dict(start_pose=(0, 0, math.nan), radius=1.0, turn=1, angle=1.0),
    dict(start_pose=(0, 0, 0), radius=0.0, turn=1, angle=1.0),
    dict(start_pose=(0, 0, 0), radius=1.0, turn=0, angle=1.0),
    dict(start_pose=(0, 0, 0), radius=1.0, turn=1, angle=-1.0),
    dict(start_pose=(0, 0), radius=1.0, turn=1, angle=1.0),
])
def test_arc_bad_input(bad):
    with pytest.raises(ValueError):
        D.Arc2D(**bad)


def test_line_bad_input():
    with pytest.raises(ValueError, match="length"):
        D.Line2D((0, 0, 0), -1.0)
    with pytest.raises(ValueError, match="start_pose"):
        D.Line2D((0, 0, math.inf), 1.0)


# ---------------------------------------------------------------- path geometry


def _random_word_paths(n, seed):
    rng = np.random.default_rng(seed)
    S, G = random_pairs(n, seed)
    for s, g in zip(S, G):
        for w in D.WORDS:
            r0 = rng.uniform(0.5, 3.0)
            r1 = r0 if w in D.CCC_WORDS else rng.uniform(0.5, 3.0)
            try:
                yield s, g, w, (r0, r1), D.path(s, g, w, radii=(r0, r1))
            except NoPathError:
                continue


def test_closure_every_word_distinct_radii():
    seen = set()
    for _, g, w, (r0, r1), p in _random_word_paths(300, 1):
        assert closure(p, g) <= 1e-9, (w, r0, r1)
        assert p.kind == "dubins" and p.params["word"] == w
        assert p.params["radii"] == (r0, r1)
        if r0 != r1:
            seen.add(w)
    assert seen == set(D.CSC_WORDS)


def test_heading_matches_finite_differences_and_curvature_bound():
    for _, _, w, (r0, r1), p in _random_word_paths(12, 2):
        s = np.linspace(0, p.length, 20001)
        pts = p.positions(s)
        d = np.diff(pts, axis=0)
        direction = np.arctan2(d[:, 1], d[:, 0])
        mid = p.pose(0.5 * (s[1:] + s[:-1]))[:, 2]
        err = np.abs(wrap(direction - mid))
        # on an arc or a line the chord is parallel to the mid-point tangent; a
        # chord across a joint (curvature jump) is off by at most h * kappa
        joint = np.zeros(len(err), bool)
        for c in p._cum[1:-1]:
            joint |= (s[:-1] <= c) & (s[1:] >= c)
        assert np.max(err[~joint]) < 1e-9, w
        assert np.all(err[joint] <= (s[1] - s[0]) / min(r0, r1)), w
        k = np.abs(p.curvature(s))
        assert np.all(k <= 1.0 / min(r0, r1) * (1 + 1e-12))
        assert math.isclose(p.max_curvature, 1.0 / min(r0, r1)) or p.length == 0


def test_length_matches_numerical_integration():
    for _, _, w, _, p in _random_word_paths(15, 3):
        s = np.linspace(0, p.length, 40001)
        pts = p.positions(s)
        # polyline length of dense samples = integral of |dr/ds| up to O(h^2)
        num = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
        assert num == pytest.approx(p.length, rel=1e-7), w
        assert sum(p.params["segments"]) == pytest.approx(p.length, rel=1e-14)


def test_hand_computed_lsl_distinct_radii():
    # left pi/2 at r0 = 1 to (1, 1), north 3 to (1, 4), left pi/2 at r1 = 2 about
    # (-1, 4) to (-1, 6) heading west
    p = D.path((0, 0, 0), (-1, 6, PI), "LSL", radii=(1.0, 2.0))
    np.testing.assert_allclose(p.params["segments"], [PI / 2, 3.0, PI], atol=1e-12)
    assert p.length == pytest.approx(PI / 2 + 3 + PI, abs=1e-12)
    assert p.params["radius"] is None
    # the word does not exist when the finish circle contains the start circle
    with pytest.raises(NoPathError, match="LSL"):
        D.path((0, 0, 0), (0, -0.5, 0), "LSL", radii=(0.5, 3.0))


@pytest.mark.parametrize("r", [0.7, 1.0, 3.0])
@pytest.mark.parametrize("frame", [(0.0, 0.0, 0.0), (12.5, -3.0, 2.2)])
def test_hand_computed_cases(r, frame):
    ox, oy, oth = frame
    c, s = math.cos(oth), math.sin(oth)

    def T(x, y, h):  # the same case seen from a rotated, shifted frame
        return (ox + c * x - s * y, oy + s * x + c * y, h + oth)

    start = T(0, 0, 0)
    cases = [
        (T(10 * r, 0, 0), 10 * r),                      # straight line
        (T(0, 2 * r, PI), PI * r),                      # half turn
        (T(r, r, PI / 2), PI / 2 * r),                  # goal on the start circle
        (T(r * math.sin(3), r * (1 - math.cos(3)), 3.0), 3.0 * r),
        (T(0, 0, 0), 0.0),                              # coincident
        (T(0, 0, PI), 7 * PI / 3 * r),                  # same position, opposite heading
    ]
    for goal, want in cases:
        assert D.shortest(start, goal, r).length == pytest.approx(want, abs=1e-9), goal
        b = D.shortest_lengths(np.array([start]), np.array([goal]), r)
        assert b[0] == pytest.approx(want, abs=1e-9), goal


def test_tiny_offset_keeps_its_length():
    assert D.shortest((0, 0, 0), (1e-12, 0, 0), 1.0).length == pytest.approx(1e-12, rel=1e-9)
    for w in D.CSC_WORDS:
        assert D.path((0, 0, 0), (1e-12, 0, 0), w, radius=1.0).length == pytest.approx(
            1e-12, rel=1e-9)
    b = D.shortest_lengths(np.array([[0, 0, 0.0]]), np.array([[1e-12, 0, 0.0]]), 1.0)
    assert b[0] == pytest.approx(1e-12, rel=1e-9)
    # rotated frame: rounding in the inputs is 1e-16, far below the offset
    s, g = (3.0, 4.0, 1.0), (3 + 1e-12 * math.cos(1.0), 4 + 1e-12 * math.sin(1.0), 1.0)
    assert D.shortest(s, g, 1.0).length == pytest.approx(1e-12, rel=1e-3)


def test_ccc_opposite_heading_segments():
    p = D.shortest((0, 0, 0), (0, 0, PI), 2.0)
    assert p.params["word"] in D.CCC_WORDS
    np.testing.assert_allclose(p.params["segments"], [2 * PI / 3, 10 * PI / 3, 2 * PI / 3],
                               atol=1e-12)
    assert closure(p, (0, 0, PI)) <= 1e-12


def test_goal_on_start_circle_no_spurious_loop():
    # goals placed on the start's left circle with rounding noise in the inputs
    rng = np.random.default_rng(4)
    for _ in range(200):
        x0, y0, th0 = rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-PI, PI)
        r, a = rng.uniform(0.5, 5), rng.uniform(1e-3, 2 * PI - 1e-3)
        cx, cy = x0 - r * math.sin(th0), y0 + r * math.cos(th0)
        g = (cx + r * math.sin(th0 + a), cy - r * math.cos(th0 + a), th0 + a)
        p = D.path((x0, y0, th0), g, "LSL", radius=r)
        assert p.length == pytest.approx(r * a, abs=1e-9)


# ------------------------------------------------------------------- optimality


def test_words_match_independent_shkel_lumelsky():
    S, G = random_pairs(800, 5)
    rng = np.random.default_rng(5)
    for s, g in zip(S, G):
        r = rng.uniform(0.5, 4)
        mine = D.lengths(s, g, r)
        ref = sl_lengths(s, g, r)
        for w in D.WORDS:
            if w in ref:
                assert mine[w] == pytest.approx(ref[w], rel=1e-9, abs=1e-9), w
            else:
                assert mine[w] == math.inf, w
        L = D.shortest(s, g, r).length
        assert L == pytest.approx(min(ref.values()), rel=1e-9, abs=1e-9)
        assert all(L <= v + 1e-12 for v in mine.values())


def test_batch_matches_scalar_random_and_degenerate():
    S, G = random_pairs(1500, 6)
    S[:300, 0:2] *= 0.1  # many close pairs, where CCC words matter
    G[:300, 0:2] = S[:300, 0:2] + 0.2 * (G[:300, 0:2] - S[:300, 0:2])
    degenerate = [
        ((0, 0, 0), (1e-12, 0, 0)), ((0, 0, 0), (0, 0, 0)), ((0, 0, 0), (0, 0, PI)),
        ((0, 0, 0), (1, 1, PI / 2)), ((1, 2, 3), (1, 2, 3 + 2 * PI)),
        ((0, 0, 0), (0, 2, PI)), ((0, 0, 0), (0, 2, -PI)), ((5, 5, 1), (5, 5, 1 + PI)),
        ((0, 0, 0), (4, 0, PI)), ((0, 0, 0), (0, 4, 0)), ((0, 0, 0), (2, 0, PI)),
        ((0, 0, 0), (-1e-12, 0, 1e-12)), ((0, 0, 0), (0, 0, 1e-12)),  # at the snap
        ((0, 0, 0), (0, 0, 2 * PI - 1e-12)), ((0, 0, 0), (2e-12, 0, 0)),
    ]
    S = np.vstack([S, [d[0] for d in degenerate]])
    G = np.vstack([G, [d[1] for d in degenerate]])
    rng = np.random.default_rng(6)
    for radius in (1.0, 2.5, rng.uniform(0.5, 3, len(S))):
        b = D.shortest_lengths(S, G, radius)
        rr = np.broadcast_to(radius, (len(S),))
        ref = np.array([D.shortest(s, g, r).length for s, g, r in zip(S, G, rr)])
        np.testing.assert_allclose(b, ref, rtol=1e-9, atol=1e-9)
        assert np.all(np.isfinite(b)) and np.all(b >= 0)


def test_batch_empty_and_block_boundaries():
    assert D.shortest_lengths(np.zeros((0, 3)), np.zeros((0, 3)), 1.0).shape == (0,)
    S, G = random_pairs(2 * D._BLOCK + 7, 7)
    b = D.shortest_lengths(S, G, 1.5)
    idx = [0, D._BLOCK - 1, D._BLOCK, 2 * D._BLOCK + 6]
    for i in idx:
        assert b[i] == pytest.approx(D.shortest(S[i], G[i], 1.5).length, rel=1e-12)


def test_batch_far_headings_take_the_libm_rows():
    """Headings past the polynomial sine's range (the kernel redoes those rows with
    libm) give the lengths of the same headings reduced, to the reduction's rounding;
    rows in range beside them keep their values."""
    S, G = random_pairs(300, 8)
    want = D.shortest_lengths(S, G, 1.0)
    S2, G2 = S.copy(), G.copy()
    turns = 2.0 * PI * np.round(np.linspace(0.0, 1e6, 300) / (2.0 * PI))
    S2[::2, 2] += turns[::2]
    G2[::2, 2] += turns[::2]
    got = D.shortest_lengths(S2, G2, 1.0)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-8)
    np.testing.assert_allclose(got[1::2], want[1::2], rtol=1e-15, atol=0)


# ------------------------------------------------------------ hypothesis


coord = st.floats(-30, 30, allow_nan=False)
angle = st.floats(-10, 10, allow_nan=False)
radius = st.floats(0.05, 10, allow_nan=False)
tiny = st.sampled_from([0.0, 1e-15, 1e-12, -1e-12, 1e-9, 1e-6])


@st.composite
def pose_pairs(draw):
    s = (draw(coord), draw(coord), draw(angle))
    kind = draw(st.sampled_from(["random", "near", "circle", "opposite"]))
    if kind == "random":
        g = (draw(coord), draw(coord), draw(angle))
    elif kind == "near":
        g = (s[0] + draw(tiny), s[1] + draw(tiny), s[2] + draw(tiny))
    elif kind == "circle":
        r, a, side = draw(radius), draw(angle), draw(st.sampled_from([1, -1]))
        cx, cy = s[0] - side * r * math.sin(s[2]), s[1] + side * r * math.cos(s[2])
        h = s[2] + side * a
        g = (cx + side * r * math.sin(h), cy - side * r * math.cos(h), h)
    else:
        g = (s[0] + draw(tiny), s[1], s[2] + PI)
    return s, g


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pose_pairs(), radius, radius, st.sampled_from(D.WORDS))
def test_property_closure_or_nopath(pair, r0, r1, word):
    s, g = pair
    if word in D.CCC_WORDS:
        r1 = r0
    try:
        p = D.path(s, g, word, radii=(r0, r1))
    except NoPathError:
        return
    assert math.isfinite(p.length) and p.length >= 0
    assert closure(p, g) <= 1e-9 * max(1.0, r0, r1, abs(s[0]), abs(s[1]))
    assert np.all(np.isfinite(p.pose(p.grid(50))))


@settings(max_examples=150, deadline=None)
@given(pose_pairs(), radius)
def test_property_batch_equals_scalar(pair, r):
    s, g = pair
    L = D.shortest(s, g, r).length
    b = D.shortest_lengths(np.array([s]), np.array([g]), r)[0]
    assert math.isfinite(b)
    assert b == pytest.approx(L, rel=1e-9, abs=1e-9 * max(1.0, r))


# ------------------------------------------------------------------ family


LIM = Limits(kappa_max=1.0, radius_max=20.0)


def test_family_interface():
    f = D.FAMILY
    assert isinstance(f, Family)
    assert (f.name, f.dim, f.words, f.param_names) == ("dubins", 2, D.CSC_WORDS, ("radius",))
    assert f.param_bounds(LIM) == {"radius": (1.0, 20.0)}
    p = f.build((0, 0, 0), (10, 5, 1), {"word": "RSL", "radius": 2.0}, LIM)
    assert p.params["word"] == "RSL" and p.params["radius"] == 2.0
    assert closure(p, (10, 5, 1)) <= 1e-12
    sh = f.shortest((0, 0, 0), (10, 5, 1), LIM)
    L = D.lengths((0, 0, 0), (10, 5, 1), 1.0)
    assert sh.length == pytest.approx(min(L[w] for w in D.CSC_WORDS), rel=1e-15)
    assert sh.params["word"] in D.CSC_WORDS and sh.is_flyable(LIM)


@pytest.mark.parametrize("factor", [1.0, 1.01, 1.3, 2.0, 4.0])
def test_lengthen_hits_target(factor):
    S, G = random_pairs(25, 8)
    hits = 0
    for s, g in zip(S, G):
        target = factor * D.FAMILY.shortest(s, g, LIM).length
        try:
            p = D.FAMILY.lengthen(s, g, target, LIM)
        except NoPathError:
            continue
        hits += 1
        assert abs(p.length - target) <= 1e-9 * target
        # the length is the exact geometric length, not just the formula's
        num = float(np.sum(np.hypot(*np.diff(p.positions(p.grid(20001)), axis=0).T)))
        assert num == pytest.approx(target, rel=1e-6)
        assert p.params["word"] in D.CSC_WORDS
        r = p.params["radius"]
        assert LIM.r_min <= r <= LIM.radius_max
        assert p.is_flyable(LIM) and closure(p, g) <= 1e-9
    assert hits >= 20


def test_lengthen_picks_smallest_radius_among_words():
    # independent dense scan (Shkel & Lumelsky lengths): the first continuous crossing
    S, G = random_pairs(5, 9)
    radii = np.geomspace(1.0, 20.0, 2000)
    outcomes = set()
    for s, g in zip(S, G):
        target = 1.5 * D.FAMILY.shortest(s, g, LIM).length
        try:
            p = D.FAMILY.lengthen(s, g, target, LIM)
        except NoPathError:
            p = None
        first = math.inf
        table = [sl_lengths(s, g, r) for r in radii]
        for w in D.CSC_WORDS:
            L = np.array([t.get(w, math.inf) for t in table]) - target
            for i in range(len(radii) - 1):
                if (np.isfinite(L[i]) and np.isfinite(L[i + 1]) and L[i] * L[i + 1] <= 0
                        and abs(L[i] - L[i + 1]) < 0.1):
                    first = min(first, radii[i])
                    break
        if p is None:  # unreachable: no word crosses the target continuously
            assert first == math.inf
        else:
            assert p.params["radius"] <= first * (1 + 3e-3)
        outcomes.add(p is None)
    assert outcomes == {True, False}  # both branches were exercised


def test_existence_bounds_are_tangency_radii():
    # the closed-form roots must sit where the independent formulas switch the
    # word on or off
    S, G = random_pairs(300, 10, box=6.0)
    found = 0
    for s, g in zip(S, G):
        gg = D._Goal(D.as_pose2d(s), D.as_pose2d(g))
        for w in ("LSR", "RSL"):
            for b in D._existence_bounds(gg, w, 0.05, 50.0):
                found += 1
                below = w in sl_lengths(s, g, b * (1 - 1e-6))
                above = w in sl_lengths(s, g, b * (1 + 1e-6))
                assert below != above
                assert math.isfinite(D.lengths(s, g, b)[w])  # tangency itself exists
    assert found > 50


def test_breaks_cover_every_jump_of_the_length():
    # dense independent scan: every jump of L(r) (an arc wrapping, ~2 pi r) lies
    # next to a break radius, so the pieces lengthen solves on are continuous
    S, G = random_pairs(20, 12)
    radii = np.geomspace(1.0, 20.0, 1000)
    jumps = 0
    for s, g in zip(S, G):
        gg = D._Goal(D.as_pose2d(s), D.as_pose2d(g))
        table = [sl_lengths(s, g, r) for r in radii]
        for w in D.CSC_WORDS:
            L = np.array([t.get(w, math.inf) for t in table])
            br = D._breaks(gg, w, 1.0, 20.0)
            ok = np.isfinite(L)
            step = np.abs(np.diff(np.where(ok, L, 0.0)))
            for i in np.flatnonzero(ok[:-1] & ok[1:] & (step > 3.0)):
                jumps += 1
                assert np.any((br >= radii[i] * (1 - 1e-8)) & (br <= radii[i + 1] * (1 + 1e-8)))
    assert jumps > 10


def test_lengthen_reaches_lengths_next_to_the_existence_boundary():
    # targets in the last sliver before a cross word vanishes, between grid radii
    S, G = random_pairs(200, 11, box=6.0)
    tried = 0
    for s, g in zip(S, G):
        gg = D._Goal(D.as_pose2d(s), D.as_pose2d(g))
        for w in ("LSR", "RSL"):
            for b in D._existence_bounds(gg, w, 1.0, 20.0):
                r_in = b * (1 - 1e-7) if w in sl_lengths(s, g, b * (1 - 1e-6)) else b * (1 + 1e-7)
                target = sl_lengths(s, g, r_in)[w]
                p = D.FAMILY.lengthen(s, g, target, LIM)
                assert abs(p.length - target) <= 1e-9 * target
                assert p.params["radius"] <= r_in * (1 + 1e-6)
                tried += 1
    assert tried > 10


def test_lengthen_unreachable_raises():
    with pytest.raises(NoPathError, match="reaches"):
        D.FAMILY.lengthen((0, 0, 0), (10, 0, 0), 1e5, LIM)
    with pytest.raises(NoPathError):  # shorter than the straight line
        D.FAMILY.lengthen((0, 0, 0), (10, 0, 0), 5.0, LIM)


# ---------------------------------------------------------------- bad input


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="start"):
        D.path((0, math.nan, 0), (1, 1, 1), "LSL", radius=1.0)
    with pytest.raises(ValueError, match="goal"):
        D.shortest((0, 0, 0), (1, 1), 1.0)
    with pytest.raises(ValueError, match="radius"):
        D.shortest((0, 0, 0), (1, 1, 1), 0.0)
    with pytest.raises(ValueError, match="radius"):
        D.path((0, 0, 0), (1, 1, 1), "LSL", radius=-2.0)
    with pytest.raises(ValueError, match="word"):
        D.path((0, 0, 0), (1, 1, 1), "SLS", radius=1.0)
    with pytest.raises(ValueError, match="CCC"):
        D.path((0, 0, 0), (1, 1, 1), "RLR", radii=(1.0, 2.0))
    with pytest.raises(ValueError, match="radii"):
        D.path((0, 0, 0), (1, 1, 1), "LSR", radii=(1.0, math.nan))
    with pytest.raises(ValueError, match="exactly one"):
        D.path((0, 0, 0), (1, 1, 1), "LSR")
    with pytest.raises(ValueError, match="starts"):
        D.shortest_lengths(np.zeros((4, 2)), np.zeros((4, 3)), 1.0)
    with pytest.raises(ValueError, match="goals"):
        D.shortest_lengths(np.zeros((4, 3)), np.full((4, 3), math.nan), 1.0)
    with pytest.raises(ValueError, match="shape"):
        D.shortest_lengths(np.zeros((4, 3)), np.zeros((5, 3)), 1.0)
    with pytest.raises(ValueError, match="radius"):
        D.shortest_lengths(np.zeros((4, 3)), np.zeros((4, 3)), np.ones(3))
    with pytest.raises(ValueError, match="radius"):
        D.shortest_lengths(np.zeros((4, 3)), np.zeros((4, 3)), -1.0)
    with pytest.raises(ValueError, match="word"):
        D.FAMILY.build((0, 0, 0), (5, 5, 0), {"word": "RLR", "radius": 1.0}, LIM)
    with pytest.raises(ValueError, match="radius"):
        D.FAMILY.build((0, 0, 0), (5, 5, 0), {"word": "LSL", "radius": 0.5}, LIM)
    with pytest.raises(ValueError, match="length"):
        D.FAMILY.lengthen((0, 0, 0), (5, 5, 0), -1.0, LIM)
    with pytest.raises(ValueError, match="s must"):
        D.shortest((0, 0, 0), (5, 5, 0), 1.0).pose([math.nan])


def test_bench_curves_smoke():
    from unison.scripts.bench import bench_curves, main

    lines = []
    out = bench_curves(n_batch=2000, n_pairs=5, n_lengthen=3, repeats=1,
                       families=("dubins", "no_such_family"), print_fn=lines.append)
    assert out["dubins_batch_per_s"] > 0 and out["families"]["dubins"]["shortest_us"] > 0
    assert "no_such_family" in out["skipped"]
    assert any("skipped" in ln for ln in lines)
    args = ["--n-batch", "1000", "--pairs", "2", "--lengthen", "1", "--repeats", "1",
            "--families", "dubins"]
    assert main(["curves", *args]) == 0
    assert main(args) == 0  # curves is the default
    with pytest.raises(SystemExit):
        main(["no_such_bench"])


def test_build_via_is_the_generic_two_leg_path():
    """The compiled two-leg construction gives the path (or the error) of the generic
    ``Family.build_via``: shortest to the waypoint, then the word. The compiled
    words (_via_chain) and the Python ones (_WORD_FN) are the same formulas, the
    same bits on one machine, but libm and numpy may round them differently on
    another, so the two are compared as geometry (tests/geometry.py) to TOL: the
    words' square roots sqrt(d^2 - 4 r^2) turn a last-bit difference into one of
    sqrt(eps) relative at a word's edge of existence, 8 sqrt(eps) covers it (as in
    test_speed_dubins3d.py); elsewhere they agree to ~1e-13. Where two words of the
    first leg tie in length within TOL either is the shortest: then the leg must
    be a valid path of that length and the second leg the same."""
    tol = 8.0 * math.sqrt(EPS)
    fam, lim = D.FAMILY, Limits(kappa_max=1.0)
    rng = np.random.default_rng(7)
    paths = 0
    for _ in range(400):
        a, w, g = (tuple(rng.uniform(-5, 5, 3)) for _ in range(3))
        if rng.random() < 0.1:
            w = a  # an empty first leg
        params = {"word": D.CSC_WORDS[rng.integers(4)], "radius": float(rng.uniform(1, 5))}
        try:
            ref = Family.build_via(fam, a, w, g, params, lim)
        except NoPathError as e:
            with pytest.raises(NoPathError, match=re.escape(str(e))):
                fam.build_via(a, w, g, params, lim)
            continue
        got = fam.build_via(a, w, g, params, lim)
        assert got.kind == ref.kind and len(got.parts) == len(ref.parts)
        assert got.params["waypoint"] == ref.params["waypoint"]
        p2, q2 = got.parts[-1], ref.parts[-1]  # (no first leg where w = a)
        p1, q1 = (got.parts[0], ref.parts[0]) if len(ref.parts) == 2 else (p2, q2)
        # the second leg: the word asked for, at the radius asked for (exact inputs)
        assert p2.params["word"] == q2.params["word"] and p2.params["radii"] == q2.params["radii"]
        assert geometry_gap(p2, q2, 21) <= tol
        assert within(p2.params["segments"], q2.params["segments"], tol)
        if p1.params["word"] != q1.params["word"]:  # a tie of shortest words
            assert abs(p1.length - q1.length) <= tol * max(1.0, q1.length)
            assert is_path_between(p1, a, w, lim.r_min, tol)
            continue
        assert geometry_gap(p1, q1, 21) <= tol
        assert within(p1.params["segments"], q1.params["segments"], tol)
        assert geometry_gap(got, ref, 41) <= tol and within(got._cum, ref._cum, tol)
        assert within(got.max_curvature, ref.max_curvature, tol)
        # outside the path: clamped to its end poses
        s = np.array([-1.0, ref.length + 1.0])
        assert within(got.sample(s)[0], ref.sample(s)[0], tol)
        paths += 1
    assert paths > 200
