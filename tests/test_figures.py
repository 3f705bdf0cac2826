"""The figure gallery and its drawing helpers: every registered figure writes a
PNG; the geometry the helpers draw (offsets, tubes, separations) is checked
against closed forms and path properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import Line
from unison.planners import Limits, get_family
from unison.planners.scenario import UAV, Circle, Scenario
from unison.scripts import figures

# planning the PH, clothoid and 3D thesis scenarios takes seconds each
_FAST = {"curves", "separation", "families_3d"}


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=() if n in _FAST else pytest.mark.slow) for n in figures.FIGURES])
def test_each_registered_figure_writes_a_png(tmp_path, name):
    out = figures.FIGURES[name](tmp_path)
    assert out.parent == tmp_path and out.suffix == ".png"
    w, h = png_size(out)
    assert w >= 600 and h >= 400
    assert out.stat().st_size > 20_000  # drawn content, not a blank canvas


def test_fast_set_names_registered_figures():
    assert _FAST <= set(figures.FIGURES)


def test_separation_profile_closed_form():
    # parallel lines 3 apart, speeds 1 and 2: d(t) = sqrt(9 + t^2) until the
    # faster UAV arrives at t = 10 (s = 20), then it waits at (20, 3)
    a, b = Line((0.0, 0.0), 0.0, 30.0), Line((0.0, 3.0), 0.0, 20.0)
    t, d = figures.separation_profile(a, b, 1.0, 2.0, n=301)
    assert t[-1] == pytest.approx(30.0)
    flying = t <= 10.0
    assert np.allclose(d[flying], np.sqrt(9.0 + t[flying] ** 2), atol=1e-12)
    assert np.allclose(d[~flying], np.hypot(t[~flying] - 20.0, 3.0), atol=1e-12)


def _ph_paths():
    fam = get_family("ph")
    lim = Limits(kappa_max=1 / 3)
    single = fam.shortest((0.0, 0.0, 0.3), (30.0, 12.0, -0.2), lim)
    from unison.planners.waypoints import via, waypoint_pose

    a, b = (0.0, 0.0, 0.0), (30.0, 0.0, 0.0)
    wp = waypoint_pose(a, b, 8.0)
    composite = via(fam, a, wp, b, {}, lim)
    return single, composite


@pytest.mark.parametrize("which", [0, 1])
@pytest.mark.parametrize("d", [2.5, -1.5])
def test_offset_points_are_normal_at_distance(which, d):
    path = _ph_paths()[which]
    assert figures.has_offset(path)
    s = np.linspace(0.0, path.length, 301)
    o = figures.offset_points(path, d, s)
    pose = path.pose(s)
    rel = o - pose[:, :2]
    tangent = np.column_stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])])
    assert np.allclose(np.linalg.norm(rel, axis=1), abs(d), atol=1e-9)
    assert np.allclose(np.sum(rel * tangent, axis=1), 0.0, atol=1e-9)
    # d > 0 lies to the right of the direction of travel: cross(t, rel) < 0
    side = tangent[:, 0] * rel[:, 1] - tangent[:, 1] * rel[:, 0]
    assert np.all(np.sign(side) == -np.sign(d))


def test_dubins_paths_have_no_offset():
    p = get_family("dubins").shortest((0, 0, 0), (10, 5, 1), Limits(kappa_max=1.0))
    assert not figures.has_offset(p)


@pytest.mark.parametrize("family", ["dubins3d", "airplane", "ph3d"])
def test_tube_rings_lie_in_the_normal_plane_at_the_radius(family):
    path = get_family(family).shortest(figures.DEMO_START_3D, figures.DEMO_GOAL_3D,
                                       Limits(**figures.DEMO_LIMITS_3D))
    s = np.linspace(0.05 * path.length, 0.95 * path.length, 41)
    ring = figures.tube_points(path, 2.0, s, n_around=12)
    assert ring.shape == (41, 12, 3)
    centre = path.positions(s)
    h = 1e-5 * path.length
    # the tangent by central differences of positions, not from the pose angles
    tangent = path.positions(s + h) - path.positions(s - h)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    rel = ring - centre[:, None, :]
    assert np.allclose(np.linalg.norm(rel, axis=2), 2.0, atol=1e-9)
    assert np.max(np.abs(np.einsum("nkc,nc->nk", rel, tangent))) < 1e-5
    # the ring goes all round: its points' mean is the centre
    assert np.allclose(rel.mean(axis=1), 0.0, atol=1e-9)


def _scenario_2d(threats=()):
    uavs = (UAV((0.0, 0.0, 0.0), (30.0, 5.0, 0.0), kappa_max=0.5, safety_radius=1.0,
                sensor_radius=5.0),
            UAV((0.0, 12.0, 0.0), (30.0, 15.0, 0.0), kappa_max=0.5, safety_radius=1.0,
                sensor_radius=5.0))
    return Scenario(uavs, tuple(threats), name="two")


def test_scenario_figures_match_what_applies(tmp_path):
    from unison.planners import plan

    sc = _scenario_2d([Circle((15.0, 30.0), 2.0)])
    pl = plan(sc, "dubins")
    flyable = figures.flyable_paths(sc, "dubins")
    for p, u in zip(flyable, sc.uavs):
        assert p.is_flyable(u.limits)
        assert np.allclose(p.start[:2], list(u.start)[:2]) and np.allclose(
            p.end[:2], list(u.target)[:2], atol=1e-9)
    written = figures.scenario_figures(sc, "dubins", pl, flyable, tmp_path)
    names = sorted(p.stem for p in written)
    # threats: cluttered stages; Dubins: no offsets; 2D: no tubes
    assert names == ["cluttered", "equal_length", "flyable", "separation"]
    for p in written:
        w, h = png_size(p)
        assert w >= 500 and h >= 400
    assert figures.save_offsets(tmp_path, "x.png", sc, pl) is None
    assert figures.save_tubes(tmp_path, "x.png", sc, pl.paths, "t") is None
    assert figures.save_cluttered(tmp_path, "x.png", _scenario_2d(), "dubins", flyable,
                                  pl) is None
    assert not (tmp_path / "x.png").exists()


def test_demo_names_still_work():
    rows = figures.curve_table()
    assert [r["family"] for r in rows] == ["dubins", "clothoid", "ph"]
    text = figures.format_rows(rows)
    assert len(text.splitlines()) == 4
    assert figures.DEMO_KAPPA_MAX > 0 and len(figures.DEMO_START) == 3
    for r in rows:
        assert r["max_curvature"] <= figures.DEMO_KAPPA_MAX * (1 + 1e-9)
        # every path is at least as long as the straight chord
        chord = math.dist(figures.DEMO_START[:2], figures.DEMO_GOAL[:2])
        assert r["length"] >= chord
