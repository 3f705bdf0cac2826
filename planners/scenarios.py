"""Scenario generator and the named scenarios of the thesis's experiments (ch. 6-7).

:func:`generate` lays out N UAVs for a simultaneous-arrival mission that is
solvable in principle, deterministically from ``seed``:

- starts are drawn from distinct cells of a jittered lattice (the "base"), so
  any two starts are at least ``spacing`` apart (default ``3 R_s``, more than
  the ``2 R_s`` of thesis eq. 4.2.2); targets likewise, on a second lattice;
- the two lattices face each other across a gap of at least 12 turning radii,
  so every start-target distance is many turning radii;
- each UAV's target lies in the same cell of the target lattice as its start in
  the base lattice (``pairing="parallel"``: the chords are near translates of
  one another, same length to within the jitter, so their spacing is kept), or
  in a random cell (``"random"``: many crossings); headings point from start to
  target to within ``heading_spread``;
- threats (rectangles/circles in 2D, boxes/cylinders in 3D) sit on the chord of
  a random UAV inside the gap, at least ``threat_clearance`` (default 3 R_s)
  from every start and target and 2 R_s from each other; a ``popup_fraction``
  of them are pop-up (``known=False``).

- in the plane (``turn_apart=True``, the default), no two UAVs depart or arrive
  so close and converging that the coordinator proves no turn can take them
  apart in time (:func:`~unison.planners.coordination.turn_apart_conflicts`)
  for the most restricted planar family, the clothoids (curvature ramping up
  from zero at ``sigma_max``): one heading of such a pair is redrawn, so a seed
  gives the same scenario for every family. Without this, about 8 % of 3-UAV
  draws at the env's defaults had no clothoid plan at all.

Every property is checked after sampling; a failing draw is resampled at most
``max_tries`` times, then ``ValueError`` says which property could not be met.
The cost is O(N log N) (lattice cells, a KD-tree for the checks), so
``n_uavs=500`` takes milliseconds, plus about a second for the turn-apart proof.

:func:`named` returns the fixed scenarios of :data:`NAMES`, mirroring the
thesis's experiments (the thesis does not list the 2D poses; those below are
chosen to reproduce the setting it describes: number of UAVs, turning radius,
safety radius, crossing paths, restricted zones).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from .base import check_finite, check_int, check_positive, triu_pairs
from .scenario import UAV, Box, Circle, Cylinder, Rect, Scenario

__all__ = ["NAMES", "generate", "named"]


def _lattice(rng: np.random.Generator, idx: np.ndarray, rows: int, cell: float,
             spacing: float) -> np.ndarray:
    """Points in the distinct lattice cells ``idx`` (column-major, ``rows`` per
    column), jittered by at most (cell - spacing)/2 per axis, so that any two are
    >= ``spacing`` apart on some axis."""
    n = idx.size
    c, r = idx // rows, idx % rows
    j = 0.5 * (cell - spacing)
    return np.stack([c * cell + rng.uniform(-j, j, n), r * cell + rng.uniform(-j, j, n)],
                    axis=1)


def _min_pair_distance(p: np.ndarray) -> float:
    if len(p) < 2:
        return math.inf
    d, _ = cKDTree(p).query(p, k=2)
    return float(d[:, 1].min())


def _closer_than(p: np.ndarray, d: float) -> bool:
    """``_min_pair_distance(p) < d``; a few points by their pairs at once, and the
    KD-tree's own figure where that is within rounding of ``d``."""
    if 2 <= len(p) <= 16:
        a, b = triu_pairs(len(p))
        m = float(np.sqrt(np.min(np.sum((p[a] - p[b]) ** 2, axis=1))))
        if m > d * (1.0 + 1e-9):
            return False
    return _min_pair_distance(p) < d


def generate(n_uavs: int, dim: int = 2, seed: int = 0, n_threats: int = 0,
             popup_fraction: float = 0.0, kappa_max: float = 1.0,
             safety_radius: float = 1.5, sensor_radius: float = 20.0, speed: float = 1.0,
             *, spacing: float | None = None, heading_spread: float = math.pi / 4,
             pairing: str = "parallel", threat_clearance: float | None = None,
             max_tries: int = 50, name: str = "", turn_apart: bool = True) -> Scenario:
    """A random, solvable-in-principle scenario (layout and guarantees in the module
    docstring), identical for identical arguments."""
    n = check_int("n_uavs", n_uavs, 1, 100_000)
    if dim not in (2, 3) or isinstance(dim, bool):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    seed = check_int("seed", seed, 0, 2**63 - 1)
    n_thr = check_int("n_threats", n_threats, 0, 10_000)
    pf = check_finite("popup_fraction", popup_fraction)
    if not 0.0 <= pf <= 1.0:
        raise ValueError(f"popup_fraction must lie in [0, 1], got {popup_fraction!r}")
    k = check_positive("kappa_max", kappa_max)
    rs = check_positive("safety_radius", safety_radius)
    rr = check_positive("sensor_radius", sensor_radius)
    if rr <= rs:
        raise ValueError(f"sensor_radius must exceed safety_radius ({rs}), got {rr!r}")
    v = check_positive("speed", speed)
    sp = 3.0 * rs if spacing is None else check_positive("spacing", spacing)
    if sp <= 2.0 * rs:
        raise ValueError(f"spacing must exceed 2 * safety_radius = {2 * rs}, got {spacing!r}")
    hs = check_finite("heading_spread", heading_spread)
    if not 0.0 <= hs <= math.pi / 2:
        raise ValueError(f"heading_spread must lie in [0, pi/2], got {heading_spread!r}")
    if pairing not in ("parallel", "random"):
        raise ValueError(f"pairing must be 'parallel' or 'random', got {pairing!r}")
    clear = 3.0 * rs if threat_clearance is None else check_positive(
        "threat_clearance", threat_clearance)
    tries = check_int("max_tries", max_tries, 1, 10_000)
    if not isinstance(name, str):
        raise ValueError(f"name must be a string, got {name!r}")
    if not isinstance(turn_apart, bool):
        raise ValueError(f"turn_apart must be a bool, got {turn_apart!r}")

    rng = np.random.default_rng(seed)
    r_min = 1.0 / k
    cell = 1.25 * sp
    cols = max(1, math.ceil(math.sqrt(n / 8.0)))
    rows = max(1, math.ceil(1.25 * n / cols))
    depth, height = cols * cell, rows * cell
    half_max = max(rs, min(0.15 * max(12.0 * r_min, 0.5 * height), 4.0 * rs))
    gap = max(12.0 * r_min, 6.0 * sp, 0.5 * height)
    if n_thr:
        gap = max(gap, 2.0 * (clear + 2.0 * half_max) + 2.0 * rs)
    min_st = 4.0 * r_min

    for _ in range(tries):
        idx = rng.choice(cols * rows, size=n, replace=False)
        s_xy = _lattice(rng, idx, rows, cell, sp)
        # "parallel": each target in the start's cell of the target lattice, so the
        # chords are near translates of each other and keep their spacing
        t_idx = idx if pairing == "parallel" else rng.permutation(idx)
        t_xy = _lattice(rng, t_idx, rows, cell, sp) + [depth + gap, 0.0]
        chord = t_xy - s_xy
        az = np.arctan2(chord[:, 1], chord[:, 0])
        h0 = az + rng.uniform(-hs, hs, n)
        h1 = az + rng.uniform(-hs, hs, n)
        if dim == 3:
            zspan = 0.25 * gap
            zs = rng.uniform(0.0, zspan, n)
            zt = rng.uniform(0.0, zspan, n) + 0.25 * zspan
            s_pts = np.column_stack([s_xy, zs])
            t_pts = np.column_stack([t_xy, zt])
        else:
            s_pts, t_pts = s_xy, t_xy
        if _closer_than(s_pts, sp) or _closer_than(t_pts, sp):
            continue  # cannot happen by construction; kept as the stated guarantee
        if np.min(np.linalg.norm(t_pts - s_pts, axis=1)) < min_st:
            continue
        if turn_apart and dim == 2 and not _turn_apart_headings(
                rng, s_pts, t_pts, h0, h1, az, hs, dict(speed=v, kappa_max=k,
                                                        safety_radius=rs, sensor_radius=rr),
                tries):
            continue
        threats = _place_threats(rng, n_thr, dim, s_pts, t_pts, depth, gap, height, rs,
                                 half_max, clear, tries)
        if threats is None:
            continue
        n_pop = int(round(pf * n_thr))
        pop = set(rng.choice(n_thr, size=n_pop, replace=False).tolist()) if n_pop else set()
        threats = [_with_known(t, i not in pop) for i, t in enumerate(threats)]
        uavs = []
        for i in range(n):
            if dim == 2:
                st, tg = (*s_pts[i], h0[i]), (*t_pts[i], h1[i])
            else:
                st, tg = (*s_pts[i], h0[i], 0.0), (*t_pts[i], h1[i], 0.0)
            uavs.append(UAV(tuple(map(float, st)), tuple(map(float, tg)), speed=v,
                            kappa_max=k, safety_radius=rs, sensor_radius=rr))
        return Scenario(tuple(uavs), tuple(threats),
                        name=name or f"generated-{dim}d-n{n}-s{seed}")
    raise ValueError(f"could not place {n} UAVs and {n_thr} threats meeting the separation "
                     f"and clearance guarantees in {tries} tries; lower n_threats or "
                     f"threat_clearance")


def _turn_apart_headings(rng, s_pts, t_pts, h0, h1, az, hs, uav_kw: dict,
                         rounds: int) -> bool:
    """Redraw, in place, the start (end) heading of one UAV of every pair that the
    coordinator proves no clothoid turn can keep apart after departure (before
    arrival), at most ``rounds`` times; False if pairs remain. Draws without such
    pairs are left as they are (and use no random numbers)."""
    from .coordination import turn_apart_conflicts  # it imports no scenario module

    for _ in range(rounds):
        uavs = tuple(UAV(tuple(map(float, (*s_pts[i], h0[i]))),
                         tuple(map(float, (*t_pts[i], h1[i]))), **uav_kw)
                     for i in range(len(s_pts)))
        bad = turn_apart_conflicts(Scenario(uavs), "clothoid")
        if not bad:
            return True
        for j, end in sorted({(j, end) for _, j, end in bad}):
            h = h0 if end == "start" else h1
            h[j] = az[j] + rng.uniform(-hs, hs)
    return False


def _with_known(t, known: bool):
    d = t.to_dict()
    d.pop("type")
    d["known"] = known
    return type(t)(**d)


def _place_threats(rng, n_thr, dim, s_pts, t_pts, depth, gap, height, rs, half_max, clear,
                   tries):
    """Threats on random UAV chords inside the gap, clear of starts and targets by
    ``clear`` and of each other by 2 rs; None when a threat finds no spot."""
    pts = np.vstack([s_pts, t_pts])
    x_lo, x_hi = depth + clear, depth + gap - clear
    out: list = []
    boxes: list[tuple[np.ndarray, np.ndarray]] = []
    for m in range(n_thr):
        for _ in range(tries):
            half = rng.uniform(rs, half_max, 2)
            u = int(rng.integers(len(s_pts)))
            c = s_pts[u] + rng.uniform(0.3, 0.7) * (t_pts[u] - s_pts[u])
            cx = float(np.clip(c[0], x_lo + half.max(), x_hi - half.max()))
            # off the chord by a few threat sizes, so that several fit beside one route
            cy = float(np.clip(c[1] + rng.normal(0.0, 3.0 * half_max),
                               -0.5 * (height + gap), 1.5 * height + 0.5 * gap))
            shape = m % 2
            if dim == 2:
                if shape == 0:
                    t = Rect((cx - half[0], cy - half[1]), (cx + half[0], cy + half[1]))
                else:
                    t = Circle((cx, cy), float(half.max()))
            else:
                zc, hz = float(c[2]), float(rng.uniform(rs, 2.0 * half_max))
                if shape == 0:
                    t = Box((cx - half[0], cy - half[1], zc - hz),
                            (cx + half[0], cy + half[1], zc + hz))
                else:
                    t = Cylinder((cx, cy), float(half.max()), zc - hz, zc + hz)
            if np.min(t.distance(pts)) < clear:
                continue
            lo, hi = t.aabb()
            if all(np.any(lo > bh + 2 * rs) or np.any(bl > hi + 2 * rs) for bl, bh in boxes):
                out.append(t)
                boxes.append((lo, hi))
                break
        else:
            return None
    return out


# --------------------------------------------------------------------------- named

_D = math.pi / 180.0


def _uavs(poses, **kw) -> tuple[UAV, ...]:
    return tuple(UAV(s, t, **kw) for s, t in poses)


def _dubins_2d() -> Scenario:
    """Thesis sec. 6.1: five UAVs, minimum turning radius 1.2, safety radius 2.5."""
    poses = [((0.0, 0.0, 90 * _D), (4.0, 32.0, 90 * _D)),
             ((7.0, 0.0, 60 * _D), (12.0, 34.0, 45 * _D)),
             ((14.0, 0.0, 90 * _D), (20.0, 32.0, 90 * _D)),
             ((21.0, 0.0, 120 * _D), (28.0, 30.0, 60 * _D)),
             ((28.0, 0.0, 90 * _D), (36.0, 26.0, 30 * _D))]
    return Scenario(_uavs(poses, kappa_max=1 / 1.2, safety_radius=2.5, sensor_radius=25.0),
                    name="thesis-dubins-2d", family="dubins")


def _clothoid_2d() -> Scenario:
    """Thesis sec. 6.2: three UAVs, kappa_max = 1/4, initial paths that cross."""
    poses = [((0.0, 0.0, 0.0), (60.0, 10.0, 45 * _D)),
             ((0.0, 20.0, -30 * _D), (55.0, -5.0, -45 * _D)),
             ((10.0, -12.0, 60 * _D), (45.0, 30.0, 90 * _D))]
    return Scenario(_uavs(poses, kappa_max=0.25, safety_radius=3.0, sensor_radius=30.0),
                    name="thesis-clothoid-2d", family="clothoid")


def _ph_2d() -> Scenario:
    """Thesis sec. 6.3: three UAVs, kappa_max = 1/3; two of the paths cross twice."""
    poses = [((0.0, 0.0, 30 * _D), (40.0, 30.0, 0.0)),
             ((0.0, 12.0, 0.0), (45.0, 5.0, -30 * _D)),
             ((5.0, -10.0, 60 * _D), (35.0, 15.0, 90 * _D))]
    return Scenario(_uavs(poses, kappa_max=1 / 3, safety_radius=3.5, sensor_radius=30.0),
                    name="thesis-ph-2d", family="ph")


def _ph_cluttered() -> Scenario:
    """Thesis sec. 6.4: two UAVs, tangent circles of radius 3, safety margin 3, chords
    of about 30 (the thesis's paths are 36-43 long), a restricted zone on the first
    UAV's chord and one beside the routes."""
    poses = [((0.0, 0.0, 0.0), (30.0, 8.0, 0.0)),
             ((0.0, 10.0, 0.0), (30.0, -2.0, 0.0))]
    threats = (Rect((11.0, -1.0), (14.0, 3.0)), Rect((15.0, 14.0), (19.0, 18.0)))
    return Scenario(_uavs(poses, kappa_max=1 / 3, safety_radius=3.0, sensor_radius=30.0),
                    threats, name="thesis-ph-cluttered", family="ph")


def _dubins_3d() -> Scenario:
    """Thesis sec. 7.1: three UAVs, minimum turning radius 5, safety sphere 3. The
    thesis lists each pose as [x, y, z] and three angles in degrees; read here as
    (unused, heading, climb): every start is level and every target climbs 30 deg."""
    poses = [((0.0, 0.0, 0.0, 10 * _D, 0.0), (51.0, 18.0, 51.0, -10 * _D, 30 * _D)),
             ((4.0, 7.0, 5.0, -10 * _D, 0.0), (61.0, 18.0, 51.0, 70 * _D, 30 * _D)),
             ((15.0, 0.0, 5.0, -28 * _D, 0.0), (61.0, 45.0, 51.0, 10 * _D, 30 * _D))]
    return Scenario(_uavs(poses, kappa_max=0.2, safety_radius=3.0, sensor_radius=40.0),
                    name="thesis-dubins-3d", family="dubins3d")


def _ph_3d() -> Scenario:
    """Thesis sec. 7.2: two UAVs, kappa_max = tau_max = 1/3, paths that cross."""
    poses = [((0.0, 0.0, 0.0, 0.0, 0.0), (40.0, 20.0, 15.0, 30 * _D, 0.0)),
             ((0.0, 15.0, 0.0, -20 * _D, 0.0), (40.0, 0.0, 12.0, -10 * _D, 0.0))]
    return Scenario(_uavs(poses, kappa_max=1 / 3, tau_max=1 / 3, safety_radius=3.0,
                          sensor_radius=30.0),
                    name="thesis-ph-3d", family="ph3d")


_NAMED = {
    "thesis-dubins-2d": _dubins_2d,
    "thesis-clothoid-2d": _clothoid_2d,
    "thesis-ph-2d": _ph_2d,
    "thesis-ph-cluttered": _ph_cluttered,
    "thesis-dubins-3d": _dubins_3d,
    "thesis-ph-3d": _ph_3d,
}
NAMES: tuple[str, ...] = tuple(_NAMED)


def named(name: str) -> Scenario:
    """The named scenario ``name`` (one of :data:`NAMES`)."""
    if name not in _NAMED:
        raise ValueError(f"name must be one of {list(NAMES)}, got {name!r}")
    return _NAMED[name]()
