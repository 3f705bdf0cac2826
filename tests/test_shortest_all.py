"""A shortest flyable path for every pose pair, in every family (issue 17).

Random pose pairs, a third of them closer than a turn radius and a fifth with
opposite headings: every 2D family's ``shortest`` returns a path, every 3D one's
at most 1 % refused, each starting and ending at its poses within the bounds.
The checks are independent of the code under test: closure against the given
poses, curvature sampled on a grid as well as the family's exact maximum, the
length against a polyline through 4001 sampled positions and against a lower
bound no flyable path undercuts (the Dubins shortest length at the same bound
in 2D, the straight chord in 3D).

Coincident poses (the same position and heading) are left out: the PH families
refuse them (no quintic has a zero chord), and a path of length 0 is no test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from unison.envs.actions import ActionCodec
from unison.planners import dubins
from unison.planners.base import Limits, NoPathError
from unison.planners.chains import ChainPath, guide_poses
from unison.planners.families import get_family

R_MIN = 4.0
LIM_2D = Limits(kappa_max=1.0 / R_MIN)
# Closure: closed forms and Bezier evaluations round to ~1e-13 over lengths of a
# few tens; 1e-9 relative leaves room without hiding a wrong end.
CLOSE = 1e-9
# Bounds hold to rounding: the families refuse rather than exceed them.
BOUND = 1e-9


def pairs_2d(n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        a = (float(rng.uniform(-30, 30)), float(rng.uniform(-30, 30)),
             float(rng.uniform(-math.pi, math.pi)))
        d = rng.uniform(0.0, R_MIN) if i % 3 == 0 else rng.uniform(0.0, 8.0 * R_MIN)
        t = rng.uniform(0.0, 2.0 * math.pi)
        h = a[2] + math.pi if i % 5 == 0 else rng.uniform(-math.pi, math.pi)
        if i % 17 == 0:
            d = 0.0   # the same position, another heading
        out.append((a, (a[0] + d * math.cos(t), a[1] + d * math.sin(t), float(h))))
    return out


def pairs_3d(n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        a = (*(float(v) for v in rng.uniform(-30, 30, 3)),
             float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(-0.5, 0.5)))
        d = rng.uniform(0.0, R_MIN) if i % 3 == 0 else rng.uniform(0.0, 11.0 * R_MIN)
        u = rng.normal(size=3)
        u *= d / np.linalg.norm(u)
        h = a[3] + math.pi if i % 5 == 0 else rng.uniform(-math.pi, math.pi)
        out.append((a, (a[0] + u[0], a[1] + u[1], a[2] + u[2], float(h),
                        float(rng.uniform(-0.5, 0.5)))))
    return out


def tangent(pose):
    """Unit tangent of a pose row (2D: heading; 3D: heading and climb)."""
    if len(pose) == 3:
        return np.array([math.cos(pose[2]), math.sin(pose[2])])
    c = math.cos(pose[4])
    return np.array([c * math.cos(pose[3]), c * math.sin(pose[3]), math.sin(pose[4])])


def assert_closes(p, a, b, climb=True):
    """``p`` starts at ``a`` and ends at ``b``: positions, and tangents (without
    ``climb``: headings only, for the airplane, which flies between the positions
    and headings at its own flight-path angle)."""
    dim = len(a) - 1 if len(a) == 3 else 3
    if not climb:
        got = np.array(p.start), np.array(p.end)
        got[0][4] = got[1][4] = 0.0
        a, b = (*a[:4], 0.0), (*b[:4], 0.0)
        assert np.abs(got[0][:3] - np.array(a[:3])).max() <= CLOSE * (1.0 + p.length)
        assert np.abs(got[1][:3] - np.array(b[:3])).max() <= CLOSE * (1.0 + p.length)
        for g, w in zip(got, (a, b)):
            assert abs(math.remainder(g[3] - w[3], 2.0 * math.pi)) <= CLOSE
        return
    scale = 1.0 + p.length
    for got, want in ((p.start, a), (p.end, b)):
        assert np.abs(got[:dim] - np.array(want[:dim])).max() <= CLOSE * scale
        # angle between the tangents, by atan2 (arccos has a false floor near 1e-8)
        u, v = tangent(got), tangent(want)
        cross = abs(u[0] * v[1] - u[1] * v[0]) if dim == 2 else np.linalg.norm(np.cross(u, v))
        assert math.atan2(cross, float(u @ v)) <= CLOSE


def assert_length_is_its_polyline(p):
    # A polyline through 4001 points of a curve of curvature <= k undercuts its
    # length by at most L h^2 k^2 / 24 (h = L / 4000): ~1e-9 L here; 1e-6 L allows
    # for the joints of piecewise paths.
    xy = p.positions(p.grid(4001))
    poly = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
    assert poly <= p.length * (1 + 1e-12) + 1e-12
    assert p.length - poly <= 1e-6 * p.length


def assert_flyable(p, lim):
    assert p.max_curvature <= lim.kappa_max * (1 + BOUND)
    s = p.grid(2001)
    assert np.abs(p.curvature(s)).max() <= lim.kappa_max * (1 + BOUND)
    if p.dim == 3 and lim.tau_max is not None:
        assert np.abs(p.torsion(s)).max() <= lim.tau_max * (1 + BOUND)
    if p.dim == 3 and lim.climb_max is not None:
        assert np.abs(p.pose(s)[:, 4]).max() <= lim.climb_max + BOUND


@pytest.mark.parametrize("name", ["dubins", "clothoid", "ph"])
def test_2d_shortest_never_refuses(name):
    fam = get_family(name)
    chains = 0
    for a, b in pairs_2d(240, seed=17):
        p = fam.shortest(a, b, LIM_2D)   # raises: the test fails
        assert_closes(p, a, b)
        assert_flyable(p, LIM_2D)
        assert_length_is_its_polyline(p)
        # Dubins (all six words) is the shortest path of bounded curvature
        assert p.length >= dubins.shortest(a, b, R_MIN).length * (1 - 1e-9)
        if name == "clothoid":
            assert max(abs(q.sigma) for q in p.parts) <= LIM_2D.sigma_max * (1 + 1e-12)
        chains += isinstance(p, ChainPath)
    if name == "ph":   # the near pairs need chains: the test reaches them
        assert chains >= 60


@pytest.mark.parametrize("name,lim", [
    ("ph3d", Limits(kappa_max=1.0 / R_MIN)),
    ("ph3d", Limits(kappa_max=1.0 / R_MIN, tau_max=1.0 / R_MIN)),
    ("dubins3d", Limits(kappa_max=1.0 / R_MIN)),
    ("airplane", Limits(kappa_max=1.0 / R_MIN, climb_max=0.5)),
])
def test_3d_shortest_refuses_at_most_one_percent(name, lim):
    fam = get_family(name)
    pairs = pairs_3d(200, seed=23)
    refused = 0
    for a, b in pairs:
        try:
            p = fam.shortest(a, b, lim)
        except NoPathError:
            refused += 1
            continue
        assert_closes(p, a, b, climb=name != "airplane")
        assert_flyable(p, lim)
        assert_length_is_its_polyline(p)
        assert p.length >= math.dist(a[:3], b[:3]) * (1 - 1e-12)
    assert refused <= 0.01 * len(pairs)


@pytest.mark.parametrize("name,pair", [
    ("ph", ((0.0, 0.0, 0.0), (1.0, 0.5, math.pi))),
    ("ph3d", ((0.0, 0.0, 0.0, 0.0, 0.0), (1.0, 0.5, 0.3, math.pi, 0.1))),
])
def test_chain_rebuilds_lengthens_and_is_no_action(name, pair):
    fam = get_family(name)
    a, b = pair
    p = fam.shortest(a, b, LIM_2D)
    assert isinstance(p, ChainPath) and len(p.parts) >= 2
    # the legs join at the guide's poses, in order
    poses = guide_poses(a, b, p.params["guide_radius"], fam.dim)
    for leg, u, v in zip(p.parts, poses[:-1], poses[1:], strict=True):
        assert_closes(leg, u, v)
    q = fam.build(a, b, p.params, LIM_2D)
    s = p.grid(501)
    assert q.length == p.length and np.array_equal(q.pose(s), p.pose(s))
    for factor in (1.005, 1.2, 2.0):
        longer = fam.lengthen(a, b, factor * p.length, LIM_2D)
        assert abs(longer.length - factor * p.length) <= 1e-9 * factor * p.length
        assert_closes(longer, a, b)
        assert_flyable(longer, LIM_2D)
        assert fam.build(a, b, longer.params, LIM_2D).length == longer.length
    codec = ActionCodec(fam, LIM_2D, fam.dim)
    with pytest.raises(ValueError, match="chain"):
        codec.encode(p.params, a, b)
    # through a waypoint beside the start, the first leg a chain
    wp = b
    far = (40.0, 10.0, 0.0) if fam.dim == 2 else (40.0, 10.0, 2.0, 0.0, 0.0)
    params = dict(fam.shortest(wp, far, LIM_2D).params)
    via = fam.build_via(a, wp, far, params, LIM_2D, True)
    assert isinstance(via.parts[0], ChainPath)
    assert_closes(via, a, far)
    assert_flyable(via, LIM_2D)


@pytest.mark.parametrize("name", ["ph", "ph3d"])
def test_bad_chain_params_name_the_argument(name):
    fam = get_family(name)
    a = (0.0, 0.0, 0.0) if fam.dim == 2 else (0.0, 0.0, 0.0, 0.0, 0.0)
    b = (1.0, 0.5, math.pi) if fam.dim == 2 else (1.0, 0.5, 0.3, math.pi, 0.1)
    good = fam.shortest(a, b, LIM_2D).params
    with pytest.raises(ValueError, match="guide_radius"):
        fam.build(a, b, {**good, "guide_radius": -1.0}, LIM_2D)
    with pytest.raises(ValueError, match="legs"):
        fam.build(a, b, {**good, "legs": good["legs"][:-1]}, LIM_2D)
