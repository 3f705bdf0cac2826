"""The environment under fire: random and extreme actions over many episodes.

Each episode is played with a mix of random, extreme (all -1 / +1, huge, NaN,
inf) and keep actions while the test records every UAV's position after every
step. Then it checks: no exception, every observation, reward, state and info
number finite, observations inside their space, no agent back after it left, no
UAV faster than its speed, arrivals on the target at a time inside the step that
reported them, and the episode summary recomputed from the recorded trajectory
(arrivals, separations and collisions, threat intrusions with distances computed
here, flown lengths, returns as the sum of the rewards handed out).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from independent import threat_distance
from unison.envs import parallel_env
from unison.planners import Circle

FAMILIES = {"dubins": 2, "clothoid": 2, "ph": 2, "dubins3d": 3, "airplane": 3, "ph3d": 3}
THREATS = ("none", "known", "popup", "mixed")


def all_finite(x, where="") -> None:
    """Every number in a nested info structure is finite (None allowed)."""
    if x is None or isinstance(x, str | bool):
        return
    if isinstance(x, dict):
        for k, v in x.items():
            all_finite(v, f"{where}.{k}")
    elif isinstance(x, list | tuple):
        for k, v in enumerate(x):
            all_finite(v, f"{where}[{k}]")
    elif isinstance(x, int | float | np.integer | np.floating):
        assert math.isfinite(float(x)), f"non-finite {where}: {x!r}"
    elif isinstance(x, np.ndarray):
        assert np.all(np.isfinite(x)), f"non-finite {where}"


def extreme_action(rng: np.random.Generator, space, discrete: bool, p_act: float = 1.0):
    """A random action, or one of the extremes a policy can emit; with probability
    ``1 - p_act`` a keep (replans are the costly part of a step)."""
    if rng.random() >= p_act:
        return 0 if discrete else -np.ones(space.shape[0], dtype=np.float32)
    if discrete:
        return int(rng.choice([0, 0, space.n - 1, rng.integers(space.n)]))
    n = space.shape[0]
    kind = rng.integers(10)
    if kind == 0:
        return np.ones(n, dtype=np.float32)
    if kind == 1:
        return -np.ones(n, dtype=np.float32)
    if kind == 2:
        a = rng.uniform(-1e30, 1e30, n)
        a[0] = 1.0
        return a
    if kind == 3:
        a = np.ones(n)
        a[rng.integers(n)] = rng.choice([np.nan, np.inf, -np.inf])
        return a
    if kind == 4:
        a = np.zeros(n)
        a[0] = 1.0
        return a  # replan with mid-range parameters, no waypoint
    if kind in (5, 6):
        a = space.sample()
        a[0] = -1.0  # keep
        return a
    return space.sample()


def play(env, seed: int, rng: np.random.Generator, extreme: bool = True,
         p_act: float = 1.0) -> dict:
    """One episode with the checks of the module docstring; returns its record."""
    obs, infos = env.reset(seed=seed)
    n = len(env.possible_agents)
    sc = env.scenario
    dim = sc.dim
    idx = env.agent_name_mapping
    discrete = env.config.action_mode == "discrete"
    for a, o in obs.items():
        assert env.observation_space(a).contains(o), (a, o)
    all_finite(infos, "reset infos")
    assert np.all(np.isfinite(env.state()))
    traj = [np.array([env.world.current_pose(i) for i in range(n)])]
    live_before: list[set] = []
    gone: set = set(env.possible_agents) - set(env.agents)
    returns = dict.fromkeys(env.possible_agents, 0.0)
    term_step: dict[str, int] = {}
    arrival: dict[str, float] = {}
    summary = None
    for k in range(1, env.max_steps + 2):
        if not env.agents:
            break
        live = set(env.agents)
        live_before.append(live)
        acts = {a: (extreme_action(rng, env.action_space(a), discrete, p_act) if extreme
                    else env.action_space(a).sample()) for a in env.agents}
        obs, rew, terms, truncs, infos = env.step(acts)
        # the dicts hold exactly the agents that were live
        for d in (obs, rew, terms, truncs, infos):
            assert set(d) == live, (k, set(d), live)
            assert not (set(d) & gone)
        for a in live:
            assert env.observation_space(a).contains(obs[a]), (k, a)
            assert math.isfinite(rew[a]), (k, a, rew[a])
            returns[a] += float(rew[a])
            if terms[a] or truncs[a]:
                term_step[a] = k
                if "arrival_time" in infos[a]:
                    arrival[a] = infos[a]["arrival_time"]
        all_finite(infos, f"step {k} infos")
        assert np.all(np.isfinite(env.state()))
        now = set(env.agents)
        assert now <= live and not (now & gone)
        assert now == {a for a in live if not (terms[a] or truncs[a])}
        gone |= live - now
        traj.append(np.array([env.world.current_pose(i) for i in range(n)]))
        for i in infos.values():
            if "summary" in i:
                summary = i["summary"]
    assert not env.agents, "the episode did not end within max_steps"
    assert summary is not None
    # a step after the end is a no-op
    assert env.step({}) == ({}, {}, {}, {}, {})
    traj = np.array(traj)
    check_summary(env, sc, dim, idx, traj, live_before, returns, term_step, arrival, summary)
    return {"summary": summary, "traj": traj, "returns": returns}


def check_summary(env, sc, dim, idx, traj, live_before, returns, term_step, arrival,
                  summary) -> None:
    cfg = env.config
    dt = cfg.dt
    K = len(live_before)
    n = len(env.possible_agents)
    speeds = np.array([u.speed for u in sc.uavs])
    radii = np.array([u.safety_radius for u in sc.uavs])
    pos = traj[:, :, :dim]
    assert summary["steps"] == K
    # constant speed: no step moves a UAV farther than v dt
    step_len = np.linalg.norm(np.diff(pos, axis=0), axis=2)
    assert np.all(step_len <= speeds * dt * (1 + 1e-9) + 1e-9), step_len.max()
    # arrivals: on the target, at a time inside the step that reported them
    times = summary["arrival_times"]
    for a, i in idx.items():
        if times[i] is None:
            assert a not in arrival
            continue
        assert a in arrival and abs(arrival[a] - times[i]) <= 1e-9 * max(1.0, times[i])
        k = term_step[a]
        assert (k - 1) * dt - 1e-9 <= times[i] <= k * dt + 1e-9, (a, times[i], k)
        tgt = np.array(list(sc.uavs[i].target))[:dim]
        assert np.linalg.norm(pos[k, i] - tgt) <= 1e-6 * max(1.0, float(np.abs(tgt).max()))
        # it stays there
        assert np.allclose(pos[k:, i], pos[k, i], atol=1e-9)
    assert summary["arrived"] == sum(t is not None for t in times)
    # flown lengths: speed times flight time; the recorded polyline is a lower bound
    t_end = K * dt
    flown = [speeds[i] * (times[i] if times[i] is not None else t_end) for i in range(n)]
    np.testing.assert_allclose(summary["path_lengths"], flown, rtol=1e-9, atol=1e-9)
    poly = step_len.sum(axis=0)
    assert np.all(poly <= np.array(flown) * (1 + 1e-9) + 1e-9)
    # separations and collisions at the step points, a pair counting while one flies
    rs = radii[:, None] + radii[None, :]
    min_sep, collisions, intrusions = math.inf, 0, 0
    for k in range(1, K + 1):
        act = np.array([a in live_before[k - 1] for a in env.possible_agents])
        d = np.linalg.norm(pos[k][:, None] - pos[k][None, :], axis=2)
        iu = np.triu_indices(n, 1)
        either = act[iu[0]] | act[iu[1]]
        if either.any():
            min_sep = min(min_sep, float(d[iu][either].min()))
        collisions += int(np.sum((d[iu] < rs[iu]) & either))
        for i in np.nonzero(act)[0]:
            if any(threat_distance(t, pos[k, i][None])[0] < radii[i] for t in sc.threats):
                intrusions += 1
    if n > 1 and math.isfinite(min_sep):
        assert summary["min_separation"] is not None
        assert abs(summary["min_separation"] - min_sep) <= 1e-9 * max(1.0, min_sep)
    assert summary["collisions"] == collisions
    assert summary["intrusions"] == intrusions
    # returns: the rewards handed out, and C_ref - C by the reward's definition
    np.testing.assert_allclose(summary["returns"], [returns[a] for a in env.possible_agents],
                               rtol=1e-9, atol=1e-9)
    ref = np.array(summary["reference"]["cost"])
    np.testing.assert_allclose(np.array(summary["returns"]), ref - np.array(summary["cost"]),
                               rtol=1e-9, atol=1e-9)
    est = np.array(summary["eta"])
    assert abs(summary["spread"] - (est.max() - est.min())) <= 1e-9 * max(1.0, est.max())
    for i in range(n):
        if times[i] is not None:
            assert abs(est[i] - times[i]) <= 1e-9 * max(1.0, times[i])
        else:
            assert est[i] >= t_end - 1e-9


def make_env(family: str, threats: str = "none", mode: str = "continuous",
             n_uavs: int = 3, max_steps: int = 40, dt: float = 1.0, **kw):
    return parallel_env(family=family, dim=FAMILIES[family], threats=threats,
                        n_threats=2, action_mode=mode, n_uavs=n_uavs, max_steps=max_steps,
                        dt=dt, scenario_pool=2, **kw)


# ------------------------------------------------------------------ fast matrix

@pytest.mark.parametrize("family", list(FAMILIES))
@pytest.mark.parametrize("threats", ["none", "mixed"])
def test_random_and_extreme_episodes(family, threats):
    rng = np.random.default_rng(7)
    env = make_env(family, threats, n_uavs=3, max_steps=30)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for ep in range(3):
            play(env, seed=ep, rng=rng)


@pytest.mark.parametrize("family", ["dubins", "ph"])
def test_discrete_extreme_episodes(family):
    rng = np.random.default_rng(8)
    env = make_env(family, "popup", mode="discrete", max_steps=30)
    for ep in range(3):
        play(env, seed=ep, rng=rng)


def test_arrivals_are_recomputed_exactly():
    """Keep actions only: every UAV flies the planner's plan and arrives together
    (dt large enough that the episode ends inside max_steps)."""
    env = make_env("dubins", max_steps=200, dt=1.0)
    env.reset(seed=0)
    T = env.t_ref
    done_at = {}
    k = 0
    while env.agents:
        k += 1
        _, _, terms, truncs, infos = env.step({a: -np.ones(env.action_space(a).shape)
                                              for a in env.agents})
        for a, t in terms.items():
            if t:
                done_at[a] = infos[a]["arrival_time"]
    assert len(done_at) == 3
    np.testing.assert_allclose(list(done_at.values()), T, rtol=1e-9)
    assert k == math.ceil(T / env.config.dt - 1e-9)


def test_single_uav_and_many_uavs():
    rng = np.random.default_rng(9)
    play(make_env("dubins", n_uavs=1, max_steps=30), seed=0, rng=rng)
    play(make_env("dubins", n_uavs=16, max_steps=20), seed=0, rng=rng)


def test_terminate_on_collision_episode():
    rng = np.random.default_rng(10)
    env = make_env("dubins", n_uavs=4, max_steps=40, terminate_on_collision=True,
                   safety_radius=2.0, sensor_radius=8.0)
    for ep in range(3):
        play(env, seed=ep, rng=rng)


def test_malformed_actions_raise_clear_errors():
    env = make_env("dubins")
    env.reset(seed=0)
    a0 = env.agents[0]
    with pytest.raises(ValueError, match="actions must be a dict"):
        env.step([np.zeros(5)])
    with pytest.raises(ValueError, match="action must have"):
        env.step({a0: np.ones(3)})
    denv = make_env("dubins", mode="discrete")
    denv.reset(seed=0)
    for bad in (-1, denv.action_space(a0).n, 2.5, "x"):
        with pytest.raises(ValueError, match="discrete action"):
            denv.step({a0: bad})


def test_non_finite_actions_keep_the_path_and_say_so():
    env = make_env("dubins")
    env.reset(seed=0)
    before = {a: env.current_path(a) for a in env.agents}
    _, rew, _, _, infos = env.step({a: np.full(5, np.nan) for a in env.agents})
    for a in before:
        assert env.current_path(a) is before[a]
        assert "replan_error" in infos[a] and infos[a]["replanned"] is False
        assert math.isfinite(rew[a])


@pytest.mark.parametrize("field, value", [("n_uavs", 0), ("dim", 4), ("family", "ph3d"),
                                          ("dt", 0.0), ("dt", -1.0), ("max_steps", 0),
                                          ("safety_radius", -1.0), ("kappa_max", 0.0),
                                          ("threats", "many"), ("action_mode", "both"),
                                          ("w_arrival", -1.0), ("speed", math.nan)])
def test_bad_config_raises_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        parallel_env(**{field: value})


# ------------------------------------------------------------------ the long sweep

@pytest.mark.slow
def test_ten_thousand_random_episodes():
    """10,000 episodes over every family, both action modes and all threat modes,
    short (max_steps 30, dt 1) on pools of generated scenarios planned once (the
    two action modes share them). A replanning action in 8 % of the agent-steps,
    a keep otherwise: replans dominate a step's cost."""
    rng = np.random.default_rng(2026)
    n_of = {"none": 1, "known": 3, "popup": 2, "mixed": 3}
    combos = [(f, t, m) for f in FAMILIES for t in THREATS
              for m in ("continuous", "discrete")]
    total, per = 10_000, math.ceil(10_000 / len(combos))
    played = 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for f, t, m in combos:
            env = make_env(f, t, mode=m, n_uavs=n_of[t], max_steps=30)
            for _ep in range(per):
                if played >= total:
                    break
                play(env, seed=int(rng.integers(2**31)), rng=rng, p_act=0.08)
                played += 1
    assert played == total


# ------------------------------------------------------------------ the soak script

def test_soak_runs_and_reports():
    import io

    from unison.scripts.soak import rss_bytes, soak

    buf = io.StringIO()
    res = soak(steps=400, warmup=50, samples=3, pool=2, max_steps=40, dt=1.0,
               replan_prob=0.2, out=buf)
    assert res["non_finite"] == 0
    assert res["steps"] == 400 and res["episodes"] >= 1 and res["replans"] > 0
    for k in ("steps_per_s", "rss_start_mb", "rss_end_mb", "slope_mb_per_m_steps"):
        assert math.isfinite(res[k]), k
    # the probe sees memory come and go: 64 MB touched show up in the RSS
    before = rss_bytes()
    block = np.ones(8 << 20)
    assert rss_bytes() - before >= 48 << 20
    del block
    assert "steps/s" in buf.getvalue()


@pytest.mark.parametrize("kw, name", [({"steps": 0}, "steps"), ({"samples": 1}, "samples"),
                                      ({"replan_prob": 2.0}, "replan_prob"),
                                      ({"pool": 0}, "pool"), ({"warmup": -1}, "warmup")])
def test_soak_rejects_bad_arguments(kw, name):
    from unison.scripts.soak import soak

    with pytest.raises(ValueError, match=name):
        soak(**kw)


@pytest.mark.parametrize("mode", ["continuous", "discrete"])
def test_action_mix_draws_what_it_says(mode):
    # The benchmark's action source: uniformly random actions, or a mix in which a
    # fraction p of agent-steps replans (gate open / index > 0) and the rest keep.
    from unison.scripts.actionmix import ActionMix

    env = parallel_env(n_uavs=3, action_mode=mode)
    space = env.action_space("uav_0")
    space.seed(0)
    agents = env.possible_agents
    # banks large enough that the gate share is within 0.03 of 1/2 by > 3.5 sigma
    rand = ActionMix(space, None, np.random.default_rng(0), bank=4096)
    mix = ActionMix(space, 0.25, np.random.default_rng(0), bank=4096)
    acts = [rand.actions(agents) for _ in range(2000)]
    acts_mix = [mix.actions(agents) for _ in range(2000)]
    flat = [x for step in acts for x in step.values()]
    flat_mix = [x for step in acts_mix for x in step.values()]
    assert all(space.contains(x) for x in flat[:300] + flat_mix[:300])

    def replans(x):
        return x != 0 if mode == "discrete" else x[0] > 0.0

    share = np.mean([replans(x) for x in flat])
    share_mix = np.mean([replans(x) for x in flat_mix])
    if mode == "continuous":
        assert abs(share - 0.5) < 0.03       # the gate is uniform on [-1, 1]
    else:
        assert share > 0.95                  # keep is one index of many
    assert abs(share_mix - 0.25) < 0.02
    assert mix.replans == sum(replans(x) for x in flat_mix)
    with pytest.raises(ValueError, match="replan_prob"):
        ActionMix(space, 1.5, np.random.default_rng(0))


# ------------------------------------------------------------ impossible scenarios

def _impossible_scenarios():
    from unison.planners import UAV, Scenario

    kw = dict(safety_radius=0.5, sensor_radius=6.0)
    overlap = Scenario((UAV((0.0, 0.0, 0.0), (20.0, 0.0, 0.0), **kw),
                        UAV((0.0, 0.3, 0.0), (20.0, 5.0, 0.0), **kw)))
    in_threat = Scenario((UAV((0.0, 0.0, 0.0), (20.0, 0.0, 0.0), **kw),
                          UAV((0.0, 5.0, 0.0), (20.0, 5.0, 0.0), **kw)),
                         (Circle((20.0, 0.0), 2.0), Circle((10.0, 5.0), 1.0, known=False)))
    far = Scenario((UAV((0.0, 0.0, 0.0), (300.0, 0.0, 0.0), **kw),
                    UAV((0.0, 5.0, 0.0), (2.0, 5.0, 0.0), **kw)))
    return {"overlapping starts": overlap, "target in a threat": in_threat,
            "unequal distances": far}


@pytest.mark.parametrize("what", list(_impossible_scenarios()))
def test_episodes_on_scenarios_the_planner_cannot_solve(what):
    """The env still resets and plays, with finite numbers and an honest summary."""
    sc = _impossible_scenarios()[what]
    env = parallel_env(scenario=sc, family="dubins", max_steps=40, dt=1.0)
    rng = np.random.default_rng(3)
    for ep in range(2):
        rec = play(env, seed=ep, rng=rng)
        ref = rec["summary"]["reference"]
        assert isinstance(ref["ok"], bool) and isinstance(ref["reason"], str)
        if not ref["ok"]:
            assert ref["reason"]


# ------------------------------------------------------------ extreme configurations

EXTREME_CONFIGS = [
    dict(dt=100.0, max_steps=5), dict(dt=1e-3, max_steps=50),
    dict(speed=1e3, dt=1.0, max_steps=20),
    dict(kappa_max=50.0, safety_radius=0.01, sensor_radius=0.05, max_steps=30, dt=1.0),
    dict(kappa_max=0.05, max_steps=30, dt=5.0),
    dict(k_neighbours=0, m_threats=0, threats="mixed", max_steps=30, dt=1.0),
    dict(n_uavs=1, threats="popup", n_threats=5, max_steps=30, dt=1.0),
    dict(initial_plan="shortest", threats="mixed", max_steps=30, dt=1.0),
    dict(w_arrival=1e12, w_timeout=1e12, max_steps=10), dict(max_steps=1),
    pytest.param(dict(family="clothoid", dt=20.0, max_steps=10, action_mode="discrete"),
                 marks=pytest.mark.slow),
    pytest.param(dict(family="ph3d", dim=3, dt=50.0, max_steps=4), marks=pytest.mark.slow),
    pytest.param(dict(family="airplane", dim=3, speed=100.0, max_steps=10),
                 marks=pytest.mark.slow),
]


@pytest.mark.parametrize("cfg", EXTREME_CONFIGS)
def test_extreme_configurations(cfg):
    """Steps far longer and far shorter than the paths, huge speeds and weights,
    tiny radii, no neighbours observed, one step per episode."""
    env = parallel_env(**cfg)
    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for ep in range(2):
            play(env, seed=ep, rng=rng)


@pytest.mark.parametrize("what", list(_impossible_scenarios()))
def test_planner_agent_on_scenarios_the_planner_cannot_solve(what):
    from unison.agents import PlannerAgent, run_episode

    env = parallel_env(scenario=_impossible_scenarios()[what], family="dubins", max_steps=60,
                       dt=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = run_episode(env, PlannerAgent(env), seed=0)
    assert r["summary"] is not None and r["steps"] <= 60
    assert all(math.isfinite(v) for v in r["returns"].values())
    all_finite(r["summary"], "summary")


def test_action_mix_is_seeded_by_its_rng():
    """Two mixes from equal generators give the same actions (the benchmark's rates
    then compare like with like across processes); the env's space is left alone."""
    from unison.scripts.actionmix import ActionMix

    env = parallel_env(n_uavs=3)
    space = env.action_space("uav_0")
    state = space.np_random.bit_generator.state
    runs = []
    for _ in range(2):
        mix = ActionMix(space, None, np.random.default_rng(4), bank=64)
        runs.append([mix.actions(env.possible_agents) for _ in range(20)])
    for a, b in zip(*runs):
        for agent in a:
            assert np.array_equal(a[agent], b[agent])
    assert space.np_random.bit_generator.state == state


# ------------------------------------------------- decision epochs, routes, residuals

@pytest.mark.parametrize("family", list(FAMILIES))
@pytest.mark.parametrize("reference", ["route", "planner"])
def test_events_mode_survives_extreme_actions(family, reference):
    """Events mode with route and residual actions, under random and extreme actions
    (+-1, +-1e30, NaN, inf): observations in their space, finite rewards, infos and
    states, agents leaving once, and the rewards adding up to the summary's returns
    (the inner steps' rewards are summed, none lost)."""
    rng = np.random.default_rng(11)
    env = make_env(family, "mixed", n_uavs=3, max_steps=40, dt=0.5, decisions="events",
                   decision_interval=3.0, action_reference=reference)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for ep in range(3):
            obs, _ = env.reset(seed=ep)
            total = dict.fromkeys(env.possible_agents, 0.0)
            gone: set = set()
            for _ in range(env.max_steps + 1):
                if not env.agents:
                    break
                live = set(env.agents)
                acts = {a: extreme_action(rng, env.action_space(a), False) for a in live}
                obs, rew, terms, truncs, infos = env.step(acts)
                assert set(obs) == live and not (set(obs) & gone)
                for a in live:
                    assert env.observation_space(a).contains(obs[a]), (family, a)
                    assert math.isfinite(rew[a])
                    total[a] += rew[a]
                all_finite(infos, "events infos")
                assert np.all(np.isfinite(env.state()))
                gone |= live - set(env.agents)
            assert not env.agents
            assert [total[a] for a in env.possible_agents] == pytest.approx(
                env.summary["returns"], abs=1e-9)
