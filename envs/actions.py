"""The action codec: path parameters <-> normalized actions, one mapping both ways.

Continuous layout (every component in [-1, 1]):

========================  ==========================================================
component                 meaning
========================  ==========================================================
``gate``                  <= 0: keep the current path; > 0: replan to the target
``start_turn``            (families with L/R words) sign: first turn L (>= 0) or R
``finish_turn``           sign: last turn L (>= 0) or R; when both ``|start_turn|``
                          and ``|finish_turn|`` exceed 2/3 with equal signs, the
                          middle segment is a turn (CCC word: LRL / RLR) if the
                          family has that word, otherwise a straight (CSC)
``word``                  (families with other words, e.g. the ph3d free angles)
                          ``[-1, 1]`` cut into ``len(words)`` equal bins, bin ``i``
                          picks ``words[i]``; encoded at the bin's centre
one per ``param_names``   log-uniform onto ``family.param_bounds(limits)``:
                          ``p = lo * (hi/lo) ** ((a + 1) / 2)`` (linear when lo <= 0)
``waypoint_offset``       ``|a| < dead_zone``: no waypoint; otherwise the waypoint
                          (``planners.waypoints.waypoint_pose``) sits
                          ``sign(a) (|a| - dz) / (1 - dz) * waypoint_scale * chord``
                          to the left of the chord midpoint, chord = horizontal
                          distance from the current position to the target
``waypoint_vertical``     (3D only) same mapping with ``vertical_scale``; a waypoint
                          exists when either of the two offsets is out of its dead zone
========================  ==========================================================

So Dubins/clothoid 2D is ``[gate, start_turn, finish_turn, radius, waypoint_offset]``,
PH 2D ``[gate, c0, c5, waypoint_offset]``, 3D adds ``waypoint_vertical``; spatial
PH is ``[gate, word, m0, m5, waypoint_offset, waypoint_vertical]``.

Discrete mode: ``Discrete(n)``, 0 = keep, and ``1 .. n-1`` a lattice of continuous
actions (gate = 1) over every word x parameter level in ``LEVELS`` for each
parameter x waypoint choice (none, left, right; in 3D also up, down, at
``WAYPOINT_LEVEL``) decoded by the same codec; :meth:`ActionCodec.lattice` lists it.

Non-finite actions are treated as *keep* and reported (see
:meth:`ActionCodec.decode`); finite out-of-range values are clipped to [-1, 1].
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from unison.planners.base import Family, Limits, Path, Pose2D, Pose3D, as_pose
from unison.planners.waypoints import waypoint_at

CCC_THRESHOLD = 2.0 / 3.0
# where encode() puts a CSC / CCC word inside its decoding zone (zone centres)
CSC_CODE = 1.0 / 3.0
CCC_CODE = 5.0 / 6.0
LEVELS = (-1.0, -0.5, 0.0)  # discrete parameter levels (log-uniform: lo, ~lo*(hi/lo)^.25, ...)
WAYPOINT_LEVEL = 0.4


def _unit_to_value(a: float, lo: float, hi: float) -> float:
    """A unit action component in [-1, 1] as a parameter in ``[lo, hi]``:
    log-uniform for a positive range, uniform otherwise."""
    u = 0.5 * (a + 1.0)
    if hi <= lo:
        return lo
    if lo > 0.0:
        return float(min(max(lo * (hi / lo) ** u, lo), hi))
    return float(lo + u * (hi - lo))


def _is_turn_words(words: tuple[str, ...]) -> bool:
    return bool(words) and all(len(w) == 3 and w[0] in "LR" and w[2] in "LR" for w in words)


@dataclass(frozen=True)
class Decoded:
    """A decoded action: ``keep`` or the parameters of a replan.

    ``params`` is what ``family.build`` takes (``word`` and ``param_names``);
    ``waypoint`` is None (no waypoint) or the waypoint components ``(lateral,
    vertical)`` in [-1, 1], turned into offsets by :meth:`ActionCodec.waypoint_offsets`
    from the start and goal. ``error`` is non-empty when the action was not usable
    (then ``keep`` is True).
    """

    keep: bool
    params: dict | None = None
    waypoint: tuple[float, float] | None = None
    error: str = ""

    @classmethod
    def _replan(cls, params: dict, waypoint: tuple[float, float] | None) -> Decoded:
        """A replan from values :meth:`ActionCodec.decode` made, without the frozen
        init's per-field calls (the env decodes an action per agent-step)."""
        d = object.__new__(cls)
        d.__dict__.update(keep=False, params=params, waypoint=waypoint, error="")
        return d


KEEP = Decoded(keep=True)
NON_FINITE = Decoded(keep=True, error="non-finite action: kept the current path")


class _Lattice:
    """The discrete mode of a codec whose :meth:`lattice` lists its continuous
    actions, row 0 keeping the path."""

    def lattice(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def n_discrete(self) -> int:
        return len(self.lattice())

    def discrete_to_continuous(self, index) -> np.ndarray:
        """Row ``index`` of :meth:`lattice`; a bad index raises ``ValueError``."""
        lat = self.lattice()
        return lat[discrete_index(index, len(lat))]


def discrete_index(index, n: int) -> int:
    """``index`` as an int in ``[0, n)`` (a Python or NumPy integer, or a
    one-element array of one); anything else raises ``ValueError``."""
    try:
        f = float(np.asarray(index).reshape(-1)[0]) if np.size(index) == 1 else math.nan
    except (TypeError, ValueError):
        f = math.nan
    if not math.isfinite(f) or f != int(f) or not 0 <= int(f) < n:
        raise ValueError(f"discrete action must be an integer in [0, {n - 1}], got {index!r}")
    return int(f)


class ActionCodec(_Lattice):
    """Encode path parameters as normalized actions and decode actions back.

    One codec per (family, limits): bounds come from ``family.param_bounds(limits)``.
    """

    def __init__(self, family: Family, limits: Limits, dim: int, *,
                 dead_zone: float = 0.1, waypoint_scale: float = 1.5,
                 vertical_scale: float = 1.0):
        self.family = family
        self.limits = limits
        self.dim = int(dim)
        self._pose_type = Pose2D if self.dim == 2 else Pose3D
        self.dead_zone = float(dead_zone)
        self.waypoint_scale = float(waypoint_scale)
        self.vertical_scale = float(vertical_scale)
        self.words = tuple(family.words)
        self.turn_words = _is_turn_words(self.words)
        if self.turn_words:  # decode's table: (first is L, last is L, CCC zone) -> word
            self._turn_table = {(ls, lf, c): self._turn_word("L" if ls else "R",
                                                             "L" if lf else "R", c)
                                for ls in (True, False) for lf in (True, False)
                                for c in (True, False)}
        self.param_names = tuple(family.param_names)
        bounds = family.param_bounds(limits)
        self.bounds = {n: (float(bounds[n][0]), float(bounds[n][1])) for n in self.param_names}
        self._ranges = tuple((n, *self.bounds[n]) for n in self.param_names)  # for decode
        names = ["gate"]
        if self.turn_words:
            names += ["start_turn", "finish_turn"]
        elif self.words:
            names += ["word"]
        names += list(self.param_names)
        names += ["waypoint_offset"] + (["waypoint_vertical"] if self.dim == 3 else [])
        self.names = tuple(names)
        self.size = len(names)
        self._lattice: np.ndarray | None = None

    # -- scalar maps ----------------------------------------------------------------

    def _param_to_unit(self, name: str, value: float) -> float:
        lo, hi = self.bounds[name]
        v = min(max(float(value), lo), hi)
        if hi <= lo:
            return -1.0
        if lo > 0.0:
            return 2.0 * math.log(v / lo) / math.log(hi / lo) - 1.0
        return 2.0 * (v - lo) / (hi - lo) - 1.0

    def _unit_to_param(self, name: str, a: float) -> float:
        lo, hi = self.bounds[name]
        return _unit_to_value(a, lo, hi)

    def _offset_to_unit(self, x: float, scale: float) -> float:
        """Inverse of :meth:`_unit_to_offset` for a value known to be a waypoint."""
        dz = self.dead_zone
        u = min(abs(x) / scale, 1.0)
        return math.copysign(dz + (1.0 - dz) * u, x) if x != 0.0 else 0.0

    def _unit_to_offset(self, a: float, scale: float) -> float:
        dz = self.dead_zone
        if abs(a) < dz:
            return 0.0
        return math.copysign((abs(a) - dz) / (1.0 - dz) * scale, a)

    @staticmethod
    def _chord(start, goal) -> float:
        return max(math.hypot(goal[0] - start[0], goal[1] - start[1]), 1e-9)

    # -- words ----------------------------------------------------------------------

    def _word_to_units(self, word: str) -> list[float]:
        if self.turn_words:
            ccc = word[1] in "LR"
            code = CCC_CODE if ccc else CSC_CODE
            return [code if word[0] == "L" else -code, code if word[2] == "L" else -code]
        if self.words:
            i = self.words.index(word)
            n = len(self.words)
            return [-1.0 + (2.0 * i + 1.0) / n]
        return []

    def _turn_word(self, first: str, last: str, ccc: bool) -> str:
        """The turn word of first and last turns ``first``, ``last`` (``ccc``: both
        components beyond the CCC threshold): CCC if asked and the family has it,
        else CSC, else the family's first word."""
        if ccc and first == last:
            w = first + ("R" if first == "L" else "L") + last
            if w in self.words:
                return w
        w = first + "S" + last
        return w if w in self.words else self.words[0]

    def _units_to_word(self, a, i: int = 0) -> tuple[str | None, int]:
        """Word from the action's word components ``a[i:]`` and how many it used."""
        if self.turn_words:
            s, f = float(a[i]), float(a[i + 1])
            ls, lf = s >= 0.0, f >= 0.0
            return self._turn_table[ls, lf, ls == lf and min(abs(s), abs(f)) > CCC_THRESHOLD], 2
        if self.words:
            n = len(self.words)
            return self.words[min(int((float(a[i]) + 1.0) * 0.5 * n), n - 1)], 1
        return None, 0

    # -- public API -----------------------------------------------------------------

    def encode(self, params: dict, start=None, goal=None) -> np.ndarray:
        """The continuous action (gate = 1) that decodes to ``params``.

        ``params`` as a family path's ``params`` (``word``, ``param_names``, and,
        for a path through a waypoint, ``waypoint_offset`` / ``waypoint_vertical``);
        ``start`` and ``goal`` are needed for a waypoint (its offset is relative to
        the chord). Values outside the action's reach are clipped.
        """
        if not isinstance(params, dict):
            raise ValueError(f"params must be a dict, got {type(params).__name__}")
        if "legs" in params:
            raise ValueError(f"params describe a chain of {len(params['legs'])} legs "
                             "(planners.chains), which no single action expresses: fly "
                             "the path itself")
        a = [1.0]
        if self.words:
            word = params.get("word")
            if word not in self.words:
                raise ValueError(f"params['word'] must be one of {self.words}, got {word!r}")
            a += self._word_to_units(word)
        for n in self.param_names:
            if n not in params:
                raise ValueError(f"params must contain {n!r} (family parameters "
                                 f"{self.param_names}), got {sorted(params)}")
            a.append(self._param_to_unit(n, params[n]))
        has_wp = "waypoint" in params or "waypoint_offset" in params
        if has_wp:
            if start is None or goal is None:
                raise ValueError("start and goal are needed to encode a waypoint")
            s = as_pose(start, self.dim, "start").as_array()
            g = as_pose(goal, self.dim, "goal").as_array()
            chord = self._chord(s, g)
            off = float(params.get("waypoint_offset", 0.0))
            ver = float(params.get("waypoint_vertical", 0.0)) if self.dim == 3 else 0.0
            ao = self._offset_to_unit(off, self.waypoint_scale * chord)
            av = self._offset_to_unit(ver, self.vertical_scale * chord)
            if ao == 0.0 and av == 0.0:
                ao = self.dead_zone  # a waypoint exactly on the chord midpoint
            a.append(ao)
            if self.dim == 3:
                a.append(av)
        else:
            a += [0.0] * (2 if self.dim == 3 else 1)
        return np.clip(np.array(a, dtype=float), -1.0, 1.0)

    def to_decode(self, actions: list) -> list[int]:
        """The positions in ``actions`` (any objects, None too) that :meth:`decode`
        must see: all but the arrays of this codec's shape whose components are
        finite and whose gate is <= 0, which it would turn into ``KEEP`` by these
        same tests, in this order. Every agent of a step at once: most agent-steps
        keep, and one call per step costs less than a decode per agent."""
        shape = (self.size,)
        isfinite = math.isfinite
        out = []
        for p, a in enumerate(actions):
            if type(a) is np.ndarray and a.shape == shape:
                v = a.tolist()
                if isfinite(sum(v)) and v[0] <= 0.0:
                    continue
            out.append(p)
        return out

    def decode(self, action) -> Decoded:
        """Decode a continuous action.

        Non-finite components: the action is treated as *keep* with ``error`` set
        (a policy's NaN must neither crash an episode nor move a UAV). Finite
        values outside [-1, 1] are clipped. A wrong shape raises ``ValueError``.
        """
        a = action if type(action) is np.ndarray else np.asarray(action, dtype=float)
        if a.shape != (self.size,):
            a = a.reshape(-1)
            if a.size != self.size:
                raise ValueError(f"action must have {self.size} components {self.names}, "
                                 f"got shape {np.shape(action)}")
        # scalars from here on: a handful of components, where numpy's per-call cost
        # would dominate. A float sum is finite exactly when every component is
        # (float32 inputs cannot overflow it).
        v = a.tolist()  # (the tests of to_decode, which must stay these)
        if not math.isfinite(sum(v)):
            return NON_FINITE
        if v[0] <= 0.0:
            return KEEP
        a = [-1.0 if x < -1.0 else 1.0 if x > 1.0 else x for x in v]
        i = 1
        params: dict = {}
        word, used = self._units_to_word(a, i)
        if word is not None:
            params["word"] = word
        i += used
        for n, lo, hi in self._ranges:
            params[n] = _unit_to_value(a[i], lo, hi)
            i += 1
        ao = a[i]
        av = a[i + 1] if self.dim == 3 else 0.0
        dz = self.dead_zone
        if abs(ao) < dz and abs(av) < dz:
            return Decoded._replan(params, None)
        return Decoded._replan(params, (ao, av))

    def waypoint_offsets(self, decoded: Decoded, start, goal) -> tuple[float, float] | None:
        """``(offset, vertical)`` for :func:`~unison.planners.waypoints.waypoint_pose`,
        or None when ``decoded`` has no waypoint."""
        if decoded.waypoint is None:
            return None
        return self._offsets(decoded, as_pose(start, self.dim, "start"),
                             as_pose(goal, self.dim, "goal"))

    def _offsets(self, decoded: Decoded, s, g) -> tuple[float, float]:
        """:meth:`waypoint_offsets` of a waypoint action, for validated poses."""
        chord = max(math.hypot(g.x - s.x, g.y - s.y), 1e-9)  # _chord of validated poses
        ao, av = decoded.waypoint
        off = self._unit_to_offset(ao, self.waypoint_scale * chord)
        ver = self._unit_to_offset(av, self.vertical_scale * chord) if self.dim == 3 else 0.0
        return off, ver

    def build(self, start, goal, decoded: Decoded, flyable_only: bool = False) -> Path:
        """The path a (non-keep) decoded action asks for, from ``start`` to ``goal``.

        Raises ``NoPathError`` when the family has no such path, and, with
        ``flyable_only``, when the leg from a waypoint is not flyable (found before
        the first leg is searched for: the env refuses unflyable paths anyway)."""
        if decoded.keep or decoded.params is None:
            raise ValueError("decoded must be a replan, not keep")
        # validated once here: the family functions take poses through unchecked
        P = self._pose_type
        if type(start) is not P:
            start = as_pose(start, self.dim, "start")
        if type(goal) is not P:
            goal = as_pose(goal, self.dim, "goal")
        if decoded.waypoint is None:
            return self.family.build(start, goal, dict(decoded.params), self.limits)
        offs = self._offsets(decoded, start, goal)
        wp = waypoint_at(start, goal, offs[0], self.dim, offs[1])
        path = self.family.build_via(start, wp, goal, dict(decoded.params), self.limits,
                                     flyable_only)
        path.params["waypoint_offset"] = offs[0]
        if self.dim == 3:
            path.params["waypoint_vertical"] = offs[1]
        return path

    # -- discrete -------------------------------------------------------------------

    def lattice(self) -> np.ndarray:
        """Continuous actions of the discrete mode: row 0 keep, then the lattice."""
        if self._lattice is None:
            word_opts: list[list[float]]
            if self.turn_words:
                word_opts = [self._word_to_units(w) for w in self.words]
            elif self.words:
                word_opts = [self._word_to_units(w) for w in self.words]
            else:
                word_opts = [[]]
            wl = WAYPOINT_LEVEL
            wp_opts = [[0.0], [wl], [-wl]]
            if self.dim == 3:
                wp_opts = [[0.0, 0.0], [wl, 0.0], [-wl, 0.0], [0.0, wl], [0.0, -wl]]
            rows = [np.zeros(self.size)]
            rows[0][0] = -1.0
            for w, levels, wp in itertools.product(
                    word_opts, itertools.product(LEVELS, repeat=len(self.param_names)),
                    wp_opts):
                rows.append(np.array([1.0, *w, *levels, *wp]))
            self._lattice = np.array(rows)
        return self._lattice


# route lattice levels (discrete route actions), in action units past the dead zone
ROUTE_LEVELS = (0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class RouteDecoded:
    """A decoded route (or residual) action.

    ``gate``: the residual's gate component (0 for route actions); ``offsets``:
    the waypoint's lateral and vertical components past the dead zone, mapped
    onto ``[-1, 1]`` (``(0, 0)``: no waypoint change); ``params``: the family's
    parameters the action names (``route_params``), or None: the timing chooses
    them; ``zero``: every component is exactly 0; ``error``: a non-finite
    action, treated as zero (keep, or the planner) and reported.
    """

    gate: float
    offsets: tuple[float, float]
    params: dict | None
    zero: bool
    error: str = ""

    @property
    def changes_route(self) -> bool:
        return self.offsets != (0.0, 0.0) or self.params is not None


class RouteCodec(_Lattice):
    """Route actions: a change from the current path, whose zero keeps it.

    Continuous layout (each in [-1, 1]; ``|a| < dead_zone`` is no change):

    ==========================  ====================================================
    component                   meaning
    ==========================  ====================================================
    ``gate``                    (residual actions only) added twice to the planner's
                                gate: ``> 0.5`` replans where the planner keeps,
                                ``< -0.5`` keeps where it replans
    ``waypoint_offset``         a waypoint ``sign(a) (|a| - dz) / (1 - dz) *
                                scale * chord`` to the left of the chord midpoint
                                (``scale``: the env's ``route_scale``)
    ``waypoint_vertical``       (3D) likewise, ``scale * chord`` up
    one per ``param_names``     (``route_params`` only) past the dead zone, the
                                family parameter log-uniform on its bounds, which
                                then replaces the timing
    ==========================  ====================================================

    The env builds the route from the UAV's current pose to its target, through
    the waypoint when there is one, lengthened to arrive at the reference time
    (the planner's phase 2: ``family.lengthen`` of the leg from the waypoint);
    where no path reaches that length, the shortest through the route.

    Discrete: ``Discrete(n)``, 0 keeps, then waypoints ordered by how far they
    depart from the current path (``ROUTE_LEVELS``, left before right; in 3D each
    level's lateral then vertical pair); :meth:`lattice` lists them.
    """

    def __init__(self, codec: ActionCodec, dead_zone: float = 0.2, route_params: bool = False,
                 gate: bool = False, scale: float = 0.5):
        self.codec = codec
        self.scale = float(scale)
        self.dim = codec.dim
        self.dead_zone = float(dead_zone)
        self.route_params = bool(route_params)
        self.gate = bool(gate)
        names = (["gate"] if gate else []) + ["waypoint_offset"]
        names += ["waypoint_vertical"] if self.dim == 3 else []
        names += list(codec.param_names) if route_params else []
        self.names = tuple(names)
        self.size = len(names)
        self._lattice: np.ndarray | None = None

    def _past(self, a: float) -> float:
        """``a`` past the dead zone, onto [-1, 1] (0 inside it)."""
        dz = self.dead_zone
        if abs(a) < dz:
            return 0.0
        return math.copysign((min(abs(a), 1.0) - dz) / (1.0 - dz), a)

    def decode(self, action) -> RouteDecoded:
        """Decode; a wrong shape raises ``ValueError``, a non-finite component is a
        zero action with ``error`` set, finite values are clipped to [-1, 1]."""
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.size != self.size:
            raise ValueError(f"action must have {self.size} components {self.names}, "
                             f"got shape {np.shape(action)}")
        v = a.tolist()
        if not math.isfinite(sum(v)):
            return RouteDecoded(0.0, (0.0, 0.0), None, True,
                                "non-finite action: treated as the zero action")
        zero = not any(v)
        v = [min(max(x, -1.0), 1.0) for x in v]
        i = 0
        gate = 0.0
        if self.gate:
            gate, i = v[0], 1
        lat = self._past(v[i])
        ver = self._past(v[i + 1]) if self.dim == 3 else 0.0
        i += 2 if self.dim == 3 else 1
        params = None
        if self.route_params:
            got = {}
            for n, lo, hi in self.codec._ranges:
                if abs(v[i]) >= self.dead_zone:
                    got[n] = _unit_to_value(v[i], lo, hi)
                i += 1
            if got:  # a parameter not named stays at its lower bound (r_min, c = 1)
                params = {n: got.get(n, lo) for n, lo, _hi in self.codec._ranges}
        return RouteDecoded(gate, (lat, ver), params, zero)

    def offsets(self, dec: RouteDecoded, chord: float) -> tuple[float, float]:
        """The waypoint's lateral and vertical offsets (lengths) for a chord."""
        return (dec.offsets[0] * self.scale * chord, dec.offsets[1] * self.scale * chord)

    def lattice(self) -> np.ndarray:
        """Continuous route actions of the discrete mode: row 0 keeps (zero), then
        the waypoints by increasing departure (``ROUTE_LEVELS`` past the dead zone)."""
        if self._lattice is None:
            dz = self.dead_zone
            rows = [np.zeros(self.size)]
            g = 1 if self.gate else 0
            for lev in ROUTE_LEVELS:
                a = dz + lev * (1.0 - dz)
                dirs = [(a, 0.0), (-a, 0.0)]
                if self.dim == 3:
                    dirs += [(0.0, a), (0.0, -a)]
                for lat, ver in dirs:
                    r = np.zeros(self.size)
                    r[g] = lat
                    if self.dim == 3:
                        r[g + 1] = ver
                    rows.append(r)
            self._lattice = np.array(rows)
        return self._lattice
