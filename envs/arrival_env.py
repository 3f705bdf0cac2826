"""The PettingZoo parallel environment of simultaneous arrival."""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv
from unison.planners.base import Limits, NoPathError, Path, Pose2D, Pose3D, as_pose
from unison.planners.families import get_family

from .actions import ActionCodec, Decoded
from .config import EnvConfig
from .observations import ObservationModel, state_size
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

    ## Rewards

    See :mod:`unison.envs.rewards`: per step ``-w_separation`` while the UAV's
    separation to another is lost, ``-w_intrusion`` while its safety circle meets
    a threat, ``-w_replan`` per accepted replan; on its last step
    ``C_ref - w_arrival |t_arrival - T_ref| (- w_timeout if it did not arrive)``,
    where ``C_ref`` is the cost the planner's plan incurs under the same terms.
    An episode return is ``C_ref - C``: positive exactly when the policy beat the
    planner; keeping the planner's plan (``initial_plan="planner"``) returns 0.

    ## Starting State

    The scenario is ``config.scenario`` or, when None, ``planners.scenarios.generate``
    with a seed drawn from the env's generator (seeded by ``reset(seed=...)``).
    With ``initial_plan="planner"`` every UAV starts on the coordinated plan; with
    ``"shortest"`` on its family's shortest flyable path to its target.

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
        self._obs_model = ObservationModel(cfg.dim, cfg.n_uavs, cfg.n_threats,
                                           cfg.k_neighbours, cfg.m_threats)
        self._obs_spaces = {a: spaces.Box(self._obs_model.low, self._obs_model.high,
                                          dtype=np.float32) for a in self.possible_agents}
        if cfg.action_mode == "continuous":
            n = self._codec_template.size
            self._act_spaces = {a: spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)
                                for a in self.possible_agents}
        else:
            n = self._codec_template.n_discrete
            self._act_spaces = {a: spaces.Discrete(n) for a in self.possible_agents}
        self.state_space = spaces.Box(self._obs_model.state_low, self._obs_model.state_high,
                                      dtype=np.float32)
        assert self.state_space.shape == (state_size(cfg.dim, cfg.n_uavs, cfg.n_threats),)
        self._np_random: np.random.Generator | None = None
        self._plan_cache: OrderedDict = OrderedDict()
        self._renderer = None
        self.scenario = None
        self.plan = None
        self.world: World | None = None
        self.summary: dict | None = None
        self._codecs: list[ActionCodec] | None = None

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
        obs = self._observe(w.win, 0)
        infos = {a: {"reference_arrival_time": self.t_ref, "eta": float(w.arrival_time[i]),
                     "scenario_seed": self.scenario_seed, "planner_ok": entry["plan_ok"]}
                 for i, a in enumerate(self.possible_agents) if a in self.agents}
        return {a: obs[self.agent_name_mapping[a]] for a in self.agents}, infos

    def step(self, actions: dict):
        if not self.agents:
            return {}, {}, {}, {}, {}
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict agent -> action, "
                             f"got {type(actions).__name__}")
        cfg, w, idx = self.config, self.world, self.agent_name_mapping
        live = self.agents  # replaced, not mutated, at the end of the step
        n = cfg.n_uavs
        # per-UAV values as Python lists: with a handful of UAVs, list arithmetic
        # is several times cheaper than the equivalent small NumPy calls
        replanned = [False] * n
        errors: dict[str, str] = {}
        for a in live:
            act = actions.get(a)
            if act is None:  # an agent without an action keeps its path
                continue
            err = self._replan(idx[a], act, replanned)
            if err:
                errors[a] = err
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
            ref = self._entry["ref_cost"].tolist()
            for i in range(n):
                if ending[i]:
                    cost[i] += fc[i]
                    rew_l[i] = rew_l[i] + (ref[i] - fc[i])
                    self._ended[i] = True
                else:
                    rew_l[i] = rew_l[i] + 0.0  # as the array sum did: a -0.0 becomes 0.0
        obs = self._observe(win, j)
        eta_l = w.arrival_time.tolist()
        # at the horizon every live agent is truncated (an arrival in that step is
        # terminated too), so all-agents checks of wrappers see one flag
        trunc = bool(trunc_all and not collided)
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
        if revealed is not None:
            rev = [int(m) for m in np.nonzero(revealed)[0]]
            for a in live:
                infos[a]["revealed_threats"] = rev
        self.agents = [a for a in live if not (terms[a] or truncs[a])]
        if not self.agents:
            self.summary = self._summary()
            for a in live:
                infos[a]["summary"] = self.summary
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terms, truncs, infos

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
                 "targets": targets, "target_poses": target_poses,
                 "centre": pts.mean(axis=0), "world_scale": ws,
                 "boxes": boxes}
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
        dec: Decoded = codec.decode(action)
        if dec.keep:
            return dec.error
        w = self.world
        row = w.pose[w.k, i].tolist()
        # rows are sampled from validated paths; a broken one is refused, not trusted
        if not math.isfinite(sum(row)) or (w.dim == 3 and not abs(row[4]) < 0.5 * math.pi):
            return f"the pose table holds an invalid pose {row}, kept the current path"
        cur = Pose2D._trusted(*row) if w.dim == 2 else Pose3D._trusted(*row)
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

    def _observe(self, win, j: int) -> np.ndarray:
        """Observation rows of step ``win.k0 + j``, computed for the rest of the
        window at once and recomputed when the window or the visible threats change."""
        w = self.world
        if self._obs_src is not win or self._obs_vv != w.visible_version:
            self._obs_src, self._obs_vv = win, w.visible_version
            self._obs_k0 = win.k0 + j
            self._obs_win = self._obs_model.observe(w, win.k0 + j, win.k1, win.distances[j:])
        return self._obs_win[win.k0 + j - self._obs_k0]

    def _summary(self) -> dict:
        w = self.world
        arr = w.arrived
        times = [float(t) if a else None for t, a in zip(w.arrival_time, arr)]
        # a UAV still flying counts with its estimated arrival time (now + remaining / v)
        est = np.where(arr, w.arrival_time, w.t + w.remaining[w.k] / w.speeds)
        flown = w.speeds * np.where(arr, w.arrival_time, w.t)
        ret = self._entry["ref_cost"] - np.array(self._cost)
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
