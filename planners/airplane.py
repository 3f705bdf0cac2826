"""The Dubins airplane: a horizontal Dubins path flown at a bounded flight-path angle.

Chitsaz & LaValle (2007); Owen, Beard & McLain (2015); curves.md ("The Dubins
airplane"). With the horizontal shortest path of length ``L2D`` at turn radius
r, the height change ``dz`` and the climb limit ``gamma_max``:

- low altitude, ``|dz| <= L2D tan gamma_max``: the horizontal path at the constant
  flight-path angle ``atan(dz / L2D)``, ``L = sqrt(L2D^2 + dz^2)``;
- medium, ``L2D tan g < |dz| < (L2D + 2 pi r) tan g``: an extra turn of radius r
  and angle beta (the side and angle found by brentq) is inserted before the
  Dubins word, so the horizontal length becomes ``|dz| / tan g``;
  ``L = |dz| / sin gamma_max``;
- high: k full helix turns at the start and a turn radius R >= r enlarged (brentq)
  so that ``L2D(R) + 2 pi k R = |dz| / tan g``; ``L = |dz| / sin gamma_max``.

Some close pairs have no horizontal path of exactly ``|dz| / tan g`` among these
constructions (each extension jumps past it where an arc wraps; OMPL's
``OwenStateSpace`` fails there too): the path then flies one more full loop and
climbs below the limit (``params["pre_turn"] == "loop"``), longer than
``|dz| / sin g`` but flyable; about 0.4 % of random pairs in a 60^3 box, r = 5.

Arcs become :class:`Helix` parts and lines climbing :class:`~.dubins3d.Line3D`
parts, all at one flight-path angle. As in the literature the climb angles of
the start and goal poses are ignored: the path starts and ends at its own
constant flight-path angle, with the given positions and headings. Curvature
is ``cos^2(gamma)/R <= 1/r``.

The env's replans run compiled where it pays: a low-altitude path in one call
(:func:`_low_nb`), the medium and high searches' scans and roots (scipy's brentq
loop, :func:`_brentq_nb`), the lift to a table of parts and its sampling; the
results are those of the Python construction (:func:`_lift`, :func:`_assemble`,
:func:`_bracket_roots`), which the tests compare them with.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.optimize import brentq

from . import dubins
from .base import (
    TWO_PI,
    LegsPath,
    Limits,
    NoPathError,
    Path,
    PiecewisePath,
    Pose2D,
    Pose3D,
    RadiusFamily,
    TablePath,
    as_pose3d,
    check_array,
    check_finite,
    check_positive,
    geomspace,
    unflyable_leg,
)
from .dubins3d import CSC_WORDS, Line3D, _norm, _segments_2d, _word_len
from .kernels import leaf_local, step_points, write_rows

DEFAULT_MAX_CLIMB = math.radians(30.0)
"""Climb limit used when none is given (``Limits.climb_max is None``)."""

_TURN = {"L": 1.0, "R": -1.0}
_N_SCAN = 64  # grid points of every bracketing scan (the search bound)


class Helix(Path):
    """Circular helix about a vertical axis: leaves ``point`` with azimuth ``heading``
    at flight-path angle ``climb``, horizontal radius ``radius``, ``turn`` +1 (left)
    or -1 (right), ``length`` of 3D arc.

    Curvature ``cos^2(climb) / radius``, torsion ``turn sin(climb) cos(climb) / radius``
    (the circular helix of thesis ch. 3: constant curvature-to-torsion ratio).
    """

    dim = 3
    kind = "helix"

    def __init__(self, point, heading: float, radius: float, turn: float, climb: float,
                 length: float):
        self.point = check_array("point", point, (3,)).reshape(3)
        self.heading = check_finite("heading", heading)
        self.radius = check_positive("radius", radius)
        turn = check_finite("turn", turn)
        if turn not in (1.0, -1.0):
            raise ValueError(f"turn must be +1 (left) or -1 (right), got {turn!r}")
        self.turn = turn
        self.climb = check_finite("climb", climb)
        if abs(self.climb) >= math.pi / 2:
            raise ValueError(f"climb must lie in (-pi/2, pi/2), got {climb!r}")
        self._length = check_finite("length", length)
        if self._length < 0.0:
            raise ValueError(f"length must be >= 0, got {length!r}")
        x, y, h = self.point[0], self.point[1], self.heading
        self.centre = np.array([x - turn * self.radius * math.sin(h),
                                y + turn * self.radius * math.cos(h)])
        self.params = {}

    @property
    def length(self) -> float:
        return self._length

    def _pose(self, s):
        c, r, d = math.cos(self.climb), self.radius, self.turn
        h = self.heading + d * s * c / r
        x = self.centre[0] + d * r * np.sin(h)
        y = self.centre[1] - d * r * np.cos(h)
        z = self.point[2] + s * math.sin(self.climb)
        return np.column_stack([x, y, z, h, np.full_like(s, self.climb)])

    def _curvature(self, s):
        return np.full_like(s, math.cos(self.climb) ** 2 / self.radius)

    def _torsion(self, s):
        return np.full_like(s, self.turn * math.sin(self.climb) * math.cos(self.climb)
                            / self.radius)

    @property
    def max_curvature(self) -> float:
        return math.cos(self.climb) ** 2 / self.radius

    @property
    def max_torsion(self) -> float:
        return abs(math.sin(self.climb) * math.cos(self.climb)) / self.radius

    @property
    def max_climb(self) -> float:
        return abs(self.climb)


class AirplanePath(TablePath):
    """A Dubins airplane path; ``params``: word, radius, case ("low", "medium",
    "high"), climb (the flight-path angle flown), max_climb (its magnitude),
    climb_limit, length_2d, turns (full helix turns), pre_turn ((turn, angle) of
    the inserted medium-altitude turn, "loop" for the longer fallback, or None).

    Held as a table of its non-empty parts (:func:`_lift_nb`'s rows) sampled by one
    compiled loop with the formulas of :meth:`Helix._pose` and
    :meth:`Line3D._pose`; the :class:`Helix` / :class:`Line3D` objects of ``parts``
    (also its leaves, so that a path made of such paths samples as before) are
    made when first read."""

    dim = 3
    kind = "airplane"

    def __init__(self, table: np.ndarray, cum: np.ndarray, length: float, params: dict,
                 maxima: tuple[float, float, float]):
        # maxima: of curvature, torsion and climb over the parts
        self._table, self._cum, self._length = table, cum, length
        self.params = params
        self._kmax, self._tmax, self._cmax = maxima

    @classmethod
    def _from_parts(cls, parts, params: dict) -> AirplanePath:
        """The path :class:`PiecewisePath` makes of ``parts`` (of :func:`_lift`, the
        Python construction the tests compare :func:`_lift_nb` with)."""
        pw = PiecewisePath(parts, "airplane", params)
        self = cls(np.array([_row_of_part(p) for p in pw.parts]), pw._cum, pw.length,
                   pw.params, (pw.max_curvature, pw.max_torsion, pw.max_climb))
        self.__dict__["_parts"] = pw.parts
        return self

    @property
    def _leaves(self) -> tuple[Path, ...]:
        return self.parts

    @property
    def max_torsion(self) -> float:
        return self._tmax

    @property
    def max_climb(self) -> float:
        return self._cmax

    def _torsion(self, s):
        return self._eval(s, "_torsion", None)


class AirplaneViaPath(LegsPath, TablePath):
    """``start -> waypoint -> goal`` as two :class:`AirplanePath` legs (what
    :meth:`AirplaneFamily.build_via` returns, the path :func:`base.two_legs` makes of
    them): ``parts`` the non-empty legs, ``params`` the second leg's plus
    ``waypoint``, leaves the legs' parts; one table of all their parts with the
    running sum of their lengths, as the generic path samples them."""

    dim = 3
    kind = "airplane"

    def __init__(self, legs: tuple, params: dict):
        super().__init__(legs, params)
        if len(legs) == 1:
            self._table, self._cum = legs[0]._table, legs[0]._cum
        else:
            self._table = np.concatenate((legs[0]._table, legs[1]._table))
            self._cum = _running_sum(self._table)

    @property
    def _leaves(self) -> tuple[Path, ...]:
        return tuple(q for p in self._legs for q in p.parts)

    @property
    def max_torsion(self) -> float:
        return max(p._tmax for p in self._legs)

    @property
    def max_climb(self) -> float:
        return max(p._cmax for p in self._legs)

    _torsion = AirplanePath._torsion


def _row_of_part(p: Path) -> tuple:
    """The table row of a :class:`Line3D` or :class:`Helix`: ``(kind, x, y, z, dx, dy,
    dz, heading, radius, turn, climb, length, cx, cy, kappa_max, tau_max,
    climb_max)``, kind 0 a line (point, direction), 2 a helix."""
    if type(p) is Helix:
        return (2.0, *p.point, 0.0, 0.0, 0.0, p.heading, p.radius, p.turn, p.climb, p.length,
                *p.centre, p.max_curvature, p.max_torsion, p.max_climb)
    return (0.0, *p.point, *p.direction, 0.0, 0.0, 0.0, 0.0, p.length, 0.0, 0.0, 0.0, 0.0,
            p.max_climb)


def _part_of_row(row: list) -> Path:
    """The :class:`Line3D` or :class:`Helix` of a table row, as their constructors
    set it."""
    if row[0] == 2.0:
        p = object.__new__(Helix)
        p.point, p.heading, p.radius, p.turn = np.array(row[1:4]), row[7], row[8], row[9]
        p.climb, p._length, p.centre = row[10], row[11], np.array(row[12:14])
    else:
        p = object.__new__(Line3D)
        p.point, p.direction, p._length = np.array(row[1:4]), np.array(row[4:7]), row[11]
    p.params = {}
    return p


@njit(cache=True)
def _running_sum(table):
    cum = np.empty(table.shape[0] + 1)
    cum[0] = 0.0
    for j in range(table.shape[0]):
        cum[j + 1] = cum[j] + table[j, 11]
    return cum


@njit(cache=True)
def _lift_nb(segs, x0, y0, h0, z0, climb, cc2):
    """:func:`_lift` and the part filter of :class:`PiecewisePath` (non-empty parts,
    the first if all are empty) as :class:`AirplanePath` table rows and their
    running lengths; ``segs`` rows ``(x, y, heading, signed curvature, horizontal
    length)``, none for coincident poses; ``cc2 = cos(climb) ** 2`` (Python's, as
    :attr:`Helix.max_curvature` takes it)."""
    m = max(segs.shape[0], 1)
    rows = np.zeros((m, 17))
    c, sg, tg = math.cos(climb), math.sin(climb), math.tan(climb)
    z = z0
    for q in range(m):
        if segs.shape[0] == 0:
            x, y, h, k, lh = x0, y0, h0, 0.0, 0.0
        else:
            x, y, h, k, lh = segs[q, 0], segs[q, 1], segs[q, 2], segs[q, 3], segs[q, 4]
        row = rows[q]
        row[1], row[2], row[3] = x, y, z
        row[11] = lh / c
        if k == 0.0:
            d = np.empty(3)
            d[0], d[1], d[2] = c * math.cos(h), c * math.sin(h), sg
            row[4:7] = d / _norm(d)  # Line3D's _unit_arg
            row[16] = abs(math.asin(min(1.0, max(-1.0, row[6]))))
        else:
            rad, turn = 1.0 / abs(k), math.copysign(1.0, k)
            row[0], row[7], row[8], row[9], row[10] = 2.0, h, rad, turn, climb
            row[12] = x - turn * rad * math.sin(h)
            row[13] = y + turn * rad * math.cos(h)
            row[14] = cc2 / rad
            row[15] = abs(math.sin(climb) * math.cos(climb)) / rad
            row[16] = abs(climb)
        z += lh * tg
    keep = [q for q in range(m) if rows[q, 11] > 0.0]
    if len(keep) == 0:
        keep = [0]
    table = np.empty((len(keep), 17))
    for j in range(len(keep)):
        table[j] = rows[keep[j]]
    maxima = np.empty(3)
    for c in range(3):
        maxima[c] = table[:, 14 + c].max()
    return table, _running_sum(table), maxima


@njit(cache=True)
def _chain_segs(rows):
    """:func:`_segments` of a 2D chain table ``(x, y, heading, radius, turn, length)``:
    the non-empty rows as ``(x, y, heading, signed curvature, length)``."""
    keep = [q for q in range(rows.shape[0]) if rows[q, 5] > 0.0]
    out = np.empty((len(keep), 5))
    for j in range(len(keep)):
        x, y, h, r, turn, length = rows[keep[j]]
        out[j, 0], out[j, 1], out[j, 2] = x, y, h
        out[j, 3] = turn / r if r > 0.0 else 0.0
        out[j, 4] = length
    return out


@njit(cache=True)
def _sample_air(table, cum, s):
    """Poses ``(n, 5)`` and curvatures of an :class:`AirplanePath` table at clipped arc
    lengths ``s``, each in the last part starting at or before it (its local arc
    length clipped to it, as :meth:`PiecewisePath._pieces`)."""
    n = s.shape[0]
    pose = np.empty((n, 5))
    kappa = np.empty(n)
    for q in range(n):
        i, u = leaf_local(cum, table, 11, s[q])
        if table[i, 0] == 0.0:
            tx, ty, tz = table[i, 4], table[i, 5], table[i, 6]
            pose[q, 0] = table[i, 1] + u * tx
            pose[q, 1] = table[i, 2] + u * ty
            pose[q, 2] = table[i, 3] + u * tz
            pose[q, 3] = math.atan2(ty, tx)
            pose[q, 4] = math.asin(min(max(tz, -1.0), 1.0))
            kappa[q] = 0.0
        else:
            climb, r, d = table[i, 10], table[i, 8], table[i, 9]
            h = table[i, 7] + d * u * math.cos(climb) / r
            pose[q, 0] = table[i, 12] + d * r * math.sin(h)
            pose[q, 1] = table[i, 13] - d * r * math.cos(h)
            pose[q, 2] = table[i, 3] + u * math.sin(climb)
            pose[q, 3] = h
            pose[q, 4] = climb
            kappa[q] = table[i, 14]
    return pose, kappa


@njit(cache=True)
def _fill_air(table, cum, pose, kappa, remaining, i, lo, top, hi, j0, ds, length, ends):
    """:meth:`Path._fill_rows` by :func:`_sample_air`."""
    s = step_points(j0, j0 + (top - lo), ds, length, ends)
    p, k = _sample_air(table, cum, s)
    write_rows(pose, kappa, remaining, i, lo, top, hi, length, s, p, k)


# the sampler and the row reader are defined below the classes they serve
AirplanePath._table_sampler = AirplaneViaPath._table_sampler = staticmethod(_sample_air)
AirplanePath._table_filler = AirplaneViaPath._table_filler = staticmethod(_fill_air)
AirplanePath._part_of_row = staticmethod(_part_of_row)


# --------------------------------------------------------------------------- horizontal


def _segments(p2d: Path) -> list[tuple[float, float, float, float, float]]:
    """(x, y, heading, signed curvature, length) of each non-empty part of a 2D path."""
    return [seg for seg in _segments_2d(p2d) if seg[4] > 0.0]


def _arc_end(pose, turn: float, r: float, angle: float) -> tuple[float, float, float]:
    x, y, h = pose
    h1 = h + turn * angle
    return (x - turn * r * math.sin(h) + turn * r * math.sin(h1),
            y + turn * r * math.cos(h) - turn * r * math.cos(h1), h1)


def _shortest_2d(a2, b2, r: float, words) -> Path:
    """The shortest of ``words`` at radius r, the first of equal ones in ``words``
    order (``min(words, key=dubins.lengths(a2, b2, r).get)``, in one compiled call)."""
    j, a0, mid, a1 = _first_shortest(*a2, *b2, r, dubins._word_indices(tuple(words)))
    if j < 0:
        raise NoPathError(f"no horizontal Dubins path of words {tuple(words)} with radius {r}")
    return dubins.DubinsPath(Pose2D._trusted(*a2), words[j], (a0, mid, a1), r, r)


def _path_2d(a2, b2, word: str, r: float) -> Path:
    """``dubins.path(a2, b2, word, radius=r)`` for validated floats, without the
    checks."""
    s = Pose2D._trusted(*a2)
    segs = dubins._WORD_FN[word](dubins._Goal(s, Pose2D._trusted(*b2)), r, r)
    if segs is None:
        raise dubins._missing(word, r, r)
    return dubins.DubinsPath(s, word, segs, r, r)


@njit(cache=True)
def _first_shortest(ax, ay, ah, bx, by, bh, r, words):
    """``(position in words, segments)`` of the shortest word (the first of equal
    lengths; -1 if none exists), lengths as :func:`dubins.lengths` sums them."""
    g = dubins._frame(ax, ay, ah, bx, by, bh)
    best, best_len = -1, math.inf
    b0 = bm = b1 = 0.0
    for j in range(words.size):
        w = words[j]
        segs = dubins._word(g, w, r, r)
        if segs is None:
            continue
        a0, mid, a1 = segs
        length = dubins._seg_len_nb(w, a0, mid, a1, r)
        if length < best_len:
            best, best_len, b0, bm, b1 = j, length, a0, mid, a1
    return best, b0, bm, b1


def _bracket_roots(f, xs: np.ndarray, vs: np.ndarray, scale: float):
    """Roots of f from its values ``vs`` on the grid ``xs``: brentq on each sign
    change, keeping those where f really vanishes (a sign change at a wrap jump is
    no root). ``f`` may raise NoPathError where the word ceases to exist.

    The Python form of :func:`_first_root_nb`, which the scans use; the tests
    compare the two."""
    # Compare signs, not the product: the product of two tiny values underflows to 0
    # and would look like a sign change. The intervals are screened in one pass.
    sg = np.sign(vs)
    fin = np.isfinite(vs)
    cand = np.flatnonzero(fin[:-1] & fin[1:] & (sg[:-1] * sg[1:] <= 0.0))
    for i in cand.tolist():
        v0 = vs[i]
        try:
            x = xs[i] if v0 == 0.0 else brentq(f, xs[i], xs[i + 1], xtol=1e-15 * xs[i + 1],
                                               rtol=4 * np.finfo(float).eps, maxiter=200)
            v = f(x)
        except NoPathError:
            continue
        if np.isfinite(v) and abs(v) <= 1e-11 * scale:
            yield x


def _goal_2d(a2, b2):
    """The goal frame of :func:`dubins.lengths` for two horizontal poses of floats
    already validated (the scans below evaluate thousands of them)."""
    return dubins._Goal(Pose2D._trusted(*a2), Pose2D._trusted(*b2))


@njit(cache=True)
def _pre_turn_scan(ax, ay, ah, bx, by, bh, d, r, w, target, betas):
    """``r beta + L(word after a turn d of angle beta) - target`` over ``betas``: the
    scan of :func:`_pre_turn` in one compiled call (the arithmetic of
    :func:`_arc_end` and :func:`_word_len`)."""
    out = np.empty(betas.size)
    for q in range(betas.size):
        be = betas[q]
        h1 = ah + d * be
        x = ax - d * r * math.sin(ah) + d * r * math.sin(h1)
        y = ay + d * r * math.cos(ah) - d * r * math.cos(h1)
        out[q] = r * be + dubins._word_len_nb(dubins._frame(x, y, h1, bx, by, bh), w, r) - target
    return out


@njit(cache=True)
def _helix_scan(ax, ay, ah, bx, by, bh, w, k, target, radii):
    """``L(word at R) + 2 pi k R - target`` over ``radii``: the scan of
    :func:`_helix_turns` in one compiled call."""
    g = dubins._frame(ax, ay, ah, bx, by, bh)
    out = np.empty(radii.size)
    for q in range(radii.size):
        R = radii[q]
        out[q] = dubins._word_len_nb(g, w, R) + TWO_PI * k * R - target
    return out


@njit(cache=True)
def _scan_f(mode, ax, ay, ah, bx, by, bh, d, r, w, k, target, x):
    """The function a scan brackets at ``x``: mode 0 ``h(beta)`` of :func:`_pre_turn`,
    mode 1 ``f(R)`` of :func:`_helix_turns` (the arithmetic of the scans above);
    ``(value, False)`` where the word does not exist (the Python ``f`` raises)."""
    if mode == 0:
        h1 = ah + d * x
        px = ax - d * r * math.sin(ah) + d * r * math.sin(h1)
        py = ay + d * r * math.cos(ah) - d * r * math.cos(h1)
        L = dubins._word_len_nb(dubins._frame(px, py, h1, bx, by, bh), w, r)
        return r * x + L - target, math.isfinite(L)
    L = dubins._word_len_nb(dubins._frame(ax, ay, ah, bx, by, bh), w, x)
    return L + TWO_PI * k * x - target, math.isfinite(L)


@njit(cache=True)
def _brentq_nb(mode, ax, ay, ah, bx, by, bh, d, r, w, k, target, xa, xb, xtol, rtol, maxiter):
    """scipy's ``brentq`` (its C loop, step for step) on :func:`_scan_f`, for a bracket
    whose end values differ in sign or vanish. Returns ``(status, x)``: 1 a root,
    0 the word ceased to exist on the way (the Python ``f`` raised), -1 no
    convergence."""
    xpre, xcur = xa, xb
    xblk, fblk, spre, scur = 0.0, 0.0, 0.0, 0.0
    fpre, ok = _scan_f(mode, ax, ay, ah, bx, by, bh, d, r, w, k, target, xpre)
    if not ok:
        return 0, 0.0
    fcur, ok = _scan_f(mode, ax, ay, ah, bx, by, bh, d, r, w, k, target, xcur)
    if not ok:
        return 0, 0.0
    if fpre == 0.0:
        return 1, xpre
    if fcur == 0.0:
        return 1, xcur
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0.0 or abs(sbis) < delta:
            return 1, xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0 else -delta
        fcur, ok = _scan_f(mode, ax, ay, ah, bx, by, bh, d, r, w, k, target, xcur)
        if not ok:
            return 0, 0.0
    return -1, xcur


@njit(cache=True)
def _first_root_nb(mode, ax, ay, ah, bx, by, bh, d, r, w, k, target, xs, vs, scale):
    """The first root :func:`_bracket_roots` yields for :func:`_scan_f` from its grid
    values ``vs``, in one compiled call: ``(status, x)``, status 1 a root, 0 none,
    -1 brentq did not converge (scipy raises then)."""
    eps4 = 4 * np.finfo(np.float64).eps
    for i in range(xs.size - 1):
        v0, v1 = vs[i], vs[i + 1]
        if not (math.isfinite(v0) and math.isfinite(v1)) or np.sign(v0) * np.sign(v1) > 0.0:
            continue
        if v0 == 0.0:
            x = xs[i]
        else:
            st, x = _brentq_nb(mode, ax, ay, ah, bx, by, bh, d, r, w, k, target, xs[i],
                               xs[i + 1], 1e-15 * xs[i + 1], eps4, 200)
            if st < 0:
                return -1, x
            if st == 0:
                continue
        v, ok = _scan_f(mode, ax, ay, ah, bx, by, bh, d, r, w, k, target, x)
        if ok and math.isfinite(v) and abs(v) <= 1e-11 * scale:
            return 1, x
    return 0, 0.0


def _first_root(mode, a2, b2, d, r, w, k, target, xs, vs, scale) -> float | None:
    st, x = _first_root_nb(mode, *a2, *b2, d, r, w, k, target, xs, vs, scale)
    if st < 0:
        raise RuntimeError(f"brentq failed to converge after 200 iterations, value is {x}")
    return x if st > 0 else None


def _len_2d(a2, b2, word: str, r: float) -> float:
    L = _word_len(_goal_2d(a2, b2), word, r)
    if not math.isfinite(L):
        raise NoPathError(f"word {word} does not exist")
    return L


def _pre_turn(a2, b2, r: float, target: float, words, first: str):
    """Medium altitude: a turn of radius r and angle beta, then a Dubins word, of
    horizontal length ``target`` in [L2D, L2D + 2 pi r). Returns (segments, pre_turn,
    word) or None."""
    # The opposite side first: continuing the word's own first turn only slides
    # along the same path until its arc wraps (a jump, no root).
    sides = ("R", "L") if first == "L" else ("L", "R")
    st, i, j, beta = _pre_turn_nb(*a2, *b2, r, target, _TURN[sides[0]],
                                  dubins._word_indices(tuple(words)), _BETAS)
    if st < 0:
        raise RuntimeError(f"brentq failed to converge after 200 iterations, value is {beta}")
    if st == 0:
        return None
    side, w = sides[i], words[j]
    d = _TURN[side]
    p = _path_2d(_arc_end(a2, d, r, beta), b2, w, r)
    seg = [(a2[0], a2[1], a2[2], d / r, r * beta)] if beta > 0.0 else []
    return seg + _segments(p), (side, float(beta)), w


_BETAS = np.linspace(0.0, TWO_PI, _N_SCAN + 1)  # the turn angles every scan visits


@njit(cache=True)
def _pre_turn_nb(ax, ay, ah, bx, by, bh, r, target, d_first, words, betas):
    """The search of :func:`_pre_turn` in one call: for each side (``d_first``, then
    the other) and word, the scan and its first root. Returns ``(status, side
    position, word position, beta)``, status 1 found, 0 none, -1 brentq did not
    converge."""
    for i in range(2):
        d = d_first if i == 0 else -d_first
        for j in range(words.size):
            w = words[j]
            vals = _pre_turn_scan(ax, ay, ah, bx, by, bh, d, r, w, target, betas)
            st, beta = _first_root_nb(0, ax, ay, ah, bx, by, bh, d, r, w, 0.0, target, betas,
                                      vals, target)
            if st != 0:
                return st, i, j, beta
    return 0, 0, 0, 0.0


def _helix_turns(a2, b2, word: str, r: float, target: float, k: int):
    """k full turns of radius R >= r at the start, then ``word`` at R, of horizontal
    length ``target`` (high altitude; k = 0 is plain radius enlargement). Returns
    (segments, R) or None."""
    r_hi = max(r, target / (TWO_PI * k)) if k else max(20.0 * r, target)
    if r_hi <= r:
        return None
    xs = geomspace(r, r_hi, _N_SCAN + 1)
    wi = dubins.WORDS.index(word)
    vs = _helix_scan(*a2, *b2, wi, float(k), target, xs)
    # the first root _bracket_roots would yield for L(R) + 2 pi k R - target
    R = _first_root(1, a2, b2, 0.0, r, wi, float(k), target, xs, vs, target)
    if R is not None:
        p = _path_2d(a2, b2, word, R)
        loop = [(a2[0], a2[1], a2[2], _TURN[word[0]] / R, TWO_PI * k * R)] if k else []
        return loop + _segments(p), float(R)
    return None


def _helix_first(a2, b2, words, r: float, target: float, k: int):
    """:func:`_helix_turns` for each of ``words`` in turn, the first that succeeds:
    ``(word, segments, R)`` or None. The radius grid depends on k only, so it is
    made once, and the words' scans and roots run in one compiled call."""
    r_hi = max(r, target / (TWO_PI * k)) if k else max(20.0 * r, target)
    if r_hi <= r:
        return None
    xs = geomspace(r, r_hi, _N_SCAN + 1)
    st, j, R = _helix_nb(*a2, *b2, dubins._word_indices(tuple(words)), float(k), target, xs)
    if st < 0:
        raise RuntimeError(f"brentq failed to converge after 200 iterations, value is {R}")
    if st == 0:
        return None
    word = words[j]
    p = _path_2d(a2, b2, word, R)
    loop = [(a2[0], a2[1], a2[2], _TURN[word[0]] / R, TWO_PI * k * R)] if k else []
    return word, loop + _segments(p), float(R)


@njit(cache=True)
def _helix_nb(ax, ay, ah, bx, by, bh, words, k, target, xs):
    """The scans and first roots of :func:`_helix_turns` for each word in turn:
    ``(status, word position, R)`` of the first with a root (status 1), 0 none, -1
    brentq did not converge."""
    for j in range(words.size):
        w = words[j]
        vs = _helix_scan(ax, ay, ah, bx, by, bh, w, k, target, xs)
        st, R = _first_root_nb(1, ax, ay, ah, bx, by, bh, 0.0, xs[0], w, k, target, xs, vs,
                               target)
        if st != 0:
            return st, j, R
    return 0, 0, 0.0


def _extend(a2, b2, word: str, r: float, target: float, words, case: str, dz: float,
            gamma_max: float):
    """Horizontal path of length ``target`` >= the word's. First k loops of radius r
    at the start (back to the start pose) and an inserted turn (:func:`_pre_turn`);
    failing that, k' helix turns with an enlarged radius (:func:`_helix_turns`, k' = 0
    being radius enlargement alone). Returns (segments, k, pre_turn, word, radius)."""
    l2d = _len_2d(a2, b2, word, r) if word else 0.0
    k = max(int(math.floor((target - l2d) / (TWO_PI * r))), 0)
    first = word[0] if word else "L"
    for kk in sorted({k, max(k - 1, 0)}, reverse=True):
        loop = [(a2[0], a2[1], a2[2], _TURN[first] / r, TWO_PI * kk * r)] if kk else []
        pre = _pre_turn(a2, b2, r, target - TWO_PI * kk * r, words, first)
        if pre is not None:
            return loop + pre[0], kk, pre[1], pre[2], r
    for kk in sorted({k, max(k - 1, 0), 0}, reverse=True):
        got = _helix_first(a2, b2, words, r, target, kk)
        if got is not None:
            return got[1], kk, None, got[0], got[2]
    if not word:
        raise NoPathError(f"no {case}-altitude airplane path climbs dz={dz:.6g} at "
                          f"{gamma_max:.6g} rad with radius {r:.6g}")
    # Some close pairs have no path of exactly this length (every extension above
    # jumps past it when an arc wraps): fly k + 1 loops instead, a longer path
    # climbing below the limit. Reported as pre_turn "loop".
    loop = [(a2[0], a2[1], a2[2], _TURN[first] / r, TWO_PI * (k + 1) * r)]
    return loop + _segments(_path_2d(a2, b2, word, r)), k + 1, "loop", word, r


def _lift(start: Pose3D, segs, climb: float) -> list[Path]:
    """The horizontal segments flown at the constant flight-path angle ``climb``: the
    Python construction, the tests' reference for :func:`_lift_nb`."""
    parts: list[Path] = []
    c, sg = math.cos(climb), math.sin(climb)
    z = start.z
    # Coincident poses: one zero-length line keeps the path well-formed.
    for x, y, h, k, lh in segs or [(start.x, start.y, start.heading, 0.0, 0.0)]:
        point = (x, y, z)
        if k == 0.0:
            parts.append(Line3D(point, (c * math.cos(h), c * math.sin(h), sg), lh / c))
        else:
            parts.append(Helix(point, h, 1.0 / abs(k), math.copysign(1.0, k), climb, lh / c))
        z += lh * math.tan(climb)
    return parts


def _assemble(start: Pose3D, goal: Pose3D, base: Path, r: float, gamma_max: float,
              words) -> AirplanePath:
    """Low / medium / high altitude construction on the horizontal path ``base``."""
    a2, b2 = (start.x, start.y, start.heading), (goal.x, goal.y, goal.heading)
    word = base.params.get("word", "")
    dz = goal.z - start.z
    l2d = base.length
    need = abs(dz) / math.tan(gamma_max)  # horizontal length that climbs dz at gamma_max
    params = {"word": word, "radius": r, "turns": 0, "pre_turn": None, "climb_limit": gamma_max}
    # A climb within rounding of the level length is low altitude: otherwise a
    # denormal dz over coincident poses would ask for a full extra loop.
    if need <= l2d + 1e-12 * max(r, l2d):
        chain = getattr(base, "_chain", None)  # a DubinsPath: its table, converted compiled
        segs = _segments(base) if chain is None else _chain_segs(chain[0])
        case = "low"
        climb = math.atan2(dz, l2d) if l2d > 0.0 else 0.0
        climb = max(-gamma_max, min(gamma_max, climb))
        params["length_2d"] = l2d
    else:
        climb = math.copysign(gamma_max, dz)
        k = int(math.floor((need - l2d) / (TWO_PI * r)))
        got = None
        if k >= 1:
            case = "high"
            got = _helix_turns(a2, b2, word, r, need, k)
            if got is not None:
                segs, params["radius"] = got
                params["turns"] = k
        else:
            case = "medium"
        if got is None:
            segs, k, pre, w, rr = _extend(a2, b2, word, r, need, words, case, dz, gamma_max)
            params.update(turns=k, pre_turn=pre, word=w, radius=rr)
        params["length_2d"] = need
    if case != "low":
        # Exact cases fly gamma_max to rounding; the loop fallback flies below it.
        lh = math.fsum(sg[4] for sg in segs)
        climb = math.atan2(dz, lh) if lh >= need * (1 + 1e-12) else climb
        params["length_2d"] = lh
    params.update(case=case, climb=climb, max_climb=abs(climb))
    return _make(start, segs, climb, params)


def _make(start: Pose3D, segs, climb: float, params: dict) -> AirplanePath:
    """The :class:`AirplanePath` of the horizontal segments (a list, or the array of
    :func:`_chain_segs`) flown at ``climb`` (:func:`_lift` compiled)."""
    arr = segs if type(segs) is np.ndarray else np.array(segs, dtype=float).reshape(-1, 5)
    table, cum, maxima = _lift_nb(arr, start.x, start.y, start.heading, start.z, climb,
                                  math.cos(climb) ** 2)
    return AirplanePath(table, cum, float(cum[-1]), params, tuple(maxima.tolist()))


def _max_climb(max_climb) -> float:
    if max_climb is None:
        return DEFAULT_MAX_CLIMB
    g = check_positive("max_climb", max_climb)
    if g >= math.pi / 2:
        raise ValueError(f"max_climb must lie in (0, pi/2), got {max_climb!r}")
    return g


def _check_words(words) -> tuple[str, ...]:
    words = tuple(dubins.WORDS) if words is None else tuple(words)
    for w in words:
        if w not in tuple(dubins.WORDS):
            raise ValueError(f"words must be drawn from {tuple(dubins.WORDS)}, got {w!r}")
    if not words:
        raise ValueError("words must not be empty")
    return words


def path(start, goal, word: str, radius: float, max_climb: float | None = None) -> AirplanePath:
    """The airplane path on the horizontal Dubins ``word`` of turn radius ``radius``
    (medium altitude may switch the word after the inserted turn)."""
    a, b = as_pose3d(start, "start"), as_pose3d(goal, "goal")
    r = check_positive("radius", radius)
    g = _max_climb(max_climb)
    if word not in tuple(dubins.WORDS):
        raise ValueError(f"word must be one of {tuple(dubins.WORDS)}, got {word!r}")
    got = _low(a, b, r, g, (word,), True)
    if got is not None:
        return got
    base = _path_2d((a.x, a.y, a.heading), (b.x, b.y, b.heading), word, r)
    return _assemble(a, b, base, r, g, (word,) + tuple(w for w in CSC_WORDS if w != word))


def shortest(start, goal, radius: float, max_climb: float | None = None,
             words: tuple[str, ...] | None = None) -> AirplanePath:
    """The Dubins airplane path from ``start`` to ``goal`` (climb angles of both
    ignored) with turn radius ``radius`` and climb limit ``max_climb`` (rad, default
    30 deg), on the shortest horizontal path over ``words`` (default all Dubins
    words)."""
    a, b = as_pose3d(start, "start"), as_pose3d(goal, "goal")
    r = check_positive("radius", radius)
    g = _max_climb(max_climb)
    words = _check_words(words)
    got = _low(a, b, r, g, words, False)
    if got is not None:
        return got
    base = _shortest_2d((a.x, a.y, a.heading), (b.x, b.y, b.heading), r, words)
    return _assemble(a, b, base, r, g, words)


def _low(a: Pose3D, b: Pose3D, r: float, g: float, words, single: bool):
    """The path of :func:`path` (``single``: ``words[0]``) or :func:`shortest` when it
    is a low-altitude one, in one compiled call (:func:`_low_nb`); None otherwise
    (also where no word exists: the Python construction then says why)."""
    st, j, table, cum, info = _low_nb(a.x, a.y, a.heading, a.z, b.x, b.y, b.heading, b.z, r,
                                      g, dubins._word_indices(tuple(words)), single, 2.0)
    if st != 1:
        return None
    l2d, climb, length, kmax, tmax, cmax = info.tolist()
    params = {"word": words[j], "radius": r, "turns": 0, "pre_turn": None, "climb_limit": g,
              "length_2d": l2d, "case": "low", "climb": climb, "max_climb": abs(climb)}
    return AirplanePath(table, cum, length, params, (kmax, tmax, cmax))


@njit(cache=True)
def _low_nb(ax, ay, ah, az, bx, by, bh, bz, r, g, words, single, two):
    """The horizontal word (``words[0]``, or the first shortest of ``words``: as
    :func:`_path_2d` / :func:`_shortest_2d`), and when the climb is low altitude the
    path of :func:`_assemble` on it, lifted (:func:`_lift_nb`). Returns ``(status,
    word position, table, cum, (length_2d, climb, length, maxima))``: status 1
    low altitude, 2 higher, 0 no word. ``two`` is 2.0, given at run time so that
    ``cos(climb) ** 2`` is libm's pow as in Python (a constant exponent would be
    folded into a product, which differs in the last bit now and then)."""
    info = np.zeros(6)
    none = np.empty((0, 17))
    if single:
        j = 0
        segs = dubins._word(dubins._frame(ax, ay, ah, bx, by, bh), words[0], r, r)
        if segs is None:
            return 0, j, none, info[:1], info
        a0, mid, a1 = segs
    else:
        j, a0, mid, a1 = _first_shortest(ax, ay, ah, bx, by, bh, r, words)
        if j < 0:
            return 0, j, none, info[:1], info
    t = dubins._TURN_TABLE[words[j]]
    rows2d, _, _, info2d = dubins._leg_chain(ax, ay, ah, t[0], t[1], t[2], a0, mid, a1, r, r)
    l2d = info2d[0]
    dz = bz - az
    need = abs(dz) / math.tan(g)
    if not need <= l2d + 1e-12 * max(r, l2d):
        return 2, j, none, info[:1], info
    climb = math.atan2(dz, l2d) if l2d > 0.0 else 0.0
    climb = max(-g, min(g, climb))
    table, cum, maxima = _lift_nb(_chain_segs(rows2d), ax, ay, ah, az, climb,
                                  math.pow(math.cos(climb), two))
    info[0], info[1], info[2] = l2d, climb, cum[-1]
    info[3:6] = maxima
    return 1, j, table, cum, info


# --------------------------------------------------------------------------- family


class AirplaneFamily(RadiusFamily):
    """The Dubins airplane for the coordinator and the env: CSC words, radius in
    ``[r_min, radius_max]``, climb limit ``limits.climb_max`` (``DEFAULT_MAX_CLIMB``,
    30 deg, when None).

    ``lengthen`` to L: the height change is fixed, so the horizontal path must be
    ``sqrt(L^2 - dz^2)`` long at the constant climb; that is the 2D family's radius
    lengthening (per word, bracketing + brentq), with inserted turns as fallback.
    """

    name = "airplane"
    dim = 3
    words = CSC_WORDS

    def build(self, start, goal, params: dict, limits: Limits) -> Path:
        word, r = self.word_and_radius(params, limits)
        return path(start, goal, word, r, limits.climb_max)

    def shortest(self, start, goal, limits: Limits) -> Path:
        return shortest(start, goal, limits.r_min, limits.climb_max, words=self.words)

    def build_via(self, start, waypoint, goal, params: dict, limits: Limits,
                  flyable_only: bool = False) -> AirplaneViaPath:
        """:meth:`Family.build_via` (the same legs, checks, errors and order) as one
        :class:`AirplaneViaPath`, sampled from one table."""
        leg2 = self.build(waypoint, goal, params, limits)
        if flyable_only and not leg2.is_flyable(limits):
            raise unflyable_leg(leg2.max_curvature, limits)
        leg1 = self.shortest(start, waypoint, limits)
        p = dict(leg2.params)
        p["waypoint"] = tuple(as_pose3d(waypoint, "waypoint"))
        # the legs PiecewisePath keeps: the non-empty ones (the first if both are empty)
        legs = tuple(q for q in (leg1, leg2) if q._length > 0.0) or (leg1,)
        return AirplaneViaPath(legs, p)

    def lengthen(self, start, goal, length: float, limits: Limits,
                 rtol: float = 1e-9) -> Path:
        a, b = as_pose3d(start, "start"), as_pose3d(goal, "goal")
        target = check_positive("length", length)
        rtol = check_positive("rtol", rtol)
        g = _max_climb(limits.climb_max)
        dz = b.z - a.z
        floor = abs(dz) / math.sin(g)
        if target < floor * (1 - rtol):
            raise NoPathError(f"length {target:.6g} is shorter than |dz|/sin(max_climb) = "
                              f"{floor:.6g}: no path climbs that fast")
        a2, b2 = (a.x, a.y, a.heading), (b.x, b.y, b.heading)
        lh = math.sqrt(max(target * target - dz * dz, 0.0))
        p2d = None
        if lh > 0.0:
            try:
                p2d = dubins.FAMILY.lengthen(a2, b2, lh, Limits(limits.kappa_max,
                                             radius_max=limits.radius_max), rtol=rtol / 4)
            except NoPathError:
                p2d = None
        if p2d is not None:
            r = float(p2d.params.get("radius", limits.r_min))
            p = _assemble(a, b, p2d, r, g, self.words)
        else:
            # The radius cannot reach it (e.g. goal straight ahead): turns at r_min.
            base = _shortest_2d(a2, b2, limits.r_min, self.words)
            if lh < base.length * (1 - rtol):
                raise NoPathError(f"length {target:.6g} is shorter than the shortest "
                                  f"airplane path")
            segs, k, pre, w, rr = _extend(a2, b2, base.params.get("word", ""), limits.r_min,
                                          lh, self.words, "lengthened", dz, g)
            if rr > limits.radius_max * (1 + 1e-12):
                raise NoPathError(f"length {target:.6g} needs turn radius {rr:.6g} > "
                                  f"radius_max {limits.radius_max:.6g}")
            lh = math.fsum(sg[4] for sg in segs)
            climb = math.atan2(dz, lh)
            params = {"word": w, "radius": rr, "turns": k, "pre_turn": pre,
                      "climb_limit": g, "case": "low" if k == 0 and pre is None else
                      ("high" if k else "medium"), "climb": climb, "max_climb": abs(climb),
                      "length_2d": lh}
            p = _make(a, segs, climb, params)
        if abs(p.length - target) > rtol * target:
            raise NoPathError(f"no {self.name} path of length {target:.6g} found "
                              f"(best {p.length:.6g})")
        # The coordinator's paths must be replayable as env actions, i.e. rebuilt by
        # build(word, radius): an inserted turn or extra loops are not, so such a
        # path is refused here (the coordinator then takes a waypoint).
        try:
            again = self.build(a, b, {"word": p.params["word"], "radius": p.params["radius"]},
                               limits)
        except (NoPathError, ValueError):
            again = None
        if again is None or abs(again.length - p.length) > rtol * target:
            raise NoPathError(f"the {self.name} path of length {target:.6g} needs an "
                              f"inserted turn that (word, radius) cannot express")
        return again


FAMILY = AirplaneFamily()
