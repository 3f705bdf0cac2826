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
from typing import TYPE_CHECKING

import numpy as np

from . import figures

if TYPE_CHECKING:
    from unison.planners import Family
    from unison.planners.coordination import Plan
    from unison.planners.scenario import Scenario

__all__ = ["add_arguments", "load_scenario", "pair_summary", "format_table", "run"]

# Work bounds of the table (see pair_summary): samples per pair-grid, refined
# pairs per UAV, the fleet size up to which pruned pairs' crossings are sought.
_SAMPLE_BUDGET = 20_000_000
_REFINE_PER_UAV = 4
_CROSSINGS_MAX_UAVS = 30


def add_arguments(p: argparse.ArgumentParser) -> None:
    from unison.planners.scenarios import NAMES

    p.add_argument("--scenario", required=True,
                   help=f"a named scenario ({', '.join(NAMES)}) or a .toml/.json file")
    p.add_argument("--family", default=None,
                   help="curve family (default: the scenario's own family hint)")
    p.add_argument("--out", default=None, help="write the figures to this folder")
    p.add_argument("--max-iterations", type=int, default=None,
                   help="bound of the coordinator's test-replan loop")
    p.epilog = "exit status: 0 when the plan is ok, 1 when it is not, 2 on bad input"


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split())


def load_scenario(spec: str) -> Scenario:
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


def _family(scenario: Scenario, name: str | None) -> Family:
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


def pair_summary(scenario: Scenario, plan: Plan) -> dict[tuple[int, int], dict]:
    """Per pair ``(i, j)``, i < j: minimum equal-time separation ``min_sep``, the
    required ``R_i + R_j``, the ``crossings`` ``(s_i, s_j, |s_i - s_j|)`` and their
    figures ``gaps`` (thesis eq. 4.2.5), and whether the safety check recorded the
    pair (``recorded``).

    The safety check refines only separations below the requirement and keeps no
    record of pairs it pruned because they never come near each other *at equal
    time* (their paths may still cross). So every pair is sampled here on one
    common time grid (all pairs at once, in numpy), and for each UAV the pairs
    whose sampled minimum could be its smallest (within the grid's Lipschitz
    bound, at most ``_REFINE_PER_UAV`` of them) are refined: the per-UAV minimum
    is exact, other pairs' ``min_sep`` may be a sample above the truth by at most
    one grid step. Crossings of pruned pairs are found for fleets up to
    ``_CROSSINGS_MAX_UAVS``; above, those are None (unknown).
    """
    from unison.planners import safety

    n = scenario.n_uavs
    ps = plan.paths
    live = [k for k in range(n) if ps[k] is not None]
    out: dict[tuple[int, int], dict] = {}
    for pr in plan.report.get("pairs", ()):
        out[(pr["i"], pr["j"])] = {"min_sep": pr["equal_time_min"], "required": pr["required"],
                                   "crossings": list(pr["crossings"]),
                                   "gaps": [g for _, _, g in pr["crossings"]],
                                   "recorded": True}
    if len(live) < 2:
        return out
    v = np.array([scenario.uavs[k].speed for k in live])
    T = max(ps[k].length / scenario.uavs[k].speed for k in live)
    m = int(np.clip(_SAMPLE_BUDGET // len(live) ** 2, 201, 4001))
    t = np.linspace(0.0, T, m)
    P = np.stack([ps[k].positions(vk * t) for k, vk in zip(live, v)])   # (n, m, dim)
    D = np.empty((len(live), len(live)))
    for a in range(len(live)):
        D[a] = np.linalg.norm(P[a][None] - P, axis=2).min(axis=1)
    # |r_a(v_a t) - r_b(v_b t)| is (v_a + v_b)-Lipschitz in t: nothing hides deeper
    slack = 2.0 * float(v.max()) * (t[1] - t[0]) / 2.0
    np.fill_diagonal(D, np.inf)
    sampled = {}
    for a, ka in enumerate(live):
        for b in range(a + 1, len(live)):
            sampled[(ka, live[b])] = float(D[a, b])
    refined: dict[tuple[int, int], float] = {}
    equal_speeds = len(set(v.tolist())) == 1
    for a, ka in enumerate(live):
        order = np.argsort(D[a])[:_REFINE_PER_UAV]
        for b in order[D[a, order] <= D[a, order[0]] + slack]:
            key = tuple(sorted((ka, live[int(b)])))
            if key in refined:
                continue
            i, j = key
            if equal_speeds:
                refined[key] = safety.min_equal_time_separation(ps[i], ps[j])[0]
            else:
                refined[key] = float(figures.separation_profile(
                    ps[i], ps[j], scenario.uavs[i].speed, scenario.uavs[j].speed,
                    20001)[1].min())
    find_crossings = n <= _CROSSINGS_MAX_UAVS
    boxes = {k: (P[a].min(axis=0) - slack, P[a].max(axis=0) + slack)
             for a, k in enumerate(live)}
    for (i, j), sep in sampled.items():
        sep = min(sep, refined.get((i, j), math.inf))
        if (i, j) in out:
            out[(i, j)]["min_sep"] = min(sep, out[(i, j)]["min_sep"])
            continue
        (lo_i, hi_i), (lo_j, hi_j) = boxes[i], boxes[j]
        if not ((lo_i <= hi_j) & (lo_j <= hi_i)).all():
            cross = []
        elif find_crossings:
            cross = [(a, b, abs(a - b)) for a, b in safety.crossings(ps[i], ps[j])]
        else:
            cross = None
        need = scenario.uavs[i].safety_radius + scenario.uavs[j].safety_radius
        out[(i, j)] = {"min_sep": sep, "required": need, "crossings": cross,
                       "gaps": None if cross is None else [g for _, _, g in cross],
                       "recorded": False}
    return out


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
    if "route" in params:  # a route of several waypoints around the threats (its last leg above)
        bits.append(f"route={len(params['route'])}wp")
    return ",".join(bits) or "-"


def format_table(scenario: Scenario, plan: Plan, family: Family,
                 pairs: dict | None = None) -> str:
    """The per-UAV table (see the module docstring); lengths to 1e-9. ``pairs``:
    :func:`pair_summary` when already computed. A trailing ``?`` in the crossings
    says that some pairs' crossings were not computed (large fleets)."""
    pairs = pair_summary(scenario, plan) if pairs is None else pairs
    n = scenario.n_uavs
    best = [(math.inf, "-")] * n
    crossings: list[list[str]] = [[] for _ in range(n)]
    unknown = [False] * n
    for (a, b), pr in sorted(pairs.items()):
        for i, other in ((a, b), (b, a)):
            if not math.isnan(pr["min_sep"]) and pr["min_sep"] < best[i][0]:
                best[i] = (pr["min_sep"], str(other))
            if pr["gaps"] is None:
                unknown[i] = True
            elif pr["gaps"]:
                crossings[i].append(f"{other}:" + ",".join(f"{g:.4f}" for g in pr["gaps"]))
    rows = []
    for i in range(n):
        entry = plan.report["uavs"][i]
        length = "-" if math.isnan(entry["length"]) else f"{entry['length']:.9f}"
        sep = "-" if math.isinf(best[i][0]) else f"{best[i][0]:.6f}"
        cross = ";".join(crossings[i] + (["?"] if unknown[i] else [])) or "-"
        rows.append((str(i), _params_token(entry["params"], tuple(family.param_names)),
                     length, sep, best[i][1], cross))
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
