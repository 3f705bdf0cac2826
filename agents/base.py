"""The one interface every policy offers: ``reset(env, observations)`` then
``act(observations) -> actions``, so evaluation loops never branch on the kind of
agent."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np


class Agent(ABC):
    """A policy for every live agent of a PettingZoo parallel env.

    ``reset`` is called once per episode, right after ``env.reset``; ``act`` once
    per step with the observations of the live agents, and returns one action
    per agent it was given.
    """

    name: str = "agent"

    def reset(self, env: Any, observations: dict[str, np.ndarray],
              infos: dict[str, dict] | None = None) -> None:
        """Start of an episode (default: nothing to prepare)."""
        return None

    @abstractmethod
    def act(self, observations: dict[str, np.ndarray]) -> dict[str, Any]:
        """Actions for the agents in ``observations``."""


def run_episode(env: Any, agent: Agent, seed: int | None = None,
                options: dict | None = None) -> dict[str, Any]:
    """Play one episode of ``env`` with ``agent``; returns the summed return per
    agent, the number of steps, each agent's last infos and the env's episode
    ``summary`` (None if the env gives none)."""
    obs, infos = env.reset(seed=seed, options=options)
    agent.reset(env, obs, infos)
    returns = dict.fromkeys(env.possible_agents, 0.0)
    last_infos: dict[str, dict] = dict(infos)
    steps = 0
    max_steps = 10 * int(getattr(env, "max_steps", 10_000)) + 10
    while env.agents:
        if steps >= max_steps:
            raise RuntimeError(f"episode did not end within {max_steps} steps")
        actions = agent.act(obs)
        obs, rewards, terms, truncs, infos = env.step(actions)
        for a, r in rewards.items():
            returns[a] += float(r)
        last_infos.update(infos)
        steps += 1
    summary = next((i["summary"] for i in last_infos.values() if "summary" in i), None)
    return {"returns": returns, "steps": steps, "infos": last_infos, "summary": summary}
