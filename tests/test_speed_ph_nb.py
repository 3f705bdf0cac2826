"""The compiled PH search (planners/ph.py, ``_nb_*``) against the numpy one.

The compiled steps must choose what :func:`ph._search` chooses and hand back
the same preimage bits on one machine: the search breaks ties between equal
lengths on them, and the winning preimage is the path the env flies. Across
machines numpy's complex product fuses its multiply-adds or not (its SIMD loop
with FMA, its scalar loop without) and its exp and matrix products round by CPU
and BLAS, so the compiled values are compared to tolerances that follow from
each computation, and the choices exactly where no tie is within them.
"""

import cmath
import math

import numpy as np
import pytest
from geometry import EPS, within
from unison.planners import ph
from unison.planners.base import as_pose2d


def _complex(rng, n, spread=3.0):
    return (rng.normal(size=n) * np.exp(rng.normal(size=n) * spread)
            + 1j * rng.normal(size=n) * np.exp(rng.normal(size=n) * spread))


def test_complex_product_and_modulus_are_numpys():
    rng = np.random.default_rng(3)
    a, b = _complex(rng, 20000), _complex(rng, 20000)
    a[:50] = 0.0
    b[50:100] = b[50:100].real
    prod = np.array([ph._cmul(x, y) for x, y in zip(a.tolist(), b.tolist())])
    # each part a c - b d with one rounding of a product fused or not: each within
    # eps (|a c| + |b d|) of the exact value, so the two within twice that (equal
    # where numpy's loop fuses, as on AVX2 and AVX-512 CPUs)
    ref = a * b
    re_terms = np.abs(a.real * b.real) + np.abs(a.imag * b.imag)
    im_terms = np.abs(a.real * b.imag) + np.abs(a.imag * b.real)
    assert within(prod.real, ref.real, 2 * EPS, re_terms)
    assert within(prod.imag, ref.imag, 2 * EPS, im_terms)
    # the modulus: libm's hypot (numpy's) and big sqrt(1 + r^2) are each within
    # ~2 ulps of |z|, so 4 eps relative
    mod = np.array([ph._cabs(x) for x in a.tolist()])
    assert within(mod, np.abs(a), 4 * EPS, np.abs(a))
    assert ph._cabs(complex(math.inf, 1.0)) == math.inf
    assert ph._cabs(0j) == 0.0


def _data(rng, n):
    a0 = rng.uniform(-math.pi, math.pi, n)
    a1 = rng.uniform(-math.pi, math.pi, n)
    flat = rng.random(n) < 0.1
    a0[flat] = 0.0
    a1[flat] = rng.choice([0.0, math.pi], flat.sum())
    c0 = np.exp(rng.uniform(math.log(0.05), math.log(8.0), n))
    c5 = np.exp(rng.uniform(math.log(0.05), math.log(8.0), n))
    return c0, c5, np.exp(1j * a0), np.exp(1j * a1)


PRE_TOL = 8.0 * math.sqrt(EPS)


def test_compiled_batch_is_the_numpy_batch():
    rng = np.random.default_rng(11)
    c0, c5, u0, u1 = _data(rng, 4000)
    for i in range(0, c0.size, 100):
        s = slice(i, i + 100)
        bt = ph._Batch(c0[s] * u0[i], c5[s] * u1[i])
        W, cba, idx, ok, length = ph._nb_batch(c0[s], c5[s], complex(u0[i]), complex(u1[i]))
        # the verdicts and choices exactly: they change only where an energy is
        # within rounding of the 1e-9 tie margin or a cusp of its threshold, which
        # these data do not meet (they are the same bits on this machine)
        assert np.array_equal(ok, bt.ok)
        assert np.array_equal(idx[ok], bt.idx[ok])
        # the preimages: complex square roots of base +- cross, which turn a
        # last-bit difference into one of sqrt(eps) relative where the argument
        # vanishes (a double root of the quartic), 8 sqrt(eps) of the preimage's
        # size; the closed-form lengths are sums of squares of them, as well
        # conditioned relative to the length
        size = np.abs(bt.w[ok]).max(axis=1, keepdims=True)
        assert within(W[ok].view(np.float64), bt.w[ok].view(np.float64), PRE_TOL,
                      np.repeat(size, 6, axis=1))
        assert within(length, bt.length, PRE_TOL, bt.length)
        rows = np.flatnonzero(ok)
        ks = np.empty((rows.size, ph._N_SAMPLE))
        kc = np.array([ph._nb_coarse(W[r], ks[j]) for j, r in enumerate(rows)])
        bt.coarse(rows)
        np.testing.assert_allclose(kc, bt.kc[rows], rtol=1e-12)
        est = np.array([ph._nb_refine(cba[r], ks[j], kc[j]) for j, r in enumerate(rows)])
        bt.refine(rows)
        np.testing.assert_allclose(est, bt.est[rows], rtol=1e-12)


def _poses(rng):
    s = as_pose2d((rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi)), "s")
    d, b = rng.uniform(0.3, 25.0), rng.uniform(-math.pi, math.pi)
    g = as_pose2d((s.x + d * math.cos(b), s.y + d * math.sin(b),
                   rng.uniform(-math.pi, math.pi)), "g")
    return s, g


@pytest.mark.parametrize("seed", range(4))
def test_compiled_search_is_the_numpy_search(seed):
    rng = np.random.default_rng(seed)
    for _ in range(60):
        s, g = _poses(rng)
        if rng.random() < 0.15:   # symmetric data: equal lengths at mirrored scalings
            g = as_pose2d((s.x + 6.0, s.y, -s.heading), "g")
            s = as_pose2d((s.x, s.y, s.heading), "s")
        tg = ph._Tangents(s, g)
        K = rng.uniform(0.05, 2.0) * abs(tg.chord)
        grid, rounds = int(rng.choice([5, 10])), int(rng.choice([0, 3]))
        want, kw = ph._search(tg, K, 0.25, 4.0, grid, rounds)
        got, kg = ph._search_nb(tg, K, 0.25, 4.0, grid, rounds)
        if want is None:
            assert got is None
            assert kg == pytest.approx(kw, rel=1e-12)
        else:
            assert got is not None
            # the scalings are grid values and the index a choice: exact (a tie of
            # lengths within rounding could choose another; not met in these data)
            assert got[:2] == want[:2] and got[5] == want[5]
            size = max(abs(complex(y)) for y in want[2:5])
            for x, y in zip(got[2:5], want[2:5]):
                assert abs(complex(x) - complex(y)) <= PRE_TOL * size


def test_flyable_keeps_its_results():
    # flyable goes through the compiled search; the numpy search must give the
    # same scalings on the same data (the outer loop is shared)
    rng = np.random.default_rng(7)
    for _ in range(40):
        s, g = _poses(rng)
        try:
            p = ph.flyable(s, g, 1.0)
        except ph.NoPathError:
            tg = ph._Tangents(s, g)
            assert ph._search(tg, abs(tg.chord), ph.C_LO, 4.0, 10, 3)[0] is None
            continue
        tg = ph._Tangents(s, g)
        best, _ = ph._search(tg, abs(tg.chord), ph.C_LO, 4.0, 10, 3)
        if p.params["c0"] == best[0]:   # else the outer loop tightened the bound
            assert p.params["c5"] == best[1]   # a grid value: exact
            # w0 = sqrt(chord) sqrt(c0 u0): numba's and numpy's complex square roots
            # of a number away from zero (|c0 u0| = c0 >= C_LO), each within 2 ulps,
            # and a complex product fused or not (2 eps of its terms): 8 eps of |w0|
            want = cmath.sqrt(tg.chord) * complex(best[2])
            assert abs(p.w0 - want) <= 8 * EPS * abs(want)
        assert p.max_curvature <= 1.0 * (1 + 1e-12)



def _reference_hermite(start, goal, c0, c5):
    """hermite by the Python route it replaced: _Tangents, _select_one and the
    PHPath constructor."""
    start, goal = as_pose2d(start, "start"), as_pose2d(goal, "goal")
    tg = ph._Tangents(start, goal)
    sel = ph._select_one(c0 * tg.u0, c5 * tg.u1)
    if sel is None:
        return None
    w0, w1, w2, idx = sel
    root = cmath.sqrt(tg.chord)
    return ph.PHPath(tg.p0, root * complex(w0), root * complex(w1), root * complex(w2),
                     heading0=start.heading, params={"c0": c0, "c5": c5, "solution": idx},
                     check=False)


def _random_hermite(rng):
    s, g = _poses(rng)
    if rng.random() < 0.1:   # collinear: straight paths, energy ties
        d = rng.uniform(0.5, 10.0)
        g = as_pose2d((s.x + d * math.cos(s.heading), s.y + d * math.sin(s.heading),
                       s.heading), "g")
    c0, c5 = np.exp(rng.uniform(math.log(0.25), math.log(6.0), 2))
    return s, g, float(c0), float(c5)


def _random_paths(rng, n):
    """``(index, path)`` of the paths :func:`hermite` builds from ``n`` random
    draws of :func:`_random_hermite` (draws without one are skipped)."""
    for i in range(n):
        s, g, c0, c5 = _random_hermite(rng)
        try:
            yield i, ph.hermite(s, g, c0, c5)
        except ph.NoPathError:
            continue


def test_compiled_hermite_is_the_python_construction():
    rng = np.random.default_rng(5)
    for _ in range(400):
        s, g, c0, c5 = _random_hermite(rng)
        want = _reference_hermite(s, g, c0, c5)
        if want is None:
            with pytest.raises(ph.NoPathError):
                ph.hermite(s, g, c0, c5)
            continue
        got = ph.hermite(s, g, c0, c5)
        # the inputs and the choice exactly (params: c0, c5, the solution index;
        # p0 and the heading are copied), the preimages and what follows from
        # them to PRE_TOL (the compiled selection against the Python one, see
        # the batch test), relative to each quantity's largest entry
        assert got.p0 == want.p0 and got._h0 == want._h0 and got.params == want.params
        size = max(abs(want.w0), abs(want.w1), abs(want.w2))
        for x, y in ((got.w0, want.w0), (got.w1, want.w1), (got.w2, want.w2)):
            assert abs(x - y) <= PRE_TOL * size
        assert within(got.length, want.length, PRE_TOL, want.length)
        wc = np.array(want._wc, dtype=complex).view(np.float64)
        assert within(np.array(got._wc, dtype=complex).view(np.float64), wc, PRE_TOL,
                      np.abs(wc).max())
        for name in ("_sig", "_s", "_r", "_wca"):
            x, y = np.asarray(getattr(got, name)), np.asarray(getattr(want, name))
            if np.iscomplexobj(y):
                x, y = x.view(np.float64), y.view(np.float64)
            assert within(x, y, PRE_TOL, np.abs(y).max()), name


def test_compiled_hermite_refuses_as_before():
    with pytest.raises(ph.NoPathError, match="coincide"):
        ph.hermite((1.0, 2.0, 0.3), (1.0, 2.0, -1.0))
    with pytest.raises(ValueError, match="c5"):
        ph.hermite((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 1.0, math.nan)


def _dense_max(path, n=20001):
    """max |kappa| by dense parameter samples refined by golden-section search on
    the best few (independent of the stationary-point polynomial)."""
    c, b, a = path._wc
    t = np.linspace(0.0, 1.0, n)
    k = np.abs(ph._kappa_cba(c, b, a, t))
    best = float(k.max())
    for i in np.argsort(k)[-4:]:
        lo, hi = t[max(i - 1, 0)], t[min(i + 1, n - 1)]
        for _ in range(60):
            m1, m2 = lo + 0.382 * (hi - lo), hi - 0.382 * (hi - lo)
            if abs(ph._nb_kappa_py(c, b, a, m1)) > abs(ph._nb_kappa_py(c, b, a, m2)):
                hi = m2
            else:
                lo = m1
        best = max(best, abs(ph._nb_kappa_py(c, b, a, 0.5 * (lo + hi))))
    return best


def test_compiled_curvature_maximum_is_the_eigenvalue_one():
    rng = np.random.default_rng(9)
    for i, p in _random_paths(rng, 400):
        want = p._max_curvature_eig()
        # the compiled value (set by hermite) and the one of a fresh constructor
        fresh = ph.PHPath(p.p0, p.w0, p.w1, p.w2, heading0=p._h0)
        # both by _nb_kmax: c, b, a the same bits (differences and doublings of the
        # same w, nothing to fuse), sigma's coefficients by complex products in
        # CPython's C or in numba, which a compiler may fuse or not (2 eps of their
        # terms). They enter only the stationary equation g, whose roots move by
        # that over |g'|, where |kappa| is stationary: its maximum moves by second
        # order, plus the rounding of kappa at a moved root (a few eps): 64 eps of
        # |kappa| + 1 / length (straight paths: both rounding noise of zero)
        assert within(fresh.max_curvature, p.max_curvature, 64 * EPS,
                      abs(p.max_curvature) + 1.0 / p.length)
        # straight paths: both are rounding noise of a zero curvature
        assert p.max_curvature == pytest.approx(want, rel=1e-12, abs=1e-12)
        if i % 8 == 0:
            assert p.max_curvature == pytest.approx(_dense_max(p), rel=1e-9, abs=1e-12)


def test_stationary_roots_are_found_where_the_sign_changes():
    # a close pair, one root outside [0, 1] (roots at the ends are samples already)
    g = np.polynomial.polynomial.polyfromroots([0.2, 0.2000001, 0.7, -3.0, 0.95])
    roots = ph._nb_sign_roots(g, g.size)
    # (the close pair is ill-conditioned: the rounded coefficients move it ~1e-10)
    np.testing.assert_allclose(roots, [0.2, 0.2000001, 0.7, 0.95], rtol=0, atol=1e-9)
    assert roots[0] < roots[1]
    # a root at 0 counts; extra points where the polynomial vanishes are harmless
    # (the maximum takes |kappa| at points of [0, 1]), a missed sign change is not
    g = np.polynomial.polynomial.polyfromroots([0.0, 0.5, 0.5, 0.8])
    roots = ph._nb_sign_roots(g, g.size)
    assert roots[0] == 0.0 and np.any(np.abs(roots - 0.8) < 1e-12)
    assert np.all(np.abs(np.polynomial.polynomial.polyval(roots, g)) < 1e-15)


def test_compiled_sampling_is_the_numpy_sampling():
    rng = np.random.default_rng(13)
    for _, p in _random_paths(rng, 200):
        # exact: Horner with real coefficients at real knots, the same products and
        # sums in the same order, as numpy's separate ufuncs (nothing to fuse) and
        # numba's code (no contraction without fastmath) round them
        assert np.array_equal(ph._nb_knots(p._s), ph._horner(p._s, ph._T_KNOT))
        q = np.concatenate([[0.0, p.length], rng.uniform(0.0, p.length, 30)])
        # the inverse of s(t): Newton from np.interp's start, numba's own
        # implementation against numpy's C (a multiply-add its compiler may
        # fuse), so another start; both stop within ftol = 1e-14 L of the root in
        # s (or at a step <= 1e-15, converging quadratically), s rounded to ~16 eps
        # L: t within 2 (1e-14 + 16 eps) L / s'(t) + 2e-15
        t = p._param_of(q)
        ref_t = p._param_of_np(q)
        speed = ph._horner(p._sig, ref_t)
        assert within(t, ref_t, 1.0, 2.0 * (1e-14 + 16 * EPS) * p.length / speed + 2e-15)
        # the poses at the compiled t: positions exact (the Horner sum of r(t) in
        # complex products by a real t, whose zero imaginary part makes each product
        # exact fused or not, then the same sums); the heading 2 arg(w conj(w0))
        # and kappa's Im(conj(w) w') by full complex products, fused (numba's
        # _cmul, numpy's SIMD loop) or not (numpy's scalar loop): arg within 4 eps,
        # the heading 2 arg + h0 within 16 eps of 1 + |h| (compared mod 2 pi);
        # kappa within 8 eps of 2 |w| |w'| / |w|^4, its terms' size
        pose, kappa = p._pose_t(t, kappa=True)
        got_pose, got_kappa = p._sample(q)
        assert np.array_equal(got_pose[:, :2], pose[:, :2])
        dh = np.remainder(got_pose[:, 2] - pose[:, 2] + np.pi, 2 * np.pi) - np.pi
        assert np.all(np.abs(dh) <= 16 * EPS * (1 + np.abs(pose[:, 2])))
        c, b, a = p._wc
        w, dw = c + t * (b + t * a), b + 2.0 * t * a
        assert within(got_kappa, kappa, 8 * EPS, 2.0 * np.abs(dw) / np.abs(w) ** 3)
        # pose is sample's column: the same code, the same bits
        assert np.array_equal(p.pose(q), got_pose)
        # and the arc length of the parameters is the query
        np.testing.assert_allclose(p.arc_length(t), q, rtol=0, atol=1e-12 * p.length)


def _outcome(f, *args):
    try:
        p = f(*args)
    except (ph.NoPathError, ValueError) as e:
        return type(e), str(e)
    # the quintics, a chain's legs among them (a first leg through a near waypoint)
    legs = [(q.w0, q.w1, q.w2, q.p0, q.length, q.params) for q in p._leaves]
    return type(p), p.length, p.params, p.kind, legs


def test_build_via_is_the_generic_construction():
    # the family's build_via against Family.build_via (leg from the waypoint by
    # build, refused when unflyable, then the shortest first leg): same paths,
    # same errors, in the same order (bad params before the waypoint's flyability)
    from unison.planners.base import Family, Limits
    fam = ph.FAMILY
    rng = np.random.default_rng(17)
    for i in range(120):
        s, g = _poses(rng)
        w = (s.x + rng.normal() * 5, s.y + rng.normal() * 5, rng.uniform(-math.pi, math.pi))
        params = {"c0": float(np.exp(rng.uniform(-1.4, 1.4))),
                  "c5": float(np.exp(rng.uniform(-1.4, 1.4)))}
        if i % 20 == 0:
            params = {"c0": -1.0}
        if i % 20 == 1:
            w = (g.x, g.y, 0.0)   # waypoint on the goal: no chord
        lim = Limits(kappa_max=float(rng.uniform(0.1, 1.5)))
        for only in (True, False):
            want = _outcome(Family.build_via, fam, s, w, g, dict(params), lim, only)
            got = _outcome(fam.build_via, s, w, g, dict(params), lim, only)
            assert got == want


def test_scalar_kappa_is_the_vectorized_one():
    """The scalar curvature (which the Python search and the compiled one share)
    against NumPy's complex formulation at many parameters."""
    rng = np.random.default_rng(21)
    for _ in range(300):
        c, b, a = (complex(*rng.normal(size=2) * 10 ** rng.uniform(-2, 2)) for _ in range(3))
        t = rng.uniform(0.0, 1.0, 16)
        ref = np.asarray(ph._kappa_cba(c, b, a, t), dtype=float)
        got = np.array([ph._nb_kappa_py(c, b, a, float(x)) for x in t])
        # the numerator is a cross product: rounding relative to its terms' size
        w, dw = c + t * (b + t * a), b + 2.0 * t * a
        scale = 2.0 * np.abs(w) * np.abs(dw) / np.abs(w) ** 4
        assert np.all(np.abs(got - ref) <= 1e-12 * scale)
