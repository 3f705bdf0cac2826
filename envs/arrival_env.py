"""The PettingZoo parallel environment of simultaneous arrival."""

from __future__ import annotations

import math
from bisect import bisect_right
from collections import OrderedDict
from dataclasses import replace
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from unison.planners.base import (
    Limits,
    NoPathError,
    Path,
    Pose2D,
    Pose3D,
    as_pose,
    check_int,
    two_legs,
)
from unison.planners.families import get_family
from unison.planners.waypoints import via, waypoint_at

from .actions import ActionCodec, Decoded, RouteCodec, discrete_index
from .config import EnvConfig
from .observations import ObservationModel, route_preview, state_size
from .rewards import final_cost, reference_costs
from .world import World

# Plans shared by every env of the process (vectorized copies of one env, a test
# matrix): planning is by far the costliest part of a reset, and a plan depends
# only on the scenario and the family. Least recently used first out.
_PLANS: OrderedDict = OrderedDict()
_PLANS_MAX = 32


def _cached_plan(scenario, family: str):
    from unison.planners.coordination import plan as make_plan

    try:
        key = (family, scenario)
        hash(key)
    except TypeError:
        return make_plan(scenario, family)
    p = _PLANS.get(key)
    if p is None:
        p = _PLANS[key] = make_plan(scenario, family)
        while len(_PLANS) > _PLANS_MAX:
            _PLANS.popitem(last=False)
    else:
        _PLANS.move_to_end(key)
    return p


class SimultaneousArrivalEnv(ParallelEnv):
    """
    ## Description

    N constant-speed UAVs fly from their start poses to their targets and must
    arrive at the same time, keeping their safety circles (spheres) apart and out
    of threat regions (the problem of thesis ch. 1.3, eq. 1.3.1 / 5.0.1). Each UAV
    flies a flyable path of a curve family (Dubins, clothoid, PH in 2D; 3D Dubins,
    Dubins airplane, spatial PH in 3D). The analytical coordinator of
    ``planners.coordination`` gives the reference: its plan, computed at reset,
    fixes the reference arrival time ``T_ref``. Agents act by *replanning* their
    path to the target: turn directions, turn radii or PH tangent scalings and an
    optional intermediate waypoint, the parameters the planner itself uses. Pop-up
    threats appear in the observations (and count for replanning) once a UAV's
    sensor radius reaches them; they are physically there from the start.

    ## Action Space

    Continuous (default): ``Box(-1, 1, (n,), float32)``, decoded by
    :class:`~unison.envs.actions.ActionCodec`:
    Dubins/clothoid 2D ``[gate, start_turn, finish_turn, radius, waypoint_offset]``,
    PH 2D ``[gate, c0, c5, waypoint_offset]``, 3D families add
    ``waypoint_vertical`` (ph3d: ``[gate, word, m0, m5, ...]``, its words the
    free-angle choices of the quaternion preimage). ``gate <= 0`` keeps the current
    path; ``gate > 0`` replans from the current pose to the target. Radii and
    scalings are log-uniform on the family's ``param_bounds``; ``|waypoint_offset|
    < waypoint_dead_zone`` means no waypoint, beyond it the lateral offset grows
    linearly to ``waypoint_scale`` times the chord to the target.
    Discrete: ``Discrete(n)``, 0 = keep, 1.. a lattice of the same parameters
    (``ActionCodec.lattice``).

    Route actions (``action_reference="route"``, :class:`~unison.envs.actions.RouteCodec`):
    ``Box(-1, 1)`` of ``[waypoint_offset]`` (3D: ``+ waypoint_vertical``; with
    ``route_params`` the family's parameters follow). Zero keeps the path; past
    ``route_dead_zone`` the UAV replans from its pose through a waypoint that far
    beside the chord to its target (at most ``route_scale`` times the chord), and
    the env lengthens the new path so that the UAV still arrives at ``T_ref``
    (the planner's phase 2); where no path of that length exists, it flies the
    shortest through that route and ``infos[agent]["timing_kept"]`` is False.
    Discrete: 0 keeps, then waypoints by increasing departure.

    Residual actions (``action_reference="planner"``): ``[gate, waypoint_offset,
    ...]``, a correction of what :class:`~unison.envs.baseline.PlannerBaseline`
    decides at this step; zero is the planner's own action, exactly. ``gate``
    beyond +-0.5 turns the planner's keep into a replan or its replan into a
    keep; the offsets move the planner's waypoint, the timing kept as above.
    Discrete: ``Discrete(n + 1)``, 0 the planner's action, 1 keep the current
    path, then the ``n - 1`` routes of the discrete route actions (from the UAV's
    pose, not moved from the planner's waypoint), timed to the planner's arrival
    time.

    If the decoded path does not exist (``NoPathError``) or is not flyable, the UAV
    keeps its current path and ``infos[agent]["replan_error"]`` says why. An action
    with a NaN or inf component is treated as *keep* and reported the same way;
    finite values are clipped to [-1, 1].

    ## Observation Space

    ``Box(float32)`` of fixed length, documented component by component in
    :mod:`unison.envs.observations`: own pose relative to the target (target
    frame), heading error, remaining path length, arrival-time error against
    ``T_ref``, current curvature, elapsed time; the ``k_neighbours`` nearest UAVs
    and the ``m_threats`` nearest known or revealed threats inside the sensor
    radius (padded, with presence flags). ``state()`` gives the global picture
    (all UAVs and threats) in ``state_space``.

    With ``path_observations`` a path block follows: event flags, the remaining
    path's clearance from each visible threat and the separation predicted from
    each neighbour along both remaining paths (what the planner decides from);
    ``route_preview`` (route and residual actions) adds, for each discrete route
    action, its route's clearance from the visible threats and its length against
    the timing (a polyline through its waypoint); residual actions add the
    planner's decision. ``predicted_conflict_pairs()`` exposes the same prediction.

    ## Rewards

    See :mod:`unison.envs.rewards`: per step ``-w_separation`` while the UAV's
    separation to another is lost, ``-w_intrusion`` while its safety circle meets
    a threat, ``-w_replan`` per accepted replan; on its last step
    ``C_ref - w_arrival |t_arrival - T_ref| (- w_timeout if it did not arrive)``,
    where ``C_ref`` is the cost the planner's plan incurs under the same terms.
    An episode return is ``C_ref - C``: positive exactly when the policy beat the
    planner's plan; keeping that plan (``initial_plan="planner"``) returns 0.
    With ``return_reference="planner"``, ``C_ref`` is instead the cost of the
    planner baseline's own episode in the scenario, so the planner returns 0 (a
    baseline for training residuals: the two differ by a constant per scenario).

    ## Starting State

    The scenario is ``config.scenario`` or, when None, ``planners.scenarios.generate``
    with a seed drawn from the env's generator (seeded by ``reset(seed=...)``).
    With ``initial_plan="planner"`` every UAV starts on the coordinated plan; with
    ``"shortest"`` on its family's shortest flyable path to its target.

    ## Decisions

    ``decisions="steps"``: one ``step`` is one ``dt``. ``decisions="events"``: one
    ``step`` applies the actions, then runs steps of ``dt`` until a decision event
    of a UAV still flying (a threat revealed; a loss of separation newly
    predicted within ``lookahead``; ``decision_interval`` elapsed; optionally a
    new path still meeting a visible threat) or until every agent has ended. The
    rewards of those steps are summed, so a return is the same ``C_ref - C``;
    ``infos[agent]["events"]`` names the events, ``["inner_steps"]`` the steps
    spanned. An agent that ends on the way is reported at the end of the step.

    ## Episode End

    A UAV that arrives is terminated and leaves ``env.agents``; its arrival time is
    exact (interpolated inside the step). The episode ends when all have arrived
    (terminated), or, with ``terminate_on_collision``, at the first lost separation
    (all remaining terminated), or at ``max_steps`` (all remaining truncated; a UAV
    arriving in that very step is terminated and truncated). The last step's
    ``infos[agent]["summary"]`` holds ``arrival_times`` (None for a UAV that did not
    arrive), ``eta`` (arrival or estimated arrival times), ``spread`` (max - min of
    ``eta``), ``min_separation`` (over the step points), ``collisions`` (pair-steps
    of lost separation), ``intrusions`` (UAV-steps), ``path_lengths`` (flown),
    ``replans``, ``cost``, ``returns`` and ``reference`` (the same figures for the
    planner's plan flown unchanged, plus its ``arrival_time``, ``ok``, ``reason``).
    Every step's ``infos[agent]`` has ``eta``, ``lost_separation``, ``intrusion``,
    ``replanned``, and when relevant ``replan_error``, ``arrival_time``,
    ``revealed_threats``.

    ## Arguments

    Every field of :class:`~unison.envs.config.EnvConfig` as a keyword (``max_cycles``
    is an alias of ``max_steps``), or ``config=EnvConfig(...)``:

    ```python
    >>> from unison.envs import parallel_env
    >>> env = parallel_env(n_uavs=3, family="dubins", threats="popup", n_threats=2)
    >>> obs, infos = env.reset(seed=0)
    ```
    """

    metadata = {"name": "unison_arrival_v0", "render_modes": ["human", "rgb_array"],
                "render_fps": 10, "is_parallelizable": True}

    def __init__(self, config: EnvConfig | None = None, **kwargs: Any):
        self.config = cfg = EnvConfig.from_kwargs(config=config, **kwargs)
        self.family = get_family(cfg.family)
        self.dim = cfg.dim
        self.render_mode = cfg.render_mode
        self.possible_agents = [f"uav_{i}" for i in range(cfg.n_uavs)]
        self.agent_name_mapping = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self.max_steps = cfg.max_steps
        self._codec_template = self._make_codec(Limits(kappa_max=cfg.kappa_max))
        self._discrete = cfg.action_mode == "discrete"
        self._reference = cfg.action_reference
        self._events_mode = cfg.decisions == "events"
        self._look_steps = max(int(math.ceil(cfg.lookahead / cfg.dt - 1e-9)), 1)
        template = (self._codec_template if self._reference == "absolute"
                    else self._make_route_codec(self._codec_template))
        # the preview's routes: the discrete route actions after keep, decoded
        self._preview_routes = ([template.decode(r) for r in template.lattice()[1:]]
                                if cfg.route_preview else [])
        self._obs_model = ObservationModel(cfg.dim, cfg.n_uavs, cfg.n_threats,
                                           cfg.k_neighbours, cfg.m_threats,
                                           path=cfg.path_observations,
                                           planner=cfg.action_reference == "planner",
                                           preview=len(self._preview_routes))
        self._obs_spaces = {a: spaces.Box(self._obs_model.low, self._obs_model.high,
                                          dtype=np.float32) for a in self.possible_agents}
        if cfg.action_mode == "continuous":
            n = template.size
            self._act_spaces = {a: spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)
                                for a in self.possible_agents}
        else:
            # residual: the planner's action, keep, then the route lattice after keep
            n = template.n_discrete + (1 if self._reference == "planner" else 0)
            self._act_spaces = {a: spaces.Discrete(n) for a in self.possible_agents}
        self.state_space = spaces.Box(self._obs_model.state_low, self._obs_model.state_high,
                                      dtype=np.float32)
        assert self.state_space.shape == (state_size(cfg.dim, cfg.n_uavs, cfg.n_threats),)
        self._np_random: np.random.Generator | None = None
        self._planner_twin: SimultaneousArrivalEnv | None = None
        self._plan_cache: OrderedDict = OrderedDict()
        self._renderer = None
        self.scenario = None
        self.plan = None
        self.world: World | None = None
        self.summary: dict | None = None
        self._codecs: list[ActionCodec] | None = None
        self._route_codecs: list[RouteCodec] | None = None
        self._baseline = None
        #: called with the env after every step of ``dt`` (events mode: inside
        #: ``step``), e.g. to draw video frames at simulation time, not at decisions
        self.on_world_step = None

    # -- PettingZoo API -------------------------------------------------------------

    @property
    def max_cycles(self) -> int:
        """Alias of ``max_steps`` (PettingZoo's test utilities set it)."""
        return self.max_steps

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"max_cycles must be an integer >= 1, got {value!r}")
        self.max_steps = int(value)

    @property
    def np_random(self) -> np.random.Generator:
        """The generator that draws each reset's scenario (seeded by ``reset(seed=...)``,
        the only randomness of the env). To replay the following resets, save
        ``env.np_random.bit_generator.state`` and set it back later, or assign a
        ``numpy.random.Generator`` (a saved copy); assigning anything else raises
        ``ValueError``."""
        if self._np_random is None:
            self._np_random, _ = seeding.np_random(None)
        return self._np_random

    @np_random.setter
    def np_random(self, value: np.random.Generator) -> None:
        if not isinstance(value, np.random.Generator):
            raise ValueError(f"np_random must be a numpy.random.Generator, "
                             f"got {type(value).__name__}")
        self._np_random = value

    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's observation space (the same object on every call)."""
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        """The agent's action space (the same object on every call)."""
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        cfg = self.config
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        pool = cfg.scenario_pool
        sc_seed = int(self._np_random.integers(pool if pool else 2**31 - 1))
        if options and "scenario_seed" in options:  # other option keys are ignored
            sc_seed = check_int("options['scenario_seed']", options["scenario_seed"], 0,
                                2**32)
        if cfg.scenario is not None:
            key: tuple = ("fixed", self.max_steps)
        else:
            key = ("seed", sc_seed, self.max_steps)
        entry = self._plan_cache.get(key)
        if entry is None:
            entry = self._prepare(sc_seed)
            if cfg.plan_cache_size:
                self._plan_cache[key] = entry
                while len(self._plan_cache) > cfg.plan_cache_size:
                    self._plan_cache.popitem(last=False)
        else:
            self._plan_cache.move_to_end(key)
        self._entry = entry
        self.scenario, self.plan = entry["scenario"], entry["plan"]
        self.scenario_seed = None if cfg.scenario is not None else sc_seed
        self.t_ref, self.l_ref = entry["t_ref"], entry["l_ref"]
        n = cfg.n_uavs
        # the start paths were sampled once, in _prepare
        self.world = w = entry["start_world"].clone()
        w.start()
        self._codecs = entry["codecs"]
        self._route_codecs = entry["route_codecs"]
        self._obs_model.configure(*entry["obs_args"])
        self._targets = entry["target_poses"]
        self.agents = [a for i, a in enumerate(self.possible_agents) if not w.arrived[i]]
        self._cost = [0.0] * n  # per UAV, a list: the step adds to it element-wise
        self._replans = np.zeros(n, dtype=int)
        self._collisions = 0
        self._intrusions = 0
        self._min_sep = math.inf
        self._ended = np.zeros(n, dtype=bool)
        self.summary = None
        self._obs_src, self._obs_vv = None, -1
        self._decisions = 0
        self._last_decision = np.zeros(n)
        self._pred = None
        self._quiet = None
        self._flags: dict[int, list[str]] = {}
        conflict = self._conflicts_now()
        self._pred_prev = conflict
        flags = {i: ["conflict"] for i, c in enumerate(conflict) if c}
        if (w.visible & ~w.known).any():  # pop-ups inside a sensor at the start are news
            for i in np.flatnonzero(~w.arrived).tolist():
                flags.setdefault(i, []).append("threat")
        self._set_flags(flags)
        obs = self._observe(w.win, 0)
        infos = {a: {"reference_arrival_time": self.t_ref, "eta": float(w.arrival_time[i]),
                     "scenario_seed": self.scenario_seed, "planner_ok": entry["plan_ok"]}
                 for i, a in enumerate(self.possible_agents) if a in self.agents}
        out = {a: obs[self.agent_name_mapping[a]] for a in self.agents}
        self._baseline = None
        if self._reference == "planner":
            from .baseline import PlannerBaseline
            self._baseline = PlannerBaseline(self)
            self._baseline.reset(self, out, infos)
            self._planner_decides(out)
        return out, infos

    def _planner_decides(self, observations: dict) -> None:
        """The planner's decision for the live agents now, kept for the next step
        (the residual's reference) and shown in their observations: whether it
        replans, and its waypoint's offsets / the chord to the target."""
        self._planned = planned = self._baseline.act(dict.fromkeys(self.agents))
        for a in self.agents:
            i = self.agent_name_mapping[a]
            codec = self._codecs[i]
            p = codec.decode(planned[a])
            block = np.zeros(self.dim, dtype=np.float32)
            cur = self._current(i)
            if not p.keep:
                block[0] = 1.0
                if p.waypoint is not None and cur is not None:
                    goal = self._targets[i]
                    chord = max(math.hypot(goal.x - cur.x, goal.y - cur.y), 1e-9)
                    off, ver = codec._offsets(p, cur, goal)
                    block[1] = off / chord
                    if self.dim == 3:
                        block[2] = ver / chord
            lo, hi = self._obs_model.planner_bounds
            observations[a] = np.concatenate([observations[a], np.clip(block, lo, hi)])

    def step(self, actions: dict):
        if not self.agents:
            return {}, {}, {}, {}, {}
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict agent -> action, "
                             f"got {type(actions).__name__}")
        idx = self.agent_name_mapping
        live = self.agents  # replaced, not mutated, at the end of the step
        n = self.config.n_uavs
        # per-UAV values as Python lists: with a handful of UAVs, list arithmetic
        # is several times cheaper than the equivalent small NumPy calls
        replanned = [False] * n
        errors: dict[str, str] = {}
        notes: dict[str, dict] = {}
        planned = self._planned if self._baseline else None
        if planned is None and self._reference == "absolute" and not self._discrete:
            # the keeps of every agent at once (ActionCodec.to_decode; the codecs
            # share the family's layout), then a decode for each of the others
            acts = list(map(actions.get, live))  # (a comprehension's frame costs more)
            for p in self._codecs[0].to_decode(acts):
                act = acts[p]
                if act is not None:  # an agent without an action keeps its path
                    a = live[p]
                    err = self._absolute(idx[a], act, replanned)
                    if err:
                        errors[a] = err
            live_acts = ()
        else:
            live_acts = live
        for a in live_acts:
            act = actions.get(a)
            if planned is not None:
                err = self._residual(idx[a], act, planned[a], replanned, notes.setdefault(a, {}))
            elif act is None:  # an agent without an action keeps its path
                continue
            elif self._reference == "route":
                err = self._route(idx[a], act, replanned, notes.setdefault(a, {}))
            else:
                err = self._replan(idx[a], act, replanned)
            if err:
                errors[a] = err
        self._decisions += 1
        if self._events_mode:
            out = self._run_to_event(live, replanned, errors, notes)
        else:
            out = self._one_step(live, replanned, errors, notes)
        if self._baseline is not None:
            obs = out[0]
            ended = {a: obs.pop(a) for a in list(obs) if a not in self.agents}
            if self.agents:
                self._planner_decides(obs)
            for a, o in ended.items():  # a last observation: no decision follows
                obs[a] = np.concatenate([o, np.zeros(self.dim, dtype=np.float32)])
        if self.render_mode == "human":
            self.render()
        return out

    def _advance(self, replanned: list) -> tuple:
        """One step of ``dt`` for every UAV: the world moves, the step's penalties and,
        for the UAVs whose episode ends in it, their final reward are booked.
        Returns ``(win, j, revealed, rew_l, lost_l, intr_l, arr_l, collided, trunc)``."""
        cfg, w = self.config, self.world
        n = cfg.n_uavs
        win, j, revealed = w.step()
        k = w.k
        events = win.events[j]
        none = [False] * n
        lost_l = win.lost_any[j].tolist() if events else none
        intr_l = win.intruding[j].tolist() if events else none
        arr_l = win.arrived[j].tolist() if win.arrivals[j] else none
        lost_pairs = 0
        cost = self._cost
        if events or True in replanned:
            ws, wi, wr = cfg.w_separation, cfg.w_intrusion, cfg.w_replan
            rew_l = []
            for i in range(n):  # rewards.step_penalty, element by element
                pen = ws * lost_l[i] + wi * intr_l[i] + wr * replanned[i]
                cost[i] += pen
                rew_l.append(-pen)
            lost_pairs = int(win.pairs_lost[j])
            self._collisions += lost_pairs
            self._intrusions += sum(intr_l)
        else:
            rew_l = [0.0] * n
        mind = float(win.min_distance[j])
        if mind < self._min_sep:
            self._min_sep = mind
        collided = cfg.terminate_on_collision and lost_pairs > 0
        trunc_all = k >= self.max_steps and not w.arrived.all()
        ending = win.active[j].tolist() if collided or trunc_all else arr_l
        if True in ending:
            times = np.where(w.arrived, w.arrival_time, w.t + w.remaining[k] / w.speeds)
            fc = final_cost(cfg, w.arrived, times, self.t_ref).tolist()
            ref = self._entry["score_cost"].tolist()
            for i in range(n):
                if ending[i]:
                    cost[i] += fc[i]
                    rew_l[i] = rew_l[i] + (ref[i] - fc[i])
                    self._ended[i] = True
                else:
                    rew_l[i] = rew_l[i] + 0.0  # as the array sum did: a -0.0 becomes 0.0
        # at the horizon every live agent is truncated (an arrival in that step is
        # terminated too), so all-agents checks of wrappers see one flag
        trunc = bool(trunc_all and not collided)
        if self.on_world_step is not None:
            self.on_world_step(self)
        return win, j, revealed, rew_l, lost_l, intr_l, arr_l, collided, trunc

    def _one_step(self, live, replanned, errors, notes):
        """``decisions="steps"``: one step of ``dt``."""
        idx, w = self.agent_name_mapping, self.world
        win, j, revealed, rew_l, lost_l, intr_l, arr_l, collided, trunc = self._advance(
            replanned)
        flags: dict[int, list[str]] = {}
        if self.config.path_observations:
            flags = self._new_events(live, revealed, periodic=False)
            self._set_flags(flags)
        obs = self._observe(win, j)
        eta_l = w.arrival_time.tolist()
        observations, rewards, terms, truncs, infos = {}, {}, {}, {}, {}
        for a in live:
            i = idx[a]
            observations[a] = obs[i]
            rewards[a] = rew_l[i]
            terms[a] = arr_l[i] or collided
            truncs[a] = trunc
            info = infos[a] = {"eta": eta_l[i], "lost_separation": lost_l[i],
                               "intrusion": intr_l[i], "replanned": replanned[i]}
            if arr_l[i]:
                info["arrival_time"] = eta_l[i]
            if errors and a in errors:
                info["replan_error"] = errors[a]
            if notes and notes.get(a):  # absolute actions leave no notes
                info.update(notes[a])
        if revealed is not None:
            rev = [int(m) for m in np.nonzero(revealed)[0]]
            for a in live:
                infos[a]["revealed_threats"] = rev
        self._finish(live, terms, truncs, infos, collided or trunc or True in arr_l)
        return observations, rewards, terms, truncs, infos

    def _run_to_event(self, live, replanned, errors, notes):
        """``decisions="events"``: steps of ``dt`` until a decision event of a UAV
        still flying, or until every agent of ``live`` has ended. An agent that ends
        on the way is reported at the end with its observation, reward sum and
        flags of the step it ended in."""
        idx, w, cfg = self.agent_name_mapping, self.world, self.config
        n = cfg.n_uavs
        observations, rewards, terms, truncs, infos = {}, {}, {}, {}, {}
        acc = [0.0] * n
        lost_any, intr_any = [False] * n, [False] * n
        revealed_all: list[int] = []
        going = list(live)
        inner = 0
        first = True
        flags: dict[int, list[str]] = {}
        # a callback sees every step: then no step is skipped
        bulk = self.on_world_step is None
        while True:
            win, j, revealed, rew_l, lost_l, intr_l, arr_l, collided, trunc = self._advance(
                replanned if first else [False] * n)
            first = False
            inner += 1
            for a in going:
                i = idx[a]
                acc[i] += rew_l[i]
                lost_any[i] = lost_any[i] or lost_l[i]
                intr_any[i] = intr_any[i] or intr_l[i]
            if revealed is not None:
                revealed_all += [int(m) for m in np.nonzero(revealed)[0]]
            ended = [a for a in going if arr_l[idx[a]] or collided or trunc]
            still = [a for a in going if a not in ended]
            flags = self._new_events(still, revealed, periodic=True,
                                     replanned=replanned if inner == 1 and
                                     cfg.blocked_events else None)
            if ended or not still or flags:
                self._set_flags(flags)
                obs = self._observe(win, j)
                eta_l = w.arrival_time.tolist()
                for a in ended:
                    i = idx[a]
                    observations[a] = obs[i]
                    terms[a] = arr_l[i] or collided
                    truncs[a] = trunc
                    infos[a] = {"eta": eta_l[i], "events": ["end"], "inner_steps": inner}
                    if arr_l[i]:
                        infos[a]["arrival_time"] = eta_l[i]
            going = still
            if not going or flags:
                break
            if bulk:
                inner += self._skip_quiet(going, acc, lost_any, intr_any)
        eta_l = w.arrival_time.tolist()
        for a in going:
            i = idx[a]
            observations[a] = obs[i]
            terms[a] = truncs[a] = False
            infos[a] = {"eta": eta_l[i], "events": flags.get(i, []), "inner_steps": inner}
        for a in live:
            i = idx[a]
            rewards[a] = acc[i]
            info = infos[a]
            info.update(lost_separation=lost_any[i], intrusion=intr_any[i],
                        replanned=replanned[i])
            if errors and a in errors:
                info["replan_error"] = errors[a]
            if notes.get(a):
                info.update(notes[a])
            if revealed_all:
                info["revealed_threats"] = list(revealed_all)
        t = w.t
        for a in going:
            self._last_decision[idx[a]] = t
        self._finish(live, terms, truncs, infos)
        return observations, rewards, terms, truncs, infos

    def _skip_quiet(self, going: list[str], acc: list, lost_any: list, intr_any: list
                    ) -> int:
        """Advance the world over the steps after the current one in which nothing
        but penalties happens for :meth:`_run_to_event`, in bulk; returns how many.

        A quiet step is one in which the per-step loop would book no arrival, no
        reveal, no change of the predicted conflicts, no periodic event of an agent
        of ``going``, no collision that ends the episode, before ``max_steps``; with
        no penalty either it adds ``0.0`` to every reward sum (exact) and changes
        only ``world.k`` and the smallest separation seen. The penalties of the
        quiet steps that have some are booked here as the loop books them: the same
        float operations per step and UAV, summed into ``acc`` (the reward sums of
        ``going``) and the costs in step order (``np.add.accumulate`` adds
        sequentially, not pairwise), flags and counters alike. Only steps inside both the
        current step window and the cached prediction are skipped, so the windows
        and predictions are made at the same steps, with the same arguments, as the
        per-step loop makes them (a table filled in other chunks could differ in
        its last bits). The quiet steps are found from the window's and the
        prediction's arrays, once per window, prediction, visibility and set of
        agents (``self._quiet``), then by bisection."""
        w = self.world
        k = w.k
        win, p = w.win, self._pred
        if (win is None or p is None or not win.k0 <= k < win.k1 or not p[2] <= k < p[3]
                or p[0] != w.path_version or p[1] != w.visible_version):
            return 0
        q = self._quiet
        # the periodic events depend on the last decisions, which every decision moves
        last = None if self.config.decision_interval is None else self._last_decision.tolist()
        if not (q is not None and q[0] is win and q[1] is p and q[2] == going
                and q[3] == self.max_steps and q[4] <= k and q[6] == last):
            q = self._quiet = self._quiet_steps(going)
        busy, pen = q[5], q[7]
        nxt = busy[bisect_right(busy, k)]  # the next busy step (or the range's end)
        s = nxt - k - 1
        if s > 0:
            j0 = k + 1 - win.k0
            p0, p1 = bisect_right(pen, k), bisect_right(pen, nxt - 1)
            if p1 > p0:  # quiet steps with penalties
                self._book_penalties(win, [x - win.k0 for x in pen[p0:p1]], going, acc,
                                     lost_any, intr_any)
            # the smallest separation over the skipped rows, as the loop's running
            # minimum takes it (fmin: a nan never replaces a number there either)
            mind = float(np.fmin.reduce(win.min_distance[j0: j0 + s]))
            if mind < self._min_sep:
                self._min_sep = mind
            w.k = k + s
        return s

    def _quiet_steps(self, going: list[str]) -> tuple:
        """The cache of :meth:`_skip_quiet`: ``(window, prediction, going, max_steps,
        first step, busy, last decisions, penalties)``: ``busy`` the sorted steps
        after the current one, inside the window and the prediction, at which the
        per-step loop must run (see :meth:`_skip_quiet`), then the first step past
        them; ``penalties`` the other steps with a penalty."""
        w, cfg = self.world, self.config
        k, win, p = w.k, w.win, self._pred
        # steps k + 1 .. hi - 1 may be skipped (none if max_steps was lowered below k)
        hi = max(min(win.k1, p[3], self.max_steps), k + 1)
        j0, j1 = k + 1 - win.k0, hi - win.k0
        ev = win.events[j0:j1]
        busy = win.arrivals[j0:j1].copy()
        if cfg.terminate_on_collision:  # a lost separation ends the episode
            busy |= win.pairs_lost[j0:j1] > 0
        if w.threats:  # a pop-up threat revealed
            busy |= (win.sensed[j0:j1] & ~w.visible).any(axis=1)
        # the predicted conflicts change (against the previous step's row, as
        # _new_events compares them; the current step's row is _pred_prev)
        c = p[5][k - p[2]: hi - p[2]]
        busy |= (c[1:] != c[:-1]).any(axis=1)
        interval = cfg.decision_interval
        if interval is not None and going:
            # _new_events' periodic test, elementwise in the same float operations
            # (t = k dt, a product, as World.t)
            t = np.arange(k + 1, hi) * w.dt
            last = self._last_decision[[self.agent_name_mapping[a] for a in going]]
            busy |= ((t[:, None] - last[None, :]) >= interval - 1e-9 * interval).any(axis=1)
        steps = (np.flatnonzero(busy) + (k + 1)).tolist()
        steps.append(hi)
        pen = (np.flatnonzero(ev & ~busy) + (k + 1)).tolist()
        last = None if interval is None else self._last_decision.tolist()
        return (win, p, list(going), self.max_steps, k, steps, last, pen)

    def _book_penalties(self, win, rows: list, going: list[str], acc: list,
                        lost_any: list, intr_any: list) -> None:
        """The penalties of window ``rows`` (steps with a lost separation or an
        intrusion and nothing else, see :meth:`_skip_quiet`), booked as
        :meth:`_advance` and :meth:`_run_to_event` book them step by step."""
        cfg = self.config
        lost, intr = win.lost_any[rows], win.intruding[rows]
        # rewards.step_penalty as _advance writes it, elementwise (no replan after
        # an events step's first inner step: w_replan times False)
        pen = cfg.w_separation * lost + cfg.w_intrusion * intr + cfg.w_replan * False
        cost = self._cost
        c = np.add.accumulate(np.concatenate([np.array([cost], dtype=float), pen]))[-1]
        self._cost[:] = c.tolist()
        idx = [self.agent_name_mapping[a] for a in going]
        a0 = np.array([[acc[i] for i in idx]], dtype=float)
        r = np.add.accumulate(np.concatenate([a0, -pen[:, idx]]))[-1].tolist()
        la, ia = lost[:, idx].any(axis=0).tolist(), intr[:, idx].any(axis=0).tolist()
        for m, i in enumerate(idx):
            acc[i] = r[m]
            lost_any[i] = lost_any[i] or la[m]
            intr_any[i] = intr_any[i] or ia[m]
        self._collisions += int(win.pairs_lost[rows].sum())
        self._intrusions += int(intr.sum())

    def _finish(self, live, terms, truncs, infos, ended: bool = True) -> None:
        """``ended`` False: no agent of ``live`` terminated or was truncated."""
        self.agents = [a for a in live if not (terms[a] or truncs[a])] if ended else live[:]
        if not self.agents:
            self.summary = self._summary()
            for a in live:
                infos[a]["summary"] = self.summary

    # -- decision events and the shared prediction ----------------------------------

    def _prediction(self) -> int:
        """The row of the current step in the world's prediction
        (:meth:`World.predict`), made for the rest of the world's step window at once
        and cached until a path or the visible threats change or the steps leave it
        (``self._pred``: path and visibility versions, first step, end step, then
        the prediction's arrays). It replaces a prediction made afresh every step."""
        w = self.world
        k = w.k
        win = w.win
        k1 = win.k1 if win is not None and win.k0 <= k < win.k1 else k + 1
        p = self._pred
        if (p is None or p[2] > k or p[3] < k1 or p[0] != w.path_version
                or p[1] != w.visible_version):
            cfg = self.config
            p = self._pred = (w.path_version, w.visible_version, k, k1,
                              *w.predict(k1, self._look_steps, cfg.k_neighbours,
                                         cfg.m_threats))
        return k - p[2]

    def _conflicts_now(self) -> list[bool]:
        """The per-UAV predicted loss of separation at the current step (a row of
        the cached prediction), as a list: the events compare it with the last."""
        r = self._prediction()
        return self._pred[5][r].tolist()

    def _new_events(self, going: list[str], revealed, periodic: bool,
                    replanned: list | None = None) -> dict[int, list[str]]:
        """Decision events (by UAV index) of the flying agents ``going`` at the
        current step: a threat revealed, a loss of separation newly predicted, the
        decision interval elapsed (``periodic``), and for the UAVs that have just
        ``replanned``, a new path that still meets a visible threat (``blocked``)."""
        conflict = self._conflicts_now()
        prev = self._pred_prev
        self._pred_prev = conflict
        interval = self.config.decision_interval
        if (conflict == prev and revealed is None and replanned is None
                and (not periodic or interval is None)):
            return {}  # nothing newly predicted and no other event can be: most steps
        t = self.world.t
        out: dict[int, list[str]] = {}
        idx = self.agent_name_mapping
        for i in [idx[a] for a in going]:
            names = []
            if revealed is not None:
                names.append("threat")
            if conflict[i] and not prev[i]:
                names.append("conflict")
            if periodic and interval is not None and \
                    t - self._last_decision[i] >= interval - 1e-9 * interval:
                names.append("periodic")
            if replanned is not None and replanned[i] and self._meets_threat(i):
                names.append("blocked")
            if names:
                out[i] = names
        return out

    def _meets_threat(self, i: int) -> bool:
        """UAV ``i``'s remaining path meets a visible threat (its tables are filled
        to its arrival by the prediction of :meth:`_conflicts_now`)."""
        w = self.world
        vis = np.flatnonzero(w.visible)
        if not vis.size:
            return False
        end = min(int(w.arrival_step[i]), w.horizon)
        return bool(w.clearance[w.k: end + 1, i][:, vis].min() < w.radii[i])

    def _set_flags(self, flags: dict[int, list[str]]) -> None:
        """The event flags of the current step, written into its observation row by
        :meth:`_observe`."""
        self._flags = flags

    def predicted_conflict_pairs(self, agents: list[str] | None = None) -> list[tuple[str, str]]:
        """Pairs ``(a, b)`` of ``agents`` (default: the live ones; ``a`` before ``b``
        in that order) inside each other's sensor radius now whose remaining paths
        are predicted to lose separation within ``lookahead`` seconds, every path
        kept: the prediction of the env's ``conflict`` events and of its path-aware
        observations."""
        if self.world is None:
            raise ValueError("call reset() before predicted_conflict_pairs()")
        agents = self.agents if agents is None else agents
        r = self._prediction()
        w, idx, sepm = self.world, self.agent_name_mapping, self._pred[6][r]
        out = []
        pos = w.pose[w.k, :, : self.dim]
        for p in range(len(agents)):
            for q in range(p + 1, len(agents)):
                i, j = idx[agents[p]], idx[agents[q]]
                reach = max(w.sensor_radii[i], w.sensor_radii[j])
                if float(np.linalg.norm(pos[i] - pos[j])) > reach:
                    continue
                if sepm[i, j] < 0.0 or sepm[j, i] < 0.0:
                    out.append((agents[p], agents[q]))
        return out

    def state(self) -> np.ndarray:
        if self.world is None:
            raise ValueError("call reset() before state()")
        w = self.world
        k = w.k
        return self._obs_model.state(w.pose[k], w.remaining[k], w.kappa[k], w.t,
                                     w.arrival_time, ~w.arrived, w.arrived, w.known, w.visible)

    def render(self):
        if self.render_mode is None:
            import gymnasium
            gymnasium.logger.warn("render() called without a render_mode; pass "
                                  "render_mode='rgb_array' or 'human' to the env")
            return None
        if self.world is None:
            raise ValueError("call reset() before render()")
        if self._renderer is None:
            from .rendering import Renderer
            self._renderer = Renderer(self.dim, self.render_mode, self.config.render_size,
                                      self.metadata["render_fps"])
        return self._renderer.render(self)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- internals --------------------------------------------------------------------

    def _make_codec(self, limits: Limits) -> ActionCodec:
        c = self.config
        return ActionCodec(self.family, limits, c.dim, dead_zone=c.waypoint_dead_zone,
                           waypoint_scale=c.waypoint_scale, vertical_scale=c.vertical_scale)

    def _make_route_codec(self, codec: ActionCodec) -> RouteCodec:
        c = self.config
        return RouteCodec(codec, c.route_dead_zone, c.route_params,
                          gate=c.action_reference == "planner", scale=c.route_scale)

    def keep_action(self, agent: str):
        """The action that keeps ``agent``'s current path, in this env's action space."""
        if agent not in self.agent_name_mapping:
            raise ValueError(f"agent must be one of {self.possible_agents}, got {agent!r}")
        space = self._act_spaces[agent]
        if self._discrete:
            return 1 if self._reference == "planner" else 0  # a residual's 0 is the planner's
        a = np.zeros(space.shape, dtype=np.float32)
        if self._reference != "route":
            a[0] = -1.0  # the absolute gate, or the residual's gate closing the planner's
        return a

    def _new_world(self) -> World:
        sc = self.scenario
        return World(self.dim, self.config.dt, self.max_steps,
                     [u.speed for u in sc.uavs], [u.safety_radius for u in sc.uavs],
                     [u.sensor_radius for u in sc.uavs], sc.threats)

    def _generate(self, seed: int):
        from unison.planners import scenarios
        c = self.config
        return scenarios.generate(c.n_uavs, dim=c.dim, seed=seed, n_threats=c.generated_threats,
                                  popup_fraction=c.popup_fraction, kappa_max=c.kappa_max,
                                  safety_radius=c.safety_radius,
                                  sensor_radius=c.sensor_radius, speed=c.speed)

    def _prepare(self, sc_seed: int) -> dict:
        """Scenario, plan, start paths, reference costs: what a reset needs and can
        cache (all of it depends only on the scenario and ``max_steps``)."""
        cfg = self.config
        sc = cfg.scenario if cfg.scenario is not None else self._generate(sc_seed)
        if sc.dim != cfg.dim or sc.n_uavs != cfg.n_uavs:
            raise ValueError(f"the scenario has {sc.n_uavs} {sc.dim}D UAVs, the config "
                             f"{cfg.n_uavs} {cfg.dim}D")
        self.scenario = sc
        shortest: list[Path | None] = []
        for k, u in enumerate(sc.uavs):
            try:
                shortest.append(self.family.shortest(u.start, u.target, u.limits))
            except NoPathError as e:
                raise NoPathError(f"uav {k} has no {cfg.family} path to its target: {e}") from e
        reason = ""
        try:
            plan = _cached_plan(sc, cfg.family)
            plan_paths = [p if p is not None else s for p, s in zip(plan.paths, shortest)]
            plan_ok, reason = bool(plan.ok), plan.reason
            t_ref = float(plan.arrival_time)
        except NoPathError as e:
            plan, plan_ok, reason = None, False, f"planner failed: {e}"
            plan_paths = shortest
            t_ref = max(p.length / u.speed for p, u in zip(shortest, sc.uavs))
        if not (math.isfinite(t_ref) and t_ref > 0.0):  # a degenerate plan
            t_ref = max(max(p.length / u.speed for p, u in zip(plan_paths, sc.uavs)), cfg.dt)
        speeds = np.array([u.speed for u in sc.uavs])
        l_ref = float(t_ref * speeds.max())
        ref_world = self._new_world()
        for i, p in enumerate(plan_paths):
            ref_world.set_path(i, p, 0)
        ref_world.start()
        ref_cost, ref_fig = reference_costs(cfg, ref_world.window(1, self.max_steps),
                                            ref_world.arrival_step, ref_world.arrival_time,
                                            t_ref, self.max_steps, cfg.dt,
                                            ref_world.remaining, speeds)
        ref_fig.update({"arrival_time": t_ref, "ok": plan_ok, "reason": reason,
                        "path_lengths": [float(p.length) for p in plan_paths],
                        "cost": [float(c) for c in ref_cost]})
        codecs, cache = [], {}
        for u in sc.uavs:
            key = u.limits
            if key not in cache:
                cache[key] = self._make_codec(u.limits)
            codecs.append(cache[key])
        route_codecs = [self._make_route_codec(c) for c in codecs]
        starts = plan_paths if cfg.initial_plan == "planner" else shortest
        start_world = self._new_world()
        for i, p in enumerate(starts):
            start_world.set_path(i, p, 0)
        start_world.fill(self.max_steps + 1)  # once here, not at every reset
        pts = np.array([[*u.start][: cfg.dim] for u in sc.uavs]
                       + [[*u.target][: cfg.dim] for u in sc.uavs])
        targets = np.array([np.array(list(u.target)) for u in sc.uavs])
        target_poses = [as_pose(u.target, cfg.dim, "target") for u in sc.uavs]
        ws = max(float(np.max(np.hypot(*(targets[:, :2] - pts[: cfg.n_uavs, :2]).T))), 1.0)
        boxes = np.array([np.array(t.aabb()) for t in sc.threats]).reshape(-1, 2, cfg.dim)
        entry = {"scenario": sc, "plan": plan, "plan_ok": plan_ok, "t_ref": t_ref,
                 "l_ref": l_ref, "start_world": start_world, "plan_paths": list(plan_paths),
                 "ref_cost": ref_cost, "reference": ref_fig, "codecs": codecs,
                 "route_codecs": route_codecs,
                 "targets": targets, "target_poses": target_poses,
                 "centre": pts.mean(axis=0), "world_scale": ws,
                 "boxes": boxes}
        # what a return is measured against (EnvConfig.return_reference)
        entry["score_cost"] = (ref_cost if cfg.return_reference == "plan"
                               else self._planner_costs(sc_seed))
        entry["obs_args"] = (targets, entry["centre"], ws, l_ref, t_ref, speeds,
                             np.array([u.limits.r_min for u in sc.uavs]),
                             np.array([u.sensor_radius for u in sc.uavs]), boxes)
        return entry

    def _replan(self, i: int, action, replanned: list) -> str:
        """Apply agent ``i``'s action; return an error string ('' when fine). A keep
        costs one decode (which reads the gate and the finiteness as floats)."""
        codec = self._codecs[i]
        if self._discrete:
            if action == 0 and not isinstance(action, bool | float):
                return ""
            action = codec.discrete_to_continuous(action)
        return self._absolute(i, action, replanned)

    def _absolute(self, i: int, action, replanned: list) -> str:
        """Apply the continuous absolute action ``action`` of agent ``i``."""
        codec = self._codecs[i]
        dec: Decoded = codec.decode(action)
        if dec.keep:
            return dec.error
        w = self.world
        cur = self._current(i)
        if cur is None:
            return (f"the pose table holds an invalid pose {w.pose[w.k, i].tolist()}, kept "
                    "the current path")
        goal = self._targets[i]  # a pose object: validated once, at _prepare
        try:
            path = codec.build(cur, goal, dec, flyable_only=True)
        except (NoPathError, ValueError) as e:
            return f"no path for the decoded parameters, kept the current path: {e}"
        if not path.is_flyable(codec.limits):
            return (f"decoded path not flyable (max curvature {path.max_curvature:.6g}), "
                    "kept the current path")
        w.set_path(i, path)
        replanned[i] = True
        self._replans[i] += 1
        return ""

    def _current(self, i: int):
        """UAV ``i``'s pose now as a pose object, or None when the table row is broken."""
        w = self.world
        row = w.pose[w.k, i].tolist()
        # rows are sampled from validated paths; a broken one is refused, not trusted
        if not math.isfinite(sum(row)) or (w.dim == 3 and not abs(row[4]) < 0.5 * math.pi):
            return None
        return Pose2D._trusted(*row) if w.dim == 2 else Pose3D._trusted(*row)

    def _route(self, i: int, action, replanned: list, note: dict) -> str:
        """Apply agent ``i``'s route action (``action_reference="route"``)."""
        rc = self._route_codecs[i]
        if self._discrete:
            if action == 0 and not isinstance(action, bool | float):
                return ""
            action = rc.discrete_to_continuous(action)
        dec = rc.decode(action)
        if dec.error:
            return dec.error
        if not dec.changes_route:
            return ""
        return self._build_route(i, dec, 0.0, 0.0, self.t_ref, replanned, note)

    def _residual(self, i: int, action, planned, replanned: list, note: dict) -> str:
        """Apply agent ``i``'s correction ``action`` of the planner's action
        ``planned`` (``action_reference="planner"``): zero, or anything that leaves
        the planner's decision and route as they are, is the planner's action
        itself; otherwise the gate decides and the route is the planner's waypoint
        moved by the action's offsets, with the timing kept."""
        if self._discrete:
            return self._residual_discrete(i, action, planned, replanned, note)
        rc, codec = self._route_codecs[i], self._codecs[i]
        if action is None:
            dec = None
        else:
            dec = rc.decode(action)
            if dec.error:
                note["residual_error"] = dec.error
                dec = None
        if dec is None or dec.zero:
            return self._absolute(i, planned, replanned)
        p = codec.decode(planned)
        planner_replans = not p.keep
        replans = (1.0 if planner_replans else -1.0) + 2.0 * dec.gate > 0.0
        note["planner_replans"] = planner_replans
        if replans == planner_replans and not dec.changes_route:
            return self._absolute(i, planned, replanned)
        if not replans:
            return ""
        off0 = ver0 = 0.0
        cur = self._current(i)
        if cur is None:
            return "the pose table holds an invalid pose, kept the current path"
        if planner_replans and p.waypoint is not None:
            off0, ver0 = codec._offsets(p, cur, self._targets[i])
        t_target = self._baseline.t_target if self._baseline is not None else self.t_ref
        return self._build_route(i, dec, off0, ver0, t_target, replanned, note, cur)

    def _residual_discrete(self, i: int, action, planned, replanned: list,
                           note: dict) -> str:
        """Discrete residual: 0 the planner's action, 1 keep the current path, then
        the route lattice after its zero (from the current pose, not moved from the
        planner's waypoint), with the timing kept to the planner's arrival time."""
        note["planner_replans"] = not self._codecs[i].decode(planned).keep
        rc = self._route_codecs[i]
        index = 0 if action is None else discrete_index(action, rc.n_discrete + 1)
        if index == 0:
            return self._absolute(i, planned, replanned)
        if index == 1:
            return ""
        dec = rc.decode(rc.lattice()[index - 1])
        return self._build_route(i, dec, 0.0, 0.0, self._baseline.t_target, replanned, note)

    def _build_route(self, i: int, dec, off0: float, ver0: float, t_target: float,
                     replanned: list, note: dict, cur=None) -> str:
        """The route ``dec`` (its waypoint offsets added to ``off0``, ``ver0``) from
        UAV ``i``'s pose to its target, lengthened to arrive at ``t_target`` (the
        planner's phase 2) unless ``dec`` names the family's parameters; where no
        path has that length, the shortest through the route (``note`` says so)."""
        cur = cur if cur is not None else self._current(i)
        if cur is None:
            return "the pose table holds an invalid pose, kept the current path"
        w, fam = self.world, self.family
        goal = self._targets[i]
        codec, rc = self._codecs[i], self._route_codecs[i]
        limits = codec.limits
        chord = max(math.hypot(goal.x - cur.x, goal.y - cur.y), 1e-9)
        d_off, d_ver = rc.offsets(dec, chord)
        off, ver = off0 + d_off, ver0 + d_ver
        need = w.speeds[i] * (t_target - w.t)
        timed = dec.params is None
        try:
            if off != 0.0 or ver != 0.0:
                wp = waypoint_at(cur, goal, float(off), self.dim, float(ver))
                path = None
                if timed and need > 0.0:
                    path = self._timed_via(cur, wp, goal, need, limits)
                if path is None:
                    params = dec.params or dict(fam.shortest(wp, goal, limits).params)
                    path = fam.build_via(cur, wp, goal, params, limits, True)
                path.params["waypoint_offset"] = float(off)
                if self.dim == 3:
                    path.params["waypoint_vertical"] = float(ver)
            else:
                path = None
                if timed and need > 0.0:
                    try:
                        path = fam.lengthen(cur, goal, need, limits)
                    except (NoPathError, ValueError):
                        path = None
                if path is None:
                    path = (fam.build(cur, goal, dict(dec.params), limits) if dec.params
                            else fam.shortest(cur, goal, limits))
        except (NoPathError, ValueError) as e:
            return f"no path along the route, kept the current path: {e}"
        if not path.is_flyable(limits):
            return (f"route path not flyable (max curvature {path.max_curvature:.6g}), "
                    "kept the current path")
        kept = timed and need > 0.0 and abs(path.length - need) <= 1e-6 * max(need, 1.0)
        note["timing_kept"] = bool(kept)
        if timed and not kept:
            note["timing_error"] = float(w.t + path.length / w.speeds[i] - t_target)
        w.set_path(i, path)
        replanned[i] = True
        self._replans[i] += 1
        return ""

    def _timed_via(self, cur, wp, goal, need: float, limits) -> Path | None:
        """A path through ``wp`` of length ``need``: the leg from the waypoint
        lengthened (the planner's construction), else the leg to it; None when
        neither leg's parameters reach the length (a family's length can jump
        between words, e.g. Dubins CSC words near alignment)."""
        fam = self.family
        try:
            return via(fam, cur, wp, goal, None, limits, length=need)
        except (NoPathError, ValueError):
            pass
        try:
            leg2 = fam.shortest(wp, goal, limits)
            rest = need - leg2.length
            if rest <= 0.0:
                return None
            return two_legs(fam, fam.lengthen(cur, wp, rest, limits), leg2, wp)
        except (NoPathError, ValueError):
            return None

    def _observe(self, win, j: int) -> np.ndarray:
        """Observation rows of step ``win.k0 + j``, computed for the rest of the
        window at once (with the path block: the prediction's rows of the same steps)
        and recomputed when the window or the visible threats change. The step's
        event flags are written into its row here, once: each row is one step's."""
        w = self.world
        path = self.config.path_observations
        if self._obs_src is not win or self._obs_vv != w.visible_version:
            self._obs_src, self._obs_vv = win, w.visible_version
            k = self._obs_k0 = win.k0 + j
            block = None
            if path:
                r = self._prediction()
                block = self._pred[4][r: r + win.k1 - k]
            self._obs_win = self._obs_model.observe(w, k, win.k1, win.distances[j:], block)
        base = self._obs_win[win.k0 + j - self._obs_k0]
        if path and self._flags:
            c = self._obs_model.base_size
            for i, names in self._flags.items():
                base[i, c] = "threat" in names or "blocked" in names
                base[i, c + 1] = "conflict" in names
                base[i, c + 2] = "periodic" in names
        if not self._preview_routes:
            return base
        return np.concatenate([base, self._preview().astype(np.float32)], axis=1)

    def _preview(self) -> np.ndarray:
        """The route preview block (:func:`route_preview`) of every UAV now: each
        route's waypoint as :meth:`_build_route` places it."""
        w, d = self.world, self.dim
        routes = self._preview_routes
        flying = ~w.arrived
        wps = np.zeros((w.n, len(routes), d))
        for i in np.flatnonzero(flying).tolist():
            cur, goal, rc = self._current(i), self._targets[i], self._route_codecs[i]
            if cur is None:  # a broken pose row: no route is built from it
                flying[i] = False
                continue
            chord = max(math.hypot(goal.x - cur.x, goal.y - cur.y), 1e-9)
            for c, dec in enumerate(routes):
                off, ver = rc.offsets(dec, chord)
                wps[i, c] = waypoint_at(cur, goal, off, d, ver).as_array()[:d]
        return route_preview(w.pose[w.k, :, :d], wps, self._obs_model.targets[:, :d], flying,
                             w.radii, w.sensor_radii, w.speeds * (self.t_ref - w.t),
                             self.l_ref, self.visible_threats(), d)

    def _planner_costs(self, sc_seed: int) -> np.ndarray:
        """Per-UAV cost of the planner baseline's episode in scenario ``sc_seed``
        (``return_reference="planner"``), flown in a twin env whose interface is
        the planner's own (absolute continuous actions) and whose dynamics are this
        env's: nothing in an episode is random once its scenario is drawn."""
        from .baseline import PlannerBaseline

        if self._planner_twin is None:
            self._planner_twin = SimultaneousArrivalEnv(replace(
                self.config, action_reference="absolute", action_mode="continuous",
                route_preview=False, return_reference="plan", render_mode=None,
                plan_cache_size=0))
        twin = self._planner_twin
        obs, infos = twin.reset(seed=0, options={"scenario_seed": sc_seed})
        agent = PlannerBaseline(twin)
        agent.reset(twin, obs, infos)
        for _ in range(twin.max_steps + 1):  # an episode has at most max_steps steps
            if not twin.agents:
                break
            obs = twin.step(agent.act(obs))[0]
        return np.array(twin._cost, dtype=float)

    def _summary(self) -> dict:
        w = self.world
        arr = w.arrived
        times = [float(t) if a else None for t, a in zip(w.arrival_time, arr)]
        # a UAV still flying counts with its estimated arrival time (now + remaining / v)
        est = np.where(arr, w.arrival_time, w.t + w.remaining[w.k] / w.speeds)
        flown = w.speeds * np.where(arr, w.arrival_time, w.t)
        ret = self._entry["score_cost"] - np.array(self._cost)
        return {
            "arrival_times": times,
            "eta": [float(t) for t in est],
            "spread": float(np.ptp(est)),
            "arrived": int(arr.sum()),
            "min_separation": float(self._min_sep) if math.isfinite(self._min_sep) else None,
            "collisions": self._collisions,
            "intrusions": self._intrusions,
            "path_lengths": [float(x) for x in flown],
            "replans": [int(x) for x in self._replans],
            "steps": int(w.k),
            "revealed_threats": [int(j) for j in np.nonzero(w.visible & ~w.known)[0]],
            "cost": list(self._cost),
            "returns": [float(r) for r in ret],
            "reference_arrival_time": self.t_ref,
            "reference": dict(self._entry["reference"]),
        }

    # -- helpers for scripted agents (the planner baseline) ---------------------------

    def _agent_index(self, agent: str, what: str) -> int:
        if self.world is None:
            raise ValueError(f"call reset() before {what}()")
        if agent not in self.agent_name_mapping:
            raise ValueError(f"agent must be one of {self.possible_agents}, got {agent!r}")
        return self.agent_name_mapping[agent]

    def codec(self, agent: str) -> ActionCodec:
        """The action codec of ``agent`` (its family and limits), to encode path
        parameters as this env's actions."""
        return self._codecs[self._agent_index(agent, "codec")]

    def current_pose(self, agent: str) -> np.ndarray:
        """``agent``'s pose now: (x, y, heading) or (x, y, z, heading, climb)."""
        i = self._agent_index(agent, "current_pose")
        return self.world.current_pose(i)

    def current_path(self, agent: str) -> Path:
        """The path ``agent`` is flying, from the pose it had when it last replanned."""
        i = self._agent_index(agent, "current_path")
        return self.world.paths[i]

    def visible_threats(self) -> tuple:
        """The threats a policy may know of: the known ones and the revealed pop-ups."""
        if self.world is None:
            raise ValueError("call reset() before visible_threats()")
        return tuple(t for t, v in zip(self.scenario.threats, self.world.visible) if v)
