"""``unison demo``: the README's main job on the built-in default.

It draws the three 2D curve families between two built-in poses and prints
their lengths and maximum curvatures.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from . import figures


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="out", help="output folder")


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    rows = figures.curve_table()
    print("Shortest flyable paths between the demo poses "
          f"{figures.DEMO_START} -> {figures.DEMO_GOAL}, kappa_max = {figures.DEMO_KAPPA_MAX}:")
    print(figures.format_rows(rows))
    png = figures.fig_curves(out, rows)
    print(f"wrote {png}")
    return 0
