"""Matplotlib rendering of the environment (2D axes or mplot3d).

Drawn: the paths flown (solid) and the remaining planned paths (dashed), each
UAV's position now (filled circle) and its target (cross), the safety circles
(with, for paths that have an ``offset(d, s)`` method such as PH, the offset
curves at the safety radius instead of a circle per pose), the sensor circles
(dotted), and the threats: known ones filled grey, pop-up ones as a faint dashed
outline while hidden and filled red, with the time they were revealed, once a
UAV has sensed them. A title (family, time, reference arrival time), axes with
their units and a legend make a frame readable on its own.

The axis limits are fixed per scenario, so that an animation's view does not
move: they cover the starts, targets, threats and every path drawn so far (the
plan at the first frame), with a margin. They only grow, when a replanned path
leaves them. Lengths are in the scenario's own unit (the project fixes none),
times in seconds.

``rgb_array`` draws on an Agg canvas (no display needed); ``human`` uses an
interactive window when a GUI backend and a display exist, and falls back to the
Agg canvas otherwise, so it never fails headless.
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink",
            "tab:gray", "tab:olive", "tab:cyan", "navy")
# red is kept for pop-up threats, grey-black for known ones
_KNOWN, _POPUP = "0.35", "tab:red"
_FAMILY_NAMES = {"dubins": "Dubins", "clothoid": "clothoid", "ph": "PH", "dubins3d": "3D Dubins",
                 "airplane": "airplane", "ph3d": "3D PH"}
UNIT = "units"  # scenarios carry no length unit (speeds are units/s)
# the layout is designed at this many pixels and scaled to the render size
_DESIGN_PX = 800
_MAX_UAVS_IN_LEGEND = 6


def _has_display() -> bool:
    if sys.platform.startswith(("win", "darwin")):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _fmt(v: float) -> str:
    return f"{v:.3g}"


class Renderer:
    """Draws an env snapshot; one figure for the renderer's lifetime."""

    def __init__(self, dim: int, mode: str, size: tuple[int, int], fps: int):
        from matplotlib.figure import Figure

        self.dim, self.mode, self.fps = dim, mode, fps
        w, h = size
        # fonts and line widths are in points: scaling the dpi with the size keeps one
        # layout (legend, title, labels fitting) at every render size
        dpi = 100.0 * min(w, h) / _DESIGN_PX
        self.window = None
        if mode == "human" and _has_display():
            try:
                import matplotlib.pyplot as plt

                if plt.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo",
                                                     "template"):
                    plt.ion()
                    self.window = plt.figure(figsize=(w / dpi, h / dpi), dpi=dpi)
            except Exception:  # noqa: BLE001 - any GUI failure falls back to Agg
                self.window = None
        if self.window is not None:
            self.fig = self.window
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            self.fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
            FigureCanvasAgg(self.fig)
        # room below the axes for the legend
        self.fig.subplots_adjust(left=0.1, right=0.96, top=0.93, bottom=0.18)
        self.ax = self.fig.add_subplot(111, projection="3d" if dim == 3 else None)
        self._scenario = None
        self.limits: np.ndarray | None = None  # (dim, 2): low and high per axis

    def render(self, env):
        self._draw(env)
        if self.mode == "rgb_array":
            self.fig.canvas.draw()
            buf = np.asarray(self.fig.canvas.buffer_rgba())
            return np.ascontiguousarray(buf[..., :3]).astype(np.uint8)
        if self.window is not None:
            import matplotlib.pyplot as plt

            self.fig.canvas.draw_idle()
            plt.pause(1.0 / max(self.fps, 1))
        else:
            self.fig.canvas.draw()
        return None

    def close(self) -> None:
        if self.window is not None:
            import matplotlib.pyplot as plt

            plt.close(self.window)
        self.window = None

    # -- limits --------------------------------------------------------------------

    def _extent(self, env) -> np.ndarray:
        """(dim, 2) bounds of what is drawn: starts, targets, threats, every row of
        the pose table (flown and planned), widened by the safety radius."""
        d, sc, w = self.dim, env.scenario, env.world
        pts = [w.pose[:, :, :d].reshape(-1, d)]
        pts += [np.asarray(list(u.start), dtype=float)[None, :d] for u in sc.uavs]
        pts += [np.asarray(list(u.target), dtype=float)[None, :d] for u in sc.uavs]
        for th in sc.threats:
            lo, hi = (np.asarray(v, dtype=float)[:d] for v in th.aabb())
            pts += [lo[None], hi[None]]
        p = np.concatenate(pts)
        p = p[np.all(np.isfinite(p), axis=1)]
        r = max(u.safety_radius for u in sc.uavs)
        return np.stack([p.min(axis=0) - r, p.max(axis=0) + r], axis=1)

    def _update_limits(self, env) -> None:
        ext = self._extent(env)
        if self._scenario is not env.scenario or self.limits is None:
            self._scenario = env.scenario
            self.limits = self._padded(ext)
            return
        lim = self.limits
        if np.all(ext[:, 0] >= lim[:, 0]) and np.all(ext[:, 1] <= lim[:, 1]):
            return
        # a replanned path left the view: grow it once, with the same margin
        self.limits = self._padded(np.stack([np.minimum(ext[:, 0], lim[:, 0]),
                                             np.maximum(ext[:, 1], lim[:, 1])], axis=1))

    def _padded(self, ext: np.ndarray) -> np.ndarray:
        """``ext`` with an 8 % margin; in 2D the x and y spans made equal (a square
        view of equal scale on both axes), in 3D z at least a quarter of them."""
        span = ext[:, 1] - ext[:, 0]
        centre = ext.mean(axis=1)
        half = 0.5 * span * 1.08
        big = max(float(half[:2].max()), 1.0)
        half[:2] = big
        if self.dim == 3:
            half[2] = max(half[2], 0.25 * big)
        return np.stack([centre - half, centre + half], axis=1)

    # -- drawing -------------------------------------------------------------------

    def _draw(self, env) -> None:
        ax, w, d = self.ax, env.world, self.dim
        ax.clear()
        k = w.k
        w.fill(w.horizon + 1)  # the planned rows ahead of the last window
        self._update_limits(env)
        sc = env.scenario
        revealed_at = getattr(w, "revealed_at", None)
        for j, th in enumerate(sc.threats):
            if w.known[j]:
                self._threat(th, "known")
            elif w.visible[j]:
                t = None if revealed_at is None else float(revealed_at[j])
                self._threat(th, "revealed", t)
            else:
                self._threat(th, "hidden")
        for i, u in enumerate(sc.uavs):
            c = _COLOURS[i % len(_COLOURS)]
            flown = w.pose[: k + 1, i, :d]
            planned = w.pose[k:, i, :d]
            self._line(flown, c, "-", 2.0)
            self._line(planned, c, "--", 1.2)
            start = np.asarray(list(u.start))[:d]
            self._point(start, c, "s", 6, filled=False)
            tgt = np.asarray(list(u.target))[:d]
            self._point(tgt, c, "X", 10)
            here = w.pose[k, i, :d]
            self._point(here, c, "o", 8)
            path = w.paths[i]
            if hasattr(path, "offset") and d == 2:
                self._offsets(path, w.path_s(i), u.safety_radius, c)
            else:
                self._circle(here, u.safety_radius, c, "-", 0.9)
            self._circle(here, u.sensor_radius, c, ":", 0.8)
        name = _FAMILY_NAMES.get(env.config.family, env.config.family)
        ax.set_title(f"{name} paths, {len(sc.uavs)} UAVs: t = {w.t:.1f} s "
                     f"(reference arrival {env.t_ref:.2f} s)", fontsize=12)
        lim = self.limits
        ax.set_xlim(*lim[0])
        ax.set_ylim(*lim[1])
        ax.set_xlabel(f"x ({UNIT})")
        ax.set_ylabel(f"y ({UNIT})")
        if d == 2:
            ax.set_aspect("equal", adjustable="box")
            ax.set_axisbelow(True)  # the grid under the threat patches
            ax.grid(True, color="0.9", lw=0.6)
        else:
            ax.set_zlim(*lim[2])
            ax.set_zlabel(f"z ({UNIT})")
            ax.set_box_aspect(tuple(lim[:, 1] - lim[:, 0]))
        self._legend(sc)

    def _legend(self, sc) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        n = len(sc.uavs)
        h = [Line2D([], [], color=_COLOURS[i % len(_COLOURS)], lw=2.5, label=f"uav_{i}")
             for i in range(min(n, _MAX_UAVS_IN_LEGEND))]
        if n > _MAX_UAVS_IN_LEGEND:
            h.append(Line2D([], [], color="none", label=f"... {n} UAVs"))
        rs = {u.safety_radius for u in sc.uavs}
        rr = {u.sensor_radius for u in sc.uavs}
        rs_txt = f" {_fmt(rs.pop())} {UNIT}" if len(rs) == 1 else ""
        rr_txt = f" {_fmt(rr.pop())} {UNIT}" if len(rr) == 1 else ""
        k = "0.2"
        h += [Line2D([], [], color=k, lw=2.0, label="flown"),
              Line2D([], [], color=k, lw=1.2, ls="--", label="planned, ahead"),
              Line2D([], [], color=k, marker="s", mfc="none", ls="", label="start"),
              Line2D([], [], color=k, marker="o", ls="", ms=8, label="UAV now"),
              Line2D([], [], color=k, marker="X", ls="", ms=10, label="target"),
              Line2D([], [], color=k, lw=0.9, label=f"safety radius{rs_txt}"),
              Line2D([], [], color=k, lw=0.8, ls=":", label=f"sensor range{rr_txt}")]
        kinds = {bool(t.known) for t in sc.threats}
        if self.dim == 2:
            known = Patch(facecolor=_KNOWN, alpha=0.45, label="known threat")
            hidden = Patch(facecolor="none", edgecolor=_POPUP, ls="--", alpha=0.6,
                           label="pop-up threat, hidden")
            shown = Patch(facecolor=_POPUP, alpha=0.45, label="pop-up threat, revealed")
        else:  # 3D threats are wire frames
            known = Line2D([], [], color=_KNOWN, lw=1.4, label="known threat")
            hidden = Line2D([], [], color=_POPUP, lw=0.9, ls="--", alpha=0.6,
                            label="pop-up threat, hidden")
            shown = Line2D([], [], color=_POPUP, lw=1.4, label="pop-up threat, revealed")
        if True in kinds:
            h.append(known)
        if False in kinds:
            h += [hidden, shown]
        self.fig.legend(handles=h, loc="lower center", ncol=4, fontsize=9, frameon=False,
                        bbox_to_anchor=(0.5, 0.0))
        # ax.clear() does not remove figure legends: keep only the newest
        for old in self.fig.legends[:-1]:
            old.remove()

    def _line(self, pts: np.ndarray, c: str, ls: str, lw: float) -> None:
        if len(pts) < 2:
            return
        self.ax.plot(*pts.T, color=c, ls=ls, lw=lw)

    def _point(self, p: np.ndarray, c: str, m: str, ms: float, filled: bool = True) -> None:
        self.ax.plot(*[[v] for v in p], color=c, marker=m, ms=ms, ls="",
                     mfc=c if filled else "none", mec=c)

    def _circle(self, centre: np.ndarray, r: float, c: str, ls: str, lw: float) -> None:
        a = np.linspace(0.0, 2.0 * np.pi, 64)
        pts = [centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)]
        if self.dim == 3:
            pts.append(np.full_like(a, centre[2]))
        self.ax.plot(*pts, color=c, ls=ls, lw=lw)

    def _offsets(self, path, s_now: float, r: float, c: str) -> None:
        s = np.linspace(s_now, path.length, 64)
        if s[-1] - s[0] <= 0.0:
            return
        for side in (r, -r):
            try:
                pts = np.asarray(path.offset(side, s), dtype=float)
            except (ValueError, TypeError):
                return
            if pts.ndim == 2 and pts.shape[1] >= 2 and np.all(np.isfinite(pts)):
                self.ax.plot(pts[:, 0], pts[:, 1], color=c, ls="-", lw=0.7, alpha=0.7)

    def _threat(self, th, state: str, revealed_at: float | None = None) -> None:
        """``state``: ``known``, ``hidden`` (pop-up, not sensed yet) or ``revealed``."""
        colour = _KNOWN if state == "known" else _POPUP
        hidden = state == "hidden"
        ls, alpha = ("--", 0.6) if hidden else ("-", 0.45)
        lo, hi = (np.asarray(v, dtype=float) for v in th.aabb())
        if state == "revealed" and revealed_at is not None and math.isfinite(revealed_at):
            top = (0.5 * (lo[0] + hi[0]), hi[1], *([hi[2]] if self.dim == 3 else []))
            self.ax.text(*top, f"revealed at t = {revealed_at:.1f} s", color=_POPUP,
                         fontsize=9, ha="center", va="bottom", zorder=5,
                         bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.7,
                               "pad": 1.0})
        if self.dim == 2:
            from matplotlib.patches import Circle, Rectangle

            kw = ({"facecolor": "none", "edgecolor": colour, "ls": ls, "lw": 1.2,
                   "alpha": alpha} if hidden else {"color": colour, "alpha": alpha})
            if hasattr(th, "radius") and hasattr(th, "center"):
                patch = Circle(tuple(th.center), th.radius, **kw)
            else:
                patch = Rectangle(tuple(lo), *(hi - lo), **kw)
            self.ax.add_patch(patch)
            return
        lw = 0.9 if hidden else 1.4
        line = {"color": colour, "lw": lw, "ls": ls, "alpha": 0.6 if hidden else 0.9}
        if hasattr(th, "radius") and hasattr(th, "center"):
            a = np.linspace(0.0, 2.0 * np.pi, 48)
            cx, cy = th.center[0], th.center[1]
            for z in (lo[2], hi[2]):
                self.ax.plot(cx + th.radius * np.cos(a), cy + th.radius * np.sin(a),
                             np.full_like(a, z), **line)
            for a0 in a[:-1:6]:
                x, y = cx + th.radius * np.cos(a0), cy + th.radius * np.sin(a0)
                self.ax.plot([x, x], [y, y], [lo[2], hi[2]], **line)
            return
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        for a in range(8):
            for b in range(a + 1, 8):
                if np.count_nonzero(corners[a] != corners[b]) == 1:
                    self.ax.plot(*corners[[a, b]].T, **line)
