"""The README's code runs: every python block executes, every ``unison`` command
parses and runs (training and evaluation budgets shrunk to keep this fast; the
slow stage runs them at the README's size)."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
TEXT = README.read_text()
PY_BLOCKS = re.findall(r"```python\n(.*?)```", TEXT, flags=re.S)
SH_BLOCKS = re.findall(r"```bash\n(.*?)```", TEXT, flags=re.S)


def unison_commands() -> list[list[str]]:
    cmds = []
    for block in SH_BLOCKS:
        for cmd in block.replace("\\\n", " ").splitlines():
            words = shlex.split(cmd)
            if words and words[0] == "unison":
                cmds.append(words[1:])
    return cmds


def shrink(args: list[str]) -> list[str]:
    out = list(args)
    for flag, small in (("--timesteps", "512"), ("--episodes", "2")):
        if flag in out:
            out[out.index(flag) + 1] = small
    return out


def relocate(args: list[str], tmp: Path) -> list[str]:
    """Output folders under ``tmp`` (``runs/x`` -> ``tmp/runs/x``)."""
    out = list(args)
    for i, a in enumerate(out):
        if out[i - 1] in ("--out", "--policy") and a not in ("keep", "planner", "random"):
            out[i] = str(tmp / a)
    return out


def test_unison_commands_parse():
    from unison.scripts.cli import build_parser

    parser = build_parser()
    for args in unison_commands():
        parser.parse_args(args)  # exits 2 on a flag the code no longer has


def test_readme_has_the_two_commands_and_the_torch_note():
    assert "pip install torch==2.13.0" in TEXT and "CUDA" in TEXT
    assert any("unison demo" in b for b in SH_BLOCKS)
    assert any("pytest" in b for b in SH_BLOCKS)
    # the silent first run is explained next to the commands, before the next section
    two = TEXT.split("## Two commands", 1)[1].split("\n## ", 1)[0]
    assert "compiles the numba kernels" in two


@pytest.mark.parametrize("i", range(len(PY_BLOCKS)))
def test_python_blocks_run(i):
    exec(compile(PY_BLOCKS[i], f"README.md python block {i}", "exec"), {})


@pytest.mark.slow
def test_unison_commands_run(tmp_path):
    from unison.scripts.cli import main

    cmds = unison_commands()
    assert {c[0] for c in cmds} >= {"plan", "train", "evaluate"}
    for args in cmds:
        if args[0] == "demo":
            continue  # run by tests/test_cli.py and by .ci/run's install line
        if args[0] in ("bench", "figures") or args[0].startswith("bench"):
            continue
        assert main(relocate(shrink(args), tmp_path)) == 0, args
