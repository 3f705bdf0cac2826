"""The small-fleet shortcuts of the turn-apart proof decide as the full search does."""

import math

import numpy as np
import pytest
from unison.planners import coordination as C
from unison.planners.families import get_family
from unison.planners.scenario import UAV, Scenario


def _same(x: float, y: float) -> bool:
    """NaN on both sides, or lengths of two constructions equal to rounding (a sum of
    a few arc and line terms: 1e-12 relative), not bit for bit, on any CPU."""
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    return math.isclose(x, y, rel_tol=1e-12, abs_tol=1e-12)


def _planar_case(fam, rng):
    """A UAV from the origin to a random pose up to 20 away, a random turn bound:
    the UAV, its limits and the family's radius bounds."""
    u = UAV((0.0, 0.0, rng.uniform(-3, 3)),
            (rng.uniform(-6, 20), rng.uniform(-6, 6), rng.uniform(-3, 3)),
            kappa_max=float(rng.uniform(0.3, 2.0)))
    return (u, u.limits, *fam.param_bounds(u.limits)["radius"])


def _close_pairs(n_cases: int, seed: int = 0):
    """Two UAVs departing a few safety radii apart, on random converging headings."""
    rng = np.random.default_rng(seed)
    for _ in range(n_cases):
        d = rng.uniform(1.5, 6.0)
        u1 = UAV((0.0, 0.0, rng.uniform(-1.2, 1.2)), (40.0, 0.0, 0.0),
                 kappa_max=float(rng.uniform(0.5, 2.0)), safety_radius=1.5)
        u2 = UAV((0.0, d, rng.uniform(-1.2, 1.2)), (40.0, rng.uniform(4, 8), 0.0),
                 kappa_max=float(rng.uniform(0.5, 2.0)), safety_radius=1.5,
                 speed=float(rng.uniform(0.8, 1.2)))
        yield Scenario((u1, u2))


def _pair_inputs(sc, fam):
    co = C._Coordinator(sc, get_family(fam), C.PlanConfig())
    sharp = bool(co.fam.sharpness_limited)
    v = np.array([u.speed for u in co.u])
    kap = np.array([u.limits.kappa_max for u in co.u])
    sig = np.array([u.limits.sigma_max if sharp else math.inf for u in co.u])
    A = np.array([list(u.start)[:3] for u in co.u], dtype=float)
    P, H = A[:, :2], A[:, 2]
    E = np.column_stack([np.cos(H), np.sin(H)])
    t_max = 4.0 * float(np.max(1.0 / kap + kap / sig)) / float(v.min())
    ts = t_max * np.arange(1, C._BOUND_TIMES + 1) / C._BOUND_TIMES
    return v, kap, sig, P, E, ts


@pytest.mark.parametrize("fam", ["dubins", "clothoid"])
def test_straight_flight_direction_is_below_a_brute_force_maximum(fam):
    # the skip rests on F at the straight-flight direction being a lower bound of
    # max_m F: against a dense brute-force maximization over directions
    phi = np.linspace(0.0, 2.0 * math.pi, 20_000, endpoint=False)
    m = np.column_stack([np.cos(phi), np.sin(phi)])
    for sc in _close_pairs(12, seed=1):
        v, kap, sig, P, E, ts = _pair_inputs(sc, fam)
        gap = (P[0] - P[1])[None, :] + ts[:, None] * (v[0] * E[0] - v[1] * E[1])[None, :]
        ms = gap / np.linalg.norm(gap, axis=1, keepdims=True)
        low = C._Coordinator._apart_F(ms, ts, P, E, v, kap, sig, 0, 1)
        brute = C._Coordinator._apart_F(m[None, :, :], ts[:, None], P, E, v, kap, sig, 0, 1)
        # F is Lipschitz in the angle (constant |r_i - r_j| + (v_i + v_j) t): the
        # grid's maximum plus half a step of that bounds the maximum from above
        lip = np.linalg.norm(P[0] - P[1]) + (v[0] + v[1]) * ts
        assert np.all(low <= brute.max(axis=1) + lip * math.pi / phi.size + 1e-12)
        # and no less than the straight flights' distance
        assert np.all(low >= np.linalg.norm(gap, axis=1) - 1e-12)


@pytest.mark.parametrize("fam", ["dubins", "clothoid"])
def test_pair_apart_with_lower_bounds_equals_the_full_grid(fam):
    found = 0
    for sc in _close_pairs(60, seed=2):
        v, kap, sig, P, E, ts = _pair_inputs(sc, fam)
        need = 3.0
        gap = (P[0] - P[1])[None, :] + ts[:, None] * (v[0] * E[0] - v[1] * E[1])[None, :]
        ms = gap / np.linalg.norm(gap, axis=1, keepdims=True)
        low = C._Coordinator._apart_F(ms, ts, P, E, v, kap, sig, 0, 1)
        full = C._Coordinator._pair_apart(0, 1, P, E, v, kap, sig, need, ts)
        fast = C._Coordinator._pair_apart(0, 1, P, E, v, kap, sig, need, ts, low)
        assert fast == full
        found += full is not None
    assert found >= 5  # the cases exercise the proof, not only its absence


def test_dubins_build_length_equals_the_built_path():
    # the scan's length without the path object: the same number as build's path,
    # NaN exactly where build raises or its path is not flyable
    from unison.planners.base import Family, NoPathError
    fam = get_family("dubins")
    rng = np.random.default_rng(3)
    seen = {"nan": 0, "len": 0}
    for _ in range(400):
        u, lim, lo, hi = _planar_case(fam, rng)
        word = str(rng.choice(list(fam.words) + ["LRL", "XYZ"]))
        r = float(rng.choice([lo, hi, rng.uniform(lo, hi), 0.5 * lo, 2.0 * hi]))
        params = {"word": word, "radius": r}
        got = fam._scan_length(u.start, u.target, params, lim)
        ref = Family._scan_length(fam, u.start, u.target, params, lim)
        try:
            p = fam.build(u.start, u.target, params, lim)
            want = p.length if p.is_flyable(lim) else math.nan
        except (NoPathError, ValueError):
            want = math.nan
        assert _same(got, want)
        assert _same(ref, want)
        seen["nan" if math.isnan(want) else "len"] += 1
    assert seen["nan"] > 20 and seen["len"] > 100


def test_dubins_build_lengths_scan_equals_one_by_one():
    # the coordinator's ray scan (one word, radii log-spaced over the bounds) in one
    # compiled call: the numbers of _scan_length, NaN where it has NaN
    fam = get_family("dubins")
    rng = np.random.default_rng(6)
    nan_seen = 0
    for _ in range(150):
        u, lim, lo, hi = _planar_case(fam, rng)
        word = str(rng.choice(fam.words))
        ps = [{"word": word, "radius": lo * (hi / lo) ** t} for t in np.linspace(0.0, 1.0, 25)]
        if rng.random() < 0.2:  # mixed or invalid lists take the one-by-one way
            ps[3] = {"word": "LRL", "radius": 0.5 * lo}
        got = fam._scan_lengths(u.start, u.target, ps, lim)
        want = [fam._scan_length(u.start, u.target, p, lim) for p in ps]
        assert len(got) == len(want)
        for x, y in zip(got, want):
            assert _same(x, y)
        nan_seen += sum(math.isnan(y) for y in want)
    assert nan_seen > 0


def test_safety_check_few_paths_equals_the_box_index(monkeypatch):
    # a few paths' window boxes compared pair by pair list what the spatial index
    # lists: the same reports as with the index alone
    from unison.planners import safety
    from unison.planners import scenarios as S
    fam = get_family("dubins")
    for seed in range(12):
        n = 2 + seed % 5
        sc = S.generate(n, seed=seed, n_threats=2, pairing="random" if seed % 2 else "parallel")
        paths = [fam.shortest(u.start, u.target, u.limits) for u in sc.uavs]
        radii = [u.safety_radius for u in sc.uavs]
        fast = safety.check(paths, radii, sc.threats)
        monkeypatch.setattr(safety, "_FEW_PATHS", 0)
        slow = safety.check(paths, radii, sc.threats)
        monkeypatch.setattr(safety, "_FEW_PATHS", 8)
        assert repr(fast) == repr(slow)
        assert [repr(p) for p in fast.pairs] == [repr(p) for p in slow.pairs]


def test_impossible_few_uavs_equals_the_kd_tree(monkeypatch):
    # starts or targets too close: the same first pair and words as with the tree
    from scipy.spatial import cKDTree
    rng = np.random.default_rng(8)
    reasons = set()
    for _ in range(80):
        n = int(rng.integers(2, 7))
        pts = rng.uniform(0.0, 6.0, (n, 2))
        uavs = tuple(UAV((float(x), float(y), 0.0), (float(x) + 40.0, float(y) + rng.uniform(-9, 9),
                                                     0.0), safety_radius=1.0)
                     for x, y in pts)
        sc = Scenario(uavs)
        co = C._Coordinator(sc, get_family("dubins"), C.PlanConfig())
        fast = co.impossible()
        monkeypatch.setattr(C, "_pairs_near", lambda X, r: cKDTree(X).query_pairs(
            r, output_type="ndarray"))
        slow = C._Coordinator(sc, get_family("dubins"), C.PlanConfig()).impossible()
        monkeypatch.undo()
        assert fast == slow
        reasons.add(fast.split(" are ")[0])
    assert len(reasons) > 5


def test_closer_than_equals_the_kd_tree_minimum():
    from unison.planners.scenarios import _closer_than, _min_pair_distance
    rng = np.random.default_rng(9)
    hits = 0
    for _ in range(400):
        n = int(rng.integers(1, 20))
        p = rng.uniform(0.0, 10.0, (n, int(rng.integers(2, 4))))
        d = float(rng.uniform(0.1, 4.0)) if rng.random() < 0.8 else _min_pair_distance(p)
        assert _closer_than(p, d) == (_min_pair_distance(p) < d)
        hits += _closer_than(p, d)
    assert 50 < hits < 350


def test_dubins3d_build_length_equals_the_built_path():
    from unison.planners.base import Family, NoPathError
    fam = get_family("dubins3d")
    rng = np.random.default_rng(10)
    seen = {"nan": 0, "len": 0}
    for _ in range(300):
        kw = {}
        if rng.random() < 0.4:
            kw["max_climb"] = float(rng.uniform(0.05, 0.6))
        if rng.random() < 0.3:
            kw["tau_max"] = float(rng.uniform(0.1, 1.0))
        u = UAV((0.0, 0.0, 0.0, rng.uniform(-3, 3), 0.0),
                (rng.uniform(-5, 25), rng.uniform(-8, 8), rng.uniform(-6, 6),
                 rng.uniform(-3, 3), float(rng.uniform(-0.3, 0.3))),
                kappa_max=float(rng.uniform(0.3, 1.5)), **kw)
        lim = u.limits
        lo, hi = fam.param_bounds(lim)["radius"]
        word = str(rng.choice(list(fam.words) + ["LRL", "XYZ"]))
        r = float(rng.choice([lo, hi, rng.uniform(lo, hi), 0.5 * lo]))
        params = {"word": word, "radius": r}
        got = fam._scan_length(u.start, u.target, params, lim)
        try:
            p = fam.build(u.start, u.target, params, lim)
            want = p.length if p.is_flyable(lim) else math.nan
        except (NoPathError, ValueError):
            want = math.nan
        ref = Family._scan_length(fam, u.start, u.target, params, lim)
        assert _same(got, want)
        assert _same(ref, want)
        seen["nan" if math.isnan(want) else "len"] += 1
    assert seen["nan"] > 20 and seen["len"] > 80
