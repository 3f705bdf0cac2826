"""The analytical planner's replanning decision: the scripted baseline of the environment.

It lives here, beside the env, and not in ``unison.agents``, because the env
itself needs it: with ``action_reference="planner"`` an action is a correction of
this decision (residual learning), computed by the env at every decision epoch.
:class:`unison.agents.PlannerAgent` is the same decision as a policy.

At the start of an episode the UAVs fly the coordinated plan (with the env's
``initial_plan="planner"`` they already do; with ``"shortest"`` the first step
emits, for every UAV, the action that switches it to its planned path). In
flight the agent watches for the two events of thesis sec. 5.2:

- a pop-up threat revealed inside the sensor radius that the UAV's remaining
  path (its safety circle) would meet;
- a loss of separation with another UAV predicted along the remaining paths,
  among UAVs inside each other's sensor radius (the env's own prediction,
  :meth:`SimultaneousArrivalEnv.predicted_conflict_pairs`, the one its decision
  events and path-aware observations use);

and replans that UAV only: from its current pose to its target, lengthened so
that it still arrives at the reference time (``speed * (T_ref - t)`` of path
left, thesis eq. 4.3.3 applied to the remaining leg), first by the family's own
parameter (radius or tangent scaling), else through an intermediate waypoint on
the side whose triangle with the current position and the target has the
smaller area (thesis sec. 5.2), at growing offsets. A candidate is taken when
it is flyable, clear of every visible threat and keeps separation from the
others' remaining paths; among those, the one closest to the reference time,
then the smallest triangle. When none is safe, the least bad is kept and the
UAV flies on: it is a baseline, not an oracle, and the env's summary reports
what happened.

Every decision is emitted as an env action through the env's own codec
(continuous: the exact parameters, as float64 so the replay is exact;
discrete: the lattice action whose path is best by the same ranking).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq
from unison.planners.base import NoPathError, Path
from unison.planners.waypoints import triangle_area, via, waypoint_pose

KEEP_CONTINUOUS_GATE = -1.0


@dataclass(frozen=True)
class PlannerAgentConfig:
    """Knobs of the baseline.

    ``waypoint_fractions``: lateral waypoint offsets tried, as fractions of the
    chord to the target; ``separation_every``: steps between two separation
    predictions in ``decisions="steps"`` (in events mode, every decision epoch;
    the look-ahead is the env's ``lookahead``); ``horizon_steps``: how far ahead a
    candidate path's separation is checked (four times this, at most the
    episode); ``max_candidates``: bound on the candidates built per replan.
    """

    waypoint_fractions: tuple[float, ...] = (0.2, 0.35, 0.5, 0.75, 1.0, 1.4)
    separation_every: int = 5
    horizon_steps: int = 200
    max_candidates: int = 64


class PlannerBaseline:
    """The coordinated plan, replayed and repaired; see the module docstring.

    Args:
        env: the :class:`~unison.envs.SimultaneousArrivalEnv` it will act in (the
            agent is built once and used across resets).
        config: :class:`PlannerAgentConfig`.

    It emits absolute actions (``action_reference="absolute"``); see
    :class:`unison.agents.PlannerAgent` for its use as a policy.
    """

    name = "planner"

    def __init__(self, env: Any, config: PlannerAgentConfig | None = None):
        self.env = env
        self.config = config or PlannerAgentConfig()
        self._pending: dict[str, Any] = {}
        self._visible = 0
        self._steps = 0
        self.replans: list[dict] = []
        self.t_target = math.nan

    @property
    def _discrete(self) -> bool:
        # a residual's reference is the exact (continuous) decision, whatever the
        # env's action mode: the discrete lattice would be a coarser planner
        cfg = self.env.config
        return cfg.action_mode == "discrete" and cfg.action_reference == "absolute"

    # -- episode ----------------------------------------------------------------------

    def reset(self, env, observations, infos=None) -> None:
        if env is not self.env:
            self.env = env
        if env.config.action_reference != "absolute" and env._baseline is not self:
            raise ValueError(f"the planner baseline emits absolute actions: use it in an env "
                             f"with action_reference='absolute', got "
                             f"{env.config.action_reference!r} (with 'planner', the zero "
                             f"action is this baseline)")
        self._pending = {}
        # Only the known threats are in the plan: pop-ups already revealed at reset
        # count as news at the first step.
        self._visible = sum(1 for t in env.scenario.threats if t.known)
        self._steps = 0
        self.replans = []
        self.t_target = float(env.t_ref)
        if env.config.initial_plan != "planner" and env.plan is not None:
            for a in env.agents:
                i = env.agent_name_mapping[a]
                u = env.scenario.uavs[i]
                path = env.plan.paths[i]
                if path is None:
                    continue
                act = self._encode(a, path, u.start, u.target)
                if act is not None:
                    self._pending[a] = act

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, Any]:
        env = self.env
        actions = {a: self._keep(a) for a in observations}
        # A UAV switching to its planned path this step is not replanned in it.
        switching = {a: v for a, v in self._pending.items() if a in observations}
        actions.update(switching)
        self._pending = {}
        late = []
        for a in self._agents_to_replan([a for a in observations if a not in switching]):
            got = self._replan(a, self._need(a))
            if got is not None:
                actions[a], eta = got
                late.append(eta)
        if late and max(late) > self.t_target * (1 + 1e-9):
            # A detour made someone late: the others re-equalize to the new common
            # arrival time (the reference path of thesis sec. 4.3.1, now the detour).
            self.t_target = max(late)
            for a in observations:
                if a in switching or np.any(actions[a] != self._keep(a)):
                    continue
                if abs(self._eta(a) - self.t_target) > 1e-9 * self.t_target:
                    got = self._replan(a, self._need(a))
                    if got is not None:
                        actions[a] = got[0]
        self._steps += 1
        self._visible = len(env.visible_threats())
        return actions

    def _need(self, a: str) -> float:
        """Path length left for ``a`` to arrive at the common time."""
        u = self.env.scenario.uavs[self.env.agent_name_mapping[a]]
        return max(u.speed * (self.t_target - self.env.world.t), 0.0)

    def _eta(self, a: str) -> float:
        path, s0 = self._remaining(a)
        u = self.env.scenario.uavs[self.env.agent_name_mapping[a]]
        return self.env.world.t + (path.length - s0) / u.speed

    # -- events -----------------------------------------------------------------------

    def _agents_to_replan(self, live: list[str]) -> list[str]:
        env = self.env
        out: list[str] = []
        threats = env.visible_threats()
        if len(threats) > self._visible:
            for a in live:
                if not self._clear_of_threats(self._remaining(a), a, threats):
                    out.append(a)
        every = 1 if env.config.decisions == "events" else self.config.separation_every
        if self._steps % every == 0 and len(live) > 1:
            for a in self._predicted_conflicts(live):
                if a not in out:
                    out.append(a)
        return out

    def _remaining(self, a: str) -> tuple[Path, float]:
        """The path ``a`` flies and the arc length it has reached."""
        env = self.env
        return env.current_path(a), env.world.path_s(env.agent_name_mapping[a])

    def _future_positions(self, path: Path, s0: float, speed: float, n: int) -> np.ndarray:
        dt = self.env.config.dt
        s = s0 + speed * dt * np.arange(1, n + 1)
        return path.positions(np.minimum(s, path.length))

    def _predicted_conflicts(self, live: list[str]) -> list[str]:
        """UAVs whose remaining paths lose separation within the env's look-ahead,
        among pairs inside each other's sensor radius; of each pair, the later one
        is replanned."""
        out: list[str] = []
        for _a, b in self.env.predicted_conflict_pairs(live):
            if b not in out:
                out.append(b)
        return out

    # -- checks -----------------------------------------------------------------------

    def _clear_of_threats(self, path_s0: tuple[Path, float], a: str, threats) -> bool:
        path, s0 = path_s0
        r = self.env.scenario.uavs[self.env.agent_name_mapping[a]].safety_radius
        if not threats or path.length - s0 <= 0.0:
            return True
        s = np.arange(s0, path.length, r / 4.0)
        pts = path.positions(np.append(s, path.length))
        return all(float(np.min(t.distance(pts))) >= r for t in threats)

    def _separation_ok(self, a: str, path: Path) -> bool:
        env = self.env
        idx = env.agent_name_mapping
        uavs = env.scenario.uavs
        ua = uavs[idx[a]]
        n = min(self.config.horizon_steps * 4, env.max_steps)
        mine = self._future_positions(path, 0.0, ua.speed, n)
        for b in env.agents:
            if b == a:
                continue
            pb, sb = self._remaining(b)
            theirs = self._future_positions(pb, sb, uavs[idx[b]].speed, n)
            if np.min(np.linalg.norm(mine - theirs, axis=1)) < ua.safety_radius + \
                    uavs[idx[b]].safety_radius:
                return False
        return True

    # -- replanning -------------------------------------------------------------------

    def _keep(self, a: str):
        if self._discrete:
            return 0
        action = np.zeros(self.env.codec(a).size)
        action[0] = KEEP_CONTINUOUS_GATE
        return action

    def _encode(self, a: str, path: Path, start, goal):
        """The env action that rebuilds ``path`` from ``start`` (continuous mode), or
        None when the path's parameters are outside what actions express."""
        if self._discrete:
            return None
        try:
            return self.env.codec(a).encode(path.params, start=start, goal=goal)
        except ValueError:
            return None

    def _candidates(self, a: str, cur, goal, need: float):
        """Paths from ``cur`` to ``goal``: the direct one of length ``need``, then
        through waypoints at growing offsets (both sides), each lengthened to
        ``need`` or, failing that, the shortest through that waypoint."""
        env = self.env
        fam = env.family
        limits = env.codec(a).limits
        try:
            yield fam.lengthen(cur, goal, need, limits), 0.0, None
        except (NoPathError, ValueError):
            pass
        try:
            yield fam.shortest(cur, goal, limits), 0.0, None
        except (NoPathError, ValueError):
            pass
        chord = math.hypot(goal[0] - cur[0], goal[1] - cur[1])
        for side in (1.0, -1.0):
            fit = self._fit_waypoint(cur, goal, need, side * chord, limits)
            if fit is not None:
                yield fit
        built = 2
        for f in self.config.waypoint_fractions:
            for side in (1.0, -1.0):
                if built >= self.config.max_candidates:
                    return
                off = side * f * chord
                wp = waypoint_pose(cur, goal, off, env.dim)
                area = triangle_area(cur[: env.dim], wp[: env.dim], goal[: env.dim])
                for length in (need, None):
                    built += 1
                    try:
                        p = via(fam, cur, wp, goal, None if length else _shortest_params(
                            fam, wp, goal, limits), limits, length=length)
                    except (NoPathError, ValueError):
                        continue
                    p.params["waypoint_offset"] = off
                    if env.dim == 3:
                        p.params["waypoint_vertical"] = 0.0
                    yield p, area, off
                    break

    def _fit_waypoint(self, cur, goal, need: float, scale: float, limits):
        """The waypoint path whose two shortest legs have length ``need``: offset
        solved on ``[0, 3 scale]`` (a bounded scan, then Brent), for lengthening
        that no parameter of the direct shape reaches (e.g. aligned poses)."""
        env = self.env
        fam = env.family

        def path_at(off):
            wp = waypoint_pose(cur, goal, off, env.dim)
            return via(fam, cur, wp, goal, _shortest_params(fam, wp, goal, limits), limits)

        def excess(off):
            try:
                return path_at(off).length - need
            except (NoPathError, ValueError):
                return math.nan
        offs = np.linspace(0.05, 3.0, 12) * scale
        vals = [excess(o) for o in offs]
        for k in range(len(offs) - 1):
            v0, v1 = vals[k], vals[k + 1]
            if not (math.isfinite(v0) and math.isfinite(v1)) or np.sign(v0) == np.sign(v1):
                continue
            try:
                off = brentq(excess, offs[k], offs[k + 1], xtol=1e-12 * abs(scale), maxiter=100)
                p = path_at(off)
            except (NoPathError, ValueError, RuntimeError):
                continue
            p.params["waypoint_offset"] = float(off)
            if env.dim == 3:
                p.params["waypoint_vertical"] = 0.0
            wp = p.params["waypoint"]
            return p, triangle_area(cur[: env.dim], wp[: env.dim], goal[: env.dim]), off
        return None

    def _rank(self, a: str, path: Path, area: float, need: float) -> tuple:
        env = self.env
        limits = env.codec(a).limits
        if not path.is_flyable(limits):
            return (3, math.inf, area)
        bad = 0
        if not self._clear_of_threats((path, 0.0), a, env.visible_threats()):
            bad += 2
        if not self._separation_ok(a, path):
            bad += 1
        return (bad, abs(path.length - need), area)

    def _replan(self, a: str, need: float):
        """``(action, eta)`` of the best candidate for ``a``, or None to keep."""
        env = self.env
        i = env.agent_name_mapping[a]
        u = env.scenario.uavs[i]
        cur = tuple(float(v) for v in env.current_pose(a))
        goal = tuple(float(v) for v in u.target)
        if self._discrete:
            return self._replan_discrete(a, cur, goal, need)
        best = None
        for path, area, _off in self._candidates(a, cur, goal, need):
            rank = self._rank(a, path, area, need)
            if best is None or rank < best[0]:
                best = (rank, path)
            if rank[0] == 0 and rank[1] <= 1e-9 * max(need, 1.0):
                break
        if best is None:
            return None
        current = self._rank(a, env.current_path(a), 0.0, 0.0)
        if best[0][0] >= current[0] and current[0] > 0 and best[0][0] > 0:
            return None  # nothing better than what it flies
        act = self._encode(a, best[1], cur, goal)
        if act is None:
            return None
        self.replans.append({"agent": a, "t": env.world.t, "rank": best[0],
                             "params": dict(best[1].params)})
        return act, env.world.t + best[1].length / u.speed

    def _replan_discrete(self, a: str, cur, goal, need: float):
        """The lattice action ranked best for ``a`` and its eta, or None."""
        env = self.env
        codec = env.codec(a)
        u = env.scenario.uavs[env.agent_name_mapping[a]]
        best = None
        lattice = codec.lattice()
        for k in range(1, len(lattice)):
            dec = codec.decode(lattice[k])
            try:
                path = codec.build(cur, goal, dec)
            except (NoPathError, ValueError):
                continue
            area = 0.0
            if "waypoint" in path.params:
                area = triangle_area(cur[: env.dim], path.params["waypoint"][: env.dim],
                                     goal[: env.dim])
            rank = self._rank(a, path, area, need)
            if best is None or rank < best[0]:
                best = (rank, k, path.length)
        if best is None:
            return None
        self.replans.append({"agent": a, "t": env.world.t, "rank": best[0], "index": best[1]})
        return best[1], env.world.t + best[2] / u.speed


def _shortest_params(fam, start, goal, limits) -> dict:
    """Parameters of the family's shortest path (the second leg of a waypoint path
    flown as short as it can be)."""
    return dict(fam.shortest(start, goal, limits).params)
