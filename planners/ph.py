"""Planar quintic Pythagorean-hodograph (PH) paths (thesis sec. 2.4, appendix B).

A planar PH quintic is the integral of the square of a complex quadratic, the
*preimage* ``w(t) = w0 (1-t)^2 + 2 w1 (1-t) t + w2 t^2`` (Farouki & Neff 1995):
``r'(t) = w(t)^2``. Its parametric speed ``sigma(t) = |w(t)|^2`` is a polynomial,
so the arc length is exact; curvature and offsets are rational.

First-order Hermite data (two poses and tangent magnitudes) give four preimages
in closed form; :func:`hermite` keeps the one of least bending energy.
The tangent magnitudes are the thesis's tangent scalings (eq. 2.4.16) made
scale-free: ``|d0| = c0 |p5 - p0|``, ``|d1| = c5 |p5 - p0|``. :func:`flyable`
searches ``(c0, c5)`` for the shortest path whose curvature respects a bound
(thesis sec. 2.4.1), and :data:`FAMILY` exposes the family to the coordinator.

All Hermite work happens in the canonical frame of the chord (``p0 = 0``,
``p5 = 1``), where the search is scale-free; world paths follow by the similarity
``r -> p0 + (p5 - p0) r``, i.e. ``w -> sqrt(p5 - p0) w``.
"""

from __future__ import annotations

import cmath
import math
from typing import Any

import numpy as np
from scipy.optimize import brentq

from .base import (
    Family,
    Limits,
    NoPathError,
    Path,
    as_pose2d,
    check_array,
    check_finite,
    check_positive,
)

__all__ = ["FAMILY", "PHFamily", "PHPath", "flyable", "hermite", "C_LO", "C_RANGE"]

#: Lower bound of the tangent scalings the family searches and the env's actions
#: span (see :meth:`PHFamily.param_bounds` for why it lies below the thesis's 1).
C_LO = 0.25
#: Scalings :func:`hermite` accepts at all: outside it the preimage over- or
#: underflows in double precision.
C_RANGE = (1e-6, 1e6)

# Gauss-Legendre nodes on [0, 1] for the candidates' bending energy, and uniform
# samples for the curvature maximum in the search (then refined locally).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)
_GL_T = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W
_N_SAMPLE = 33
_T_SAMPLE = np.linspace(0.0, 1.0, _N_SAMPLE)
# Relative size of |w| under which the preimage counts as vanishing (a cusp).
_CUSP_TOL = 1e-8
_NEWTON_ITERS = 60
# Relative margin the search keeps below the curvature bound, so that the sampled
# maximum's error (~1e-6 relative) does not push the exact maximum over it.
_K_MARGIN = 1e-4


# --------------------------------------------------------------------------- preimage algebra


def _power(w0, w1, w2):
    """Power-basis coefficients (c, b, a) of w(t) = c + b t + a t^2 from its
    Bernstein coefficients (thesis appendix B, quadratic preimage)."""
    return w0, 2.0 * (w1 - w0), w0 - 2.0 * w1 + w2


def _horner(coef, t):
    """sum_k coef[k] t^k for ascending coefficients (polyval without its input
    checks, which cost more than the arithmetic on the arrays of a step)."""
    out = coef[-1] * np.ones_like(t) if np.iscomplexobj(coef) else np.full_like(t, coef[-1])
    for c in coef[-2::-1]:
        out = out * t + c
    return out


def _eval_w(w0, w1, w2, t):
    """w(t) and w'(t), broadcasting the coefficients against ``t``."""
    u = 1.0 - t
    w = w0 * u * u + 2.0 * w1 * u * t + w2 * t * t
    dw = 2.0 * ((w1 - w0) * u + (w2 - w1) * t)
    return w, dw


def _near_roots(w0, w1, w2) -> np.ndarray:
    """clip(Re r, 0, 1) for both roots r of w (stacked on a new first axis): where
    |w| is smallest on [0, 1] when a root is near it. Cancellation-free roots."""
    c, b, a = _power(w0, w1, w2)
    disc = np.sqrt(b * b - 4.0 * a * c)
    q = -0.5 * np.where((np.conj(b) * disc).real < 0.0, b - disc, b + disc)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        roots = np.stack([q / a, c / q])
    return np.clip(np.where(np.isfinite(roots), roots.real, 0.0), 0.0, 1.0)


def _cusp(w0, w1, w2, troots=None) -> np.ndarray:
    """True where w(t) vanishes (relative to its coefficients) for some t in [0, 1].

    A zero of the preimage is a cusp of the curve: zero speed, unbounded curvature.
    Near a complex root r, |w| on the real axis is smallest near Re r, so testing
    |w| at clip(Re r, 0, 1) (``troots``, from :func:`_near_roots`) and at the ends
    catches exact and near zeros alike.
    """
    if troots is None:
        troots = _near_roots(w0, w1, w2)
    c, b, a = _power(w0, w1, w2)
    tol = _CUSP_TOL * (np.abs(w0) + np.abs(w1) + np.abs(w2))
    bad = np.any(np.abs(c + troots * (b + troots * a)) <= tol, axis=0)
    return bad | (np.abs(w0) <= tol) | (np.abs(w2) <= tol) | ~(tol > 0.0)


def _speed_bernstein(w0, w1, w2):
    """Bernstein coefficients s0..s4 of sigma(t) = |w(t)|^2 (curves.md, Farouki)."""
    s0 = np.abs(w0) ** 2
    s1 = (w0 * np.conj(w1)).real
    s2 = (2.0 * np.abs(w1) ** 2 + (w0 * np.conj(w2)).real) / 3.0
    s3 = (w1 * np.conj(w2)).real
    s4 = np.abs(w2) ** 2
    return s0, s1, s2, s3, s4


def _length(w0, w1, w2):
    """Exact arc length S = (s0 + ... + s4) / 5."""
    return sum(_speed_bernstein(w0, w1, w2)) / 5.0


def _candidates(d0, d1):
    """The four Hermite preimages in the canonical frame (p0 = 0, p5 = 1).

    w0 = sqrt(d0), w2 = +-sqrt(d1), w1 = -3/4 (w0 + w2) +- 1/4 sqrt(120 - 15 (d0 + d1)
    + 10 w0 w2) (Farouki & Neff 1995; curves.md). ``d0, d1``: complex arrays (n,);
    returns three (n, 4) arrays, columns (+,+), (+,-), (-,+), (-,-).
    """
    w0 = np.sqrt(d0)
    r = np.sqrt(d1)
    w2 = r[:, None] * _SIGN2
    q = np.sqrt((120.0 - 15.0 * (d0 + d1))[:, None] + (10.0 * w0 * r)[:, None] * _SIGN2)
    w0 = np.repeat(w0[:, None], 4, axis=1)
    return w0, -0.75 * (w0 + w2) + 0.25 * _SIGN1 * q, w2


_SIGN2 = np.array([1.0, 1.0, -1.0, -1.0])
_SIGN1 = np.array([1.0, -1.0, 1.0, -1.0])


def _basis(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quadratic Bernstein basis (1-t)^2, 2(1-t)t, t^2 and its derivative, (3, m)."""
    u = 1.0 - t
    return (np.stack([u * u, 2.0 * u * t, t * t]),
            np.stack([-2.0 * u, 2.0 * (u - t), 2.0 * t]))


_S_B = _basis(_T_SAMPLE)
_GL_B = _basis(_GL_T)


def _num_sig(w0, w1, w2, basis):
    """N = Im(conj(w) w') and sigma = |w|^2 at the basis's nodes, as real matrix
    products (one row per preimage, one column per node)."""
    B, dB = basis
    W = np.concatenate([w0.reshape(-1, 1), w1.reshape(-1, 1), w2.reshape(-1, 1)], axis=1)
    wr, wi, dr, di = W.real @ B, W.imag @ B, W.real @ dB, W.imag @ dB
    return wr * di - wi * dr, wr * wr + wi * wi


def _select(d0, d1):
    """The preimage of least bending energy among the four, per row.

    E = int kappa^2 ds = int 4 N^2 / sigma^3 dt (N = Im(conj(w) w')) by 10-node
    Gauss-Legendre quadrature; candidates with a cusp are rejected; ties in
    energy (collinear data: all four have E = 0) go to the shortest. Returns w0,
    w1, w2, index, ok (False where all four were rejected) and, for the selected
    ones, :func:`_near_roots` (for :func:`_max_kappa`) and the length. Call under
    ``np.errstate(all="ignore")``: rejected candidates may divide by zero.
    """
    w0, w1, w2 = _candidates(d0, d1)
    n = w0.shape[0]
    num, sig = _num_sig(w0, w1, w2, _GL_B)
    e = ((num * num / (sig * sig * sig)) @ _GL_W).reshape(n, 4)
    tr = _near_roots(w0, w1, w2)
    e[_cusp(w0, w1, w2, tr) | ~np.isfinite(e)] = np.inf
    emin = np.min(e, axis=1, keepdims=True)
    ok = emin[:, 0] < np.inf
    lengths = _length(w0, w1, w2)
    idx = np.argmin(np.where(e <= emin * (1.0 + 1e-9) + 1e-12, lengths, np.inf), axis=1)
    rows = np.arange(n)
    return (w0[rows, idx], w1[rows, idx], w2[rows, idx], idx, ok, tr[:, rows, idx],
            lengths[rows, idx])


def _kappa(w0, w1, w2, t):
    """kappa(t) = 2 Im(conj(w) w') / |w|^4 (thesis eq. B.0.8 in complex form)."""
    c, b, a = _power(w0, w1, w2)
    w = c + t * (b + t * a)
    sig = w.real * w.real + w.imag * w.imag
    return 2.0 * (np.conj(w) * (b + 2.0 * t * a)).imag / (sig * sig)


_FINE = np.linspace(-1.0, 1.0, 9)


def _max_kappa(w0, w1, w2, troots):
    """max |kappa| per row, the search's cheap estimate: 33 samples, 9 more across
    the two intervals beside each of the two largest local maxima, the vertices of
    parabolas through the largest of those and their neighbours, and |kappa|
    where |w| is smallest (a peak narrower than the samples). Relative error
    <= ~1e-6 on random Hermite data, against the exact root-based maximum. Call
    under ``np.errstate(all="ignore")``."""
    num, sig = _num_sig(w0, w1, w2, _S_B)
    k = np.abs(2.0 * num / (sig * sig))
    k[~np.isfinite(k)] = np.inf
    n = k.shape[0]
    rows = np.arange(n)
    peak = k.copy()
    peak[:, 1:][k[:, 1:] < k[:, :-1]] = -1.0
    peak[:, :-1][k[:, :-1] < k[:, 1:]] = -1.0
    j1 = np.argmax(peak, axis=1)
    peak[rows, j1] = -1.0
    j = np.minimum(np.maximum(np.concatenate([j1, np.argmax(peak, axis=1)]), 1),
                   _N_SAMPLE - 2)
    h = _T_SAMPLE[1]
    r2 = np.concatenate([rows, rows])
    t = _T_SAMPLE[j][:, None] + h * _FINE
    kf = np.abs(_kappa(w0[r2, None], w1[r2, None], w2[r2, None], t))
    kf[~np.isfinite(kf)] = np.inf
    i = np.minimum(np.maximum(np.argmax(kf, axis=1), 1), _FINE.size - 2)
    r = np.arange(2 * n)
    km, k0, kp = kf[r, i - 1], kf[r, i], kf[r, i + 1]
    den = km - 2.0 * k0 + kp
    off = 0.5 * (km - kp) / den
    off[~(den < 0.0) | ~np.isfinite(off)] = 0.0
    tv = t[r, i] + np.minimum(np.maximum(off, -1.0), 1.0) * h * (_FINE[1] - _FINE[0])
    tt = np.concatenate([np.minimum(np.maximum(tv, 0.0), 1.0), troots.ravel()])
    r4 = np.concatenate([r2, r2])
    kr = np.abs(_kappa(w0[r4], w1[r4], w2[r4], tt))
    kr[~np.isfinite(kr)] = np.inf
    best = np.maximum(np.max(k, axis=1), np.max(kf, axis=1).reshape(2, n).max(axis=0))
    return np.maximum(best, kr.reshape(4, n).max(axis=0))


def _canonical_tangents(start, goal, c0, c5):
    """Chord (complex), and end derivatives d0, d1 in the canonical frame."""
    p0 = complex(start.x, start.y)
    p5 = complex(goal.x, goal.y)
    chord = p5 - p0
    size = max(abs(p0), abs(p5))
    if not abs(chord) > max(1e-12 * size, 1e-150):
        raise NoPathError("start and goal positions coincide: a PH path needs a chord "
                          f"(|p5 - p0| = {abs(chord):.3g})")
    phi = cmath.phase(chord)
    d0 = np.asarray(c0, dtype=float) * np.exp(1j * (start.heading - phi))
    d1 = np.asarray(c5, dtype=float) * np.exp(1j * (goal.heading - phi))
    return p0, chord, np.atleast_1d(d0), np.atleast_1d(d1)


def _evaluate(start, goal, c0, c5):
    """Batch evaluation in the canonical frame: (w0, w1, w2, idx, ok, length, kmax)
    for arrays of scalings (lengths and curvatures in chord units)."""
    _, _, d0, d1 = _canonical_tangents(start, goal, c0, c5)
    with np.errstate(all="ignore"):
        w0, w1, w2, idx, ok, tr, length = _select(d0, d1)
        length = np.where(ok, length, np.inf)
        kmax = np.where(ok, _max_kappa(w0, w1, w2, tr), np.inf)
    return w0, w1, w2, idx, ok, length, kmax


# --------------------------------------------------------------------------- the path


class PHPath(Path):
    """A planar PH quintic r(t) = p0 + int_0^t w(u)^2 du, t in [0, 1], by arc length.

    ``w0, w1, w2`` are the Bernstein coefficients of the complex preimage (world
    frame). The preimage must not vanish on [0, 1] (a cusp): ``ValueError``
    otherwise. ``heading0`` picks the branch of the start heading (it must equal
    arg(w0^2) modulo 2 pi). ``check=False`` skips the cusp test, for preimages
    the caller has tested already. Headings along the path are
    ``heading0 + 2 arg(w(t) / w0)``, continuous while the path turns less than
    2 pi either way.
    """

    dim = 2
    kind = "ph"

    def __init__(self, p0: complex, w0: complex, w1: complex, w2: complex,
                 heading0: float | None = None, params: dict | None = None, *,
                 check: bool = True):
        vals = {}
        for name, v in (("p0", p0), ("w0", w0), ("w1", w1), ("w2", w2)):
            try:
                z = complex(v)
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be a complex number, got {v!r}") from None
            if not (math.isfinite(z.real) and math.isfinite(z.imag)):
                raise ValueError(f"{name} must be finite, got {v!r}")
            vals[name] = z
        self.p0, self.w0, self.w1, self.w2 = (vals[k] for k in ("p0", "w0", "w1", "w2"))
        if check and bool(_cusp(np.array(self.w0), np.array(self.w1), np.array(self.w2))):
            raise ValueError("w0, w1, w2: the preimage w(t) vanishes on [0, 1] "
                             "(a cusp, unbounded curvature)")
        h0 = 2.0 * cmath.phase(self.w0)
        if heading0 is not None:
            heading0 = check_finite("heading0", heading0)
            if abs(math.remainder(heading0 - h0, 2.0 * math.pi)) > 1e-9 * (1 + abs(heading0)):
                raise ValueError(f"heading0 must equal arg(w0^2) = {h0!r} modulo 2 pi, "
                                 f"got {heading0!r}")
            h0 = heading0
        self._h0 = h0
        c, b, a = _power(self.w0, self.w1, self.w2)
        self._wc = (c, b, a)
        # sigma(t) and s(t) in the power basis (ascending), for Newton's inversion.
        self._sig = np.array([abs(c) ** 2, 2 * (np.conj(c) * b).real,
                              abs(b) ** 2 + 2 * (np.conj(c) * a).real,
                              2 * (np.conj(b) * a).real, abs(a) ** 2])
        self._s = np.concatenate([[0.0], self._sig / np.arange(1, 6)])
        # r(t) - p0 = int w^2: ascending complex coefficients.
        sq = np.array([c * c, 2 * b * c, b * b + 2 * a * c, 2 * a * b, a * a])
        self._r = np.concatenate([[0.0], sq / np.arange(1, 6)])
        self._length = float(_length(self.w0, self.w1, self.w2))
        chord = abs(self.control_points[5, 0] - self.p0.real
                    + 1j * (self.control_points[5, 1] - self.p0.imag))
        self.params = {"c0": abs(self.w0) ** 2 / chord if chord > 0 else math.inf,
                       "c5": abs(self.w2) ** 2 / chord if chord > 0 else math.inf}
        self.params.update(params or {})
        self._kmax: float | None = None

    # -- Bezier form ---------------------------------------------------------------

    @property
    def preimage(self) -> tuple[complex, complex, complex]:
        """(w0, w1, w2), Bernstein coefficients of w(t)."""
        return self.w0, self.w1, self.w2

    @property
    def control_points(self) -> np.ndarray:
        """(6, 2) Bezier control points P0..P5 (Farouki & Neff; curves.md)."""
        w0, w1, w2 = self.w0, self.w1, self.w2
        inc = [0.0, w0 * w0 / 5, w0 * w1 / 5, (2 * w1 * w1 + w0 * w2) / 15, w1 * w2 / 5,
               w2 * w2 / 5]
        p = self.p0 + np.cumsum(inc)
        return np.column_stack([p.real, p.imag])

    # -- parameter-domain evaluation ------------------------------------------------

    def speed(self, t: Any) -> np.ndarray:
        """Parametric speed sigma(t) = |w(t)|^2 (thesis eq. 2.4.6)."""
        t = self._check_t(t)
        return np.polynomial.polynomial.polyval(t, self._sig)

    def arc_length(self, t: Any) -> np.ndarray:
        """s(t) = int_0^t sigma, a degree-5 polynomial (exact)."""
        t = self._check_t(t)
        return np.polynomial.polynomial.polyval(t, self._s)

    def point(self, t: Any) -> np.ndarray:
        """(n, 2) points r(t)."""
        t = self._check_t(t)
        z = self.p0 + np.polynomial.polynomial.polyval(t, self._r)
        return np.column_stack([z.real, z.imag])

    def kappa_t(self, t: Any) -> np.ndarray:
        """Signed curvature at parameters t: 2 Im(conj(w) w') / |w|^4 (eq. B.0.8)."""
        t = self._check_t(t)
        return _kappa(self.w0, self.w1, self.w2, t)

    def heading_t(self, t: Any) -> np.ndarray:
        """Heading at parameters t, heading0 + 2 arg(w(t) / w0)."""
        t = self._check_t(t)
        w, _ = _eval_w(self.w0, self.w1, self.w2, t)
        return self._h0 + 2.0 * np.angle(w / self.w0)

    @staticmethod
    def _check_t(t: Any) -> np.ndarray:
        a = np.atleast_1d(check_array("t", t)).ravel()
        if np.any((a < 0.0) | (a > 1.0)):
            raise ValueError("t must lie in [0, 1]")
        return a

    def param_of(self, s: Any) -> np.ndarray:
        """Curve parameters t with s(t) = s (Newton's method on the monotone
        quintic s(t), safeguarded by bisection, at most 60 iterations)."""
        return self._param_of(self._clip(s))

    def _param_of(self, s: np.ndarray) -> np.ndarray:
        L = self._length
        if L <= 0.0:
            return np.zeros_like(s)
        t = s / L
        lo, hi = np.zeros_like(s), np.ones_like(s)
        cs, cg = self._s, self._sig
        for _ in range(_NEWTON_ITERS):
            f = _horner(cs, t) - s
            lo = np.where(f <= 0.0, t, lo)
            hi = np.where(f >= 0.0, t, hi)
            tn = t - f / _horner(cg, t)
            # A Newton step that lands on the bracket's end is a converged one (f
            # was a rounding residue), not a reason to bisect: the strict test
            # threw converged points back to the bracket's middle.
            out = (tn < lo) | (tn > hi)
            if out.any():
                tn = np.where(out, 0.5 * (lo + hi), tn)
            done = np.max(np.abs(tn - t)) <= 1e-15
            t = tn
            if done:
                break
        return np.minimum(np.maximum(t, 0.0), 1.0)

    # -- Path interface ----------------------------------------------------------------

    @property
    def length(self) -> float:
        """Exact arc length (s0 + ... + s4) / 5."""
        return self._length

    def _pose_t(self, t: np.ndarray) -> np.ndarray:
        z = self.p0 + _horner(self._r, t)
        w, _ = _eval_w(self.w0, self.w1, self.w2, t)
        out = np.empty((t.size, 3))
        out[:, 0] = z.real
        out[:, 1] = z.imag
        out[:, 2] = self._h0 + 2.0 * np.angle(w / self.w0)
        return out

    def _pose(self, s: np.ndarray) -> np.ndarray:
        return self._pose_t(self._param_of(s))

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        return _kappa(self.w0, self.w1, self.w2, self._param_of(s))

    def _sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = self._param_of(s)
        return self._pose_t(t), _kappa(self.w0, self.w1, self.w2, t)

    @property
    def max_curvature(self) -> float:
        """max |kappa|: at the ends or where d kappa/dt = 0, i.e. at the real roots in
        [0, 1] of N' sigma - 2 N sigma' (N = Im(conj(w) w'), degree 5), combined with
        65 samples as a guard against roots lost to rounding."""
        if self._kmax is None:
            c, b, a = self._wc
            n = np.array([(np.conj(c) * b).imag, 2 * (np.conj(c) * a).imag,
                          (np.conj(b) * a).imag])
            sig = self._sig
            g = (np.convolve(n[1:] * [1.0, 2.0], sig)
                 - 2.0 * np.convolve(n, sig[1:] * [1.0, 2.0, 3.0, 4.0]))
            ts = [_T_SAMPLE]
            scale = float(np.max(np.abs(g)))
            if scale > 0.0:
                g = np.trim_zeros(np.where(np.abs(g) > 1e-14 * scale, g, 0.0), "b")
                if g.size > 1:
                    r = np.roots(g[::-1])
                    ts.append(r.real[(np.abs(r.imag) <= 1e-6) & (r.real >= 0.0)
                                     & (r.real <= 1.0)])
            k = np.abs(_kappa(self.w0, self.w1, self.w2, np.concatenate(ts)))
            self._kmax = float(np.max(k))
        return self._kmax

    def offset(self, d: float, s: Any) -> np.ndarray:
        """(n, 2) points of the offset curve r - i d w^2/|w|^2 at arc lengths ``s``
        (thesis eq. 4.2.3, N = -i T): ``d > 0`` to the right of the direction of
        travel, ``d < 0`` to the left."""
        d = check_finite("d", d)
        t = self.param_of(s)
        z = self.p0 + np.polynomial.polynomial.polyval(t, self._r)
        w, _ = _eval_w(self.w0, self.w1, self.w2, t)
        o = z - 1j * d * (w * w) / (w * np.conj(w)).real
        return np.column_stack([o.real, o.imag])


# --------------------------------------------------------------------------- construction


def _scaling(name: str, value: Any) -> float:
    v = check_positive(name, value)
    if not C_RANGE[0] <= v <= C_RANGE[1]:
        raise ValueError(f"{name} must lie in [{C_RANGE[0]:g}, {C_RANGE[1]:g}], got {value!r}")
    return v


def _world(start, p0: complex, chord: complex, w0, w1, w2, params: dict) -> PHPath:
    root = cmath.sqrt(chord)
    # The canonical preimage passed the cusp test; the similarity keeps it valid.
    return PHPath(p0, root * complex(w0), root * complex(w1), root * complex(w2),
                  heading0=start.heading, params=params, check=False)


def hermite(start, goal, c0: float = 1.0, c5: float = 1.0) -> PHPath:
    """The PH quintic from ``start`` to ``goal`` (poses ``(x, y, heading)``) with end
    derivatives of magnitude ``c0 |p5 - p0|`` and ``c5 |p5 - p0|`` (thesis eq.
    2.4.16, made scale-free), the least-bending-energy solution of the four.

    Raises ``NoPathError`` when the positions coincide or every solution has a cusp.
    """
    start = as_pose2d(start, "start")
    goal = as_pose2d(goal, "goal")
    c0 = _scaling("c0", c0)
    c5 = _scaling("c5", c5)
    p0, chord, d0, d1 = _canonical_tangents(start, goal, c0, c5)
    with np.errstate(all="ignore"):
        w0, w1, w2, idx, ok, *_ = _select(d0, d1)
    if not ok[0]:
        raise NoPathError(f"every Hermite PH solution for c0={c0:g}, c5={c5:g} has a cusp")
    return _world(start, p0, chord, w0[0], w1[0], w2[0],
                  {"c0": c0, "c5": c5, "solution": int(idx[0])})


def _bounds(c_lo: float, c_hi: float) -> tuple[float, float]:
    c_lo = _scaling("c_lo", c_lo)
    c_hi = _scaling("c_hi", c_hi)
    if c_hi <= c_lo:
        raise ValueError(f"c_hi must be > c_lo = {c_lo!r}, got {c_hi!r}")
    return c_lo, c_hi


def _search(start, goal, K: float, lo: float, hi: float, grid: int, rounds: int):
    """Shortest (c0, c5) with sampled max curvature <= K (chord units).

    A ``grid`` x ``grid`` log-spaced scan (a 2x denser one if nothing was
    feasible), then ``rounds`` zooms by 4 of a 7 x 7 grid about the best grid point
    and, in the same batch, about the best one not next to it: the feasible set
    can have two pockets, and a second track costs little since evaluation is
    vectorized. Returns ((c0, c5, w0, w1, w2, solution) or None, least max
    curvature seen)."""
    a, b = math.log(lo), math.log(hi)

    def run(u0, u5):
        u0, u5 = np.clip(u0, a, b), np.clip(u5, a, b)
        w0, w1, w2, idx, ok, length, kmax = _evaluate(start, goal, np.exp(u0), np.exp(u5))
        score = np.where(kmax <= K * (1.0 - _K_MARGIN), length, np.inf)
        return u0, u5, score, (w0, w1, w2, idx), float(np.min(kmax))

    g = np.linspace(a, b, grid)
    U0, U5 = np.meshgrid(g, g, indexing="ij")
    u0, u5, score, _, kmin = run(U0.ravel(), U5.ravel())
    if not np.any(score < np.inf):
        g = np.linspace(a, b, 2 * grid)
        U0, U5 = np.meshgrid(g, g, indexing="ij")
        u0, u5, score, _, kmin = run(U0.ravel(), U5.ravel())
    if not np.any(score < np.inf):
        return None, kmin
    n = g.size
    i = int(np.argmin(score))
    cells = np.arange(n * n)
    far = (np.abs(cells // n - i // n) > 1) | (np.abs(cells % n - i % n) > 1)
    j = int(np.argmin(np.where(far, score, np.inf)))
    tracks = [(u0[i], u5[i], score[i])]
    if score[j] < np.inf:
        tracks.append((u0[j], u5[j], score[j]))
    steps = [g[1] - g[0]] * len(tracks)
    off = np.linspace(-1.0, 1.0, 7)
    O0, O5 = (x.ravel() for x in np.meshgrid(off, off, indexing="ij"))
    edge = (np.abs(O0) == 1.0) | (np.abs(O5) == 1.0)
    m = O0.size
    found = None
    for _ in range(rounds + _EXTRA_ROUNDS):
        v0, v5, sc, ws, _ = run(np.concatenate([t[0] + s * O0 for t, s in zip(tracks, steps)]),
                                np.concatenate([t[1] + s * O5 for t, s in zip(tracks, steps)]))
        found = (v0, v5, sc, ws)
        for k in range(len(tracks)):
            q = int(np.argmin(sc[k * m:(k + 1) * m]))
            # The window holds its centre, so a track never gets worse. A best
            # point on the window's edge means the optimum lies further out
            # (typically along the curvature bound): move without shrinking.
            if sc[k * m + q] < tracks[k][2]:
                tracks[k] = (v0[k * m + q], v5[k * m + q], sc[k * m + q])
                if edge[q]:
                    continue
            steps[k] /= 4.0
        kbest = min(range(len(tracks)), key=lambda k: tracks[k][2])
        if steps[kbest] <= (g[1] - g[0]) * 0.25**rounds:
            break
    k = min(range(len(tracks)), key=lambda k: tracks[k][2])
    bu0, bu5 = tracks[k][0], tracks[k][1]
    if found is None:
        *_, (w0, w1, w2, idx), _ = run(np.array([bu0]), np.array([bu5]))
        return (math.exp(bu0), math.exp(bu5), w0[0], w1[0], w2[0], int(idx[0])), kmin
    v0, v5, sc, (w0, w1, w2, idx) = found
    q = int(np.argmin(np.where((v0 == bu0) & (v5 == bu5), sc, np.inf)))
    return (math.exp(v0[q]), math.exp(v5[q]), w0[q], w1[q], w2[q], int(idx[q])), kmin


def flyable(start, goal, kappa_max: float, c_lo: float = C_LO, c_hi: float = 4.0,
            grid: int = 10, rounds: int = 3) -> PHPath:
    """A PH path with max |kappa| <= ``kappa_max`` and length close to the shortest
    such over ``c0, c5`` in [``c_lo``, ``c_hi``] (thesis sec. 2.4.1).

    A bounded search (:func:`_search`: a 10 x 10 batch, a 20 x 20 one if nothing
    was flyable, then at most 7 batches of 2 x 49), with a cheap sampled
    curvature maximum kept 1e-4 below the bound; the result's exact maximum
    (roots of d kappa/dt) is checked, and the search is rerun with a tighter
    bound, at most 4 times, if the estimate let one slip. Raises ``NoPathError``
    when no scaling in the range is flyable (typically chords of a few turning
    radii between very different headings, which need tangents longer than
    ``c_hi``).
    """
    start = as_pose2d(start, "start")
    goal = as_pose2d(goal, "goal")
    kappa_max = check_positive("kappa_max", kappa_max)
    lo, hi = _bounds(c_lo, c_hi)
    grid = int(grid)
    if not 3 <= grid <= 200:
        raise ValueError(f"grid must lie in [3, 200], got {grid!r}")
    rounds = int(rounds)
    if not 0 <= rounds <= 20:
        raise ValueError(f"rounds must lie in [0, 20], got {rounds!r}")
    p0, chord, _, _ = _canonical_tangents(start, goal, 1.0, 1.0)
    D = abs(chord)
    margin = 1.0
    for _ in range(4):
        best, kmin = _search(start, goal, kappa_max * D * margin, lo, hi, grid, rounds)
        if best is None:
            raise NoPathError(
                f"no PH path from {tuple(start)} to {tuple(goal)} has max curvature <= "
                f"{kappa_max:g} for c0, c5 in [{lo:g}, {hi:g}] (least found: {kmin / D:.6g})")
        c0, c5, w0, w1, w2, idx = best
        path = _world(start, p0, chord, w0, w1, w2, {"c0": c0, "c5": c5, "solution": idx})
        if path.max_curvature <= kappa_max * (1.0 + 1e-12):
            return path
        # The sampled maximum underestimated this one: tighten and search again.
        margin *= min(kappa_max / path.max_curvature, 1.0 - 1e-6)
    raise NoPathError(f"the PH search did not settle on a path with max curvature <= "
                      f"{kappa_max:g} (c0, c5 in [{lo:g}, {hi:g}])")


# --------------------------------------------------------------------------- the family


class PHFamily(Family):
    """The planar PH family: no words, parameters the tangent scalings (c0, c5)."""

    name = "ph"
    dim = 2
    words: tuple[str, ...] = ()
    param_names = ("c0", "c5")

    def param_bounds(self, limits: Limits) -> dict[str, tuple[float, float]]:
        """``[C_LO, limits.scale_max]`` for both scalings.

        C_LO = 0.25 lies below the thesis's 1 (its eq. 2.4.16 allows [1, inf)
        for tangents in absolute units). With the scale-free definition c = 1 is
        the straight segment's own speed, and the shortest flyable paths of data
        whose headings differ from the chord need shorter tangents: over random
        pose pairs (chord 2-30 turning radii, c searched in [0.02, 10]) the
        optimal c had median 0.68, quartiles 0.46 and 1.2, 5th percentile 0.2.
        Restricting c >= 1 made the shortest flyable path 4.9 % longer at the
        median (37 % at worst); c >= 0.25 matched the wide search at the median.
        ``build`` itself accepts any c in ``C_RANGE``.
        """
        return {"c0": (C_LO, limits.scale_max), "c5": (C_LO, limits.scale_max)}

    def build(self, start, goal, params: dict, limits: Limits) -> PHPath:
        """:func:`hermite` with ``params["c0"], params["c5"]`` (default 1). The path is
        returned whether or not it is flyable: callers check ``is_flyable(limits)``."""
        if not isinstance(params, dict):
            raise ValueError(f"params must be a dict with c0, c5, got {params!r}")
        return hermite(start, goal, params.get("c0", 1.0), params.get("c5", 1.0))

    def shortest(self, start, goal, limits: Limits) -> PHPath:
        """:func:`flyable` over the family's parameter bounds."""
        lo, hi = self.param_bounds(limits)["c0"]
        return flyable(start, goal, limits.kappa_max, c_lo=lo, c_hi=hi)

    def lengthen(self, start, goal, length: float, limits: Limits,
                 rtol: float = 1e-9) -> PHPath:
        """A flyable PH path of length ``length`` (relative ``rtol``).

        From the shortest flyable scalings (c0*, c5*), scan 16 rays in log-scaling
        space to the edge of the box [C_LO, scale_max]^2 (33 points each, one
        batch), bracket the target length between consecutive flyable points of
        a ray (nearest the optimum first), and solve with Brent's method; the
        result's length and exact curvature are verified, the next bracket tried
        otherwise (at most 12). If no ray brackets it, the same on the neighbour
        pairs of a 24 x 24 grid over the box (at most 12 more).
        """
        length = check_positive("length", length)
        rtol = check_positive("rtol", rtol)
        start = as_pose2d(start, "start")
        goal = as_pose2d(goal, "goal")
        base = self.shortest(start, goal, limits)
        L0 = base.length
        if length < L0 * (1.0 - rtol):
            raise NoPathError(f"length {length:.9g} is shorter than the shortest flyable "
                              f"PH path, {L0:.9g}")
        if length <= L0 * (1.0 + rtol):
            return base
        lo, hi = self.param_bounds(limits)["c0"]
        a, b = math.log(lo), math.log(hi)
        u0, u5 = math.log(base.params["c0"]), math.log(base.params["c5"])
        _, chord, _, _ = _canonical_tangents(start, goal, 1.0, 1.0)
        D = abs(chord)
        K = limits.kappa_max * D * (1.0 - _K_MARGIN)
        # Rays from the optimum in 16 directions of log-scaling space, each to the
        # box's edge: at the optimum the longer side and the flyable side coincide
        # locally (the gradients of length and curvature are opposed there), so
        # about half of the rays start into flyable, longer paths.
        ang = np.linspace(0.0, 2.0 * math.pi, _N_RAYS, endpoint=False)
        du, dv = np.cos(ang), np.sin(ang)
        with np.errstate(divide="ignore", invalid="ignore"):
            reach0 = np.where(du > 0, (b - u0) / du, np.where(du < 0, (a - u0) / du, np.inf))
            reach5 = np.where(dv > 0, (b - u5) / dv, np.where(dv < 0, (a - u5) / dv, np.inf))
        tmax = np.minimum(reach0, reach5)
        x = np.linspace(0.0, 1.0, _RAY_POINTS)
        U0 = np.clip(u0 + np.outer(tmax * du, x), a, b)
        U5 = np.clip(u5 + np.outer(tmax * dv, x), a, b)
        *_, lens, kmax = _evaluate(start, goal, np.exp(U0.ravel()), np.exp(U5.ravel()))
        lens = (lens * D).reshape(U0.shape)
        feas = (kmax <= K).reshape(U0.shape)
        feas[:, 0] = True
        lens[:, 0] = L0
        reach = float(np.max(np.where(feas, lens, -np.inf)))
        # Segments between consecutive flyable samples of a ray whose lengths
        # bracket the target, nearest the optimum first.
        ok = feas[:, :-1] & feas[:, 1:] & ((lens[:, :-1] - length) * (lens[:, 1:] - length) <= 0)
        ok &= (tmax > 1e-12)[:, None]
        ri, xi = np.nonzero(ok)
        order = np.argsort(xi, kind="stable")
        segs = [((U0[r, i], U5[r, i]), (U0[r, i + 1], U5[r, i + 1]))
                for r, i in zip(ri[order], xi[order])]
        path = self._solve_segments(start, goal, length, limits, rtol, segs)
        if path is not None:
            return path
        # The flyable set can be thin near the optimum: fall back on the pairs of
        # neighbours of a 24 x 24 grid over the whole box.
        g = np.linspace(a, b, _LENGTHEN_GRID)
        G0, G5 = np.meshgrid(g, g, indexing="ij")
        *_, gl, gk = _evaluate(start, goal, np.exp(G0.ravel()), np.exp(G5.ravel()))
        gl = (gl * D).reshape(G0.shape)
        gf = (gk <= K).reshape(G0.shape)
        reach = max(reach, float(np.max(np.where(gf, gl, -np.inf))))
        segs = []
        for sl_a, sl_b in (((slice(None), slice(0, -1)), (slice(None), slice(1, None))),
                           ((slice(0, -1), slice(None)), (slice(1, None), slice(None)))):
            m = gf[sl_a] & gf[sl_b] & ((gl[sl_a] - length) * (gl[sl_b] - length) <= 0)
            for i, j in zip(*np.nonzero(m)):
                segs.append(((G0[sl_a][i, j], G5[sl_a][i, j]), (G0[sl_b][i, j], G5[sl_b][i, j])))
        segs.sort(key=lambda s: math.hypot(s[0][0] - u0, s[0][1] - u5))
        path = self._solve_segments(start, goal, length, limits, rtol, segs)
        if path is not None:
            return path
        raise NoPathError(
            f"no flyable PH path of length {length:.9g}: scalings in [{lo:g}, "
            f"{hi:g}] reach lengths {L0:.9g} to about {reach:.9g} from this start, "
            "with gaps where the least-energy solution switches branch")

    @staticmethod
    def _solve_segments(start, goal, length, limits, rtol, segs) -> PHPath | None:
        """Brent's method on the length along each log-scaling segment (at most
        ``_MAX_BRACKETS`` of them); the first path of the right length whose exact
        curvature maximum respects the bound, or None."""
        for (a0, a5), (b0, b5) in segs[:_MAX_BRACKETS]:

            def at(x, a0=a0, a5=a5, b0=b0, b5=b5):
                return math.exp(a0 + x * (b0 - a0)), math.exp(a5 + x * (b5 - a5))

            def f(x, at=at):
                return hermite(start, goal, *at(x)).length - length

            try:
                xs = brentq(f, 0.0, 1.0, xtol=1e-15, rtol=1e-15, maxiter=200)
            except (ValueError, RuntimeError):
                continue
            path = hermite(start, goal, *at(xs))
            if (abs(path.length - length) <= rtol * length
                    and path.max_curvature <= limits.kappa_max * (1.0 + 1e-12)):
                return path
        return None


_EXTRA_ROUNDS = 4
_N_RAYS = 16
_RAY_POINTS = 33
_MAX_BRACKETS = 12
_LENGTHEN_GRID = 24


FAMILY = PHFamily()
