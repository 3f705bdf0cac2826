"""Compiled evaluation of planar arc-and-line chains (Dubins paths and the paths
through waypoints made of them).

A chain is a table with one row per leaf, ``(x0, y0, heading0, radius, turn,
length)`` (``radius = 0`` for a line), and the cumulative arc lengths at which the
leaves start. Evaluating it in one compiled loop replaces a handful of small
NumPy operations per leaf, the cost that dominated when the env samples a new
path at every step point. The formulas are those of
:class:`~unison.planners.dubins.Line2D` and :class:`~unison.planners.dubins.Arc2D`
(an arc in chord form, exact to rounding for tiny angles).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def leaf_local(cum, table, col, sq):
    """``(leaf, local arc length)`` of arc length ``sq`` in a chain whose leaves start
    at ``cum`` and have their lengths in column ``col`` of ``table``: the last leaf
    whose start is <= sq, as ``searchsorted(cum, s, "right") - 1`` clipped to the
    leaves (the rule of :class:`~unison.planners.base.PiecewisePath`), and ``sq``
    from that start, clipped to the leaf."""
    n_leaf = table.shape[0]
    i = 0
    while i + 1 < n_leaf and cum[i + 1] <= sq:
        i += 1
    return i, min(max(sq - cum[i], 0.0), table[i, col])


@njit(cache=True)
def sample_chain(table, cum, s):
    """Poses (n, 3) and signed curvatures (n,) of the chain at clipped arc lengths ``s``.

    Arc length ``s`` belongs to its :func:`leaf_local`.
    """
    n = s.shape[0]
    pose = np.empty((n, 3))
    kappa = np.empty(n)
    for q in range(n):
        i, u = leaf_local(cum, table, 5, s[q])
        x0, y0, h0, r, turn = table[i, 0], table[i, 1], table[i, 2], table[i, 3], table[i, 4]
        if r == 0.0:
            pose[q, 0] = x0 + u * math.cos(h0)
            pose[q, 1] = y0 + u * math.sin(h0)
            pose[q, 2] = h0
            kappa[q] = 0.0
        else:
            a = u / r
            mid = h0 + turn * 0.5 * a
            chord = 2.0 * r * math.sin(0.5 * a)
            pose[q, 0] = x0 + chord * math.cos(mid)
            pose[q, 1] = y0 + chord * math.sin(mid)
            pose[q, 2] = h0 + turn * a
            kappa[q] = turn / r
    return pose, kappa


@njit(cache=True)
def split_sorted(s, cum, lengths):
    """For queries ``s`` sorted ascending, ``(bounds, local)``: leaf ``i`` of a
    piecewise path (leaves starting at ``cum``, of ``lengths``) owns ``s[bounds[i]:
    bounds[i + 1]]`` (a query on a boundary belongs to the next leaf, as
    ``searchsorted(s, cum[1:-1], "left")`` cuts), and ``local`` holds each query's
    arc length on its leaf, ``min(max(s - cum[i], 0), lengths[i])``. ``bounds[0]``
    is -1 when ``s`` is not sorted (or holds NaN): the caller then groups by mask.
    One call replaces the sortedness test, the search and the per-leaf clipping,
    some ten small NumPy operations per sampled path."""
    n, n_leaf = s.shape[0], lengths.shape[0]
    bounds = np.zeros(n_leaf + 1, dtype=np.int64)
    local = np.empty(n)
    for q in range(1, n):
        if not s[q] >= s[q - 1]:
            bounds[0] = -1
            return bounds, local
    i = 0
    for q in range(n):
        while i + 1 < n_leaf and not s[q] < cum[i + 1]:
            i += 1
            bounds[i] = q
        x = s[q] - cum[i]
        if x < 0.0:
            x = 0.0
        if x > lengths[i]:
            x = lengths[i]
        local[q] = x
    while i + 1 < n_leaf:
        i += 1
        bounds[i] = n
    bounds[n_leaf] = n
    return bounds, local


# Scalar helpers that repeat Python's own arithmetic bit for bit, so that compiled
# constructions give the floats of the Python ones they replace (tested there).


@njit(cache=True)
def dl_mul(a, b):
    """``a b = hi + lo`` exactly, as CPython 3.11's ``dl_mul`` forms it (Dekker's
    splitting and product, no fused multiply-add): :func:`hypot_nb`'s squares."""
    t = a * 134217729.0
    ah = t - (t - a)
    al = a - ah
    t = b * 134217729.0
    bh = t - (t - b)
    bl = b - bh
    hi = ah * bh
    q = ah * bl + al * bh
    z = hi + q
    return z, hi - z + q + al * bl


@njit(cache=True)
def hypot_nb(a, b):
    """``math.hypot`` as CPython computes it (a compensated, nearly correctly rounded
    sum of scaled squares), which libm's hypot differs from in the last bit."""
    a, b = abs(a), abs(b)
    mx = b if b > a else a
    if math.isinf(mx):
        return mx
    if math.isnan(a) or math.isnan(b):
        return math.nan
    if mx == 0.0:
        return mx
    post = 1.0
    e = math.frexp(mx)[1]
    if e < -1023:    # subnormal: scale to normal first, as CPython does
        dmin = 2.2250738585072014e-308
        a, b, mx, post = a / dmin, b / dmin, mx / dmin, dmin
        e = math.frexp(mx)[1]
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (a, b):
        v *= scale
        hi, lo = dl_mul(v, v)
        sm = csum + hi
        frac2 += (csum - sm) + hi
        csum = sm
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = dl_mul(-h, h)
    sm = csum + hi
    frac2 += (csum - sm) + hi
    csum = sm
    frac1 += lo
    h += (csum - 1.0 + (frac1 + frac2)) / (2.0 * h)
    return post * (h / scale)


@njit(cache=True)
def mod2pi_nb(a):
    """:func:`~unison.planners.base.mod2pi` (snap 1e-12)."""
    two_pi = 2.0 * math.pi
    r = np.fmod(a, two_pi)
    if r < 0.0:
        r += two_pi
    if r < 1e-12 or two_pi - r < 1e-12:
        return 0.0
    return r


# --------------------------------------------------------------------------- step rows
#
# A simulator stepping a path at constant speed samples it at ``s_j = ds j`` and
# writes the samples into its (step, vehicle) tables; paths whose sampler is
# compiled do both in one call (``Path._fill_rows``).


@njit(cache=True)
def step_points(j0, j1, ds, length, ends):
    """Arc lengths ``min(ds j, length)`` for ``j = j0 .. j1 - 1``, then ``length`` if
    ``ends`` (the end pose, sampled in the same call)."""
    m = max(j1 - j0, 0)
    s = np.empty(m + (1 if ends else 0))
    for q in range(m):
        s[q] = min(ds * (j0 + q), length)
    if ends:
        s[m] = length
    return s


@njit(cache=True)
def write_rows(pose, kappa, remaining, i, lo, top, hi, length, s, poses, kap):
    """Rows ``lo .. top - 1`` of UAV ``i`` from the samples at ``s``; rows ``top .. hi - 1``
    (past the arrival row) hold the last sample, the end pose, at rest."""
    for q in range(top - lo):
        for c in range(pose.shape[2]):
            pose[lo + q, i, c] = poses[q, c]
        kappa[lo + q, i] = kap[q]
        remaining[lo + q, i] = length - s[q]
    last = poses.shape[0] - 1
    for r in range(max(top, lo), hi):
        for c in range(pose.shape[2]):
            pose[r, i, c] = poses[last, c]
        kappa[r, i] = 0.0
        remaining[r, i] = 0.0


@njit(cache=True)
def fill_chain_rows(table, cum, pose, kappa, remaining, i, lo, top, hi, j0, ds, length):
    """:func:`step_points`, the chain sampler and :func:`write_rows` in one call, for a
    path that is a planar chain of lines and arcs (the common Dubins case)."""
    s = step_points(j0, j0 + (top - lo), ds, length, top < hi)
    poses, kap = sample_chain(table, cum, s)
    write_rows(pose, kappa, remaining, i, lo, top, hi, length, s, poses, kap)
