"""Scale-out example: one PPO policy shared by every UAV, trained with Ray RLlib.

RLlib consumes the PettingZoo environment through
``ray.rllib.env.wrappers.pettingzoo_env.ParallelPettingZooEnv`` (new API stack:
RLModule, Learner, EnvRunner). Every agent id maps to the single module
``"shared"``, so all UAVs train and act with the same weights, as ``unison train``
does with stable-baselines3. The defaults are a tiny CPU setup (2D Dubins, 3 UAVs,
short episodes, small batches) that finishes two iterations in well under a minute;
raise ``--num-env-runners`` and the batch sizes on a cluster.

Ray pins its own gymnasium and brings pandas, pyarrow and dm-tree, so it lives in
a virtual environment of its own (``pip install torch==2.13.0`` then
``pip install -e ".[rllib]"``); ``.ci/rllib`` does exactly that.

Two things of the wrapper to know: its ``render()`` calls ``render(mode)``, which a
PettingZoo ParallelEnv does not take, so render through ``.par_env.render()``; and
its agent ids come from a set, so nothing here relies on their order.

Run ``python -m unison.scripts.rllib_example --iterations 2``.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .envargs import add_env_arguments, env_config, make_env_kwargs

ENV_NAME = "unison_arrival_rllib"
MODULE_ID = "shared"


@dataclass(frozen=True)
class RLlibSetup:
    """What :func:`build_config` needs beyond the env config.

    ``num_env_runners=0`` samples in the driver process (no Ray actor per runner),
    the cheapest on a laptop; ``train_batch_size`` is in env steps per iteration,
    split among the runners, and each share must exceed ``max_steps`` so that every
    iteration closes at least one episode (otherwise RLlib has no episode return to
    report for it; :func:`main` checks this).
    """

    iterations: int = 2
    num_env_runners: int = 0
    train_batch_size: int = 200
    minibatch_size: int = 50
    num_epochs: int = 2
    lr: float = 3e-4
    gamma: float = 0.99
    hidden: tuple[int, ...] = (64, 64)
    seed: int = 0
    num_cpus: int = 2

    def __post_init__(self) -> None:
        from unison.planners.base import check_int

        for name, lo in (("iterations", 1), ("num_env_runners", 0), ("train_batch_size", 1),
                         ("minibatch_size", 1), ("num_epochs", 1), ("num_cpus", 1)):
            object.__setattr__(self, name, check_int(name, getattr(self, name), lo))
        if self.minibatch_size > self.train_batch_size:
            raise ValueError(f"minibatch_size ({self.minibatch_size}) must be <= "
                             f"train_batch_size ({self.train_batch_size})")
        if not (math.isfinite(self.lr) and self.lr > 0.0):
            raise ValueError(f"lr must be a finite number > 0, got {self.lr!r}")
        if not (math.isfinite(self.gamma) and 0.0 < self.gamma <= 1.0):
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma!r}")
        if not self.hidden or any(isinstance(h, bool) or not isinstance(h, int) or h < 1
                                  for h in self.hidden):
            raise ValueError(f"hidden must be a non-empty tuple of integers >= 1, "
                             f"got {self.hidden!r}")


@dataclass(frozen=True)
class IterationReport:
    """Figures of one ``Algorithm.train()`` call. ``episode_return_mean`` is the sum
    over UAVs of the episode return, averaged over RLlib's smoothing window of
    finished episodes (NaN only when no episode has finished yet); ``modules`` the
    RLModules the learner updated (just ``"shared"`` for a shared policy)."""

    iteration: int
    episode_return_mean: float
    env_steps: int
    env_steps_lifetime: int
    episodes: int
    seconds: float
    modules: tuple[str, ...] = ()


def env_creator(env_config: dict[str, Any]):
    """RLlib env factory: the ParallelEnv wrapped in ``ParallelPettingZooEnv``.

    ``env_config`` is the JSON-safe dict of :func:`unison.scripts.envargs.env_config`
    (RLlib hands it over as an ``EnvContext``, a dict subclass): a scenario named by
    string is loaded here, in the runner's own process, so nothing unpicklable
    travels to remote env runners.
    """
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from unison.envs import parallel_env

    return ParallelPettingZooEnv(parallel_env(**make_env_kwargs(dict(env_config))))


def register(name: str = ENV_NAME) -> str:
    """Register :func:`env_creator` with Ray Tune under ``name``; returns it."""
    from ray.tune.registry import register_env

    register_env(name, env_creator)
    return name


def shared_policy_mapping(agent_id: Any, episode: Any = None, **kwargs: Any) -> str:
    """Every UAV acts with the one shared module."""
    return MODULE_ID


def build_config(cfg: dict[str, Any], setup: RLlibSetup = RLlibSetup(),
                 env_name: str = ENV_NAME):
    """The ``PPOConfig`` of a shared-policy run on the registered env ``env_name``."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    model = DefaultModelConfig(fcnet_hiddens=list(setup.hidden))
    return (
        PPOConfig()
        .environment(env_name, env_config=dict(cfg))
        .framework("torch")
        .env_runners(num_env_runners=setup.num_env_runners, num_envs_per_env_runner=1,
                     # each runner samples its share of the batch per iteration
                     rollout_fragment_length="auto")
        .learners(num_learners=0)
        .training(train_batch_size_per_learner=setup.train_batch_size,
                  minibatch_size=setup.minibatch_size, num_epochs=setup.num_epochs,
                  lr=setup.lr, gamma=setup.gamma)
        .multi_agent(policies={MODULE_ID}, policy_mapping_fn=shared_policy_mapping,
                     policies_to_train=[MODULE_ID])
        .rl_module(rl_module_spec=MultiRLModuleSpec(
            rl_module_specs={MODULE_ID: RLModuleSpec(model_config=model)}))
        .debugging(seed=setup.seed)
    )


def _report(i: int, result: dict, seconds: float) -> IterationReport:
    from ray.rllib.utils.metrics import (
        ALL_MODULES,
        ENV_RUNNER_RESULTS,
        EPISODE_RETURN_MEAN,
        LEARNER_RESULTS,
        NUM_ENV_STEPS_SAMPLED,
        NUM_ENV_STEPS_SAMPLED_LIFETIME,
        NUM_EPISODES,
    )

    er = result.get(ENV_RUNNER_RESULTS, {})
    ret = er.get(EPISODE_RETURN_MEAN, math.nan)
    lifetime = result.get(NUM_ENV_STEPS_SAMPLED_LIFETIME,
                          er.get(NUM_ENV_STEPS_SAMPLED_LIFETIME, 0))
    return IterationReport(iteration=i, episode_return_mean=float(ret),
                           env_steps=int(er.get(NUM_ENV_STEPS_SAMPLED, 0)),
                           env_steps_lifetime=int(lifetime),
                           episodes=int(er.get(NUM_EPISODES, 0)), seconds=seconds,
                           modules=tuple(sorted(m for m in result.get(LEARNER_RESULTS, {})
                                                if m != ALL_MODULES)))


def train(cfg: dict[str, Any], setup: RLlibSetup = RLlibSetup(), *,
          print_fn: Callable[[str], None] | None = print) -> list[IterationReport]:
    """Build the algorithm, run ``setup.iterations`` training iterations and stop it.

    Starts a local Ray with ``setup.num_cpus`` CPUs unless Ray is already up (then
    leaves it running); prints one line per iteration with ``print_fn``.
    """
    import ray

    own_ray = not ray.is_initialized()
    if own_ray:
        ray.init(num_cpus=setup.num_cpus, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
    algo = None
    reports: list[IterationReport] = []
    try:
        algo = build_config(cfg, setup, register()).build_algo()
        for i in range(1, setup.iterations + 1):
            t0 = time.perf_counter()
            result = algo.train()
            r = _report(i, result, time.perf_counter() - t0)
            reports.append(r)
            if print_fn is not None:
                print_fn(f"iter {r.iteration}: episode_return_mean={r.episode_return_mean:.4g} "
                         f"env_steps={r.env_steps} (total {r.env_steps_lifetime}) "
                         f"episodes={r.episodes} modules={','.join(r.modules)} "
                         f"{r.seconds:.1f}s "
                         f"({r.env_steps / max(r.seconds, 1e-9):.0f} env-steps/s)")
    finally:
        if algo is not None:
            algo.stop()
        if own_ray:
            ray.shutdown()
    return reports


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m unison.scripts.rllib_example",
                                description=__doc__.splitlines()[0])
    add_env_arguments(p)
    # episodes short enough that every small batch closes some
    p.set_defaults(max_steps=50)
    d = RLlibSetup()
    g = p.add_argument_group("RLlib")
    g.add_argument("--iterations", type=int, default=d.iterations)
    g.add_argument("--num-env-runners", type=int, default=d.num_env_runners,
                   help="remote sampling actors (0: sample in the driver)")
    g.add_argument("--train-batch-size", type=int, default=d.train_batch_size,
                   help="env steps per iteration")
    g.add_argument("--minibatch-size", type=int, default=d.minibatch_size)
    g.add_argument("--num-epochs", type=int, default=d.num_epochs)
    g.add_argument("--lr", type=float, default=d.lr)
    g.add_argument("--hidden", type=int, nargs="+", default=list(d.hidden),
                   help="hidden layer widths of the policy and value networks")
    g.add_argument("--seed", type=int, default=d.seed)
    g.add_argument("--num-cpus", type=int, default=d.num_cpus, help="CPUs Ray may use")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Train ``--iterations`` iterations and print their figures; 0 on success, 1 when
    a reported figure is not finite."""
    args = parse_args(argv)
    cfg = env_config(args)
    setup = RLlibSetup(iterations=args.iterations, num_env_runners=args.num_env_runners,
                       train_batch_size=args.train_batch_size,
                       minibatch_size=args.minibatch_size, num_epochs=args.num_epochs,
                       lr=args.lr, hidden=tuple(args.hidden), seed=args.seed,
                       num_cpus=args.num_cpus)
    # each env runner samples its share of the batch; a share longer than an episode
    # guarantees finished episodes (and so an episode return) in every iteration
    share = setup.train_batch_size // max(setup.num_env_runners, 1)
    if share <= cfg["max_steps"]:
        raise ValueError(f"--train-batch-size / max(--num-env-runners, 1) ({share}) must "
                         f"exceed --max-steps ({cfg['max_steps']}) so every iteration ends "
                         "episodes")
    print(f"env {cfg}")
    reports = train(cfg, setup)
    ok = all(math.isfinite(r.episode_return_mean) and r.env_steps > 0 for r in reports)
    print("done" if ok else "some iteration reported no finished episode or no env steps")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
