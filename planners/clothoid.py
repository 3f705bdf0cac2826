"""Continuous-curvature (CC) paths: Dubins-like CSC words whose turns are clothoids.

A clothoid's curvature varies linearly with arc length (thesis sec. 2.3, eq. 2.3.1),
so replacing each Dubins arc by clothoid-arc-clothoid gives a path whose curvature
is continuous and starts and ends at zero: flyable by a fixed-wing UAV without a
jump in lateral acceleration (thesis sec. 2.2). The construction of the turns is
Fraichard & Scheuer's (IEEE T-RO 20(6), 2004), as collected in
``reference/curves.md``: every turn, regular or small, starts and ends on one "CC
circle" of centre ``Omega`` and radius ``R``, with the heading tilted ``mu`` from
its tangent, so the straight part is a common tangent of two inner circles.

Public API: :class:`ClothoidSegment` (one piece, curvature ``k0 + sigma s``),
:func:`cc_circle`, :func:`path` (one word), :func:`shortest`, :func:`lengths` and
:func:`shortest_lengths` (vectorized), :class:`ClothoidPath`,
:class:`ClothoidViaPath` (two legs through a waypoint) and :data:`FAMILY`.
Besides the four CSC words, :func:`path` also builds the CCC words LRL / RLR (three
CC turns meeting where the curvature passes through zero); :func:`shortest`, the
family and the env's actions use all six (CSC alone misses near goals).

The CSC paths the env asks for on every replan (``path``, ``shortest``, the
family's ``build`` and ``build_via``) come from compiled kernels that choose the
word, build the pieces and sample them in one call each; the Python construction
(:func:`_csc_words`, :func:`_build`, :class:`ClothoidSegment`) gives the same bits
and remains for the CCC words, the pieces outside both closed forms, and as the
reference the tests hold the kernels to.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
from numba import njit
from scipy.optimize import brentq
from scipy.special import fresnel

from .base import (
    Limits,
    NoPathError,
    Path,
    PiecewisePath,
    Pose2D,
    RadiusFamily,
    as_pose2d,
    check_finite,
    check_positive,
    geomspace,
    mod2pi,
    mod2pi_array,
    unflyable_leg,
)
from .kernels import hypot_nb, mod2pi_nb, step_points, write_rows

WORDS: tuple[str, ...] = ("LSL", "LSR", "RSL", "RSR")
CCC_WORDS: tuple[str, ...] = ("LRL", "RLR")
ALL_WORDS: tuple[str, ...] = WORDS + CCC_WORDS

#: First zero of D1(delta/2) (curves.md): a small turn of deflection at or beyond it
#: does not exist, so words needing one are rejected.
D1_ZERO = 4.594879
TURN = {"L": 1, "R": -1}

# --------------------------------------------------------------------------- Fresnel core

# 64-point Gauss-Legendre on [0, 1]: exact to ~2e-15 for phases b u + a u^2 / 2 with
# |a| <= 1 and |b| <= 32 (checked against mpmath in the tests).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)
_GL_U = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W
_A_SERIES = 1.0      # |a| at or below: quadrature / series; above: completed square
_B_QUAD = 32.0       # |b| at or below: quadrature; above: series in a
_N_SERIES = 16       # (1/2)^16 / 16! ~ 7e-19: truncation of the series in a
_CHUNK = 4096        # rows per quadrature block


def _fresnel_ce(z: np.ndarray) -> np.ndarray:
    """C(z) + i S(z) (scipy's ``fresnel`` returns (S, C))."""
    s, c = fresnel(z)
    return c + 1j * s


def _unit_integral(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """F(a, b) = int_0^1 exp(i (b u + a u^2 / 2)) du, elementwise.

    The position of a clothoid of length s with curvature k0 + sigma t is
    s F(sigma s^2, k0 s) in its start frame (thesis eq. 2.3.2). Three regimes keep it
    accurate: completing the square into Fresnel integrals (thesis eq. 2.3.7) loses
    eps * b^2 / a, so it is used only for |a| > 1; below, quadrature for moderate b,
    and for large b a series in a over the moments J_m(b) = int_0^1 u^m e^{ibu} du,
    whose upward recurrence is stable while m <= |b|.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = np.empty(a.shape, dtype=complex)

    quad = (np.abs(a) <= _A_SERIES) & (np.abs(b) <= _B_QUAD)
    if np.any(quad):
        idx = np.flatnonzero(quad)
        for c in range(0, idx.size, _CHUNK):   # bounds the (rows, 64) temporaries
            j = idx[c:c + _CHUNK]
            ph = np.multiply.outer(b[j], _GL_U) + 0.5 * np.multiply.outer(a[j], _GL_U**2)
            out[j] = np.exp(1j * ph) @ _GL_W

    series = (np.abs(a) <= _A_SERIES) & ~quad
    if np.any(series):
        aa, bb = a[series], b[series]
        eib = np.exp(1j * bb)
        ib = 1j * bb
        jm = (eib - 1.0) / ib                       # J_0
        total = jm.copy()
        coef = np.ones_like(total)
        for m in range(1, 2 * _N_SERIES + 1):
            jm = (eib - m * jm) / ib                # J_m from J_{m-1}
            if m % 2 == 0:
                n = m // 2
                coef = coef * (0.5j * aa) / n       # (i a / 2)^n / n!
                total = total + coef * jm
        out[series] = total

    big = ~(quad | series)
    if np.any(big):
        # For a < 0 the integrand is the conjugate of the one for (-a, -b).
        sgn = np.sign(a[big])
        ap, bp = np.abs(a[big]), b[big] * sgn
        scale = np.sqrt(ap / math.pi)
        z0 = bp / ap * scale
        z1 = (1.0 + bp / ap) * scale
        val = np.sqrt(math.pi / ap) * np.exp(-0.5j * bp * bp / ap) * (
            _fresnel_ce(z1) - _fresnel_ce(z0))
        out[big] = np.where(sgn > 0, val, np.conj(val))
    return out


_COND_MAX = 500.0     # completed square over a whole segment while its error stays ~1e-13 L


def _square_well_conditioned(k0: float, sigma: float, length: float) -> bool:
    """Whether a clothoid piece (curvature ``k0 + sigma s``, ``sigma != 0``) may use
    the completed-square form, Fresnel integrals alone, over its whole length: its
    absolute error is ~ eps L (min(sqrt(pi/|a|), |b|/|a|) + b^2/|a|) for
    a = sigma L^2, b = k0 L, kept below :data:`_COND_MAX` (true of every piece of a
    CC path)."""
    a_len, b_len = abs(sigma) * length * length, abs(k0) * length
    if a_len == 0.0:
        return False
    cond = min(math.sqrt(math.pi / a_len), b_len / a_len) + b_len * b_len / a_len
    return not cond > _COND_MAX


def _general_positions(s: np.ndarray, k0: float, sigma: float) -> np.ndarray:
    """Positions x + i y at arc lengths ``s`` of a clothoid from the origin, heading 0,
    curvature ``k0 + sigma s``, through :func:`_unit_integral`'s regimes: the pieces
    outside both closed forms (arc / line, and the completed square where
    :func:`_square_well_conditioned`)."""
    return s * _unit_integral(sigma * s * s, k0 * s)


# --------------------------------------------------------------------------- one clothoid

# Modes of a piece's position formula: arc / line, completed square, general.
_ARC, _FRESNEL, _GENERAL = 0, 1, 2


def _fresnel_scalar(z: float) -> tuple[float, float]:
    """(C(z), S(z)) as floats: scipy's ufunc on one number, without the array."""
    s, c = fresnel(z)
    return float(c), float(s)


@lru_cache(maxsize=4096)
def _fresnel_consts(k0: float, sigma: float, length: float) -> tuple:
    """Per-piece constants of the completed-square form (thesis eq. 2.3.7) and the
    piece's end in its start frame, or None where the form is not
    :func:`_square_well_conditioned`.

    Cached: the turn-in / turn-out clothoids of every regular turn with the same
    (kappa, sigma) are the same pieces, so the replans of one UAV keep hitting it.
    Returns ``(pref_re, pref_im, offset, scale, F0_re, F0_im, conj_sign, end_x,
    end_y)`` with position ``pref (F((s + offset) scale) - F0)``, conjugated when
    ``conj_sign < 0``, F = C + i S.
    """
    if not _square_well_conditioned(k0, sigma, length):
        return None
    sgn = 1.0 if sigma > 0 else -1.0
    ap, kp = abs(sigma), k0 * sgn
    scale = math.sqrt(ap / math.pi)
    off = kp / ap
    pref = math.sqrt(math.pi / ap) * cmath.exp(-0.5j * kp * kp / ap)
    f0c, f0s = _fresnel_scalar(off * scale)
    f1c, f1s = _fresnel_scalar((length + off) * scale)
    end = pref * complex(f1c - f0c, f1s - f0s)
    return (pref.real, pref.imag, off, scale, f0c, f0s, sgn, end.real, sgn * end.imag)


#: Fresnel-constant columns of a piece in closed form (arc, line) or the general
#: regime: unused by the samplers, which branch on the mode.
_ARC_ROW = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


class ClothoidSegment(Path):
    """A clothoid piece: curvature ``k0 + sigma s`` for ``s`` in ``[0, length]``.

    Heading ``theta0 + k0 s + sigma s^2 / 2`` (thesis eq. 2.3.1), position by Fresnel
    integrals (eq. 2.3.2-2.3.7) in a form that stays accurate as ``sigma -> 0``
    (then it is an arc, or a line when ``k0 = 0`` too) and for any ``k0``.
    """

    dim = 2
    kind = "clothoid"

    def __init__(self, start_pose: Any, k0: float, sigma: float, length: float):
        p = as_pose2d(start_pose, "start_pose")
        k0 = check_finite("k0", k0)
        sigma = check_finite("sigma", sigma)
        length = check_finite("length", length)
        if length < 0.0:
            raise ValueError(f"length must be >= 0, got {length!r}")
        self._setup(p.x, p.y, p.heading, k0, sigma, length)

    @classmethod
    def _trusted(cls, x0: float, y0: float, th0: float, k0: float, sigma: float,
                 length: float) -> ClothoidSegment:
        """A piece from floats the path construction computed from validated ones."""
        seg = object.__new__(cls)
        seg._setup(x0, y0, th0, k0, sigma, length)
        return seg

    def _setup(self, x0, y0, th0, k0, sigma, length) -> None:
        # start_pose and params are made on first use: a path builds seven pieces
        # per word and most are only ever sampled through the path's table
        self._start = (x0, y0, th0)
        self.k0 = k0
        self.sigma = sigma
        self._length = length
        self._cos = c = math.cos(th0)
        self._sin = s = math.sin(th0)
        if sigma == 0.0:
            self._mode, fc = _ARC, _ARC_ROW
            ex, ey = _arc_chord(k0, length)
        else:
            fc = _fresnel_consts(k0, sigma, length)
            if fc is None:
                self._mode, fc = _GENERAL, _ARC_ROW
                w = complex(_general_positions(np.array([length]), k0, sigma)[0])
                ex, ey = w.real, w.imag
            else:
                self._mode = _FRESNEL
                ex, ey = fc[7], fc[8]
        self._fc = fc
        # the end the sampled pose at s = length gives, up to rounding: the next
        # piece starts there
        self._end = (x0 + (ex * c - ey * s), y0 + (ex * s + ey * c),
                     th0 + k0 * length + 0.5 * sigma * length * length)

    @cached_property
    def start_pose(self) -> Pose2D:
        return Pose2D._trusted(*self._start)

    @cached_property
    def params(self) -> dict:
        return {"k0": self.k0, "sigma": self.sigma, "length": self._length,
                "start": self._start}

    @property
    def length(self) -> float:
        return self._length

    def _local(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions at ``s`` in the start frame, as (x, y) arrays."""
        if self._mode == _FRESNEL:
            pr, pi, off, scale, f0c, f0s, sgn = self._fc[:7]
            fs, fc = fresnel((s + off) * scale)
            dc, ds = fc - f0c, fs - f0s
            return pr * dc - pi * ds, sgn * (pr * ds + pi * dc)
        if self._mode == _ARC:
            return _arc_xy(s, self.k0 * s)
        w = _general_positions(s, self.k0, self.sigma)
        return w.real, w.imag

    def _pose(self, s: np.ndarray) -> np.ndarray:
        x0, y0, th0 = self._start
        wx, wy = self._local(s)
        c, n = self._cos, self._sin
        out = np.empty((s.size, 3))
        out[:, 0] = x0 + (wx * c - wy * n)
        out[:, 1] = y0 + (wx * n + wy * c)
        out[:, 2] = th0 + self.k0 * s + 0.5 * self.sigma * s * s
        return out

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        return self.k0 + self.sigma * s

    @property
    def max_curvature(self) -> float:
        """Exact: |kappa| is linear in s, so its maximum is at an end."""
        return max(abs(self.k0), abs(self.k0 + self.sigma * self._length))

    @property
    def end_pose(self) -> Pose2D:
        return Pose2D._trusted(*self._end)


def _arc_xy(s: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc (line for b = 0) positions s e^{ib/2} sinc(b/2) as (x, y), b = k0 s."""
    h = 0.5 * b
    zero = h == 0.0
    sinc = np.sin(h) / np.where(zero, 1.0, h)
    sinc[zero] = 1.0
    r = s * sinc
    return r * np.cos(h), r * np.sin(h)


# --------------------------------------------------------------------------- CC circle


@dataclass(frozen=True)
class CCCircle:
    """Constants of a CC turn for max curvature ``kappa`` and max sharpness ``sigma``.

    ``lc = kappa / sigma`` and ``dc = kappa^2 / (2 sigma)`` are the length and the
    deflection of the turn-in clothoid; ``(x, y)`` the CC circle's centre Omega in
    the turn's start frame, ``radius = |Omega|`` and ``mu`` the angle between the
    heading and the CC circle's tangent at the turn's ends (x = R sin mu,
    y = R cos mu).
    """

    kappa: float
    sigma: float
    lc: float
    dc: float
    x: float
    y: float
    radius: float
    mu: float


def _cc_arrays(kappa: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, ...]:
    """Vectorized CC-circle constants (lc, dc, x, y, R, mu); thesis eq. 2.3.14 gives
    the clothoid end point by Fresnel integrals of t = kappa / sqrt(pi sigma)."""
    lc = kappa / sigma
    dc = 0.5 * kappa * kappa / sigma
    t = kappa / np.sqrt(math.pi * sigma)
    fs, fc = fresnel(t)
    scale = np.sqrt(math.pi / sigma)
    x = scale * fc - np.sin(dc) / kappa
    y = scale * fs + np.cos(dc) / kappa
    return lc, dc, x, y, np.hypot(x, y), np.arctan2(x, y)


def cc_circle(kappa: float, sigma: float) -> CCCircle:
    """The :class:`CCCircle` of a turn with max curvature ``kappa`` and sharpness
    ``sigma`` (both > 0)."""
    kappa = check_positive("kappa", kappa)
    sigma = check_positive("sigma", sigma)
    vals = _cc_arrays(np.array(kappa), np.array(sigma))
    return CCCircle(kappa, sigma, *(float(v) for v in vals))


@lru_cache(maxsize=1024)
def _cc_scalar(kappa: float, sigma: float) -> tuple[float, ...]:
    """:func:`_cc_arrays` for one (kappa, sigma), in floats: (lc, dc, x, y, R, mu).

    Cached: the env's shortest legs all use (kappa_max, sigma_max)."""
    lc = kappa / sigma
    dc = 0.5 * kappa * kappa / sigma
    fc, fs = _fresnel_scalar(kappa / math.sqrt(math.pi * sigma))
    scale = math.sqrt(math.pi / sigma)
    x = scale * fc - math.sin(dc) / kappa
    y = scale * fs + math.cos(dc) / kappa
    return lc, dc, x, y, math.hypot(x, y), math.atan2(x, y)


# --------------------------------------------------------------------------- turns


def _d1(a: np.ndarray) -> np.ndarray:
    """D1(a) = cos(a) C(sqrt(2a/pi)) + sin(a) S(sqrt(2a/pi)) (curves.md, small turns)."""
    fs, fc = fresnel(np.sqrt(2.0 * np.asarray(a) / math.pi))
    return np.cos(a) * fc + np.sin(a) * fs


def _turn_lengths(delta: np.ndarray, kappa, lc, dc, x, radius, mu) -> tuple[np.ndarray, ...]:
    """Length of CC turns of deflection ``delta`` and whether they exist.

    Regular (delta >= 2 dc): delta / kappa + lc. Small (0 < delta < 2 dc): two
    clothoids of reduced sharpness, chord sqrt(delta / pi) / D1(delta / 2), which
    exists only while D1 > 0. delta = 0: a straight of 2 R sin(mu) = 2 x.
    """
    delta = np.asarray(delta, dtype=float)
    regular = delta >= 2.0 * dc
    half = np.where(regular, 1.0, 0.5 * delta)
    d1 = _d1(half)
    small_ok = (delta < D1_ZERO) & (d1 > 0.0)
    chord = 2.0 * radius * np.sin(0.5 * delta + mu)
    small = np.where(delta > 0.0, chord * np.sqrt(delta / math.pi) / np.where(
        small_ok & (delta > 0.0), d1, 1.0), 2.0 * x)
    length = np.where(regular, delta / kappa + lc, small)
    ok = regular | small_ok | (delta == 0.0)
    return np.where(ok, length, np.inf), ok


@lru_cache(maxsize=256)
def _d1_scalar(a: float) -> float:
    """:func:`_d1` for one number. Cached: the word evaluation and the construction
    of the small turn it chose ask for the same value."""
    fc, fs = _fresnel_scalar(math.sqrt(2.0 * a / math.pi))
    return math.cos(a) * fc + math.sin(a) * fs


def _turn_length(delta: float, kappa: float, cc: tuple[float, ...]) -> float:
    """:func:`_turn_lengths` for one turn (``cc`` from :func:`_cc_scalar`); inf
    where the turn does not exist (the compiled :func:`_turn_length_nb`)."""
    lc, dc, x, _, radius, mu = cc
    return _turn_length_nb(delta, kappa, lc, dc, x, radius, mu)


def _turn(pose: Pose2D, turn: int, delta: float, cc: CCCircle) -> list[ClothoidSegment]:
    """The pieces of one CC turn (``turn`` +1 left, -1 right), chained from ``pose``."""
    return _turn_pieces(pose.x, pose.y, pose.heading, turn, delta, cc.kappa, cc.sigma,
                        (cc.lc, cc.dc, cc.x, cc.y, cc.radius, cc.mu))


def _turn_pieces(x: float, y: float, th: float, turn: int, delta: float, k: float,
                 sig: float, cc: tuple[float, ...]) -> list[ClothoidSegment]:
    """:func:`_turn` from floats (``cc`` as :func:`_cc_scalar` gives it)."""
    s = turn
    lc, dc, _, _, radius, mu = cc
    if delta >= 2.0 * dc:
        specs = [(0.0, s * sig, lc), (s * k, 0.0, (delta - 2.0 * dc) / k),
                 (s * k, -s * sig, lc)]
    elif delta > 0.0:
        d1 = _d1_scalar(0.5 * delta)
        if delta >= D1_ZERO or d1 <= 0.0:
            raise _no_small_turn(delta, k, sig)
        chord = 2.0 * radius * math.sin(0.5 * delta + mu)
        sig_e = 4.0 * math.pi * d1 * d1 / (chord * chord)
        le = math.sqrt(delta / sig_e)
        k_peak = math.sqrt(delta * sig_e)
        # Both bounds hold in theory (curves.md); refuse rather than return an
        # unflyable path if rounding ever says otherwise.
        if sig_e > sig * (1 + 1e-9) or k_peak > k * (1 + 1e-9):
            raise _small_turn_bound(delta)
        specs = [(0.0, s * sig_e, le), (s * k_peak, -s * sig_e, le)]
    else:
        specs = [(0.0, 0.0, 2.0 * cc[2])]
    pieces = []
    for k0, sg, ln in specs:
        seg = ClothoidSegment._trusted(x, y, th, k0, sg, ln)
        pieces.append(seg)
        x, y, th = seg._end
    return pieces


# --------------------------------------------------------------------------- words

# Each word function takes start/goal arrays (n, 3) and the CC constants (arrays
# broadcastable to n) and returns (heading of the straight, its length, exists).


def _centres(q0, q1, s1: int, s2: int, x, y):
    """Cs = ps + Rot(th_s) (x, s1 y), Cf = pf + Rot(th_f) (-x, s2 y)."""
    c0, n0 = np.cos(q0[:, 2]), np.sin(q0[:, 2])
    c1, n1 = np.cos(q1[:, 2]), np.sin(q1[:, 2])
    csx = q0[:, 0] + c0 * x - n0 * s1 * y
    csy = q0[:, 1] + n0 * x + c0 * s1 * y
    cfx = q1[:, 0] - c1 * x - n1 * s2 * y
    cfy = q1[:, 1] - n1 * x + c1 * s2 * y
    vx, vy = cfx - csx, cfy - csy
    return np.hypot(vx, vy), np.arctan2(vy, vx)


def _same(q0, q1, s: int, x, y):
    d, phi = _centres(q0, q1, s, s, x, y)
    seg = d - 2.0 * x
    tol = 1e-11 * (1.0 + d)
    return phi, np.maximum(seg, 0.0), seg >= -tol


def _opposite(q0, q1, s1: int, x, y):
    d, phi = _centres(q0, q1, s1, -s1, x, y)
    tol = 1e-11 * (1.0 + d)
    ratio = np.clip(2.0 * y / np.maximum(d, 1e-300), -1.0, 1.0)
    th = phi + s1 * np.arcsin(ratio)
    seg = np.sqrt(np.maximum(d * d - 4.0 * y * y, 0.0)) - 2.0 * x
    return th, np.maximum(seg, 0.0), (d * d >= 4.0 * y * y - tol) & (seg >= -tol)


def _lsl(q0, q1, x, y):
    return _same(q0, q1, 1, x, y)


def _rsr(q0, q1, x, y):
    return _same(q0, q1, -1, x, y)


def _lsr(q0, q1, x, y):
    return _opposite(q0, q1, 1, x, y)


def _rsl(q0, q1, x, y):
    return _opposite(q0, q1, -1, x, y)


_WORD_FUNCS: dict[str, tuple[Callable, int, int]] = {
    "LSL": (_lsl, 1, 1), "LSR": (_lsr, 1, -1), "RSL": (_rsl, -1, 1), "RSR": (_rsr, -1, -1),
}


def _ccc(q0, q1, s: int, x, y, radius, mu):
    """Turn, opposite turn, turn (s = sign of the outer turns).

    Two opposite CC turns meet where the curvature passes through zero: the junction
    is the midpoint of two CC circle centres 2 R apart, its heading tilted
    pi/2 - mu from the line of centres (s = +1: to the left). The middle centre is
    2 R from both outer ones, on either side of their line; both are returned.
    """
    c0, n0 = np.cos(q0[:, 2]), np.sin(q0[:, 2])
    c1, n1 = np.cos(q1[:, 2]), np.sin(q1[:, 2])
    ax, ay = q0[:, 0] + c0 * x - n0 * s * y, q0[:, 1] + n0 * x + c0 * s * y
    bx, by = q1[:, 0] - c1 * x - n1 * s * y, q1[:, 1] - n1 * x + c1 * s * y
    d = np.hypot(bx - ax, by - ay)
    phi = np.arctan2(by - ay, bx - ax)
    exists = d <= 4.0 * radius * (1 + 1e-12)
    gamma = np.arccos(np.clip(d / (4.0 * radius), -1.0, 1.0))
    tilt = 0.5 * math.pi - mu
    out = []
    for side in (1.0, -1.0):
        mx = ax + 2.0 * radius * np.cos(phi + side * gamma)
        my = ay + 2.0 * radius * np.sin(phi + side * gamma)
        th_a = np.arctan2(my - ay, mx - ax) + s * tilt
        th_b = np.arctan2(by - my, bx - mx) - s * tilt
        out.append((th_a, th_b))
    return out, exists


def _check_word(word: Any) -> str:
    if word not in ALL_WORDS:
        raise ValueError(f"word must be one of {ALL_WORDS}, got {word!r}")
    return word


def _ccc_arrays(word: str, q0, q1, kappa, sigma) -> dict[str, np.ndarray]:
    """:func:`_word_arrays` for LRL / RLR: the shorter of the two middle circles."""
    s = 1 if word == "LRL" else -1
    lc, dc, x, y, radius, mu = _cc_arrays(kappa, sigma)
    cands, exists = _ccc(q0, q1, s, x, y, radius, mu)
    best = None
    for th_a, th_b in cands:
        d = [mod2pi_array(s * (th_a - q0[:, 2])), mod2pi_array(-s * (th_b - th_a)),
             mod2pi_array(s * (q1[:, 2] - th_b))]
        ls, oks = zip(*(_turn_lengths(di, kappa, lc, dc, x, radius, mu) for di in d))
        ok = exists & oks[0] & oks[1] & oks[2]
        length = np.where(ok, ls[0] + ls[1] + ls[2], np.inf)
        if best is None:
            best = {"length": length, "ok": ok, "delta1": d[0], "delta2": d[1],
                    "delta3": d[2], "seg": np.zeros_like(length)}
        else:
            take = length < best["length"]
            best = {"length": np.where(take, length, best["length"]),
                    "ok": best["ok"] | ok, "delta1": np.where(take, d[0], best["delta1"]),
                    "delta2": np.where(take, d[1], best["delta2"]),
                    "delta3": np.where(take, d[2], best["delta3"]), "seg": best["seg"]}
    return best


def _word_arrays(word: str, q0: np.ndarray, q1: np.ndarray, kappa: np.ndarray,
                 sigma: np.ndarray) -> dict[str, np.ndarray]:
    """Everything about ``word`` for arrays of poses and (kappa, sigma), vectorized."""
    if word in CCC_WORDS:
        return _ccc_arrays(word, q0, q1, kappa, sigma)
    func, s1, s2 = _WORD_FUNCS[word]
    lc, dc, x, y, radius, mu = _cc_arrays(kappa, sigma)
    th, seg, exists = func(q0, q1, x, y)
    delta1 = mod2pi_array(s1 * (th - q0[:, 2]))
    delta2 = mod2pi_array(s2 * (q1[:, 2] - th))
    l1, ok1 = _turn_lengths(delta1, kappa, lc, dc, x, radius, mu)
    l2, ok2 = _turn_lengths(delta2, kappa, lc, dc, x, radius, mu)
    ok = exists & ok1 & ok2
    return {"length": np.where(ok, l1 + seg + l2, np.inf), "ok": ok, "th": th, "seg": seg,
            "delta1": delta1, "delta2": delta2}


def _pose_rows(p: Any, name: str) -> np.ndarray:
    a = np.asarray(p, dtype=float) if not isinstance(p, Pose2D) else p.as_array()
    if a.ndim == 1:
        return as_pose2d(a, name).as_array()[None, :]
    if a.ndim != 2 or a.shape[1] != 3 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a pose (x, y, heading) or an (n, 3) array of "
                         f"finite poses, got shape {a.shape}")
    return a


def lengths(starts: Any, goals: Any, word: str, kappa: Any, sigma: Any) -> np.ndarray:
    """Lengths of ``word`` for arrays of start/goal poses ((n, 3) or one pose) and
    ``kappa`` / ``sigma`` (scalars or length-n arrays); ``inf`` where the word does
    not exist. Vectorized: no Python loop per pose."""
    word = _check_word(word)
    q0 = _pose_rows(starts, "starts")
    q1 = _pose_rows(goals, "goals")
    kappa = np.asarray(kappa, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    if not (np.all(np.isfinite(kappa)) and np.all(kappa > 0)):
        raise ValueError("kappa must contain finite numbers > 0")
    if not (np.all(np.isfinite(sigma)) and np.all(sigma > 0)):
        raise ValueError("sigma must contain finite numbers > 0")
    n = max(len(q0), len(q1), kappa.size, sigma.size)
    for name, v in (("kappa", kappa), ("sigma", sigma)):
        if v.ndim > 1 or v.size not in (1, n):
            raise ValueError(f"{name} must be a scalar or have length {n}, got shape {v.shape}")
    q0, q1 = np.broadcast_to(q0, (n, 3)), np.broadcast_to(q1, (n, 3))
    # scalar kappa / sigma stay scalar: the CC constants are then computed once
    kappa = kappa.reshape(-1) if kappa.size == n and n > 1 else kappa.reshape(())
    sigma = sigma.reshape(-1) if sigma.size == n and n > 1 else sigma.reshape(())
    return np.broadcast_to(_word_arrays(word, q0, q1, kappa, sigma)["length"], (n,)).copy()


def shortest_lengths(starts: Any, goals: Any, kappa: Any, sigma: Any) -> np.ndarray:
    """Length of the shortest CC path (all six words, as :func:`shortest`) for each
    start/goal pair (arrays as in :func:`lengths`); ``inf`` where no word exists.
    Vectorized."""
    return np.min([lengths(starts, goals, w, kappa, sigma) for w in ALL_WORDS], axis=0)


# --------------------------------------------------------------------------- paths


# Columns of a piece's row in the table the compiled samplers read.
_X0, _Y0, _TH0, _COS, _SIN, _K0, _SG, _LEN, _MODE = range(9)
_PR, _PI, _OFF, _SCALE, _F0C, _F0S, _SGN = range(9, 16)
_START = 16           # the piece's start arc length in its leg
_NCOL = 17


@njit(cache=True)
def _arc_chord(k0, u):
    """Position after arc length ``u`` on an arc of curvature ``k0`` from the origin
    along +x: the chord ``u sin(h) / h`` at angle ``h = k0 u / 2`` (the closed form
    of ``_arc_xy``, exact to rounding for tiny angles)."""
    h = 0.5 * (k0 * u)
    if h == 0.0:
        return u, 0.0
    r = u * (math.sin(h) / h)
    return r * math.cos(h), r * math.sin(h)


# --------------------------------------------------------------------------- compiled core
#
# The env replans a path per agent and step, where a few dozen small Python and
# numpy calls per path cost more than the geometry. The kernels below are the
# word evaluation, the piece construction and the sampler in compiled form, the
# same formulas in the same order as this module's Python functions (_csc_words,
# _turn_pieces, ClothoidSegment._setup, _fresnel_consts), so that they give the same
# bits: tests/test_speed_clothoid.py checks them against those on random inputs.

# Cephes' rational approximations of the Fresnel integrals (fresnl), as scipy
# evaluates them: small x by a ratio in x^4, large x by the auxiliary functions
# f and g (C = 1/2 + f sin(pi x^2/2) - g cos(pi x^2/2), S = 1/2 - f cos - g sin).
_FR_SN = (-2.99181919401019853726E3, 7.08840045257738576863E5, -6.29741486205862506537E7,
          2.54890880573376359104E9, -4.42979518059697779103E10, 3.18016297876567817986E11)
_FR_SD = (2.81376268889994315696E2, 4.55847810806532581675E4, 5.17343888770096400730E6,
          4.19320245898111231129E8, 2.24411795645340920940E10, 6.07366389490084639049E11)
_FR_CN = (-4.98843114573573548651E-8, 9.50428062829859605134E-6, -6.45191435683965050962E-4,
          1.88843319396703850064E-2, -2.05525900955013891793E-1, 9.99999999999999998822E-1)
_FR_CD = (3.99982968972495980367E-12, 9.15439215774657478799E-10, 1.25001862479598821474E-7,
          1.22262789024179030997E-5, 8.68029542941784300606E-4, 4.12142090722199792936E-2,
          1.00000000000000000118E0)
_FR_FN = (4.21543555043677546506E-1, 1.43407919780758885261E-1, 1.15220955073585758835E-2,
          3.45017939782574027900E-4, 4.63613749287867322088E-6, 3.05568983790257605827E-8,
          1.02304514164907233465E-10, 1.72010743268161828879E-13, 1.34283276233062758925E-16,
          3.76329711269987889006E-20)
_FR_FD = (7.51586398353378947175E-1, 1.16888925859191382142E-1, 6.44051526508858611005E-3,
          1.55934409164153020873E-4, 1.84627567348930545870E-6, 1.12699224763999035261E-8,
          3.60140029589371370404E-11, 5.88754533621578410010E-14, 4.52001434074129701496E-17,
          1.25443237090011264384E-20)
_FR_GN = (5.04442073643383265887E-1, 1.97102833525523411709E-1, 1.87648584092575249293E-2,
          6.84079380915393090172E-4, 1.15138826111884280931E-5, 9.82852443688422223854E-8,
          4.45344415861750144738E-10, 1.08268041139020870318E-12, 1.37555460633261799868E-15,
          8.36354435630677421531E-19, 1.86958710162783235106E-22)
_FR_GD = (1.47495759925128324529E0, 3.37748989120019970451E-1, 2.53603741420338795122E-2,
          8.14679107184306179049E-4, 1.27545075667729118702E-5, 1.04314589657571990585E-7,
          4.60680728146520428211E-10, 1.10273215066240270757E-12, 1.38796531259578871258E-15,
          8.39158816283118707363E-19, 1.86958710162783236342E-22)


@njit(cache=True)
def _horner(x, coef):
    v = coef[0]
    for c in coef[1:]:
        v = v * x + c
    return v


@njit(cache=True)
def _horner1(x, coef):
    """Horner with an implicit leading coefficient 1 (cephes' p1evl)."""
    v = x + coef[0]
    for c in coef[1:]:
        v = v * x + c
    return v


@njit(cache=True)
def _sinpi(x):
    """sin(pi x) with the argument reduced exactly (as scipy's fresnel does)."""
    s = 1.0
    if x < 0.0:
        x, s = -x, -1.0
    r = np.fmod(x, 2.0)
    if r < 0.5:
        return s * math.sin(math.pi * r)
    if r > 1.5:
        return s * math.sin(math.pi * (r - 2.0))
    return -s * math.sin(math.pi * (r - 1.0))


@njit(cache=True)
def _cospi(x):
    """cos(pi x) with the argument reduced exactly."""
    if x < 0.0:
        x = -x
    r = np.fmod(x, 2.0)
    if r == 0.5:
        return 0.0
    if r < 1.0:
        return -math.sin(math.pi * (r - 0.5))
    return math.sin(math.pi * (r - 1.5))


@njit(cache=True)
def _fresnel_nb(z):
    """(C(z), S(z)) (the Fresnel integrals of thesis eq. 2.3.7), bit for bit scipy's
    ``fresnel`` (which returns (S, C))."""
    x = abs(z)
    x2 = x * x
    if math.isinf(z):
        cc, ss = 0.5, 0.5
    elif x2 < 2.5625:
        t = x2 * x2
        ss = x * x2 * _horner(t, _FR_SN) / _horner1(t, _FR_SD)
        cc = x * _horner(t, _FR_CN) / _horner(t, _FR_CD)
    elif x > 36974.0:
        cc = 0.5 + 1.0 / (math.pi * x) * _sinpi(x * x / 2.0)
        ss = 0.5 - 1.0 / (math.pi * x) * _cospi(x * x / 2.0)
    else:
        t = math.pi * x2
        u = 1.0 / (t * t)
        t = 1.0 / t
        f = 1.0 - u * _horner(u, _FR_FN) / _horner1(u, _FR_FD)
        g = t * _horner(u, _FR_GN) / _horner1(u, _FR_GD)
        c, s = _cospi(x2 / 2.0), _sinpi(x2 / 2.0)
        t = math.pi * x
        cc = 0.5 + (f * s - g * c) / t
        ss = 0.5 - (f * c + g * s) / t
    if z < 0.0:
        cc, ss = -cc, -ss
    return cc, ss


@njit(cache=True)
def _cc_nb(kappa, sigma):
    """:func:`_cc_scalar`: (lc, dc, x, y, R, mu), the clothoid end by thesis eq. 2.3.14."""
    lc = kappa / sigma
    dc = 0.5 * kappa * kappa / sigma
    fc, fs = _fresnel_nb(kappa / math.sqrt(math.pi * sigma))
    scale = math.sqrt(math.pi / sigma)
    x = scale * fc - math.sin(dc) / kappa
    y = scale * fs + math.cos(dc) / kappa
    return lc, dc, x, y, hypot_nb(x, y), math.atan2(x, y)


@njit(cache=True)
def _d1_nb(a):
    """:func:`_d1_scalar`."""
    fc, fs = _fresnel_nb(math.sqrt(2.0 * a / math.pi))
    return math.cos(a) * fc + math.sin(a) * fs


@njit(cache=True)
def _turn_length_nb(delta, kappa, lc, dc, x, radius, mu):
    """:func:`_turn_lengths` for one turn of deflection ``delta``, compiled: its
    regular, small and straight cases, inf where the small turn does not exist."""
    if delta >= 2.0 * dc:
        return delta / kappa + lc
    if delta == 0.0:
        return 2.0 * x
    if delta >= D1_ZERO:
        return math.inf
    d1 = _d1_nb(0.5 * delta)
    if not d1 > 0.0:
        return math.inf
    return 2.0 * radius * math.sin(0.5 * delta + mu) * math.sqrt(delta / math.pi) / d1


@njit(cache=True)
def _csc_nb(x0, y0, th0, x1, y1, th1, kappa, lc, dc, x, y, radius, mu, w_lo, w_hi):
    """:func:`_csc_words` over the words ``WORDS[w_lo .. w_hi]``: ``(word index,
    length, ok, delta1, delta2, straight)`` of the first shortest."""
    c0, n0 = math.cos(th0), math.sin(th0)
    c1, n1 = math.cos(th1), math.sin(th1)
    sx, sy, sdx, sdy = x0 + c0 * x, y0 + n0 * x, n0 * y, c0 * y
    fx, fy, fdx, fdy = x1 - c1 * x, y1 - n1 * x, n1 * y, c1 * y
    two_dc = 2.0 * dc
    best_w, have = w_lo, False
    b_len, b_ok, b_d1, b_d2, b_seg = math.inf, False, 0.0, 0.0, 0.0
    for w in range(w_lo, w_hi + 1):
        s1 = 1 if w < 2 else -1
        s2 = 1 if w % 2 == 0 else -1
        if s1 > 0:
            csx, csy = sx - sdx, sy + sdy
        else:
            csx, csy = sx + sdx, sy - sdy
        if s2 > 0:
            cfx, cfy = fx - fdx, fy + fdy
        else:
            cfx, cfy = fx + fdx, fy - fdy
        vx, vy = cfx - csx, cfy - csy
        d, phi = hypot_nb(vx, vy), math.atan2(vy, vx)
        tol = 1e-11 * (1.0 + d)
        if s1 == s2:
            th, seg = phi, d - 2.0 * x
            exists = seg >= -tol
        else:
            dm = 1e-300 if 1e-300 > d else d
            ratio = 2.0 * y / dm
            ratio = -1.0 if -1.0 > ratio else ratio
            ratio = 1.0 if 1.0 < ratio else ratio
            th = phi + s1 * math.asin(ratio)
            q = d * d - 4.0 * y * y
            seg = math.sqrt(0.0 if 0.0 > q else q) - 2.0 * x
            exists = d * d >= 4.0 * y * y - tol and seg >= -tol
        seg = 0.0 if 0.0 > seg else seg
        delta1 = mod2pi_nb(s1 * (th - th0))
        delta2 = mod2pi_nb(s2 * (th1 - th))
        if not exists:
            length, ok = math.inf, False
        else:
            small1 = 0.0 < delta1 < two_dc
            small2 = 0.0 < delta2 < two_dc
            if (small1 or small2) and have and b_len < math.inf:
                lb = seg
                if small1:
                    lb += 2.0 * radius * math.sin(0.5 * delta1 + mu)
                else:
                    lb += _turn_length_nb(delta1, kappa, lc, dc, x, radius, mu)
                if small2:
                    lb += 2.0 * radius * math.sin(0.5 * delta2 + mu)
                else:
                    lb += _turn_length_nb(delta2, kappa, lc, dc, x, radius, mu)
                if lb > b_len * (1.0 + 1e-9):
                    continue
            length = (_turn_length_nb(delta1, kappa, lc, dc, x, radius, mu) + seg
                      + _turn_length_nb(delta2, kappa, lc, dc, x, radius, mu))
            ok = length < math.inf
        if not have or length < b_len:
            have = True
            best_w, b_len, b_ok, b_d1, b_d2, b_seg = w, length, ok, delta1, delta2, seg
    return best_w, b_len, b_ok, b_d1, b_d2, b_seg


@njit(cache=True)
def _ccc_nb(x0, y0, th0, x1, y1, th1, s, kappa, lc, dc, x, y, radius, mu):
    """:func:`_ccc_arrays` for one pose pair (``s`` the outer turns' sign), compiled:
    ``(length, ok, delta1, delta2, delta3)`` of the shorter middle circle, length inf
    where neither exists."""
    c0, n0 = math.cos(th0), math.sin(th0)
    c1, n1 = math.cos(th1), math.sin(th1)
    ax, ay = x0 + c0 * x - n0 * s * y, y0 + n0 * x + c0 * s * y
    bx, by = x1 - c1 * x - n1 * s * y, y1 - n1 * x + c1 * s * y
    d = hypot_nb(bx - ax, by - ay)
    phi = math.atan2(by - ay, bx - ax)
    exists = d <= 4.0 * radius * (1 + 1e-12)
    q = d / (4.0 * radius)
    gamma = math.acos(-1.0 if -1.0 > q else 1.0 if q > 1.0 else q)
    tilt = 0.5 * math.pi - mu
    b_len, b_ok, b1, b2, b3 = math.inf, False, 0.0, 0.0, 0.0
    for i in range(2):
        side = 1.0 if i == 0 else -1.0
        mx = ax + 2.0 * radius * math.cos(phi + side * gamma)
        my = ay + 2.0 * radius * math.sin(phi + side * gamma)
        th_a = math.atan2(my - ay, mx - ax) + s * tilt
        th_b = math.atan2(by - my, bx - mx) - s * tilt
        e1 = mod2pi_nb(s * (th_a - th0))
        e2 = mod2pi_nb(-s * (th_b - th_a))
        e3 = mod2pi_nb(s * (th1 - th_b))
        length = math.inf
        if exists:
            length = (_turn_length_nb(e1, kappa, lc, dc, x, radius, mu)
                      + _turn_length_nb(e2, kappa, lc, dc, x, radius, mu)
                      + _turn_length_nb(e3, kappa, lc, dc, x, radius, mu))
        if i == 0 or length < b_len:
            b_len, b1, b2, b3 = length, e1, e2, e3
        b_ok = b_ok or length < math.inf
    return b_len, b_ok, b1, b2, b3


# statuses of the compiled construction, turned into the Python one's outcome
_OK, _MISSING, _BOUND, _FALLBACK, _UNFLYABLE, _NO_SMALL = 0, 1, 2, 3, 4, 5


@njit(cache=True)
def _piece(buf, n, x0, y0, th0, k0, sg, ln):
    """Row ``n`` of ``buf``: the piece :meth:`ClothoidSegment._setup` makes from
    these floats (the table row of :meth:`ClothoidPath._table`), and its end pose;
    ``ok`` False for a piece outside both closed forms (left to the Python code)."""
    c, s = math.cos(th0), math.sin(th0)
    row = buf[n]
    row[_X0], row[_Y0], row[_TH0], row[_COS], row[_SIN] = x0, y0, th0, c, s
    row[_K0], row[_SG], row[_LEN] = k0, sg, ln
    if sg == 0.0:
        row[_MODE] = 0.0
        row[_PR:_SGN] = 0.0
        row[_SGN] = 1.0
        ex, ey = _arc_chord(k0, ln)
    else:
        # _square_well_conditioned, then _fresnel_consts
        a_len, b_len = abs(sg) * ln * ln, abs(k0) * ln
        if a_len == 0.0:
            return x0, y0, th0, False
        r1, r2 = math.sqrt(math.pi / a_len), b_len / a_len
        cond = (r2 if r2 < r1 else r1) + b_len * b_len / a_len
        if cond > _COND_MAX:
            return x0, y0, th0, False
        sgn = 1.0 if sg > 0 else -1.0
        ap, kp = abs(sg), k0 * sgn
        scale = math.sqrt(ap / math.pi)
        off = kp / ap
        # sqrt(pi/ap) exp(-i kp^2 / (2 ap)), the phase as Python's complex ops round it
        ph = -0.5 * kp * kp / ap
        amp = math.sqrt(math.pi / ap)
        pr, pi = amp * math.cos(ph), amp * math.sin(ph)
        f0c, f0s = _fresnel_nb(off * scale)
        f1c, f1s = _fresnel_nb((ln + off) * scale)
        dcx, dsx = f1c - f0c, f1s - f0s
        ex, ey = pr * dcx - pi * dsx, sgn * (pr * dsx + pi * dcx)
        row[_MODE] = 1.0
        row[_PR], row[_PI], row[_OFF], row[_SCALE] = pr, pi, off, scale
        row[_F0C], row[_F0S], row[_SGN] = f0c, f0s, sgn
    return (x0 + (ex * c - ey * s), y0 + (ex * s + ey * c),
            th0 + k0 * ln + 0.5 * sg * ln * ln, True)


@njit(cache=True)
def _turn_nb(buf, n, x, y, th, s, delta, k, sig, lc, dc, x_cc, radius, mu):
    """:func:`_turn_pieces` into rows ``n ..`` of ``buf``: ``(rows written, end pose,
    status)``."""
    if delta >= 2.0 * dc:
        x, y, th, ok = _piece(buf, n, x, y, th, 0.0, s * sig, lc)
        if ok:
            x, y, th, ok = _piece(buf, n + 1, x, y, th, s * k, 0.0, (delta - 2.0 * dc) / k)
        if ok:
            x, y, th, ok = _piece(buf, n + 2, x, y, th, s * k, -s * sig, lc)
        return n + 3, x, y, th, _OK if ok else _FALLBACK
    if delta > 0.0:
        d1 = _d1_nb(0.5 * delta)
        if delta >= D1_ZERO or d1 <= 0.0:
            return n, x, y, th, _NO_SMALL
        chord = 2.0 * radius * math.sin(0.5 * delta + mu)
        sig_e = 4.0 * math.pi * d1 * d1 / (chord * chord)
        le = math.sqrt(delta / sig_e)
        k_peak = math.sqrt(delta * sig_e)
        if sig_e > sig * (1 + 1e-9) or k_peak > k * (1 + 1e-9):
            return n, x, y, th, _BOUND
        x, y, th, ok = _piece(buf, n, x, y, th, 0.0, s * sig_e, le)
        if ok:
            x, y, th, ok = _piece(buf, n + 1, x, y, th, s * k_peak, -s * sig_e, le)
        return n + 2, x, y, th, _OK if ok else _FALLBACK
    x, y, th, ok = _piece(buf, n, x, y, th, 0.0, 0.0, 2.0 * x_cc)
    return n + 1, x, y, th, _OK


@njit(cache=True)
def _word_nb(x0, y0, th0, w, d1, d2, seg, kappa, sigma, lc, dc, x, radius, mu):
    """The pieces of CSC word ``w`` (:func:`_build`) as :meth:`ClothoidPath._table`
    rows of its non-empty pieces (the first if all are empty), with the piece starts
    in the last column: ``(table, length, kappa_max, status, deflection of a refused
    turn)``."""
    s1 = 1 if w < 2 else -1
    s2 = 1 if w % 2 == 0 else -1
    buf = np.empty((7, _NCOL))
    n, ex, ey, _, st = _turn_nb(buf, 0, x0, y0, th0, s1, d1, kappa, sigma, lc, dc, x,
                                radius, mu)
    if st != _OK:
        return buf[:0], 0.0, 0.0, st, d1
    ex, ey, eth, ok = _piece(buf, n, ex, ey, th0 + s1 * d1, 0.0, 0.0, seg)
    n, _, _, _, st = _turn_nb(buf, n + 1, ex, ey, eth, s2, d2, kappa, sigma, lc, dc, x,
                              radius, mu)
    if st != _OK:
        return buf[:0], 0.0, 0.0, st, d2
    m = 0
    for i in range(n):
        if buf[i, _LEN] > 0.0:
            m += 1
    tab = np.empty((max(m, 1), _NCOL))
    total, kmax, j = 0.0, 0.0, 0
    for i in range(n):
        if buf[i, _LEN] > 0.0 or (m == 0 and i == 0):
            tab[j] = buf[i]
            tab[j, _START] = total
            total += buf[i, _LEN]
            k0 = buf[i, _K0]
            k1 = k0 + buf[i, _SG] * buf[i, _LEN]
            kmax = max(kmax, abs(k0), abs(k1))
            j += 1
    return tab, total, kmax, _OK, 0.0


@njit(cache=True)
def _path_nb(x0, y0, th0, x1, y1, th1, kappa, sigma, w_lo, w_hi):
    """The shortest CSC path over ``WORDS[w_lo .. w_hi]`` at (kappa, sigma), one call:
    ``(table, info)``, info = (status, word, deflection1, deflection2, straight,
    length, kappa_max, refused deflection)."""
    lc, dc, x, y, radius, mu = _cc_nb(kappa, sigma)
    w, _, ok, d1, d2, seg = _csc_nb(x0, y0, th0, x1, y1, th1, kappa, lc, dc, x, y, radius,
                                    mu, w_lo, w_hi)
    info = np.empty(8)
    info[1], info[2], info[3], info[4] = w, d1, d2, seg
    if not ok:
        info[0] = _MISSING
        return np.empty((0, _NCOL)), info
    tab, length, kmax, st, bad = _word_nb(x0, y0, th0, w, d1, d2, seg, kappa, sigma, lc, dc,
                                          x, radius, mu)
    info[0], info[5], info[6], info[7] = st, length, kmax, bad
    return tab, info


@njit(cache=True)
def _via_nb(sx, sy, sh, wx, wy, wh, gx, gy, gh, w2, kappa2, kappa1, sigma, flyable_only,
            kappa_lim):
    """:meth:`Family.build_via` of a clothoid word in one call: word ``w2`` at
    ``kappa2`` from the waypoint to the goal (refused, with ``flyable_only``, when not
    flyable for ``kappa_lim``), then the shortest word at ``kappa1`` to the waypoint.
    Returns ``(table of both legs, info)``: info = (status, leg refused (2: second,
    1: first), the second leg's :func:`_path_nb` info[1:], then the first's, and
    the first leg's number of rows)."""
    info = np.zeros(17)
    tab2, i2 = _path_nb(wx, wy, wh, gx, gy, gh, kappa2, sigma, w2, w2)
    info[2:9] = i2[1:]
    if i2[0] == _OK and flyable_only and i2[6] > kappa_lim * (1 + 1e-9) + 1e-9:
        i2[0] = _UNFLYABLE
    if i2[0] != _OK:
        info[0], info[1] = i2[0], 2.0
        return tab2, info
    tab1, i1 = _path_nb(sx, sy, sh, wx, wy, wh, kappa1, sigma, 0, 3)
    info[9:16] = i1[1:]
    if i1[0] != _OK:
        info[0], info[1] = i1[0], 1.0
        return tab1, info
    info[16] = tab1.shape[0]
    return np.concatenate((tab1, tab2)), info


@njit(cache=True)
def _sample_nb(tab, n1, l1, l2, s):
    """Poses (n, 3) and curvatures (n,) at arc lengths ``s`` (clipped to the path) of
    the pieces in ``tab``: one leg (``n1`` rows, length ``l1``), or two (the second
    of length ``l2`` from arc length ``l1``) as a two-part :class:`PiecewisePath`
    splits them (the last leg, piece, whose start is <= s; the local arc length
    clipped to it). The formulas are :meth:`ClothoidSegment._pose`'s; queries in a
    piece of the general regime are left for the caller (their rows are NaN)."""
    n_rows = tab.shape[0]
    n = s.shape[0]
    pose = np.empty((n, 3))
    kappa = np.empty(n)
    for q in range(n):
        sq = s[q]
        if n1 < n_rows and l1 <= sq:
            lo, hi = n1, n_rows
            sq = min(max(sq - l1, 0.0), l2)
        else:
            lo, hi = 0, n1
            sq = min(max(sq, 0.0), l1)
        i = lo
        while i + 1 < hi and tab[i + 1, _START] <= sq:
            i += 1
        u = min(max(sq - tab[i, _START], 0.0), tab[i, _LEN])
        k0, sg = tab[i, _K0], tab[i, _SG]
        kappa[q] = k0 + sg * u
        pose[q, 2] = tab[i, _TH0] + k0 * u + 0.5 * sg * u * u
        mode = tab[i, _MODE]
        if mode == 1.0:
            fc, fs = _fresnel_nb((u + tab[i, _OFF]) * tab[i, _SCALE])
            dc, ds = fc - tab[i, _F0C], fs - tab[i, _F0S]
            pr, pi = tab[i, _PR], tab[i, _PI]
            wx = pr * dc - pi * ds
            wy = tab[i, _SGN] * (pr * ds + pi * dc)
        elif mode == 0.0:
            wx, wy = _arc_chord(k0, u)
        else:
            wx, wy = math.nan, math.nan
        c, sn = tab[i, _COS], tab[i, _SIN]
        pose[q, 0] = tab[i, _X0] + (wx * c - wy * sn)
        pose[q, 1] = tab[i, _Y0] + (wx * sn + wy * c)
    return pose, kappa


@njit(cache=True)
def _fill_nb(tab, n1, l1, l2, pose, kappa, remaining, i, lo, top, hi, j0, ds, length, ends):
    """:meth:`Path._fill_rows` of a table of pieces (:func:`_sample_nb`'s arguments)."""
    s = step_points(j0, j0 + (top - lo), ds, length, ends)
    p, k = _sample_nb(tab, n1, l1, l2, s)
    write_rows(pose, kappa, remaining, i, lo, top, hi, length, s, p, k)


def _leaf_indices(cum: np.ndarray, n_leaf: int, s: np.ndarray) -> np.ndarray:
    """The leaf of every ``s``, vectorized: the rule of
    :func:`~unison.planners.kernels.leaf_local` and of PiecewisePath."""
    return np.minimum(np.maximum(np.searchsorted(cum, s, side="right") - 1, 0), n_leaf - 1)


class ClothoidPath(PiecewisePath):
    """A CC path: turn, straight, turn, each turn clothoid-arc-clothoid (regular) or
    clothoid-clothoid of reduced sharpness (small). ``params``: ``word``, ``kappa``,
    ``sigma``, ``radius`` (= 1 / kappa), ``deflections`` and ``straight``.

    Sampling evaluates all pieces in one compiled pass (:func:`_sample_nb`) instead
    of a few numpy calls per piece, the cost that dominated when the env tabulates a
    new path. To keep that pass when the path is a leg of a path through a
    waypoint, the path presents itself as its only leaf (``parts`` still holds the
    pieces). A path from the compiled construction (:meth:`_from_table`) holds only
    its table; its :class:`ClothoidSegment` parts are made when first read.
    """

    def __init__(self, parts, params: dict):
        # PiecewisePath.__init__'s fields for parts known to be ClothoidSegments (a
        # third of a build's cost otherwise; tests/test_speed_clothoid.py checks
        # that the two agree)
        segs = [p for p in parts if p._length > 0.0] or list(parts[:1])
        if not segs:
            raise ValueError("parts must contain at least one path")
        self._parts = tuple(segs)
        self.dim = 2
        self.kind = "clothoid"
        self.params = dict(params or {})
        total, cum = 0.0, [0.0]
        for p in segs:
            total += p._length
            cum.append(total)
        self._length = total
        self._cum_arr = np.array(cum)
        self._tab = self._max_k = None

    @classmethod
    def _from_table(cls, tab: np.ndarray, length: float, kmax: float,
                    params: dict) -> ClothoidPath:
        """The path of a table of closed-form pieces (:func:`_word_nb`'s), its length
        and max curvature as that function summed them."""
        p = object.__new__(cls)
        p._parts = p._cum_arr = None
        p.dim, p.kind, p.params = 2, "clothoid", params
        p._length, p._max_k, p._tab, p._general = length, kmax, tab, False
        return p

    @property
    def _leaves(self) -> tuple:
        # a property, not an attribute: (self,) stored would make every path a
        # reference cycle, garbage only the cycle collector frees (the env drops
        # one path per replan)
        return (self,)

    @property
    def parts(self) -> tuple[ClothoidSegment, ...]:
        if self._parts is None:
            self._parts = tuple(ClothoidSegment._trusted(*row[:3], *row[_K0:_MODE])
                                for row in self._tab.tolist())
        return self._parts

    @property
    def _cum(self) -> np.ndarray:
        """Arc lengths at which the pieces start, and the total."""
        if self._cum_arr is None:
            self._cum_arr = np.append(self._tab[:, _START], self._length)
        return self._cum_arr

    def _chain_table(self) -> None:
        return None

    def _table(self) -> np.ndarray:
        if self._tab is None:
            segs = self.parts
            rows = []
            for p, start in zip(segs, self._cum_arr.tolist()):
                rows += p._start
                rows += (p._cos, p._sin, p.k0, p.sigma, p._length, float(p._mode))
                rows += p._fc[:7]
                rows.append(start)
            self._tab = np.array(rows).reshape(len(segs), _NCOL)
            self._general = any(p._mode == _GENERAL for p in segs)
        return self._tab

    @property
    def max_curvature(self) -> float:
        """Exact, as each piece's: |kappa| is linear along a piece."""
        mk = self._max_k
        if mk is None:
            mk = 0.0
            for p in self.parts:
                mk = max(mk, abs(p.k0), abs(p.k0 + p.sigma * p._length))
            self._max_k = mk
        return mk

    def _sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tab = self._table()
        s = np.ascontiguousarray(s)
        pose, kappa = _sample_nb(tab, tab.shape[0], self._length, 0.0, s)
        if self._general:
            # pieces outside both closed forms (never in a CC path built here, but a
            # reduced sharpness may underflow): their own evaluation
            cum = self._cum
            idx = _leaf_indices(cum, tab.shape[0], s)
            for i in np.unique(idx).tolist():
                seg = self.parts[i]
                if seg._mode == _GENERAL:
                    m = idx == i
                    pose[m] = seg._pose(np.minimum(np.maximum(s[m] - cum[i], 0.0), seg.length))
        return pose, kappa

    def _pose(self, s: np.ndarray) -> np.ndarray:
        return self._sample(s)[0]

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        cum, tab = self._cum, self._table()
        idx = _leaf_indices(cum, tab.shape[0], s)
        u = np.minimum(np.maximum(s - cum[idx], 0.0), tab[idx, _LEN])
        return tab[idx, _K0] + tab[idx, _SG] * u

    def _torsion(self, s: np.ndarray) -> np.ndarray:
        return np.zeros_like(s)


def _csc_params(word: str, kappa: float, sigma: float, d1: float, d2: float,
                seg: float) -> dict:
    return {"word": word, "kappa": kappa, "sigma": sigma, "radius": 1.0 / kappa,
            "deflections": (d1, d2), "straight": seg}


class ClothoidViaPath(PiecewisePath):
    """``start -> waypoint -> goal`` as two CC legs (what
    :meth:`ClothoidFamily.build_via` returns): ``parts`` are the two
    :class:`ClothoidPath` legs (made when first read), ``params`` the second leg's
    plus ``waypoint``. It holds the table of both legs' pieces from the compiled
    construction and samples it as the generic two-part path of those legs would."""

    def __init__(self, tab: np.ndarray, n1: int, legs: tuple, params: dict):
        # legs: (length, kappa_max, _csc_params's arguments) of each leg
        self.dim, self.kind, self.params = 2, "clothoid", params
        self._tab, self._n1, self._legs = tab, n1, legs
        (l1, k1, _), (l2, k2, _) = legs
        self._length = 0.0 + l1 + l2   # PiecewisePath's sum
        self._max_k = max(k1, k2)
        self._parts = None

    @property
    def _leaves(self) -> tuple:
        return (self,)  # as ClothoidPath._leaves: no reference cycle

    @property
    def parts(self) -> tuple[ClothoidPath, ClothoidPath]:
        if self._parts is None:
            n1, tab = self._n1, self._tab
            self._parts = tuple(ClothoidPath._from_table(t, length, kmax, _csc_params(*spec))
                                for t, (length, kmax, spec) in zip((tab[:n1], tab[n1:]),
                                                                   self._legs))
        return self._parts

    @property
    def _cum(self) -> np.ndarray:
        """Arc lengths at which the legs start, and the total."""
        return np.array([0.0, 0.0 + self._legs[0][0], self._length])

    def _chain_table(self) -> None:
        return None

    @property
    def max_curvature(self) -> float:
        return self._max_k

    def _sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _sample_nb(self._tab, self._n1, self._legs[0][0], self._legs[1][0], s)

    def _fill_rows(self, pose, kappa, remaining, i, lo, top, hi, j0, ds, length, ends):
        _fill_nb(self._tab, self._n1, self._legs[0][0], self._legs[1][0], pose, kappa,
                 remaining, i, lo, top, hi, j0, ds, length, ends)

    def _pose(self, s: np.ndarray) -> np.ndarray:
        return self._sample(s)[0]

    def _curvature(self, s: np.ndarray) -> np.ndarray:
        return self._sample(s)[1]

    def _torsion(self, s: np.ndarray) -> np.ndarray:
        return np.zeros_like(s)


def _csc_scalar(p0: Pose2D, p1: Pose2D, word: str, kappa: float, sigma: float) -> tuple:
    """:func:`_word_arrays` of a CSC word for one pose pair, in floats:
    ``(length, ok, delta1, delta2, seg)``, length inf where the word does not exist.

    The same formulas (curves.md, CSC words) without arrays: on one pose pair numpy's
    per-call cost is most of the work."""
    return _csc_words(p0, p1, kappa, sigma, (word,))[1]


def _csc_words(p0: Pose2D, p1: Pose2D, kappa: float, sigma: float,
               words: tuple[str, ...]) -> tuple[str, tuple]:
    """The first shortest of the CSC ``words`` for one pose pair and its
    :func:`_csc_scalar` data (the first word when none exists).

    The start and finish CC circle centres are computed once for both turn
    directions. A word whose lower bound (straight plus regular turns exactly,
    small turns by their chord 2 R sin(delta/2 + mu), which no curve between the
    turn's ends undercuts) exceeds the best length so far is not evaluated further:
    only a small turn needs a Fresnel evaluation of D1.
    """
    cc = _cc_scalar(kappa, sigma)
    _, dc, x, y, radius, mu = cc
    x0, y0, th0 = p0.x, p0.y, p0.heading
    x1, y1, th1 = p1.x, p1.y, p1.heading
    c0, n0 = math.cos(th0), math.sin(th0)
    c1, n1 = math.cos(th1), math.sin(th1)
    # Cs = ps + Rot(th_s) (x, s1 y), Cf = pf + Rot(th_f) (-x, s2 y)  (curves.md)
    sx, sy, sdx, sdy = x0 + c0 * x, y0 + n0 * x, n0 * y, c0 * y
    fx, fy, fdx, fdy = x1 - c1 * x, y1 - n1 * x, n1 * y, c1 * y
    two_dc = 2.0 * dc
    best_w, best = words[0], None
    for word in words:
        _, s1, s2 = _WORD_FUNCS[word]
        if s1 > 0:
            csx, csy = sx - sdx, sy + sdy
        else:
            csx, csy = sx + sdx, sy - sdy
        if s2 > 0:
            cfx, cfy = fx - fdx, fy + fdy
        else:
            cfx, cfy = fx + fdx, fy - fdy
        vx, vy = cfx - csx, cfy - csy
        d, phi = math.hypot(vx, vy), math.atan2(vy, vx)
        tol = 1e-11 * (1.0 + d)
        if s1 == s2:
            th, seg = phi, d - 2.0 * x
            exists = seg >= -tol
        else:
            ratio = min(max(2.0 * y / max(d, 1e-300), -1.0), 1.0)
            th = phi + s1 * math.asin(ratio)
            seg = math.sqrt(max(d * d - 4.0 * y * y, 0.0)) - 2.0 * x
            exists = d * d >= 4.0 * y * y - tol and seg >= -tol
        seg = max(seg, 0.0)
        delta1 = mod2pi(s1 * (th - th0))
        delta2 = mod2pi(s2 * (th1 - th))
        if not exists:
            data = (math.inf, False, delta1, delta2, seg)
        else:
            small1 = 0.0 < delta1 < two_dc
            small2 = 0.0 < delta2 < two_dc
            if (small1 or small2) and best is not None and best[0] < math.inf:
                lb = seg
                for dl, small in ((delta1, small1), (delta2, small2)):
                    lb += (2.0 * radius * math.sin(0.5 * dl + mu) if small
                           else _turn_length(dl, kappa, cc))
                if lb > best[0] * (1.0 + 1e-9):
                    continue
            length = _turn_length(delta1, kappa, cc) + seg + _turn_length(delta2, kappa, cc)
            data = (length, length < math.inf, delta1, delta2, seg)
        if best is None or data[0] < best[0]:
            best_w, best = word, data
    return best_w, best


def path(start: Any, goal: Any, word: str, kappa: float, sigma: float) -> ClothoidPath:
    """The CC path of ``word`` from ``start`` to ``goal`` with max curvature ``kappa``
    and max sharpness ``sigma``; :class:`NoPathError` when that word does not exist."""
    word = _check_word(word)
    p0 = as_pose2d(start, "start")
    p1 = as_pose2d(goal, "goal")
    kappa = check_positive("kappa", kappa)
    sigma = check_positive("sigma", sigma)
    if word in CCC_WORDS:
        return _build(p0, p1, word, kappa, sigma, _word_scalar(word, p0, p1, kappa, sigma))
    w = _WORD_INDEX[word]
    return _compiled(p0, p1, w, w, kappa, sigma)


def _missing(word: str, p0: Pose2D, p1: Pose2D, kappa: float, sigma: float) -> NoPathError:
    return NoPathError(f"word {word} does not exist from {tuple(p0)} to {tuple(p1)} with "
                       f"kappa = {kappa:.6g}, sigma = {sigma:.6g}: the CC circles are too "
                       f"close or a small turn would need D1 <= 0 "
                       f"(kappa^2/sigma = {kappa * kappa / sigma:.6g})")


def _no_small_turn(delta: float, k: float, sig: float) -> NoPathError:
    return NoPathError(f"no CC turn of deflection {delta:.6g} rad exists for "
                       f"kappa^2/sigma = {k * k / sig:.6g}: a small turn needs "
                       f"delta < {D1_ZERO} (the first zero of D1)")


def _small_turn_bound(delta: float) -> NoPathError:
    return NoPathError(f"small CC turn of deflection {delta:.6g} rad would exceed "
                       f"the curvature or sharpness bound")


_WORD_INDEX = {w: i for i, w in enumerate(WORDS)}


def _refusal(status: int, word: str, p0: Pose2D, p1: Pose2D, kappa: float, sigma: float,
             bad: float) -> NoPathError:
    """The error the Python construction raises where the compiled one stopped."""
    if status == _MISSING:
        return _missing(word, p0, p1, kappa, sigma)
    if status == _BOUND:
        return _small_turn_bound(bad)
    return _no_small_turn(bad, kappa, sigma)


def _compiled(p0: Pose2D, p1: Pose2D, w_lo: int, w_hi: int, kappa: float,
              sigma: float) -> ClothoidPath:
    """The shortest of ``WORDS[w_lo .. w_hi]`` by the compiled construction
    (:func:`_path_nb`): the path :func:`_build` makes of :func:`_csc_words`'s choice."""
    tab, info = _path_nb(p0.x, p0.y, p0.heading, p1.x, p1.y, p1.heading, kappa, sigma,
                         w_lo, w_hi)
    status, w, d1, d2, seg, length, kmax, bad = info.tolist()
    word = WORDS[int(w)]
    if status == _OK:
        return ClothoidPath._from_table(tab, length, kmax,
                                        _csc_params(word, kappa, sigma, d1, d2, seg))
    if status == _FALLBACK:   # a piece outside both closed forms: the Python pieces
        best_w, data = _csc_words(p0, p1, kappa, sigma, WORDS[w_lo:w_hi + 1])
        return _build(p0, p1, best_w, kappa, sigma, data)
    raise _refusal(int(status), word, p0, p1, kappa, sigma, bad)


def _word_scalar(word: str, p0: Pose2D, p1: Pose2D, kappa: float, sigma: float) -> tuple:
    """``(length, ok, delta1, delta2, seg_or_delta3)`` of any word for one pose pair."""
    if word not in CCC_WORDS:
        return _csc_scalar(p0, p1, word, kappa, sigma)
    lc, dc, x, y, radius, mu = _cc_scalar(kappa, sigma)
    return _ccc_nb(p0.x, p0.y, p0.heading, p1.x, p1.y, p1.heading, TURN[word[0]], kappa,
                   lc, dc, x, y, radius, mu)


def _build(p0: Pose2D, p1: Pose2D, word: str, kappa: float, sigma: float,
           w: tuple) -> ClothoidPath:
    """The path of ``word`` from the word data ``w`` of :func:`_word_scalar`."""
    _, ok, d1, d2, extra = w
    if not ok:
        raise _missing(word, p0, p1, kappa, sigma)
    cc = _cc_scalar(kappa, sigma)
    if word in CCC_WORDS:
        s, d3 = TURN[word[0]], extra
        parts = _turn_pieces(p0.x, p0.y, p0.heading, s, d1, kappa, sigma, cc)
        parts += _turn_pieces(*parts[-1]._end, -s, d2, kappa, sigma, cc)
        parts += _turn_pieces(*parts[-1]._end, s, d3, kappa, sigma, cc)
        return ClothoidPath(parts, {"word": word, "kappa": kappa, "sigma": sigma,
                                    "radius": 1.0 / kappa, "deflections": (d1, d2, d3),
                                    "straight": 0.0})
    _, s1, s2 = _WORD_FUNCS[word]
    seg = extra
    parts = _turn_pieces(p0.x, p0.y, p0.heading, s1, d1, kappa, sigma, cc)
    ex, ey, _ = parts[-1]._end
    line = ClothoidSegment._trusted(ex, ey, p0.heading + s1 * d1, 0.0, 0.0, seg)
    parts.append(line)
    parts += _turn_pieces(*line._end, s2, d2, kappa, sigma, cc)
    return ClothoidPath(parts, {"word": word, "kappa": kappa, "sigma": sigma,
                                "radius": 1.0 / kappa, "deflections": (d1, d2),
                                "straight": seg})


def _shortest_ccc(p0: Pose2D, p1: Pose2D, kappa: float, sigma: float) -> tuple[str, tuple]:
    """The first shortest of LRL / RLR and its :func:`_word_scalar` data."""
    best_w, best = CCC_WORDS[0], _word_scalar(CCC_WORDS[0], p0, p1, kappa, sigma)
    for w in CCC_WORDS[1:]:
        data = _word_scalar(w, p0, p1, kappa, sigma)
        if data[0] < best[0]:
            best_w, best = w, data
    return best_w, best


def shortest(start: Any, goal: Any, kappa_max: float, sigma_max: float,
             words: tuple[str, ...] = ALL_WORDS) -> ClothoidPath:
    """The shortest CC path over ``words`` (default all six; the CSC words alone do
    not reach a goal whose CC circles overlap the start's, e.g. one closer than a
    turn radius); :class:`NoPathError` if none exists."""
    p0 = as_pose2d(start, "start")
    p1 = as_pose2d(goal, "goal")
    kappa_max = check_positive("kappa_max", kappa_max)
    sigma_max = check_positive("sigma_max", sigma_max)
    if words is not ALL_WORDS:
        if isinstance(words, str) or not words:
            raise ValueError(f"words must be a non-empty tuple of words, got {words!r}")
        words = tuple(_check_word(w) for w in words)
    if words == WORDS:
        return _compiled(p0, p1, 0, len(WORDS) - 1, kappa_max, sigma_max)
    if words == ALL_WORDS:
        # CCC exists only for CC circles within 4 R (_ccc): far goals pay one
        # compiled call for it; a CCC word, when shorter, is built by the Python pieces
        ccc_w, ccc = _shortest_ccc(p0, p1, kappa_max, sigma_max)
        if not ccc[0] < math.inf:
            return _compiled(p0, p1, 0, len(WORDS) - 1, kappa_max, sigma_max)
        try:
            csc = _compiled(p0, p1, 0, len(WORDS) - 1, kappa_max, sigma_max)
        except NoPathError:
            csc = None
        if csc is not None and csc.length <= ccc[0]:
            return csc
        return _build(p0, p1, ccc_w, kappa_max, sigma_max, ccc)
    # the first word of least length, as min() over the words picks it
    if any(w in CCC_WORDS for w in words):
        best_w, best = None, None
        for wd in words:
            w = _word_scalar(wd, p0, p1, kappa_max, sigma_max)
            if best is None or w[0] < best[0]:
                best_w, best = wd, w
    else:
        best_w, best = _csc_words(p0, p1, kappa_max, sigma_max, words)
    return _build(p0, p1, best_w, kappa_max, sigma_max, best)


# --------------------------------------------------------------------------- family


class ClothoidFamily(RadiusFamily):
    """CC paths as the coordinator and the env's action codec see them: a word and a
    turn radius ``1 / kappa``; the sharpness is always ``limits.sigma_max``."""

    name = "clothoid"
    dim = 2
    # the CCC words too: near goals have no CSC path (the CC circles overlap), and
    # the env's actions name them in the codec's CCC zone
    words = ALL_WORDS
    grid_points = 257      # radii scanned per word by :meth:`lengthen`
    sharpness_limited = True  # see Family: CC turns start and end at zero curvature

    def build(self, start, goal, params: dict, limits: Limits) -> ClothoidPath:
        word, radius = self.word_and_radius(params, limits)
        if word in _WORD_INDEX:   # path()'s checks hold: validated word, radius, limits
            w = _WORD_INDEX[word]
            return _compiled(as_pose2d(start, "start"), as_pose2d(goal, "goal"), w, w,
                             1.0 / radius, limits.sigma_max)
        return path(start, goal, word, 1.0 / radius, limits.sigma_max)

    def shortest(self, start, goal, limits: Limits) -> ClothoidPath:
        return shortest(start, goal, limits.kappa_max, limits.sigma_max)

    def build_via(self, start, waypoint, goal, params: dict, limits: Limits,
                  flyable_only: bool = False) -> Path:
        """:meth:`Family.build_via` in one compiled call (:func:`_via_nb`, the env's
        replans through a waypoint): the same legs, checks and errors in the same
        order, as a :class:`ClothoidViaPath`."""
        word, radius = self.word_and_radius(params, limits)
        w = as_pose2d(waypoint, "waypoint")
        g = as_pose2d(goal, "goal")
        s = as_pose2d(start, "start")
        k2, k1, sig = 1.0 / radius, limits.kappa_max, limits.sigma_max
        if word in CCC_WORDS:   # the compiled legs are CSC
            return super().build_via(s, w, g, params, limits, flyable_only)
        tab, info = _via_nb(s.x, s.y, s.heading, w.x, w.y, w.heading, g.x, g.y, g.heading,
                            _WORD_INDEX[word], k2, k1, sig, bool(flyable_only), k1)
        (status, leg, w2, a2, b2, seg2, len2, km2, bad2,
         w1, a1, b1, seg1, len1, km1, bad1, n1) = info.tolist()
        if status == _FALLBACK:   # a piece outside both closed forms: the generic legs
            return super().build_via(s, w, g, params, limits, flyable_only)
        if status == _UNFLYABLE:
            raise unflyable_leg(km2, limits)
        if status != _OK and leg == 2.0:
            raise _refusal(int(status), word, w, g, k2, sig, bad2)
        # the first leg is the shortest over all words: a CCC word where it is
        # shorter than the compiled CSC leg, or where that leg does not exist
        ccc = _shortest_ccc(s, w, k1, sig)[1][0]
        if ccc < math.inf and (status != _OK or ccc < len1):
            return super().build_via(s, w, g, params, limits, flyable_only)
        if status != _OK:
            raise _refusal(int(status), WORDS[int(w1)], s, w, k1, sig, bad1)
        spec2 = (word, k2, sig, a2, b2, seg2)
        # _csc_params of the second leg, plus the waypoint
        params = {"word": word, "kappa": k2, "sigma": sig, "radius": 1.0 / k2,
                  "deflections": (a2, b2), "straight": seg2,
                  "waypoint": (w.x, w.y, w.heading)}
        return ClothoidViaPath(tab, int(n1), ((len1, km1, (WORDS[int(w1)], k1, sig, a1, b1, seg1)),
                                              (len2, km2, spec2)), params)

    def lengthen(self, start, goal, length: float, limits: Limits,
                 rtol: float = 1e-9) -> ClothoidPath:
        """The CC path of length ``length`` with the smallest radius over all words.

        Per word, L(r) is scanned on a geometric grid of radii. Intervals where the
        word exists at both ends and no deflection wraps (L jumps by about 2 pi r
        when one does) are continuous; those where L - length changes sign are
        solved by Brent's method. An interval holding a wrap or an existence
        boundary is re-scanned finer (bounded depth), so that the continuous part
        beside the jump is not lost. With a small turn L(r) is not monotone
        (curves.md): brackets come from the scan, never from bisection on the whole
        range. Candidates are taken by increasing radius, the first solved wins.
        """
        target = check_positive("length", length)
        rtol = check_positive("rtol", rtol)
        p0 = as_pose2d(start, "start")
        p1 = as_pose2d(goal, "goal")
        lo, hi = limits.r_min, limits.radius_max
        radii = geomspace(lo, hi, self.grid_points) if hi > lo else np.array([lo, lo])
        best: tuple[float, str] | None = None
        for word in self.words:
            budget = [self.refine_budget]
            for ra, rb, fa, fb in self._candidates(word, p0, p1, radii, target,
                                                   limits.sigma_max, 0, budget):
                if best is not None and ra >= best[0]:
                    break
                r = self._solve(p0, p1, word, ra, rb, fa, fb, target, limits.sigma_max)
                if r is not None:
                    if best is None or r < best[0]:
                        best = (r, word)
                    break
        if best is None:
            raise NoPathError(f"no CC word reaches length {target:.6g} from {tuple(p0)} to "
                              f"{tuple(p1)} with radius in [{lo:.6g}, {hi:.6g}]")
        out = path(p0, p1, best[1], 1.0 / best[0], limits.sigma_max)
        if abs(out.length - target) > rtol * target:
            raise NoPathError(f"length tuning reached {out.length:.12g}, not {target:.12g} "
                              f"within rtol {rtol:g}")
        return out

    refine_points = 17     # radii per re-scanned interval
    refine_depth = 3       # re-scans nested at most this deep (16^3 finer)
    # re-scans per word in all: rounding noise can make every interval look broken
    # (coincident poses far from the origin: deflections jitter across 0 / 2 pi), and
    # depth alone would then allow grid_points * 16^3 scans
    refine_budget = 64

    def _candidates(self, word, p0, p1, radii, target, sigma, depth, budget):
        """Continuous intervals (ra, rb, f(ra), f(rb)) of ``radii`` where
        f = L - target changes sign, in increasing radius; ``budget`` ([int]) bounds
        the re-scans of broken intervals."""
        n = radii.size
        w = _word_arrays(word, np.broadcast_to(p0.as_array(), (n, 3)),
                         np.broadcast_to(p1.as_array(), (n, 3)), 1.0 / radii,
                         np.full(n, sigma))
        ok, f = w["ok"], w["length"] - target
        cont = ok[:-1] & ok[1:]
        for turn in ("delta1", "delta2", "delta3"):   # delta3: CCC words
            if turn in w:
                cont &= np.abs(np.diff(w[turn])) < math.pi
        for i in range(n - 1):
            if cont[i]:
                if f[i] * f[i + 1] <= 0.0:
                    yield float(radii[i]), float(radii[i + 1]), float(f[i]), float(f[i + 1])
            elif depth < self.refine_depth and (ok[i] or ok[i + 1]) and budget[0] > 0:
                budget[0] -= 1
                sub = geomspace(radii[i], radii[i + 1], self.refine_points)
                yield from self._candidates(word, p0, p1, sub, target, sigma, depth + 1,
                                            budget)

    @staticmethod
    def _solve(p0, p1, word, ra, rb, fa, fb, target, sigma) -> float | None:
        """Root of L(r) - target in [ra, rb], or None if the word breaks inside."""
        if fa == 0.0:
            return float(ra)
        if fb == 0.0:
            return float(rb)
        a0, a1 = p0.as_array()[None, :], p1.as_array()[None, :]
        s = np.array([sigma])

        def g(r: float) -> float:
            v = float(_word_arrays(word, a0, a1, np.array([1.0 / r]), s)["length"][0])
            if not math.isfinite(v):
                raise NoPathError("word ceased to exist inside the bracket")
            return v - target

        try:
            return float(brentq(g, ra, rb, xtol=1e-15 * rb, rtol=4 * np.finfo(float).eps,
                                maxiter=200))
        except (NoPathError, RuntimeError):
            return None


FAMILY = ClothoidFamily()

__all__ = ["WORDS", "CCC_WORDS", "ALL_WORDS", "D1_ZERO", "ClothoidSegment", "CCCircle",
           "cc_circle", "ClothoidPath", "ClothoidViaPath", "path", "shortest", "lengths",
           "shortest_lengths", "ClothoidFamily", "FAMILY"]
