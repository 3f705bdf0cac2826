"""The spatial PH family's compiled shortcuts give what the plain computations do.

The env's replans through a waypoint build a leg, test it for flyability and,
when it passes, search the shortest flyable leg to the waypoint and sample the
two-leg path. planners/ph3d.py does these in compiled loops; these tests hold
each to the module's general (array, Python) forms on random Hermite data.

Most of those forms run the same compiled kernels as the shortcuts (the ``*_py_nb``
wrappers, ``_cands_py_nb``, ``_refined_max_gen_nb``): the same code on the same
inputs, or the same floating-point operations in the same order, as numba rounds
them without fastmath (no fused multiply-adds, no reassociation), are the same
bits on any machine, and are compared exactly, each with a comment saying which
of the two it is. Where the reference is another implementation (the Python
construction's math.hypot and quaternion arithmetic), to a tolerance.
"""

import functools
import math
import re

import numpy as np
import pytest
from unison.planners import ph3d
from unison.planners.chains import ChainPath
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
        # exact: the same operations in the same order, both compiled by numba
        # without fastmath (a vectorized loop neither fuses nor reassociates)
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


def _reference_path(a, b, m0, m5, ph):
    """The Python construction: chord frame, preimages, world turn."""
    p0, _, c, q, _, t0, t1 = ph3d._data(a, b)
    A0, A1, A2 = ph3d._hermite_s(t0, t1, m0, m5, ph)
    return ph3d._to_world(p0, c, q, A0, A1, A2, m0, m5, ph)


def test_compiled_frame_is_the_python_one():
    rng = np.random.default_rng(4)
    for _ in range(2000):
        a, b = _pose(rng), _pose(rng)
        if rng.random() < 0.2:  # chords along the axes and the -x singular case
            b = (a[0] + rng.choice([-1.0, 1.0]) * rng.uniform(1e-3, 50), a[1], a[2], *b[3:])
        prob = ph3d._Problem(a, b)
        p0, _, c, q, R, t0, t1 = ph3d._data(a, b)
        # exact: p0 is copied; c is sqrt(dx dx + dy dy + dz dz) by the same
        # correctly rounded operations in CPython (one at a time, nothing to fuse)
        # and in numba's uncontracted code
        assert prob.p0 == p0 and prob.c == c
        assert np.allclose(prob.q, q, rtol=0.0, atol=1e-15)
        assert np.allclose(prob.t0, t0, rtol=0.0, atol=1e-15)
        assert np.allclose(prob.t1, t1, rtol=0.0, atol=1e-15)
        assert np.allclose(prob._R2, R[2], rtol=0.0, atol=1e-15)


@pytest.mark.parametrize("a, b, match", [
    ((0.0, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0, 0.0), "coincide"),
    ((1e13, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0, 0.0), "start position"),
    ((0.0, 0.0, 0.0, 0.0, 0.0), (0.0, -2e12, 0.0, 1.0, 0.0), "goal position"),
    ((0.0, 0.0, math.nan, 0.0, 0.0), (1.0, 0.0, 0.0, 1.0, 0.0), "start"),
    ((0.0, 0.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 1.0, 2.0), "goal"),
])
def test_frame_errors_are_the_python_ones(a, b, match):
    with pytest.raises((ValueError, ph3d.NoPathError), match=match) as got:
        ph3d._Problem(a, b)
    with pytest.raises(type(got.value), match=match) as ref:
        ph3d._data(a, b)
    assert str(got.value) == str(ref.value)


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
            ref = _reference_path(a, b, m0, m5, ph)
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
            # exact: both by _hermite_path_nb on the same inputs
            assert np.array_equal(p.control_points, hermite(a, b, m0, m5, ph).control_points)
        # the maximum computed along with the path is the path's own (the same
        # compiled refinement of the same path: exact)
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
            # exact: _search runs the same compiled kernels (_cands_py_nb,
            # _next_ok_nb, prob.path) on the same numpy grids and ranks by a stable
            # argsort of the same lengths, so the same scalings, then the same
            # construction and exact check on them
            assert p.params == q.params
            assert np.array_equal(p.A, q.A)
            assert p.max_curvature == q.max_curvature and p.is_flyable(lim)
    assert found >= 100 and none >= 20


def _outcome(f, *args):
    try:
        return f(*args)
    except (ValueError, ph3d.NoPathError) as e:
        return type(e), str(e)


_UNFLYABLE = re.compile(r"the leg from the waypoint is not flyable \(max curvature "
                        r"(at least )?(\S+) > kappa_max (\S+)\)")


def _assert_screened_refusal(got, ref):
    """``got`` refuses where ``ref`` does, on a sample no larger than its maximum."""
    assert isinstance(got, tuple) and got[0] is ref[0]
    mg, mr = _UNFLYABLE.fullmatch(got[1]), _UNFLYABLE.fullmatch(ref[1])
    assert mg and mr and mg[1] and not mr[1] and mg[3] == mr[3]
    assert float(mr[3]) * (1 - 1e-5) < float(mg[2]) <= float(mr[2]) * (1 + 1e-5)


def test_screened_leg_refusal_is_the_exact_check():
    # the sampled screen refuses exactly the legs whose exact curvature maximum
    # (the Python path's) breaks the bound, on a value between the bound and it
    rng = np.random.default_rng(12)
    screened = exact_refused = passed = 0
    for _ in range(400):
        a, b = _pose(rng), _pose(rng)
        m0, m5 = np.exp(rng.uniform(math.log(0.25), math.log(4.0), 2))
        phi = ph3d._PHI_SET[rng.integers(len(ph3d._PHI_SET))]
        try:
            km = hermite(a, b, m0, m5, phi).max_curvature
        except ph3d.NoPathError:
            continue
        bound = float(km * rng.choice([0.3, 0.9, 0.999, 1.001, 1.5]))
        fs, status, got, exact = ph3d._leg_kmax_nb(*a, *b, m0, m5, *phi, bound)
        if fs or status:
            continue
        assert (got > bound) == (km > bound)
        if exact:
            # exact: the leg by _hermite_path_nb and its maximum by the same
            # compiled refinement as hermite's path
            assert got == km
            exact_refused += got > bound
            passed += got <= bound
        else:
            assert bound < got <= km
            screened += 1
    assert screened >= 100 and passed >= 50 and exact_refused >= 5


@pytest.mark.parametrize("flyable_only", [True, False])
def test_build_via_is_the_generic_construction(flyable_only):
    # the same two legs, params and refusals (type and message) as Family.build_via
    rng = np.random.default_rng(10)
    lims = [ph3d.Limits(kappa_max=0.3), ph3d.Limits(kappa_max=1.0, scale_max=6.0),
            ph3d.Limits(kappa_max=0.3, tau_max=0.5)]
    kinds = set()
    for _ in range(300):
        s, g = _pose(rng), _pose(rng)
        w = (*rng.uniform(-30, 30, 3), rng.uniform(-math.pi, math.pi), 0.0)
        params = {"word": ph3d.FAMILY.words[rng.integers(6)],
                  "m0": float(np.exp(rng.uniform(math.log(0.25), math.log(4.0)))),
                  "m5": float(np.exp(rng.uniform(math.log(0.25), math.log(4.0))))}
        if rng.random() < 0.05:
            params["m5"] = -1.0
        lim = lims[rng.integers(len(lims))]
        got = _outcome(ph3d.FAMILY.build_via, s, w, g, dict(params), lim, flyable_only)
        ref = _outcome(ph3d.Family.build_via, ph3d.FAMILY, s, w, g, dict(params), lim,
                       flyable_only)
        if isinstance(ref, tuple):
            kinds.add(ref[0])
            if got != ref:   # only a refusal on a sampled curvature may word it otherwise
                _assert_screened_refusal(got, ref)
                kinds.add("screened")
            continue
        kinds.add("path")
        # exact: Family.build_via's legs come from FAMILY.build and
        # FAMILY.shortest, the same compiled construction and search on the same
        # inputs as the one-call build_via
        assert got.params == ref.params
        # the quintics, a chain's legs among them (a first leg through a near waypoint)
        assert len(got._leaves) == len(ref._leaves)
        for p, q in zip(got._leaves, ref._leaves):
            assert p.params == q.params and np.array_equal(p.A, q.A)
            assert p.max_curvature == q.max_curvature
        assert got.is_flyable(lim) == ref.is_flyable(lim)
    # NoPathError: an unflyable leg from the waypoint (the first leg, the family's
    # shortest, a chain where one quintic fails, is no longer refused)
    assert kinds >= {"path", ValueError} | ({ph3d.NoPathError} if flyable_only else set())
    assert ("screened" in kinds) == flyable_only   # the screen runs, and only there


def test_compiled_sampling_is_the_general_one():
    # the s(t) table and the fused sampler against _poly and the separate steps
    rng = np.random.default_rng(12)
    for p in _random_paths(rng, 200):
        s_tab = ph3d._poly(tuple(p._s_pow.tolist()), ph3d._T_TAB)
        s_tab[0], s_tab[-1] = 0.0, p.length
        # exact: Horner with real coefficients at real knots, the same products and
        # sums in the same order in numpy's separate ufuncs (nothing to fuse) and in
        # numba's uncontracted code
        assert np.array_equal(p._tab[1], s_tab)
        s = np.sort(rng.uniform(0.0, p.length, 40))
        pose, kappa = p._sample(s)
        ref_pose, ref_kappa = ph3d._pose_kappa_py_nb(p._M, p.p0, p._t_of_s(s))
        # exact: the fused sampler calls the same compiled inversion and evaluation
        assert np.array_equal(pose, ref_pose) and np.array_equal(kappa, ref_kappa)
        # and the arc length is met: s(t) at the returned parameters
        assert np.allclose(p.arclength_t(p._t_of_s(s)), s, rtol=0.0, atol=1e-12 * p.length)


def test_one_pass_curvature_maximum_is_the_two_pass_one():
    # the same local maxima refined in the same order from the same largest sample
    rng = np.random.default_rng(13)
    paths = _random_paths(rng, 300)
    # exact: both compiled, the same samples and refinement steps in the same order
    for p in paths:
        for tg in (ph3d._GRID_T, np.linspace(0.0, 1.0, 9)):
            assert (ph3d._refined_max_nb(p._M, p._S, tg, 0)
                    == ph3d._refined_max_gen_nb(p._M, p._S, tg, 0))
    # a NaN sample (r' = (2t - 1, 0, 0) vanishes at t = 1/2, 0/0) goes through the
    # general loop; a plateau (constant curvature) is refined at its first sample
    M = np.zeros((12, 5))
    M[0, 0], M[0, 1], M[4, 0], M[3, 1] = -1.0, 2.0, 1.0, 2.0
    C = np.zeros((12, 5))
    C[0, 0], C[4, 0] = 1.0, 1.0  # r' = (1, 0, 0), r'' = (0, 1, 0): kappa = 1
    for tg in (ph3d._GRID_T, np.linspace(0.0, 1.0, 5)):
        v = np.empty(tg.size)
        ph3d._kappa_rows_nb(M, tg, v)
        assert np.isnan(v).any()
        a = ph3d._refined_max_nb(M, 0.0, tg, 0)
        b = ph3d._refined_max_gen_nb(M, 0.0, tg, 0)
        assert a == b or (math.isnan(a) and math.isnan(b))
        assert ph3d._refined_max_nb(C, 0.0, tg, 0) == ph3d._refined_max_gen_nb(C, 0.0, tg, 0) == 1.0


def test_via_path_samples_as_the_generic_two_part_path():
    # PH3DViaPath's one-call sampler gives PiecewisePath's grouping bit for bit,
    # on sorted and unsorted arc lengths, at the joint and the ends
    rng = np.random.default_rng(14)
    legs = _random_paths(rng, 120)
    for a, b in zip(legs[::2], legs[1::2]):
        via = ph3d.PH3DViaPath([a, b], kind="ph3d", params={})
        ref = ph3d.PiecewisePath([a, b], kind="ph3d", params={})
        L = ref.length
        s = np.concatenate([np.sort(rng.uniform(0.0, L, 30)), [0.0, a.length, L],
                            np.nextafter(a.length, [0.0, L])])
        # exact: both sample each leg by the same compiled code at the same local
        # arc lengths (one subtraction of the first leg's length), and add the same
        # two lengths
        for q in (np.sort(s), s, np.array([a.length]), np.array([0.5 * a.length])):
            got, want = via._sample(q), ref._sample(q)
            assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
            assert np.array_equal(via.pose(q), ref.pose(q))
            assert np.array_equal(via.curvature(q), ref.curvature(q))
        assert via.length == ref.length and via.max_curvature == ref.max_curvature
        assert np.array_equal(via.torsion(s), ref.torsion(s))


def test_merged_runs_are_the_stable_sort():
    # the search's final ranking: three stably sorted runs merged = the stable sort
    rng = np.random.default_rng(15)
    for _ in range(200):
        n1, n2, n3 = rng.integers(0, 40, 3)
        flen = rng.integers(0, 8, n1 + n2 + n3).astype(float) * 0.1  # many ties
        c = float(rng.uniform(0.5, 3.0))
        runs = []
        lo = 0
        for n in (n1, n2, n3):
            runs.append(np.argsort(flen[lo:lo + n] * c, kind="stable") + lo)
            lo += n
        got = ph3d._merge_py_nb(*runs, flen, c)
        assert np.array_equal(got, np.argsort(flen * c, kind="stable"))


def test_curvature_screen_order_keeps_the_verdicts():
    # the compiled screen visits the ends and then coarse to fine; its verdicts are
    # those of the screen in its own order (_ratio_nb), on candidates that pass the
    # ends and fail inside as well
    rng = np.random.default_rng(16)
    assert sorted(ph3d._KSCREEN_ORDER.tolist()) == list(range(64))
    assert ph3d._KSCREEN_ORDER[:2].tolist() == [0, 63]
    G1 = ph3d._grid_tables(0.25, 4.0, 16)[0]
    kinds = set()
    for _ in range(40):
        prob = ph3d._Problem(_pose(rng), _pose(rng))
        lim = ph3d.Limits(kappa_max=float(np.exp(rng.uniform(math.log(0.1), math.log(2.0)))))
        E, order, NR, R2, kc, tc, smax = prob.bounds(lim)
        K = 256
        m0a, m5a, flen = np.empty(K), np.empty(K), np.empty(K)
        P, W = np.empty((K, 3, 4)), np.empty((K, 3))
        ph3d._grid_cands_nb(G1[0], G1[1], prob._t0a, prob._t1a, 0.0, 0.0, 0.0, 0, m0a, m5a,
                            flen, P, W)
        H = np.empty((5, 3))
        for k in range(K):
            done, ok = np.zeros(K, dtype=np.bool_), np.zeros(K, dtype=np.bool_)
            got = ph3d._next_pass_nb(np.array([k]), 0, P, W, flen, done, ok, E,
                                     ph3d._KSCREEN_ORDER, kc) == 0
            ph3d._hodo_nb(P[k, 0], P[k, 1], P[k, 2], W[k], H)
            # exact: the same compiled ratio of the same hodograph
            assert got == (ph3d._ratio_nb(H, flen[k], E, order, NR, R2, kc, tc, smax, False)
                           <= 1.0)
            done[:] = False
            ends = ph3d._next_pass_nb(np.array([k]), 0, P, W, flen, done, ok, E,
                                      ph3d._KSCREEN_ORDER[:2], kc) == 0
            assert ends or not got
            kinds.add("pass" if got else ("inside" if ends else "end"))
    assert kinds == {"pass", "inside", "end"}


def test_shortest_is_flyable_over_the_family_bounds():
    # FAMILY.shortest's direct route gives flyable's path or error
    rng = np.random.default_rng(17)
    lims = [ph3d.Limits(kappa_max=0.3), ph3d.Limits(kappa_max=1.0, scale_max=6.0),
            ph3d.Limits(kappa_max=0.2, tau_max=0.3), ph3d.Limits(kappa_max=0.5, climb_max=0.4)]
    kinds = set()
    for _ in range(120):
        a, b = _pose(rng), _pose(rng)
        if rng.random() < 0.05:
            b = a
        lim = lims[rng.integers(len(lims))]
        lo, hi = ph3d.FAMILY.param_bounds(lim)["m0"]
        got = _outcome(ph3d.FAMILY.shortest, a, b, lim)
        ref = _outcome(functools.partial(ph3d.flyable, m_range=(lo, hi), search_phi=True),
                       a, b, lim.kappa_max, lim.tau_max, lim.climb_max)
        if isinstance(ref, tuple):
            # no single quintic: the family's chain of them, flyable, ending at b
            # (or, with a climb bound its guide may break, the chain's refusal)
            if isinstance(got, tuple):
                assert got[0] is ph3d.NoPathError and "chain" in got[1]
                kinds.add("refused")
            else:
                assert isinstance(got, ChainPath) and got.is_flyable(lim)
                assert np.abs(got.end[:3] - np.array(b[:3])).max() <= 1e-9 * (1 + got.length)
                kinds.add("chain")
            continue
        kinds.add("path")
        # exact: FAMILY.shortest is flyable's compiled search on the same bounds
        assert got.params == ref.params and np.array_equal(got.A, ref.A)
    assert kinds >= {"path", "chain"}
