"""PettingZoo conformance for every family and both dims, determinism, observation
bounds under adversarial actions, the planner replayed through the codec, and the
reward's reference property."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import unison.envs as envs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pettingzoo.test import (
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    state_test,
)
from pettingzoo.utils.conversions import parallel_to_aec
from unison.envs import ActionCodec, EnvConfig, SimultaneousArrivalEnv, parallel_env
from unison.planners.families import get_family
from unison.planners.scenarios import generate

# seeds whose coordinated plan is quick, so that the matrix stays fast
CASES = {"dubins": (2, 1), "clothoid": (2, 3), "ph": (2, 1), "dubins3d": (3, 3),
         "airplane": (3, 1), "ph3d": (3, 1)}
_SC: dict = {}


def scenario(family: str, n: int = 3, n_threats: int = 0, popup: float = 0.0):
    dim, seed = CASES[family]
    key = (family, n, n_threats, popup)
    if key not in _SC:
        _SC[key] = generate(n, dim=dim, seed=seed, n_threats=n_threats, popup_fraction=popup,
                            safety_radius=0.5, sensor_radius=6.0)
    return _SC[key]


def make(family: str, **kw) -> SimultaneousArrivalEnv:
    sc = kw.pop("scenario", None) or scenario(family)
    return parallel_env(scenario=sc, family=family, **kw)


@pytest.mark.parametrize("family", list(CASES))
@pytest.mark.parametrize("mode", ["continuous", "discrete"])
def test_parallel_api(family, mode):
    # random actions replan about every other step; PH replans cost the most
    cycles = 12 if family.startswith("ph") else 40
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        parallel_api_test(make(family, action_mode=mode), num_cycles=cycles)


@pytest.mark.parametrize("family", list(CASES))
def test_render_and_state(family):
    def fn(render_mode=None):
        return parallel_to_aec(make(family, render_mode=render_mode, render_size=(160, 120)))

    render_test(fn)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        state_test(parallel_to_aec(make(family)), make(family), num_cycles=5)
    env = make(family, render_mode="rgb_array", render_size=(160, 120))
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (120, 160, 3)
    assert img.std() > 0  # something was drawn
    env.close()


@pytest.mark.parametrize("family", ["dubins", "airplane"])
def test_parallel_seed_test(family):
    # pettingzoo 1.27-1.28 stops it after one step: the 200-step test below is ours
    parallel_seed_test(lambda: make(family), num_cycles=10)


def test_max_cycles_on_the_module():
    max_cycles_test(envs)


def test_default_env_is_2d_three_uav_dubins():
    env = parallel_env()
    assert env.config == EnvConfig()
    assert (env.dim, env.config.family, len(env.possible_agents)) == (2, "dubins", 3)
    obs, infos = env.reset(seed=0)
    assert set(obs) == {"uav_0", "uav_1", "uav_2"}
    assert env.plan is not None and env.plan.ok
    assert env.observation_space("uav_0") is env.observation_space("uav_0")
    assert env.action_space("uav_1") is env.action_space("uav_1")
    assert env.action_space("uav_0").shape == (5,)


def test_config_validation_names_the_field():
    for kw, name in (({"n_uavs": 0}, "n_uavs"), ({"dim": 4}, "dim"),
                     ({"family": "ph3d"}, "family"), ({"threats": "some"}, "threats"),
                     ({"dt": -1}, "dt"), ({"max_steps": 2.5}, "max_steps"),
                     ({"action_mode": "x"}, "action_mode"), ({"w_arrival": -1}, "w_arrival"),
                     ({"speed": float("nan")}, "speed"), ({"nonsense": 1}, "unknown"),
                     ({"render_mode": "ansi"}, "render_mode"),
                     ({"sensor_radius": 0.1}, "sensor_radius")):
        with pytest.raises(ValueError, match=name):
            EnvConfig.from_kwargs(**kw)
    assert EnvConfig.from_kwargs(max_cycles=7).max_steps == 7


def _rollout(env, seed, n_steps, rng_seed):
    rng = np.random.default_rng(rng_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(n_steps):
        if not env.agents:
            obs, _ = env.reset()
            out.append(obs)
            continue
        acts = {}
        for a in env.agents:
            x = rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32)
            if rng.random() < 0.8:
                x[0] = -1.0
            acts[a] = x
        out.append(env.step(acts))
    return out, env.state()


def _same(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return a == b or (a != a and b != b)


@pytest.mark.parametrize("family", ["dubins", "airplane"])
def test_determinism_200_steps(family):
    sc = scenario(family, n_threats=0)
    r1, s1 = _rollout(make(family, scenario=sc, max_steps=120), 7, 200, 3)
    r2, s2 = _rollout(make(family, scenario=sc, max_steps=120), 7, 200, 3)
    assert _same(r1, r2) and np.array_equal(s1, s2)


def test_determinism_generated_scenarios():
    e1, e2 = parallel_env(max_steps=60), parallel_env(max_steps=60)
    r1, s1 = _rollout(e1, 11, 200, 4)
    r2, s2 = _rollout(e2, 11, 200, 4)
    assert _same(r1, r2) and np.array_equal(s1, s2)
    assert e1.scenario == e2.scenario


ADVERSARIAL = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32),
                        st.sampled_from([-1.0, 1.0, 0.0, -0.0, 0.1, -0.1, 1e30, -1e30]))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_observations_in_space_for_adversarial_actions(data):
    env = _ADV_ENV
    env.reset(seed=data.draw(st.integers(0, 3)))
    n = env.action_space("uav_0").shape[0]
    for _ in range(data.draw(st.integers(1, 12))):
        if not env.agents:
            break
        acts = {a: np.array(data.draw(st.lists(ADVERSARIAL, min_size=n, max_size=n)),
                            dtype=np.float32) for a in env.agents}
        obs, rew, term, trunc, infos = env.step(acts)
        for a, o in obs.items():
            assert o.dtype == np.float32 and np.all(np.isfinite(o))
            assert env.observation_space(a).contains(o)
            assert np.isfinite(rew[a])
            x = acts[a]
            if not np.all(np.isfinite(x)):
                assert "non-finite" in infos[a]["replan_error"] and not infos[a]["replanned"]
        s = env.state()
        assert env.state_space.contains(s) and np.all(np.isfinite(s))


_ADV_ENV = make("dubins", scenario=scenario("dubins", n_threats=2, popup=0.5), max_steps=80)


@pytest.mark.parametrize("family", list(CASES))
def test_bounds_of_the_action_box(family):
    """Actions at the corners of the box and NaN/inf: in-space observations, and a
    failed replan (if any) keeps the path and says why."""
    env = make(family, max_steps=30)
    env.reset(seed=0)
    n = env.action_space("uav_0").shape[0]
    corners = [np.ones(n), -np.ones(n), np.r_[1.0, -np.ones(n - 1)], np.r_[1.0, np.ones(n - 1)],
               np.full(n, np.nan), np.r_[1.0, np.full(n - 1, np.inf)]]
    for c in corners:
        if not env.agents:
            break
        before = {a: env.world.paths[env.agent_name_mapping[a]] for a in env.agents}
        obs, _, _, _, infos = env.step({a: c.astype(np.float32) for a in env.agents})
        for a in obs:
            assert env.observation_space(a).contains(obs[a])
            if "replan_error" in infos[a]:
                assert env.world.paths[env.agent_name_mapping[a]] is before[a]
                assert not infos[a]["replanned"]


@pytest.mark.parametrize("family", list(CASES))
def test_planner_replayed_through_the_codec(family):
    """initial_plan='shortest', then at step 0 every agent sends the encoded plan
    params: the env reproduces the planner's arrival times (spread < 1e-6 s) with
    no lost separation in free space."""
    sc = scenario(family)
    env = make(family, scenario=sc, initial_plan="shortest")
    env.reset(seed=0)
    pl = env.plan
    fam = get_family(family)
    acts = {}
    for i, a in enumerate(env.possible_agents):
        u = sc.uavs[i]
        c = ActionCodec(fam, u.limits, sc.dim)
        acts[a] = c.encode(pl.paths[i].params, u.start, u.target).astype(np.float32)
    obs, rew, term, trunc, infos = env.step(acts)
    assert all(infos[a]["replanned"] for a in env.possible_agents), infos
    while env.agents:
        keep = {a: -np.ones(env.action_space(a).shape, np.float32) for a in env.agents}
        *_, infos = env.step(keep)
    summ = next(iter(infos.values()))["summary"]
    times = np.array(summ["arrival_times"], dtype=float)
    # float32 actions round the radii to ~1e-7 relative: times within 1e-4 s
    assert np.max(np.abs(times - pl.arrival_time)) < 1e-4 * pl.arrival_time
    assert summ["collisions"] == 0 and summ["intrusions"] == 0
    assert summ["min_separation"] >= 1.0


@pytest.mark.parametrize("family", list(CASES))
def test_replay_exact_in_float64(family):
    """The same replay with float64 actions: arrival times equal the planner's to 1e-6 s."""
    sc = scenario(family)
    env = make(family, scenario=sc, initial_plan="shortest")
    env.reset(seed=0)
    pl = env.plan
    fam = get_family(family)
    acts = {a: ActionCodec(fam, sc.uavs[i].limits, sc.dim).encode(
        pl.paths[i].params, sc.uavs[i].start, sc.uavs[i].target)
        for i, a in enumerate(env.possible_agents)}
    env.step(acts)
    while env.agents:
        *_, infos = env.step({a: -np.ones(env.action_space(a).shape) for a in env.agents})
    summ = next(iter(infos.values()))["summary"]
    times = np.array(summ["arrival_times"], dtype=float)
    assert np.max(np.abs(times - pl.arrival_time)) < 1e-6
    assert summ["spread"] < 1e-6 and summ["collisions"] == 0
    assert summ["reference"]["arrival_time"] == pl.arrival_time


@pytest.mark.parametrize("family", ["dubins", "airplane"])
def test_keeping_the_plan_returns_zero_and_shortest_returns_less(family):
    sc = scenario(family)
    for init in ("planner", "shortest"):
        env = make(family, scenario=sc, initial_plan=init)
        env.reset(seed=0)
        ret = dict.fromkeys(env.possible_agents, 0.0)
        while env.agents:
            _, rew, term, trunc, infos = env.step(
                {a: -np.ones(env.action_space(a).shape, np.float32) for a in env.agents})
            for a, r in rew.items():
                ret[a] += r
            assert len({term[a] for a in term if not env.world.arrived[
                env.agent_name_mapping[a]]} | set()) <= 1
        summ = next(iter(infos.values()))["summary"]
        if init == "planner":
            assert all(abs(r) < 1e-9 for r in ret.values())
            assert summ["arrival_times"] == pytest.approx([env.plan.arrival_time] * 3, abs=1e-9)
        else:
            # shortest paths arrive early: |t_i - T_ref| > 0 for all but the longest
            t = np.array(summ["arrival_times"])
            want = -env.config.w_arrival * np.abs(t - env.plan.arrival_time)
            assert list(ret.values()) == pytest.approx(list(want), abs=1e-9)
            assert min(ret.values()) < 0.0
        assert summ["returns"] == pytest.approx(list(ret.values()), abs=1e-9)


def test_truncation_same_flag_for_all_and_summary():
    env = make("dubins", max_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        obs, rew, term, trunc, infos = env.step({})
    assert not env.agents
    assert all(trunc.values()) and not any(term.values())
    for a in env.possible_agents:
        s = infos[a]["summary"]
        for key in ("arrival_times", "spread", "min_separation", "collisions", "intrusions",
                    "path_lengths", "reference"):
            assert key in s
        assert s["arrival_times"] == [None, None, None]
    # timeout: w_timeout plus the arrival-time estimate, against the reference
    w = env.world
    est = w.t + w.remaining[w.k] / w.speeds
    want = (env._entry["ref_cost"] - env.config.w_arrival * np.abs(est - env.t_ref)
            - env.config.w_timeout)
    assert [rew[a] for a in env.possible_agents] == pytest.approx(list(want), abs=1e-9)


def test_collision_termination_and_penalty():
    """Two UAVs heading at each other along one line: separation is lost, every agent
    terminates at that step, with the penalty and the planner's reference."""
    from unison.planners.scenario import UAV, Scenario

    sc = Scenario((UAV(start=(0, 0, 0), target=(20, 0, 0), safety_radius=0.5, sensor_radius=3),
                   UAV(start=(20, 0.2, np.pi), target=(0, 0.2, np.pi), safety_radius=0.5,
                       sensor_radius=3)))
    env = parallel_env(scenario=sc, initial_plan="shortest", terminate_on_collision=True,
                       n_uavs=2)
    env.reset(seed=0)
    k = 0
    while env.agents:
        obs, rew, term, trunc, infos = env.step({})
        k += 1
    assert all(term.values()) and not any(trunc.values())
    summ = infos["uav_0"]["summary"]
    assert summ["collisions"] >= 1 and summ["min_separation"] < 1.0
    # both at x = k dt from their ends: distance 20 - 2 k dt (and 0.2 laterally) < 1
    d = np.hypot(20 - 2 * k * env.config.dt, 0.2)
    assert d < 1.0 and np.hypot(20 - 2 * (k - 1) * env.config.dt, 0.2) >= 1.0


def test_popup_threats_are_revealed_and_observed():
    dim, seed = CASES["dubins"]
    sc = generate(3, dim=dim, seed=seed, n_threats=2, popup_fraction=1.0, safety_radius=0.5,
                  sensor_radius=2.0)
    env = make("dubins", scenario=sc)
    obs, _ = env.reset(seed=0)
    assert not env.world.visible.any(), "hidden at the start: the sensors do not reach"
    revealed = []
    base = 8 + env.config.k_neighbours * 6  # own block, then K neighbour slots of 6
    while env.agents:
        obs, _, _, _, infos = env.step({})
        for inf in infos.values():
            if "revealed_threats" in inf:
                revealed += inf["revealed_threats"]
        if env.world.visible.any():
            break
    assert revealed, "the generator puts threats on the chords: one must be sensed"
    # the revealing UAV now sees the threat in its threat slots (presence flag)
    flags = [o[base] for o in obs.values()]
    assert max(flags) == 1.0


def test_failed_replan_keeps_the_path_and_reports(monkeypatch):
    """A decoded path that does not exist (NoPathError) or is not flyable: the UAV
    keeps its path and ``replan_error`` says why."""
    from unison.planners.base import NoPathError

    env = make("dubins")
    env.reset(seed=0)
    codec = env.codec("uav_0")
    before = env.current_path("uav_0")

    def no_path(start, goal, decoded, **kwargs):
        raise NoPathError("LSR does not exist here")

    monkeypatch.setattr(codec, "build", no_path)
    go = np.array([1.0, 0.3, -0.3, 0.0, 0.0], np.float32)
    *_, infos = env.step({"uav_0": go})
    assert "LSR does not exist here" in infos["uav_0"]["replan_error"]
    assert env.current_path("uav_0") is before and not infos["uav_0"]["replanned"]

    class Unflyable:
        max_curvature = 99.0

        def is_flyable(self, limits):
            return False

    monkeypatch.setattr(codec, "build", lambda s, g, d, **kwargs: Unflyable())
    *_, infos = env.step({"uav_0": go})
    assert "not flyable" in infos["uav_0"]["replan_error"]
    assert env.current_path("uav_0") is before


def test_replan_from_the_current_pose_reaches_the_target():
    env = make("dubins")
    env.reset(seed=0)
    for _ in range(20):
        env.step({})
    pose = env.current_pose("uav_1")
    *_, infos = env.step({"uav_1": np.array([1.0, 0.3, 0.3, -0.5, 0.0], np.float32)})
    assert infos["uav_1"]["replanned"], infos
    p = env.current_path("uav_1")
    assert p.pose(0.0)[0] == pytest.approx(pose, abs=1e-9)
    tgt = np.array(list(env.scenario.uavs[1].target))
    assert p.pose(p.length)[0][:2] == pytest.approx(tgt[:2], abs=1e-9)
    # the eta is the exact arrival time of the new path: now (step 20) + L / v
    assert infos["uav_1"]["eta"] == pytest.approx(20 * env.config.dt + p.length
                                                  / env.scenario.uavs[1].speed, abs=1e-12)


def test_replay_of_a_plan_through_waypoints():
    """Known threats make the planner route UAVs through waypoints: encoded
    with the waypoint offsets, decoded and rebuilt from the start poses, the env
    reproduces the planner's arrival times with no intrusion or lost separation."""
    sc = generate(3, dim=2, seed=2, n_threats=3, safety_radius=0.5, sensor_radius=6.0)
    env = parallel_env(scenario=sc, initial_plan="shortest")
    env.reset(seed=0)
    pl = env.plan
    assert pl.ok and any("waypoint" in p.params for p in pl.paths)
    acts = {a: env.codec(a).encode(pl.paths[i].params, sc.uavs[i].start, sc.uavs[i].target)
            for i, a in enumerate(env.possible_agents)}
    *_, infos = env.step(acts)
    assert all(infos[a]["replanned"] for a in acts), infos
    for i, a in enumerate(env.possible_agents):
        got, want = env.current_path(a), pl.paths[i]
        assert ("waypoint" in got.params) == ("waypoint" in want.params)
        if "waypoint" in want.params:
            assert got.params["waypoint"] == pytest.approx(want.params["waypoint"], abs=1e-9)
        assert got.length == pytest.approx(want.length, rel=1e-12)
    while env.agents:
        *_, infos = env.step({})
    summ = next(iter(infos.values()))["summary"]
    assert np.max(np.abs(np.array(summ["arrival_times"]) - pl.arrival_time)) < 1e-6
    assert summ["spread"] < 1e-6
    assert summ["collisions"] == 0 and summ["intrusions"] == 0


def test_helpers_before_reset_and_for_unknown_agents_say_what_to_do():
    env = parallel_env(n_uavs=2)
    for call in (lambda: env.codec("uav_0"), lambda: env.current_pose("uav_0"),
                 lambda: env.current_path("uav_0"), env.visible_threats):
        with pytest.raises(ValueError, match="call reset"):
            call()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="agent must be one of"):
        env.codec("uav_7")
    assert env.codec("uav_1").names[0] == "gate"
