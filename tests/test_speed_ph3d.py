"""The spatial PH family's compiled shortcuts give what the plain computations do.

The env's replans through a waypoint build a leg, test it for flyability and,
when it passes, search the shortest flyable leg to the waypoint and sample the
two-leg path. planners/ph3d.py does these in compiled loops; these tests hold
each to the module's general (array, Python) forms on random Hermite data.
"""

import math

import numpy as np
import pytest
from unison.planners import ph3d
from unison.planners.ph3d import hermite


def _pose(rng, box=30.0):
    return (*rng.uniform(-box, box, 3), rng.uniform(-math.pi, math.pi),
            rng.uniform(-1.2, 1.2))


def _random_paths(rng, n):
    out = []
    while len(out) < n:
        m0, m5 = np.exp(rng.uniform(math.log(0.2), math.log(5.0), 2))
        phi = ph3d._PHI_SET[rng.integers(len(ph3d._PHI_SET))]
        try:
            out.append(hermite(_pose(rng), _pose(rng), m0, m5, phi))
        except ph3d.NoPathError:
            pass
    return out


def test_curvature_sample_loop_is_the_general_evaluation():
    # the vectorized curvature loop of the exact check is _quantity_nb (q = 0) bit
    # for bit, and the array form (_shape_rows) to rounding
    rng = np.random.default_rng(5)
    t = np.concatenate([ph3d._GRID_T, rng.random(50)])
    for p in _random_paths(rng, 200):
        v = np.empty(t.size)
        ph3d._kappa_rows_nb(p._M, t, v)
        D = np.empty(12)
        ref = np.array([ph3d._quantity_nb(p._M, p._S, 0, x, D) for x in t])
        assert np.array_equal(v, ref)
        k = p._shape_t(t, tau=False)[0]
        assert np.allclose(v, k, rtol=1e-9, atol=0.0)


def test_curvature_maximum_dominates_dense_samples():
    # the refined maximum is a value actually reached and no dense sample beats it
    # by more than the refinement's fourth-order shortfall
    rng = np.random.default_rng(6)
    t = np.linspace(0.0, 1.0, 20001)
    for p in _random_paths(rng, 100):
        dense = p._shape_t(t, tau=False)[0]
        m = p.max_curvature
        assert m <= np.max(dense) * (1 + 1e-6) or m <= np.max(dense) + 1e-12
        assert np.max(dense) <= m * (1 + 1e-7)


@pytest.mark.parametrize("q", [1, 2])
def test_other_quantities_keep_the_general_loop(q):
    rng = np.random.default_rng(7)
    for p in _random_paths(rng, 50):
        D = np.empty(12)
        vals = [ph3d._quantity_nb(p._M, p._S, q, x, D) for x in ph3d._GRID_T]
        assert ph3d._refined_max_nb(p._M, p._S, ph3d._GRID_T, q) >= max(vals)


def test_compiled_construction_is_the_python_one():
    # hermite and the search build paths in compiled code (_hermite_path_nb); the
    # Python construction (_hermite_s, _to_world) agrees to rounding (math.hypot
    # and the C library's differ in the last bit), the checks exactly
    rng = np.random.default_rng(8)
    n = 0
    while n < 400:
        a, b = _pose(rng), _pose(rng)
        prob = ph3d._Problem(a, b)
        m0, m5 = np.exp(rng.uniform(math.log(1e-3), math.log(1e3), 2))
        ph = ph3d._PHI_SET[rng.integers(len(ph3d._PHI_SET))]
        try:
            ref = prob.reference_path(m0, m5, ph)
        except ph3d.NoPathError:
            with pytest.raises(ph3d.NoPathError):
                prob.path(m0, m5, ph)
            continue
        for kmax in (False, True):
            p = prob.path(m0, m5, ph, kmax)
            assert p.params == ref.params
            assert np.allclose(p.A, ref.A, rtol=0.0, atol=1e-13 * np.max(np.abs(ref.A)))
            assert p.length == pytest.approx(ref.length, rel=1e-13)
            assert p.max_curvature == pytest.approx(ref.max_curvature, rel=1e-9)
            assert np.array_equal(p.control_points, hermite(a, b, m0, m5, ph).control_points)
        # the maximum computed along with the path is the path's own
        assert prob.path(m0, m5, ph, True).max_curvature == p._refined_max(0)
        n += 1


def _search_cases(rng, n):
    for _ in range(n):
        a, b = _pose(rng), _pose(rng)
        kappa = float(np.exp(rng.uniform(math.log(0.05), math.log(2.0))))
        lo = float(rng.choice([ph3d.M_MIN, 0.5, 1.0]))
        hi = float(rng.choice([lo, 2.0, 4.0, 6.0]))
        yield ph3d._Problem(a, b), kappa, max(lo, 0.25), max(hi, lo), int(rng.choice([8, 16]))


def test_compiled_search_is_the_python_search():
    # the same candidates visited in the same order: the same scalings, bits and
    # verdicts as _search, on every word, also on one-point ranges
    rng = np.random.default_rng(9)
    found = none = 0
    for prob, kappa, lo, hi, n in _search_cases(rng, 150):
        lim = ph3d.Limits(kappa_max=kappa)
        for ph in ph3d._PHI_SET:
            p = ph3d._search_kappa(prob, ph, lim, lo, hi, n)
            q = ph3d._search(prob, ph, lim, lo, hi, n)
            assert (p is None) == (q is None)
            if p is None:
                none += 1
                continue
            found += 1
            assert p.params == q.params
            assert np.array_equal(p.A, q.A)
            assert p.max_curvature == q.max_curvature and p.is_flyable(lim)
    assert found >= 100 and none >= 20
