"""``unison demo``: the README's main job on the built-in default.

1. The three 2D curve families between two built-in poses: lengths, maximum
   curvatures, and the figure ``curves_2d.png``.
2. The default environment scenario (``parallel_env()``: 3 UAVs, 2D Dubins),
   planned by the coordinator and flown by the planner baseline: the summary
   table, the last frame ``episode.png`` and the animation ``episode.gif``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from . import figures


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="out", help="output folder")
    p.add_argument("--seed", type=int, default=0, help="scenario seed")
    p.add_argument("--threats", default="none", choices=["none", "known", "popup", "mixed"],
                   help="threats of the demo scenario")
    p.add_argument("--frames", type=int, default=40, help="frames in the animation")


def fly(out: Path, seed: int, threats: str, n_frames: int) -> dict:
    """Fly the planner baseline on the default scenario; write the PNG and GIF."""
    import imageio.v2 as imageio
    from unison.agents import PlannerAgent
    from unison.envs import parallel_env

    from .render import record_episode, write_video

    env = parallel_env(threats=threats, n_threats=2, render_mode="rgb_array")
    frames = record_episode(env, PlannerAgent(env), seed, n_frames)
    env.close()
    out.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(out / "episode.png", frames[-1])
    write_video(frames, out / "episode.gif")
    return {"summary": env.summary, "plan": env.plan, "scenario": env.scenario}


def format_summary(s: dict) -> str:
    ref = s["reference"]
    lines = [f"{'uav':<6}{'arrival (s)':>14}{'length':>12}{'replans':>9}"]
    for i, (t, L, r) in enumerate(zip(s["arrival_times"], s["path_lengths"], s["replans"])):
        ts = f"{t:.6f}" if t is not None else "-"
        lines.append(f"uav_{i:<2}{ts:>14}{L:>12.4f}{r:>9d}")
    lines.append(f"arrival spread {s['spread']:.3g} s, min separation "
                 f"{s['min_separation']:.3f}, lost-separation pair-steps {s['collisions']}, "
                 f"intrusion steps {s['intrusions']}")
    lines.append(f"planner reference: arrival {ref['arrival_time']:.6f} s, plan ok "
                 f"{ref['ok']}, intrusion steps if flown unchanged {ref['intrusions']}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from .startup import CompileNotice

    if args.frames < 2:
        raise ValueError(f"--frames must be >= 2 (the first and the last), got {args.frames}")
    out = Path(args.out)
    with CompileNotice() as notice:
        rows = []
        for family in ("dubins", "clothoid", "ph"):  # one stage each: most of the compiling
            with notice.stage(f"{family} paths"):
                rows += figures.curve_table(families=(family,))
        print("Shortest flyable paths between the demo poses "
              f"{figures.format_value(figures.DEMO_START)} -> "
              f"{figures.format_value(figures.DEMO_GOAL)}, "
              f"kappa_max = {figures.DEMO_KAPPA_MAX}:")
        print(figures.format_rows(rows))
        with notice.stage("curves_2d.png"):
            print(f"wrote {figures.fig_curves(out, rows)}", flush=True)
        threats = "no threats" if args.threats == "none" else f"{args.threats} threats"
        print(f"\nThe default scenario (3 UAVs, Dubins, {threats}, seed {args.seed}), "
              "planned and flown by the planner baseline:", flush=True)
        with notice.stage("planning, flying and drawing the episode"):
            got = fly(out, args.seed, args.threats, args.frames)
    print(format_summary(got["summary"]))
    print(f"wrote {out / 'episode.png'} and {out / 'episode.gif'}")
    return 0
