"""Shared test helpers: minimal straight-line and circular-arc paths on base.Path.

Hypothesis draws the same examples on every run and machine (``derandomize``):
the suite a newcomer runs is the suite CI ran. ``HYPOTHESIS_PROFILE=explore``
draws fresh random examples, more of them, to hunt for new failing cases; a
case found that way belongs in its test as an ``@example``.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from unison.planners.base import Path

try:  # the dev extra has it; the RLlib stage's own venv does not, nor need it
    from hypothesis import settings
except ImportError:
    settings = None
if settings is not None:
    settings.register_profile("repeatable", derandomize=True)
    settings.register_profile("explore", derandomize=False, max_examples=500)
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


class Line(Path):
    """Straight segment from ``p0`` along unit direction ``(heading[, climb])``."""

    kind = "line"

    def __init__(self, p0, heading: float, length: float, climb: float | None = None):
        self.p0 = np.asarray(p0, dtype=float)
        self.dim = self.p0.size
        self.heading, self.climb = heading, (climb or 0.0)
        c = np.cos(self.climb)
        u = [np.cos(heading), np.sin(heading)]
        self.u = np.array(u if self.dim == 2 else [c * u[0], c * u[1], np.sin(self.climb)])
        self._L = float(length)
        self.params = {}

    @property
    def length(self):
        return self._L

    def _pose(self, s):
        p = self.p0 + s[:, None] * self.u
        ang = [self.heading] if self.dim == 2 else [self.heading, self.climb]
        return np.hstack([p, np.tile(ang, (s.size, 1))])

    def _curvature(self, s):
        return np.zeros_like(s)


class Arc(Path):
    """Planar circular arc about ``center`` of ``radius``, from angle ``phi0``,
    counter-clockwise when ``turn`` = +1, clockwise when -1."""

    kind = "arc"
    dim = 2

    def __init__(self, center, radius: float, phi0: float, length: float, turn: int = 1):
        self.c = np.asarray(center, dtype=float)
        self.r, self.phi0, self.turn, self._L = float(radius), phi0, turn, float(length)
        self.params = {}

    @property
    def length(self):
        return self._L

    def _pose(self, s):
        phi = self.phi0 + self.turn * s / self.r
        x = self.c[0] + self.r * np.cos(phi)
        y = self.c[1] + self.r * np.sin(phi)
        return np.stack([x, y, phi + self.turn * np.pi / 2], axis=1)

    def _curvature(self, s):
        return np.full_like(s, self.turn / self.r)


def line_between(p, q) -> Line:
    """The segment from point ``p`` to point ``q`` (2D or 3D)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    d = q - p
    L = float(np.linalg.norm(d))
    heading = float(np.arctan2(d[1], d[0]))
    climb = float(np.arcsin(d[2] / L)) if p.size == 3 else None
    return Line(p, heading, L, climb)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
