"""Chains of single-curve legs through poses along a Dubins guide path.

One PH quintic cannot make a tight turn: its curvature bound fails for goals
closer than a few turning radii or behind the start. A Dubins path of the same
pair at a radius somewhat larger than ``r_min`` always exists and is flyable
(thesis ch. 2 and 3), so the poses along it, at its joints and every ``MAX_TURN``
of its arcs, split the pair into legs each of which one quintic can fly: a leg
between two poses of an arc of radius ``f r_min`` (f > 1) turns at most
``MAX_TURN``, and the quintic's curvature stays near ``1 / (f r_min)``, below the
bound. Not on the Dubins path at ``r_min`` itself: there the only flyable curve
between two poses of an arc is the arc, which no polynomial is.

The legs are each the family's own shortest single curve between their poses;
the chain is a :class:`ChainPath` whose ``params`` (the guide radius and every
leg's parameters) rebuild it by :func:`rebuild`, as a family's ``build`` must.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .base import Family, Limits, NoPathError, Path, PiecewisePath, check_positive

#: Guide radii tried, in units of r_min, the tightest first (the shortest guide):
#: 1.25 serves almost every pair; the larger ones are a bounded fallback for
#: legs whose quintic overshoots near a joint of arc and straight.
RADIUS_FACTORS = (1.25, 1.6, 2.5)
#: The most an arc leg turns: a quintic fits a quarter circle to within a few per
#: cent of its curvature.
MAX_TURN = 0.5 * math.pi


class ChainPath(PiecewisePath):
    """Legs of one family through poses along a Dubins guide of radius ``radius``:
    ``parts`` the legs, ``params`` ``{"guide_radius": radius, "legs": (leg params,
    ...)}``."""

    def __init__(self, family: Family, legs: Sequence[Path], radius: float):
        super().__init__(list(legs), kind=family.name,
                         params={"guide_radius": float(radius),
                                 "legs": tuple(dict(p.params) for p in legs)})


def guide(start, goal, radius: float, dim: int) -> Path:
    """The Dubins shortest path at ``radius`` (2D: all six words; 3D: the thesis's
    construction, planar after its first arc)."""
    if dim == 2:
        from . import dubins
        return dubins.shortest(start, goal, radius)
    from . import dubins3d
    return dubins3d.shortest(start, goal, radius)


def guide_poses(start, goal, radius: float, dim: int) -> list[tuple]:
    """``start``, the poses of the guide at its joints and every ``MAX_TURN`` of its
    arcs (each arc cut into equal parts), and ``goal``; joints of empty parts
    dropped."""
    g = guide(start, goal, radius, dim)
    marks, s = [], 0.0
    tiny = 1e-9 * (1.0 + g.length)
    for part in g.parts:
        turn = part.length * part.max_curvature
        n = max(1, math.ceil(turn / MAX_TURN - 1e-9))
        for i in range(1, n + 1):
            m = s + part.length * i / n
            if m - (marks[-1] if marks else 0.0) > tiny and g.length - m > tiny:
                marks.append(m)
        s += part.length
    inner = [tuple(float(v) for v in row) for row in g.pose(np.array(marks))] if marks else []
    return [tuple(start), *inner, tuple(goal)]


def chain_at(family: Family, start, goal, radius: float,
             single: Callable[[tuple, tuple], Path]) -> ChainPath:
    """The chain of ``single(a, b)`` legs (the family's one-curve shortest, raising
    :class:`NoPathError`) along the guide of ``radius``."""
    poses = guide_poses(start, goal, radius, family.dim)
    return ChainPath(family, [single(a, b) for a, b in zip(poses[:-1], poses[1:])], radius)


def chain(family: Family, start, goal, limits: Limits,
          single: Callable[[tuple, tuple], Path]) -> ChainPath:
    """:func:`chain_at` the first radius of ``RADIUS_FACTORS * r_min`` whose every
    leg exists; :class:`NoPathError` if none."""
    why = ""
    for f in RADIUS_FACTORS:
        try:
            return chain_at(family, start, goal, f * limits.r_min, single)
        except NoPathError as e:
            why = str(e)
    raise NoPathError(f"no chain of {family.name} legs along Dubins guides of radius "
                      f"{RADIUS_FACTORS} x r_min from {tuple(start)} to {tuple(goal)}: {why}")


def rebuild(family: Family, start, goal, params: dict, limits: Limits,
            leg: Callable[[tuple, tuple, dict], Path]) -> ChainPath:
    """The chain of ``params`` (a :class:`ChainPath`'s): the guide's poses again, and
    each leg ``leg(a, b, leg params)``."""
    r = check_positive("params['guide_radius']", params.get("guide_radius"))
    legs = params.get("legs")
    poses = guide_poses(start, goal, r, family.dim)
    if not isinstance(legs, (tuple, list)) or len(legs) != len(poses) - 1:
        raise ValueError(f"params['legs'] must hold {len(poses) - 1} leg parameter dicts "
                         f"for the guide of radius {r:.6g}, got {legs!r}")
    return ChainPath(family, [leg(a, b, p) for a, b, p in zip(poses[:-1], poses[1:], legs)],
                     r)


#: Guide radii :func:`lengthen` scans (geometric, r_min * RADIUS_FACTORS[0] to
#: radius_max), bisections of a bracketing pair, and the most a chain's legs are
#: stretched together: a quintic between poses of a guide lengthens by 1-2 %
#: within the curvature bound, so the guide radius does the rest.
LENGTHEN_RADII = 9
LENGTHEN_BISECTIONS = 30
LEG_STRETCH = 1.01


def lengthen(family: Family, start, goal, length: float, limits: Limits, rtol: float,
             single: Callable[[tuple, tuple], Path],
             leg_lengthen: Callable[[tuple, tuple, float], Path]) -> ChainPath:
    """A chain of ``length``: the guide radius bracketed on a geometric scan and
    bisected (the chain's shortest length grows with it, with jumps where the
    guide's word changes) until the chain at it is at most ``LEG_STRETCH`` short,
    then every leg lengthened (``leg_lengthen(a, b, leg length)``) by the same
    factor, so that their sum has ``length``. :class:`NoPathError` if no radius
    gives such a chain."""
    def at(r: float) -> ChainPath | None:
        try:
            return chain_at(family, start, goal, r, single)
        except NoPathError:
            return None

    def stretched(c: ChainPath) -> ChainPath | None:
        f = length / c.length
        if f > LEG_STRETCH:
            return None
        poses = guide_poses(start, goal, c.params["guide_radius"], family.dim)
        try:
            legs = [leg_lengthen(a, b, f * q.length)
                    for a, b, q in zip(poses[:-1], poses[1:], c.parts, strict=True)]
        except (NoPathError, ValueError):
            return None
        out = ChainPath(family, legs, c.params["guide_radius"])
        ok = abs(out.length - length) <= rtol * length and out.is_flyable(limits)
        return out if ok else None

    lo_r = RADIUS_FACTORS[0] * limits.r_min
    radii = np.geomspace(lo_r, max(limits.radius_max, lo_r), LENGTHEN_RADII).tolist()
    below: tuple[float, ChainPath] | None = None
    for r in radii:
        c = at(r)
        if c is None:
            continue
        if c.length <= length:
            below = (r, c)
            got = stretched(c)
            if got is not None:
                return got
            continue
        if below is None:
            continue
        lo, hi = below[0], r
        for _ in range(LENGTHEN_BISECTIONS):
            mid = math.sqrt(lo * hi)
            cm = at(mid)
            if cm is None:
                break
            if cm.length > length:
                hi = mid
                continue
            lo = mid
            got = stretched(cm)
            if got is not None:
                return got
        below = None
    raise NoPathError(f"no chain of {family.name} legs has length {length:.9g} for guide "
                      f"radii in [{lo_r:.6g}, {limits.radius_max:.6g}]")
