"""Pre-drawn actions for the benchmark and soak loops, so that a measured rate is
the env's and not the sampler's.

:class:`ActionMix` gives, for the live agents of one step, either uniformly
random actions from the action space (``replan_prob=None``: in continuous mode
the gate is open on about half of them) or a mix in which each agent-step
replans with probability ``replan_prob`` with a random action whose gate is open
(discrete: a non-zero index) and keeps its path otherwise.
"""

from __future__ import annotations

import copy

import numpy as np

__all__ = ["ActionMix"]


class ActionMix:
    """Actions for a loop over env steps; see the module docstring.

    ``space`` is one agent's action space (all agents share its shape), ``rng`` a
    ``numpy.random.Generator`` that seeds everything drawn (the same seed, the same
    actions); ``bank`` random actions are drawn once and reused.
    """

    def __init__(self, space, replan_prob: float | None, rng: np.random.Generator,
                 bank: int = 1024):
        if replan_prob is not None and not (isinstance(replan_prob, float | int)
                                            and 0.0 <= replan_prob <= 1.0):
            raise ValueError(f"replan_prob must be None or lie in [0, 1], got {replan_prob!r}")
        # a seeded copy of the space: the same rng gives the same actions in every
        # process, and the env's own space keeps its state
        space = copy.deepcopy(space)
        space.seed(int(rng.integers(2**31 - 1)))
        self.bank = np.array([space.sample() for _ in range(bank)])
        discrete = self.bank.ndim == 1
        self.random = replan_prob is None
        if not self.random:
            if discrete:
                self.bank = np.where(self.bank == 0, 1, self.bank)
            else:
                self.bank[:, 0] = 1.0
        self.bank = self.bank.astype(np.int64 if discrete else np.float32)
        self.keep = 0 if discrete else np.full(space.shape, -1.0, dtype=np.float32)
        self.prob = 1.0 if self.random else float(replan_prob)
        self._draws = rng.random(1 << 16)
        self._picks = rng.integers(0, len(self.bank), 1 << 16)
        self._q = 0
        self.replans = 0  # agent-steps given a bank action (every one when random)

    def actions(self, agents) -> dict:
        """One action per agent in ``agents``."""
        out = {}
        q, draws, picks, bank = self._q, self._draws, self._picks, self.bank
        for a in agents:
            q = (q + 1) & 0xFFFF
            if draws[q] < self.prob:
                out[a] = bank[picks[q]]
                self.replans += 1
            else:
                out[a] = self.keep
        self._q = q
        return out
