"""An independent verifier of coordinated plans.

It looks at a :class:`~unison.planners.coordination.Plan` only through the public
:class:`~unison.planners.base.Path` interface (``length``, ``pose``,
``curvature``, ``is_flyable``, ``params``) and the scenario's own data, by dense
sampling; it uses neither the planner's report nor ``planners/safety.py``, and it
computes threat distances itself from the threats' fields.

What it checks (thesis ch. 4-5):
- endpoints equal to the scenario's start and target poses;
- the paths are parametrized by arc length (the sampled polyline is never longer
  than ``length`` and converges to it) and the pose headings are the tangents of
  the positions;
- equal arrival times ``length_i / speed_i`` (relative ``rtol``);
- flyable: ``is_flyable`` plus sampled curvature, the mean curvature between
  samples from the heading change (which a curvature bound bounds), and the
  three-point curvature of the positions;
- separation at equal time everywhere >= the sum of the safety radii (sampled on
  a common time grid, refined at the minimum); crossings and their arc-length
  differences (eq. 4.2.5) and the geometric minimum (eq. 4.2.1) are reported;
- clearance of every known threat >= the UAV's safety radius;
- a waypoint in ``params`` is rebuilt by ``waypoint_pose`` from the recorded
  offsets and lies on the path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from independent import threat_distance  # signed: negative inside, from the shapes' fields
from scipy.optimize import minimize_scalar
from unison.planners.waypoints import waypoint_pose


@dataclass
class Verdict:
    ok: bool
    failures: list[str] = field(default_factory=list)
    figures: dict = field(default_factory=dict)

    def __str__(self) -> str:
        return "ok" if self.ok else "; ".join(self.failures[:8])


def _angle_diff(a, b):
    return np.abs((np.asarray(a) - np.asarray(b) + math.pi) % (2 * math.pi) - math.pi)


def _refine_min(fun, t: np.ndarray, k: int) -> float:
    """Refine a sampled minimum of ``fun`` at index ``k`` by a bounded 1-D search."""
    a, b = t[max(k - 1, 0)], t[min(k + 1, len(t) - 1)]
    best = float(fun(t[k]))
    if b > a:
        r = minimize_scalar(fun, bounds=(a, b), method="bounded",
                            options={"xatol": 1e-10 * max(1.0, b), "maxiter": 200})
        best = min(best, float(r.fun))
    return best


def _check_path(i, p, uav, dim, n, fails, figs, check_climb=True):
    L = p.length
    s = np.linspace(0.0, L, n)
    pose = p.pose(s)
    pos = pose[:, :dim]
    start = np.asarray(list(uav.start), float)
    target = np.asarray(list(uav.target), float)
    scale = max(1.0, float(np.max(np.abs(pos))))
    # endpoints
    for name, q, want in (("start", pose[0], start), ("target", pose[-1], target)):
        e_pos = float(np.linalg.norm(q[:dim] - want[:dim]))
        ang = slice(dim, None) if check_climb else slice(dim, dim + 1)
        e_ang = float(np.max(_angle_diff(q[ang], want[ang])))
        if e_pos > 1e-6 * scale or e_ang > 1e-6:
            fails.append(f"UAV {i}: {name} off by {e_pos:.3g} (position), {e_ang:.3g} (angle)")
    # arc-length parametrization: a polyline through points of a curve is never
    # longer than the curve, and its deficit shrinks like h^2
    seg = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    poly = float(seg.sum())
    figs[f"uav{i}_polyline_error"] = (L - poly) / L if L > 0 else 0.0
    if poly > L * (1 + 1e-9) + 1e-12 or (L > 0 and (L - poly) / L > 1e-4):
        fails.append(f"UAV {i}: sampled length {poly:.9g} against claimed {L:.9g}")
    # pose headings are the tangents of the positions
    d = np.diff(pos, axis=0)
    ok = seg > 1e-9
    mid = p.pose(0.5 * (s[1:] + s[:-1]))
    if dim == 2:
        chord_dir = np.arctan2(d[:, 1], d[:, 0])
        tan_err = _angle_diff(chord_dir, mid[:, 2])[ok]
    else:
        tang = np.column_stack([np.cos(mid[:, 4]) * np.cos(mid[:, 3]),
                                np.cos(mid[:, 4]) * np.sin(mid[:, 3]), np.sin(mid[:, 4])])
        u = d / np.maximum(seg, 1e-300)[:, None]
        tan_err = np.arccos(np.clip(np.sum(u * tang, axis=1), -1, 1))[ok]
    # at a curvature jump the chord turns away from the mid-sample tangent by up
    # to about kappa h / 8; a wrong heading is off by far more than kappa h
    h = L / (n - 1)
    if tan_err.size and float(tan_err.max()) > uav.limits.kappa_max * h + 1e-9:
        fails.append(f"UAV {i}: heading differs from the tangent by {tan_err.max():.3g} rad")
    # flyable
    lim = uav.limits
    kmax = lim.kappa_max
    if not p.is_flyable(lim):
        fails.append(f"UAV {i}: is_flyable is False")
    kap = np.abs(p.curvature(s))
    if float(kap.max()) > kmax * (1 + 1e-9) + 1e-12:
        fails.append(f"UAV {i}: sampled curvature {kap.max():.9g} > {kmax:.9g}")
    if dim == 2:
        turn = np.abs(np.diff(np.unwrap(pose[:, 2])))
    else:
        tang = np.column_stack([np.cos(pose[:, 4]) * np.cos(pose[:, 3]),
                                np.cos(pose[:, 4]) * np.sin(pose[:, 3]), np.sin(pose[:, 4])])
        turn = np.arccos(np.clip(np.sum(tang[1:] * tang[:-1], axis=1), -1, 1))
    ds = np.diff(s)
    mean_k = turn[ds > 0] / ds[ds > 0]
    figs[f"uav{i}_max_mean_curvature"] = float(mean_k.max()) if mean_k.size else 0.0
    if mean_k.size and float(mean_k.max()) > kmax * (1 + 1e-6) + 1e-9:
        fails.append(f"UAV {i}: heading turns at {mean_k.max():.9g} per unit length > {kmax:.9g}")
    # three-point (Menger) curvature of the positions, a purely geometric check
    a, b = pos[1:-1] - pos[:-2], pos[2:] - pos[1:-1]
    c = pos[2:] - pos[:-2]
    if dim == 2:
        cross = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    else:
        cross = np.linalg.norm(np.cross(a, b), axis=1)
    den = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) * np.linalg.norm(c, axis=1)
    good = den > 1e-15
    menger = 2 * cross[good] / den[good]
    if menger.size and float(menger.max()) > kmax * 1.02 + 1e-6:
        fails.append(f"UAV {i}: three-point curvature {menger.max():.6g} > {kmax:.6g}")
    if dim == 3:
        if lim.climb_max is not None and float(np.max(np.abs(pose[:, 4]))) > lim.climb_max + 1e-9:
            fails.append(f"UAV {i}: climb {np.max(np.abs(pose[:, 4])):.6g} > {lim.climb_max}")
        if lim.tau_max is not None:
            tau = np.abs(p.torsion(s))
            if float(tau.max()) > lim.tau_max * (1 + 1e-9) + 1e-12:
                fails.append(f"UAV {i}: torsion {tau.max():.6g} > {lim.tau_max}")
    # a recorded waypoint is the one waypoint_pose rebuilds, and the path goes through it
    par = p.params
    if "waypoint" in par:
        if "waypoint_offset" not in par or (dim == 3 and "waypoint_vertical" not in par):
            fails.append(f"UAV {i}: waypoint without its offsets in params")
        else:
            wp = np.asarray(waypoint_pose(uav.start, uav.target, par["waypoint_offset"], dim,
                                          par.get("waypoint_vertical", 0.0)))
            if float(np.max(np.abs(wp - np.asarray(par["waypoint"], float)))) > 1e-9 * scale:
                fails.append(f"UAV {i}: params waypoint is not waypoint_pose of its offsets")
            gap = float(np.min(np.linalg.norm(pos - wp[:dim], axis=1)))
            if gap > 2 * L / (n - 1) + 1e-9:
                fails.append(f"UAV {i}: the path misses its waypoint by {gap:.3g}")


def verify_plan(plan, scenario, *, rtol: float = 1e-9, n: int = 2001,
                sep_tol: float = 1e-6, check_climb: bool = True) -> Verdict:
    """Check ``plan`` against ``scenario``; returns a :class:`Verdict`.

    ``check_climb=False`` leaves the endpoint flight-path angles out of the
    endpoint test, for a family that documents it flies its own constant climb
    angle (the Dubins airplane)."""
    fails: list[str] = []
    figs: dict = {}
    uavs = scenario.uavs
    dim = scenario.dim
    paths = plan.paths
    if len(paths) != len(uavs) or any(p is None for p in paths):
        return Verdict(False, ["plan does not have one path per UAV"], figs)
    speeds = np.array([float(u.speed) for u in uavs])
    lengths = np.array([p.length for p in paths])
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        return Verdict(False, [f"non-finite or non-positive lengths {lengths}"], figs)
    times = lengths / speeds
    T = float(times.max())
    figs["arrival_time"] = T
    figs["time_spread"] = float(times.max() - times.min()) / T
    if figs["time_spread"] > 2 * rtol:
        fails.append(f"arrival times differ by {figs['time_spread']:.3g} (relative) > {rtol}")
    if abs(plan.arrival_time - T) > 2 * rtol * T:
        fails.append(f"plan.arrival_time {plan.arrival_time!r} against paths' {T!r}")
    for i, (p, u) in enumerate(zip(paths, uavs)):
        if p.dim != dim:
            fails.append(f"UAV {i}: path is {p.dim}D in a {dim}D scenario")
            continue
        _check_path(i, p, u, dim, max(n, int(p.length / 0.02) + 1), fails, figs, check_climb)
    # separation at equal time, on a common time grid
    nt = max(n, int(T * speeds.max() / 0.02) + 1)
    t = np.linspace(0.0, T, nt)
    pos = np.stack([p.positions(np.minimum(v * t, p.length)) for p, v in zip(paths, speeds)])
    radii = [float(u.safety_radius) for u in uavs]
    seps = {}
    for i in range(len(paths)):
        for j in range(i + 1, len(paths)):
            d = np.linalg.norm(pos[i] - pos[j], axis=1)
            k = int(np.argmin(d))

            def dist(tt, i=i, j=j):
                a = paths[i].positions(min(speeds[i] * tt, paths[i].length))[0]
                b = paths[j].positions(min(speeds[j] * tt, paths[j].length))[0]
                return float(np.linalg.norm(a - b))

            dmin = _refine_min(dist, t, k)
            req = radii[i] + radii[j]
            seps[(i, j)] = dmin
            if dmin < req - sep_tol:
                fails.append(f"UAVs {i},{j}: separation {dmin:.6g} < {req:.6g} "
                             f"at t={t[k]:.4g}")
    figs["separations"] = seps
    figs["crossings"] = crossings(paths) if dim == 2 else {}
    # threat clearance, known threats only (pop-up threats are not the planner's to know)
    clear = {}
    for ti, th in enumerate(scenario.threats):
        if not getattr(th, "known", True):
            continue
        for i, p in enumerate(paths):
            s = np.linspace(0.0, p.length, max(n, int(p.length / 0.02) + 1))
            dd = threat_distance(th, p.positions(s))
            k = int(np.argmin(dd))

            def f(ss, p=p, th=th):
                return float(threat_distance(th, p.positions(ss))[0])

            c = _refine_min(f, s, k) - radii[i]
            clear[(i, ti)] = c
            if c < -sep_tol:
                fails.append(f"UAV {i}: meets threat {ti} (clearance {c:.4g})")
    figs["threat_clearance"] = clear
    return Verdict(not fails, fails, figs)


def crossings(paths, n: int = 250) -> dict:
    """Planar crossings of each pair of polylines, with ``|s_a - s_b|`` (eq. 4.2.5)."""
    out = {}
    samples = []
    for p in paths:
        s = np.linspace(0.0, p.length, n)
        samples.append((s, p.positions(s)))
    for i in range(len(paths)):
        for j in range(i + 1, len(paths)):
            (sa, A), (sb, B) = samples[i], samples[j]
            p0, r = A[:-1, None, :], (A[1:] - A[:-1])[:, None, :]
            q0, w = B[None, :-1, :], (B[1:] - B[:-1])[None, :, :]
            den = r[..., 0] * w[..., 1] - r[..., 1] * w[..., 0]
            qp = q0 - p0
            with np.errstate(divide="ignore", invalid="ignore"):
                ta = (qp[..., 0] * w[..., 1] - qp[..., 1] * w[..., 0]) / den
                tb = (qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]) / den
            hit = (np.abs(den) > 1e-15) & (ta >= 0) & (ta < 1) & (tb >= 0) & (tb < 1)
            ia, ib = np.nonzero(hit)
            found = []
            for a, b in zip(ia, ib):
                s_a = sa[a] + ta[a, b] * (sa[a + 1] - sa[a])
                s_b = sb[b] + tb[a, b] * (sb[b + 1] - sb[b])
                found.append((float(s_a), float(s_b), abs(float(s_a - s_b))))
            if found:
                out[(i, j)] = found
    return out
