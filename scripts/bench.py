"""Benchmarks that print their figures: ``python -m unison.scripts.bench curves``.

:func:`bench_curves` measures the batch Dubins kernel (shortest lengths per
second) and, for every curve family whose module imports, the mean time to build
one path (``shortest``, ``lengthen`` and, for PH families, ``flyable``) over
random pose pairs. Speed goals live here, never in timed unit tests. Other
benchmarks register in :data:`BENCHES` (name -> function taking the parsed
arguments).
"""

from __future__ import annotations

import argparse
import importlib
import math
import time
from collections.abc import Callable, Sequence

import numpy as np
from unison.planners import Limits, NoPathError
from unison.planners.families import FAMILIES_2D, FAMILIES_3D, get_family

__all__ = ["bench_curves", "BENCHES", "add_arguments", "run", "main"]


def _random_poses(rng: np.random.Generator, n: int, dim: int, box: float) -> np.ndarray:
    if dim == 2:
        return np.column_stack([rng.uniform(-box, box, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    return np.column_stack([rng.uniform(-box, box, (n, 2)), rng.uniform(-box / 4, box / 4, n),
                            rng.uniform(-math.pi, math.pi, n),
                            rng.uniform(-math.radians(20), math.radians(20), n)])


def _mean_us(fn: Callable, pairs) -> tuple[float, int]:
    """Mean wall time per call in microseconds, and how many calls raised
    NoPathError (those are timed too: the caller pays for them)."""
    fails = 0
    t0 = time.perf_counter()
    for s, g in pairs:
        try:
            fn(s, g)
        except NoPathError:
            fails += 1
    return (time.perf_counter() - t0) / max(len(pairs), 1) * 1e6, fails


def _batch_rate(n: int, seed: int, repeats: int) -> tuple[float, float | None]:
    """(our batch rate, OMPL's rate) in pose pairs per second, best of ``repeats``
    rounds that time both in turn; OMPL's ``DubinsStateSpace.distance`` (the same
    shortest length) is called once per pair on states made beforehand, on the first
    20,000 pairs; None without the ``ompl`` package (the ``bench`` extra)."""
    from unison.planners import dubins

    rng = np.random.default_rng(seed)
    S = _random_poses(rng, n, 2, 10.0)
    G = _random_poses(rng, n, 2, 10.0)
    dubins.shortest_lengths(S[:1000], G[:1000], 1.0)  # warm-up
    anchor = _ompl_distance(S[:20000], G[:20000])
    best, best_ompl = math.inf, math.inf
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        dubins.shortest_lengths(S, G, 1.0)
        best = min(best, time.perf_counter() - t0)
        if anchor is not None:
            t0 = time.perf_counter()
            anchor()
            best_ompl = min(best_ompl, (time.perf_counter() - t0) / min(n, 20000))
    return n / best, (1.0 / best_ompl if anchor is not None else None)


def _ompl_distance(S: np.ndarray, G: np.ndarray) -> Callable | None:
    """A call that computes OMPL's Dubins distance (r = 1) for each row pair, or None
    where OMPL does not import."""
    try:
        from ompl import base as ob
    except ImportError:
        return None
    space = ob.DubinsStateSpace(1.0)
    states = []
    for rows in (S, G):
        col = []
        for x, y, h in rows.tolist():
            st = space.allocState()
            st.setX(x)
            st.setY(y)
            st.setYaw(h)
            col.append(st)
        states.append(col)
    dist = space.distance
    return lambda: [dist(a, b) for a, b in zip(*states)]


def bench_curves(n_batch: int = 1_000_000, n_pairs: int = 300, n_lengthen: int = 50,
                 seed: int = 0, repeats: int = 3, families: Sequence[str] | None = None,
                 print_fn=print) -> dict:
    """Print and return the curve figures.

    * ``dubins_batch_per_s``: :func:`dubins.shortest_lengths` on ``n_batch``
      random pose pairs (positions in a 20 r box, any headings, r = 1; best of
      ``repeats``), plus the scalar ``dubins.shortest`` rate and, with OMPL
      installed, OMPL's per-call rate (``ompl_per_s``; goal: the batch 10x it);
    * per family that imports: mean microseconds of ``FAMILY.shortest`` over
      ``n_pairs`` random pairs, of ``FAMILY.lengthen`` to 1.3 x the shortest
      length over ``n_lengthen`` pairs, and for ``ph`` / ``ph3d`` of ``flyable``;
      with the count of NoPathError outcomes (``families``: default all).
    """
    out: dict = {"families": {}, "skipped": {}}
    rng = np.random.default_rng(seed)
    try:
        from unison.planners import dubins
    except Exception as e:  # pragma: no cover - reported, not fatal
        print_fn(f"dubins batch: skipped, module does not import ({e!r})")
    else:
        rate, ompl = _batch_rate(int(n_batch), seed, repeats)
        out["dubins_batch_per_s"] = rate
        out["ompl_per_s"] = ompl
        S, G = _random_poses(rng, 2000, 2, 10.0), _random_poses(rng, 2000, 2, 10.0)
        t0 = time.perf_counter()
        for s, g in zip(S, G):
            dubins.shortest(s, g, 1.0)
        out["dubins_scalar_per_s"] = len(S) / (time.perf_counter() - t0)
        print_fn(f"dubins batch shortest lengths: {rate / 1e6:.2f} M/s (n = {n_batch:,}); "
                 f"scalar dubins.shortest: {out['dubins_scalar_per_s'] / 1e3:.1f} k/s")
        print_fn(f"OMPL DubinsStateSpace.distance, one call per pair: {ompl / 1e6:.2f} M/s; "
                 f"batch / OMPL: {rate / ompl:.1f}x (goal: 10x)" if ompl is not None else
                 "OMPL: skipped (pip install -e '.[bench]')")

    print_fn(f"{'family':<10}{'shortest us':>13}{'fails':>7}{'lengthen us':>13}{'fails':>7}"
             f"{'flyable us':>12}{'fails':>7}")
    for name in (FAMILIES_2D + FAMILIES_3D) if families is None else tuple(families):
        try:
            fam = get_family(name)
        except Exception as e:
            out["skipped"][name] = repr(e)
            print_fn(f"{name:<10}skipped: module does not import ({type(e).__name__}: {e})")
            continue
        dim = fam.dim
        limits = (Limits(kappa_max=1.0) if dim == 2 else
                  Limits(kappa_max=1.0, tau_max=1.0, climb_max=math.radians(30)))
        box = 20.0
        P = list(zip(_random_poses(rng, n_pairs, dim, box), _random_poses(rng, n_pairs, dim, box)))
        try:
            row = _time_family(name, fam, limits, P, n_lengthen)
        except Exception as e:  # a family under construction must not stop the others
            out["families"][name] = {"error": repr(e)}
            print_fn(f"{name:<10}error while timing: {type(e).__name__}: {e}")
            continue
        out["families"][name] = row
        fly_txt = (f"{row['flyable_us']:>12.1f}{row['flyable_fails']:>7}"
                   if "flyable_us" in row else f"{'-':>12}{'':>7}")
        print_fn(f"{name:<10}{row['shortest_us']:>13.1f}{row['shortest_fails']:>7}"
                 f"{row['lengthen_us']:>13.1f}{row['lengthen_fails']:>7}" + fly_txt)
    return out


def _time_family(name: str, fam, limits: Limits, P: list, n_lengthen: int) -> dict:
    row: dict = {}
    row["shortest_us"], row["shortest_fails"] = _mean_us(
        lambda s, g: fam.shortest(s, g, limits), P)
    jobs = []
    for s, g in P[:n_lengthen]:
        try:
            jobs.append((s, g, 1.3 * fam.shortest(s, g, limits).length))
        except NoPathError:
            continue
    row["lengthen_us"], row["lengthen_fails"] = _mean_us(
        lambda s, g: fam.lengthen(s, g[0], g[1], limits), [(s, (g, L)) for s, g, L in jobs])
    fly = _flyable_fn(name, limits)
    if fly is not None:
        row["flyable_us"], row["flyable_fails"] = _mean_us(fly, P[:n_lengthen])
    return row


def _flyable_fn(name: str, limits: Limits):
    """``ph.flyable(start, goal, kappa_max)`` / ``ph3d.flyable(..., tau_max)`` if present."""
    if name not in ("ph", "ph3d"):
        return None
    mod = importlib.import_module(f"unison.planners.{name}")
    fn = getattr(mod, "flyable", None)
    if fn is None:
        return None
    if name == "ph":
        return lambda s, g: fn(s, g, limits.kappa_max)
    return lambda s, g: fn(s, g, limits.kappa_max, limits.tau_max)


def _run_curves(args) -> dict:
    return bench_curves(n_batch=args.n_batch, n_pairs=args.pairs, n_lengthen=args.lengthen,
                        seed=args.seed, repeats=args.repeats, families=args.families)


def _run_plan(args):
    from unison.scripts.bench_plan import bench_plan

    kw = {"families": args.families} if args.families else {}
    return bench_plan(seed=args.seed, repeats=args.repeats, **kw)


def _run_scale(args):
    from unison.scripts.bench_plan import bench_scale

    return bench_scale(seed=args.seed, repeats=args.repeats)


def _run_clutter(args):
    from unison.scripts.bench_plan import CLUTTER_CASES, bench_clutter

    cases = [c for c in CLUTTER_CASES if not args.families or c[0] in args.families]
    return bench_clutter(cases, seeds=range(100, 100 + args.seeds))


def _run_env(args):
    from unison.scripts.bench_env import bench_env

    kw = {"families": args.families} if args.families else {}
    return bench_env(seed=args.seed, repeats=args.repeats, **kw)


#: name -> function(parsed args)
BENCHES: dict[str, Callable] = {"curves": _run_curves, "plan": _run_plan, "scale": _run_scale,
                                "env": _run_env, "clutter": _run_clutter}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    # no argparse choices: Python 3.11 checks a list default against them
    parser.add_argument("what", nargs="*", default=None, metavar="BENCH",
                        help=f"benchmarks to run, of {sorted(BENCHES)} (default: curves)")
    parser.add_argument("--n-batch", type=int, default=1_000_000,
                        help="pose pairs for the batch Dubins kernel")
    parser.add_argument("--pairs", type=int, default=300,
                        help="pose pairs per family for the construction time")
    parser.add_argument("--lengthen", type=int, default=50,
                        help="pose pairs per family for lengthen / flyable")
    parser.add_argument("--families", nargs="+", default=None,
                        help="curve families to time (default: all that import)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=20,
                        help="clutter: generated scenarios per case (seeds 100, 101, ...)")


def run(args) -> int:
    whats = args.what or ["curves"]
    unknown = [w for w in whats if w not in BENCHES]
    if unknown:
        raise ValueError(f"benchmarks must be among {sorted(BENCHES)}, got {unknown}")
    for what in whats:
        BENCHES[what](args)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m unison.scripts.bench",
                                     description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except ValueError as e:
        parser.error(str(e))


if __name__ == "__main__":
    raise SystemExit(main())
