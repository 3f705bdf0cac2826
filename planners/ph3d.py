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
its parameters ``m0, m5``, so every path it returns is rebuilt by ``build`` from
``params["word"], params["m0"], params["m5"]``, i.e. by an env action.

Quaternions are arrays ``(..., 4)`` ordered ``(w, x, y, z)``; vectors ``(..., 3)``.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np
from scipy.optimize import brentq

from .base import (
    Family,
    Limits,
    NoPathError,
    Path,
    as_pose3d,
    check_array,
    check_finite,
    check_positive,
)

__all__ = [
    "FAMILY",
    "COORD_MAX",
    "M_MIN",
    "M_RANGE",
    "PHI_WORDS",
    "PH3DFamily",
    "PH3DPath",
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


def _hodograph_bernstein(A0, A1, A2):
    """Bernstein coefficients ``(..., 5, 3)`` of ``r'`` and ``(..., 5)`` of ``|r'|``.

    ``h = (P00, P01, (P02 + 2 P11)/3, P12, P22)`` with ``Pjk = vec(Aj i Ak*)``;
    ``sigma`` the same with the 4-vector dot product (thesis eq. 3.6.5d).
    """
    P00, P01, P02 = qiq(A0, A0), qiq(A0, A1), qiq(A0, A2)
    P11, P12, P22 = qiq(A1, A1), qiq(A1, A2), qiq(A2, A2)
    h = np.stack([P00, P01, (P02 + 2.0 * P11) / 3.0, P12, P22], axis=-2)

    def dot(a, b):
        return np.sum(a * b, axis=-1)

    sig = np.stack([dot(A0, A0), dot(A0, A1), (dot(A0, A2) + 2.0 * dot(A1, A1)) / 3.0,
                    dot(A1, A2), dot(A2, A2)], axis=-1)
    return h, sig


def _horner(coef: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Evaluate power-basis coefficients ``coef`` (``(..., k, c)``, constant first) at
    ``t`` (``(n,)``): ``(..., n, c)``, as one matrix product with the powers of ``t``."""
    return _eval_pow(coef, _powers(t, coef.shape[-2]))


def _eval_pow(coef: np.ndarray, T: np.ndarray) -> np.ndarray:
    k = coef.shape[-2]
    if coef.ndim == 2:
        return T[:, :k] @ coef
    # Stack the batch into one product: (n, k) @ (k, K * c).
    flat = np.moveaxis(coef, -2, 0).reshape(k, -1)
    out = (T[:, :k] @ flat).reshape((T.shape[0],) + coef.shape[:-2] + coef.shape[-1:])
    return np.moveaxis(out, 0, -2)


def _powers(t: np.ndarray, k: int) -> np.ndarray:
    """``(n, k)`` matrix of ``t**j``, ``j < k``."""
    return np.cumprod(np.concatenate([np.ones((t.size, 1)),
                                      np.repeat(t[:, None], k - 1, axis=1)], axis=1), axis=1)


def _derivs_pow(h: np.ndarray) -> np.ndarray:
    """Power-basis coefficients ``(..., 5, 9)`` of the first three derivatives side by
    side (columns 0-2, 3-5, 6-8; missing high powers zero), from the Bernstein ``h``."""
    c1 = np.einsum("kj,...jc->...kc", _B4_TO_POW, h)
    out = np.zeros(h.shape[:-2] + (5, 9))
    out[..., :, 0:3] = c1
    k = np.arange(1, 5, dtype=float)[:, None]
    out[..., :4, 3:6] = c1[..., 1:, :] * k
    out[..., :3, 6:9] = out[..., 1:4, 3:6] * k[:3]
    return out


def _shape(C: np.ndarray, t: np.ndarray):
    """Curvature, torsion, sin(climb) and the hodograph at ``t`` from coefficients ``C``.

    Curvature ``|r' x r''| / |r'|^3``, torsion ``(r' x r'') . r''' / |r' x r''|^2``
    (thesis eq. A.2.1-A.2.2). Where double precision cannot determine the torsion
    to ``1e-6 / |r'|`` nor to 1e-6 of its value (a straight piece, an inflection, a
    planar curve) it is reported as 0; see the comment below for the rounding model.
    """
    D = _horner(C, t)
    x1, y1, z1, x2, y2, z2, x3, y3, z3 = (D[..., k] for k in range(9))
    cx = y1 * z2 - z1 * y2
    cy = z1 * x2 - x1 * z2
    cz = x1 * y2 - y1 * x2
    cr2 = cx * cx + cy * cy + cz * cz
    sp2 = x1 * x1 + y1 * y1 + z1 * z1
    sp = np.sqrt(sp2)
    # Torsion is taken as determined where the rounding of its numerator, about
    # eps S^3 with S the largest Bernstein coefficient of r', r'', r''' (rounding
    # of the coefficients, not only of this evaluation: data planar in a tilted
    # plane give a curve planar only to ~eps), moves it by less than 1e-6 / |r'|
    # (|r'| is the length scale, t spanning [0, 1]) or by less than 1e-6 of its
    # value (with r' x r'' itself accurate to 1e-6). Elsewhere (a straight piece,
    # an inflection, a planar curve) it is 0.
    Bc = np.einsum("kj,...jc->...kc", _POW_TO_B4, C)
    S = np.sqrt(np.max(np.sum(Bc.reshape(Bc.shape[:-1] + (3, 3)) ** 2, axis=-1),
                       axis=(-2, -1)))[..., None]
    num = cx * x3 + cy * y3 + cz * z3
    noise = _EPS * S * S
    ok = ((cr2 > 1e6 * noise * S * sp)
          | ((np.abs(num) > 1e6 * noise * S) & (cr2 > 4e12 * noise * noise)))
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.sqrt(cr2) / (sp2 * sp)
        tau = np.where(ok, num / np.where(ok, cr2, 1.0), 0.0)
        sin_climb = z1 / sp
    return kappa, tau, sin_climb, D[..., 0:3]


# --------------------------------------------------------------------------- Hermite core


def _frame(chord: np.ndarray) -> np.ndarray:
    """Unit quaternion taking +x to the unit chord (the least rotation; about z when
    the chord is horizontal, so planar data stay exactly planar)."""
    return qmul(preimage(chord), np.array([0.0, -1.0, 0.0, 0.0]))


def _hermite_frame(t0: np.ndarray, t1: np.ndarray, m0: np.ndarray, m5: np.ndarray,
                   phi: tuple[float, float, float]):
    """Preimages ``(K, 4)`` for unit chord ``(1, 0, 0)`` and unit end tangents
    ``t0, t1`` (frame coordinates), scalings ``m0, m5`` (``(K,)``).

    Farouki, al-Kandari & Sakkalis 2002: ``A0 = A(d0, phi0)``, ``A2 = A(d1, phi2)``,
    ``alpha = 120 (p5 - p0) - 15 (d0 + d1) + 5 (A0 i A2* + A2 i A0*)``,
    ``A1 = -3/4 (A0 + A2) + 1/4 A(alpha, phi1)``.
    """
    d0 = m0[:, None] * t0
    d1 = m5[:, None] * t1
    A0 = preimage(d0, phi[0])
    A2 = preimage(d1, phi[2])
    alpha = -15.0 * (d0 + d1) + 10.0 * qiq(A0, A2)
    alpha[:, 0] += 120.0
    A1 = -0.75 * (A0 + A2) + 0.25 * preimage(alpha, phi[1])
    return A0, A1, A2


def _data(start, goal):
    a = as_pose3d(start, "start")
    b = as_pose3d(goal, "goal")
    p0 = np.array([a.x, a.y, a.z])
    p5 = np.array([b.x, b.y, b.z])
    for name, p in (("start", p0), ("goal", p5)):
        if np.max(np.abs(p)) > COORD_MAX:
            raise ValueError(f"{name} position must lie within {COORD_MAX:g} of the origin "
                             f"in each coordinate, got {tuple(p)}")
    chord = p5 - p0
    c = float(np.linalg.norm(chord))
    if not c > 1e-12 * max(1.0, float(np.max(np.abs(p0))), float(np.max(np.abs(p5)))):
        raise NoPathError("start and goal positions coincide: a PH quintic needs a "
                          "non-zero chord p5 - p0")
    q = _frame(chord / c)
    R = _rotmat(q)
    t0 = R.T @ a.tangent()
    t1 = R.T @ b.tangent()
    return p0, p5, c, q, t0, t1


def _scaling(name: str, value: Any) -> float:
    v = check_positive(name, value)
    if not M_RANGE[0] <= v <= M_RANGE[1]:
        raise ValueError(f"{name} must lie in [{M_RANGE[0]:g}, {M_RANGE[1]:g}], got {value!r}")
    return v


def _check_phi(phi) -> tuple[float, float, float]:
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
        self.p0 = check_array("p0", p0, (3,))
        if self.p0.shape != (3,):
            raise ValueError(f"p0 must have shape (3,), got {self.p0.shape}")
        A = [check_array(n, v, (4,)) for n, v in (("A0", A0), ("A1", A1), ("A2", A2))]
        for n, a in zip(("A0", "A1", "A2"), A):
            if a.shape != (4,):
                raise ValueError(f"{n} must be a quaternion of shape (4,), got {a.shape}")
        self.A = np.stack(A)
        self.params = dict(params or {})
        h, sig = _hodograph_bernstein(self.A[0], self.A[1], self.A[2])
        self._h = h
        self._sig = sig
        self._C = _derivs_pow(h)
        self._c1 = self._C[:, 0:3]
        # s(t): Bernstein coefficients (1/5) cumulative sums of sigma_k (degree 5).
        s_bern = np.concatenate([[0.0], np.cumsum(sig)]) / 5.0
        self._length = float(s_bern[-1])
        self._sig_pow = _B4_TO_POW @ sig
        self._s_pow = np.concatenate([[0.0], self._sig_pow / np.arange(1, 6)])
        if not (np.isfinite(self._length) and self._length > 0.0):
            raise NoPathError("the preimage A(t) is zero: the path has no length")
        self._check_regular()
        # Table for Newton's starting guesses: s on a uniform t grid.
        self._t_tab = np.linspace(0.0, 1.0, 65)
        self._s_tab = np.polynomial.polynomial.polyval(self._t_tab, self._s_pow)
        self._s_tab[0], self._s_tab[-1] = 0.0, self._length

    def _check_regular(self) -> None:
        # sigma >= 0 is a degree-4 polynomial; its minimum lies at an end or at a
        # real root of sigma' in (0, 1).
        der = self._sig_pow[1:] * np.arange(1, 5)
        roots = np.roots(der[::-1]) if np.any(der != 0.0) else np.array([])
        cand = [0.0, 1.0] + [float(r.real) for r in roots
                             if abs(r.imag) <= 1e-9 and 0.0 < r.real < 1.0]
        vals = np.polynomial.polynomial.polyval(np.array(cand), self._sig_pow)
        i = int(np.argmin(vals))
        if vals[i] <= _CUSP_RTOL * self._length:
            raise NoPathError(f"the hodograph vanishes at t = {cand[i]:.6g}: the PH curve "
                              f"has a cusp there (no tangent), try other scalings")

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

    def _point(self, t: np.ndarray) -> np.ndarray:
        # Integrate the power-basis hodograph term by term.
        c = self._c1 / np.arange(1, 6, dtype=float)[:, None]
        return self.p0 + _horner(c, t) * t[:, None]

    def _t_of_s(self, s: np.ndarray) -> np.ndarray:
        """Safeguarded Newton on ``s(t) = s``: Newton steps inside the bracket from the
        table, bisection when a step leaves it; at most 30 iterations."""
        j = np.clip(np.searchsorted(self._s_tab, s, side="right") - 1, 0, 63)
        lo = self._t_tab[j].copy()
        hi = self._t_tab[j + 1].copy()
        s_lo, s_hi = self._s_tab[j], self._s_tab[j + 1]
        w = s_hi - s_lo
        with np.errstate(divide="ignore", invalid="ignore"):
            frac = np.where(w > 0.0, (s - s_lo) / np.where(w > 0.0, w, 1.0), 0.0)
        t = lo + frac * (hi - lo)
        tol = 1e-14 * self._length
        for _ in range(30):
            f = np.polynomial.polynomial.polyval(t, self._s_pow) - s
            if np.all(np.abs(f) <= tol):
                break
            lo = np.where(f < 0.0, t, lo)
            hi = np.where(f > 0.0, t, hi)
            d = np.polynomial.polynomial.polyval(t, self._sig_pow)
            with np.errstate(divide="ignore", invalid="ignore"):
                tn = t - f / d
            bad = ~((tn >= lo) & (tn <= hi))
            t = np.where(np.abs(f) <= tol, t, np.where(bad, 0.5 * (lo + hi), tn))
        return np.clip(t, 0.0, 1.0)

    # -- the Path interface ------------------------------------------------------

    def _pose_t(self, t: np.ndarray) -> np.ndarray:
        pos = self._point(t)
        d = _horner(self._c1, t)
        heading = np.arctan2(d[:, 1], d[:, 0])
        climb = np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))
        return np.column_stack([pos, heading, climb])

    def _pose(self, s: np.ndarray) -> np.ndarray:
        return self._pose_t(self._t_of_s(s))

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        return _shape(self._C, self._t_of_s(s))[0]

    def _sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # one arc-length inversion for both, as in the planar PH path
        t = self._t_of_s(s)
        return self._pose_t(t), _shape(self._C, t)[0]

    def _torsion(self, s: np.ndarray) -> np.ndarray:
        return _shape(self._C, self._t_of_s(s))[1]

    def curvature_t(self, t: Any) -> np.ndarray:
        """Curvature at curve parameters ``t``."""
        return _shape(self._C, check_array("t", t).ravel())[0]

    def torsion_t(self, t: Any) -> np.ndarray:
        """Torsion at curve parameters ``t`` (0 where ``r' x r''`` vanishes)."""
        return _shape(self._C, check_array("t", t).ravel())[1]

    @cached_property
    def _maxima(self) -> tuple[float, float, float]:
        """(max curvature, max |torsion|, max |climb|) over the path.

        Sampled at 1025 parameters; each local maximum is then refined by four
        parabolic (Newton on the sampled derivative) steps on stencils of
        half-width ``h, h/8, h/64, h/512`` (``h`` the sample spacing), each kept inside
        ``[0, 1]`` and falling back to the best stencil point when the parabola is
        not concave. The result is the largest value actually evaluated, so it never
        exceeds the true maximum and falls short of it by a fourth-order term.
        Torsion peaks narrower than the samples (near almost-inflections) are found
        separately (:meth:`_torsion_spikes`).
        """
        C = self._C

        def values(t):
            k, tau, sc, _ = _shape(C, t)
            return np.stack([k, np.abs(tau), np.abs(sc)])

        n = 1025
        tg = np.linspace(0.0, 1.0, n)
        vg = values(tg)
        best = vg.max(axis=1)
        # Local maxima of each quantity (ends included); a plateau counts once.
        pad = np.concatenate([np.full((3, 1), -np.inf), vg, np.full((3, 1), -np.inf)], 1)
        qi, ti = np.nonzero((vg > pad[:, :-2]) & (vg >= pad[:, 2:]))
        t = tg[ti]
        f0 = vg[qi, ti]
        idx = np.arange(qi.size)
        h = 1.0 / (n - 1)
        for _ in range(4):
            tm, tp = np.maximum(t - h, 0.0), np.minimum(t + h, 1.0)
            vals = values(np.concatenate([tm, tp]))[np.concatenate([qi, qi]),
                                                    np.concatenate([idx, idx + idx.size])]
            fm, fp = vals[: idx.size], vals[idx.size:]
            best_here = np.maximum(np.maximum(fm, fp), f0)
            for q in range(3):
                m = qi == q
                if np.any(m):
                    best[q] = max(best[q], float(np.max(best_here[m])))
            # Vertex of the parabola through (tm, fm), (t, f0), (tp, fp).
            hm, hp = t - tm, tp - t
            with np.errstate(divide="ignore", invalid="ignore"):
                sm = (f0 - fm) / hm
                sp = (fp - f0) / hp
                curv = (sp - sm) / (0.5 * (hm + hp))
                slope = 0.5 * (sm + sp) - 0.25 * curv * (hp - hm)
                step = -slope / curv
            good = np.isfinite(step) & (curv < 0.0) & (np.abs(step) <= 2.0 * h)
            pick = np.where(fm >= fp, tm, tp)
            fall = np.where(np.maximum(fm, fp) > f0, pick, t)
            t = np.clip(np.where(good, t + step, fall), 0.0, 1.0)
            f0 = values(t)[qi, idx]
            for q in range(3):
                m = qi == q
                if np.any(m):
                    best[q] = max(best[q], float(np.max(f0[m])))
            h /= 8.0
        self._kg = vg[0]
        climb = math.asin(min(1.0, float(best[2])))
        return float(best[0]), float(best[1]), climb

    @cached_property
    def _spike(self) -> float:
        # Only when torsion is asked for: is_flyable checks curvature first.
        kg = self._maxima and self._kg
        return self._torsion_spikes(np.linspace(0.0, 1.0, kg.size), kg)

    def _torsion_spikes(self, tg: np.ndarray, kg: np.ndarray) -> float:
        """Largest |torsion| near the interior curvature minima of the samples.

        Near an almost-inflection ``r' x r''`` passes close to zero and the torsion
        peaks over a parameter width ``w = |r' x r''| / |r' x r'''|`` that the uniform
        samples can miss. Each minimum is located by 30 golden-section steps on the
        curvature (bracket 2/1024 shrunk to ~1e-9), then |torsion| is maximized by 40
        more on ``t0 +- 4 w``.
        """
        C = self._C
        def width(t):
            D = _horner(C, t)
            r1, r2, r3 = D[:, 0:3], D[:, 3:6], D[:, 6:9]
            return (np.linalg.norm(np.cross(r1, r2), axis=1)
                    / np.maximum(np.linalg.norm(np.cross(r1, r3), axis=1), 1e-300))

        h = tg[1] - tg[0]
        inner = np.nonzero((kg[1:-1] < kg[:-2]) & (kg[1:-1] <= kg[2:]))[0] + 1
        # Peaks wider than a few samples are already resolved by the sampling.
        inner = inner[width(tg[inner]) < 4.0 * h] if inner.size else inner
        if inner.size == 0:
            return 0.0
        t0 = _golden(lambda t: -_shape(C, t)[0], tg[inner - 1], tg[inner + 1], 30)
        w = np.clip(width(t0), 1e-15, h)
        lo, hi = np.clip(t0 - 4 * w, 0.0, 1.0), np.clip(t0 + 4 * w, 0.0, 1.0)
        t1 = _golden(lambda t: np.abs(_shape(C, t)[1]), lo, hi, 40)
        cand = np.concatenate([t0, t1])
        return float(np.max(np.abs(_shape(C, cand)[1])))

    @property
    def max_curvature(self) -> float:
        return self._maxima[0]

    @property
    def max_torsion(self) -> float:
        return max(self._maxima[1], self._spike)

    @property
    def max_climb(self) -> float:
        return self._maxima[2]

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
    p0, _, c, q, t0, t1 = _data(start, goal)
    A0, A1, A2 = _hermite_frame(t0, t1, np.array([m0]), np.array([m5]), ph)
    return _to_world(p0, c, q, A0[0], A1[0], A2[0], m0, m5, ph)


def _to_world(p0, c, q, A0, A1, A2, m0, m5, ph) -> PH3DPath:
    # The hodograph scales with the chord, so the preimage with its square root;
    # the frame turns it by left multiplication (q A i A* q* = q (A i A*) q*).
    sc = math.sqrt(c)
    A = sc * qmul(q, np.stack([A0, A1, A2]))
    ph = tuple(float(v) for v in ph)
    params = {"m0": float(m0), "m5": float(m5), "phi": ph}
    # Angles off the table (only from the free functions) have no word: the
    # codec then refuses to encode the path instead of replaying another one.
    word = _WORD_OF.get(ph)
    if word is not None:
        params["word"] = word
    return PH3DPath(p0, A[0], A[1], A[2], params)


class _Problem:
    """One start/goal pair prepared for many scalings: chord frame, unit tangents."""

    def __init__(self, start: Any, goal: Any):
        self.start, self.goal = start, goal
        self.p0, _, self.c, self.q, self.t0, self.t1 = _data(start, goal)
        self.R = _rotmat(self.q)

    def screen(self, m0: np.ndarray, m5: np.ndarray, ph, limits: Limits):
        """Lengths and flyability ratios for scalings ``m0, m5`` (``(K,)``) in one
        vectorized pass. The ratio is the largest of ``kappa / kappa_max``, ``|tau| /
        tau_max`` and ``sin|climb| / sin climb_max`` sampled at 64 parameters (so it
        can only underestimate; the exact check must follow), ``inf`` at a cusp."""
        A0, A1, A2 = _hermite_frame(self.t0, self.t1, m0, m5, ph)
        h, sig = _hodograph_bernstein(A0, A1, A2)
        length = np.sum(sig, axis=-1) / 5.0
        kappa, tau, _, d1 = _shape(_derivs_pow(h), _SCREEN_T)
        speed = np.sqrt(np.sum(d1 * d1, axis=-1))
        with np.errstate(invalid="ignore", divide="ignore"):
            # Curvature and torsion scale as 1/chord (the frame curve has unit chord).
            ratio = kappa.max(axis=1) / (limits.kappa_max * self.c)
            if limits.tau_max is not None:
                ratio = np.maximum(ratio, np.abs(tau).max(axis=1) / (limits.tau_max * self.c))
            if limits.climb_max is not None:
                vz = np.abs(d1 @ self.R[2]) / speed
                ratio = np.maximum(ratio, vz.max(axis=1) / math.sin(limits.climb_max))
        bad = ~(speed.min(axis=1) > 1e-9 * length) | ~np.isfinite(ratio)
        return length * self.c, np.where(bad, np.inf, ratio)

    def length(self, m0: float, m5: float, ph) -> float:
        A0, A1, A2 = _hermite_frame(self.t0, self.t1, np.array([m0]), np.array([m5]), ph)
        return float(np.sum(_hodograph_bernstein(A0, A1, A2)[1]) / 5.0 * self.c)

    def path(self, m0: float, m5: float, ph) -> PH3DPath:
        A0, A1, A2 = _hermite_frame(self.t0, self.t1, np.array([m0]), np.array([m5]), ph)
        return _to_world(self.p0, self.c, self.q, A0[0], A1[0], A2[0], m0, m5, ph)


_SCREEN_T = np.linspace(0.0, 1.0, 64)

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


def _search(prob: _Problem, ph, limits: Limits, lo: float, hi: float,
            n_grid: int) -> PH3DPath | None:
    """Shortest flyable path over a log grid of ``(m0, m5)`` in ``[lo, hi]^2`` refined
    twice around its best point; at most 12 candidates get the exact check."""
    llo, lhi = math.log(lo), math.log(hi)
    lg = np.linspace(llo, lhi, n_grid)
    g0, g5 = np.meshgrid(lg, lg, indexing="ij")
    ms0, ms5 = np.exp(g0.ravel()), np.exp(g5.ravel())
    L, ratio = prob.screen(ms0, ms5, ph, limits)
    ok = ratio <= 1.0
    all_m0, all_m5, all_L, all_ok = [ms0], [ms5], [L], [ok]
    step = lg[1] - lg[0]
    for _ in range(2):
        if not np.any(ok) or step == 0.0:
            break
        i = int(np.argmin(np.where(ok, all_L[-1], np.inf)))
        c0, c5 = math.log(ms0[i]), math.log(ms5[i])
        f0 = np.clip(np.linspace(c0 - step, c0 + step, 9), llo, lhi)
        f5 = np.clip(np.linspace(c5 - step, c5 + step, 9), llo, lhi)
        g0, g5 = np.meshgrid(f0, f5, indexing="ij")
        ms0, ms5 = np.exp(g0.ravel()), np.exp(g5.ravel())
        L, ratio = prob.screen(ms0, ms5, ph, limits)
        ok = ratio <= 1.0
        all_m0.append(ms0)
        all_m5.append(ms5)
        all_L.append(L)
        all_ok.append(ok)
        step /= 4.0
    m0a, m5a = np.concatenate(all_m0), np.concatenate(all_m5)
    La, oka = np.concatenate(all_L), np.concatenate(all_ok)
    for i in [i for i in np.argsort(La, kind="stable") if oka[i]][:12]:
        try:
            path = prob.path(float(m0a[i]), float(m5a[i]), ph)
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
    tries = [ph] + ([p for p in _PHI_SET if p != ph] if search_phi else [])
    for p in tries:
        path = _search(prob, p, limits, lo, hi, int(n_grid))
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
    parameters the tangent scalings ``m0, m5`` (thesis eq. 3.7.19). Every path
    :meth:`shortest` and :meth:`lengthen` return carries its word, and :meth:`build`
    with that word and its ``m0, m5`` makes the same path."""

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
        The path is returned whether or not it is flyable."""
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
        return hermite(start, goal, params.get("m0", 1.0), params.get("m5", 1.0), phi)

    def shortest(self, start, goal, limits: Limits) -> PH3DPath:
        """:func:`flyable` with the limits' curvature, torsion and climb bounds over
        :meth:`param_bounds`; the default free angles first, the other words only
        when no path exists with them, so ``params["word"]`` is usually the first."""
        lo, hi = self.param_bounds(limits)["m0"]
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
