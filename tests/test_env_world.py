"""The simulator core against closed forms: straight lines and circular arcs flown
at constant speed, exact arrival times, separation and intrusion by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from unison.envs.world import World
from unison.planners.base import Path
from unison.planners.scenario import Circle


class Line(Path):
    """Straight path from (x0, y0) with heading th and length L (closed form)."""

    def __init__(self, x0, y0, th, length):
        self.x0, self.y0, self.th, self._L = x0, y0, th, float(length)
        self.params, self.kind, self.dim = {}, "line", 2

    @property
    def length(self):
        return self._L

    def _pose(self, s):
        return np.column_stack([self.x0 + s * math.cos(self.th), self.y0 + s * math.sin(self.th),
                                np.full_like(s, self.th)])

    def _curvature(self, s):
        return np.zeros_like(s)


class Arc(Path):
    """Left circular arc of radius r from the origin heading +x (closed form)."""

    def __init__(self, r, length):
        self.r, self._L = r, float(length)
        self.params, self.kind, self.dim = {}, "arc", 2

    @property
    def length(self):
        return self._L

    def _pose(self, s):
        a = s / self.r
        return np.column_stack([self.r * np.sin(a), self.r * (1 - np.cos(a)), a])

    def _curvature(self, s):
        return np.full_like(s, 1.0 / self.r)


def test_window_distances_hand_case():
    w = World(2, 0.1, 10, [1.0, 1.0, 1.0], [0.1] * 3, [1.0] * 3)
    for i, (x, y) in enumerate([(0.0, 0.0), (3.0, 4.0), (0.0, 1.0)]):
        w.set_path(i, Line(x, y, 0.0, 5.0), 0)  # all three fly along +x
    d = w.window(0, 3).distances
    # exact: sqrt(3^2 + 4^2) and sqrt(0^2 + 1^2) of exact squares, correctly rounded
    for row in d:
        assert row[0, 1] == 5.0 and row[1, 0] == 5.0 and row[0, 2] == 1.0
        assert row[1, 2] == pytest.approx(math.hypot(3, 3))
        assert np.all(np.isinf(np.diag(row)))


def test_kinematics_follow_the_closed_form_and_arrive_exactly():
    dt, v = 0.1, 2.0
    w = World(2, dt, 100, [v, 1.0], [0.1, 0.1], [1.0, 1.0])
    arc = Arc(3.0, 5.05)  # 5.05 / (2 * 0.1) = 25.25 steps: arrives inside step 26
    w.set_path(0, arc, 0)
    w.set_path(1, Line(0.0, 50.0, 0.0, 7.0), 0)  # 70 steps exactly
    w.start()
    arrivals = {}
    for k in range(1, 80):
        win, j, _ = w.step()
        s = min(v * dt * k, 5.05)
        a = s / 3.0
        assert w.pose[k, 0] == pytest.approx([3 * math.sin(a), 3 * (1 - math.cos(a)), a],
                                             abs=1e-12)
        for i in np.nonzero(win.arrived[j])[0]:
            arrivals[int(i)] = (k, w.arrival_time[i])
    assert arrivals[0][0] == 26 and arrivals[0][1] == pytest.approx(5.05 / v, abs=1e-15)
    assert arrivals[1][0] == 70 and arrivals[1][1] == pytest.approx(7.0, abs=1e-15)


def test_replan_mid_flight_keeps_time_exact():
    dt = 0.25
    w = World(2, dt, 200, [1.0], [0.1], [1.0])
    w.set_path(0, Line(0.0, 0.0, 0.0, 100.0), 0)
    w.start()
    for _ in range(10):
        w.step()
    x, y, th = w.current_pose(0)
    assert (x, y) == pytest.approx((2.5, 0.0))
    w.set_path(0, Line(x, y, math.pi / 2, 3.3))  # 13.2 steps -> arrives in step 10 + 14
    for _ in range(20):
        win, j, _ = w.step()
        if win.arrived[j, 0]:
            break
    assert w.k == 24 and w.arrival_time[0] == pytest.approx(2.5 + 3.3, abs=1e-14)
    assert w.pose[w.k, 0, :2] == pytest.approx([2.5, 3.3], abs=1e-12)


def test_lost_separation_by_hand():
    """Two UAVs on crossing lines through the origin, R = 0.5 each: separation is
    lost while |p0 - p1| = sqrt(2) |5 - t| < 1, i.e. t in (5 - 1/sqrt 2, 5 + 1/sqrt 2)."""
    dt = 0.1
    w = World(2, dt, 150, [1.0, 1.0], [0.5, 0.5], [2.0, 2.0])
    w.set_path(0, Line(-5.0, 0.0, 0.0, 10.0), 0)
    w.set_path(1, Line(0.0, -5.0, math.pi / 2, 10.0), 0)
    w.start()
    lost_steps = []
    for k in range(1, 100):
        win, j, _ = w.step()
        if win.lost_any[j, 0]:
            assert win.lost_any[j, 1] and win.pairs_lost[j] == 1
            lost_steps.append(k)
        assert win.min_distance[j] == pytest.approx(math.sqrt(2) * abs(5 - k * dt), abs=1e-12)
    ts = np.array(lost_steps) * dt
    # the verdicts exactly: no step is within rounding of the threshold (the world's
    # distance and this formula differ by an ulp or so)
    assert min(abs(math.sqrt(2) * abs(5 - k * dt) - 1.0) for k in range(1, 100)) > 1e-6
    expect = [k for k in range(1, 100) if math.sqrt(2) * abs(5 - k * dt) < 1.0]
    assert lost_steps == expect and ts.min() > 5 - 1 / math.sqrt(2)


def test_intrusion_and_popup_reveal_by_hand():
    """A line along y = 0 past a circle threat at (10, 1.5) of radius 1: the safety
    circle (R = 0.6) meets it while hypot(x - 10, 1.5) < 1.6; a sensor of 3 sees it
    while hypot(x - 10, 1.5) - 1 <= 3."""
    dt = 0.05
    th = Circle((10.0, 1.5), 1.0, known=False)
    w = World(2, dt, 500, [1.0], [0.6], [3.0], [th])
    w.set_path(0, Line(0.0, 0.0, 0.0, 20.0), 0)
    w.start()
    assert not w.visible[0]
    # the verdicts exactly: no step is within rounding of either threshold (the
    # world's distance is sqrt(dx^2 + dy^2), an ulp or so from math.hypot)
    for limit in (1.6, 4.0):
        assert min(abs(math.hypot(k * dt - 10, 1.5) - limit) for k in range(1, 400)) > 1e-6
    revealed_at, intr = None, []
    for k in range(1, 400):
        win, j, rev = w.step()
        x = k * dt
        if rev is not None:
            revealed_at = k
        if win.intruding[j, 0]:
            intr.append(k)
        assert win.intruding[j, 0] == (math.hypot(x - 10, 1.5) < 1.6)
    first_seen = next(k for k in range(1, 400) if math.hypot(k * dt - 10, 1.5) - 1 <= 3)
    assert revealed_at == first_seen and w.visible[0]
    assert intr


def test_window_matches_step_by_step():
    """The whole-horizon window (used for the planner's reference) equals the
    rows that step-by-step windows report."""
    dt = 0.1
    th = Circle((5.0, 0.4), 0.3)
    paths = [Line(0.0, 0.0, 0.0, 9.0), Line(0.0, 0.8, 0.0, 11.0), Arc(2.0, 6.0)]

    def make():
        w = World(2, dt, 130, [1.0, 1.0, 1.0], [0.5, 0.5, 0.5], [2.0] * 3, [th])
        for i, p in enumerate(paths):
            w.set_path(i, p, 0)
        w.start()
        return w

    full = make().window(1, 130)
    w = make()
    # exact: the same compiled row kernel on the same pose rows
    for k in range(1, 131):
        win, j, _ = w.step()
        r = k - 1
        assert np.array_equal(win.lost_any[j], full.lost_any[r])
        assert np.array_equal(win.intruding[j], full.intruding[r])
        assert np.array_equal(win.arrived[j], full.arrived[r])
        assert win.min_distance[j] == full.min_distance[r]
    with pytest.raises(ValueError, match="horizon"):
        w.step()


@pytest.mark.parametrize("kind", ["generic", "chain"])
def test_rows_filled_on_demand_are_the_path_at_every_step_point(kind):
    """Replanning at random steps (rows are then sampled only as windows need them),
    every row from a UAV's last replan on is its path at ``s = v dt j`` clipped to
    the path, then the end pose at rest: checked row by row against the paths'
    own arc-length evaluation (``pose`` / ``curvature``, not the fill). ``chain``:
    Dubins paths, which the world samples through the compiled chain sampler."""
    from unison.planners import dubins

    rng = np.random.default_rng(11)
    dt, horizon, speeds = 0.1, 120, [1.0, 1.7]
    w = World(2, dt, horizon, speeds, [0.1, 0.1], [1.0, 1.0])
    for i in range(2):
        w.set_path(i, Arc(2.0 + i, 4.0 + 3 * i), 0)
    w.start()
    for _ in range(90):
        for i in range(2):
            if rng.random() < 0.3:
                x, y, th = w.current_pose(i)
                if kind == "generic":
                    w.set_path(i, Line(x, y, th, float(rng.uniform(0.0, 3.0))))
                else:
                    goal = (x + rng.uniform(-3, 3), y + rng.uniform(-3, 3), rng.uniform(-3, 3))
                    w.set_path(i, dubins.shortest((x, y, th), goal, 0.7))
        w.step()
    w.fill(horizon + 1)
    for i in range(2):
        p, k0 = w.paths[i], int(w.path_step[i])
        for k in range(k0, horizon + 1):
            s = min(speeds[i] * dt * (k - k0), p.length)
            at_rest = k > w.arrival_step[i]
            assert w.pose[k, i] == pytest.approx(p.pose(s)[0], abs=1e-12)
            # exact: a line's or an arc's curvature is a constant of its part, at
            # the same s (step_points' (v dt) j, the same product as here)
            assert w.kappa[k, i] == (0.0 if at_rest else p.curvature(s)[0])
            assert w.remaining[k, i] == pytest.approx(p.length - s, abs=1e-12)


def test_step_windows_in_reused_buffers_equal_fresh_windows():
    """Step windows are written into buffers the world reuses; after replans at
    random steps (windows of one row, then doubling ones) every field of the row a
    step reads equals a fresh :meth:`World.window` of that step, so no value from
    an earlier window survives in a reused buffer."""
    rng = np.random.default_rng(5)
    dt = 0.1
    th = Circle((4.0, 0.6), 0.5, known=False)
    w = World(2, dt, 150, [1.0, 1.0, 1.3], [0.4, 0.4, 0.4], [1.5] * 3, [th])
    for i, p in enumerate([Line(0.0, 0.0, 0.0, 9.0), Line(0.0, 0.7, 0.0, 12.0),
                           Arc(2.0, 6.0)]):
        w.set_path(i, p, 0)
    w.start()
    fields = ("active", "distances", "lost_any", "pairs_lost", "min_distance", "intruding",
              "sensed", "arrived", "events", "arrivals")
    seen = set()
    for k in range(1, 151):
        if rng.random() < 0.4:
            i = int(rng.integers(3))
            x, y, h = w.current_pose(i)
            w.set_path(i, Line(x, y, h + rng.uniform(-0.6, 0.6), rng.uniform(0.0, 8.0)))
        fresh = w.window(k, 1)
        win, j, _ = w.step()
        # exact: the same compiled kernels on the same pose rows
        for f in fields:
            a, b = getattr(win, f)[j], getattr(fresh, f)[0]
            assert np.array_equal(a, b), (k, f)
            if np.any(a) and f in ("lost_any", "intruding", "arrived", "sensed"):
                seen.add(f)
    assert {"lost_any", "intruding", "arrived"} <= seen  # the events did happen


@pytest.mark.parametrize("family", ["dubins", "clothoid", "ph", "dubins3d", "airplane", "ph3d"])
def test_fused_row_fill_is_the_three_calls(family):
    # every path's _fill_rows (a chain's, a family's compiled one, or the generic
    # one) writes the rows of step points, the path's sampler and write_rows, bit
    # for bit, arrival rows included
    from unison.envs import parallel_env
    from unison.planners.kernels import step_points, write_rows

    dim = 3 if family in ("dubins3d", "airplane", "ph3d") else 2
    env = parallel_env(family=family, dim=dim)
    env.reset(seed=3)
    codec = env.unwrapped.codec("uav_0")
    start, goal = env.unwrapped.current_pose("uav_0"), env.unwrapped._targets[0]
    rng = np.random.default_rng(4)
    fused, kinds = 0, set()
    for _ in range(60):
        a = rng.uniform(-1.0, 1.0, codec.size)
        a[0] = 1.0
        try:
            path = codec.build(start, goal, codec.decode(a))
        except Exception:   # (an action without a path: nothing to fill)
            continue
        kinds.add(type(path).__name__)
        length, ds, h, n = path.length, float(rng.uniform(0.05, 1.5)), 40, 3
        for lo, hi, j0 in ((0, 16, 0), (5, 9, 3), (7, 40, 2), (0, 1, 0)):
            arr = (lo - j0) + int(math.ceil(length / ds))  # the path taken at step lo - j0
            top = min(hi, arr + 1)
            ends = hi > arr + 1
            tabs = [(np.zeros((h, n, 5 if dim == 3 else 3)), np.zeros((h, n)),
                     np.zeros((h, n))) for _ in range(2)]
            path._fill_rows(*tabs[0], 1, lo, top, hi, j0, ds, length, ends)
            s = step_points(j0, j0 + (top - lo), ds, length, ends)
            poses, kap = path._sample(s)
            write_rows(*tabs[1], 1, lo, top, hi, length, s, poses, kap)
            # exact: the fused fills call the same samplers on the same step points
            for x, y in zip(*tabs):
                assert np.array_equal(x, y)
        fused += 1
    assert fused >= 10, kinds


def _brute_prediction(w, k, look, k_slots, m_slots):
    """The prediction at step ``k`` searched row by row from the world's tables
    (filled by the caller): for each flying UAV i and other UAV j the smallest
    ``|r_i - r_j| - (R_i + R_j)`` over rows ``k + 1 .. min(k + look, arrival_i,
    horizon)``, the first of those rows with a negative margin to any j, the
    smallest clearance of each visible threat over rows ``k .. arrival_i``, and the
    path block's columns 3 on (slots nearest first within the sensor radius)."""
    n, m, H = w.n, len(w.threats), w.horizon
    P = 6 + k_slots + m_slots
    block, conflict, sepm = np.zeros((n, P)), np.zeros(n, dtype=bool), np.full((n, n), np.inf)
    k_h = min(k + look, H)
    for i in range(n):
        arr = int(w.arrival_step[i])
        if arr <= k:
            continue
        hi = min(k_h, arr)
        first = None
        for r in range(k + 1, hi + 1):
            for j in range(n):
                if j == i:
                    continue
                d = w.pose[r, i, :w.dim] - w.pose[r, j, :w.dim]
                g = math.sqrt(float(d @ d)) - w.rsum[i, j]
                sepm[i, j] = min(sepm[i, j], g)
                if g < 0 and first is None:
                    first = r
        conflict[i] = first is not None
        sr = w.sensor_radii[i]
        thr = [w.clearance[k: min(arr, H) + 1, i, q].min() - w.radii[i] if w.visible[q]
               else math.inf for q in range(m)]
        block[i, 3] = min(thr, default=math.inf) / sr
        block[i, 4] = sepm[i].min() / sr
        block[i, 5] = 1.0 if first is None else (first - k) / max(k_h - k, 1)
        near = sorted((float(np.linalg.norm(w.pose[k, j, :w.dim] - w.pose[k, i, :w.dim])), j)
                      for j in range(n) if j != i)
        near = [j for d, j in near if d <= sr][:k_slots]
        for s, j in enumerate(near):
            block[i, 6 + s] = sepm[i, j] / sr
        seen = sorted((w.clearance[k, i, q], q) for q in range(m) if w.visible[q])
        seen = [q for c, q in seen if c <= sr][:m_slots]
        for s, q in enumerate(seen):
            block[i, 6 + k_slots + s] = thr[q] / sr
    block = np.clip(block, -1e300, 1e300)
    return block, conflict, sepm


class Line3(Path):
    """Straight 3D path from (x0, y0, z0) with heading th and climb g (closed form)."""

    def __init__(self, x0, y0, z0, th, g, length):
        self.p0, self.th, self.g, self._L = (x0, y0, z0), th, g, float(length)
        self.params, self.kind, self.dim = {}, "line3", 3

    @property
    def length(self):
        return self._L

    def _pose(self, s):
        c = math.cos(self.g)
        return np.column_stack([self.p0[0] + s * c * math.cos(self.th),
                                self.p0[1] + s * c * math.sin(self.th),
                                self.p0[2] + s * math.sin(self.g),
                                np.full_like(s, self.th), np.full_like(s, self.g)])

    def _curvature(self, s):
        return np.zeros_like(s)


@pytest.mark.parametrize("dim,look", [(2, 1), (2, 3), (2, 17), (2, 400), (3, 5), (3, 60)])
def test_window_prediction_equals_a_search_at_every_step(dim, look):
    """:meth:`World.predict` makes a window of steps at once from sliding-window
    minima; every row equals the prediction searched afresh at its step (one
    minimum per pair and row range, the first loss, each threat's clearance to the
    arrival), with replans at random steps, windows longer and shorter than the
    look-ahead, UAVs arriving inside it and steps up to the horizon."""
    from unison.planners.scenario import Cylinder

    rng = np.random.default_rng(11)
    dt, H = 0.1, 140
    if dim == 2:
        threats = [Circle((4.0, 0.6), 0.5, known=True), Circle((2.0, -1.0), 0.8, known=False),
                   Circle((6.0, 2.0), 0.4, known=True)]
        paths = [Line(0.0, 0.0, 0.0, 9.0), Line(0.0, 0.7, 0.0, 12.0), Arc(2.0, 6.0),
                 Line(5.0, -1.0, 2.5, 7.0)]
    else:
        threats = [Cylinder((4.0, 0.6), 0.5, -1.0, 0.5, known=True),
                   Cylinder((2.0, -1.0), 0.8, 0.0, 2.0, known=False),
                   Cylinder((6.0, 2.0), 0.4, -5.0, 5.0, known=True)]
        paths = [Line3(0.0, 0.0, 0.0, 0.0, 0.05, 9.0), Line3(0.0, 0.7, 0.3, 0.0, -0.05, 12.0),
                 Line3(1.0, -1.0, 0.0, 0.6, 0.0, 6.0), Line3(5.0, -1.0, 0.5, 2.5, 0.1, 7.0)]
    w = World(dim, dt, H, [1.0, 1.0, 1.3, 0.9], [0.4, 0.4, 0.5, 0.3], [1.5, 3.0, 2.0, 9.0],
              threats)
    w.visible[1] = True  # a revealed pop-up, and one threat kept hidden below
    w.visible[2] = False
    for i, p in enumerate(paths):
        w.set_path(i, p, 0)
    w.start()
    checked = losses = 0
    for k in range(0, H):
        if k and rng.random() < 0.15:
            i = int(rng.integers(4))
            if not w.arrived[i]:
                pose = w.current_pose(i)
                th = pose[dim] + rng.uniform(-0.8, 0.8)
                length = rng.uniform(0.0, 9.0)
                w.set_path(i, Line(pose[0], pose[1], th, length) if dim == 2 else
                           Line3(*pose[:3], th, pose[4] + rng.uniform(-0.1, 0.1), length))
        if k % 5 == 0 or k > H - 3:
            k1 = min(k + int(rng.integers(1, 70)), H + 1)
            block, conflict, sepm = w.predict(k1, look, 3, 2)
            assert block.shape == (k1 - k, 4, 6 + 3 + 2)
            for t in range(k1 - k):
                b, c, s = _brute_prediction(w, k + t, look, 3, 2)
                np.testing.assert_array_equal(conflict[t], c)
                np.testing.assert_allclose(sepm[t], s, rtol=1e-12, atol=0.0)
                np.testing.assert_allclose(block[t], b, rtol=1e-12, atol=0.0)
                checked += 1
                losses += int(c.sum())
        w.step()
    assert checked > 500 and losses > 0  # rows were compared, and losses predicted
