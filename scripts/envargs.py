"""Command-line flags that describe an environment, shared by train, evaluate and render."""

from __future__ import annotations

import argparse
from typing import Any

FAMILIES_3D = ("dubins3d", "airplane", "ph3d")
#: reward weights settable from the command line (EnvConfig fields of the same names)
REWARD_WEIGHTS = ("w_arrival", "w_separation", "w_intrusion", "w_timeout", "w_replan")


def add_env_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("environment")
    g.add_argument("--family", default="dubins",
                   choices=["dubins", "clothoid", "ph", "dubins3d", "airplane", "ph3d"],
                   help="curve family (3D families imply --dim 3)")
    g.add_argument("--threats", default="none", choices=["none", "known", "popup", "mixed"])
    g.add_argument("--n-uavs", type=int, default=3)
    g.add_argument("--n-threats", type=int, default=None,
                   help="number of threats (default: the env's)")
    g.add_argument("--action-mode", default=None, choices=["continuous", "discrete"],
                   help="default: discrete with route and planner actions (a choice among "
                        "routes, which PPO learned best: see the README's sweep), "
                        "continuous with absolute ones")
    g.add_argument("--decisions", default="events", choices=["events", "steps"],
                   help="events (default): decide when a threat is revealed, a loss of "
                        "separation is newly predicted or --decision-interval has passed; "
                        "steps: every dt")
    g.add_argument("--decision-interval", default="none", metavar="S",
                   help="seconds between periodic decisions in events mode (default "
                        "'none': only at revealed threats and predicted conflicts)")
    g.add_argument("--lookahead", type=float, default=None, metavar="S",
                   help="seconds of predicted separation (default: the env's)")
    g.add_argument("--action-reference", default="route",
                   choices=["route", "absolute", "planner"],
                   help="route (default): the action moves the route's waypoint, zero "
                        "keeps, the env keeps the timing; absolute: the action names a "
                        "new path; planner: a correction of the planner's decision")
    g.add_argument("--route-params", action="store_true",
                   help="route and planner actions also choose the radius or the PH "
                        "tangent scalings (which then replace the timing)")
    g.add_argument("--route-preview", action=argparse.BooleanOptionalAction, default=True,
                   help="route and planner actions: observe, for each discrete route "
                        "action, its route's clearance from the visible threats and its "
                        "length against the timing (default: on)")
    g.add_argument("--initial-plan", default="planner", choices=["planner", "shortest"])
    g.add_argument("--max-steps", type=int, default=None, help="episode limit (default: the env's)")
    g.add_argument("--scenario-pool", type=int, default=0,
                   help="draw generated scenarios from this many seeds (0: a new one each "
                        "episode); training on a pool plans each scenario once")
    g.add_argument("--scenario", default=None,
                   help="a scenario file (.toml/.json) or a named scenario; default: generated "
                        "from the seed")
    for w in REWARD_WEIGHTS:
        g.add_argument("--" + w.replace("_", "-"), type=float, default=None, metavar="W",
                       help=f"reward weight {w} (default: the env's; see its docstring)")


def env_config(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments for ``unison.envs.parallel_env`` from parsed flags (JSON-safe:
    a scenario stays a name or a path, loaded by :func:`make_env_kwargs`)."""
    if args.n_uavs < 1:
        raise ValueError(f"--n-uavs must be >= 1, got {args.n_uavs}")
    cfg: dict[str, Any] = {
        "family": args.family,
        "dim": 3 if args.family in FAMILIES_3D else 2,
        "threats": args.threats,
        "n_uavs": args.n_uavs,
        "action_mode": args.action_mode or ("continuous" if args.action_reference == "absolute"
                                            else "discrete"),
        "initial_plan": args.initial_plan,
        "decisions": args.decisions,
        "action_reference": args.action_reference,
    }
    if args.decisions == "events":
        cfg["decision_interval"] = _interval(args.decision_interval)
    if args.lookahead is not None:
        cfg["lookahead"] = args.lookahead
    if args.route_params:
        cfg["route_params"] = True
    if getattr(args, "route_preview", False) and args.action_reference != "absolute":
        cfg["route_preview"] = True
    if args.n_threats is not None:
        cfg["n_threats"] = args.n_threats
    if args.max_steps is not None:
        cfg["max_steps"] = args.max_steps
    if getattr(args, "scenario_pool", 0):
        cfg["scenario_pool"] = args.scenario_pool
    if getattr(args, "scenario", None):
        cfg["scenario"] = args.scenario
    for w in REWARD_WEIGHTS:
        if getattr(args, w, None) is not None:
            cfg[w] = getattr(args, w)
    return cfg


def _interval(text: str) -> float | None:
    if str(text).strip().lower() in ("none", "off", "0"):
        return None
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"--decision-interval must be a number of seconds or 'none', "
                         f"got {text!r}") from None
    if not v > 0.0:
        raise ValueError(f"--decision-interval must be > 0 seconds or 'none', got {text!r}")
    return v


def make_env_kwargs(cfg: dict[str, Any]) -> dict[str, Any]:
    """Turn a JSON-safe env config into ``parallel_env`` keyword arguments (loads
    a scenario given by name or file)."""
    kw = dict(cfg)
    scen = kw.get("scenario")
    if isinstance(scen, str):
        from .plan import load_scenario

        # the same checks and wording as 'unison plan --scenario'
        kw["scenario"] = load_scenario(scen)
        kw["n_uavs"] = kw["scenario"].n_uavs
        kw["dim"] = kw["scenario"].dim
    return kw
