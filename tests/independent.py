"""Independent references shared by the reliability tests: a signed threat distance
written from each shape's geometry (not the scenario module's), and a guard that
turns an unbounded search into a failure instead of a hang."""

from __future__ import annotations

import contextlib
import signal

import numpy as np
from unison.planners import Box, Circle, Cylinder, Rect


@contextlib.contextmanager
def no_hang(seconds: int):
    """Fail (TimeoutError) instead of hanging when a call does not return."""
    def boom(signum, frame):
        raise TimeoutError(f"call did not return within {seconds} s")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def threat_distance(t, pts: np.ndarray) -> np.ndarray:
    """Signed distance to a threat, from the geometry of each shape."""
    if isinstance(t, Circle):
        return np.hypot(pts[:, 0] - t.center[0], pts[:, 1] - t.center[1]) - t.radius
    if isinstance(t, Cylinder):
        radial = np.hypot(pts[:, 0] - t.center[0], pts[:, 1] - t.center[1]) - t.radius
        vertical = np.maximum(t.z_lo - pts[:, 2], pts[:, 2] - t.z_hi)
        out = np.hypot(np.maximum(radial, 0.0), np.maximum(vertical, 0.0))
        return np.where((radial < 0) & (vertical < 0), np.maximum(radial, vertical), out)
    assert isinstance(t, Rect | Box)
    lo, hi = np.asarray(t.lo), np.asarray(t.hi)
    q = np.maximum(lo - pts, pts - hi)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return np.where(np.all(q < 0.0, axis=1), q.max(axis=1), outside)
