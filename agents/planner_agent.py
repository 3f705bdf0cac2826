"""The analytical planner as a policy: the scripted baseline of the environment.

The decision itself (the coordinated plan replayed, replanned around revealed
threats and predicted losses of separation) is
:class:`unison.envs.baseline.PlannerBaseline`, which the env also uses as the
reference of residual actions (``action_reference="planner"``); this module
makes it an :class:`~unison.agents.base.Agent`.
"""

from __future__ import annotations

from unison.envs.baseline import KEEP_CONTINUOUS_GATE, PlannerAgentConfig, PlannerBaseline

from .base import Agent

__all__ = ["KEEP_CONTINUOUS_GATE", "PlannerAgent", "PlannerAgentConfig"]


class PlannerAgent(PlannerBaseline, Agent):
    """The planner baseline as a policy (absolute actions, either decision mode).

    Args:
        env: the :class:`~unison.envs.SimultaneousArrivalEnv` it will act in (the
            agent is built once and used across resets).
        config: :class:`PlannerAgentConfig`.

    Example:
        >>> from unison.envs import parallel_env
        >>> from unison.agents import PlannerAgent
        >>> from unison.agents.base import run_episode
        >>> env = parallel_env(n_uavs=2)
        >>> result = run_episode(env, PlannerAgent(env), seed=0)
        >>> summary = next(iter(result["infos"].values()))["summary"]
        >>> summary["spread"] < 1e-6
        True
    """

    name = "planner"
