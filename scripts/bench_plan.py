"""Benchmark of the analytical coordinator: planning time and pair tests against N.

Run ``python -m unison.scripts.bench_plan`` (or call :func:`bench_plan`). Goals:
100 Dubins UAVs planned in under 2 s, and at most 4x more time from 100 to 300
UAVs (lengthening is one family call per UAV, safety checks are pruned, and
replanning touches only the conflicting UAVs). :func:`bench_scale` (``unison
bench scale``) times 100, 300 and 1000 free-space Dubins UAVs and 100 among 10
threats in one run; the goal is at most 15x the time of 100 UAVs for 1000. The
generator's fleets fly farther as they grow (the gap between the lattices grows
with their height, ~sqrt(N)), so the last column, the time per UAV and unit of
path length, is what pair pruning keeps flat: the sampled tests cost in
proportion to N times the path length.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

from unison.planners import scenarios
from unison.planners.base import check_int
from unison.planners.coordination import plan

__all__ = ["bench_plan", "bench_scale"]


def bench_plan(ns: Sequence[int] = (10, 30, 100, 300),
               families: Sequence[str] = ("dubins",), seed: int = 0,
               repeats: int = 1, print_fn=print, n_threats: int = 0) -> list[dict]:
    """Plan generated scenarios of ``ns`` UAVs (among ``n_threats`` threats) per
    family; print and return one row per (family, N): best wall time over
    ``repeats``, iterations, the pairs the safety test examined in full, family
    calls, safety checks (full tests and the replanning screens), the common
    arrival time ``T``, ``ok``, and the time per UAV and unit of mean path length
    (``us_per_uav_length``, microseconds)."""
    repeats = check_int("repeats", repeats, 1)
    n_threats = check_int("n_threats", n_threats, 0)
    rows = []
    print_fn(f"{'family':<10}{'N':>6}{'thr':>5}{'time s':>10}{'ok':>5}{'iter':>6}{'pairs':>8}"
             f"{'replans':>9}{'fam calls':>11}{'checks':>8}{'T':>10}{'us/(N L)':>10}")
    for fam in families:
        dim = 3 if fam in ("dubins3d", "airplane", "ph3d") else 2
        prev = None
        for n in ns:
            sc = scenarios.generate(n_uavs=int(n), dim=dim, seed=seed, n_threats=n_threats)
            best, p = float("inf"), None
            for _ in range(repeats):
                t0 = time.perf_counter()
                p = plan(sc, fam)
                best = min(best, time.perf_counter() - t0)
            r = p.report
            known = [L for L in p.lengths if L is not None]
            per = best / (len(known) * (sum(known) / len(known))) * 1e6 if known else 0.0
            row = {"family": fam, "n": int(n), "n_threats": n_threats, "time": best,
                   "ok": p.ok, "iterations": r["iterations"], "pairs": len(r["pairs"]),
                   "replans": sum(1 for s in r["steps"] if s["uav"] is not None),
                   "family_calls": r["family_calls"], "safety_checks": r["safety_checks"],
                   "arrival_time": p.arrival_time, "reason": p.reason,
                   "us_per_uav_length": per}
            rows.append(row)
            print_fn(f"{fam:<10}{n:>6}{n_threats:>5}{best:>10.3f}{'y' if p.ok else 'n':>5}"
                     f"{row['iterations']:>6}{row['pairs']:>8}{row['replans']:>9}"
                     f"{row['family_calls']:>11}{row['safety_checks']:>8}"
                     f"{p.arrival_time:>10.2f}{per:>10.2f}"
                     + (f"  growth x{best / prev:.2f}" if prev else ""))
            prev = best
    return rows


def bench_scale(seed: int = 0, repeats: int = 1, ns: Sequence[int] = (100, 300, 1000),
                threat_uavs: int = 100, n_threats: int = 10, print_fn=print) -> dict:
    """The scale figures in one run: free-space Dubins plans of ``ns`` UAVs, then
    ``threat_uavs`` UAVs among ``n_threats`` threats (time and ``ok``), after a
    small plan that loads the compiled kernels; prints and returns the rows and
    the ratio of the largest N's time to the smallest's (goal: at most 15 for
    1000 against 100)."""
    plan(scenarios.generate(n_uavs=5, seed=seed), "dubins")  # kernels, not timed
    free = bench_plan(ns, ("dubins",), seed=seed, repeats=repeats, print_fn=print_fn)
    cluttered = bench_plan((threat_uavs,), ("dubins",), seed=seed, repeats=repeats,
                           print_fn=print_fn, n_threats=n_threats)
    ratio = free[-1]["time"] / free[0]["time"]
    print_fn(f"{free[-1]['n']} / {free[0]['n']} free-space UAVs: x{ratio:.1f} the time; "
             f"{threat_uavs} UAVs among {n_threats} threats: {cluttered[0]['time']:.2f} s, "
             f"ok {cluttered[0]['ok']}")
    return {"free": free, "threats": cluttered, "ratio": ratio}


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ns", type=int, nargs="+", default=[10, 30, 100, 300])
    ap.add_argument("--families", nargs="+", default=["dubins"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--others", action="store_true",
                    help="then the other families at N = 10 and 30")
    a = ap.parse_args(argv)
    bench_plan(a.ns, a.families, seed=a.seed, repeats=a.repeats)
    if a.others:
        rest = [f for f in ("clothoid", "ph", "dubins3d", "airplane", "ph3d")
                if f not in a.families]
        bench_plan((10, 30), rest, seed=a.seed, repeats=a.repeats)


if __name__ == "__main__":
    main()
