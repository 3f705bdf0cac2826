"""The coordinator under fire: impossible, degenerate and large scenarios.

Every call of ``plan`` must come back (under a hang detector) with either a Plan
that an independent check accepts (paths from start to target, flyable, of equal
arrival time, separated and clear of the known threats on a dense common time
grid, with the threats' distances computed here, not by the scenario module) or
``ok=False`` and a reason. Bad input raises ``ValueError`` naming the field.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from independent import no_hang as _no_hang
from independent import threat_distance
from unison.planners import UAV, Box, Circle, Cylinder, Rect, Scenario, plan
from unison.planners import scenarios as gen
from unison.planners.base import NoPathError
from unison.planners.coordination import PlanConfig

PI = math.pi
HANG_S = 600  # a detector of unbounded loops, not a speed goal


def no_hang(seconds: int = HANG_S):
    return _no_hang(seconds)


# ------------------------------------------------------ independent plan check

def check_plan(sc: Scenario, p, n_time: int = 4001) -> None:
    """Accept ``p`` only if it is valid by the checks above, or honestly failed."""
    assert isinstance(p.reason, str)
    if not p.ok:
        assert p.reason.strip(), "a failed plan must say why"
        for q in p.paths:
            if q is not None:
                assert math.isfinite(q.length)
                assert np.all(np.isfinite(q.pose(q.grid(201))))
        return
    assert p.reason == ""
    dim = sc.dim
    assert len(p.paths) == sc.n_uavs
    assert math.isfinite(p.arrival_time) and p.arrival_time >= 0.0, p.arrival_time
    T = p.arrival_time
    for i, (u, q) in enumerate(zip(sc.uavs, p.paths)):
        assert q is not None, i
        a, b = np.array(list(u.start)), np.array(list(u.target))
        sc_len = max(1.0, q.length, float(np.abs(a[:dim]).max()), float(np.abs(b[:dim]).max()))
        np.testing.assert_allclose(q.start[:dim], a[:dim], atol=1e-7 * sc_len)
        np.testing.assert_allclose(q.end[:dim], b[:dim], atol=1e-7 * sc_len)
        assert q.is_flyable(u.limits, tol=1e-6), (i, q.max_curvature, u.kappa_max)
        # equal arrival time: every UAV flies its own length at its own speed
        assert abs(q.length / u.speed - T) <= 1e-6 * max(T, 1.0), (i, q.length, u.speed, T)
    # separation at equal time (common departure) and threat clearance, sampled
    t = np.linspace(0.0, T, n_time)
    pos = np.stack([q.positions(np.minimum(u.speed * t, q.length))
                    for u, q in zip(sc.uavs, p.paths)])
    radii = np.array([u.safety_radius for u in sc.uavs])
    n = sc.n_uavs
    need = radii[:, None] + radii[None, :]
    np.fill_diagonal(need, 0.0)
    if 1 < n <= 60:
        for i in range(n):
            d = np.linalg.norm(pos[i + 1:] - pos[i][None], axis=2).min(axis=1)
            assert np.all(d >= need[i, i + 1:] * (1 - 1e-6)), (i, d.min())
    elif n > 60:  # all pairs at fewer instants
        for k in np.linspace(0, n_time - 1, 101).astype(int):
            d = np.linalg.norm(pos[:, None, k] - pos[None, :, k], axis=2)
            assert np.all(d >= need * (1 - 1e-6)), k
    for thr in sc.known_threats:
        for i in range(n):
            c = threat_distance(thr, pos[i]).min()
            assert c >= radii[i] * (1 - 1e-6), (i, thr, c)


def run(sc, family, **kw):
    with no_hang():
        p = plan(sc, family, **kw)
    check_plan(sc, p)
    return p


def u2(start, target, **kw):
    return UAV(start, target, **kw)


def u3(start, target, **kw):
    return UAV(start, target, **kw)


# ---------------------------------------------------------------- degenerate cases

FAM2 = ("dubins", "clothoid", "ph")
FAM3 = ("dubins3d", "airplane", "ph3d")


@pytest.mark.parametrize("family", FAM2 + FAM3)
def test_single_uav_gets_its_shortest_flyable_path(family):
    if family in FAM2:
        sc = Scenario((u2((0.0, 0.0, 0.3), (25.0, 8.0, -1.0)),))
    else:
        sc = Scenario((u3((0.0, 0.0, 0.0, 0.3, 0.0), (25.0, 8.0, 4.0, -1.0, 0.0)),))
    p = run(sc, family)
    assert p.ok, p.reason
    chord = math.dist(list(sc.uavs[0].start)[: sc.dim], list(sc.uavs[0].target)[: sc.dim])
    assert p.length >= chord


@pytest.mark.parametrize("family", FAM2)
def test_overlapping_starts_are_reported(family):
    sc = Scenario((u2((0.0, 0.0, 0.0), (30.0, 0.0, 0.0)),
                   u2((0.0, 0.5, 0.0), (30.0, 10.0, 0.0))))
    p = run(sc, family)
    assert not p.ok and "starts" in p.reason and "0 and 1" in p.reason


@pytest.mark.parametrize("family", FAM2)
def test_overlapping_targets_are_reported(family):
    sc = Scenario((u2((0.0, 0.0, 0.0), (30.0, 0.0, 0.0)),
                   u2((0.0, 10.0, 0.0), (30.0, 1.0, 0.0))))
    p = run(sc, family)
    assert not p.ok and "targets" in p.reason


def test_identical_uavs_are_reported():
    u = u2((0.0, 0.0, 0.0), (30.0, 0.0, 0.0))
    p = run(Scenario((u, u)), "dubins")
    assert not p.ok and "starts" in p.reason


@pytest.mark.parametrize("family", FAM2)
@pytest.mark.parametrize("where", ["target", "start"])
def test_endpoint_inside_a_threat_is_reported(family, where):
    sc = Scenario((u2((0.0, 0.0, 0.0), (30.0, 0.0, 0.0)),
                   u2((0.0, 10.0, 0.0), (30.0, 10.0, 0.0))),
                  (Circle((30.0, 0.0) if where == "target" else (0.0, 0.0), 3.0),))
    p = run(sc, family)
    assert not p.ok and where in p.reason and "threat 0" in p.reason


def test_endpoint_inside_a_3d_threat_is_reported():
    sc = Scenario((u3((0.0, 0.0, 0.0, 0.0, 0.0), (30.0, 0.0, 0.0, 0.0, 0.0)),),
                  (Box((25.0, -5.0, -5.0), (35.0, 5.0, 5.0)),))
    p = run(sc, "dubins3d")
    assert not p.ok and "target" in p.reason


def test_a_wall_across_every_route_fails_honestly():
    """A wall 2000 long across both chords: the thesis's replanning (one waypoint
    beside the threat) fails honestly; the route pass goes around the wall's end,
    a plan the independent verifier accepts."""
    from verify import verify_plan

    sc = Scenario((u2((0.0, 0.0, 0.0), (40.0, 0.0, 0.0)),
                   u2((0.0, 10.0, 0.0), (40.0, 10.0, 0.0))),
                  (Rect((15.0, -1e3), (25.0, 1e3)),))
    p = plan(sc, "dubins", config=PlanConfig(clutter=False))
    assert not p.ok and "threat" in p.reason
    p = run(sc, "dubins")
    assert p.ok and min(p.lengths) > 2000.0
    v = verify_plan(p, sc)
    assert v.ok, v.failures


@pytest.mark.parametrize("family", FAM2)
def test_reference_length_far_beyond_a_short_uav(family):
    """One UAV 1000 away, the other 3 away: the short one must lengthen ~300 times
    (radius at its bound is not enough: a waypoint is needed) or fail honestly."""
    sc = Scenario((u2((0.0, 0.0, 0.0), (1000.0, 0.0, 0.0)),
                   u2((0.0, 10.0, 0.0), (3.0, 10.0, 0.0))))
    p = run(sc, family)
    if p.ok:
        assert p.length >= 1000.0 - 1e-6


def test_unequal_speeds_give_equal_times():
    sc = Scenario((u2((0.0, 0.0, 0.0), (50.0, 0.0, 0.0), speed=1.0),
                   u2((0.0, 10.0, 0.0), (50.0, 10.0, 0.0), speed=2.0)))
    p = run(sc, "dubins")
    assert p.ok, p.reason
    np.testing.assert_allclose(p.arrival_times, p.arrival_time, rtol=1e-9)


def test_goal_at_the_start_position_dubins():
    """A loop back to the start position: the CSC family has it (a full turn)."""
    sc = Scenario((u2((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                   u2((0.0, 10.0, 0.0), (20.0, 10.0, 0.0))))
    run(sc, "dubins")


@pytest.mark.parametrize("family", ["ph", "ph3d"])
def test_goal_at_the_start_position_ph(family):
    """PH paths need a chord; the coordinator's fallback is a waypoint. Either way
    it must return, and what it returns must be valid or say why not."""
    if family == "ph":
        sc = Scenario((u2((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
                       u2((0.0, 10.0, 0.0), (20.0, 10.0, 0.0))))
    else:
        sc = Scenario((u3((0.0, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0, 0.0)),
                       u3((0.0, 10.0, 0.0, 0.0, 0.0), (20.0, 10.0, 0.0, 0.0, 0.0))))
    run(sc, family)


def test_failed_plan_figures_are_finite(monkeypatch):
    # UAV 0 has no PH path (its target is at its start, turned: no single quintic
    # reaches it, nor one through a waypoint, and the chains of quintics that
    # would are switched off): the plan fails, says why, reports UAV 1's path, and
    # no figure is NaN (a missing length is None).
    from unison.planners import chains

    def no_chain(*args):
        raise NoPathError("chains switched off")

    monkeypatch.setattr(chains, "chain", no_chain)
    sc = Scenario((u2((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
                   u2((0.0, 10.0, 0.0), (20.0, 10.0, 0.0))))
    p = run(sc, "ph")
    assert not p.ok and "UAVs [0]" in p.reason
    assert p.paths[0] is None and p.lengths[0] is None and p.arrival_times[0] is None
    assert p.paths[1] is not None and p.lengths[1] == pytest.approx(p.paths[1].length)
    assert math.isfinite(p.arrival_time) and math.isfinite(p.length)
    assert p.arrival_time == pytest.approx(p.paths[1].length / sc.uavs[1].speed)


def test_tiny_and_huge_scales():
    for s in (1e-3, 1e3):
        sc = Scenario((u2((0.0, 0.0, 0.0), (40.0 * s, 0.0, 0.0), kappa_max=1.0 / s,
                          safety_radius=1.5 * s, sensor_radius=20.0 * s),
                       u2((0.0, 10.0 * s, 0.0), (40.0 * s, 12.0 * s, 0.5), kappa_max=1.0 / s,
                          safety_radius=1.5 * s, sensor_radius=20.0 * s)))
        p = run(sc, "dubins")
        assert p.ok, (s, p.reason)


def test_iteration_limit_is_honoured():
    sc = gen.generate(6, seed=4, n_threats=3, kappa_max=1.0, safety_radius=1.5)
    p = run(sc, "dubins", max_iterations=1)
    assert p.report["iterations"] <= 1 + PlanConfig().max_growths + 1
    if not p.ok:
        assert p.reason


# ------------------------------------------------------------------ bad input

@pytest.mark.parametrize("field, value", [
    ("safety_radius", 0.0), ("safety_radius", -1.0), ("safety_radius", math.nan),
    ("kappa_max", 0.0), ("kappa_max", -2.0), ("kappa_max", math.inf),
    ("speed", 0.0), ("speed", -1.0), ("sensor_radius", 1.0), ("sensor_radius", -5.0),
    ("max_climb", PI / 2), ("tau_max", 0.0), ("sigma_max", -1.0)])
def test_uav_rejects_bad_figures(field, value):
    with pytest.raises(ValueError, match=field):
        UAV((0.0, 0.0, 0.0), (10.0, 0.0, 0.0), **{field: value})


@pytest.mark.parametrize("start, target, what", [
    ((0.0, 0.0), (1.0, 0.0, 0.0), "start"), ((0.0, 0.0, math.nan), (1.0, 0.0, 0.0), "start"),
    ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0, 0.0), "target"),
    ((0.0, 0.0, 0.0, 0.0, 2.0), (1.0, 0.0, 0.0, 0.0, 0.0), "start"),
    ("start", (1.0, 0.0, 0.0), "start")])
def test_uav_rejects_bad_poses(start, target, what):
    with pytest.raises(ValueError, match=what):
        UAV(start, target)


def test_scenario_rejects_bad_structure():
    good = u2((0.0, 0.0, 0.0), (10.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="uavs"):
        Scenario(())
    with pytest.raises(ValueError, match=r"uavs\[1\]"):
        Scenario((good, "uav"))
    with pytest.raises(ValueError, match="dim"):
        Scenario((good, u3((0.0, 0.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0, 0.0))))
    with pytest.raises(ValueError, match=r"threats\[0\]"):
        Scenario((good,), (Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)),))
    with pytest.raises(ValueError, match="radius"):
        Circle((0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="hi|lo"):
        Rect((1.0, 1.0), (0.0, 2.0))


def test_plan_rejects_bad_arguments():
    sc = Scenario((u2((0.0, 0.0, 0.0), (10.0, 0.0, 0.0)),))
    with pytest.raises(ValueError, match="family"):
        plan(sc, "bezier")
    with pytest.raises(ValueError, match="3D|2D"):
        plan(sc, "dubins3d")
    with pytest.raises(ValueError, match="scenario"):
        plan("scenario", "dubins")
    with pytest.raises(ValueError, match="config"):
        plan(sc, "dubins", config={"max_iterations": 3})
    for bad in (0, -1, 2.5):
        with pytest.raises(ValueError, match="max_iterations"):
            plan(sc, "dubins", max_iterations=bad)
    for bad in (0.0, -1e-9, 0.5):
        with pytest.raises(ValueError, match="rtol"):
            plan(sc, "dubins", rtol=bad)


# ------------------------------------------------------------------ random scenarios

@st.composite
def adversarial(draw, dim: int = 2):
    """Starts and targets in a small box (so they may overlap, coincide, sit inside
    threats), random headings, a few threats of random size anywhere."""
    n = draw(st.integers(1, 4))
    box = draw(st.sampled_from([5.0, 20.0, 60.0]))
    c = st.floats(-box, box)
    h = st.floats(-PI, PI)
    uavs = []
    for _ in range(n):
        if dim == 2:
            uavs.append(u2((draw(c), draw(c), draw(h)), (draw(c), draw(c), draw(h))))
        else:
            z = st.floats(-box / 4, box / 4)
            uavs.append(u3((draw(c), draw(c), draw(z), draw(h), 0.0),
                           (draw(c), draw(c), draw(z), draw(h), 0.0)))
    threats = []
    for _ in range(draw(st.integers(0, 2))):
        r = draw(st.floats(0.5, box / 3))
        if dim == 2:
            threats.append(Circle((draw(c), draw(c)), r))
        else:
            threats.append(Cylinder((draw(c), draw(c)), r, -box, box))
    return Scenario(tuple(uavs), tuple(threats))


_FAST = settings(max_examples=8, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow])


@_FAST
@given(sc=adversarial(2))
def test_random_adversarial_scenarios_dubins(sc):
    run(sc, "dubins", max_iterations=8)


@pytest.mark.slow
@pytest.mark.parametrize("family", FAM2)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sc=adversarial(2))
def test_random_adversarial_scenarios_2d_long(family, sc):
    run(sc, family, max_iterations=8)


@pytest.mark.slow
@pytest.mark.parametrize("family", FAM3)
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(sc=adversarial(3))
def test_random_adversarial_scenarios_3d_long(family, sc):
    run(sc, family, max_iterations=6)


@pytest.mark.parametrize("family", FAM2)
@pytest.mark.parametrize("seed", [0, 1])
def test_generated_scenarios(family, seed):
    sc = gen.generate(3, seed=seed, n_threats=2)
    run(sc, family)


# ------------------------------------------------------------------ large N

@pytest.mark.slow
def test_five_hundred_uavs_in_lanes():
    lanes = Scenario(tuple(u2((0.0, 10.0 * i, 0.0), (100.0 + (i % 7), 10.0 * i, 0.0))
                           for i in range(500)))
    p = run(lanes, "dubins")
    assert p.ok, p.reason
    assert len(p.paths) == 500


@pytest.mark.slow
def test_five_hundred_generated_uavs_bounded():
    sc = gen.generate(500, seed=3)
    p = run(sc, "dubins", max_iterations=1)
    assert p.ok or p.reason


# ------------------------------------------------------------------ files

def _two_uav_scenario():
    return Scenario((u2((0.0, 0.0, 0.0), (30.0, 5.0, 0.5)),
                     u2((0.0, 10.0, 0.0), (30.0, 15.0, 0.0))),
                    (Circle((15.0, 30.0), 2.0, known=False),), name="files")


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_scenario_save_is_atomic(tmp_path, monkeypatch, suffix):
    """An interrupted save (the rename never happens) keeps the previous file whole
    and leaves no temporary behind."""
    import os

    sc = _two_uav_scenario()
    target = tmp_path / f"s{suffix}"
    sc.save(target)
    before = target.read_bytes()
    other = Scenario((u2((1.0, 2.0, 3.0), (40.0, 0.0, 0.0)),))

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        other.save(target)
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]
    assert Scenario.load(target) == sc


@pytest.mark.parametrize("suffix", [".json", ".toml"])
def test_damaged_scenario_files_give_clear_errors(tmp_path, suffix):
    sc = _two_uav_scenario()
    good = sc.save(tmp_path / f"good{suffix}")
    text = good.read_text()
    cases = {
        "truncated": text[: len(text) // 2],
        "empty": "",
        "garbage": "\x00\x01 not a scenario \x7f",
    }
    for what, body in cases.items():
        p = tmp_path / f"{what}{suffix}"
        p.write_text(body)
        with pytest.raises(ValueError) as e:
            Scenario.load(p)
        assert str(e.value), what
    binary = tmp_path / f"binary{suffix}"
    binary.write_bytes(bytes(range(128, 256)) * 4)
    with pytest.raises(ValueError, match="not a text scenario file"):
        Scenario.load(binary)
    with pytest.raises(FileNotFoundError):
        Scenario.load(tmp_path / f"missing{suffix}")


def test_scenario_of_another_schema_gives_clear_errors(tmp_path):
    import json

    d = _two_uav_scenario().to_dict()
    cases = [({**d, "version": 2}, "unknown field"),
             ({**d, "uavs": []}, "uavs"),
             ({**d, "dim": 4}, "dim"),
             ({**d, "uavs": [{**d["uavs"][0], "start": [0.0, 0.0]}]}, r"uavs\[0\]\.start"),
             ({**d, "uavs": [{**d["uavs"][0], "wingspan": 3.0}]}, r"uavs\[0\]"),
             ({**d, "threats": [{"type": "hexagon"}]}, r"threats\[0\]"),
             ([1, 2, 3], "scenario")]
    for k, (bad, match) in enumerate(cases):
        p = tmp_path / f"bad{k}.json"
        p.write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=match):
            Scenario.load(p)
    with pytest.raises(ValueError, match=".toml or .json"):
        Scenario.load(tmp_path / "bad0.yaml")
    with pytest.raises(ValueError, match=".toml or .json"):
        _two_uav_scenario().save(tmp_path / "s.yaml")


def test_results_and_models_are_written_atomically(tmp_path, monkeypatch):
    """scripts.files: an interrupted write keeps the old file and no temporary."""
    import os

    from unison.scripts import files

    p = tmp_path / "out" / "results.json"
    files.atomic_write_json(p, {"a": 1})
    before = p.read_bytes()

    class Boom(Exception):
        pass

    def interrupted(src, dst):
        raise Boom

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(Boom):
        files.atomic_write_json(p, {"a": 2})

    class Model:
        def save(self, path):
            with open(path, "wb") as f:
                f.write(b"half a model")
            raise Boom

    m = tmp_path / "out" / "model.zip"
    with pytest.raises(Boom):
        files.atomic_save_model(Model(), m)
    monkeypatch.undo()
    assert p.read_bytes() == before
    assert not m.exists()
    assert sorted(x.name for x in p.parent.iterdir()) == ["results.json"]
