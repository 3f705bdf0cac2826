"""The analytical coordinator: equal-length, flyable, safe paths (thesis algorithms 4.4, 5.3).

:func:`plan` takes a :class:`~unison.planners.scenario.Scenario` and a curve family
and returns a :class:`Plan`. The method is the thesis's, made explicit:

1. a flyable path per UAV, the family's shortest (sec. 4.1);
2. the reference: the longest of them, eq. 4.3.2; every other path is lengthened
   to it by its family's own parameter, eq. 4.3.3 (:meth:`Family.lengthen`);
3. the safety test (eqs. 4.2.1, 4.2.5 and the threat test 5.1.1, all decided by
   :func:`unison.planners.safety.check`);
4. replanning of the UAVs that conflict, and only those (sec. 5.2): the next word
   at the same length (for a word-less family such as PH, the next tangent-scaling
   direction), then an intermediate waypoint on the side whose triangle with the
   start and the target has the smaller area, at least one safety radius clear of
   the threat; a replanned path that must be longer than the reference becomes the
   new reference (every other path is re-lengthened); a UAV may also step aside,
   trading its conflict with the partner for as many with UAVs still to be
   replanned (two UAVs that must move together); when no single UAV can be
   replanned, or ``patience`` rounds leave conflicts, the common length grows for
   the whole team (step vii of algorithm 4.4). A candidate is screened against the
   threats (a Lipschitz bound on sampled distances) and the UAVs whose bounding
   boxes meet its own (min-conflicts: the first with none, else the one with the
   fewest if that improves on the current path); threat waypoints are placed where
   the chords start -> waypoint -> target clear every known threat, and
   candidates whose chords lie deep in a threat cost no family call;
5. repeat from 3 until safe or ``max_iterations``.

Crowds. A fleet flying one way (the generator's lattices) has chords that are
near translates of one another and lengths that differ by a little: no turn
radius lengthens an aligned UAV by that little, and a lone detour swings into
its neighbours. When more than ``max_local`` UAVs cannot be lengthened by their
own parameters, or more than ``max_local`` conflict in pairs, the team takes
its *common detour*: every UAV not detouring around a threat takes a fitted
waypoint on the left of its chord, at a common time grown by the smallest
power of ``formation_growth`` at which those detours, predicted by their chords,
keep every pair apart. Translated chords give translated detours, so the
fleet's spacing is kept. Nothing is claimed from the prediction: the safety
test decides, and local replanning continues from there.

Clutter (issue 17). Among several threats one intermediate waypoint is often not
enough: the detour around one threat runs into the next, or into a neighbour.
Where the method above leaves conflicts (and only there: every plan it makes is
returned unchanged; ``PlanConfig(clutter=False)`` switches this off), two more
passes start from scratch. The *route pass* puts every UAV whose shortest path
meets a known threat on a route of several waypoints, the shortest polyline of a
visibility graph of the threats grown by the safety radius and a margin for the
turns (:mod:`unison.planners.routes`), flown as the family's own shortest legs
between the route's corners with the length beyond them given to one leg (which
one is the route's timing, so the leg choices are its retimings), and offers
those routes to every replanning. The *prioritized pass* places the UAVs one at a
time, the threatened first, each on its first candidate clear of the threats and
of the UAVs placed before it, routes in lanes one safety diameter apart; a UAV
that finds none has the placed UAVs that block it placed again around it (an
ejection chain: they yield), else the common time grows. The safety test decides
every pass; the plan's reason then says what each pass left.

Unequal speeds (a generalization the thesis does not make): equal arrival *time*
T means ``length_i = speed_i * T``; the reference is the UAV with the largest
shortest time ``min_length_i / speed_i``, and the separation test is made at equal
time (the safety module's ``speeds``).

Pop-up threats (``known=False``) are not known to the planner: it plans around
known threats only; the environment reveals the others in flight.

What no plan can fix is reported before any planning: starts or targets closer
than the safety radii, a start or target inside a threat, and, in the plane, two
UAVs that depart (or arrive) together so close and converging that their turn
limits cannot take them apart in time. The last is a proof, not a search: a
bound on how far each UAV can move in every direction in a given time
(:func:`_turn_integral`), and sharper for a family whose paths start and end at
zero curvature with bounded sharpness (``sharpness_limited``, the clothoids).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import brentq
from scipy.spatial import cKDTree
from scipy.special import fresnel

from . import safety as _safety
from .base import Family, Limits, NoPathError, Path, PiecewisePath, check_int, triu_pairs
from .families import get_family
from .routes import VisibilityGraph, footprints
from .waypoints import via, waypoint_pose

__all__ = ["Plan", "PlanConfig", "plan", "turn_apart_conflicts"]

_MAX_SCREEN_SAMPLES = 2_000_000  # bound on the samples of one replanning screen
_WINDOW = 8                      # time steps per box of the replanning screen's pruning
# bounded work of the turn-apart proof (_Coordinator._turn_apart), per pair
_BOUND_TIMES = 48                # times at which the bound is tried
_BOUND_DIRECTIONS = 720          # directions of its first maximization
_BOUND_CELLS = 64                # cells searched again at most, per time
_BOUND_SPLIT = 32                # sub-directions per cell searched again
_PRIORITY_RESTARTS = 8           # reorderings of the prioritized pass per common length


def _turn_integral(alpha, s, kappa, sigma) -> np.ndarray:
    """``J(alpha, s) = int_0^s cos(max(alpha - g(u), 0)) du``, in closed form.

    ``g(u)`` bounds how far the heading can turn in arc length ``u``: ``kappa u``
    under a curvature bound alone (``sigma`` infinite); with a sharpness bound
    ``sigma`` and zero curvature at the path's end (clothoid paths, thesis
    eq. 2.3.1), ``sigma u^2 / 2`` up to ``u = kappa / sigma`` and ``kappa u -
    kappa^2 / (2 sigma)`` beyond. A tangent within ``g(u)`` of its first direction
    makes an angle of at least ``alpha - g(u)`` with a direction ``alpha`` away
    from that one, so ``J`` bounds how far a UAV can advance in that direction
    (the quadratic part by Fresnel integrals, as in eq. 2.3.7). All arguments
    broadcast; ``alpha`` lies in [0, pi].
    """
    alpha, s, kappa, sigma = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                                  for x in (alpha, s, kappa, sigma)))
    lim = np.isfinite(sigma)
    if not lim.any():  # a curvature bound alone (Dubins): the same terms, no Fresnel part
        s_star = (alpha + 0.0) / kappa
        b = np.minimum(s, s_star)
        out = np.maximum(s - s_star, 0.0) + 0.0
        g_b = np.where(b > 0.0, kappa * b - 0.0, 0.0)
        return out + np.where(b > 0.0, (np.sin(alpha - 0.0) - np.sin(alpha - g_b)) / kappa, 0.0)
    sg = np.where(lim, sigma, 1.0)
    s1 = np.where(lim, kappa / sg, 0.0)
    d1 = np.where(lim, 0.5 * kappa * kappa / sg, 0.0)
    # where g reaches alpha: beyond, the tangent may point along the direction
    s_star = np.where(lim & (alpha <= d1), np.sqrt(2.0 * np.maximum(alpha, 0.0) / sg),
                      (alpha + d1) / kappa)
    b = np.minimum(s, s_star)
    fs, fc = fresnel(np.where(lim, np.minimum(b, s1), 0.0) * np.sqrt(sg / math.pi))
    out = np.maximum(s - s_star, 0.0) + np.where(
        lim, np.sqrt(math.pi / sg) * (np.cos(alpha) * fc + np.sin(alpha) * fs), 0.0)
    g_b = np.where(b > s1, kappa * b - d1, d1)
    return out + np.where(b > s1, (np.sin(alpha - d1) - np.sin(alpha - g_b)) / kappa, 0.0)


def _pairs_near(X: np.ndarray, r: float) -> np.ndarray:
    """Pairs ``(i, j)``, i < j, of the points ``X`` at most ``r`` apart, and for a
    few points possibly some a rounding more: every pair of
    ``cKDTree(X).query_pairs(r)``, for callers that test the distance again (and
    sort the pairs themselves)."""
    n = len(X)
    if n > 16:
        return cKDTree(X).query_pairs(r, output_type="ndarray")
    a, b = triu_pairs(n)
    d = np.sqrt(np.sum((X[a] - X[b]) ** 2, axis=1))
    return np.column_stack([a, b])[d <= r * (1.0 + 1e-9) + 1e-300]


def _box_gap(lo: np.ndarray, hi: np.ndarray, lo2: np.ndarray, hi2: np.ndarray) -> np.ndarray:
    """Euclidean gap between the boxes ``[lo, hi]`` (n, dim) and the box ``[lo2, hi2]``
    (0 where they meet): a lower bound of the distance between any points of the
    two, so of a 1-Lipschitz distance function's drop from one box to the other."""
    return np.linalg.norm(np.maximum(np.maximum(lo2 - hi, lo - hi2), 0.0), axis=1)


# --------------------------------------------------------------------------- config / result


@dataclass(frozen=True)
class PlanConfig:
    """Bounds and knobs of the coordinator.

    ``max_iterations`` bounds the test-replan loop; ``rtol`` is the relative
    tolerance of equal lengths (times); ``growth`` the factor by which the common
    arrival time grows when no conflicting UAV can be replanned or ``patience``
    replanning rounds did not make the plan safe, at most ``max_growths`` times;
    ``formation_growth`` the factor of the first growth, which sends the team on
    its common detour (see ``_Coordinator._grow``); it comes at once, before any
    one-by-one replanning, when more than ``max_local`` UAVs conflict in pairs;
    ``scan_points`` the grid on which a word's parameter is scanned to bracket a
    length; ``waypoint_fractions`` where pair-conflict
    waypoints go, as fractions of the offset at which the two straight chords to
    and from the waypoint alone have the reference length. ``clutter`` turns
    on the route and prioritized passes where the thesis's replanning leaves
    conflicts among known threats (see the module docstring; plans it makes are
    never changed); ``route_margins`` are the turn radii added to the safety
    radius to grow the threats for the routes' visibility graph, one graph per
    margin; ``route_alternatives`` how many routes besides the shortest pass a
    threat of the shortest on its other side.
    """

    max_iterations: int = 40
    rtol: float = 1e-9
    growth: float = 1.12
    max_growths: int = 6
    formation_growth: float = 1.03
    patience: int = 3
    max_local: int = 4
    max_candidates: int = 14
    scan_points: int = 25
    waypoint_fractions: tuple[float, ...] = (0.3, 0.55, 0.8)
    threat_margins: tuple[float, ...] = (0.0, 1.0, 2.5, 4.0, 6.0)
    clutter: bool = True
    route_margins: tuple[float, ...] = (0.5, 1.5)
    route_alternatives: int = 3

    def __post_init__(self) -> None:
        for name, lo in (("max_iterations", 1), ("max_local", 0), ("max_candidates", 1),
                         ("patience", 1), ("max_growths", 0), ("scan_points", 3),
                         ("route_alternatives", 0)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), lo))
        if not (isinstance(self.rtol, float | int) and 0.0 < self.rtol <= 1e-3):
            raise ValueError(f"rtol must lie in (0, 1e-3], got {self.rtol!r}")
        if not (isinstance(self.growth, float | int) and 1.0 < self.growth <= 2.0):
            raise ValueError(f"growth must lie in (1, 2], got {self.growth!r}")
        if not (isinstance(self.formation_growth, float | int)
                and 1.0 < self.formation_growth <= 2.0):
            raise ValueError(f"formation_growth must lie in (1, 2], got {self.formation_growth!r}")
        if not self.waypoint_fractions or not all(0.0 < f < 1.0 for f in self.waypoint_fractions):
            raise ValueError("waypoint_fractions must be a non-empty tuple of numbers in (0, 1), "
                             f"got {self.waypoint_fractions!r}")
        if not all(m >= 0.0 for m in self.threat_margins):
            raise ValueError(f"threat_margins must be numbers >= 0, got {self.threat_margins!r}")
        if not isinstance(self.clutter, bool):
            raise ValueError(f"clutter must be True or False, got {self.clutter!r}")
        if not (isinstance(self.route_margins, tuple) and self.route_margins and all(
                isinstance(m, float | int) and math.isfinite(m) and m >= 0.0
                for m in self.route_margins)):
            raise ValueError("route_margins must be a non-empty tuple of numbers >= 0, "
                             f"got {self.route_margins!r}")


@dataclass(frozen=True)
class Plan:
    """A coordinated plan.

    ``paths`` in the order of ``scenario.uavs``; ``length`` the common length (with
    unequal speeds: the reference UAV's length, see ``lengths``); ``arrival_time``
    the common arrival time ``length_i / speed_i``; ``ok`` is True only when every
    path is flyable, of equal time to ``rtol`` and the final safety test passed;
    otherwise ``reason`` says what still fails. ``report`` holds per-UAV params
    and lengths, per-pair separations and crossing figures, threat clearances,
    the replanning steps taken and the iteration count; ``safety`` is the final
    :class:`~unison.planners.safety.SafetyReport`. A UAV for which no path exists
    (then ``ok`` is False) has ``None`` as its path, length and arrival time, and
    the plan's ``length`` / ``arrival_time`` are those of the longest path that
    exists (0.0 when none does): no figure is NaN.
    """

    paths: tuple[Path | None, ...]
    family: str
    length: float
    arrival_time: float
    ok: bool
    reason: str
    report: dict = field(repr=False)
    safety: Any = field(repr=False)
    arrival_times: tuple[float | None, ...] = ()
    lengths: tuple[float | None, ...] = ()


# --------------------------------------------------------------------------- options


@dataclass(frozen=True)
class _Option:
    """One way to realize a UAV's path at a prescribed length.

    ``auto``: :meth:`Family.lengthen` (the family picks the word); ``word``: the
    given word (or, for word-less families, the tangent-scaling direction
    ``active``) with its parameters solved for the length; ``waypoint``: through
    :func:`waypoint_pose` ``(offset, vertical)`` via :func:`via`, the second leg
    lengthened; ``fit``: a waypoint on side ``offset`` (its sign) whose offset is
    solved so that the two shortest legs together have the length, which works
    where no parameter of the direct shape can lengthen it (aligned poses).
    """

    kind: str
    word: str | None = None
    active: tuple[str, ...] = ()
    offset: float = 0.0
    vertical: float = 0.0
    route: tuple[tuple[float, ...], ...] = ()
    leg: int = -1

    def describe(self) -> dict:
        if self.kind == "auto":
            return {"kind": "auto"}
        if self.kind == "route":
            return {"kind": "route", "waypoints": [list(w) for w in self.route],
                    "lengthened_leg": self.leg}
        if self.kind == "word":
            return {"kind": "word", "word": self.word, "active": list(self.active)}
        if self.kind == "fit":
            return {"kind": "fit", "side": 1 if self.offset > 0 else -1,
                    "min_offset": abs(self.offset)}
        return {"kind": "waypoint", "offset": self.offset, "vertical": self.vertical}


_AUTO = _Option("auto")


@dataclass
class _UAVState:
    """The coordinator's working record of one UAV."""

    start: Any
    goal: Any
    limits: Limits
    speed: float
    radius: float
    dim: int
    shortest: Path | None = None
    option: _Option = _AUTO
    path: Path | None = None
    tried: set = field(default_factory=set)
    min_cache: dict = field(default_factory=dict)
    replans: int = 0
    for_threat: bool = False


# --------------------------------------------------------------------------- the planner


class _Coordinator:
    def __init__(self, scenario, family: Family, cfg: PlanConfig, mode: str = "thesis"):
        self.sc, self.fam, self.cfg = scenario, family, cfg
        # the passes of run: "thesis" replanning, then with visibility-graph
        # "routes" around the threats, then "prioritized" (UAVs placed one by one)
        self.mode = mode
        self.routes = mode != "thesis"
        self._graphs: dict[float, VisibilityGraph] = {}
        self._footprints = None
        self.end = ""  # how the last _run ended: "", "impossible", "failed"
        self._own_first = False  # the prioritized pass's order of a free UAV's candidates
        self.known = tuple(t for t in scenario.threats if getattr(t, "known", True))
        self.known_index = [i for i, t in enumerate(scenario.threats) if getattr(t, "known", True)]
        self.bounds: dict[int, dict] = {}
        self.steps: list[dict] = []
        self._boxes: dict = {}
        self._pos: dict = {}
        self._met: dict[int, list[int]] = {}
        self.family_calls = 0
        self.safety_checks = 0
        self.u: list[_UAVState] = []
        for uav in scenario.uavs:
            self.u.append(_UAVState(start=uav.start, goal=uav.target, limits=uav.limits,
                                    speed=float(uav.speed), radius=float(uav.safety_radius),
                                    dim=scenario.dim))
        self.equal_speeds = len({u.speed for u in self.u}) <= 1
        self._rmax = max(u.radius for u in self.u)
        boxes = [t.aabb() for t in self.known]
        self._threat_boxes = tuple(np.array([b[k] for b in boxes], dtype=float).reshape(
            len(boxes), scenario.dim) for k in (0, 1))
        n, dim = len(self.u), scenario.dim
        # _path_boxes: lo, hi, has a path, the path each row was computed for
        self._table = (np.zeros((n, dim)), np.zeros((n, dim)), np.zeros(n, dtype=bool),
                       [None] * n)
        # the team's common detour (_grow): a fitted waypoint left of every chord
        self.formation = _Option("fit", offset=1.0)

    # -- realizing one option at one length --------------------------------------------

    def _within(self, got: float, want: float) -> bool:
        return abs(got - want) <= self.cfg.rtol * want

    def _flyable(self, p: Path, u: _UAVState) -> Path:
        if not p.is_flyable(u.limits):
            raise NoPathError(f"the {p.kind} path is not flyable (max curvature "
                              f"{p.max_curvature:.6g} > {u.limits.kappa_max:.6g})")
        return p

    def _shortest(self, u: _UAVState, a, b) -> Path:
        self.family_calls += 1
        return self.fam.shortest(a, b, u.limits)

    def min_length(self, u: _UAVState, opt: _Option) -> float:
        """The shortest length ``opt`` can realize (inf when it cannot)."""
        if opt in u.min_cache:
            return u.min_cache[opt]
        m = math.inf
        try:
            if opt.kind == "auto":
                m = u.shortest.length if u.shortest is not None else math.inf
            elif opt.kind == "waypoint":
                m = self._via_min(u, opt.offset, opt.vertical)
            elif opt.kind == "fit":
                m = self._via_min(u, math.copysign(self._fit_h0(u, opt), opt.offset), 0.0)
            elif opt.kind == "route":
                m = sum(leg.length for leg in self._route_legs(u, opt))
            else:
                lengths = self._scan(u, opt)[1]
                if np.any(np.isfinite(lengths)):
                    m = float(np.nanmin(lengths))
        except (NoPathError, ValueError):
            m = math.inf
        u.min_cache[opt] = m
        return m

    def realize(self, u: _UAVState, opt: _Option, length: float) -> Path:
        """The path of ``opt`` with length ``length`` (rtol); NoPathError if none."""
        if opt.kind == "auto":
            if u.shortest is None:
                raise NoPathError("the family has no path from start to target")
            if self._within(u.shortest.length, length):
                return u.shortest
            if length < u.shortest.length:
                raise NoPathError(f"length {length:.9g} is below the shortest "
                                  f"{u.shortest.length:.9g}")
            self.family_calls += 1
            p = self.fam.lengthen(u.start, u.goal, length, u.limits, self.cfg.rtol)
        elif opt.kind == "word":
            p = self._solve_word(u, opt, length)
        elif opt.kind == "fit":
            p = self._fit_waypoint(u, opt, length)
        elif opt.kind == "route":
            p = self._route_path(u, opt, length)
        else:
            wp, leg1, leg2 = self._legs(u, opt.offset, opt.vertical)
            m = leg1.length + leg2.length
            self.family_calls += 1
            if self._within(m, length):
                p = self._via_shortest(u, opt.offset, opt.vertical)
            elif length < m:
                raise NoPathError(f"length {length:.9g} is below the {m:.9g} of the "
                                  "shortest path through the waypoint")
            else:
                p = via(self.fam, u.start, wp, u.goal, None, u.limits, length=length)
            p.params["waypoint_offset"] = float(opt.offset)
            if u.dim == 3:
                p.params["waypoint_vertical"] = float(opt.vertical)
        if not self._within(p.length, length):
            raise NoPathError(f"the family returned length {p.length:.12g} for "
                              f"{length:.12g}, outside rtol {self.cfg.rtol:g}")
        return self._flyable(p, u)

    # -- one word, its parameters solved for a length (eq. 4.3.3) -----------------------

    def _legs(self, u: _UAVState, offset: float, vertical: float):
        """The waypoint and the two shortest legs through it, cached per offset: the
        fit's bracket, Brent and the final path ask for the same offsets again."""
        key = ("legs", float(offset), float(vertical))
        # the waypoint outside the memo's guard: a bad offset is the caller's error
        wp = None if key in u.min_cache else waypoint_pose(u.start, u.goal, offset, u.dim,
                                                            vertical)
        return self._memo(u, key, lambda: (wp, self._shortest(u, u.start, wp),
                                           self._shortest(u, wp, u.goal)))

    @staticmethod
    def _memo(u: _UAVState, key: tuple, build):
        """``build()`` once per UAV and key; a leg that does not exist is remembered
        as its message and raised again as NoPathError at every ask."""
        hit = u.min_cache.get(key)
        if hit is None:
            try:
                hit = build()
            except (NoPathError, ValueError) as e:
                hit = str(e)
            u.min_cache[key] = hit
        if isinstance(hit, str):
            raise NoPathError(hit)
        return hit

    def _via_shortest(self, u: _UAVState, offset: float, vertical: float) -> Path:
        """start -> waypoint -> target by the two shortest legs: :func:`via` with the
        second leg's own parameters, from the cached legs."""
        wp, leg1, leg2 = self._legs(u, offset, vertical)
        params = dict(leg2.params)
        params["waypoint"] = tuple(float(v) for v in wp)
        return PiecewisePath([leg1, leg2], kind=self.fam.name, params=params)

    def _via_min(self, u: _UAVState, offset: float, vertical: float) -> float:
        _, leg1, leg2 = self._legs(u, offset, vertical)
        return leg1.length + leg2.length

    # -- routes of several waypoints around the threats (the route pass) ----------------

    def _route_legs(self, u: _UAVState, opt: _Option) -> list[Path]:
        """The family's shortest legs start -> each waypoint of ``opt.route`` ->
        target, cached per route (every leg choice of a route shares them)."""
        poses = [u.start, *opt.route, u.goal]
        return self._memo(u, ("route", opt.route),
                          lambda: [self._flyable(self._shortest(u, a, b), u)
                                   for a, b in zip(poses[:-1], poses[1:])])

    def _route_path(self, u: _UAVState, opt: _Option, length: float) -> Path:
        """The route's legs with the length beyond their sum given to one leg
        (:meth:`Family.lengthen`, eq. 4.3.3 on that leg alone): ``opt.leg`` first,
        then the others, longest first (at most three tries). Which leg takes the
        length is when the UAV spends it, so the leg choices of one route are its
        retimings: a loiter early or late changes who is where at equal time."""
        legs = self._route_legs(u, opt)
        m = sum(leg.length for leg in legs)
        poses = [u.start, *opt.route, u.goal]
        parts = None
        if self._within(m, length):
            parts = list(legs)
        elif length < m:
            raise NoPathError(f"length {length:.9g} is below the {m:.9g} of the shortest "
                              "legs of the route")
        else:
            first = opt.leg % len(legs)
            order = [first] + sorted((k for k in range(len(legs)) if k != first),
                                     key=lambda k: -legs[k].length)
            for k in order[:3]:
                q = self._lengthen_leg(u, poses[k], poses[k + 1], legs[k].length + length - m)
                if q is None:
                    continue
                cand = legs[:k] + [q] + legs[k + 1:]
                if self._within(sum(c.length for c in cand), length):
                    parts = cand
                    break
        if parts is None:
            raise NoPathError(f"no leg of the route lengthens it to {length:.9g}")
        # the legs' own waypoint entries are relative to their legs, not to the UAV's
        # chord (waypoint_pose): the route's waypoints are the record
        params = {k: v for k, v in parts[-1].params.items() if not k.startswith("waypoint")}
        params["route"] = tuple(tuple(float(v) for v in w) for w in opt.route)
        params["legs"] = tuple(dict(q.params) for q in parts)
        return PiecewisePath(parts, kind=self.fam.name, params=params)

    def _lengthen_leg(self, u: _UAVState, a, b, length: float) -> Path | None:
        """One leg a -> b of ``length``: the family's own lengthening (eq. 4.3.3),
        else a fitted waypoint beside the leg (:meth:`_fit_waypoint` on the leg as
        if it were a UAV's chord; a PH quintic lengthens by a few per cent only),
        on the side farther from the known threats first. None if neither works."""
        self.family_calls += 1
        try:
            q = self.fam.lengthen(a, b, length, u.limits, self.cfg.rtol)
            if q.is_flyable(u.limits) and self._within(q.length, length):
                return q
        except (NoPathError, ValueError):
            pass
        leg = _UAVState(start=a, goal=b, limits=u.limits, speed=u.speed, radius=u.radius,
                        dim=u.dim)
        _, _, d, n = self._chord(leg)
        h = 0.5 * math.sqrt(max(length * length - d * d, 0.0))
        mid = 0.5 * (np.array(list(a)[:2], dtype=float) + np.array(list(b)[:2], dtype=float))
        sides = [1.0, -1.0]
        if self._footprints is not None and len(self._footprints):
            clear = {sg: float(self._footprints.distance(mid + sg * h * n).min())
                     for sg in sides}
            sides = sorted(sides, key=lambda sg: -clear[sg])
        for sg in sides:
            try:
                q = self._fit_waypoint(leg, _Option("fit", offset=sg), length)
            except (NoPathError, ValueError):
                continue
            if q.is_flyable(u.limits):
                return q
        return None

    def _graph(self, pad: float) -> VisibilityGraph:
        """The visibility graph of the known threats grown by ``pad``, one per pad
        and plan (its corner-to-corner part is the same for every UAV)."""
        g = self._graphs.get(pad)
        if g is None:
            if self._footprints is None:
                self._footprints = footprints(self.known)
            g = self._graphs[pad] = VisibilityGraph(self._footprints, pad)
        return g

    def _route_poses(self, u: _UAVState, poly: np.ndarray) -> tuple[tuple[float, ...], ...]:
        """Waypoint poses at the inner corners of a route ``poly`` (k, 2): heading
        the bisector of the route's directions in and out, so that both legs turn
        half the corner each (and stay outside the grown footprint, whose polygon
        the corner is on); in 3D at the altitude interpolated along the route, level
        (the waypoints of :func:`waypoint_pose` are level too)."""
        seg = np.diff(poly, axis=0)
        ln = np.linalg.norm(seg, axis=1)
        unit = seg / np.maximum(ln, 1e-300)[:, None]
        bis = unit[:-1] + unit[1:]
        head = np.arctan2(bis[:, 1], bis[:, 0])
        out = []
        if u.dim == 2:
            for (x, y), h in zip(poly[1:-1], head):
                out.append((float(x), float(y), float(h)))
        else:
            za, zb = float(u.start.z), float(u.goal.z)
            frac = np.cumsum(ln)[:-1] / max(float(ln.sum()), 1e-300)
            for (x, y), h, f in zip(poly[1:-1], head, frac):
                out.append((float(x), float(y), za + float(f) * (zb - za), float(h), 0.0))
        return tuple(out)

    def _route_options(self, u: _UAVState, lanes: tuple[int, ...] = (0,)) -> list[_Option]:
        """Routes around the known threats (:mod:`unison.planners.routes`), for each
        pad (the safety radius and ``route_margins`` turn radii: the legs' turns
        swing a little beyond the corners' polygons) and each alternative, in order
        of the route's length; each route with its length given to the last leg,
        the first, or the middle one (its retimings, :meth:`_route_path`)."""
        if not self.known:
            return []
        key = ("routes", lanes)  # asked again at every replanning of the UAV
        if key in u.min_cache:
            return u.min_cache[key]
        a = (float(u.start.x), float(u.start.y))
        b = (float(u.goal.x), float(u.goal.y))
        found = []
        for lane in lanes:
            for m in self.cfg.route_margins:
                pad = 1.02 * u.radius * (1.0 + 2.0 * lane) + float(m) * u.limits.r_min
                for poly in self._graph(pad).routes(a, b, self.cfg.route_alternatives):
                    found.append((lane, float(np.linalg.norm(np.diff(poly, axis=0),
                                                             axis=1).sum()),
                                  self._route_poses(u, poly)))
        found.sort(key=lambda x: x[:2])
        opts = []
        for _, _, wps in found:
            for leg in dict.fromkeys((-1, 0, (len(wps) + 1) // 2)):
                opts.append(_Option("route", route=wps, leg=leg))
        u.min_cache[key] = list(dict.fromkeys(opts))
        return u.min_cache[key]

    def _fit_h0(self, u: _UAVState, opt: _Option) -> float:
        """The smallest offset a fitted waypoint may take: ``|opt.offset|`` (for a
        threat, the offset that clears it), at least one turn radius, so the
        waypoint is never on the chord itself (where the via path is the chord)."""
        return max(u.limits.r_min, abs(opt.offset))

    def _fit_waypoint(self, u: _UAVState, opt: _Option, length: float) -> Path:
        """Solve the offset h of a waypoint on side ``sign(opt.offset)`` so that the
        shortest legs start -> waypoint -> target have ``length`` in total. The
        bracket comes from the chords' bound (:meth:`_fit_bracket`); where that
        fails, h doubles from one turn radius until the legs are too long (at most
        ``scan_points`` steps; past ``length / 2`` the chords alone exceed the
        length). Then Brent on the bracket; a bracket across a jump (the best word changes) fails
        the final length check and is halved instead."""
        side = 1.0 if opt.offset > 0 else -1.0

        def m(h: float) -> float:
            try:
                return self._via_min(u, side * h, 0.0) - length
            except (NoPathError, ValueError):
                return math.nan

        a = self._fit_h0(u, opt)
        a, fa, b, fb = self._fit_bracket(u, m, a, length)
        if not np.isfinite(fa) or fa > 0.0:
            raise NoPathError(f"the shortest path through the nearest waypoint on side "
                              f"{side:+.0f} is already longer than {length:.9g}")
        if not (np.isfinite(fb) and fb >= 0.0):
            for _ in range(self.cfg.scan_points):
                b = 2.0 * b
                fb = m(b)
                if np.isfinite(fb) and fb >= 0.0:
                    break
                if np.isfinite(fb):
                    a, fa = b, fb
            else:
                raise NoPathError(f"no waypoint offset on side {side:+.0f} gives length "
                                  f"{length:.9g}")
        # |dm/dh| <= 2 for the chords and the turns' share varies slowly, so an
        # offset to 1e-3 rtol * length meets the length check; on a jump of m (the
        # best shape changes) Brent ends at the jump and a halving tries once more
        xtol = max(1e-14 * b, 1e-3 * self.cfg.rtol * length)
        for _ in range(3):
            try:
                h = b if fb == 0.0 else brentq(
                    lambda x: np.nan_to_num(m(x), nan=1.0), a, b, xtol=xtol,
                    rtol=4 * np.finfo(float).eps, maxiter=100)
                p = self._via_shortest(u, side * h, 0.0)
            except (NoPathError, ValueError, RuntimeError):
                break
            if self._within(p.length, length):
                p.params["waypoint_offset"] = float(side * h)
                if u.dim == 3:
                    p.params["waypoint_vertical"] = 0.0
                return p
            c = 0.5 * (a + b)
            fc = m(c)
            if not np.isfinite(fc):
                break
            a, fa, b, fb = (c, fc, b, fb) if fc < 0.0 else (a, fa, c, fc)
        raise NoPathError(f"no waypoint offset on side {side:+.0f} gives length {length:.9g}")

    def _fit_bracket(self, u: _UAVState, m, h0: float, length: float):
        """A tight bracket ``(a, m(a), b, m(b))`` of the fitted offset, ``m(a) < 0 <=
        m(b)`` where it succeeds, else ``(h0, m(h0), h0, m(h0))`` for the doubling
        search. A path through the waypoint is never shorter than the two chords
        to and from it, ``2 sqrt(d^2 / 4 + h^2)``, so the offset h* at which those
        alone have ``length`` bounds the root from above; the turns' share of the
        length at h* (nearly constant in h) then places a guess just below the
        root, and a few bisections toward ``h0`` (at most ``scan_points``) make it
        a lower bound. Brent then needs a handful of steps instead of a doubling
        search from ``h0``."""
        a_pos = np.array(list(u.start)[: u.dim], dtype=float)
        b_pos = np.array(list(u.goal)[: u.dim], dtype=float)
        d = float(np.linalg.norm(b_pos - a_pos))

        def chords(h: float) -> float:
            return 2.0 * math.hypot(0.5 * d, h)

        b = max(h0, 0.5 * math.sqrt(max(length * length - d * d, 0.0)))
        fb = m(b)
        if not np.isfinite(fb) or fb < 0.0 or b <= h0:
            fa = fb if b <= h0 else m(h0)
            return h0, fa, h0, fa
        turns = fb + length - chords(b)
        g = 0.5 * math.sqrt(max((length - turns) ** 2 - d * d, 0.0))
        c = min(max(h0, g - 1e-3 * (b - h0)), b)
        for _ in range(self.cfg.scan_points):
            fc = m(c)
            if np.isfinite(fc) and fc < 0.0:
                return c, fc, b, fb
            if np.isfinite(fc):
                b, fb = c, fc
            if c <= h0:
                break
            c = h0 if c - h0 < 1e-9 * b else 0.5 * (h0 + c)
        fa = m(h0)
        return h0, fa, b, fb

    def _param_bounds(self, u: _UAVState) -> dict:
        key = id(u)
        if key not in self.bounds:
            self.bounds[key] = self.fam.param_bounds(u.limits)
        return self.bounds[key]

    def _params(self, u: _UAVState, opt: _Option, t: float) -> dict:
        """Parameters at ray position ``t`` in [0, 1]: the active ones move from their
        lower to their upper bound (log-uniformly, as the env's actions map them),
        the others stay at their lower bound (the tightest turns)."""
        out: dict[str, Any] = {} if opt.word is None else {"word": opt.word}
        for name, (lo, hi) in self._param_bounds(u).items():
            if name in opt.active:
                out[name] = lo * (hi / lo) ** t if lo > 0.0 else lo + (hi - lo) * t
            else:
                out[name] = lo
        return out

    def _build_length(self, u: _UAVState, opt: _Option, t: float) -> float:
        self.family_calls += 1
        return self.fam._scan_length(u.start, u.goal, self._params(u, opt, t), u.limits)

    def _scan(self, u: _UAVState, opt: _Option) -> tuple[np.ndarray, np.ndarray]:
        key = ("scan", opt)
        if key not in u.min_cache:
            ts = np.linspace(0.0, 1.0, self.cfg.scan_points)
            self.family_calls += len(ts)  # one build per point, as _build_length counts
            u.min_cache[key] = (ts, np.array(self.fam._scan_lengths(
                u.start, u.goal, [self._params(u, opt, t) for t in ts], u.limits)))
        return u.min_cache[key]

    def _solve_word(self, u: _UAVState, opt: _Option, length: float) -> Path:
        """Bracket ``length`` on the scanned ray and solve with Brent, per bracket:
        a word's length jumps where an arc wraps (curves.md), so a sign change
        across a jump is rejected by the final length check and the next bracket
        is tried."""
        ts, ls = self._scan(u, opt)
        for k in range(len(ts) - 1):
            la, lb = ls[k], ls[k + 1]
            if not (np.isfinite(la) and np.isfinite(lb)) or (la - length) * (lb - length) > 0:
                continue

            def f(t: float) -> float:
                v = self._build_length(u, opt, t)
                if not np.isfinite(v):
                    raise NoPathError("the word ceased to exist inside the bracket")
                return v - length

            try:
                t = ts[k] if la == length else brentq(f, ts[k], ts[k + 1], xtol=1e-15,
                                                      rtol=4 * np.finfo(float).eps, maxiter=200)
                self.family_calls += 1
                p = self.fam.build(u.start, u.goal, self._params(u, opt, t), u.limits)
            except (NoPathError, ValueError, RuntimeError):
                continue
            if self._within(p.length, length):
                return p
        raise NoPathError(f"no parameter of {opt.describe()} reaches length {length:.9g}")

    # -- candidate options for a conflicting UAV -----------------------------------------

    def _word_options(self) -> list[_Option]:
        names = tuple(self.fam.param_names)
        if self.fam.words:
            return [_Option("word", word=w, active=names) for w in self.fam.words]
        rays = [names] + ([(n,) for n in names] if len(names) > 1 else [])
        return [_Option("word", active=r) for r in rays]

    def _chord(self, u: _UAVState):
        a = np.array(list(u.start), dtype=float)
        b = np.array(list(u.goal), dtype=float)
        chord = b[:2] - a[:2]
        d = float(np.hypot(*chord))
        heading = math.atan2(chord[1], chord[0]) if d > 1e-12 else float(a[u.dim])
        n = np.array([-math.sin(heading), math.cos(heading)])
        return a, b, d, n

    def _threat_waypoints(self, u: _UAVState, box) -> list[_Option]:
        """Waypoints beside ``threat`` (thesis sec. 5.2): on each side of the chord,
        the offset that puts the waypoint one safety radius (plus a margin) beyond
        the threat's farthest extent (``box``: its bounding box, or that of several
        threats); the side with the smaller triangle (start, waypoint, target),
        i.e. the smaller |offset|, first."""
        a, b, d, n = self._chord(u)
        mid = 0.5 * (a[:2] + b[:2])
        lo, hi = (np.asarray(v, dtype=float) for v in box)
        corners = np.array([[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]])
        proj = (corners - mid) @ n
        r = u.radius
        opts = []
        for m in self.cfg.threat_margins:
            extra = m * max(r, u.limits.r_min)
            for off in (float(proj.max() + r + extra), float(proj.min() - r - extra)):
                # tight turns and the offset grown to the length keep the legs
                # predictable; the fixed offset with a lengthened second leg next
                opts += [_Option("fit", offset=off), _Option("waypoint", offset=off)]
        opts.sort(key=lambda o: abs(o.offset))
        if u.dim == 3:
            zmid = 0.5 * (a[2] + b[2])
            for m in self.cfg.threat_margins[:2]:
                extra = m * max(r, u.limits.r_min)
                vs = [float(hi[2] - zmid + r + extra), float(lo[2] - zmid - r - extra)]
                opts += [_Option("waypoint", vertical=v) for v in sorted(vs, key=abs)]
        return opts

    def _clear_profile(self, u: _UAVState, h: np.ndarray) -> np.ndarray:
        """Clearance of every known threat from the two chords start -> waypoint(h)
        -> target, less the safety radius, for each offset in ``h`` (one batch of
        threat distances per threat). The legs of tight turns stay near those
        chords, so this screens waypoint offsets before any family call."""
        a, b, _, n = self._chord(u)
        dim = u.dim
        mid = 0.5 * (a[:dim] + b[:dim])
        side = np.zeros(dim)
        side[:2] = n
        f = np.linspace(0.0, 1.0, 33)[:, None]
        wps = mid[None, :] + h[:, None] * side[None, :]                     # (H, dim)
        leg1 = a[None, None, :dim] + f[None] * (wps[:, None, :] - a[None, None, :dim])
        leg2 = wps[:, None, :] + f[None] * (b[None, None, :dim] - wps[:, None, :])
        pts = np.concatenate([leg1, leg2], axis=1).reshape(-1, dim)
        # the threats nearest the points' box first: a threat's distance from
        # points outside its box is at least the gap between the boxes, so once
        # that gap exceeds every minimum found (the factor: room for rounding),
        # that threat and all farther ones change none of them
        tlo, thi = self._threat_boxes
        gap = _box_gap(tlo, thi, pts.min(axis=0), pts.max(axis=0))
        out = np.full(h.size, np.inf)
        for k in np.argsort(gap, kind="stable"):
            if gap[k] > max(float(out.max()), 0.0) * (1.0 + 1e-9) + 1e-12:
                break
            out = np.minimum(out, self.known[k].distance(pts).reshape(h.size, -1).min(axis=1))
        return out - u.radius

    def _may_clear(self, u: _UAVState, opt: _Option, length: float) -> bool:
        """False when the waypoint of ``opt`` puts its chords a safety radius deep
        inside a known threat, so that no family call is spent on it: a fixed
        offset as given, a fitted one at the offset where its chords would have
        ``length`` (the fitted offset lies a little below it, hence 0.9)."""
        if not self.known or opt.kind not in ("fit", "waypoint") or opt.vertical != 0.0:
            return True
        h = abs(opt.offset)
        if opt.kind == "fit":
            d = self._chord(u)[2]
            h = max(self._fit_h0(u, opt), 0.9 * 0.5 * math.sqrt(max(length**2 - d * d, 0.0)))
        return bool(self._clear_profile(u, np.array([math.copysign(h, opt.offset)]))[0]
                    >= -u.radius)

    def _clearing_waypoints(self, u: _UAVState) -> list[_Option]:
        """Waypoints whose chords clear every known threat (thesis sec. 5.2: at
        least one safety radius clear), on both sides: per side and margin, the
        smallest offset at which the two chords start -> waypoint -> target keep
        the margin beyond the safety radius from every threat (the legs' turns
        swing out by up to a turn diameter, hence the margins in turn radii). A
        threat off the chord's midpoint needs more than its own extent: the legs
        cross its station nearer the chord. Ordered by |offset|, the smaller
        triangle (start, waypoint, target) first; fitted offsets (the length
        reached by moving the waypoint out) before fixed ones."""
        if not self.known:
            return []
        if "clearing" in u.min_cache:  # a function of the UAV and the threats alone
            return u.min_cache["clearing"]
        _, _, d, _ = self._chord(u)
        rm = max(u.limits.r_min, 1e-9)
        hmax = max(2.0 * d, 4.0 * u.radius + 8.0 * rm)
        mag = rm + (hmax - rm) * np.linspace(0.0, 1.0, 121) ** 2   # finer near the chord
        opts = []
        for sg in (1.0, -1.0):
            cl = self._clear_profile(u, sg * mag)
            for m in (0.5, 1.5, 3.0):
                ok = np.flatnonzero(cl >= m * rm)
                if ok.size:
                    h = float(sg * mag[ok[0]])
                    opts += [_Option("fit", offset=h), _Option("waypoint", offset=h)]
        opts = list(dict.fromkeys(opts))
        opts.sort(key=lambda o: (abs(o.offset), o.kind != "fit"))
        u.min_cache["clearing"] = opts
        return opts

    def _spread_waypoints(self, u: _UAVState, length: float, side: float) -> list[_Option]:
        """Waypoints at fractions of the offset h at which start -> waypoint -> target
        as two straight chords would be ``length`` long, on ``side`` first."""
        _, _, d, _ = self._chord(u)
        h = 0.5 * math.sqrt(max(length * length - d * d, 0.0))
        h = max(h, u.radius, u.limits.r_min)
        side = 1.0 if side >= 0.0 else -1.0
        out = []
        for sg in (side, -side):
            out.append(_Option("fit", offset=sg))
            out += [_Option("waypoint", offset=sg * f * h) for f in self.cfg.waypoint_fractions]
        return out

    def _side_away(self, u: _UAVState, point: np.ndarray) -> float:
        a, _, _, n = self._chord(u)
        return -float(np.sign((np.asarray(point[:2]) - a[:2]) @ n) or 1.0)

    # -- acceptance ----------------------------------------------------------------------

    def _box(self, p: Path, pad: float) -> tuple[np.ndarray, np.ndarray]:
        """Bounding box of ``p`` grown by ``pad`` plus half a sample step (a point
        between samples is within that of one)."""
        key = (id(p), pad)
        hit = self._boxes.get(key)
        if hit is not None and hit[0] is p:
            return hit[1], hit[2]
        pos = p.positions(p.grid(33))
        g = pad + 0.5 * p.length / 32.0
        lo, hi = pos.min(axis=0) - g, pos.max(axis=0) + g
        self._boxes[key] = (p, lo, hi)
        return lo, hi

    def _conflicts(self, i: int, p: Path, partner: int | None) -> int:
        """How many conflicts UAV ``i`` would have on path ``p`` against the other
        UAVs' current paths (only those whose boxes meet its box, plus ``partner``),
        a threat counting as more than any number of pair conflicts: threats are
        fixed, the other UAVs may still move."""
        return self._conflicts_and_partner(i, p, partner)[0]

    def _conflicts_and_partner(self, i: int, p: Path, partner: int | None) -> tuple[int, bool]:
        """:meth:`_conflicts`, and whether ``partner`` is among them."""
        u = self.u[i]
        self.safety_checks += 1
        n_threat = self._threat_conflicts(p, u.radius)
        lo, hi = self._box(p, u.radius + self._rmax)
        olo, ohi, has = self._path_boxes()
        meet = has & np.all(lo <= ohi, axis=1) & np.all(olo <= hi, axis=1)
        if partner is not None:
            meet[partner] = has[partner]
        meet[i] = False
        nbrs = np.flatnonzero(meet).tolist()
        hits = self._pair_conflicts(i, p, nbrs) if nbrs else []
        return len(hits) + len(self.u) * n_threat, partner in hits

    def _path_boxes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The boxes (:meth:`_box`, no pad) of every UAV's current path as (N, dim)
        arrays, and which UAVs have a path: one vectorized test then screens a
        candidate against the whole team. Only the rows of paths changed since the
        last call are computed again."""
        lo, hi, has, of = self._table
        for k, u in enumerate(self.u):
            if u.path is not of[k]:
                of[k] = u.path
                has[k] = u.path is not None
                if has[k]:
                    lo[k], hi[k] = self._box(u.path, 0.0)
        return lo, hi, has

    def _threat_conflicts(self, p: Path, radius: float) -> int:
        """Known threats that may come within ``radius`` of ``p``: a threat's
        distance is 1-Lipschitz in arc length, so samples of step h whose mean on
        each interval, less h / 2, stays at least ``radius`` prove it clear; any
        other counts (a screen: the safety module's exact test decides)."""
        if not self.known:
            return 0
        k = min(max(int(math.ceil(8.0 * p.length / radius)), 1), _MAX_SCREEN_SAMPLES // 20)
        s = np.linspace(0.0, p.length, k + 1)
        h = float(s[1] - s[0])
        pos = p.positions(s)
        lo, hi = pos.min(axis=0) - radius - h, pos.max(axis=0) + radius + h
        tlo, thi = self._threat_boxes
        wlo, whi = (b[0] for b in _safety._window_boxes(pos[None], _WINDOW))
        n = 0
        for k in np.flatnonzero(np.all(tlo <= hi, axis=1) & np.all(thi >= lo, axis=1)):
            # only the sample intervals of windows whose box comes within the radius
            # and half a step of the threat's box can fall below: the threat is at
            # least that gap from every point outside its box (the factor: room for
            # rounding); the windows hold every interval, both ends included
            gap = _box_gap(wlo, whi, tlo[k], thi[k])
            near = np.repeat(gap <= (radius + 0.5 * h) * (1.0 + 1e-9), _WINDOW)[: len(pos) - 1]
            iv = np.flatnonzero(near)
            if iv.size == 0:
                continue
            d = np.full(len(pos), np.inf)
            at = np.union1d(iv, iv + 1)
            d[at] = self.known[k].distance(pos[at])
            if float((0.5 * (d[iv + 1] + d[iv])).min()) - 0.5 * h < radius:
                n += 1
        return n

    def _samples(self, p: Path, speed: float, dt: float,
                 k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions of ``p`` flown at ``speed`` at times 0, dt, ..., k dt, and their
        boxes per window of ``_WINDOW`` steps (cached for the current paths, which
        are sampled again and again)."""
        key = (id(p), speed, dt, k)
        hit = self._pos.get(key)
        if hit is not None and hit[0] is p:
            return hit[1]
        out = self._sampled(p, speed, dt, k)
        if len(self._pos) > 4 * len(self.u) + 64:
            self._pos.clear()
        self._pos[key] = (p, out)
        return out

    @staticmethod
    def _sampled(p: Path, speed: float, dt: float,
                 k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        pos = p.positions(speed * dt * np.arange(k + 1))
        wlo, whi = _safety._window_boxes(pos[None], _WINDOW)
        return pos, wlo[0], whi[0]

    def _pair_conflicts(self, i: int, p: Path, nbrs: list[int]) -> list[int]:
        """Neighbours whose equal-time separation from ``p`` falls below the sum of
        radii. Sampled on a common time grid of step dt; the separation is
        Lipschitz with constant v_i + v_k, so a sampled lower bound at least the
        requirement proves a pair safe and a sample below it proves a conflict.
        In between, the refined minimum decides: a pair that clears by less than
        (v_i + v_k) dt / 2 (sharpness-limited turns leave many plans that tight)
        would otherwise be rejected although it is safe. Still a screen for
        replanning: the full test of the safety module decides."""
        u = self.u[i]
        rmin = min([u.radius] + [self.u[k].radius for k in nbrs])
        vmax = max([u.speed] + [self.u[k].speed for k in nbrs])
        dt = rmin / (8.0 * vmax)
        t_end = max([p.length / u.speed] + [self.u[k].path.length / self.u[k].speed
                                             for k in nbrs])
        kk = int(math.ceil(t_end / dt))
        own, lo, hi = self._sampled(p, u.speed, dt, kk)  # a candidate: not cached
        samples = [self._samples(self.u[k].path, self.u[k].speed, dt, kk) for k in nbrs]
        # Per time window, how far apart the two UAVs' boxes are on some axis: a
        # lower bound of every sampled separation in that window. A neighbour
        # farther than the requirement plus the Lipschitz slack in every window
        # passes the sampled bound below (the factor: room for rounding), so it
        # is no conflict and its samples are never compared one by one
        sep = np.maximum(np.stack([x[1] for x in samples]) - hi,
                         lo - np.stack([x[2] for x in samples]))
        gap = sep[..., 0]
        for a in range(1, sep.shape[2]):  # elementwise: a reduction over 2-3 is slow
            gap = np.maximum(gap, sep[..., a])
        gap = gap.min(axis=1)
        rad = np.array([self.u[k].radius for k in nbrs])
        spd = np.array([self.u[k].speed for k in nbrs])
        near = gap <= (u.radius + rad + 0.5 * (u.speed + spd) * dt) * (1.0 + 1e-9)
        hits = []
        for m in np.flatnonzero(near):
            k, o = nbrs[m], self.u[nbrs[m]]
            d = np.linalg.norm(own - samples[m][0], axis=1)
            lb = 0.5 * (d[1:] + d[:-1]) - 0.5 * (u.speed + o.speed) * dt
            need = u.radius + o.radius
            if (lb.min() if lb.size else d.min()) >= need:
                continue
            if d.min() < need or _safety.min_equal_time_separation(
                    p, o.path, dt, speed_a=u.speed, speed_b=o.speed)[0] < need:
                hits.append(k)
        return hits

    def try_replan(self, i: int, cands: list[_Option], T: float, partner: int | None,
                   reason: str, it: int, threat: bool = False) -> float | None:
        """Min-conflicts replanning of UAV ``i``: the first untried candidate at
        length ``speed * T`` with no conflict at all; else the candidate with the
        fewest, when that is fewer than the current path has; else the conflict-free
        candidate with the smallest own shortest length, which raises the common
        time (it becomes the reference). Returns the new common time, or None."""
        u = self.u[i]
        L = u.speed * T
        longer = []
        best = aside = None
        budget = self.cfg.max_candidates
        for opt in cands:
            if opt in u.tried or opt == u.option:
                continue
            if budget <= 0:
                break
            u.tried.add(opt)
            if not self._may_clear(u, opt, L):
                continue
            budget -= 1
            m = self.min_length(u, opt)
            if not math.isfinite(m):
                continue
            if m > L * (1 + self.cfg.rtol):
                longer.append((m, opt))
                continue
            try:
                p = self.realize(u, opt, L)
            except (NoPathError, ValueError):
                continue
            n, meets_partner = self._conflicts_and_partner(i, p, partner)
            if n == 0:
                self._adopt(i, opt, p, reason, it, threat)
                return T
            if best is None or n < best[0]:
                best = (n, opt, p)
            if partner is not None and not meets_partner and (aside is None or n < aside[0]):
                aside = (n, opt, p)
        if best is not None:
            now = (self._conflicts(i, u.path, partner)
                   if u.path is not None and self._within(u.path.length, L) else math.inf)
            if best[0] < now:
                self._adopt(i, best[1], best[2], reason + f"; {best[0]} conflicts left", it,
                            threat)
                return T
            if aside is not None and aside[0] <= now:
                # A sideways step of min-conflicts: the conflict with the partner is
                # gone and as many remain, with UAVs that get their own turn next
                # round (two UAVs may have to move together, which no single move
                # that must improve can find). The option left behind is tabu until
                # the next growth, so no UAV steps back and forth.
                u.tried.add(u.option)
                self._adopt(i, aside[1], aside[2], reason + f"; moved aside, {aside[0]} "
                            "conflicts with others left", it, threat)
                return T
        for m, opt in sorted(longer, key=lambda x: x[0]):
            try:
                p = self.realize(u, opt, m)
            except (NoPathError, ValueError):
                continue
            if self._conflicts(i, p, partner) == 0:
                self._adopt(i, opt, p, reason + "; it becomes the reference", it, threat)
                return m / u.speed
        return None

    def _adopt(self, i: int, opt: _Option, p: Path, reason: str, it: int,
               threat: bool = False) -> None:
        u = self.u[i]
        u.option, u.path = opt, p
        u.replans += 1
        u.for_threat = threat
        self.steps.append({"iteration": it, "uav": i, "action": opt.kind,
                           "option": opt.describe(), "reason": reason})

    # -- the loop (algorithms 4.4 / 5.3) ----------------------------------------------------

    def realize_all(self, T: float, it: int,
                    crowd: int | None = None) -> tuple[float, list[int] | None]:
        """Every UAV's path at length ``speed * T``; a UAV whose option cannot reach
        it takes the next option (the team's common detour, the other words, then
        spread waypoints). Returns the common time (raised when a replanned UAV
        needs more) and the UAVs that have no path at all; or ``None`` for those
        when more than ``crowd`` UAVs cannot keep their option (a crowd to send on
        the common detour at once, before any is replanned alone)."""
        failed: list[int] = []
        pending = []
        for i, u in enumerate(self.u):
            L = u.speed * T
            if u.path is not None and self._within(u.path.length, L):
                continue
            try:
                u.path = self.realize(u, u.option, L)
                continue
            except (NoPathError, ValueError):
                u.path = None
            pending.append(i)
            if crowd is not None and len(pending) > crowd:
                return T, None  # the rest would take the common detour anyway
        for i in pending:
            u = self.u[i]
            L = u.speed * T
            if u.option != self.formation:
                # the team's common detour first: translates of one another keep
                # the fleet's spacing (see _grow); the safety test judges it next
                try:
                    p = self.realize(u, self.formation, L)
                    self._adopt(i, self.formation, p, "no parameter of the current shape "
                                "reaches the length; the team's common detour", it)
                    continue
                except (NoPathError, ValueError):
                    pass
            cands = [_AUTO] + self._word_options() + self._spread_waypoints(u, L, 1.0)
            u.tried.discard(u.option)
            newT = self.try_replan(i, cands, T, None,
                                   "no parameter of the current shape reaches the length", it)
            if newT is None:
                failed.append(i)
            elif newT > T:
                return newT, []
        return T, failed

    def _formation_factor(self, T: float, rungs: int = 6) -> float:
        """The smallest growth ``formation_growth ** k`` (k = 1 .. ``rungs``) at
        which the team's common detour, predicted by its chords, keeps every pair
        apart: each UAV's detour as the two chords start -> waypoint -> target of
        length ``speed * T * factor`` (offset ``h = sqrt(L^2 - d^2) / 2``), sampled
        at common times; pairs come from a KD-tree over (position, time index).
        The fitted detours are a little closer to their chords than h (the turns
        take some of the length), alike for neighbours, so the prediction needs
        only a sampling margin: a quarter of the distance flown per sample (the
        separation of near translates varies slowly). A cheap screen before any
        family call, nothing more: the safety test decides. When no rung is clear,
        the one with the fewest close pairs."""
        g = self.cfg.formation_growth
        dim = self.sc.dim
        A = np.array([list(u.start)[:dim] for u in self.u], dtype=float)
        B = np.array([list(u.goal)[:dim] for u in self.u], dtype=float)
        Nrm = np.zeros_like(A)
        Nrm[:, :2] = np.array([self._chord(u)[3] for u in self.u])
        d = np.linalg.norm(B - A, axis=1)
        v = np.array([u.speed for u in self.u])
        R = np.array([u.radius for u in self.u])
        dt = float(R.min()) / (4.0 * float(v.max()))
        # bounded work: at most _MAX_SCREEN_SAMPLES samples in all (the margin, a
        # quarter step, grows with a coarser step)
        dt = max(dt, T * g**rungs * len(self.u) / _MAX_SCREEN_SAMPLES)
        best = (math.inf, g)
        for k in range(1, rungs + 1):
            f = g ** k
            L = v * T * f
            h = 0.5 * np.sqrt(np.maximum(L * L - d * d, 0.0))
            W = 0.5 * (A + B) + h[:, None] * Nrm
            t = np.arange(int(math.ceil(T * f / dt)) + 1) * dt
            s = v[:, None] * t[None, :]
            half = 0.5 * L[:, None]
            f1 = np.clip(s / half, 0.0, 1.0)[..., None]
            f2 = np.clip((s - half) / half, 0.0, 1.0)[..., None]
            P = A[:, None] + f1 * (W - A)[:, None] + f2 * (B - W)[:, None]   # (N, M, dim)
            margin = 0.25 * float(v.max()) * dt
            # candidate pairs on every 8th sample: between those a UAV moves at most
            # 4 v dt, so a pair closer than ``reach`` at any time is within
            # ``reach + 8 vmax dt`` at the nearest of them
            coarse = P[:, ::8]
            reach = 2.0 * float(R.max()) + margin + 8.0 * float(v.max()) * dt
            span = float(np.ptp(coarse.reshape(-1, dim), axis=0).max()) + 4.0 * reach
            pts = np.concatenate([coarse, np.broadcast_to(
                (np.arange(coarse.shape[1]) * span)[None, :, None],
                (len(self.u), coarse.shape[1], 1))], axis=2).reshape(-1, dim + 1)
            pairs = cKDTree(pts).query_pairs(reach, output_type="ndarray")
            # the UAV pairs, each once, in order (one integer key per pair: a row-wise
            # unique of the (sample, sample) pairs sorts far more)
            n = len(self.u)
            key = np.unique(pairs // coarse.shape[1] @ np.array([n, 1]))
            ij = np.column_stack([key // n, key % n])
            ij = ij[ij[:, 0] != ij[:, 1]]
            if ij.size == 0:
                return f
            dist = np.empty(len(ij))
            for c in range(0, len(ij), 2048):  # bounded memory: 2048 pairs x M samples
                a, b = ij[c: c + 2048, 0], ij[c: c + 2048, 1]
                dist[c: c + 2048] = np.linalg.norm(P[a] - P[b], axis=2).min(axis=1)
            n_close = int(np.count_nonzero(dist < R[ij[:, 0]] + R[ij[:, 1]] + margin))
            if n_close == 0:
                return f
            best = min(best, (n_close, f))
        return best[1]

    def _grow(self, T: float, it: int, reason: str, growths: int,
              formation: bool = True) -> float:
        """Step (vii) of algorithm 4.4: a longer common length for the whole team.

        Every UAV not detouring around a threat takes the team's common detour: a
        fitted waypoint on the same side of its chord. For a fleet whose chords are
        near translates (a lattice flying one way), those paths are near translates
        too and keep the fleet's spacing, where a radius grown by each UAV alone
        swings its arcs into its neighbours. The first growth is the small
        ``formation_growth`` (a detour needs some length beyond the reference to
        exist at all), later ones ``growth``."""
        self._reset_tried()
        if growths == 0:
            T *= self._formation_factor(T) if formation else self.cfg.formation_growth
        else:
            T *= self.cfg.growth
        for u in self.u:
            if formation and not u.for_threat and u.option != self.formation:
                u.option, u.path = self.formation, None
        self.steps.append({"iteration": it, "uav": None, "action": "grow",
                           "reason": reason, "arrival_time": T})
        return T

    def _candidates(self, c, i: int, partner: int | None, T: float) -> list[_Option]:
        u = self.u[i]
        if partner is None:
            boxes = [self.sc.threats[c.threat_index].aabb()]
            met = self._met.get(i, [])
            if len(met) > 1:  # one waypoint clear of all the threats this path meets
                los, his = zip(*(self.sc.threats[k].aabb() for k in met))
                boxes.append((np.min(los, axis=0), np.max(his, axis=0)))
            opts = self._clearing_waypoints(u) + self._word_options()
            for box in boxes:
                opts += self._threat_waypoints(u, box)
            return (self._route_options(u) + opts) if self.routes else opts
        other = self.u[partner]
        s_other = float(c.s_at) * (1.0 if self.equal_speeds else other.speed)
        point = other.path.positions(s_other)[0]
        side = self._side_away(u, point)
        opts = self._word_options() + self._spread_waypoints(u, u.speed * T, side)
        if self.routes and u.option.kind == "route":
            # a routed UAV keeps clear of the threats by its route: its retimings
            # (the length spent on another leg) and the other routes first
            return self._route_options(u) + opts
        return opts

    def impossible(self) -> str:
        """What no plan can fix: at departure every UAV is at its start and at the
        common arrival at its target, so those separations and clearances are fixed;
        in the plane, neither can two UAVs that their turn limits cannot take apart
        in time after departure or before arrival (:meth:`_turn_apart`)."""
        dim = self.sc.dim
        radii = np.array([u.radius for u in self.u])
        for name, pts in (("starts", [u.start for u in self.u]),
                          ("targets", [u.goal for u in self.u])):
            xyz = np.array([list(p)[:dim] for p in pts], dtype=float)
            # the pairs within the largest sum of radii, from a KD-tree (a lattice's
            # columns would make a sweep on x quadratic; the radius has room for
            # rounding), in the order a sweep on x meets them; the first too close
            ij = _pairs_near(xyz, 2.0 * radii.max() * (1.0 + 1e-9))
            rank = np.empty(len(xyz), dtype=np.intp)
            rank[np.argsort(xyz[:, 0])] = np.arange(len(xyz))
            ra, rb = rank[ij[:, 0]], rank[ij[:, 1]]
            for i, j in ij[np.lexsort((np.maximum(ra, rb), np.minimum(ra, rb)))]:
                a, b = (i, j) if rank[i] < rank[j] else (j, i)
                d, need = float(np.linalg.norm(xyz[a] - xyz[b])), radii[a] + radii[b]
                if d < need:
                    i, j = sorted((int(a), int(b)))
                    return (f"the {name} of UAVs {i} and {j} are {d:.6g} apart, less than "
                            f"the sum of their safety radii {need:.6g}")
        ends = np.array([[list(u.start)[:dim], list(u.goal)[:dim]] for u in self.u],
                        dtype=float)
        for k, t in zip(self.known_index, self.known):
            # every start and target at once: the first too close in UAV order
            c = t.distance(ends.reshape(-1, dim)).reshape(-1, 2) - radii[:, None]
            bad = np.flatnonzero(c.ravel() < 0.0)
            if bad.size:
                i, e = divmod(int(bad[0]), 2)
                return (f"the {('start', 'target')[e]} of UAV {i} is within its safety "
                        f"radius of threat {k} (clearance {float(c[i, e]):.6g})")
        return self._turn_apart() if dim == 2 else ""

    def _turn_apart(self) -> str:
        """The reason :meth:`_turn_apart_pairs` gives, for the pair with the least
        bound at the first end (departure, then arrival) that has any; '' if none."""
        pairs = self._turn_apart_pairs()
        if not pairs:
            return ""
        first = [p for p in pairs if p[4] == pairs[0][4]]
        # ties (a lattice's translated pairs) go to the first pair, not to the order
        # in which the pairs were found
        bound, t, i, j, name = min(first, key=lambda p: (p[0], p[2], p[3]))
        sharp = bool(self.fam.sharpness_limited)
        what = "curvature and sharpness" if sharp else "curvature"
        r = self.u[i].radius + self.u[j].radius
        return (f"no plan keeps UAVs {i} and {j} apart: at time {t:.3g} {name} "
                f"their {what} limits keep them at most {bound:.6g} apart, less "
                f"than the sum of their safety radii {r:.6g}")

    def _turn_apart_pairs(self) -> list[tuple[float, float, int, int, str]]:
        """Two UAVs that depart (or arrive) together too close and converging: no
        path their turn limits allow keeps them apart (a proof, not a search).

        After time t, UAV i lies where ``m . r_i(t) <= m . r_i(0) + J_i(alpha_i(m),
        v_i t)`` for every unit vector m (:func:`_turn_integral`), so the distance
        of two UAVs at time t is at most ``max_m F(m)``, ``F = m . (r_i(0) - r_j(0))
        + J_i + J_j``. Below the sum of their safety radii at any one time t before
        either can arrive, no plan exists (the equal-time test, eq. 4.2.1, fails for
        every pair of paths). Arrival is departure with time reversed: every UAV
        reaches its target at the common time, along its reversed target heading.
        ``F`` at one direction, that between the two straight flights, is a lower
        bound of the maximum, and no less than the distance of the straight flights
        (``J(alpha, s) >= s cos(alpha)``): those two rule out most pairs at once (all
        pairs in one batch); for the others :meth:`_pair_apart` bounds the maximum.
        Returns every pair proven so: ``(bound, time, i, j, "after departure" |
        "before arrival")``."""
        sharp = bool(self.fam.sharpness_limited)
        v = np.array([u.speed for u in self.u])
        R = np.array([u.radius for u in self.u])
        kap = np.array([u.limits.kappa_max for u in self.u])
        sig = np.array([u.limits.sigma_max if sharp else math.inf for u in self.u])
        A = np.array([list(u.start)[:3] for u in self.u], dtype=float)
        B = np.array([list(u.goal)[:3] for u in self.u], dtype=float)
        if len(self.u) < 2:
            return []
        # no plan arrives before the slowest chord is flown: the times tried stay below
        t_low = float(np.max(np.linalg.norm(B[:, :2] - A[:, :2], axis=1) / v))
        # later than a few turns, UAVs can always turn apart
        t_max = min(t_low, 4.0 * float(np.max(1.0 / kap + kap / sig)) / float(v.min()))
        if not t_max > 0.0:
            return []
        ts = t_max * np.arange(1, _BOUND_TIMES + 1) / _BOUND_TIMES
        # farther apart than this, F along the line of the UAVs stays above the radii
        reach = 2.0 * float(R.max()) + 2.0 * float(v.max()) * t_max
        out: list[tuple[float, float, int, int, str]] = []
        for name, P, H in (("after departure", A[:, :2], A[:, 2]),
                           ("before arrival", B[:, :2], B[:, 2] + math.pi)):
            E = np.column_stack([np.cos(H), np.sin(H)])
            ij = _pairs_near(P, reach)  # a pair beyond reach has no bound below it
            for c in range(0, len(ij), 4096):  # bounded memory: 4096 pairs x the times
                I, J = ij[c: c + 4096, 0], ij[c: c + 4096, 1]
                need = R[I] + R[J]
                gap = (P[I] - P[J])[:, None, :] + ts[None, :, None] * (
                    v[I, None] * E[I] - v[J, None] * E[J])[:, None, :]
                norm = np.linalg.norm(gap, axis=2, keepdims=True)
                close = np.flatnonzero(np.any(norm[:, :, 0] < need[:, None], axis=1))
                if close.size == 0:
                    continue
                I, J, need, gap, norm = I[close], J[close], need[close], gap[close], norm[close]
                m = np.where(norm > 1e-12, gap / np.maximum(norm, 1e-300), E[I][:, None, :])
                low = self._apart_F(m, ts[None, :], P, E, v, kap, sig, I[:, None], J[:, None])
                for k in np.flatnonzero(np.any(low < need[:, None], axis=1)):
                    i, j = int(I[k]), int(J[k])
                    found = self._pair_apart(i, j, P, E, v, kap, sig, float(need[k]), ts,
                                             low[k])
                    if found is not None:
                        out.append((found[0], found[1], i, j, name))
        return out

    @staticmethod
    def _apart_F(m, t, P, E, v, kap, sig, i, j) -> np.ndarray:
        """``F`` of :meth:`_turn_apart` for directions ``m`` (..., 2) at times ``t``
        of the pairs (i, j), all broadcast."""
        ai = np.arccos(np.clip(np.sum(m * E[i], axis=-1), -1.0, 1.0))
        aj = np.arccos(np.clip(-np.sum(m * E[j], axis=-1), -1.0, 1.0))
        return (np.sum(m * (P[i] - P[j]), axis=-1)
                + _turn_integral(ai, v[i] * t, kap[i], sig[i])
                + _turn_integral(aj, v[j] * t, kap[j], sig[j]))

    @classmethod
    def _pair_apart(cls, i: int, j: int, P, E, v, kap, sig, need: float, ts, low=None):
        """The least over the times ``ts`` of the bound of :meth:`_turn_apart` for
        UAVs i, j, and its time, when it is below ``need``; else None.

        ``F`` is Lipschitz in the direction's angle with constant ``|r_i(0) -
        r_j(0)| + (v_i + v_j) t`` (``|dJ/dalpha| <= v t``), so its maximum over a
        grid of directions plus that constant times half the grid step bounds its
        maximum; the cells that could hold more than the grid's best are searched
        again on a grid ``_BOUND_SPLIT`` times finer (at most ``_BOUND_CELLS``).

        ``low`` (optional, one per time) are values of ``F`` at some direction,
        lower bounds of its maximum and so of the bound: a time where one is
        already at ``need`` (with room for rounding) cannot give a bound below it,
        and its grid is not searched (the bound is the same as with every grid)."""
        tol = 1e-9 * (1.0 + need)
        half = math.pi / _BOUND_DIRECTIONS
        phi = (np.arange(_BOUND_DIRECTIONS) + 0.5) * (2.0 * half)
        m = np.column_stack([np.cos(phi), np.sin(phi)])
        rows = (np.arange(len(ts)) if low is None else
                np.flatnonzero(~(np.asarray(low) >= need - tol + 1e-12 * (1.0 + need))))
        if rows.size == 0:
            return None
        ts = ts[rows]
        vals = cls._apart_F(m[None, :, :], ts[:, None], P, E, v, kap, sig, i, j)
        lip = float(np.linalg.norm(P[i] - P[j])) + (v[i] + v[j]) * ts
        off = ((np.arange(_BOUND_SPLIT) + 0.5) / _BOUND_SPLIT * 2.0 - 1.0) * half
        best = None
        for k in np.flatnonzero(vals.max(axis=1) < need - tol):
            slack = lip[k] * half
            top = float(vals[k].max())
            cells = np.flatnonzero(vals[k] + slack > top + slack / _BOUND_SPLIT)
            if cells.size > _BOUND_CELLS:
                bound = top + slack
            else:
                sub = (phi[cells][:, None] + off[None, :]).ravel()
                ms = np.column_stack([np.cos(sub), np.sin(sub)])
                fine = cls._apart_F(ms, ts[k], P, E, v, kap, sig, i, j)
                bound = max(top, float(fine.max(initial=-np.inf))) + slack / _BOUND_SPLIT
            if bound < need - tol and (best is None or bound < best[0]):
                best = (bound, float(ts[k]))
        return best

    def run(self) -> Plan:
        """The plan: the thesis's replanning (:meth:`_run`); where that leaves
        conflicts and known threats exist (and ``PlanConfig.clutter``), two more
        passes, each from scratch: the *route pass* starts every UAV whose
        shortest path meets a threat on a route of several waypoints around the
        threats (:meth:`_route_options`) and offers routes to every replanning;
        the *prioritized pass* places the UAVs one by one (:meth:`_prioritized`).
        The first ok plan is returned; a plan the first pass makes is returned as
        it is (the later passes only ever replace a failure, so every plan of the
        thesis's method is unchanged). When none is ok, the one with the fewest
        conflicts left, its reason saying what each pass left."""
        first = self._run()
        if first.ok or self.end == "impossible" or not self.cfg.clutter or not self.known:
            return first
        info = {"first_pass": first.reason, "family_calls": self.family_calls}
        tried = [first]
        for mode, key in (("routes", "route_pass"), ("prioritized", "prioritized_pass")):
            other = _Coordinator(self.sc, self.fam, self.cfg, mode=mode)
            p = other._run()
            tried.append(p)
            info[key] = p.reason
            info["family_calls"] += other.family_calls
            if mode == "routes":
                info["routed_uavs"] = sorted({s["uav"] for s in other.steps
                                              if s.get("action") == "route"})
            if p.ok:
                p.report["clutter"] = info
                p.report["family_calls"] = info["family_calls"]
                return p

        # no pass made it: the one with fewest conflicts left, saying what each tried
        def left(p: Plan) -> float:
            return len(p.safety.conflicts()) if p.safety is not None else math.inf

        best = min(tried, key=left)
        best.report["clutter"] = info
        reason = (f"{best.reason} [thesis replanning: {first.reason}; then routes of "
                  f"several waypoints around the threats for UAVs {info['routed_uavs']}: "
                  f"{info['route_pass']}; then the UAVs placed one by one on such routes "
                  f"and detours: {info['prioritized_pass']}]")
        return replace(best, reason=reason)

    def _prioritized(self, T: float) -> Plan:
        """Prioritized planning (a pass after the thesis's replanning and the route
        pass): the UAVs are placed one at a time at the common length, those whose
        shortest path meets a threat first, each on the first of its candidates
        (:meth:`_place_candidates`) that the screens find clear of the threats and
        of every UAV placed before it; when one finds none, the common time grows
        (step vii of algorithm 4.4) and all are placed again, at most
        ``max_growths`` times. The safety test decides."""
        cfg = self.cfg
        n = len(self.u)
        first = [i for i, u in enumerate(self.u) if u.for_threat]
        order = first + [i for i in range(n) if not self.u[i].for_threat]
        rep, reason, it = None, "", 0
        # per common length, the free UAVs' candidates in two orders: the team's
        # common detour first (translates keep a fleet's spacing), then their own
        # lengthening first (small bulges at the ends, nearer the chord)
        levels = [(g, own) for g in range(cfg.max_growths + 1) for own in (False, True)]
        for g, own in levels:
            # an iteration is one level (a common length, an order of candidates):
            # its rounds of placements are bounded by _PRIORITY_RESTARTS
            self._own_first = own
            bumps = [0] * n
            it += 1
            for _ in range(_PRIORITY_RESTARTS):  # bounded: and each UAV moves ahead twice
                for u in self.u:
                    u.path = None
                stuck, blockers = None, set()
                for i in order:
                    blockers = self._place(i, T, it)
                    if blockers is not None and not self._eject(i, blockers, T, it, 3):
                        stuck = i
                        break
                if stuck is None or not blockers or bumps[stuck] >= 2:
                    break
                # the UAV that could not be placed goes before those that blocked
                # it (they yield: placed after it, they have the same candidates)
                bumps[stuck] += 1
                order.remove(stuck)
                order.insert(min(order.index(b) for b in blockers), stuck)
                self.steps.append({"iteration": it, "uav": stuck, "action": "yield",
                                   "reason": f"UAVs {sorted(blockers)} yield to it"})
            if stuck is None:
                rep = self._check()
                conflicts = rep.conflicts()
                if not conflicts:
                    return self._result(T, True, "", it, rep)
                reason = f"{len(conflicts)} conflicts remain: {self._describe(conflicts)}"
            else:
                rep = None
                reason = (f"UAV {stuck} has no candidate path of the common length clear "
                          "of the threats and of the UAVs placed before it")
            if (g == cfg.max_growths and own) or it >= cfg.max_iterations:
                break
            if not own:
                continue
            T *= cfg.formation_growth if g == 0 else cfg.growth
            self.steps.append({"iteration": it, "uav": None, "action": "grow",
                               "reason": reason, "arrival_time": T})
        for u in self.u:  # the UAVs never placed: their own option, for the report
            if u.path is None:
                try:
                    u.path = self.realize(u, u.option, u.speed * T)
                except (NoPathError, ValueError):
                    u.path = None
        return self._result(T, False, reason, it, rep)

    def _eject(self, i: int, blockers: set[int], T: float, it: int, depth: int) -> bool:
        """An ejection chain: the (one or two) placed UAVs that block UAV ``i`` are
        taken out, ``i`` is placed, and they are placed again around it (each in
        turn ejecting its own blockers, ``depth`` levels at most). True when all
        found places; else the blockers' paths are restored and ``i`` is not placed."""
        if not blockers or len(blockers) > 2 or depth <= 0:
            return False
        saved = {b: (self.u[b].option, self.u[b].path) for b in blockers}
        for b in blockers:
            self.u[b].path = None
        if self._place(i, T, it) is None:
            if all((r := self._place(b, T, it)) is None
                   or self._eject(b, r - {i}, T, it, depth - 1) for b in sorted(blockers)):
                self.steps.append({"iteration": it, "uav": i, "action": "yield",
                                   "reason": f"UAVs {sorted(blockers)} placed again around it"})
                return True
        self.u[i].path = None
        for b, (opt, path) in saved.items():
            self.u[b].option, self.u[b].path = opt, path
        return False

    def _place(self, i: int, T: float, it: int) -> set[int] | None:
        """UAV ``i`` on its first candidate at length ``speed * T`` clear of the
        threats and of the UAVs already placed (the others have no path, so the
        screens do not see them): None. Else the placed UAVs that the best
        threat-clear candidate (fewest conflicts) meets, empty when every
        candidate within the budget meets a threat or none exists."""
        u = self.u[i]
        L = u.speed * T
        # a UAV placed among placed ones has fewer ways out than one replanned
        # alone: more of its candidates are tried (6x gave 6 of 10 30-UAV Dubins
        # plans among threats where 3x gave 5, 10x no more)
        budget = 6 * self.cfg.max_candidates
        best: tuple[int, list[int]] | None = None
        for opt in self._place_candidates(u, L):
            if budget <= 0:
                break
            if not self._may_clear(u, opt, L):
                continue
            budget -= 1
            m = self.min_length(u, opt)
            if not (math.isfinite(m) and m <= L * (1 + self.cfg.rtol)):
                continue
            # the same candidates again after a reordering: the path and its threat
            # screen (fixed threats) are kept, only the UAVs placed around it change
            key = ("placed", opt, L)
            p = u.min_cache.get(key)
            if p is None:
                try:
                    p = self.realize(u, opt, L)
                    self.safety_checks += 1
                    if self._threat_conflicts(p, u.radius):
                        p = False
                except (NoPathError, ValueError):
                    p = False
                u.min_cache[key] = p
            if p is False:
                continue
            lo, hi = self._box(p, u.radius + self._rmax)
            olo, ohi, has = self._path_boxes()
            meet = has & np.all(lo <= ohi, axis=1) & np.all(olo <= hi, axis=1)
            meet[i] = False
            nbrs = np.flatnonzero(meet).tolist()
            hits = self._pair_conflicts(i, p, nbrs) if nbrs else []
            if not hits:
                u.option, u.path = opt, p
                self.steps.append({"iteration": it, "uav": i, "action": opt.kind,
                                   "option": opt.describe(), "reason": "placed"})
                return None
            if best is None or len(hits) < best[0]:
                best = (len(hits), hits)
        return set(best[1]) if best is not None else set()

    def _place_candidates(self, u: _UAVState, L: float) -> list[_Option]:
        """A UAV's candidates for :meth:`_place`: one that meets a threat, its routes
        (in lanes: pads one safety diameter apart, so that UAVs around one threat
        need not share its corners), then the threat waypoints; any other, the
        team's common detour first (translates of its neighbours' detours), its
        own lengthening, the other side, the words and the spread waypoints."""
        first = [_AUTO, self.formation] if self._own_first else [self.formation, _AUTO]
        free = first + [_Option("fit", offset=-1.0)] + self._word_options() \
            + self._spread_waypoints(u, L, 1.0)
        if u.for_threat:
            opts = [u.option] + self._route_options(u, lanes=(0, 1, 2)) \
                + self._clearing_waypoints(u) + free
        else:
            # a free UAV beside a threat passes it in an outer lane, around the UAVs
            # routed along it (its chord clears the inner pads: no route there)
            opts = free + self._clearing_waypoints(u) + self._route_options(u, lanes=(1, 2, 3))
        return list(dict.fromkeys(opts))

    def _run(self) -> Plan:
        cfg = self.cfg
        for i, u in enumerate(self.u):
            try:
                u.shortest = self._flyable(self._shortest(u, u.start, u.goal), u)
            except (NoPathError, ValueError) as e:
                u.shortest = None
                u.option = _Option("waypoint", offset=float(self._chord(u)[2] or 1.0))
                self.steps.append({"iteration": 0, "uav": i, "action": "waypoint",
                                   "option": u.option.describe(),
                                   "reason": f"no direct path: {e}"})
        why = self.impossible()
        if why:  # report the shortest paths, unequal as they are, with the reason
            self.end = "impossible"
            for u in self.u:
                u.path = u.shortest
            T = max((u.path.length / u.speed for u in self.u if u.path is not None),
                    default=0.0)
            return self._result(T, False, why, 0, None)
        times = [self.min_length(u, u.option) / u.speed for u in self.u]
        if not all(math.isfinite(t) for t in times):
            bad = [i for i, t in enumerate(times) if not math.isfinite(t)]
            # the others' shortest paths are still reported, with the reason
            for u in self.u:
                u.path = u.shortest
            T = max((u.path.length / u.speed for u in self.u if u.path is not None),
                    default=0.0)
            self.end = "impossible"
            return self._result(T, False, f"no flyable path for UAVs {bad}", 0, None)
        if self.routes:
            self._start_on_routes()
            times = [self.min_length(u, u.option) / u.speed for u in self.u]
        T = max(times)  # eq. 4.3.2, in time
        if self.mode == "prioritized":
            return self._prioritized(T)
        growths, rep, it, since = 0, None, 0, 0
        while it < cfg.max_iterations:
            it += 1
            newT, failed = self.realize_all(
                T, it, cfg.max_local if growths < min(1, cfg.max_growths) else None)
            if newT > T:
                T = newT
                continue  # a new reference: re-lengthen everyone first
            if failed is None:
                T = self._grow(T, it, "more than max_local UAVs cannot be lengthened by "
                               "their own parameters", growths)
                growths += 1
                since = 0
                continue
            if failed:
                reason = f"no path of the common length for UAVs {failed}"
                if growths >= cfg.max_growths:
                    return self._result(T, False, reason, it, None)
                T = self._grow(T, it, reason, growths, formation=growths == 0)
                growths += 1
                since = 0
                continue
            rep = self._check()
            conflicts = rep.conflicts()
            if not conflicts:
                return self._result(T, True, "", it, rep)
            crowd = {k for c in conflicts if not hasattr(c, "threat_index") for k in (c.i, c.j)}
            if growths == 0 and len(crowd) > cfg.max_local and growths < cfg.max_growths:
                # a crowd in conflict: one-by-one replanning would push each UAV
                # into its neighbours; the team's common detour moves them together
                T = self._grow(T, it, f"{len(crowd)} UAVs in separation conflicts: "
                               f"{self._describe(conflicts)}", growths)
                growths += 1
                since = 0
                continue
            progressed, changed = False, set()
            self._met = {}
            for c in conflicts:
                if hasattr(c, "threat_index"):
                    self._met.setdefault(c.uav, []).append(c.threat_index)
            for c in conflicts:
                if hasattr(c, "threat_index"):
                    involved = [c.uav]
                    order = [(c.uav, None)]
                    why = f"threat {c.threat_index} clearance {c.clearance:.3g}"
                else:
                    involved = [c.i, c.j]
                    order = self._pair_order(c.i, c.j)
                    why = f"separation {c.equal_time_min:.3g} < {c.required:.3g} with UAV "
                if changed.intersection(involved):
                    progressed = True  # re-tested next iteration with the new path
                    continue
                for i, partner in order:
                    msg = why + (str(partner) if partner is not None else "")
                    newT = self.try_replan(i, self._candidates(c, i, partner, T), T,
                                           partner, msg, it, threat=partner is None)
                    if newT is not None:
                        progressed = True
                        changed.add(i)
                        break
                if newT is not None and newT > T:
                    T = newT  # everyone is re-lengthened to the new reference
                    break
            since += 1
            if not progressed or since > cfg.patience:
                reason = f"{len(conflicts)} conflicts remain: {self._describe(conflicts)}"
                if growths >= cfg.max_growths:
                    return self._result(T, False, reason, it, rep)
                # threats alone: more length lets detours reach farther, but moving
                # the whole team onto its common detour would only meet new threats
                # and a few UAVs in pairs keep their own fixes after the first growth
                T = self._grow(T, it, reason, growths, formation=bool(crowd) and (
                    growths == 0 or len(crowd) > cfg.max_local))
                growths += 1
                since = 0
        if all(u.path is not None and self._within(u.path.length, u.speed * T) for u in self.u):
            rep = self._check()
            if not rep.conflicts():
                return self._result(T, True, "", it, rep)
            detail = self._describe(rep.conflicts())
        else:
            detail = "some paths do not have the common length"
        return self._result(T, False, f"iteration limit {cfg.max_iterations} reached; "
                                      f"still failing: {detail}", it, rep)

    def _start_on_routes(self) -> None:
        """The route pass's first paths: every UAV whose shortest path the threat
        screen finds near a known threat takes the shortest route around the
        threats that has a path (the reference length, eq. 4.3.2, then counts the
        detours from the start, instead of growing detour by detour)."""
        for i, u in enumerate(self.u):
            if u.shortest is None or self._threat_conflicts(u.shortest, u.radius) == 0:
                continue
            for opt in self._route_options(u)[:9]:
                if math.isfinite(self.min_length(u, opt)):
                    u.option, u.for_threat = opt, True
                    self.steps.append({"iteration": 0, "uav": i, "action": "route",
                                       "option": opt.describe(),
                                       "reason": "the shortest path meets a known threat"})
                    break

    def _pair_order(self, i: int, j: int) -> list[tuple[int, int]]:
        """The UAV with fewer replans first; on a tie the later one (the earlier
        keeps its path, as in the thesis's replanning of the non-reference UAV)."""
        a, b = (i, j) if (self.u[i].replans, -i) < (self.u[j].replans, -j) else (j, i)
        return [(a, b), (b, a)]

    def _reset_tried(self) -> None:
        for u in self.u:
            u.tried.clear()

    def _check(self):
        self.safety_checks += 1
        # All the scenario's threats with known_only: the reports' threat_index then
        # counts in scenario.threats, as the rest of the coordinator reads it.
        return _safety.check([u.path for u in self.u], [u.radius for u in self.u],
                             self.sc.threats, known_only=True, speeds=[u.speed for u in self.u])

    @staticmethod
    def _describe(conflicts, limit: int = 5) -> str:
        parts = []
        for c in conflicts[:limit]:
            if hasattr(c, "threat_index"):
                parts.append(f"UAV {c.uav} meets threat {c.threat_index} "
                             f"(clearance {c.clearance:.3g})")
            else:
                parts.append(f"UAVs {c.i},{c.j} separation {c.equal_time_min:.3g} "
                             f"< {c.required:.3g}")
        more = f" and {len(conflicts) - limit} more" if len(conflicts) > limit else ""
        return "; ".join(parts) + more

    # -- the result ----------------------------------------------------------------------

    def _result(self, T: float, ok: bool, reason: str, it: int, rep) -> Plan:
        paths = tuple(u.path for u in self.u)
        if ok:
            # never claim what does not hold: equal times and flyability re-checked here
            for i, (u, p) in enumerate(zip(self.u, paths)):
                if p is None or not self._within(p.length, u.speed * T):
                    ok, reason = False, f"UAV {i}: length not equal to speed * T to rtol"
                elif not p.is_flyable(u.limits):
                    ok, reason = False, f"UAV {i}: path not flyable"
        # a UAV without a path (ok is then False) has no length: None, never NaN
        lengths = tuple(p.length if p is not None else None for p in paths)
        times = tuple(L / u.speed if L is not None else None for L, u in zip(lengths, self.u))
        known = [(t, i) for i, t in enumerate(times) if t is not None]
        ref = max(known)[1] if known else 0
        report = {
            "uavs": [{"params": dict(p.params) if p is not None else None,
                      "length": L, "arrival_time": t, "option": u.option.describe(),
                      "replans": u.replans}
                     for p, L, t, u in zip(paths, lengths, times, self.u)],
            "reference_uav": ref,
            "pairs": [], "threats": [],
            "steps": list(self.steps),
            "iterations": it,
            "family_calls": self.family_calls,
            "safety_checks": self.safety_checks,
            "equal_time_by_speeds": not self.equal_speeds,
        }
        if rep is not None:
            for pr in rep.pairs:
                report["pairs"].append({
                    "i": pr.i, "j": pr.j, "geometric_min": float(pr.geometric_min),
                    "equal_time_min": float(pr.equal_time_min), "s_at": float(pr.s_at),
                    "required": float(pr.required),
                    "crossings": [(float(a), float(b), abs(float(a) - float(b)))
                                  for a, b in pr.crossings],
                    "safe": bool(pr.safe)})
            for tr in rep.threats:
                report["threats"].append({
                    "uav": tr.uav, "threat": tr.threat_index,
                    "clearance": float(tr.clearance), "s_at": float(tr.s_at),
                    "clear": bool(tr.clear)})
        if not all(p is not None for p in paths):
            ok = False
        if not ok:
            # what is left, as data (the reason says it in words), and what was tried:
            # the replanning steps by kind of option, per UAV
            report["remaining"] = [
                {"uav": c.uav, "threat": c.threat_index, "clearance": float(c.clearance)}
                if hasattr(c, "threat_index") else
                {"uavs": (c.i, c.j), "separation": float(c.equal_time_min),
                 "required": float(c.required)}
                for c in (rep.conflicts() if rep is not None else [])]
            tried: dict[int, dict[str, int]] = {}
            for st in self.steps:
                if st.get("uav") is not None:
                    kinds = tried.setdefault(int(st["uav"]), {})
                    kinds[st["action"]] = kinds.get(st["action"], 0) + 1
            report["tried"] = tried
            report["growths"] = sum(1 for st in self.steps if st.get("action") == "grow")
        return Plan(paths=paths, family=self.fam.name,
                    length=lengths[ref] if paths and paths[ref] is not None else 0.0,
                    arrival_time=float(T) if math.isfinite(T) else 0.0,
                    ok=bool(ok), reason=reason, report=report, safety=rep,
                    arrival_times=times, lengths=lengths)


def turn_apart_conflicts(scenario, family: str | Family) -> list[tuple[int, int, str]]:
    """The pairs ``(i, j, end)`` of a planar scenario that ``family``'s turn limits
    provably cannot keep apart right after departure (``end="start"``) or just
    before arrival (``"target"``): the proof :func:`plan` makes before planning,
    listing every pair instead of stopping at the first. [] in 3D."""
    fam = get_family(family) if isinstance(family, str) else family
    if scenario.dim != 2:
        return []
    pairs = _Coordinator(scenario, fam, PlanConfig())._turn_apart_pairs()
    return sorted({(i, j, "start" if name == "after departure" else "target")
                   for _, _, i, j, name in pairs})


def plan(scenario, family: str | Family, *, max_iterations: int | None = None,
         rtol: float | None = None, config: PlanConfig | None = None) -> Plan:
    """Coordinated equal-time, flyable, safe paths for ``scenario`` (thesis
    algorithms 4.4 and 5.3; equal lengths by eq. 4.3.2-4.3.3).

    ``family`` is a family name (see :data:`~unison.planners.families.FAMILIES_2D`,
    ``FAMILIES_3D``) or a :class:`Family`. ``max_iterations`` and ``rtol`` override
    ``config``. Returns a :class:`Plan`; ``ok=False`` with a ``reason`` when the
    limits were reached with something still failing (the paths are then the last
    attempt, possibly ``None`` for a UAV that has none).
    """
    cfg = config if config is not None else PlanConfig()
    if not isinstance(cfg, PlanConfig):
        raise ValueError(f"config must be a PlanConfig, got {type(cfg).__name__}")
    over = {}
    if max_iterations is not None:
        over["max_iterations"] = max_iterations
    if rtol is not None:
        over["rtol"] = rtol
    if over:
        cfg = PlanConfig(**{**cfg.__dict__, **over})
    fam = get_family(family) if isinstance(family, str) else family
    if not isinstance(fam, Family):
        raise ValueError(f"family must be a family name or a Family, got {family!r}")
    uavs = getattr(scenario, "uavs", None)
    if uavs is None or not hasattr(scenario, "dim"):
        raise ValueError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    if len(uavs) == 0:
        raise ValueError("scenario.uavs must contain at least one UAV")
    if fam.dim != scenario.dim:
        raise ValueError(f"family {fam.name!r} is {fam.dim}D but the scenario is "
                         f"{scenario.dim}D")
    return _Coordinator(scenario, fam, cfg).run()
