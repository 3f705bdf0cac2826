"""Policies that act in the environment: keep the plan, the planner baseline, random,
SB3-loaded.

Every agent offers ``reset(env, observations, infos)`` and ``act(observations) ->
actions`` (:class:`~unison.agents.base.Agent`), so evaluation never branches on the
kind of agent; :func:`~unison.agents.base.run_episode` plays one episode.
"""

from .base import Agent, run_episode
from .keep_agent import KeepAgent
from .planner_agent import PlannerAgent, PlannerAgentConfig
from .random_agent import RandomAgent
from .sb3_agent import SB3Agent

__all__ = ["Agent", "KeepAgent", "PlannerAgent", "PlannerAgentConfig", "RandomAgent", "SB3Agent",
           "run_episode"]
