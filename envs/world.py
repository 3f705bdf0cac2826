"""The simulator core: UAVs flying along generic :class:`~unison.planners.base.Path` objects.

It knows paths, speeds, radii and threat regions, nothing of scenarios, families
or actions. When a UAV gets a new path at step ``k`` the path is sampled, in
vectorized ``path.sample`` calls as windows need the rows, at the step points
``s_j = v dt j`` (``j = 0 .. horizon - k``, clipped to the path's length, so an
arrived UAV stays at its end pose); curvature and remaining length are
tabulated at the same points. Rows past the last window are filled on demand
(:meth:`World.fill`).

Everything a step reports (pairwise distances, lost separations, intrusions,
sensed threats, arrivals) is computed ahead for a *window* of steps in one
vectorized pass over a leading time axis; a step is then array indexing. A new
path invalidates the window; its length adapts (doubling while windows run out,
shrinking to what was used when a replan cut one short), so a policy that
replans every step costs about what per-step computation would, and one that
keeps its path costs almost nothing per step.

Time is ``t_k = k dt`` (a product, not a running sum). A UAV that (re)planned at
step ``k0`` onto a path of length ``L`` arrives at ``t = k0 dt + L / v`` exactly,
during step ``k0 + ceil(L / (v dt))``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from unison.planners.base import Path

from .kernels import predict_rows, window_kernel, window_rows

# a length within this relative margin of a whole number of steps arrives on that step
_STEP_SNAP = 1e-9
MAX_WINDOW = 64
FILL_AHEAD = 16
_NEVER = np.iinfo(np.int64).max // 4


@dataclass(slots=True)  # not frozen: a frozen init costs microseconds on every replan
class Window:
    """Steps ``k0 .. k1 - 1`` computed ahead (row ``j`` is step ``k0 + j``).

    A row describes the move from step ``k - 1`` to ``k``: ``active`` (W, N) the
    UAVs flying at its start, ``distances`` (W, N, N) pairwise distances at step k
    (inf on the diagonal), ``lost_any`` (W, N) UAV i closer than ``R_i + R_l`` to
    some UAV l, one of the two flying, and i flying,
    ``pairs_lost`` (W,), ``min_distance`` (W,) over pairs with one flying,
    ``intruding`` (W, N) a flying UAV's safety circle meets a threat, ``sensed``
    (W, n_threats) a flying UAV's sensor reaches the threat, ``arrived`` (W, N)
    arrived during the step, ``events`` (W,) any lost separation or intrusion,
    ``arrivals`` (W,) any arrival (the rows a step reads in full only when set).

    ``W`` is ``k1 - k0`` for :meth:`World.window`; the windows of :meth:`World.step`
    share the world's buffers of ``MAX_WINDOW`` rows, past ``k1 - k0`` stale.
    """

    k0: int
    k1: int
    active: np.ndarray
    distances: np.ndarray
    lost_any: np.ndarray
    pairs_lost: np.ndarray
    min_distance: np.ndarray
    intruding: np.ndarray
    sensed: np.ndarray
    arrived: np.ndarray
    events: np.ndarray
    arrivals: np.ndarray


class World:
    """Kinematics of ``n`` UAVs over ``horizon`` steps of ``dt``.

    ``threats`` are objects with ``distance(points (n, dim)) -> (n,)`` (signed,
    negative inside) and ``known``; ``radii`` the safety radii, ``sensor_radii``
    the ranges inside which a pop-up threat is revealed. Tables are time-major:
    ``pose[k, i]`` is UAV i's pose at step k.
    """

    def __init__(self, dim: int, dt: float, horizon: int, speeds: Sequence[float],
                 radii: Sequence[float], sensor_radii: Sequence[float], threats: Sequence = ()):
        self.dim = int(dim)
        self.pose_dim = 3 if self.dim == 2 else 5
        self.dt = float(dt)
        self.horizon = int(horizon)
        self.speeds = np.asarray(speeds, dtype=float)
        self._speeds = self.speeds.tolist()  # as floats: scalar arithmetic per replan
        self.n = n = len(self.speeds)
        self.radii = np.asarray(radii, dtype=float)
        self.sensor_radii = np.asarray(sensor_radii, dtype=float)
        self.rsum = self.radii[:, None] + self.radii[None, :]
        self.threats = tuple(threats)
        self.known = np.array([bool(getattr(t, "known", True)) for t in self.threats], dtype=bool)
        self.visible = self.known.copy()
        self.visible_version = 0
        self.path_version = 0  # counts set_path calls: what cached predictions key on
        # when each pop-up threat was revealed (s; nan while hidden, 0 for known ones), so
        # a rendering can say so without having watched every step
        self.revealed_at = np.where(self.known, 0.0, np.nan)
        h, m = self.horizon + 1, len(self.threats)
        self.pose = np.zeros((h, n, self.pose_dim))
        self.kappa = np.zeros((h, n))
        self.remaining = np.zeros((h, n))
        self.clearance = np.full((h, n, m), np.inf)
        self.paths: list[Path | None] = [None] * n
        self.path_step = np.zeros(n, dtype=int)
        self.filled = np.zeros(n, dtype=np.int64)  # rows < filled[i] hold UAV i's path
        self.arrival_step = np.full(n, _NEVER, dtype=np.int64)
        self.arrival_time = np.full(n, np.inf)
        self.arrived = np.zeros(n, dtype=bool)
        self.k = 0
        self.win: Window | None = None
        self._bufs: tuple | None = None  # the step windows' arrays, see _step_window
        self._wlen = 16
        self._iu = np.triu_indices(n, 1)

    @property
    def t(self) -> float:
        return self.k * self.dt

    def set_path(self, i: int, path: Path, k: int | None = None) -> None:
        """UAV ``i`` flies ``path`` from step ``k`` (default: now); its start should be
        the UAV's pose at that step (callers build it from :meth:`current_pose`).

        Rows from ``k`` on are sampled when a window (or :meth:`fill`) needs them:
        a policy that replans again a step later pays for one row, not for the
        path's whole length."""
        k = self.k if k is None else int(k)
        length = float(path.length)
        v = self._speeds[i]
        n_arr = max(int(math.ceil(length / (v * self.dt) - _STEP_SNAP)), 0)
        self.paths[i] = path
        self.path_version += 1
        self.path_step[i] = k
        self.filled[i] = k
        self.arrival_step[i] = k + n_arr
        self.arrival_time[i] = k * self.dt + length / v
        if self.win is not None:
            used = self.k + 1 - self.win.k0
            self._wlen = max(1, min(MAX_WINDOW, 2 * used))
        self.win = None

    def fill(self, k1: int) -> None:
        """Make the tables valid for every UAV up to row ``k1 - 1`` (the horizon at most)."""
        k1 = min(int(k1), self.horizon + 1)
        for i, f in enumerate(self.filled.tolist()):
            if f < k1:
                self._fill(i, k1)

    def _fill(self, i: int, hi: int) -> None:
        """Rows ``filled[i] ..`` at least ``hi - 1`` of UAV ``i``: its path sampled at
        ``s_j = v dt j`` (``j`` steps since it took the path) up to its arrival row,
        then its end pose. At least ``FILL_AHEAD`` rows are filled at once: the cost
        of a call hardly depends on its rows, and a kept path needs them next."""
        lo, k, path = int(self.filled[i]), int(self.path_step[i]), self.paths[i]
        hi = max(hi, min(lo + FILL_AHEAD, self.horizon + 1))
        length = float(path.length)
        arr = int(self.arrival_step[i])
        top = min(hi, arr + 1)  # rows on the path; the arrival row samples s >= length
        ds = self._speeds[i] * self.dt
        # the arc lengths are finite and clipped by construction
        path._fill_rows(self.pose, self.kappa, self.remaining, i, lo, top, hi, lo - k, ds,
                        length, hi > arr + 1)
        if self.threats:
            pts = self.pose[lo:hi, i, : self.dim]
            for q, th in enumerate(self.threats):
                self.clearance[lo:hi, i, q] = th.distance(pts)
        self.filled[i] = hi

    def clone(self) -> World:
        """An independent copy (tables copied, paths shared: paths are immutable), so
        that a reset restarts from tables sampled once."""
        c = object.__new__(World)
        c.__dict__.update(self.__dict__)
        for name in ("pose", "kappa", "remaining", "clearance", "visible", "revealed_at",
                     "path_step", "filled", "arrival_step", "arrival_time", "arrived"):
            setattr(c, name, getattr(self, name).copy())
        c.paths = list(self.paths)
        c._bufs = None  # a copy steps on its own: it must not write into our windows
        return c

    def start(self) -> None:
        """Call once every UAV has its path at step 0."""
        self.k = 0
        self.arrived[:] = self.arrival_step <= 0
        self.win = self._step_window(0, self._wlen)
        self._reveal(self.win.sensed[0] if self.threats else None)

    def current_pose(self, i: int) -> np.ndarray:
        return self.pose[self.k, i].copy()

    def path_s(self, i: int) -> float:
        """Arc length flown along UAV ``i``'s current path."""
        p = self.paths[i]
        return min((self.k - self.path_step[i]) * self.speeds[i] * self.dt, p.length)

    def window(self, k0: int, length: int) -> Window:
        """Events of steps ``k0 .. min(k0 + length, horizon + 1) - 1`` with the current
        paths kept (does not change the world), in new arrays."""
        k1 = min(k0 + max(int(length), 1), self.horizon + 1)
        self.fill(k1)
        return Window(k0, k1, *window_kernel(self.pose, self.clearance, k0, k1, self.dim,
                                             self.arrival_step, self.rsum, self.radii,
                                             self.sensor_radii))

    def _step_window(self, k0: int, length: int) -> Window:
        """:meth:`window` for :meth:`step`, written into arrays the world keeps and
        reuses (``MAX_WINDOW`` rows, of which the first ``k1 - k0`` are this window's):
        a step window is valid until the next one is made, which a policy that
        replans every step does every step."""
        k1 = min(k0 + max(min(int(length), MAX_WINDOW), 1), self.horizon + 1)
        self.fill(k1)
        b = self._bufs
        if b is None:
            n, m, W = self.n, len(self.threats), MAX_WINDOW
            b = self._bufs = (np.empty((W, n), dtype=bool), np.empty((W, n, n)),
                              np.empty((W, n), dtype=bool), np.empty(W, dtype=np.int64),
                              np.empty(W), np.empty((W, n), dtype=bool),
                              np.empty((W, m), dtype=bool), np.empty((W, n), dtype=bool),
                              np.empty(W, dtype=bool), np.empty(W, dtype=bool))
        window_rows(self.pose, self.clearance, k0, k1, self.dim, self.arrival_step,
                    self.rsum, self.radii, self.sensor_radii, *b)
        return Window(k0, k1, *b)

    def predict(self, k1: int, lookahead_steps: int, k_slots: int, m_slots: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The prediction the env's decision events, its path-aware observations and
        the planner baseline share, at the steps from now to ``k1 - 1`` with every
        path kept: the remaining paths' threat clearances and the separations
        predicted over the next ``lookahead_steps`` steps
        (:func:`~unison.envs.kernels.predict_rows`, row ``t`` is step ``k + t``).
        Returns ``(block, conflict, sepm)``: the path block from column 3 on, a loss
        of separation predicted for each flying UAV, and the smallest predicted
        ``distance - (R_i + R_j)`` per pair, over the rows in which i flies. Made for
        a window of steps at once: the look-ahead windows of consecutive steps
        share all but one row."""
        k = self.k
        k1 = min(max(int(k1), k + 1), self.horizon + 1)
        look = max(int(lookahead_steps), 1)
        # the last arrival among the flying, in scalars: three NumPy calls on N
        # elements cost more than this loop
        end = k
        for a, done in zip(self.arrival_step.tolist(), self.arrived.tolist()):
            if not done:
                end = max(end, min(a, self.horizon))
        self.fill(max(min(k1 - 1 + look, self.horizon), end) + 1)
        return predict_rows(self.pose, self.clearance, k, k1, look, self.dim,
                            self.arrival_step, self.radii, self.rsum, self.visible,
                            self.sensor_radii, k_slots, m_slots)

    def _reveal(self, sensed: np.ndarray | None) -> np.ndarray | None:
        if sensed is None:
            return None
        new = sensed & ~self.visible
        if new.any():
            self.visible |= new
            self.revealed_at[new] = self.t
            self.visible_version += 1
            return new
        return None

    def step(self) -> tuple[Window, int, np.ndarray | None]:
        """Advance one step; returns the window, the row of this step in it and the
        pop-up threats revealed in this step (None if none)."""
        if self.k >= self.horizon:
            raise ValueError(f"the world is at its horizon of {self.horizon} steps")
        self.k += 1
        k = self.k
        win = self.win
        if win is None or k >= win.k1:
            if win is not None:
                self._wlen = min(MAX_WINDOW, 2 * self._wlen)
            win = self.win = self._step_window(k, self._wlen)
        j = k - win.k0
        if win.arrivals[j]:
            self.arrived |= win.arrived[j]
        revealed = self._reveal(win.sensed[j]) if self.threats else None
        return win, j, revealed
