"""The Ray RLlib example (scale-out). Runs only where Ray is installed (``.ci/rllib``
builds such a venv); the main suite skips this file.

One real training run (two PPO iterations, one remote env runner so that the env
factory and the policy mapping travel to another process as on a cluster) is
shared by the tests of the printed figures; the wrapper tests drive
``ParallelPettingZooEnv`` by hand with random actions.
"""

from __future__ import annotations

import contextlib
import io
import math
import re

import numpy as np
import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")

from unison.scripts import rllib_example as rx  # noqa: E402

MAX_STEPS = 30
BATCH = 120
ITER_LINE = re.compile(r"^iter (\d+): episode_return_mean=(\S+) env_steps=(\d+) "
                       r"\(total (\d+)\) episodes=(\d+) modules=(\S*) ")


@pytest.fixture(scope="module")
def run():
    """``main`` for two iterations: (exit code, the ``iter`` lines parsed)."""
    argv = ["--iterations", "2", "--max-steps", str(MAX_STEPS), "--train-batch-size",
            str(BATCH), "--minibatch-size", "40", "--num-epochs", "1", "--num-env-runners",
            "1", "--hidden", "16", "16", "--seed", "3"]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = rx.main(argv)
    lines = [m.groups() for m in map(ITER_LINE.match, out.getvalue().splitlines()) if m]
    return code, lines, out.getvalue()


def test_main_exits_zero_after_two_iterations(run):
    code, lines, text = run
    assert code == 0, text
    assert [int(g[0]) for g in lines] == [1, 2], text


def test_reported_figures_finite_and_consistent(run):
    _, lines, text = run
    total = 0
    for it, ret, steps, lifetime, episodes, _ in lines:
        assert math.isfinite(float(ret)), text
        # RLlib samples at least the train batch per iteration, and the lifetime count
        # is the running sum of the per-iteration counts
        assert int(steps) >= BATCH
        total += int(steps)
        assert int(lifetime) == total
        # an episode lasts at most MAX_STEPS env steps, so BATCH steps sampled from a
        # fresh start close at least BATCH // MAX_STEPS of them; later iterations at
        # least one less (one may have begun in the previous iteration)
        least = BATCH // MAX_STEPS - (0 if it == "1" else 1)
        assert int(episodes) >= least, text


def test_training_updated_only_the_shared_module(run):
    _, lines, text = run
    assert [g[5] for g in lines] == [rx.MODULE_ID] * 2, text


def test_config_shares_one_module():
    cfg = rx.build_config({"n_uavs": 3, "max_steps": MAX_STEPS})
    assert set(cfg.policies) == {rx.MODULE_ID}
    assert set(cfg.policies_to_train) == {rx.MODULE_ID}
    for aid in ("uav_0", "uav_1", "uav_2", "uav_17"):
        assert cfg.policy_mapping_fn(aid, None) == rx.MODULE_ID
    assert cfg.train_batch_size_per_learner == rx.RLlibSetup().train_batch_size


def _rollout(wrapped, rng, limit):
    """Random actions through the wrapper until ``__all__``; returns the step count
    and the last terminated/truncated dicts."""
    obs, _ = wrapped.reset(seed=int(rng.integers(1 << 30)))
    for k in range(1, limit + 1):
        acts = {a: wrapped.action_space[a].sample() for a in obs}
        obs, rew, term, trunc, _ = wrapped.step(acts)
        for a, o in obs.items():
            assert wrapped.observation_space[a].contains(o), a
        assert all(math.isfinite(r) for r in rew.values())
        if term["__all__"] or trunc["__all__"]:
            return k, term, trunc
        # until the end RLlib's wrapper must see some agent still flying
        assert wrapped.par_env.agents
    return limit + 1, term, trunc


def test_wrapper_episodes_end_with_all_flags():
    n, max_steps = 3, 25
    wrapped = rx.env_creator({"n_uavs": n, "max_steps": max_steps})
    ids = {f"uav_{i}" for i in range(n)}
    assert set(wrapped.observation_space.keys()) == ids
    assert set(wrapped.action_space.keys()) == ids
    rng = np.random.default_rng(7)
    for _ in range(3):
        k, term, trunc = _rollout(wrapped, rng, max_steps + 5)
        # the episode ends by the horizon, and when it ends no agent is left alive
        assert k <= max_steps
        assert wrapped.par_env.agents == []
        if k == max_steps and not term["__all__"]:
            assert all(trunc[a] for a in trunc if a != "__all__")
    wrapped.close()


def test_render_through_par_env():
    w, h = 160, 120
    wrapped = rx.env_creator({"n_uavs": 3, "max_steps": 20, "render_mode": "rgb_array",
                              "render_size": (w, h)})
    obs, _ = wrapped.reset(seed=1)
    wrapped.step({a: wrapped.action_space[a].sample() for a in obs})
    img = wrapped.par_env.render()
    assert isinstance(img, np.ndarray)
    assert img.dtype == np.uint8 and img.shape == (h, w, 3)
    # something is drawn: not a blank canvas
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 2
    wrapped.close()


@pytest.mark.parametrize("kw, word", [
    ({"iterations": 0}, "iterations"),
    ({"minibatch_size": 500, "train_batch_size": 100}, "minibatch_size"),
    ({"gamma": 1.5}, "gamma"),
    ({"hidden": ()}, "hidden"),
    ({"lr": float("nan")}, "lr"),
])
def test_setup_rejects_bad_values(kw, word):
    with pytest.raises(ValueError, match=word):
        rx.RLlibSetup(**kw)


def test_main_rejects_batch_shorter_than_an_episode():
    with pytest.raises(ValueError, match="train-batch-size"):
        rx.main(["--max-steps", "100", "--train-batch-size", "100"])
