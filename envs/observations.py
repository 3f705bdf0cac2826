"""Observation and global-state layouts, computed for all UAVs at once.

Per-agent observation (float32, fixed length; ``B = BOUND``: every unbounded
quantity is clipped to [-B, B], counts and distances to [0, B]):

Own block, 2D (8): ``dx, dy`` position relative to the target in the target's
frame / ``world_scale``; ``cos, sin`` of heading minus target heading;
remaining path length / ``L_ref``; arrival-time error ``(t + remaining / v -
T_ref) / T_ref``; curvature * ``r_min`` (signed); ``t / T_ref``.
3D (10): ``dx, dy, dz``, ``cos, sin`` of the heading error, ``sin(climb)``, then
remaining, arrival-time error, curvature * r_min, ``t / T_ref``.

Then ``K`` neighbour slots, nearest first, for the other UAVs within the sensor
radius (including arrived ones, which sit at their targets): ``present`` (0/1),
relative position in the own heading frame / ``sensor_radius`` (dim values),
``cos, sin`` of their heading relative to the own, their arrival-time error.
Absent slots are all zero.

Then ``M`` threat slots, nearest first, for the known or revealed threats whose
signed distance is within the sensor radius: ``present``, signed distance /
``sensor_radius``, centre of its bounding box relative to the UAV in the own
heading frame / ``sensor_radius`` (dim values), half-extents / ``sensor_radius``
(dim values).

With ``path_observations`` (the default), a path block follows, what the
planner decides from (:func:`unison.envs.kernels.predict_rows`): the event flags
``threat`` (a threat was revealed in this step or, in events mode, the UAV's
path chosen at the last decision still meets a visible one), ``conflict`` (a loss of
separation involving this UAV is newly predicted within the look-ahead),
``periodic`` (the decision interval has elapsed; events mode only), each 0/1;
the smallest clearance of the UAV's remaining path from the visible threats,
``min_q (clearance along the rest of the path) - R_i``, / ``sensor_radius``
(``BOUND`` when no threat is visible); the smallest predicted separation margin
``min_j min_s |r_i(s) - r_j(s)| - (R_i + R_j)`` over the look-ahead along both
UAVs' remaining paths at equal time, / ``sensor_radius`` (negative: a predicted
loss of separation); the time to the first predicted loss / look-ahead (1: none);
then one predicted separation margin per neighbour slot and one remaining-path
clearance margin per threat slot, in the order of those slots (0 when absent).

With ``route_preview`` (route and residual actions), a preview block follows:
for each discrete route action after keep (:meth:`RouteCodec.lattice`, in its
order), where that route would take the UAV, drawn as the polyline from its
position through the action's waypoint to its target (the turns left out): its
clearance margin ``min (distance to the visible threats) - R_i`` /
``sensor_radius`` (``BOUND`` when no threat is visible; sampled ``max(R_i / 2, leg / 256)``
apart, so at most half that above the polyline's true margin), and
its length minus the path length the UAV needs to arrive at the reference time,
/ ``L_ref`` (positive: the route cannot arrive in time). Rows of UAVs not flying
are zero. It is what the planner learns by building its candidates, at the cost
of a polyline per action.

With residual actions (``action_reference="planner"``) a planner block ends the
observation: what the planner baseline decides at this epoch, ``replans`` (0/1)
and its waypoint's lateral (3D: and vertical) offset / the chord to the target
(0 without a waypoint).

Global state (``state()``, for centralized critics): per UAV ``flying,
arrived``, position relative to the scenario centre / ``world_scale``, ``cos,
sin`` heading (3D: and ``sin`` climb), remaining / ``L_ref``, arrival-time error,
curvature * r_min; per threat slot ``exists, known, visible``, bounding-box
centre relative to the scenario centre / world_scale, half-extents /
world_scale; finally ``t / T_ref``.
"""

from __future__ import annotations

import numpy as np

from .kernels import observe_kernel

BOUND = 10.0
_NO_PATH = np.zeros((0, 0, 0))  # observe's path block when there is none


def own_size(dim: int) -> int:
    return 8 if dim == 2 else 10


def neighbour_size(dim: int) -> int:
    return 1 + dim + 2 + 1


def threat_size(dim: int) -> int:
    return 2 + 2 * dim


def path_size(k: int, m: int) -> int:
    return 6 + k + m


def preview_size(n_routes: int) -> int:
    return 2 * n_routes


def obs_size(dim: int, k: int, m: int, path: bool = False) -> int:
    base = own_size(dim) + k * neighbour_size(dim) + m * threat_size(dim)
    return base + (path_size(k, m) if path else 0)


def state_size(dim: int, n_uavs: int, n_threats: int) -> int:
    per_uav = 2 + dim + (2 if dim == 2 else 3) + 3
    return n_uavs * per_uav + n_threats * (3 + 2 * dim) + 1


def _bounds_obs(dim: int, k: int, m: int, path: bool = False
                ) -> tuple[np.ndarray, np.ndarray]:
    b = BOUND
    if dim == 2:
        own_lo = [-b, -b, -1, -1, 0, -b, -b, 0]
        own_hi = [b, b, 1, 1, b, b, b, b]
    else:
        own_lo = [-b, -b, -b, -1, -1, -1, 0, -b, -b, 0]
        own_hi = [b, b, b, 1, 1, 1, b, b, b, b]
    nb_lo = [0] + [-b] * dim + [-1, -1, -b]
    nb_hi = [1] + [b] * dim + [1, 1, b]
    th_lo = [0, -b] + [-b] * dim + [0] * dim
    th_hi = [1, b] + [b] * dim + [b] * dim
    p_lo = [0, 0, 0, -b, -b, 0] + [-b] * (k + m) if path else []
    p_hi = [1, 1, 1, b, b, 1] + [b] * (k + m) if path else []
    lo = np.array(own_lo + nb_lo * k + th_lo * m + p_lo, dtype=np.float32)
    hi = np.array(own_hi + nb_hi * k + th_hi * m + p_hi, dtype=np.float32)
    return lo, hi


def _bounds_state(dim: int, n: int, nt: int) -> tuple[np.ndarray, np.ndarray]:
    b = BOUND
    hd = 2 if dim == 2 else 3
    u_lo = [0, 0] + [-b] * dim + [-1] * hd + [0, -b, -b]
    u_hi = [1, 1] + [b] * dim + [1] * hd + [b, b, b]
    t_lo = [0, 0, 0] + [-b] * dim + [0] * dim
    t_hi = [1, 1, 1] + [b] * dim + [b] * dim
    lo = np.array(u_lo * n + t_lo * nt + [0], dtype=np.float32)
    hi = np.array(u_hi * n + t_hi * nt + [b], dtype=np.float32)
    return lo, hi


class ObservationModel:
    """Builds the (N, obs_size) observation matrix and the state vector.

    Scenario-dependent normalizers (``world_scale``, ``centre``, ``l_ref``,
    ``t_ref``) and the threats' boxes are set by :meth:`configure` at reset.
    """

    def __init__(self, dim: int, n_uavs: int, n_threats: int, k: int, m: int,
                 path: bool = False, planner: bool = False, preview: int = 0):
        self.dim, self.n, self.nt, self.k, self.m = dim, n_uavs, n_threats, k, m
        self.path = bool(path)
        self.base_size = obs_size(dim, k, m)
        self.size = (obs_size(dim, k, m, self.path) + preview_size(preview)
                     + (dim if planner else 0))
        self.low, self.high = _bounds_obs(dim, k, m, self.path)
        b = BOUND
        if preview:
            wide = np.full(preview_size(preview), b, dtype=np.float32)
            self.low = np.concatenate([self.low, -wide])
            self.high = np.concatenate([self.high, wide])
        self.planner_bounds = (np.array([0.0] + [-b] * (dim - 1), dtype=np.float32),
                               np.array([1.0] + [b] * (dim - 1), dtype=np.float32))
        if planner:
            self.low = np.concatenate([self.low, self.planner_bounds[0]])
            self.high = np.concatenate([self.high, self.planner_bounds[1]])
        self._base_low, self._base_high = _bounds_obs(dim, k, m)
        end = obs_size(dim, k, m, self.path)
        self._path_low = self.low[self.base_size:end].astype(float)
        self._path_high = self.high[self.base_size:end].astype(float)
        self.state_low, self.state_high = _bounds_state(dim, n_uavs, n_threats)

    def configure(self, targets: np.ndarray, centre: np.ndarray, world_scale: float,
                  l_ref: float, t_ref: float, speeds: np.ndarray, r_min: np.ndarray,
                  sensor_radii: np.ndarray, threat_boxes: np.ndarray) -> None:
        """``targets`` (N, pose_dim); ``threat_boxes`` (n_threats, 2, dim) lo/hi."""
        d = self.dim
        self.targets = np.asarray(targets, dtype=float)
        self.centre = np.asarray(centre, dtype=float)[:d]
        self.ws = float(world_scale)
        self.l_ref, self.t_ref = float(l_ref), float(t_ref)
        self.speeds = np.asarray(speeds, dtype=float)
        self.r_min = np.asarray(r_min, dtype=float)
        self.sr = np.asarray(sensor_radii, dtype=float)
        boxes = np.asarray(threat_boxes, dtype=float).reshape(-1, 2, d)
        self.t_centre = 0.5 * (boxes[:, 0] + boxes[:, 1])
        self.t_half = 0.5 * (boxes[:, 1] - boxes[:, 0])
        th = self.targets[:, d]
        self._tc, self._ts = np.cos(th), np.sin(th)

    def observe(self, world, k0: int, k1: int, distances: np.ndarray,
                path: np.ndarray | None = None) -> np.ndarray:
        """Observations of all N UAVs at steps ``k0 .. k1 - 1``: (T, N, size) float32,
        from the world's tables, ``distances`` (at least T rows, N, N; row ``r`` is step
        ``k0 + r``) and its visible threats; ``path`` (T, N, path_size) the path block
        (:func:`~unison.envs.kernels.predict_rows`'s rows, the event flags 0), clipped
        to its bounds (None without path observations)."""
        m_slots = self.m if self.nt else 0
        if path is None:
            path = _NO_PATH
        return observe_kernel(world.pose, world.remaining, world.kappa, k0, k1, world.dt,
                              distances, world.clearance, world.visible,
                              world.arrival_time, self.targets, self._tc, self._ts, self.ws,
                              self.l_ref, self.t_ref, self.r_min, self.sr, self.k, m_slots,
                              self.t_centre, self.t_half, self._base_low, self._base_high,
                              path, self._path_low, self._path_high)

    def state(self, pose: np.ndarray, remaining: np.ndarray, kappa: np.ndarray, t: float,
              eta: np.ndarray, flying: np.ndarray, arrived: np.ndarray, known: np.ndarray,
              visible: np.ndarray) -> np.ndarray:
        """The global state vector (layout in the module docstring)."""
        d = self.dim
        rel = (pose[:, :d] - self.centre) / self.ws
        cols = [flying.astype(float), arrived.astype(float)] + [rel[:, j] for j in range(d)]
        cols += [np.cos(pose[:, d]), np.sin(pose[:, d])]
        if d == 3:
            cols.append(np.sin(pose[:, 4]))
        cols += [remaining / self.l_ref, (eta - self.t_ref) / self.t_ref, kappa * self.r_min]
        parts = [np.stack(cols, axis=1).ravel()]
        nt_real = min(len(self.t_centre), self.nt)
        tb = np.zeros((self.nt, 3 + 2 * d))
        if nt_real:
            tb[:nt_real, 0] = 1.0
            tb[:nt_real, 1] = known[:nt_real]
            tb[:nt_real, 2] = visible[:nt_real]
            tb[:nt_real, 3:3 + d] = (self.t_centre[:nt_real] - self.centre) / self.ws
            tb[:nt_real, 3 + d:] = self.t_half[:nt_real] / self.ws
        parts += [tb.ravel(), [t / self.t_ref]]
        s = np.concatenate(parts)
        np.clip(s, self.state_low, self.state_high, out=s)
        return s.astype(np.float32)


#: bound on the samples per polyline leg of the route preview: its spacing is
#: R_i / 2 up to legs of 128 R_i, then leg / 256
PREVIEW_MAX_SAMPLES = 256


def route_preview(pos: np.ndarray, wps: np.ndarray, goals: np.ndarray, flying: np.ndarray,
                  radii: np.ndarray, sensor_radii: np.ndarray, need: np.ndarray,
                  l_ref: float, threats, dim: int) -> np.ndarray:
    """The route preview block (N, 2 C), layout in the module docstring.

    ``pos``, ``goals`` (N, dim) positions; ``wps`` (N, C, dim) each route's
    waypoint; ``flying`` (N,) the rows to fill (the others stay 0); ``need`` (N,)
    the path length each UAV needs to arrive at the reference time; ``threats`` the
    visible threats, objects with ``distance(points) -> (n,)``.
    """
    n, c = wps.shape[0], wps.shape[1]
    out = np.zeros((n, c, 2))
    rows = np.flatnonzero(flying)
    if not rows.size or not c:
        return out.reshape(n, 2 * c)
    p0, g, wp = pos[rows, :dim], goals[rows, :dim], wps[rows]
    leg1 = np.linalg.norm(wp - p0[:, None, :], axis=2)
    leg2 = np.linalg.norm(g[:, None, :] - wp, axis=2)
    out[rows, :, 1] = (leg1 + leg2 - need[rows, None]) / l_ref
    if not threats:
        out[rows, :, 0] = BOUND
    else:
        r = radii[rows]
        longest = float(max(leg1.max(), leg2.max()))
        samples = int(min(max(np.ceil(longest / (0.5 * float(r.min()))), 1),
                          PREVIEW_MAX_SAMPLES))
        f = np.linspace(0.0, 1.0, samples + 1)[None, None, :, None]
        pts = np.concatenate([p0[:, None, None, :] + f * (wp - p0[:, None, :])[:, :, None],
                              wp[:, :, None] + f * (g[:, None, :] - wp)[:, :, None]], axis=2)
        flat = pts.reshape(-1, dim)
        clear = np.min([t.distance(flat) for t in threats], axis=0)
        clear = clear.reshape(len(rows), c, -1).min(axis=2)
        out[rows, :, 0] = (clear - r[:, None]) / sensor_radii[rows, None]
    np.clip(out, -BOUND, BOUND, out=out)
    return out.reshape(n, 2 * c)
