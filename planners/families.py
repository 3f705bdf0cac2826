"""The registry of curve families: name -> :class:`~unison.planners.base.Family`."""

from __future__ import annotations

import importlib

from .base import Family

_MODULES = {
    "dubins": "dubins",
    "clothoid": "clothoid",
    "ph": "ph",
    "dubins3d": "dubins3d",
    "airplane": "airplane",
    "ph3d": "ph3d",
}

FAMILIES_2D = ("dubins", "clothoid", "ph")
FAMILIES_3D = ("dubins3d", "airplane", "ph3d")


def get_family(name: str) -> Family:
    """The family object of ``name`` (one of ``FAMILIES_2D + FAMILIES_3D``)."""
    if name not in _MODULES:
        raise ValueError(f"family must be one of {sorted(_MODULES)}, got {name!r}")
    mod = importlib.import_module(f"{__package__}.{_MODULES[name]}")
    return mod.FAMILY
