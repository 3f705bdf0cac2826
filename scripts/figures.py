"""``unison figures``: the figure gallery, drawn with this code.

Each figure is a small function ``fig_<name>(out_dir) -> Path`` that goes through
the public API only (families via ``get_family``, paths via the Path interface),
so the gallery doubles as an end-to-end check of what a user sees.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

# The built-in pose pair of the curve comparison (thesis Figs. 2.6, 2.7, 2.9 use a
# similar quarter-turn-and-offset manoeuvre).
DEMO_START = (0.0, 0.0, math.pi / 2)
DEMO_GOAL = (12.0, 6.0, -math.pi / 3)
DEMO_KAPPA_MAX = 0.5


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def curve_table(start=DEMO_START, goal=DEMO_GOAL, kappa_max=DEMO_KAPPA_MAX,
                families=("dubins", "clothoid", "ph")) -> list[dict]:
    """Shortest flyable path of each 2D family between two poses: rows of
    family, length, max curvature, parameters."""
    from unison.planners import Limits, get_family

    limits = Limits(kappa_max=kappa_max)
    rows = []
    for name in families:
        path = get_family(name).shortest(start, goal, limits)
        rows.append({"family": name, "path": path, "length": path.length,
                     "max_curvature": path.max_curvature, "params": path.params})
    return rows


def fig_curves(out_dir: str | Path, rows: list[dict] | None = None) -> Path:
    """The three 2D families between the demo poses, and curvature versus arc
    length: Dubins jumps, clothoid and PH are continuous."""
    plt = _plt()
    rows = rows or curve_table()
    fig, (ax_p, ax_k) = plt.subplots(1, 2, figsize=(11, 4.5))
    for i, row in enumerate(rows):
        path = row["path"]
        s = path.grid(800)
        xy = path.positions(s)
        label = f"{row['family']} (L = {row['length']:.3f})"
        ax_p.plot(xy[:, 0], xy[:, 1], color=f"C{i}", label=label)
        ax_k.plot(s, path.curvature(s), color=f"C{i}", label=row["family"])
    for pose, mark in ((DEMO_START, "o"), (DEMO_GOAL, "s")):
        ax_p.plot(pose[0], pose[1], "k" + mark)
        ax_p.arrow(pose[0], pose[1], 1.2 * math.cos(pose[2]), 1.2 * math.sin(pose[2]),
                   head_width=0.3, color="k")
    ax_k.axhline(DEMO_KAPPA_MAX, color="grey", ls="--", lw=0.8, label="±kappa_max")
    ax_k.axhline(-DEMO_KAPPA_MAX, color="grey", ls="--", lw=0.8)
    ax_p.set_aspect("equal")
    ax_p.set_title("flyable paths")
    ax_p.set_xlabel("x")
    ax_p.set_ylabel("y")
    ax_p.legend(fontsize=8)
    ax_k.set_title("curvature versus arc length")
    ax_k.set_xlabel("s")
    ax_k.set_ylabel("kappa")
    ax_k.legend(fontsize=8)
    fig.tight_layout()
    out = Path(out_dir) / "curves_2d.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


FIGURES = {"curves": fig_curves}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="out/figures", help="output folder")
    p.add_argument("--only", action="append", choices=sorted(FIGURES),
                   help="draw only this figure (repeatable)")


def run(args: argparse.Namespace) -> int:
    for name in args.only or list(FIGURES):
        path = FIGURES[name](args.out)
        print(f"{name}: {path}")
    return 0


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'family':<10}{'length':>12}{'max |kappa|':>14}  params"]
    for r in rows:
        params = {k: (round(v, 6) if isinstance(v, float) else v) for k, v in r["params"].items()}
        lines.append(f"{r['family']:<10}{r['length']:>12.6f}{r['max_curvature']:>14.6f}  {params}")
    return "\n".join(lines)

