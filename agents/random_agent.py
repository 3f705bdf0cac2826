"""Uniformly random actions: the floor every learned policy must clear."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from .base import Agent


class RandomAgent(Agent):
    """Samples each live agent's action uniformly from its action space.

    Args:
        seed: seeds the agent's own generator, so that evaluations repeat.

    Example:
        >>> from unison.envs import parallel_env
        >>> env = parallel_env()
        >>> obs, infos = env.reset(seed=0)
        >>> agent = RandomAgent(seed=0)
        >>> agent.reset(env, obs)
        >>> sorted(agent.act(obs)) == sorted(obs)
        True
    """

    name = "random"

    def __init__(self, seed: int | None = None):
        self.seed = seed
        self._spaces: dict[str, Any] = {}
        self._rng = np.random.default_rng(seed)

    def reset(self, env, observations, infos=None) -> None:
        # Copies: the env hands out one space object per agent on every call, and
        # seeding it would couple this agent's draws to any other user of the env.
        self._spaces = {a: copy.deepcopy(env.action_space(a)) for a in env.possible_agents}
        for i, a in enumerate(env.possible_agents):
            self._spaces[a].seed(int(self._rng.integers(2**31 - 1)) + i)

    def act(self, observations):
        if not self._spaces:
            raise RuntimeError("call reset(env, observations) before act()")
        return {a: self._spaces[a].sample() for a in observations}
