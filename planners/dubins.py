"""Planar Dubins paths (thesis sec. 2.1): arcs joined by a common tangent, or three arcs.

The six words LSL, LSR, RSL, RSR (CSC) and RLR, LRL (CCC) are computed from the
geometry of the turning-circle centres (thesis eqs. 2.1.13-2.1.23), not from the
normalized ``2 + d^2 - 2`` forms, so that tiny offsets keep their length. CSC
words take distinct start and finish radii (thesis eqs. 2.1.1-2.1.6); CCC words
one radius.

The module has three layers, each checked against the others in the tests:

* scalar word functions (one per word, :data:`_WORD_FN`) used to build paths;
* :func:`shortest_lengths`, a fused vectorized kernel for batches of pose pairs;
* :data:`FAMILY`, the :class:`~unison.planners.base.Family` hook the coordinator
  and the env's action codec use (CSC words at one common radius).

Headings along a path are continuous (not wrapped), so the end heading equals
the goal heading modulo 2 pi.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit
from scipy.optimize import brentq

from .base import (
    TWO_PI,
    Limits,
    NoPathError,
    Path,
    PiecewisePath,
    Pose2D,
    RadiusFamily,
    as_pose2d,
    check_array,
    check_finite,
    check_positive,
    geomspace,
)

__all__ = [
    "WORDS", "CSC_WORDS", "CCC_WORDS", "Line2D", "Arc2D", "DubinsPath", "DubinsViaPath",
    "DubinsFamily", "FAMILY", "path", "shortest", "lengths", "shortest_lengths", "word_lengths",
]

WORDS = ("LSL", "LSR", "RSL", "RSR", "RLR", "LRL")
CSC_WORDS = ("LSL", "LSR", "RSL", "RSR")
CCC_WORDS = ("RLR", "LRL")
_TURN = {"L": 1, "R": -1}
# (first, middle, last) turn of each word as floats, 0 for the straight
_WORD_TURNS = {w: tuple(float(_TURN.get(c, 0)) for c in w) for w in WORDS}
_TURN_TABLE = np.array([_WORD_TURNS[w] for w in WORDS])  # the same, indexed as WORDS

# A centre distance below _SNAP_D * (r0 + r1) leaves the tangent direction to
# rounding noise (goal on the start circle); the line is then taken along the
# start heading, which is what keeps a spurious full loop out (curves.md).
_SNAP_D = 1e-12
# Tangency (D = |k|, CSC) and D = 4 r (CCC) are accepted up to this relative
# slack, so that touching circles do not flip between "exists" and "missing".
_EXIST = 1e-12
# Arc angles within this of 2 pi are rounding noise around 0 (see _arc_angle).
_SNAP_A = 1e-12
_INV_2PI = 1.0 / TWO_PI
_SNAP_TURNS = _SNAP_A * _INV_2PI


# --------------------------------------------------------------------------- primitives


class Line2D(Path):
    """Straight segment of ``length`` from ``start_pose`` along its heading."""

    dim = 2
    kind = "line"

    def __init__(self, start_pose, length: float):
        length = check_finite("length", length)
        if length < 0.0:
            raise ValueError(f"length must be >= 0, got {length!r}")
        self._fill(as_pose2d(start_pose, "start_pose"), length)

    def _fill(self, start_pose: Pose2D, length: float) -> None:
        self.start_pose = start_pose
        self._length = length
        self._c = math.cos(start_pose.heading)
        self._s = math.sin(start_pose.heading)
        self.params = {"length": length}

    @classmethod
    def _trusted(cls, start_pose: Pose2D, length: float) -> Line2D:
        """The segment without input checks, for constructors that computed a
        finite length >= 0 from a validated pose."""
        seg = object.__new__(cls)
        seg._fill(start_pose, length)
        return seg

    @property
    def length(self) -> float:
        return self._length

    def _pose(self, s: np.ndarray) -> np.ndarray:
        p = self.start_pose
        out = np.empty((s.size, 3))
        out[:, 0] = p.x + s * self._c
        out[:, 1] = p.y + s * self._s
        out[:, 2] = p.heading
        return out

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        return np.zeros_like(s)

    def _chain_rows(self) -> list[tuple]:
        """This segment as a row of :func:`~unison.planners.kernels.sample_chain`."""
        p = self.start_pose
        return [(p.x, p.y, p.heading, 0.0, 0.0, self._length)]

    @property
    def max_curvature(self) -> float:
        return 0.0

    def end_pose(self) -> Pose2D:
        """Pose at the end, in closed form."""
        p = self.start_pose
        return Pose2D._trusted(p.x + self._length * self._c, p.y + self._length * self._s,
                               p.heading)


class Arc2D(Path):
    """Circular arc from ``start_pose``: ``radius`` > 0, ``turn`` +1 (left, CCW) or
    -1 (right, CW), swept ``angle`` >= 0 rad; length ``radius * angle``."""

    dim = 2
    kind = "arc"

    def __init__(self, start_pose, radius: float, turn: int, angle: float):
        pose = as_pose2d(start_pose, "start_pose")
        radius = check_positive("radius", radius)
        if turn not in (1, -1):
            raise ValueError(f"turn must be +1 (left) or -1 (right), got {turn!r}")
        angle = check_finite("angle", angle)
        if angle < 0.0:
            raise ValueError(f"angle must be >= 0, got {angle!r}")
        self._fill(pose, radius, int(turn), angle)

    def _fill(self, start_pose: Pose2D, radius: float, turn: int, angle: float) -> None:
        self.start_pose = start_pose
        self.radius = radius
        self.turn = turn
        self.angle = angle
        self._length = radius * angle
        self.params = {"radius": radius, "turn": turn, "angle": angle}

    @classmethod
    def _trusted(cls, start_pose: Pose2D, radius: float, turn: int, angle: float) -> Arc2D:
        """The arc without input checks, for constructors that computed a radius
        > 0, a turn of +-1 and a finite angle >= 0 from validated input."""
        arc = object.__new__(cls)
        arc._fill(start_pose, radius, turn, angle)
        return arc

    @property
    def length(self) -> float:
        return self._length

    @property
    def centre(self) -> np.ndarray:
        """Turning-circle centre (thesis eq. 2.1.1)."""
        p = self.start_pose
        return np.array([p.x - self.turn * self.radius * math.sin(p.heading),
                         p.y + self.turn * self.radius * math.cos(p.heading)])

    def _pose(self, s: np.ndarray) -> np.ndarray:
        p = self.start_pose
        a = s / self.radius
        # Chord form (length 2 r sin(a/2) along the mean heading) instead of
        # centre + radius vector: exact to rounding for tiny a as well.
        mid = p.heading + self.turn * 0.5 * a
        chord = 2.0 * self.radius * np.sin(0.5 * a)
        out = np.empty((s.size, 3))
        out[:, 0] = p.x + chord * np.cos(mid)
        out[:, 1] = p.y + chord * np.sin(mid)
        out[:, 2] = p.heading + self.turn * a
        return out

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        return np.full_like(s, self.turn / self.radius)

    def _chain_rows(self) -> list[tuple]:
        """This arc as a row of :func:`~unison.planners.kernels.sample_chain`."""
        p = self.start_pose
        return [(p.x, p.y, p.heading, self.radius, float(self.turn), self._length)]

    @property
    def max_curvature(self) -> float:
        return 1.0 / self.radius

    def end_pose(self) -> Pose2D:
        """Pose at the end, in closed form (the chord form of :meth:`_pose`)."""
        p = self.start_pose
        mid = p.heading + self.turn * 0.5 * self.angle
        chord = 2.0 * self.radius * math.sin(0.5 * self.angle)
        return Pose2D._trusted(p.x + chord * math.cos(mid), p.y + chord * math.sin(mid),
                               p.heading + self.turn * self.angle)


# --------------------------------------------------------------------------- words


_GoalFrame = namedtuple("_GoalFrame", "x y phi sphi omc")


def _Goal(start: Pose2D, goal: Pose2D) -> _GoalFrame:
    """The goal seen from the start frame (start at the origin, heading 0): a named
    tuple, so that the compiled word functions take it as it is."""
    # a plain tuple crosses from compiled code to Python cheaply, a named one does not
    return _GoalFrame(*_frame_values(start.x, start.y, start.heading,
                                     goal.x, goal.y, goal.heading))


@njit(cache=True)
def _frame_values(sx: float, sy: float, sh: float, gx: float, gy: float, gh: float):
    """The fields of :class:`_GoalFrame` for start ``(sx, sy, sh)`` and goal ``(gx, gy, gh)``."""
    c, s = math.cos(sh), math.sin(sh)
    dx, dy = gx - sx, gy - sy
    phi = gh - sh
    # 1 - cos(phi) in the half-angle form: no cancellation for small phi, so a
    # goal 1e-12 beside the start keeps its offset.
    h = math.sin(0.5 * phi)
    return c * dx + s * dy, c * dy - s * dx, phi, math.sin(phi), 2.0 * (h * h)


@njit(cache=True)
def _frame(sx: float, sy: float, sh: float, gx: float, gy: float, gh: float) -> _GoalFrame:
    x, y, phi, sphi, omc = _frame_values(sx, sy, sh, gx, gy, gh)
    return _GoalFrame(x, y, phi, sphi, omc)


@njit(cache=True, inline="always", error_model="numpy")
def _m2p(a):
    """``a mod 2 pi`` for the batch kernel and :func:`_word_lengths` (scalars or arrays).

    Floor form (``np.mod`` is several times slower). Shifting by the snap before
    the floor maps values within 1e-12 below 2 pi to within 1e-12 below 0, the
    one-sided snapping of :func:`_arc_angle` without a comparison.
    """
    return a - np.floor(a * _INV_2PI + _SNAP_TURNS) * TWO_PI


@njit(cache=True)
def _arc_angle(a: float) -> float:
    """``a`` mod 2 pi in [0, 2 pi), an angle within 1e-12 below 2 pi taken as 0.

    This is :func:`base.mod2pi`'s snapping made one-sided. Angles just below
    2 pi are rounding noise around 0 (goal on the start circle) and would add a
    spurious full loop (curves.md); angles just above 0 are real tiny arcs (a
    goal 1e-12 ahead turns by 5e-13 twice on LSR/RSL) and are kept. The float
    operations are those of the batch kernel's :func:`_m2p`, so that both
    decide a snap at the threshold alike (it is that function).
    """
    return max(_m2p(a), 0.0)


@njit(cache=True)
def _csc(g: _GoalFrame, s0: int, s1: int, r0: float, r1: float):
    """Segments ``(a0, l, a1)`` of a CSC word, or None (thesis eqs. 2.1.13-2.1.23).

    Centres c = p + s r (-sin th, cos th); v = c1 - c0 = l u + k n with u the line
    direction, n its left normal, k = s1 r1 - s0 r0; exists iff |v| >= |k|
    (eq. 2.1.18).
    """
    k = s1 * r1 - s0 * r0
    vx = g.x - s1 * r1 * g.sphi
    wy = g.y - s1 * r1 * g.omc
    vy = wy + k
    d2 = vx * vx + vy * vy
    # D^2 - k^2 with (vy - k)(vy + k) factored: no cancellation when the circles
    # almost touch (a goal 1e-12 ahead keeps LSR/RSL at 1e-12, not 0)
    l2 = vx * vx + wy * (wy + 2.0 * k)
    if l2 < -_EXIST * (r0 + r1) ** 2:
        return None
    ll = math.sqrt(max(l2, 0.0))
    if math.sqrt(d2) <= _SNAP_D * (r0 + r1):
        h = 0.0
    else:
        h = math.atan2(ll * vy - k * vx, ll * vx + k * vy)
    return _arc_angle(s0 * h), ll, _arc_angle(s1 * (g.phi - h))


@njit(cache=True)
def _ccc(g: _GoalFrame, s0: int, r: float):
    """Segments ``(a0, middle angle, a1)`` of a CCC word, or None.

    Both outer circles turn ``s0``; the middle one, tangent to both, sits at 2 r
    from each centre and sweeps 2 pi - 2 asin(D / 4r) (the long middle arc, as
    in OMPL); exists iff D <= 4 r.
    """
    vx = g.x - s0 * r * g.sphi
    vy = g.y - s0 * r * g.omc
    d = math.hypot(vx, vy)
    if d > 4.0 * r * (1.0 + _EXIST):
        return None
    psi = 0.0 if d <= 2.0 * _SNAP_D * r else math.atan2(vy, vx)
    q = math.asin(min(d / (4.0 * r), 1.0))
    a0 = _arc_angle(s0 * psi + math.pi - q)
    a1 = _arc_angle(s0 * (g.phi - psi) - math.pi - q)
    return a0, TWO_PI - 2.0 * q, a1


@njit(cache=True)
def _lsl(g, r0, r1):
    return _csc(g, 1, 1, r0, r1)


@njit(cache=True)
def _lsr(g, r0, r1):
    return _csc(g, 1, -1, r0, r1)


@njit(cache=True)
def _rsl(g, r0, r1):
    return _csc(g, -1, 1, r0, r1)


@njit(cache=True)
def _rsr(g, r0, r1):
    return _csc(g, -1, -1, r0, r1)


@njit(cache=True)
def _rlr(g, r0, r1):
    return _ccc(g, -1, r0)


@njit(cache=True)
def _lrl(g, r0, r1):
    return _ccc(g, 1, r0)


_WORD_FN = {"LSL": _lsl, "LSR": _lsr, "RSL": _rsl, "RSR": _rsr, "RLR": _rlr, "LRL": _lrl}


@njit(cache=True)
def _word(g: _GoalFrame, w: int, r0: float, r1: float):
    """Segments of word ``WORDS[w]``, or None: the table of word functions, indexed."""
    if w == 0:
        return _lsl(g, r0, r1)
    if w == 1:
        return _lsr(g, r0, r1)
    if w == 2:
        return _rsl(g, r0, r1)
    if w == 3:
        return _rsr(g, r0, r1)
    if w == 4:
        return _rlr(g, r0, r1)
    return _lrl(g, r0, r1)


@njit(cache=True)
def _seg_len_nb(w, a0, mid, a1, r):
    """:func:`_seg_length` of word index ``w`` at a common radius ``r``, compiled:
    the same sum in its order (words 0-3 have a straight middle)."""
    return r * a0 + (mid if w < 4 else r * mid) + r * a1


@njit(cache=True)
def _word_len_nb(g, w, r):
    """Length of word index ``w`` at radius ``r`` in the goal frame ``g`` (inf where
    the word does not exist): the scans of the 3D families evaluate thousands."""
    segs = _word(g, w, r, r)
    if segs is None:
        return math.inf
    a0, mid, a1 = segs
    return _seg_len_nb(w, a0, mid, a1, r)


_WORD_INDICES: dict[tuple, np.ndarray] = {}


def _word_indices(words: tuple[str, ...]) -> np.ndarray:
    """Indices in :data:`WORDS` of validated ``words`` (what the compiled searches
    take), cached per tuple."""
    got = _WORD_INDICES.get(words)
    if got is None:
        got = _WORD_INDICES[words] = np.array([WORDS.index(w) for w in words],
                                              dtype=np.int64)
    return got


@njit(cache=True)
def _best_word(g: _GoalFrame, r: float, n_words: int):
    """The shortest of the first ``n_words`` of :data:`WORDS` at radius ``r``:
    ``(index, segments)``, index -1 when none exists. The loop of
    :func:`_shortest_of`, compiled: one call instead of one per word."""
    best, best_len = -1, math.inf
    segs_best = (0.0, 0.0, 0.0)
    for w in range(n_words):
        segs = _word(g, w, r, r)
        if segs is not None:
            a0, mid, a1 = segs
            length = _seg_len_nb(w, a0, mid, a1, r)
            if length < best_len:
                best, best_len, segs_best = w, length, (a0, mid, a1)
    return best, segs_best


@njit(cache=True)
def _via_chain(sx, sy, sh, wx, wy, wh, gx, gy, gh, r_first, n_words, w2, r2):
    """A path through a waypoint in one call: the shortest of the first ``n_words``
    words at ``r_first`` to the waypoint, then word ``w2`` at ``r2``. Returns ``(first
    word index or -1, its segments, second exists, its segments, chain table, its
    cumulative arc lengths, leg lengths, kappa_max)``, the scalars packed in one
    array (see the return); the table holds the non-empty
    segments of the non-empty legs (the first if all are empty), as the generic
    two-part path of the two :class:`DubinsPath` legs would."""
    first, segs1 = _best_word(_frame(sx, sy, sh, wx, wy, wh), r_first, n_words)
    segs2 = _word(_frame(wx, wy, wh, gx, gy, gh), w2, r2, r2)
    ok = segs2 is not None
    if not ok:
        segs2 = (0.0, 0.0, 0.0)
    t1, t2 = _TURN_TABLE[max(first, 0)], _TURN_TABLE[w2]
    a0, m0, e0 = segs1
    b0, m1, e1 = segs2
    tab1, cum1, _, info1 = _leg_chain(sx, sy, sh, t1[0], t1[1], t1[2], a0, m0, e0,
                                      r_first, r_first)
    tab2, cum2, _, info2 = _leg_chain(wx, wy, wh, t2[0], t2[1], t2[2], b0, m1, e1, r2, r2)
    len1, len2 = info1[0], info2[0]
    # the legs a PiecewisePath keeps: the non-empty ones (the first if both are empty)
    use2 = len2 > 0.0
    use1 = len1 > 0.0 or not use2
    if use1 and use2:
        table = np.concatenate((tab1, tab2))
        # one running sum over all rows, as PiecewisePath._chain_table adds them
        cum = np.empty(table.shape[0] + 1)
        cum[0] = 0.0
        for n in range(table.shape[0]):
            cum[n + 1] = cum[n] + table[n, 5]
        kmax = max(info1[1], info2[1])
    elif use1:
        table, cum, kmax = tab1, cum1, info1[1]
    else:
        table, cum, kmax = tab2, cum2, info2[1]
    # the scalars in one array: boxing it costs less than a nest of tuples
    info = np.array([float(first), 1.0 if ok else 0.0, a0, m0, e0, b0, m1, e1, len1, len2,
                     1.0 if use1 else 0.0, 1.0 if use2 else 0.0, kmax,
                     info2[2], info2[3], info2[4]])
    return table, cum, info


def _seg_length(word: str, segs, r0: float, r1: float) -> float:
    a0, mid, a1 = segs
    mid_len = mid if word[1] == "S" else r0 * mid
    return r0 * a0 + mid_len + r1 * a1


# --------------------------------------------------------------------------- paths


class DubinsPath(PiecewisePath):
    """A Dubins word as arc, line/arc, arc (kind ``"dubins"``).

    ``params``: ``word``, ``radii`` (start, finish), ``radius`` (the common radius,
    None when they differ) and ``segments`` (the three segment lengths).

    The path is built as the table of its segments (start pose, radius, turn,
    length), evaluated by the compiled chain sampler; the :class:`Arc2D` /
    :class:`Line2D` objects of ``parts`` are made only when asked for. As a leg of
    a path through a waypoint it is its own leaf, so the whole path stays one
    table.
    """

    def __init__(self, start: Pose2D, word: str, segs, r0: float, r1: float):
        self.dim, self.kind, self.word = 2, "dubins", word
        table, cum, angles, info = _leg_chain(start.x, start.y, start.heading,
                                              *_WORD_TURNS[word], *segs, r0, r1)
        self._length, self._kmax, l0, l1, l2 = info.tolist()
        self.params = {"word": word, "radii": (r0, r1), "radius": r0 if r0 == r1 else None,
                       "segments": (l0, l1, l2)}
        self._chain, self._angles = (table, cum), angles

    @property
    def _leaves(self) -> tuple:
        # a property, not an attribute: (self,) stored would make every path a
        # reference cycle, garbage that only the cycle collector frees (the env
        # drops one path per replan)
        return (self,)

    def _chain_rows(self) -> list:
        return self._chain[0].tolist()

    @property
    def _cum(self) -> np.ndarray:
        """Arc lengths at which the segments start, and the total."""
        return self._chain[1]

    @property
    def parts(self) -> tuple[Path, ...]:
        """The non-empty segments as :class:`Arc2D` / :class:`Line2D` objects."""
        d = self.__dict__
        if "_parts" not in d:
            out = []
            for (x, y, h, r, turn, length), angle in zip(self._chain[0].tolist(),
                                                          self._angles.tolist()):
                pose = Pose2D._trusted(x, y, h)
                out.append(Line2D._trusted(pose, length) if r == 0.0
                           else Arc2D._trusted(pose, r, int(turn), float(angle)))
            d["_parts"] = tuple(out)
        return d["_parts"]

    @property
    def max_curvature(self) -> float:
        return self._kmax


class DubinsViaPath(PiecewisePath):
    """``start -> waypoint -> goal`` as two Dubins legs (what
    :meth:`DubinsFamily.build_via` returns): ``parts`` are the two
    :class:`DubinsPath` legs (made when first read), ``params`` the second leg's
    plus ``waypoint``. Its chain table comes from the compiled construction; it is
    the one the generic two-part path of those legs would sample."""

    def __init__(self, start: Pose2D, waypoint: Pose2D, legs: tuple, built: tuple):
        # legs: ((word, segments, radius) of each leg); built: what _via_chain gives
        table, cum, lengths, used, kmax, lengths2 = built
        self.dim, self.kind = 2, "dubins"
        w2, _, r2 = legs[1]
        self.params = {"word": w2, "radii": (r2, r2), "radius": r2, "segments": lengths2,
                       "waypoint": (waypoint.x, waypoint.y, waypoint.heading)}
        if used[0] and used[1]:
            self._kept = ((start, legs[0], lengths[0]), (waypoint, legs[1], lengths[1]))
            self._length = 0.0 + lengths[0] + lengths[1]  # PiecewisePath's sum
        elif used[0]:
            self._kept = ((start, legs[0], lengths[0]),)
            self._length = 0.0 + lengths[0]
        else:
            self._kept = ((waypoint, legs[1], lengths[1]),)
            self._length = 0.0 + lengths[1]
        self._kmax = kmax
        self._chain = (table, cum)

    @property
    def _leaves(self) -> tuple:
        return (self,)  # as DubinsPath._leaves: no reference cycle

    def _chain_rows(self) -> list:
        return self._chain[0].tolist()

    @property
    def parts(self) -> tuple[Path, ...]:
        """The non-empty legs as :class:`DubinsPath` objects."""
        d = self.__dict__
        if "_parts" not in d:
            d["_parts"] = tuple(DubinsPath(pose, word, segs, r, r)
                                for pose, (word, segs, r), _ in self._kept)
        return d["_parts"]

    @property
    def _cum(self) -> np.ndarray:
        """Arc lengths at which the legs start, and the total."""
        cum = [0.0]
        for *_, length in self._kept:
            cum.append(cum[-1] + length)
        return np.array(cum)

    @property
    def max_curvature(self) -> float:
        return self._kmax


@njit(cache=True)
def _word_rows(x, y, h, s0, s_mid, s1, a0, mid, a1, r0, r1):
    """The three segments of a word from pose ``(x, y, h)``, one row each ``(x0, y0,
    heading0, radius (0: line), turn, length)``; end poses in closed form, the
    formulas of :meth:`Arc2D.end_pose` (chord form) and :meth:`Line2D.end_pose`."""
    rows = np.empty((3, 6))
    rows[0, 0], rows[0, 1], rows[0, 2] = x, y, h
    rows[0, 3], rows[0, 4], rows[0, 5] = r0, s0, r0 * a0
    m = h + s0 * 0.5 * a0
    c = 2.0 * r0 * math.sin(0.5 * a0)
    x, y, h = x + c * math.cos(m), y + c * math.sin(m), h + s0 * a0
    rows[1, 0], rows[1, 1], rows[1, 2] = x, y, h
    if s_mid == 0.0:
        rows[1, 3], rows[1, 4], rows[1, 5] = 0.0, 0.0, mid
        x, y = x + mid * math.cos(h), y + mid * math.sin(h)
    else:
        rows[1, 3], rows[1, 4], rows[1, 5] = r0, s_mid, r0 * mid
        m = h + s_mid * 0.5 * mid
        c = 2.0 * r0 * math.sin(0.5 * mid)
        x, y, h = x + c * math.cos(m), y + c * math.sin(m), h + s_mid * mid
    rows[2, 0], rows[2, 1], rows[2, 2] = x, y, h
    rows[2, 3], rows[2, 4], rows[2, 5] = r1, s1, r1 * a1
    return rows


@njit(cache=True)
def _leg_chain(x, y, h, s0, s_mid, s1, a0, mid, a1, r0, r1):
    """One word from pose ``(x, y, h)`` as a chain: ``(table, cum, angles, info)``
    with the rows and swept angles of its non-empty segments only (the first if all
    are empty: what :class:`PiecewisePath` keeps of its parts), their cumulative arc
    lengths, and ``info = (length, kappa_max, three segment lengths)``."""
    rows = _word_rows(x, y, h, s0, s_mid, s1, a0, mid, a1, r0, r1)
    segs = (a0, mid, a1)
    keep = [q for q in range(3) if rows[q, 5] > 0.0]
    if len(keep) == 0:
        keep = [0]
    table = np.empty((len(keep), 6))
    angles = np.empty(len(keep))
    cum = np.empty(len(keep) + 1)
    cum[0] = 0.0
    kmax = 0.0
    for n in range(len(keep)):
        q = keep[n]
        table[n] = rows[q]
        angles[n] = segs[q]
        cum[n + 1] = cum[n] + rows[q, 5]
        if rows[q, 3] > 0.0 and 1.0 / rows[q, 3] > kmax:
            kmax = 1.0 / rows[q, 3]
    return table, cum, angles, np.array([cum[-1], kmax, rows[0, 5], rows[1, 5], rows[2, 5]])


@njit(cache=True)
def _csc_lengths_nb(g, s0: int, s1: int, x, y, h, t0, t_mid, t1, radii, kappa_max):
    """Per radius of ``radii``, the length of the CSC word of turns ``(s0, s1)``
    (``_WORD_TURNS`` ``(t0, t_mid, t1)``) from pose ``(x, y, h)`` at that common
    radius, as :class:`DubinsPath` has it, when it exists and is flyable under
    ``kappa_max`` (Path.is_flyable in the plane); NaN otherwise. The same compiled
    calls as :func:`path`, in one loop."""
    out = np.empty(radii.size)
    for n in range(radii.size):
        r = radii[n]
        segs = _csc(g, s0, s1, r, r)
        if segs is None:
            out[n] = np.nan
            continue
        a0, mid, a1 = (0.0, 0.0, 0.0) if segs is None else segs
        info = _leg_chain(x, y, h, t0, t_mid, t1, a0, mid, a1, r, r)[3]
        out[n] = np.nan if info[1] > kappa_max * (1 + 1e-9) + 1e-9 else info[0]
    return out


def _check_word(word) -> str:
    if word not in WORDS:
        raise ValueError(f"word must be one of {WORDS}, got {word!r}")
    return word


def _radii(word: str, radius, radii) -> tuple[float, float]:
    if (radius is None) == (radii is None):
        raise ValueError("give exactly one of radius (common) or radii (start, finish)")
    if radius is not None:
        r = check_positive("radius", radius)
        return r, r
    try:
        r0, r1 = radii
    except (TypeError, ValueError):
        raise ValueError(f"radii must be a pair (r_start, r_finish), got {radii!r}") from None
    r0, r1 = check_positive("radii[0]", r0), check_positive("radii[1]", r1)
    if word in CCC_WORDS and r0 != r1:
        raise ValueError(f"radii of a CCC word ({word}) must be equal, got {radii!r}")
    return r0, r1


def path(start, goal, word: str, radius: float | None = None,
         radii: tuple[float, float] | None = None) -> DubinsPath:
    """The Dubins path of ``word`` from ``start`` to ``goal``.

    Give ``radius`` (both arcs) or ``radii = (r_start, r_finish)`` (CSC words
    only may differ). Raises :class:`NoPathError` when the word does not exist
    for those radii (thesis eq. 2.1.5 / 2.1.18), ``ValueError`` for bad input.
    """
    s, g = as_pose2d(start, "start"), as_pose2d(goal, "goal")
    word = _check_word(word)
    r0, r1 = _radii(word, radius, radii)
    segs = _WORD_FN[word](_Goal(s, g), r0, r1)
    if segs is None:
        raise _missing(word, r0, r1)
    return DubinsPath(s, word, segs, r0, r1)


def _missing(word: str, r0: float, r1: float) -> NoPathError:
    why = ("the turning circles are nested or overlapping" if word in CSC_WORDS
           else "the turning circles are more than 4 radii apart")
    return NoPathError(f"Dubins word {word} does not exist for radii ({r0:.6g}, {r1:.6g}):"
                       f" {why}")


def lengths(start, goal, radius: float) -> dict[str, float]:
    """Length of every word at a common ``radius`` (``inf`` where it does not exist)."""
    s, g = as_pose2d(start, "start"), as_pose2d(goal, "goal")
    r = check_positive("radius", radius)
    gg = _Goal(s, g)
    out = {}
    for w in WORDS:
        segs = _WORD_FN[w](gg, r, r)
        out[w] = math.inf if segs is None else _seg_length(w, segs, r, r)
    return out


def _shortest_of(start, goal, radius, words) -> DubinsPath:
    s, g = as_pose2d(start, "start"), as_pose2d(goal, "goal")
    r = check_positive("radius", radius)
    gg = _Goal(s, g)
    if words == WORDS[: len(words)]:  # the compiled loop covers prefixes of WORDS
        w, segs = _best_word(gg, r, len(words))
        if w >= 0:
            return DubinsPath(s, WORDS[w], segs, r, r)
    else:
        best, best_len = None, math.inf
        for w in words:
            segs = _WORD_FN[w](gg, r, r)
            if segs is not None:
                L = _seg_length(w, segs, r, r)
                if L < best_len:
                    best, best_len = (w, segs), L
        if best is not None:
            return DubinsPath(s, best[0], best[1], r, r)
    raise _no_word(words)


def _no_word(words) -> NoPathError:
    # cannot happen for LSL/RSR at equal radii, kept as a guard
    return NoPathError(f"no Dubins word among {words} exists")


def shortest(start, goal, radius: float) -> DubinsPath:
    """The shortest Dubins path over all six words at turn ``radius``."""
    return _shortest_of(start, goal, radius, WORDS)


# --------------------------------------------------------------------------- batch


# The batch kernel's transcendentals as polynomials in plain arithmetic: a call to
# libm's atan2 or sin keeps LLVM from vectorizing the loop, and numba's vector
# versions need SVML, which pip's llvmlite lacks (numpy's own vector tan and
# arctan2 exist for AVX-512 only, so an AVX2 CPU ran them one element at a time).
# Coefficients are Cephes' atan and fdlibm's sin/cos kernels (errors of about an
# ulp, as between two libms).
_ATAN_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1,
           -7.500855792314704667340e1, -1.228866684490136173410e2,
           -6.485021904942025371773e1)
_ATAN_Q = (2.485846490142306297962e1, 1.650270098316988542046e2,
           4.328810604912902668951e2, 4.853903996359136964868e2,
           1.945506571482613964425e2)
_PIO2_1 = 1.57079632673412561417e+00   # pi/2 in three parts: k * part is exact for
_PIO2_2 = 6.07710050630396597660e-11   # |k| < 2^20, so the reduction below is exact
_PIO2_3 = 2.02226624879595063154e-21   # to rounding for |a| < _SINCOS_MAX
_SINCOS_MAX = 1e5


@njit(cache=True, inline="always", error_model="numpy")
def _atan2_poly(y, x):
    """``atan2(y, x)`` without a branch; ``(0, 0)`` gives 0 (signed as ``y``)."""
    ax, ay = abs(x), abs(y)
    hi = max(ax, ay)
    lo = min(ax, ay)
    # t = lo / hi; Cephes' split atan(t) = pi/4 + atan((t - 1) / (t + 1)) above 0.66,
    # there as (lo - hi) / (lo + hi): one division where AVX2's are slow
    big = lo > 0.66 * hi
    num = lo - hi if big else lo
    den = lo + hi if big else hi
    u = num / den if hi > 0.0 else 0.0
    z = u * u
    p = (((_ATAN_P[0] * z + _ATAN_P[1]) * z + _ATAN_P[2]) * z + _ATAN_P[3]) * z + _ATAN_P[4]
    q = ((((z + _ATAN_Q[0]) * z + _ATAN_Q[1]) * z + _ATAN_Q[2]) * z + _ATAN_Q[3]) * z \
        + _ATAN_Q[4]
    a = u + u * (z * p / q)
    if big:
        a += 0.25 * math.pi + 3.061616997868383e-17
    if ay > ax:
        a = (0.5 * math.pi + 6.123233995736766e-17) - a
    if x < 0.0:
        a = (math.pi + 1.2246467991473532e-16) - a
    return math.copysign(a, y)


@njit(cache=True, inline="always", error_model="numpy")
def _sincos_poly(a):
    """``(sin a, cos a)`` for ``|a| < _SINCOS_MAX`` (the caller redoes larger angles)."""
    k = np.floor(a * (2.0 / math.pi) + 0.5)
    r = ((a - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = r + r * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03 + z * (
        -1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (
            -2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (4.16666666666666019037e-02 + z * (
        -1.38888888888741095749e-03 + z * (2.48015872894767294178e-05 + z * (
            -2.75573143513906633035e-07 + z * (2.08757232129817482790e-09 + z * (
                -1.13596475577881948265e-11)))))))
    m = k - 4.0 * np.floor(0.25 * k)  # the quadrant, 0 .. 3, as a float
    if m == 1.0 or m == 3.0:
        s, c = c, s
    if m >= 2.0:
        s = -s
    if m == 1.0 or m == 2.0:
        c = -c
    return s, c


@njit(cache=True, inline="always", error_model="numpy")
def _batch_row(dx, dy, s0, c0, sh, ch, phi, r):
    """Shortest Dubins length from the row's offset ``(dx, dy)``, the start heading's
    sine and cosine, the half heading change's and the change ``phi`` itself.

    The formulas of :func:`_csc` and :func:`_ccc` at r0 = r1 = 1 after dividing
    positions by r; 1 - cos(phi) as 2 sin^2(phi/2), exact for small phi. Every word
    is evaluated on every row (CCC words too, then masked): no branch splits the
    vectorized loop.
    """
    x = (c0 * dx + s0 * dy) / r
    y = (c0 * dy - s0 * dx) / r
    sp = 2.0 * sh * ch
    omc = 2.0 * sh * sh
    snap_d = 2.0 * _SNAP_D
    nonexist = -4.0 * _EXIST
    # LSL: v = c1L - c0L, k = 0
    vx = x - sp
    vy = y - omc
    d_l = math.sqrt(vx * vx + vy * vy)
    psi_l = _atan2_poly(vy, vx) if d_l > snap_d else 0.0
    best = _m2p(psi_l) + _m2p(phi - psi_l) + d_l
    # RSL: v = c1L - c0R, k = +2
    l2 = vx * vx + vy * (vy + 4.0)  # D^2 - k^2 factored, as in _csc
    wy = vy + 2.0
    ll = math.sqrt(max(l2, 0.0))
    h = _atan2_poly(ll * wy - 2.0 * vx, ll * vx + 2.0 * wy)
    L = _m2p(-h) + _m2p(phi - h) + ll
    if l2 >= nonexist:
        best = min(best, L)
    # RSR: v = c1R - c0R, k = 0
    vx = x + sp
    vy = y + omc
    d_r = math.sqrt(vx * vx + vy * vy)
    psi_r = _atan2_poly(vy, vx) if d_r > snap_d else 0.0
    best = min(best, _m2p(-psi_r) + _m2p(psi_r - phi) + d_r)
    # LSR: v = c1R - c0L, k = -2
    l2 = vx * vx + vy * (vy - 4.0)
    wy = vy - 2.0
    ll = math.sqrt(max(l2, 0.0))
    h = _atan2_poly(ll * wy + 2.0 * vx, ll * vx - 2.0 * wy)
    L = _m2p(h) + _m2p(h - phi) + ll
    if l2 >= nonexist:
        best = min(best, L)
    # LRL (outer circles left) and RLR (right), where the centres are within 4 r:
    # q = asin(u) as atan2(u, sqrt((1 - u)(1 + u))), whose 1 - u is exact near 1
    ccc_max = 4.0 * (1.0 + _EXIST)
    u = min(0.25 * d_l, 1.0)
    q = _atan2_poly(u, math.sqrt((1.0 - u) * (1.0 + u)))
    L = _m2p(psi_l + (math.pi - q)) + _m2p(phi - psi_l - (math.pi + q)) + (TWO_PI - 2.0 * q)
    if d_l <= ccc_max:
        best = min(best, L)
    u = min(0.25 * d_r, 1.0)
    q = _atan2_poly(u, math.sqrt((1.0 - u) * (1.0 + u)))
    L = _m2p(-psi_r + (math.pi - q)) + _m2p(-phi + psi_r - (math.pi + q)) \
        + (TWO_PI - 2.0 * q)
    if d_r <= ccc_max:
        best = min(best, L)
    # the snapped angles may be -1e-12: lengths stay >= 0
    return max(best, 0.0) * r


_BLOCK = 512  # rows copied into columns at a time: the columns stay in L1


# error_model="numpy": no ZeroDivisionError test per division, a branch that kept the
# loop from vectorizing (a zero divisor is excluded by the formulas, or selected away)
@njit(cache=True, error_model="numpy")
def _batch_kernel(S, G, R, out):
    """:func:`_batch_row` for each row of ``S``, ``G`` (n, 3) into ``out``; ``R`` holds
    one radius per row, or one for all.

    Each block of rows is first copied into contiguous columns: read with a stride
    of 3 inside the vectorized loop, the rows made LLVM gather every operand, which
    cost more than the arithmetic. The polynomial sine and cosine serve headings
    below ``_SINCOS_MAX``; the rare rows beyond are redone with libm in a scalar
    loop, so that the main one stays vectorizable."""
    n = S.shape[0]
    one = R.shape[0] == 1
    col = np.empty((5, _BLOCK))
    far = 0
    for b0 in range(0, n, _BLOCK):
        m = min(_BLOCK, n - b0)
        for q in range(m):
            i = b0 + q
            col[0, q] = G[i, 0] - S[i, 0]
            col[1, q] = G[i, 1] - S[i, 1]
            col[2, q] = S[i, 2]
            col[3, q] = G[i, 2] - S[i, 2]
            col[4, q] = R[0] if one else R[i]
        dx, dy, th, ph, rr = col[0], col[1], col[2], col[3], col[4]
        for q in range(m):
            s0, c0 = _sincos_poly(th[q])
            sh, ch = _sincos_poly(0.5 * ph[q])
            out[b0 + q] = _batch_row(dx[q], dy[q], s0, c0, sh, ch, ph[q], rr[q])
            far += max(abs(th[q]), abs(0.5 * ph[q])) >= _SINCOS_MAX
    if far:
        for i in range(n):
            th0 = S[i, 2]
            phi = G[i, 2] - th0
            if max(abs(th0), abs(0.5 * phi)) >= _SINCOS_MAX:
                out[i] = _batch_row(G[i, 0] - S[i, 0], G[i, 1] - S[i, 1], math.sin(th0),
                                    math.cos(th0), math.sin(0.5 * phi), math.cos(0.5 * phi),
                                    phi, R[0] if one else R[i])


def shortest_lengths(starts, goals, radius) -> np.ndarray:
    """Shortest Dubins length (all six words) for each row of ``starts``, ``goals``.

    ``starts`` and ``goals`` are (n, 3) arrays of ``(x, y, heading)``; ``radius``
    a scalar or an (n,) array. One compiled, vectorized loop;
    agrees with :func:`shortest` to rounding.
    """
    S = check_array("starts", starts, (3,))
    G = check_array("goals", goals, (3,))
    if S.ndim != 2 or G.ndim != 2 or S.shape != G.shape:
        raise ValueError(f"starts and goals must both have shape (n, 3), got {S.shape} "
                         f"and {G.shape}")
    n = S.shape[0]
    R = check_array("radius", radius)
    if R.ndim == 0:
        if R <= 0.0:
            raise ValueError(f"radius must be > 0, got {radius!r}")
    elif R.shape == (n,):
        if np.any(R <= 0.0):
            raise ValueError("radius must be > 0 everywhere")
    else:
        raise ValueError(f"radius must be a scalar or shape ({n},), got {R.shape}")
    out = np.empty(n)
    _batch_kernel(np.ascontiguousarray(S), np.ascontiguousarray(G),
                  np.ascontiguousarray(R.reshape(-1)), out)
    return out


def word_lengths(start, goal, word: str, radii) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Length of one CSC ``word`` for each common radius in ``radii`` (m,).

    Returns ``(length, a0, a1)``: lengths (``inf`` where the word does not exist)
    and the two arc angles, which let callers see where an arc wraps through
    2 pi (the jumps of L(r)). Vectorized form of :func:`_csc`.
    """
    s, g = as_pose2d(start, "start"), as_pose2d(goal, "goal")
    if word not in CSC_WORDS:
        raise ValueError(f"word must be one of {CSC_WORDS}, got {word!r}")
    r = check_array("radii", radii)
    if r.ndim != 1 or np.any(r <= 0.0):
        raise ValueError("radii must be a 1-D array of radii > 0")
    return _word_lengths(_Goal(s, g), word, r)


def _word_lengths(gg: _GoalFrame, word: str, r: np.ndarray):
    return _word_lengths_nb(gg, _TURN[word[0]], _TURN[word[2]],
                            np.ascontiguousarray(r, dtype=float))


@njit(cache=True)
def _word_lengths_nb(g: _GoalFrame, s0: int, s1: int, r: np.ndarray):
    """:func:`_csc` at one common radius for every ``r``: ``(L, a0, a1)``, L inf
    (and the angles 0) where the word does not exist."""
    n = r.size
    L, a0, a1 = np.full(n, np.inf), np.zeros(n), np.zeros(n)
    for i in range(n):
        segs = _csc(g, s0, s1, r[i], r[i])
        if segs is not None:
            a0[i], ll, a1[i] = segs
            L[i] = r[i] * (a0[i] + a1[i]) + ll
    return L, a0, a1


def _breaks(gg: _GoalFrame, word: str, lo: float, hi: float) -> np.ndarray:
    """Radii in (lo, hi) that split L(r) of a CSC word into continuous pieces
    (:func:`_breaks_nb`)."""
    return _breaks_nb(gg, _TURN[word[0]], _TURN[word[2]], lo, hi)


@njit(cache=True)
def _breaks_nb(g: _GoalFrame, s0: int, s1: int, lo: float, hi: float):
    """Radii in (lo, hi) that split L(r) of a CSC word into continuous pieces.

    Besides the tangency radii (:func:`_existence_bounds`), L jumps by 2 pi r
    where an arc wraps through 2 pi, i.e. where the line direction h passes the
    start heading (a0) or the goal heading (a1), and may jump where the centres
    coincide (h undefined; the closest approach of the centres is added too).
    With one radius the centre vector is v = P + r Q and k = K r, so h = u
    holds where v . n(u) = k: linear in r. Those radii enter as pairs
    r (1 -+ 1e-9), so that the jump, and the angles within the 1e-12 snap of
    2 pi next to it, fall in a sliver left out.
    """
    px, py = g.x, g.y
    qx, qy = -s1 * g.sphi, -s1 * g.omc + (s1 - s0)
    K = float(s1 - s0)
    out = np.empty(9)
    m = 0
    for u in (0.0, g.phi):
        nx, ny = -math.sin(u), math.cos(u)
        den = K - (qx * nx + qy * ny)
        if abs(den) > 1e-15:
            r = (px * nx + py * ny) / den
            if (px + r * qx) * ny - (py + r * qy) * nx >= 0.0:  # v . u >= 0: on the line
                out[m], out[m + 1] = r * (1.0 - 1e-9), r * (1.0 + 1e-9)
                m += 2
    qq = qx * qx + qy * qy
    if K == 0.0 and qq > 0.0:
        # closest approach of the centres: h turns fast (by pi if they meet)
        r = -(px * qx + py * qy) / qq
        out[m] = r
        m += 1
        if math.hypot(px + r * qx, py + r * qy) <= 1e-9 * max(1.0, abs(r)):
            out[m], out[m + 1] = r * (1.0 - 1e-9), r * (1.0 + 1e-9)
            m += 2
    m = _existence_bounds_nb(g, s0, s1, lo, hi, out, m)
    got = out[:m]
    return got[(got > lo) & (got < hi)]


def _existence_bounds(gg: _GoalFrame, word: str, lo: float, hi: float) -> np.ndarray:
    """Common radii in [lo, hi] where a CSC word starts or stops existing
    (:func:`_existence_bounds_nb`)."""
    out = np.empty(2)
    m = _existence_bounds_nb(gg, _TURN[word[0]], _TURN[word[2]], lo, hi, out, 0)
    return out[:m]


@njit(cache=True)
def _existence_bounds_nb(g: _GoalFrame, s0: int, s1: int, lo: float, hi: float,
                         out: np.ndarray, m: int) -> int:
    """Writes into ``out[m:]`` the common radii in (lo, hi) where a CSC word starts
    or stops existing; returns the new count.

    With one radius r, D^2 - k^2 = A r^2 + B r + C is a quadratic in r (the
    centres move linearly with r): its real roots are the tangency radii of
    thesis eq. 2.1.5.
    """
    e = -s1 * g.omc
    f = e + 2.0 * (s1 - s0)
    A = g.sphi ** 2 + e * f
    B = -2.0 * s1 * g.x * g.sphi + (e + f) * g.y
    C = g.x ** 2 + g.y ** 2
    roots = np.empty(2)
    nr = 0
    if abs(A) <= 1e-14 * (abs(B) + abs(C)):
        if B != 0.0:
            roots[0] = -C / B
            nr = 1
    else:
        disc = B * B - 4.0 * A * C
        if disc >= 0.0:
            q = -0.5 * (B + math.copysign(math.sqrt(disc), B))
            roots[0] = q / A
            nr = 1
            if q != 0.0:
                roots[1] = C / q
                nr = 2
    for j in range(nr):
        if lo < roots[j] < hi:
            out[m] = roots[j]
            m += 1
    return m


@njit(cache=True)
def _scan_word(g: _GoalFrame, s0: int, s1: int, grid: np.ndarray, lo: float, hi: float,
               target: float, rtol: float):
    """Intervals ``(a, b)`` of common radius over which one word exists, L(r) is
    continuous and L - target changes sign, over ``grid`` and the word's
    :func:`_breaks_nb`; then ``(r, r)`` where a radius already has the length
    to ``rtol`` (the target is often L(r_min) itself). Each in increasing radius.

    With the breaks among the radii the word exists throughout an interval whose
    ends it exists at, and no arc wraps inside; the test that no arc angle moves
    by more than pi across an interval is kept as a guard: such an interval is
    dropped, never solved across a jump.
    """
    radii = np.unique(np.concatenate((grid, _breaks_nb(g, s0, s1, lo, hi))))
    L, a0, a1 = _word_lengths_nb(g, s0, s1, radii)
    n = radii.size
    a, b = np.empty(2 * n), np.empty(2 * n)
    m = 0
    for i in range(n - 1):
        if not (np.isfinite(L[i]) and np.isfinite(L[i + 1])):
            continue
        if abs(a0[i + 1] - a0[i]) >= math.pi or abs(a1[i + 1] - a1[i]) >= math.pi:
            continue  # an arc wrapped: never solved across a jump
        if (L[i] - target) * (L[i + 1] - target) <= 0.0:
            a[m], b[m] = radii[i], radii[i + 1]
            m += 1
    for i in range(n):
        if np.isfinite(L[i]) and abs(L[i] - target) <= 0.5 * rtol * target:
            a[m], b[m] = radii[i], radii[i]
            m += 1
    return a[:m], b[:m]


# --------------------------------------------------------------------------- family


class DubinsFamily(RadiusFamily):
    """CSC Dubins paths at one common turn radius, as the coordinator and the env's
    actions see them: ``word`` = start turn x finish turn, ``radius`` in
    ``[r_min, radius_max]``."""

    name = "dubins"
    dim = 2
    words = CSC_WORDS
    grid_points = 129   # radii scanned per word by lengthen (log-spaced)

    def build(self, start, goal, params: dict, limits: Limits) -> DubinsPath:
        """The CSC path ``params['word']`` at ``params['radius']`` (default r_min)."""
        word, r = self.word_and_radius(params, limits)
        return path(start, goal, word, radius=r)

    def _scan_length(self, start, goal, params: dict, limits: Limits) -> float:
        """:meth:`build`'s length (NaN where it raises or the path is not flyable),
        by the same numbers without the path object."""
        if type(self).build is not DubinsFamily.build:
            return super()._scan_length(start, goal, params, limits)
        try:
            word, r = self.word_and_radius(params, limits)
            s, g = as_pose2d(start, "start"), as_pose2d(goal, "goal")
        except ValueError:
            return math.nan
        segs = _WORD_FN[word](_Goal(s, g), r, r)
        if segs is None:
            return math.nan
        info = _leg_chain(s.x, s.y, s.heading, *_WORD_TURNS[word], *segs, r, r)[3]
        length, kmax = info.tolist()[:2]
        return length if limits.admits(kmax) else math.nan

    def _scan_lengths(self, start, goal, params_list, limits: Limits) -> list[float]:
        """:meth:`_scan_length` of each of ``params_list``: a scan of one CSC word
        (radii valid as given) in one compiled call."""
        if type(self).build is not DubinsFamily.build or not params_list:
            return super()._scan_lengths(start, goal, params_list, limits)
        word = params_list[0].get("word") if type(params_list[0]) is dict else None
        radii = []
        for params in params_list:
            if type(params) is not dict or params.get("word") != word:
                return super()._scan_lengths(start, goal, params_list, limits)
            try:
                w, r = self.word_and_radius(params, limits)
            except ValueError:
                return super()._scan_lengths(start, goal, params_list, limits)
            radii.append(r)
        if word not in CSC_WORDS:
            return super()._scan_lengths(start, goal, params_list, limits)
        try:
            s, g = as_pose2d(start, "start"), as_pose2d(goal, "goal")
        except ValueError:
            return [math.nan] * len(params_list)
        s0, s1 = (1 if word[0] == "L" else -1), (1 if word[2] == "L" else -1)
        return _csc_lengths_nb(_Goal(s, g), s0, s1, s.x, s.y, s.heading, *_WORD_TURNS[word],
                               np.array(radii, dtype=float), limits.kappa_max).tolist()

    def shortest(self, start, goal, limits: Limits) -> DubinsPath:
        """The shortest CSC path at r_min."""
        return _shortest_of(start, goal, limits.r_min, self.words)

    def build_via(self, start, waypoint, goal, params: dict, limits: Limits,
                  flyable_only: bool = False) -> DubinsViaPath:
        """:meth:`Family.build_via`, both legs' words in one compiled call (the env's
        replans through a waypoint); every leg at a radius >= r_min is flyable."""
        s, w = as_pose2d(start, "start"), as_pose2d(waypoint, "waypoint")
        g = as_pose2d(goal, "goal")
        word, r = self.word_and_radius(params, limits)
        r0 = limits.r_min
        table, cum, info = _via_chain(s.x, s.y, s.heading, w.x, w.y, w.heading,
                                      g.x, g.y, g.heading, r0, len(self.words),
                                      WORDS.index(word), r)
        (first, ok, a0, m0, e0, b0, m1, e1, len1, len2, use1, use2, kmax,
         l0, l1, l2) = info.tolist()
        if not ok:  # the second leg first, as Family.build_via builds it
            raise _missing(word, r, r)
        if first < 0:
            raise _no_word(self.words)
        legs = ((WORDS[int(first)], (a0, m0, e0), r0), (word, (b0, m1, e1), r))
        return DubinsViaPath(s, w, legs, (table, cum, (len1, len2), (use1 > 0.0, use2 > 0.0),
                                          kmax, (l0, l1, l2)))

    def lengthen(self, start, goal, length: float, limits: Limits,
                 rtol: float = 1e-9) -> DubinsPath:
        """A CSC path of ``length`` (relative ``rtol``) with radius in
        [r_min, radius_max].

        Per word, L(r) is scanned on a log grid plus the radii, in closed form,
        where the word starts or stops existing and where an arc wraps through
        2 pi (L jumps by about 2 pi r there; :func:`_breaks`). Every interval
        over which L is continuous and L - length changes sign is a candidate,
        solved with Brent. Candidates are tried by increasing radius across
        words, so the word reaching the length at the smallest radius (least
        deviation) wins. Raises :class:`NoPathError` when no word reaches it
        (the coordinator then adds a waypoint).
        """
        s, g = as_pose2d(start, "start"), as_pose2d(goal, "goal")
        target = check_positive("length", length)
        rtol = check_positive("rtol", rtol)
        lo, hi = limits.r_min, limits.radius_max
        gg = _Goal(s, g)
        grid = geomspace(lo, hi, self.grid_points) if hi > lo else np.array([lo])
        cands = []
        for word in self.words:
            a, b = _scan_word(gg, _TURN[word[0]], _TURN[word[2]], grid, lo, hi, target, rtol)
            cands += [(x, y, word) for x, y in zip(a.tolist(), b.tolist())]
        cands.sort()
        best = None
        for a, b, word in cands:
            if best is not None and a >= best[0]:
                break
            r = _solve(gg, word, a, b, target, rtol)
            if r is not None and (best is None or r < best[0]):
                best = (r, word)
        if best is None:
            raise NoPathError(f"no CSC word reaches length {target:.6g} with radius in "
                              f"[{lo:.6g}, {hi:.6g}]")
        return path(s, g, best[1], radius=best[0])


def _solve(gg: _GoalFrame, word: str, a: float, b: float, target: float,
           rtol: float) -> float | None:
    """Radius in [a, b] where ``word`` has length ``target`` (Brent), or None when
    the bracket holds no root (the word vanishes inside, or L jumps)."""
    fn = _WORD_FN[word]

    def f(r: float) -> float:
        segs = fn(gg, r, r)
        if segs is None:
            raise _Missing
        return _seg_length(word, segs, r, r) - target

    try:
        fa, fb = f(a), f(b)
        if abs(fa) <= rtol * target or abs(fb) <= rtol * target:
            return a if abs(fa) <= rtol * target else b
        if fa * fb > 0.0:
            return None
        r = brentq(f, a, b, xtol=1e-15 * b, rtol=1e-15, maxiter=200)
        return r if abs(f(r)) <= rtol * target else None
    except _Missing:
        return None


class _Missing(Exception):
    """Internal: the word ceased to exist inside a bracket."""


FAMILY = DubinsFamily()
