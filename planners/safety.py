"""Safety of a set of paths (thesis ch. 4.2 and 5.1): separation and threat clearance.

The verdict for a pair of UAVs k, l with safety radii R_k, R_l (DESIGN.md, "Safety"):

1. geometric minimum distance between the two paths >= R_k + R_l (thesis
   eq. 4.2.1): safe, nothing more to test;
2. otherwise the exact test for a common departure at one speed: the separation
   at equal arc length (equal time) ``|r_k(s) - r_l(s)| >= R_k + R_l`` for every
   ``s``. A UAV whose path is shorter has arrived and stays at its end point.

The thesis's "non-intersection at equal length" (eq. 4.2.5, ``|s_k - s_l|`` at
each crossing) is reported in :class:`PairReport` but does not decide: it only
looks at the crossings, and two UAVs can meet away from a crossing.

A threat is met when the safety circle/sphere swept along the path enters it
(thesis eq. 5.1.1): ``threat.distance(r(s)) - R < 0`` for some ``s``.

Numerics. Paths are sampled on a grid of step ``h`` small against the radii.
Each sampled quantity is Lipschitz in ``s`` (a separation with constant 2, a
distance to a threat with constant 1), so the samples give a lower bound on
every interval; only minima whose bound falls below the threshold are refined
(bounded trust-region Newton iterations on the squared equal-time separation
and on the squared geometric distance, with exact gradients from the path
tangents; golden section on the threat distance and on long stretches of
constant separation), to ~1e-9 on smooth pieces. Minima above the threshold
may be reported as sampled values, within one grid step of the truth.

:func:`check` samples all paths once on a common time grid into an (N, M, dim)
array, takes the pairs whose per-time-window bounding boxes, inflated by the
radii, overlap in some window from a KD-tree over all (path, window) boxes
(:func:`overlapping_boxes`, not all N^2 pairs; the other pairs are safe and get
no record), bounds their separations from the grid in numpy batches, and
refines all of them in one batch, with one path evaluation per path and step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from .base import Path, check_positive, triu_pairs

_MAX_SAMPLES = 200_001        # hard bound on any grid
_GOLDEN_ITERS = 80            # bracket shrinks by 0.618**80 ~ 2e-17
_NEWTON_ITERS = 60
_MAX_CANDIDATES = 256
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0


# --------------------------------------------------------------------------- validation


def _check_path(name: str, p: Any) -> Path:
    if not isinstance(p, Path):
        raise ValueError(f"{name} must be a Path, got {type(p).__name__}")
    return p


def _check_pair(a: Any, b: Any) -> tuple[Path, Path]:
    a, b = _check_path("path_a", a), _check_path("path_b", b)
    if a.dim != b.dim:
        raise ValueError(f"path_b must have the dimension of path_a ({a.dim}), got {b.dim}")
    return a, b


def _check_step(step: Any) -> float | None:
    return None if step is None else check_positive("step", step)


def _grid(length: float, step: float) -> np.ndarray:
    n = min(max(int(math.ceil(length / step)) + 1, 2), _MAX_SAMPLES)
    return np.linspace(0.0, length, n)


def _default_step(*lengths: float) -> float:
    return max(max(lengths), 1e-9) / 1000.0


# --------------------------------------------------------------------------- kernels


def _tangents(pose: np.ndarray, dim: int) -> np.ndarray:
    if dim == 2:
        return np.stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])], axis=1)
    c = np.cos(pose[:, 4])
    return np.stack([c * np.cos(pose[:, 3]), c * np.sin(pose[:, 3]), np.sin(pose[:, 4])],
                    axis=1)


def _frame(path: Path, s: np.ndarray, eps: float = 1e-5):
    """Position, unit tangent and (central-difference) curvature vector at ``s``."""
    n = s.size
    sp = np.minimum(s + eps, path.length)
    sm = np.maximum(s - eps, 0.0)
    pose = path.pose(np.concatenate([s, sp, sm]))
    t = _tangents(pose, path.dim)
    ds = np.maximum(sp - sm, 1e-300)[:, None]
    return pose[:n, : path.dim], t[:n], (t[n: 2 * n] - t[2 * n:]) / ds


def _golden(f, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectorized golden-section minimization of ``f`` on each bracket [lo, hi]."""
    a, b = lo.astype(float).copy(), hi.astype(float).copy()
    c = b - _INV_PHI * (b - a)
    d = a + _INV_PHI * (b - a)
    fc, fd = f(c), f(d)
    # every bracket shrinks by the same factor: stop at ~1e-10 of the largest |s|
    width = float(np.max(b - a, initial=0.0))
    tol = 1e-10 * (1.0 + float(np.max(np.abs(b), initial=0.0)))
    n_iter = 0 if width <= tol else min(_GOLDEN_ITERS,
                                        math.ceil(math.log(tol / width) / math.log(_INV_PHI)))
    for _ in range(n_iter):
        left = fc < fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        nc = np.where(left, b - _INV_PHI * (b - a), d)
        nd = np.where(left, c, a + _INV_PHI * (b - a))
        # one new evaluation per bracket: the kept interior point is reused
        new = np.where(left, nc, nd)
        fn = f(new)
        fc, fd = np.where(left, fn, fd), np.where(left, fc, fn)
        c, d = nc, nd
    x = np.where(fc < fd, c, d)
    return x, np.minimum(fc, fd)


def _local_minima(v: np.ndarray) -> np.ndarray:
    """Indices of the non-strict local minima of a 1-D sequence (ends included)."""
    if v.size == 1:
        return np.array([0])
    left = np.concatenate([[True], v[1:] <= v[:-1]])
    right = np.concatenate([v[:-1] <= v[1:], [True]])
    return np.flatnonzero(left & right)


def _basins(k: np.ndarray, v: np.ndarray, limit: int = _MAX_CANDIDATES) -> np.ndarray:
    """One candidate per run of nearby indices in ``k`` (sorted): the lowest of ``v``.

    A plateau or a rounding-noise sawtooth makes every sample a local minimum;
    they all belong to one basin, which one refinement settles."""
    if k.size <= 1:
        return k
    cut = np.flatnonzero(np.diff(k) > 2) + 1
    groups = np.split(k, cut)
    reps = np.array([g[np.argmin(v[g])] for g in groups[:4 * limit]])
    if reps.size > limit:
        reps = np.sort(reps[np.argsort(v[reps])[:limit]])
    return reps


def _frames(paths: Sequence[Path], idx: np.ndarray, s: np.ndarray):
    """:func:`_frame` for many (path index, arc length) items: one call per path."""
    dim = paths[0].dim
    P, Tn, K = (np.empty((s.size, dim)) for _ in range(3))
    order = np.argsort(idx, kind="stable")
    bounds = np.flatnonzero(np.diff(idx[order])) + 1
    for grp in np.split(order, bounds):
        if grp.size:
            P[grp], Tn[grp], K[grp] = _frame(paths[int(idx[grp[0]])], s[grp])
    return P, Tn, K


def _newton_closest(a: Path, b: Path, sa: np.ndarray, sb: np.ndarray, radius: float):
    """:func:`_newton_closest_multi` for one pair of paths."""
    z = np.zeros(sa.size, dtype=int)
    return _newton_closest_multi((a, b), z, z + 1, sa, sb, radius)


def _newton_closest_multi(paths: Sequence[Path], ia: np.ndarray, ib: np.ndarray,
                          sa: np.ndarray, sb: np.ndarray, radius: float):
    """Local minima of |r_a(s_a) - r_b(s_b)| from the starts (sa, sb), for
    candidates on the path pairs (paths[ia], paths[ib]), all in one batch.

    Bound-constrained Newton on F = |r_a - r_b|^2 / 2 with the exact gradient
    ((e . t_a), -(e . t_b)), the Hessian from the curvature vectors, a shift that
    keeps it positive definite, and a trust radius (starting at ``radius``) that
    shrinks on any step that does not decrease F; at most ``_NEWTON_ITERS`` steps,
    each one evaluation of each path (the trial point's frame is the next step's).
    """
    lengths = np.array([p.length for p in paths])
    La, Lb = lengths[ia], lengths[ib]
    sa, sb = sa.astype(float).copy(), sb.astype(float).copy()
    r = np.full(sa.size, float(radius))
    pa, ta, ka = _frames(paths, ia, sa)
    pb, tb, kb = _frames(paths, ib, sb)
    F = 0.5 * np.sum((pa - pb) ** 2, axis=1)
    tiny = (1e-13 * (1.0 + La + Lb)) ** 2  # the paths meet: nothing left to gain
    for _ in range(_NEWTON_ITERS):
        act = (r > 1e-13 * (1.0 + La + Lb)) & (F > tiny)
        if not act.any():
            break
        e = pa - pb
        ga, gb = np.sum(e * ta, axis=1), -np.sum(e * tb, axis=1)
        haa = 1.0 + np.sum(e * ka, axis=1)
        hbb = 1.0 - np.sum(e * kb, axis=1)
        hab = -np.sum(ta * tb, axis=1)
        free_a = ~(((sa <= 0.0) & (ga > 0)) | ((sa >= La) & (ga < 0)))
        free_b = ~(((sb <= 0.0) & (gb > 0)) | ((sb >= Lb) & (gb < 0)))
        ga, gb = np.where(free_a, ga, 0.0), np.where(free_b, gb, 0.0)
        hab = np.where(free_a & free_b, hab, 0.0)
        haa, hbb = np.where(free_a, haa, 1.0), np.where(free_b, hbb, 1.0)
        lam_min = 0.5 * (haa + hbb) - np.sqrt(0.25 * (haa - hbb) ** 2 + hab ** 2)
        shift = np.maximum(0.0, 1e-9 - lam_min)
        haa, hbb = haa + shift, hbb + shift
        det = haa * hbb - hab * hab
        da = -(hbb * ga - hab * gb) / det
        db = -(haa * gb - hab * ga) / det
        norm = np.hypot(da, db)
        scale = np.where(norm > r, r / np.maximum(norm, 1e-300), 1.0)
        na = np.clip(sa + scale * da, 0.0, La)
        nb = np.clip(sb + scale * db, 0.0, Lb)
        # predicted decrease of F; ~0 at a minimum, and along a valley of equal
        # distance (parallel pieces) where no step gains anything
        pred = -(ga * (na - sa) + gb * (nb - sb))
        done = pred <= 1e-14 * F + 1e-300
        m = act & ~done
        if not m.any():
            break
        qa, ua, ca = _frames(paths, ia[m], na[m])
        qb, ub, cb = _frames(paths, ib[m], nb[m])
        Fn = np.full(F.size, np.inf)
        Fn[m] = 0.5 * np.sum((qa - qb) ** 2, axis=1)
        ok = m & (Fn < F)
        okm = ok[m]
        for cur, new in ((pa, qa), (ta, ua), (ka, ca), (pb, qb), (tb, ub), (kb, cb)):
            cur[ok] = new[okm]
        # a step that gains almost nothing ends the search: crawling along a flat
        # valley (nearly collinear pieces) would change d by far less than 1e-9
        stall = ok & (F - Fn <= 1e-12 * F)
        sa, sb, F = np.where(ok, na, sa), np.where(ok, nb, sb), np.where(ok, Fn, F)
        # the radius may grow past the first one: a minimum at the far end of a long
        # valley of slowly converging pieces is then reached in a few doublings
        r = np.where(done | stall | ~act, 0.0,
                     np.where(ok, np.minimum(2.0 * r, La + Lb), 0.25 * r))
    return np.sqrt(2.0 * F), sa, sb


class _Samples:
    """Per-path grid samples and KD-trees, computed once and shared by all pairs."""

    def __init__(self, paths: Sequence[Path], step: float, grid=None):
        self.paths, self.step = paths, step
        self._s: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._tree: dict[int, cKDTree] = {}
        self._grid = grid  # (t, v, P) of check(): its samples serve again

    def _from_grid(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        t, v, P = self._grid
        L = self.paths[i].length
        s = v[i] * t
        m = int(np.searchsorted(s, L))  # s[:m] < L; P[i, m] is the end point
        m = min(m, s.size - 1)
        return np.concatenate([s[:m], [L]]), P[i, : m + 1]

    def samples(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        if i not in self._s:
            if self._grid is not None:
                self._s[i] = self._from_grid(i)
            else:
                s = _grid(self.paths[i].length, self.step)
                self._s[i] = (s, self.paths[i].positions(s))
        return self._s[i]

    def tree(self, i: int) -> cKDTree:
        if i not in self._tree:
            self._tree[i] = cKDTree(self.samples(i)[1])
        return self._tree[i]

    def nn_profile(self, i: int, j: int):
        """Samples of path i, and for each its nearest sample of path j and that
        distance."""
        sa, pa = self.samples(i)
        q, k = self.tree(j).query(pa)
        return sa, self.samples(j)[0], q, k


def _nn_profile(a: Path, b: Path, step: float):
    return _Samples((a, b), step).nn_profile(0, 1)


def _approach_starts(profile, step: float, upto: float):
    """Starting points (s_a, s_b) for the closest approaches: one per basin of the
    nearest-sample distance below ``upto``, and the global minimum's basin; and
    one per branch of b where two branches come near one stretch of a.

    Where b passes a twice within a step or two of a's arc length (b doubling
    back across a), the nearest-sample distance has a single basin there, and
    its refinement finds one of the two approaches. The nearest sample of b then
    jumps from one branch to the other between neighbouring samples of a (along
    one branch it moves by about a step), so both sides of such a jump start a
    refinement too (at most ``_MAX_CANDIDATES`` of them, the nearest first)."""
    sa, sb, q, j = profile
    k = _local_minima(q)
    # every point lies within step/2 of a sample on each path
    k = _basins(k[(q[k] <= upto) | (q[k] - step <= q.min())], q)
    low = np.flatnonzero(q <= upto)
    if low.size > 1:
        jump = (np.diff(low) == 1) & (np.abs(np.diff(sb[j[low]])) > 3.0 * step)
        extra = np.unique(np.concatenate([low[:-1][jump], low[1:][jump]]))
        if extra.size > _MAX_CANDIDATES:
            extra = extra[np.argsort(q[extra], kind="stable")[:_MAX_CANDIDATES]]
        k = np.union1d(k, extra)
    return sa[k], sb[j[k]]


def _dedupe(d: np.ndarray, xa: np.ndarray, xb: np.ndarray, tol: float):
    """Merge refined minima that converged to the same point; sorted by s_a."""
    order = np.argsort(xa)
    d, xa, xb = d[order], xa[order], xb[order]
    keep = [0]
    for m in range(1, d.size):  # bounded by _MAX_CANDIDATES
        p = keep[-1]
        if abs(xa[m] - xa[p]) + abs(xb[m] - xb[p]) < tol:
            if d[m] < d[p]:
                keep[-1] = m
        else:
            keep.append(m)
    keep = np.array(keep)
    return d[keep], xa[keep], xb[keep]


def _closest_approaches(a: Path, b: Path, step: float, upto: float, profile=None):
    """Refined local minima of the distance between two paths whose sampled
    value is below ``upto``, and the sampled global minimum's basin: arrays
    (d, s_a, s_b), deduplicated, sorted by s_a."""
    prof = _nn_profile(a, b, step) if profile is None else profile
    sa0, sb0 = _approach_starts(prof, step, upto)
    d, xa, xb = _newton_closest(a, b, sa0, sb0, step)
    return _dedupe(d, xa, xb, 1e-7 * (1.0 + a.length + b.length))


# --------------------------------------------------------------------------- pairwise API


def equal_time_separation(path_a: Path, path_b: Path, s: Any) -> np.ndarray:
    """``|r_a(s) - r_b(s)|`` at equal arc lengths ``s`` (n,): the distance between
    the two UAVs at equal time for one speed and a common departure (thesis
    sec. 4.2.1). A path shorter than ``s`` stays at its end point."""
    a, b = _check_pair(path_a, path_b)
    return np.linalg.norm(a.positions(s) - b.positions(s), axis=1)


def separation_at(paths: Sequence[Path], s: Any) -> np.ndarray:
    """Equal-arc-length separations of every pair: (N, N, len(s)); N^2 len(s)
    memory, meant for small N (use :func:`check` for many UAVs)."""
    ps = _check_paths(paths)
    P = np.stack([p.positions(s) for p in ps])
    return np.linalg.norm(P[:, None] - P[None, :], axis=-1)


def _min_sep(a: Path, b: Path, va: float, vb: float, dt: float) -> tuple[float, float]:
    """Minimum over t of |r_a(va t) - r_b(vb t)| and its time t."""
    T = max(a.length / va, b.length / vb)
    t = _grid(T, dt)
    dt = t[1] - t[0]
    d = np.linalg.norm(a.positions(va * t) - b.positions(vb * t), axis=1)
    # Lipschitz constant va + vb: no dip can hide more than (va + vb) dt below a sample
    k = _local_minima(d)
    k = _basins(k[d[k] - (va + vb) * dt <= d.min()], d)
    lo, hi = t[np.maximum(k - 1, 0)], t[np.minimum(k + 1, t.size - 1)]

    def f(x):
        return np.sum((a.positions(va * x) - b.positions(vb * x)) ** 2, axis=1)

    if k.size <= 8:
        x, dx = _newton_sep(a, b, va, vb, t[k], T, 2.0 * dt)
        fx = dx * dx
    else:  # a long equal-distance stretch: golden section needs no derivatives
        x, fx = _golden(f, lo, hi)
    m = int(np.argmin(fx))
    best, at = math.sqrt(max(fx[m], 0.0)), float(x[m])
    i = int(np.argmin(d))
    if d[i] < best:
        best, at = float(d[i]), float(t[i])
    return best, at


def _newton_sep(a: Path, b: Path, va: float, vb: float, t: np.ndarray, T: float,
                radius: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_newton_sep_multi` for one pair of paths."""
    z = np.zeros(t.size, dtype=int)
    one = np.ones(t.size)
    return _newton_sep_multi((a, b), z, z + 1, va * one, vb * one, t, T * one, radius)


def _newton_sep_multi(paths: Sequence[Path], ia: np.ndarray, ib: np.ndarray,
                      va: np.ndarray, vb: np.ndarray, t: np.ndarray, T: np.ndarray,
                      radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Local minima over time of |r_a(va t) - r_b(vb t)| from the starts ``t``, for
    candidates on the path pairs (paths[ia], paths[ib]), all in one batch.

    Trust-region Newton on F = |e|^2 / 2, e = r_a - r_b: F' = e . w with the
    relative velocity w = va t_a - vb t_b (a parked UAV has none), F'' = |w|^2 +
    e . (va^2 k_a - vb^2 k_b) with the curvature vectors k; a step that does not
    decrease F shrinks the trust radius (first ``radius``). Bounded iterations,
    each one evaluation of each path.
    """
    lengths = np.array([p.length for p in paths])
    x = t.astype(float).copy()
    r = np.full(x.size, float(radius))
    tiny = (1e-13 * (1.0 + T)) ** 2

    def state(x, m):
        La, Lb, ua, ub = lengths[ia[m]], lengths[ib[m]], va[m, None], vb[m, None]
        sa, sb = va[m] * x, vb[m] * x
        pa, ta, ka = _frames(paths, ia[m], np.minimum(sa, La))
        pb, tb, kb = _frames(paths, ib[m], np.minimum(sb, Lb))
        ma, mb = (sa < La)[:, None], (sb < Lb)[:, None]
        e = pa - pb
        w = ua * ta * ma - ub * tb * mb
        acc = ua * ua * ka * ma - ub * ub * kb * mb
        return 0.5 * np.sum(e * e, axis=1), e, w, acc

    F, e, w, acc = state(x, np.ones(x.size, dtype=bool))
    for _ in range(_NEWTON_ITERS):
        act = (r > 1e-13 * (1.0 + T)) & (F > tiny)
        if not act.any():
            break
        g = np.sum(e * w, axis=1)
        ww = np.sum(w * w, axis=1)
        h = ww + np.sum(e * acc, axis=1)
        free = ~(((x <= 0.0) & (g > 0)) | ((x >= T) & (g < 0)))
        g = np.where(free, g, 0.0)
        step = np.clip(-g / np.maximum(h, 1e-9 * (1.0 + ww)), -r, r)
        nx = np.clip(x + step, 0.0, T)
        done = -g * (nx - x) <= 1e-14 * F + 1e-300
        m = act & ~done
        if not m.any():
            break
        Fm, em, wm, am = state(nx[m], m)
        Fn = np.full(F.size, np.inf)
        Fn[m] = Fm
        ok = m & (Fn < F)
        okm = ok[m]
        e[ok], w[ok], acc[ok] = em[okm], wm[okm], am[okm]
        stall = ok & (F - Fn <= 1e-12 * F)
        x, F = np.where(ok, nx, x), np.where(ok, Fn, F)
        r = np.where(done | stall | ~act, 0.0, np.where(ok, np.minimum(2.0 * r, T), 0.25 * r))
    return x, np.sqrt(2.0 * F)


def min_equal_time_separation(path_a: Path, path_b: Path, step: float | None = None, *,
                              speed_a: float = 1.0, speed_b: float = 1.0
                              ) -> tuple[float, float]:
    """Minimum over time ``t`` of ``|r_a(speed_a t) - r_b(speed_b t)|`` (a common
    departure; a UAV that has arrived stays at its end point) and the time where it
    occurs; at the default unit speeds that is :func:`equal_time_separation`'s
    minimum over the arc length ``s = t``. Sampled at time step ``step`` (default:
    the longer flight time / 1000), then the candidate minima refined by Newton's
    method (golden section on long stretches of equal distance)."""
    a, b = _check_pair(path_a, path_b)
    va = check_positive("speed_a", speed_a)
    vb = check_positive("speed_b", speed_b)
    step = _check_step(step) or _default_step(a.length / va, b.length / vb)
    return _min_sep(a, b, va, vb, step)


def min_distance(path_a: Path, path_b: Path,
                 step: float | None = None) -> tuple[float, float, float]:
    """Geometric minimum distance between two paths (thesis eq. 4.2.1) and the arc
    lengths ``(d_min, s_a, s_b)`` where it occurs, refined by Newton's method."""
    a, b = _check_pair(path_a, path_b)
    step = _check_step(step) or _default_step(a.length, b.length)
    return _min_distance(a, b, step)


def _min_distance(a: Path, b: Path, step: float, profile=None) -> tuple[float, float, float]:
    sa, sb, q, j = _nn_profile(a, b, step) if profile is None else profile
    # every point lies within step/2 of a sample on each path
    k = _local_minima(q)
    k = _basins(k[q[k] - step <= q.min()], q)
    d, xa, xb = _newton_closest(a, b, sa[k], sb[j[k]], step)
    m = int(np.argmin(d))
    return float(d[m]), float(xa[m]), float(xb[m])


def crossings(path_a: Path, path_b: Path, tol: float | None = None,
              step: float | None = None) -> list[tuple[float, float]]:
    """Points where the two paths meet, as ``(s_a, s_b)`` sorted by ``s_a``; the
    thesis's eq. 4.2.5 figure is ``|s_a - s_b|`` at each.

    In 2D these are the intersections (the distance refined to ~0; ``tol``
    defaults to 1e-9 (1 + lengths)). In 3D paths seldom meet exactly: the local
    closest approaches with distance <= ``tol`` (default 1e-6 (1 + lengths)).
    """
    a, b = _check_pair(path_a, path_b)
    step = _check_step(step) or _default_step(a.length, b.length)
    scale = 1.0 + a.length + b.length
    if tol is None:
        tol = (1e-9 if a.dim == 2 else 1e-6) * scale
    else:
        tol = check_positive("tol", tol)
    d, xa, xb = _closest_approaches(a, b, step, tol + step)
    ok = d <= tol
    return [(float(u), float(v)) for u, v in zip(xa[ok], xb[ok])]


# --------------------------------------------------------------------------- threats


def _check_threat(t: Any, dim: int, name: str = "threat"):
    from .scenario import Box, Circle, Cylinder, Rect

    if not isinstance(t, (Rect, Circle, Box, Cylinder)):
        raise ValueError(f"{name} must be a Rect, Circle, Box or Cylinder, "
                         f"got {type(t).__name__}")
    if t.dim != dim:
        raise ValueError(f"{name} is {t.dim}D but the path is {dim}D")
    return t


def _refine_threat(path: Path, threat, radius: float, s: np.ndarray,
                   d: np.ndarray) -> tuple[float, float]:
    h = s[1] - s[0] if s.size > 1 else 0.0
    k = _local_minima(d)
    k = _basins(k[d[k] - h <= d.min()], d)  # 1-Lipschitz: nothing lower hides elsewhere
    lo, hi = s[np.maximum(k - 1, 0)], s[np.minimum(k + 1, s.size - 1)]
    x, fx = _golden(lambda x: threat.distance(path.positions(x)) - radius, lo, hi)
    m = int(np.argmin(fx))
    i = int(np.argmin(d))
    if d[i] < fx[m]:
        return float(d[i]), float(s[i])
    return float(fx[m]), float(x[m])


def threat_clearance(path: Path, threat, radius: float,
                     step: float | None = None) -> tuple[float, float]:
    """``min_s threat.distance(r(s)) - radius`` and the arc length where it occurs
    (thesis eq. 5.1.1: negative when the safety circle/sphere meets the threat)."""
    path = _check_path("path", path)
    threat = _check_threat(threat, path.dim)
    radius = check_positive("radius", radius)
    step = _check_step(step) or min(radius / 4.0, _default_step(path.length))
    s = _grid(path.length, step)
    d = threat.distance(path.positions(s)) - radius
    return _refine_threat(path, threat, radius, s, d)


# --------------------------------------------------------------------------- check


@dataclass(frozen=True)
class PairReport:
    """Safety of UAVs ``i < j``: geometric minimum distance (eq. 4.2.1), minimum
    equal-time separation and where it occurs (``s_at``: arc length at unit
    speeds, time otherwise), the required ``R_i + R_j``, the crossings ``(s_i,
    s_j)`` (eq. 4.2.5) when the paths come closer than required, and the verdict.
    Minima below ``required`` are refined; larger ones may be sampled values,
    within one grid step of the truth."""

    i: int
    j: int
    geometric_min: float
    equal_time_min: float
    s_at: float
    required: float
    crossings: list[tuple[float, float]]
    safe: bool

    @property
    def crossing_gaps(self) -> list[float]:
        """``|s_i - s_j|`` at each crossing (thesis eq. 4.2.5)."""
        return [abs(u - v) for u, v in self.crossings]

    @property
    def thesis_safe(self) -> bool:
        """The thesis's decision: geometric test, else every crossing gap >= required."""
        return self.geometric_min >= self.required or all(
            g >= self.required for g in self.crossing_gaps)


@dataclass(frozen=True)
class ThreatReport:
    """Clearance of UAV ``uav`` from ``threats[threat_index]``: min distance minus
    the safety radius, where it occurs, and whether it is >= 0."""

    uav: int
    threat_index: int
    clearance: float
    s_at: float
    clear: bool


@dataclass(frozen=True)
class SafetyReport:
    """Result of :func:`check`. Pairs and UAV-threat combinations pruned by their
    bounding boxes have no record and count as safe."""

    safe: bool
    pairs: list[PairReport] = field(default_factory=list)
    threats: list[ThreatReport] = field(default_factory=list)
    n_pruned_pairs: int = 0
    step: float = 0.0

    def conflicts(self) -> list[PairReport | ThreatReport]:
        """The failing pair and threat records."""
        return [p for p in self.pairs if not p.safe] + [t for t in self.threats if not t.clear]

    @property
    def min_separation(self) -> float:
        """Smallest equal-time separation over the recorded pairs (inf if none)."""
        return min((p.equal_time_min for p in self.pairs), default=math.inf)


def _check_paths(paths: Any) -> tuple[Path, ...]:
    try:
        ps = tuple(paths)
    except TypeError:
        raise ValueError("paths must be a sequence of Path objects") from None
    if not ps:
        raise ValueError("paths must contain at least one Path")
    for k, p in enumerate(ps):
        _check_path(f"paths[{k}]", p)
        if p.dim != ps[0].dim:
            raise ValueError(f"paths[{k}] is {p.dim}D but paths[0] is {ps[0].dim}D")
    return ps


def _per_uav(name: str, v: Any, n: int) -> np.ndarray:
    try:
        a = None if isinstance(v, str) else np.atleast_1d(np.asarray(v, dtype=float))
    except (TypeError, ValueError):
        a = None
    if a is None or a.ndim != 1 or a.size not in (1, n):
        raise ValueError(f"{name} must be a number or a sequence of {n} numbers, got {v!r}")
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    return np.broadcast_to(a, (n,)).astype(float)


_FEW_PATHS = 8  # check: up to this many paths, their pairs' window boxes without the index


def _window_boxes(P: np.ndarray, w: int) -> tuple[np.ndarray, np.ndarray]:
    """Per path and time window of ``w`` intervals, the AABB of its samples
    (both window ends included): (N, n_windows, dim) each."""
    M = P.shape[1]
    starts = np.arange(0, M - 1, w) if M > 1 else np.array([0])
    ends = np.minimum(starts + w, M - 1)
    lo = np.minimum(np.minimum.reduceat(P, starts, axis=1), P[:, ends])
    hi = np.maximum(np.maximum.reduceat(P, starts, axis=1), P[:, ends])
    return lo, hi


def overlapping_boxes(lo: Any, hi: Any, groups: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Every pair ``i < j`` of the closed axis-aligned boxes ``[lo[i], hi[i]]``
    (n, dim) that overlap on every axis, and, with ``groups`` (n integers), are
    in the same group: ``(I, J)`` sorted by ``(i, j)``, as an all-pairs test
    would list them.

    A spatial index instead of all n^2 pairs: boxes overlap only if their centres
    are at most the sum of their half-widths apart on each axis, so with each
    axis scaled by its largest half-width, overlapping boxes have centres within
    Chebyshev distance 2; a KD-tree lists those (a group is one more coordinate,
    groups set farther apart than that), and the exact test on lo/hi decides.
    The work grows with the pairs listed: boxes of similar sizes give few more
    than overlap, one box far larger than the others brings back many.
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if lo.ndim != 2 or lo.shape[0] == 0 or not np.all(np.isfinite(lo)):
        raise ValueError(f"lo must be a non-empty finite (n, dim) array, got shape {lo.shape}")
    if hi.shape != lo.shape or not np.all(np.isfinite(hi)) or np.any(hi < lo):
        raise ValueError(f"hi must be a finite array of the shape of lo {lo.shape}, "
                         f"with hi >= lo, got shape {hi.shape}")
    n = lo.shape[0]
    half = 0.5 * (hi - lo)
    scale = half.max(axis=0)
    scale[scale <= 0.0] = 1.0
    X = 0.5 * (lo + hi) / scale
    # rounding of the centres and the scaling, far above it
    r = 2.0 * (1.0 + 1e-9) + 1e-9 * float(np.abs(X).max())
    if groups is not None:
        g = np.asarray(groups)
        if g.shape != (n,) or not np.issubdtype(g.dtype, np.integer):
            raise ValueError(f"groups must be {n} integers, got {groups!r:.80}")
        X = np.column_stack([X, (g - g.min()) * (4.0 * r)])
    ij = cKDTree(X).query_pairs(r, p=np.inf, output_type="ndarray")
    if ij.size == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    ij = ij[np.all((lo[ij[:, 0]] <= hi[ij[:, 1]]) & (lo[ij[:, 1]] <= hi[ij[:, 0]]), axis=1)]
    if groups is not None:
        ij = ij[g[ij[:, 0]] == g[ij[:, 1]]]
    key = np.unique(np.minimum(ij[:, 0], ij[:, 1]) * n + np.maximum(ij[:, 0], ij[:, 1]))
    return key // n, key % n


def check(paths: Sequence[Path], radii: Any, threats: Sequence = (), known_only: bool = True,
          *, speeds: Any = None, step: float | None = None,
          window: int = 8) -> SafetyReport:
    """Test every pair of paths for separation and every path for threat clearance.

    ``radii``: one safety radius or one per path; ``threats``: Rect/Circle (2D) or
    Box/Cylinder (3D) objects, only the ``known`` ones unless ``known_only`` is
    False (``threat_index`` refers to this sequence). ``speeds`` (default equal)
    turns equal arc length into equal time. ``step``: grid step in arc length
    (default a quarter of the smallest radius, at most 20000 steps). ``window``:
    grid intervals per bounding box of the time-window pruning.
    """
    ps = _check_paths(paths)
    n = len(ps)
    R = _per_uav("radii", radii, n)
    v = np.ones(n) if speeds is None else _per_uav("speeds", speeds, n)
    try:
        tlist = list(threats)
    except TypeError:
        raise ValueError("threats must be a sequence of threats") from None
    for k, t in enumerate(tlist):
        _check_threat(t, ps[0].dim, f"threats[{k}]")
    if not isinstance(known_only, bool):
        raise ValueError(f"known_only must be True or False, got {known_only!r}")
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"window must be an integer >= 1, got {window!r}")
    step = _check_step(step)
    lengths = np.array([p.length for p in ps])
    T = float(np.max(lengths / v))
    vmax = float(v.max())
    if step is None:
        step = max(float(R.min()) / 4.0, vmax * T / 20000.0)
    dt = step / vmax
    t = _grid(T, dt)
    dt = float(t[1] - t[0])
    P = np.stack([p.positions(vi * t) for p, vi in zip(ps, v)])      # (N, M, dim)
    pad = R + 0.5 * v * dt  # a point between samples is within v dt / 2 of one

    # -- pairs: those whose boxes of some one time window meet (a window's box lies
    # inside the whole path's, so no whole-path test is needed first), found by
    # the spatial index over all (path, window) boxes, never all pairs
    lo_all, hi_all = P.min(axis=1) - pad[:, None], P.max(axis=1) + pad[:, None]
    wlo, whi = _window_boxes(P, window)
    n_win, dim = wlo.shape[1], wlo.shape[2]
    blo, bhi = wlo - pad[:, None, None], whi + pad[:, None, None]
    if n <= _FEW_PATHS and np.all(np.isfinite(blo)) and np.all(np.isfinite(bhi)):
        # a few paths: every pair's boxes window by window, the exact test the
        # index's candidates get (the index finds every overlap), in (i, j) order
        a, b = triu_pairs(n)
        meet = np.all((blo[a] <= bhi[b]) & (blo[b] <= bhi[a]), axis=2).any(axis=1)
        pk = (a * n + b)[meet].astype(np.int64)
    else:
        I, J = overlapping_boxes(blo.reshape(-1, dim), bhi.reshape(-1, dim),
                                 groups=np.tile(np.arange(n_win), n))
        # box k is window k % n_win of path k // n_win; one box per path and window,
        # so the paths of a pair differ, in order, and a pair meeting in several
        # windows is listed once
        pk = np.unique(I // n_win * n + J // n_win)
    I, J = pk // n, pk % n
    n_pruned = n * (n - 1) // 2 - int(I.size)

    pairs = _pair_reports(ps, I, J, R, v, t, P, dt, step)

    # -- threats: whole-path box against the threat's box, then the grid
    treps: list[ThreatReport] = []
    for ti, th in enumerate(tlist):
        if known_only and not th.known:
            continue
        tlo, thi = th.aabb()
        hit = np.all((lo_all <= thi) & (tlo <= hi_all), axis=1)
        for u in np.flatnonzero(hit):
            u = int(u)
            d = th.distance(P[u]) - R[u]
            lbt = (0.5 * (d[1:] + d[:-1]) - 0.5 * v[u] * dt).min() if d.size > 1 else d[0]
            if lbt >= 0.0:
                i = int(np.argmin(d))
                cl, s_at = float(d[i]), float(min(v[u] * t[i], lengths[u]))
            else:
                s = _grid(ps[u].length, step)
                ds = th.distance(ps[u].positions(s)) - R[u]
                cl, s_at = _refine_threat(ps[u], th, float(R[u]), s, ds)
            treps.append(ThreatReport(u, ti, cl, s_at, cl >= 0.0))

    safe = all(p.safe for p in pairs) and all(r.clear for r in treps)
    return SafetyReport(safe, pairs, treps, n_pruned, step)


def _pair_reports(ps, I, J, R, v, t, P, dt: float, step: float) -> list[PairReport]:
    """Records of the pairs (I, J) that survived the pruning: the grid gives the
    bounds, the refinements of all pairs run in one batch each."""
    K = I.size
    if K == 0:
        return []
    lengths = np.array([p.length for p in ps])
    req = R[I] + R[J]
    T = np.maximum(lengths[I] / v[I], lengths[J] / v[J])

    # -- equal time: grid minima, Lipschitz bound (constant v_i + v_j), refinement
    emin, eat = np.empty(K), np.empty(K)
    items: list[tuple[int, np.ndarray]] = []
    golden: list[int] = []
    chunk = max(1, 2_000_000 // max(P.shape[1], 1))
    for c in range(0, K, chunk):
        rows = np.arange(c, min(c + chunk, K))
        D = np.linalg.norm(P[I[rows]] - P[J[rows]], axis=2)            # (k, M)
        slack = (v[I[rows]] + v[J[rows]]) * dt
        lb = (0.5 * (D[:, 1:] + D[:, :-1]) - 0.5 * slack[:, None]).min(axis=1) \
            if D.shape[1] > 1 else D[:, 0]
        kmin = np.argmin(D, axis=1)
        emin[rows], eat[rows] = D[np.arange(rows.size), kmin], t[kmin]
        for r in np.flatnonzero(lb < req[rows]):
            d = D[r]
            k = _local_minima(d)
            k = _basins(k[d[k] - slack[r] <= d.min()], d)
            if k.size <= 8:
                items.append((int(rows[r]), np.minimum(t[k], T[rows[r]])))
            else:  # a long equal-distance stretch: golden section, no derivatives
                golden.append(int(rows[r]))
    if items:
        owner = np.concatenate([np.full(x.size, k) for k, x in items])
        t0 = np.concatenate([x for _, x in items])
        x, dx = _newton_sep_multi(ps, I[owner], J[owner], v[I[owner]], v[J[owner]], t0,
                                  T[owner], 2.0 * dt)
        for m in np.flatnonzero(dx < emin[owner]):
            k = owner[m]
            if dx[m] < emin[k]:
                emin[k], eat[k] = dx[m], x[m]
    for k in golden:
        d, at = _min_sep(ps[I[k]], ps[J[k]], float(v[I[k]]), float(v[J[k]]), dt)
        if d < emin[k]:
            emin[k], eat[k] = d, at

    # -- geometric minimum and crossings, refined where the samples cannot decide
    samples = _Samples(ps, step, (t, v, P))  # grid spacing v_i dt <= step
    gmin = np.empty(K)
    tols = np.where(ps[0].dim == 2, 1e-9 * (1.0 + lengths[I] + lengths[J]), req)
    owners, sa0, sb0 = [], [], []
    for k in range(K):
        prof = samples.nn_profile(int(I[k]), int(J[k]))
        q = prof[2]
        gmin[k] = q.min()
        if q.min() - step < req[k]:
            a0, b0 = _approach_starts(prof, step, tols[k] + step)
            owners.append(np.full(a0.size, k))
            sa0.append(a0)
            sb0.append(b0)
    cross: dict[int, list[tuple[float, float]]] = {}
    if owners:
        owner = np.concatenate(owners)
        d, xa, xb = _newton_closest_multi(ps, I[owner], J[owner], np.concatenate(sa0),
                                          np.concatenate(sb0), step)
        order = np.argsort(owner, kind="stable")
        bounds = np.flatnonzero(np.diff(owner[order])) + 1
        for grp in np.split(order, bounds):
            k = int(owner[grp[0]])
            dd, ua, ub = _dedupe(d[grp], xa[grp], xb[grp],
                                 1e-7 * (1.0 + lengths[I[k]] + lengths[J[k]]))
            gmin[k] = min(gmin[k], float(dd.min()))
            if gmin[k] < req[k]:
                cross[k] = [(float(p), float(w)) for p, w, z in zip(ua, ub, dd)
                            if z <= tols[k]]

    same = v[I] == v[J]
    at = np.where(same, eat * v[I], eat)  # an arc length when the speeds agree
    return [PairReport(int(I[k]), int(J[k]), float(gmin[k]), float(emin[k]), float(at[k]),
                       float(req[k]), cross.get(k, []),
                       bool(gmin[k] >= req[k] or emin[k] >= req[k])) for k in range(K)]
