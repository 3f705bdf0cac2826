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
(thesis sec. 2.4.1), and :data:`FAMILY` exposes the family to the coordinator;
where no one quintic is flyable, its ``shortest`` is a chain of quintics along a
Dubins guide (:mod:`~unison.planners.chains`).

All Hermite work happens in the canonical frame of the chord (``p0 = 0``,
``p5 = 1``), where the search is scale-free; world paths follow by the similarity
``r -> p0 + (p5 - p0) r``, i.e. ``w -> sqrt(p5 - p0) w``.

The env builds a path on every replan, so :func:`hermite`, :func:`flyable`'s
search, the curvature maximum and the sampling run compiled (the ``_nb_``
functions at the end); they repeat the numpy code's operations where its bits
matter (preimages, lengths, poses) and its decisions elsewhere. The numpy
versions (:func:`_search`, :class:`_Batch`, :func:`_select_one`,
:meth:`PHPath._max_curvature_eig`, :meth:`PHPath._param_of_np`) stay as the
references the tests hold the compiled ones to.
"""

from __future__ import annotations

import cmath
import math
from typing import Any, NamedTuple

import numpy as np
from llvmlite import ir as llvm_ir
from numba import njit
from numba.core import types
from numba.extending import intrinsic
from scipy.optimize import brentq

from . import chains
from .base import (
    Family,
    Limits,
    NoPathError,
    Path,
    as_pose2d,
    check_array,
    check_finite,
    check_positive,
    two_legs,
    unflyable_leg,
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
# Knots of the arc-length inversion's starting interpolation.
_T_KNOT = np.linspace(0.0, 1.0, 65)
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
    out = t * coef[-1] + coef[-2]
    for c in coef[-3::-1]:
        out *= t
        out += c
    return out


def _eval_w(w0, w1, w2, t):
    """w(t) and w'(t), broadcasting the coefficients against ``t``."""
    u = 1.0 - t
    w = w0 * u * u + 2.0 * w1 * u * t + w2 * t * t
    dw = 2.0 * ((w1 - w0) * u + (w2 - w1) * t)
    return w, dw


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


_PI = np.array([0, 0, 1])
_PJ = np.array([1, 2, 2])


def _lengths(W: np.ndarray) -> np.ndarray:
    """:func:`_length` for preimages W (k, 3), by the same elementwise operations
    (so the same bits) in fewer calls."""
    A = np.abs(W)
    A *= A
    P = (W[:, _PI] * np.conj(W[:, _PJ])).real
    s2 = (2.0 * A[:, 1] + P[:, 1]) / 3.0
    return ((((A[:, 0] + P[:, 0]) + s2) + P[:, 2]) + A[:, 2]) / 5.0


def _candidates(d0, d1) -> np.ndarray:
    """The four Hermite preimages in the canonical frame (p0 = 0, p5 = 1).

    w0 = sqrt(d0), w2 = +-sqrt(d1), w1 = -3/4 (w0 + w2) +- 1/4 sqrt(120 - 15 (d0 + d1)
    + 10 w0 w2) (Farouki & Neff 1995; curves.md). ``d0, d1``: complex arrays (n,);
    returns W, (n, 4, 3) complex: candidates (+,+), (+,-), (-,+), (-,-), then the
    Bernstein coefficients w0, w1, w2 (one array, so that one matrix product
    gives the node values of all of them).
    """
    n = d0.shape[0]
    w0 = np.sqrt(d0)
    r = np.sqrt(d1)
    W = np.empty((n, 4, 3), dtype=complex)
    W[:, :, 0] = w0[:, None]
    w2 = W[:, :, 2]
    np.multiply(r[:, None], _SIGN2, out=w2)
    # the two signs of w2 need one square root each: (+,+), (+,-) share q+ and
    # (-,+), (-,-) share q- (the same operations as on all four columns, so the
    # same bits: the search's ties between equal lengths depend on them)
    q = np.sqrt((120.0 - 15.0 * (d0 + d1))[:, None] + (10.0 * w0 * r)[:, None] * _SIGN_Q)
    W[:, :, 1] = -0.75 * (W[:, :, 0] + w2) + _QUARTER1 * q[:, _Q_COL]
    return W


_SIGN2 = np.array([1.0, 1.0, -1.0, -1.0])
_SIGN_Q = np.array([1.0, -1.0])
_Q_COL = np.array([0, 0, 1, 1])
_QUARTER1 = 0.25 * np.array([1.0, -1.0, 1.0, -1.0])


def _basis(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quadratic Bernstein basis (1-t)^2, 2(1-t)t, t^2 and its derivative, (3, m)."""
    u = 1.0 - t
    return (np.stack([u * u, 2.0 * u * t, t * t]),
            np.stack([-2.0 * u, 2.0 * (u - t), 2.0 * t]))


def _node_matrix(t: np.ndarray) -> np.ndarray:
    """Real (4 m, 6) matrix taking a preimage as interleaved reals (Re w0, Im w0,
    Re w1, Im w1, Re w2, Im w2) to the rows [Re w; Im w; Re w'; Im w'] at the m
    nodes ``t``: one matrix product per batch, each quantity a contiguous block."""
    B, dB = _basis(t)
    m = t.size
    M = np.zeros((4 * m, 6))
    M[0:m, 0::2] = B.T
    M[m:2 * m, 1::2] = B.T
    M[2 * m:3 * m, 0::2] = dB.T
    M[3 * m:4 * m, 1::2] = dB.T
    return M


_S_M = _node_matrix(_T_SAMPLE)
_GL_M = _node_matrix(_GL_T)
_N_GL = _GL_T.size


def _num_sig(W: np.ndarray, M: np.ndarray, m: int):
    """N = Im(conj(w) w') and sigma = |w|^2 at the m nodes of ``M`` for the
    preimages W (k, 3) complex (or any shape ending in 3): (m, k) arrays, one
    column per preimage."""
    P = M @ W.view(np.float64).reshape(-1, 6).T
    wr, wi, dr, di = P[:m], P[m:2 * m], P[2 * m:3 * m], P[3 * m:]
    return wr * di - wi * dr, wr * wr + wi * wi


def _cusps(W: np.ndarray):
    """True where w(t) vanishes (relative to its coefficients) for some t in [0, 1],
    for preimages W (k, 3); also :func:`_near_roots` (2, k) and the power
    coefficients (k, 3), which the curvature estimate reuses.

    A zero of the preimage is a cusp of the curve: zero speed, unbounded curvature.
    Near a complex root r, |w| on the real axis is smallest near Re r, so testing
    |w| at clip(Re r, 0, 1) and at the ends catches exact and near zeros alike.
    Call under ``np.errstate(all="ignore")``.
    """
    cba = W @ _POWER
    c, b, a = cba[:, 0], cba[:, 1], cba[:, 2]
    t = np.empty((4, W.shape[0]))
    t[:2] = _near_roots(c, b, a)
    t[2] = 0.0
    t[3] = 1.0
    tol = _CUSP_TOL * np.abs(W).sum(axis=1)
    bad = (np.abs(c + t * (b + t * a)) <= tol).any(axis=0)
    if not tol.min() > 0.0:
        bad |= ~(tol > 0.0)
    return bad, t[:2], cba


#: W @ _POWER: the power coefficients (c, b, a) of :func:`_power`.
_POWER = np.array([[1.0, -2.0, 1.0], [0.0, 2.0, -2.0], [0.0, 0.0, 1.0]], dtype=complex)


def _pending(rows: np.ndarray, values: np.ndarray, seen: bool) -> np.ndarray:
    """``rows`` whose ``values`` are not computed yet (nan); before the first
    computation (``seen`` False) all of them, without the test."""
    return rows[np.isnan(values[rows])] if seen else rows


class _Batch:
    """The least-bending-energy preimage for each of n Hermite data (thesis sec.
    2.4, appendix B), with its curvature maximum estimated lazily.

    E = int kappa^2 ds = int 4 N^2 / sigma^3 dt (N = Im(conj(w) w')) by 10-node
    Gauss-Legendre quadrature; candidates with a cusp are rejected; ties in
    energy (collinear data: all four have E = 0) go to the shortest. Only the
    least-energy candidate is tested for a cusp, which decides as the test of all
    four does unless it has one or another candidate ties with it; those rows
    take the full rule. Fields: w (n, 3) complex, idx, ok (False where all four
    were rejected), length (inf where not ok).

    The curvature estimate (:func:`_refine`: 33 samples, then a local
    refinement) is what the search spends most on, and it only decides
    ``kmax <= threshold`` for points that could win, so :meth:`first_feasible`
    computes the 33-sample maximum (a lower bound of the estimate) for the rows
    asked about and refines only those that pass it, shortest first.
    """

    def __init__(self, d0, d1):
        W = _candidates(d0, d1)
        n = W.shape[0]
        rows = np.arange(n)
        with np.errstate(all="ignore"):
            num, sig = _num_sig(W, _GL_M, _N_GL)
            num /= sig
            num *= num
            num /= sig
            e = (_GL_W @ num).reshape(n, 4)   # sum of GL weights x N^2 / sigma^3
            if not math.isfinite(float(e.sum())):
                e[~np.isfinite(e)] = np.inf
            idx = e.argmin(axis=1)
            es = np.sort(e, axis=1)
            # another candidate within the tie tolerance (all four infinite too)
            tie = es[:, 1] <= es[:, 0] * (1.0 + 1e-9) + 1e-12
            w = W[rows, idx]
            cusp, tr, cba = _cusps(w)
            full = np.flatnonzero(cusp | tie)
            ok = np.ones(n, dtype=bool)
            if full.size:
                # the rule on all four candidates (tie-break by length)
                Wf = W[full]
                bad, trf, cbaf = _cusps(Wf.reshape(-1, 3))
                ef = e[full]
                ef[bad.reshape(-1, 4)] = np.inf
                efmin = ef.min(axis=1, keepdims=True)
                ok[full] = efmin[:, 0] < np.inf
                lf = _lengths(Wf.reshape(-1, 3)).reshape(-1, 4)
                sel = np.where(ef <= efmin * (1.0 + 1e-9) + 1e-12, lf, np.inf)
                k = sel.argmin(axis=1)
                idx[full] = k
                w[full] = Wf[np.arange(full.size), k]
                pick = 4 * np.arange(full.size) + k
                tr[:, full] = trf[:, pick]
                cba[full] = cbaf[pick]
            # the closed form, as bit-exact as the preimages: the search breaks
            # ties between tracks that meet on its order
            length = _lengths(w)
        self.ok = ok
        self.idx = idx
        self.w = w
        self.tr = tr
        self.cba = cba
        self.length = np.where(ok, length, np.inf) if full.size else length
        # the 33-sample max |kappa|, and the search's estimate (kc refined)
        self.kc, self.est = np.full((2, n), np.nan)
        self._k = np.empty((n, _N_SAMPLE))
        self._seen = self._refined = False  # (then rows may be done already)

    def coarse(self, rows: np.ndarray) -> None:
        """The 33-sample |kappa| for ok ``rows`` not yet sampled."""
        rows, self._seen = _pending(rows, self.kc, self._seen), True
        if rows.size == 0:
            return
        with np.errstate(all="ignore"):
            num, sig = _num_sig(self.w[rows], _S_M, _N_SAMPLE)
            k = np.abs(2.0 * num / (sig * sig))
        if not math.isfinite(float(k.sum())):
            k[~np.isfinite(k)] = np.inf
        self._k[rows] = k.T
        self.kc[rows] = k.max(axis=0)

    def refine(self, rows: np.ndarray) -> None:
        """The estimate for sampled ``rows`` not yet refined."""
        rows, self._refined = _pending(rows, self.est, self._refined), True
        if rows.size == 0:
            return
        with np.errstate(all="ignore"):
            self.est[rows] = _refine(self.cba[rows], self.tr[:, rows], self._k[rows],
                                     self.kc[rows])

    def kmax(self) -> np.ndarray:
        """The estimate for every row (inf where not ok)."""
        rows = np.flatnonzero(self.ok)
        self.coarse(rows)
        self.refine(rows)
        return np.where(self.ok, self.est, np.inf)

    def first_feasible(self, groups: list[np.ndarray], thr: float) -> list[int]:
        """For each group of ok rows sorted by (length, index), the first whose
        estimate is <= thr, or -1: the argmin of ``where(kmax <= thr, length,
        inf)`` over the group.

        Only rows whose 33-sample maximum passes can be it. The first of those
        usually is (93 % of the search's steps): the estimate never exceeds the
        exact maximum (it samples |kappa|), so an exact maximum <= thr settles
        it without the estimate. Otherwise the group's candidates are refined,
        the first four, then the rest (one call for all groups: numpy's cost is
        per call, not per row)."""
        rows = np.concatenate(groups) if len(groups) > 1 else groups[0]
        self.coarse(rows)
        res = [-1] * len(groups)
        todo = []
        heads = []
        for i, g in enumerate(groups):
            g = g[self.kc[g] <= thr]
            if g.size:
                heads.append((i, g))
        fresh = [int(g[0]) for _, g in heads if math.isnan(self.est[g[0]])]
        exact = dict(zip(fresh, _exact_max_rows(self.cba[fresh].tolist(),
                                                self.kc[fresh].tolist()))) if fresh else {}
        for i, g in heads:
            q = int(g[0])
            if q in exact:
                ok = exact[q] * (1.0 + 1e-12) <= thr
            else:
                ok = self.est[q] <= thr
            if ok:
                res[i] = q
            else:
                todo.append((i, g))
        for part in (slice(0, 4), slice(4, None)):
            todo = [(i, g) for i, g in todo if g[part].size]
            if not todo:
                break
            self.refine(np.concatenate([g[part] for _, g in todo]))
            left = []
            for i, g in todo:
                seg = g[part]
                hit = np.flatnonzero(self.est[seg] <= thr)
                if hit.size:
                    res[i] = int(seg[hit[0]])
                else:
                    left.append((i, g))
            todo = left
        return res

    def least_kmax(self) -> float:
        """min over ok rows of the estimate (refining in order of the 33-sample
        maximum, its lower bound, until no row left can be smaller)."""
        rows = np.flatnonzero(self.ok)
        if rows.size == 0:
            return math.inf
        self.coarse(rows)
        rows = rows[np.argsort(self.kc[rows], kind="stable")]
        best = math.inf
        pos, size = 0, 4
        while pos < rows.size and self.kc[rows[pos]] < best:
            seg = rows[pos:pos + size]
            self.refine(seg)
            best = min(best, float(self.est[seg].min()))
            pos += size
            size *= 2
        return best


def _near_roots(c, b, a) -> np.ndarray:
    """clip(Re r, 0, 1) for both roots r of w = c + b t + a t^2 (stacked on a new
    first axis): where |w| is smallest on [0, 1] when a root is near it.
    Cancellation-free roots. Call under ``np.errstate(all="ignore")``."""
    disc = np.sqrt(b * b - 4.0 * a * c)
    q = -0.5 * np.where((b.conj() * disc).real < 0.0, b - disc, b + disc)
    roots = np.stack([q / a, c / q])
    tr = np.where(np.isfinite(roots), roots.real, 0.0)
    return np.minimum(np.maximum(tr, 0.0), 1.0, out=tr)


def _cusp(w0, w1, w2) -> bool:
    """:func:`_cusps` for one preimage."""
    with np.errstate(all="ignore"):
        bad, _, _ = _cusps(np.array([[w0, w1, w2]], dtype=complex))
    return bool(bad[0])


def _kappa(w0, w1, w2, t):
    """kappa(t) = 2 Im(conj(w) w') / |w|^4 (thesis eq. B.0.8 in complex form)."""
    c, b, a = _power(w0, w1, w2)
    return _kappa_cba(c, b, a, t)


def _kappa_cba(c, b, a, t):
    """:func:`_kappa` from the power coefficients."""
    ta = t * a
    v = b + ta
    w = c + t * v
    sig = w.real * w.real + w.imag * w.imag
    # w' = b + 2 t a = v + t a
    return 2.0 * (np.conj(w) * (v + ta)).imag / (sig * sig)


_FINE = np.linspace(-1.0, 1.0, 9)
_H = _T_SAMPLE[1]
_H_FINE = _H * (_FINE[1] - _FINE[0])
_HF = _H * _FINE
_NEIGH = np.array([-1, 0, 1])[:, None]


def _refine(cba, tr, k, kc):
    """The search's max |kappa| estimate for preimages with power coefficients
    ``cba`` (m, 3), :func:`_near_roots` ``tr`` (2, m), 33-sample |kappa| ``k``
    (m, 33) and its row maxima ``kc``: 9 more samples across the two intervals
    beside each of the two largest local maxima, the vertices of parabolas
    through the largest of those and their neighbours, and |kappa| where |w| is
    smallest (a peak narrower than the samples). Relative error <= ~1e-6 on
    random Hermite data, against the exact root-based maximum. Call under
    ``np.errstate(all="ignore")``."""
    m = k.shape[0]
    rows = np.arange(m)
    # the non-strict local maxima of the samples
    peak = k.copy()
    peak[:, 1:][k[:, 1:] < k[:, :-1]] = -1.0
    peak[:, :-1][k[:, :-1] < k[:, 1:]] = -1.0
    j1 = peak.argmax(axis=1)
    peak[rows, j1] = -1.0
    j = np.concatenate([j1, peak.argmax(axis=1)])
    j = np.minimum(np.maximum(j, 1), _N_SAMPLE - 2)
    # the fine samples, and in an eleventh column the near roots (they need no
    # refinement: one evaluation of kappa for both)
    t = np.empty((2 * m, _FINE.size + 1))
    t[:, :-1] = _T_SAMPLE[j][:, None] + _HF
    t[:, -1] = tr.ravel()
    c2 = np.concatenate([cba, cba])
    kf = np.abs(_kappa_cba(c2[:, 0:1], c2[:, 1:2], c2[:, 2:3], t))
    finite = math.isfinite(float(kf.sum()))
    if not finite:
        kf[~np.isfinite(kf)] = np.inf
    n1 = _FINE.size + 1
    i = np.minimum(np.maximum(kf[:, :-1].argmax(axis=1), 1), _FINE.size - 2)
    at = np.arange(0, 2 * m * n1, n1) + i
    km, k0, kp = kf.take(at + _NEIGH)
    den = km - 2.0 * k0 + kp
    if finite:
        # den < 0 then keeps the vertex offset finite
        off = np.where(den < 0.0, 0.5 * (km - kp) / den, 0.0)
    else:
        off = 0.5 * (km - kp) / den
        off[~(den < 0.0) | ~np.isfinite(off)] = 0.0
    tv = t.take(at) + np.minimum(np.maximum(off, -1.0), 1.0) * _H_FINE
    tv = np.minimum(np.maximum(tv, 0.0), 1.0)
    kv = np.abs(_kappa_cba(c2[:, 0], c2[:, 1], c2[:, 2], tv))
    kv[~np.isfinite(kv)] = np.inf
    best = np.maximum(kf.max(axis=1), kv)
    return np.maximum(kc, np.maximum(best[:m], best[m:]))


def _near_roots_scalar(c: complex, b: complex, a: complex) -> tuple[float, float]:
    """:func:`_near_roots` for one quadratic, in Python arithmetic."""
    disc = cmath.sqrt(b * b - 4.0 * a * c)
    q = -0.5 * (b - disc if (b.conjugate() * disc).real < 0.0 else b + disc)
    out = []
    for num, den in ((q, a), (c, q)):
        try:
            r = num / den
        except ZeroDivisionError:
            r = complex(math.inf, 0.0)
        x = r.real if math.isfinite(r.real) and math.isfinite(r.imag) else 0.0
        out.append(min(max(x, 0.0), 1.0))
    return out[0], out[1]


def _cusp_scalar(w0: complex, w1: complex, w2: complex) -> bool:
    """:func:`_cusps` for one preimage, in Python arithmetic."""
    c, b, a = _power(w0, w1, w2)
    tol = _CUSP_TOL * (abs(w0) + abs(w1) + abs(w2))
    if not tol > 0.0:
        return True
    for t in (*_near_roots_scalar(c, b, a), 0.0, 1.0):
        if abs(c + t * (b + t * a)) <= tol:
            return True
    return False


def _length_scalar(w0: complex, w1: complex, w2: complex) -> float:
    """:func:`_length` in Python arithmetic (the same operations)."""
    a0, a1, a2 = abs(w0), abs(w1), abs(w2)
    return (a0 * a0 + (w0 * w1.conjugate()).real
            + (2.0 * (a1 * a1) + (w0 * w2.conjugate()).real) / 3.0
            + (w1 * w2.conjugate()).real + a2 * a2) / 5.0


def _select_one(d0: complex, d1: complex):
    """:class:`_Batch`'s selection for one Hermite problem: (w0, w1, w2, index)
    or None when every candidate has a cusp. The preimages by the operations of
    :func:`_candidates` (numpy's complex square root), the energies by one small
    matrix product, the rest in Python arithmetic. The reference of
    :func:`_nb_select_one`, which :func:`hermite` runs."""
    w0 = complex(np.sqrt(d0))
    r = complex(np.sqrt(d1))
    base = 120.0 - 15.0 * (d0 + d1)
    # numpy's array product of complex numbers, as in :func:`_candidates`: Python's
    # (and numpy's scalar one) rounds differently in the last bit
    v = np.array([10.0 * w0, r])
    cross = complex(np.multiply(v[:1], v[1:])[0])
    qp = complex(np.sqrt(base + cross))
    qm = complex(np.sqrt(base - cross))
    sp, sm = -0.75 * (w0 + r), -0.75 * (w0 + -r)
    W = [(w0, sp + 0.25 * qp, r), (w0, sp + -0.25 * qp, r),
         (w0, sm + 0.25 * qm, -r), (w0, sm + -0.25 * qm, -r)]
    with np.errstate(all="ignore"):
        num, sig = _num_sig(np.array(W), _GL_M, _N_GL)
        num /= sig
        num *= num
        num /= sig
        e = (_GL_W @ num).tolist()
    e = [x if math.isfinite(x) else math.inf for x in e]
    k = min(range(4), key=e.__getitem__)
    emin = e[k]
    tie = sum(x <= emin * (1.0 + 1e-9) + 1e-12 for x in e) > 1
    if not tie and not _cusp_scalar(*W[k]):
        return (*W[k], k)
    # the rule on all four candidates (tie-break by length)
    e = [math.inf if _cusp_scalar(*W[j]) else e[j] for j in range(4)]
    emin = min(e)
    if emin == math.inf:
        return None
    ties = [j for j in range(4) if e[j] <= emin * (1.0 + 1e-9) + 1e-12]
    k = min(ties, key=lambda j: _length_scalar(*W[j]))
    return (*W[k], k)


def _kappa_stationary(n0, n1, n2, s0, s1, s2, s3, s4) -> list[float]:
    """Ascending coefficients of g = N' sigma - 2 N sigma' (N = n0 + n1 t + n2 t^2,
    sigma = s0 + .. + s4 t^4), whose roots are where |kappa| = |N| / sigma^2 is
    stationary; scalar arithmetic."""
    m1, m2 = n1, 2.0 * n2
    p1, p2, p3, p4 = s1, 2.0 * s2, 3.0 * s3, 4.0 * s4
    return [m1 * s0 - 2.0 * (n0 * p1),
            (m1 * s1 + m2 * s0) - 2.0 * (n0 * p2 + n1 * p1),
            (m1 * s2 + m2 * s1) - 2.0 * (n0 * p3 + n1 * p2 + n2 * p1),
            (m1 * s3 + m2 * s2) - 2.0 * (n0 * p4 + n1 * p3 + n2 * p2),
            (m1 * s4 + m2 * s3) - 2.0 * (n1 * p4 + n2 * p3),
            m2 * s4 - 2.0 * (n2 * p4)]


def _exact_max_rows(cba: list, ks: list) -> list[float]:
    """max |kappa| over [0, 1] of w = c + b t + a t^2 for rows (c, b, a) of
    ``cba``, given ``ks``, their maxima over samples that include both ends:
    the larger of ``ks`` and |kappa| at the real roots in [0, 1] of
    N' sigma - 2 N sigma' (as :attr:`PHPath.max_curvature`; one eigenvalue
    call for all rows). inf where the roots are not certain to be all found (a
    degree drop, or a root by [0, 1] neither clearly real nor clearly
    complex): callers then fall back on sampling."""
    out = [math.inf] * len(ks)
    comps, which = [], []
    for i, (c, b, a) in enumerate(cba):
        cc = c.conjugate()
        n0, n1, n2 = (cc * b).imag, 2 * (cc * a).imag, (b.conjugate() * a).imag
        ac, ab, aa = abs(c), abs(b), abs(a)
        s0, s1, s2 = ac * ac, 2 * (cc * b).real, ab * ab + 2 * (cc * a).real
        s3, s4 = 2 * (b.conjugate() * a).real, aa * aa
        g = _kappa_stationary(n0, n1, n2, s0, s1, s2, s3, s4)
        scale = max(abs(x) for x in g)
        if not (scale > 0.0 and math.isfinite(scale)) or abs(g[5]) <= 1e-8 * scale:
            continue
        comps.append([-x / g[5] for x in g[4::-1]])
        which.append(i)
    if not comps:
        return out
    C = np.zeros((len(comps), 5, 5))
    C[:, 0, :] = comps
    C[:, _SUB5[0], _SUB5[1]] = 1.0
    for i, roots in zip(which, np.linalg.eigvals(C).tolist()):
        c, b, a = cba[i]
        best = ks[i]
        for r in roots:
            if isinstance(r, complex):
                x, y = r.real, abs(r.imag)
            else:
                x, y = r, 0.0
            if not -0.05 <= x <= 1.05:
                continue
            if y == 0.0:
                if 0.0 <= x <= 1.0:
                    best = max(best, abs(_nb_kappa_py(c, b, a, x)))
            elif y < 1e-3:
                best = math.inf
                break
        out[i] = best
    return out


# the subdiagonal of a 5 x 5 companion matrix
_SUB5 = (np.arange(1, 5), np.arange(4))


class _Tangents:
    """The Hermite data of a start and goal in the canonical frame: chord
    (complex) and the unit end tangents, so that the end derivatives of any
    scalings are d0 = c0 e^{i(theta0 - phi)}, d1 = c5 e^{i(theta5 - phi)}."""

    __slots__ = ("p0", "chord", "u0", "u1")

    def __init__(self, start, goal):
        p0 = complex(start.x, start.y)
        p5 = complex(goal.x, goal.y)
        chord = p5 - p0
        size = max(abs(p0), abs(p5))
        if not abs(chord) > max(1e-12 * size, 1e-150):
            raise NoPathError("start and goal positions coincide: a PH path needs a chord "
                              f"(|p5 - p0| = {abs(chord):.3g})")
        # math.atan2 is cmath.phase but for an underflow (a heading below 1e-308),
        # where cmath raises OverflowError
        phi = math.atan2(chord.imag, chord.real)
        self.p0, self.chord = p0, chord
        self.u0 = np.exp(1j * (start.heading - phi))
        self.u1 = np.exp(1j * (goal.heading - phi))

    def batch(self, c0, c5) -> _Batch:
        if type(c0) is not np.ndarray or type(c5) is not np.ndarray or c0.ndim != 1:
            c0 = np.atleast_1d(np.asarray(c0, dtype=float)).ravel()
            c5 = np.atleast_1d(np.asarray(c5, dtype=float)).ravel()
        return _Batch(c0 * self.u0, c5 * self.u1)


def _evaluate(tg: _Tangents, c0, c5, thr: float):
    """Batch evaluation in the canonical frame: (length, kmax) for arrays of
    scalings (chord units), kmax only exact enough to decide ``kmax <= thr``
    (rows above it by their 33-sample maximum keep that)."""
    bt = tg.batch(c0, c5)
    rows = np.flatnonzero(bt.ok)
    bt.coarse(rows)
    bt.refine(rows[bt.kc[rows] <= thr])
    kmax = np.where(np.isnan(bt.est), bt.kc, bt.est)
    return bt.length, np.where(bt.ok, kmax, np.inf)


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
        if check and _cusp(self.w0, self.w1, self.w2):
            raise ValueError("w0, w1, w2: the preimage w(t) vanishes on [0, 1] "
                             "(a cusp, unbounded curvature)")
        h0 = 2.0 * math.atan2(self.w0.imag, self.w0.real)   # (as in _Tangents)
        if heading0 is not None:
            heading0 = check_finite("heading0", heading0)
            if abs(math.remainder(heading0 - h0, 2.0 * math.pi)) > 1e-9 * (1 + abs(heading0)):
                raise ValueError(f"heading0 must equal arg(w0^2) = {h0!r} modulo 2 pi, "
                                 f"got {heading0!r}")
            h0 = heading0
        self._h0 = h0
        # Scalar Python arithmetic throughout: numpy's per-call cost exceeds the
        # work on five coefficients (paths are built on every replan).
        w0, w1, w2 = self.w0, self.w1, self.w2
        c, b, a = _power(w0, w1, w2)
        self._wc = (c, b, a)
        self._wca = np.array(self._wc)
        cc = c.conjugate()
        # sigma(t) and s(t) in the power basis (ascending), for Newton's inversion.
        ac, ab, aa = abs(c), abs(b), abs(a)
        sig = [ac * ac, 2 * (cc * b).real, ab * ab + 2 * (cc * a).real,
               2 * (b.conjugate() * a).real, aa * aa]
        self._sig = np.array(sig)
        self._s = np.array([0.0, sig[0], sig[1] / 2, sig[2] / 3, sig[3] / 4, sig[4] / 5])
        # r(t) - p0 = int w^2: ascending complex coefficients.
        self._r = np.array([0.0, c * c, (2 * b * c) / 2, (b * b + 2 * a * c) / 3,
                            (2 * a * b) / 4, (a * a) / 5])
        # the exact length (s0 + ... + s4) / 5 in Bernstein form (as _length)
        self._length = _length_scalar(w0, w1, w2)
        a0, a2 = abs(w0), abs(w2)
        self.params = dict(params) if params else {}
        if "c0" not in self.params or "c5" not in self.params:
            chord = abs(w0 * w0 / 5 + w0 * w1 / 5 + (2 * w1 * w1 + w0 * w2) / 15
                        + w1 * w2 / 5 + w2 * w2 / 5)
            own = {"c0": a0 * a0 / chord if chord > 0 else math.inf,
                   "c5": a2 * a2 / chord if chord > 0 else math.inf}
            own.update(self.params)
            self.params = own
        self._kmax: float | None = None
        self._knots: tuple | None = None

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
        return _nb_param_of(s, self._s, self._sig, self._length, *self._knot_table())

    def _knot_table(self) -> tuple:
        if self._knots is None:
            # s(t) at uniform knots: its inverse, interpolated linearly, starts
            # Newton within ~1e-4 of the root (two or three steps instead of
            # five to seven from s / L) and brackets it between two knots
            self._knots = (_nb_knots(self._s), _T_KNOT)
        return self._knots

    def _param_of_np(self, s: np.ndarray) -> np.ndarray:
        """:meth:`_param_of` in numpy (the reference of the compiled one)."""
        L = self._length
        if L <= 0.0:
            return np.zeros_like(s)
        if self._knots is None:
            # s(t) at uniform knots: its inverse, interpolated linearly, starts
            # Newton within ~1e-4 of the root (two or three steps instead of
            # five to seven from s / L) and brackets it between two knots
            self._knots = (_horner(self._s, _T_KNOT), _T_KNOT)
        sk, tk = self._knots
        t = np.interp(s, sk, tk)
        j = np.minimum(np.searchsorted(sk, s, side="right"), _T_KNOT.size - 1)
        lo, hi = tk[j - 1], tk[j]
        cs, cg = self._s, self._sig
        # |f| below this is the rounding of s(t) (Horner's residue reaches ~2e-15 L,
        # e.g. s(1) against the closed-form L): stop there too, or points that
        # rounding throws out of their bracket bisect until the iteration cap
        ftol = 1e-14 * L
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
            done = np.abs(tn - t).max() <= 1e-15 or np.abs(f).max() <= ftol
            t = tn
            if done:
                break
        return np.minimum(np.maximum(t, 0.0), 1.0)

    # -- Path interface ----------------------------------------------------------------

    @property
    def length(self) -> float:
        """Exact arc length (s0 + ... + s4) / 5."""
        return self._length

    def _pose_t(self, t: np.ndarray, kappa: bool = False):
        """Poses at parameters t and, with ``kappa``, the curvature from the same
        w(t) (eq. B.0.8; heading0 + 2 arg(w conj(w0)), the argument of w / w0)."""
        c, b, a = self._wc
        ta = t * a
        v = b + ta
        w = c + t * v
        z = _horner(self._r, t)
        out = np.empty((t.size, 3))
        out[:, 0] = z.real
        out[:, 0] += self.p0.real
        out[:, 1] = z.imag
        out[:, 1] += self.p0.imag
        out[:, 2] = self._h0 + 2.0 * np.angle(w * self.w0.conjugate())
        if not kappa:
            return out
        sig = w.real * w.real + w.imag * w.imag
        # w' = b + 2 t a = v + t a
        return out, 2.0 * (np.conj(w) * (v + ta)).imag / (sig * sig)

    def _pose(self, s: np.ndarray) -> np.ndarray:
        return self._sample(s)[0]

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        return self._sample(s)[1]

    def _sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # :meth:`_pose_t` (kappa=True) of :meth:`_param_of`, compiled but for the
        # heading: numpy's vectorized arctan2 rounds differently from libm's
        out, kappa, rot = _nb_sample(s, self._s, self._sig, self._length, *self._knot_table(),
                                     self._wca, self._r, self.p0, self.w0.conjugate())
        out[:, 2] = self._h0 + 2.0 * np.angle(rot)
        return out, kappa

    @property
    def max_curvature(self) -> float:
        """max |kappa|: at the ends or where d kappa/dt = 0, i.e. at the real roots in
        [0, 1] of N' sigma - 2 N sigma' (N = Im(conj(w) w'), degree 5), combined with
        33 samples (:func:`_nb_kmax`)."""
        if self._kmax is None:
            c, b, a = self._wc
            self._kmax = _nb_kmax(c, b, a, *self._sig.tolist())
        return self._kmax

    def _max_curvature_eig(self) -> float:
        """:attr:`max_curvature` by the eigenvalues of the companion matrix (the
        reference of the compiled root isolation)."""
        c, b, a = self._wc
        cc = c.conjugate()
        n0, n1, n2 = (cc * b).imag, 2 * (cc * a).imag, (b.conjugate() * a).imag
        s0, s1, s2, s3, s4 = self._sig.tolist()
        g = _kappa_stationary(n0, n1, n2, s0, s1, s2, s3, s4)
        k = np.abs(_kappa_cba(c, b, a, _T_SAMPLE))
        kmax = float(k.max())
        scale = max(abs(x) for x in g)
        if scale > 0.0:
            g = [x if abs(x) > 1e-14 * scale else 0.0 for x in g]
            while g and g[-1] == 0.0:
                g.pop()
            lead = 0
            while lead < len(g) and g[lead] == 0.0:
                lead += 1   # roots at t = 0: a sample already
            g = g[lead:]
            if len(g) > 1:
                # np.roots without its wrappers: eigenvalues of the companion
                deg = len(g) - 1
                comp = np.eye(deg, k=-1)
                comp[0, :] = [-x / g[-1] for x in g[-2::-1]]
                for r in np.linalg.eigvals(comp).tolist():
                    if abs(r.imag) <= 1e-6 and 0.0 <= r.real <= 1.0:
                        kmax = max(kmax, abs(_nb_kappa_py(c, b, a, r.real)))
        return kmax if not math.isnan(kmax) else math.inf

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
    # The canonical preimage passed the cusp test; the similarity keeps it valid.
    return _from_fields(start.heading, p0, _nb_fields(p0, chord, complex(w0), complex(w1),
                                                      complex(w2)), params)


def _from_fields(heading0: float, p0: complex, fields: tuple, params: dict) -> PHPath:
    """The :class:`PHPath` of :func:`_nb_fields`'s output, without its constructor's
    Python arithmetic (the same fields); the constructor itself where a preimage
    is not finite or the heading does not match, so that it raises as before."""
    W, wca, sig, s, r, length, kmax = fields
    w0, w1, w2 = W.tolist()
    h0 = 2.0 * math.atan2(w0.imag, w0.real)   # (as in _Tangents)
    if not (math.isfinite(length) and math.isfinite(abs(w0) + abs(w1) + abs(w2))
            and abs(math.remainder(heading0 - h0, 2.0 * math.pi))
            <= 1e-9 * (1 + abs(heading0))):
        return PHPath(p0, w0, w1, w2, heading0=heading0, params=params, check=False)
    path = PHPath.__new__(PHPath)
    path.p0, path.w0, path.w1, path.w2 = p0, w0, w1, w2
    path._h0 = heading0
    path._wca = wca
    path._wc = tuple(wca.tolist())
    path._sig, path._s, path._r = sig, s, r
    path._length = length
    path.params = dict(params)
    path._kmax = kmax
    path._knots = None
    return path


def hermite(start, goal, c0: float = 1.0, c5: float = 1.0) -> PHPath:
    """The PH quintic from ``start`` to ``goal`` (poses ``(x, y, heading)``) with end
    derivatives of magnitude ``c0 |p5 - p0|`` and ``c5 |p5 - p0|`` (thesis eq.
    2.4.16, made scale-free), the least-bending-energy solution of the four.

    Raises ``NoPathError`` when the positions coincide or every solution has a cusp.
    """
    return _from_fields(*_hermite_fields(start, goal, c0, c5))


def _hermite_fields(start, goal, c0, c5) -> tuple:
    """:func:`hermite`'s checks and compiled construction (_Tangents, _select_one
    and _world in one call, the same operations): the arguments of
    :func:`_from_fields`, the path's max |kappa| ``[2][6]``."""
    start = as_pose2d(start, "start")
    goal = as_pose2d(goal, "goal")
    c0 = _scaling("c0", c0)
    c5 = _scaling("c5", c5)
    status, idx, dist, *fields = _nb_hermite(start.x, start.y, start.heading,
                                             goal.x, goal.y, goal.heading, c0, c5)
    if status == 1:
        raise NoPathError("start and goal positions coincide: a PH path needs a chord "
                          f"(|p5 - p0| = {dist:.3g})")
    if status == 2:
        raise NoPathError(f"every Hermite PH solution for c0={c0:g}, c5={c5:g} has a cusp")
    return (start.heading, complex(start.x, start.y), fields,
            {"c0": c0, "c5": c5, "solution": idx})


def _bounds(c_lo: float, c_hi: float) -> tuple[float, float]:
    c_lo = _scaling("c_lo", c_lo)
    c_hi = _scaling("c_hi", c_hi)
    if c_hi <= c_lo:
        raise ValueError(f"c_hi must be > c_lo = {c_lo!r}, got {c_hi!r}")
    return c_lo, c_hi


def _search(tg: _Tangents, K: float, lo: float, hi: float, grid: int, rounds: int):
    """Shortest (c0, c5) with sampled max curvature <= K (chord units); the
    reference of :func:`_search_nb`, which :func:`flyable` runs.

    A ``grid`` x ``grid`` log-spaced scan (a 2x denser one if nothing was
    feasible), then ``rounds`` zooms by 4 of a 7 x 7 grid about the best grid point
    and, in the same batch, about the best one not next to it: the feasible set
    can have two pockets, and a second track costs little since evaluation is
    vectorized. Returns ((c0, c5, w0, w1, w2, solution) or None, least max
    curvature seen).

    Every step takes the argmin of ``where(kmax <= K (1 - margin), length, inf)``
    over a batch; :meth:`_Batch.first_feasible` finds it estimating the curvature
    of the few shortest candidates only (in a zoom, only of points shorter than
    the track's best, the only ones that can move it)."""
    a, b = math.log(lo), math.log(hi)
    thr = K * (1.0 - _K_MARGIN)

    def by_length(bt, rows):
        return rows[np.argsort(bt.length[rows], kind="stable")]

    g, u0, u5, c0, c5 = _grid(a, b, grid)
    bt = tg.batch(c0, c5)
    cand = by_length(bt, np.flatnonzero(bt.ok))
    (i,) = bt.first_feasible([cand], thr)
    if i < 0:
        g, u0, u5, c0, c5 = _grid(a, b, 2 * grid)
        bt = tg.batch(c0, c5)
        cand = by_length(bt, np.flatnonzero(bt.ok))
        (i,) = bt.first_feasible([cand], thr)
    if i < 0:
        return None, bt.least_kmax()
    n = g.size
    far = (np.abs(cand // n - i // n) > 1) | (np.abs(cand % n - i % n) > 1)
    (j,) = bt.first_feasible([cand[far]], thr)
    # a track: (u0, u5, score, batch, row)
    tracks = [(u0[i], u5[i], bt.length[i], bt, i)]
    if j >= 0:
        tracks.append((u0[j], u5[j], bt.length[j], bt, j))
    steps = [g[1] - g[0]] * len(tracks)
    m = _WINDOW.shape[1]
    for _ in range(rounds + _EXTRA_ROUNDS):
        # the windows (tracks, u0/u5, m): centre + step * offset, clipped to the box
        nt = len(tracks)
        V = (np.array([t[:2] for t in tracks])[:, :, None]
             + np.array(steps)[:, None, None] * _WINDOW)
        V = np.minimum(np.maximum(V, a), b)
        E = np.exp(V)
        bw = tg.batch(E[:, 0].ravel(), E[:, 1].ravel())
        # Only points shorter than a track's best can move it: each track's,
        # by (length, index), are the first of a stable sort with the others inf.
        Lw = bw.length.reshape(nt, m)
        short = Lw < np.array([t[2] for t in tracks])[:, None]
        order = np.argsort(np.where(short, Lw, np.inf), axis=1, kind="stable")
        count = short.sum(axis=1).tolist()
        groups = [order[k, :count[k]] + k * m for k in range(nt)]
        hits = bw.first_feasible(groups, thr)
        for k, q in enumerate(hits):
            # The window holds its centre, so a track never gets worse. A best
            # point on the window's edge means the optimum lies further out
            # (typically along the curvature bound): move without shrinking.
            if q >= 0:
                o = q - k * m
                tracks[k] = (V[k, 0, o], V[k, 1, o], bw.length[q], bw, q)
                if _EDGE[o]:
                    continue
            steps[k] /= 4.0
        kbest = min(range(len(tracks)), key=lambda k: tracks[k][2])
        if steps[kbest] <= (g[1] - g[0]) * 0.25**rounds:
            break
    k = min(range(len(tracks)), key=lambda k: tracks[k][2])
    bu0, bu5, _, bb, q = tracks[k]
    w0, w1, w2 = bb.w[q]
    return (math.exp(bu0), math.exp(bu5), w0, w1, w2, int(bb.idx[q])), math.inf


_GRIDS: dict = {}


def _grid(a: float, b: float, n: int):
    """The search's first scan, log-spaced over [a, b]^2: (g, u0, u5, exp u0,
    exp u5), computed once per box (the same few boxes recur: the limits')."""
    key = (a, b, n)
    got = _GRIDS.get(key)
    if got is None:
        g = np.linspace(a, b, n)
        U0, U5 = np.meshgrid(g, g, indexing="ij")
        u0 = np.minimum(np.maximum(U0.ravel(), a), b)
        u5 = np.minimum(np.maximum(U5.ravel(), a), b)
        got = (g, u0, u5, np.exp(u0), np.exp(u5))
        for x in got:
            x.flags.writeable = False
        if len(_GRIDS) >= 64:
            _GRIDS.clear()
        _GRIDS[key] = got
    return got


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
    tg = _Tangents(start, goal)
    p0, chord = tg.p0, tg.chord
    D = abs(chord)
    margin = 1.0
    for _ in range(4):
        best, kmin = _search_nb(tg, kappa_max * D * margin, lo, hi, grid, rounds)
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

    def build(self, start, goal, params: dict, limits: Limits) -> Path:
        """:func:`hermite` with ``params["c0"], params["c5"]`` (default 1); with
        ``params["legs"]`` (a chain's, see :meth:`shortest`) the chain of those legs.
        The path is returned whether or not it is flyable: callers check
        ``is_flyable(limits)``."""
        if isinstance(params, dict) and "legs" in params:
            return chains.rebuild(self, start, goal, params, limits,
                                  lambda a, b, p: _from_fields(*self._build_fields(a, b, p)))
        return _from_fields(*self._build_fields(start, goal, params))

    @staticmethod
    def _build_fields(start, goal, params) -> tuple:
        if not isinstance(params, dict):
            raise ValueError(f"params must be a dict with c0, c5, got {params!r}")
        return _hermite_fields(start, goal, params.get("c0", 1.0), params.get("c5", 1.0))

    def build_via(self, start, waypoint, goal, params: dict, limits: Limits,
                  flyable_only: bool = False) -> Path:
        """:meth:`Family.build_via` (the same path, checks and errors, in that
        order), refusing an unflyable leg from the waypoint on its compiled
        curvature maximum before its path object is made: the env's random
        waypoint actions end there three times in four."""
        if isinstance(params, dict) and "legs" in params:   # a chain from the waypoint
            return super().build_via(start, waypoint, goal, params, limits, flyable_only)
        fields = self._build_fields(waypoint, goal, params)
        kmax = fields[2][6]
        if flyable_only and kmax > limits.kappa_max * (1 + 1e-9) + 1e-9:   # is_flyable
            raise unflyable_leg(kmax, limits)
        leg2 = _from_fields(*fields)
        return two_legs(self, self.shortest(start, waypoint, limits), leg2, waypoint)

    def shortest(self, start, goal, limits: Limits) -> Path:
        """:func:`flyable` over the family's parameter bounds; where no one quintic
        is flyable (near goals, sharp turns), a :class:`~unison.planners.chains.ChainPath`
        of such quintics through poses along a Dubins guide (:func:`chains.chain`)."""
        lo, hi = self.param_bounds(limits)["c0"]
        try:
            return flyable(start, goal, limits.kappa_max, c_lo=lo, c_hi=hi)
        except NoPathError:
            pass
        return chains.chain(self, as_pose2d(start, "start"), as_pose2d(goal, "goal"), limits,
                            lambda a, b: flyable(a, b, limits.kappa_max, c_lo=lo, c_hi=hi))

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
        if isinstance(base, chains.ChainPath):
            lo, hi = self.param_bounds(limits)["c0"]
            return chains.lengthen(
                self, start, goal, length, limits, rtol,
                lambda a, b: flyable(a, b, limits.kappa_max, c_lo=lo, c_hi=hi),
                lambda a, b, n: self.lengthen(a, b, n, limits, rtol))
        lo, hi = self.param_bounds(limits)["c0"]
        a, b = math.log(lo), math.log(hi)
        u0, u5 = math.log(base.params["c0"]), math.log(base.params["c5"])
        tg = _Tangents(start, goal)
        D = abs(tg.chord)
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
        lens, kmax = _evaluate(tg, np.exp(U0.ravel()), np.exp(U5.ravel()), K)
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
        gl, gk = _evaluate(tg, np.exp(G0.ravel()), np.exp(G5.ravel()), K)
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
# The zoom's 7 x 7 window: offsets (u0 row, u5 row) in steps, and its edge.
_WIN_N = 7
_WINDOW = np.array([x.ravel() for x in np.meshgrid(np.linspace(-1.0, 1.0, _WIN_N),
                                                    np.linspace(-1.0, 1.0, _WIN_N),
                                                    indexing="ij")])
_EDGE = (np.abs(_WINDOW[0]) == 1.0) | (np.abs(_WINDOW[1]) == 1.0)
_N_RAYS = 16
_RAY_POINTS = 33
_MAX_BRACKETS = 12
_LENGTHEN_GRID = 24


# --------------------------------------------------------------------------- compiled search
#
# The search of :func:`_search` in compiled loops: the same candidates, selection,
# curvature samples, estimate and steps, one row at a time. The preimages and
# lengths repeat numpy's operations bit for bit (its complex product and modulus
# each fuse one multiply-add, :func:`_cmul` and :func:`_cabs`), since the search
# breaks ties between equal lengths on them and the winning row's preimage is the
# path. Energies and curvature samples only enter comparisons with tolerances or
# the bound, so they may differ from numpy's matrix products in the last bits.
# Window scalings are exponentiated by numpy between the compiled steps: its
# vectorized exp rounds differently from libm's for a few percent of inputs.


# numpy's error model: a division by zero gives inf or nan, as in the numpy code
_jit = njit(cache=True, error_model="numpy")
# for the small accessors of a batch: a call would copy the batch's arrays and
# count their references, which costs more than the accessor's work
_jit_inline = njit(cache=True, error_model="numpy", inline="always")


@intrinsic
def _fma(typingctx, x, y, z):
    """x y + z rounded once (LLVM's fma, as numpy's SIMD loops use it)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f64 = llvm_ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [f64],
                                              llvm_ir.FunctionType(f64, [f64, f64, f64]))
        return builder.call(fn, args)

    return sig, codegen


@_jit
def _cmul(a, b):
    """numpy's complex array product: each part one fused multiply-add."""
    return complex(_fma(a.real, b.real, -(a.imag * b.imag)),
                   _fma(a.real, b.imag, a.imag * b.real))


@_jit
def _cabs(z):
    """numpy's complex modulus: the larger part times sqrt(1 + ratio^2), fused."""
    x, y = abs(z.real), abs(z.imag)
    if math.isinf(x) or math.isinf(y):
        return math.inf
    if math.isnan(x) or math.isnan(y):
        return math.nan
    big, small = max(x, y), min(x, y)
    if big == 0.0:
        return 0.0
    r = small / big
    return big * math.sqrt(_fma(r, r, 1.0))


def _node_basis(t):
    B, dB = _basis(t)
    return np.ascontiguousarray(B.T), np.ascontiguousarray(dB.T)


_GL_B, _GL_DB = _node_basis(_GL_T)
_S_B, _S_DB = _node_basis(_T_SAMPLE)
_WIN_EDGE = _EDGE.copy()


@_jit_inline
def _nb_w_dw(w0, w1, w2, B, DB, q):
    """w(t) and w'(t) of the Bernstein preimage ``w0, w1, w2`` at node ``q`` of the
    basis rows ``B`` and their derivatives ``DB``: (Re w, Im w, Re w', Im w')."""
    b0, b1, b2 = B[q, 0], B[q, 1], B[q, 2]
    d0, d1, d2 = DB[q, 0], DB[q, 1], DB[q, 2]
    return (b0 * w0.real + b1 * w1.real + b2 * w2.real,
            b0 * w0.imag + b1 * w1.imag + b2 * w2.imag,
            d0 * w0.real + d1 * w1.real + d2 * w2.real,
            d0 * w0.imag + d1 * w1.imag + d2 * w2.imag)


@_jit
def _nb_energy(w0, w1, w2, cap=math.inf):
    """Bending energy sum GL_w N^2 / sigma^3 of one preimage (as :class:`_Batch`),
    or a partial sum > ``cap`` as soon as one exceeds it: the terms are >= 0, so
    the rounded partial sums never decrease and the whole sum exceeds it too."""
    e = 0.0
    for q in range(_GL_B.shape[0]):
        wr, wi, dr, di = _nb_w_dw(w0, w1, w2, _GL_B, _GL_DB, q)
        sig = wr * wr + wi * wi
        x = wr * di - wi * dr
        e += _GL_W[q] * (x * x / (sig * sig * sig))
        if not e <= cap:
            break
    return e if math.isfinite(e) else math.inf


@_jit
def _nb_length(w0, w1, w2):
    """:func:`_lengths` of one preimage, the same bits."""
    a0, a1, a2 = _cabs(w0), _cabs(w1), _cabs(w2)
    p0 = _cmul(w0, w1.conjugate()).real
    p1 = _cmul(w0, w2.conjugate()).real
    p2 = _cmul(w1, w2.conjugate()).real
    s2 = (2.0 * (a1 * a1) + p1) / 3.0
    return (((((a0 * a0) + p0) + s2) + p2) + a2 * a2) / 5.0


@_jit
def _nb_cusp(w0, w1, w2, out):
    """:func:`_cusps` for one preimage: True on a cusp; writes c, b, a and the two
    near roots into ``out`` (5 complex)."""
    c = w0
    b = 2.0 * (w1 - w0)
    a = (w0 - 2.0 * w1) + w2
    disc = np.sqrt(_cmul(b, b) - _cmul(_cmul(complex(4.0, 0.0), a), c))
    if (_cmul(b.conjugate(), disc)).real < 0.0:
        q = -0.5 * (b - disc)
    else:
        q = -0.5 * (b + disc)
    out[0], out[1], out[2] = c, b, a
    bad = False
    tol = _CUSP_TOL * ((_cabs(w0) + _cabs(w1)) + _cabs(w2))
    if not tol > 0.0:
        bad = True
    for j in range(4):
        if j < 2:
            r = q / a if j == 0 else c / q
            x = r.real if (math.isfinite(r.real) and math.isfinite(r.imag)) else 0.0
            t = min(max(x, 0.0), 1.0)
            out[3 + j] = t
        else:
            t = float(j - 2)
        if _cabs(c + t * (b + t * a)) <= tol:
            bad = True
    return bad


@_jit
def _csqrt(z):
    """numpy's complex square root (glibc's csqrt: its pure-imaginary branch too,
    where numba's differs in the last bit); numba's for the scaled ranges."""
    x, y = z.real, z.imag
    ax, ay = abs(x), abs(y)
    if x == 0.0 and 4.450147717014403e-308 <= ay <= 4.49423283715579e307:
        r = math.sqrt(0.5 * ay)
        return complex(r, math.copysign(r, y))
    if (not (ax <= 4.49423283715579e307 and ay <= 4.49423283715579e307)
            or (ax < 4.450147717014403e-308 and ay < 4.450147717014403e-308)
            or x == 0.0 or y == 0.0):
        return np.sqrt(z)
    d = math.hypot(x, y)
    # 2 Re Im = y avoids the cancellation of d - |x|
    if x > 0.0:
        r = math.sqrt(0.5 * (d + x))
        s = 0.5 * (y / r)
    else:
        s = math.sqrt(0.5 * (d - x))
        r = abs(0.5 * (y / s))
    return complex(r, math.copysign(s, y))


@_jit
def _nb_candidates(d0, d1, w0, r, C):
    """:func:`_candidates` for one Hermite problem into ``C`` (4, 3), given
    ``w0 = _csqrt(d0)`` and ``r = _csqrt(d1)`` (shared by the rows of a grid
    line)."""
    base = complex(120.0, 0.0) - _cmul(complex(15.0, 0.0), d0 + d1)
    cross = _cmul(_cmul(complex(10.0, 0.0), w0), r)
    qp = _csqrt(base + _cmul(cross, complex(1.0, 0.0)))
    qm = _csqrt(base + _cmul(cross, complex(-1.0, 0.0)))
    for k in range(4):
        w2 = _cmul(r, complex(1.0 if k < 2 else -1.0, 0.0))
        q = qp if k < 2 else qm
        C[k, 0] = w0
        C[k, 1] = (_cmul(complex(-0.75, 0.0), w0 + w2)
                   + _cmul(complex(0.25 if k % 2 == 0 else -0.25, 0.0), q))
        C[k, 2] = w2


@_jit
def _nb_length_lo(w0, w1, w2):
    """A lower bound of :func:`_nb_length` without its moduli and divisions: the
    same sum in plain products, less 1e-13 of the sum of its terms' magnitudes
    (either sum is within ~20 eps of that of the exact one); -inf where not
    finite."""
    s0 = w0.real * w0.real + w0.imag * w0.imag
    s4 = w2.real * w2.real + w2.imag * w2.imag
    q1 = w1.real * w1.real + w1.imag * w1.imag
    p0 = w0.real * w1.real + w0.imag * w1.imag
    p1 = w0.real * w2.real + w0.imag * w2.imag
    p2 = w1.real * w2.real + w1.imag * w2.imag
    third = 1.0 / 3.0
    length = (s0 + p0 + (2.0 * q1 + p1) * third + p2 + s4) * 0.2
    size = (s0 + abs(p0) + (2.0 * q1 + abs(p1)) * third + abs(p2) + s4) * 0.2
    lo = length - 1e-13 * size
    return lo if math.isfinite(lo) else -math.inf


@_jit
def _nb_choose(C, W, cba, e):
    """:class:`_Batch`'s selection among the candidates ``C``: writes the preimage
    into ``W`` (3,) and :func:`_nb_cusp`'s data into ``cba`` (5,); returns (index,
    ok, length). ``e`` (4,): scratch."""
    # a candidate whose partial energy leaves the tie band of the least so far
    # can neither be the least nor tie with it: its energy stays partial
    least = math.inf
    for k in range(4):
        e[k] = _nb_energy(C[k, 0], C[k, 1], C[k, 2], least * (1.0 + 1e-9) + 1e-12)
        least = min(least, e[k])
    k = 0
    for j in range(1, 4):
        if e[j] < e[k]:
            k = j
    e1 = math.inf   # the second smallest
    for j in range(4):
        if j != k and e[j] < e1:
            e1 = e[j]
    tie = e1 <= e[k] * (1.0 + 1e-9) + 1e-12
    ok = True
    if tie or _nb_cusp(C[k, 0], C[k, 1], C[k, 2], cba):
        # the rule on all four candidates (tie-break by length), on whole energies
        emin = math.inf
        for j in range(4):
            if _nb_cusp(C[j, 0], C[j, 1], C[j, 2], cba):
                e[j] = math.inf
            else:
                e[j] = _nb_energy(C[j, 0], C[j, 1], C[j, 2])
            emin = min(emin, e[j])
        ok = emin < math.inf
        k, best = -1, math.inf
        for j in range(4):
            if e[j] <= emin * (1.0 + 1e-9) + 1e-12:
                lj = _nb_length(C[j, 0], C[j, 1], C[j, 2])
                if k < 0 or lj < best:
                    k, best = j, lj
        _nb_cusp(C[k, 0], C[k, 1], C[k, 2], cba)
    W[0], W[1], W[2] = C[k, 0], C[k, 1], C[k, 2]
    return k, ok, _nb_length(C[k, 0], C[k, 1], C[k, 2]) if ok else math.inf


@_jit
def _nb_kappa(c, b, a, t):
    """|:func:`_kappa_cba`| at one parameter (inf where not finite)."""
    tc = complex(t, 0.0)
    ta = _cmul(tc, a)
    v = b + ta
    w = c + _cmul(tc, v)
    sig = w.real * w.real + w.imag * w.imag
    k = abs(2.0 * _cmul(w.conjugate(), v + ta).imag / (sig * sig))
    return k if math.isfinite(k) else math.inf


@_jit
def _nb_ksample(w0, w1, w2, q):
    """|kappa| at sample ``q`` of the 33 (inf where not finite)."""
    wr, wi, dr, di = _nb_w_dw(w0, w1, w2, _S_B, _S_DB, q)
    sig = wr * wr + wi * wi
    k = abs(2.0 * (wr * di - wi * dr) / (sig * sig))
    return k if math.isfinite(k) else math.inf


@_jit
def _nb_coarse(W, ks, thr=math.inf):
    """The 33-sample |kappa| of preimage ``W`` into ``ks``; returns its maximum,
    or, as soon as a sample exceeds ``thr``, that sample (the row is infeasible
    whatever the rest: then ``ks`` is incomplete). Samples go coarse to fine
    (:data:`_S_ORDER`) so that a peak over the bound shows early."""
    kc = 0.0
    for q in _S_ORDER:
        k = _nb_ksample(W[0], W[1], W[2], q)
        ks[q] = k
        kc = max(kc, k)
        if k > thr:
            break
    return kc


def _coarse_order(n: int) -> np.ndarray:
    """0 .. n-1 (n = 2^k + 1) by halving steps: both ends, the middle, quarters..."""
    order, step = [0, n - 1], n - 1
    while step > 1:
        order += list(range(step // 2, n, step))
        step //= 2
    assert sorted(order) == list(range(n))
    return np.array(order)


_S_ORDER = _coarse_order(_N_SAMPLE)


@_jit
def _nb_refine(cba, ks, kc):
    """:func:`_refine` for one preimage (``cba``: :func:`_nb_cusp`'s data, ``ks``
    its 33 samples, ``kc`` their maximum)."""
    m = ks.shape[0]
    peak = ks.copy()
    for j in range(1, m):
        if ks[j] < ks[j - 1]:
            peak[j] = -1.0
    for j in range(m - 1):
        if ks[j] < ks[j + 1]:
            peak[j] = -1.0
    j1 = np.argmax(peak)
    peak[j1] = -1.0
    j2 = np.argmax(peak)
    c, b, a = cba[0], cba[1], cba[2]
    nf = _HF.shape[0]
    t = np.empty(nf + 1)
    kf = np.empty(nf + 1)
    est = kc
    for side in range(2):
        jj = min(max(j1 if side == 0 else j2, 1), m - 2)
        for q in range(nf):
            t[q] = _T_SAMPLE[jj] + _HF[q]
        t[nf] = cba[3 + side].real
        for q in range(nf + 1):
            kf[q] = _nb_kappa(c, b, a, t[q])
        i = min(max(np.argmax(kf[:nf]), 1), nf - 2)
        km, k0, kp = kf[i - 1], kf[i], kf[i + 1]
        den = km - 2.0 * k0 + kp
        off = 0.0
        if den < 0.0:
            off = 0.5 * (km - kp) / den
            if not math.isfinite(off):
                off = 0.0
        tv = t[i] + min(max(off, -1.0), 1.0) * _H_FINE
        tv = min(max(tv, 0.0), 1.0)
        best = max(kf.max(), _nb_kappa(c, b, a, tv))
        est = max(est, best)
    return est


@_jit
def _nb_batch(c0, c5, u0, u1):
    """The selection of every row (scalings ``c0, c5``, unit tangents ``u0, u1``):
    (W (n, 3), cusp data (n, 5), index, ok, length)."""
    n = c0.shape[0]
    W = np.empty((n, 3), dtype=np.complex128)
    cba = np.empty((n, 5), dtype=np.complex128)
    idx = np.empty(n, dtype=np.int64)
    ok = np.empty(n, dtype=np.bool_)
    length = np.empty(n)
    C = np.empty((4, 3), dtype=np.complex128)
    e = np.empty(4)
    for i in range(n):
        d0 = _cmul(complex(c0[i], 0.0), u0)
        d1 = _cmul(complex(c5[i], 0.0), u1)
        _nb_candidates(d0, d1, _csqrt(d0), _csqrt(d1), C)
        idx[i], ok[i], length[i] = _nb_choose(C, W[i], cba[i], e)
    return W, cba, idx, ok, length


class _NbRows(NamedTuple):
    """A compiled batch evaluated lazily. For every row: the candidates ``C``, with
    two bounds on what selecting it could give: ``lb``, the least of their
    :func:`_nb_length_lo` (the selected length is one of theirs), and ``kend``
    (nan until needed), the least over the candidates of their larger end
    curvature (samples of the selected one's 33, by the same operations, so
    kc >= kend). Then the selection
    (``idx`` -1 until made; ``W``, ``cba``, ``ok``, ``length``), the 33-sample
    maximum ``kc`` (``full`` when every sample was taken) and the estimate
    ``est`` (nan until computed); ``ks`` the samples, ``e`` scratch."""
    C: np.ndarray
    lb: np.ndarray
    kend: np.ndarray
    W: np.ndarray
    cba: np.ndarray
    idx: np.ndarray
    ok: np.ndarray
    length: np.ndarray
    kc: np.ndarray
    full: np.ndarray
    est: np.ndarray
    ks: np.ndarray
    e: np.ndarray


@_jit
def _nb_rows(c0, c5, u0, u1, period):
    """The :class:`_NbRows` of scalings ``c0, c5`` and unit tangents ``u0, u1``,
    rows of a grid: ``c0`` constant along runs of ``period`` rows, ``c5``
    repeating with that period (the square roots of a scaling are reused where
    its value repeats exactly)."""
    n = c0.shape[0]
    C = np.empty((n, 4, 3), dtype=np.complex128)
    lb = np.empty(n)
    key0, w0 = math.nan, 0j
    key5 = np.full(period, np.nan)
    r5 = np.empty(period, dtype=np.complex128)
    for i in range(n):
        d0 = _cmul(complex(c0[i], 0.0), u0)
        d1 = _cmul(complex(c5[i], 0.0), u1)
        if c0[i] != key0:
            key0, w0 = c0[i], _csqrt(d0)
        j = i % period
        if c5[i] != key5[j]:
            key5[j], r5[j] = c5[i], _csqrt(d1)
        _nb_candidates(d0, d1, w0, r5[j], C[i])
        lb[i] = math.inf
        for k in range(4):
            lb[i] = min(lb[i], _nb_length_lo(C[i, k, 0], C[i, k, 1], C[i, k, 2]))
    return _NbRows(C, lb, np.full(n, np.nan), np.empty((n, 3), dtype=np.complex128),
                   np.empty((n, 5), dtype=np.complex128), np.full(n, -1, dtype=np.int64),
                   np.zeros(n, dtype=np.bool_), np.full(n, np.inf), np.full(n, np.nan),
                   np.zeros(n, dtype=np.bool_), np.full(n, np.nan),
                   np.empty((n, _S_B.shape[0])), np.empty(4))


@_jit_inline
def _nb_length_of(b, r):
    """The selected length of row ``r`` of batch ``b`` (selecting it first)."""
    if b.idx[r] < 0:
        b.idx[r], b.ok[r], b.length[r] = _nb_choose(b.C[r], b.W[r], b.cba[r], b.e)
    return b.length[r]


@_jit_inline
def _nb_kend(b, r):
    """Row ``r``'s ``kend``, computed when first needed."""
    if math.isnan(b.kend[r]):
        last = _S_B.shape[0] - 1
        kend = math.inf
        for k in range(4):
            w0, w1, w2 = b.C[r, k, 0], b.C[r, k, 1], b.C[r, k, 2]
            kend = min(kend, max(_nb_ksample(w0, w1, w2, 0), _nb_ksample(w0, w1, w2, last)))
        b.kend[r] = kend
    return b.kend[r]


@_jit_inline
def _nb_kc(b, r, cap):
    """The 33-sample maximum of selected row ``r``, or a sample > ``cap``."""
    if not b.full[r]:
        b.kc[r] = _nb_coarse(b.W[r], b.ks[r], cap)
        b.full[r] = b.kc[r] <= cap   # (else the samples may be incomplete)
    return b.kc[r]


@_jit_inline
def _nb_est(b, r):
    """The search's estimate of selected row ``r`` (its samples complete)."""
    if math.isnan(b.est[r]):
        b.est[r] = _nb_refine(b.cba[r], b.ks[r], b.kc[r])
    return b.est[r]


@_jit
def _nb_best(b, rows, bound, thr):
    """The argmin over ``rows`` of (length, row) among the feasible rows shorter
    than ``bound``, or -1: :meth:`_Batch.first_feasible` on ``rows`` sorted by
    (length, row). ``rows`` come sorted by their lower bound ``lb``, so the scan
    stops at the first whose bound exceeds the best found; rows beyond it, and
    rows whose end curvature already exceeds ``thr``, are never selected."""
    best, found = bound, -1
    for r in rows:
        if found < 0:
            if not b.lb[r] < bound:
                break
        elif b.lb[r] > best:
            break
        if _nb_kend(b, r) > thr:
            continue
        length = _nb_length_of(b, r)
        if not length < bound:
            continue
        if found >= 0 and (length > best or (length == best and r > found)):
            continue
        if _nb_kc(b, r, thr) <= thr and _nb_est(b, r) <= thr:
            best, found = length, r
    return found


@_jit
def _nb_least(b):
    """:meth:`_Batch.least_kmax`: min over the ok rows of the estimate. Rows go
    by their bound ``kend`` (<= kc <= est) and stop at the first that cannot
    beat the least so far; a row's samples stop at the first above it."""
    for r in range(b.lb.shape[0]):
        _nb_kend(b, r)
    least = math.inf
    for r in np.argsort(b.kend, kind="mergesort"):
        if not b.kend[r] < least:
            break
        _nb_length_of(b, r)
        if b.ok[r] and _nb_kc(b, r, least) < least:
            least = min(least, _nb_est(b, r))
    return least


@_jit
def _nb_scan(c0, c5, u0, u1, thr, period):
    """A first scan: (the batch, its rows by lower bound, the shortest feasible
    row or -1, the least estimate over its ok rows when none is feasible)."""
    b = _nb_rows(c0, c5, u0, u1, period)
    order = np.argsort(b.lb, kind="mergesort")
    i = _nb_best(b, order, math.inf, thr)
    return b, order, i, _nb_least(b) if i < 0 else math.inf


@_jit
def _nb_windows(st, a, b):
    """The zoom windows (tracks, u0/u5, 49) about the tracks of state ``st``."""
    nt = int(st[0])
    m = _WINDOW.shape[1]
    V = np.empty((nt, 2, m))
    for k in range(nt):
        for o in range(m):
            for d in range(2):
                v = st[1 + 5 * k + d] + st[4 + 5 * k] * _WINDOW[d, o]
                V[k, d, o] = min(max(v, a), b)
    return V


@_jit
def _nb_search_start(u0, u1, thr, a, b, g1, g2):
    """The scans of :func:`_search`: returns (state, W of the tracks, windows);
    state = [tracks, (u0, u5, length, step, solution) per track, least estimate],
    no tracks when nothing was feasible. ``g1, g2``: :func:`_grid` of each scan."""
    st = np.zeros(12)
    Wt = np.zeros((2, 3), dtype=np.complex128)
    for g in (g1, g2):
        gu, u0s, u5s, c0s, c5s = g
        bt, order, i, least = _nb_scan(c0s, c5s, u0, u1, thr, gu.shape[0])
        if i >= 0:
            break
    if i < 0:
        st[11] = least
        return st, Wt, np.empty((0, 2, _WINDOW.shape[1]))
    n = gu.shape[0]
    far = order[(np.abs(order // n - i // n) > 1) | (np.abs(order % n - i % n) > 1)]
    j = _nb_best(bt, far, math.inf, thr)
    nt = 0
    for r in (i, j):
        if r >= 0:
            o = 1 + 5 * nt
            st[o], st[o + 1], st[o + 2], st[o + 3], st[o + 4] = (
                u0s[r], u5s[r], bt.length[r], gu[1] - gu[0], bt.idx[r])
            Wt[nt] = bt.W[r]
            nt += 1
    st[0] = nt
    return st, Wt, _nb_windows(st, a, b)


@_jit
def _nb_search_round(E, V, st, Wt, u0, u1, thr, a, b, stop):
    """One zoom of :func:`_search` on the windows ``V`` (scalings ``E = exp V``):
    updates the tracks in ``st, Wt``; returns (finished, the next windows)."""
    nt = int(st[0])
    m = _WINDOW.shape[1]
    bt = _nb_rows(E[:, 0, :].copy().ravel(), E[:, 1, :].copy().ravel(), u0, u1, _WIN_N)
    for k in range(nt):
        # only points shorter than the track's best can move it
        rows = k * m + np.argsort(bt.lb[k * m:(k + 1) * m], kind="mergesort")
        q = _nb_best(bt, rows, st[3 + 5 * k], thr)
        if q >= 0:
            o = q - k * m
            s = 1 + 5 * k
            st[s], st[s + 1], st[s + 2], st[s + 4] = V[k, 0, o], V[k, 1, o], bt.length[q], bt.idx[q]
            Wt[k] = bt.W[q]
            if _WIN_EDGE[o]:
                continue
        st[4 + 5 * k] /= 4.0
    kb = 0
    for k in range(1, nt):
        if st[3 + 5 * k] < st[3 + 5 * kb]:
            kb = k
    return st[4 + 5 * kb] <= stop, _nb_windows(st, a, b)


def _search_nb(tg: _Tangents, K: float, lo: float, hi: float, grid: int, rounds: int):
    """:func:`_search` by the compiled steps above (the same result)."""
    a, b = math.log(lo), math.log(hi)
    thr = K * (1.0 - _K_MARGIN)
    u0, u1 = complex(tg.u0), complex(tg.u1)
    g1 = _grid(a, b, grid)
    st, Wt, V = _nb_search_start(u0, u1, thr, a, b, g1, _grid(a, b, 2 * grid))
    nt = int(st[0])
    if nt == 0:
        return None, float(st[11])
    stop = st[4] * 0.25**rounds   # the first step is the scan's grid spacing
    for _ in range(rounds + _EXTRA_ROUNDS):
        done, V = _nb_search_round(np.exp(V), V, st, Wt, u0, u1, thr, a, b, stop)
        if done:
            break
    k = 1 if nt == 2 and st[8] < st[3] else 0
    s = 1 + 5 * k
    w0, w1, w2 = Wt[k].tolist()
    return (math.exp(st[s]), math.exp(st[s + 1]), w0, w1, w2, int(st[s + 4])), math.inf


# --------------------------------------------------------------------------- compiled paths
#
# hermite, PHPath's fields, its curvature maximum and its sampling in compiled
# code: the env builds a path on every replan and samples it at once. The
# preimage and the fields repeat :func:`_select_one`'s and :class:`PHPath`'s
# Python (or numpy) operations, so the paths are the same bits.


@_jit
def _nb_cusp_py(w0, w1, w2):
    """:func:`_cusp_scalar` (Python arithmetic, the same decisions)."""
    c, b, a = w0, 2.0 * (w1 - w0), w0 - 2.0 * w1 + w2
    tol = _CUSP_TOL * (abs(w0) + abs(w1) + abs(w2))
    if not tol > 0.0:
        return True
    disc = cmath.sqrt(b * b - 4.0 * a * c)
    q = -0.5 * (b - disc if (b.conjugate() * disc).real < 0.0 else b + disc)
    for j in range(4):
        if j < 2:
            num, den = (q, a) if j == 0 else (c, q)
            r = num / den if den != 0.0 else complex(math.inf, 0.0)
            x = r.real if math.isfinite(r.real) and math.isfinite(r.imag) else 0.0
            t = min(max(x, 0.0), 1.0)
        else:
            t = float(j - 2)
        if abs(c + t * (b + t * a)) <= tol:
            return True
    return False


@_jit
def _nb_length_py(w0, w1, w2):
    """:func:`_length_scalar` (the same operations)."""
    a0, a1, a2 = abs(w0), abs(w1), abs(w2)
    return (a0 * a0 + (w0 * w1.conjugate()).real
            + (2.0 * (a1 * a1) + (w0 * w2.conjugate()).real) / 3.0
            + (w1 * w2.conjugate()).real + a2 * a2) / 5.0


@_jit
def _nb_select_one(d0, d1, C, e):
    """:func:`_select_one`: the index of the selected candidate, its preimage in
    ``C[index]`` (``C`` (4, 3), ``e`` (4,): scratch), or -1 when all have a cusp."""
    w0 = np.sqrt(d0)
    r = np.sqrt(d1)
    base = 120.0 - 15.0 * (d0 + d1)
    cross = _cmul(10.0 * w0, r)   # numpy's array product, as _select_one takes it
    qp = np.sqrt(base + cross)
    qm = np.sqrt(base - cross)
    sp, sm = -0.75 * (w0 + r), -0.75 * (w0 + -r)
    C[0, 1], C[1, 1] = sp + 0.25 * qp, sp + -0.25 * qp
    C[2, 1], C[3, 1] = sm + 0.25 * qm, sm + -0.25 * qm
    for k in range(4):
        C[k, 0] = w0
        C[k, 2] = r if k < 2 else -r
        e[k] = _nb_energy(C[k, 0], C[k, 1], C[k, 2])
    k = 0
    for j in range(1, 4):
        if e[j] < e[k]:
            k = j
    band = e[k] * (1.0 + 1e-9) + 1e-12
    ties = 0
    for j in range(4):
        ties += e[j] <= band
    if ties == 1 and not _nb_cusp_py(C[k, 0], C[k, 1], C[k, 2]):
        return k
    emin = math.inf
    for j in range(4):
        if _nb_cusp_py(C[j, 0], C[j, 1], C[j, 2]):
            e[j] = math.inf
        emin = min(emin, e[j])
    if emin == math.inf:
        return -1
    k, best = -1, math.inf
    for j in range(4):
        if e[j] <= emin * (1.0 + 1e-9) + 1e-12:
            lj = _nb_length_py(C[j, 0], C[j, 1], C[j, 2])
            if k < 0 or lj < best:
                k, best = j, lj
    return k


@_jit
def _nb_kappa_py(c, b, a, t):
    """:func:`_kappa_cba` at one parameter, in scalar arithmetic (the same floats as
    Python's complex arithmetic gives; nan as inf); callable from Python too."""
    ta = t * a
    v = b + ta
    w = c + t * v
    d = v + ta
    s = w.real * w.real + w.imag * w.imag
    if not s > 0.0:
        return math.inf
    k = 2.0 * (w.real * d.imag - w.imag * d.real) / (s * s)
    return k if math.isfinite(k) else math.inf


@_jit
def _nb_poly(p, n, t):
    """sum_k p[k] t^k, k < n (Horner)."""
    v = p[n - 1]
    for k in range(n - 2, -1, -1):
        v = v * t + p[k]
    return v


@_jit
def _nb_sign_roots(g, n):
    """The roots in [0, 1] of sum_k g[k] t^k (k < n) where it changes sign or
    vanishes, isolated between the roots of its derivatives (Rolle: each
    derivative's roots split [0, 1] into intervals on which the polynomial is
    monotone), each refined by bracketed Newton steps to rounding."""
    deg = n - 1
    D = np.zeros((deg + 1, deg + 1))
    D[0, :n] = g[:n]
    for k in range(1, deg + 1):
        for j in range(deg + 1 - k):
            D[k, j] = (j + 1) * D[k - 1, j + 1]
    pts = np.empty(deg + 1)
    m = 0
    for k in range(deg - 1, -1, -1):
        nk = deg - k + 1
        new = np.empty(deg + 1)
        mm = 0
        lo = 0.0
        flo = _nb_poly(D[k], nk, lo)
        if flo == 0.0:
            new[mm] = 0.0
            mm += 1
        for q in range(m + 1):
            hi = pts[q] if q < m else 1.0
            fhi = _nb_poly(D[k], nk, hi)
            if fhi == 0.0:
                if mm == 0 or new[mm - 1] < hi:
                    new[mm] = hi
                    mm += 1
            elif flo != 0.0 and (flo < 0.0) != (fhi < 0.0):
                a_, b_, neg = lo, hi, flo < 0.0
                t = 0.5 * (a_ + b_)
                for _ in range(200):
                    f = _nb_poly(D[k], nk, t)
                    if f == 0.0:
                        break
                    if (f < 0.0) == neg:
                        a_ = t
                    else:
                        b_ = t
                    d = _nb_poly(D[k + 1], nk - 1, t)
                    tn = t - f / d if d != 0.0 else a_ - 1.0
                    if not a_ < tn < b_:
                        tn = 0.5 * (a_ + b_)
                    if tn == t or b_ - a_ <= 1e-16:
                        break
                    t = tn
                new[mm] = t
                mm += 1
            lo, flo = hi, fhi
        pts, m = new, mm
    return pts[:m]


@_jit
def _nb_kmax(c, b, a, s0, s1, s2, s3, s4):
    """:attr:`PHPath.max_curvature` from the power coefficients of w and of sigma:
    the 33 samples (both ends among them) and |kappa| where d kappa/dt changes
    sign, i.e. at the roots of N' sigma - 2 N sigma' (the coefficients cleaned as
    there); the stationary roots found by isolation instead of eigenvalues."""
    kmax = 0.0
    for q in range(_T_SAMPLE.shape[0]):
        kmax = max(kmax, _nb_kappa(c, b, a, _T_SAMPLE[q]))
    cc = c.conjugate()
    n0, n1, n2 = (cc * b).imag, 2 * (cc * a).imag, (b.conjugate() * a).imag
    m1, m2 = n1, 2.0 * n2
    p1, p2, p3, p4 = s1, 2.0 * s2, 3.0 * s3, 4.0 * s4
    g = np.array([m1 * s0 - 2.0 * (n0 * p1),
                  (m1 * s1 + m2 * s0) - 2.0 * (n0 * p2 + n1 * p1),
                  (m1 * s2 + m2 * s1) - 2.0 * (n0 * p3 + n1 * p2 + n2 * p1),
                  (m1 * s3 + m2 * s2) - 2.0 * (n0 * p4 + n1 * p3 + n2 * p2),
                  (m1 * s4 + m2 * s3) - 2.0 * (n1 * p4 + n2 * p3),
                  m2 * s4 - 2.0 * (n2 * p4)])
    scale = np.abs(g).max()
    if scale > 0.0:
        for k in range(6):
            if not abs(g[k]) > 1e-14 * scale:
                g[k] = 0.0
        hi = 6
        while hi > 0 and g[hi - 1] == 0.0:
            hi -= 1
        lead = 0
        while lead < hi and g[lead] == 0.0:
            lead += 1
        if hi - lead > 1:
            for r in _nb_sign_roots(g[lead:hi].copy(), hi - lead):
                kmax = max(kmax, abs(_nb_kappa_py(c, b, a, r)))
    return kmax if not math.isnan(kmax) else math.inf


@_jit
def _nb_fields(p0, chord, w0, w1, w2):
    """:func:`_world`'s preimage and :class:`PHPath`'s fields from a canonical
    preimage: (w (3,), c b a (3,), sigma (5,), s (6,), r (6,), length, max |kappa|)."""
    root = cmath.sqrt(chord)
    w0, w1, w2 = root * w0, root * w1, root * w2
    c, b, a = w0, 2.0 * (w1 - w0), w0 - 2.0 * w1 + w2
    cc = c.conjugate()
    ac, ab, aa = abs(c), abs(b), abs(a)
    sig = np.array([ac * ac, 2 * (cc * b).real, ab * ab + 2 * (cc * a).real,
                    2 * (b.conjugate() * a).real, aa * aa])
    s = np.array([0.0, sig[0], sig[1] / 2, sig[2] / 3, sig[3] / 4, sig[4] / 5])
    r = np.array([0j, c * c, (2 * b * c) / 2, (b * b + 2 * a * c) / 3,
                  (2 * a * b) / 4, (a * a) / 5])
    kmax = _nb_kmax(c, b, a, sig[0], sig[1], sig[2], sig[3], sig[4])
    return (np.array([w0, w1, w2]), np.array([c, b, a]), sig, s, r,
            _nb_length_py(w0, w1, w2), kmax)


@_jit
def _nb_hermite(x0, y0, h0, x1, y1, h1, c0, c5):
    """:func:`hermite` after validation: (status, solution, |chord|, fields of
    :func:`_nb_fields`); status 1: the positions coincide, 2: every solution has
    a cusp."""
    p0 = complex(x0, y0)
    p5 = complex(x1, y1)
    chord = p5 - p0
    size = max(abs(p0), abs(p5))
    C = np.ones((4, 3), dtype=np.complex128)
    e = np.empty(4)
    k = -1
    status = 1
    if abs(chord) > max(1e-12 * size, 1e-150):
        phi = cmath.phase(chord)
        u0 = cmath.exp(1j * (h0 - phi))
        u1 = cmath.exp(1j * (h1 - phi))
        k = _nb_select_one(c0 * u0, c5 * u1, C, e)
        status = 0 if k >= 0 else 2
    j = max(k, 0)
    dist = abs(chord)
    chord = chord if status == 0 else 1.0 + 0j   # (fields unused then)
    return (status, k, dist) + _nb_fields(p0, chord, C[j, 0], C[j, 1], C[j, 2])


@_jit
def _nb_horner(coef, t):
    """:func:`_horner` at one parameter (the same operations)."""
    n = coef.shape[0]
    v = t * coef[n - 1] + coef[n - 2]
    for k in range(n - 3, -1, -1):
        v = v * t + coef[k]
    return v


@_jit
def _nb_knots(cs):
    """:func:`_horner` of ``cs`` at :data:`_T_KNOT` (the same operations)."""
    out = np.empty(_T_KNOT.shape[0])
    for i in range(out.shape[0]):
        out[i] = _nb_horner(cs, _T_KNOT[i])
    return out


@_jit
def _nb_param_of(s, cs, cg, L, sk, tk):
    """:meth:`PHPath._param_of` for clipped arc lengths ``s`` (the same steps,
    stopping for all points at once as there)."""
    n = s.shape[0]
    if L <= 0.0:
        return np.zeros(n)
    t = np.interp(s, sk, tk)
    last = tk.shape[0] - 1
    lo = np.empty(n)
    hi = np.empty(n)
    for i in range(n):
        j = min(np.searchsorted(sk, s[i], side="right"), last)
        lo[i], hi[i] = tk[j - 1], tk[j]
    ftol = 1e-14 * L
    tn = np.empty(n)
    for _ in range(_NEWTON_ITERS):
        dt = 0.0
        fm = 0.0
        for i in range(n):
            f = _nb_horner(cs, t[i]) - s[i]
            if f <= 0.0:
                lo[i] = t[i]
            if f >= 0.0:
                hi[i] = t[i]
            x = t[i] - f / _nb_horner(cg, t[i])
            if x < lo[i] or x > hi[i]:
                x = 0.5 * (lo[i] + hi[i])
            tn[i] = x
            # as numpy's max: a nan makes the maximum nan
            d, af = abs(x - t[i]), abs(f)
            dt = d if (d > dt or d != d) and dt == dt else dt
            fm = af if (af > fm or af != af) and fm == fm else fm
        done = dt <= 1e-15 or fm <= ftol
        t, tn = tn, t
        if done:
            break
    for i in range(n):
        t[i] = min(max(t[i], 0.0), 1.0)
    return t


@_jit
def _nb_pose_t(t, wc, r, p0, w0c):
    """:meth:`PHPath._pose_t` with the curvature: poses (n, 3) without the
    heading, the curvature, and w(t) conj(w0), whose argument gives the heading."""
    n = t.shape[0]
    c, b, a = wc[0], wc[1], wc[2]
    out = np.empty((n, 3))
    kappa = np.empty(n)
    rot = np.empty(n, dtype=np.complex128)
    for i in range(n):
        ti = complex(t[i], 0.0)
        ta = _cmul(ti, a)
        v = b + ta
        w = c + _cmul(ti, v)
        z = _cmul(ti, r[5]) + r[4]
        for k in range(3, -1, -1):
            z = _cmul(z, ti) + r[k]
        out[i, 0] = z.real + p0.real
        out[i, 1] = z.imag + p0.imag
        rot[i] = _cmul(w, w0c)
        sig = w.real * w.real + w.imag * w.imag
        kappa[i] = 2.0 * _cmul(w.conjugate(), v + ta).imag / (sig * sig)
    return out, kappa, rot


@_jit
def _nb_sample(s, cs, cg, L, sk, tk, wc, r, p0, w0c):
    """:func:`_nb_param_of` then :func:`_nb_pose_t`, one call."""
    return _nb_pose_t(_nb_param_of(s, cs, cg, L, sk, tk), wc, r, p0, w0c)


FAMILY = PHFamily()
