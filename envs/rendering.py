"""Matplotlib rendering of the environment (2D axes or mplot3d).

Drawn: the paths flown (solid) and the remaining planned paths (dashed), the
safety circles (with, for paths that have an ``offset(d, s)`` method such as PH,
the offset curves at the safety radius instead of a circle per pose), the sensor
circles, the targets, and the threats (known ones filled, pop-up ones only once
revealed). ``rgb_array`` draws on an Agg canvas (no display needed); ``human``
uses an interactive window when a GUI backend and a display exist, and falls
back to the Agg canvas otherwise, so it never fails headless.
"""

from __future__ import annotations

import os
import sys

import numpy as np

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
            "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def _has_display() -> bool:
    if sys.platform.startswith(("win", "darwin")):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class Renderer:
    """Draws an env snapshot; one figure for the renderer's lifetime."""

    def __init__(self, dim: int, mode: str, size: tuple[int, int], fps: int):
        from matplotlib.figure import Figure

        self.dim, self.mode, self.fps = dim, mode, fps
        w, h = size
        dpi = 100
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
        self.ax = self.fig.add_subplot(111, projection="3d" if dim == 3 else None)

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

    # -- drawing -------------------------------------------------------------------

    def _draw(self, env) -> None:
        ax, w, d = self.ax, env.world, self.dim
        ax.clear()
        k = w.k
        w.fill(w.horizon + 1)  # the planned rows ahead of the last window
        sc = env.scenario
        for j, th in enumerate(sc.threats):
            if not (w.known[j] or w.visible[j]):
                continue
            self._threat(th, popup=not w.known[j])
        for i, u in enumerate(sc.uavs):
            c = _COLOURS[i % len(_COLOURS)]
            flown = w.pose[: k + 1, i, :d]
            planned = w.pose[k:, i, :d]
            self._line(flown, c, "-", 1.8)
            self._line(planned, c, "--", 1.0)
            tgt = np.asarray(list(u.target))[:d]
            self._point(tgt, c, "x")
            here = w.pose[k, i, :d]
            self._point(here, c, "o")
            path = w.paths[i]
            if hasattr(path, "offset") and d == 2:
                self._offsets(path, w.path_s(i), u.safety_radius, c)
            else:
                self._circle(here, u.safety_radius, c, "-", 0.8)
            self._circle(here, u.sensor_radius, c, ":", 0.5)
        ax.set_title(f"t = {w.t:.2f} s   T_ref = {env.t_ref:.2f} s")
        if d == 2:
            ax.set_aspect("equal", adjustable="datalim")
            ax.autoscale_view()

    def _line(self, pts: np.ndarray, c: str, ls: str, lw: float) -> None:
        if len(pts) < 2:
            return
        self.ax.plot(*pts.T, color=c, ls=ls, lw=lw)

    def _point(self, p: np.ndarray, c: str, m: str) -> None:
        self.ax.plot(*[[v] for v in p], color=c, marker=m, ms=6, ls="")

    def _circle(self, centre: np.ndarray, r: float, c: str, ls: str, lw: float) -> None:
        a = np.linspace(0.0, 2.0 * np.pi, 48)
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
                self.ax.plot(pts[:, 0], pts[:, 1], color=c, ls="-", lw=0.6, alpha=0.7)

    def _threat(self, th, popup: bool) -> None:
        colour = "tab:red" if popup else "0.35"
        lo, hi = (np.asarray(v, dtype=float) for v in th.aabb())
        if self.dim == 2:
            from matplotlib.patches import Circle, Rectangle

            if hasattr(th, "radius") and hasattr(th, "center"):
                patch = Circle(tuple(th.center), th.radius, color=colour, alpha=0.4)
            else:
                patch = Rectangle(tuple(lo), *(hi - lo), color=colour, alpha=0.4)
            self.ax.add_patch(patch)
            return
        if hasattr(th, "radius") and hasattr(th, "center"):
            a = np.linspace(0.0, 2.0 * np.pi, 32)
            cx, cy = th.center[0], th.center[1]
            for z in (lo[2], hi[2]):
                self.ax.plot(cx + th.radius * np.cos(a), cy + th.radius * np.sin(a),
                             np.full_like(a, z), color=colour, lw=0.8)
            for a0 in a[::8]:
                x, y = cx + th.radius * np.cos(a0), cy + th.radius * np.sin(a0)
                self.ax.plot([x, x], [y, y], [lo[2], hi[2]], color=colour, lw=0.8)
            return
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        for a in range(8):
            for b in range(a + 1, 8):
                if np.count_nonzero(corners[a] != corners[b]) == 1:
                    self.ax.plot(*corners[[a, b]].T, color=colour, lw=0.8)
