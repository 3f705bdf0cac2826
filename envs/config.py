"""The environment's configuration: one validated, frozen dataclass.

Every field is checked in ``__post_init__`` and a bad value raises ``ValueError``
naming the field and what was expected. ``EnvConfig()`` is a sound 2D, 3-UAV
Dubins scenario drawn by the seeded generator ``planners.scenarios.generate``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

from unison.planners.base import check_finite, check_int, check_positive
from unison.planners.families import FAMILIES_2D, FAMILIES_3D

THREAT_MODES = ("none", "known", "popup", "mixed")
# fraction of the generated threats that are pop-up (hidden until sensed)
POPUP_FRACTION = {"none": 0.0, "known": 0.0, "popup": 1.0, "mixed": 0.5}
ACTION_MODES = ("continuous", "discrete")
DECISION_MODES = ("steps", "events")
ACTION_REFERENCES = ("absolute", "route", "planner")
RETURN_REFERENCES = ("plan", "planner")
INITIAL_PLANS = ("planner", "shortest")
RENDER_MODES = ("human", "rgb_array")


@dataclass(frozen=True)
class EnvConfig:
    """Configuration of :class:`~unison.envs.arrival_env.SimultaneousArrivalEnv`.

    Scenario (used by the generator when ``scenario`` is None; an explicit
    ``scenario`` brings its own UAVs and threats and overrides ``n_uavs``,
    ``dim``, ``speed``, ``kappa_max``, ``safety_radius``, ``sensor_radius``,
    ``n_threats``):

    - ``n_uavs``: number of UAVs (agents ``uav_0 ... uav_{n-1}``).
    - ``dim``: 2 or 3.
    - ``family``: curve family, ``dubins | clothoid | ph`` in 2D,
      ``dubins3d | airplane | ph3d`` in 3D (default: ``dubins`` / ``dubins3d``).
    - ``speed``, ``kappa_max``, ``safety_radius``, ``sensor_radius``: per-UAV
      figures handed to the generator.
    - ``threats``: ``none | known | popup | mixed`` (mixed: half pop-up);
      ``n_threats`` how many (ignored for ``none``).
    - ``scenario``: a ``planners.scenario.Scenario`` or None.
    - ``initial_plan``: ``planner`` (start on the coordinated plan) or
      ``shortest`` (start on each UAV's shortest flyable path).

    Simulation: ``dt`` (s per step), ``max_steps`` (truncation; ``max_cycles`` is
    accepted as its alias by :meth:`from_kwargs`), ``terminate_on_collision``.

    Decisions: ``decisions`` (``steps``: an action every ``dt``; ``events``: one
    ``env.step`` runs until the next decision event of a live UAV, a threat newly
    revealed, a loss of separation newly predicted within ``lookahead`` seconds,
    with ``blocked_events`` a path it has just chosen that still meets a visible
    threat (``blocked``: a second try, at the price of more decisions), or
    ``decision_interval`` seconds since its last decision (None: no periodic
    decisions); the inner steps' rewards are summed). ``lookahead`` is also the
    horizon of the predicted separations in the observations.

    Action reference: ``action_reference`` ``absolute`` (the action names a new
    path outright, :class:`~unison.envs.actions.ActionCodec`), ``route`` (the
    action is a change of route from the current path, zero keeps, and the env
    lengthens each replan to arrive at ``T_ref``,
    :class:`~unison.envs.actions.RouteCodec`) or ``planner`` (the action is a
    correction of the planner baseline's decision, zero is the planner; discrete:
    the planner's action, keep, or one of the discrete route actions).
    ``route_params``: route and planner actions also carry the family's parameters
    (radius, tangent scalings), which then replace the timing;
    ``route_dead_zone``: |a| below it is no change; ``route_scale``: the largest
    waypoint offset of a route action, as a fraction of the chord to the target
    (the timing can absorb small detours, rarely large ones).

    Actions: ``action_mode`` (``continuous | discrete``), ``waypoint_dead_zone``
    (|a| below it means no waypoint), ``waypoint_scale`` (largest lateral
    offset as a fraction of the chord to the target), ``vertical_scale`` (3D,
    likewise for the vertical offset).

    Observations: ``k_neighbours`` nearest UAVs and ``m_threats`` nearest visible
    threats inside the sensor radius; ``path_observations`` appends the event
    flags, each threat slot's clearance of the remaining path and each neighbour
    slot's predicted separation (:mod:`unison.envs.observations`);
    ``route_preview`` (route and residual actions) appends, for each discrete route
    action, its route's clearance from the visible threats and its length against
    the timing, as a polyline through its waypoint.

    Rewards (see :mod:`unison.envs.rewards`): ``w_arrival`` per second of
    arrival-time error, ``w_separation`` per step of lost separation,
    ``w_intrusion`` per step of threat intrusion, ``w_timeout`` for not arriving,
    ``w_replan`` per accepted replan. ``return_reference`` is the cost a return is
    measured against: ``"plan"`` (default) the coordinated plan flown unchanged
    (keeping returns 0), ``"planner"`` the planner baseline's own episode in the
    same scenario (the planner returns 0; one extra planner episode per new
    scenario, cached with its plan). The two differ by a constant per scenario, so
    the policy gradient's expectation is the same; ``"planner"`` takes the
    scenario's spread of returns out of training a residual (its advantages are
    what it gains over the planner). Evaluation reports ``"plan"`` returns.

    Scenario pool: ``scenario_pool`` = K > 0 draws every generated scenario from the
    seeds ``0 .. K-1`` (the env's generator picks one per reset), so that training
    meets K scenarios whose plans are computed once and cached
    (``plan_cache_size`` >= K keeps them all); 0 (default): a fresh scenario at
    every reset.

    Rendering: ``render_mode`` None, ``human`` or ``rgb_array``; ``render_size``
    (width, height) in pixels.
    """

    n_uavs: int = 3
    dim: int = 2
    family: str | None = None
    speed: float = 1.0
    kappa_max: float = 1.0
    safety_radius: float = 0.5
    sensor_radius: float = 6.0
    threats: str = "none"
    n_threats: int = 3
    scenario: Any = None
    initial_plan: str = "planner"
    dt: float = 0.1
    max_steps: int = 500
    terminate_on_collision: bool = False
    decisions: str = "steps"
    decision_interval: float | None = None
    lookahead: float = 20.0
    action_reference: str = "absolute"
    route_params: bool = False
    route_dead_zone: float = 0.2
    route_scale: float = 0.5
    path_observations: bool = True
    route_preview: bool = False
    blocked_events: bool = False
    action_mode: str = "continuous"
    waypoint_dead_zone: float = 0.1
    waypoint_scale: float = 1.5
    vertical_scale: float = 1.0
    k_neighbours: int = 3
    m_threats: int = 3
    w_arrival: float = 1.0
    w_separation: float = 1.0
    w_intrusion: float = 1.0
    w_timeout: float = 10.0
    w_replan: float = 0.0
    return_reference: str = "plan"
    render_mode: str | None = None
    render_size: tuple[int, int] = (800, 800)
    plan_cache_size: int = 64
    scenario_pool: int = 0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.scenario is not None:
            sc = self.scenario
            if not hasattr(sc, "uavs") or not hasattr(sc, "dim"):
                raise ValueError(f"scenario must be a planners.scenario.Scenario or None, "
                                 f"got {type(sc).__name__}")
            set_(self, "n_uavs", len(sc.uavs))
            set_(self, "dim", int(sc.dim))
        set_(self, "n_uavs", check_int("n_uavs", self.n_uavs, 1))
        if self.dim not in (2, 3) or isinstance(self.dim, bool):
            raise ValueError(f"dim must be 2 or 3, got {self.dim!r}")
        allowed = FAMILIES_2D if self.dim == 2 else FAMILIES_3D
        if self.family is None:
            set_(self, "family", allowed[0])
        if self.family not in allowed:
            raise ValueError(f"family must be one of {allowed} for dim={self.dim}, "
                             f"got {self.family!r}")
        for f in ("speed", "kappa_max", "safety_radius", "sensor_radius", "dt",
                  "waypoint_scale", "vertical_scale", "route_scale"):
            set_(self, f, check_positive(f, getattr(self, f)))
        if self.sensor_radius <= self.safety_radius:
            raise ValueError(f"sensor_radius must be > safety_radius ({self.safety_radius}), "
                             f"got {self.sensor_radius}")
        if self.threats not in THREAT_MODES:
            raise ValueError(f"threats must be one of {THREAT_MODES}, got {self.threats!r}")
        set_(self, "n_threats", check_int("n_threats", self.n_threats, 0))
        if self.scenario is not None:
            set_(self, "n_threats", len(self.scenario.threats))
        if self.initial_plan not in INITIAL_PLANS:
            raise ValueError(f"initial_plan must be one of {INITIAL_PLANS}, "
                             f"got {self.initial_plan!r}")
        set_(self, "max_steps", check_int("max_steps", self.max_steps, 1))
        if not isinstance(self.terminate_on_collision, bool):
            raise ValueError(f"terminate_on_collision must be a bool, "
                             f"got {self.terminate_on_collision!r}")
        if self.action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, "
                             f"got {self.action_mode!r}")
        if self.decisions not in DECISION_MODES:
            raise ValueError(f"decisions must be one of {DECISION_MODES}, "
                             f"got {self.decisions!r}")
        if self.decision_interval is not None:
            set_(self, "decision_interval",
                 check_positive("decision_interval", self.decision_interval))
        set_(self, "lookahead", check_positive("lookahead", self.lookahead))
        if self.action_reference not in ACTION_REFERENCES:
            raise ValueError(f"action_reference must be one of {ACTION_REFERENCES}, "
                             f"got {self.action_reference!r}")
        for f in ("route_params", "path_observations", "route_preview", "blocked_events"):
            if not isinstance(getattr(self, f), bool):
                raise ValueError(f"{f} must be a bool, got {getattr(self, f)!r}")
        if self.route_preview and self.action_reference == "absolute":
            raise ValueError("route_preview=True previews route actions: it needs "
                             "action_reference='route' or 'planner', got 'absolute'")
        rdz = check_finite("route_dead_zone", self.route_dead_zone)
        if not 0.0 < rdz < 1.0:
            raise ValueError(f"route_dead_zone must lie in (0, 1), got {rdz!r}")
        set_(self, "route_dead_zone", rdz)
        dz = check_finite("waypoint_dead_zone", self.waypoint_dead_zone)
        if not 0.0 < dz < 1.0:
            raise ValueError(f"waypoint_dead_zone must lie in (0, 1), got {dz!r}")
        set_(self, "waypoint_dead_zone", dz)
        set_(self, "k_neighbours", check_int("k_neighbours", self.k_neighbours, 0))
        set_(self, "m_threats", check_int("m_threats", self.m_threats, 0))
        for f in ("w_arrival", "w_separation", "w_intrusion", "w_timeout", "w_replan"):
            v = check_finite(f, getattr(self, f))
            if v < 0.0:
                raise ValueError(f"{f} must be >= 0, got {v!r}")
            set_(self, f, v)
        if self.return_reference not in RETURN_REFERENCES:
            raise ValueError(f"return_reference must be one of {RETURN_REFERENCES}, "
                             f"got {self.return_reference!r}")
        if self.render_mode is not None and self.render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be None or one of {RENDER_MODES}, "
                             f"got {self.render_mode!r}")
        try:
            w, h = (int(v) for v in self.render_size)
        except (TypeError, ValueError):
            raise ValueError(f"render_size must be (width, height), "
                             f"got {self.render_size!r}") from None
        if w < 16 or h < 16:
            raise ValueError(f"render_size must be at least (16, 16), got {self.render_size!r}")
        set_(self, "render_size", (w, h))
        set_(self, "plan_cache_size", check_int("plan_cache_size", self.plan_cache_size, 0))
        set_(self, "scenario_pool", check_int("scenario_pool", self.scenario_pool, 0))

    @property
    def popup_fraction(self) -> float:
        return POPUP_FRACTION[self.threats]

    @property
    def generated_threats(self) -> int:
        """Threats the generator is asked for (0 when ``threats == "none"``)."""
        return 0 if self.threats == "none" else self.n_threats

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> EnvConfig:
        """Build from keyword arguments; ``max_cycles`` is an alias of ``max_steps``
        (PettingZoo's test utilities pass it) and ``config=`` an EnvConfig to start
        from. Unknown names raise ``ValueError`` listing the valid ones."""
        base = kwargs.pop("config", None)
        if "max_cycles" in kwargs:
            mc = kwargs.pop("max_cycles")
            if "max_steps" in kwargs and kwargs["max_steps"] != mc:
                raise ValueError("give max_steps or its alias max_cycles, not both")
            kwargs["max_steps"] = mc
        names = {f.name for f in fields(cls)}
        bad = sorted(set(kwargs) - names)
        if bad:
            raise ValueError(f"unknown configuration names {bad}; valid: {sorted(names)}")
        if base is not None:
            if not isinstance(base, EnvConfig):
                raise ValueError(f"config must be an EnvConfig, got {type(base).__name__}")
            return replace(base, **kwargs)
        return cls(**kwargs)
