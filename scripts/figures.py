"""``unison figures``: the figure gallery, drawn with this code.

Each figure is a small function ``fig_<name>(out_dir) -> Path`` registered in
:data:`FIGURES`. They go through the public API only (families via
``get_family``, scenarios via ``scenarios.named``, plans via ``planners.plan``,
paths via the Path interface), so the gallery doubles as an end-to-end check of
what a user sees.

The drawing helpers (``draw_*``) and the per-scenario figure writers
(``save_*``, :func:`scenario_figures`) are shared with ``unison plan``
(scripts/plan.py), which draws the same figures for any scenario.
"""

from __future__ import annotations

import argparse
import functools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from unison.planners import Family
    from unison.planners import Path as CurvePath
    from unison.planners.coordination import Plan
    from unison.planners.scenario import Scenario

# The built-in pose pair of the curve comparison (thesis Figs. 2.6, 2.7, 2.9 use a
# similar quarter-turn-and-offset manoeuvre).
DEMO_START = (0.0, 0.0, math.pi / 2)
DEMO_GOAL = (12.0, 6.0, -math.pi / 3)
DEMO_KAPPA_MAX = 0.5

# The 3D pose pair of the three-family comparison: a 135 deg turn with a climb.
DEMO_START_3D = (0.0, 0.0, 0.0, 0.0, 0.0)
DEMO_GOAL_3D = (30.0, 20.0, 12.0, 0.75 * math.pi, 0.0)
DEMO_LIMITS_3D = {"kappa_max": 0.2, "tau_max": 0.2, "climb_max": 0.5}
DEMO_SAFETY_RADIUS_3D = 2.0

_DPI = 110
_MAX_SEPARATION_PANELS = 12


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out_dir: str | Path, filename: str) -> Path:
    plt = _plt()
    out = Path(out_dir) / filename
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=_DPI)
    plt.close(fig)
    return out


# --------------------------------------------------------------------------- curve families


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
    ax_p.set_title("flyable paths (start: circle, goal: square, arrows: headings)")
    ax_p.set_xlabel("x (units)")
    ax_p.set_ylabel("y (units)")
    _legend(ax_p, fontsize=8)
    ax_k.set_title("curvature versus arc length")
    ax_k.set_xlabel("arc length s (units)")
    ax_k.set_ylabel("curvature kappa (1/units)")
    _legend(ax_k, fontsize=8)
    fig.tight_layout()
    return _save(fig, out_dir, "curves_2d.png")


# --------------------------------------------------------------------------- geometry helpers


def flyable_paths(scenario: Scenario, family: str | Family) -> list[CurvePath | None]:
    """Each UAV's shortest flyable path (before coordination), ``None`` where the
    family has none."""
    from unison.planners import NoPathError, get_family

    fam = get_family(family) if isinstance(family, str) else family
    out = []
    for u in scenario.uavs:
        try:
            p = fam.shortest(u.start, u.target, u.limits)
        except (NoPathError, ValueError):
            p = None
        out.append(p)
    return out


def _parts(path) -> tuple:
    return tuple(getattr(path, "parts", ())) or (path,)


def _split_by_part(path, s: np.ndarray):
    """(part, local arc lengths, mask) for each part of a composite path that
    ``s`` falls into (a plain path is its own single part)."""
    parts = _parts(path)
    cum = np.concatenate([[0.0], np.cumsum([p.length for p in parts])])
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(parts) - 1)
    for k in np.unique(idx):
        m = idx == k
        yield parts[k], np.clip(s[m] - cum[k], 0.0, parts[k].length), m


def has_offset(path: CurvePath | None) -> bool:
    """True when the path (or every part of a composite path) gives exact offset
    curves (planar PH, thesis eq. 4.2.3)."""
    return path is not None and (hasattr(path, "offset")
                                 or all(hasattr(p, "offset") for p in _parts(path)))


def draw_margins(ax, paths, scenario) -> None:
    """Each UAV's safety region at its R_s: offset curves where the path has them
    (PH, thesis Fig. 6.11), safety circles swept along it otherwise."""
    for i, p in enumerate(paths):
        if p is None:
            continue
        r = scenario.uavs[i].safety_radius
        if has_offset(p):
            draw_offset_rings(ax, p, r, f"C{i}")
        else:
            draw_safety_circles(ax, p, r, f"C{i}")


def offset_points(path: CurvePath, d: float, s: np.ndarray) -> np.ndarray:
    """(n, 2) points of the offset curve at distance ``d`` (right positive),
    from the path's own ``offset`` or its parts'."""
    s = np.asarray(s, dtype=float)
    if hasattr(path, "offset"):
        return path.offset(d, s)
    out = np.empty((s.size, 2))
    for part, local, m in _split_by_part(path, s):
        out[m] = part.offset(d, local)
    return out


def tube_points(path: CurvePath, radius: float, s: np.ndarray,
                n_around: int = 20) -> np.ndarray:
    """(len(s), n_around, 3) points of the safety tube (thesis eq. 4.2.4): the
    path's canal surface from ``tube`` where it (or each part) has one, else
    circles of ``radius`` in the normal plane of the flight direction."""
    s = np.asarray(s, dtype=float)
    if hasattr(path, "tube"):
        return path.tube(radius, s, n_around)
    if all(hasattr(p, "tube") for p in _parts(path)):
        out = np.empty((s.size, n_around, 3))
        for part, local, m in _split_by_part(path, s):
            out[m] = part.tube(radius, local, n_around)
        return out
    pose = path.pose(s)
    h, c = pose[:, 3], pose[:, 4]
    t = np.stack([np.cos(c) * np.cos(h), np.cos(c) * np.sin(h), np.sin(c)], axis=1)
    # the horizontal normal never vanishes for a flight-path angle below 90 deg
    e2 = np.stack([-np.sin(h), np.cos(h), np.zeros_like(h)], axis=1)
    e3 = np.cross(t, e2)
    v = np.linspace(0.0, 2.0 * math.pi, n_around, endpoint=False)
    ring = np.cos(v)[None, :, None] * e2[:, None, :] + np.sin(v)[None, :, None] * e3[:, None, :]
    return pose[:, None, :3] + radius * ring


def separation_profile(path_a: CurvePath, path_b: CurvePath, speed_a: float = 1.0,
                       speed_b: float = 1.0, n: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """Times ``t`` on [0, T] (T the later arrival) and the separation
    ``|r_a(v_a t) - r_b(v_b t)|`` (thesis sec. 4.2.1; at unit speed t is the arc
    length). A UAV that has arrived stays at its target."""
    T = max(path_a.length / speed_a, path_b.length / speed_b)
    t = np.linspace(0.0, T, n)
    d = np.linalg.norm(path_a.positions(speed_a * t) - path_b.positions(speed_b * t), axis=1)
    return t, d


# --------------------------------------------------------------------------- drawing helpers


def draw_threats(ax, threats: Sequence, *, top_view: bool = False) -> None:
    """Threats as patches (2D, or the footprint in a top view of 3D); pop-up
    threats hatched with a dashed edge."""
    from matplotlib.patches import Circle as CirclePatch
    from matplotlib.patches import Rectangle

    for k, t in enumerate(threats):
        style = {"facecolor": "tab:red", "alpha": 0.35, "edgecolor": "darkred", "lw": 1.0}
        if not t.known:
            style.update(hatch="//", ls="--", alpha=0.25)
        if t.type in ("rect", "box"):
            lo, hi = t.aabb()
            patch = Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], **style)
        else:
            patch = CirclePatch(tuple(t.center), t.radius, **style)
        ax.add_patch(patch)
        lo, hi = t.aabb()
        ax.annotate(f"T{k}" + ("" if t.known else " (pop-up)"),
                    (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])),
                    ha="center", va="center", fontsize=7, color="darkred")
    if top_view:
        ax.set_title(ax.get_title() + " (top view)")


def draw_poses(ax, scenario) -> None:
    """Starts (circles) and targets (squares) with heading arrows."""
    dim = scenario.dim
    span = _span(scenario)
    for i, u in enumerate(scenario.uavs):
        for pose, mark in ((u.start, "o"), (u.target, "s")):
            p = np.asarray(list(pose), dtype=float)
            if dim == 2:
                ax.plot(p[0], p[1], mark, color=f"C{i}", ms=5, mec="k", mew=0.6)
                a = 0.04 * span
                ax.arrow(p[0], p[1], a * math.cos(p[2]), a * math.sin(p[2]),
                         head_width=0.35 * a, color="k", lw=0.6, length_includes_head=True)
            else:
                ax.scatter([p[0]], [p[1]], [p[2]], marker=mark, color=f"C{i}",
                           edgecolors="k", s=25)


def _span(scenario) -> float:
    pts = np.array([list(u.start)[:2] + list(u.target)[:2] for u in scenario.uavs], float)
    xy = pts.reshape(-1, 2)
    return float(max(np.ptp(xy[:, 0]), np.ptp(xy[:, 1]), 1.0))


def draw_paths(ax, paths: Sequence, *, ls: str = "-", lw: float = 1.6, alpha: float = 1.0,
               label: str | None = "UAV {i} (L = {L:.2f})", n: int = 600) -> None:
    """Each path in its UAV's colour ``C{i}`` (2D or 3D axes); ``None`` skipped."""
    for i, p in enumerate(paths):
        if p is None:
            continue
        xyz = p.positions(p.grid(n))
        text = label.format(i=i, L=p.length) if label else None
        if ax.name != "3d":
            xyz = xyz[:, :2]  # a top view of a 3D path
        ax.plot(*xyz.T, ls=ls, lw=lw, alpha=alpha, color=f"C{i}", label=text)


def draw_crossings(ax, paths: Sequence, pairs: Sequence[dict]) -> None:
    """Crossings of the report's pairs, annotated with the thesis's eq. 4.2.5
    figure |s_i - s_j| (planar: the positions are drawn in x, y)."""
    label = "crossing, |s_a - s_b|"
    for pr in pairs:
        for s_i, _, gap in pr.get("crossings", ()):
            p = paths[pr["i"]].positions(s_i)[0]
            ax.plot(p[0], p[1], "kx", ms=6, mew=1.2, label=label, ls="none")
            label = None
            ax.annotate(f"{gap:.1f}", (p[0], p[1]), textcoords="offset points",
                        xytext=(4, 4), fontsize=7)


def draw_offset_rings(ax, path, radius: float, color: str, n_rings: int = 9) -> None:
    """Offset curves at ±``radius`` (dashed) and safety circles along the path
    (thesis Figs. 6.11-6.15)."""
    from matplotlib.patches import Circle as CirclePatch

    s = path.grid(600)
    for d in (radius, -radius):
        o = offset_points(path, d, s)
        ax.plot(o[:, 0], o[:, 1], ls="--", lw=0.8, color=color)
    for c in path.positions(np.linspace(0.0, path.length, n_rings)):
        ax.add_patch(CirclePatch((c[0], c[1]), radius, fill=False, color=color, lw=0.6,
                                 alpha=0.7))


def draw_safety_circles(ax, path, radius: float, color: str, n_rings: int = 9) -> None:
    """Safety circles along a path without offset curves."""
    from matplotlib.patches import Circle as CirclePatch

    for c in path.positions(np.linspace(0.0, path.length, n_rings)):
        ax.add_patch(CirclePatch((c[0], c[1]), radius, fill=False, color=color, lw=0.6,
                                 alpha=0.7))


def draw_intrusions(ax, paths: Sequence, scenario, n: int = 800) -> None:
    """The stretches where a UAV's safety circle meets a known threat (eq. 5.1.1)."""
    labelled = False
    for i, p in enumerate(paths):
        if p is None:
            continue
        s = p.grid(n)
        xyz = p.positions(s)
        r = scenario.uavs[i].safety_radius
        hit = np.zeros(s.size, dtype=bool)
        for t in scenario.threats:
            if t.known:
                hit |= t.distance(xyz) - r < 0.0
        if hit.any():
            ax.plot(xyz[hit, 0], xyz[hit, 1], ".", color="red", ms=3,
                    label=None if labelled else "safety circle meets a threat")
            labelled = True


def draw_tubes(ax, paths: Sequence, radii: Sequence[float], n_s: int = 120,
               n_around: int = 18, alpha: float = 0.18) -> None:
    """Paths with their safety tubes on mplot3d axes (thesis Fig. 7.3)."""
    for i, (p, r) in enumerate(zip(paths, radii)):
        if p is None:
            continue
        s = p.grid(n_s)
        xyz = p.positions(s)
        ax.plot(*xyz.T, color=f"C{i}", lw=1.5, label=f"UAV {i} (L = {p.length:.2f})")
        tube = tube_points(p, r, s, n_around)
        # close the surface around by repeating the first ring point
        tube = np.concatenate([tube, tube[:, :1]], axis=1)
        ax.plot_surface(tube[..., 0], tube[..., 1], tube[..., 2], color=f"C{i}",
                        alpha=alpha, linewidth=0, shade=True)


def equal_3d_aspect(ax, paths: Sequence, pad: float = 0.0) -> None:
    """Equal scales on the three axes so that tubes look round."""
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    drawn = [p.positions(p.grid(200)) for p in paths if p is not None]
    if not drawn:
        return
    pts = np.vstack(drawn)
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    c, h = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(c[0] - h, c[0] + h)
    ax.set_ylim(c[1] - h, c[1] + h)
    ax.set_zlim(c[2] - h, c[2] + h)
    ax.set_box_aspect((1, 1, 1))


def draw_curvature_torsion(ax_k, ax_t, paths: Sequence, limits: Sequence,
                           names: Sequence[str] | None = None, n: int = 1500,
                           title_prefix: str = "") -> None:
    """Curvature and torsion versus arc length with the bounds (thesis Figs.
    7.8-7.14): ``limits`` per path (its UAV's ``Limits``)."""
    drawn_k, drawn_t = set(), set()
    for i, (p, lim) in enumerate(zip(paths, limits)):
        if p is None:
            continue
        s = p.grid(n)
        name = names[i] if names else f"UAV {i}"
        ax_k.plot(s, p.curvature(s), color=f"C{i}", label=name)
        ax_t.plot(s, p.torsion(s), color=f"C{i}", label=name)
        if lim.kappa_max not in drawn_k:
            ax_k.axhline(lim.kappa_max, color=f"C{i}", ls=":", lw=0.9)
            drawn_k.add(lim.kappa_max)
        if lim.tau_max is not None and lim.tau_max not in drawn_t:
            for sign in (1, -1):
                ax_t.axhline(sign * lim.tau_max, color=f"C{i}", ls=":", lw=0.9)
            drawn_t.add(lim.tau_max)
    ax_k.set_ylabel("curvature kappa")
    ax_k.set_title(f"{title_prefix}curvature versus arc length (dotted: kappa_max)",
                   fontsize=10)
    ax_t.set_ylabel("torsion tau")
    bound = " (dotted: ±tau_max)" if drawn_t else " (no tau_max set)"
    ax_t.set_title(f"{title_prefix}torsion versus arc length{bound}", fontsize=10)
    ax_t.set_xlabel("arc length s")
    for ax in (ax_k, ax_t):
        ax.grid(alpha=0.3)
        _legend(ax, fontsize=7, loc="best")


def _legend(ax, **kw) -> None:
    """A legend when something on the axes has a label (a failed plan may have none)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _finish_2d(ax, title: str, legend: bool = True) -> None:
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.grid(alpha=0.25)
    if legend:
        _legend(ax, fontsize=7, loc="best")


def _equal_title(plan) -> str:
    if plan.ok:
        return f"equal length L = {plan.length:.3f} (ok)"
    reason = plan.reason if len(plan.reason) <= 60 else plan.reason[:57] + "..."
    return f"plan NOT ok: {reason}"


def _shown(plan, flyable: Sequence) -> tuple[Sequence, str]:
    """The plan's paths and title; the flyable paths, said so, when the plan has
    no path at all (a failed plan is shown, not hidden)."""
    if any(p is not None for p in plan.paths):
        return plan.paths, _equal_title(plan)
    return flyable, _equal_title(plan) + " (flyable paths shown)"


# --------------------------------------------------------------------------- per-scenario figures


def save_paths(out_dir, filename: str, scenario, paths: Sequence, title: str,
               pairs: Sequence[dict] = ()) -> Path:
    """One panel of paths (flyable or equal-length) with poses, threats and the
    crossings of ``pairs`` (2D, thesis Figs. 6.1, 6.2, 6.6, 6.7, 6.14) or a 3D view
    (thesis Figs. 7.1, 7.2)."""
    plt = _plt()
    if scenario.dim == 2:
        fig, ax = plt.subplots(figsize=(7, 6))
        draw_threats(ax, scenario.threats)
        draw_paths(ax, paths)
        draw_crossings(ax, paths, pairs)
        draw_poses(ax, scenario)
        _finish_2d(ax, title)
    else:
        fig = plt.figure(figsize=(7.5, 6.5))
        ax = fig.add_subplot(projection="3d")
        draw_paths(ax, paths)
        draw_poses(ax, scenario)
        equal_3d_aspect(ax, paths)
        ax.set_title(title, fontsize=9)
        _legend(ax, fontsize=7, loc="upper left")
    fig.tight_layout()
    return _save(fig, out_dir, filename)


def _pair_list(scenario, plan) -> list[tuple[int, int]]:
    """All pairs for small fleets, else the closest recorded ones."""
    n = scenario.n_uavs
    every = [(i, j) for i in range(n) for j in range(i + 1, n)]
    if len(every) <= _MAX_SEPARATION_PANELS:
        return every
    recorded = sorted(plan.report.get("pairs", ()), key=lambda p: p["equal_time_min"])
    return [(p["i"], p["j"]) for p in recorded[:_MAX_SEPARATION_PANELS]]


def save_separation(out_dir, filename: str, scenario, plan) -> Path | None:
    """Separation at equal time versus arc length for each pair, with the
    R_s,k + R_s,l line (thesis Figs. 6.3-6.5); None when there is no pair."""
    plt = _plt()
    pairs = [(i, j) for i, j in _pair_list(scenario, plan)
             if plan.paths[i] is not None and plan.paths[j] is not None]
    if not pairs:
        return None
    cols = min(4, len(pairs))
    rows = math.ceil(len(pairs) / cols)
    size = (max(3.6 * cols, 6.5), max(2.9 * rows, 4.2))  # one pair still gets a readable plot
    fig, axes = plt.subplots(rows, cols, figsize=size, squeeze=False)
    speeds = [u.speed for u in scenario.uavs]
    unit = len(set(speeds)) == 1
    for ax, (i, j) in zip(axes.flat, pairs):
        t, d = separation_profile(plan.paths[i], plan.paths[j], speeds[i], speeds[j])
        x = t * speeds[i] if unit else t
        need = scenario.uavs[i].safety_radius + scenario.uavs[j].safety_radius
        ax.plot(x, d, color="C0", lw=1.4, label="separation")
        ax.axhline(need, color="C3", ls="--", lw=1.0, label="R_s,k + R_s,l")
        k = int(np.argmin(d))
        ax.plot(x[k], d[k], "o", color="C3" if d[k] < need else "C2", ms=4)
        ax.set_title(f"UAV {i} & UAV {j}: min {d[k]:.2f}", fontsize=9)
        ax.set_xlabel("arc length s" if unit else "time t", fontsize=8)
        ax.set_ylabel("separation", fontsize=8)
        ax.set_ylim(bottom=0.0)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    _legend(axes.flat[0], fontsize=7)
    for ax in list(axes.flat)[len(pairs):]:
        fig.delaxes(ax)
    n_all = scenario.n_uavs * (scenario.n_uavs - 1) // 2
    some = "" if len(pairs) == n_all else f" ({len(pairs)} closest of {n_all} pairs)"
    fig.suptitle("separation at equal time versus arc length" + some, fontsize=10)
    fig.tight_layout()
    return _save(fig, out_dir, filename)


def save_offsets(out_dir, filename: str, scenario, plan) -> Path | None:
    """Equal-length paths with offset curves at ±R_s and safety rings (thesis
    Fig. 6.15); None unless every path gives exact offsets."""
    if scenario.dim != 2 or not all(has_offset(p) for p in plan.paths):
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 6))
    draw_threats(ax, scenario.threats)
    draw_paths(ax, plan.paths)
    for i, p in enumerate(plan.paths):
        draw_offset_rings(ax, p, scenario.uavs[i].safety_radius, f"C{i}")
    draw_poses(ax, scenario)
    _finish_2d(ax, _equal_title(plan) + ", offset curves and safety rings at R_s")
    fig.tight_layout()
    return _save(fig, out_dir, filename)


def _initial_paths(scenario, family) -> list:
    """The family's path from its default parameters (for PH: the tangent-
    continuous Hermite interpolant of thesis Fig. 6.17), None where it has none."""
    from unison.planners import NoPathError, get_family

    fam = get_family(family) if isinstance(family, str) else family
    out = []
    for u in scenario.uavs:
        try:
            out.append(fam.build(u.start, u.target, {}, u.limits))
        except (NoPathError, ValueError, KeyError, TypeError):
            out.append(None)
    return out


def save_cluttered(out_dir, filename: str, scenario, family, flyable: Sequence,
                   plan) -> Path | None:
    """The cluttered-space stages (thesis Figs. 6.17-6.20): the family's default
    paths (when it has defaults), the flyable paths meeting the threats, the
    replanned equal-length paths with their safety margins. Top view in 3D.
    None when the scenario has no threats."""
    if not scenario.threats:
        return None
    plt = _plt()
    initial = _initial_paths(scenario, family)
    stages = []
    if any(p is not None for p in initial):
        stages.append(("initial paths (family defaults)", initial, False))
    stages.append(("flyable paths (shortest)", list(flyable), False))
    stages.append((_equal_title(plan) + ", replanned", list(plan.paths), True))
    fig, axes = plt.subplots(1, len(stages), figsize=(5.2 * len(stages), 5.0), squeeze=False)
    for ax, (title, paths, margins) in zip(axes.flat, stages):
        draw_threats(ax, scenario.threats)
        draw_paths(ax, paths)
        if margins:
            draw_margins(ax, paths, scenario)
        draw_intrusions(ax, paths, scenario)
        if scenario.dim == 2:
            draw_poses(ax, scenario)
        _finish_2d(ax, title)
        if scenario.dim == 3:
            ax.set_title(title + " (top view)", fontsize=9)
    fig.tight_layout()
    return _save(fig, out_dir, filename)


def save_tubes(out_dir, filename: str, scenario, paths: Sequence, title: str) -> Path | None:
    """3D paths with safety tubes (thesis Fig. 7.3); None in 2D."""
    if scenario.dim != 3:
        return None
    plt = _plt()
    fig = plt.figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    draw_tubes(ax, paths, [u.safety_radius for u in scenario.uavs])
    draw_poses(ax, scenario)
    equal_3d_aspect(ax, paths)
    ax.set_title(title, fontsize=9)
    _legend(ax, fontsize=7, loc="upper left")
    fig.tight_layout()
    return _save(fig, out_dir, filename)


def save_curvature_torsion(out_dir, filename: str, scenario, paths: Sequence) -> Path | None:
    """Curvature and torsion versus arc length of each path (thesis Figs.
    7.8-7.14); None in 2D."""
    if scenario.dim != 3:
        return None
    plt = _plt()
    fig, (ax_k, ax_t) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    draw_curvature_torsion(ax_k, ax_t, paths, [u.limits for u in scenario.uavs])
    fig.tight_layout()
    return _save(fig, out_dir, filename)


def scenario_figures(scenario: Scenario, family: str | Family, plan: Plan,
                     flyable: Sequence, out_dir: str | Path,
                     prefix: str = "", pairs: Sequence[dict] | None = None) -> list[Path]:
    """Every figure that applies to this scenario and plan (``unison plan --out``):
    flyable paths, equal-length paths, separations, PH offsets (paths with
    ``offset``), cluttered stages (threats), 3D tubes and curvature/torsion.
    ``pairs``: records ``{"i", "j", "crossings": [(s_i, s_j, gap)]}`` whose
    crossings are marked (default: the plan's safety report)."""
    pairs = plan.report.get("pairs", ()) if pairs is None else pairs
    shown, title = _shown(plan, flyable)
    written = [
        save_paths(out_dir, f"{prefix}flyable.png", scenario, flyable,
                   "flyable (shortest) paths, before coordination"),
        save_paths(out_dir, f"{prefix}equal_length.png", scenario, plan.paths,
                   _equal_title(plan), pairs if scenario.dim == 2 else ()),
        save_separation(out_dir, f"{prefix}separation.png", scenario, plan),
        save_offsets(out_dir, f"{prefix}offsets.png", scenario, plan),
        save_cluttered(out_dir, f"{prefix}cluttered.png", scenario, family, flyable, plan),
        save_tubes(out_dir, f"{prefix}tubes.png", scenario, shown, title + ", safety tubes"),
        save_curvature_torsion(out_dir, f"{prefix}curvature_torsion.png", scenario, shown),
    ]
    return [p for p in written if p is not None]


# --------------------------------------------------------------------------- the gallery


@functools.cache
def named_plan(name: str):
    """(scenario, flyable paths, plan) of a named scenario with its own family,
    computed once per process (several figures share a plan)."""
    from unison.planners import plan
    from unison.planners.scenarios import named

    sc = named(name)
    return sc, flyable_paths(sc, sc.family), plan(sc, sc.family)


def fig_equal_length(out_dir: str | Path) -> Path:
    """Flyable (top) and equal-length (bottom) paths of the three 2D thesis
    scenarios: Dubins, clothoid, PH (thesis Figs. 6.1, 6.2, 6.6, 6.7, 6.14)."""
    plt = _plt()
    names = ("thesis-dubins-2d", "thesis-clothoid-2d", "thesis-ph-2d")
    fig, axes = plt.subplots(2, 3, figsize=(15, 9.5))
    for col, name in enumerate(names):
        sc, flyable, pl = named_plan(name)
        for row, (paths, title) in enumerate(((flyable, "flyable (shortest)"),
                                              _shown(pl, flyable))):
            ax = axes[row, col]
            draw_paths(ax, paths)
            if row == 1:
                draw_crossings(ax, paths, pl.report["pairs"])
            draw_poses(ax, sc)
            _finish_2d(ax, f"{sc.family}: {title}")
    fig.tight_layout()
    return _save(fig, out_dir, "equal_length_2d.png")


def fig_separation(out_dir: str | Path) -> Path:
    """Separation versus arc length for the ten pairs of the five-UAV Dubins
    scenario (thesis Figs. 6.3-6.5)."""
    sc, _, pl = named_plan("thesis-dubins-2d")
    return save_separation(out_dir, "separation_dubins_2d.png", sc, pl)


def fig_ph_offsets(out_dir: str | Path) -> Path:
    """PH equal-length paths with offset curves and safety rings (thesis Fig.
    6.15), and each UAV's flyable path with its offsets (Figs. 6.11-6.13)."""
    plt = _plt()
    sc, flyable, pl = named_plan("thesis-ph-2d")
    fig, (ax_f, ax_e) = plt.subplots(1, 2, figsize=(13, 5.8))
    for ax, paths, title in ((ax_f, flyable, "flyable PH paths"),
                             (ax_e, *_shown(pl, flyable))):
        draw_paths(ax, paths)
        draw_margins(ax, paths, sc)
        draw_poses(ax, sc)
        _finish_2d(ax, title + ", offsets and safety rings at R_s")
    fig.tight_layout()
    return _save(fig, out_dir, "ph_offsets.png")


def fig_cluttered(out_dir: str | Path) -> Path:
    """The cluttered-space stages of the two-UAV PH scenario (thesis Figs.
    6.17-6.20)."""
    sc, flyable, pl = named_plan("thesis-ph-cluttered")
    return save_cluttered(out_dir, "ph_cluttered.png", sc, sc.family, flyable, pl)


def fig_tubes_3d(out_dir: str | Path) -> Path:
    """Equal-length paths with safety tubes of the 3D Dubins and 3D PH scenarios
    (thesis Fig. 7.3 and Sec. 7.2)."""
    plt = _plt()
    fig = plt.figure(figsize=(13, 6.2))
    for k, name in enumerate(("thesis-dubins-3d", "thesis-ph-3d")):
        sc, flyable, pl = named_plan(name)
        paths, title = _shown(pl, flyable)
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        draw_tubes(ax, paths, [u.safety_radius for u in sc.uavs])
        draw_poses(ax, sc)
        equal_3d_aspect(ax, paths)
        ax.set_title(f"{sc.family}: {title}", fontsize=9)
        _legend(ax, fontsize=7, loc="upper left")
    fig.tight_layout()
    return _save(fig, out_dir, "tubes_3d.png")


def fig_curvature_torsion_3d(out_dir: str | Path) -> Path:
    """Curvature and torsion versus arc length of the 3D scenarios' equal-length
    paths (thesis Figs. 7.12-7.14)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(13, 6.5), sharex="col")
    for k, name in enumerate(("thesis-dubins-3d", "thesis-ph-3d")):
        sc, flyable, pl = named_plan(name)
        paths, _ = _shown(pl, flyable)
        draw_curvature_torsion(axes[0, k], axes[1, k], paths,
                               [u.limits for u in sc.uavs], title_prefix=f"{sc.family}: ")
    fig.tight_layout()
    return _save(fig, out_dir, "curvature_torsion_3d.png")


def fig_families_3d(out_dir: str | Path) -> Path:
    """The three 3D families between one pose pair with safety tubes, and their
    curvature and torsion versus arc length (thesis Figs. 7.3, 7.12)."""
    from unison.planners import Limits, get_family

    plt = _plt()
    limits = Limits(**DEMO_LIMITS_3D)
    names = ("dubins3d", "airplane", "ph3d")
    paths = [get_family(n).shortest(DEMO_START_3D, DEMO_GOAL_3D, limits) for n in names]
    fig = plt.figure(figsize=(14, 6.2))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    draw_tubes(ax3, paths, [DEMO_SAFETY_RADIUS_3D] * len(paths), alpha=0.12)
    for line, name in zip(ax3.get_lines(), names):
        line.set_label(f"{name} ({line.get_label().split('(')[1]}")
    for pose, mark in ((DEMO_START_3D, "o"), (DEMO_GOAL_3D, "s")):
        ax3.scatter([pose[0]], [pose[1]], [pose[2]], marker=mark, color="k", s=25)
    equal_3d_aspect(ax3, paths)
    ax3.set_title(f"shortest flyable paths, safety tubes R_s = {DEMO_SAFETY_RADIUS_3D:g}",
                  fontsize=9)
    _legend(ax3, fontsize=7, loc="upper left")
    ax_k = fig.add_subplot(2, 2, 2)
    ax_t = fig.add_subplot(2, 2, 4, sharex=ax_k)
    draw_curvature_torsion(ax_k, ax_t, paths, [limits] * len(paths), names)
    fig.tight_layout()
    return _save(fig, out_dir, "families_3d.png")


FIGURES = {
    "curves": fig_curves,
    "equal_length": fig_equal_length,
    "separation": fig_separation,
    "ph_offsets": fig_ph_offsets,
    "cluttered": fig_cluttered,
    "tubes_3d": fig_tubes_3d,
    "curvature_torsion_3d": fig_curvature_torsion_3d,
    "families_3d": fig_families_3d,
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="out/figures", help="output folder")
    p.add_argument("--only", action="append", choices=sorted(FIGURES),
                   help="draw only this figure (repeatable)")


def run(args: argparse.Namespace) -> int:
    for name in args.only or list(FIGURES):
        path = FIGURES[name](args.out)
        print(f"{name}: {path}")
    return 0


def format_value(v, digits: int = 4) -> str:
    """``v`` for a reader: floats (also inside tuples and lists) to ``digits``
    significant digits, anything else as ``str``."""
    if isinstance(v, bool) or not isinstance(v, (float, int, tuple, list, np.floating)):
        return str(v)
    if isinstance(v, (tuple, list)):
        return "(" + ", ".join(format_value(x, digits) for x in v) + ")"
    if isinstance(v, int):
        return str(v)
    return f"{float(v):.{digits}g}"


def format_params(params: dict, digits: int = 4) -> str:
    """A path's parameters as ``name=value`` pairs, floats to ``digits`` significant digits."""
    return ", ".join(f"{k}={format_value(v, digits)}" for k, v in params.items())


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'family':<10}{'length':>12}{'max |kappa|':>14}  params"]
    for r in rows:
        lines.append(f"{r['family']:<10}{r['length']:>12.6f}{r['max_curvature']:>14.6f}  "
                     f"{format_params(r['params'])}")
    return "\n".join(lines)
