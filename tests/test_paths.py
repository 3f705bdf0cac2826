"""The Path interface across every family: ``sample`` against ``pose`` and
``curvature``, and paths through a waypoint against their two legs evaluated apart."""

import numpy as np
import pytest
from unison.planners.base import Limits, NoPathError
from unison.planners.families import FAMILIES_2D, FAMILIES_3D, get_family
from unison.planners.waypoints import via, waypoint_pose

LIM = Limits(kappa_max=0.1)


def _pairs(dim, rng, n=3):
    out = []
    for _ in range(n):
        if dim == 2:
            a = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi))
            b = (rng.uniform(60, 90), rng.uniform(-40, 40), rng.uniform(-np.pi, np.pi))
        else:
            a = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(0, 5),
                 rng.uniform(-np.pi, np.pi), 0.0)
            b = (rng.uniform(60, 90), rng.uniform(-40, 40), rng.uniform(0, 10),
                 rng.uniform(-np.pi, np.pi), 0.0)
        out.append((a, b))
    return out


def _paths(name):
    fam = get_family(name)
    rng = np.random.default_rng(7)
    for a, b in _pairs(fam.dim, rng):
        p = fam.shortest(a, b, LIM)
        yield p
        wp = waypoint_pose(a, b, 25.0, fam.dim)
        try:
            yield via(fam, a, wp, b, dict(p.params), LIM)
        except NoPathError:  # some families have no flyable leg for some draws
            continue


@pytest.mark.parametrize("name", FAMILIES_2D + FAMILIES_3D)
def test_sample_is_pose_and_curvature(name):
    rng = np.random.default_rng(1)
    for p in _paths(name):
        s_sorted = np.linspace(-1.0, p.length + 1.0, 157)
        s_random = rng.uniform(-1.0, p.length + 1.0, 60)
        for s in (s_sorted, s_random):
            pose, kappa = p.sample(s)
            # the same arithmetic, so the same bits
            assert np.array_equal(pose, p.pose(s))
            assert np.array_equal(kappa, p.curvature(s))
        one_pose, one_kappa = p.sample(p.length / 3)
        assert one_pose.shape == (1, 3 if p.dim == 2 else 5) and one_kappa.shape == (1,)


@pytest.mark.parametrize("name", FAMILIES_2D + FAMILIES_3D)
def test_waypoint_path_is_its_two_legs(name):
    # A path through a waypoint is evaluated through its legs' own parts; the
    # result must be the legs evaluated one by one at the local arc lengths.
    checked = 0
    for p in _paths(name):
        if "waypoint" not in p.params:
            continue
        checked += 1
        leg1, leg2 = p.parts
        l1 = leg1.length
        s = np.linspace(0.0, p.length, 301)
        first = s <= l1
        want = np.empty((s.size, 3 if p.dim == 2 else 5))
        want[first] = leg1.pose(s[first])
        want[~first] = leg2.pose(s[~first] - l1)
        got = p.pose(s)
        assert np.allclose(got, want, rtol=0, atol=1e-9 * max(p.length, 1.0))
        assert np.allclose(p.curvature(s[~first]), leg2.curvature(s[~first] - l1),
                           rtol=0, atol=1e-12)
        assert p.length == pytest.approx(l1 + leg2.length, rel=1e-15)
    assert checked >= 1
