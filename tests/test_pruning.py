"""The spatial indexes that replace all-pairs tests find exactly the pairs a plain
all-pairs search finds: box overlaps, the pairs the safety check records and its
conflicts, and the coordinator's replanning screen."""

from __future__ import annotations

import numpy as np
import pytest
from unison.planners import Limits
from unison.planners import safety as S
from unison.planners.coordination import PlanConfig, _Coordinator
from unison.planners.dubins import DubinsFamily
from unison.planners.scenario import UAV, Circle, Rect, Scenario


def all_pairs_overlapping(lo, hi, groups=None):
    """Every pair i < j, one by one: closed boxes meeting on every axis."""
    out = []
    for i in range(len(lo)):
        for j in range(i + 1, len(lo)):
            if groups is not None and groups[i] != groups[j]:
                continue
            if all(lo[i][a] <= hi[j][a] and lo[j][a] <= hi[i][a] for a in range(lo.shape[1])):
                out.append((i, j))
    return out


def random_boxes(rng, n, dim):
    """Boxes of very unequal sizes, some of zero width, some touching exactly."""
    lo = rng.uniform(-20.0, 20.0, (n, dim))
    size = rng.exponential(2.0, (n, dim)) * (rng.random((n, 1)) < 0.9)
    size[rng.random(n) < 0.05] *= 20.0
    touch = rng.integers(0, n, n // 10)
    for a, b in zip(touch[:-1], touch[1:]):  # closed boxes: touching counts as meeting
        lo[b, 0] = lo[a, 0] + size[a, 0]
    return lo, lo + size


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_overlapping_boxes_equal_the_all_pairs_search(rng, dim):
    for n in (1, 2, 7, 60, 250):
        lo, hi = random_boxes(rng, n, dim)
        I, J = S.overlapping_boxes(lo, hi)
        assert list(zip(I.tolist(), J.tolist())) == all_pairs_overlapping(lo, hi)
        groups = rng.integers(0, 4, n)
        I, J = S.overlapping_boxes(lo, hi, groups=groups)
        assert list(zip(I.tolist(), J.tolist())) == all_pairs_overlapping(lo, hi, groups)


@pytest.mark.parametrize("dim", [2, 3])
def test_overlapping_boxes_of_equal_sizes_touching_on_a_lattice(rng, dim):
    # centres exactly the sum of the half-widths apart: the index's bound is tight
    lo = np.stack(np.meshgrid(*[np.arange(5) * 1.5] * dim), axis=-1).reshape(-1, dim)
    lo = np.concatenate([lo, rng.uniform(0.0, 6.0, (40, dim))])
    hi = lo + 1.5
    I, J = S.overlapping_boxes(lo, hi)
    assert list(zip(I.tolist(), J.tolist())) == all_pairs_overlapping(lo, hi)


def test_overlapping_boxes_bad_input_names_the_argument():
    lo = np.zeros((3, 2))
    with pytest.raises(ValueError, match="lo"):
        S.overlapping_boxes(np.zeros(3), lo)
    with pytest.raises(ValueError, match="lo"):
        S.overlapping_boxes(np.full((3, 2), np.nan), lo)
    with pytest.raises(ValueError, match="hi"):
        S.overlapping_boxes(lo, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="hi"):
        S.overlapping_boxes(lo, lo - 1.0)
    with pytest.raises(ValueError, match="groups"):
        S.overlapping_boxes(lo, lo, groups=[0.5, 1.0, 2.0])


def random_dubins_paths(rng, n, box):
    fam = DubinsFamily()
    paths = []
    for _ in range(n):
        s = (*rng.uniform(-box, box, 2), rng.uniform(-np.pi, np.pi))
        g = (*rng.uniform(-box, box, 2), rng.uniform(-np.pi, np.pi))
        paths.append(fam.shortest(s, g, Limits(kappa_max=1.0)))
    return paths


def window_pairs_one_by_one(paths, R, v, window=8):
    """The pairs check() must examine, pair by pair: some time window in which the
    two UAVs' sampled boxes, grown by the radius and half a step of flight, meet."""
    lengths = np.array([p.length for p in paths])
    T = float(np.max(lengths / v))
    step = max(float(R.min()) / 4.0, float(v.max()) * T / 20000.0)
    t = S._grid(T, step / float(v.max()))
    dt = float(t[1] - t[0])
    P = [p.positions(vi * t) for p, vi in zip(paths, v)]
    out = []
    for i in range(len(paths)):
        for j in range(i + 1, len(paths)):
            for a in range(0, max(len(t) - 1, 1), window):
                b = min(a + window, len(t) - 1)
                pi, pj = P[i][a: b + 1], P[j][a: b + 1]
                gi, gj = R[i] + 0.5 * v[i] * dt, R[j] + 0.5 * v[j] * dt
                if np.all(pi.min(axis=0) - gi <= pj.max(axis=0) + gj) and np.all(
                        pj.min(axis=0) - gj <= pi.max(axis=0) + gi):
                    out.append((i, j))
                    break
    return out


@pytest.mark.parametrize("speeds", ["equal", "unequal"])
def test_check_examines_and_fails_the_pairs_of_an_all_pairs_search(rng, speeds):
    for n, box in ((2, 4.0), (12, 10.0), (40, 25.0)):
        paths = random_dubins_paths(rng, n, box)
        R = rng.uniform(0.4, 1.5, n)
        v = np.ones(n) if speeds == "equal" else rng.uniform(0.6, 1.4, n)
        rep = S.check(paths, R, speeds=v)
        assert [(p.i, p.j) for p in rep.pairs] == window_pairs_one_by_one(paths, R, v)
        # every pair by the pairwise functions: a conflict where both the geometric
        # and the equal-time minimum fall below the sum of the radii
        brute = set()
        for i in range(n):
            for j in range(i + 1, n):
                need = R[i] + R[j]
                if (S.min_distance(paths[i], paths[j])[0] < need
                        and S.min_equal_time_separation(paths[i], paths[j], speed_a=v[i],
                                                        speed_b=v[j])[0] < need):
                    brute.add((i, j))
        assert {(c.i, c.j) for c in rep.conflicts()} == brute


def screen_one_by_one(co, i, p):
    """The replanning screen's verdict for every other UAV, no box and no window
    pruning: a conflict where the equal-time separation, sampled at the screen's
    common step or refined between samples, falls below the sum of the radii."""
    u = co.u[i]
    others = [k for k in range(len(co.u)) if k != i and co.u[k].path is not None]
    dt = min(co.u[k].radius for k in [i] + others) / (
        8.0 * max(co.u[k].speed for k in [i] + others))
    end = max(q.length / co.u[k].speed for k, q in [(i, p)] + [(k, co.u[k].path) for k in others])
    times = dt * np.arange(int(np.ceil(end / dt)) + 1)
    hits = []
    for k in others:
        o = co.u[k]
        sampled = np.linalg.norm(p.positions(u.speed * times)
                                 - o.path.positions(o.speed * times), axis=1).min()
        refined = S.min_equal_time_separation(p, o.path, dt, speed_a=u.speed,
                                              speed_b=o.speed)[0]
        if min(sampled, refined) < u.radius + o.radius:
            hits.append(k)
    return hits


def test_replanning_screen_finds_the_conflicts_of_an_all_pairs_search(rng):
    fam = DubinsFamily()
    for n, box in ((6, 6.0), (30, 18.0)):
        uavs = []
        for _ in range(n):
            s = (*rng.uniform(-box, box, 2), rng.uniform(-np.pi, np.pi))
            g = (*rng.uniform(-box, box, 2), rng.uniform(-np.pi, np.pi))
            uavs.append(UAV(s, g, speed=float(rng.uniform(0.7, 1.3)),
                            safety_radius=float(rng.uniform(0.5, 1.5))))
        co = _Coordinator(Scenario(tuple(uavs)), fam, PlanConfig())
        for u in co.u:
            u.path = fam.shortest(u.start, u.goal, u.limits)
        co.u[-1].path = None  # a UAV without a path is never a neighbour
        for i in range(n - 1):
            cand = fam.shortest(co.u[i].goal, co.u[i].start, co.u[i].limits)  # a candidate
            for p in (co.u[i].path, cand):
                want = screen_one_by_one(co, i, p)
                others = [k for k in range(n) if k != i and co.u[k].path is not None]
                assert co._pair_conflicts(i, p, others) == want
                n_hits, meets = co._conflicts_and_partner(i, p, partner=(i + 1) % (n - 1))
                assert n_hits == len(want)
                assert meets == ((i + 1) % (n - 1) in want)


def random_threats(rng, n, span):
    """Rectangles and discs of a few units, anywhere in [-span, span]^2."""
    out = []
    for _ in range(n):
        c = rng.uniform(-span, span, 2)
        out.append(Rect(tuple(c), tuple(c + rng.uniform(0.5, 5.0, 2))) if rng.random() < 0.5
                   else Circle(tuple(c), float(rng.uniform(0.5, 3.0))))
    return out


def test_waypoint_screen_clearances_equal_those_of_every_threat(rng):
    fam = DubinsFamily()
    threats = random_threats(rng, 25, 30.0)
    uavs = tuple(UAV((*rng.uniform(-35.0, 35.0, 2), 0.0), (*rng.uniform(-35.0, 35.0, 2), 1.0))
                 for _ in range(8))
    co = _Coordinator(Scenario(uavs, tuple(threats)), fam, PlanConfig())
    every = _Coordinator(Scenario(uavs, tuple(threats)), fam, PlanConfig())
    n = len(threats)
    # boxes without bounds: no threat is ever passed over
    every._threat_boxes = (np.full((n, 2), -np.inf), np.full((n, 2), np.inf))
    h = np.concatenate([np.linspace(-40.0, 40.0, 81), [0.0]])
    for u, v in zip(co.u, every.u):
        assert np.array_equal(co._clear_profile(u, h), every._clear_profile(v, h))
        for x in h[::4]:  # one offset, as the screen of one candidate asks
            assert co._clear_profile(u, x[None]) == every._clear_profile(v, x[None])


def test_threat_screen_counts_the_threats_of_a_search_over_every_sample(rng):
    fam = DubinsFamily()
    threats = random_threats(rng, 30, 25.0)
    uavs = tuple(UAV((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)) for _ in range(2))
    co = _Coordinator(Scenario(uavs, tuple(threats)), fam, PlanConfig())
    counts = []
    for _ in range(60):
        s = (*rng.uniform(-30.0, 30.0, 2), rng.uniform(-np.pi, np.pi))
        g = (*rng.uniform(-30.0, 30.0, 2), rng.uniform(-np.pi, np.pi))
        p = fam.shortest(s, g, Limits(kappa_max=1.0))
        radius = float(rng.uniform(0.3, 2.0))
        # every threat, every sample: the mean of two neighbouring samples' distances
        # less half a step bounds the distance between them (1-Lipschitz)
        k = max(int(np.ceil(8.0 * p.length / radius)), 1)
        arc = np.linspace(0.0, p.length, k + 1)
        pos = p.positions(arc)
        want = sum(1 for t in threats if (0.5 * (t.distance(pos)[1:] + t.distance(pos)[:-1])).min()
                   - 0.5 * (arc[1] - arc[0]) < radius)
        assert co._threat_conflicts(p, radius) == want
        counts.append(want)
    assert 0 < np.mean(counts) < len(threats)  # the draw has near and far threats
