"""Comparing two constructions of one path as geometry, to a rounding tolerance.

A compiled kernel and its reference (NumPy, CPython, a generic construction) are
one computation with different rounding: numpy's BLAS may or may not fuse the
multiply-adds of a 3-vector dot product, SIMD and libm trigonometry differ in the
last bit, and which of them a machine uses depends on its CPU and BLAS. So the
two agree to a tolerance, not bit for bit; bit for bit is promised only between
two runs of one implementation on one machine and install (test_determinism.py).

Poses are compared as position and unit tangent: the tangent is what the heading
and climb angles stand for, it is the same for headings pi and -pi, and it stays
well conditioned where the angles are not (the climb is asin of the tangent's z,
whose derivative is unbounded at a vertical tangent; the heading is undefined
there).
"""

from __future__ import annotations

import numpy as np

EPS = float(np.finfo(float).eps)


def tangents(pose: np.ndarray) -> np.ndarray:
    """Unit tangents of sampled poses, ``(x, y, heading)`` or ``(x, y, z, heading,
    climb)`` rows."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape[1] == 3:
        return np.column_stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])])
    h, c = pose[:, 3], pose[:, 4]
    return np.column_stack([np.cos(c) * np.cos(h), np.cos(c) * np.sin(h), np.sin(c)])


def geometry_gap(p, q, n: int = 65, scale: float | None = None) -> float:
    """The largest difference between paths ``p`` and ``q`` as curves, relative:
    lengths and sampled positions over ``scale`` (default the longer length, at
    least 1), sampled unit tangents as they are, and curvatures times ``scale``;
    curvature samples within ``1e-9 scale`` of a part boundary of either path are
    skipped (the side a sample falls on is decided by rounding there)."""
    if scale is None:
        scale = max(1.0, p.length, q.length)
    gap = abs(p.length - q.length) / scale
    s = np.linspace(0.0, min(p.length, q.length), n)
    for ss in (s, s[::-1].copy()):  # unsorted queries take another branch of the search
        P, Q = p.pose(ss), q.pose(ss)
        dim = 2 if P.shape[1] == 3 else 3
        gap = max(gap, float(np.abs(P[:, :dim] - Q[:, :dim]).max()) / scale,
                  float(np.abs(tangents(P) - tangents(Q)).max()))
        ends = np.concatenate([_boundaries(p), _boundaries(q)])
        away = np.min(np.abs(ss[:, None] - ends[None, :]), axis=1) > 1e-9 * scale
        dk = np.abs(p.curvature(ss) - q.curvature(ss))[away]
        if dk.size:
            gap = max(gap, float(dk.max()) * scale)
    return gap


def _boundaries(p) -> np.ndarray:
    cum = getattr(p, "_cum", None)
    if cum is None:
        cum = np.cumsum([0.0] + [part.length for part in p.parts])
    return np.asarray(cum, dtype=float).ravel()


def significant_max_curvature(p, tol: float) -> float:
    """The curvature maximum over the parts longer than ``tol`` times the length (at
    least 1): a part of rounding length is an arc in one construction and absent
    or a line in the other, its curvature no property of the curve."""
    keep = [part.max_curvature for part in p.parts if part.length > tol * max(1.0, p.length)]
    return max(keep, default=0.0)


def is_path_between(p, a, b, r_min: float, tol: float) -> bool:
    """``p`` leaves pose ``a``, reaches pose ``b`` (position to ``tol`` times the
    length, tangent to ``tol``) and turns no tighter than ``r_min``: a valid answer
    of the same planning problem, for results that tie with the reference's."""
    scale = max(1.0, p.length)
    ends = p.pose(np.array([0.0, p.length]))
    want = np.array([a, b], dtype=float)
    dim = 2 if want.shape[1] == 3 else 3
    return bool(np.abs(ends[:, :dim] - want[:, :dim]).max() <= tol * scale
                and np.abs(tangents(ends) - tangents(want)).max() <= tol
                and p.max_curvature <= (1.0 + tol) / r_min)


def within(x, y, tol: float, scale=None) -> bool:
    """``x`` and ``y`` of one shape agree to ``tol`` times ``scale`` elementwise
    (default ``1 + |y|``: relative, absolute near zero); non-finite entries must be
    equal (the same infinities and NaNs in the same places)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape:
        return False
    fin = np.isfinite(y)
    if not np.array_equal(np.isfinite(x), fin) or not np.array_equal(x[~fin], y[~fin],
                                                                      equal_nan=True):
        return False
    s = 1.0 + np.abs(y) if scale is None else np.broadcast_to(np.asarray(scale, float), y.shape)
    return bool(np.all(np.abs(x[fin] - y[fin]) <= tol * s[fin]))
