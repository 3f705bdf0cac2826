"""The parameter-sharing SB3 VecEnv adapter on a small hand-made ParallelEnv whose
agents finish at known, different steps, so every expected value is counted by hand."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo import ParallelEnv

pytest.importorskip("stable_baselines3")

from unison.envs.sb3 import ParallelVecEnv  # noqa: E402


class CountdownEnv(ParallelEnv):
    """Agent ``a_j`` terminates after ``j + 1`` steps; the episode is truncated at
    ``limit`` steps for whoever is left. Observation: [step, j, seed-derived value];
    reward: the action's first component plus 1."""

    metadata = {"name": "countdown_v0", "render_modes": []}

    def __init__(self, n=3, limit=10):
        self.possible_agents = [f"a_{j}" for j in range(n)]
        self.limit = limit
        self._obs_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.render_mode = None

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def _obs(self, a):
        return np.array([self.t, int(a[2:]), self.seed_value], dtype=np.float32)

    def reset(self, seed=None, options=None):
        self.seed_value = -1.0 if seed is None else float(seed)
        self.t = 0
        self.agents = list(self.possible_agents)
        return {a: self._obs(a) for a in self.agents}, {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        rew = {a: float(actions[a][0]) + 1.0 for a in self.agents}
        term = {a: self.t >= int(a[2:]) + 1 for a in self.agents}
        trunc = {a: (self.t >= self.limit) and not term[a] for a in self.agents}
        obs = {a: self._obs(a) for a in self.agents}
        infos = {a: {} for a in self.agents}
        self.agents = [a for a in self.agents if not (term[a] or trunc[a])]
        return obs, rew, term, trunc, infos


def test_layout_seeds_and_reset():
    venv = ParallelVecEnv([lambda: CountdownEnv(3)] * 2)
    assert venv.num_envs == 6
    venv.seed(100)
    obs = venv.reset()
    # slot = copy * n_agents + j; each copy is reset with the seed of its first slot.
    assert obs[:, 1].tolist() == [0, 1, 2, 0, 1, 2]
    assert obs[:, 2].tolist() == [100, 100, 100, 103, 103, 103]
    # Seeds are used once: the next reset is unseeded.
    assert venv.reset()[:, 2].tolist() == [-1] * 6


def test_early_finish_dead_steps_and_episode_stats():
    venv = ParallelVecEnv([lambda: CountdownEnv(3)])
    venv.reset()
    act = np.full((3, 2), 0.5, dtype=np.float32)
    # Step 1: a_0 terminates.
    obs, rew, done, info = venv.step(act)
    assert done.tolist() == [True, False, False]
    assert rew.tolist() == [1.5, 1.5, 1.5]
    assert info[0]["TimeLimit.truncated"] is False
    assert info[0]["episode"] == {"r": 1.5, "l": 1}
    assert info[0]["terminal_observation"][0] == 1
    # Step 2: a_0 is dead (zero obs, zero reward, done, inactive, no episode entry).
    obs, rew, done, info = venv.step(act)
    assert done.tolist() == [True, True, False]
    assert rew.tolist() == [0.0, 1.5, 1.5]
    assert info[0]["active"] is False and "episode" not in info[0]
    assert np.all(obs[0] == 0)
    assert info[1]["episode"] == {"r": 3.0, "l": 2}
    # Step 3: a_2 finishes; every agent is done, so the copy resets at once.
    obs, rew, done, info = venv.step(act)
    assert done.tolist() == [True, True, True]
    assert info[2]["episode"] == {"r": 4.5, "l": 3}
    assert obs[:, 0].tolist() == [0, 0, 0]  # fresh episode
    assert info[2]["terminal_observation"][0] == 3


def test_truncation_is_reported_for_bootstrapping():
    venv = ParallelVecEnv([lambda: CountdownEnv(3, limit=2)])
    venv.reset()
    act = np.zeros((3, 2), dtype=np.float32)
    venv.step(act)
    _, _, done, info = venv.step(act)
    # a_1 terminates at step 2 (not truncated); a_2 is cut by the limit.
    assert done.tolist() == [True, True, True]
    assert info[1]["TimeLimit.truncated"] is False
    assert info[2]["TimeLimit.truncated"] is True


def test_heterogeneous_spaces_are_refused():
    class Mixed(CountdownEnv):
        def action_space(self, agent):
            return spaces.Box(-1, 1, (2 if agent == "a_0" else 3,), np.float32)

    with pytest.raises(ValueError, match="homogeneous"):
        ParallelVecEnv([lambda: Mixed(2)])
    with pytest.raises(ValueError, match="env_fns"):
        ParallelVecEnv([])


def test_ppo_runs_and_is_reproducible():
    from stable_baselines3 import PPO

    def params(seed):
        venv = ParallelVecEnv([lambda: CountdownEnv(3)] * 2)
        model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=seed,
                    device="cpu")
        model.learn(256)
        return np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])

    a, b = params(7), params(7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, params(8))
