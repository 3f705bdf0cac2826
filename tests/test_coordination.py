"""Tests of the analytical coordinator (thesis algorithms 4.4 and 5.3).

Plans are judged by the independent verifier in ``tests/verify.py`` (dense sampling
through the public Path interface) and by hand-computed cases: straight-line
shortest paths whose lengths are known in closed form.
"""

from __future__ import annotations

import importlib
import math
import re
import sys
from pathlib import Path as FsPath

import numpy as np
import pytest

sys.path.insert(0, str(FsPath(__file__).parent))

from unison.planners import NoPathError, scenarios  # noqa: E402
from unison.planners.base import Family  # noqa: E402
from unison.planners.coordination import Plan, PlanConfig, plan  # noqa: E402
from unison.planners.families import get_family  # noqa: E402
from unison.planners.scenario import UAV, Rect, Scenario  # noqa: E402
from unison.planners.waypoints import triangle_area, waypoint_pose  # noqa: E402
from verify import verify_plan  # noqa: E402


def _family_or_skip(name: str) -> Family:
    try:
        return get_family(name)
    except (ModuleNotFoundError, AttributeError) as e:  # family not landed yet
        pytest.skip(f"family {name} unavailable: {e}")


def _generate(**kw):
    scenarios = pytest.importorskip("unison.planners.scenarios")
    return scenarios.generate(**kw)


def _straight(y: float, length: float, speed: float = 1.0, radius: float = 1.5) -> UAV:
    return UAV(start=(0.0, y, 0.0), target=(length, y, 0.0), speed=speed,
               safety_radius=radius)


# --------------------------------------------------------------------------- hand-computed


def test_reference_is_longest_and_others_lengthened_to_it():
    _family_or_skip("dubins")
    sc = Scenario(uavs=(_straight(0.0, 12.0), _straight(40.0, 25.0), _straight(80.0, 18.0)))
    p = plan(sc, "dubins")
    assert isinstance(p, Plan) and p.ok, p.reason
    # straight poses: the shortest Dubins paths are the chords, so L_ref = 25 (eq. 4.3.2)
    assert p.length == pytest.approx(25.0, rel=1e-12)
    assert p.arrival_time == pytest.approx(25.0, rel=1e-12)
    for path in p.paths:
        assert path.length == pytest.approx(25.0, rel=1e-9)
    assert p.paths[1].length == pytest.approx(25.0, rel=1e-14)  # the reference is untouched
    v = verify_plan(p, sc)
    assert v.ok, str(v)


def test_unequal_speeds_equal_times():
    _family_or_skip("dubins")
    # shortest times 10/1 and 30/2 = 15: T = 15, so UAV 0 flies 15, UAV 1 its 30
    sc = Scenario(uavs=(_straight(0.0, 10.0, speed=1.0), _straight(50.0, 30.0, speed=2.0)))
    p = plan(sc, "dubins")
    assert p.ok, p.reason
    assert p.arrival_time == pytest.approx(15.0, rel=1e-12)
    assert p.paths[0].length == pytest.approx(15.0, rel=1e-9)
    assert p.paths[1].length == pytest.approx(30.0, rel=1e-12)
    assert p.arrival_times == pytest.approx((15.0, 15.0), rel=1e-9)
    v = verify_plan(p, sc)
    assert v.ok, str(v)


def test_head_on_crossing_is_resolved():
    _family_or_skip("dubins")
    pytest.importorskip("unison.planners.safety")
    # both straight, 20 long, meeting at the origin at t = 10: conflict until replanned
    sc = Scenario(uavs=(UAV(start=(0, -10, math.pi / 2), target=(0, 10, math.pi / 2)),
                        UAV(start=(-10, 0, 0), target=(10, 0, 0))))
    p = plan(sc, "dubins")
    assert p.ok, p.reason
    assert p.report["steps"], "a replanning step must have been taken"
    v = verify_plan(p, sc)
    assert v.ok, str(v)
    assert v.figures["separations"][(0, 1)] >= 3.0 - 1e-6


def test_threat_avoided_on_the_smaller_triangle_side():
    _family_or_skip("dubins")
    pytest.importorskip("unison.planners.safety")
    # a wall across the chord, reaching 2 below it and 6 above: the right side
    # (negative offset) gives the smaller triangle with start and target
    sc = Scenario(uavs=(_straight(0.0, 40.0),), threats=(Rect((15.0, -2.0), (25.0, 6.0)),))
    p = plan(sc, "dubins")
    assert p.ok, p.reason
    v = verify_plan(p, sc)
    assert v.ok, str(v)
    par = p.paths[0].params
    assert "waypoint" in par and par["waypoint_offset"] < 0.0
    u = sc.uavs[0]
    left = waypoint_pose(u.start, u.target, 6.0 + 1.5, 2)
    right = waypoint_pose(u.start, u.target, par["waypoint_offset"], 2)
    a, b = list(u.start)[:2], list(u.target)[:2]
    assert triangle_area(a, right[:2], b) < triangle_area(a, left[:2], b)
    # the waypoint itself is at least one safety radius clear of the wall
    wx, wy = par["waypoint"][:2]
    assert -2.0 - wy >= 1.5 - 1e-12 and 15.0 <= wx <= 25.0


def test_popup_threats_are_not_known_to_the_planner():
    _family_or_skip("dubins")
    sc = Scenario(uavs=(_straight(0.0, 40.0),),
                  threats=(Rect((15.0, -2.0), (25.0, 6.0), known=False),))
    p = plan(sc, "dubins")
    assert p.ok, p.reason
    assert p.length == pytest.approx(40.0, rel=1e-12)  # straight through: it cannot know
    assert verify_plan(p, sc).ok


def test_threat_indices_count_in_the_scenario_with_popups_first():
    # A pop-up listed before the known wall: the replanning must still go around the
    # wall (the report's threat index counts in scenario.threats).
    _family_or_skip("dubins")
    wall = Rect((15.0, -2.0), (25.0, 6.0))
    far_popup = Rect((100.0, 100.0), (101.0, 101.0), known=False)
    sc = Scenario(uavs=(_straight(0.0, 40.0),), threats=(far_popup, wall))
    p = plan(sc, "dubins")
    assert p.ok, p.reason
    assert verify_plan(p, sc).ok
    par = p.paths[0].params
    assert "waypoint" in par and par["waypoint_offset"] < 0.0
    wx, wy = par["waypoint"][:2]
    assert -2.0 - wy >= 1.5 - 1e-12 and 15.0 <= wx <= 25.0


class _NoLengthen(Family):
    """Dubins restricted to LSL/RSR and without a lengthening routine of its own:
    between aligned poses neither word can be longer than the chord, so the
    coordinator must take an intermediate waypoint."""

    def __init__(self):
        self.base = get_family("dubins")
        self.name, self.dim = "dubins", 2
        self.words = ("LSL", "RSR")
        self.param_names = self.base.param_names

    def param_bounds(self, limits):
        return self.base.param_bounds(limits)

    def build(self, start, goal, params, limits):
        if params.get("word") not in self.words:
            raise NoPathError(f"word must be one of {self.words}")
        return self.base.build(start, goal, params, limits)

    def shortest(self, start, goal, limits):
        r = limits.r_min
        paths = []
        for w in self.words:
            try:
                paths.append(self.base.build(start, goal, {"word": w, "radius": r}, limits))
            except NoPathError:
                pass
        if not paths:
            raise NoPathError("neither LSL nor RSR exists")
        return min(paths, key=lambda q: q.length)

    def lengthen(self, start, goal, length, limits, rtol=1e-9):
        raise NoPathError("this family does not lengthen")


def test_nearly_aligned_pose_takes_a_waypoint():
    _family_or_skip("dubins")
    sc = Scenario(uavs=(_straight(0.0, 10.0), _straight(60.0, 30.0)))
    p = plan(sc, _NoLengthen())
    assert p.ok, p.reason
    assert "waypoint" in p.paths[0].params
    assert p.paths[0].length == pytest.approx(30.0, rel=1e-9)
    v = verify_plan(p, sc)
    assert v.ok, str(v)


def test_impossible_scenario_is_reported_not_pretended():
    _family_or_skip("dubins")
    pytest.importorskip("unison.planners.safety")
    # one target for both: they meet there at the common arrival time, always
    sc = Scenario(uavs=(UAV(start=(0, 0, 0), target=(30, 0, 0)),
                        UAV(start=(0, 20, 0), target=(30, 0, 0))))
    p = plan(sc, "dubins", max_iterations=6)
    assert not p.ok
    assert p.reason
    assert not verify_plan(p, sc).ok


# ------------------------------------------------------------ the env's clothoid scenarios


def _env_plan(family: str, seed: int):
    envs = pytest.importorskip("unison.envs")
    env = envs.parallel_env(n_uavs=3, family=family, threats="none")
    env.reset(seed=seed)
    return env, env.scenario, env.plan


@pytest.mark.parametrize("seed", [27, 48])
def test_clothoid_free_space_seeds_once_failing_are_planned(seed):
    # Seed 27 needs two UAVs to move together (one steps aside into a conflict
    # that the other then resolves); seed 48's plan clears by 1e-3 only, which the
    # replanning screen rejected until it refined such near misses.
    _family_or_skip("clothoid")
    agents = pytest.importorskip("unison.agents")
    env, sc, p = _env_plan("clothoid", seed)
    assert p.ok, p.reason
    v = verify_plan(p, sc)
    assert v.ok, str(v)
    s = agents.run_episode(env, agents.PlannerAgent(env), seed=seed)["summary"]
    assert s["reference"]["ok"]
    assert s["arrived"] == 3
    assert s["spread"] < 1e-6, s["arrival_times"]
    assert max(abs(t - p.arrival_time) for t in s["arrival_times"]) < 1e-6
    assert s["collisions"] == 0 and s["intrusions"] == 0, s


def _turn_apart_best(sc, i: int, j: int, end: str, horizon: float = 4.0,
                     dt: float = 2e-4) -> float:
    """The largest least distance of UAVs i, j over ``horizon`` after departure
    (``end="start"``) or before arrival (``"target"``, time reversed) among the four
    manoeuvres that turn each UAV to one side at its limits from zero curvature:
    curvature min(sigma s, kappa), integrated step by step (trapezoids)."""
    tracks = []
    t = np.arange(0.0, horizon + 0.5 * dt, dt)
    for k in (i, j):
        u = sc.uavs[k]
        lim = u.limits
        pose = np.array(list(u.start if end == "start" else u.target), float)
        if end == "target":
            pose[2] += math.pi
        s = u.speed * t
        kap = np.minimum(lim.sigma_max * s, lim.kappa_max)
        turn = np.concatenate([[0.0], np.cumsum(0.5 * (kap[1:] + kap[:-1]) * np.diff(s))])
        side = []
        for sign in (1.0, -1.0):
            th = pose[2] + sign * turn
            c, sn = np.cos(th), np.sin(th)
            x = pose[0] + np.concatenate([[0.0], np.cumsum(0.5 * (c[1:] + c[:-1]) * np.diff(s))])
            y = pose[1] + np.concatenate([[0.0], np.cumsum(0.5 * (sn[1:] + sn[:-1]) * np.diff(s))])
            side.append(np.column_stack([x, y]))
        tracks.append(side)
    return max(float(np.linalg.norm(a - b, axis=1).min()) for a in tracks[0] for b in tracks[1])


@pytest.mark.parametrize("seed,end", [(11, "target"), (38, "start"), (44, "target")])
def test_clothoid_scenarios_no_plan_can_fix_are_proven_so(seed, end):
    # UAVs 0 and 2 start (or arrive) 1.6-2.1 apart on converging headings; with
    # curvature ramping from zero at sigma_max = 1, even turning apart at the
    # limits brings them within 0.95-0.99 of each other (safety radii sum 1):
    # the plan is not ok, and says why at once instead of growing in vain.
    _family_or_skip("clothoid")
    from unison.planners.coordination import turn_apart_conflicts

    # the env's scenario of this seed as generated before the generator learnt to
    # redraw such headings (turn_apart=False keeps them)
    env, fixed, _ = _env_plan("clothoid", seed)
    c = env.config
    kw = dict(kappa_max=c.kappa_max, safety_radius=c.safety_radius,
              sensor_radius=c.sensor_radius, speed=c.speed)
    sc_seed = env.scenario_seed
    sc = scenarios.generate(3, seed=sc_seed, turn_apart=False, **kw)
    assert turn_apart_conflicts(sc, "clothoid") == [(0, 2, end)]
    assert turn_apart_conflicts(sc, "dubins") == []
    assert fixed == scenarios.generate(3, seed=sc_seed, **kw)
    assert fixed.uavs != sc.uavs and turn_apart_conflicts(fixed, "clothoid") == []
    p = plan(sc, "clothoid")
    assert not p.ok
    when = "after departure" if end == "start" else "before arrival"
    assert p.reason.startswith("no plan keeps UAVs 0 and 2 apart") and when in p.reason, \
        p.reason
    assert p.report["iterations"] == 0
    bound = float(re.search(r"at most ([0-9.eE+-]+) apart", p.reason).group(1))
    need = sc.uavs[0].safety_radius + sc.uavs[2].safety_radius
    best = _turn_apart_best(sc, 0, 2, end)
    # a proof is a bound: no manoeuvre does better than it, and it is not vacuous
    assert best <= bound + 1e-6 and bound < need
    assert bound - best < 0.01
    # Dubins turns at once: the same scenario is plannable
    p_d = plan(sc, "dubins")
    assert p_d.ok, p_d.reason
    # and the redrawn one is for clothoids
    p_f = plan(fixed, "clothoid")
    assert p_f.ok, p_f.reason


def test_turn_integral_against_quadrature():
    from scipy.integrate import quad
    from unison.planners.coordination import _turn_integral

    rng = np.random.default_rng(5)
    for _ in range(300):
        a, s, k = rng.uniform(0, math.pi), rng.uniform(0, 8), rng.uniform(0.2, 2)
        sg = math.inf if rng.random() < 0.3 else rng.uniform(0.1, 3)
        s1 = k / sg
        d1 = 0.5 * k * s1

        def g(x, k=k, sg=sg, s1=s1, d1=d1):
            return k * x - d1 if x > s1 else 0.5 * sg * x * x

        s_star = (a + d1) / k if a > d1 else math.sqrt(2 * a / sg)
        pts = [x for x in (s1, s_star) if 0 < x < s] or None
        ref = quad(lambda x, a=a, g=g: math.cos(max(a - g(x), 0.0)), 0, s, points=pts,
                   epsabs=1e-13, epsrel=1e-13, limit=200)[0]
        assert float(_turn_integral(a, s, k, sg)) == pytest.approx(ref, abs=1e-11)
    # ahead, all of the distance; straight back with kappa = 1, -sin(s) while the
    # turn lasts (s < pi), then nothing is lost any more: s - pi
    assert float(_turn_integral(0.0, 3.0, 1.0, math.inf)) == pytest.approx(3.0, abs=1e-15)
    assert float(_turn_integral(math.pi, 3.0, 1.0, math.inf)) == pytest.approx(
        -math.sin(3.0), abs=1e-14)
    assert float(_turn_integral(math.pi, 5.0, 1.0, math.inf)) == pytest.approx(
        5.0 - math.pi, abs=1e-14)


def test_params_follow_the_action_codec_contract():
    fam = _family_or_skip("dubins")
    sc = _generate(n_uavs=5, dim=2, seed=3)
    p = plan(sc, "dubins")
    for path in p.paths:
        assert path.params["word"] in fam.words
        lo, hi = fam.param_bounds(sc.uavs[0].limits)["radius"]
        assert lo - 1e-12 <= path.params["radius"] <= hi + 1e-12
        if "waypoint" in path.params:
            assert "waypoint_offset" in path.params
    rep = p.report
    assert rep["iterations"] >= 1
    assert len(rep["uavs"]) == 5
    assert all(set(d) >= {"params", "length"} for d in rep["uavs"])


def test_crowded_fleet_takes_the_common_detour():
    # a lattice of 30 UAVs flying one way: the lengths differ by the jitter, no turn
    # radius lengthens the aligned ones, and one-by-one detours swing into the
    # neighbours; the team's common detour (every waypoint left of its chord) must
    # give a verified plan
    _family_or_skip("dubins")
    sc = _generate(n_uavs=30, dim=2, seed=0)
    p = plan(sc, "dubins")
    assert p.ok, p.reason
    v = verify_plan(p, sc)
    assert v.ok, str(v)
    grows = [s for s in p.report["steps"] if s["action"] == "grow"]
    assert grows, "the team's common length must have grown"
    offsets = [q.params["waypoint_offset"] for q in p.paths if "waypoint" in q.params]
    assert len(offsets) >= 25 and all(o > 0.0 for o in offsets)
    # the common time grew by the formation factor over the longest shortest time
    fam = get_family("dubins")
    longest = max(fam.shortest(u.start, u.target, u.limits).length for u in sc.uavs)
    assert p.arrival_time >= PlanConfig().formation_growth * longest * (1 - 1e-12)


def test_fitted_waypoint_has_the_requested_length():
    # the fitted offset h is solved to the length: compare with the closed form of
    # straight chords, which bounds the via path from below (a path through the
    # waypoint is never shorter than the two chords to and from it)
    _family_or_skip("dubins")
    sc = Scenario(uavs=(_straight(0.0, 40.0), _straight(60.0, 44.0)))
    p = plan(sc, "dubins")  # no turn radius lengthens a straight chord by 4
    assert p.ok, p.reason
    q = p.paths[0]
    assert q.length == pytest.approx(44.0, rel=1e-9)
    h = abs(q.params["waypoint_offset"])
    # straight poses, so the only turns are at the waypoint: the path is a bit
    # longer than the chords, so h sits a bit below the chords' offset
    h_star = 0.5 * math.sqrt(44.0**2 - 40.0**2)
    assert 0.8 * h_star < h < h_star
    assert 2.0 * math.hypot(20.0, h) <= 44.0 + 1e-9
    assert verify_plan(p, sc).ok


def test_fitted_waypoint_work_is_bounded_across_a_jump():
    # the PH family's shortest path through a waypoint jumps where its best shape
    # changes; the fit must not spend hundreds of evaluations bisecting onto the
    # jump (each evaluation is two family calls)
    _family_or_skip("ph")
    sc = _generate(n_uavs=5, dim=2, seed=3)
    p = plan(sc, "ph")
    assert p.ok, p.reason
    assert p.report["family_calls"] < 600
    assert verify_plan(p, sc).ok


# --------------------------------------------------------------------------- bad input


def test_bad_input():
    _family_or_skip("dubins")
    sc = Scenario(uavs=(_straight(0.0, 10.0),))
    with pytest.raises(ValueError, match="family"):
        plan(sc, "bezier")
    with pytest.raises(ValueError, match="max_iterations"):
        plan(sc, "dubins", max_iterations=0)
    with pytest.raises(ValueError, match="rtol"):
        plan(sc, "dubins", rtol=-1.0)
    with pytest.raises(ValueError, match="scenario"):
        plan([1, 2], "dubins")
    with pytest.raises(ValueError, match="growth"):
        PlanConfig(growth=1.0)
    with pytest.raises(ValueError, match="formation_growth"):
        PlanConfig(formation_growth=2.5)
    with pytest.raises(ValueError, match="patience"):
        PlanConfig(patience=0)
    with pytest.raises(ValueError, match="max_local"):
        PlanConfig(max_local=-1)
    if importlib.util.find_spec("unison.planners.dubins3d"):
        with pytest.raises(ValueError, match="3D"):
            plan(sc, "dubins3d")


# --------------------------------------------------------------------------- sweeps


def _sweep(family: str, dim: int, seeds, n_uavs: int = 5, **gen):
    _family_or_skip(family)
    ok = 0
    bad = []
    for seed in seeds:
        sc = _generate(n_uavs=n_uavs, dim=dim, seed=seed, **gen)
        p = plan(sc, family)
        assert all(np.isfinite(p.lengths)) or not p.ok
        if p.ok:
            # the Dubins airplane flies its own constant climb angle from end to end,
            # ignoring the poses' climbs (planners/airplane.py docstring)
            v = verify_plan(p, sc, check_climb=family != "airplane")
            if not v.ok:
                bad.append((seed, str(v)))
            ok += 1
    assert not bad, f"{family}: ok plans failing the verifier: {bad[:3]}"
    return ok


# the default run keeps a few seeds per family, fewer UAVs for the families whose
# paths cost the most to build (PH, 3D Dubins); the full sweeps below are slow
_FAST = {"dubins": (6, 5), "clothoid": (2, 5), "ph": (1, 3),
         "dubins3d": (1, 3), "airplane": (2, 5), "ph3d": (1, 3)}


@pytest.mark.parametrize("family", ["dubins", "clothoid", "ph"])
def test_free_space_sweep_fast_2d(family):
    seeds, n_uavs = _FAST[family]
    assert _sweep(family, 2, range(seeds), n_uavs=n_uavs) >= seeds - (1 if seeds > 5 else 0)


@pytest.mark.parametrize("family", ["dubins3d", "airplane", "ph3d"])
def test_free_space_sweep_fast_3d(family):
    seeds, n_uavs = _FAST[family]
    assert _sweep(family, 3, range(seeds), n_uavs=n_uavs) >= seeds


def test_cluttered_sweep_fast():
    assert _sweep("dubins", 2, range(2), n_threats=3) >= 2


# The sweeps are 200 free-space scenarios per 2D family, 50 per 3D family
# and 100 cluttered ones, at >= 95 % (free) and >= 90 % (cluttered) ok. Dubins and
# the 3D families run at those sizes; clothoid and PH run fewer seeds, at the same
# rates, so that the slow stage stays within its budget (their full-size figures
# were measured by hand).
_SLOW_FREE = {"dubins": 200, "clothoid": 60, "ph": 40,
              "dubins3d": 50, "airplane": 50, "ph3d": 50}
_SLOW_CLUTTERED = {"dubins": 100, "clothoid": 20, "ph": 10}


@pytest.mark.slow
@pytest.mark.parametrize("family", ["dubins", "clothoid", "ph"])
def test_free_space_sweep_2d(family):
    n = _SLOW_FREE[family]
    assert _sweep(family, 2, range(n)) >= math.ceil(0.95 * n)


@pytest.mark.slow
@pytest.mark.parametrize("family", ["dubins3d", "airplane", "ph3d"])
def test_free_space_sweep_3d(family):
    n = _SLOW_FREE[family]
    assert _sweep(family, 3, range(n)) >= math.ceil(0.95 * n)


@pytest.mark.slow
@pytest.mark.parametrize("family", ["dubins", "clothoid", "ph"])
def test_cluttered_sweep(family):
    n = _SLOW_CLUTTERED[family]
    assert _sweep(family, 2, range(n), n_threats=6) >= math.ceil(0.9 * n)
