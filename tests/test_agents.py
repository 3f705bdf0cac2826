"""Agents: the planner baseline, random, and the common act() interface."""

from __future__ import annotations

import numpy as np
import pytest
from unison.agents import PlannerAgent, RandomAgent, run_episode
from unison.envs import parallel_env


def _free_space_check(env, agent, seeds, min_ok_fraction=1.0, infeasible=()):
    """Every seed whose coordinated plan is ok: all arrive together at the plan's
    time, with no lost separation. At least ``min_ok_fraction`` of the plans ok
    among the seeds not in ``infeasible``; those must be reported as proven
    infeasible by the planner."""
    n_ok = 0
    for seed in seeds:
        r = run_episode(env, agent, seed=seed)
        s = r["summary"]
        ref = s["reference"]
        if seed in infeasible:
            assert not ref["ok"] and ref["reason"].startswith("no plan keeps UAVs"), \
                (seed, ref["reason"])
            continue
        if not ref["ok"]:
            continue
        n_ok += 1
        assert s["arrived"] == env.config.n_uavs, (seed, s)
        # The planner's own reference arrival time, and every UAV on it.
        assert s["spread"] < 1e-6, (seed, s["eta"])
        assert max(abs(t - ref["arrival_time"]) for t in s["arrival_times"]) < 1e-6
        assert s["collisions"] == 0 and s["intrusions"] == 0, (seed, s)
    n = len([s for s in seeds if s not in infeasible])
    assert n_ok >= min_ok_fraction * n, f"{n_ok} of {n} plans ok"


@pytest.mark.parametrize("family", ["dubins", "clothoid", "ph"])
def test_planner_baseline_free_space(family):
    env = parallel_env(n_uavs=3, family=family, threats="none")
    _free_space_check(env, PlannerAgent(env), range(4))


@pytest.mark.slow
@pytest.mark.parametrize("family", ["dubins", "clothoid", "ph"])
def test_planner_baseline_free_space_50_seeds(family):
    env = parallel_env(n_uavs=3, family=family, threats="none")
    # Every plan ok. The generator redraws a heading where the coordinator proves
    # that no clothoid turn keeps two UAVs apart (it used to leave 3 of these 50
    # seeds without any clothoid plan; tests/test_coordination.py keeps them).
    _free_space_check(env, PlannerAgent(env), range(50), min_ok_fraction=1.0)


@pytest.mark.slow
@pytest.mark.parametrize("family", ["dubins3d", "airplane", "ph3d"])
def test_planner_baseline_free_space_3d(family):
    env = parallel_env(n_uavs=3, dim=3, family=family, threats="none")
    _free_space_check(env, PlannerAgent(env), range(10), min_ok_fraction=1.0)


def test_planner_switches_from_shortest_to_the_plan():
    # Starting on each UAV's own shortest path, the first step's actions put every
    # UAV on the coordinated plan: arrival together, as in the planner's Plan.
    env = parallel_env(n_uavs=3, family="dubins", initial_plan="shortest")
    agent = PlannerAgent(env)
    for seed in range(3):
        s = run_episode(env, agent, seed=seed)["summary"]
        assert s["spread"] < 1e-6 and s["collisions"] == 0


def test_planner_replans_around_revealed_popups():
    env = parallel_env(n_uavs=3, family="dubins", threats="popup", n_threats=2)
    agent = PlannerAgent(env)
    for seed in range(3):
        s = run_episode(env, agent, seed=seed)["summary"]
        # The reference flies the plan unchanged into the pop-ups; the baseline
        # must not do worse on intrusions, and it must have replanned to do so.
        assert s["intrusions"] <= s["reference"]["intrusions"]
        if s["reference"]["intrusions"] > 0:
            assert sum(s["replans"]) > 0 and s["intrusions"] < s["reference"]["intrusions"]
        assert np.isfinite(s["spread"])


@pytest.mark.parametrize("family", ["dubins", "ph"])
def test_planner_in_discrete_mode(family):
    env = parallel_env(n_uavs=2, family=family, action_mode="discrete", threats="popup",
                       n_threats=1)
    agent = PlannerAgent(env)
    obs, infos = env.reset(seed=1)
    agent.reset(env, obs, infos)
    acts = agent.act(obs)
    assert all(env.action_space(a).contains(np.int64(v)) for a, v in acts.items())
    exercised = 0
    for seed in range(7):
        r = run_episode(env, agent, seed=seed)
        s = r["summary"]
        ref = s["reference"]["intrusions"]
        if ref == 0:
            continue
        exercised += 1
        # One pop-up threat in free space: the lattice holds a detour that clears
        # it, so the baseline must fly clear of it, with a spread the lattice's
        # coarse radii allow (the continuous baseline's is below 1e-6 s), and the
        # trade must pay: a positive return is beating the unchanged plan.
        assert sum(s["replans"]) > 0, (seed, s)
        assert s["intrusions"] == 0 and s["collisions"] == 0, (seed, s)
        assert s["arrived"] == 2 and s["spread"] < 1.0, (seed, s)
        assert sum(s["returns"]) > 0.0, (seed, s["returns"])
    # the reference flies into the pop-up on several of these seeds
    assert exercised >= 3


def test_random_agent_is_seeded_and_valid():
    env = parallel_env(n_uavs=3)
    obs, infos = env.reset(seed=0)
    a, b = RandomAgent(seed=5), RandomAgent(seed=5)
    a.reset(env, obs)
    b.reset(env, obs)
    xa, xb = a.act(obs), b.act(obs)
    assert set(xa) == set(obs)
    for k in xa:
        assert env.action_space(k).contains(xa[k])
        assert np.array_equal(xa[k], xb[k])
    with pytest.raises(RuntimeError, match="reset"):
        RandomAgent().act(obs)


def test_run_episode_matches_the_env_summary():
    env = parallel_env(n_uavs=2)
    r = run_episode(env, RandomAgent(seed=0), seed=3)
    assert r["summary"] is env.summary
    assert r["steps"] == env.summary["steps"]
    # The env's per-agent returns and the summed step rewards agree.
    for i, a in enumerate(env.possible_agents):
        assert r["returns"][a] == pytest.approx(env.summary["returns"][i], abs=1e-9)
