"""Scenario model, threats, files, the generator and the named scenarios."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path as FsPath

import numpy as np
import pytest
from scipy.spatial.distance import cdist, pdist
from unison.planners.base import Pose2D, Pose3D
from unison.planners.scenario import UAV, Box, Circle, Cylinder, Rect, Scenario
from unison.planners.scenarios import NAMES, generate, named

SCEN_DIR = FsPath(__file__).resolve().parents[1] / "scripts" / "scenarios"

# --------------------------------------------------------------------------- UAV


def test_uav_converts_and_validates():
    u = UAV((0, 0, 0), (10, 0, 1.0), kappa_max=0.5, sigma_max=0.1)
    assert isinstance(u.start, Pose2D) and u.dim == 2
    lim = u.limits
    assert lim.kappa_max == 0.5 and lim.sigma_max == 0.1 and lim.r_min == 2.0
    v = UAV((0, 0, 0, 0, 0.1), (10, 0, 5, 1.0, 0.0), tau_max=0.3, max_climb=0.5)
    assert isinstance(v.target, Pose3D) and v.dim == 3
    assert v.limits.tau_max == 0.3 and v.limits.climb_max == 0.5


@pytest.mark.parametrize("kw, field", [
    ({"start": (0, 0)}, "start"),
    ({"start": "abc"}, "start"),
    ({"target": (1, 2, 3, 4, 0)}, "target"),
    ({"target": (1, 2, float("nan"))}, "target"),
    ({"speed": 0.0}, "speed"),
    ({"kappa_max": -1}, "kappa_max"),
    ({"safety_radius": float("inf")}, "safety_radius"),
    ({"sensor_radius": 1.0}, "sensor_radius"),
    ({"tau_max": 0.0}, "tau_max"),
    ({"max_climb": 2.0}, "max_climb"),
    ({"sigma_max": "x"}, "sigma_max"),
])
def test_uav_bad_fields_named(kw, field):
    args = {"start": (0, 0, 0), "target": (10, 0, 0)} | kw
    with pytest.raises(ValueError, match=field):
        UAV(**args)


# --------------------------------------------------------------------------- threats


def test_signed_distances_hand_computed():
    r = Rect((0, 0), (4, 2))
    pts = [(2, 1), (1, 0.5), (5, 1), (7, 6), (4, 2), (2, -3), (3.9, 1.0)]
    ref = [-1.0, -0.5, 1.0, 5.0, 0.0, 3.0, -0.1]
    assert r.distance(pts) == pytest.approx(ref, abs=1e-12)
    c = Circle((1, 1), 2.0)
    assert c.distance([(1, 1), (4, 5), (3, 1), (1, 0)]) == pytest.approx([-2, 3, 0, -1])
    b = Box((0, 0, 0), (2, 2, 2))
    assert b.distance([(1, 1, 1), (3, 3, 3), (1, 1, 5), (1, 1, 1.5), (3, 1, 1)]) == \
        pytest.approx([-1, math.sqrt(3), 3, -0.5, 1])
    y = Cylinder((0, 0), 1.0, 0.0, 2.0)
    pts = [(0, 0, 1), (0.5, 0, 1), (3, 0, 1), (4, 0, 6), (0, 0, 3), (0.9, 0, 0.05),
           (0, 1, 2)]
    assert y.distance(pts) == pytest.approx([-1, -0.5, 2, 5, 1, -0.05, 0], abs=1e-12)


@pytest.mark.parametrize("threat", [Rect((-1, -2), (3, 1)), Circle((0.5, -0.5), 1.7),
                                    Box((-1, -2, 0), (3, 1, 2)),
                                    Cylinder((0.5, -0.5), 1.7, -1.0, 1.5)])
def test_signed_distance_matches_dense_boundary(threat, rng):
    """|distance| equals the distance to a densely sampled boundary, its sign the
    inside test; shapes built by hand from the definition."""
    lo, hi = threat.aabb()
    if isinstance(threat, Rect | Box):
        def inside(p):
            return np.all((p >= lo) & (p <= hi), axis=1)
        # boundary: sample each face
        g = np.linspace(0, 1, 161)
        faces = []
        dim = lo.size
        for ax in range(dim):
            for side in (lo[ax], hi[ax]):
                grids = np.meshgrid(*[g] * (dim - 1), indexing="ij")
                cols = [m.ravel() for m in grids]
                f = np.empty((cols[0].size, dim))
                k = 0
                for a in range(dim):
                    if a == ax:
                        f[:, a] = side
                    else:
                        f[:, a] = lo[a] + cols[k] * (hi[a] - lo[a])
                        k += 1
                faces.append(f)
        bd = np.vstack(faces)
    else:
        c, rad = np.array(threat.center), threat.radius
        th = np.linspace(0, 2 * np.pi, 720, endpoint=False)
        ring = np.stack([c[0] + rad * np.cos(th), c[1] + rad * np.sin(th)], axis=1)
        if threat.dim == 2:
            bd = ring

            def inside(p):
                return np.linalg.norm(p - c, axis=1) <= rad
        else:
            zz = np.linspace(threat.z_lo, threat.z_hi, 120)
            side = np.array([(x, y, z) for z in zz for x, y in ring[::4]])
            rr = np.linspace(0, rad, 40)
            caps = np.array([(c[0] + q * math.cos(t), c[1] + q * math.sin(t), z)
                             for z in (threat.z_lo, threat.z_hi) for q in rr for t in th[::8]])
            bd = np.vstack([side, caps])

            def inside(p):
                return (np.linalg.norm(p[:, :2] - c, axis=1) <= rad) & \
                    (p[:, 2] >= threat.z_lo) & (p[:, 2] <= threat.z_hi)
    pts = rng.uniform(lo - 2, hi + 2, (300, lo.size))
    d = threat.distance(pts)
    ref = cdist(pts, bd).min(axis=1)
    sign = np.where(inside(pts), -1.0, 1.0)
    assert d == pytest.approx(sign * ref, abs=0.05)
    assert np.all((d < 0) == inside(pts)) or np.all(np.abs(d[(d < 0) != inside(pts)]) < 1e-12)


def test_threat_validation_and_shapes():
    with pytest.raises(ValueError, match="hi"):
        Rect((0, 0), (0, 1))
    with pytest.raises(ValueError, match="lo"):
        Rect((0, 0, 0), (1, 1))
    with pytest.raises(ValueError, match="radius"):
        Circle((0, 0), -1.0)
    with pytest.raises(ValueError, match="center"):
        Circle((0, 0, 0), 1.0)
    with pytest.raises(ValueError, match="z_hi"):
        Cylinder((0, 0), 1.0, 2.0, 1.0)
    with pytest.raises(ValueError, match="hi"):
        Box((0, 0, 0), (1, 1, float("nan")))
    with pytest.raises(ValueError, match="points"):
        Rect((0, 0), (1, 1)).distance(np.zeros((4, 1)))
    with pytest.raises(ValueError, match="points"):
        Box((0, 0, 0), (1, 1, 1)).distance([[0, 0, np.inf]])
    r = Rect((0, 0), (1, 1))
    assert r.distance((2.0, 1.0)).shape == (1,)
    # 3-column points (x, y, heading) are read by their first two columns
    assert r.distance([[2.0, 1.0, 5.0]]) == pytest.approx([1.0])
    lo, hi = Cylinder((1, 2), 0.5, -1, 3).aabb()
    assert lo == pytest.approx([0.5, 1.5, -1]) and hi == pytest.approx([1.5, 2.5, 3])
    assert Circle((1, 2), 0.5).dim == 2 and Box((0, 0, 0), (1, 1, 1)).dim == 3
    assert Rect((0, 0), (1, 1), known=False).known is False


# --------------------------------------------------------------------------- scenario


def test_scenario_validation():
    u2, u3 = UAV((0, 0, 0), (9, 0, 0)), UAV((0, 0, 0, 0, 0), (9, 0, 0, 0, 0))
    s = Scenario([u2, u2])
    assert isinstance(s.uavs, tuple) and s.n_uavs == 2 and s.dim == 2 and s.threats == ()
    with pytest.raises(ValueError, match="uavs"):
        Scenario([])
    with pytest.raises(ValueError, match=r"uavs\[1\]"):
        Scenario([u2, u3])
    with pytest.raises(ValueError, match=r"uavs\[0\]"):
        Scenario([(0, 0, 0)])
    with pytest.raises(ValueError, match=r"threats\[0\]"):
        Scenario([u2], [Box((0, 0, 0), (1, 1, 1))])
    with pytest.raises(ValueError, match=r"threats\[1\]"):
        Scenario([u3], [Box((0, 0, 0), (1, 1, 1)), "wall"])
    s = Scenario([u2], [Rect((0, 0), (1, 1)), Circle((5, 5), 1, known=False)])
    assert len(s.known_threats) == 1 and len(s.popup_threats) == 1


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("make", [
    lambda: generate(7, dim=2, seed=3, n_threats=4, popup_fraction=0.5),
    lambda: generate(5, dim=3, seed=4, n_threats=3, popup_fraction=1.0),
    lambda: named("thesis-ph-cluttered"),
    lambda: Scenario([UAV((0, 0, 0), (9, 1e-17, -3.14), tau_max=0.2, speed=2.5)],
                     name='odd "name" \\ with escapes', family="dubins"),
])
def test_save_load_round_trip(tmp_path, suffix, make):
    s = make()
    p = s.save(tmp_path / f"scen{suffix}")
    back = Scenario.load(p)
    assert back == s
    assert back.to_dict() == s.to_dict()


def _write(tmp_path, data, suffix=".json"):
    p = tmp_path / f"bad{suffix}"
    if suffix == ".json":
        p.write_text(json.dumps(data))
    else:
        p.write_text(data)
    return p


@pytest.mark.parametrize("data, match", [
    ({"uavs": [{"start": [0, 0, 0], "target": [1, 1, 1]}] * 2
      + [{"start": [0, 0], "target": [1, 1, 1]}]},
     r"uavs\[2\]\.start: expected 3 numbers \(x, y, heading\)"),
    ({"uavs": [{"start": [0, 0, 0, 0, 0], "target": [1, 1, 1]}]},
     r"uavs\[0\]\.target: expected 5 numbers"),
    ({"uavs": [{"target": [1, 1, 1]}]}, r"uavs\[0\]\.start"),
    ({"uavs": [{"start": [0, 0, 0], "target": [1, 1, 1], "speed": -1}]}, r"uavs\[0\]\.speed"),
    ({"uavs": [{"start": [0, 0, 0], "target": [1, 1, 1], "speed": "fast"}]},
     r"uavs\[0\]\.speed"),
    ({"uavs": [{"start": [0, 0, 0], "target": [1, 1, 1], "wings": 2}]}, r"uavs\[0\].*wings"),
    ({"uavs": []}, "uavs"),
    ({"uavs": "none"}, "uavs"),
    ({"dim": 4, "uavs": [{"start": [0, 0, 0], "target": [1, 1, 1]}]}, "dim"),
    ({"uavs": [{"start": [0, 0, 0], "target": [1, 1, 1]}],
      "threats": [{"type": "hexagon"}]}, r"threats\[0\]\.type"),
    ({"uavs": [{"start": [0, 0, 0], "target": [1, 1, 1]}],
      "threats": [{"type": "rect", "lo": [0, 0]}]}, r"threats\[0\]\.hi"),
    ({"uavs": [{"start": [0, 0, 0], "target": [1, 1, 1]}],
      "threats": [{"type": "circle", "center": [0, 0], "radius": 1, "known": "yes"}]},
     r"threats\[0\]\.known"),
    ({"uavs": [{"start": [0, 0, 0], "target": [1, 1, 1]}],
      "threats": [{"type": "box", "lo": [0, 0, 0], "hi": [1, 1, 1]}]}, r"threats\[0\]"),
    ({"uavs": [{"start": [0, 0, 0], "target": [1, 1, 1]}], "extra": 1}, "extra"),
])
def test_malformed_files_name_the_field(tmp_path, data, match):
    with pytest.raises(ValueError, match=match):
        Scenario.load(_write(tmp_path, data))


def test_malformed_syntax_and_suffix(tmp_path):
    with pytest.raises(ValueError, match="TOML"):
        Scenario.load(_write(tmp_path, "uavs = [ {", ".toml"))
    with pytest.raises(ValueError, match="JSON"):
        p = tmp_path / "x.json"
        p.write_text("{uavs: ")
        Scenario.load(p)
    with pytest.raises(ValueError, match="path"):
        Scenario.load(tmp_path / "x.yaml")
    with pytest.raises(ValueError, match="path"):
        named("thesis-ph-2d").save(tmp_path / "x.txt")
    text = '[[uavs]]\nstart = [0.0, 0.0]\ntarget = [1.0, 1.0, 0.0]\n'
    with pytest.raises(ValueError, match=r"uavs\[0\]\.start"):
        Scenario.load(_write(tmp_path, text, ".toml"))


# --------------------------------------------------------------------------- generator


def _check_properties(s: Scenario, n: int, dim: int, rs: float, kmax: float, clear: float):
    assert s.n_uavs == n and s.dim == dim
    st = np.array([list(u.start)[:dim] for u in s.uavs])
    tg = np.array([list(u.target)[:dim] for u in s.uavs])
    if n > 1:
        assert pdist(st).min() > 2 * rs
        assert pdist(tg).min() > 2 * rs
    assert np.linalg.norm(tg - st, axis=1).min() >= 4.0 / kmax
    pts = np.vstack([st, tg])
    for t in s.threats:
        assert t.dim == dim
        assert t.distance(pts).min() >= clear - 1e-9
        lo, hi = t.aabb()
        assert lo[0] > st[:, 0].max() and hi[0] < tg[:, 0].min()  # between base and target
    for u in s.uavs:
        assert u.safety_radius == rs and u.kappa_max == kmax


@pytest.mark.parametrize("dim", [2, 3])
def test_generator_properties_many_seeds(dim):
    for seed in range(12):
        for n in (1, 2, 9, 40):
            nt = seed % 5
            s = generate(n, dim=dim, seed=seed, n_threats=nt, popup_fraction=0.5,
                         kappa_max=0.8, safety_radius=1.2, sensor_radius=12.0,
                         pairing="random" if seed % 2 else "parallel")
            _check_properties(s, n, dim, 1.2, 0.8, 3 * 1.2)
            assert len(s.threats) == nt
            assert len(s.popup_threats) == round(0.5 * nt)


@pytest.mark.parametrize("dim", [2, 3])
def test_generator_scales_to_500(dim):
    t0 = time.perf_counter()
    s = generate(500, dim=dim, seed=11, n_threats=12, popup_fraction=0.25)
    elapsed = time.perf_counter() - t0
    _check_properties(s, 500, dim, 1.5, 1.0, 4.5)
    assert elapsed < 10.0  # generous: a bound on the method, not a benchmark


def test_generator_deterministic_and_seeded():
    a = generate(30, seed=5, n_threats=3, popup_fraction=1 / 3)
    b = generate(30, seed=5, n_threats=3, popup_fraction=1 / 3)
    c = generate(30, seed=6, n_threats=3, popup_fraction=1 / 3)
    assert a == b
    assert a != c
    assert generate(4, dim=3, seed=1) == generate(4, dim=3, seed=1)


def test_generator_parallel_pairing_translates_the_base():
    s = generate(50, seed=2, safety_radius=1.0)
    st = np.array([[u.start.x, u.start.y] for u in s.uavs])
    tg = np.array([[u.target.x, u.target.y] for u in s.uavs])
    chord = tg - st
    # every chord is the same translation up to the lattice jitter, 2 (1.25 - 1) 3 / 2
    # per axis and end
    assert np.ptp(chord, axis=0).max() <= 2 * 0.375 * 3.0 * 2 + 1e-9
    assert np.all(chord[:, 0] > 0)


def test_generator_explains_impossible_requests():
    with pytest.raises(ValueError, match="tries"):
        generate(3, n_threats=200, threat_clearance=10.0, max_tries=2)


@pytest.mark.parametrize("kw, field", [
    ({"n_uavs": 0}, "n_uavs"), ({"n_uavs": 2.5}, "n_uavs"), ({"n_uavs": True}, "n_uavs"),
    ({"dim": 4}, "dim"), ({"seed": -1}, "seed"), ({"seed": "a"}, "seed"),
    ({"n_threats": -1}, "n_threats"), ({"popup_fraction": 1.5}, "popup_fraction"),
    ({"kappa_max": 0}, "kappa_max"), ({"safety_radius": -1}, "safety_radius"),
    ({"sensor_radius": 1.0}, "sensor_radius"), ({"speed": 0}, "speed"),
    ({"spacing": 2.0}, "spacing"), ({"heading_spread": 3.0}, "heading_spread"),
    ({"pairing": "zip"}, "pairing"), ({"threat_clearance": 0}, "threat_clearance"),
    ({"max_tries": 0}, "max_tries"), ({"name": 3}, "name"),
])
def test_generator_bad_arguments_named(kw, field):
    args = {"n_uavs": 3} | kw
    with pytest.raises(ValueError, match=field):
        generate(**args)


# --------------------------------------------------------------------------- named


THESIS = {  # n, dim, turning radius, safety radius, family (thesis ch. 6-7)
    "thesis-dubins-2d": (5, 2, 1.2, 2.5, "dubins"),
    "thesis-clothoid-2d": (3, 2, 4.0, None, "clothoid"),
    "thesis-ph-2d": (3, 2, 3.0, None, "ph"),
    "thesis-ph-cluttered": (2, 2, 3.0, 3.0, "ph"),
    "thesis-dubins-3d": (3, 3, 5.0, 3.0, "dubins3d"),
    "thesis-ph-3d": (2, 3, 3.0, None, "ph3d"),
}


@pytest.mark.parametrize("name", NAMES)
def test_named_scenarios(name):
    assert set(NAMES) == set(THESIS)
    s = named(name)
    n, dim, r_min, rs, fam = THESIS[name]
    assert s.name == name and s.family == fam and s.n_uavs == n and s.dim == dim
    for u in s.uavs:
        assert 1.0 / u.kappa_max == pytest.approx(r_min)
        if rs is not None:
            assert u.safety_radius == rs
    R = s.safety_radii
    st = np.array([list(u.start)[:dim] for u in s.uavs])
    tg = np.array([list(u.target)[:dim] for u in s.uavs])
    assert pdist(st).min() > 2 * R.max() and pdist(tg).min() > 2 * R.max()
    pts = np.vstack([st, tg])
    for t in s.threats:
        assert t.distance(pts).min() > 2 * R.max()
    if name == "thesis-ph-cluttered":
        assert len(s.threats) >= 1
    if name == "thesis-dubins-3d":  # the poses the thesis lists in sec. 7.1
        assert [list(u.start)[:3] for u in s.uavs] == [[0, 0, 0], [4, 7, 5], [15, 0, 5]]
        assert [list(u.target)[:3] for u in s.uavs] == [[51, 18, 51], [61, 18, 51],
                                                        [61, 45, 51]]


def test_named_unknown():
    with pytest.raises(ValueError, match="name"):
        named("thesis-rrt")


@pytest.mark.parametrize("name", NAMES)
def test_example_files_match_named(name):
    p = SCEN_DIR / f"{name}.toml"
    assert p.exists()
    assert Scenario.load(p) == named(name)
    j = SCEN_DIR / f"{name}.json"
    if j.exists():
        assert Scenario.load(j) == named(name)


def test_generated_planar_scenarios_leave_no_pair_the_turn_limits_cannot_separate():
    # The coordinator's proof for clothoids (the most restricted planar family)
    # finds no such pair in generated scenarios; draws it finds none in are left as
    # they were, and the ones it does are changed only in headings.
    from unison.planners.coordination import turn_apart_conflicts

    kw = dict(kappa_max=1.0, safety_radius=0.5, sensor_radius=6.0)
    changed = 0
    for seed in range(40):
        sc = generate(3, seed=seed, **kw)
        raw = generate(3, seed=seed, turn_apart=False, **kw)
        assert turn_apart_conflicts(sc, "clothoid") == []
        if turn_apart_conflicts(raw, "clothoid"):
            changed += 1
            for a, b in zip(sc.uavs, raw.uavs):
                assert (a.start.x, a.start.y, a.target.x, a.target.y) == \
                    (b.start.x, b.start.y, b.target.x, b.target.y)
        else:
            assert sc == raw
    assert changed >= 1
    with pytest.raises(ValueError, match="turn_apart"):
        generate(3, turn_apart=1)
