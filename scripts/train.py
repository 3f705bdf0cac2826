"""``unison train``: train a shared policy for every UAV with stable-baselines3.

Writes into ``--out``: ``model.zip`` (final), ``config.json`` (env config, algorithm,
seed, budget: what ``unison evaluate`` and :class:`unison.agents.SB3Agent` need),
``checkpoints/model_<steps>_steps.zip`` (periodic, atomic) and ``tb/`` (TensorBoard).
``--resume CHECKPOINT`` continues a run from a checkpoint up to ``--timesteps``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .envargs import add_env_arguments, env_config, make_env_kwargs
from .files import atomic_save_model, atomic_write_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_env_arguments(p)
    g = p.add_argument_group("training")
    g.add_argument("--algo", default="ppo", choices=["ppo", "sac"],
                   help="PPO (default) or SAC (continuous actions only)")
    g.add_argument("--timesteps", type=int, default=100_000, help="total agent-steps")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--n-envs", type=int, default=4, help="env copies (each gives one "
                   "sub-env per UAV)")
    g.add_argument("--checkpoint-every", type=int, default=10_000,
                   help="agent-steps between checkpoints")
    g.add_argument("--n-steps", type=int, default=DEFAULTS["n_steps"],
                   help="PPO: rollout steps (decisions) per sub-env before each update")
    g.add_argument("--batch-size", type=int, default=DEFAULTS["batch_size"],
                   help="minibatch size")
    g.add_argument("--learning-rate", type=float, default=DEFAULTS["learning_rate"])
    g.add_argument("--gamma", type=float, default=DEFAULTS["gamma"],
                   help="discount per decision")
    g.add_argument("--ent-coef", type=float, default=DEFAULTS["ent_coef"])
    g.add_argument("--n-epochs", type=int, default=DEFAULTS["n_epochs"])
    g.add_argument("--log-std-init", type=float, default=DEFAULTS["log_std_init"],
                   help="PPO (continuous): initial log standard deviation of the policy; "
                        "below 0 the first rollouts stay near the zero action (keep, or "
                        "the planner for residual actions)")
    g.add_argument("--net-arch", default=DEFAULTS["net_arch"],
                   help="hidden layer sizes of the policy and value networks, e.g. 64,64")
    g.add_argument("--action-prior", default=None,
                   help="discrete actions: the untrained policy's probabilities of actions "
                        "0, 1, ... as 'P0,P1,...' (the rest shared by the other actions); "
                        "'none' for uniform (default: 0.4,0.4 for a discrete residual, "
                        "its planner and keep actions; else uniform)")
    g.add_argument("--return-reference", default=None, choices=["plan", "planner"],
                   help="what training returns are measured against: the plan flown "
                        "unchanged, or the planner baseline's episode (default: planner "
                        "for --action-reference planner, else plan); evaluation always "
                        "reports returns against the plan")
    g.add_argument("--resume", default=None, help="checkpoint .zip to continue from")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")
    g.add_argument("--out", required=True, help="run directory")


#: PPO defaults of ``unison train``, from the sweep the README reports
DEFAULTS: dict[str, Any] = {"n_steps": 256, "batch_size": 256, "learning_rate": 3e-4,
                            "gamma": 0.99, "ent_coef": 0.0, "n_epochs": 10,
                            "log_std_init": -1.0, "net_arch": "64,64"}


def _net_arch(text: str) -> list[int]:
    try:
        sizes = [int(x) for x in str(text).split(",") if x.strip()]
    except ValueError:
        sizes = []
    if not sizes or min(sizes) < 1:
        raise ValueError(f"--net-arch must be comma-separated layer sizes >= 1, e.g. 64,64; "
                         f"got {text!r}")
    return sizes


def make_vec_env(cfg: dict[str, Any], n_envs: int):
    from unison.envs import parallel_env
    from unison.envs.sb3 import ParallelVecEnv

    kw = make_env_kwargs(cfg)
    return ParallelVecEnv([lambda: parallel_env(**kw)] * n_envs)


def _checkpoint_callback(out: Path, every: int, num_envs: int):
    from stable_baselines3.common.callbacks import BaseCallback

    class AtomicCheckpoint(BaseCallback):
        """Saves ``checkpoints/model_<steps>_steps.zip`` every ``every`` agent-steps."""

        def __init__(self):
            super().__init__()
            self.next_at = every

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_at:
                atomic_save_model(self.model,
                                  out / "checkpoints" / f"model_{self.num_timesteps}_steps.zip")
                self.next_at += every
            return True

    return AtomicCheckpoint()


def set_action_prior(model, prior) -> None:
    """Start a discrete policy at the action probabilities ``prior`` for actions ``0 ..
    len(prior) - 1``, the remaining mass shared evenly by the others.

    A residual starts at its reference (residual RL: the untrained correction is
    zero). With uniform logits a residual's first policy takes the planner's action
    1 time in ``n`` and learns, before anything else, that a random route is worse
    than the planner; the rarely visited states where another action is better are
    then never tried. SB3's action head starts with weights of gain 0.01, so its
    output is its bias, set here to the prior's log-probabilities."""
    import torch
    from gymnasium import spaces

    space = model.action_space
    if not isinstance(space, spaces.Discrete):
        raise ValueError(f"action_prior needs discrete actions, the env's are {space}")
    p = np.asarray(prior, dtype=float)
    n = int(space.n)
    if p.size >= n or (p <= 0).any() or p.sum() >= 1.0:
        raise ValueError(f"action_prior: expected fewer than {n} probabilities, each > 0, "
                         f"summing below 1 (the rest go to the other actions), got {list(prior)}")
    full = np.full(n, (1.0 - p.sum()) / (n - p.size))
    full[: p.size] = p
    head = model.policy.action_net
    with torch.no_grad():
        head.bias.copy_(torch.as_tensor(np.log(full), dtype=head.bias.dtype))


def train(cfg: dict[str, Any], out: str | Path, *, algo: str = "ppo", timesteps: int = 100_000,
          seed: int = 0, n_envs: int = 4, checkpoint_every: int = 10_000,
          resume: str | None = None, progress_bar: bool = False,
          algo_kwargs: dict | None = None, action_prior: tuple[float, ...] = ()):
    """Train and save; returns the model. See the module docstring for the files.

    ``action_prior`` (discrete actions, PPO): the untrained policy's probabilities of
    actions ``0, 1, ...``, the rest shared evenly by the other actions (see
    :func:`set_action_prior`)."""
    import stable_baselines3 as sb3

    if timesteps < 1:
        raise ValueError(f"timesteps must be >= 1, got {timesteps}")
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}")
    if checkpoint_every < 1:
        raise ValueError(f"checkpoint_every must be >= 1, got {checkpoint_every}")
    if algo == "sac" and cfg.get("action_mode") == "discrete":
        raise ValueError("--algo sac needs --action-mode continuous")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    venv = make_vec_env(cfg, n_envs)
    venv.seed(seed)
    cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]
    done = 0
    if resume:
        m = re.search(r"_(\d+)_steps\.zip$", str(resume))
        if not Path(resume).is_file():
            raise ValueError(f"--resume: no checkpoint at {resume}")
        model = cls.load(resume, env=venv, device="cpu")
        done = int(m.group(1)) if m else model.num_timesteps
    else:
        kwargs = dict(algo_kwargs or {})
        model = cls("MlpPolicy", venv, seed=seed, device="cpu", verbose=0,
                    tensorboard_log=str(out / "tb"), **kwargs)
        if action_prior:
            set_action_prior(model, action_prior)
    meta = {"env": cfg, "algo": algo, "seed": seed, "timesteps": timesteps, "n_envs": n_envs,
            "algo_kwargs": algo_kwargs or {}, "format": 1}
    if action_prior:
        meta["action_prior"] = list(action_prior)
    atomic_write_json(out / "config.json", meta)
    # PPO collects whole rollouts (n_steps per sub-env), SAC one step of every sub-env,
    # before it checks the budget: ask for what will be trained, so the progress bar's
    # total is the count it ends at
    chunk = getattr(model, "n_steps", 1) * venv.num_envs
    asked = max(timesteps - done, 1)
    steps = -(-asked // chunk) * chunk
    if steps != asked and progress_bar:
        print(f"{algo.upper()} trains in whole rollouts of {chunk:,} agent-steps "
              f"({chunk // venv.num_envs} x {venv.num_envs} sub-envs): {steps:,} agent-steps "
              f"for the {asked:,} asked", file=sys.stderr, flush=True)
    model.learn(total_timesteps=steps, reset_num_timesteps=not resume,
                callback=_checkpoint_callback(out, checkpoint_every, venv.num_envs),
                progress_bar=progress_bar, tb_log_name=algo)
    atomic_save_model(model, out / "model.zip")
    venv.close()
    return model


#: a discrete residual's untrained policy: the planner's action and keep, 0.4 each
#: (the README's residual sweep: uniform logits never tried keeping)
RESIDUAL_PRIOR = "0.4,0.4"


def _action_prior(text: str | None) -> tuple[float, ...]:
    if text is None or text.strip().lower() == "none":
        return ()
    try:
        p = tuple(float(v) for v in text.split(","))
    except ValueError:
        p = ()
    if not p or not all(0.0 < v < 1.0 for v in p) or sum(p) >= 1.0:
        raise ValueError(f"--action-prior: expected probabilities like '0.4,0.4', each in "
                         f"(0, 1) and summing below 1 (the rest go to the other actions), "
                         f"or 'none'; got {text!r}")
    return p


def run(args: argparse.Namespace) -> int:
    if args.algo == "sac" and args.action_mode is None:
        args.action_mode = "continuous"  # SAC has no discrete actions
    cfg = env_config(args)
    ret_ref = args.return_reference or ("planner" if args.action_reference == "planner"
                                        else "plan")
    if ret_ref != "plan":
        cfg["return_reference"] = ret_ref
    if args.n_steps < 1 or args.batch_size < 1:
        raise ValueError("--n-steps and --batch-size must be >= 1")
    for name in ("learning_rate", "gamma"):
        v = getattr(args, name)
        if not 0.0 < v <= 1.0:
            raise ValueError(f"--{name.replace('_', '-')} must lie in (0, 1], got {v}")
    if args.ent_coef < 0.0 or args.n_epochs < 1:
        raise ValueError("--ent-coef must be >= 0 and --n-epochs >= 1")
    kwargs: dict[str, Any] = {"batch_size": args.batch_size,
                              "learning_rate": args.learning_rate, "gamma": args.gamma,
                              "policy_kwargs": {"net_arch": _net_arch(args.net_arch)}}
    if args.algo == "ppo":
        kwargs.update(n_steps=args.n_steps, ent_coef=args.ent_coef, n_epochs=args.n_epochs)
        if cfg["action_mode"] == "continuous":
            kwargs["policy_kwargs"]["log_std_init"] = args.log_std_init
    text = args.action_prior
    if text is None and args.action_reference == "planner" and cfg["action_mode"] == "discrete":
        text = RESIDUAL_PRIOR
    prior = _action_prior(text)
    from .startup import CompileNotice

    with CompileNotice() as notice, notice.stage("envs, model and training"):
        train(cfg, args.out, algo=args.algo, timesteps=args.timesteps, seed=args.seed,
              n_envs=args.n_envs, checkpoint_every=args.checkpoint_every, resume=args.resume,
              progress_bar=not args.no_progress, algo_kwargs=kwargs,
              action_prior=prior)
    print(json.dumps({"model": str(Path(args.out) / "model.zip"),
                      "config": str(Path(args.out) / "config.json")}))
    return 0
