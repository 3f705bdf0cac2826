"""A stable-baselines3 ``VecEnv`` over PettingZoo parallel envs, with parameter sharing.

Each copy of the parallel env contributes one sub-env per agent slot, so a VecEnv
of ``n_copies`` envs with ``N`` agents has ``n_copies * N`` sub-envs and one shared
policy acts for every UAV.

Why not SuperSuit: its released ``pettingzoo_env_to_vec_env_v1`` +
``concat_vec_envs_v1`` crash when SB3 seeds them, ``black_death`` ends episodes
one step late, and ``TimeLimit.truncated`` is never set, so SB3 would not
bootstrap at truncation.

Agents that finish early (a UAV that has arrived leaves ``env.agents``): the
slot reports ``done=True`` once, with ``terminal_observation`` and the agent's
``episode`` statistics; until the whole env episode ends it then yields *dead
steps*: a zero observation, zero reward and ``done=True`` with
``info["active"] = False``. Each dead step is a one-step episode of return 0,
so GAE never carries value across it into a live trajectory, and its
advantage stays near zero (the value of the zero observation is learned to be
0); no ``episode`` entry is emitted for it, so the logged returns are those of
real agent episodes. When every agent of a copy is done, the copy resets and
all of its slots start the new episode together.

Example:
    >>> from unison.envs import parallel_env
    >>> from unison.envs.sb3 import ParallelVecEnv
    >>> venv = ParallelVecEnv([lambda: parallel_env(n_uavs=2)] * 2)
    >>> venv.num_envs
    4
    >>> obs = venv.reset()
    >>> obs.shape[0]
    4
    >>> venv.close()
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pettingzoo import ParallelEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn


class ParallelVecEnv(VecEnv):
    """Parameter-sharing SB3 VecEnv over copies of a PettingZoo ``ParallelEnv``.

    Args:
        env_fns: one constructor per env copy; all copies must have the same
            ``possible_agents`` and every agent the same observation and action
            space (homogeneous agents, as parameter sharing requires).
    """

    def __init__(self, env_fns: Sequence[Callable[[], ParallelEnv]]):
        if len(env_fns) == 0:
            raise ValueError("env_fns must contain at least one env constructor")
        self.par_envs = [fn() for fn in env_fns]
        first = self.par_envs[0]
        self.slot_agents = list(first.possible_agents)
        if not self.slot_agents:
            raise ValueError("the parallel env has no possible_agents")
        obs_space = first.observation_space(self.slot_agents[0])
        act_space = first.action_space(self.slot_agents[0])
        for k, e in enumerate(self.par_envs):
            if list(e.possible_agents) != self.slot_agents:
                raise ValueError(f"env_fns[{k}] has other possible_agents than env_fns[0]")
            for a in self.slot_agents:
                if e.observation_space(a) != obs_space or e.action_space(a) != act_space:
                    raise ValueError(
                        f"agent {a!r} of env_fns[{k}] has another space than "
                        f"{self.slot_agents[0]!r}: parameter sharing needs homogeneous agents")
        self.n_agents = len(self.slot_agents)
        self.n_copies = len(self.par_envs)
        self.render_mode = getattr(first, "render_mode", None)
        super().__init__(self.n_copies * self.n_agents, obs_space, act_space)
        self._obs = np.zeros((self.num_envs, *obs_space.shape), dtype=obs_space.dtype)
        self._live = np.zeros((self.n_copies, self.n_agents), dtype=bool)
        self._returns = np.zeros((self.n_copies, self.n_agents))
        self._lengths = np.zeros((self.n_copies, self.n_agents), dtype=int)
        self._actions: np.ndarray | None = None

    # -- helpers -----------------------------------------------------------------------

    def _slot(self, copy: int, j: int) -> int:
        return copy * self.n_agents + j

    def _reset_copy(self, copy: int, seed: int | None, options: dict | None) -> list[dict]:
        obs, infos = self.par_envs[copy].reset(seed=seed, options=options or None)
        self._live[copy] = False
        self._returns[copy] = 0.0
        self._lengths[copy] = 0
        out = []
        for j, a in enumerate(self.slot_agents):
            i = self._slot(copy, j)
            if a in obs:
                self._obs[i] = obs[a]
                self._live[copy, j] = True
            else:
                self._obs[i] = 0
            out.append(dict(infos.get(a, {})))
        return out

    # -- VecEnv API --------------------------------------------------------------------

    def reset(self):
        for c in range(self.n_copies):
            seed = self._seeds[self._slot(c, 0)]
            infos = self._reset_copy(c, seed, self._options[self._slot(c, 0)])
            for j, info in enumerate(infos):
                self.reset_infos[self._slot(c, j)] = info
        self._reset_seeds()
        self._reset_options()
        return self._obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait called before step_async")
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for c, env in enumerate(self.par_envs):
            live = [j for j in range(self.n_agents) if self._live[c, j]]
            acts = {self.slot_agents[j]: self._actions[self._slot(c, j)] for j in live}
            obs, rew, term, trunc, inf = env.step(acts)
            for j in range(self.n_agents):
                i = self._slot(c, j)
                a = self.slot_agents[j]
                if not self._live[c, j]:
                    # Dead step: a neutral one-step episode (see the module docstring).
                    self._obs[i] = 0
                    dones[i] = True
                    infos[i] = {"active": False, "terminal_observation": self._obs[i].copy()}
                    continue
                r = float(rew.get(a, 0.0))
                t, u = bool(term.get(a, False)), bool(trunc.get(a, False))
                rewards[i] = r
                self._returns[c, j] += r
                self._lengths[c, j] += 1
                info = dict(inf.get(a, {}))
                info["active"] = True
                if a in obs:
                    self._obs[i] = obs[a]
                if t or u:
                    dones[i] = True
                    info["terminal_observation"] = self._obs[i].copy()
                    info["TimeLimit.truncated"] = u and not t
                    info["episode"] = {"r": float(self._returns[c, j]),
                                       "l": int(self._lengths[c, j])}
                    self._live[c, j] = False
                infos[i] = info
            if not env.agents or not self._live[c].any():
                reset_infos = self._reset_copy(c, None, None)
                for j, ri in enumerate(reset_infos):
                    self.reset_infos[self._slot(c, j)] = ri
        return self._obs.copy(), rewards, dones, infos

    def close(self) -> None:
        for e in self.par_envs:
            e.close()

    def _indices(self, indices) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.par_envs[i // self.n_agents], attr_name)
                for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for c in sorted({i // self.n_agents for i in self._indices(indices)}):
            setattr(self.par_envs[c], attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs):
        return [getattr(self.par_envs[i // self.n_agents], method_name)(*method_args,
                                                                       **method_kwargs)
                for i in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [e.render() for e in self.par_envs]
