"""Routes around threats: shortest polylines of a visibility graph (thesis sec. 5.2).

The thesis replans a UAV that meets a threat through *one* intermediate waypoint
beside the threat. Among several threats one waypoint is often not enough: the
detour around one threat runs into the next. Here the threats' footprints in the
plane (rectangles, circles; in 3D the boxes' and cylinders' footprints, so a
route passes beside a threat at every altitude) are grown by a pad (the safety
radius and a margin for the turns) and replaced by circumscribed polygons; their
corners, the start and the target are the nodes of a visibility graph whose
edges are the segments that keep the pad from every footprint. Dijkstra's
shortest polyline through it is the *route*: its corners become the waypoints
of a path made of the family's own legs (the coordinator's ``route`` option).
Alternatives pass the threats the first route goes around on their other side
(their corners on the route removed from the graph), one threat at a time.

Pure geometry (numpy), bounded work: O(nodes^2 x footprints) segment tests of a
fixed number of golden-section steps each.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["Footprints", "footprints", "segment_distance", "visibility_routes"]

_POLYGON = 8       # corners of the polygon that replaces a grown circle
_GOLDEN_STEPS = 48  # golden-section steps of a segment's distance (convex in t)
_NUDGE = 1e-6       # corners sit this much (relative) outside the grown footprint


class Footprints:
    """Threat footprints in the plane: ``rect`` rows ``(lox, loy, hix, hiy)`` and
    ``circle`` rows ``(cx, cy, r)``, with the index of the threat each came from."""

    def __init__(self, rects: np.ndarray, circles: np.ndarray, rect_of: list[int],
                 circle_of: list[int]):
        self.rects = np.asarray(rects, dtype=float).reshape(-1, 4)
        self.circles = np.asarray(circles, dtype=float).reshape(-1, 3)
        self.rect_of, self.circle_of = list(rect_of), list(circle_of)

    def __len__(self) -> int:
        return len(self.rects) + len(self.circles)

    def distance(self, pts: np.ndarray) -> np.ndarray:
        """(..., F): distance of 2D points ``pts`` (..., 2) from each footprint, 0
        inside (rectangles first, then circles)."""
        pts = np.asarray(pts, dtype=float)
        out = []
        if len(self.rects):
            lo, hi = self.rects[:, :2], self.rects[:, 2:]
            g = np.maximum(np.maximum(lo - pts[..., None, :], pts[..., None, :] - hi), 0.0)
            out.append(np.linalg.norm(g, axis=-1))
        if len(self.circles):
            d = np.linalg.norm(pts[..., None, :] - self.circles[:, :2], axis=-1)
            out.append(np.maximum(d - self.circles[:, 2], 0.0))
        if not out:
            return np.full(pts.shape[:-1] + (0,), np.inf)
        return np.concatenate(out, axis=-1)

    def corners(self, pad: float) -> tuple[np.ndarray, np.ndarray]:
        """Corners of every footprint grown by ``pad``, a little outside (so the
        polygons' sides keep the pad), and the footprint index of each."""
        pts, owner = [], []
        k = 0
        for lox, loy, hix, hiy in self.rects:
            e = pad * (1.0 + _NUDGE)
            pts += [(lox - e, loy - e), (hix + e, loy - e), (hix + e, hiy + e), (lox - e, hiy + e)]
            owner += [k] * 4
            k += 1
        a = 2.0 * math.pi * np.arange(_POLYGON) / _POLYGON
        for cx, cy, r in self.circles:
            # the circumscribed polygon: its sides touch the grown circle
            rr = (r + pad) / math.cos(math.pi / _POLYGON) * (1.0 + _NUDGE)
            pts += list(zip(cx + rr * np.cos(a), cy + rr * np.sin(a)))
            owner += [k] * _POLYGON
            k += 1
        return np.array(pts, dtype=float).reshape(-1, 2), np.array(owner, dtype=np.intp)


def footprints(threats: Sequence) -> Footprints:
    """The plane footprints of ``threats`` (Rect, Circle, Box, Cylinder); ValueError
    for another shape."""
    rects, circles, rect_of, circle_of = [], [], [], []
    for i, t in enumerate(threats):
        kind = getattr(t, "type", None)
        if kind in ("rect", "box"):
            rects.append((t.lo[0], t.lo[1], t.hi[0], t.hi[1]))
            rect_of.append(i)
        elif kind in ("circle", "cylinder"):
            circles.append((t.center[0], t.center[1], t.radius))
            circle_of.append(i)
        else:
            raise ValueError(f"threats[{i}] must be a Rect, Circle, Box or Cylinder, got {t!r}")
    return Footprints(np.array(rects), np.array(circles), rect_of, circle_of)


def segment_distance(p0: np.ndarray, p1: np.ndarray, fp: Footprints) -> np.ndarray:
    """(S, F): the least distance of each segment ``p0[s] -> p1[s]`` from each
    footprint. The distance from a convex set is convex along a segment, so a
    golden-section search finds its minimum (to ~1e-10 of the segment's length)."""
    p0 = np.asarray(p0, dtype=float).reshape(-1, 2)
    p1 = np.asarray(p1, dtype=float).reshape(-1, 2)
    nf = len(fp)
    if nf == 0 or len(p0) == 0:
        return np.full((len(p0), nf), np.inf)
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    lo = np.zeros((len(p0), nf))
    hi = np.ones((len(p0), nf))
    d = (p1 - p0)[:, None, :]

    def f(t):
        pts = p0[:, None, :] + t[..., None] * d            # (S, F, 2)
        return _diag(fp.distance(pts))

    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = f(a), f(b)
    for _ in range(_GOLDEN_STEPS):
        left = fa <= fb
        hi = np.where(left, b, hi)
        lo = np.where(left, lo, a)
        b_new = np.where(left, a, lo + g * (hi - lo))
        a_new = np.where(left, hi - g * (hi - lo), b)
        # one evaluation per step: the kept inner point's value is reused
        fv = f(np.where(left, a_new, b_new))
        fa, fb = np.where(left, fv, fb), np.where(left, fa, fv)
        a, b = a_new, b_new
    ends = np.minimum(_diag(fp.distance(np.broadcast_to(p0[:, None, :], (len(p0), nf, 2)))),
                      _diag(fp.distance(np.broadcast_to(p1[:, None, :], (len(p1), nf, 2)))))
    return np.minimum(np.minimum(fa, fb), ends)


def _diag(v: np.ndarray) -> np.ndarray:
    """(S, F, F) distances of point (s, f) from footprint g -> (S, F) with g = f."""
    return np.diagonal(v, axis1=-2, axis2=-1)


def _dijkstra(w: np.ndarray, src: int, dst: int) -> list[int] | None:
    """Shortest node sequence src -> dst of the dense weight matrix ``w`` (inf: no
    edge); None when dst is unreachable. O(n^2), n the nodes (a hundred or so)."""
    n = len(w)
    dist = np.full(n, np.inf)
    prev = np.full(n, -1, dtype=np.intp)
    done = np.zeros(n, dtype=bool)
    dist[src] = 0.0
    for _ in range(n):
        k = int(np.argmin(np.where(done, np.inf, dist)))
        if done[k] or not np.isfinite(dist[k]):
            break
        done[k] = True
        if k == dst:
            break
        alt = dist[k] + w[k]
        better = alt < dist
        dist[better], prev[better] = alt[better], k
    if not np.isfinite(dist[dst]):
        return None
    out = [dst]
    while out[-1] != src:
        out.append(int(prev[out[-1]]))
    return out[::-1]


class VisibilityGraph:
    """The corners of the footprints grown by ``pad`` and which pairs see each other
    (the part shared by every UAV of a plan; :meth:`routes` adds its ends)."""

    def __init__(self, fp: Footprints, pad: float):
        self.fp, self.pad = fp, float(pad)
        pts, owner = fp.corners(self.pad)
        # a corner inside another grown footprint is no way past it
        keep = np.all(fp.distance(pts) >= self.pad * (1.0 - 1e-9), axis=-1) if len(pts) else []
        self.nodes, self.owner = pts[keep], owner[keep]
        n = len(self.nodes)
        I, J = np.triu_indices(n, 1)
        self.w = np.full((n, n), np.inf)
        if n:
            ok = self._clear(self.nodes[I], self.nodes[J])
            L = np.linalg.norm(self.nodes[I] - self.nodes[J], axis=1)
            self.w[I[ok], J[ok]] = L[ok]
            self.w[J[ok], I[ok]] = L[ok]

    def _clear(self, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        return np.all(segment_distance(p0, p1, self.fp) >= self.pad * (1.0 - 1e-6), axis=1)

    def routes(self, a, b, alternatives: int = 3) -> list[np.ndarray]:
        """Polylines ``a -> corners -> b`` (arrays (k, 2), ends included): the
        shortest, then up to ``alternatives`` more, each with the corners of one
        footprint the shortest goes around removed (that threat passed on its other
        side, or not touched); duplicates dropped. [] when the direct segment is
        clear (no route needed) or nothing connects the ends."""
        a, b = np.asarray(a, dtype=float)[:2], np.asarray(b, dtype=float)[:2]
        if self._clear(a[None], b[None])[0]:
            return []
        n = len(self.nodes)
        W = np.full((n + 2, n + 2), np.inf)
        W[:n, :n] = self.w
        for e, p in ((n, a), (n + 1, b)):
            ok = self._clear(np.broadcast_to(p, (n, 2)), self.nodes) if n else np.zeros(0, bool)
            L = np.linalg.norm(self.nodes - p, axis=1)
            W[e, :n] = np.where(ok, L, np.inf)
            W[:n, e] = W[e, :n]
        pts = np.vstack([self.nodes, a, b])
        first = _dijkstra(W, n, n + 1)
        if first is None:
            return []
        out, seen = [pts[first]], {tuple(first)}
        for f in list(dict.fromkeys(int(self.owner[k]) for k in first[1:-1]))[:alternatives]:
            Wf = W.copy()
            gone = [k for k in first[1:-1] if self.owner[k] == f]
            Wf[gone, :] = np.inf
            Wf[:, gone] = np.inf
            alt = _dijkstra(Wf, n, n + 1)
            if alt is not None and tuple(alt) not in seen:
                seen.add(tuple(alt))
                out.append(pts[alt])
        return out


def visibility_routes(a, b, threats: Sequence, pad: float,
                      alternatives: int = 3) -> list[np.ndarray]:
    """:meth:`VisibilityGraph.routes` for one pair of ends among ``threats``."""
    if not (isinstance(pad, float | int) and math.isfinite(pad) and pad > 0.0):
        raise ValueError(f"pad must be a positive number, got {pad!r}")
    return VisibilityGraph(footprints(threats), float(pad)).routes(a, b, alternatives)
