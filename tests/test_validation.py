"""The shared input checks of planners/base.py."""

import numpy as np
import pytest
from unison.envs import EnvConfig
from unison.planners.base import check_int


@pytest.mark.parametrize("value, want", [(3, 3), (np.int64(4), 4), (5.0, 5), (0, 0)])
def test_check_int_accepts_integers(value, want):
    v = check_int("n", value, 0)
    assert v == want and type(v) is int


@pytest.mark.parametrize("value", [True, 2.5, float("nan"), float("inf"), "x", None, -1, 11])
def test_check_int_names_the_argument_and_the_range(value):
    with pytest.raises(ValueError, match=r"n_things must be an integer in \[0, 10\]"):
        check_int("n_things", value, 0, 10)


def test_env_config_and_generator_use_it():
    from unison.planners import scenarios

    assert EnvConfig(n_uavs=4.0).n_uavs == 4
    with pytest.raises(ValueError, match="max_steps must be an integer >= 1"):
        EnvConfig(max_steps=0)
    with pytest.raises(ValueError, match="n_uavs must be an integer in"):
        scenarios.generate(True)
