"""Soak benchmark: millions of env steps, watching speed and memory.

``python -m unison.scripts.soak --steps 1000000`` runs one env for that many
steps (resetting whenever an episode ends, through a pool of generated scenarios
whose plans are cached), each agent replanning with a random action with
probability ``--replan-prob`` and keeping its path otherwise. After a warm-up
(which fills the plan caches and the world's windows) it samples the resident
set size (RSS, from ``/proc/self/statm``; ``resource``'s peak RSS where that is
missing) at ``--samples`` points after a ``gc.collect()``, and prints steps per
second, the RSS at each sample, the growth from the end of the warm-up to the
end, and the least-squares slope of RSS against steps (MB per million steps).
A leak shows as a slope well above the sampling noise (a few hundred kB).

Every observation and reward is also checked to be finite; the count of
non-finite values is printed and makes the exit code 1.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import sys
import time
import warnings

import numpy as np

__all__ = ["add_arguments", "main", "rss_bytes", "run", "soak"]


def rss_bytes() -> int:
    """Resident set size of this process in bytes (peak RSS without /proc)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return int(peak) * (1 if sys.platform == "darwin" else 1024)


def soak(steps: int = 1_000_000, family: str = "dubins", n_uavs: int = 3,
         threats: str = "mixed", max_steps: int = 200, dt: float = 0.5,
         replan_prob: float = 0.01, pool: int = 8, samples: int = 20, seed: int = 0,
         warmup: int | None = None, out=sys.stdout) -> dict:
    """Run the soak and return its figures (see the module docstring).

    ``warmup`` steps (default ``min(steps // 10, 50_000)``) run before the first
    memory sample. Bad arguments raise ``ValueError`` naming them.
    """
    from unison.envs import parallel_env
    from unison.planners.base import check_int
    from unison.planners.families import FAMILIES_3D

    from .actionmix import ActionMix

    steps, n_uavs = check_int("steps", steps, 1), check_int("n_uavs", n_uavs, 1)
    max_steps, pool = check_int("max_steps", max_steps, 1), check_int("pool", pool, 1)
    samples, seed = check_int("samples", samples, 2), check_int("seed", seed, 0)
    if not (isinstance(replan_prob, float | int) and 0.0 <= replan_prob <= 1.0):
        raise ValueError(f"replan_prob must lie in [0, 1], got {replan_prob!r}")
    warmup = check_int("warmup", min(steps // 10, 50_000) if warmup is None else warmup, 0)
    dim = 3 if family in FAMILIES_3D else 2
    env = parallel_env(family=family, dim=dim, n_uavs=n_uavs, threats=threats,
                       max_steps=max_steps, dt=dt, scenario_pool=pool,
                       plan_cache_size=max(pool, 1))
    space = env.action_space(env.possible_agents[0])
    space.seed(seed)
    mix = ActionMix(space, replan_prob, np.random.default_rng(seed))

    marks = set(np.linspace(warmup, warmup + steps, samples).astype(int).tolist())
    points: list[tuple[int, float, int]] = []
    bad = episodes = 0
    env.reset(seed=seed)
    total = warmup + steps
    print(f"soak: {family} {dim}D, {n_uavs} UAVs, threats {threats}, max_steps {max_steps}, "
          f"dt {dt}, replan prob {replan_prob}, pool {pool}; {warmup} warm-up + {steps} "
          f"steps", file=out)
    print(f"{'step':>10} {'seconds':>9} {'steps/s':>9} {'RSS MB':>9}", file=out)
    t_start = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(total + 1):
            if k in marks:
                gc.collect()
                now = time.perf_counter()
                if t_start is None:
                    t_start = now
                el = now - t_start
                r = rss_bytes()
                points.append((k - warmup, el, r))
                rate = (k - warmup) / el if el > 0 else math.nan
                print(f"{k - warmup:>10} {el:>9.1f} {rate:>9.0f} {r / 2**20:>9.2f}", file=out,
                      flush=True)
            if k == total:
                break
            if not env.agents:
                env.reset()
                episodes += 1
            obs, rew, _, _, _ = env.step(mix.actions(env.agents))
            for a, o in obs.items():
                if not (math.isfinite(rew[a]) and np.isfinite(o).all()):
                    bad += 1
    s = np.array([p[0] for p in points], dtype=float)
    m = np.array([p[2] for p in points], dtype=float) / 2**20
    el = points[-1][1] - points[0][1]
    slope = float(np.polyfit(s / 1e6, m, 1)[0]) if len(points) >= 2 else math.nan
    res = {"steps": steps, "seconds": el, "steps_per_s": steps / el if el > 0 else math.nan,
           "rss_start_mb": float(m[0]), "rss_end_mb": float(m[-1]),
           "rss_growth_mb": float(m[-1] - m[0]), "rss_max_mb": float(m.max()),
           "slope_mb_per_m_steps": slope, "episodes": episodes, "replans": mix.replans,
           "non_finite": bad}
    print(f"\n{res['steps_per_s']:.0f} steps/s over {steps} steps ({episodes} episode ends, "
          f"{mix.replans} replans); RSS {res['rss_start_mb']:.2f} -> {res['rss_end_mb']:.2f} MB "
          f"(growth {res['rss_growth_mb']:+.2f} MB, max {res['rss_max_mb']:.2f} MB, slope "
          f"{slope:+.3f} MB per million steps); non-finite observations/rewards: {bad}",
          file=out)
    return res


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--steps", type=int, default=1_000_000, help="env steps after the warm-up")
    p.add_argument("--family", default="dubins", help="curve family (default dubins)")
    p.add_argument("--n-uavs", type=int, default=3)
    p.add_argument("--threats", default="mixed", help="none | known | popup | mixed")
    p.add_argument("--max-steps", type=int, default=200, help="episode length bound")
    p.add_argument("--dt", type=float, default=0.5)
    p.add_argument("--replan-prob", type=float, default=0.01,
                   help="probability that an agent replans in a step (random action)")
    p.add_argument("--pool", type=int, default=8, help="generated scenarios cycled through")
    p.add_argument("--samples", type=int, default=20, help="memory samples over the run")
    p.add_argument("--warmup", type=int, default=None, help="steps before the first sample")
    p.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> int:
    res = soak(steps=args.steps, family=args.family, n_uavs=args.n_uavs, threats=args.threats,
               max_steps=args.max_steps, dt=args.dt, replan_prob=args.replan_prob,
               pool=args.pool, samples=args.samples, seed=args.seed, warmup=args.warmup)
    return 1 if res["non_finite"] else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m unison.scripts.soak", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    args = p.parse_args(argv)
    try:
        return run(args)
    except ValueError as e:
        print(f"soak: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
