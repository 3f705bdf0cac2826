"""The ``unison`` command line: one entry point, one subcommand per job.

Every subcommand lives in its own module with ``add_arguments(parser)`` and
``run(args) -> int``; this file only wires them. Bad user input (a ``ValueError``
from the library, a missing file) is reported as one line on stderr with exit
code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# name -> (module under unison.scripts, one-line help)
COMMANDS = {
    "demo": ("demo", "plan, fly and draw the built-in default scenario"),
    "plan": ("plan", "coordinate a scenario: print the table, draw the figures"),
    "train": ("train", "train a shared policy for every UAV with stable-baselines3"),
    "evaluate": ("evaluate", "policies against the planner and random on the same seeds"),
    "render": ("render", "write a video of one episode of a policy"),
    "figures": ("figures", "regenerate the figure gallery"),
    "bench": ("bench", "run the benchmarks (curves, plan, scale, env)"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="unison",
        description="Simultaneous arrival of constant-speed UAVs: curve families, "
                    "an analytical coordinator and a PettingZoo environment.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        mod = importlib.import_module(f"{__package__}.{module}")
        mod.add_arguments(p)
        p.set_defaults(_module=mod)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._module.run(args) or 0)
    except (ValueError, FileNotFoundError, IsADirectoryError, PermissionError) as e:
        print(f"unison {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"unison {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
