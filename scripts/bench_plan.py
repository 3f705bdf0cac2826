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
proportion to N times the path length. :func:`bench_clutter` (``unison bench
clutter``) plans the generated scenarios among 5 threats of
:data:`CLUTTER_CASES` over seeds 100, 101, ... and reports the share of plans
that are ok and pass :func:`check_plan` (goal: 95 %), the time per plan, and
whether the failures are threat or separation conflicts.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

from unison.planners import safety, scenarios
from unison.planners.base import check_int
from unison.planners.coordination import plan

__all__ = ["CLUTTER_CASES", "bench_clutter", "bench_plan", "bench_scale", "check_plan"]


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


#: The clutter targets of issue 17 (family, N UAVs), each among 5 threats.
CLUTTER_CASES: tuple[tuple[str, int], ...] = (
    ("dubins", 10), ("clothoid", 10), ("ph", 10), ("dubins", 30), ("ph", 30),
    ("dubins3d", 10), ("ph3d", 10))


def check_plan(p, sc, rtol: float = 1e-9) -> str:
    """'' when the plan ``p`` of ``sc`` holds, judged without the coordinator's own
    verdict: one path per UAV, every path flyable, equal arrival times to ``rtol``
    and a fresh :func:`~unison.planners.safety.check` on a grid 4x finer than its
    default (equal-time separation, eq. 4.2.1, and threat clearance, eq. 5.1.1);
    else what fails."""
    if any(q is None for q in p.paths):
        return "a UAV has no path"
    bad = [i for i, (q, u) in enumerate(zip(p.paths, sc.uavs)) if not q.is_flyable(u.limits)]
    if bad:
        return f"not flyable: UAVs {bad}"
    times = [q.length / u.speed for q, u in zip(p.paths, sc.uavs)]
    if max(times) - min(times) > 2.0 * rtol * max(times):
        return f"arrival times differ by {max(times) - min(times):.3g}"
    step = min(u.safety_radius for u in sc.uavs) / 16.0
    rep = safety.check(list(p.paths), [u.safety_radius for u in sc.uavs], sc.threats,
                       known_only=True, speeds=[u.speed for u in sc.uavs], step=step)
    c = rep.conflicts()
    return f"{len(c)} conflicts" if c else ""


def bench_clutter(cases=CLUTTER_CASES, seeds: Sequence[int] = range(100, 120),
                  n_threats: int = 5, config=None, print_fn=print) -> list[dict]:
    """For each (family, N) of ``cases``: plan ``generate(N, seed=s, n_threats=...)``
    for every seed, and report the share of plans that are ``ok`` and pass
    :func:`check_plan`, the mean and worst time per plan, and what the failures
    are (``threat``: some UAV meets a threat; ``pair``: separation conflicts only;
    ``other``: no path of the common length, ...). Returns one row per case, with
    the failing seeds and their reasons."""
    n_threats = check_int("n_threats", n_threats, 0)
    seeds = [check_int("seeds", s, 0) for s in seeds]
    if not seeds:
        raise ValueError("seeds must hold at least one seed")
    for fam in dict.fromkeys(f for f, _ in cases):  # each family's compiled kernels, untimed
        plan(scenarios.generate(n_uavs=3, dim=3 if fam in ("dubins3d", "airplane", "ph3d")
                                else 2, seed=0), fam)
    rows = []
    print_fn(f"{'family':<10}{'N':>5}{'thr':>5}{'seeds':>7}{'ok+check':>10}{'mean s':>9}"
             f"{'max s':>8}{'threat':>8}{'pair':>6}{'other':>7}")
    for fam, n in cases:
        dim = 3 if fam in ("dubins3d", "airplane", "ph3d") else 2
        good, times, kinds, fails = 0, [], {"threat": 0, "pair": 0, "other": 0}, []
        for s in seeds:
            sc = scenarios.generate(n_uavs=int(n), dim=dim, seed=s, n_threats=n_threats)
            t0 = time.perf_counter()
            p = plan(sc, fam, config=config)
            times.append(time.perf_counter() - t0)
            why = check_plan(p, sc) if p.ok else p.reason
            if p.ok and not why:
                good += 1
                continue
            fails.append((s, why))
            left = p.safety.conflicts() if p.safety is not None else []
            if any(hasattr(c, "threat_index") for c in left):
                kinds["threat"] += 1
            elif left:
                kinds["pair"] += 1
            else:
                kinds["other"] += 1
        row = {"family": fam, "n": int(n), "n_threats": n_threats, "seeds": len(seeds),
               "ok": good, "rate": good / len(seeds), "mean_time": sum(times) / len(times),
               "max_time": max(times), **kinds, "failures": fails}
        rows.append(row)
        print_fn(f"{fam:<10}{n:>5}{n_threats:>5}{len(seeds):>7}{row['rate']:>9.0%} "
                 f"{row['mean_time']:>9.3f}{row['max_time']:>8.2f}{kinds['threat']:>8}"
                 f"{kinds['pair']:>6}{kinds['other']:>7}")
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
