"""The simulator core: UAVs flying along generic :class:`~unison.planners.base.Path` objects.

It knows paths, speeds, radii and threat regions, nothing of scenarios, families
or actions. When a UAV gets a new path at step ``k`` the path is sampled once, in
one vectorized ``path.pose`` call, at every future step point
``s_j = v dt j`` (``j = 0 .. horizon - k``, clipped to the path's length: an
arrived UAV stays at its end pose); curvature, remaining length and the signed
distance to every threat are tabulated at the same points. A step is then array
indexing plus one N x N distance computation.

Time is ``t_k = k dt`` (a product, not a running sum). A UAV that (re)planned at
step ``k0`` onto a path of length ``L`` arrives at ``t = k0 dt + L / v`` exactly,
inside the step ``ceil(L / (v dt))`` after ``k0``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from unison.planners.base import Path

# a length within this relative margin of a whole number of steps arrives on that step
_STEP_SNAP = 1e-9


@dataclass(frozen=True)
class StepEvents:
    """What happened in one step, for the UAVs flying at its start (``active``).

    ``distances`` (N, N) positions' pairwise distances (inf on the diagonal),
    ``lost`` (N, N) bool pairs closer than ``R_k + R_l`` (one of the two flying),
    ``intruding`` (N,) bool: the safety circle meets a threat, ``arrived`` (N,)
    bool: arrived during this step, ``revealed`` (n_threats,) bool: pop-up threats
    first sensed in this step.
    """

    active: np.ndarray
    distances: np.ndarray
    lost: np.ndarray
    intruding: np.ndarray
    arrived: np.ndarray
    revealed: np.ndarray


def pair_distances(pos: np.ndarray) -> np.ndarray:
    """(..., N, dim) positions -> (..., N, N) distances with inf on the diagonal."""
    diff = pos[..., :, None, :] - pos[..., None, :, :]
    d = np.sqrt(np.einsum("...ijk,...ijk->...ij", diff, diff))
    n = pos.shape[-2]
    d[..., np.arange(n), np.arange(n)] = np.inf
    return d


class World:
    """Kinematics of ``n`` UAVs over ``horizon`` steps of ``dt``.

    ``threats`` are objects with ``distance(points (n, dim)) -> (n,)`` (signed,
    negative inside) and ``known``; ``radii`` the safety radii, ``sensor_radii``
    the ranges inside which a pop-up threat is revealed.
    """

    def __init__(self, dim: int, dt: float, horizon: int, speeds: Sequence[float],
                 radii: Sequence[float], sensor_radii: Sequence[float], threats: Sequence = ()):
        self.dim = int(dim)
        self.pose_dim = 3 if self.dim == 2 else 5
        self.dt = float(dt)
        self.horizon = int(horizon)
        self.speeds = np.asarray(speeds, dtype=float)
        self.n = len(self.speeds)
        self.radii = np.asarray(radii, dtype=float)
        self.sensor_radii = np.asarray(sensor_radii, dtype=float)
        self.rsum = self.radii[:, None] + self.radii[None, :]
        self.threats = tuple(threats)
        self.known = np.array([bool(getattr(t, "known", True)) for t in self.threats], dtype=bool)
        self.visible = self.known.copy()
        n, h, m = self.n, self.horizon + 1, len(self.threats)
        self.pose = np.zeros((n, h, self.pose_dim))
        self.kappa = np.zeros((n, h))
        self.remaining = np.zeros((n, h))
        self.clearance = np.full((n, h, m), np.inf)
        self.flown = np.zeros((h, n, self.dim))
        self.paths: list[Path | None] = [None] * n
        self.path_step = np.zeros(n, dtype=int)
        self.arrival_step = np.full(n, np.iinfo(np.int64).max // 2, dtype=np.int64)
        self.arrival_time = np.full(n, np.inf)
        self.arrived = np.zeros(n, dtype=bool)
        self.k = 0

    @property
    def t(self) -> float:
        return self.k * self.dt

    def set_path(self, i: int, path: Path, k: int | None = None) -> None:
        """UAV ``i`` flies ``path`` from step ``k`` (default: now); its start must be
        the UAV's pose at that step (the caller builds it from :meth:`current_pose`)."""
        k = self.k if k is None else int(k)
        v, ds = self.speeds[i], self.speeds[i] * self.dt
        length = float(path.length)
        n_arr = max(int(math.ceil(length / ds - _STEP_SNAP)), 0)
        m = min(n_arr, self.horizon - k)
        s = ds * np.arange(m + 1)
        poses = path.pose(s)
        self.pose[i, k:k + m + 1] = poses
        self.kappa[i, k:k + m + 1] = path.curvature(s)
        self.remaining[i, k:k + m + 1] = np.maximum(length - s, 0.0)
        if m + 1 < self.horizon + 1 - k:
            # arrived before the horizon: the UAV stays at its end pose
            end = path.pose(length)[0]
            self.pose[i, k + m + 1:] = end
            self.kappa[i, k + m + 1:] = 0.0
            self.remaining[i, k + m + 1:] = 0.0
        if self.threats:
            pts = self.pose[i, k:, : self.dim]
            for j, th in enumerate(self.threats):
                self.clearance[i, k:, j] = th.distance(pts)
        self.paths[i] = path
        self.path_step[i] = k
        self.arrival_step[i] = k + n_arr
        self.arrival_time[i] = k * self.dt + length / v

    def start(self) -> None:
        """Call once every UAV has its path at step 0."""
        self.k = 0
        self.flown[0] = self.pose[:, 0, : self.dim]
        self.arrived[:] = self.arrival_step <= 0
        self._reveal(0, ~self.arrived)

    def current_pose(self, i: int) -> np.ndarray:
        return self.pose[i, self.k].copy()

    def path_s(self, i: int) -> float:
        """Arc length flown along UAV ``i``'s current path."""
        p = self.paths[i]
        return min((self.k - self.path_step[i]) * self.speeds[i] * self.dt, p.length)

    def eta(self) -> np.ndarray:
        """Estimated arrival time of every UAV (exact: the current paths are kept)."""
        return self.arrival_time.copy()

    def _reveal(self, k: int, flying: np.ndarray) -> np.ndarray:
        if not self.threats:
            return np.zeros(0, dtype=bool)
        sensed = np.any((self.clearance[:, k, :] <= self.sensor_radii[:, None])
                        & flying[:, None], axis=0)
        new = sensed & ~self.visible
        self.visible |= sensed
        return new

    def step(self) -> StepEvents:
        """Advance every UAV one step; arrivals, separation, intrusions, reveals."""
        if self.k >= self.horizon:
            raise ValueError(f"the world is at its horizon of {self.horizon} steps")
        active = ~self.arrived
        self.k += 1
        k = self.k
        pos = self.pose[:, k, : self.dim]
        self.flown[k] = pos
        d = pair_distances(pos)
        lost = (d < self.rsum) & (active[:, None] | active[None, :])
        if self.threats:
            intruding = active & np.any(self.clearance[:, k, :] < self.radii[:, None], axis=1)
        else:
            intruding = np.zeros(self.n, dtype=bool)
        arrived = active & (self.arrival_step <= k)
        self.arrived |= arrived
        revealed = self._reveal(k, active)
        return StepEvents(active, d, lost, intruding, arrived, revealed)

    def rollout(self) -> dict:
        """Every step to the horizon, vectorized over time, with the current paths
        kept (no replans): per-step ``lost`` (H, N) bool (UAV i in a lost pair),
        ``intruding`` (H, N), ``min_distance`` (H,) over flying pairs, ``active``
        (H, N), ``pairs_lost`` (H,) count of lost pairs. Row h is step h + 1.
        Does not advance the world."""
        k0 = self.k
        ks = np.arange(k0 + 1, self.horizon + 1)
        pos = np.transpose(self.pose[:, ks, : self.dim], (1, 0, 2))
        active = (self.arrival_step[None, :] >= ks[:, None])  # flying at the step's start
        d = pair_distances(pos)
        both = active[:, :, None] | active[:, None, :]
        lost = (d < self.rsum) & both
        dm = np.where(both, d, np.inf)
        if self.threats:
            clear = np.transpose(self.clearance[:, ks, :], (1, 0, 2))
            intr = active & np.any(clear < self.radii[None, :, None], axis=2)
        else:
            intr = np.zeros_like(active)
        iu = np.triu_indices(self.n, 1)
        return {
            "steps": ks, "active": active, "lost": lost.any(axis=2),
            "pairs_lost": lost[:, iu[0], iu[1]].sum(axis=1), "intruding": intr,
            "min_distance": dm.min(axis=(1, 2)) if self.n > 1 else np.full(len(ks), np.inf),
        }
