"""The action codec: closed-form maps, round trips, the planner's params, discrete lattice."""

from __future__ import annotations

import math

import numpy as np
import pytest
from unison.envs import parallel_env
from unison.envs.actions import ActionCodec
from unison.planners.base import Limits, NoPathError
from unison.planners.families import FAMILIES_2D, FAMILIES_3D, get_family
from unison.planners.waypoints import waypoint_pose

ALL = FAMILIES_2D + FAMILIES_3D
LIM = Limits(kappa_max=1.0)


def codec(name: str, **kw) -> ActionCodec:
    fam = get_family(name)
    return ActionCodec(fam, LIM, fam.dim, **kw)


def test_layouts_match_the_issue():
    assert codec("dubins").names == ("gate", "start_turn", "finish_turn", "radius",
                                     "waypoint_offset")
    assert codec("clothoid").names == codec("dubins").names
    assert codec("ph").names == ("gate", "c0", "c5", "waypoint_offset")
    assert codec("dubins3d").names == ("gate", "start_turn", "finish_turn", "radius",
                                       "waypoint_offset", "waypoint_vertical")
    assert codec("airplane").names == codec("dubins3d").names
    assert codec("ph3d").names == ("gate", "word", "m0", "m5", "waypoint_offset",
                                   "waypoint_vertical")


@pytest.mark.parametrize("name", ALL)
def test_log_uniform_map_closed_form(name):
    c = codec(name)
    p = c.param_names[0]
    lo, hi = get_family(name).param_bounds(LIM)[p]
    a = np.zeros(c.size)
    a[0] = 1.0
    i = c.names.index(p)
    for u, want in ((-1.0, lo), (1.0, hi), (0.0, math.sqrt(lo * hi)),
                    (0.5, lo * (hi / lo) ** 0.75)):
        a[i] = u
        got = c.decode(a).params[p]
        assert got == pytest.approx(want, rel=1e-12)


def test_turn_signs_pick_the_words():
    c = codec("dubins")
    for s, f, word in ((0.3, 0.3, "LSL"), (0.3, -0.3, "LSR"), (-0.3, 0.3, "RSL"),
                       (-0.9, -0.9, "RSR"), (0.9, 0.9, "LSL")):  # no CCC word in the family
        assert c.decode([1.0, s, f, 0.0, 0.0]).params["word"] == word


def test_gate_keeps_and_non_finite_is_keep_with_error():
    c = codec("dubins")
    assert c.decode([0.0, 1, 1, 1, 1]).keep and not c.decode([0.0, 1, 1, 1, 1]).error
    assert c.decode([-1.0, 0.2, 0.2, 0.2, 0.2]).keep
    for bad in (np.nan, np.inf, -np.inf):
        for pos in range(5):
            a = np.full(5, 0.5)
            a[pos] = bad
            d = c.decode(a)
            assert d.keep and "non-finite" in d.error
    # huge finite float32 values are clipped, not mistaken for non-finite
    d = c.decode(np.array([3e38, 3e38, 3e38, 3e38, 0.0], dtype=np.float32))
    assert not d.keep and d.params["radius"] == pytest.approx(LIM.radius_max)
    with pytest.raises(ValueError, match="5 components"):
        c.decode([1.0, 0.0])


def test_waypoint_dead_zone_and_scale():
    c = codec("dubins", dead_zone=0.1, waypoint_scale=1.5)
    start, goal = (0.0, 0.0, 0.0), (8.0, 6.0, 0.0)  # chord 10
    assert c.decode([1, .3, .3, 0, 0.099]).waypoint is None
    assert c.decode([1, .3, .3, 0, -0.099]).waypoint is None
    for a, want in ((0.1, 0.0), (1.0, 15.0), (-1.0, -15.0), (0.55, 7.5)):
        d = c.decode([1, .3, .3, 0, a])
        assert c.waypoint_offsets(d, start, goal)[0] == pytest.approx(want, abs=1e-12)
    # the built path passes through waypoint_pose(start, goal, offset)
    d = c.decode([1, .3, .3, -1.0, 0.55])
    path = c.build(start, goal, d)
    wp = waypoint_pose(start, goal, 7.5)
    assert path.params["waypoint"] == pytest.approx(wp, abs=1e-12)
    ss = np.linspace(0.0, path.length, 20001)
    dist = np.hypot(*(path.positions(ss) - np.array(wp[:2])).T)
    assert dist.min() < 1e-2
    assert path.positions(path.length)[0] == pytest.approx([8.0, 6.0], abs=1e-9)


@pytest.mark.parametrize("name", ALL)
def test_encode_decode_round_trip(name):
    fam = get_family(name)
    c = codec(name)
    rng = np.random.default_rng(5)
    bounds = fam.param_bounds(LIM)
    dim = fam.dim
    start = (0.0, 0.0, 0.0) if dim == 2 else (0.0, 0.0, 0.0, 0.0, 0.0)
    goal = (12.0, 5.0, 1.0) if dim == 2 else (12.0, 5.0, 2.0, 1.0, 0.0)
    chord = math.hypot(12.0, 5.0)
    for _ in range(50):
        params = {n: float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
                  for n, (lo, hi) in bounds.items()}
        if fam.words:
            params["word"] = fam.words[rng.integers(len(fam.words))]
        if rng.random() < 0.5:
            params["waypoint_offset"] = float(rng.uniform(-1.4, 1.4) * chord)
            if dim == 3:
                params["waypoint_vertical"] = float(rng.uniform(-0.9, 0.9) * chord)
        a = c.encode(params, start, goal)
        assert a.shape == (c.size,) and np.all(np.abs(a) <= 1.0) and a[0] > 0
        d = c.decode(a)
        for n in fam.param_names:
            assert d.params[n] == pytest.approx(params[n], rel=1e-12)
        if fam.words:
            assert d.params["word"] == params["word"]
        offs = c.waypoint_offsets(d, start, goal)
        if "waypoint_offset" in params:
            assert offs[0] == pytest.approx(params["waypoint_offset"], abs=1e-9)
            if dim == 3:
                assert offs[1] == pytest.approx(params["waypoint_vertical"], abs=1e-9)
        else:
            assert offs is None


@pytest.mark.parametrize("name", ALL)
def test_discrete_lattice(name):
    fam = get_family(name)
    c = codec(name)
    lat = c.lattice()
    n_wp = 3 if fam.dim == 2 else 5
    n_words = max(len(fam.words), 1)
    assert len(lat) == 1 + n_words * 3 ** len(fam.param_names) * n_wp
    assert c.decode(c.discrete_to_continuous(0)).keep
    decoded = [c.decode(row) for row in lat[1:]]
    assert not any(d.keep for d in decoded)
    # every lattice row is a distinct parameter choice
    keys = {(tuple(sorted(d.params.items())), d.waypoint) for d in decoded}
    assert len(keys) == len(decoded)
    for bad in (-1, len(lat), 1.5, "x", np.nan):
        with pytest.raises(ValueError, match="discrete action"):
            c.discrete_to_continuous(bad)


# (dim, seed) with quick plans; the same scenarios as tests/test_env_api.py, whose
# plans the env's process-wide cache then shares
PLAN_CASES = {"dubins": (2, 1), "clothoid": (2, 3), "ph": (2, 1), "dubins3d": (3, 3),
              "airplane": (3, 1), "ph3d": (3, 1)}


@pytest.mark.parametrize("name", list(PLAN_CASES))
def test_planner_params_are_expressible(name):
    """Every path of a coordinated plan, encoded then decoded and rebuilt from its
    start, is the same path (same length, same poses)."""
    from unison.envs.arrival_env import _cached_plan
    from unison.planners.scenarios import generate

    dim, seed = PLAN_CASES[name]
    sc = generate(3, dim=dim, seed=seed, safety_radius=0.5, sensor_radius=6.0)
    pl = _cached_plan(sc, name)
    fam = get_family(name)
    for u, p in zip(sc.uavs, pl.paths):
        c = ActionCodec(fam, u.limits, dim, waypoint_scale=1.5, vertical_scale=1.0)
        a = c.encode(p.params, u.start, u.target)
        q = c.build(u.start, u.target, c.decode(a))
        assert q.length == pytest.approx(p.length, rel=1e-9)
        s = np.linspace(0.0, p.length, 101)
        assert np.max(np.abs(q.positions(s) - p.positions(s))) < 1e-6


@pytest.mark.parametrize("family", ["ph", "clothoid", "dubins"])
def test_flyable_only_refuses_exactly_the_unflyable_waypoint_paths(family):
    """``flyable_only`` raises for a waypoint action exactly when the path built
    without it is not flyable, and otherwise returns the same path."""
    env = parallel_env(n_uavs=2, family=family)
    env.reset(seed=0)
    codec = env.codec("uav_0")
    cur, goal = env.current_pose("uav_0"), env.scenario.uavs[0].target
    rng = np.random.default_rng(2)
    refused = kept = 0
    for _ in range(60):
        a = rng.uniform(-1, 1, codec.size)
        a[0], a[-1] = 1.0, rng.choice([-1, 1]) * rng.uniform(0.2, 1.0)  # a waypoint
        dec = codec.decode(a)
        try:
            full = codec.build(cur, goal, dec)
        except NoPathError:
            continue
        if full.is_flyable(codec.limits):
            fast = codec.build(cur, goal, dec, flyable_only=True)
            assert fast.params == full.params and fast.length == full.length
            kept += 1
        else:
            with pytest.raises(NoPathError, match="not flyable"):
                codec.build(cur, goal, dec, flyable_only=True)
            refused += 1
    # radius families are flyable at every radius in their bounds; PH scalings are not
    assert kept > 0 and (refused > 0 or family != "ph")


@pytest.mark.parametrize("name", ["dubins", "ph", "dubins3d"])
def test_to_decode_leaves_out_only_what_decode_keeps(name):
    """:meth:`ActionCodec.to_decode` (the env's batched test of every agent-step)
    leaves out only actions that :meth:`decode` keeps without an error, and every
    such action given as an array of the codec's shape."""
    from unison.envs.actions import KEEP

    c = codec(name)
    n = c.size
    rng = np.random.default_rng(3)
    cases: list = [None, [-1.0] * n, np.zeros(n), np.full(n, -1.0, np.float32),
                   np.full((1, n), -1.0), np.full(n + 1, -1.0), np.array([-1] * n),
                   np.full(n, np.nan), np.r_[-1.0, np.inf, np.zeros(n - 2)],
                   np.r_[0.0, np.full(n - 1, 7.0)], np.r_[1e-9, np.zeros(n - 1)],
                   np.r_[-1e308, np.full(n - 1, -1e308)]]
    cases += [rng.uniform(-1.5, 1.5, n).astype(dt) for dt in (np.float32, np.float64)
              for _ in range(40)]
    todo = c.to_decode(cases)
    assert todo == sorted(set(todo))
    for p, a in enumerate(cases):
        kept = p not in todo
        if a is None:
            assert not kept
            continue
        try:
            d = c.decode(a)
        except ValueError:
            assert not kept
            continue
        if kept:
            assert d is KEEP, a
        elif type(a) is np.ndarray and a.shape == (n,):
            assert d is not KEEP, a  # an array of the right shape: to_decode decides alone
    assert 0 < len(todo) < len(cases)
