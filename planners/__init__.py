"""Geometry and analytical coordination for simultaneous arrival (numpy/scipy only).

Curve families live in submodules named after them (``dubins``, ``clothoid``,
``ph``, ``dubins3d``, ``airplane``, ``ph3d``); the scenario model, safety tests
and the coordinator in ``scenario``, ``safety`` and ``coordination``.
"""

from __future__ import annotations

import importlib

from .base import (
    Family,
    Limits,
    NoPathError,
    Path,
    PiecewisePath,
    Pose2D,
    Pose3D,
    as_pose2d,
    as_pose3d,
)
from .families import FAMILIES_2D, FAMILIES_3D, get_family

# Names re-exported from submodules, imported on first use so that importing the
# package stays cheap and a submodule's import cost is paid only by its users.
_LAZY = {
    "Scenario": "scenario",
    "UAV": "scenario",
    "Rect": "scenario",
    "Circle": "scenario",
    "Box": "scenario",
    "Cylinder": "scenario",
    "plan": "coordination",
    "Plan": "coordination",
}

__all__ = [
    "FAMILIES_2D", "FAMILIES_3D", "Family", "Limits", "NoPathError", "Path", "PiecewisePath",
    "Pose2D", "Pose3D", "as_pose2d", "as_pose3d", "get_family", *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        mod = importlib.import_module(f"{__name__}.{_LAZY[name]}")
        return getattr(mod, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
