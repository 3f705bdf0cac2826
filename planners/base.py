"""Poses, the Path interface every curve family implements, and input validation.

Every family (Dubins, clothoid, PH, and their 3D counterparts) returns objects of
the :class:`Path` interface, so that safety tests, the coordinator and the
environment never branch on the family. Each family module also exposes a
:class:`Family` object, the hook through which the coordinator and the env's
action codec build, shorten and lengthen that family's paths.

Conventions: heading measured counter-clockwise from +x (azimuth in 3D), climb
the flight-path angle (positive up); L = left = +1, R = right = -1.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .kernels import fill_chain_rows, sample_chain, split_sorted, step_points, write_rows

TWO_PI = 2.0 * math.pi


class NoPathError(ValueError):
    """The requested path does not exist (a word that has no solution for the
    given radii, a length no parameter reaches, ...)."""


# --------------------------------------------------------------------------- validation


def check_finite(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return v


_TRIU: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def triu_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(n, 1)``, cached per ``n`` (read-only arrays): the pairs
    ``i < j`` of n items in row order, without rebuilding them per call."""
    got = _TRIU.get(n)
    if got is None:
        a, b = np.triu_indices(n, 1)
        a.flags.writeable = False
        b.flags.writeable = False
        got = _TRIU[n] = (a, b)
    return got


def check_positive(name: str, value: Any) -> float:
    """Return ``value`` as a float > 0, or raise ``ValueError`` naming ``name``."""
    v = check_finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


def check_int(name: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """Return ``value`` as an int in ``[lo, hi]`` (either bound optional), or raise
    ``ValueError`` naming ``name``. Integral floats (``3.0``, as JSON and command
    lines give them) are accepted; bools are not."""
    if lo is not None and hi is not None:
        want = f"an integer in [{lo}, {hi}]"
    elif lo is not None:
        want = f"an integer >= {lo}"
    elif hi is not None:
        want = f"an integer <= {hi}"
    else:
        want = "an integer"
    if isinstance(value, bool):
        raise ValueError(f"{name} must be {want}, got {value!r}")
    if isinstance(value, int | np.integer):
        v = int(value)
    else:
        try:
            f = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be {want}, got {value!r}") from None
        if not (math.isfinite(f) and f == int(f)):
            raise ValueError(f"{name} must be {want}, got {value!r}")
        v = int(f)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ValueError(f"{name} must be {want}, got {value!r}")
    return v


def check_array(name: str, value: Any, shape_tail: tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a finite float array; ``shape_tail`` fixes trailing dims."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers, got {value!r}") from None
    if shape_tail is not None and a.shape[a.ndim - len(shape_tail):] != shape_tail:
        raise ValueError(f"{name} must have shape (..., {', '.join(map(str, shape_tail))}), "
                         f"got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must contain only finite numbers")
    return a


def mod2pi(a: float, snap: float = 1e-12) -> float:
    """Map an angle to [0, 2 pi), snapping values within ``snap`` of 0 or 2 pi to 0.

    Snapping avoids the spurious full loop that ``mod2pi(-1e-17) == 2 pi`` gives a
    Dubins arc whose goal lies on the start circle (curves.md, pydubins pitfall).
    """
    r = math.fmod(a, TWO_PI)
    if r < 0.0:
        r += TWO_PI
    if r < snap or TWO_PI - r < snap:
        return 0.0
    return r


def mod2pi_array(a: np.ndarray, snap: float = 1e-12) -> np.ndarray:
    """Vectorized :func:`mod2pi`."""
    r = np.mod(a, TWO_PI)
    return np.where((r < snap) | (TWO_PI - r < snap), 0.0, r)


def wrap_pi(a):
    """Map angles to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % TWO_PI - math.pi


_ARANGES: dict[int, np.ndarray] = {}


def geomspace(start: float, stop: float, num: int) -> np.ndarray:
    """``np.geomspace(start, stop, num)``; for ``0 < start``, ``0 < stop`` and ``num >= 2``
    numpy's own operations on the same arrays (log10 of 0-d arrays, ``linspace``'s
    ``arange * step + start`` with its last point set, ``power(10, y)`` and both
    ends set), so the same floats, without the generic function's conversions
    (30 us a call here, most of an airplane replan's helix-radius scan)."""
    if num < 2 or not (start > 0.0 and stop > 0.0):
        return np.geomspace(start, stop, num)  # (and its errors)
    ar = _ARANGES.get(num)
    if ar is None:
        ar = _ARANGES[num] = np.arange(0, num, dtype=float)
    ls, le = np.log10(np.array(float(start))), np.log10(np.array(float(stop)))
    delta = np.subtract(le, ls)
    step = delta / (num - 1)
    if step == 0:   # linspace's denormal branch
        y = ar / (num - 1)
        y *= delta
    else:
        y = ar * step
    y += ls
    y[-1] = le
    out = np.power(10.0, y)
    out[0], out[-1] = start, stop
    return out


# --------------------------------------------------------------------------- poses


@dataclass(frozen=True)
class Pose2D:
    """Planar pose: position and heading (rad, counter-clockwise from +x)."""

    x: float
    y: float
    heading: float

    def __post_init__(self) -> None:
        for f in ("x", "y", "heading"):
            object.__setattr__(self, f, check_finite(f"pose.{f}", getattr(self, f)))

    @classmethod
    def _trusted(cls, x: float, y: float, heading: float) -> Pose2D:
        """A pose from floats the caller computed from validated ones (no checks:
        curve constructors make several per path on the env's hot path)."""
        p = object.__new__(cls)
        d = p.__dict__   # what the frozen setattr writes, at half its cost
        d["x"] = x
        d["y"] = y
        d["heading"] = heading
        return p

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.heading])

    def __iter__(self):
        return iter((self.x, self.y, self.heading))


@dataclass(frozen=True)
class Pose3D:
    """Spatial pose: position, heading (azimuth) and climb (flight-path angle), rad."""

    x: float
    y: float
    z: float
    heading: float
    climb: float = 0.0

    def __post_init__(self) -> None:
        for f in ("x", "y", "z", "heading", "climb"):
            object.__setattr__(self, f, check_finite(f"pose.{f}", getattr(self, f)))
        if abs(self.climb) >= math.pi / 2:
            raise ValueError(f"pose.climb must lie in (-pi/2, pi/2), got {self.climb!r}")

    @classmethod
    def _trusted(cls, x: float, y: float, z: float, heading: float, climb: float) -> Pose3D:
        """A pose from floats known to be valid (finite, ``|climb| < pi/2``), without
        the checks: :meth:`Pose2D._trusted`'s reason, in 3D."""
        p = object.__new__(cls)
        d = p.__dict__
        d["x"] = x
        d["y"] = y
        d["z"] = z
        d["heading"] = heading
        d["climb"] = climb
        return p

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z, self.heading, self.climb])

    def tangent(self) -> np.ndarray:
        """Unit tangent (cos climb cos heading, cos climb sin heading, sin climb)."""
        c = math.cos(self.climb)
        return np.array([c * math.cos(self.heading), c * math.sin(self.heading),
                         math.sin(self.climb)])

    def __iter__(self):
        return iter((self.x, self.y, self.z, self.heading, self.climb))


def as_pose2d(p: Any, name: str = "pose") -> Pose2D:
    """Accept a :class:`Pose2D` or any length-3 sequence ``(x, y, heading)``."""
    if isinstance(p, Pose2D):
        return p
    try:
        vals = p.tolist() if type(p) is np.ndarray and p.ndim == 1 else [float(v) for v in p]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a Pose2D or (x, y, heading), got {p!r}") from None
    if len(vals) != 3:
        raise ValueError(f"{name} must have 3 components (x, y, heading), got {len(vals)}")
    x, y, h = vals
    # the common case (finite floats, e.g. a row of the env's pose table) skips
    # the dataclass's per-field checks; anything else gets them and their message
    if type(x) is float and type(y) is float and type(h) is float and math.isfinite(x + y + h):
        return Pose2D._trusted(x, y, h)
    try:
        return Pose2D(*vals)
    except ValueError as e:
        raise ValueError(f"{name}: {e}") from None


def as_pose3d(p: Any, name: str = "pose") -> Pose3D:
    """Accept a :class:`Pose3D` or a sequence ``(x, y, z, heading[, climb])``."""
    if isinstance(p, Pose3D):
        return p
    try:
        vals = p.tolist() if type(p) is np.ndarray and p.ndim == 1 else [float(v) for v in p]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a Pose3D or (x, y, z, heading, climb), "
                         f"got {p!r}") from None
    if len(vals) not in (4, 5):
        raise ValueError(f"{name} must have 5 components (x, y, z, heading, climb), "
                         f"got {len(vals)}")
    # as in as_pose2d: finite floats with a valid climb skip the per-field checks
    if len(vals) == 5 and all(type(v) is float for v in vals) and math.isfinite(sum(vals)) \
            and abs(vals[4]) < math.pi / 2:
        return Pose3D._trusted(*vals)
    try:
        return Pose3D(*vals)
    except ValueError as e:
        raise ValueError(f"{name}: {e}") from None


def as_pose(p: Any, dim: int, name: str = "pose") -> Pose2D | Pose3D:
    """:func:`as_pose2d` or :func:`as_pose3d` by ``dim``."""
    return as_pose2d(p, name) if dim == 2 else as_pose3d(p, name)


# --------------------------------------------------------------------------- limits


@dataclass(frozen=True)
class Limits:
    """What a vehicle can fly, and the ranges the tunable parameters live in.

    ``kappa_max`` bounds curvature (1/r_min). ``sigma_max`` bounds the curvature
    rate of clothoid paths (default: ``kappa_max**2``, a turn-in over one radius
    of arc). ``tau_max`` bounds torsion and ``climb_max`` the flight-path angle in
    3D (``None``: unbounded). ``radius_max`` is the largest turn radius the
    coordinator and the env's actions may pick (default ``20 / kappa_max``),
    ``scale_max`` the largest PH tangent scaling (default 4).
    """

    kappa_max: float
    sigma_max: float | None = None
    tau_max: float | None = None
    climb_max: float | None = None
    radius_max: float | None = None
    scale_max: float = 4.0

    def __post_init__(self) -> None:
        k = check_positive("kappa_max", self.kappa_max)
        object.__setattr__(self, "kappa_max", k)
        if self.sigma_max is None:
            object.__setattr__(self, "sigma_max", k * k)
        else:
            object.__setattr__(self, "sigma_max", check_positive("sigma_max", self.sigma_max))
        if self.tau_max is not None:
            object.__setattr__(self, "tau_max", check_positive("tau_max", self.tau_max))
        if self.climb_max is not None:
            c = check_positive("climb_max", self.climb_max)
            if c >= math.pi / 2:
                raise ValueError(f"climb_max must lie in (0, pi/2), got {self.climb_max!r}")
            object.__setattr__(self, "climb_max", c)
        if self.radius_max is None:
            object.__setattr__(self, "radius_max", 20.0 / k)
        else:
            rm = check_positive("radius_max", self.radius_max)
            if rm < 1.0 / k:
                raise ValueError(f"radius_max must be >= 1/kappa_max = {1.0 / k!r}, got {rm!r}")
            object.__setattr__(self, "radius_max", rm)
        sm = check_finite("scale_max", self.scale_max)
        if sm <= 1.0:
            raise ValueError(f"scale_max must be > 1, got {self.scale_max!r}")
        object.__setattr__(self, "scale_max", sm)

    @property
    def r_min(self) -> float:
        return 1.0 / self.kappa_max

    def admits(self, curvature: float, torsion: float = 0.0, climb: float = 0.0,
               tol: float = 1e-9) -> bool:
        """True when a path's largest curvature, torsion and climb angle respect
        these bounds, to ``tol`` (relative and absolute; the climb absolute): the
        test of :meth:`Path.is_flyable`, for callers that have the figures but no
        path object."""
        if curvature > self.kappa_max * (1 + tol) + tol:
            return False
        if self.tau_max is not None and torsion > self.tau_max * (1 + tol) + tol:
            return False
        return self.climb_max is None or not climb > self.climb_max + tol


# --------------------------------------------------------------------------- paths


class Path(ABC):
    """A flyable-path candidate, parametrized by arc length ``s`` in ``[0, length]``.

    Subclasses implement :attr:`length`, :meth:`pose`, :meth:`curvature` (and
    :meth:`torsion` in 3D) and set ``dim``, ``kind`` and ``params``. Arc lengths
    outside ``[0, length]`` are clipped to it; non-finite ones raise ``ValueError``.
    """

    dim: int = 2
    kind: str = "path"
    params: dict

    @property
    @abstractmethod
    def length(self) -> float:
        """Exact arc length."""

    @abstractmethod
    def _pose(self, s: np.ndarray) -> np.ndarray:
        """Poses for clipped arc lengths ``s`` (1-D): (n, 3) in 2D, (n, 5) in 3D."""

    @abstractmethod
    def _curvature(self, s: np.ndarray) -> np.ndarray:
        """Signed curvature in 2D (left positive), curvature magnitude in 3D."""

    def _torsion(self, s: np.ndarray) -> np.ndarray:
        return np.zeros_like(s)

    # -- public, validated wrappers ------------------------------------------------

    def _clip(self, s: Any) -> np.ndarray:
        a = np.atleast_1d(np.asarray(s, dtype=float))
        if a.ndim != 1:
            a = a.ravel()
        # one reduction for the finiteness test, ufuncs for the clip: np.clip's
        # wrapper costs more than the work on the short arrays of a step
        if not math.isfinite(float(np.add.reduce(a))) and not np.all(np.isfinite(a)):
            raise ValueError("s must contain only finite arc lengths")
        return np.minimum(np.maximum(a, 0.0), self.length)

    def pose(self, s: Any) -> np.ndarray:
        """Poses at arc lengths ``s``: (n, 3) ``x, y, heading`` or (n, 5)
        ``x, y, z, heading, climb``."""
        return self._pose(self._clip(s))

    def positions(self, s: Any) -> np.ndarray:
        """Positions at arc lengths ``s``: (n, dim)."""
        return self.pose(s)[:, : self.dim]

    def curvature(self, s: Any) -> np.ndarray:
        """Curvature at arc lengths ``s`` (2D: signed, left positive)."""
        return self._curvature(self._clip(s))

    def torsion(self, s: Any) -> np.ndarray:
        """Torsion at arc lengths ``s`` (identically 0 for planar paths)."""
        return self._torsion(self._clip(s))

    def sample(self, s: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(pose(s), curvature(s))`` in one call: what a simulator tabulates when
        a UAV takes a new path. Families whose two evaluations share work (PH:
        inverting the arc length) do it once."""
        return self._sample(self._clip(s))

    def _sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._pose(s), self._curvature(s)

    def _chain_table(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(table, cum)`` for :func:`~unison.planners.kernels.sample_chain` when the
        path is a planar chain of lines and arcs, else None (the default)."""
        return None

    def _fill_rows(self, pose, kappa, remaining, i, lo, top, hi, j0, ds, length, ends):
        """Rows ``lo .. hi - 1`` of vehicle ``i`` in a stepping simulator's tables
        ``pose, kappa, remaining`` (step, vehicle, ...): the path at arc lengths
        ``min(ds j, length)``, ``j = j0 ..``, in rows ``lo .. top - 1``, then (``ends``)
        its end pose at rest (:func:`~unison.planners.kernels.step_points` and
        :func:`~unison.planners.kernels.write_rows`). One compiled call for a chain
        of lines and arcs; families whose sampler is compiled override it with one
        call of theirs, the same rows."""
        chain = self._chain_table()
        if chain is not None:
            fill_chain_rows(chain[0], chain[1], pose, kappa, remaining, i, lo, top, hi, j0,
                            ds, length)
            return
        # the end pose rides along in the same (for PH: arc-length inverting) call
        s = step_points(j0, j0 + (top - lo), ds, length, ends)
        poses, kap = self._sample(s)
        write_rows(pose, kappa, remaining, i, lo, top, hi, length, s, poses, kap)

    @property
    def max_curvature(self) -> float:
        """max |kappa| over the path (subclasses give it in closed form where they can)."""
        return float(np.max(np.abs(self.curvature(self.grid(4001)))))

    @property
    def max_torsion(self) -> float:
        if self.dim == 2:
            return 0.0
        return float(np.max(np.abs(self.torsion(self.grid(4001)))))

    @property
    def max_climb(self) -> float:
        """max |flight-path angle| (0 in 2D)."""
        if self.dim == 2:
            return 0.0
        return float(np.max(np.abs(self.pose(self.grid(4001))[:, 4])))

    @property
    def start(self) -> np.ndarray:
        return self.pose(0.0)[0]

    @property
    def end(self) -> np.ndarray:
        return self.pose(self.length)[0]

    def grid(self, n: int) -> np.ndarray:
        """``n`` equally spaced arc lengths from 0 to ``length`` inclusive."""
        return np.linspace(0.0, self.length, max(int(n), 2))

    def is_flyable(self, limits: Limits, tol: float = 1e-9) -> bool:
        """True when curvature (3D: torsion, climb) respect ``limits``."""
        if not limits.admits(self.max_curvature, tol=tol):
            return False
        if self.dim != 3:
            return True
        # torsion and climb are sampled (4001 poses): only where they are bounded
        tau = self.max_torsion if limits.tau_max is not None else 0.0
        climb = self.max_climb if limits.climb_max is not None else 0.0
        return limits.admits(0.0, tau, climb, tol)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} kind={self.kind} length={self.length:.6g} {self.params}>"


class PiecewisePath(Path):
    """A path made of consecutive parts (arcs, lines, clothoids, sub-paths).

    Evaluation groups the query arc lengths by part, so the cost is one
    vectorized call per part, not a Python loop per pose. Parts that are
    themselves piecewise are evaluated through their own parts (``_leaves``), so
    a path through a waypoint costs one level of grouping, not two; ``parts``
    keeps the structure the path was built from.
    """

    def __init__(self, parts: Sequence[Path], kind: str, params: dict | None = None):
        parts = [p for p in parts if p.length > 0.0] or list(parts[:1])
        if not parts:
            raise ValueError("parts must contain at least one path")
        self.parts = tuple(parts)
        self.dim = parts[0].dim
        self.kind = kind
        self.params = dict(params or {})
        total = 0.0
        for p in self.parts:
            total += p.length
        self._length = float(total)
        leaves: list[Path] = []
        for p in self.parts:
            leaves.extend(p._leaves if isinstance(p, PiecewisePath) else (p,))
        self._leaves = tuple(leaves)
        cum = [0.0]
        for p in leaves:
            cum.append(cum[-1] + p.length)
        self._cum = np.array(cum)

    @property
    def length(self) -> float:
        return self._length

    def _pieces(self, s: np.ndarray):
        """``(leaf, selection, local arc lengths)`` for every leaf that ``s`` visits;
        the selection is a slice when ``s`` is sorted, a mask otherwise."""
        cum, leaves = self._cum, self._leaves
        d = self.__dict__
        lengths = d.get("_leaf_lengths")
        if lengths is None:
            lengths = d["_leaf_lengths"] = np.array([p.length for p in leaves])
        # Sorted queries (the common case: a grid along the path): each part owns
        # one contiguous slice, found with the clipped local arc lengths in one call.
        bounds, local = split_sorted(s, cum, lengths)
        b = bounds.tolist()
        if b[0] >= 0:
            for i in range(len(leaves)):
                lo, hi = b[i], b[i + 1]
                if hi > lo:
                    yield leaves[i], slice(lo, hi), local[lo:hi]
            return
        idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(leaves) - 1)
        for i in np.unique(idx).tolist():
            m = idx == i
            part = leaves[i]
            yield part, m, np.minimum(np.maximum(s[m] - cum[i], 0.0), part.length)

    def _chain_table(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(table, cum)`` of the compiled chain sampler when every leaf is a planar
        line, arc or Dubins chain (leaves with ``_chain_rows``); None otherwise."""
        d = self.__dict__
        if "_chain" not in d:
            rows: list | None = [] if self.dim == 2 else None
            for p in self._leaves if rows is not None else ():
                f = getattr(p, "_chain_rows", None)
                if f is None:
                    rows = None
                    break
                rows.extend(f())
            if rows:
                cum = [0.0]
                for r in rows:
                    cum.append(cum[-1] + r[5])
                d["_chain"] = (np.array(rows), np.array(cum))
            else:
                d["_chain"] = None
        return d["_chain"]

    def _eval(self, s: np.ndarray, what: str, width: int | None) -> np.ndarray:
        out = np.empty((s.size, width)) if width else np.empty(s.size)
        for part, sel, local in self._pieces(s):
            out[sel] = getattr(part, what)(local)
        return out

    def _pose(self, s):
        chain = self._chain_table()
        if chain is not None:
            return sample_chain(chain[0], chain[1], s)[0]
        return self._eval(s, "_pose", 3 if self.dim == 2 else 5)

    def _curvature(self, s):
        chain = self._chain_table()
        if chain is not None:
            return sample_chain(chain[0], chain[1], s)[1]
        return self._eval(s, "_curvature", None)

    def _torsion(self, s):
        return self._eval(s, "_torsion", None)

    def _sample(self, s):
        chain = self._chain_table()
        if chain is not None:
            return sample_chain(chain[0], chain[1], s)
        pieces = list(self._pieces(s))
        if len(pieces) == 1 and type(pieces[0][1]) is slice:  # one leaf has every query
            return pieces[0][0]._sample(pieces[0][2])
        pose = np.empty((s.size, 3 if self.dim == 2 else 5))
        kappa = np.empty(s.size)
        for part, sel, local in pieces:
            pose[sel], kappa[sel] = part._sample(local)
        return pose, kappa

    @property
    def max_curvature(self) -> float:
        return max(p.max_curvature for p in self.parts)

    @property
    def max_torsion(self) -> float:
        return max(p.max_torsion for p in self.parts)

    @property
    def max_climb(self) -> float:
        return max(p.max_climb for p in self.parts)


class TablePath(PiecewisePath):
    """A piecewise path held as a table of its parts and sampled by one compiled
    loop, ``_table_sampler(table, cum, s) -> (poses, curvatures)`` (a staticmethod
    the subclass sets), with ``_cum`` the parts' start arc lengths and total and
    ``_kmax`` the curvature maximum, both set by the subclass at construction. The
    part objects of ``parts`` are made when first read, one per table row, by
    ``_part_of_row(row)`` (a staticmethod the subclass sets too), and its rows of a
    stepping simulator's tables by ``_table_filler`` (the same samples)."""

    _table_sampler: Any = None
    _part_of_row: Any = None
    # the sampler fused with the step rows (:meth:`Path._fill_rows`), taking
    # ``(table, cum)`` first; the subclass sets it with the sampler
    _table_filler: Any = None

    def _fill_rows(self, pose, kappa, remaining, i, lo, top, hi, j0, ds, length, ends):
        self._table_filler(self._table, self._cum, pose, kappa, remaining, i, lo, top, hi,
                           j0, ds, length, ends)

    @property
    def parts(self) -> tuple[Path, ...]:
        d = self.__dict__
        if "_parts" not in d:
            d["_parts"] = tuple(self._part_of_row(row) for row in self._table.tolist())
        return d["_parts"]

    @property
    def max_curvature(self) -> float:
        return self._kmax

    def _pose(self, s):
        return self._table_sampler(self._table, self._cum, s)[0]

    def _curvature(self, s):
        return self._table_sampler(self._table, self._cum, s)[1]

    def _sample(self, s):
        return self._table_sampler(self._table, self._cum, s)


class LegsPath(PiecewisePath):
    """A path through a waypoint whose parts are its legs as its family's compiled
    construction kept them (the non-empty ones), each with ``_length`` and
    ``_kmax``; the length is their sum in order, as :class:`PiecewisePath` adds
    its parts. Subclasses sample the legs' tables."""

    def __init__(self, legs: tuple, params: dict):
        self._legs = legs
        total = 0.0
        for p in legs:
            total += p._length
        self._length = total
        self.params = params

    @property
    def parts(self) -> tuple[Path, ...]:
        return self._legs

    @property
    def max_curvature(self) -> float:
        return max(p._kmax for p in self._legs)


# --------------------------------------------------------------------------- families


class Family(ABC):
    """A curve family as the coordinator and the env's action codec see it.

    ``words`` are the discrete shapes an action may pick (e.g. ``("LSL", "LSR",
    "RSL", "RSR")``, or the free-angle choices of spatial PH; empty for planar
    PH); ``param_names`` the continuous parameters (e.g. ``("radius",)`` or
    ``("c0", "c5")``). ``build`` makes the path for given
    parameters; ``shortest`` the shortest path the parameters can express;
    ``lengthen`` a path of a prescribed length. All raise :class:`NoPathError`
    when no such path exists and ``ValueError`` for bad input.
    """

    name: str
    dim: int
    words: tuple[str, ...] = ()
    param_names: tuple[str, ...] = ()
    #: True when every path (and every chain of paths through waypoints) starts and
    #: ends at zero curvature with ``|dkappa/ds| <= limits.sigma_max`` (clothoids):
    #: the coordinator's proof of what no plan can do then uses the sharpness bound.
    sharpness_limited: bool = False

    @abstractmethod
    def param_bounds(self, limits: Limits) -> dict[str, tuple[float, float]]:
        """Range of each continuous parameter, e.g. ``{"radius": (r_min, r_max)}``."""

    @abstractmethod
    def build(self, start, goal, params: dict, limits: Limits) -> Path:
        """The path with parameters ``params`` (``word`` plus ``param_names``)."""

    @abstractmethod
    def shortest(self, start, goal, limits: Limits) -> Path:
        """The shortest flyable path that :meth:`build` can express."""

    @abstractmethod
    def lengthen(self, start, goal, length: float, limits: Limits,
                 rtol: float = 1e-9) -> Path:
        """A flyable path of length ``length`` (relative tolerance ``rtol``)."""

    def _scan_length(self, start, goal, params: dict, limits: Limits) -> float:
        """The length of :meth:`build`'s path when it exists and is flyable under
        ``limits``, else NaN: the coordinator's length scan (eq. 4.3.3's root
        bracketing), where NaN marks a gap of the scan. Internal, as NaN is no
        answer for a user; families may give it without making the path."""
        try:
            p = self.build(start, goal, params, limits)
        except (NoPathError, ValueError):
            return math.nan
        return p.length if p.is_flyable(limits) else math.nan

    def _scan_lengths(self, start, goal, params_list, limits: Limits) -> list[float]:
        """:meth:`_scan_length` of each of ``params_list`` (a scan along a ray)."""
        return [self._scan_length(start, goal, p, limits) for p in params_list]

    def build_via(self, start, waypoint, goal, params: dict, limits: Limits,
                  flyable_only: bool = False) -> Path:
        """``start -> waypoint`` by :meth:`shortest`, then ``waypoint -> goal`` by
        :meth:`build` with ``params``: one path whose ``parts`` are the two legs and
        whose ``params`` are the second leg's plus ``waypoint``. Families may
        override it with a faster construction of the same path.

        ``flyable_only``: raise :class:`NoPathError` when the second leg is not
        flyable, before the first leg's search is paid for (the first leg, the
        family's shortest flyable path, always is)."""
        leg2 = self.build(waypoint, goal, params, limits)
        if flyable_only and not leg2.is_flyable(limits):
            raise unflyable_leg(leg2.max_curvature, limits)
        return two_legs(self, self.shortest(start, waypoint, limits), leg2, waypoint)


def unflyable_leg(kmax: float, limits: Limits, exact: bool = True) -> NoPathError:
    """The error of :meth:`Family.build_via` with ``flyable_only`` for a second leg
    of curvature maximum ``kmax`` (the families' own constructions raise it too);
    ``exact=False``: ``kmax`` is a sampled curvature, a lower bound of the maximum."""
    what = "max curvature" if exact else "max curvature at least"
    return NoPathError(f"the leg from the waypoint is not flyable ({what} "
                       f"{kmax:.6g} > kappa_max {limits.kappa_max:.6g})")


def two_legs(family: Family, leg1: Path, leg2: Path, waypoint) -> PiecewisePath:
    """The path through ``waypoint`` made of two legs: ``parts`` the legs, ``params``
    the second leg's plus ``waypoint`` (the pose as a tuple)."""
    p = dict(leg2.params)
    p["waypoint"] = tuple(as_pose(waypoint, family.dim))
    return PiecewisePath([leg1, leg2], kind=family.name, params=p)


class RadiusFamily(Family):
    """A family whose paths are picked by a word and one turn radius (Dubins,
    clothoid, 3D Dubins, airplane): the radius lives in ``[r_min, radius_max]``."""

    param_names: tuple[str, ...] = ("radius",)

    def param_bounds(self, limits: Limits) -> dict[str, tuple[float, float]]:
        return {"radius": (limits.r_min, limits.radius_max)}

    def word_and_radius(self, params: Any, limits: Limits) -> tuple[str, float]:
        """``params["word"]`` (one of ``words``) and ``params["radius"]`` (default
        ``r_min``; values within 1e-12 relative of the bounds are snapped onto
        them), or ``ValueError`` naming the bad entry."""
        if type(params) is dict:  # what the env's codec passes: one test for all checks
            word, r = params.get("word"), params.get("radius")
            if type(r) is float and word in self.words and limits.r_min <= r <= limits.radius_max:
                return word, r
        if not isinstance(params, dict):
            raise ValueError(f"params must be a dict with 'word' and 'radius', got {params!r}")
        word = params.get("word")
        if word not in self.words:
            raise ValueError(f"params['word'] must be one of {self.words}, got {word!r}")
        r = check_positive("params['radius']", params.get("radius", limits.r_min))
        lo, hi = limits.r_min, limits.radius_max
        if not lo * (1 - 1e-12) <= r <= hi * (1 + 1e-12):
            raise ValueError(f"params['radius'] must lie in [r_min, radius_max] = "
                             f"[{lo:.6g}, {hi:.6g}], got {r!r}")
        return word, min(max(r, lo), hi)
