"""The compiled parts of the Dubins airplane against the Python ones.

The medium-altitude inserted turn and the high-altitude helix radius are found by
``_first_root`` (scipy's brentq loop compiled, on the scans' own arithmetic);
``_bracket_roots`` with ``scipy.optimize.brentq`` on the Python functions the
searches used before is the reference: the same root to brentq's tolerance and the
functions' rounding (``same_root``), or none in both.
Paths are tables lifted and sampled by compiled loops (``_lift_nb``,
``_sample_air``): the reference is the :class:`Helix` / :class:`Line3D` parts of
``_lift`` in a :class:`PiecewisePath`, and the generic ``Family.build_via`` for
the paths through a waypoint, equal to the rounding of a norm and of the
trigonometry (``same_path``), which depend on the CPU and BLAS.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry import EPS, geometry_gap, within
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from unison.planners import NoPathError, dubins
from unison.planners import airplane as ap

TWO_PI = 2.0 * math.pi


def _pairs(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        a2 = (*rng.uniform(-15, 15, 2), rng.uniform(-4, 4))
        b2 = (*rng.uniform(-15, 15, 2), rng.uniform(-4, 4))
        yield a2, b2, float(rng.uniform(0.5, 4.0)), float(rng.uniform(0.0, 1.0))


# Words' segments from a root: the Dubins formulas' square roots turn a last-bit
# difference of their argument into one of sqrt(eps) ~ 1.5e-8 relative where the
# argument is at a double root (a word at its edge of existence), as in
# test_speed_dubins3d.py; elsewhere the two agree to ~1e-13.
SEG_TOL = 8.0 * math.sqrt(EPS)


def same_root(got, ref, f, xs, scale, xtol):
    """``got`` (compiled) is the root ``ref`` (scipy on the Python ``f``) finds in the
    grid ``xs``. The compiled scan and brentq are the Python function's IEEE
    operations and libm calls in the same order, so on one machine the two are the
    same bits (``got == ref``), but the two functions may round differently on
    another (the Python frame and word lengths against the compiled ones). brentq
    stops within ``w = 2 (xtol + 4 eps |x|)`` of a sign change of its own function,
    so two results farther apart than ``w`` must be in the same grid interval
    (the scan's first root) and ``got`` a root of ``f`` to that and the two
    functions' difference: ``|f(got)| <= |f'| w + 64 eps scale`` (``scale`` the
    size of f's largest term, 64 eps its rounding with margin), ``|f'|`` by a
    central difference over ``1e-7`` (well above f's rounding, well below its
    curvature's scale)."""
    assert (got is None) == (ref is None)
    if got is None or got == ref:
        return
    w = 2.0 * (xtol + 4 * EPS * abs(ref))
    if abs(got - ref) <= w:
        return
    i = int(np.searchsorted(xs, ref, side="right")) - 1
    assert xs[max(i, 0)] <= got <= xs[min(i + 1, xs.size - 1)]
    a, b = max(got - 1e-7, xs[0]), min(got + 1e-7, xs[-1])
    slope = abs(f(b) - f(a)) / (b - a)
    assert abs(f(got)) <= slope * w + 64 * EPS * scale, (got, ref)


def test_pre_turn_root_matches_scipy_brentq():
    betas = np.linspace(0.0, TWO_PI, ap._N_SCAN + 1)
    found = 0
    for a2, b2, r, u in _pairs(1, 120):
        for w in ap.CSC_WORDS:
            l2d = ap._word_len(ap._goal_2d(a2, b2), w, r)
            if not math.isfinite(l2d):
                continue
            target = l2d + u * TWO_PI * r  # medium altitude: [L2D, L2D + 2 pi r)
            for d in (1.0, -1.0):
                wi = dubins.WORDS.index(w)
                vals = ap._pre_turn_scan(*a2, *b2, d, r, wi, target, betas)

                def h(beta, d=d, w=w, r=r, a2=a2, b2=b2, target=target):
                    return r * beta + ap._len_2d(ap._arc_end(a2, d, r, beta), b2, w, r) - target

                ref = next(ap._bracket_roots(h, betas, vals, target), None)
                got = ap._first_root(0, a2, b2, d, r, wi, 0.0, target, betas, vals, target)
                same_root(got, ref, h, betas, target, 1e-15 * TWO_PI)
                found += ref is not None
    assert found > 100  # the comparison is not only of "no root"


@pytest.mark.parametrize("k", [0, 1, 3])
def test_helix_root_matches_scipy_brentq(k):
    found = 0
    for a2, b2, r, u in _pairs(2 + k, 120):
        for w in ap.CSC_WORDS:
            l2d = ap._word_len(ap._goal_2d(a2, b2), w, r)
            if not math.isfinite(l2d):
                continue
            target = l2d + TWO_PI * r * (k + 0.2 + 3 * u)
            r_hi = max(r, target / (TWO_PI * k)) if k else max(20.0 * r, target)
            if r_hi <= r:
                continue
            xs = np.geomspace(r, r_hi, ap._N_SCAN + 1)
            wi = dubins.WORDS.index(w)
            vs = ap._helix_scan(*a2, *b2, wi, float(k), target, xs)

            def f(R, w=w, a2=a2, b2=b2, target=target):
                return ap._len_2d(a2, b2, w, R) + TWO_PI * k * R - target

            ref = next(ap._bracket_roots(f, xs, vs, target), None)
            got = ap._first_root(1, a2, b2, 0.0, r, wi, float(k), target, xs, vs, target)
            same_root(got, ref, f, xs, target, 1e-15 * r_hi)
            found += ref is not None
    assert found > 50


def test_root_search_on_a_closed_form():
    """A straight goal ahead: L(R) of LSL stays the distance, so with k turns the
    root of L + 2 pi k R = target is R = (target - D) / (2 pi k)."""
    a2, b2, D = (0.0, 0.0, 0.0), (30.0, 0.0, 0.0), 30.0
    for k, target in [(1, 50.0), (2, 80.0), (3, 140.0)]:
        got = ap._helix_turns(a2, b2, "LSL", 1.0, target, k)
        assert got is not None
        assert got[1] == pytest.approx((target - D) / (TWO_PI * k), rel=1e-13)
    # no root in the grid: None, not an error
    assert ap._first_root(1, a2, b2, 0.0, 1.0, 0, 1.0, 10.0, np.array([1.0, 2.0]),
                          np.array([1.0, 2.0]), 10.0) is None


def test_missing_word_ends_the_bracket_as_no_path():
    """Where the word ceases to exist inside a bracket the Python search caught
    NoPathError and went on: the compiled one reports no root from that bracket."""
    a2, b2 = (0.0, 0.0, 0.0), (1.0, 0.0, math.pi)
    wi = dubins.WORDS.index("LSR")
    xs = np.array([0.4, 5.0])
    vs = np.array([-1.0, 1.0])  # a sign change on a grid where LSR vanishes (R large)
    with pytest.raises(NoPathError):
        ap._len_2d(a2, b2, "LSR", 5.0)
    assert ap._first_root(1, a2, b2, 0.0, 0.4, wi, 0.0, 3.0, xs, vs, 3.0) is None


# --------------------------------------------------------------------------- tables


_coord = st.floats(-30, 30, allow_nan=False)
_head = st.floats(-4, 4, allow_nan=False)
_pose = st.tuples(_coord, _coord, _coord, _head, st.just(0.0))


def close(x, y, tol=1e-12) -> bool:
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return x.shape == y.shape and bool(np.all(np.abs(x - y) <= tol * (1.0 + np.abs(y))))


# The compiled lift normalizes a line's direction by a fused dot product, the
# Python Line3D by numpy's norm, which fuses or not by CPU and BLAS: the unit
# vector differs by up to ~4 eps a component, its climb asin(z) by that over
# cos(climb) (at most ~6 for the climbs here), the rest of a table row not at all;
# 64 eps covers it with margin.
TABLE_TOL = 64 * EPS
# The samplers: the compiled one uses libm's trigonometry, numpy's arrays may use
# SIMD versions differing in the last bit, times path lengths of ~100.
POSE_TOL = 1e-11


def same_path(p, q) -> None:
    """Same params, length, maxima and parts to TABLE_TOL; the same curve (sampled
    positions, tangents, curvature at sorted and unsorted arc lengths) to POSE_TOL;
    torsion samples to POSE_TOL."""
    assert p.params.keys() == q.params.keys()
    for k, v in q.params.items():  # the climb is atan2 of a 2D length summed either way
        assert close(p.params[k], v, TABLE_TOL) if isinstance(v, float) else p.params[k] == v, k
    assert close(p.length, q.length, TABLE_TOL) and close(p._cum, q._cum, TABLE_TOL)
    assert close((p.max_curvature, p.max_torsion, p.max_climb),
                 (q.max_curvature, q.max_torsion, q.max_climb), TABLE_TOL)
    assert [type(a) for a in p.parts] == [type(b) for b in q.parts]
    assert [type(a) for a in p._leaves] == [type(b) for b in q._leaves]
    for a, b in zip(p._leaves, q._leaves):
        assert vars(a).keys() == vars(b).keys()
        for k, v in vars(a).items():
            w = vars(b)[k]
            assert close(v, w, TABLE_TOL) if isinstance(w, float | np.ndarray) else v == w, k
    assert geometry_gap(p, q, 41) <= POSE_TOL
    s = np.linspace(0.0, p.length, 41)
    for ss in (s, s[::-1].copy()):
        assert close(p.torsion(ss), q.torsion(ss), POSE_TOL)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=_pose, b=_pose, r=st.floats(0.5, 6.0), g=st.floats(0.1, 1.2),
       word=st.sampled_from(ap.CSC_WORDS))
def test_compiled_lift_matches_the_python_parts(a, b, r, g, word):
    """_lift_nb's table and sampler against Helix / Line3D objects from _lift."""
    from unison.planners.base import as_pose3d

    A = as_pose3d(a)
    for make in (lambda: ap.shortest(a, b, r, g), lambda: ap.path(a, b, word, r, g)):
        try:
            p = make()
        except NoPathError:
            continue
        segs = p._table  # rebuild the horizontal segments the path was lifted from
        climb = p.params["climb"]
        hsegs = []
        for row in segs.tolist():
            lh = row[11] * math.cos(climb)
            k = 0.0 if row[0] == 0.0 else row[9] / row[8]
            h = math.atan2(row[5], row[4]) if row[0] == 0.0 else row[7]
            hsegs.append((row[1], row[2], h, k, lh))
        got = ap._make(A, hsegs, climb, dict(p.params))
        ref = ap.AirplanePath._from_parts(ap._lift(A, hsegs, climb), dict(p.params))
        same_path(got, ref)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=_pose, w=_pose, b=_pose, word=st.sampled_from(ap.CSC_WORDS), r=st.floats(1.0, 8.0),
       climb_max=st.sampled_from([None, 0.3, 0.8]), wp_at=st.sampled_from(["free", "start"]))
def test_build_via_matches_the_generic_two_leg_path(a, w, b, word, r, climb_max, wp_at):
    from unison.planners import Limits
    from unison.planners.base import Family

    if wp_at == "start":
        w = a
    lim = Limits(1.0, climb_max=climb_max)
    for fo in (False, True):
        try:
            p = ap.FAMILY.build_via(a, w, b, {"word": word, "radius": r}, lim, fo)
        except NoPathError as e:
            p = str(e)
        try:
            q = Family.build_via(ap.FAMILY, a, w, b, {"word": word, "radius": r}, lim, fo)
        except NoPathError as e:
            q = str(e)
        assert isinstance(p, str) == isinstance(q, str)
        if isinstance(q, str):
            assert p == q
            continue
        same_path(p, q)
        assert p.is_flyable(lim) == q.is_flyable(lim)


def test_horizontal_shortcuts_match_dubins():
    rng = np.random.default_rng(5)
    for _ in range(500):
        a2 = (*rng.uniform(-15, 15, 2).tolist(), float(rng.uniform(-4, 4)))
        b2 = (*rng.uniform(-15, 15, 2).tolist(), float(rng.uniform(-4, 4)))
        if rng.uniform() < 0.1:
            b2 = (a2[0], a2[1], b2[2])
        r = float(rng.uniform(0.5, 5.0))
        for words in (ap.CSC_WORDS, tuple(dubins.WORDS), ("RSL", "LSR")):
            ls = dubins.lengths(a2, b2, r)
            w = min(words, key=lambda w: ls[w])
            if not math.isfinite(ls[w]):
                with pytest.raises(NoPathError, match="no horizontal Dubins path"):
                    ap._shortest_2d(a2, b2, r, words)
                continue
            # the compiled word lengths (_first_shortest) against the Python ones
            # (dubins.lengths): the same word and path to SEG_TOL, or another word
            # of a length tied within it (either is the shortest)
            p = ap._shortest_2d(a2, b2, r, words)
            q = dubins.path(a2, b2, w, radius=r)
            if p.params["word"] != w:
                assert abs(ls[p.params["word"]] - ls[w]) <= SEG_TOL * (1.0 + ls[w])
                q = dubins.path(a2, b2, p.params["word"], radius=r)
            assert geometry_gap(p, q, 17) <= SEG_TOL
            assert within(p._chain[0], q._chain[0], SEG_TOL, 1.0 + q.length)
        for w in ap.CSC_WORDS:
            try:
                q = dubins.path(a2, b2, w, radius=r)
            except NoPathError as e:
                with pytest.raises(NoPathError, match=str(e)[:30]):
                    ap._path_2d(a2, b2, w, r)
                continue
            # exact: both build the word by dubins._WORD_FN, one implementation
            p = ap._path_2d(a2, b2, w, r)
            assert p.length == q.length and np.array_equal(p._chain[0], q._chain[0])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=_pose, b=_pose, r=st.floats(0.5, 6.0), g=st.floats(0.05, 1.4),
       word=st.sampled_from(tuple(dubins.WORDS)), flat=st.booleans())
def test_low_altitude_kernel_matches_the_python_assembly(a, b, r, g, word, flat):
    """_low (word, climb and lift compiled) against _assemble on the Python 2D path;
    None exactly where the Python construction is not low altitude or has no word."""
    from unison.planners.base import as_pose3d

    if flat:
        b = (*b[:2], a[2] + 1e-3 * (b[2] - a[2]), *b[3:])
    A, B = as_pose3d(a), as_pose3d(b)
    a2, b2 = (A.x, A.y, A.heading), (B.x, B.y, B.heading)
    for words, single in (((word,), True), (ap.CSC_WORDS, False), (tuple(dubins.WORDS), False)):
        got = ap._low(A, B, r, g, words, single)
        try:
            base = ap._path_2d(a2, b2, word, r) if single else ap._shortest_2d(a2, b2, r, words)
        except NoPathError:
            assert got is None
            continue
        ref = ap._assemble(A, B, base, r, g, words)
        if ref.params["case"] != "low":
            assert got is None
            continue
        assert got is not None
        same_path(got, ap.AirplanePath._from_parts(ap._lift(A, ap._segments(base),
                                                            ref.params["climb"]), ref.params))


def test_helix_first_is_the_first_word_that_succeeds():
    found = 0
    for a2, b2, r, u in _pairs(9, 150):
        for k in (0, 1, 2):
            l2d = min(ap._word_len(ap._goal_2d(a2, b2), w, r) for w in ap.CSC_WORDS)
            target = l2d + TWO_PI * r * (k + 0.3 + 2 * u)
            ref = None
            for w in ap.CSC_WORDS:
                got = ap._helix_turns(a2, b2, w, r, target, k)
                if got is not None:
                    ref = (w, *got)
                    break
            # exact: both are the compiled scans and roots (_helix_scan,
            # _first_root_nb) on the same grid, one implementation with itself
            assert ap._helix_first(a2, b2, ap.CSC_WORDS, r, target, k) == ref
            found += ref is not None
    assert found > 100


def _pre_turn_reference(a2, b2, r, target, words, first):
    """The medium-altitude search as it was written before the compiled loop: each
    side and word in turn, scipy's brentq on the scan's sign changes."""
    betas = np.linspace(0.0, TWO_PI, ap._N_SCAN + 1)
    for side in (("R", "L") if first == "L" else ("L", "R")):
        d = ap._TURN[side]
        for w in words:
            vals = ap._pre_turn_scan(*a2, *b2, d, r, dubins.WORDS.index(w), target, betas)

            def h(beta, d=d, w=w):
                return r * beta + ap._len_2d(ap._arc_end(a2, d, r, beta), b2, w, r) - target

            for beta in ap._bracket_roots(h, betas, vals, target):
                p = dubins.path(ap._arc_end(a2, d, r, beta), b2, w, radius=r)
                seg = [(a2[0], a2[1], a2[2], d / r, r * beta)] if beta > 0.0 else []
                return seg + ap._segments(p), (side, float(beta)), w
    return None


def test_pre_turn_search_matches_the_per_word_loop():
    found = 0
    for a2, b2, r, u in _pairs(13, 150):
        for first in ("L", "R"):
            for words in (ap.CSC_WORDS, ("RSL", "LSL")):
                l2d = min(ap._word_len(ap._goal_2d(a2, b2), w, r) for w in ap.CSC_WORDS)
                target = l2d + u * TWO_PI * r
                ref = _pre_turn_reference(a2, b2, r, target, words, first)
                got = ap._pre_turn(a2, b2, r, target, words, first)
                found += ref is not None
                assert (got is None) == (ref is None)
                if got is None or got == ref:   # (the same bits on one machine)
                    continue
                # the same side and word, the same root (same_root, as above) and
                # the segments it gives to SEG_TOL; a root only one of the two
                # accepts (f within rounding of the acceptance bound) is not met
                assert got[1][0] == ref[1][0] and got[2] == ref[2]
                d, w, beta = ap._TURN[ref[1][0]], ref[2], ref[1][1]

                def h(x, d=d, w=w, r=r, a2=a2, b2=b2, target=target):
                    return r * x + ap._len_2d(ap._arc_end(a2, d, r, x), b2, w, r) - target

                betas = np.linspace(0.0, TWO_PI, ap._N_SCAN + 1)
                same_root(got[1][1], beta, h, betas, target, 1e-15 * TWO_PI)
                assert len(got[0]) == len(ref[0])
                assert within(got[0], ref[0], SEG_TOL, 1.0 + target)
    assert found > 200
