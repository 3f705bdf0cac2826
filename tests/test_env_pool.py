"""The scenario pool: a fixed set of generated scenarios, planned once."""

from __future__ import annotations

import pytest
from unison.envs import parallel_env


def test_pool_draws_only_its_seeds_and_reuses_plans():
    env = parallel_env(scenario_pool=3)
    seen = {}
    for s in range(12):
        _, infos = env.reset(seed=s)
        k = infos["uav_0"]["scenario_seed"]
        assert k in (0, 1, 2)
        if k in seen:
            assert env.plan is seen[k]  # cached, not replanned
        seen[k] = env.plan
    assert len(seen) >= 2


def test_pool_scenarios_are_the_generator_seeds():
    from unison.planners.scenarios import generate

    env = parallel_env(scenario_pool=2, n_uavs=3)
    _, infos = env.reset(seed=4)
    k = infos["uav_0"]["scenario_seed"]
    c = env.config
    sc = generate(3, dim=2, seed=k, n_threats=0, popup_fraction=0.0, kappa_max=c.kappa_max,
                  safety_radius=c.safety_radius, sensor_radius=c.sensor_radius, speed=c.speed)
    assert env.scenario == sc


@pytest.mark.parametrize("bad", [-1, 1.5, "x"])
def test_bad_pool_is_refused(bad):
    with pytest.raises(ValueError, match="scenario_pool"):
        parallel_env(scenario_pool=bad)
