"""The package layout: the unison.* mapping, the import direction, a wheel install."""

from __future__ import annotations

import ast
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ["planners", "envs", "agents", "scripts"]  # each may import only those before it


def _imports(path: Path) -> set[str]:
    """The unison subpackages a module imports (absolute or relative)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level >= 2 and node.module:  # from ..envs import x
                names = [f"unison.{node.module}"]
            elif node.level >= 2:
                names = [f"unison.{a.name}" for a in node.names]
            else:
                names = [node.module or ""]
        else:
            continue
        for n in names:
            parts = n.split(".")
            if len(parts) >= 2 and parts[0] == "unison":
                found.add(parts[1])
    return found


@pytest.mark.parametrize("layer", LAYERS)
def test_imports_only_downward(layer):
    allowed = set(LAYERS[: LAYERS.index(layer) + 1])
    bad = {}
    for f in sorted((ROOT / layer).rglob("*.py")):
        extra = _imports(f) - allowed
        if extra:
            bad[str(f.relative_to(ROOT))] = sorted(extra)
    assert not bad, f"{layer} must not import {bad}"


def test_subpackages_import_from_their_folders():
    import unison.agents
    import unison.envs
    import unison.planners
    import unison.scripts

    for mod, folder in [(unison.planners, "planners"), (unison.envs, "envs"),
                        (unison.agents, "agents"), (unison.scripts, "scripts")]:
        assert Path(mod.__file__).resolve().parent == ROOT / folder


@pytest.mark.slow
def test_wheel_contains_the_mapped_packages(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                    "-q", "-w", str(tmp_path), str(ROOT)], check=True)
    wheel = next(tmp_path.glob("unison-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for pkg in LAYERS:
        assert f"unison/{pkg}/__init__.py" in names
    assert not any(n.startswith("tests/") for n in names)


def test_piecewise_sorted_and_unsorted_queries_agree():
    # The sorted fast path of PiecewisePath must give what per-part masks give.
    import numpy as np
    from unison.planners import dubins

    p = dubins.path((0, 0, 0), (6, 5, 2.0), "LSR", radius=1.3)
    rng = np.random.default_rng(0)
    # random arc lengths, the joints themselves, and values outside [0, length]
    s = np.sort(np.concatenate([rng.uniform(-1, p.length + 1, 400), p._cum]))
    perm = rng.permutation(s.size)
    a, b = p.pose(s), p.pose(s[perm])
    assert np.array_equal(a[perm], b)
    assert np.array_equal(p.curvature(s)[perm], p.curvature(s[perm]))
