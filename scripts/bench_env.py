"""Environment speed: env-steps per second against MPE's ``simple_spread_v3``.

``python -m unison.scripts.bench_env`` (or :func:`bench_env`) measures, in one
process and one run, for 3 and 10 UAVs and every curve family:

- ``keep``: every agent keeps its path (the planner's plan) every step;
- ``mix``: each agent, each step, replans with probability ``replan_prob``
  (default 1 %) with a uniformly random action whose gate is open, and keeps
  otherwise;
- ``random``: uniformly random actions from the action space (the gate is open
  on about half of the agent-steps, and most of those replan through a
  waypoint): the rate an untrained policy sees;

then ``mpe2.simple_spread_v3`` (``N`` agents, ``max_cycles=25``, discrete
actions) under the same loop. Actions are drawn beforehand from the action
spaces for both, so that neither rate includes sampling. Episodes reset
whenever they end; resets cycle through ``n_scenarios`` generated scenarios
whose plans are computed once in an untimed warm-up (their planning time is
printed separately: it is the planner's cost, not the simulator's). Goals, under
the mix: at least 25x MPE's rate with 3 UAVs and 60x with 10 UAVs (uniformly
random replans on half of all steps are no load a user runs: their old goal, 5x
and 10x, is retired). ``--repeats R`` prints
medians over R rounds (``unison bench env`` uses its ``--repeats``, default 3).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np
from unison.envs import parallel_env
from unison.planners.base import check_int
from unison.planners.families import FAMILIES_2D, FAMILIES_3D

from .actionmix import ActionMix

__all__ = ["bench_env", "main"]


def _rate(env, seeds: Sequence[int], seconds: float, replan_prob: float | None,
          rng) -> tuple:
    """(env-steps/s, replanning draws per step) of ``env`` over about ``seconds``;
    ``replan_prob=None``: uniformly random actions."""
    mix = ActionMix(env.action_space(env.possible_agents[0]), replan_prob, rng, bank=256)
    env.reset(seed=seeds[0])
    steps = 0
    n_resets = 1
    t0 = time.perf_counter()
    while True:
        if not env.agents:
            env.reset(seed=seeds[n_resets % len(seeds)])
            n_resets += 1
        env.step(mix.actions(env.agents))
        steps += 1
        if steps % 64 == 0 and time.perf_counter() - t0 >= seconds:
            break
    dt = time.perf_counter() - t0
    return steps / dt, mix.replans / steps


def _mpe_rate(n: int, seconds: float, rng) -> float:
    from mpe2 import simple_spread_v3

    env = simple_spread_v3.parallel_env(N=n, max_cycles=25, continuous_actions=False)
    env.reset(seed=0)
    pool = {a: [env.action_space(a).sample() for _ in range(256)] for a in env.possible_agents}
    steps, t0 = 0, time.perf_counter()
    while True:
        if not env.agents:
            env.reset()
        env.step({a: pool[a][steps & 255] for a in env.agents})
        steps += 1
        if steps % 64 == 0 and time.perf_counter() - t0 >= seconds:
            break
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def bench_env(sizes: Sequence[int] = (3, 10), families: Sequence[str] | None = None,
              seconds: float = 2.0, replan_prob: float = 0.01, n_scenarios: int = 2,
              seed: int = 0, repeats: int = 1) -> dict:
    """Run the benchmark, print a table and return ``{(family, n): figures}``.

    With ``repeats`` > 1 each figure is the median over that many rounds (MPE,
    keep, mix, random, MPE again), which steadies the ratios on a machine whose
    speed drifts."""
    repeats = check_int("repeats", repeats, 1)
    families = list(families or (FAMILIES_2D + FAMILIES_3D))
    rng = np.random.default_rng(seed)
    out: dict = {}
    print(f"env-steps/s; mix = {replan_prob:.1%} of agent-steps replan with a random "
          f"action, the rest keep; {seconds:g} s per figure"
          + (f", medians of {repeats} rounds" if repeats > 1 else ""))
    for n in sizes:
        goal = 25.0 if n <= 3 else 60.0
        print(f"\n{n} UAVs (goal: {goal:g}x MPE under the mix; MPE re-measured next to "
              "each family, since the machine's load drifts)")
        print(f"  {'family':9s} {'MPE':>7s} {'keep':>8s} {'x MPE':>6s} {'mix':>8s} {'x MPE':>6s} "
              f"{'random':>8s} {'x MPE':>6s} {'mix replans/step':>16s} {'planning s':>10s}")
        for fam in families:
            dim = 2 if fam in FAMILIES_2D else 3
            env = parallel_env(n_uavs=n, dim=dim, family=fam)
            seeds = list(range(seed, seed + n_scenarios))
            t0 = time.perf_counter()
            for s in seeds:  # warm-up: plan every scenario once (cached afterwards)
                env.reset(seed=s)
            plan_s = (time.perf_counter() - t0) / len(seeds)
            rounds = []
            for _ in range(repeats):
                mpe_a = _mpe_rate(n, seconds / 2, rng)
                keep, _ = _rate(env, seeds, seconds, 0.0, rng)
                mix, rps = _rate(env, seeds, seconds, replan_prob, rng)
                rand, _ = _rate(env, seeds, seconds, None, rng)
                mpe = 0.5 * (mpe_a + _mpe_rate(n, seconds / 2, rng))
                rounds.append((mpe, keep, mix, rand, rps))
            mpe, keep, mix, rand, rps = (float(np.median(col)) for col in zip(*rounds))
            # ratios as medians of the rounds' ratios: each round's MPE is its own
            ratio = {k: float(np.median([r[c] / r[0] for r in rounds]))
                     for k, c in (("keep", 1), ("mix", 2), ("random", 3))}
            out[(fam, n)] = {"mpe": mpe, "keep": keep, "mix": mix, "random": rand,
                             "replans_per_step": rps, "plan_seconds": plan_s,
                             "keep_ratio": ratio["keep"], "mix_ratio": ratio["mix"],
                             "random_ratio": ratio["random"], "rounds": rounds}
            print(f"  {fam:9s} {mpe:7.0f} {keep:8.0f} {ratio['keep']:6.1f} {mix:8.0f} "
                  f"{ratio['mix']:6.1f} {rand:8.0f} {ratio['random']:6.1f} {rps:16.3f} "
                  f"{plan_s:10.2f}", flush=True)
            env.close()
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m unison.scripts.bench_env",
                                description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[3, 10])
    p.add_argument("--families", nargs="+", default=None)
    p.add_argument("--seconds", type=float, default=2.0)
    p.add_argument("--replan-prob", type=float, default=0.01)
    p.add_argument("--scenarios", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeats", type=int, default=1)
    a = p.parse_args(argv)
    bench_env(a.sizes, a.families, a.seconds, a.replan_prob, a.scenarios, a.seed, a.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
