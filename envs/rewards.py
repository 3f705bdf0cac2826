"""Reward terms. One agent's episode cost is

    C_i = w_separation * (steps in which UAV i is closer than R_i + R_j to some UAV j)
        + w_intrusion  * (steps in which UAV i's safety circle meets a threat)
        + w_replan     * (replans accepted for UAV i)
        + w_arrival    * |t_i - T_ref|                (seconds; T_ref: the planner's
                                                        common arrival time)
        + w_timeout    * [UAV i did not arrive]        (then t_i is the estimate
                                                        t_end + remaining / v_i)

and its reward is ``-(the per-step part)`` at every step, and
``C_ref_i - (the final part)`` on its last step (arrival, truncation, or the
collision termination), where ``C_ref_i`` is the same cost of the planner's plan
flown unchanged in the same scenario (computed at reset). The episode return is
therefore ``C_ref_i - C_i``: positive exactly when the policy did better than the
planner for that UAV, 0 for a policy that keeps the planner's plan.
"""

from __future__ import annotations

import numpy as np


def step_penalty(cfg, lost: np.ndarray, intruding: np.ndarray,
                 replanned: np.ndarray) -> np.ndarray:
    """Per-step cost per UAV (arrays of bool of the same shape)."""
    return (cfg.w_separation * lost + cfg.w_intrusion * intruding
            + cfg.w_replan * replanned)


def final_cost(cfg, arrived: np.ndarray, times: np.ndarray, t_ref: float) -> np.ndarray:
    """Arrival part of the cost: ``times`` are arrival times (or estimates for the
    UAVs that did not arrive)."""
    return cfg.w_arrival * np.abs(times - t_ref) + cfg.w_timeout * (~arrived)


def reference_costs(cfg, win, arrival_step: np.ndarray, arrival_time: np.ndarray,
                    t_ref: float, horizon: int, dt: float, remaining: np.ndarray,
                    speeds: np.ndarray) -> tuple[np.ndarray, dict]:
    """``C_ref`` per UAV from a keep-everything window of steps ``1 .. horizon``
    (:meth:`World.window`) of the plan, with the env's episode-end rules, and the
    plan's figures; ``remaining`` (horizon + 1, N) the world's remaining lengths.

    The episode ends at the first step where every UAV has arrived, at the horizon,
    or (``terminate_on_collision``) at the first step with a lost separation."""
    steps = np.arange(win.k0, win.k1)
    end = int(min(horizon, max(int(arrival_step.max()), 0)))
    collided_at = None
    if cfg.terminate_on_collision:
        hit = np.nonzero(win.pairs_lost > 0)[0]
        if hit.size and steps[hit[0]] <= end:
            collided_at = int(steps[hit[0]])
            end = collided_at
    upto = steps <= end
    cost = step_penalty(cfg, win.lost_any[upto], win.intruding[upto],
                        np.zeros_like(win.active[upto])).sum(axis=0)
    arrived = arrival_step <= end
    times = np.where(arrived, arrival_time, end * dt + remaining[end] / speeds)
    cost = cost + final_cost(cfg, arrived, times, t_ref)
    mind = win.min_distance[upto]
    figures = {
        "arrival_times": [float(t) if a else None for t, a in zip(arrival_time, arrived)],
        "eta": [float(t) for t in times],
        "spread": float(np.ptp(times)),
        "min_separation": float(mind.min()) if mind.size and np.isfinite(mind).any() else None,
        "collisions": int(win.pairs_lost[upto].sum()),
        "intrusions": int(win.intruding[upto].sum()),
        "steps": int(end),
        "collided_at_step": collided_at,
    }
    return cost, figures
