"""The fast paths of the clothoid family agree with the generic code they replace:
ClothoidPath's own constructor with PiecewisePath's, the one-pass sampler with the
pieces' own evaluation, the scalar word evaluation with the vectorized one.

The compiled kernels evaluate scipy's Fresnel formulas (cephes' fresnl) with the
same operations, so on one machine they give scipy's bits; but scipy's C may be
built to fuse multiply-adds where numba does not (or the reverse), so the two are
compared to the rounding of those formulas (``fresnel_tol``), and everything
built from them (word data, pieces, tables, sampled paths, the env's record) to
that rounding carried through sums and products of positions and lengths of a
few tens (``TOL``). Word choices, refusals and their messages are compared
exactly: they change only where a length ties or a margin is met within that
rounding, which these data do not meet.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from geometry import EPS, geometry_gap, within
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from unison.planners import clothoid as C
from unison.planners.base import Limits, NoPathError, PiecewisePath
from unison.planners.families import get_family
from unison.planners.kernels import hypot_nb, mod2pi_nb
from unison.planners.waypoints import via, waypoint_pose


def _pairs(n, seed, span=20.0):
    rng = np.random.default_rng(seed)
    a = np.column_stack([rng.uniform(-span, span, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    b = np.column_stack([rng.uniform(-span, span, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    return a, b


def _paths(k=1.0, sig=0.7, n=40, seed=0, words=C.ALL_WORDS):
    a, b = _pairs(n, seed, span=6.0)
    for p0, p1 in zip(a, b):
        for w in words:
            try:
                yield C.path(p0, p1, w, k, sig)
            except NoPathError:
                pass


def test_constructor_matches_piecewise_path():
    # both constructions: the Python pieces (_build) and the compiled table (path)
    a, b = _pairs(10, 0, span=6.0)
    for p0, p1 in zip(a, b):
        for w in C.ALL_WORDS:
            try:
                paths = [C.path(p0, p1, w, 1.0, 0.7)]
            except NoPathError:
                continue
            q0, q1 = C.Pose2D(*p0), C.Pose2D(*p1)
            paths.append(C._build(q0, q1, w, 1.0, 0.7, C._word_scalar(w, q0, q1, 1.0, 0.7)))
            for p in paths:
                ref = PiecewisePath(p.parts, kind="clothoid", params=p.params)
                for k in ("parts", "dim", "kind", "params", "_length"):
                    assert getattr(p, k) == getattr(ref, k), k
                assert ref._leaves == p.parts and p._leaves == (p,)
                assert "_leaves" not in vars(p)  # no reference cycle
                # the same parts summed in the same order, the same maxima: exact
                assert np.array_equal(p._cum, ref._cum)
                assert p.max_curvature == ref.max_curvature


@pytest.mark.parametrize("k,sig", [(1.0, 0.7), (0.5, 0.1), (2.0, 10.0), (0.2, 5.0)])
def test_one_pass_sampler_matches_pieces(k, sig):
    rng = np.random.default_rng(3)
    for p in _paths(k, sig, n=15, seed=int(10 * k + sig)):
        ref = PiecewisePath(p.parts, kind="clothoid")   # evaluates piece by piece
        for s in (np.linspace(0, p.length, 257), rng.uniform(-1, p.length + 1, 64),
                  np.concatenate([p._cum, p._cum[::-1]])):
            pose, kappa = p.sample(s)
            rp, rk = ref.sample(s)
            # the same formulas, the Fresnel values compiled or scipy's (per piece):
            # to their rounding (fresnel_tol) in positions of size ~10, POSE_TOL;
            # the curvature k0 + sigma u is the same subtraction, product and sum
            # in both (numpy's separate ufuncs, numba's uncontracted code: nothing
            # to fuse), so the same bits
            assert _pose_gap(pose, rp) <= POSE_TOL * max(1.0, p.length)
            assert np.array_equal(kappa, rk)
            # pose and curvature are sample's columns: the same code
            assert np.array_equal(p.pose(s), pose) and np.array_equal(p.curvature(s), kappa)
        assert p.max_curvature == max(q.max_curvature for q in p.parts)
        assert np.all(p.torsion([0.0, p.length]) == 0.0)


def test_general_regime_piece_inside_a_path():
    # a piece outside both closed forms is evaluated by its own formula
    seg0 = C.ClothoidSegment((0.0, 0.0, 0.3), 2.0, 1e-7, 30.0)
    assert seg0._mode == C._GENERAL
    seg1 = C.ClothoidSegment(seg0.end_pose, 2.0 + 3e-6, -0.5, 1.0)
    p = C.ClothoidPath([seg0, seg1], {})
    s = np.linspace(0.0, p.length, 101)
    ref = PiecewisePath([seg0, seg1], kind="clothoid")
    assert np.max(np.abs(p.pose(s) - ref.pose(s))) < 1e-12
    assert np.all(np.isfinite(p.pose(s)))
    # unsorted queries, and the curvature of both pieces
    su = np.random.default_rng(0).permutation(s)
    assert np.max(np.abs(p.pose(su) - ref.pose(su))) < 1e-12
    assert np.max(np.abs(p.curvature(su) - ref.curvature(su))) <= 1e-14


def test_scalar_words_match_vectorized_lengths():
    a, b = _pairs(300, 5)
    for k, sig in ((1.0, 1.0), (0.5, 0.1), (2.0, 10.0), (0.2, 5.0)):
        for w in C.WORDS:
            ref = C.lengths(a, b, w, k, sig)
            data = [C._csc_scalar(C.Pose2D(*p0), C.Pose2D(*p1), w, k, sig)
                    for p0, p1 in zip(a, b)]
            got = np.array([d[0] for d in data])
            assert np.array_equal(np.isinf(ref), np.isinf(got))
            fin = np.isfinite(ref)
            assert np.allclose(got[fin], ref[fin], rtol=1e-12, atol=0)
            # the rest of the word data, which the path construction reads
            wa = C._word_arrays(w, a, b, np.array(k), np.array(sig))
            assert np.array_equal(np.array([d[1] for d in data]), wa["ok"])
            for j, key in ((2, "delta1"), (3, "delta2"), (4, "seg")):
                assert np.allclose([d[j] for d in data], wa[key], rtol=1e-12, atol=1e-12), key
        best = C.shortest_lengths(a, b, k, sig)
        for p0, p1, L in zip(a, b, best):
            if math.isfinite(L):
                assert C.shortest(p0, p1, k, sig).length == pytest.approx(L, rel=1e-12)


def test_legs_through_a_waypoint_sample_as_their_pieces():
    lim = Limits(kappa_max=0.5)
    a, b = _pairs(30, 9)
    built = 0
    for p0, p1 in zip(a, b):
        wp = waypoint_pose(p0, p1, 3.0)
        try:
            p = via(C.FAMILY, p0, wp, p1, {"word": "LSR", "radius": 3.0}, lim)
        except NoPathError:
            continue
        built += 1
        pieces = [q for leg in p.parts for q in leg.parts]
        ref = PiecewisePath(pieces, kind="clothoid")
        s = np.linspace(0, p.length, 301)
        assert np.max(np.abs(p.pose(s) - ref.pose(s))) <= 1e-12 * (1 + p.length)
        assert np.max(np.abs(p.curvature(s) - ref.curvature(s))) <= 1e-12
    assert built > 10


# --------------------------------------------------------------------------- compiled core


# Word data, pieces and tables against the Python construction: positions and
# lengths of up to a few tens (span 6 to 20, turn radii up to 1 / 0.2), built by
# sums and products from the Fresnel values (fresnel_tol: below 1e-13, ~160 eps
# relative at worst) times sqrt(pi / sigma) <= 6 and from libm's trigonometry:
# 1e-12 relative to 1 + |value| is ~4500 eps, that rounding with a
# magnification of ~30 to spare. Sampled paths: POSE_TOL, as geometry_gap measures
# (relative to the length), the same margin.
TOL = 1e-12
POSE_TOL = 1e-12


def _arguments(rng, n):
    """Fresnel arguments over every branch of the approximation (and its edges)."""
    return np.concatenate([rng.normal(size=n) * 2.0, rng.uniform(-60.0, 60.0, n),
                           rng.uniform(-1e5, 1e5, n // 10),
                           np.exp(rng.uniform(-700.0, 20.0, n // 10)),
                           [0.0, -0.0, 1.6, -1.6, 1.6 + 1e-16, 36974.0, 36974.0 + 1e-11,
                            -36975.0, 1e300, np.inf, -np.inf]])


@C.njit
def _fresnel_many(z):
    c, s = np.empty(z.shape[0]), np.empty(z.shape[0])
    for i in range(z.shape[0]):
        c[i], s[i] = C._fresnel_nb(z[i])
    return c, s


@C.njit
def _scalar_many(f, a, b):
    out = np.empty(a.shape[0])
    for i in range(a.shape[0]):
        out[i] = f(a[i], b[i])
    return out


@C.njit
def _hypot2(a, b):
    return hypot_nb(a, b)


@C.njit
def _mod2pi2(a, b):
    return mod2pi_nb(a)


def _horner_cond(t, coef, monic=False):
    """|p(t)| and sum |c_k| |t|^k of cephes' polynomial (``monic``: p1evl's implicit
    leading 1): Horner's value differs from the exact one by at most n eps times
    the second (2n with separate roundings, n fused), n the number of steps."""
    v, a = (np.ones_like(t), np.ones_like(t)) if monic else (np.zeros_like(t),) * 2
    for c in coef:
        v, a = v * t + c, a * np.abs(t) + abs(c)
    return np.abs(v), a


def fresnel_tol(z):
    """(tol C, tol S): how far two evaluations of cephes' fresnl at ``z`` may be
    apart that round the same operations with or without fused multiply-adds.
    Small |z| (x^2 < 2.5625): x^k P(t) / Q(t), t = x^4, each Horner sum within
    2 n eps of its absolute terms (n steps), so the ratio within eps (2 n_P
    cond_P + 2 n_Q cond_Q + 4) relative (cond = absolute terms over |value|, at
    most 12 here). Larger: 1/2 + (f s - g c) / (pi x) with f, g ratios of positive
    series (condition 1, ~22 steps each: 2 * 2 * 22 eps relative, and 2 eps of the
    products, fused or not), s, c the same libm values: 128 eps of the terms 1/2
    and (|f| + |g|) / (pi x) <= 1 / x. Beyond 36974: 1/2 + s / (pi x), one
    multiply-add: 4 eps."""
    x = np.abs(np.asarray(z, dtype=float))
    with np.errstate(all="ignore"):
        t = (x * x) ** 2
        rel_s = 4.0 * EPS * np.ones_like(x)
        rel_c = 4.0 * EPS * np.ones_like(x)
        for coef, monic, rel in ((C._FR_SN, False, rel_s), (C._FR_SD, True, rel_s),
                                 (C._FR_CN, False, rel_c), (C._FR_CD, False, rel_c)):
            v, a = _horner_cond(t, coef, monic)
            rel += 2 * (len(coef) + monic) * EPS * np.where(v > 0, a / v, np.inf)
        small = x * x < 2.5625
        big = 128.0 * EPS * (0.5 + 1.0 / x)
        far = np.where(x > 36974.0, 4.0 * EPS, big)
        cv, sv = (np.abs(v) for v in _fresnel_many(np.asarray(z, dtype=float)))
        tc = np.where(small, rel_c * cv, far)
        ts = np.where(small, rel_s * sv, far)
    return tc, ts


def test_compiled_fresnel_is_scipys():
    from scipy.special import fresnel

    z = _arguments(np.random.default_rng(0), 200_000)
    s, c = fresnel(z)
    mc, ms = _fresnel_many(z)
    # the same formulas, rounded with or without fused multiply-adds (on this
    # machine the same bits): to fresnel_tol, absolute (1e300: nan from both, x^2
    # overflows; +-inf: +-1/2 from both, compared exactly)
    tc, ts = fresnel_tol(z)
    assert within(mc, c, 1.0, tc) and within(ms, s, 1.0, ts)
    assert fresnel_tol(np.array([0.0]))[0][0] == 0.0 and np.all(tc < 1e-13)
    # and a value to ~1e-15 that was not computed by either (mpmath, 30 digits)
    mp.mp.dps = 30
    for z in (1.0, -3.5, 50.3, 4e4):
        c, s = C._fresnel_nb(z)
        assert c == pytest.approx(float(mp.fresnelc(z)), rel=2e-15, abs=4e-15)
        assert s == pytest.approx(float(mp.fresnels(z)), rel=2e-15, abs=4e-15)


def test_compiled_hypot_and_mod2pi_are_pythons():
    from unison.planners.base import mod2pi

    rng = np.random.default_rng(1)
    n = 100_000
    a = rng.normal(size=n) * np.exp(rng.uniform(-40, 40, n))
    b = rng.normal(size=n) * np.exp(rng.uniform(-40, 40, n))
    a = np.concatenate([a, rng.normal(size=n), [0.0, 3e-320, 1e-310, 1e308, -2.0, 0.0]])
    b = np.concatenate([b, rng.normal(size=n), [0.0, 1e-321, 2e-310, 1e308, 0.0, -5.0]])
    # exact: CPython's hypot is a fixed sequence of correctly rounded operations and
    # exact (Dekker) products, which hypot_nb repeats and nothing can fuse; mod2pi
    # is an exact fmod and one addition
    assert np.array_equal(_scalar_many(_hypot2, a, b),
                          [math.hypot(x, y) for x, y in zip(a.tolist(), b.tolist())])
    t = np.concatenate([rng.uniform(-50, 50, n), [0.0, -0.0, 1e-13, -1e-13, 2 * math.pi,
                                                  -2 * math.pi, 4 * math.pi - 1e-13]])
    assert np.array_equal(_scalar_many(_mod2pi2, t, t), [mod2pi(x) for x in t.tolist()])


_KS = [(1.0, 1.0), (0.5, 0.1), (2.0, 10.0), (0.2, 5.0), (1.0, 0.7), (0.5, 0.25)]


@pytest.mark.parametrize("k,sig", _KS)
def test_compiled_word_choice_is_csc_words(k, sig):
    a, b = _pairs(400, int(100 * k + sig), span=8.0)
    cc = C._cc_nb(k, sig)
    assert within(cc, C._cc_scalar(k, sig), TOL)
    for p0, p1 in zip(a.tolist(), b.tolist()):
        q0, q1 = C.Pose2D(*p0), C.Pose2D(*p1)
        for lo, hi in ((0, 3), (0, 0), (1, 1), (2, 2), (3, 3), (1, 3)):
            w, *data = C._csc_nb(*p0, *p1, k, *cc, lo, hi)
            ref_w, ref = C._csc_words(q0, q1, k, sig, C.WORDS[lo:hi + 1])
            if C.WORDS[w] != ref_w:
                # a tie of two words within rounding: the other word is as short
                other = C._csc_scalar(q0, q1, C.WORDS[w], k, sig)
                assert within(other[0], ref[0], TOL), (C.WORDS[w], ref_w)
                continue
            assert data[1] == ref[1] and within(data[0], ref[0], TOL)
            # the deflections are mod 2 pi: compared on the circle
            for x, y in zip(data[2:4], ref[2:4]):
                assert abs(math.remainder(x - y, 2 * math.pi)) <= TOL * (1 + abs(y))
            assert within(data[4], ref[4], TOL)


def _reference_path(p0, p1, word, k, sig, words=C.WORDS):
    """The path of the Python construction (pieces by ClothoidSegment): ``word``, or
    the first shortest of ``words`` (the CSC words, or all six) when it is None."""
    q0, q1 = C.Pose2D(*p0), C.Pose2D(*p1)
    if word in C.CCC_WORDS:
        return C._build(q0, q1, word, k, sig, C._word_scalar(word, q0, q1, k, sig))
    cands = [C._csc_words(q0, q1, k, sig, C.WORDS if word is None else (word,))]
    if word is None and words == C.ALL_WORDS:
        cands += [(w, C._word_scalar(w, q0, q1, k, sig)) for w in C.CCC_WORDS]
    best_w, data = min(cands, key=lambda c: c[1][0])   # the first of least length
    return C._build(q0, q1, best_w, k, sig, data)


def _same_pieces(ps, qs):
    """The pieces of two constructions: the same modes, their floats (start, k0,
    sigma, length, Fresnel constants, end) to TOL."""
    assert [q._mode for q in ps] == [q._mode for q in qs]
    for a, b in zip(ps, qs, strict=True):
        ka = (*a._start, a.k0, a.sigma, a._length, *a._fc, *a._end)
        kb = (*b._start, b.k0, b.sigma, b._length, *b._fc, *b._end)
        assert within(ka, kb, TOL), (ka, kb)


def _outcome(f, *args):
    try:
        return f(*args), None
    except NoPathError as e:
        return None, str(e)


def _same_params(p, q):
    """The same keys and words, the floats to TOL (the legs' params of a via path
    are dicts again)."""
    assert p.keys() == q.keys()
    for k, v in q.items():
        if isinstance(v, dict):
            _same_params(p[k], v)
        elif isinstance(v, float):
            assert within(p[k], v, TOL), k
        else:
            assert p[k] == v, k


def _same_path(p, ref, rng):
    assert type(p) is type(ref) or isinstance(ref, PiecewisePath)
    assert within(p.length, ref.length, TOL)
    _same_params(p.params, ref.params)
    assert within(p.max_curvature, ref.max_curvature, TOL)
    # the same curve: positions, tangents, curvature (geometry_gap skips the
    # curvature at piece boundaries, whose side rounding decides)
    assert geometry_gap(p, ref, 97) <= POSE_TOL
    s_rand = rng.uniform(-1.0, ref.length + 1.0, 33)
    for s in (s_rand, ref._cum):
        pose, kappa = p.sample(s)
        # pose and curvature are sample's columns: the same code, the same bits
        assert np.array_equal(p.pose(s), pose) and np.array_equal(p.curvature(s), kappa)
        gap = _pose_gap(pose, ref.sample(s)[0]) / max(1.0, ref.length)
        assert gap <= POSE_TOL, gap


def _pose_gap(P, Q):
    """The largest difference of sampled positions and unit tangents (headings
    compared as directions, pi and -pi alike)."""
    from geometry import tangents

    return max(float(np.abs(P[:, :2] - Q[:, :2]).max()),
               float(np.abs(tangents(P) - tangents(Q)).max()))


def _compiled_outcome(p0, p1, word, k, sig):
    """(path, error) of the compiled construction: :func:`C.shortest` when ``word``
    is None, else :func:`C.path` of that word."""
    if word is None:
        return _outcome(C.shortest, p0, p1, k, sig, C.WORDS)
    return _outcome(C.path, p0, p1, word, k, sig)


@pytest.mark.parametrize("k,sig", _KS)
def test_compiled_path_is_the_python_construction(k, sig):
    rng = np.random.default_rng(7)
    a, b = _pairs(60, int(10 * k + sig), span=6.0)
    built = 0
    for p0, p1 in zip(a, b):
        for word in (None,) + C.WORDS:
            p, err = _compiled_outcome(p0, p1, word, k, sig)
            ref, ref_err = _outcome(_reference_path, p0, p1, word, k, sig)
            assert err == ref_err
            if ref is None:
                continue
            built += 1
            assert not isinstance(p.__dict__.get("_parts"), tuple)  # the compiled route
            _same_path(p, ref, rng)
            # the pieces made on demand are the Python construction's, to TOL
            _same_pieces(p.parts, ref.parts)
            assert within(p._table(), ref._table(), TOL)
    assert built > 100


def test_compiled_path_refuses_as_the_python_construction():
    # the small-turn refusals (D1 <= 0 or beyond its first zero) and missing words
    rng = np.random.default_rng(11)
    seen = set()
    for _ in range(3000):
        p0 = (0.0, 0.0, 0.0)
        p1 = (*rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi))
        k, sig = rng.uniform(0.3, 3.0), rng.uniform(0.05, 5.0)
        for word in C.WORDS:
            p, err = _outcome(C.path, p0, p1, word, k, sig)
            ref, ref_err = _outcome(_reference_path, p0, p1, word, k, sig)
            assert err == ref_err
            if err:
                seen.add(err.split(" ")[0])
    assert seen  # refusals were met


def test_general_regime_pieces_fall_back_to_the_python_pieces():
    # kappa / sigma squared underflows: the clothoids have sigma L^2 = 0, outside
    # both closed forms (the only way a CC path gets such pieces)
    k, sig = 1e-170, 1.0
    a, b = _pairs(5, 21, span=10.0)
    built = 0
    for p0, p1 in zip(a, b):
        p, err = _outcome(C.shortest, p0, p1, k, sig, C.WORDS)
        ref, ref_err = _outcome(_reference_path, p0, p1, None, k, sig)
        assert err == ref_err
        if p is None:
            continue
        built += 1
        assert any(q._mode == C._GENERAL for q in p.parts)
        _same_path(p, ref, np.random.default_rng(0))
        assert np.all(np.isfinite(p.pose(p.grid(101))))
    assert built


def _generic_via(start, wp, goal, params, lim, flyable_only):
    """Family.build_via's construction on the Python legs."""
    from unison.planners.base import two_legs

    word, r = C.FAMILY.word_and_radius(params, lim)
    leg2 = _reference_path(wp, goal, word, 1.0 / r, lim.sigma_max)
    if flyable_only and not leg2.is_flyable(lim):
        raise NoPathError("not flyable")
    leg1 = _reference_path(start, wp, None, lim.kappa_max, lim.sigma_max, C.ALL_WORDS)
    return two_legs(C.FAMILY, leg1, leg2, wp)


@pytest.mark.parametrize("kappa_max,sigma_max", [(0.5, None), (1.0, 0.3), (0.2, 0.5)])
def test_build_via_is_the_generic_two_leg_path(kappa_max, sigma_max):
    lim = Limits(kappa_max=kappa_max, sigma_max=sigma_max)
    rng = np.random.default_rng(int(10 * kappa_max))
    a, b = _pairs(60, 3, span=15.0)
    built = 0
    for p0, p1 in zip(a, b):
        wp = waypoint_pose(p0, p1, rng.uniform(-8, 8))
        for word in C.ALL_WORDS:
            params = {"word": word, "radius": float(rng.uniform(lim.r_min, lim.radius_max))}
            for fo in (False, True):
                p, err = _outcome(C.FAMILY.build_via, p0, wp, p1, params, lim, fo)
                ref, ref_err = _outcome(_generic_via, p0, wp, p1, params, lim, fo)
                assert (err is None) == (ref_err is None)
                if ref_err is not None and ref_err != "not flyable":
                    assert err == ref_err
                if ref is None:
                    continue
                built += 1
                # the compiled legs where the first is CSC, the generic ones otherwise
                assert isinstance(p, C.ClothoidViaPath) == (
                    ref.parts[0].params["word"] in C.WORDS and word in C.WORDS)
                _same_path(p, ref, rng)
                assert within(p._cum, ref._cum, TOL) and p.kind == ref.kind
                for leg, rleg in zip(p.parts, ref.parts, strict=True):
                    _same_path(leg, rleg, rng)
                    _same_pieces(leg.parts, rleg.parts)
                assert np.all(p.torsion([0.0, p.length]) == 0.0)
    assert built > 100


def test_build_via_errors_are_the_generic_ones():
    lim = Limits(kappa_max=1.0)
    f = C.FAMILY
    good = {"word": "LSL", "radius": 2.0}
    for bad, name in (({"word": "LSS"}, "word"), ({"word": "LSL", "radius": 0.1}, "radius")):
        with pytest.raises(ValueError, match=name):
            f.build_via((0, 0, 0), (5, 5, 0), (10, 0, 0), bad, lim)
    for pose_args, name in ((((0, 0, np.nan), (5, 5, 0), (10, 0, 0)), "start"),
                            (((0, 0, 0), (5, 5), (10, 0, 0)), "waypoint"),
                            (((0, 0, 0), (5, 5, 0), "x"), "goal")):
        with pytest.raises(ValueError, match=name):
            f.build_via(*pose_args, good, lim)
    # a second leg that does not exist: its word's message, from the waypoint
    rng = np.random.default_rng(2)
    refused = 0
    for _ in range(200):
        wp = (0.0, 0.0, 0.0)
        goal = (*rng.uniform(-1.5, 1.5, 2), rng.uniform(-np.pi, np.pi))
        for word in C.WORDS:
            params = {"word": word, "radius": 1.0}
            _, err = _outcome(f.build_via, (-20.0, 3.0, 0.5), wp, goal, params, lim, True)
            _, ref_err = _outcome(_reference_path, wp, goal, word, 1.0, lim.sigma_max)
            assert err == ref_err
            refused += err is not None
    assert refused > 20


def test_build_via_with_general_regime_pieces_falls_back():
    lim = Limits(kappa_max=1e-170, sigma_max=1.0)
    p0, wp, p1 = (0.0, 0.0, 0.0), (3.0, 5.0, 1.0), (6.0, -2.0, -2.0)
    built = 0
    for word in C.WORDS:
        params = {"word": word, "radius": 1e170}
        p, err = _outcome(C.FAMILY.build_via, p0, wp, p1, params, lim)
        ref, ref_err = _outcome(_generic_via, p0, wp, p1, params, lim, False)
        assert err == ref_err
        if p is None:
            continue
        built += 1
        assert not isinstance(p, C.ClothoidViaPath)
        assert within(p.length, ref.length, TOL)
        _same_params(p.params, ref.params)
        assert geometry_gap(p, ref, 201) <= POSE_TOL
    assert built


def test_random_replans_leave_no_cyclic_garbage():
    # a path referring to itself would be garbage only the cycle collector frees
    import gc

    from unison.envs import parallel_env

    env = parallel_env(n_uavs=3, dim=2, family="clothoid")
    env.reset(seed=0)
    space = env.action_space(env.possible_agents[0])
    space.seed(1)

    def run(steps):
        for k in range(steps):
            if not env.agents:
                env.reset(seed=k % 3)
            env.step({a: space.sample() for a in env.agents})

    run(50)
    enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        run(300)
        found = gc.collect()
    finally:
        if enabled:
            gc.enable()
    assert int(np.sum(env.unwrapped._replans)) > 50
    assert found == 0


class _Params(dict):
    """A dict that is not exactly a dict: word_and_radius takes its checked path."""


@pytest.mark.parametrize("family", ["dubins", "clothoid", "dubins3d", "airplane"])
def test_word_and_radius_shortcut_agrees_with_the_checked_one(family):
    # the shortcut for exact dicts (what the env's codec passes) returns what the
    # checks return, and every input the checks refuse is refused with their error
    f = get_family(family)
    lim = Limits(kappa_max=0.5)
    lo, hi = lim.r_min, lim.radius_max
    cases = [{"word": w, "radius": r} for w in f.words
             for r in (lo, hi, 7.0, lo * (1 - 1e-13), hi * (1 + 1e-13), 3, np.float64(5.0))]
    cases += [{"word": "LSL"}, {"word": "LRL", "radius": 3.0}, {"radius": 3.0},
              {"word": "LSL", "radius": math.nan}, {"word": "LSL", "radius": lo * 0.5},
              {"word": "LSL", "radius": "3"}, {"word": "XYZ", "radius": 3.0}]
    shortcut = 0
    for params in cases:
        got, err = None, None
        try:
            got = f.word_and_radius(params, lim)
        except ValueError as e:
            err = str(e)
        try:
            ref = f.word_and_radius(_Params(params), lim)
        except ValueError as e:
            assert err == str(e)
            continue
        assert err is None and got == ref and type(got[1]) is float
        shortcut += type(params.get("radius")) is float and lo <= params["radius"] <= hi
    assert shortcut >= 3 * len(f.words)
    with pytest.raises(ValueError, match="params must be a dict"):
        f.word_and_radius(("LSL", 3.0), lim)


_coord = st.floats(-1e4, 1e4, allow_nan=False)
_heading = st.floats(-20.0, 20.0, allow_nan=False)
_pose = st.tuples(_coord, _coord, _heading)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p0=_pose, p1=_pose, near=st.booleans(), k=st.floats(1e-3, 1e2), ratio=st.floats(0.01, 100.0),
       word=st.sampled_from((None,) + C.WORDS))
def test_property_compiled_path_is_the_python_one(p0, p1, near, k, ratio, word):
    if near:  # a goal close to the start, where small turns and missing words live
        p1 = (p0[0] + p1[0] * 1e-4, p0[1] + p1[1] * 1e-4, p1[2])
    sig = k * k * ratio
    p, err = _compiled_outcome(p0, p1, word, k, sig)
    ref, ref_err = _outcome(_reference_path, p0, p1, word, k, sig)
    assert err == ref_err
    if ref is not None:
        _same_path(p, ref, np.random.default_rng(0))
        assert np.all(np.isfinite(p.pose(p.grid(33))))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p0=_pose, wp=_pose, p1=_pose, k=st.floats(1e-2, 10.0), ratio=st.floats(0.05, 20.0),
       r_frac=st.floats(0.0, 1.0), word=st.sampled_from(C.WORDS), fo=st.booleans())
def test_property_build_via_is_the_generic_one(p0, wp, p1, k, ratio, r_frac, word, fo):
    lim = Limits(kappa_max=k, sigma_max=k * k * ratio)
    r = lim.r_min * (lim.radius_max / lim.r_min) ** r_frac
    params = {"word": word, "radius": min(max(r, lim.r_min), lim.radius_max)}
    p, err = _outcome(C.FAMILY.build_via, p0, wp, p1, params, lim, fo)
    ref, ref_err = _outcome(_generic_via, p0, wp, p1, params, lim, fo)
    assert (err is None) == (ref_err is None)
    if ref_err is not None and ref_err != "not flyable":
        assert err == ref_err
    if ref is not None:
        _same_path(p, ref, np.random.default_rng(1))


def _python_compiled(p0, p1, w_lo, w_hi, kappa, sigma):
    best_w, data = C._csc_words(p0, p1, kappa, sigma, C.WORDS[w_lo:w_hi + 1])
    return C._build(p0, p1, best_w, kappa, sigma, data)


def _piece_by_piece(self, s):
    return PiecewisePath(self.parts, kind="clothoid")._sample(s)


def test_env_under_random_actions_is_the_python_constructions(monkeypatch):
    # the env's whole record (observations, rewards, refusals and their messages,
    # poses, arrival times) with the compiled construction and with the Python one
    # (generic build_via, Python pieces sampled one by one through scipy)
    from unison.envs import parallel_env
    from unison.planners.base import Family

    def run():
        env = parallel_env(n_uavs=3, dim=2, family="clothoid")
        env.reset(seed=0)
        space = env.action_space(env.possible_agents[0])
        space.seed(3)
        rec = []
        for k in range(400):
            if not env.agents:
                env.reset(seed=k % 3)
            obs, rew, _, _, infos = env.step({a: space.sample() for a in env.agents})
            w = env.unwrapped.world
            # the events exactly, the numbers (observations, rewards, poses,
            # arrival times) apart
            events = (sorted(obs), sorted(rew), [(a, i.get("replan_error"), i.get("replanned"))
                                                 for a, i in sorted(infos.items())])
            nums = np.concatenate([*(obs[a].ravel() for a in sorted(obs)),
                                   [rew[a] for a in sorted(rew)], w.pose[w.k].ravel(),
                                   w.arrival_time.ravel()])
            rec.append((events, nums))
        return rec

    fast = run()
    monkeypatch.setattr(C, "_compiled", _python_compiled)
    monkeypatch.setattr(C.ClothoidFamily, "build_via", Family.build_via)
    monkeypatch.setattr(C.ClothoidPath, "_sample", _piece_by_piece)
    slow = run()
    assert sum(1 for r in slow for e in r[0][2] if e[1]) > 20       # refusals were met
    assert sum(1 for r in slow for e in r[0][2] if e[2]) > 100      # and replans
    # the refusals, their messages (floats to 6 digits) and the replans exactly: a
    # refusal or an arrival moves only where its margin is within rounding, not met
    # here; the numbers are poses flown along paths equal to POSE_TOL of lengths
    # of up to ~100 and what the env computes from them (differences, distances,
    # times of size ~100 at most): 1e-10 of 1 + |value| (the same bits on one
    # machine)
    for k, ((ev, num), (rev, rnum)) in enumerate(zip(fast, slow, strict=True)):
        assert ev == rev, k
        assert within(num, rnum, 1e-10), k


def test_compiled_turn_length_is_the_vectorized_one():
    """The scalar turn length (which the Python construction and the compiled one
    now share) against the independent NumPy formulation, every case of it."""
    rng = np.random.default_rng(12)
    k = 10.0 ** rng.uniform(-3, 1, 4000)
    sig = k * k * 10.0 ** rng.uniform(-2, 2, 4000)
    delta = np.where(rng.random(4000) < 0.7, rng.uniform(0, 7, 4000), rng.uniform(0, 1e-2, 4000))
    delta[:50] = 0.0
    seen = set()
    for d, kk, s in zip(delta.tolist(), k.tolist(), sig.tolist()):
        lc, dc, x, _, radius, mu = C._cc_scalar(kk, s)
        ref, ok = C._turn_lengths(np.array([d]), kk, lc, dc, x, radius, mu)
        got = C._turn_length_nb(d, kk, lc, dc, x, radius, mu)
        assert got == pytest.approx(float(ref[0]), rel=1e-12, abs=1e-12) or got == ref[0]
        seen.add("regular" if d >= 2 * dc else "straight" if d == 0 else
                 "small" if ok[0] else "missing")
    assert seen == {"regular", "straight", "small", "missing"}
