"""3D Dubins paths: an initial arc into a plane, then a 2D Dubins word in it (thesis ch. 3).

The thesis's construction (sec. 3.2-3.4) made well-posed as in curves.md ("3D
Dubins"): an initial arc of radius r from the start pose, turning towards a
unit normal n, ends where its position and tangent are coplanar with the goal
position and tangent; the plane holding both is the normal of the best
conditioned cross product of the chord and the two tangents; the planar
manoeuvre is the 2D Dubins word of :mod:`unison.planners.dubins`, rebuilt in 3D.
The length is thesis eq. 3.5.1, ``L = r a_i + L_2D``.

Candidates for the initial arc are both signs of n times both roots of the
coplanarity equation; :func:`path` keeps the shortest for one word,
:func:`shortest` the shortest over every word. Coplanar input (in particular
planar, constant-altitude input) takes the initial angle 0, so that it reduces
exactly to 2D Dubins.

No climb limit is imposed: :attr:`Path.max_climb` (closed form here, also
``params["max_climb"]``) tells how steep a path gets; the Dubins airplane
(:mod:`unison.planners.airplane`) is the family that bounds it.

:func:`path`, :func:`shortest` and :meth:`Dubins3DFamily.build_via` (the env's
replans) run the construction compiled, one call per path or pair of legs, with
the same floating-point operations as the Python construction (:func:`_planes`,
:func:`_build`; :func:`_path_py` and :func:`_shortest_py` are its entry points),
which the tests compare it with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from llvmlite import ir
from numba import njit
from numba.core import cgutils, types
from numba.extending import intrinsic
from scipy.optimize import brentq

from . import dubins
from .base import (
    TWO_PI,
    Family,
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
    mod2pi,
    unflyable_leg,
)
from .kernels import hypot_nb, leaf_local, mod2pi_nb, step_points, write_rows

CSC_WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL")

# Below this, a determinant or a cross product counts as zero (relative to the
# lengths involved): the configuration is then coplanar or collinear.
_EPS = 1e-12


# --------------------------------------------------------------------------- primitives


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _cross(a, b) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross costs ~30x more on one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]], dtype=float)


def _cross3(a, b) -> tuple:
    """Cross product of two 3-tuples."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _det3(a, b, c) -> float:
    """det[a, b, c] = a . (b x c)."""
    return float(a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2])
                 + a[2] * (b[0] * c[1] - b[1] * c[0]))


def _tangent_poses(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(n, 5) poses from positions (n, 3) and unit tangents (n, 3)."""
    heading = np.arctan2(t[:, 1], t[:, 0])
    climb = np.arcsin(np.clip(t[:, 2], -1.0, 1.0))
    return np.column_stack([p, heading, climb])


def _unit_arg(name: str, v) -> np.ndarray:
    """``v`` (a finite non-zero 3-vector) normalized, or ``ValueError`` naming it."""
    a = check_array(name, v, (3,)).reshape(3)
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise ValueError(f"{name} must be a non-zero 3-vector")
    return a / n


class Line3D(Path):
    """Straight segment from ``point`` along the unit ``direction``, ``length`` long."""

    dim = 3
    kind = "line3d"

    def __init__(self, point, direction, length: float):
        self.point = check_array("point", point, (3,)).reshape(3)
        self.direction = _unit_arg("direction", direction)
        self._length = check_finite("length", length)
        if self._length < 0.0:
            raise ValueError(f"length must be >= 0, got {length!r}")
        self.params = {}

    @classmethod
    def _trusted(cls, point: tuple, direction: tuple, length: float) -> Line3D:
        """A line from floats the family computed from validated ones (no checks);
        ``direction`` is normalized as the constructor does."""
        self = object.__new__(cls)
        self.point = np.array(point)
        n = math.sqrt(direction[0] * direction[0] + direction[1] * direction[1]
                      + direction[2] * direction[2])
        self.direction = np.array(direction) / n
        self._length = length
        self.params = {}
        return self

    @property
    def length(self) -> float:
        return self._length

    def _pose(self, s):
        p = self.point + s[:, None] * self.direction
        return _tangent_poses(p, np.broadcast_to(self.direction, p.shape))

    def _curvature(self, s):
        return np.zeros_like(s)

    @property
    def max_curvature(self) -> float:
        return 0.0

    @property
    def max_torsion(self) -> float:
        return 0.0

    @property
    def max_climb(self) -> float:
        return abs(math.asin(min(1.0, max(-1.0, float(self.direction[2])))))


class Arc3D(Path):
    """Circular arc in any plane: ``centre``, ``radius``, unit rotation ``axis``,
    swept ``angle`` (rad, >= 0) counter-clockwise about the axis from ``start``.

    ``p(s) = c + r (cos(s/r) u + sin(s/r) (k x u))``, ``u = (start - c)/r``;
    curvature 1/r, torsion 0.
    """

    dim = 3
    kind = "arc3d"

    def __init__(self, centre, radius: float, axis, angle: float, start):
        self.centre = check_array("centre", centre, (3,)).reshape(3)
        self.radius = check_positive("radius", radius)
        self.axis = _unit_arg("axis", axis)
        self.angle = check_finite("angle", angle)
        if self.angle < 0.0:
            raise ValueError(f"angle must be >= 0, got {angle!r}")
        p0 = check_array("start", start, (3,)).reshape(3)
        u = p0 - self.centre
        # Project out any axial component so the arc stays a circle of this radius.
        u = u - (u @ self.axis) * self.axis
        nu = float(np.linalg.norm(u))
        if abs(nu - self.radius) > 1e-9 * max(1.0, self.radius):
            raise ValueError(f"start must lie at distance radius={self.radius!r} from the "
                             f"centre in the plane normal to axis, got {nu!r}")
        self.u = u / nu
        self.w = _cross(self.axis, self.u)
        self.params = {}

    @classmethod
    def from_pose(cls, point, tangent, radius: float, axis, angle: float) -> Arc3D:
        """The arc leaving ``point`` along unit ``tangent`` (perpendicular to ``axis``);
        its centre is ``point + r (k x t)``."""
        p = check_array("point", point, (3,)).reshape(3)
        k = _unit(check_array("axis", axis, (3,)).reshape(3))
        t = check_array("tangent", tangent, (3,)).reshape(3)
        t = _unit(t - (t @ k) * k)
        r = check_positive("radius", radius)
        return cls(p + r * _cross(k, t), r, k, angle, p)

    @classmethod
    def _trusted_from_pose(cls, p: tuple, t: tuple, r: float, axis: tuple,
                           angle: float) -> Arc3D:
        """:meth:`from_pose` on floats the family computed from validated ones: the
        same steps in scalar arithmetic, without the checks."""
        na = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
        k = (axis[0] / na, axis[1] / na, axis[2] / na)
        tk = t[0] * k[0] + t[1] * k[1] + t[2] * k[2]
        t = (t[0] - tk * k[0], t[1] - tk * k[1], t[2] - tk * k[2])
        nt = math.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
        t = (t[0] / nt, t[1] / nt, t[2] / nt)
        kt = _cross3(k, t)
        c = (p[0] + r * kt[0], p[1] + r * kt[1], p[2] + r * kt[2])
        nk = math.sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2])
        k = (k[0] / nk, k[1] / nk, k[2] / nk)
        u = (p[0] - c[0], p[1] - c[1], p[2] - c[2])
        uk = u[0] * k[0] + u[1] * k[1] + u[2] * k[2]
        u = (u[0] - uk * k[0], u[1] - uk * k[1], u[2] - uk * k[2])
        nu = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        u = (u[0] / nu, u[1] / nu, u[2] / nu)
        self = object.__new__(cls)
        self.centre = np.array(c)
        self.radius = r
        self.axis = np.array(k)
        self.angle = angle
        self.u = np.array(u)
        self.w = np.array(_cross3(k, u))
        self.params = {}
        return self

    @property
    def length(self) -> float:
        return self.radius * self.angle

    def _pose(self, s):
        th = (s / self.radius)[:, None]
        c, sn = np.cos(th), np.sin(th)
        p = self.centre + self.radius * (c * self.u + sn * self.w)
        t = -sn * self.u + c * self.w
        return _tangent_poses(p, t)

    def _curvature(self, s):
        return np.full_like(s, 1.0 / self.radius)

    @property
    def max_curvature(self) -> float:
        return 1.0 / self.radius

    @property
    def max_torsion(self) -> float:
        return 0.0

    @property
    def max_climb(self) -> float:
        # t_z(th) = -u_z sin th + w_z cos th: extremes at the ends or where d/dth = 0.
        a, b = float(self.w[2]), -float(self.u[2])
        cands = [0.0, self.angle]
        th0 = math.atan2(b, a)
        for th in (th0 + m * math.pi for m in range(-2, 5)):
            if 0.0 <= th <= self.angle:
                cands.append(th)
        tz = max(abs(a * math.cos(th) + b * math.sin(th)) for th in cands)
        return math.asin(min(1.0, tz))


# --------------------------------------------------------------------------- construction


@dataclass(frozen=True)
class _Plane:
    """The initial arc and the plane of the 2D manoeuvre for one candidate."""

    angle: float            # initial arc angle a
    normal: np.ndarray      # n, the initial turn direction (unit, perpendicular to ts)
    point: np.ndarray       # p(a), end of the initial arc
    tangent: np.ndarray     # t(a)
    e1: np.ndarray          # plane frame: e1 along tf
    e2: np.ndarray
    plane_normal: np.ndarray
    start2d: tuple[float, float, float]


def _least_rotation_normal(ps, ts, pf, tf) -> np.ndarray | None:
    """n perpendicular to ts that turns ts towards the plane of (pf, tf, ps) by the
    least rotation (curves.md); ``None`` when everything is collinear."""
    scale = max(1.0, float(np.linalg.norm(ps - pf)))
    N0 = _cross(tf, ps - pf)
    if np.linalg.norm(N0) <= _EPS * scale:
        N0 = _cross(tf, ts)
        if np.linalg.norm(N0) <= _EPS:
            return None
    N0 = _unit(N0)
    s = float(ts @ N0)
    perp = N0 - s * ts
    if np.linalg.norm(perp) <= 1e-9:
        # ts is the plane normal itself: any turn leaves it; turn towards tf.
        perp = tf - (tf @ ts) * ts
    sgn = -1.0 if s > 0.0 else 1.0  # sgn(0) = +1, numpy's sign(0) = 0 would zero n
    return sgn * _unit(perp)


def _initial_roots(ps, ts, pf, tf, n, r) -> list[float]:
    """Roots a in [0, 2 pi) of f(a) = det[p(a) - pf, t(a), tf] = A cos a + B sin a
    + C (1 - cos a) (curves.md, the coplanarity condition of thesis sec. 3.4)."""
    d0 = ps - pf
    A = _det3(d0, ts, tf)
    B = _det3(d0, n, tf)
    C = r * _det3(ts, n, tf)
    rho = math.hypot(A - C, B)
    scale = max(1.0, float(np.linalg.norm(d0)), r)
    if rho <= _EPS * scale:
        return [0.0] if abs(C) <= _EPS * scale else []
    q = -C / rho
    if abs(q) > 1.0 + 1e-12:
        return []
    phi = math.atan2(B, A - C)
    w = math.acos(max(-1.0, min(1.0, q)))
    return sorted({mod2pi(phi + w), mod2pi(phi - w)})


def _plane_normal(r0, r1, r2) -> tuple[np.ndarray | None, np.ndarray]:
    """The unit normal of the plane holding three coplanar 3-vectors, the largest
    of their pairwise cross products normalized (each spans the plane; the
    largest is the best conditioned, also when one vector is tiny), and the
    direction of the largest vector; the normal is None when the three are
    collinear to 1e-12 (every cross product below 1e-12 times the largest
    vector's squared norm). :func:`_plane_normal_nb` is the same operations.

    It replaced the null vector of the 3 x 3 SVD: the same planes to rounding
    (tests/test_speed_dubins3d.py), for 0.1 us instead of LAPACK's 3 us, of
    which a 3D Dubins replan had made up to four."""
    rows = (r0, r1, r2)
    best, N = -1.0, None
    for i, j in ((0, 1), (0, 2), (1, 2)):
        c = _cross(rows[i], rows[j])
        nc = float(np.linalg.norm(c))
        if nc > best:
            best, N = nc, c
    big, u = -1.0, None
    for v in rows:
        nv = float(np.linalg.norm(v))
        if nv > big:
            big, u = nv, v
    u = u / big
    if not best > 1e-12 * big * big:
        return None, u
    return N / best, u


def _plane(ps, ts, pf, tf, n, a, r) -> _Plane:
    """The plane holding p(a), t(a), pf and tf, with the 2D start in its frame."""
    p1 = ps + r * math.sin(a) * ts + r * (1.0 - math.cos(a)) * n
    t1 = _unit(math.cos(a) * ts + math.sin(a) * n)
    d = p1 - pf
    Ls = float(np.linalg.norm(d)) + TWO_PI * r
    N, u = _plane_normal(d, Ls * t1, Ls * tf)
    if N is None:
        # All collinear: every plane through the line holds them; take the one
        # closest to horizontal so that a level U-turn stays level.
        zp = np.array([0.0, 0.0, 1.0]) - u[2] * u
        N = _unit(zp) if np.linalg.norm(zp) > 1e-9 else _cross(u, [1.0, 0.0, 0.0])
    # Orient the plane upwards so that horizontal input keeps the 2D word's labels.
    if N[2] < 0.0 or (N[2] == 0.0 and (N[1] < 0.0 or (N[1] == 0.0 and N[0] < 0.0))):
        N = -N
    e1 = _unit(tf - (tf @ N) * N)
    e2 = _cross(N, e1)
    start2d = (float(d @ e1), float(d @ e2), math.atan2(float(t1 @ e2), float(t1 @ e1)))
    return _Plane(a, n, p1, t1, e1, e2, N, start2d)


def _planes(start: Pose3D, goal: Pose3D, r: float) -> list[tuple[tuple[int, int], _Plane]]:
    """Every initial-arc candidate, keyed by (sign of n, root index)."""
    ps, pf = start.as_array()[:3], goal.as_array()[:3]
    ts, tf = start.tangent(), goal.tangent()
    n = _least_rotation_normal(ps, ts, pf, tf)
    scale = max(1.0, float(np.linalg.norm(ps - pf)), r)
    if n is None:
        n = _unit(_cross(ts, [1.0, 0.0, 0.0]) if abs(ts[0]) < 0.9
                  else _cross(ts, [0.0, 1.0, 0.0]))
        return [((1, 0), _plane(ps, ts, pf, tf, n, 0.0, r))]
    if abs(_det3(ps - pf, ts, tf)) <= _EPS * scale:
        # Already coplanar: no initial arc, which makes planar input exactly 2D Dubins.
        return [((1, 0), _plane(ps, ts, pf, tf, n, 0.0, r))]
    out = []
    for sgn in (1, -1):
        for i, a in enumerate(_initial_roots(ps, ts, pf, tf, sgn * n, r)):
            out.append(((sgn, i), _plane(ps, ts, pf, tf, sgn * n, a, r)))
    return out


class Dubins3DPath(TablePath):
    """Initial :class:`Arc3D` then the 2D word rebuilt from :class:`Line3D` and
    :class:`Arc3D` parts; ``params``: word, radius/radii, initial_angle, normal,
    plane_normal, branch, max_climb.

    Held as a table of its parts, one row ``(kind, x, y, z, a, b, c, wx, wy, wz,
    radius, length, kx, ky, kz, angle)`` each (an arc: centre, u, w, radius, length,
    axis, angle; a line: point, direction, length), sampled by one compiled loop
    (the formulas of :meth:`Arc3D._pose` and :meth:`Line3D._pose`); it is its own
    leaf, and its :class:`Arc3D` / :class:`Line3D` ``parts`` are made when read.
    """

    dim = 3
    kind = "dubins3d"

    def __init__(self, table: np.ndarray, cum: np.ndarray, length: float, kmax: float,
                 climb: float, params: dict):
        # what the compiled construction returns: the table of the non-empty parts
        # (the first if all are empty), their start arc lengths and total, and the
        # maxima of curvature and climb over them
        self._table, self._cum, self._length = table, cum, length
        self._kmax, self._climb = kmax, climb
        self.params = params

    @property
    def _leaves(self) -> tuple:
        # not stored: (self,) as an attribute makes every path a reference cycle,
        # garbage only the cycle collector frees (the env drops one per replan)
        return (self,)

    @classmethod
    def _from_parts(cls, parts, params: dict) -> Dubins3DPath:
        """The path :class:`PiecewisePath` makes of ``parts`` (the Python construction,
        :func:`_build`, which the tests compare the compiled one with)."""
        pw = PiecewisePath(parts, "dubins3d", params)
        rows = []
        for p in pw.parts:
            if type(p) is Arc3D:
                rows.append((1.0, *p.centre, *p.u, *p.w, p.radius, p.length, *p.axis, p.angle))
            else:
                rows.append((0.0, *p.point, *p.direction, 0.0, 0.0, 0.0, 0.0, p.length,
                             0.0, 0.0, 0.0, 0.0))
        self = cls(np.array(rows), pw._cum, pw.length, pw.max_curvature, pw.max_climb,
                   pw.params)
        self.__dict__["_parts"] = pw.parts
        return self

    @property
    def max_torsion(self) -> float:
        return 0.0

    @property
    def max_climb(self) -> float:
        return self._climb


    def _torsion(self, s):
        return np.zeros_like(s)


def _part_of_row(row: list) -> Path:
    """The :class:`Arc3D` or :class:`Line3D` of a table row (the fields
    :meth:`Arc3D._trusted_from_pose` / :meth:`Line3D._trusted` set)."""
    if row[0] == 1.0:
        p = object.__new__(Arc3D)
        p.centre, p.radius, p.axis = np.array(row[1:4]), row[10], np.array(row[12:15])
        p.angle, p.u, p.w = row[15], np.array(row[4:7]), np.array(row[7:10])
    else:
        p = object.__new__(Line3D)
        p.point, p.direction, p._length = np.array(row[1:4]), np.array(row[4:7]), row[11]
    p.params = {}
    return p


class Dubins3DViaPath(LegsPath):
    """``start -> waypoint -> goal`` as two :class:`Dubins3DPath` legs (what
    :meth:`Dubins3DFamily.build_via` returns, the path :func:`base.two_legs` makes of
    them): ``parts`` the non-empty legs, ``params`` the second leg's plus
    ``waypoint``. Sampled in one compiled call that picks the leg and then the
    part as the generic two-level path does."""

    dim = 3
    kind = "dubins3d"

    @property
    def _leaves(self) -> tuple:
        return (self,)  # as Dubins3DPath._leaves: no reference cycle

    @property
    def _cum(self) -> np.ndarray:
        """Arc lengths at which the legs start, and the total."""
        cum = [0.0]
        for p in self._legs:
            cum.append(cum[-1] + p._length)
        return np.array(cum)

    @property
    def max_torsion(self) -> float:
        return 0.0

    @property
    def max_climb(self) -> float:
        return max(p._climb for p in self._legs)

    def _sample(self, s):
        a = self._legs[0]
        b = self._legs[-1]
        return _sample_legs3d(a._table, a._cum, a._length, b._table, b._cum, b._length,
                              len(self._legs), s)

    def _fill_rows(self, pose, kappa, remaining, i, lo, top, hi, j0, ds, length, ends):
        a = self._legs[0]
        b = self._legs[-1]
        _fill_legs3d(a._table, a._cum, a._length, b._table, b._cum, b._length,
                     len(self._legs), pose, kappa, remaining, i, lo, top, hi, j0, ds, length,
                     ends)

    def _pose(self, s):
        return self._sample(s)[0]

    def _curvature(self, s):
        return self._sample(s)[1]

    def _torsion(self, s):
        return np.zeros_like(s)


@njit(cache=True)
def _chain3d_row(table, cum, sq, pose, kappa, q):
    """Pose and curvature at arc length ``sq`` of a part table into row ``q``: the
    leaf of ``sq`` is the last whose start is <= sq, its local arc length clipped to
    it (as :meth:`PiecewisePath._pieces`)."""
    i, u = leaf_local(cum, table, 11, sq)
    if table[i, 0] == 0.0:
        tx, ty, tz = table[i, 4], table[i, 5], table[i, 6]
        pose[q, 0] = table[i, 1] + u * tx
        pose[q, 1] = table[i, 2] + u * ty
        pose[q, 2] = table[i, 3] + u * tz
        kappa[q] = 0.0
    else:
        r = table[i, 10]
        th = u / r
        c, sn = math.cos(th), math.sin(th)
        pose[q, 0] = table[i, 1] + r * (c * table[i, 4] + sn * table[i, 7])
        pose[q, 1] = table[i, 2] + r * (c * table[i, 5] + sn * table[i, 8])
        pose[q, 2] = table[i, 3] + r * (c * table[i, 6] + sn * table[i, 9])
        tx = -sn * table[i, 4] + c * table[i, 7]
        ty = -sn * table[i, 5] + c * table[i, 8]
        tz = -sn * table[i, 6] + c * table[i, 9]
        kappa[q] = 1.0 / r
    pose[q, 3] = math.atan2(ty, tx)
    pose[q, 4] = math.asin(min(max(tz, -1.0), 1.0))


@njit(cache=True)
def _sample_chain3d(table, cum, s):
    """Poses ``(n, 5)`` and curvatures of a part table (see :class:`Dubins3DPath`)
    at clipped arc lengths ``s``: kind 0 a line (point, direction), 1 an arc
    (centre, u, w, radius)."""
    n = s.shape[0]
    pose = np.empty((n, 5))
    kappa = np.empty(n)
    for q in range(n):
        _chain3d_row(table, cum, s[q], pose, kappa, q)
    return pose, kappa


@njit(cache=True)
def _fill_chain3d(table, cum, pose, kappa, remaining, i, lo, top, hi, j0, ds, length, ends):
    """:meth:`Path._fill_rows` by :func:`_sample_chain3d`."""
    s = step_points(j0, j0 + (top - lo), ds, length, ends)
    p, k = _sample_chain3d(table, cum, s)
    write_rows(pose, kappa, remaining, i, lo, top, hi, length, s, p, k)


# the sampler and the row reader are defined below the class they serve
Dubins3DPath._table_sampler = staticmethod(_sample_chain3d)
Dubins3DPath._table_filler = staticmethod(_fill_chain3d)
Dubins3DPath._part_of_row = staticmethod(_part_of_row)


@njit(cache=True)
def _sample_legs3d(t1, c1, l1, t2, c2, l2, n_legs, s):
    """:func:`_sample_chain3d` of a path of ``n_legs`` (1 or 2) legs: the leg of ``s``
    the last that starts at or before it, ``s`` from its start clipped to its length
    (:meth:`PiecewisePath._pieces` on the legs), then the part in that leg."""
    n = s.shape[0]
    pose = np.empty((n, 5))
    kappa = np.empty(n)
    start2 = 0.0 + l1
    for q in range(n):
        sq = s[q]
        if n_legs == 2 and start2 <= sq:
            _chain3d_row(t2, c2, min(max(sq - start2, 0.0), l2), pose, kappa, q)
        else:
            _chain3d_row(t1, c1, min(max(sq - 0.0, 0.0), l1), pose, kappa, q)
    return pose, kappa


@njit(cache=True)
def _fill_legs3d(t1, c1, l1, t2, c2, l2, n_legs, pose, kappa, remaining, i, lo, top, hi, j0,
                 ds, length, ends):
    """:meth:`Path._fill_rows` by :func:`_sample_legs3d`."""
    s = step_points(j0, j0 + (top - lo), ds, length, ends)
    p, k = _sample_legs3d(t1, c1, l1, t2, c2, l2, n_legs, s)
    write_rows(pose, kappa, remaining, i, lo, top, hi, length, s, p, k)


def _segments_2d(p2d) -> list[tuple[float, float, float, float, float]]:
    """(x, y, heading, signed curvature, length) of each part of a 2D Dubins path
    (every caller's comes from :func:`dubins.path`), read from its segment table."""
    return [(x, y, h, (turn / r if r > 0.0 else 0.0), length)
            for x, y, h, r, turn, length in p2d._chain_rows()]


def _length_3d(r0: float, angle: float, segs) -> float:
    """The length :func:`_build` gives (its parts' lengths summed in order)."""
    total = r0 * angle if angle > 0.0 else 0.0
    for _, _, _, k, length in segs:
        if k == 0.0:
            total += length
        else:
            rad = 1.0 / abs(k)
            total += rad * (length / rad)
    return total


def _build(start: Pose3D, goal: Pose3D, word: str, radii: tuple[float, float],
           key: tuple[int, int], pl: _Plane, p2d=None, segs=None) -> Dubins3DPath:
    if p2d is None:
        p2d = dubins.path(pl.start2d, (0.0, 0.0, 0.0), word, radii=radii)
    if segs is None:
        segs = _segments_2d(p2d)
    r0 = radii[0]
    ps = (start.x, start.y, start.z)
    pf = (goal.x, goal.y, goal.z)
    ts = tuple(start.tangent().tolist())
    parts: list[Path] = []
    if pl.angle > 0.0:
        parts.append(Arc3D._trusted_from_pose(ps, ts, r0, _cross3(ts, pl.normal.tolist()),
                                              pl.angle))
    e1, e2, N = pl.e1.tolist(), pl.e2.tolist(), pl.plane_normal.tolist()
    for x, y, h, k, length in segs:
        point = tuple(pf[j] + x * e1[j] + y * e2[j] for j in range(3))
        ch, sh = math.cos(h), math.sin(h)
        tangent = tuple(ch * e1[j] + sh * e2[j] for j in range(3))
        if k == 0.0:
            parts.append(Line3D._trusted(point, tangent, length))
        else:
            rad = 1.0 / abs(k)
            sg = math.copysign(1.0, k)
            parts.append(Arc3D._trusted_from_pose(point, tangent, rad,
                                                  (sg * N[0], sg * N[1], sg * N[2]),
                                                  length / rad))
    params = {"word": word, "radius": r0, "radii": tuple(radii),
              "initial_angle": pl.angle, "normal": tuple(pl.normal.tolist()),
              "plane_normal": tuple(N), "branch": key,
              "length_2d": p2d.length}
    path_ = Dubins3DPath._from_parts(parts, params)
    path_.params["max_climb"] = path_.max_climb
    return path_


def _radii(radius, radii) -> tuple[float, float]:
    if radii is not None:
        try:
            r0, r1 = radii
        except (TypeError, ValueError):
            raise ValueError(f"radii must be a pair (r_start, r_finish), got {radii!r}") from None
        return check_positive("radii[0]", r0), check_positive("radii[1]", r1)
    if radius is None:
        raise ValueError("radius or radii must be given")
    r = check_positive("radius", radius)
    return r, r


def _check_word(word: str, words: tuple[str, ...]) -> str:
    if word not in words:
        raise ValueError(f"word must be one of {words}, got {word!r}")
    return word


def path(start, goal, word: str, radius: float | None = None,
         radii: tuple[float, float] | None = None,
         branch: tuple[int, int] | None = None) -> Dubins3DPath:
    """The 3D Dubins path of ``word``: initial arc of radius ``radii[0]`` (or
    ``radius``) into the plane of the goal, then the 2D ``word`` in it.

    Of the initial-arc candidates (both signs of n times both roots) the
    shortest for which the word exists is returned, or the one named by
    ``branch = (sign of n, root index)``. Length: thesis eq. 3.5.1.
    Raises :class:`NoPathError` when the word exists for no candidate.
    """
    a, b = as_pose3d(start, "start"), as_pose3d(goal, "goal")
    _check_word(word, tuple(dubins.WORDS))
    rr = _radii(radius, radii)
    if branch is None:
        bs = bi = 0.0
    else:
        key = tuple(branch)
        # anything but (+-1, 0 or 1) names no candidate (a sign 0 would mean "any")
        ok = len(key) == 2 and key[0] in (1, -1) and key[1] in (0, 1)
        bs, bi = (float(key[0]), float(key[1])) if ok else (math.nan, math.nan)
    w = dubins.WORDS.index(word)
    if w >= 4 and rr[0] != rr[1]:
        dubins._radii(word, None, rr)  # its ValueError, as the 2D word would raise
    got = _path_nb(np.array(tuple(a)), np.array(tuple(b)), w, rr[0], rr[1], bs, bi)
    if got[2][0] == 0.0:
        where = f"branch {branch}" if branch is not None else "any initial-arc candidate"
        raise NoPathError(f"word {word} has no 3D Dubins path with radii {rr} for {where}")
    return _from_kernel(got, rr)


def shortest(start, goal, radius: float,
             words: tuple[str, ...] | None = None) -> Dubins3DPath:
    """The shortest 3D Dubins path over every initial-arc candidate and every
    word in ``words`` (default: all of ``dubins.WORDS``)."""
    words = tuple(dubins.WORDS) if words is None else tuple(words)
    for w in words:
        _check_word(w, tuple(dubins.WORDS))
    a, b = as_pose3d(start, "start"), as_pose3d(goal, "goal")
    r = check_positive("radius", radius)
    got = _shortest_nb(np.array(tuple(a)), np.array(tuple(b)), r, dubins._word_indices(words))
    if got[2][0] == 0.0:
        raise NoPathError(f"no 3D Dubins path of words {words} with radius {r}")
    return _from_kernel(got, (r, r))


def _from_kernel(got, radii: tuple[float, float]) -> Dubins3DPath:
    """The :class:`Dubins3DPath` of a compiled construction's ``(table, cum, info)``,
    with the params :func:`_build` gives."""
    table, cum, info = got
    (_, w, bs, bi, angle, n0, n1, n2, N0, N1, N2, l2d, length, kmax,
     climb, _) = info.tolist()
    params = {"word": dubins.WORDS[int(w)], "radius": radii[0], "radii": tuple(radii),
              "initial_angle": angle, "normal": (n0, n1, n2), "plane_normal": (N0, N1, N2),
              "branch": (int(bs), int(bi)), "length_2d": l2d, "max_climb": climb}
    return Dubins3DPath(table, cum, length, kmax, climb, params)


def _path_py(start, goal, word: str, radius: float | None = None,
         radii: tuple[float, float] | None = None,
         branch: tuple[int, int] | None = None) -> Dubins3DPath:
    """:func:`path` by the Python construction (:func:`_planes`, :func:`_build`):
    the reference the compiled one is tested against."""
    a, b = as_pose3d(start, "start"), as_pose3d(goal, "goal")
    _check_word(word, tuple(dubins.WORDS))
    rr = _radii(radius, radii)
    best = None
    for key, pl in _planes(a, b, rr[0]):
        if branch is not None and key != tuple(branch):
            continue
        try:
            p2d = dubins.path(pl.start2d, (0.0, 0.0, 0.0), word, radii=rr)
        except NoPathError:
            continue
        # the length the built path will have (its parts' sum), without building it
        segs = _segments_2d(p2d)
        L = _length_3d(rr[0], pl.angle, segs)
        if best is None or L < best[0]:
            best = (L, key, pl, p2d, segs)
    if best is None:
        where = f"branch {branch}" if branch is not None else "any initial-arc candidate"
        raise NoPathError(f"word {word} has no 3D Dubins path with radii {rr} for {where}")
    return _build(a, b, word, rr, *best[1:])


def _shortest_py(start, goal, radius: float,
             words: tuple[str, ...] | None = None) -> Dubins3DPath:
    """:func:`shortest` by the Python construction (the tests' reference)."""
    words = tuple(dubins.WORDS) if words is None else tuple(words)
    for w in words:
        _check_word(w, tuple(dubins.WORDS))
    a, b = as_pose3d(start, "start"), as_pose3d(goal, "goal")
    r = check_positive("radius", radius)
    planes = dict(_planes(a, b, r))
    table = _length_table(planes, r, words)
    if not table:
        raise NoPathError(f"no 3D Dubins path of words {words} with radius {r}")
    (key, w), _ = min(table.items(), key=lambda kv: kv[1])
    return _build(a, b, w, (r, r), key, planes[key])


def _length_table(planes: dict, r: float, words) -> dict[tuple, float]:
    """{(branch, word): length} of the words that exist, from the 2D lengths alone
    (thesis eq. 3.5.1), without building the paths."""
    out = {}
    r = check_positive("radius", r)
    for key, pl in planes.items():
        # dubins.lengths for the words asked for only, on a start already validated
        gg = dubins._Goal(Pose2D._trusted(*pl.start2d), _ORIGIN_2D)
        for w in words:
            L = _word_len(gg, w, r)
            if L < math.inf:
                out[(key, w)] = r * pl.angle + L
    return out


_ORIGIN_2D = Pose2D._trusted(0.0, 0.0, 0.0)


def _word_len(gg, word: str, r: float) -> float:
    """``dubins.lengths(start, goal, r)[word]`` for the goal frame ``gg`` (of
    ``dubins._Goal``): one word, the same arithmetic (inf where it does not exist)."""
    segs = dubins._WORD_FN[word](gg, r, r)
    return math.inf if segs is None else dubins._seg_length(word, segs, r, r)


# --------------------------------------------------------------------------- compiled


# The compiled construction below repeats the Python one (_planes, _build) operation
# for operation, so that it gives the same floats: numpy's dot and norm of
# 3-vectors go through BLAS, which on this kind of CPU sums with fused
# multiply-adds (_dot), and math.hypot is CPython's correctly rounded one
# (kernels.hypot_nb).


@intrinsic
def _fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's fma)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * 3)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


@njit(cache=True)
def _dot(a, b):
    """``a @ b`` of two 3-vectors as numpy computes it (BLAS ddot, fused)."""
    return _fma(a[2], b[2], _fma(a[1], b[1], a[0] * b[0]))


@njit(cache=True)
def _norm(a):
    """``np.linalg.norm`` of a 3-vector: ``sqrt(a @ a)``."""
    return math.sqrt(_dot(a, a))


@njit(cache=True)
def _cross_nb(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def _det3_nb(a, b, c):
    return (a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))


@njit(cache=True)
def _least_rotation_normal_nb(ps, ts, pf, tf):
    """:func:`_least_rotation_normal`; ``(n, False)`` stands for None."""
    dd = ps - pf
    scale = max(1.0, _norm(dd))
    N0 = _cross_nb(tf, dd)
    if _norm(N0) <= _EPS * scale:
        N0 = _cross_nb(tf, ts)
        if _norm(N0) <= _EPS:
            return N0, False
    N0 = N0 / _norm(N0)
    s = _dot(ts, N0)
    perp = N0 - s * ts
    if _norm(perp) <= 1e-9:
        perp = tf - _dot(tf, ts) * ts
    sgn = -1.0 if s > 0.0 else 1.0
    return sgn * (perp / _norm(perp)), True


@njit(cache=True)
def _initial_roots_nb(ps, ts, pf, tf, n, r):
    """:func:`_initial_roots`: ``(count, first, second)``, the roots sorted."""
    d0 = ps - pf
    A = _det3_nb(d0, ts, tf)
    B = _det3_nb(d0, n, tf)
    C = r * _det3_nb(ts, n, tf)
    rho = hypot_nb(A - C, B)
    scale = max(1.0, _norm(d0), r)
    if rho <= _EPS * scale:
        return (1, 0.0, 0.0) if abs(C) <= _EPS * scale else (0, 0.0, 0.0)
    q = -C / rho
    if abs(q) > 1.0 + 1e-12:
        return 0, 0.0, 0.0
    phi = math.atan2(B, A - C)
    w = math.acos(max(-1.0, min(1.0, q)))
    a0, a1 = mod2pi_nb(phi + w), mod2pi_nb(phi - w)
    if a0 == a1:
        return 1, a0, 0.0
    return 2, min(a0, a1), max(a0, a1)


@njit(cache=True)
def _dot_s(x0, x1, x2, y0, y1, y2):
    """:func:`_dot` of two 3-vectors given as scalars."""
    return _fma(x2, y2, _fma(x1, y1, x0 * y0))


@njit(cache=True)
def _cross_s(a0, a1, a2, b0, b1, b2):
    """:func:`_cross_nb` of two 3-vectors given as scalars."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def _plane_normal_nb(a0, a1, a2, b0, b1, b2, c0, c1, c2):
    """:func:`_plane_normal` of the vectors ``a, b, c`` given as scalars: ``(normal,
    direction of the largest vector, ok)``, each vector a 3-tuple, ``ok`` False when
    the three are collinear (the normal then meaningless)."""
    best = -1.0
    N = (0.0, 0.0, 0.0)
    for q in range(3):
        if q == 0:
            x = _cross_s(a0, a1, a2, b0, b1, b2)
        elif q == 1:
            x = _cross_s(a0, a1, a2, c0, c1, c2)
        else:
            x = _cross_s(b0, b1, b2, c0, c1, c2)
        nx = math.sqrt(_dot_s(x[0], x[1], x[2], x[0], x[1], x[2]))
        if nx > best:
            best, N = nx, x
    big = -1.0
    u = (a0, a1, a2)
    for q in range(3):
        v = (a0, a1, a2) if q == 0 else ((b0, b1, b2) if q == 1 else (c0, c1, c2))
        nv = math.sqrt(_dot_s(v[0], v[1], v[2], v[0], v[1], v[2]))
        if nv > big:
            big, u = nv, v
    u = (u[0] / big, u[1] / big, u[2] / big)
    if not best > 1e-12 * big * big:
        return N, u, False
    return (N[0] / best, N[1] / best, N[2] / best), u, True


@njit(cache=True)
def _plane_nb(row, ps, ts, pf, tf, n, a, r, sgn, idx):
    """:func:`_plane` into ``row``: ``(sign of n, root index, a, n, e1, e2, N, start2d)``.

    The operations of the array form (``p1 = ps + r sin(a) ts + r (1 - cos a) n``,
    ``t1`` its unit tangent, ``d = p1 - pf``, ...) element by element, in scalars:
    the same floats without a temporary array each."""
    rs, rc = r * math.sin(a), r * (1.0 - math.cos(a))
    ca, sa = math.cos(a), math.sin(a)
    d0 = ps[0] + rs * ts[0] + rc * n[0] - pf[0]
    d1 = ps[1] + rs * ts[1] + rc * n[1] - pf[1]
    d2 = ps[2] + rs * ts[2] + rc * n[2] - pf[2]
    t0, t1, t2 = ca * ts[0] + sa * n[0], ca * ts[1] + sa * n[1], ca * ts[2] + sa * n[2]
    nt = math.sqrt(_dot_s(t0, t1, t2, t0, t1, t2))
    t0, t1, t2 = t0 / nt, t1 / nt, t2 / nt
    Ls = math.sqrt(_dot_s(d0, d1, d2, d0, d1, d2)) + TWO_PI * r
    N, u, ok = _plane_normal_nb(d0, d1, d2, Ls * t0, Ls * t1, Ls * t2,
                                Ls * tf[0], Ls * tf[1], Ls * tf[2])
    if not ok:
        z0, z1, z2 = 0.0 - u[2] * u[0], 0.0 - u[2] * u[1], 1.0 - u[2] * u[2]
        nz = math.sqrt(_dot_s(z0, z1, z2, z0, z1, z2))
        if nz > 1e-9:
            N = (z0 / nz, z1 / nz, z2 / nz)
        else:
            N = _cross_s(u[0], u[1], u[2], 1.0, 0.0, 0.0)
    n0, n1, n2 = N
    if n2 < 0.0 or (n2 == 0.0 and (n1 < 0.0 or (n1 == 0.0 and n0 < 0.0))):
        n0, n1, n2 = -n0, -n1, -n2
    k = _dot_s(tf[0], tf[1], tf[2], n0, n1, n2)
    e0, e1, e2 = tf[0] - k * n0, tf[1] - k * n1, tf[2] - k * n2
    ne = math.sqrt(_dot_s(e0, e1, e2, e0, e1, e2))
    e0, e1, e2 = e0 / ne, e1 / ne, e2 / ne
    f0, f1, f2 = _cross_s(n0, n1, n2, e0, e1, e2)
    row[0], row[1], row[2] = sgn, idx, a
    row[3], row[4], row[5] = n[0], n[1], n[2]
    row[6], row[7], row[8] = e0, e1, e2
    row[9], row[10], row[11] = f0, f1, f2
    row[12], row[13], row[14] = n0, n1, n2
    row[15], row[16] = _dot_s(d0, d1, d2, e0, e1, e2), _dot_s(d0, d1, d2, f0, f1, f2)
    row[17] = math.atan2(_dot_s(t0, t1, t2, f0, f1, f2), _dot_s(t0, t1, t2, e0, e1, e2))


@njit(cache=True)
def _candidates_nb(ps, ts, pf, tf, r):
    """The initial-arc candidates of :func:`_planes`, in its order, before their
    planes: rows ``(sign of n, root index, a, n)``."""
    out = np.empty((4, 6))
    n, ok = _least_rotation_normal_nb(ps, ts, pf, tf)
    d0 = ps - pf
    scale = max(1.0, _norm(d0), r)
    if not ok:
        ax = np.zeros(3)
        if abs(ts[0]) < 0.9:
            ax[0] = 1.0
        else:
            ax[1] = 1.0
        n = _cross_nb(ts, ax)
        n = n / _norm(n)
    if not ok or abs(_det3_nb(d0, ts, tf)) <= _EPS * scale:
        out[0, 0], out[0, 1], out[0, 2] = 1.0, 0.0, 0.0
        out[0, 3:6] = n
        return out[:1]
    m = 0
    for sgn in (1.0, -1.0):
        nn = sgn * n
        count, a0, a1 = _initial_roots_nb(ps, ts, pf, tf, nn, r)
        for i in range(count):
            out[m, 0], out[m, 1], out[m, 2] = sgn, float(i), a0 if i == 0 else a1
            out[m, 3:6] = nn
            m += 1
    return out[:m]


@njit(cache=True)
def _order_nb(ps, ts, pf, cands, r):
    """The candidates by a lower bound of their length, ``r a + |p(a) - pf|`` (the
    2D word is no shorter than the distance it spans), and those bounds lowered by
    a rounding margin: a candidate whose bound exceeds the best length found so
    far cannot be shorter, and its plane need not be found."""
    m = cands.shape[0]
    lb = np.empty(m)
    for q in range(m):
        a = cands[q, 2]
        rs, rc = r * math.sin(a), r * (1.0 - math.cos(a))
        # |p(a) - pf| as _plane_nb forms it, in scalars
        d0 = ps[0] + rs * ts[0] + rc * cands[q, 3] - pf[0]
        d1 = ps[1] + rs * ts[1] + rc * cands[q, 4] - pf[1]
        d2 = ps[2] + rs * ts[2] + rc * cands[q, 5] - pf[2]
        x = r * a + math.sqrt(_dot_s(d0, d1, d2, d0, d1, d2))
        lb[q] = x * (1.0 - 1e-9) - 1e-12 * max(1.0, r)
    return np.argsort(lb, kind="mergesort"), lb


@njit(cache=True)
def _plane_of(ps, ts, pf, tf, cand, r):
    """The :func:`_plane_nb` row of one candidate."""
    row = np.empty(18)
    _plane_nb(row, ps, ts, pf, tf, cand[3:6].copy(), cand[2], r, cand[0], cand[1])
    return row


@njit(cache=True)
def _arc_row(row, p, t, r, axis, angle):
    """:meth:`Arc3D._trusted_from_pose` into a table row: ``(1, centre, u, w, radius,
    length, axis, angle)``."""
    na = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    k = axis / na
    tk = t[0] * k[0] + t[1] * k[1] + t[2] * k[2]
    t = t - tk * k
    nt = math.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
    t = t / nt
    c = p + r * _cross_nb(k, t)
    nk = math.sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2])
    k = k / nk
    u = p - c
    uk = u[0] * k[0] + u[1] * k[1] + u[2] * k[2]
    u = u - uk * k
    nu = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    u = u / nu
    row[0] = 1.0
    row[1:4] = c
    row[4:7] = u
    row[7:10] = _cross_nb(k, u)
    row[10], row[11] = r, r * angle
    row[12:15] = k
    row[15] = angle


@njit(cache=True)
def _line_row(row, p, d, length):
    """:meth:`Line3D._trusted` into a table row: ``(0, point, direction, 0, 0, 0, 0,
    length, 0, 0, 0, 0)``."""
    n = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    row[:] = 0.0
    row[1:4] = p
    row[4:7] = d / n
    row[11] = length


@njit(cache=True)
def _row_climb(row):
    """``max_climb`` of the part in a table row (:attr:`Arc3D.max_climb`,
    :attr:`Line3D.max_climb`)."""
    if row[0] == 0.0:
        return abs(math.asin(min(1.0, max(-1.0, row[6]))))
    a, b, angle = row[9], -row[6], row[15]
    th0 = math.atan2(b, a)
    tz = max(abs(a * math.cos(0.0) + b * math.sin(0.0)),
             abs(a * math.cos(angle) + b * math.sin(angle)))
    for m in range(-2, 5):
        th = th0 + m * math.pi
        if 0.0 <= th <= angle:
            tz = max(tz, abs(a * math.cos(th) + b * math.sin(th)))
    return math.asin(min(1.0, tz))


@njit(cache=True)
def _build_nb(start, goal, pl, r0, rows2d):
    """:func:`_build` on plane row ``pl`` and the 2D chain rows of the word: the part
    table of :class:`Dubins3DPath` (the non-empty parts, the first if all are
    empty), its cumulative lengths, and ``(length, kappa_max, max_climb)``."""
    ps, pf = start[:3].copy(), goal[:3].copy()
    c = math.cos(start[4])
    ts = np.empty(3)
    ts[0], ts[1], ts[2] = c * math.cos(start[3]), c * math.sin(start[3]), math.sin(start[4])
    e1, e2, N = pl[6:9], pl[9:12], pl[12:15]
    rows = np.empty((rows2d.shape[0] + 1, 16))
    m = 0
    if pl[2] > 0.0:
        _arc_row(rows[0], ps, ts, r0, _cross_nb(ts, pl[3:6]), pl[2])
        m = 1
    for q in range(rows2d.shape[0]):
        x, y, h, rr, turn, length = (rows2d[q, 0], rows2d[q, 1], rows2d[q, 2], rows2d[q, 3],
                                     rows2d[q, 4], rows2d[q, 5])
        k = turn / rr if rr > 0.0 else 0.0
        point = pf + x * e1 + y * e2
        ch, sh = math.cos(h), math.sin(h)
        tangent = ch * e1 + sh * e2
        if k == 0.0:
            _line_row(rows[m], point, tangent, length)
        else:
            rad = 1.0 / abs(k)
            _arc_row(rows[m], point, tangent, rad, math.copysign(1.0, k) * N, length / rad)
        m += 1
    keep = [q for q in range(m) if rows[q, 11] > 0.0]
    if len(keep) == 0:
        keep = [0]
    table = np.empty((len(keep), 16))
    cum = np.empty(len(keep) + 1)
    cum[0] = 0.0
    kmax, climb = 0.0, 0.0
    for j in range(len(keep)):
        table[j] = rows[keep[j]]
        cum[j + 1] = cum[j] + table[j, 11]
        kj = 1.0 / table[j, 10] if table[j, 0] == 1.0 else 0.0
        cj = _row_climb(table[j])
        kmax, climb = (kj, cj) if j == 0 else (max(kmax, kj), max(climb, cj))
    return table, cum, kmax, climb


@njit(cache=True)
def _path_nb(start, goal, w, r0, r1, bs, bi):
    """:func:`path` for word ``WORDS[w]`` (branch ``(bs, bi)``, ``bs == 0``: any):
    ``(table, cum, info)``, ``info = (found, w, sign, root index, initial angle, n,
    N, length_2d, length, kappa_max, max_climb)``; ``found == 0`` when the word
    exists on no candidate.

    The candidates are visited by their lower bound (:func:`_order_nb`), those that
    cannot beat the best skipped, and the best is the shortest, the first of equal
    ones in :func:`_planes` order: the choice of :func:`_path_py`."""
    ps, ts, pf, tf = start[:3].copy(), _tangent_nb(start), goal[:3].copy(), _tangent_nb(goal)
    cands = _candidates_nb(ps, ts, pf, tf, r0)
    order, lb = _order_nb(ps, ts, pf, cands, r0)
    best, best_len = -1, 0.0
    best_pl = np.empty(18)
    best_rows = np.empty((0, 6))
    best_l2d = 0.0
    for q in order:
        if bs != 0.0 and (cands[q, 0] != bs or cands[q, 1] != bi):
            continue
        if best >= 0 and lb[q] > best_len:
            continue
        pl = _plane_of(ps, ts, pf, tf, cands[q], r0)
        segs = dubins._word(dubins._frame(pl[15], pl[16], pl[17], 0.0, 0.0, 0.0), w, r0, r1)
        if segs is None:
            continue
        a0, mid, a1 = segs
        t = dubins._TURN_TABLE[w]
        rows2d, cum2d, _, _ = dubins._leg_chain(pl[15], pl[16], pl[17], t[0], t[1], t[2],
                                                a0, mid, a1, r0, r1)
        # _length_3d: the built parts' lengths summed in order
        L = r0 * pl[2] if pl[2] > 0.0 else 0.0
        for j in range(rows2d.shape[0]):
            rr, length = rows2d[j, 3], rows2d[j, 5]
            k = rows2d[j, 4] / rr if rr > 0.0 else 0.0
            if k == 0.0:
                L += length
            else:
                rad = 1.0 / abs(k)
                L += rad * (length / rad)
        if best < 0 or L < best_len or (L == best_len and q < best):
            best, best_len, best_pl, best_rows, best_l2d = q, L, pl, rows2d, cum2d[-1]
    return _finish_nb(start, goal, best_pl, best, w, r0, best_rows, best_l2d)


@njit(cache=True)
def _shortest_nb(start, goal, r, words):
    """:func:`shortest` over the word indices ``words``: as :func:`_path_nb` (the
    first of equal lengths in candidate-major, word-minor order)."""
    ps, ts, pf, tf = start[:3].copy(), _tangent_nb(start), goal[:3].copy(), _tangent_nb(goal)
    cands = _candidates_nb(ps, ts, pf, tf, r)
    order, lb = _order_nb(ps, ts, pf, cands, r)
    best, best_j, best_w, best_len = -1, 0, 0, 0.0
    best_pl = np.empty(18)
    for q in order:
        if best >= 0 and lb[q] > best_len:
            continue
        pl = _plane_of(ps, ts, pf, tf, cands[q], r)
        g = dubins._frame(pl[15], pl[16], pl[17], 0.0, 0.0, 0.0)
        for j in range(words.size):
            w = words[j]
            L2 = dubins._word_len_nb(g, w, r)
            if L2 == math.inf:
                continue
            L = r * pl[2] + L2  # _length_table's value
            if (best < 0 or L < best_len
                    or (L == best_len and (q < best or (q == best and j < best_j)))):
                best, best_j, best_w, best_len, best_pl = q, j, w, L, pl
    if best < 0:
        return _finish_nb(start, goal, best_pl, best, 0, r, np.empty((0, 6)), 0.0)
    pl = best_pl
    segs = dubins._word(dubins._frame(pl[15], pl[16], pl[17], 0.0, 0.0, 0.0), best_w, r, r)
    a0, mid, a1 = (0.0, 0.0, 0.0) if segs is None else segs  # it exists: it was scored
    t = dubins._TURN_TABLE[best_w]
    rows2d, cum2d, _, _ = dubins._leg_chain(pl[15], pl[16], pl[17], t[0], t[1], t[2],
                                            a0, mid, a1, r, r)
    return _finish_nb(start, goal, pl, best, best_w, r, rows2d, cum2d[-1])


@njit(cache=True)
def _length_table_nb(start, goal, r, words, bs, bi):
    """:func:`_length_table` of every candidate (``bs == 0``) or of candidate ``(bs,
    bi)``: rows ``(sign of n, root index, word position, length)`` of the words that
    exist, in its order."""
    ps, ts, pf, tf = start[:3].copy(), _tangent_nb(start), goal[:3].copy(), _tangent_nb(goal)
    cands = _candidates_nb(ps, ts, pf, tf, r)
    out = np.empty((cands.shape[0] * words.size, 4))
    m = 0
    for q in range(cands.shape[0]):
        if bs != 0.0 and (cands[q, 0] != bs or cands[q, 1] != bi):
            continue
        pl = _plane_of(ps, ts, pf, tf, cands[q], r)
        g = dubins._frame(pl[15], pl[16], pl[17], 0.0, 0.0, 0.0)
        for j in range(words.size):
            w = words[j]
            L = dubins._word_len_nb(g, w, r)
            if L < math.inf:
                out[m, 0], out[m, 1], out[m, 2], out[m, 3] = pl[0], pl[1], j, r * pl[2] + L
                m += 1
    return out[:m]


@njit(cache=True)
def _length_columns_nb(start, goal, radii, words):
    """:func:`_length_table_nb` of every candidate at each of ``radii``, as columns:
    ``keys`` (sign of n, root index, word position; as ``int()`` truncates them) in
    the order they first appear, and ``cols[k, n]`` the length of key k at radius n
    (NaN where that word does not exist; the last row of a key at one radius)."""
    tables = [_length_table_nb(start, goal, radii[n], words, 0.0, 0.0)
              for n in range(radii.size)]
    total = 0
    for t in tables:
        total += t.shape[0]
    keys = np.empty((total, 3), np.int64)
    cols = np.full((total, radii.size), np.nan)
    K = 0
    for n in range(radii.size):
        t = tables[n]
        for q in range(t.shape[0]):
            a, b, c = int(t[q, 0]), int(t[q, 1]), int(t[q, 2])
            k = 0
            while k < K and not (keys[k, 0] == a and keys[k, 1] == b and keys[k, 2] == c):
                k += 1
            if k == K:
                keys[K, 0], keys[K, 1], keys[K, 2] = a, b, c
                K += 1
            cols[k, n] = t[q, 3]
    return keys[:K], cols[:K]


@njit(cache=True)
def _via_nb(sx, sy, sz, sh, sc, wx, wy, wz, wh, wc, gx, gy, gz, gh, gc, w, r, r_first, words,
            kappa_max, climb_max, flyable_only):
    """:meth:`Dubins3DFamily.build_via` in one call: the second leg (:func:`_path_nb`,
    word ``w`` at ``r``), its flyability as :meth:`Path.is_flyable` tests it
    (``climb_max < 0``: none), then the first leg (:func:`_shortest_nb` at
    ``r_first``). Returns ``(status, *leg1, *leg2)``: 1 built, 0 no second leg, 2
    second leg not flyable (and ``flyable_only``), 3 no first leg; each leg
    ``(table, cum, info)`` of :func:`_path_nb`, flat."""
    start = np.array((sx, sy, sz, sh, sc))
    wp = np.array((wx, wy, wz, wh, wc))
    goal = np.array((gx, gy, gz, gh, gc))
    t2, c2, i2 = _path_nb(wp, goal, w, r, r, 0.0, 0.0)
    t1, c1, i1 = np.empty((0, 16)), np.zeros(1), np.zeros(16)
    if i2[0] == 0.0:
        return 0, t1, c1, i1, t2, c2, i2
    tol = 1e-9
    kmax, climb = i2[13], i2[14]
    if flyable_only and (kmax > kappa_max * (1 + tol) + tol
                         or (climb_max >= 0.0 and climb > climb_max + tol)):
        return 2, t1, c1, i1, t2, c2, i2
    t1, c1, i1 = _shortest_nb(start, wp, r_first, words)
    # a flat tuple: boxing it costs less than a nest of tuples
    return (1 if i1[0] != 0.0 else 3), t1, c1, i1, t2, c2, i2


@njit(cache=True)
def _tangent_nb(pose):
    """:meth:`Pose3D.tangent` of ``(x, y, z, heading, climb)``."""
    c = math.cos(pose[4])
    t = np.empty(3)
    t[0], t[1], t[2] = c * math.cos(pose[3]), c * math.sin(pose[3]), math.sin(pose[4])
    return t


@njit(cache=True)
def _finish_nb(start, goal, pl, best, w, r0, rows2d, l2d):
    info = np.zeros(16)
    if best < 0:
        return np.empty((0, 16)), np.zeros(1), info
    table, cum, kmax, climb = _build_nb(start, goal, pl, r0, rows2d)
    info[0], info[1], info[2], info[3], info[4] = 1.0, w, pl[0], pl[1], pl[2]
    info[5:8] = pl[3:6]
    info[8:11] = pl[12:15]
    info[11], info[12], info[13], info[14] = l2d, cum[-1], kmax, climb
    return table, cum, info


# --------------------------------------------------------------------------- family


class _Missing(Exception):
    """Internal: a word or branch ceased to exist inside a bracket."""


def _lengths(a: Pose3D, b: Pose3D, r: float, words: tuple[str, ...],
             key: tuple[int, int] | None = None) -> dict[tuple, float]:
    """``_length_table(dict(_planes(a, b, r)), r, words)`` in one compiled call; with
    ``key``, its entries of that candidate only (the others' planes not found)."""
    bs, bi = (0.0, 0.0) if key is None else (float(key[0]), float(key[1]))
    rows = _length_table_nb(np.array(tuple(a)), np.array(tuple(b)), r, dubins._word_indices(words),
                            bs, bi)
    return {((int(sg), int(i)), words[int(j)]): L for sg, i, j, L in rows.tolist()}


def _word_length(a: Pose3D, b: Pose3D, word: str, r: float, key) -> float:
    """Length of ``word`` on initial-arc ``key`` at radius r; raises _Missing."""
    L = _lengths(a, b, r, (word,), key).get((key, word))
    if L is None:
        raise _Missing
    return L


class Dubins3DFamily(RadiusFamily):
    """The 3D Dubins family for the coordinator and the env: CSC words, radius
    in ``[r_min, radius_max]``; lengthening by bracketing + brentq on the radius,
    per word and per initial-arc branch (a word's length jumps when an arc wraps,
    so the shortest path's length is not a function to bisect)."""

    name = "dubins3d"
    dim = 3
    words = CSC_WORDS
    n_grid: int = 65  # radii scanned per (branch, word): the search bound

    def build(self, start, goal, params: dict, limits: Limits) -> Path:
        word, r = self.word_and_radius(params, limits)
        return path(start, goal, word, radius=r)

    def _scan_length(self, start, goal, params: dict, limits: Limits) -> float:
        """:meth:`build`'s length (NaN where it raises or the path is not flyable),
        from the compiled construction's figures without the path object."""
        if type(self).build is not Dubins3DFamily.build:
            return super()._scan_length(start, goal, params, limits)
        try:
            word, r = self.word_and_radius(params, limits)
            a, b = as_pose3d(start, "start"), as_pose3d(goal, "goal")
        except ValueError:
            return math.nan
        info = _path_nb(np.array(tuple(a)), np.array(tuple(b)), dubins.WORDS.index(word),
                        r, r, 0.0, 0.0)[2].tolist()
        if info[0] == 0.0:
            return math.nan
        length, kmax, climb = info[12], info[13], info[14]
        # the Dubins3DPath's is_flyable: its arcs are planar, its torsion 0
        return length if limits.admits(kmax, 0.0, climb) else math.nan

    def shortest(self, start, goal, limits: Limits) -> Path:
        return shortest(start, goal, limits.r_min, words=self.words)

    def build_via(self, start, waypoint, goal, params: dict, limits: Limits,
                  flyable_only: bool = False) -> Dubins3DViaPath:
        """:meth:`Family.build_via` (the same legs, checks, errors and order), each leg
        one compiled call and the result one :class:`Dubins3DViaPath`."""
        word, r = self.word_and_radius(params, limits)
        try:
            w, g = as_pose3d(waypoint, "start"), as_pose3d(goal, "goal")
            s = as_pose3d(start, "start")
        except ValueError:
            # the generic construction's checks, in its order (the second leg first)
            return Family.build_via(self, start, waypoint, goal, params, limits, flyable_only)
        r_first = limits.r_min
        status, *got = _via_nb(s.x, s.y, s.z, s.heading, s.climb,
                                     w.x, w.y, w.z, w.heading, w.climb,
                                     g.x, g.y, g.z, g.heading, g.climb,
                                     dubins.WORDS.index(word), r, r_first,
                                     dubins._word_indices(self.words), limits.kappa_max,
                                     -1.0 if limits.climb_max is None else limits.climb_max,
                                     flyable_only)
        if status == 0:
            raise NoPathError(f"word {word} has no 3D Dubins path with radii {(r, r)} for "
                              "any initial-arc candidate")
        leg2 = _from_kernel(got[3:], (r, r))
        if status == 2:
            raise unflyable_leg(leg2.max_curvature, limits)
        if status == 3:
            raise NoPathError(f"no 3D Dubins path of words {self.words} with radius {r_first}")
        leg1 = _from_kernel(got[:3], (r_first, r_first))
        p = dict(leg2.params)
        p["waypoint"] = tuple(w)
        # the legs PiecewisePath keeps: the non-empty ones (the first if both are empty)
        legs = tuple(q for q in (leg1, leg2) if q._length > 0.0) or (leg1,)
        return Dubins3DViaPath(legs, p)

    def lengthen(self, start, goal, length: float, limits: Limits,
                 rtol: float = 1e-9) -> Path:
        a, b = as_pose3d(start, "start"), as_pose3d(goal, "goal")
        target = check_positive("length", length)
        rtol = check_positive("rtol", rtol)
        radii = geomspace(limits.r_min, limits.radius_max, self.n_grid)
        # the tables of _lengths at every radius, as one column per (branch, word):
        # the same compiled calls, without a dict per radius
        A, B = np.array(tuple(a)), np.array(tuple(b))
        words, widx = self.words, dubins._word_indices(self.words)
        keys, table = _length_columns_nb(A, B, radii, widx)
        cols = {((sg, i), words[j]): table[k] for k, (sg, i, j) in enumerate(keys.tolist())}

        def word_length(r: float, key) -> float:  # _word_length, from A and B
            w1 = dubins._word_indices((key[1],))
            L = None
            for sg, i, _, x in _length_table_nb(A, B, r, w1, float(key[0][0]),
                                                float(key[0][1])).tolist():
                if (int(sg), int(i)) == key[0]:
                    L = x
            if L is None:
                raise _Missing
            return L

        best: Path | None = None
        for key in sorted(cols):  # (branch, word)
            vals = cols[key] - target
            # the intervals with both ends finite and no same-sign product, in one pass
            v0, v1 = vals[:-1], vals[1:]
            for i in np.flatnonzero(np.isfinite(v0) & np.isfinite(v1)
                                    & ~(v0 * v1 > 0.0)).tolist():
                f0 = vals[i]
                if best is not None and radii[i] >= best.params["radius"]:
                    break
                try:
                    r_star = radii[i] if f0 == 0.0 else brentq(
                        lambda r, key=key: word_length(r, key) - target,
                        radii[i], radii[i + 1], xtol=1e-15 * radii[i + 1],
                        rtol=4 * np.finfo(float).eps, maxiter=200)
                    p = path(a, b, key[1], radius=r_star, branch=key[0])
                except (NoPathError, _Missing):
                    continue
                # A sign change across a jump (an arc wrapping) is no root: check.
                if abs(p.length - target) <= rtol * target:
                    if best is None or p.params["radius"] < best.params["radius"]:
                        best = p
                    break
        if best is None:
            raise NoPathError(f"no {self.name} path of length {target:.6g} with a radius in "
                              f"[{limits.r_min:.6g}, {limits.radius_max:.6g}]")
        return best


FAMILY = Dubins3DFamily()
