"""Compiled per-step kernels of the simulator: the event window, the observation
rows, and the writing of a new path's rows into the world's tables.

Under a policy that replans often (an untrained one replans on about half of its
agent-steps) the world's window of precomputed events is one or two steps long,
and the NumPy versions of these computations spent their time in the per-call
overhead of some 60 small array operations. These loops do the same arithmetic
once per element, compiled by numba (cached on disk after the first run).
Layouts are those of :class:`unison.envs.world.Window` and
:mod:`unison.envs.observations`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def window_kernel(pose, clearance, k0, k1, dim, arrival_step, rsum, radii, sensor_radii):
    """Events of steps ``k0 .. k1 - 1`` from the world's tables ``pose`` (H, N, pd)
    and ``clearance`` (H, N, M), in new arrays; see :class:`Window` for the outputs."""
    T, n, m = k1 - k0, pose.shape[1], clearance.shape[2]
    out = (np.empty((T, n), dtype=np.bool_), np.empty((T, n, n)),
           np.empty((T, n), dtype=np.bool_), np.empty(T, dtype=np.int64), np.empty(T),
           np.empty((T, n), dtype=np.bool_), np.empty((T, m), dtype=np.bool_),
           np.empty((T, n), dtype=np.bool_), np.empty(T, dtype=np.bool_),
           np.empty(T, dtype=np.bool_))
    window_rows(pose, clearance, k0, k1, dim, arrival_step, rsum, radii, sensor_radii,
                out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7], out[8],
                out[9])
    return out


@njit(cache=True)
def window_rows(pose, clearance, k0, k1, dim, arrival_step, rsum, radii, sensor_radii,
                active, dist, lost_any, pairs, mind, intr, sensed, arrived, events,
                arrivals):
    """:func:`window_kernel` into given arrays (rows ``0 .. k1 - k0 - 1`` are written,
    later rows left alone): the env's step windows reuse the world's buffers, since
    making and returning nine arrays costs more than the loop for a row or two."""
    n = pose.shape[1]
    m = clearance.shape[2]
    for r in range(k1 - k0):
        k = k0 + r
        pairs[r] = 0
        mind[r] = np.inf
        events[r] = False
        arrivals[r] = False
        for q in range(m):
            sensed[r, q] = False
        for i in range(n):
            active[r, i] = arrival_step[i] >= k
            arrived[r, i] = active[r, i] and arrival_step[i] <= k
            arrivals[r] = arrivals[r] or arrived[r, i]
            lost_any[r, i] = False
            intr[r, i] = False
            dist[r, i, i] = np.inf
        for i in range(n):
            for j in range(i + 1, n):
                acc = 0.0
                for c in range(dim):
                    e = pose[k, i, c] - pose[k, j, c]
                    acc += e * e
                d = math.sqrt(acc)
                dist[r, i, j] = d
                dist[r, j, i] = d
                if active[r, i] or active[r, j]:
                    if d < mind[r]:
                        mind[r] = d
                    if d < rsum[i, j]:
                        pairs[r] += 1
                        lost_any[r, i] = lost_any[r, i] or active[r, i]
                        lost_any[r, j] = lost_any[r, j] or active[r, j]
        for i in range(n):
            if not active[r, i]:
                continue
            for q in range(m):
                cl = clearance[k, i, q]
                if cl < radii[i]:
                    intr[r, i] = True
                if cl <= sensor_radii[i]:
                    sensed[r, q] = True
            events[r] = events[r] or lost_any[r, i] or intr[r, i]


@njit(cache=True)
def _nearest(values, limit, count, order):
    """Write into ``order`` the indices of the ``count`` smallest finite ``values``
    that are <= ``limit`` (ties: lower index first, as a stable sort); return how
    many. One pass that keeps them sorted by insertion (it replaced ``count``
    passes, each searching the values for the next smallest)."""
    if count <= 0:
        return 0
    taken = 0
    for q in range(values.shape[0]):
        v = values[q]
        if not (v <= limit and v < np.inf):
            continue
        if taken == count:
            if not v < values[order[count - 1]]:
                continue
            p = count - 1  # the largest kept one drops out
        else:
            p = taken
            taken += 1
        while p > 0 and values[order[p - 1]] > v:
            order[p] = order[p - 1]
            p -= 1
        order[p] = q
    return taken


@njit(cache=True)
def observe_kernel(pose, remaining, kappa, k0, k1, dt, dist, clearance, visible,
                   arrival_time, targets, tcos, tsin, ws, l_ref, t_ref, r_min, sr, k_slots,
                   m_slots, t_centre, t_half, low, high, path, path_low, path_high):
    """Observation rows (T, N, size + P) float32 of steps ``k0 .. k1 - 1`` (T = k1 -
    k0), from the world's tables (row ``k`` is step ``k``) and ``dist`` (row ``r`` is
    step ``k0 + r``); the layout of :mod:`unison.envs.observations` (its module
    docstring documents every column). ``path`` (T, N, P) is the path block
    (:func:`predict_rows`; P = 0 without one), clipped here to ``path_low ..
    path_high`` in float64 and then rounded to float32, as the NumPy clip and
    ``astype`` it replaced did."""
    T, n = k1 - k0, pose.shape[1]
    d = 2 if pose.shape[2] == 3 else 3
    size = low.shape[0]
    P = path.shape[2]
    own = 8 if d == 2 else 10
    ns = 1 + d + 2 + 1
    ts = 2 + 2 * d
    base = own + k_slots * ns
    out = np.zeros((T, n, size + P), dtype=np.float32)
    row = np.zeros(size)
    kk = min(k_slots, n - 1)
    mm = min(m_slots, clearance.shape[2])
    nb = np.empty(max(kk, 1), dtype=np.int64)
    tb = np.empty(max(mm, 1), dtype=np.int64)
    cl = np.empty(clearance.shape[2])
    any_visible = False
    for q in range(visible.shape[0]):
        any_visible = any_visible or visible[q]
    for r in range(T):
        k = k0 + r
        for i in range(n):
            row[:] = 0.0
            rx = pose[k, i, 0] - targets[i, 0]
            ry = pose[k, i, 1] - targets[i, 1]
            h = pose[k, i, d]
            dh = h - targets[i, d]
            eta = (arrival_time[i] - t_ref) / t_ref
            c = 0
            row[c] = (tcos[i] * rx + tsin[i] * ry) / ws
            row[c + 1] = (-tsin[i] * rx + tcos[i] * ry) / ws
            c += 2
            if d == 3:
                row[c] = (pose[k, i, 2] - targets[i, 2]) / ws
                c += 1
            row[c] = math.cos(dh)
            row[c + 1] = math.sin(dh)
            c += 2
            if d == 3:
                row[c] = math.sin(pose[k, i, 4])
                c += 1
            row[c] = remaining[k, i] / l_ref
            row[c + 1] = eta
            row[c + 2] = kappa[k, i] * r_min[i]
            row[c + 3] = k * dt / t_ref
            ch, sh = math.cos(h), math.sin(h)
            if kk > 0:
                got = _nearest(dist[r, i], sr[i], kk, nb)
                for slot in range(got):
                    j = nb[slot]
                    o = own + slot * ns
                    px = pose[k, j, 0] - pose[k, i, 0]
                    py = pose[k, j, 1] - pose[k, i, 1]
                    row[o] = 1.0
                    row[o + 1] = (ch * px + sh * py) / sr[i]
                    row[o + 2] = (-sh * px + ch * py) / sr[i]
                    o += 3
                    if d == 3:
                        row[o] = (pose[k, j, 2] - pose[k, i, 2]) / sr[i]
                        o += 1
                    dhj = pose[k, j, d] - h
                    row[o] = math.cos(dhj)
                    row[o + 1] = math.sin(dhj)
                    row[o + 2] = (arrival_time[j] - t_ref) / t_ref
            if mm > 0 and any_visible:
                for q in range(cl.shape[0]):
                    cl[q] = clearance[k, i, q] if visible[q] else np.inf
                got = _nearest(cl, sr[i], mm, tb)
                for slot in range(got):
                    q = tb[slot]
                    o = base + slot * ts
                    cx = t_centre[q, 0] - pose[k, i, 0]
                    cy = t_centre[q, 1] - pose[k, i, 1]
                    row[o] = 1.0
                    row[o + 1] = cl[q] / sr[i]
                    row[o + 2] = (ch * cx + sh * cy) / sr[i]
                    row[o + 3] = (-sh * cx + ch * cy) / sr[i]
                    o += 4
                    if d == 3:
                        row[o] = (t_centre[q, 2] - pose[k, i, 2]) / sr[i]
                        o += 1
                    for e in range(d):
                        row[o + e] = t_half[q, e] / sr[i]
            for c in range(size):
                v = row[c]
                if v < low[c]:
                    v = low[c]
                elif v > high[c]:
                    v = high[c]
                out[r, i, c] = v
            for c in range(P):
                # np.minimum(np.maximum(x, lo), hi): NaN stays NaN
                v = path[r, i, c]
                if v < path_low[c]:
                    v = path_low[c]
                if v > path_high[c]:
                    v = path_high[c]
                out[r, i, size + c] = v
    return out


@njit(cache=True)
def predict_rows(pose, clearance, k0, k1, look, dim, arrival_step, radii, rsum, visible, sr,
                 k_slots, m_slots):
    """What the planner decides from, at each step ``k = k0 .. k1 - 1`` (row ``t`` is
    step ``k0 + t``) with every path kept, for every UAV: the clearance of its
    remaining path from each visible threat and its predicted separation from each
    other UAV along their remaining paths, rows ``k + 1 .. min(k + look, arrival,
    horizon)`` (the look-ahead) for separation, ``k .. arrival`` for threats (the
    tables must be filled that far). Returns ``(block, conflict, sepm)``: ``block``
    (T, N, 6 + k_slots + m_slots) the path block of :mod:`unison.envs.observations`
    from column 3 on (columns 0-2, the event flags, are 0), ``conflict`` (T, N) a loss
    of separation predicted for the flying UAV i, ``sepm`` (T, N, N) the smallest
    ``distance - (R_i + R_j)`` over the look-ahead rows in which i flies (inf when
    none). Rows of UAVs not flying are 0 (``sepm`` inf).

    The look-ahead windows of consecutive steps overlap in all but one row, so the
    minima over them are sliding-window minima (van Herk / Gil-Werman: blocks of
    ``look`` rows from ``k0 + 1``, a suffix minimum inside each block and a prefix
    minimum inside the next; a window either spans ``look`` rows or ends at the
    UAV's last row, so it is one suffix or a suffix and a prefix), and the first
    predicted loss is a next-row lookup: a window of T steps costs about ``T +
    look`` rows per pair instead of ``T * look`` (this replaces ``path_kernel``,
    which searched each step's window afresh). A minimum does not depend on the
    order it is taken in: the values are those of the search, bit for bit."""
    T = k1 - k0
    n, m = pose.shape[1], clearance.shape[2]
    h = pose.shape[0] - 1
    L = max(look, 1)
    P = 6 + k_slots + m_slots
    kk = min(k_slots, n - 1)
    mm = min(m_slots, m)
    block = np.zeros((T, n, P))
    conflict = np.zeros((T, n), dtype=np.bool_)
    sepm = np.full((T, n, n), np.inf)
    big = 1e300
    s0 = k0 + 1
    # UAV a's look-ahead rows over the window's steps: s0 .. last[a]
    last = np.empty(n, dtype=np.int64)
    top = k0
    for a in range(n):
        last[a] = min(k1 - 1 + L, arrival_step[a], h)
        top = max(top, last[a])
    nr = max(top - s0 + 1, 0)
    # the positions of rows s0 .. top, UAV-major, so that a pair's distances over
    # its rows are one contiguous (vectorized) loop
    pos = np.empty((n, dim, nr))
    for x in range(nr):
        for a in range(n):
            for c in range(dim):
                pos[a, c, x] = pose[s0 + x, a, c]
    g = np.empty(nr + 1)
    suf = np.empty(nr + 1)
    pre = np.empty(nr + 1)
    lost = np.zeros((nr + 1, n), dtype=np.bool_)  # row s0 + x: a loss involving a
    for i in range(n):
        for j in range(i + 1, n):
            nij = max(last[i], last[j]) - s0 + 1
            if nij <= 0:
                continue
            # each pair's distance once per row (the same squares, summed alike, as
            # from either side), booked for whichever of the two flies in it
            rs = rsum[i, j]
            if dim == 2:
                for x in range(nij):
                    e0 = pos[i, 0, x] - pos[j, 0, x]
                    e1 = pos[i, 1, x] - pos[j, 1, x]
                    g[x] = math.sqrt(e0 * e0 + e1 * e1) - rs
            else:
                for x in range(nij):
                    e0 = pos[i, 0, x] - pos[j, 0, x]
                    e1 = pos[i, 1, x] - pos[j, 1, x]
                    e2 = pos[i, 2, x] - pos[j, 2, x]
                    g[x] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) - rs
            li, lj = last[i] - s0, last[j] - s0
            for x in range(nij):
                if g[x] < 0.0:
                    if x <= li:
                        lost[x, i] = True
                    if x <= lj:
                        lost[x, j] = True
            # prefix minima inside blocks 1, 2, ... (offsets from s0 L, 2L, ...): a
            # window's end is never in block 0 unless it starts in it too
            for b0 in range(L, nij, L):
                v = np.inf
                for x in range(b0, min(b0 + L, nij)):
                    if g[x] < v:
                        v = g[x]
                    pre[x] = v
            done = -1  # the cut of the suffix minima in suf, when shared by the two sides
            for a, b in ((i, j), (j, i)):
                la = last[a] - s0
                if la < 0:
                    continue
                # suffix minima inside the blocks the windows start in, cut at row la
                top_lo = min(k1 - s0, la)  # the last window start
                end = min(la, (top_lo // L + 1) * L - 1)
                if end != done:
                    be = end
                    for b0 in range((top_lo // L) * L, -1, -L):
                        v = np.inf
                        for x in range(be, b0 - 1, -1):
                            if g[x] < v:
                                v = g[x]
                            suf[x] = v
                        be = b0 - 1
                    done = end
                bend = L - 1  # the last row of the block of the window's start
                for t in range(T):
                    k = k0 + t
                    if arrival_step[a] <= k:
                        break
                    lo = k + 1 - s0  # = t
                    if lo > bend:
                        bend += L
                    hi = min(k + L, arrival_step[a], h) - s0
                    if lo > hi:
                        continue
                    v = suf[lo]
                    if hi > bend and pre[hi] < v:
                        v = pre[hi]
                    sepm[t, a, b] = v
    nxt = np.empty(nr + 2, dtype=np.int64)
    thr = np.empty(m)
    cs = np.empty((h + 2, m))
    nb = np.empty(max(kk, 1), dtype=np.int64)
    tb = np.empty(max(mm, 1), dtype=np.int64)
    cl = np.empty(m)
    # the distances at each step, for the neighbour slots (those of window_rows: the
    # same squares, summed alike, inf on the diagonal)
    dd = np.empty((T if kk > 0 else 0, n, n))
    for t in range(dd.shape[0]):
        k = k0 + t
        for i in range(n):
            dd[t, i, i] = np.inf
            for j in range(i + 1, n):
                acc = 0.0
                for c in range(dim):
                    e = pose[k, i, c] - pose[k, j, c]
                    acc += e * e
                dd[t, i, j] = dd[t, j, i] = math.sqrt(acc)
    for i in range(n):
        if arrival_step[i] <= k0:
            continue
        # the first predicted loss at or after each row, and the smallest clearance
        # of each visible threat from each row to the arrival
        li = last[i] - s0  # >= -1: a flying UAV's last row is at least k0
        nxt[li + 1] = -1
        for x in range(li, -1, -1):
            nxt[x] = s0 + x if lost[x, i] else nxt[x + 1]
        end = min(arrival_step[i], h)
        for q in range(m):
            if not visible[q]:
                continue
            v = np.inf
            for r in range(end, k0 - 1, -1):
                x = clearance[r, i, q]
                if x < v:
                    v = x
                cs[r, q] = v
        for t in range(T):
            k = k0 + t
            if arrival_step[i] <= k:
                break
            k_h = min(k + L, h)
            lo = k + 1
            hi = min(k_h, arrival_step[i])
            first = -1
            if lo <= hi:
                f = nxt[lo - s0]
                if f >= 0 and f <= hi:
                    first = f
            conflict[t, i] = first >= 0
            tmin = np.inf
            for q in range(m):
                thr[q] = np.inf
                if visible[q]:
                    thr[q] = cs[k, q] - radii[i]
                    if thr[q] < tmin:
                        tmin = thr[q]
            smin = np.inf
            for j in range(n):
                if sepm[t, i, j] < smin:
                    smin = sepm[t, i, j]
            block[t, i, 3] = min(max(tmin / sr[i], -big), big)
            block[t, i, 4] = min(max(smin / sr[i], -big), big)
            block[t, i, 5] = 1.0 if first < 0 else (first - k) / max(k_h - k, 1)
            # neighbour and threat slots in the order of the observation's own slots
            # (observe_kernel: nearest first within the sensor radius, the same distances)
            if kk > 0:
                got = _nearest(dd[t, i], sr[i], kk, nb)
                for slot in range(got):
                    block[t, i, 6 + slot] = min(max(sepm[t, i, nb[slot]] / sr[i], -big), big)
            if mm > 0:
                for q in range(m):
                    cl[q] = clearance[k, i, q] if visible[q] else np.inf
                got = _nearest(cl, sr[i], mm, tb)
                for slot in range(got):
                    block[t, i, 6 + k_slots + slot] = min(max(thr[tb[slot]] / sr[i], -big),
                                                          big)
    return block, conflict, sepm
