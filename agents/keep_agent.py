"""Keeping the plan: the zero of every return (the env's reward is the planner's
cost minus the policy's, so flying the planner's plan unchanged scores 0)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .base import Agent


class KeepAgent(Agent):
    """Every live UAV keeps the path it flies, in any action mode and reference.

    The keep action is ``0`` in discrete mode; in continuous mode it is a gate of
    -1 with absolute actions and the zero vector with route actions; with
    residual actions (``action_reference="planner"``) keeping means overriding
    the planner, so there the agent sends the residual that closes the gate.

    Example:
        >>> from unison.envs import parallel_env
        >>> from unison.agents import KeepAgent
        >>> from unison.agents.base import run_episode
        >>> env = parallel_env(n_uavs=2, threats="popup", n_threats=2)
        >>> result = run_episode(env, KeepAgent(), seed=0)
        >>> sum(result["returns"].values())
        0.0
    """

    name = "keep"

    def __init__(self) -> None:
        self._keep: dict[str, Any] = {}

    def reset(self, env, observations, infos=None) -> None:
        self._keep = {a: env.keep_action(a) for a in env.possible_agents}

    def act(self, observations: dict[str, np.ndarray]) -> dict[str, Any]:
        if not self._keep:
            raise RuntimeError("call reset(env, observations) before act()")
        return {a: self._keep[a] for a in observations}
