"""Decision epochs, route actions and residual actions on the planner.

- conformance (PettingZoo's own test utilities) in both decision modes, every
  family, continuous and discrete, absolute and route actions;
- an events-mode step is the sum of the steps it spans: the same episode flown in
  steps mode gives the same summary, and keeping the plan returns exactly 0;
- every event is recomputed here from the scenario, the path objects and the
  threats (not from the env's prediction);
- a route replan through a waypoint arrives at the reference time and passes the
  waypoint; zero keeps; the discrete lattice is ordered by departure;
- the residual's zero is the planner: the same summaries and returns as
  :class:`PlannerAgent`.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, render_test
from pettingzoo.utils.conversions import parallel_to_aec
from unison.agents import KeepAgent, PlannerAgent, RandomAgent
from unison.agents.base import run_episode
from unison.envs import parallel_env
from unison.envs.observations import BOUND, obs_size
from unison.envs.sb3 import ParallelVecEnv
from unison.planners.scenario import UAV, Circle, Scenario
from unison.planners.scenarios import generate

CASES = {"dubins": (2, 1), "clothoid": (2, 3), "ph": (2, 1), "dubins3d": (3, 3),
         "airplane": (3, 1), "ph3d": (3, 1)}
POPUP = {"threats": "popup", "n_threats": 2, "n_uavs": 2}
_SC: dict = {}


def scenario(family: str, n: int = 3, n_threats: int = 2):
    dim, seed = CASES[family]
    key = (family, n, n_threats)
    if key not in _SC:
        _SC[key] = generate(n, dim=dim, seed=seed, n_threats=n_threats, popup_fraction=1.0,
                            safety_radius=0.5, sensor_radius=6.0)
    return _SC[key]


class Zero:
    """The zero action for every agent (route: keep; residual: the planner)."""

    def reset(self, env, observations, infos=None):
        self.env = env

    def act(self, observations):
        return {a: np.zeros(self.env.action_space(a).shape, dtype=np.float32)
                for a in observations}


@pytest.mark.parametrize("family", list(CASES))
@pytest.mark.parametrize("mode,reference", [("continuous", "absolute"), ("discrete", "route"),
                                            ("continuous", "route"),
                                            ("continuous", "planner"),
                                            ("discrete", "planner")])
def test_events_mode_conformance(family, mode, reference):
    env = parallel_env(scenario=scenario(family), family=family, action_mode=mode,
                       decisions="events", decision_interval=2.0, action_reference=reference)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        parallel_api_test(env, num_cycles=30)
    env.reset(seed=1)
    while env.agents:  # observations in their space, finite rewards, the spans reported
        acts = {a: env.action_space(a).sample() for a in env.agents}
        obs, rew, term, trunc, infos = env.step(acts)
        for a in obs:
            assert env.observation_space(a).contains(obs[a]), (a, obs[a])
            assert math.isfinite(rew[a])
            assert infos[a]["inner_steps"] >= 1 and isinstance(infos[a]["events"], list)


@pytest.mark.parametrize("family", ["dubins", "ph3d"])
def test_events_mode_renders(family):
    def fn(render_mode=None):
        return parallel_to_aec(parallel_env(scenario=scenario(family), family=family,
                                            decisions="events", render_mode=render_mode,
                                            render_size=(160, 120)))

    render_test(fn)


@pytest.mark.parametrize("reference", ["absolute", "route", "planner"])
def test_events_mode_is_deterministic_and_vectorizes(reference):
    kw = dict(POPUP, decisions="events", decision_interval=3.0, action_reference=reference)

    def rollout():
        env = parallel_env(**kw)
        agent = RandomAgent(seed=4)
        out = []
        for ep in range(3):
            r = run_episode(env, agent, seed=10 + ep)
            out.append((r["steps"], r["summary"]["returns"], r["summary"]["eta"]))
        return out

    assert rollout() == rollout()  # the same machine and install: bit for bit
    venv = ParallelVecEnv([lambda: parallel_env(**kw)] * 2)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (4, *venv.observation_space.shape)
    for _ in range(20):
        obs, rew, done, infos = venv.step(np.stack([venv.action_space.sample()
                                                    for _ in range(4)]))
        assert np.all(np.isfinite(rew)) and obs.shape[0] == 4
    venv.close()


@pytest.mark.parametrize("family", ["dubins", "clothoid", "dubins3d"])
@pytest.mark.parametrize("reference", ["absolute", "route"])
def test_keeping_returns_exactly_zero_in_both_modes(family, reference):
    for decisions in ("steps", "events"):
        env = parallel_env(scenario=scenario(family, n=3), family=family,
                           decisions=decisions, decision_interval=1.0,
                           action_reference=reference)
        for seed in range(3):
            r = run_episode(env, KeepAgent(), seed=seed)
            assert all(v == 0.0 for v in r["returns"].values()), (decisions, r["returns"])
            assert r["summary"]["returns"] == [0.0] * 3


def test_an_events_step_is_the_sum_of_the_steps_it_spans():
    """The planner flown in both modes: same summary; the rewards of an events-mode
    episode add up to its returns, and its inner steps to the world's steps."""
    for seed in range(6):
        a = parallel_env(**POPUP)
        ra = run_episode(a, PlannerAgent(a), seed=seed)
        b = parallel_env(decisions="events", **POPUP)
        obs, infos = b.reset(seed=seed)
        agent = PlannerAgent(b)
        agent.reset(b, obs, infos)
        spans = dict.fromkeys(b.possible_agents, 0)
        total = dict.fromkeys(b.possible_agents, 0.0)
        decisions = 0
        while b.agents:
            obs, rew, term, trunc, infos = b.step(agent.act(obs))
            decisions += 1
            for x in rew:
                total[x] += rew[x]
                spans[x] += infos[x]["inner_steps"]
        sa, sb = ra["summary"], b.summary
        for key in ("returns", "arrival_times", "collisions", "intrusions", "replans",
                    "steps"):
            assert sa[key] == sb[key], (seed, key, sa[key], sb[key])
        assert [total[x] for x in b.possible_agents] == pytest.approx(sb["returns"],
                                                                      abs=1e-9)
        assert max(spans.values()) == sb["steps"]
        assert decisions <= ra["steps"] / 10, (decisions, ra["steps"])


def _digest(out) -> list:
    """The outputs of a step (or a reset) as comparable values, arrays by bytes."""
    if isinstance(out, dict):
        return [(k, _digest(v)) for k, v in sorted(out.items())]
    if isinstance(out, (list, tuple)):
        return [_digest(v) for v in out]
    if isinstance(out, np.ndarray):
        return [out.dtype.str, out.shape, out.tobytes()]
    if isinstance(out, float):
        return ["float", out.hex()]  # 0.0 and -0.0 differ here
    return [type(out).__name__, repr(out)]


@pytest.mark.parametrize("kw", [
    dict(family="dubins", action_reference="route", action_mode="discrete",
         route_preview=True),
    dict(family="clothoid", action_reference="absolute", action_mode="continuous",
         threats="mixed", n_uavs=3, max_steps=70, terminate_on_collision=True),
    dict(family="dubins3d", dim=3, action_reference="planner", action_mode="discrete",
         decision_interval=0.7, n_uavs=3, blocked_events=True),
])
def test_the_quiet_inner_steps_skipped_in_bulk_change_nothing(kw):
    """An events step skips the inner steps in which nothing happens in bulk; with an
    ``on_world_step`` callback it runs every step in turn. The two give the same
    outputs, bit for bit, and the same world after every step."""
    kw = {**POPUP, "decisions": "events", **kw}
    ticks = []

    def rollout(callback: bool, seed: int) -> tuple[list, int]:
        env = parallel_env(**kw)
        if callback:
            env.on_world_step = lambda e: ticks.append(e.world.k)
        rng = np.random.default_rng(seed)
        out = [_digest(env.reset(seed=seed))]
        while env.agents:
            acts = {}
            for a in env.agents:  # mostly keep: long runs of inner steps
                sp = env.action_space(a)
                if rng.random() < 0.3:
                    acts[a] = (int(rng.integers(sp.n)) if hasattr(sp, "n") else
                               rng.uniform(-1.0, 1.0, sp.shape).astype(np.float32))
            res = env.step(acts)
            w = env.world
            out.append(_digest((res, env.state(), w.k, w.arrived, w.visible,
                                env._min_sep, env._cost, env._collisions,
                                env._intrusions, env.summary)))
        return out, env.world.k

    for seed in range(3):
        ticks.clear()
        a, _ = rollout(False, seed)
        b, k = rollout(True, seed)
        assert a == b, seed
        assert ticks == list(range(1, k + 1))  # the callback saw every step


def _independent_conflict(env, i: int) -> bool:
    """A loss of separation of flying UAV i within the look-ahead, every path kept,
    from the path objects (not the world's tables)."""
    w, sc, cfg = env.world, env.scenario, env.config
    k = w.k
    look = int(math.ceil(cfg.lookahead / cfg.dt - 1e-9))
    end = min(k + look, w.horizon, int(w.arrival_step[i]))
    rows = np.arange(k + 1, end + 1)
    if not rows.size:
        return False

    def pos(j):
        p = w.paths[j]
        s = (rows - w.path_step[j]) * w.speeds[j] * cfg.dt
        return p.positions(np.clip(s, 0.0, p.length))

    mine = pos(i)
    for j in range(sc.n_uavs):
        if j != i:
            d = np.linalg.norm(mine - pos(j), axis=1)
            if np.any(d < sc.uavs[i].safety_radius + sc.uavs[j].safety_radius):
                return True
    return False


def crossing() -> Scenario:
    """Two UAVs whose straight paths cross at the same time (a loss of separation
    that a short look-ahead predicts mid-flight), a third beside them, and two
    pop-up threats on the third's way."""
    u = dict(speed=1.0, kappa_max=0.5, safety_radius=1.0, sensor_radius=6.0)
    return Scenario(uavs=(UAV(start=(0.0, 0.0, 0.0), target=(30.0, 0.0, 0.0), **u),
                          UAV(start=(15.0, -15.0, math.pi / 2), target=(15.0, 15.0, math.pi / 2),
                              **u),
                          UAV(start=(0.0, 20.0, 0.0), target=(30.0, 20.0, 0.0), **u)),
                    threats=(Circle(center=(12.0, 25.0), radius=1.0, known=False),
                             Circle(center=(22.0, 16.0), radius=1.0, known=False)))


def test_events_are_what_happened():
    """Each epoch's events recomputed: a threat revealed in its last inner step, a
    loss of separation newly predicted, the interval elapsed; and no epoch is
    missed: stepping the same actions in steps mode finds an event exactly at
    each epoch's end."""
    interval = 4.0
    seen = set()
    for seed in range(2):
        kw = dict(scenario=crossing(), initial_plan="shortest", lookahead=5.0)
        ev = parallel_env(decisions="events", decision_interval=interval, **kw)
        st = parallel_env(**kw)
        ev.reset(seed=seed)
        st.reset(seed=seed)
        last = 0.0
        prev = {i: _independent_conflict(st, i) for i in range(3)}
        while ev.agents:
            _, _, _, _, infos = ev.step({})
            # the steps-mode twin, one dt at a time, with the same (keep) actions
            while True:
                _, _, _, _, sinf = st.step({})
                now = {i: _independent_conflict(st, i) if a in st.agents else False
                       for i, a in enumerate(st.possible_agents)}
                rev = any("revealed_threats" in x for x in sinf.values())
                flying = [i for i, a in enumerate(st.possible_agents) if a in st.agents]
                want = {}
                for i in flying:
                    names = (["threat"] if rev else []) + (
                        ["conflict"] if now[i] and not prev[i] else [])
                    if st.world.t - last >= interval * (1 - 1e-9):
                        names.append("periodic")
                    if names:
                        want[st.possible_agents[i]] = names
                prev = now
                if want or not st.agents or st.world.k == ev.world.k:
                    break
            assert st.world.k == ev.world.k
            got = {a: infos[a]["events"] for a in ev.agents if infos[a]["events"]}
            assert got == {a: v for a, v in want.items() if a in ev.agents}, (seed, got, want)
            for names in got.values():
                seen.update(names)
            if got:
                last = ev.world.t
    assert seen == {"threat", "conflict", "periodic"}, seen


def test_route_zero_keeps_and_a_waypoint_keeps_the_timing():
    env = parallel_env(decisions="events", action_reference="route", **POPUP)
    rc_names = None
    kept = 0
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        rc_names = env._route_codecs[0].names
        a = env.agents[seed % 2]  # the reference UAV has no slack for a detour
        i = env.agent_name_mapping[a]
        before = env.current_path(a)
        env.step({x: np.zeros(env.action_space(x).shape) for x in env.agents})
        assert env.current_path(a) is before  # zero kept the path
        if a not in env.agents:
            continue
        act = np.zeros(env.action_space(a).shape)
        act[0] = 0.25
        cur = env.current_pose(a)
        _, _, _, _, infos = env.step({a: act})
        path = env.current_path(a)
        if not infos[a]["replanned"]:
            continue
        wp = np.array(path.params["waypoint"])
        # the waypoint is on the path: its pose at the first leg's end
        s1 = path.parts[0].length
        np.testing.assert_allclose(path.pose(np.array([s1]))[0, :2], wp[:2], atol=1e-9)
        # left of the chord by (0.25 - dz) / (1 - dz) * route_scale * chord
        tgt = np.array(list(env.scenario.uavs[i].target))
        chord = np.hypot(*(tgt[:2] - cur[:2]))
        dz, scale = env.config.route_dead_zone, env.config.route_scale
        off = (0.25 - dz) / (1 - dz) * scale * chord
        assert path.params["waypoint_offset"] == pytest.approx(off, rel=1e-12)
        if infos[a]["timing_kept"]:
            kept += 1
            # the replan started at the epoch's time: it arrives at T_ref
            t0 = env.world.path_step[i] * env.config.dt
            assert t0 + path.length / env.scenario.uavs[i].speed == pytest.approx(env.t_ref,
                                                                                  rel=1e-8)
        else:  # no path of that length through the waypoint: the shortest through it
            short = env.family.shortest(path.params["waypoint"], tuple(tgt),
                                        env.codec(a).limits)
            assert path.parts[1].length == pytest.approx(short.length, rel=1e-12)
            assert infos[a]["timing_error"] != 0.0
    assert rc_names == ("waypoint_offset",)
    assert kept >= 3


def test_route_lattice_keeps_first_and_orders_by_departure():
    env = parallel_env(action_mode="discrete", action_reference="route", dim=3)
    env.reset(seed=0)
    lat = env._route_codecs[0].lattice()
    assert env.action_space("uav_0").n == len(lat)
    assert not lat[0].any()
    size = np.abs(lat).max(axis=1)
    assert np.all(np.diff(size) >= 0.0) and np.all(size[1:] > env.config.route_dead_zone)


@pytest.mark.parametrize("decisions,mode", [("steps", "continuous"), ("events", "continuous"),
                                            ("events", "discrete")])
def test_residual_zero_is_the_planner(decisions, mode):
    for seed in range(5):
        a = parallel_env(decisions=decisions, **POPUP)
        ra = run_episode(a, PlannerAgent(a), seed=seed)
        b = parallel_env(decisions=decisions, action_reference="planner", action_mode=mode,
                         **POPUP)
        rb = run_episode(b, Zero(), seed=seed)
        assert rb["summary"] == ra["summary"], seed
        assert rb["returns"] == ra["returns"]


@pytest.mark.parametrize("reference", ["planner", "route"])
def test_returns_against_the_planner_differ_by_the_planners_return(reference):
    """``return_reference="planner"`` measures returns against the planner baseline's
    own episode: the planner (for a residual, its zero action) returns 0, and any
    policy's return is its return against the plan minus the planner's, scenario by
    scenario (a constant per scenario; sums of the same few terms, so within 1e-9)."""
    for seed in range(4):
        plan_env = parallel_env(decisions="events", **POPUP)
        planner = list(run_episode(plan_env, PlannerAgent(plan_env), seed=seed)["returns"].values())
        keep_plan = list(run_episode(plan_env, KeepAgent(), seed=seed)["returns"].values())
        env = parallel_env(decisions="events", action_reference=reference,
                           action_mode="discrete", return_reference="planner", **POPUP)
        keep = list(run_episode(env, KeepAgent(), seed=seed)["returns"].values())
        assert keep_plan == pytest.approx([0.0, 0.0], abs=0.0)
        assert keep == pytest.approx([-r for r in planner], abs=1e-9), seed
        if reference == "planner":
            zero = list(run_episode(env, Zero(), seed=seed)["returns"].values())
            assert zero == pytest.approx([0.0, 0.0], abs=1e-9), seed
    with pytest.raises(ValueError, match="return_reference"):
        parallel_env(return_reference="keep")


def test_residual_overrides_every_planner_decision():
    """Where the planner replans, a gate residual of -1 keeps (the return is then
    the plan's, 0); where it keeps, +1 with an offset replans through a waypoint."""
    overrode = replanned = 0
    for seed in range(12):
        env = parallel_env(decisions="events", action_reference="planner", **POPUP)
        obs, _ = env.reset(seed=seed)
        while env.agents:
            acts = {}
            for x in env.agents:
                r = np.zeros(env.action_space(x).shape)
                r[0], r[1] = 1.0, 0.5
                acts[x] = r
            _, _, _, _, infos = env.step(acts)
            for x, inf in infos.items():
                if inf.get("planner_replans") is False and inf["replanned"]:
                    replanned += 1
                    assert "waypoint_offset" in env.current_path(x).params
        k = run_episode(env, KeepAgent(), seed=seed)
        assert k["summary"]["returns"] == [0.0, 0.0]
        p = parallel_env(decisions="events", **POPUP)
        if any(run_episode(p, PlannerAgent(p), seed=seed)["summary"]["replans"]):
            overrode += 1
    assert replanned > 0 and overrode > 0


def test_new_options_are_validated():
    for kw, what in [({"decisions": "sometimes"}, "decisions"),
                     ({"decision_interval": 0.0}, "decision_interval"),
                     ({"lookahead": -1.0}, "lookahead"),
                     ({"action_reference": "relative"}, "action_reference"),
                     ({"route_preview": True}, "route_preview"),
                     ({"route_dead_zone": 1.0}, "route_dead_zone"),
                     ({"route_params": 1}, "route_params")]:
        with pytest.raises(ValueError, match=what):
            parallel_env(**kw)
    env = parallel_env()
    with pytest.raises(ValueError, match="scenario_seed"):
        env.reset(seed=0, options={"scenario_seed": -3})


def test_a_new_path_through_a_visible_threat_is_a_decision_event():
    """``blocked`` exactly when the path a UAV just chose meets a visible threat:
    recomputed from the path object and the threats' distance functions."""
    seen = {True: 0, False: 0}
    rng = np.random.default_rng(0)
    for seed in range(12):
        env = parallel_env(decisions="events", action_reference="route", threats="known",
                           n_threats=3, n_uavs=2, blocked_events=True)
        env.reset(seed=seed)
        while env.agents:
            acts = {a: rng.uniform(-1, 1, env.action_space(a).shape) for a in env.agents}
            _, _, _, _, infos = env.step(acts)
            for a, inf in infos.items():
                if not inf["replanned"] or a not in env.agents:
                    continue
                i = env.agent_name_mapping[a]
                path, r = env.current_path(a), env.scenario.uavs[i].safety_radius
                # where it was after the first step of dt on the new path
                s0 = env.world.path_s(i) - (inf["inner_steps"] - 1) * env.config.dt * \
                    env.scenario.uavs[i].speed
                s = np.append(np.arange(s0, path.length, r / 8.0), path.length)
                pts = path.positions(s)
                hits = any(float(np.min(t.distance(pts))) < r for t in env.visible_threats())
                blocked = "blocked" in inf["events"]
                off = parallel_env(decisions="events", action_reference="route", n_uavs=2)
                assert not off.config.blocked_events
                # the sampled check may miss a graze shallower than the sampling step
                if blocked != hits:
                    assert blocked and not hits
                    d = min(float(np.min(t.distance(pts))) for t in env.visible_threats())
                    assert d < r * 1.01
                seen[blocked] += 1
                if blocked:
                    assert inf["inner_steps"] == 1
    assert seen[True] > 0 and seen[False] > 0, seen


def test_the_residual_observation_shows_the_planner_decision():
    """The residual's observation ends with what the planner will do at this epoch:
    compared with PlannerAgent's own actions in a twin env with absolute actions."""
    replans = 0
    for seed in range(6):
        a = parallel_env(decisions="events", **POPUP)
        b = parallel_env(decisions="events", action_reference="planner", **POPUP)
        oa, ia = a.reset(seed=seed)
        ob, _ = b.reset(seed=seed)
        agent = PlannerAgent(a)
        agent.reset(a, oa, ia)
        assert b.observation_space("uav_0").shape[0] == a.observation_space("uav_0").shape[0] + 2
        while a.agents:
            acts = agent.act(oa)
            for x in a.agents:
                block = ob[x][-2:]
                dec = a.codec(x).decode(acts[x])
                assert block[0] == (0.0 if dec.keep else 1.0)
                if not dec.keep:
                    replans += 1
                    cur, tgt = a.current_pose(x), np.array(list(a.scenario.uavs[
                        a.agent_name_mapping[x]].target))
                    chord = np.hypot(*(tgt[:2] - cur[:2]))
                    off = a.codec(x).waypoint_offsets(dec, cur, tgt)
                    want = 0.0 if off is None else off[0] / chord
                    assert block[1] == pytest.approx(want, rel=1e-6, abs=1e-6)
            oa, *_ = a.step(acts)
            ob, *_ = b.step({x: np.zeros(2) for x in b.agents})
    assert replans > 0


def _dense_margin(points: list, threats, r: float) -> float:
    """Clearance margin of the polyline ``points`` from ``threats``, sampled 4000
    times per leg (an independent, much finer sampling than the env's)."""
    f = np.linspace(0.0, 1.0, 4001)[:, None]
    pts = np.concatenate([a + f * (b - a) for a, b in zip(points[:-1], points[1:])])
    return min(float(np.min(t.distance(pts))) for t in threats) - r


@pytest.mark.parametrize("family,dim", [("dubins", 2), ("dubins3d", 3)])
def test_route_preview_shows_each_discrete_route(family, dim):
    """Each preview pair is recomputed from the path that the env builds for that
    discrete route action: its waypoint, the UAV's pose and target, the threats'
    distance functions, densely sampled."""
    kw = dict(family=family, dim=dim, n_uavs=2, threats="known", n_threats=3,
              sensor_radius=8.0, decisions="events", action_mode="discrete",
              action_reference="route", route_preview=True)
    env = parallel_env(**kw)
    obs, _ = env.reset(seed=4)
    agent = env.agents[0]
    n_routes = env.action_space(agent).n - 1
    assert n_routes == (8 if dim == 2 else 16)
    preview = obs[agent][-2 * n_routes:].reshape(n_routes, 2)
    w = env.world
    cur = w.pose[0, 0, :dim].copy()
    goal = env.scenario.uavs[0].target.as_array()[:dim]
    r, sr = env.scenario.uavs[0].safety_radius, env.scenario.uavs[0].sensor_radius
    need = w.speeds[0] * env.t_ref
    threats = env.visible_threats()
    assert threats
    probe = parallel_env(**kw)
    for k in range(1, n_routes + 1):
        probe.reset(seed=4)
        probe.step({a: (k if a == agent else 0) for a in probe.agents})
        wp = np.asarray(probe.world.paths[0].params["waypoint"], dtype=float)[:dim]
        legs = np.linalg.norm(wp - cur) + np.linalg.norm(goal - wp)
        # float32 observations of values O(1): 1e-5 is a few of their ulps
        assert preview[k - 1, 1] == pytest.approx((legs - need) / env.l_ref, abs=1e-5)
        exact = _dense_margin([cur, wp, goal], threats, r) / sr
        # the env samples each leg max(R / 2, leg / 256) apart: its minimum is at
        # most half a spacing (1-Lipschitz distances) above the true one
        spacing = max(0.5 * r, max(np.linalg.norm(wp - cur), np.linalg.norm(goal - wp)) / 256)
        slack = 0.5 * spacing / sr + 1e-5
        assert exact - 1e-5 <= preview[k - 1, 0] <= min(exact, BOUND) + slack, (k, exact)
    # the routes differ: the preview tells them apart
    assert np.ptp(preview[:, 0]) > 0.05 and np.ptp(preview[:, 1]) > 0.05


def test_route_preview_without_threats_and_its_validation():
    env = parallel_env(n_uavs=2, threats="none", decisions="events",
                       action_reference="route", route_preview=True)
    obs, _ = env.reset(seed=0)
    for a, o in obs.items():
        assert env.observation_space(a).contains(o)
        assert np.all(o[-16::2] == BOUND)  # no threat visible: clear by the bound
    plain = parallel_env(n_uavs=2, threats="none", decisions="events",
                         action_reference="route")
    assert env.observation_space("uav_0").shape[0] == \
        plain.observation_space("uav_0").shape[0] + 16
    with pytest.raises(ValueError, match="route_preview"):
        parallel_env(route_preview=True)  # absolute actions: nothing to preview
    with pytest.raises(ValueError, match="route_preview"):
        parallel_env(route_preview=1, action_reference="route")


def test_popups_inside_a_sensor_at_reset_are_flagged():
    """A pop-up threat already inside a sensor radius when the episode starts is
    news, as a revealed one is later: the reset observation flags it."""
    seen = {True: 0, False: 0}
    for seed in range(60):
        env = parallel_env(n_uavs=2, threats="popup", n_threats=2, sensor_radius=8.0,
                           decisions="events", action_reference="route")
        obs, _ = env.reset(seed=seed)
        sc = env.scenario
        start = np.array([u.start.as_array()[:2] for u in sc.uavs])
        near = any(not t.known and float(np.min(t.distance(start) - [u.sensor_radius
                                                                    for u in sc.uavs])) <= 0
                   for t in sc.threats)
        flag_col = obs_size(2, env.config.k_neighbours, env.config.m_threats)
        flags = {a: o[flag_col] for a, o in obs.items()}
        assert all(v == float(near) for v in flags.values()), (seed, near, flags)
        seen[near] += 1
    assert seen[True] and seen[False], seen


def test_discrete_residual_keeps_or_flies_a_route_of_the_lattice():
    """Discrete residual: 1 keeps whatever the planner decides (the return is then
    the plan's, 0); k >= 2 flies the route of the discrete route action k - 1, the
    same path as a route env builds for it, from the same pose."""
    kw = dict(decisions="events", action_mode="discrete", **POPUP)
    for seed in range(4):
        env = parallel_env(action_reference="planner", **kw)
        env.reset(seed=seed)
        while env.agents:
            env.step({a: 1 for a in env.agents})
        assert env.summary["returns"] == [0.0, 0.0] and env.summary["replans"] == [0, 0]
    res = parallel_env(action_reference="planner", **kw)
    route = parallel_env(action_reference="route", **kw)
    n = route.action_space("uav_0").n
    assert res.action_space("uav_0").n == n + 1
    for k in (1, n // 2, n - 1):
        res.reset(seed=2)
        route.reset(seed=2)
        _, _, _, _, ri = res.step({a: (k + 1 if a == "uav_0" else 0) for a in res.agents})
        route.step({a: (k if a == "uav_0" else 0) for a in route.agents})
        got, want = res.current_path("uav_0"), route.current_path("uav_0")
        assert ri["uav_0"]["replanned"]
        assert got.params["waypoint"] == want.params["waypoint"]
        # both lengthened to the same arrival time (the planner's is T_ref at the start)
        assert got.length == pytest.approx(want.length, rel=1e-9)
    with pytest.raises(ValueError, match="integer in"):
        res.reset(seed=0)
        res.step({a: n + 1 for a in res.agents})
