"""Training with stable-baselines3 end to end: train, save, reload, act, resume, evaluate."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from unison.agents import SB3Agent, run_episode  # noqa: E402
from unison.envs import parallel_env  # noqa: E402
from unison.scripts.evaluate import evaluate  # noqa: E402
from unison.scripts.train import train  # noqa: E402

TINY = {"family": "dubins", "dim": 2, "threats": "none", "n_uavs": 2, "max_steps": 60,
        "action_mode": "continuous", "initial_plan": "shortest"}
FAST_PPO = {"n_steps": 64, "batch_size": 64, "n_epochs": 2}


def _params(model):
    return np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])


def test_short_ppo_run_saves_reloads_and_acts(tmp_path):
    model = train(TINY, tmp_path, timesteps=1024, seed=1, n_envs=2, checkpoint_every=512,
                  algo_kwargs=FAST_PPO)
    assert (tmp_path / "model.zip").is_file() and zipfile.is_zipfile(tmp_path / "model.zip")
    cfg = json.loads((tmp_path / "config.json").read_text())
    assert cfg["env"] == TINY and cfg["algo"] == "ppo" and cfg["seed"] == 1
    ckpts = sorted((tmp_path / "checkpoints").glob("model_*_steps.zip"))
    assert ckpts, "no checkpoint written"
    assert not list(tmp_path.rglob("*.tmp")), "a temporary file was left behind"

    agent = SB3Agent(tmp_path)
    env = parallel_env(**TINY)
    obs, infos = env.reset(seed=0)
    agent.reset(env, obs, infos)
    acts = agent.act(obs)
    assert set(acts) == set(obs)
    # The loaded policy is the trained one: same deterministic action.
    ref, _ = model.predict(np.stack([obs[a] for a in obs]), deterministic=True)
    assert np.allclose(np.stack([acts[a] for a in obs]), ref)
    r = run_episode(env, agent, seed=0)
    assert r["summary"] is not None

    # Resume from a checkpoint up to a larger budget.
    resumed = train(TINY, tmp_path, timesteps=1536, seed=1, n_envs=2, checkpoint_every=512,
                    resume=str(ckpts[0]), algo_kwargs=FAST_PPO)
    assert resumed.num_timesteps >= 1536


def test_train_with_a_fixed_seed_is_reproducible(tmp_path):
    a = train(TINY, tmp_path / "a", timesteps=512, seed=3, n_envs=2, algo_kwargs=FAST_PPO)
    b = train(TINY, tmp_path / "b", timesteps=512, seed=3, n_envs=2, algo_kwargs=FAST_PPO)
    assert np.array_equal(_params(a), _params(b))


def test_damaged_or_missing_models_give_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="no trained model"):
        SB3Agent(tmp_path)
    (tmp_path / "model.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a valid model archive"):
        SB3Agent(tmp_path)


def test_evaluate_runs_every_policy_on_the_same_seeds():
    res = evaluate(TINY, ["keep", "planner", "random"], episodes=3, seed=10)
    assert set(res) == {"keep", "planner", "random"}
    # keeping the planner's plan is the zero of the return (here the UAVs start on
    # their shortest paths instead, which the plan beats)
    on_plan = evaluate(dict(TINY, initial_plan="planner"), ["keep"], episodes=3, seed=10)
    assert on_plan["keep"]["return_mean"] == 0.0 and on_plan["keep"]["return_ci95"] == 0.0
    assert res["keep"]["return_mean"] <= 0.0
    for row in res.values():
        for key in ("return_mean", "return_ci95", "spread_mean", "collisions_mean",
                    "intrusions_mean"):
            assert np.isfinite(row[key])
    # Independent recomputation of one row from its episodes.
    eps = res["random"]["episodes"]
    assert res["random"]["return_mean"] == pytest.approx(np.mean([e["return"] for e in eps]))
    # Paired differences recomputed from the episodes.
    d = [r["return"] - p["return"] for r, p in zip(eps, res["planner"]["episodes"])]
    assert res["random"]["return_minus_planner_mean"] == pytest.approx(np.mean(d))
    assert "return_minus_keep_mean" in res["planner"]
    # The planner in free space: together, at its own reference.
    assert res["planner"]["spread_mean"] < 1e-6


def test_evaluation_is_held_out_and_each_policy_keeps_its_interface(tmp_path):
    """Scenario seeds outside every training range, the same for every policy; a
    trained run acts through the interface it was trained with."""
    from unison.scripts.evaluate import HELD_OUT_BASE

    cfg = dict(TINY, threats="popup", n_threats=2, decisions="events",
               action_reference="route", scenario_pool=4, route_preview=True)
    train(cfg, tmp_path, timesteps=256, seed=0, n_envs=1,
          algo_kwargs={"n_steps": 64, "batch_size": 64, "n_epochs": 1})
    # the flags of the other rows: discrete route actions without the preview
    plain = dict(TINY, threats="popup", n_threats=2, action_reference="route",
                 action_mode="discrete")
    res = evaluate(plain, [str(tmp_path), "keep", "planner"], episodes=2, seed=5)
    for row in res.values():
        assert row["scenarios"] == {"held_out": True, "note": row["scenarios"]["note"],
                                    "seeds": [HELD_OUT_BASE + 5, HELD_OUT_BASE + 6]}
    run = res[tmp_path.name]
    assert run["interface"]["decisions"] == "events"
    assert run["interface"]["action_reference"] == "route"
    assert run["trained_on"] == "the pool of scenario seeds 0..3"
    assert run["interface"]["route_preview"] is True
    assert run["interface"]["action_mode"] == "continuous"
    # the planner decides in exact parameters whatever the flags' action mode
    assert res["planner"]["interface"]["action_reference"] == "absolute"
    assert res["planner"]["interface"]["action_mode"] == "continuous"
    assert res["keep"]["interface"]["action_mode"] == "discrete"
    # the same scenarios: the planner's reference arrival times agree across rows
    env = parallel_env(**plain)
    obs, infos = env.reset(seed=5, options={"scenario_seed": HELD_OUT_BASE + 5})
    assert infos[env.agents[0]]["scenario_seed"] == HELD_OUT_BASE + 5
    on_pool = evaluate(dict(plain, scenario_pool=4), ["keep"], episodes=2, seed=5)
    assert on_pool["keep"]["scenarios"]["held_out"] is False


@pytest.mark.slow
def test_events_route_ppo_beats_random(tmp_path):
    cfg = {"family": "dubins", "dim": 2, "threats": "popup", "n_threats": 2, "n_uavs": 2,
           "decisions": "events", "decision_interval": 5.0, "action_reference": "route"}
    train(cfg, tmp_path, timesteps=20_000, seed=0, n_envs=4,
          algo_kwargs={"n_steps": 256, "batch_size": 256,
                       "policy_kwargs": {"log_std_init": -1.0}})
    res = evaluate(cfg, [str(tmp_path), "random"], episodes=40, seed=0)  # held out
    learned, rnd = res[tmp_path.name], res["random"]
    margin = learned["return_mean"] - rnd["return_mean"]
    assert margin > learned["return_ci95"] + rnd["return_ci95"], (learned, rnd)


@pytest.mark.slow
def test_the_command_lines_defaults_learn_to_beat_keep_and_random(tmp_path):
    """Discrete routes with the route preview, decisions at events (what
    ``unison train`` uses): a short run beats random routes and keeping the plan
    on held-out scenarios, beyond both intervals."""
    cfg = {"family": "dubins", "dim": 2, "threats": "popup", "n_threats": 2, "n_uavs": 2,
           "decisions": "events", "action_reference": "route", "action_mode": "discrete",
           "route_preview": True}
    # 50k decisions: on the development machine +4.6 +- 3.0 against keep's 0
    train(cfg, tmp_path, timesteps=50_000, seed=0, n_envs=4,
          algo_kwargs={"n_steps": 256, "batch_size": 256})
    res = evaluate(cfg, [str(tmp_path), "random", "keep"], episodes=100, seed=0)
    learned = res[tmp_path.name]
    for other in ("random", "keep"):
        margin = learned["return_mean"] - res[other]["return_mean"]
        assert margin > learned["return_ci95"] + res[other]["return_ci95"], (learned,
                                                                              res[other])


@pytest.mark.slow
def test_ppo_beats_random_on_popup_threats(tmp_path):
    cfg = {"family": "dubins", "dim": 2, "threats": "popup", "n_threats": 2, "n_uavs": 2,
           "max_steps": 120, "action_mode": "discrete", "initial_plan": "planner",
           "scenario_pool": 16}
    train(cfg, tmp_path, timesteps=30_000, seed=0, n_envs=4,
          algo_kwargs={"n_steps": 256, "batch_size": 256, "ent_coef": 0.01})
    # Evaluated on the same pool of scenarios, on seeds training did not use.
    res = evaluate(cfg, [str(tmp_path), "random"], episodes=30, seed=1000)
    learned, rnd = res[tmp_path.name], res["random"]
    margin = learned["return_mean"] - rnd["return_mean"]
    assert margin > learned["return_ci95"] + rnd["return_ci95"], (learned, rnd)


def test_action_prior_sets_the_untrained_policys_probabilities():
    import stable_baselines3 as sb3
    import torch
    from unison.scripts.train import make_vec_env, set_action_prior

    cfg = {"family": "dubins", "dim": 2, "threats": "popup", "n_threats": 2, "n_uavs": 2,
           "action_mode": "discrete", "action_reference": "planner"}
    venv = make_vec_env(cfg, 1)
    model = sb3.PPO("MlpPolicy", venv, seed=0, device="cpu", n_steps=64, batch_size=64)
    set_action_prior(model, (0.6, 0.2))
    n = venv.action_space.n
    want = np.full(n, 0.2 / (n - 2))
    want[:2] = 0.6, 0.2
    obs = venv.reset()
    with torch.no_grad():
        p = model.policy.get_distribution(torch.as_tensor(obs)).distribution.probs.numpy()
    # The head's weights are orthogonal with gain 0.01 (rows of norm <= 0.01) on 64
    # tanh features (norm <= 8): each logit is its bias within 0.08, so each
    # log-probability is the prior's within 0.16.
    assert np.all(np.abs(np.log(p) - np.log(want)) <= 0.16)
    for bad in [(0.7, 0.4), (0.5, 0.0), tuple([0.01] * n)]:
        with pytest.raises(ValueError, match="action_prior"):
            set_action_prior(model, bad)
    cont = sb3.PPO("MlpPolicy", make_vec_env(dict(cfg, action_mode="continuous"), 1),
                   device="cpu", n_steps=64, batch_size=64)
    with pytest.raises(ValueError, match="discrete"):
        set_action_prior(cont, (0.5,))
    venv.close()
