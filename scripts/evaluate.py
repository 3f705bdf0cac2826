"""``unison evaluate``: policies on the same seeded scenarios, one table, one JSON, one plot.

Each policy plays episodes ``seed, seed + 1, ..., seed + K - 1`` of the same env
configuration, so every policy meets the same scenarios. By default those
scenarios are *held out*: generated from the scenario seeds ``HELD_OUT_BASE +
seed + k``, which no training env draws (a pool of K scenarios uses the seeds
``0 .. K-1``, a fresh scenario per episode a seed below ``HELD_OUT_BASE``), so
a learned policy is measured on scenarios it never trained on. Giving
``--scenario-pool K`` evaluates on the training pool instead (memorisation, not
replanning), and ``results.json`` says which.

Each policy acts through its own interface: a run directory's env keeps the
decision mode, action reference and observation options it was trained with
(:data:`INTERFACE_KEYS`), the planner acts with absolute continuous actions, and keep
and random use the flags given here. The scenario, its threats and the reward
weights are those of the flags for every policy, so the returns compare. Per episode: the
arrival-time spread, collisions (steps with lost separation), intrusions (steps
with a safety circle inside a threat), the path-length excess over the planner's
reference (relative, mean over UAVs) and the return (mean over UAVs). The table
gives means with 95 % intervals (Student t over episodes).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from .envargs import add_env_arguments, env_config, make_env_kwargs
from .files import atomic_write_json

METRICS = ("spread", "collisions", "intrusions", "length_excess", "return", "decisions")
#: scenario seeds of held-out evaluation start here: the env's generator draws
#: fresh scenario seeds below it (``integers(2**31 - 1)``) and pools below K
HELD_OUT_BASE = 2**31 - 1
#: the env options that make a policy's interface (a trained policy keeps its own)
INTERFACE_KEYS = ("decisions", "decision_interval", "lookahead", "action_reference",
                  "route_params", "route_dead_zone", "path_observations", "route_preview",
                  "action_mode",
                  "waypoint_dead_zone", "waypoint_scale", "vertical_scale", "k_neighbours",
                  "m_threats")


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_env_arguments(p)
    g = p.add_argument_group("evaluation")
    g.add_argument("--policy", action="append", default=None,
                   help="'keep', 'planner', 'random' or a run directory from 'unison "
                        "train'; may be given several times (default: keep, planner and "
                        "random)")
    g.add_argument("--episodes", type=int, default=20)
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--out", default=None, help="folder for results.json and results.png")


BUILTIN = ("keep", "planner", "random")


def _policy_error(e: ValueError) -> ValueError:
    """The library names its own argument; the user typed --policy."""
    msg = str(e).removeprefix("model_path: ")
    return ValueError(f"--policy: {msg}; the built-in policies are {', '.join(BUILTIN)}")


def make_agent(spec: str, env: Any, seed: int):
    from unison.agents import KeepAgent, PlannerAgent, RandomAgent, SB3Agent

    if spec == "keep":
        return KeepAgent()
    if spec == "planner":
        return PlannerAgent(env)
    if spec == "random":
        return RandomAgent(seed=seed)
    try:
        return SB3Agent(spec)
    except ValueError as e:
        raise _policy_error(e) from None


def policy_env_kwargs(cfg: dict[str, Any], spec: str) -> tuple[dict[str, Any], dict]:
    """``parallel_env`` keywords for policy ``spec`` on the scenarios of ``cfg``, and
    the policy's training config (empty for the built-in policies)."""
    kw = make_env_kwargs(cfg)
    run_cfg: dict = {}
    if spec == "planner":  # its exact decision: absolute, continuous parameters
        kw.update(action_reference="absolute", action_mode="continuous")
        kw.pop("route_preview", None)
    elif spec not in BUILTIN:
        from unison.agents.sb3_agent import resolve_model

        try:
            _, run_cfg = resolve_model(spec)
        except ValueError as e:
            raise _policy_error(e) from None
        trained = run_cfg.get("env", {})
        for k in INTERFACE_KEYS:  # what the run did not set is the env's default
            if k in trained:
                kw[k] = trained[k]
            else:
                kw.pop(k, None)
    return kw, run_cfg


def training_scenarios(run_cfg: dict) -> str:
    """Which scenario seeds a run trained on, in words (for ``results.json``)."""
    env = run_cfg.get("env", {})
    if env.get("scenario"):
        return f"the fixed scenario {env['scenario']}"
    pool = int(env.get("scenario_pool", 0) or 0)
    if pool:
        return f"the pool of scenario seeds 0..{pool - 1}"
    return f"a fresh scenario per episode, seeds drawn below {HELD_OUT_BASE}"


def ci95(values) -> float:
    """Half-width of the 95 % Student-t interval of the mean (0 for one value)."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return 0.0
    return float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))


def episode_metrics(result: dict[str, Any]) -> dict[str, float]:
    """The per-episode figures from :func:`unison.agents.base.run_episode`'s result."""
    infos = result["infos"]
    summary = next((i["summary"] for i in infos.values() if "summary" in i), None)
    if summary is None:
        raise RuntimeError("the env ended an episode without infos[agent]['summary']")
    ref = summary["reference"]
    lengths = np.asarray(summary["path_lengths"], dtype=float)
    ref_len = np.asarray(ref["path_lengths"], dtype=float)
    return {
        "spread": float(summary["spread"]),
        "collisions": float(summary["collisions"]),
        "intrusions": float(summary["intrusions"]),
        "length_excess": float(np.mean((lengths - ref_len) / ref_len)),
        "return": float(np.mean(list(result["returns"].values()))),
        "decisions": float(result["steps"]),
    }


def evaluate(cfg: dict[str, Any], policies: list[str], episodes: int = 20, seed: int = 0,
             ) -> dict[str, dict[str, Any]]:
    """Run every policy on the same ``episodes`` seeded scenarios (held out unless
    ``cfg`` names a pool or a scenario); returns ``{policy: {metric_mean,
    metric_ci95, ..., episodes: [...], scenarios: {...}}}``."""
    from unison.agents.base import run_episode
    from unison.envs import parallel_env

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    held_out = not cfg.get("scenario") and not cfg.get("scenario_pool")
    first = HELD_OUT_BASE + seed
    if held_out:
        scen = {"held_out": True, "seeds": [first, first + episodes - 1],
                "note": "scenario seeds no training env draws"}
    elif cfg.get("scenario"):
        scen = {"held_out": False, "scenario": str(cfg["scenario"])}
    else:
        scen = {"held_out": False, "pool": [0, int(cfg["scenario_pool"]) - 1],
                "note": "the training pool: measures memorisation, not replanning"}
    results: dict[str, dict[str, Any]] = {}
    for spec in policies:
        kw, run_cfg = policy_env_kwargs(cfg, spec)
        env = parallel_env(**kw)
        agent = make_agent(spec, env, seed)
        per_ep = []
        for k in range(episodes):
            opts = {"scenario_seed": first + k} if held_out else None
            per_ep.append(episode_metrics(run_episode(env, agent, seed=seed + k, options=opts)))
        env.close()
        name = spec if spec in BUILTIN else Path(spec).name
        row: dict[str, Any] = {"policy": spec, "episodes": per_ep, "n_episodes": episodes,
                               "scenarios": dict(scen),
                               "interface": {k: kw[k] for k in INTERFACE_KEYS if k in kw}}
        if run_cfg:
            row["trained_on"] = training_scenarios(run_cfg)
            row["training_timesteps"] = run_cfg.get("timesteps")
        for m in METRICS:
            vals = [e[m] for e in per_ep]
            row[f"{m}_mean"] = float(np.mean(vals))
            row[f"{m}_ci95"] = ci95(vals)
        results[name] = row
    add_paired_differences(results)
    return results


def add_paired_differences(results: dict[str, dict[str, Any]],
                           against: tuple[str, ...] = ("planner", "keep")) -> None:
    """Per policy, its return minus that of ``planner`` (and ``keep``) on the same
    episodes, as ``return_minus_<ref>_mean`` / ``_ci95``: the scenarios' own spread
    of returns (most of each interval above) cancels in the differences, so these
    say whether one policy beats another on the same scenarios."""
    for ref in against:
        if ref not in results:
            continue
        base = [e["return"] for e in results[ref]["episodes"]]
        for name, row in results.items():
            if name == ref:
                continue
            d = [e["return"] - b for e, b in zip(row["episodes"], base)]
            row[f"return_minus_{ref}_mean"] = float(np.mean(d))
            row[f"return_minus_{ref}_ci95"] = ci95(d)


def format_differences(results: dict[str, dict[str, Any]]) -> str:
    """The paired differences of :func:`add_paired_differences`, one line each."""
    lines = []
    for name, row in results.items():
        for ref in ("planner", "keep"):
            key = f"return_minus_{ref}"
            if key + "_mean" in row:
                lines.append(f"{name} - {ref}: {row[key + '_mean']:+.4g} ± "
                             f"{row[key + '_ci95']:.3g} (return per UAV, same episodes)")
    return "\n".join(lines)


#: units of the metrics, for the table's headers and the plot's axes
UNITS = {"spread": "s", "collisions": "pair-steps", "intrusions": "steps",
         "length_excess": "relative", "return": "per UAV", "decisions": "per episode"}
#: metrics that cannot be negative: their intervals are clipped at 0
NON_NEGATIVE = ("spread", "collisions", "intrusions", "decisions")


def format_table(results: dict[str, dict[str, Any]]) -> str:
    """One row per policy: ``mean ± half-width`` per metric, every column as wide as
    its widest entry (header included) and right-aligned under its header."""
    head = ["policy", *(f"{m} ({UNITS[m]})" if m in UNITS else m for m in METRICS)]
    rows = [[str(name), *(f"{r[m + '_mean']:.4g} ± {r[m + '_ci95']:.3g}" for m in METRICS)]
            for name, r in results.items()]
    widths = [max(len(row[c]) for row in [head, *rows]) for c in range(len(head))]

    def line(cells: list[str]) -> str:
        return cells[0].ljust(widths[0]) + "".join(
            "   " + cell.rjust(w) for cell, w in zip(cells[1:], widths[1:]))

    out = [line(head)]
    out.append("-" * len(out[0]))
    out += [line(row) for row in rows]
    return "\n".join(out)


def error_bars(results: dict[str, dict[str, Any]], metric: str) -> np.ndarray:
    """(2, n_policies) lower and upper error-bar lengths of ``metric``: the 95 %
    half-width, the lower one cut so that a non-negative metric's bar stops at 0."""
    means = np.array([r[f"{metric}_mean"] for r in results.values()], dtype=float)
    ci = np.array([r[f"{metric}_ci95"] for r in results.values()], dtype=float)
    lower = np.minimum(ci, np.maximum(means, 0.0)) if metric in NON_NEGATIVE else ci
    return np.stack([lower, ci])


def bar_figure(results: dict[str, dict[str, Any]]):
    """The figure of :func:`bar_plot` (one panel per metric), not saved."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = list(results)
    fig = Figure(figsize=(3.4 * len(METRICS), 3.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(METRICS))
    for ax, m in zip(axes, METRICS):
        means = [results[n][f"{m}_mean"] for n in names]
        ax.bar(names, means, yerr=error_bars(results, m), capsize=4, color="C0")
        ax.set_title(m)
        ax.set_ylabel(f"{m} ({UNITS[m]})" if m in UNITS else m)
        ax.set_xlabel("policy")
        ax.axhline(0.0, color="0.3", lw=0.6)
        if m in NON_NEGATIVE:  # a count axis never shows negative values, even all-zero
            ax.set_ylim(bottom=0.0, top=max(ax.get_ylim()[1], 1.0))
        ax.tick_params(axis="x", rotation=30)
    fig.suptitle("mean over the episodes, with 95 % intervals", fontsize=10)
    fig.tight_layout()
    return fig


def bar_plot(results: dict[str, dict[str, Any]], path: str | Path) -> Path:
    fig = bar_figure(results)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return path


def run(args: argparse.Namespace) -> int:
    cfg = env_config(args)
    policies = args.policy or ["keep", "planner", "random"]
    results = evaluate(cfg, policies, episodes=args.episodes, seed=args.seed)
    print(format_table(results))
    diffs = format_differences(results)
    if diffs:
        print("paired differences:\n" + diffs)
    if args.out:
        out = Path(args.out)
        for row in results.values():
            row["config"], row["seed"] = cfg, args.seed
        atomic_write_json(out / "results.json", results)
        bar_plot(results, out / "results.png")
        print(f"wrote {out / 'results.json'} and {out / 'results.png'}")
    return 0
