"""Intermediate waypoints (thesis sec. 5.2): where they go and the paths through them.

A waypoint sits beside the chord from the current position to the target, at its
midpoint, offset to the left (positive) or right (negative); in 3D it may also be
raised or lowered. Its heading is the chord's azimuth, its climb zero, so that
both legs are ordinary family paths. The env's waypoint action and the
coordinator's replanning use these same functions, so a planned waypoint can be
replayed as an action.
"""

from __future__ import annotations

import math

import numpy as np

from .base import (
    Family,
    Limits,
    NoPathError,
    Path,
    Pose2D,
    Pose3D,
    as_pose,
    check_finite,
    two_legs,
)


def waypoint_pose(start, goal, offset: float, dim: int = 2, vertical: float = 0.0) -> tuple:
    """Pose of the waypoint ``offset`` to the left of the chord midpoint (and
    ``vertical`` above it in 3D), heading along the chord, as a tuple."""
    return tuple(waypoint_at(start, goal, offset, dim, vertical))


def waypoint_at(start, goal, offset: float, dim: int = 2, vertical: float = 0.0):
    """:func:`waypoint_pose` as a pose object, a ``Pose2D`` or ``Pose3D`` by ``dim``
    (what the families take without converting it again)."""
    # the env's replans pass floats and pose objects: their checks are one test
    if type(offset) is not float or not math.isfinite(offset):
        offset = check_finite("offset", offset)
    if type(vertical) is not float or not math.isfinite(vertical):
        vertical = check_finite("vertical", vertical)
    P = Pose2D if dim == 2 else Pose3D
    a = start if type(start) is P else as_pose(start, dim, "start")
    b = goal if type(goal) is P else as_pose(goal, dim, "goal")
    cx, cy = b.x - a.x, b.y - a.y
    d = math.hypot(cx, cy)
    heading = math.atan2(cy, cx) if d > 1e-12 else float(a.heading)
    nx, ny = -math.sin(heading), math.cos(heading)
    x = 0.5 * (a.x + b.x) + offset * nx
    y = 0.5 * (a.y + b.y) + offset * ny
    # finite: made of validated poses and offsets (the env's replans make one each)
    if dim == 2:
        return Pose2D._trusted(x, y, heading)
    return Pose3D._trusted(x, y, 0.5 * (a.z + b.z) + vertical, heading, 0.0)


def triangle_area(p, q, r) -> float:
    """Unsigned area of the triangle p, q, r (positions, 2D or 3D)."""
    p, q, r = (np.asarray(v, dtype=float)[:3] for v in (p, q, r))
    u, v = q - p, r - p
    if u.size == 2:
        return 0.5 * abs(u[0] * v[1] - u[1] * v[0])
    return 0.5 * float(np.linalg.norm(np.cross(u, v)))


def via(family: Family, start, waypoint, goal, params: dict | None, limits: Limits,
        length: float | None = None) -> Path:
    """Path ``start -> waypoint -> goal``: the first leg the family's shortest, the
    second built from ``params`` or, when ``length`` is given, lengthened so that
    the whole path has that length. Raises :class:`NoPathError` if a leg fails."""
    if length is None:
        return family.build_via(start, waypoint, goal, params or {}, limits)
    leg1 = family.shortest(start, waypoint, limits)
    rest = float(length) - leg1.length
    if rest <= 0.0:
        raise NoPathError(f"the first leg to the waypoint is already {leg1.length:.6g} "
                          f"long, more than the requested length {length:.6g}")
    return two_legs(family, leg1, family.lengthen(waypoint, goal, rest, limits), waypoint)
