"""The Path interface across every family: ``sample`` against ``pose`` and
``curvature``, and paths through a waypoint against their two legs evaluated apart."""

import numpy as np
import pytest
from unison.planners.base import Limits, NoPathError, geomspace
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
            # exact on any machine: pose and curvature are sample's columns, or the
            # same compiled kernels or part evaluations on the same arc lengths
            # (each family's _pose and _curvature take its _sample's route)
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


def test_split_sorted_matches_searchsorted_and_clip():
    """The compiled leaf split against NumPy's formulation of the same rule: a query
    on a boundary belongs to the next leaf, locals clipped to [0, leaf length]."""
    from unison.planners.kernels import split_sorted

    rng = np.random.default_rng(3)
    for trial in range(400):
        n_leaf = int(rng.integers(1, 6))
        lengths = rng.uniform(0.0, 5.0, n_leaf)
        lengths[rng.random(n_leaf) < 0.2] = 0.0  # empty leaves too
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        n = int(rng.integers(0, 30))
        s = np.sort(rng.uniform(-1.0, cum[-1] + 1.0, n))
        if n and trial % 4 == 0:  # queries exactly on the boundaries
            s[: min(n, n_leaf + 1)] = cum[: min(n, n_leaf + 1)]
            s = np.sort(s)
        bounds, local = split_sorted(s, cum, lengths)
        cuts = np.concatenate([[0], np.searchsorted(s, cum[1:-1], side="left"), [n]])
        assert bounds.tolist() == cuts.tolist()
        for i in range(n_leaf):
            lo, hi = cuts[i], cuts[i + 1]
            ref = np.minimum(np.maximum(s[lo:hi] - cum[i], 0.0), lengths[i])
            # exact: one subtraction and two clips, the same correctly rounded
            # operations in both
            assert np.array_equal(local[lo:hi], ref)
        if n > 1:
            shuffled = rng.permutation(s)
            if not np.all(shuffled[1:] >= shuffled[:-1]):
                assert split_sorted(shuffled, cum, lengths)[0][0] == -1
    assert split_sorted(np.array([1.0, np.nan]), np.array([0.0, 2.0]), np.array([2.0]))[0][0] == -1


@pytest.mark.parametrize("name", FAMILIES_2D + FAMILIES_3D)
def test_piecewise_sample_sorted_and_shuffled_agree(name):
    """A path through a waypoint sampled on sorted queries (the slice split) and on
    the same queries shuffled (the mask split) gives the same rows."""
    rng = np.random.default_rng(11)
    for p in _paths(name):
        if len(getattr(p, "_leaves", ())) < 2:
            continue
        s = np.sort(rng.uniform(0.0, p.length, 40))
        order = rng.permutation(40)
        pose, kappa = p.sample(s)
        pose2, kappa2 = p.sample(s[order])
        # exact: the same code; each query is evaluated by itself (compiled scalar
        # loops, elementwise operations), so its position among the others does
        # not change its rounding
        assert np.array_equal(pose[order], pose2)
        assert np.array_equal(kappa[order], kappa2)


def test_geomspace_is_numpys():
    # the shortcut the radius scans use gives numpy's floats, bit for bit, and
    # numpy's answer (or error) where it does not apply: exact on any machine, as
    # both run the same numpy calls (log10 of 0-d arrays, arange * step + start,
    # power(10, y) on arrays of the same length) of the one numpy installed
    rng = np.random.default_rng(5)
    for _ in range(3000):
        a = float(np.exp(rng.uniform(-6, 6)))
        b = a * float(np.exp(rng.uniform(-9, 9))) if rng.random() < 0.9 else a
        n = int(rng.choice([2, 3, 20, 65, 129]))
        assert np.array_equal(geomspace(a, b, n), np.geomspace(a, b, n))
    assert np.array_equal(geomspace(np.float64(1.5), 1.5 + 1e-15, 65),
                          np.geomspace(1.5, 1.5 + 1e-15, 65))
    assert np.array_equal(geomspace(2.0, 8.0, 1), np.geomspace(2.0, 8.0, 1))
    assert np.array_equal(geomspace(-2.0, -8.0, 5), np.geomspace(-2.0, -8.0, 5))
    with pytest.raises(ValueError):
        geomspace(0.0, 1.0, 5)
