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
    """Write into ``order`` the indices of the ``count`` smallest ``values`` that are
    <= ``limit`` (ties: lower index first, as a stable sort); return how many."""
    taken = 0
    nv = values.shape[0]
    for slot in range(count):
        best = -1
        bv = np.inf
        for q in range(nv):
            v = values[q]
            if v <= limit and v < bv:
                used = False
                for p in range(taken):
                    if order[p] == q:
                        used = True
                        break
                if not used:
                    best, bv = q, v
        if best < 0:
            break
        order[slot] = best
        taken += 1
    return taken


@njit(cache=True)
def observe_kernel(pose, remaining, kappa, k0, k1, dt, dist, clearance, visible,
                   arrival_time, targets, tcos, tsin, ws, l_ref, t_ref, r_min, sr, k_slots,
                   m_slots, t_centre, t_half, low, high):
    """Observation rows (T, N, size) float32 of steps ``k0 .. k1 - 1`` (T = k1 - k0),
    from the world's tables (row ``k`` is step ``k``) and ``dist`` (row ``r`` is step
    ``k0 + r``); the layout of :mod:`unison.envs.observations` (its module docstring
    documents every column)."""
    T, n = k1 - k0, pose.shape[1]
    d = 2 if pose.shape[2] == 3 else 3
    size = low.shape[0]
    own = 8 if d == 2 else 10
    ns = 1 + d + 2 + 1
    ts = 2 + 2 * d
    base = own + k_slots * ns
    out = np.zeros((T, n, size), dtype=np.float32)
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
    return out


@njit(cache=True)
def path_kernel(pose, clearance, k, k_h, dim, arrival_step, radii, rsum, visible, sr,
                k_slots, m_slots, out, conflict, sepm):
    """What the planner decides from, at step ``k``, for every UAV: the clearance of
    its remaining path from each visible threat and its predicted separation from
    each other UAV along their remaining paths, rows ``k + 1 .. k_h`` (the
    look-ahead) for separation, ``k .. arrival`` for threats (the tables must be
    filled that far). Writes into ``out`` (N, P) the path block of
    :mod:`unison.envs.observations` from column 3 on (columns 0-2 are the event
    flags, left alone), ``conflict`` (N,) a loss of separation predicted for the
    flying UAV i, and ``sepm`` (N, N) the smallest ``distance - (R_i + R_j)`` over
    the look-ahead rows in which i flies (inf when none)."""
    n, m = pose.shape[1], clearance.shape[2]
    h = pose.shape[0] - 1
    kk = min(k_slots, n - 1)
    mm = min(m_slots, m)
    nb = np.empty(max(kk, 1), dtype=np.int64)
    tb = np.empty(max(mm, 1), dtype=np.int64)
    dk = np.empty(n)
    cl = np.empty(m)
    thr = np.empty(m)
    big = 1e300
    last = np.empty(n, dtype=np.int64)   # UAV i's look-ahead rows: k + 1 .. last[i]
    first = np.full(n, -1, dtype=np.int64)
    top = k
    for i in range(n):
        conflict[i] = False
        for j in range(n):
            sepm[i, j] = np.inf
        for c in range(3, out.shape[1]):
            out[i, c] = 0.0
        last[i] = min(k_h, arrival_step[i], h) if arrival_step[i] > k else k
        top = max(top, last[i])
    # each pair's distance once per row, booked for whichever of the two flies in it:
    # the same value as from either side (the same squares, summed alike)
    for r in range(k + 1, top + 1):
        for i in range(n):
            for j in range(i + 1, n):
                if r > last[i] and r > last[j]:
                    continue
                acc = 0.0
                for c in range(dim):
                    e = pose[r, i, c] - pose[r, j, c]
                    acc += e * e
                g = math.sqrt(acc) - rsum[i, j]
                for a, b in ((i, j), (j, i)):
                    if r <= last[a]:
                        if g < sepm[a, b]:
                            sepm[a, b] = g
                        if g < 0.0 and first[a] < 0:
                            first[a] = r
    for i in range(n):
        if arrival_step[i] <= k:
            continue
        conflict[i] = first[i] >= 0
        end = min(arrival_step[i], h)
        tmin = np.inf
        for q in range(m):
            thr[q] = np.inf
            if not visible[q]:
                continue
            v = np.inf
            for r in range(k, end + 1):
                x = clearance[r, i, q]
                if x < v:
                    v = x
            thr[q] = v - radii[i]
            if thr[q] < tmin:
                tmin = thr[q]
        smin = np.inf
        for j in range(n):
            if sepm[i, j] < smin:
                smin = sepm[i, j]
        out[i, 3] = min(max(tmin / sr[i], -big), big)
        out[i, 4] = min(max(smin / sr[i], -big), big)
        out[i, 5] = 1.0 if first[i] < 0 else (first[i] - k) / max(k_h - k, 1)
        # neighbour and threat slots in the order of the observation's own slots
        # (observe_kernel: nearest first within the sensor radius, the same distances)
        if kk > 0:
            for j in range(n):
                if j == i:
                    dk[j] = np.inf
                    continue
                a, b = min(i, j), max(i, j)
                acc = 0.0
                for c in range(dim):
                    e = pose[k, a, c] - pose[k, b, c]
                    acc += e * e
                dk[j] = math.sqrt(acc)
            got = _nearest(dk, sr[i], kk, nb)
            for slot in range(got):
                out[i, 6 + slot] = min(max(sepm[i, nb[slot]] / sr[i], -big), big)
        if mm > 0:
            for q in range(m):
                cl[q] = clearance[k, i, q] if visible[q] else np.inf
            got = _nearest(cl, sr[i], mm, tb)
            for slot in range(got):
                out[i, 6 + k_slots + slot] = min(max(thr[tb[slot]] / sr[i], -big), big)
