"""Spatial quintic Pythagorean-hodograph paths (thesis sec. 3.6-3.7, appendices B-C).

A spatial PH quintic has the hodograph ``r'(t) = A(t) i A*(t)`` (thesis eq. 3.6.4)
with the quadratic quaternion polynomial ``A(t) = A0 (1-t)^2 + 2 A1 (1-t) t + A2 t^2``
(eq. 3.6.6), so its parametric speed ``|r'(t)| = |A(t)|^2`` is a polynomial and its
arc length is exact (eq. 3.6.7). First-order Hermite data (end points and end
derivatives) fix the curve up to three free angles (Farouki, al-Kandari & Sakkalis
2002); the end derivatives are the thesis's tangent vectors of eq. 3.7.19, made
scale-free: ``|d0| = m0 |p5 - p0|``, ``|d1| = m5 |p5 - p0|``.

Default for the free angles (curves.md): the data are expressed in a frame whose
x axis is the chord ``p5 - p0`` and ``phi0 = phi1 = phi2 = 0``. The resulting curve
does not depend on how that frame is turned about the chord (a turn of the frame
multiplies every preimage by the same unit quaternion on the right, which leaves
``A i A*`` unchanged), and planar data reproduce the planar PH quintic whose
preimage roots are the principal square roots.

``flyable`` searches the scalings ``(m0, m5)`` for the shortest path meeting the
curvature (and torsion, climb) bounds, as sec. 3.7.1 does by lengthening the end
tangents; when the default angles give none, it tries the other entries of a
fixed table of free angles, :data:`PHI_WORDS`. ``FAMILY`` is the hook for the
coordinator and the env's action codec: its words are that table's entries and
its parameters ``m0, m5``, so every single quintic it returns is rebuilt by
``build`` from ``params["word"], params["m0"], params["m5"]``, i.e. by an env
action. Where no single quintic meets the bounds, ``shortest`` returns a chain of
them along a 3D Dubins guide (:mod:`~unison.planners.chains`), which ``build``
rebuilds from its params but no env action names.

Quaternions are arrays ``(..., 4)`` ordered ``(w, x, y, z)``; vectors ``(..., 3)``.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np
from numba import njit
from scipy.optimize import brentq

from . import chains
from .base import (
    Family,
    Limits,
    NoPathError,
    Path,
    PiecewisePath,
    Pose3D,
    as_pose,
    as_pose3d,
    check_array,
    check_finite,
    check_positive,
    unflyable_leg,
)
from .kernels import step_points, write_rows

__all__ = [
    "FAMILY",
    "COORD_MAX",
    "M_MIN",
    "M_RANGE",
    "PHI_WORDS",
    "PH3DFamily",
    "PH3DPath",
    "PH3DViaPath",
    "flyable",
    "hermite",
    "preimage",
    "qconj",
    "qiq",
    "qmul",
    "qrotate",
]

#: Smallest tangent scaling the family offers, the planar family's (``ph.C_LO``), so
#: that an action means the same in 2D and 3D. With the scale-free scalings, 1 is
#: the chord's own speed; data whose headings differ much from the chord need
#: shorter end tangents. Measured on 150 random pose pairs (kappa_max = tau_max =
#: 0.2, 60^3 box): the shortest flyable paths found with a lower bound of 0.25 or
#: 0.5 agree to 0.05 % of the chord on average, with 1 they are 3.5 % longer.
M_MIN = 0.25
#: Scalings :func:`hermite` accepts: outside, the preimage would over- or underflow.
M_RANGE = (1e-6, 1e6)
#: Largest coordinate magnitude accepted: the curvature's cross products grow as
#: the fourth power of the chord.
COORD_MAX = 1e12

_EPS = float(np.finfo(float).eps)

# Relative floor of the parametric speed below which the hodograph is taken to
# vanish: a cusp, where no tangent exists.
_CUSP_RTOL = 1e-12

# Bernstein (degree 4) -> power basis, rows: power k, columns: Bernstein index.
_B4_TO_POW = np.array([
    [1, 0, 0, 0, 0],
    [-4, 4, 0, 0, 0],
    [6, -12, 6, 0, 0],
    [-4, 12, -12, 4, 0],
    [1, -4, 6, -4, 1],
], dtype=float)


_POW_TO_B4 = np.linalg.inv(_B4_TO_POW)


# --------------------------------------------------------------------------- quaternions


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternion arrays ``(..., 4)`` (thesis app. C.1), broadcast."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a0, a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    b0, b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3
    out[..., 1] = a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2
    out[..., 2] = a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1
    out[..., 3] = a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0
    return out


def qconj(a: np.ndarray) -> np.ndarray:
    """Conjugate ``a*`` of quaternion arrays ``(..., 4)``."""
    a = np.asarray(a, dtype=float)
    return a * np.array([1.0, -1.0, -1.0, -1.0])


def qiq(a: np.ndarray, b: np.ndarray | None = None) -> np.ndarray:
    """Vector part of ``a i b*`` (``(..., 3)``); with ``b`` omitted, ``a i a*``.

    ``a i b* + b i a* = 2 qiq(a, b)``, the symmetric form the Hermite equations and
    the hodograph's Bernstein coefficients use (thesis eq. 3.6.5 for ``a = b``).
    """
    a = np.asarray(a, dtype=float)
    b = a if b is None else np.asarray(b, dtype=float)
    a0, a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    b0, b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape)[:-1] + (3,))
    out[..., 0] = a0 * b0 + a1 * b1 - a2 * b2 - a3 * b3
    out[..., 1] = a0 * b3 + a3 * b0 + a1 * b2 + a2 * b1
    out[..., 2] = a1 * b3 + a3 * b1 - a0 * b2 - a2 * b0
    return out


def qrotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v`` (``(..., 3)``) by the unit quaternion ``q``: ``q v q*``."""
    return np.einsum("...ij,...j->...i", _rotmat(q), np.asarray(v, dtype=float))


def _rotmat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of the unit quaternion ``q`` (``(..., 3, 3)``).

    The matrix form keeps zero components exactly zero (a horizontal vector turned
    about the vertical stays exactly horizontal), which the planar reduction needs.
    """
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def preimage(d: np.ndarray, phi: float | np.ndarray = 0.0) -> np.ndarray:
    """The quaternion ``A(d, phi)`` with ``A i A* = d`` (curves.md, Farouki et al. 2002).

    ``A(d, phi) = sqrt((1+l)|d|/2) (-sin phi + cos phi i + (m cos phi + n sin phi)/(1+l) j
    + (n cos phi - m sin phi)/(1+l) k)`` with ``d/|d| = (l, m, n)``, evaluated as
    ``A(d, 0) (cos phi + i sin phi)`` in a form without the division by ``1 + l``:
    the j, k part is ``sqrt((1-l)|d|/2) (m, n)/|(m, n)|``. This removes the
    singularity at ``l = -1`` (``d`` along ``-x``), where the family is the limit of
    the formula from the direction of ``(m, n)``; exactly at ``l = -1`` the limit
    direction is undefined and ``(m, n)/|(m, n)|`` is taken as ``(1, 0)``, i.e.
    ``A = sqrt|d| j`` (which maps ``i`` to ``-i``). ``d = 0`` gives ``A = 0``.
    """
    d = np.asarray(d, dtype=float)
    x, y, z = np.moveaxis(d, -1, 0)
    # hypot, not sqrt of squares: tiny (m, n) must not underflow into wrong directions.
    r = np.hypot(y, z)
    n = np.hypot(x, r)
    # 1 + l and 1 - l from whichever side does not cancel: (1+l)(1-l) = r^2/n^2.
    big = n + np.abs(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        small = np.where(big > 0.0, r * (r / big), 0.0)
    one_plus = np.where(x >= 0.0, big, small)  # n (1 + l)
    one_minus = np.where(x >= 0.0, small, big)  # n (1 - l)
    safe_r = np.where(r > 0.0, r, 1.0)
    cy = np.where(r > 0.0, y / safe_r, 1.0)
    cz = np.where(r > 0.0, z / safe_r, 0.0)
    v = np.sqrt(0.5 * one_plus)
    c = np.sqrt(0.5 * one_minus)
    a = np.stack([np.zeros_like(v), v, c * cy, c * cz], axis=-1)
    phi = np.asarray(phi, dtype=float)
    if np.any(phi != 0.0):
        rot = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi), np.zeros_like(phi)], -1)
        a = qmul(a, rot)
    return a


# --------------------------------------------------------------------------- polynomials


def _horner(coef: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Evaluate power-basis coefficients ``coef`` (``(k, c)``, constant first) at ``t``
    (``(n,)``): ``(n, c)``, as one matrix product with the powers of ``t``."""
    return _powers(t, coef.shape[0]) @ coef


def _powers(t: np.ndarray, k: int) -> np.ndarray:
    """``(n, k)`` matrix of ``t**j``, ``j < k``."""
    return np.cumprod(np.concatenate([np.ones((t.size, 1)),
                                      np.repeat(t[:, None], k - 1, axis=1)], axis=1), axis=1)


def _shape_rows(D: np.ndarray, S, tau: bool = True):
    """Curvature, torsion (None unless ``tau``), sin(climb) and the speed from the rows
    ``D[0:9]`` = ``r', r'', r'''`` (components first: ``(9, ...)``); ``S`` is the
    largest Bernstein coefficient norm of ``r', r'', r'''`` (scalar or broadcast).

    Curvature ``|r' x r''| / |r'|^3``, torsion ``(r' x r'') . r''' / |r' x r''|^2``
    (thesis eq. A.2.1-A.2.2). Where double precision cannot determine the torsion
    to ``1e-6 / |r'|`` nor to 1e-6 of its value (a straight piece, an inflection, a
    planar curve) it is reported as 0; see the comment below for the rounding model.
    """
    x1, y1, z1, x2, y2, z2 = D[0], D[1], D[2], D[3], D[4], D[5]
    cx = y1 * z2 - z1 * y2
    cy = z1 * x2 - x1 * z2
    cz = x1 * y2 - y1 * x2
    cr2 = cx * cx + cy * cy + cz * cz
    sp2 = x1 * x1 + y1 * y1 + z1 * z1
    sp = np.sqrt(sp2)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.sqrt(cr2) / (sp2 * sp)
        sin_climb = z1 / sp
        if not tau:
            return kappa, None, sin_climb, sp
        # Torsion is taken as determined where the rounding of its numerator, about
        # eps S^3 with S the largest Bernstein coefficient of r', r'', r''' (rounding
        # of the coefficients, not only of this evaluation: data planar in a tilted
        # plane give a curve planar only to ~eps), moves it by less than 1e-6 / |r'|
        # (|r'| is the length scale, t spanning [0, 1]) or by less than 1e-6 of its
        # value (with r' x r'' itself accurate to 1e-6). Elsewhere (a straight piece,
        # an inflection, a planar curve) it is 0.
        num = cx * D[6] + cy * D[7] + cz * D[8]
        noise = _EPS * S * S
        ok = ((cr2 > 1e6 * noise * S * sp)
              | ((np.abs(num) > 1e6 * noise * S) & (cr2 > 4e12 * noise * noise)))
        torsion = np.where(ok, num / np.where(ok, cr2, 1.0), 0.0)
    return kappa, torsion, sin_climb, sp


def _pow_rows(t: np.ndarray) -> np.ndarray:
    """``(5, n)`` rows ``t**j``, ``j < 5`` (the product order of :func:`_powers`)."""
    P = np.empty((5, t.size))
    P[0] = 1.0
    P[1] = t
    np.multiply(t, t, out=P[2])
    np.multiply(P[2], t, out=P[3])
    np.multiply(P[3], t, out=P[4])
    return P


def _bern_rows(t: np.ndarray) -> np.ndarray:
    """``(3, n, 5)``: values of ``r', r'', r'''`` at ``t`` from the Bernstein coefficients
    ``h`` of ``r'`` (the power-basis derivatives folded in)."""
    P = _pow_rows(t).T
    P1 = np.zeros_like(P)
    P2 = np.zeros_like(P)
    P1[:, 1:] = P[:, :4] * np.arange(1, 5)
    P2[:, 2:] = P[:, :3] * (np.arange(2, 5) * np.arange(1, 4))
    return np.stack([P @ _B4_TO_POW, P1 @ _B4_TO_POW, P2 @ _B4_TO_POW])


def _bern_norm_rows() -> np.ndarray:
    """``(15, 5)``: the degree-4 Bernstein coefficients of ``r', r'', r'''`` whose largest
    norm is ``S`` of :func:`_shape_rows`, as a linear map of ``h`` (``r'``: h itself;
    ``r'', r'''``: their power coefficients re-expanded in the degree-4 basis)."""
    D1 = np.diag(np.arange(1.0, 5.0), 1)  # power coefficients of the derivative
    return np.concatenate([np.eye(5), _POW_TO_B4 @ D1 @ _B4_TO_POW,
                           _POW_TO_B4 @ D1 @ D1 @ _B4_TO_POW])



# --------------------------------------------------------------------------- Hermite core


# The scalar forms below serve one path (a few floats): math on tuples costs a few
# microseconds where the array forms cost tens in numpy's per-call overhead. They
# are the array formulas term by term, in the same order.


def _pre_s(x: float, y: float, z: float, phi: float = 0.0) -> tuple:
    """:func:`preimage` of one vector ``(x, y, z)``, as a tuple ``(w, x, y, z)``."""
    r = math.hypot(y, z)
    n = math.hypot(x, r)
    big = n + abs(x)
    small = r * (r / big) if big > 0.0 else 0.0
    one_plus, one_minus = (big, small) if x >= 0.0 else (small, big)
    cy, cz = (y / r, z / r) if r > 0.0 else (1.0, 0.0)
    v = math.sqrt(0.5 * one_plus)
    c = math.sqrt(0.5 * one_minus)
    a1, a2, a3 = v, c * cy, c * cz
    if phi != 0.0:
        # A(d, 0) (cos phi + i sin phi), the product of qmul with a0 = 0
        co, si = math.cos(phi), math.sin(phi)
        return (-a1 * si, a1 * co, a2 * co + a3 * si, a3 * co - a2 * si)
    return (0.0, a1, a2, a3)


def _qiq_s(a, b) -> tuple:
    """:func:`qiq` of two quaternion tuples (symmetric in ``a, b``)."""
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return (a0 * b0 + a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b3 + a3 * b0 + a1 * b2 + a2 * b1,
            a1 * b3 + a3 * b1 - a0 * b2 - a2 * b0)


def _qmul_s(a, b) -> tuple:
    """:func:`qmul` of two quaternion tuples."""
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


def _dot4(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


def _rotmat_s(q) -> tuple:
    """:func:`_rotmat` of one quaternion tuple, rows as tuples."""
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def _hermite_s(t0, t1, m0: float, m5: float, phi) -> tuple:
    """Preimages ``A0, A1, A2`` (tuples) for unit chord ``(1, 0, 0)`` and unit end
    tangents ``t0, t1`` (frame coordinates), scalings ``m0, m5``.

    Farouki, al-Kandari & Sakkalis 2002: ``A0 = A(d0, phi0)``, ``A2 = A(d1, phi2)``,
    ``alpha = 120 (p5 - p0) - 15 (d0 + d1) + 5 (A0 i A2* + A2 i A0*)``,
    ``A1 = -3/4 (A0 + A2) + 1/4 A(alpha, phi1)``.
    """
    d0 = (m0 * t0[0], m0 * t0[1], m0 * t0[2])
    d1 = (m5 * t1[0], m5 * t1[1], m5 * t1[2])
    A0 = _pre_s(d0[0], d0[1], d0[2], phi[0])
    A2 = _pre_s(d1[0], d1[1], d1[2], phi[2])
    w = _qiq_s(A0, A2)
    B = _pre_s(-15.0 * (d0[0] + d1[0]) + 10.0 * w[0] + 120.0,
               -15.0 * (d0[1] + d1[1]) + 10.0 * w[1],
               -15.0 * (d0[2] + d1[2]) + 10.0 * w[2], phi[1])
    A1 = tuple(-0.75 * (A0[k] + A2[k]) + 0.25 * B[k] for k in range(4))
    return A0, A1, A2


def _pose_vals(p: Any, name: str) -> tuple:
    """``(x, y, z, heading, climb)`` of a pose; arrays and tuples of five finite floats
    (the env's and the waypoints') skip :class:`Pose3D`'s checks, anything else gets
    them and their messages."""
    if isinstance(p, Pose3D):
        return (p.x, p.y, p.z, p.heading, p.climb)
    vals = None
    if type(p) is np.ndarray and p.shape == (5,) and p.dtype == np.float64:
        vals = p.tolist()
    elif type(p) is tuple and len(p) == 5 and all(type(v) is float for v in p):
        vals = p
    if vals is not None and math.isfinite(sum(vals)) and abs(vals[4]) < math.pi / 2:
        return tuple(vals)
    a = as_pose3d(p, name)
    return (a.x, a.y, a.z, a.heading, a.climb)


def _data(start, goal):
    """Chord frame of a start/goal pair: ``p0, p5, c, q, R, t0, t1`` (tuples; ``R``
    the rotation of ``q`` by rows, ``t0, t1`` the unit end tangents in the frame)."""
    a = _pose_vals(start, "start")
    b = _pose_vals(goal, "goal")
    p0, p5 = a[:3], b[:3]
    m_a = max(abs(p0[0]), abs(p0[1]), abs(p0[2]))
    m_b = max(abs(p5[0]), abs(p5[1]), abs(p5[2]))
    for name, p, m in (("start", p0, m_a), ("goal", p5, m_b)):
        if m > COORD_MAX:
            raise ValueError(f"{name} position must lie within {COORD_MAX:g} of the origin "
                             f"in each coordinate, got {tuple(np.array(p))}")
    chord = (p5[0] - p0[0], p5[1] - p0[1], p5[2] - p0[2])
    c = math.sqrt(chord[0] * chord[0] + chord[1] * chord[1] + chord[2] * chord[2])
    if not c > 1e-12 * max(1.0, m_a, m_b):
        raise NoPathError("start and goal positions coincide: a PH quintic needs a "
                          "non-zero chord p5 - p0")
    q = _qmul_s(_pre_s(chord[0] / c, chord[1] / c, chord[2] / c), (0.0, -1.0, 0.0, 0.0))
    R = _rotmat_s(q)

    def to_frame(h: float, g: float) -> tuple:
        cg = math.cos(g)
        v = (cg * math.cos(h), cg * math.sin(h), math.sin(g))
        return tuple(R[0][j] * v[0] + R[1][j] * v[1] + R[2][j] * v[2] for j in range(3))

    return p0, p5, c, q, R, to_frame(a[3], a[4]), to_frame(b[3], b[4])


def _scaling(name: str, value: Any) -> float:
    if type(value) is float and M_RANGE[0] <= value <= M_RANGE[1]:
        return value  # what the checks below return for it (NaN fails the test)
    v = check_positive(name, value)
    if not M_RANGE[0] <= v <= M_RANGE[1]:
        raise ValueError(f"{name} must lie in [{M_RANGE[0]:g}, {M_RANGE[1]:g}], got {value!r}")
    return v


def _check_phi(phi) -> tuple[float, float, float]:
    if id(phi) in _PHI_IDS:  # a table entry itself (build's words): three floats
        return phi
    try:
        vals = tuple(check_finite("phi", v) for v in phi)
    except TypeError:
        raise ValueError(f"phi must be three finite angles (phi0, phi1, phi2), "
                         f"got {phi!r}") from None
    if len(vals) != 3:
        raise ValueError(f"phi must be three finite angles (phi0, phi1, phi2), got {phi!r}")
    return vals  # type: ignore[return-value]


def _golden(f, a: np.ndarray, b: np.ndarray, iters: int) -> np.ndarray:
    """Maximizer of ``f`` (vectorized: one bracket ``[a_i, b_i]`` per entry) by
    ``iters`` golden-section steps; unimodal ``f`` assumed on each bracket."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = a.astype(float).copy(), b.astype(float).copy()
    x1, x2 = b - g * (b - a), a + g * (b - a)
    f1, f2 = f(x1), f(x2)
    for _ in range(iters):
        left = f1 >= f2  # the maximum lies in [a, x2]
        b = np.where(left, x2, b)
        a = np.where(left, a, x1)
        xn = np.where(left, b - g * (b - a), a + g * (b - a))
        fn = f(xn)
        x1, x2 = np.where(left, xn, x2), np.where(left, x1, xn)
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
    return np.where(f1 >= f2, x1, x2)


# --------------------------------------------------------------------------- compiled kernels
# The scalar formulas of this module, compiled (numba, cached on disk): the scaling
# search screens hundreds of candidate curves per call, and every path is checked
# and sampled at hundreds of parameters, where numpy's per-call overhead on the
# small arrays dominated. Each loop body is the array code's arithmetic, per element.


@njit(cache=True, error_model="numpy")
def _pre_nb(x, y, z, phi):
    """:func:`_pre_s`, compiled."""
    r = math.hypot(y, z)
    n = math.hypot(x, r)
    big = n + abs(x)
    small = r * (r / big) if big > 0.0 else 0.0
    if x >= 0.0:
        one_plus, one_minus = big, small
    else:
        one_plus, one_minus = small, big
    if r > 0.0:
        cy, cz = y / r, z / r
    else:
        cy, cz = 1.0, 0.0
    v = math.sqrt(0.5 * one_plus)
    c = math.sqrt(0.5 * one_minus)
    a1, a2, a3 = v, c * cy, c * cz
    if phi != 0.0:
        co, si = math.cos(phi), math.sin(phi)
        return -a1 * si, a1 * co, a2 * co + a3 * si, a3 * co - a2 * si
    return 0.0, a1, a2, a3


@njit(cache=True, error_model="numpy")
def _qiq_nb(a, b):
    return (a[0] * b[0] + a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[3] + a[3] * b[0] + a[1] * b[2] + a[2] * b[1],
            a[1] * b[3] + a[3] * b[1] - a[0] * b[2] - a[2] * b[0])


@njit(cache=True, error_model="numpy")
def _dot_nb(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]


@njit(cache=True, error_model="numpy")
def _sigma_above_nb(sig, thr):
    """True when the degree-4 Bernstein polynomial ``sig`` exceeds ``thr`` on all of
    ``[0, 1]``, proved by its coefficients (a convex combination of them bounds it
    below) on halves found by de Casteljau subdivision, at most 10 levels deep;
    False when not proved (a value at or below ``thr``, or too deep)."""
    stack = np.empty((64, 5))
    depth = np.empty(64, dtype=np.int64)
    stack[0] = sig
    depth[0] = 0
    top = 1
    while top > 0:
        top -= 1
        b = stack[top].copy()
        d = depth[top]
        lo = b[0]
        for k in range(1, 5):
            if b[k] < lo:
                lo = b[k]
        if lo > thr:
            continue
        if b[0] <= thr or b[4] <= thr or d >= 10 or top + 2 > 64:
            return False
        # de Casteljau at 1/2: left half's coefficients on the left edge of the
        # triangle, right half's on the right.
        left = np.empty(5)
        right = np.empty(5)
        for j in range(5):
            left[j] = b[0]
            right[4 - j] = b[4 - j]
            for k in range(4 - j):
                b[k] = 0.5 * (b[k] + b[k + 1])
        stack[top] = left
        depth[top] = d + 1
        stack[top + 1] = right
        depth[top + 1] = d + 1
        top += 2
    return True


@njit(cache=True, error_model="numpy")
def _setup_nb(A):
    """One path's coefficients from its preimage ``A`` (``(3, 4)``): Bernstein ``h``
    of r' and ``sigma`` of |r'| (thesis eq. 3.6.5, ``Pjk = vec(Aj i Ak*)``), the power
    coefficients ``C`` (``(5, 9)``: the first three derivatives side by side, missing
    high powers zero), the evaluation rows ``M`` (``(12, 5)``: ``C`` transposed,
    then the integrated hodograph), the torsion noise scale ``S`` of :func:`_shape_rows`
    (the largest norm of the degree-4 Bernstein coefficients of r', r'', r'''), the
    power coefficients of sigma and of s(t), and the length."""
    A0, A1, A2 = A[0], A[1], A[2]
    h = np.empty((5, 3))
    _hodo_nb(A0, A1, A2, _qiq_nb(A0, A2), h)
    sig = np.empty(5)
    sig[0] = _dot_nb(A0, A0)
    sig[1] = _dot_nb(A0, A1)
    sig[2] = (_dot_nb(A0, A2) + 2.0 * _dot_nb(A1, A1)) / 3.0
    sig[3] = _dot_nb(A1, A2)
    sig[4] = _dot_nb(A2, A2)
    B = _B4_TO_POW
    C = np.zeros((5, 9))
    for k in range(5):
        for j in range(3):
            C[k, j] = (B[k, 0] * h[0, j] + B[k, 1] * h[1, j] + B[k, 2] * h[2, j]
                       + B[k, 3] * h[3, j] + B[k, 4] * h[4, j])
    for k in range(4):
        for j in range(3):
            C[k, 3 + j] = C[k + 1, j] * (k + 1.0)
    for k in range(3):
        for j in range(3):
            C[k, 6 + j] = C[k + 1, 3 + j] * (k + 1.0)
    M = np.empty((12, 5))
    for r in range(9):
        for k in range(5):
            M[r, k] = C[k, r]
    for j in range(3):
        for k in range(5):
            M[9 + j, k] = C[k, j] / (k + 1.0)
    W = _POW_TO_B4
    s2 = 0.0
    for k in range(5):
        for g in range(3):
            q2 = 0.0
            for j in range(3):
                c = 3 * g + j
                v = (W[k, 0] * C[0, c] + W[k, 1] * C[1, c] + W[k, 2] * C[2, c]
                     + W[k, 3] * C[3, c] + W[k, 4] * C[4, c])
                q2 += v * v
            s2 = max(s2, q2)
    sp = np.empty(5)
    spw = np.empty(6)
    spw[0] = 0.0
    for k in range(5):
        sp[k] = (B[k, 0] * sig[0] + B[k, 1] * sig[1] + B[k, 2] * sig[2]
                 + B[k, 3] * sig[3] + B[k, 4] * sig[4])
        spw[k + 1] = sp[k] / (k + 1.0)
    # s(t): Bernstein coefficients (1/5) cumulative sums of sigma_k (degree 5).
    length = ((((sig[0] + sig[1]) + sig[2]) + sig[3]) + sig[4]) / 5.0
    return h, sig, C, M, math.sqrt(s2), sp, spw, length


@njit(cache=True, error_model="numpy")
def _cands_nb(t0, t1, phi, m0, m5):
    """Bernstein coefficients ``(K, 5, 3)`` of the frame hodographs of the candidates
    ``m0, m5`` (``(K,)``) with free angles ``phi`` (``(K, 3)``), and their frame
    lengths: :func:`_hermite_s` and the hodograph (thesis eq. 3.6.5) per candidate."""
    K = m0.shape[0]
    H = np.empty((K, 5, 3))
    flen = np.empty(K)
    for k in range(K):
        A0 = _end_pre_nb(t0, m0[k], phi[k, 0])
        A2 = _end_pre_nb(t1, m5[k], phi[k, 2])
        A1, w, flen[k] = _mid_pre_nb(t0, t1, m0[k], m5[k], A0, A2, phi[k, 1])
        _hodo_nb(A0, A1, A2, w, H[k])
    return H, flen


@njit(cache=True, error_model="numpy")
def _end_pre_nb(t, m, phi):
    """An end preimage of :func:`_hermite_s`, ``A(m t, phi)``."""
    return _pre_nb(m * t[0], m * t[1], m * t[2], phi)


@njit(cache=True, error_model="numpy")
def _mid_pre_nb(t0, t1, m0, m5, A0, A2, phi1):
    """The middle preimage ``A1`` of :func:`_hermite_s` from the end ones, with
    ``w = qiq(A0, A2)`` and the frame length (thesis eq. 3.6.7) of the curve."""
    d0x, d0y, d0z = m0 * t0[0], m0 * t0[1], m0 * t0[2]
    d1x, d1y, d1z = m5 * t1[0], m5 * t1[1], m5 * t1[2]
    w = _qiq_nb(A0, A2)
    B = _pre_nb(-15.0 * (d0x + d1x) + 10.0 * w[0] + 120.0,
                -15.0 * (d0y + d1y) + 10.0 * w[1],
                -15.0 * (d0z + d1z) + 10.0 * w[2], phi1)
    A1 = (-0.75 * (A0[0] + A2[0]) + 0.25 * B[0], -0.75 * (A0[1] + A2[1]) + 0.25 * B[1],
          -0.75 * (A0[2] + A2[2]) + 0.25 * B[2], -0.75 * (A0[3] + A2[3]) + 0.25 * B[3])
    flen = (_dot_nb(A0, A0) + _dot_nb(A0, A1)
            + (_dot_nb(A0, A2) + 2.0 * _dot_nb(A1, A1)) / 3.0
            + _dot_nb(A1, A2) + _dot_nb(A2, A2)) / 5.0
    return A1, w, flen


@njit(cache=True, error_model="numpy")
def _hodo_nb(A0, A1, A2, w, H):
    """Bernstein coefficients of the hodograph (thesis eq. 3.6.5) into ``H`` (5, 3)."""
    P00, P01, P11 = _qiq_nb(A0, A0), _qiq_nb(A0, A1), _qiq_nb(A1, A1)
    P12, P22 = _qiq_nb(A1, A2), _qiq_nb(A2, A2)
    for j in range(3):
        H[0, j] = P00[j]
        H[1, j] = P01[j]
        H[2, j] = (w[j] + 2.0 * P11[j]) / 3.0
        H[3, j] = P12[j]
        H[4, j] = P22[j]


@njit(cache=True, error_model="numpy")
def _cross_nb(x1, y1, z1, x2, y2, z2):
    """``r' x r''`` and its squared norm, as :func:`_shape_rows` forms them."""
    cx = y1 * z2 - z1 * y2
    cy = z1 * x2 - x1 * z2
    cz = x1 * y2 - y1 * x2
    return cx, cy, cz, cx * cx + cy * cy + cz * cz


@njit(cache=True, error_model="numpy")
def _abs_tau_nb(cx, cy, cz, cr2, sp, x3, y3, z3, S):
    """|torsion| from ``r' x r''`` (:func:`_cross_nb`), ``|r'|`` and the third
    derivative, 0 where :func:`_shape_rows` counts it undetermined (``S`` its
    noise scale)."""
    num = cx * x3 + cy * y3 + cz * z3
    noise = _EPS * S * S
    ok = ((cr2 > 1e6 * noise * S * sp)
          or ((abs(num) > 1e6 * noise * S) and (cr2 > 4e12 * noise * noise)))
    return abs(num / cr2) if ok else 0.0


@njit(cache=True, error_model="numpy")
def _erow_nb(E, d, i, h, j):
    """Component ``j`` of derivative ``d`` (0: first, 1: second, 2: third) at the screen's
    parameter ``i`` from the Bernstein coefficients ``h``."""
    return (E[d, i, 0] * h[0, j] + E[d, i, 1] * h[1, j] + E[d, i, 2] * h[2, j]
            + E[d, i, 3] * h[3, j] + E[d, i, 4] * h[4, j])


@njit(cache=True, error_model="numpy")
def _ratio_nb(h, fl, E, order, NR, R2, kc, tc, smax, full):
    """Screen ratio (:meth:`_Problem.screen`) of one frame hodograph ``h`` (``(5, 3)``
    Bernstein, frame length ``fl``): :func:`_shape_rows` at the parameters of ``E``
    (``(3, n, 5)``: r', r'', r''' from ``h``), visited in ``order``. ``kc``, ``tc``:
    the curvature and torsion bounds times the chord (``tc <= 0``: none); ``smax``:
    sin climb_max (``<= 0``: none). Without ``full`` the visit stops at the first
    parameter with ratio > 1 (the ratio returned then only exceeds 1)."""
    n = E.shape[1]
    tau = tc > 0.0
    S = 0.0
    if tau:
        s2 = 0.0
        for r in range(NR.shape[0]):
            q2 = 0.0
            for j in range(3):
                v = (NR[r, 0] * h[0, j] + NR[r, 1] * h[1, j] + NR[r, 2] * h[2, j]
                     + NR[r, 3] * h[3, j] + NR[r, 4] * h[4, j])
                q2 += v * v
            s2 = max(s2, q2)
        S = math.sqrt(s2)
    best = 0.0
    for ii in range(n):
        # scalars, not a scratch array: a failing candidate is decided in a few
        # samples, where an allocation per call was most of the cost
        i = order[ii]
        x1, y1, z1 = _erow_nb(E, 0, i, h, 0), _erow_nb(E, 0, i, h, 1), _erow_nb(E, 0, i, h, 2)
        x2, y2, z2 = _erow_nb(E, 1, i, h, 0), _erow_nb(E, 1, i, h, 1), _erow_nb(E, 1, i, h, 2)
        cx, cy, cz, cr2 = _cross_nb(x1, y1, z1, x2, y2, z2)
        sp2 = x1 * x1 + y1 * y1 + z1 * z1
        sp = math.sqrt(sp2)
        if not sp > 1e-9 * fl:
            return np.inf
        r = (math.sqrt(cr2) / (sp2 * sp)) / kc
        if tau:
            t = _abs_tau_nb(cx, cy, cz, cr2, sp, _erow_nb(E, 2, i, h, 0), _erow_nb(E, 2, i, h, 1),
                            _erow_nb(E, 2, i, h, 2), S) / tc
            if t > r or not t == t:
                r = t
        if smax > 0.0:
            z = abs(x1 * R2[0] + y1 * R2[1] + z1 * R2[2]) / sp / smax
            if z > r or not z == z:
                r = z
        if not r == r:
            return np.inf
        if r > best:
            best = r
            if not full and best > 1.0:
                return best
    return best if math.isfinite(best) else np.inf


@njit(cache=True, error_model="numpy")
def _screen_nb(t0, t1, phi, m0, m5, E, order, NR, R2, kc, tc, smax):
    """Frame lengths and screen ratios of the candidates (:func:`_cands_nb`,
    :func:`_ratio_nb`, full)."""
    H, flen = _cands_nb(t0, t1, phi, m0, m5)
    ratio = np.empty(m0.shape[0])
    for k in range(m0.shape[0]):
        ratio[k] = _ratio_nb(H[k], flen[k], E, order, NR, R2, kc, tc, smax, True)
    return flen, ratio


@njit(cache=True, error_model="numpy")
def _next_ok_nb(H, flen, ranked, pos, done, ok, E, order, NR, R2, kc, tc, smax):
    """The first position ``>= pos`` in ``ranked`` (candidate indices, shortest first)
    whose candidate passes the screen (ratio <= 1), or -1; verdicts are computed
    only for the candidates visited and kept in ``done``, ``ok``."""
    for p in range(pos, ranked.shape[0]):
        k = ranked[p]
        if not done[k]:
            ok[k] = _ratio_nb(H[k], flen[k], E, order, NR, R2, kc, tc, smax, False) <= 1.0
            done[k] = True
        if ok[k]:
            return p
    return -1


@njit(cache=True, error_model="numpy")
def _eval_nb(M, t, D):
    """Rows of ``M`` (power coefficients, ``(m, 5)``) at ``t`` into ``D`` (``(m,)``),
    the powers formed as :func:`_pow_rows` does."""
    t2 = t * t
    t3 = t2 * t
    t4 = t3 * t
    for r in range(M.shape[0]):
        D[r] = M[r, 0] + M[r, 1] * t + M[r, 2] * t2 + M[r, 3] * t3 + M[r, 4] * t4


@njit(cache=True, error_model="numpy")
def _quantity_nb(M, S, q, t, D):
    """Curvature (q = 0), |torsion| (1) or |sin climb| (2) at ``t`` (:func:`_shape_rows`)."""
    _eval_nb(M, t, D)
    x1, y1, z1 = D[0], D[1], D[2]
    sp2 = x1 * x1 + y1 * y1 + z1 * z1
    sp = math.sqrt(sp2)
    if q == 2:
        return abs(z1 / sp)
    cx, cy, cz, cr2 = _cross_nb(x1, y1, z1, D[3], D[4], D[5])
    if q == 0:
        return math.sqrt(cr2) / (sp2 * sp)
    return _abs_tau_nb(cx, cy, cz, cr2, sp, D[6], D[7], D[8], S)


# The exact check's samples, and every 32nd of them (both ends among them), the
# screen that refuses most unflyable legs before the rest are taken.
_GRID_T = np.linspace(0.0, 1.0, 1025)
_GRID_SCREEN = _GRID_T[::32].copy()


@njit(cache=True, error_model="numpy")
def _kappa_rows_nb(M, tg, v):
    """Curvatures at the parameters ``tg`` into ``v``: :func:`_quantity_nb` with
    ``q = 0``, the same operations in the same order, but only the rows of r' and
    r'' and in a loop without calls or stores between samples, which the compiler
    vectorizes (the 1025 samples of every exact check were most of a replan)."""
    a0, a1, a2, a3, a4 = M[0, 0], M[0, 1], M[0, 2], M[0, 3], M[0, 4]
    b0, b1, b2, b3, b4 = M[1, 0], M[1, 1], M[1, 2], M[1, 3], M[1, 4]
    c0, c1, c2, c3, c4 = M[2, 0], M[2, 1], M[2, 2], M[2, 3], M[2, 4]
    d0, d1, d2, d3, d4 = M[3, 0], M[3, 1], M[3, 2], M[3, 3], M[3, 4]
    e0, e1, e2, e3, e4 = M[4, 0], M[4, 1], M[4, 2], M[4, 3], M[4, 4]
    f0, f1, f2, f3, f4 = M[5, 0], M[5, 1], M[5, 2], M[5, 3], M[5, 4]
    for i in range(tg.shape[0]):
        t = tg[i]
        t2 = t * t
        t3 = t2 * t
        t4 = t3 * t
        x1 = a0 + a1 * t + a2 * t2 + a3 * t3 + a4 * t4
        y1 = b0 + b1 * t + b2 * t2 + b3 * t3 + b4 * t4
        z1 = c0 + c1 * t + c2 * t2 + c3 * t3 + c4 * t4
        x2 = d0 + d1 * t + d2 * t2 + d3 * t3 + d4 * t4
        y2 = e0 + e1 * t + e2 * t2 + e3 * t3 + e4 * t4
        z2 = f0 + f1 * t + f2 * t2 + f3 * t3 + f4 * t4
        cx = y1 * z2 - z1 * y2
        cy = z1 * x2 - x1 * z2
        cz = x1 * y2 - y1 * x2
        cr2 = cx * cx + cy * cy + cz * cz
        sp2 = x1 * x1 + y1 * y1 + z1 * z1
        v[i] = math.sqrt(cr2) / (sp2 * math.sqrt(sp2))


@njit(cache=True, error_model="numpy")
def _refined_max_nb(M, S, tg, q):
    """:meth:`PH3DPath._refined_max` of one quantity, per local maximum of the samples
    ``tg`` (each refinement is independent of the others).

    Curvature takes one pass over its samples instead of two: the first
    occurrence of the largest sample is a local maximum, so without NaN the
    largest of the local maxima is the largest sample; the refinements then run
    as in :func:`_refined_max_gen_nb`, which NaN samples fall back to."""
    if q != 0:
        return _refined_max_gen_nb(M, S, tg, q)
    n = tg.shape[0]
    v = np.empty(n)
    _kappa_rows_nb(M, tg, v)
    idx = np.empty(n, dtype=np.int64)
    m = 0
    best = -np.inf
    prev = -np.inf
    for i in range(n):
        x = v[i]
        if not x == x:
            return _refined_max_gen_nb(M, S, tg, q)
        if x > prev and x >= (v[i + 1] if i + 1 < n else -np.inf):
            idx[m] = i
            m += 1
            if x > best:
                best = x
        prev = x
    D = np.empty(M.shape[0])
    for j in range(m):
        best = _refine_nb(M, S, tg, q, v, idx[j], best, D)
    return best


@njit(cache=True, error_model="numpy")
def _refined_max_gen_nb(M, S, tg, q):
    """:func:`_refined_max_nb` with a general sample loop and two passes."""
    n = tg.shape[0]
    D = np.empty(M.shape[0])
    v = np.empty(n)
    if q == 0:
        _kappa_rows_nb(M, tg, v)
    else:
        for i in range(n):
            v[i] = _quantity_nb(M, S, q, tg[i], D)
    best = v[0]
    for i in range(1, n):
        if v[i] > best:
            best = v[i]
    for i in range(n):
        left = v[i - 1] if i > 0 else -np.inf
        right = v[i + 1] if i + 1 < n else -np.inf
        if not (v[i] > left and v[i] >= right):
            continue
        best = _refine_nb(M, S, tg, q, v, i, best, D)
    return best


@njit(cache=True, error_model="numpy")
def _refine_nb(M, S, tg, q, v, i, best, D):
    """The refinement of the local maximum at sample ``i`` (see
    :meth:`PH3DPath._refined_max`): ``best`` raised by every value evaluated."""
    n = tg.shape[0]
    t = tg[i]
    f0 = v[i]
    h = 1.0 / (n - 1)
    for _ in range(4):
        tm, tp = max(t - h, 0.0), min(t + h, 1.0)
        fm = _quantity_nb(M, S, q, tm, D)
        fp = _quantity_nb(M, S, q, tp, D)
        fmp = max(fm, fp)
        best = max(best, max(fmp, f0))
        # Vertex of the parabola through (tm, fm), (t, f0), (tp, fp).
        hm, hp = t - tm, tp - t
        sm = (f0 - fm) / hm
        sp = (fp - f0) / hp
        curv = (sp - sm) / (0.5 * (hm + hp))
        slope = 0.5 * (sm + sp) - 0.25 * curv * (hp - hm)
        step = -slope / curv
        if math.isfinite(step) and curv < 0.0 and abs(step) <= 2.0 * h:
            t = t + step
        elif fmp > f0:
            t = tm if fm >= fp else tp
        t = min(max(t, 0.0), 1.0)
        f0 = _quantity_nb(M, S, q, t, D)
        best = max(best, f0)
        h /= 8.0
    return best


@njit(cache=True, error_model="numpy")
def _t_of_s_nb(spw, sp, t_tab, s_tab, s, tol):
    """:meth:`PH3DPath._t_of_s` per arc length (a point's iterate stops changing once
    it has converged, so the per-point loop is the array loop)."""
    n = s.shape[0]
    out = np.empty(n)
    m = s_tab.shape[0]
    for q in range(n):
        sq = s[q]
        # searchsorted(s_tab, sq, "right") - 1, clipped to [0, m - 2]
        lo_i, hi_i = 0, m
        while lo_i < hi_i:
            mid = (lo_i + hi_i) // 2
            if s_tab[mid] <= sq:
                lo_i = mid + 1
            else:
                hi_i = mid
        j = min(max(lo_i - 1, 0), m - 2)
        lo, hi = t_tab[j], t_tab[j + 1]
        w = s_tab[j + 1] - s_tab[j]
        frac = (sq - s_tab[j]) / w if w > 0.0 else 0.0
        t = lo + frac * (hi - lo)
        for _ in range(30):
            f = ((((spw[5] * t + spw[4]) * t + spw[3]) * t + spw[2]) * t + spw[1]) * t + spw[0]
            f -= sq
            if abs(f) <= tol:
                break
            if f < 0.0:
                lo = t
            if f > 0.0:
                hi = t
            d = (((sp[4] * t + sp[3]) * t + sp[2]) * t + sp[1]) * t + sp[0]
            tn = t - f / d
            t = tn if (tn >= lo and tn <= hi) else 0.5 * (lo + hi)
        out[q] = min(max(t, 0.0), 1.0)
    return out


@njit(cache=True, error_model="numpy")
def _s_tab_nb(spw, t, length):
    """s(t) at ``t`` by :func:`_poly`'s Horner steps, the ends set to 0 and
    ``length``."""
    out = np.empty(t.shape[0])
    for i in range(t.shape[0]):
        x = t[i]
        r = x * spw[5]
        for k in range(4, 0, -1):
            r += spw[k]
            r *= x
        out[i] = r + spw[0]
    out[0], out[-1] = 0.0, length
    return out


@njit(cache=True, error_model="numpy")
def _sample_nb(M, p0, spw, sp, t_tab, s_tab, s, tol):
    """Poses and curvatures at arc lengths ``s``: :func:`_t_of_s_nb`, then
    :func:`_pose_kappa_nb`."""
    return _pose_kappa_nb(M, p0, _t_of_s_nb(spw, sp, t_tab, s_tab, s, tol))


@njit(cache=True, error_model="numpy")
def _pack_nb(M, p0, spw, sp, s_tab, length):
    """:attr:`PH3DPath._packed`."""
    pk = np.empty(141)
    for r in range(12):
        for k in range(5):
            pk[5 * r + k] = M[r, k]
    pk[60:63] = p0
    pk[63:69] = spw
    pk[69:74] = sp
    pk[74:139] = s_tab
    pk[139] = length
    pk[140] = 1e-14 * length
    return pk


@njit(cache=True, error_model="numpy")
def _legs_sample_nb(pk0, pk1, cut, s):
    """:meth:`PiecewisePath._sample` of two PH legs (:attr:`PH3DPath._packed`) in one
    call: arc lengths below ``cut`` (the first leg's length) go to the first leg,
    the others to the second, at ``s - cut``; each clipped to its leg's length and
    sampled as :func:`_sample_nb` samples it."""
    n = s.shape[0]
    pose = np.empty((n, 5))
    kappa = np.empty(n)
    for leg in range(2):
        pk = pk0 if leg == 0 else pk1
        c0 = 0.0 if leg == 0 else cut
        L = pk[139]
        sel = np.empty(n, dtype=np.int64)
        m = 0
        for i in range(n):
            if (s[i] < cut) == (leg == 0):
                sel[m] = i
                m += 1
        if m == 0:
            continue
        loc = np.empty(m)
        for j in range(m):
            loc[j] = min(max(s[sel[j]] - c0, 0.0), L)
        t = _t_of_s_nb(pk[63:69], pk[69:74], _T_TAB, pk[74:139], loc, pk[140])
        pz, kz = _pose_kappa_nb(pk[0:60].reshape((12, 5)), pk[60:63], t)
        for j in range(m):
            pose[sel[j]] = pz[j]
            kappa[sel[j]] = kz[j]
    return pose, kappa


@njit(cache=True, error_model="numpy")
def _legs_fill_nb(pk0, pk1, cut, pose, kappa, remaining, i, lo, top, hi, j0, ds, length, ends):
    """:meth:`Path._fill_rows` by :func:`_legs_sample_nb`."""
    s = step_points(j0, j0 + (top - lo), ds, length, ends)
    p, k = _legs_sample_nb(pk0, pk1, cut, s)
    write_rows(pose, kappa, remaining, i, lo, top, hi, length, s, p, k)


@njit(cache=True, error_model="numpy")
def _pose_kappa_nb(M, p0, t):
    """Poses ``(n, 5)`` and curvatures at parameters ``t`` from the rows of ``M``
    (:attr:`PH3DPath._M`: r', r'', r''', integrated r')."""
    n = t.shape[0]
    pose = np.empty((n, 5))
    kappa = np.empty(n)
    D = np.empty(12)
    for q in range(n):
        tq = t[q]
        _eval_nb(M, tq, D)
        x1, y1, z1 = D[0], D[1], D[2]
        pose[q, 0] = D[9] * tq + p0[0]
        pose[q, 1] = D[10] * tq + p0[1]
        pose[q, 2] = D[11] * tq + p0[2]
        pose[q, 3] = math.atan2(y1, x1)
        pose[q, 4] = math.atan2(z1, math.hypot(x1, y1))
        cr2 = _cross_nb(x1, y1, z1, D[3], D[4], D[5])[3]
        sp2 = x1 * x1 + y1 * y1 + z1 * z1
        kappa[q] = math.sqrt(cr2) / (sp2 * math.sqrt(sp2))
    return pose, kappa


@njit(cache=True, error_model="numpy")
def _qmul_nb(a, b):
    """:func:`_qmul_s`, compiled."""
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


@njit(cache=True, error_model="numpy")
def _world_path_nb(q, c, A0, A1, A2, kmax):
    """One path from its frame preimages, as :func:`_to_world` and
    :meth:`PH3DPath._setup` make it: the world preimage ``A`` (``(3, 4)``), the
    coefficients of :func:`_setup_nb`, a status (0: regular; 1: no length; 2: the
    cheap cusp proof failed, :meth:`PH3DPath._check_regular` must decide) and,
    with ``kmax``, the exact check's curvature maximum (else -1)."""
    sc = math.sqrt(c)
    A = np.empty((3, 4))
    for r in range(3):
        a = A0 if r == 0 else (A1 if r == 1 else A2)
        qa = _qmul_nb(q, a)
        for j in range(4):
            A[r, j] = sc * qa[j]
    h, sig, C, M, S, sp, spw, length = _setup_nb(A)
    status = 0
    km = -1.0
    if not (math.isfinite(length) and length > 0.0):
        status = 1
    else:
        tol = _CUSP_RTOL * length
        m = 0.0
        for k in range(5):
            m = max(m, abs(sig[k]))
        slack = _EPS * (16.0 * (abs(sp[0]) + abs(sp[1]) + abs(sp[2]) + abs(sp[3]) + abs(sp[4]))
                        + 64.0 * m)
        if not _sigma_above_nb(sig, tol + slack):
            status = 2
        elif kmax:
            km = _refined_max_nb(M, S, _GRID_T, 0)
    return status, km, A, h, sig, C, M, S, sp, spw, length


@njit(cache=True, error_model="numpy")
def _hermite_path_nb(t0, t1, q, c, m0, m5, ph0, ph1, ph2, kmax):
    """:func:`hermite` in the chord frame (``t0, t1``, rotation ``q``, chord ``c``):
    the candidates' construction of the search (:func:`_cands_nb`), so that a
    path rebuilt from the scalings the search chose is the same bits, then
    :func:`_world_path_nb`."""
    A0 = _end_pre_nb(t0, m0, ph0)
    A2 = _end_pre_nb(t1, m5, ph2)
    A1 = _mid_pre_nb(t0, t1, m0, m5, A0, A2, ph1)[0]
    return _world_path_nb(q, c, A0, A1, A2, kmax)


@njit(cache=True, error_model="numpy")
def _grid_cands_nb(F0, F5, t0, t1, ph0, ph1, ph2, base, m0a, m5a, flen, P, W):
    """Candidates ``F0[i], F5[j]`` in ``np.repeat`` / ``np.tile`` order at rows
    ``base ..`` of the search's arrays: scalings, frame lengths, preimages ``P``
    (``(K, 3, 4)``) and ``w`` (:func:`_mid_pre_nb`). An end preimage depends on one
    scaling only, so it is formed once per grid line (the same bits)."""
    n0, n5 = F0.shape[0], F5.shape[0]
    E0 = [_end_pre_nb(t0, F0[i], ph0) for i in range(n0)]
    E5 = [_end_pre_nb(t1, F5[j], ph2) for j in range(n5)]
    for i in range(n0):
        A0 = E0[i]
        for j in range(n5):
            k = base + i * n5 + j
            A2 = E5[j]
            A1, w, fl = _mid_pre_nb(t0, t1, F0[i], F5[j], A0, A2, ph1)
            m0a[k], m5a[k], flen[k] = F0[i], F5[j], fl
            for r in range(4):
                P[k, 0, r], P[k, 1, r], P[k, 2, r] = A0[r], A1[r], A2[r]
            W[k, 0], W[k, 1], W[k, 2] = w[0], w[1], w[2]
    return base + n0 * n5


@njit(cache=True, error_model="numpy")
def _end_fails_nb(x1, y1, z1, x2, y2, z2, fl, kc):
    """:func:`_ratio_nb`'s verdict at one parameter from r', r'' there (curvature
    bound alone): True when the screen stops there."""
    cr2 = _cross_nb(x1, y1, z1, x2, y2, z2)[3]
    sp2 = x1 * x1 + y1 * y1 + z1 * z1
    sp = math.sqrt(sp2)
    if not sp > 1e-9 * fl:
        return True
    r = (math.sqrt(cr2) / (sp2 * sp)) / kc
    return not r == r or r > 1.0


@njit(cache=True, error_model="numpy")
def _next_pass_nb(ranked, p, P, W, flen, done, ok, E, order, kc):
    """The first position ``>= p`` in ``ranked`` whose candidate passes the screen
    under a curvature bound alone (:func:`_ratio_nb` <= 1), or -1; verdicts kept in
    ``done``, ``ok`` (:func:`_next_ok_nb` on the preimages ``P``, ``W``).

    Most candidates fail at the first two parameters the screen visits, the ends,
    where r' and r'' are the end coefficients (``h0``, ``4 (h1 - h0)`` and ``h4``,
    ``4 (h4 - h3)``, by the screen's own operations: its rows there are exact
    integers); those are tested first from the two products each needs, and the
    hodograph is formed only for the rest. ``order`` must start with the ends."""
    H = np.empty((5, 3))
    for q in range(p, ranked.shape[0]):
        k = ranked[q]
        if not done[k]:
            done[k] = True
            ok[k] = False
            A0, A1, A2 = P[k, 0], P[k, 1], P[k, 2]
            a = _qiq_nb(A0, A0)
            b = _qiq_nb(A0, A1)
            if _end_fails_nb(a[0], a[1], a[2], -4.0 * a[0] + 4.0 * b[0],
                             -4.0 * a[1] + 4.0 * b[1], -4.0 * a[2] + 4.0 * b[2], flen[k], kc):
                continue
            a = _qiq_nb(A2, A2)
            b = _qiq_nb(A1, A2)
            if _end_fails_nb(a[0], a[1], a[2], -4.0 * b[0] + 4.0 * a[0],
                             -4.0 * b[1] + 4.0 * a[1], -4.0 * b[2] + 4.0 * a[2], flen[k], kc):
                continue
            # the rest of _ratio_nb's visit, curvature alone: a candidate passes when
            # no parameter stops it, whatever the order (the order only says where
            # the visit ends)
            _hodo_nb(A0, A1, A2, W[k], H)
            fl = flen[k]
            passed = True
            for ii in range(2, order.shape[0]):
                i = order[ii]
                if _end_fails_nb(_erow_nb(E, 0, i, H, 0), _erow_nb(E, 0, i, H, 1),
                                 _erow_nb(E, 0, i, H, 2), _erow_nb(E, 1, i, H, 0),
                                 _erow_nb(E, 1, i, H, 1), _erow_nb(E, 1, i, H, 2), fl, kc):
                    passed = False
                    break
            ok[k] = passed
        if ok[k]:
            return q
    return -1


@njit(cache=True, error_model="numpy")
def _walk_nb(lo, hi, c, flen, P, W, done, ok, E, order, kc):
    """Rows ``lo .. hi - 1`` ranked shortest first (world lengths, a stable sort:
    the ties of ``np.argsort(kind="stable")``) and the first position in that order
    that passes the screen, or -1 (:func:`_next_ok_nb` on these rows)."""
    ranked = np.argsort(flen[lo:hi] * c, kind="mergesort") + lo
    return ranked, _next_pass_nb(ranked, 0, P, W, flen, done, ok, E, order, kc)


@njit(cache=True, error_model="numpy")
def _merge_nb(r1, r2, r3, flen, c):
    """Three stably sorted runs of row indices (keys ``flen * c``, each run's rows
    above the previous run's) merged into the stable sort of their union: a tie
    goes to the earlier run."""
    out = np.empty(r1.shape[0] + r2.shape[0] + r3.shape[0], dtype=np.int64)
    i = j = m = 0
    for o in range(out.shape[0]):
        run = -1
        key = 0.0
        if i < r1.shape[0]:
            run, key = 0, flen[r1[i]] * c
        if j < r2.shape[0]:
            v = flen[r2[j]] * c
            if run < 0 or v < key:
                run, key = 1, v
        if m < r3.shape[0]:
            v = flen[r3[m]] * c
            if run < 0 or v < key:
                run, key = 2, v
        if run == 0:
            out[o] = r1[i]
            i += 1
        elif run == 1:
            out[o] = r2[j]
            j += 1
        else:
            out[o] = r3[m]
            m += 1
    return out


@njit(cache=True, error_model="numpy")
def _search_nb(f, c, ph0, ph1, ph2, G1, G2, G3, kc, kthr):
    """:func:`_search` for a curvature bound alone (exact check ``max_curvature <=
    kthr``), in one call. ``G1[a]`` are the first grid's scalings along axis ``a``
    (0: m0, 1: m5), ``G2[a, j]`` the second grid's around ``G1[a, j]``, ``G3[a, j, l]``
    the third's around ``G2[a, j, l]`` (:func:`_grid_tables`: numpy's exp made them,
    as it makes :func:`_search`'s; empty when the range is one point). ``f`` is the
    chord frame of :func:`_frame_nb`, ``kc`` the curvature bound times the chord.

    Returns ``(status, m0, m5, kmax)``: status 1 found, 0 none, 2 a candidate's
    cusp test needs :meth:`PH3DPath._check_regular` (the caller then runs
    :func:`_search`)."""
    t0, t1, q = f[5:8], f[8:11], f[1:5]
    E, order = _SCREEN_E, _KSCREEN_ORDER
    n = G1.shape[1]
    K = n * n + (2 * 81 if G2.shape[1] > 0 else 0)
    m0a, m5a, flen = np.empty(K), np.empty(K), np.empty(K)
    P = np.empty((K, 3, 4))
    W = np.empty((K, 3))
    done = np.zeros(K, dtype=np.bool_)
    ok = np.zeros(K, dtype=np.bool_)
    end = _grid_cands_nb(G1[0], G1[1], t0, t1, ph0, ph1, ph2, 0, m0a, m5a, flen, P, W)
    r1, p = _walk_nb(0, end, c, flen, P, W, done, ok, E, order, kc)
    if p < 0:
        return 0, 0.0, 0.0, 0.0  # the final walk would visit the same failed rows
    ranked = r1
    if G2.shape[1] > 0:
        i = r1[p]
        j0, j5 = i // n, i % n
        mid = _grid_cands_nb(G2[0, j0], G2[1, j5], t0, t1, ph0, ph1, ph2, end, m0a, m5a, flen,
                             P, W)
        r2, p = _walk_nb(end, mid, c, flen, P, W, done, ok, E, order, kc)
        r3 = r2[:0]
        if p >= 0:
            i = r2[p] - end
            end = _grid_cands_nb(G3[0, j0, i // 9], G3[1, j5, i % 9], t0, t1, ph0, ph1, ph2,
                                 mid, m0a, m5a, flen, P, W)
            r3 = np.argsort(flen[mid:end] * c, kind="mergesort") + mid
        # all rows shortest first: the stable sort of all of them, merged from the
        # grids' own (a grid's rows all come after the previous grid's)
        ranked = _merge_nb(r1, r2, r3, flen, c)
    p = 0
    for _ in range(12):
        p = _next_pass_nb(ranked, p, P, W, flen, done, ok, E, order, kc)
        if p < 0:
            return 0, 0.0, 0.0, 0.0
        k = ranked[p]
        p += 1
        status, km = _world_path_nb(q, c, P[k, 0], P[k, 1], P[k, 2], True)[:2]
        if status == 2:
            return 2, 0.0, 0.0, 0.0
        if status == 0 and not km > kthr:
            return 1, m0a[k], m5a[k], km
    return 0, 0.0, 0.0, 0.0


@njit(cache=True, error_model="numpy")
def _frame_nb(x0, y0, z0, h0, g0, x1, y1, z1, h1, g1):
    """:func:`_data` of two poses, compiled: ``[c, q, t0, t1, R[2]]`` (17 floats) and a
    status (0 fine; 1 a coordinate beyond :data:`COORD_MAX` or coinciding positions,
    whose error :func:`_data` raises)."""
    out = np.empty(17)
    m_a = max(abs(x0), abs(y0), abs(z0))
    m_b = max(abs(x1), abs(y1), abs(z1))
    cx, cy, cz = x1 - x0, y1 - y0, z1 - z0
    c = math.sqrt(cx * cx + cy * cy + cz * cz)
    if m_a > COORD_MAX or m_b > COORD_MAX or not c > 1e-12 * max(1.0, m_a, m_b):
        return 1, out
    q = _qmul_nb(_pre_nb(cx / c, cy / c, cz / c, 0.0), (0.0, -1.0, 0.0, 0.0))
    w, x, y, z = q
    R = ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
         (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
         (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))
    out[0] = c
    for j in range(4):
        out[1 + j] = q[j]
    for e in range(2):
        h, g = (h0, g0) if e == 0 else (h1, g1)
        cg = math.cos(g)
        v0, v1, v2 = cg * math.cos(h), cg * math.sin(h), math.sin(g)
        for j in range(3):
            out[5 + 3 * e + j] = R[0][j] * v0 + R[1][j] * v1 + R[2][j] * v2
    for j in range(3):
        out[11 + j] = R[2][j]
    return 0, out


@njit(cache=True, error_model="numpy")
def _leg_kmax_nb(x0, y0, z0, h0, g0, x1, y1, z1, h1, g1, m0, m5, ph0, ph1, ph2, bound):
    """:func:`_frame_nb` then :func:`_hermite_path_nb`'s status and curvature maximum,
    without its arrays (a refused leg needs no path): ``(frame status, status,
    kmax, exact)``.

    A leg whose curvature at one of :data:`_GRID_SCREEN`'s parameters exceeds
    ``bound`` is refused on that sample (``exact`` False, ``kmax`` the sample):
    those parameters are among the exact check's samples, evaluated by the same
    operations, and the exact maximum is at least every sample, so the refusal is
    the one the exact check makes. Under random env actions nine legs in ten end
    there, for a thirtieth of the check's samples."""
    fs, f = _frame_nb(x0, y0, z0, h0, g0, x1, y1, z1, h1, g1)
    if fs:
        return fs, 0, -1.0, True
    res = _hermite_path_nb(f[5:8], f[8:11], f[1:5], f[0], m0, m5, ph0, ph1, ph2, False)
    if res[0] != 0:
        return 0, res[0], -1.0, True
    M, S = res[6], res[7]
    v = np.empty(_GRID_SCREEN.shape[0])
    _kappa_rows_nb(M, _GRID_SCREEN, v)
    for i in range(v.shape[0]):
        if v[i] > bound:
            return 0, 0, v[i], False
    return 0, 0, _refined_max_nb(M, S, _GRID_T, 0), True


# Python's entries to the kernels above that other kernels also call and that
# return arrays: a kernel called both ways, in processes that load both from
# numba's cache, was seen to box its arrays broken after many other calls
# ("NRT_adapt_ndarray_to_python: descr is NULL"), so Python calls these instead.


@njit(cache=True, error_model="numpy")
def _setup_py_nb(A):
    return _setup_nb(A)


@njit(cache=True, error_model="numpy")
def _cands_py_nb(t0, t1, phi, m0, m5):
    return _cands_nb(t0, t1, phi, m0, m5)


@njit(cache=True, error_model="numpy")
def _t_of_s_py_nb(spw, sp, t_tab, s_tab, s, tol):
    return _t_of_s_nb(spw, sp, t_tab, s_tab, s, tol)


@njit(cache=True, error_model="numpy")
def _pose_kappa_py_nb(M, p0, t):
    return _pose_kappa_nb(M, p0, t)


@njit(cache=True, error_model="numpy")
def _frame_py_nb(x0, y0, z0, h0, g0, x1, y1, z1, h1, g1):
    return _frame_nb(x0, y0, z0, h0, g0, x1, y1, z1, h1, g1)


@njit(cache=True, error_model="numpy")
def _hermite_path_py_nb(t0, t1, q, c, m0, m5, ph0, ph1, ph2, kmax):
    return _hermite_path_nb(t0, t1, q, c, m0, m5, ph0, ph1, ph2, kmax)


@njit(cache=True, error_model="numpy")
def _merge_py_nb(r1, r2, r3, flen, c):
    return _merge_nb(r1, r2, r3, flen, c)


# --------------------------------------------------------------------------- the path


class PH3DPath(Path):
    """A spatial PH quintic ``r(t) = p0 + int_0^t A i A*``, parametrized by arc length.

    ``A0, A1, A2`` are the Bernstein coefficients of the quaternion preimage
    (thesis eq. 3.6.6). Arc length is exact from the polynomial speed (eq. 3.6.7);
    ``pose(s)`` inverts ``s(t)`` by safeguarded Newton. Raises :class:`NoPathError`
    when the hodograph vanishes somewhere on ``[0, 1]`` (a cusp, no tangent there).
    """

    dim = 3
    kind = "ph3d"

    def __init__(self, p0: Any, A0: Any, A1: Any, A2: Any, params: dict | None = None):
        p0 = check_array("p0", p0, (3,))
        if p0.shape != (3,):
            raise ValueError(f"p0 must have shape (3,), got {p0.shape}")
        A = [check_array(n, v, (4,)) for n, v in (("A0", A0), ("A1", A1), ("A2", A2))]
        for n, a in zip(("A0", "A1", "A2"), A):
            if a.shape != (4,):
                raise ValueError(f"{n} must be a quaternion of shape (4,), got {a.shape}")
        self._setup(tuple(p0.tolist()), tuple(tuple(a.tolist()) for a in A), params)

    @classmethod
    def _trusted(cls, p0: tuple, A: tuple, params: dict) -> PH3DPath:
        """A path from floats the family computed from validated input (no checks)."""
        self = object.__new__(cls)
        self._setup(p0, A, params)
        return self

    def _setup(self, p0: tuple, A: tuple, params: dict | None) -> None:
        self.p0 = np.array(p0)
        self.A = np.array(A)
        self.params = dict(params or {})
        self._coefs(*_setup_py_nb(self.A))
        if not (math.isfinite(self._length) and self._length > 0.0):
            raise _no_length()
        self._check_regular()

    @classmethod
    def _built(cls, p0: tuple, params: dict, res: tuple) -> PH3DPath:
        """A path from :func:`_world_path_nb`'s result (status 0 or 2), its checks
        done there (status 2: the cusp test left to :meth:`_check_regular`); the
        exact check's curvature maximum is kept when it was computed."""
        status, km, A, *coefs = res
        self = object.__new__(cls)
        self.p0 = np.array(p0)
        self.A = A
        self.params = params
        self._coefs(*coefs)
        if status == 2:
            self._check_regular()
        if km >= 0.0:
            self.__dict__["_max_kappa"] = km
        return self

    def _coefs(self, h, sig, C, M, S, sp, spw, length) -> None:
        self._h = h
        self._sig = sig
        self._c1 = C[:, 0:3]
        # Rows of the three derivatives and the integrated hodograph, for
        # the compiled evaluations and one product with the powers of t.
        self._M = M
        self._S = S
        self._length = length
        self._sig_pow = sp
        self._s_pow = spw

    def _check_regular(self) -> None:
        # sigma >= 0 is a degree-4 polynomial; its minimum lies at an end or at a
        # real root of sigma' in (0, 1).
        c0, c1, c2, c3, c4 = self._sig_pow.tolist()
        tol = _CUSP_RTOL * self._length
        # Cheap proof first (Bernstein bounds of sigma on subdivided halves): beyond
        # the tolerance plus the rounding of the values below, the roots would pass.
        slack = _EPS * (16.0 * (abs(c0) + abs(c1) + abs(c2) + abs(c3) + abs(c4))
                        + 64.0 * float(np.max(np.abs(self._sig))))
        if _sigma_above_nb(self._sig, tol + slack):
            return
        der = self._sig_pow[1:] * np.arange(1, 5)
        roots = np.roots(der[::-1]) if np.any(der != 0.0) else np.array([])
        cand = [0.0, 1.0] + [float(r.real) for r in roots
                             if abs(r.imag) <= 1e-9 and 0.0 < r.real < 1.0]
        vals = [(((c4 * t + c3) * t + c2) * t + c1) * t + c0 for t in cand]
        i = int(np.argmin(vals))
        if vals[i] <= tol:
            raise NoPathError(f"the hodograph vanishes at t = {cand[i]:.6g}: the PH curve "
                              f"has a cusp there (no tangent), try other scalings")

    @cached_property
    def _tab(self) -> tuple[np.ndarray, np.ndarray]:
        """Newton's starting table: s on a uniform t grid (65 points)."""
        return _T_TAB, _s_tab_nb(self._s_pow, _T_TAB, self._length)

    @cached_property
    def _packed(self) -> np.ndarray:
        """What :func:`_legs_sample_nb` reads of the leg, in one array: ``M`` (60),
        ``p0``, the power coefficients of s(t) and sigma, the s(t) table, the length
        and :meth:`_t_of_s`'s tolerance."""
        return _pack_nb(self._M, self.p0, self._s_pow, self._sig_pow, self._tab[1],
                        self._length)

    # -- geometry in the curve parameter t ---------------------------------------

    @property
    def length(self) -> float:
        return self._length

    @property
    def control_points(self) -> np.ndarray:
        """Bezier control points ``(6, 3)``: ``p_{k+1} = p_k + h_k / 5`` (eq. 3.7.1)."""
        return self.p0 + np.concatenate([np.zeros((1, 3)), np.cumsum(self._h, axis=0)]) / 5.0

    def speed_t(self, t: Any) -> np.ndarray:
        """Parametric speed ``|r'(t)| = |A(t)|^2`` (eq. 3.6.5d) at curve parameters ``t``."""
        t = check_array("t", t).ravel()
        return np.polynomial.polynomial.polyval(t, self._sig_pow)

    def arclength_t(self, t: Any) -> np.ndarray:
        """Arc length ``s(t)`` (exact, eq. 3.6.7) at curve parameters ``t``."""
        t = check_array("t", t).ravel()
        return np.polynomial.polynomial.polyval(t, self._s_pow)

    def point_t(self, t: Any) -> np.ndarray:
        """Positions ``(n, 3)`` at curve parameters ``t`` (``t`` in ``[0, 1]``)."""
        t = check_array("t", t).ravel()
        return self._point(t)

    def hodograph_t(self, t: Any) -> np.ndarray:
        """``r'(t) = A(t) i A*(t)`` ``(n, 3)``."""
        t = check_array("t", t).ravel()
        return _horner(self._c1, t)

    def param(self, s: Any) -> np.ndarray:
        """Curve parameter ``t`` of arc lengths ``s`` (clipped to ``[0, length]``)."""
        return self._t_of_s(self._clip(s))

    def _rows(self, t: np.ndarray, pos: bool = False) -> np.ndarray:
        """``r', r'', r'''`` at ``t`` as rows ``(9, n)``, with ``pos`` also the
        positions (rows 9-11)."""
        P = _pow_rows(t)
        if not pos:
            return self._M[:9] @ P
        D = self._M @ P
        D[9:] *= t
        D[9:] += self.p0[:, None]
        return D

    def _point(self, t: np.ndarray) -> np.ndarray:
        # Integrate the power-basis hodograph term by term.
        return self._rows(t, pos=True)[9:].T

    def _shape_t(self, t: np.ndarray, tau: bool = True):
        return _shape_rows(self._rows(t), self._S, tau)

    def _t_of_s(self, s: np.ndarray) -> np.ndarray:
        """Safeguarded Newton on ``s(t) = s``: Newton steps inside the bracket from the
        table, bisection when a step leaves it; at most 30 iterations."""
        t_tab, s_tab = self._tab
        return _t_of_s_py_nb(self._s_pow, self._sig_pow, t_tab, s_tab, s,
                             1e-14 * self._length)

    # -- the Path interface ------------------------------------------------------

    def _pose_t(self, t: np.ndarray) -> np.ndarray:
        return _pose_kappa_py_nb(self._M, self.p0, t)[0]

    def _pose(self, s: np.ndarray) -> np.ndarray:
        return self._pose_t(self._t_of_s(s))

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        return _pose_kappa_py_nb(self._M, self.p0, self._t_of_s(s))[1]

    def _sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # one arc-length inversion and one evaluation for both, in one call
        t_tab, s_tab = self._tab
        return _sample_nb(self._M, self.p0, self._s_pow, self._sig_pow, t_tab, s_tab, s,
                          1e-14 * self._length)

    def _torsion(self, s: np.ndarray) -> np.ndarray:
        return self._shape_t(self._t_of_s(s))[1]

    def curvature_t(self, t: Any) -> np.ndarray:
        """Curvature at curve parameters ``t``."""
        return self._shape_t(check_array("t", t).ravel(), tau=False)[0]

    def torsion_t(self, t: Any) -> np.ndarray:
        """Torsion at curve parameters ``t`` (0 where ``r' x r''`` vanishes)."""
        return self._shape_t(check_array("t", t).ravel())[1]

    def _refined_max(self, q: int) -> float:
        """The largest curvature (``q = 0``), |torsion| (1) or |sin climb| (2) over the
        path.

        Sampled at 1025 parameters; each local maximum is then refined by four
        parabolic (Newton on the sampled derivative) steps on stencils of
        half-width ``h, h/8, h/64, h/512`` (``h`` the sample spacing), each kept inside
        ``[0, 1]`` and falling back to the best stencil point when the parabola is
        not concave. The result is the largest value actually evaluated, so it never
        exceeds the true maximum and falls short of it by a fourth-order term.
        Each quantity is refined on its own (:func:`_refined_max_nb`), only when
        asked for: the common check needs curvature alone.
        """
        return float(_refined_max_nb(self._M, self._S, _GRID_T, q))

    @cached_property
    def _max_kappa(self) -> float:
        return self._refined_max(0)

    @cached_property
    def _max_tau_climb(self) -> tuple[float, float]:
        return self._refined_max(1), math.asin(min(1.0, self._refined_max(2)))

    @cached_property
    def _spike(self) -> float:
        # Only when torsion is asked for: is_flyable checks curvature first.
        return self._torsion_spikes(_GRID_T, self._shape_t(_GRID_T, tau=False)[0])

    def _torsion_spikes(self, tg: np.ndarray, kg: np.ndarray) -> float:
        """Largest |torsion| near the interior curvature minima of the samples.

        Near an almost-inflection ``r' x r''`` passes close to zero and the torsion
        peaks over a parameter width ``w = |r' x r''| / |r' x r'''|`` that the uniform
        samples can miss. Each minimum is located by 30 golden-section steps on the
        curvature (bracket 2/1024 shrunk to ~1e-9), then |torsion| is maximized by 40
        more on ``t0 +- 4 w``.
        """
        def width(t):
            D = self._rows(t)
            r1, r2, r3 = D[0:3].T, D[3:6].T, D[6:9].T
            return (np.linalg.norm(np.cross(r1, r2), axis=1)
                    / np.maximum(np.linalg.norm(np.cross(r1, r3), axis=1), 1e-300))

        h = tg[1] - tg[0]
        inner = np.nonzero((kg[1:-1] < kg[:-2]) & (kg[1:-1] <= kg[2:]))[0] + 1
        # Peaks wider than a few samples are already resolved by the sampling.
        inner = inner[width(tg[inner]) < 4.0 * h] if inner.size else inner
        if inner.size == 0:
            return 0.0
        t0 = _golden(lambda t: -self._shape_t(t, tau=False)[0], tg[inner - 1],
                     tg[inner + 1], 30)
        w = np.clip(width(t0), 1e-15, h)
        lo, hi = np.clip(t0 - 4 * w, 0.0, 1.0), np.clip(t0 + 4 * w, 0.0, 1.0)
        t1 = _golden(lambda t: np.abs(self._shape_t(t)[1]), lo, hi, 40)
        cand = np.concatenate([t0, t1])
        return float(np.max(np.abs(self._shape_t(cand)[1])))

    @property
    def max_curvature(self) -> float:
        return self._max_kappa

    @property
    def max_torsion(self) -> float:
        return max(self._max_tau_climb[0], self._spike)

    @property
    def max_climb(self) -> float:
        return self._max_tau_climb[1]

    def frame(self, s: Any) -> np.ndarray:
        """Euler-Rodrigues frame ``(n, 3, 3)`` (rows: tangent, e2, e3) at arc lengths ``s``.

        ``(A i A*, A j A*, A k A*) / |A|^2`` is orthonormal wherever ``A != 0``, also
        where the curvature vanishes and the Frenet normal is undefined.
        """
        t = self._t_of_s(self._clip(s))
        a = self._A_t(t)
        rot = _rotmat(a / np.linalg.norm(a, axis=-1, keepdims=True))
        return np.swapaxes(rot, -1, -2)

    def _A_t(self, t: np.ndarray) -> np.ndarray:
        u = 1.0 - t
        return ((u * u)[:, None] * self.A[0] + (2.0 * u * t)[:, None] * self.A[1]
                + (t * t)[:, None] * self.A[2])

    def tube(self, radius: float, s: Any, n_around: int = 24) -> np.ndarray:
        """Points ``(len(s), n_around, 3)`` of the canal surface of radius ``radius``
        (thesis eq. 4.2.4), ``r + R (e2 cos v + e3 sin v)`` for ``v`` uniform in
        ``[0, 2 pi)``.

        The circle in the normal plane is the same for any orthonormal normal pair;
        the Euler-Rodrigues pair (see :meth:`frame`) is used instead of the Frenet
        ``N, B`` because it stays defined (and continuous) where curvature vanishes.
        """
        radius = check_positive("radius", radius)
        if isinstance(n_around, bool) or not isinstance(n_around, (int, np.integer)) \
                or n_around < 3:
            raise ValueError(f"n_around must be an integer >= 3, got {n_around!r}")
        s = self._clip(s)
        fr = self.frame(s)
        pos = self.pose(s)[:, :3]
        v = np.linspace(0.0, 2.0 * math.pi, int(n_around), endpoint=False)
        ring = (np.cos(v)[None, :, None] * fr[:, None, 1, :]
                + np.sin(v)[None, :, None] * fr[:, None, 2, :])
        return pos[:, None, :] + radius * ring


class PH3DViaPath(PiecewisePath):
    """``start -> waypoint -> goal`` as two PH legs (what :meth:`PH3DFamily.build_via`
    returns): the :class:`PiecewisePath` of the legs, whose sampling (what the env
    does at every replan and window) runs in one compiled call for both legs
    (:func:`_legs_sample_nb`), with the values the generic grouping gives."""

    def _sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        leg1, leg2 = self._leaves
        return _legs_sample_nb(leg1._packed, leg2._packed, self._cum[1], s)

    def _fill_rows(self, pose, kappa, remaining, i, lo, top, hi, j0, ds, length, ends):
        leg1, leg2 = self._leaves
        _legs_fill_nb(leg1._packed, leg2._packed, self._cum[1], pose, kappa, remaining, i,
                      lo, top, hi, j0, ds, length, ends)

    def _pose(self, s: np.ndarray) -> np.ndarray:
        return self._sample(s)[0]

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        return self._sample(s)[1]


# --------------------------------------------------------------------------- builders


def hermite(start: Any, goal: Any, m0: float = 1.0, m5: float = 1.0,
            phi: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> PH3DPath:
    """The spatial PH quintic from ``start`` to ``goal`` (poses ``(x, y, z, heading,
    climb)``) with end derivatives ``d0 = m0 |p5 - p0| t_s``, ``d1 = m5 |p5 - p0| t_f``
    (thesis eq. 3.7.19, scale-free) and free angles ``phi`` in the chord frame
    (default 0, 0, 0; see the module docstring).

    Raises ``ValueError`` for bad input and :class:`NoPathError` when the positions
    coincide or the resulting hodograph has a cusp.
    """
    m0 = _scaling("m0", m0)
    m5 = _scaling("m5", m5)
    ph = _check_phi(phi)
    return _Problem(start, goal).path(m0, m5, ph)


def _no_length() -> NoPathError:
    return NoPathError("the preimage A(t) is zero: the path has no length")


def _params(m0: float, m5: float, ph: tuple) -> dict:
    if id(ph) not in _PHI_IDS:  # a table entry is already three floats
        ph = tuple(float(v) for v in ph)
    params = {"m0": float(m0), "m5": float(m5), "phi": ph}
    # Angles off the table (only from the free functions) have no word: the
    # codec then refuses to encode the path instead of replaying another one.
    word = _WORD_OF.get(ph)
    if word is not None:
        params["word"] = word
    return params


def _to_world(p0, c, q, A0, A1, A2, m0, m5, ph) -> PH3DPath:
    """The path of frame preimages in Python (the reference of
    :func:`_world_path_nb`, which builds the family's paths)."""
    # The hodograph scales with the chord, so the preimage with its square root;
    # the frame turns it by left multiplication (q A i A* q* = q (A i A*) q*).
    sc = math.sqrt(c)
    A = tuple(tuple(sc * v for v in _qmul_s(q, a)) for a in (A0, A1, A2))
    return PH3DPath._trusted(tuple(float(v) for v in p0), A, _params(m0, m5, ph))


_SCREEN_T = np.linspace(0.0, 1.0, 64)
#: r', r'', r''' at the screen's parameters from the Bernstein coefficients of r'.
_SCREEN_E = _bern_rows(_SCREEN_T)
_SCREEN_E = np.ascontiguousarray(_SCREEN_E)
#: The screen's visiting order: the ends, every ninth parameter, then the rest.
_SCREEN_ORDER = np.array([0, 63] + list(range(9, 63, 9))
                         + [i for i in range(1, 63) if i % 9], dtype=np.int64)
#: The compiled curvature screen's order (:func:`_next_pass_nb`): the ends, then coarse
#: to fine. Its verdict does not depend on the order, only where a failing visit
#: stops: the candidates that pass the ends fail mostly over a short stretch.
_KSCREEN_ORDER = np.array([0, 63] + [i for step in (32, 16, 8, 4, 2, 1)
                                     for i in range(step, 63, step)
                                     if i % (2 * step) or step == 32], dtype=np.int64)
_NORM_ROWS = _bern_norm_rows()
_T_TAB = np.linspace(0.0, 1.0, 65)


def _poly(c: tuple, t: np.ndarray) -> np.ndarray:
    """Power-basis polynomial (constant first) at ``t``: Horner in the order of
    ``numpy.polynomial.polynomial.polyval``."""
    r = t * c[-1]
    for a in c[-2:0:-1]:
        r += a
        r *= t
    r += c[0]
    return r


class _Problem:
    """One start/goal pair prepared for many scalings: chord frame, unit tangents."""

    def __init__(self, start: Any, goal: Any):
        a = _pose_vals(start, "start")
        b = _pose_vals(goal, "goal")
        status, f = _frame_py_nb(*a, *b)
        if status:
            _data(start, goal)  # raises the error
        self.p0 = a[:3]
        self.c = float(f[0])
        self._f = f
        self._qa, self._t0a, self._t1a, self._R2 = f[1:5], f[5:8], f[8:11], f[11:14]

    @property
    def t0(self) -> tuple:
        return tuple(self._t0a.tolist())

    @property
    def t1(self) -> tuple:
        return tuple(self._t1a.tolist())

    @property
    def q(self) -> tuple:
        return tuple(self._qa.tolist())

    def bounds(self, limits: Limits) -> tuple:
        """The screen's arguments after the candidates' (:func:`_ratio_nb`): sample
        rows, their order, the norm rows, the frame's world z row, then curvature and
        torsion bounds times the chord (the frame curve has unit chord; torsion <= 0:
        none), sin climb_max (<= 0: none)."""
        tc = -1.0 if limits.tau_max is None else float(limits.tau_max) * self.c
        smax = -1.0 if limits.climb_max is None else math.sin(limits.climb_max)
        return (_SCREEN_E, _SCREEN_ORDER, _NORM_ROWS, self._R2,
                float(limits.kappa_max) * self.c, tc, smax)

    def _cand_args(self, m0: np.ndarray, m5: np.ndarray, ph) -> tuple:
        """:func:`_cands_nb`'s arguments: the end tangents, the free angles ``ph``
        (scalars or ``(K,)`` arrays) as rows ``(K, 3)``, the scalings."""
        phi = np.empty((m0.size, 3))
        for j in range(3):
            phi[:, j] = ph[j]
        return (self._t0a, self._t1a, phi, np.ascontiguousarray(m0, float),
                np.ascontiguousarray(m5, float))

    def candidates(self, m0: np.ndarray, m5: np.ndarray, ph):
        """Frame hodographs ``(K, 5, 3)`` and lengths ``(K,)`` of scalings ``m0, m5``."""
        return _cands_py_nb(*self._cand_args(m0, m5, ph))

    def screen(self, m0: np.ndarray, m5: np.ndarray, ph, limits: Limits):
        """Lengths and flyability ratios for scalings ``m0, m5`` (``(K,)``) in one
        compiled pass. The ratio is the largest of ``kappa / kappa_max``, ``|tau| /
        tau_max`` and ``sin|climb| / sin climb_max`` sampled at 64 parameters (so it
        can only underestimate; the exact check must follow), ``inf`` at a cusp."""
        flen, ratio = _screen_nb(*self._cand_args(m0, m5, ph), *self.bounds(limits))
        return flen * self.c, ratio

    def length(self, m0: float, m5: float, ph) -> float:
        A0, A1, A2 = _hermite_s(self.t0, self.t1, m0, m5, ph)
        sig = (_dot4(A0, A0), _dot4(A0, A1), (_dot4(A0, A2) + 2.0 * _dot4(A1, A1)) / 3.0,
               _dot4(A1, A2), _dot4(A2, A2))
        return (((sig[0] + sig[1]) + sig[2]) + sig[3] + sig[4]) / 5.0 * self.c

    def path(self, m0: float, m5: float, ph, kmax: bool = False) -> PH3DPath:
        """The path of scalings ``m0, m5`` and free angles ``ph`` (compiled, see
        :func:`_hermite_path_nb`; with ``kmax`` its curvature maximum comes along);
        :class:`NoPathError` at a cusp or without length."""
        res = _hermite_path_py_nb(self._t0a, self._t1a, self._qa, self.c, m0, m5,
                                  ph[0], ph[1], ph[2], kmax)
        if res[0] == 1:
            raise _no_length()
        return PH3DPath._built(self.p0, _params(m0, m5, ph), res)


#: The free angles ``(phi0, phi1, phi2)`` the family may use, by word, the default
#: ``(0, 0, 0)`` first: ``"phi<a>/<b>"`` is ``phi1 = a``, ``phi2 = b`` degrees.
#: ``flyable(..., search_phi=True)`` and :meth:`PH3DFamily.lengthen` search exactly
#: these, in this order, so every family path has a word; the floats here are the
#: ones its ``params["phi"]`` carries. A common shift of all three angles leaves
#: the curve unchanged (curves.md), hence ``phi0 = 0``. The fallbacks turn the end
#: preimages against each other (``phi2 = +-45, +-135`` degrees), then take the
#: planar branch ``phi1 = phi2 = pi`` (a sign choice of the planar square roots).
#: Why these five: they are the best five of the 15 other points of the grid
#: ``phi1 in {0, pi}, phi2 = k pi/4``, searched exhaustively on 1400 random pose
#: pairs (half in a 60^3 box with kappa_max = tau_max = 0.2, half drawn as by
#: ``unison bench curves``); where the default failed they rescued 411 of the 431
#: pairs the whole grid did. More words would crowd the coordinator's bounded
#: candidate list (``PlanConfig.max_candidates``; each word is a candidate ahead
#: of the waypoints) and the env's discrete lattice. In this order the fallback
#: path was on average within 1 % of the shortest of the six (the planar branch
#: first: 25 % longer).
PHI_WORDS: dict[str, tuple[float, float, float]] = {
    "phi0/0": (0.0, 0.0, 0.0),
    "phi0/45": (0.0, 0.0, math.pi / 4.0),
    "phi0/-45": (0.0, 0.0, -math.pi / 4.0),
    "phi0/135": (0.0, 0.0, 3.0 * math.pi / 4.0),
    "phi0/-135": (0.0, 0.0, -3.0 * math.pi / 4.0),
    "phi180/180": (0.0, math.pi, math.pi),
}
_PHI_SET = tuple(PHI_WORDS.values())
_WORD_OF = {v: w for w, v in PHI_WORDS.items()}
_PHI_IDS = frozenset(id(v) for v in _PHI_SET)


_AR9 = np.arange(9.0)
_GRID_CACHE: dict = {}


def _grid1(lo: float, hi: float, n: int):
    """The search's first grid (log scalings; ``np.meshgrid`` order), cached: the
    env asks for the same bounds at every replan."""
    key = (lo, hi, n)
    g = _GRID_CACHE.get(key)
    if g is None:
        llo, lhi = math.log(lo), math.log(hi)
        lg = np.linspace(llo, lhi, n)
        g = (np.exp(np.repeat(lg, n)), np.exp(np.tile(lg, n)), float(lg[1] - lg[0]))
        if len(_GRID_CACHE) > 64:
            _GRID_CACHE.clear()
        _GRID_CACHE[key] = g
    return g


def _grid_tables(lo: float, hi: float, n: int) -> tuple:
    """:func:`_search_nb`'s scalings ``G1, G2, G3``: every grid :func:`_search` can
    visit, by the same numpy calls (``np.exp`` differs from ``math.exp`` in the last
    bit), cached as :func:`_grid1`. The second grid's line along an axis depends
    only on the first grid's best point on that axis, the third's only on the
    second's, so ``n`` and ``n * 9`` lines of 9 cover them."""
    key = ("tables", lo, hi, n)
    g = _GRID_CACHE.get(key)
    if g is None:
        ms0, ms5, step = _grid1(lo, hi, n)
        llo, lhi = math.log(lo), math.log(hi)
        G1 = np.array([ms0[::n], ms5[:n]])
        G2 = np.empty((2, n if step != 0.0 else 0, 9))
        G3 = np.empty((2, n if step != 0.0 else 0, 9, 9))
        for a, (rep, first) in enumerate(((np.repeat, slice(None, None, 9)),
                                          (np.tile, slice(0, 9)))):
            for j in range(G2.shape[1]):
                f = _around(math.log(G1[a, j]), step, llo, lhi)
                G2[a, j] = np.exp(rep(f, 9))[first]
                for m in range(9):
                    f = _around(math.log(G2[a, j, m]), step / 4.0, llo, lhi)
                    G3[a, j, m] = np.exp(rep(f, 9))[first]
        g = (G1, G2, G3)
        if len(_GRID_CACHE) > 64:
            _GRID_CACHE.clear()
        _GRID_CACHE[key] = g
    return g


def _search_kappa(prob: _Problem, ph, limits: Limits, lo: float, hi: float,
                  n_grid: int) -> PH3DPath | None:
    """:func:`_search` under a curvature bound alone, compiled (:func:`_search_nb`);
    :func:`_search` itself where a candidate's cusp test needs it."""
    G1, G2, G3 = _grid_tables(lo, hi, n_grid)
    kthr = limits.kappa_max * (1 + 1e-9) + 1e-9  # Path.is_flyable's default tolerance
    status, m0, m5, km = _search_nb(prob._f, prob.c, ph[0], ph[1], ph[2], G1, G2, G3,
                                    limits.kappa_max * prob.c, kthr)
    if status == 2:
        return _search(prob, ph, limits, lo, hi, n_grid)
    if status == 0:
        return None
    path = prob.path(m0, m5, ph)
    path.__dict__["_max_kappa"] = km  # the exact check's, on the same path
    return path


def _around(c: float, step: float, llo: float, lhi: float) -> np.ndarray:
    """``clip(linspace(c - step, c + step, 9), llo, lhi)`` with numpy's linspace
    arithmetic, without its per-call overhead."""
    a, b = c - step, c + step
    y = _AR9 * ((b - a) / 8.0)
    y += a
    y[-1] = b
    return np.minimum(np.maximum(y, llo), lhi)


def _search(prob: _Problem, ph, limits: Limits, lo: float, hi: float,
            n_grid: int) -> PH3DPath | None:
    """Shortest flyable path over a log grid of ``(m0, m5)`` in ``[lo, hi]^2`` refined
    twice around its best point; at most 12 candidates get the exact check.

    The screen's verdicts (ratio <= 1) are computed only where the search reads them
    (:func:`_next_ok_nb`): the shortest passing point of a grid, then candidates
    shortest first until one passes the exact check. Short tangents mostly fail, so
    most of a grid is never screened; the result is that of screening it all."""
    llo, lhi = math.log(lo), math.log(hi)
    ms0, ms5, step = _grid1(lo, hi, n_grid)
    bounds = prob.bounds(limits)
    grids = []

    def add(m0: np.ndarray, m5: np.ndarray) -> int:
        H, flen = prob.candidates(m0, m5, ph)
        # world lengths, as the screen reports them: ties resolve as argmin's
        ranked = np.argsort(flen * prob.c, kind="stable")
        done = np.zeros(m0.size, dtype=np.bool_)
        ok = np.zeros(m0.size, dtype=np.bool_)
        grids.append((m0, m5, H, flen, done, ok))
        p = _next_ok_nb(H, flen, ranked, 0, done, ok, *bounds)
        return -1 if p < 0 else int(ranked[p])

    i = add(ms0, ms5)
    for it in range(2):
        if i < 0 or step == 0.0:
            break
        c0, c5 = math.log(ms0[i]), math.log(ms5[i])
        f0, f5 = _around(c0, step, llo, lhi), _around(c5, step, llo, lhi)
        ms0, ms5 = np.exp(np.repeat(f0, 9)), np.exp(np.tile(f5, 9))
        if it == 1:
            # the last grid is only read by the final walk
            H, flen = prob.candidates(ms0, ms5, ph)
            grids.append((ms0, ms5, H, flen, np.zeros(ms0.size, dtype=np.bool_),
                          np.zeros(ms0.size, dtype=np.bool_)))
        else:
            i = add(ms0, ms5)
        step /= 4.0
    m0a = np.concatenate([g[0] for g in grids])
    m5a = np.concatenate([g[1] for g in grids])
    H = np.concatenate([g[2] for g in grids])
    flen = np.concatenate([g[3] for g in grids])
    done = np.concatenate([g[4] for g in grids])
    ok = np.concatenate([g[5] for g in grids])
    ranked = np.argsort(flen * prob.c, kind="stable")
    p = 0
    for _ in range(12):
        p = _next_ok_nb(H, flen, ranked, p, done, ok, *bounds)
        if p < 0:
            return None
        k = int(ranked[p])
        p += 1
        try:
            path = prob.path(float(m0a[k]), float(m5a[k]), ph)
        except NoPathError:
            continue
        if path.is_flyable(limits):
            return path
    return None


def flyable(start: Any, goal: Any, kappa_max: float, tau_max: float | None = None,
            climb_max: float | None = None, m_range: tuple[float, float] = (M_MIN, 4.0),
            n_grid: int = 16, phi: tuple[float, float, float] = (0.0, 0.0, 0.0),
            search_phi: bool = False) -> PH3DPath:
    """The shortest flyable PH quintic found over scalings ``(m0, m5)`` in ``m_range``
    (thesis sec. 3.7.1: the end tangents are lengthened until the curvature bound
    (3.7.15) and the torsion bound (3.7.18) hold, here along the whole path, and
    ``|climb| <= climb_max`` where given).

    A log-spaced ``n_grid x n_grid`` grid, then two finer 9 x 9 grids around the
    best point, are screened in one vectorized pass each; the shortest candidates
    that pass get the exact check (:meth:`PH3DPath.is_flyable`), at most 12. With
    ``search_phi`` and no success at ``phi``, the same search runs over the other
    free angles of :data:`PHI_WORDS`, in its order (the returned path's
    ``params["phi"]`` says which, and ``params["word"]`` names it when the angles
    are a table entry).
    Raises :class:`NoPathError` naming the searched range when nothing passes.
    """
    kappa_max = check_positive("kappa_max", kappa_max)
    if tau_max is not None:
        tau_max = check_positive("tau_max", tau_max)
    if climb_max is not None:
        climb_max = check_positive("climb_max", climb_max)
        if climb_max >= math.pi / 2:
            raise ValueError(f"climb_max must lie in (0, pi/2), got {climb_max!r}")
    try:
        lo, hi = (_scaling("m_range", v) for v in m_range)
    except (TypeError, ValueError):
        raise ValueError(f"m_range must be (low, high) with {M_RANGE[0]:g} <= low <= high "
                         f"<= {M_RANGE[1]:g}, got {m_range!r}") from None
    if not hi >= lo:
        raise ValueError(f"m_range must be (low, high) with low <= high, got {m_range!r}")
    if isinstance(n_grid, bool) or not isinstance(n_grid, (int, np.integer)) or n_grid < 2:
        raise ValueError(f"n_grid must be an integer >= 2, got {n_grid!r}")
    ph = _check_phi(phi)
    prob = _Problem(start, goal)
    limits = Limits(kappa_max=kappa_max, tau_max=tau_max, climb_max=climb_max)
    return _flyable(prob, limits, lo, hi, int(n_grid), ph, search_phi)


def _flyable(prob: _Problem, limits: Limits, lo: float, hi: float, n_grid: int, ph: tuple,
             search_phi: bool) -> PH3DPath:
    """:func:`flyable` after its checks, for the bounds of ``limits``."""
    kappa_max, tau_max, climb_max = limits.kappa_max, limits.tau_max, limits.climb_max
    tries = [ph] + ([p for p in _PHI_SET if p != ph] if search_phi else [])
    search = _search_kappa if tau_max is None and climb_max is None else _search
    for p in tries:
        path = search(prob, p, limits, lo, hi, n_grid)
        if path is not None:
            return path
    bounds = f"kappa_max={kappa_max:g}"
    if tau_max is not None:
        bounds += f", tau_max={tau_max:g}"
    if climb_max is not None:
        bounds += f", climb_max={climb_max:g}"
    angles = f"{len(tries)} choices of the free angles" if search_phi else f"phi={ph}"
    raise NoPathError(f"no PH quintic with scalings m0, m5 in [{lo:g}, {hi:g}] and {angles} "
                      f"meets {bounds} (chord {prob.c:.6g})")


# --------------------------------------------------------------------------- family


class PH3DFamily(Family):
    """The spatial PH family as the coordinator and the env's action codec see it:
    words the free-angle choices of :data:`PHI_WORDS` (the default first),
    parameters the tangent scalings ``m0, m5`` (thesis eq. 3.7.19). Every single
    quintic :meth:`shortest` and :meth:`lengthen` return carries its word, and
    :meth:`build` with that word and its ``m0, m5`` makes the same path; a chain of
    quintics (where no single one is flyable) carries its guide radius and its
    legs' parameters, which :meth:`build` takes too, but no env action."""

    name = "ph3d"
    dim = 3
    words: tuple[str, ...] = tuple(PHI_WORDS)
    param_names = ("m0", "m5")

    def param_bounds(self, limits: Limits) -> dict[str, tuple[float, float]]:
        """``m0, m5`` in ``[M_MIN, limits.scale_max]`` (see :data:`M_MIN`)."""
        hi = max(float(limits.scale_max), M_MIN)
        return {"m0": (M_MIN, hi), "m5": (M_MIN, hi)}

    def build(self, start, goal, params: dict, limits: Limits) -> PH3DPath:
        """:func:`hermite` with ``params["m0"], params["m5"]`` (default 1, as the planar
        family) and the free angles of ``params["word"]``; without a word, those of
        ``params["phi"]`` if present, else the default. A ``phi`` that contradicts
        the word is a ``ValueError``; other keys (e.g. ``"waypoint"``) are ignored.
        With ``params["legs"]`` (a chain's, see :meth:`shortest`) the chain of those
        legs. The path is returned whether or not it is flyable."""
        if isinstance(params, dict) and "legs" in params:
            return chains.rebuild(self, start, goal, params, limits,
                                  lambda a, b, p: hermite(a, b, *self._leg_args(p)))
        return hermite(start, goal, *self._leg_args(params))

    def _leg_args(self, params: dict) -> tuple:
        """``m0, m5, phi`` of :meth:`build`'s params, checked as it checks them."""
        if not isinstance(params, dict):
            raise ValueError(f"params must be a dict with m0 and m5, got {params!r}")
        phi = params.get("phi", _PHI_SET[0])
        if "word" in params:
            word = params["word"]
            if word not in PHI_WORDS:
                raise ValueError(f"params['word'] must be one of {self.words}, got {word!r}")
            if "phi" in params and _check_phi(phi) != PHI_WORDS[word]:
                raise ValueError(f"params['phi'] = {phi!r} contradicts params['word'] = "
                                 f"{word!r}, whose angles are {PHI_WORDS[word]}")
            phi = PHI_WORDS[word]
        return params.get("m0", 1.0), params.get("m5", 1.0), phi

    def build_via(self, start, waypoint, goal, params: dict, limits: Limits,
                  flyable_only: bool = False) -> Path:
        """:meth:`Family.build_via` (the same path, the same errors in the same
        order). With ``flyable_only`` the second leg's curvature maximum comes from
        one compiled call (:func:`_kmax_nb`) and a leg it refuses is never made into
        a path: under random env actions most are refused."""
        if isinstance(params, dict) and "legs" in params:   # a chain from the waypoint
            return super().build_via(start, waypoint, goal, params, limits, flyable_only)
        m0, m5, ph = self._leg_args(params)
        m0, m5, ph = _scaling("m0", m0), _scaling("m5", m5), _check_phi(ph)
        a, b = _pose_vals(waypoint, "start"), _pose_vals(goal, "goal")
        km = -1.0
        if flyable_only:
            bound = limits.kappa_max * (1 + 1e-9) + 1e-9   # is_flyable's test
            fs, status, km, exact = _leg_kmax_nb(*a, *b, m0, m5, *ph, bound)
            if fs == 0 and status == 1:
                raise _no_length()
            if fs == 0 and status == 0 and km > bound:
                raise unflyable_leg(km, limits, exact)
        leg2 = _Problem(waypoint, goal).path(m0, m5, ph)
        if km >= 0.0:   # (exact: a leg that passed the screen)
            leg2.__dict__["_max_kappa"] = km  # the same computation on the same path
        if flyable_only and not leg2.is_flyable(limits):
            raise unflyable_leg(leg2.max_curvature, limits)
        leg1 = self.shortest(start, waypoint, limits)
        p = dict(leg2.params)  # two_legs' params
        p["waypoint"] = tuple(as_pose(waypoint, 3))
        if isinstance(leg1, chains.ChainPath):   # PH3DViaPath samples two quintics
            return PiecewisePath([leg1, leg2], kind=self.name, params=p)
        return PH3DViaPath([leg1, leg2], kind=self.name, params=p)

    def shortest(self, start, goal, limits: Limits) -> PH3DPath:
        """:func:`flyable` with the limits' curvature, torsion and climb bounds over
        :meth:`param_bounds`; the default free angles first, the other words only
        when no path exists with them, so ``params["word"]`` is usually the first.
        Where no one quintic meets the bounds (near goals, sharp turns), a
        :class:`~unison.planners.chains.ChainPath` of such quintics through poses
        along a 3D Dubins guide (:func:`chains.chain`)."""
        try:
            return self._single(start, goal, limits)
        except NoPathError:
            pass
        return chains.chain(self, as_pose3d(start, "start"), as_pose3d(goal, "goal"), limits,
                            lambda a, b: self._single(a, b, limits))

    def _single(self, start, goal, limits: Limits) -> PH3DPath:
        """The shortest single quintic of :meth:`shortest`."""
        lo, hi = self.param_bounds(limits)["m0"]
        if type(limits) is Limits and hi <= M_RANGE[1]:
            # flyable's checks of these bounds are the ones Limits made
            return _flyable(_Problem(start, goal), limits, lo, hi, 16, _PHI_SET[0], True)
        return flyable(start, goal, limits.kappa_max, limits.tau_max, limits.climb_max,
                       m_range=(lo, hi), search_phi=True)

    def lengthen(self, start, goal, length: float, limits: Limits,
                 rtol: float = 1e-9) -> PH3DPath:
        """A flyable path of length ``length`` (relative tolerance ``rtol``), with the
        shortest path's free angles.

        The length is continuous in ``(m0, m5)``, so a log grid of 20 x 20 scalings
        over :meth:`param_bounds` is screened in one pass; every grid edge whose two
        ends are flyable and whose lengths straddle the target is a bracket. Brent's
        method solves the exact ``L = length`` on the brackets in order of their
        flyability margin (the larger of the two ends' ``kappa / kappa_max``,
        ``|tau| / tau_max``, climb ratios, smallest first) until a result passes the
        exact check, at most 8 brackets; if none does, the same with the other words'
        free angles, on 12 x 12 grids. :class:`NoPathError` when nothing works."""
        length = check_positive("length", length)
        rtol = check_positive("rtol", rtol)
        base = self.shortest(start, goal, limits)
        if abs(base.length - length) <= rtol * length:
            return base
        if length < base.length:
            raise NoPathError(f"length {length:.9g} is below the shortest flyable PH path "
                              f"({base.length:.9g})")
        if isinstance(base, chains.ChainPath):
            return chains.lengthen(self, start, goal, length, limits, rtol,
                                   lambda a, b: self._single(a, b, limits),
                                   lambda a, b, n: self.lengthen(a, b, n, limits, rtol))
        prob = _Problem(start, goal)
        lo, hi = self.param_bounds(limits)["m0"]
        others = [p for p in _PHI_SET if p != base.params["phi"]]
        reach: list[float] = []
        # The other angles on a coarser grid: they are a fallback, screened together.
        for phis, n in (([base.params["phi"]], 20), (others, 12)):
            path, fly = _lengthen_on_grid(prob, phis, n, length, limits, lo, hi, rtol)
            if path is not None:
                return path
            reach.extend(fly)
        span = (f"flyable grid lengths {min(reach):.9g} to {max(reach):.9g}" if reach
                else "no flyable grid point")
        raise NoPathError(f"no flyable PH path of length {length:.9g} with m0, m5 in "
                          f"[{lo:g}, {hi:g}] and {len(others) + 1} choices of the free "
                          f"angles ({span})")


def _lengthen_on_grid(prob: _Problem, phis: list, n: int, length: float, limits: Limits,
                      lo: float, hi: float, rtol: float) -> tuple[PH3DPath | None, list[float]]:
    """:meth:`PH3DFamily.lengthen` over the free angles ``phis`` on an ``n x n`` grid,
    all screened in one pass: the path, or None and the flyable grid lengths."""
    lg = np.linspace(math.log(lo), math.log(hi), n)
    g0, g5 = np.meshgrid(lg, lg, indexing="ij")
    k = len(phis)
    ang = np.repeat(np.array(phis, dtype=float), n * n, axis=0)
    L, ratio = prob.screen(np.tile(np.exp(g0.ravel()), k), np.tile(np.exp(g5.ravel()), k),
                           (ang[:, 0], ang[:, 1], ang[:, 2]), limits)
    L, ratio = L.reshape(k, n, n), ratio.reshape(k, n, n)
    # Edges along m0 and along m5: (margin, angles index, end a, end b).
    brackets = []
    for axis in (1, 2):
        a_sl = [slice(None)] * 3
        b_sl = [slice(None)] * 3
        a_sl[axis], b_sl[axis] = slice(0, n - 1), slice(1, n)
        worst = np.maximum(ratio[tuple(a_sl)], ratio[tuple(b_sl)])
        cross = (L[tuple(a_sl)] - length) * (L[tuple(b_sl)] - length) <= 0.0
        for q, i, j in zip(*np.nonzero(cross & (worst <= 1.0))):
            b = (i + 1, j) if axis == 1 else (i, j + 1)
            brackets.append((float(worst[q, i, j]), int(q), (int(i), int(j)), b))
    brackets.sort()
    for _, q, a, b in brackets[:8]:
        ph = phis[q]
        la = np.array([g0[a], g5[a]])
        lb = np.array([g0[b], g5[b]])

        def scal(x: float, la=la, lb=lb) -> tuple[float, float]:
            m = np.exp(la + x * (lb - la))
            return float(m[0]), float(m[1])

        x = brentq(lambda v, scal=scal, ph=ph: prob.length(*scal(v), ph) - length, 0.0, 1.0,
                   xtol=1e-15, rtol=1e-15, maxiter=200)
        try:
            path = prob.path(*scal(x), ph)
        except NoPathError:
            continue
        if abs(path.length - length) <= rtol * length and path.is_flyable(limits):
            return path, []
    return None, [float(v) for v in L[ratio <= 1.0]]

FAMILY = PH3DFamily()
