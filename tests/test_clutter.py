"""The route pass of the coordinator (issue 17): routes of several waypoints around
threats, tried only where the thesis's replanning leaves conflicts.

Judged by what does not come from the code under test: ``safety.check`` on a
finer grid and the independent verifier (``verify.py``: dense sampling, its own
threat distances), segment distances against dense sampling, and, for the
plans that must not change, the planner with the route pass switched off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from unison.planners import scenarios
from unison.planners.coordination import PlanConfig, plan
from unison.planners.routes import footprints, segment_distance, visibility_routes
from unison.planners.scenario import Circle, Rect
from verify import verify_plan

OFF = PlanConfig(clutter=False)


def _same(a, b) -> bool:
    """Two plans are the same: ok, lengths and every path's params equal."""
    return (a.ok == b.ok and a.lengths == b.lengths
            and [p.params if p is not None else None for p in a.paths]
            == [p.params if p is not None else None for p in b.paths])


# --------------------------------------------------------------------------- geometry


def test_segment_distance_matches_dense_sampling():
    rng = np.random.default_rng(3)
    fp = footprints([Circle((0.0, 0.0), 1.5), Rect((3.0, -1.0), (5.0, 2.0))])
    p0, p1 = rng.uniform(-8, 8, (200, 2)), rng.uniform(-8, 8, (200, 2))
    got = segment_distance(p0, p1, fp)
    t = np.linspace(0.0, 1.0, 20001)
    for k in range(len(p0)):
        pts = p0[k] + t[:, None] * (p1[k] - p0[k])
        # distances computed here from the shapes, not by the module
        dc = np.maximum(np.linalg.norm(pts, axis=1) - 1.5, 0.0)
        g = np.maximum(np.maximum(np.array([3.0, -1.0]) - pts, pts - np.array([5.0, 2.0])), 0)
        dr = np.linalg.norm(g, axis=1)
        assert got[k, 1] == pytest.approx(dc.min(), abs=1e-6)
        assert got[k, 0] == pytest.approx(dr.min(), abs=1e-6)


def test_routes_keep_the_pad_and_go_around():
    threats = [Circle((10.0, 0.0), 2.0), Rect((18.0, -3.0), (21.0, 4.0))]
    pad = 1.5
    routes = visibility_routes((0.0, 0.0), (30.0, 0.0), threats, pad)
    assert len(routes) >= 2  # the shortest, and around the other side
    for r in routes:
        assert np.allclose(r[0], (0.0, 0.0)) and np.allclose(r[-1], (30.0, 0.0))
        s = np.linspace(0.0, 1.0, 2001)[:, None]
        for a, b in zip(r[:-1], r[1:]):
            pts = a + s * (b - a)
            d = np.minimum(threats[0].distance(pts), threats[1].distance(pts))
            assert d.min() >= pad * (1 - 1e-5)
    # a clear chord needs no route
    assert visibility_routes((0.0, 10.0), (30.0, 10.0), threats, pad) == []


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="pad"):
        visibility_routes((0, 0), (1, 1), [Circle((0.5, 0.5), 0.1)], -1.0)
    with pytest.raises(ValueError, match="threats"):
        footprints(["not a threat"])
    with pytest.raises(ValueError, match="clutter"):
        PlanConfig(clutter=1)
    with pytest.raises(ValueError, match="route_margins"):
        PlanConfig(route_margins=(math.nan,))


# --------------------------------------------------------------------------- the plans


def test_route_pass_solves_a_plan_the_thesis_replanning_leaves_failing():
    sc = scenarios.generate(10, seed=100, n_threats=5)
    before = plan(sc, "dubins", config=OFF)
    assert not before.ok and "threat" in before.reason
    p = plan(sc, "dubins")
    assert p.ok, p.reason
    assert p.report["clutter"]["routed_uavs"]
    assert any("route" in q.params for q in p.paths)
    v = verify_plan(p, sc)
    assert v.ok, v.failures


def test_failing_plan_reports_what_remains_and_what_was_tried():
    """A UAV walled in by four known threats (its start clear of them): no pass can
    plan it, and the reason says what each pass left."""
    from unison.planners.scenario import UAV, Scenario

    walls = (Rect((-6.0, -6.0), (6.0, -4.0)), Rect((-6.0, 4.0), (6.0, 6.0)),
             Rect((-6.0, -4.0), (-4.0, 4.0)), Rect((4.0, -4.0), (6.0, 4.0)))
    uavs = (UAV((0.0, 0.0, 0.0), (40.0, 0.0, 0.0), safety_radius=1.0),
            UAV((0.0, 20.0, 0.0), (40.0, 20.0, 0.0), safety_radius=1.0))
    sc = Scenario(uavs, walls)
    p = plan(sc, "dubins", config=PlanConfig(max_growths=1, max_iterations=8))
    assert not p.ok
    assert "meets threat" in p.reason
    assert "thesis replanning" in p.reason and "routes of several waypoints" in p.reason
    assert "placed one by one" in p.reason
    info = p.report["clutter"]
    assert info["first_pass"] and info["route_pass"] and info["prioritized_pass"]
    # the conflicts left, as data, agree with an independent safety check of the paths
    left = p.report["remaining"]
    assert left and any(c.get("uav") == 0 for c in left)
    from unison.planners import safety
    if all(q is not None for q in p.paths):
        fresh = safety.check(list(p.paths), 1.0, sc.threats).conflicts()
        assert len(fresh) == len(left)
    assert 0 in p.report["tried"]
    assert all(L is None or math.isfinite(L) for L in p.lengths)


def _env_scenarios(n: int):
    from unison.envs.arrival_env import SimultaneousArrivalEnv

    for kw in (dict(n_uavs=3, threats="popup", n_threats=2),
               dict(n_uavs=2, threats="popup", n_threats=2),
               dict(n_uavs=3, threats="known", n_threats=2),
               dict(n_uavs=3, threats="mixed", n_threats=2)):
        env = SimultaneousArrivalEnv(family="dubins", **kw)
        for seed in range(n):
            yield kw, env._generate(seed)


@pytest.mark.parametrize("n", [25])
def test_env_plans_are_unchanged(n):
    """The env's scenarios (its own generator arguments): every plan the planner
    without the route pass makes is the plan it makes now."""
    for kw, sc in _env_scenarios(n):
        off = plan(sc, "dubins", config=OFF)
        if off.ok:
            assert _same(plan(sc, "dubins"), off), kw


@pytest.mark.slow
@pytest.mark.parametrize("family", ["dubins", "clothoid", "ph"])
def test_env_plans_are_unchanged_100_seeds(family):
    for kw, sc in _env_scenarios(100):
        off = plan(sc, family, config=OFF)
        if off.ok:
            assert _same(plan(sc, family), off), (kw, family)


@pytest.mark.slow
@pytest.mark.parametrize("family,n", [("dubins", 10), ("clothoid", 10), ("ph", 10),
                                      ("dubins3d", 10), ("ph3d", 10)])
def test_cluttered_plans_pass_the_independent_verifier(family, n):
    dim = 3 if family.endswith("3d") else 2
    for seed in (100, 101, 103):
        sc = scenarios.generate(n, dim=dim, seed=seed, n_threats=5)
        p = plan(sc, family)
        if p.ok:
            v = verify_plan(p, sc)
            assert v.ok, (seed, v.failures)
