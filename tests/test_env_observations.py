"""Every observation column against its definition in ``envs/observations.py``'s
docstring, recomputed here one agent and one slot at a time from the world's
tables, the scenario and the threats' distance functions (not from the
observation model's arrays)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from unison.envs import parallel_env
from unison.envs.observations import BOUND

B = BOUND


def _expected(env, agent: str) -> np.ndarray:
    w, sc = env.world, env.scenario
    d = env.config.dim
    i = env.agent_name_mapping[agent]
    k = w.k
    pose, tgt = w.pose[k, i], np.array(list(sc.uavs[i].target))
    ws, l_ref, t_ref = env._entry["world_scale"], env.l_ref, env.t_ref
    v, r_min = sc.uavs[i].speed, sc.uavs[i].limits.r_min
    sr = sc.uavs[i].sensor_radius
    t = k * env.config.dt
    rel = pose[:d] - tgt[:d]
    th = tgt[d]
    own = [(math.cos(th) * rel[0] + math.sin(th) * rel[1]) / ws,
           (-math.sin(th) * rel[0] + math.cos(th) * rel[1]) / ws]
    if d == 3:
        own.append(rel[2] / ws)
    own += [math.cos(pose[d] - th), math.sin(pose[d] - th)]
    if d == 3:
        own.append(math.sin(pose[4]))
    rem = w.remaining[k, i]
    own += [rem / l_ref, (t + rem / v - t_ref) / t_ref, w.kappa[k, i] * r_min, t / t_ref]
    h = pose[d]
    c, s = math.cos(h), math.sin(h)

    def frame(p):
        q = [(c * p[0] + s * p[1]) / sr, (-s * p[0] + c * p[1]) / sr]
        return q + ([p[2] / sr] if d == 3 else [])

    nbs = []
    for j in range(sc.n_uavs):
        if j != i:
            dist = float(np.linalg.norm(w.pose[k, j, :d] - pose[:d]))
            if dist <= sr:
                nbs.append((dist, j))
    nbs.sort()
    rows = []
    for _, j in nbs[: env.config.k_neighbours]:
        o = w.pose[k, j]
        rows.append([1.0, *frame(o[:d] - pose[:d]), math.cos(o[d] - h), math.sin(o[d] - h),
                     (w.arrival_time[j] - t_ref) / t_ref])
    width = 1 + d + 2 + 1
    nb = [x for r in rows for x in r] + [0.0] * width * (env.config.k_neighbours - len(rows))
    ths = []
    for q, threat in enumerate(sc.threats):
        if w.visible[q]:
            dist = float(threat.distance(pose[None, :d])[0])
            if dist <= sr:
                ths.append((dist, q))
    ths.sort()
    rows = []
    for dist, q in ths[: env.config.m_threats]:
        lo, hi = (np.asarray(a, dtype=float) for a in sc.threats[q].aabb())
        rows.append([1.0, dist / sr, *frame(0.5 * (lo + hi) - pose[:d]),
                     *(0.5 * (hi - lo) / sr)])
    tw = 2 + 2 * d
    tb = [x for r in rows for x in r] + [0.0] * tw * (env.config.m_threats - len(rows))
    out = own + nb + tb
    if env.config.path_observations:
        out += _expected_path(env, i, [j for _, j in nbs[: env.config.k_neighbours]],
                              [q for _, q in ths[: env.config.m_threats]])
    return np.array(out)


def _positions(env, j: int, rows: np.ndarray) -> np.ndarray:
    """UAV j's positions at steps ``rows``, from its path object (not the tables)."""
    w = env.world
    path = w.paths[j]
    s = (rows - w.path_step[j]) * w.speeds[j] * env.config.dt
    return path.positions(np.clip(s, 0.0, path.length))


def _expected_path(env, i: int, nb_slots: list[int], th_slots: list[int]) -> list[float]:
    """The path block (columns 3 on; the event flags are taken as given) of UAV i,
    from its and the others' path objects and the threats' distance functions."""
    w, sc, cfg = env.world, env.scenario, env.config
    k, n = w.k, sc.n_uavs
    sr, r_i = sc.uavs[i].sensor_radius, sc.uavs[i].safety_radius
    look = int(math.ceil(cfg.lookahead / cfg.dt - 1e-9))
    k_h = min(k + look, w.horizon)
    end = min(int(w.arrival_step[i]), w.horizon)
    rows = np.arange(k + 1, min(k_h, end) + 1)
    sepm = np.full(n, np.inf)
    first = None
    if rows.size:
        mine = _positions(env, i, rows)
        for j in range(n):
            if j == i:
                continue
            g = np.linalg.norm(mine - _positions(env, j, rows), axis=1) - (
                r_i + sc.uavs[j].safety_radius)
            sepm[j] = g.min()
            hit = np.flatnonzero(g < 0.0)
            if hit.size and (first is None or rows[hit[0]] < first):
                first = int(rows[hit[0]])
    thr = np.full(len(sc.threats), np.inf)
    pts = _positions(env, i, np.arange(k, end + 1))
    for q, threat in enumerate(sc.threats):
        if w.visible[q]:
            thr[q] = float(np.min(threat.distance(pts))) - r_i
    own = [thr.min() / sr if thr.size else np.inf, sepm.min() / sr,
           1.0 if first is None else (first - k) / max(k_h - k, 1)]
    nbv = [sepm[j] / sr for j in nb_slots] + [0.0] * (cfg.k_neighbours - len(nb_slots))
    thv = [thr[q] / sr for q in th_slots] + [0.0] * (cfg.m_threats - len(th_slots))
    return [math.nan] * 3 + own + nbv + thv


@pytest.mark.parametrize("family,dim", [("dubins", 2), ("ph", 2), ("dubins3d", 3)])
def test_every_column_matches_its_definition(family, dim):
    env = parallel_env(n_uavs=4, dim=dim, family=family, threats="mixed", n_threats=3,
                       sensor_radius=8.0)
    rng = np.random.default_rng(3)
    obs, _ = env.reset(seed=5)
    own = 8 if dim == 2 else 10
    width, tw, k = 1 + dim + 2 + 1, 2 + 2 * dim, env.config.k_neighbours
    seen = {"neighbours": 0, "threats": 0}
    for step in range(60):
        for a in env.agents:
            exp = _expected(env, a)
            lo, hi = env.observation_space(a).low, env.observation_space(a).high
            flags = slice(exp.size - (6 + k + env.config.m_threats), None)
            exp[flags][:3] = obs[a][flags][:3]  # the event flags: tested with the events
            # float32 observations of quantities up to BOUND: 1e-5 is a few ulps of them,
            # and the path sampled at the world's step points agrees to rounding
            np.testing.assert_allclose(obs[a], np.clip(exp, lo, hi), rtol=1e-5, atol=1e-5,
                                       err_msg=f"{family} step {step} {a}")
            seen["neighbours"] += int(exp[own:own + k * width:width].sum())
            seen["threats"] += int(exp[own + k * width::tw].sum())
        if not env.agents:
            break
        # replan now and then, so that windows of every length are observed
        shape = env.action_space(env.agents[0]).shape
        acts = {a: (rng.uniform(-1, 1, shape) if rng.random() < 0.3 else -np.ones(shape))
                for a in env.agents}
        obs, *_ = env.step(acts)
    # the case exercised the slots, not only the own block
    assert seen["neighbours"] > 0 and seen["threats"] > 0, seen
