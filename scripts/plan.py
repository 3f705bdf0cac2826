"""``unison plan``: coordinate one scenario and print (and draw) the result.

The scenario is a named one (``unison.planners.scenarios.NAMES``) or a ``.toml`` /
``.json`` file (``Scenario.load``); the family defaults to the scenario's own
hint. The table has one row per UAV: its word and parameters, its length, its
smallest equal-time separation from any other UAV (and which one), and the
thesis's eq. 4.2.5 figure ``|s_a - s_b|`` at each crossing with another path.
With ``--out`` the figures of :func:`unison.scripts.figures.scenario_figures`
are written there.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from . import figures

__all__ = ["add_arguments", "load_scenario", "pair_summary", "format_table", "run"]

# Up to this fleet size every pair's separation is refined and every pair's
# crossings found here; above, only the safety check's records are shown.
_EXACT_PRUNED_MAX_UAVS = 60


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", required=True,
                   help="a named scenario (see --list) or a .toml/.json scenario file")
    p.add_argument("--family", default=None,
                   help="curve family (default: the scenario's own family hint)")
    p.add_argument("--out", default=None, help="write the figures to this folder")
    p.add_argument("--max-iterations", type=int, default=None,
                   help="bound of the coordinator's test-replan loop")


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())


def load_scenario(spec: str):
    """The named scenario ``spec`` or the scenario file at ``spec``."""
    from unison.planners.scenario import Scenario
    from unison.planners.scenarios import NAMES, named

    if spec in NAMES:
        return named(spec)
    path = Path(spec)
    if path.suffix.lower() not in (".toml", ".json"):
        raise ValueError(f"--scenario must be one of {list(NAMES)} or a .toml/.json file, "
                         f"got {spec!r}")
    if not path.is_file():
        raise ValueError(f"--scenario: no such file {spec!r}")
    try:
        return Scenario.load(path)
    except ValueError as e:
        raise ValueError(f"--scenario {spec}: {_one_line(e)}") from None


def _family(scenario, name: str | None):
    from unison.planners import get_family

    name = name or scenario.family
    if not name:
        raise ValueError("--family is required: the scenario names no family")
    try:
        fam = get_family(name)
    except ValueError as e:
        raise ValueError(f"--family: {_one_line(e)}") from None
    if fam.dim != scenario.dim:
        raise ValueError(f"--family {name!r} is {fam.dim}D but the scenario is "
                         f"{scenario.dim}D")
    return fam


def pair_summary(scenario, plan) -> dict[tuple[int, int], dict]:
    """Per pair ``(i, j)``, i < j: minimum equal-time separation ``min_sep``, the
    required ``R_i + R_j``, the ``crossings`` ``(s_i, s_j, |s_i - s_j|)`` and their
    figures ``gaps`` (thesis eq. 4.2.5) and whether the safety check recorded the
    pair (``recorded``).

    The safety check refines only separations below the requirement and keeps no
    record of pairs it pruned because they never come near each other *at equal
    time* (their paths may still cross). For fleets up to 60 UAVs every pair's
    separation is therefore refined here (equal speeds; sampled finely for
    unequal ones) and the crossings of pruned pairs computed; above, a pruned
    pair's ``min_sep`` is nan (known only to exceed ``required``) and its
    ``crossings`` and ``gaps`` None.
    """
    from unison.planners import safety

    out: dict[tuple[int, int], dict] = {}
    for pr in plan.report.get("pairs", ()):
        out[(pr["i"], pr["j"])] = {"min_sep": pr["equal_time_min"], "required": pr["required"],
                                   "crossings": list(pr["crossings"]),
                                   "gaps": [g for _, _, g in pr["crossings"]],
                                   "recorded": True}
    n = scenario.n_uavs
    ps = plan.paths
    if n > _EXACT_PRUNED_MAX_UAVS:
        for i in range(n):
            for j in range(i + 1, n):
                if (i, j) not in out and ps[i] is not None and ps[j] is not None:
                    need = scenario.uavs[i].safety_radius + scenario.uavs[j].safety_radius
                    out[(i, j)] = {"min_sep": math.nan, "required": need, "crossings": None,
                                   "gaps": None, "recorded": False}
        return out
    equal_speeds = len({u.speed for u in scenario.uavs}) == 1
    boxes = [None if p is None else _aabb(p) for p in ps]
    for i in range(n):
        for j in range(i + 1, n):
            if ps[i] is None or ps[j] is None:
                continue
            if equal_speeds:
                sep = safety.min_equal_time_separation(ps[i], ps[j])[0]
            else:
                sep = float(figures.separation_profile(
                    ps[i], ps[j], scenario.uavs[i].speed, scenario.uavs[j].speed,
                    20001)[1].min())
            if (i, j) in out:
                rec = out[(i, j)]
                rec["min_sep"] = min(sep, rec["min_sep"])
                continue
            (lo_i, hi_i), (lo_j, hi_j) = boxes[i], boxes[j]
            meet = bool(((lo_i <= hi_j) & (lo_j <= hi_i)).all())
            cross = ([(a, b, abs(a - b)) for a, b in safety.crossings(ps[i], ps[j])]
                     if meet else [])
            need = scenario.uavs[i].safety_radius + scenario.uavs[j].safety_radius
            out[(i, j)] = {"min_sep": sep, "required": need, "crossings": cross,
                           "gaps": [g for _, _, g in cross], "recorded": False}
    return out


def _aabb(path):
    xyz = path.positions(path.grid(400))
    # a point between samples is within half a sample step of one
    pad = 0.5 * path.length / 399 + 1e-9
    return xyz.min(axis=0) - pad, xyz.max(axis=0) + pad


def _params_token(params: dict | None, names: tuple[str, ...]) -> str:
    """Word and parameters as one space-free token, e.g. ``RSL,radius=1.2,wp=+5.97``."""
    if params is None:
        return "-"
    bits = [str(params["word"])] if "word" in params else []
    for k in names:
        if k in params:
            bits.append(f"{k}={params[k]:.6g}")
    if "radii" in params and len(set(params["radii"])) > 1:
        bits.append("radii=" + "/".join(f"{r:.6g}" for r in params["radii"]))
    if "waypoint_offset" in params:
        bits.append(f"wp={params['waypoint_offset']:+.6g}")
        if "waypoint_vertical" in params and params["waypoint_vertical"]:
            bits.append(f"wpz={params['waypoint_vertical']:+.6g}")
    return ",".join(bits) or "-"


def format_table(scenario, plan, family, pairs: dict | None = None) -> str:
    """The per-UAV table (see the module docstring); lengths to 1e-9. ``pairs``:
    :func:`pair_summary` when already computed."""
    pairs = pair_summary(scenario, plan) if pairs is None else pairs
    rows = []
    for i in range(scenario.n_uavs):
        entry = plan.report["uavs"][i]
        length = "-" if math.isnan(entry["length"]) else f"{entry['length']:.9f}"
        best, partner, crossings = math.inf, "-", []
        for (a, b), pr in sorted(pairs.items()):
            if i not in (a, b):
                continue
            other = b if a == i else a
            if not math.isnan(pr["min_sep"]) and pr["min_sep"] < best:
                best, partner = pr["min_sep"], str(other)
            if pr["gaps"] is None:
                crossings.append(f"{other}:?")
            elif pr["gaps"]:
                crossings.append(f"{other}:" + ",".join(f"{g:.4f}" for g in pr["gaps"]))
        sep = "-" if math.isinf(best) else f"{best:.6f}"
        rows.append((str(i), _params_token(entry["params"], tuple(family.param_names)),
                     length, sep, partner, ";".join(crossings) or "-"))
    head = ("uav", "word/params", "length", "min_sep", "with", "crossings |s_a-s_b|")
    widths = [max(len(r[k]) for r in [head, *rows]) for k in range(len(head) - 1)]
    lines = []
    for r in [head, *rows]:
        cells = [c.ljust(w) if k == 1 else c.rjust(w) for k, (c, w) in enumerate(zip(r, widths))]
        lines.append("  ".join(cells) + "  " + r[-1])
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from unison.planners import plan as make_plan

    scenario = load_scenario(args.scenario)
    fam = _family(scenario, args.family)
    if args.max_iterations is not None and args.max_iterations < 1:
        raise ValueError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    result = make_plan(scenario, fam, max_iterations=args.max_iterations)
    title = scenario.name or args.scenario
    print(f"scenario {title}: {scenario.n_uavs} UAVs, {scenario.dim}D, family {fam.name}, "
          f"{len(scenario.threats)} threats")
    pairs = pair_summary(scenario, result)
    print(format_table(scenario, result, fam, pairs))
    print(f"common length {result.length:.9f}, arrival time {result.arrival_time:.9f}, "
          f"iterations {result.report['iterations']}")
    print(f"ok: {result.ok}" + ("" if result.ok else f"; reason: {result.reason}"))
    if args.out:
        flyable = figures.flyable_paths(scenario, fam)
        known = [{"i": i, "j": j, **pr} for (i, j), pr in sorted(pairs.items())
                 if pr["crossings"]]
        for path in figures.scenario_figures(scenario, fam, result, flyable, args.out,
                                             pairs=known):
            print(f"wrote {path}")
    return 0 if result.ok else 1
