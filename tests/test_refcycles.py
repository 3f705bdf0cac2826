"""Paths are freed by reference counting alone.

An env under an untrained policy drops a path on about every other agent-step. A
path that refers to itself (a ``_leaves = (self,)`` attribute, a closure that
names itself) becomes garbage only the cycle collector frees, and its collections
then cost more than the env's own work (measured: 4 us of a 55 us step with
three Dubins UAVs, 9 us of 147 with ten). This test runs the env with the
collector off and asks it to find nothing afterwards."""

from __future__ import annotations

import gc

import numpy as np
import pytest
from unison.envs import parallel_env
from unison.planners.families import FAMILIES_2D

FAMILIES = ("dubins", "clothoid", "ph", "dubins3d", "airplane", "ph3d")


def _run(env, steps: int) -> None:
    space = env.action_space(env.possible_agents[0])
    for k in range(steps):
        if not env.agents:
            env.reset(seed=k % 3)
        env.step({a: space.sample() for a in env.agents})


@pytest.mark.parametrize("family", FAMILIES)
def test_random_replans_leave_no_cyclic_garbage(family):
    env = parallel_env(n_uavs=3, dim=2 if family in FAMILIES_2D else 3, family=family)
    # every seed _run resets to planned once (cached): the planner's root finding
    # (scipy's brentq wraps its function in a self-referring closure) stays out of
    # the count, which is about the paths the replans make
    for seed in (2, 1, 0):
        env.reset(seed=seed)
    for a in env.possible_agents:
        env.action_space(a).seed(1)
    _run(env, 50)  # first calls: compiled kernels load, caches fill
    enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        _run(env, 300)
        found = gc.collect()
    finally:
        if enabled:
            gc.enable()
    # it did replan (PH: 39 with these seeds, the others more)
    assert int(np.sum(getattr(env, "unwrapped", env)._replans)) > 25
    assert found == 0, f"{found} objects were only reachable through reference cycles"
