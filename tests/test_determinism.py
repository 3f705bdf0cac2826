"""Determinism: the same seed gives the same everything.

Two envs with one configuration, reset with one seed and driven by identically
seeded action generators, agree bit for bit over 1,000 steps (across episode
boundaries, where the env's own generator draws the next scenario); restoring the
env's RNG state replays the following episodes; neither numpy's global generator
nor Python's hash seed (checked in fresh interpreters) changes a plan or an
episode. Training with a fixed seed giving the same model twice is tested in
tests/test_training.py.
"""

from __future__ import annotations

import copy
import math
import os
import random
import subprocess
import sys
import warnings

import numpy as np
import pytest
from unison.envs import parallel_env
from unison.planners import plan
from unison.planners import scenarios as gen

CONFIGS = {
    "dubins": dict(family="dubins", threats="mixed", n_threats=2),
    "ph": dict(family="ph", threats="popup", n_threats=2),
    "airplane": dict(family="airplane", dim=3, threats="known", n_threats=1),
    "discrete": dict(family="clothoid", action_mode="discrete"),
}


def canon(x):
    """A hashable, exact image of a nested step result (floats by their bits)."""
    if isinstance(x, dict):
        return tuple(sorted((k, canon(v)) for k, v in x.items()))
    if isinstance(x, list | tuple):
        return tuple(canon(v) for v in x)
    if isinstance(x, np.ndarray):
        return (x.dtype.str, x.shape, x.tobytes())
    if isinstance(x, float | np.floating):
        return ("f", float(x).hex())
    if isinstance(x, np.integer):
        return int(x)
    return x


def drive(env, seed: int, steps: int, act_seed: int, p_act: float = 0.3) -> list:
    """``steps`` env steps from ``reset(seed)``, resetting without a seed at each
    episode end; actions from a generator seeded with ``act_seed``."""
    rng = np.random.default_rng(act_seed)
    spaces = {a: copy.deepcopy(env.action_space(a)) for a in env.possible_agents}
    for i, s in enumerate(spaces.values()):
        s.seed(act_seed + i)
    out = [canon(env.reset(seed=seed))]
    for _ in range(steps):
        if not env.agents:
            out.append(canon(env.reset()))
            continue
        acts = {a: (spaces[a].sample() if rng.random() < p_act else
                    (0 if env.config.action_mode == "discrete"
                     else -np.ones(spaces[a].shape, dtype=np.float32)))
                for a in env.agents}
        out.append(canon(env.step(acts)))
        out.append(canon(env.state()))
    return out


def make(name: str, **kw):
    return parallel_env(**{**CONFIGS[name], "max_steps": 40, "dt": 1.0, "scenario_pool": 3,
                           **kw})


def same_twice(name: str, steps: int) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = drive(make(name), seed=11, steps=steps, act_seed=5)
        b = drive(make(name), seed=11, steps=steps, act_seed=5)
    assert len(a) == len(b)
    first = next((k for k, (x, y) in enumerate(zip(a, b)) if x != y), None)
    assert first is None, f"runs diverge at record {first}"


def test_same_seed_same_everything_1000_steps():
    same_twice("dubins", 1000)


@pytest.mark.parametrize("name", [n for n in CONFIGS if n != "dubins"])
def test_same_seed_same_everything_200_steps(name):
    same_twice(name, 200)


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in CONFIGS if n != "dubins"])
def test_same_seed_same_everything_1000_steps_all(name):
    same_twice(name, 1000)


def test_different_seeds_differ():
    """The comparison above can fail: other seeds give other episodes."""
    a = drive(make("dubins", scenario_pool=0), seed=1, steps=50, act_seed=5)
    b = drive(make("dubins", scenario_pool=0), seed=2, steps=50, act_seed=5)
    assert a != b


def test_rng_state_save_and_restore_replays_episodes():
    env = make("dubins", scenario_pool=0)
    env.reset(seed=3)
    saved = copy.deepcopy(env.np_random.bit_generator.state)
    first = drive_on(env, 150)
    env.np_random.bit_generator.state = saved
    again = drive_on(env, 150)
    assert first == again
    # and through a Generator copy assigned back
    env.reset(seed=4)
    g = copy.deepcopy(env.np_random)
    first = drive_on(env, 80)
    env.np_random = g
    assert drive_on(env, 80) == first


def drive_on(env, steps: int) -> list:
    """Steps continuing from the env's current RNG state (reset without a seed)."""
    rng = np.random.default_rng(0)
    out = [canon(env.reset())]
    for _ in range(steps):
        if not env.agents:
            out.append(canon(env.reset()))
            continue
        acts = {}
        for a in env.agents:
            x = rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32)
            acts[a] = x
        out.append(canon(env.step(acts)))
    return out


def test_np_random_rejects_non_generators():
    env = make("dubins")
    for bad in (None, 3, {"state": 1}, np.random.RandomState(0)):
        with pytest.raises(ValueError, match="np_random"):
            env.np_random = bad


def test_global_random_state_does_not_matter():
    np.random.seed(1)
    random.seed(1)
    a = drive(make("ph"), seed=7, steps=200, act_seed=1)
    np.random.seed(999)
    random.seed(999)
    np.random.uniform(size=1000)
    b = drive(make("ph"), seed=7, steps=200, act_seed=1)
    assert a == b


def test_plan_and_generator_repeat():
    for seed in (0, 5):
        s1 = gen.generate(4, seed=seed, n_threats=2)
        s2 = gen.generate(4, seed=seed, n_threats=2)
        assert s1 == s2
        p1, p2 = plan(s1, "dubins"), plan(s2, "dubins")
        assert (p1.ok, p1.reason, p1.arrival_time.hex()) == (p2.ok, p2.reason,
                                                             p2.arrival_time.hex())
        for q1, q2 in zip(p1.paths, p2.paths):
            g = np.linspace(0.0, q1.length, 101)
            assert q1.params == q2.params
            assert np.array_equal(q1.pose(g), q2.pose(g))


_CHILD = r"""
import hashlib, json, sys, warnings
import numpy as np
from unison.envs import parallel_env
from unison.planners import plan
from unison.planners import scenarios as gen
warnings.simplefilter("ignore")
h = hashlib.sha256()
sc = gen.generate(4, seed=2, n_threats=2, popup_fraction=0.5)
for fam in ("dubins", "ph"):
    p = plan(sc, fam)
    h.update(repr((p.ok, p.reason, p.arrival_time)).encode())
    for q in p.paths:
        h.update(q.pose(np.linspace(0.0, q.length, 64)).tobytes())
env = parallel_env(family="clothoid", threats="mixed", n_threats=2, max_steps=40, dt=1.0)
rng = np.random.default_rng(0)
obs, _ = env.reset(seed=9)
for k in range(120):
    if not env.agents:
        obs, _ = env.reset()
    acts = {a: rng.uniform(-1, 1, env.action_space(a).shape) for a in env.agents}
    o, r, te, tr, inf = env.step(acts)
    for a in sorted(o):
        h.update(o[a].tobytes()); h.update(float(r[a]).hex().encode())
    h.update(json.dumps(inf, sort_keys=True, default=str).encode())
print(h.hexdigest())
"""


@pytest.mark.slow
def test_hash_seed_does_not_matter():
    """Set and dict iteration orders (PYTHONHASHSEED) must not reach a result."""
    digests = set()
    for hs in ("0", "1", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": hs}
        out = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True,
                             text=True, timeout=900, check=True)
        digests.add(out.stdout.strip())
    assert len(digests) == 1, digests


def test_digest_helper_is_sensitive():
    """canon distinguishes values that compare equal as floats but differ in bits."""
    assert canon(0.0) != canon(-0.0)
    assert canon(np.float32(1.0)) == canon(1.0)
    assert canon([math.nan]) == canon([math.nan])
