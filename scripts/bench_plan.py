"""Benchmark of the analytical coordinator: planning time and pair tests against N.

Run ``python -m unison.scripts.bench_plan`` (or call :func:`bench_plan`). Goals:
100 Dubins UAVs planned in under 2 s, and at most 4x more time from 100 to 300
UAVs (lengthening is one family call per UAV, safety checks are pruned, and
replanning touches only the conflicting UAVs).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

from unison.planners import scenarios
from unison.planners.coordination import plan

__all__ = ["bench_plan"]


def bench_plan(ns: Sequence[int] = (10, 30, 100, 300),
               families: Sequence[str] = ("dubins",), seed: int = 0,
               repeats: int = 1, print_fn=print) -> list[dict]:
    """Plan free-space scenarios of ``ns`` UAVs per family; print and return one
    row per (family, N): best wall time over ``repeats``, iterations, the pairs
    the safety test examined in full, family calls, safety checks (full tests and
    the replanning screens), the common arrival time ``T`` and ``ok``."""
    rows = []
    print_fn(f"{'family':<10}{'N':>6}{'time s':>10}{'ok':>5}{'iter':>6}{'pairs':>8}"
             f"{'replans':>9}{'fam calls':>11}{'checks':>8}{'T':>10}")
    for fam in families:
        dim = 3 if fam in ("dubins3d", "airplane", "ph3d") else 2
        prev = None
        for n in ns:
            sc = scenarios.generate(n_uavs=int(n), dim=dim, seed=seed)
            best, p = float("inf"), None
            for _ in range(max(1, repeats)):
                t0 = time.perf_counter()
                p = plan(sc, fam)
                best = min(best, time.perf_counter() - t0)
            r = p.report
            row = {"family": fam, "n": int(n), "time": best, "ok": p.ok,
                   "iterations": r["iterations"], "pairs": len(r["pairs"]),
                   "replans": sum(1 for s in r["steps"] if s["uav"] is not None),
                   "family_calls": r["family_calls"], "safety_checks": r["safety_checks"],
                   "arrival_time": p.arrival_time, "reason": p.reason}
            rows.append(row)
            print_fn(f"{fam:<10}{n:>6}{best:>10.3f}{'y' if p.ok else 'n':>5}"
                     f"{row['iterations']:>6}{row['pairs']:>8}{row['replans']:>9}"
                     f"{row['family_calls']:>11}{row['safety_checks']:>8}"
                     f"{p.arrival_time:>10.2f}"
                     + (f"  growth x{best / prev:.2f}" if prev else ""))
            prev = best
    return rows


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
