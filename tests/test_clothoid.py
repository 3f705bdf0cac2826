"""Tests of the clothoid (CC) family against independent computations: closed forms,
mpmath / scipy quadrature, pyclothoids (Bertolazzi-Frego), and a Dubins CSC length
written here from the formula in curves.md."""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pyclothoids import Clothoid
from scipy.integrate import quad
from scipy.special import fresnel
from unison.planners import clothoid as C
from unison.planners.base import Limits, NoPathError, PiecewisePath

WORDS = ("LSL", "LSR", "RSL", "RSR")
ALL = WORDS + ("LRL", "RLR")
TURN = {"L": 1, "R": -1}


def angle_err(a, b):
    return abs(math.remainder(a - b, 2 * math.pi))


def pose_err(p, q):
    return max(abs(p[0] - q[0]), abs(p[1] - q[1]), angle_err(p[2], q[2]))


def random_pairs(n, seed, span=20.0):
    rng = np.random.default_rng(seed)
    a = np.column_stack([rng.uniform(-span, span, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    b = np.column_stack([rng.uniform(-span, span, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    return a, b


def dubins_csc(p0, p1, word, r):
    """Plain Dubins CSC length (curves.md), None where the word does not exist."""
    s0, s1 = TURN[word[0]], TURN[word[2]]
    c0 = np.array([p0[0] - s0 * r * math.sin(p0[2]), p0[1] + s0 * r * math.cos(p0[2])])
    c1 = np.array([p1[0] - s1 * r * math.sin(p1[2]), p1[1] + s1 * r * math.cos(p1[2])])
    v = c1 - c0
    d2 = float(v @ v)
    k = s1 * r - s0 * r
    if d2 < k * k:
        return None
    ln = math.sqrt(d2 - k * k)
    th = math.atan2(v[1], v[0]) - math.atan2(k, ln)
    a0 = (s0 * (th - p0[2])) % (2 * math.pi)
    a1 = (s1 * (p1[2] - th)) % (2 * math.pi)
    return r * a0 + ln + r * a1, a0, a1


# --------------------------------------------------------------------------- segments


def test_fresnel_reference_value():
    seg = C.ClothoidSegment((0.0, 0.0, 0.0), 0.0, 0.3, 2.5)
    end = seg.pose(2.5)[0]
    assert abs(end[0] - 2.289034954265521) < 1e-14
    assert abs(end[1] - 0.733554629661280) < 1e-14
    assert abs(end[2] - 0.3 * 2.5**2 / 2) < 1e-15


def _mp_unit_integral(a, b):
    """int_0^1 exp(i (b u + a u^2 / 2)) du in 80-digit arithmetic: the Fresnel
    closed form loses about log10(b^2 / a) digits, which 80 digits absorb."""
    with mp.workdps(80):
        a, b = mp.mpf(a), mp.mpf(b)
        if a == 0:
            return complex(mp.mpf(1) if b == 0 else (mp.expj(b) - 1) / (1j * b))
        sgn = 1 if a > 0 else -1
        a, b = abs(a), b * sgn
        sc = mp.sqrt(a / mp.pi)
        e = lambda z: mp.fresnelc(z) + 1j * mp.fresnels(z)  # noqa: E731
        val = mp.sqrt(mp.pi / a) * mp.expj(-b * b / (2 * a)) * (e((1 + b / a) * sc)
                                                               - e(b / a * sc))
        return complex(val if sgn > 0 else mp.conj(val))


def test_mp_reference_against_quadrature():
    # the high-precision reference itself, against mpmath quadrature on two cases
    for a, b in ((0.7, 3.0), (-20.0, 5.0)):
        with mp.workdps(25):
            q = mp.quad(lambda t, a=a, b=b: mp.expj(b * t + a * t * t / 2), mp.linspace(0, 1, 8))
        assert abs(complex(q) - _mp_unit_integral(a, b)) < 1e-15


@pytest.mark.parametrize("a", [0.0, 1e-9, -1e-4, 0.5, 1.0, -1.0, 1.0001, 3.0, -40.0, 500.0])
@pytest.mark.parametrize("b", [0.0, 1e-7, 3.0, -31.9, 32.1, 80.0, -250.0])
def test_unit_integral_against_mpmath(a, b):
    # Covers the three regimes (quadrature, series in a, completed square) and their
    # boundaries; the error allowance grows as eps * b^2 / a only in the last one.
    got = complex(C._unit_integral(np.array([a]), np.array([b]))[0])
    ref = _mp_unit_integral(a, b)
    tol = 1e-14 + (4e-16 * b * b / abs(a) if abs(a) > 1 else 0.0)
    assert abs(got - ref) <= tol


SEGMENTS = [
    (1.0, -2.0, 0.3, 0.0, 0.3, 2.5),
    (0.0, 0.0, 0.0, 1.0, -1.0, 1.0),      # curvature to zero
    (3.0, 1.0, -2.0, -0.5, 0.2, 10.0),    # through an inflection point
    (0.0, 0.0, 1.0, 2.0, 1e-7, 30.0),     # nearly an arc, many radians
    (0.0, 0.0, 0.5, 0.0, 1e-10, 5.0),     # nearly a line
    (-4.0, 2.0, 2.0, 0.3, -0.05, 20.0),
    (0.0, 0.0, 0.0, 5.0, 40.0, 0.5),      # sharp
    (0.0, 0.0, 0.3, 2.0, 0.01, 10.0),     # either side of the completed-square bound
    (0.0, 0.0, 0.3, 2.3, -0.01, 10.0),
    (1.0, 1.0, -0.3, -1.0, 1e-300, 3.0),  # sharpness underflowing
]


@pytest.mark.parametrize("x0,y0,th0,k0,dk,length", SEGMENTS)
def test_segment_against_pyclothoids(x0, y0, th0, k0, dk, length):
    seg = C.ClothoidSegment((x0, y0, th0), k0, dk, length)
    ref = Clothoid.StandardParams(x0, y0, th0, k0, dk, length)
    s = np.linspace(0.0, length, 41)
    got = seg.pose(s)
    for i, si in enumerate(s):
        assert abs(got[i, 0] - ref.X(si)) < 1e-12 * max(1.0, length)
        assert abs(got[i, 1] - ref.Y(si)) < 1e-12 * max(1.0, length)
        assert angle_err(got[i, 2], ref.Theta(si)) < 1e-12
    assert np.allclose(seg.curvature(s), k0 + dk * s, rtol=0, atol=1e-14)


@pytest.mark.parametrize("x0,y0,th0,k0,dk,length", SEGMENTS)
def test_segment_against_heading_quadrature(x0, y0, th0, k0, dk, length):
    seg = C.ClothoidSegment((x0, y0, th0), k0, dk, length)
    theta = lambda t: th0 + k0 * t + 0.5 * dk * t * t  # noqa: E731
    for s in (0.0, 0.37 * length, length):
        x = x0 + quad(lambda t: math.cos(theta(t)), 0.0, s, limit=500, epsabs=1e-14)[0]
        y = y0 + quad(lambda t: math.sin(theta(t)), 0.0, s, limit=500, epsabs=1e-14)[0]
        p = seg.pose(s)[0]
        assert abs(p[0] - x) < 1e-11 and abs(p[1] - y) < 1e-11


def test_zero_sharpness_segment_is_arc_and_line():
    x0, y0, th0, k, s = 1.0, 2.0, 0.7, 0.4, np.linspace(0, 12, 25)
    p = C.ClothoidSegment((x0, y0, th0), k, 0.0, 12.0).pose(s)
    ax = x0 + (np.sin(th0 + k * s) - math.sin(th0)) / k
    ay = y0 - (np.cos(th0 + k * s) - math.cos(th0)) / k
    assert np.allclose(p[:, 0], ax, atol=1e-13) and np.allclose(p[:, 1], ay, atol=1e-13)
    q = C.ClothoidSegment((x0, y0, th0), 0.0, 0.0, 12.0).pose(s)
    assert np.allclose(q[:, 0], x0 + s * math.cos(th0), atol=1e-13)
    assert np.allclose(q[:, 1], y0 + s * math.sin(th0), atol=1e-13)
    assert np.allclose(q[:, 2], th0, atol=0)


@pytest.mark.parametrize("k0,dk,length", [(0.5, -0.3, 3.0), (-1.0, 0.1, 4.0), (0.0, 2.0, 1.0)])
def test_segment_max_curvature_exact(k0, dk, length):
    seg = C.ClothoidSegment((0, 0, 0), k0, dk, length)
    sampled = np.max(np.abs(k0 + dk * np.linspace(0, length, 10001)))
    assert abs(seg.max_curvature - sampled) < 1e-12


# --------------------------------------------------------------------------- CC circle


def test_cc_circle_constants_k1_s1():
    cc = C.cc_circle(1.0, 1.0)
    assert abs(cc.x - 0.495862149596) < 1e-12
    assert abs(cc.y - 1.041296609266) < 1e-12
    assert abs(cc.radius - 1.153333386264) < 1e-12
    assert abs(cc.mu - 0.444424393292) < 1e-12
    assert cc.lc == 1.0 and cc.dc == 0.5


@pytest.mark.parametrize("k,sig", [(1.0, 1.0), (0.5, 2.0), (2.0, 0.9)])
def test_cc_circle_against_integrated_clothoid(k, sig):
    # The centre is the turn-in clothoid's end point plus 1/k along its normal;
    # the end point by quadrature of the heading sigma s^2 / 2.
    lc = k / sig
    xe = quad(lambda t: math.cos(0.5 * sig * t * t), 0, lc, epsabs=1e-15)[0]
    ye = quad(lambda t: math.sin(0.5 * sig * t * t), 0, lc, epsabs=1e-15)[0]
    dc = 0.5 * k * lc
    ox, oy = xe - math.sin(dc) / k, ye + math.cos(dc) / k
    cc = C.cc_circle(k, sig)
    assert abs(cc.x - ox) < 1e-13 and abs(cc.y - oy) < 1e-13
    assert abs(cc.radius * math.sin(cc.mu) - ox) < 1e-13
    assert abs(cc.radius * math.cos(cc.mu) - oy) < 1e-13


@pytest.mark.parametrize("k,sig", [(1.0, 1.0), (0.5, 0.1), (2.0, 3.0)])
@pytest.mark.parametrize("frac", [0.0, 1e-3, 0.3, 0.999999, 1.0, 1.000001, 1.7, 2.9])
def test_turn_ends_on_cc_circle_with_tilt_mu(k, sig, frac):
    # Every turn (small, limit, regular) of a left turn from the origin must end on
    # the CC circle |p - Omega| = R, with its heading tilted mu outward from the
    # circle's tangent and turned by exactly delta.
    cc = C.cc_circle(k, sig)
    delta = min(frac * 2 * cc.dc, 6.2) if frac > 0 else 1e-9   # below a full turn
    parts = C._turn(C.Pose2D(0.0, 0.0, 0.0), 1, delta, cc)
    x, y, th = parts[-1].pose(parts[-1].length)[0]
    assert abs(th - delta) < 1e-12
    rx, ry = x - cc.x, y - cc.y
    assert abs(math.hypot(rx, ry) - cc.radius) < 1e-12
    tx, ty = -ry, rx  # CCW tangent
    tilt = math.atan2(tx * math.sin(th) - ty * math.cos(th),
                      tx * math.cos(th) + ty * math.sin(th))
    assert abs(tilt + cc.mu) < 1e-11   # heading rotated clockwise from the tangent


def test_small_turn_joins_regular_turn_continuously():
    cc = C.cc_circle(1.0, 1.0)
    below = C._turn(C.Pose2D(0, 0, 0), -1, 2 * cc.dc * (1 - 1e-10), cc)
    above = C._turn(C.Pose2D(0, 0, 0), -1, 2 * cc.dc * (1 + 1e-10), cc)
    assert len(below) == 2 and len(above) == 3
    lb, la = sum(p.length for p in below), sum(p.length for p in above)
    assert abs(lb - la) < 1e-8
    eb, ea = below[-1].pose(below[-1].length)[0], above[-1].pose(above[-1].length)[0]
    assert pose_err(eb, ea) < 1e-8
    # the regular turn's length is delta / k + k / sigma (curves.md)
    assert la == pytest.approx(2 * cc.dc * (1 + 1e-10) / cc.kappa + cc.lc, rel=1e-14)


# --------------------------------------------------------------------------- words

SETTINGS = [(1.0, 1.0), (0.5, 0.1), (2.0, 10.0), (1.0, 0.3), (0.2, 5.0)]


def span_for(word, k, sig):
    """Pose spread at which ``word`` exists often: CCC needs the outer CC circles
    within 4 R of each other."""
    return 20.0 if "S" in word else 2.0 * C.cc_circle(k, sig).radius


@pytest.mark.parametrize("k,sig", SETTINGS)
@pytest.mark.parametrize("word", ALL)
def test_endpoint_closure_random(word, k, sig):
    a, b = random_pairs(100, seed=sum(map(ord, word)) + int(100 * k + 7 * sig),
                        span=span_for(word, k, sig))
    built = 0
    for p0, p1 in zip(a, b):
        try:
            p = C.path(p0, p1, word, k, sig)
        except NoPathError:
            continue
        built += 1
        assert pose_err(p.pose(0.0)[0], p0) < 1e-12
        assert pose_err(p.pose(p.length)[0], p1) <= 1e-9
    assert built > 30


@pytest.mark.parametrize("scale", [1e-3, 1e4])
def test_closure_is_scale_invariant(scale):
    # Lengths scale by c when positions do and kappa, sigma by 1/c, 1/c^2.
    a, b = random_pairs(40, seed=13)
    for w in WORDS:
        for p0, p1 in zip(a, b):
            q0 = (p0[0] * scale + 3 * scale, p0[1] * scale, p0[2])
            q1 = (p1[0] * scale + 3 * scale, p1[1] * scale, p1[2])
            try:
                ref = C.path(p0, p1, w, 1.0, 1.0)
            except NoPathError:
                with pytest.raises(NoPathError):
                    C.path(q0, q1, w, 1.0 / scale, 1.0 / scale**2)
                continue
            p = C.path(q0, q1, w, 1.0 / scale, 1.0 / scale**2)
            assert p.length == pytest.approx(ref.length * scale, rel=1e-11)
            e = p.end
            assert max(abs(e[0] - q1[0]), abs(e[1] - q1[1])) <= 1e-12 * p.length
            assert angle_err(e[2], q1[2]) < 1e-11


def test_quadrature_regime_on_many_poses():
    # a nearly-circular clothoid evaluated at many arc lengths at once (chunked)
    seg = C.ClothoidSegment((0.0, 0.0, 0.0), 2.0, 1e-6, 15.0)
    s = np.linspace(0, 15.0, 10007)
    p = seg.pose(s)
    ref = Clothoid.StandardParams(0.0, 0.0, 0.0, 2.0, 1e-6, 15.0)
    for i in range(0, s.size, 997):
        assert abs(p[i, 0] - ref.X(s[i])) < 1e-12 and abs(p[i, 1] - ref.Y(s[i])) < 1e-12


@pytest.mark.parametrize("word", ALL)
def test_chain_through_pyclothoids_closes(word):
    # Rebuild the path by chaining pyclothoids pieces with the same (k0, dk, L):
    # an independent integration of the whole word.
    a, b = random_pairs(30, seed=7, span=span_for(word, 1.0, 0.7))
    for p0, p1 in zip(a, b):
        try:
            p = C.path(p0, p1, word, 1.0, 0.7)
        except NoPathError:
            continue
        x, y, th = p0
        for part in p.parts:
            c = Clothoid.StandardParams(x, y, th, part.k0, part.sigma, part.length)
            x, y, th = c.X(part.length), c.Y(part.length), c.Theta(part.length)
        assert pose_err((x, y, th), p1) < 1e-9


@pytest.mark.parametrize("k,sig", SETTINGS)
def test_curvature_continuous_and_bounded(k, sig):
    for word in ALL:
        a, b = random_pairs(20, seed=11, span=span_for(word, k, sig))
        for p0, p1 in zip(a, b):
            try:
                p = C.path(p0, p1, word, k, sig)
            except NoPathError:
                continue
            assert abs(p.curvature(0.0)[0]) < 1e-15
            assert abs(p.curvature(p.length)[0]) < 1e-12
            h = 1e-7
            for j in p._cum[1:-1]:
                before, after = p.curvature([j - h, j + h])
                assert abs(after - before) <= 2 * h * sig * (1 + 1e-6) + 1e-12
                pb, pa = p.pose([j - h, j + h])
                assert math.hypot(pa[0] - pb[0], pa[1] - pb[1]) < 2.1 * h
            s = np.linspace(0, p.length, 4001)
            kap = p.curvature(s)
            assert np.max(np.abs(kap)) <= k * (1 + 1e-12)
            assert p.max_curvature <= k * (1 + 1e-12)
            assert np.max(np.abs(np.diff(kap) / np.diff(s))) <= sig * (1 + 1e-6)
            for part in p.parts:
                assert abs(part.sigma) <= sig * (1 + 1e-12)


def polyline_length(p, n):
    xy = p.positions(np.linspace(0, p.length, n))
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


@pytest.mark.parametrize("k,sig", [(1.0, 1.0), (0.5, 0.1), (1.0, 0.3)])
def test_length_against_sampled_positions(k, sig):
    for word in ALL:
        a, b = random_pairs(5, seed=3, span=span_for(word, k, sig))
        for p0, p1 in zip(a, b):
            try:
                p = C.path(p0, p1, word, k, sig)
            except NoPathError:
                continue
            # Polyline length on a dense grid, Richardson-extrapolated (error O(h^2)).
            est = (4 * polyline_length(p, 20001) - polyline_length(p, 10001)) / 3
            assert abs(est - p.length) <= 1e-9 * p.length
            # and the heading change equals the integral of the curvature (the joints
            # as break points: the curvature has kinks there)
            turn = quad(lambda s: p.curvature(s)[0], 0, p.length,  # noqa: B023
                        points=p._cum[1:-1], limit=200, epsabs=1e-12)[0]
            signs = [TURN[c] for c in word if c != "S"]
            expected = sum(sg * d for sg, d in zip(signs, p.params["deflections"]))
            assert abs(turn - expected) < 1e-9


@pytest.mark.parametrize("word", WORDS)
def test_large_sharpness_tends_to_dubins(word):
    a, b = random_pairs(60, seed=5)
    r = 1.5
    compared = 0
    for p0, p1 in zip(a, b):
        ref = dubins_csc(p0, p1, word, r)
        if ref is None or min(ref[1], ref[2], 2 * math.pi - ref[1], 2 * math.pi - ref[2]) < 1e-2:
            continue
        errs = []
        for sig in (1e2, 1e4, 1e6):
            try:
                errs.append(abs(C.path(p0, p1, word, 1 / r, sig).length - ref[0]))
            except NoPathError:
                errs.append(None)
        if None in errs:
            continue
        compared += 1
        # the clothoids add lc = k / sigma per turn, minus what they cut from the arc
        assert errs[2] < 1e-5
        assert errs[2] <= errs[1] <= errs[0] + 1e-12
    assert compared > 20


def dubins_ccc(p0, p1, word, r):
    """Plain Dubins CCC length, written from the geometry: outer circle centres,
    middle centre 2 r from both (either side), tangent points at the midpoints."""
    s = TURN[word[0]]
    c0 = np.array([p0[0] - s * r * math.sin(p0[2]), p0[1] + s * r * math.cos(p0[2])])
    c1 = np.array([p1[0] - s * r * math.sin(p1[2]), p1[1] + s * r * math.cos(p1[2])])
    v = c1 - c0
    d = math.hypot(*v)
    if d > 4 * r:
        return None
    best = None
    for side in (1, -1):
        ang = math.atan2(v[1], v[0]) + side * math.acos(d / (4 * r))
        m = c0 + 2 * r * np.array([math.cos(ang), math.sin(ang)])
        h1 = math.atan2(*(m - c0)[::-1]) + s * math.pi / 2   # heading at first tangency
        h2 = math.atan2(*(c1 - m)[::-1]) - s * math.pi / 2
        arcs = [(s * (h1 - p0[2])) % (2 * math.pi), (-s * (h2 - h1)) % (2 * math.pi),
                (s * (p1[2] - h2)) % (2 * math.pi)]
        total = r * sum(arcs)
        if best is None or total < best[0]:
            best = (total, arcs)
    return best


@pytest.mark.parametrize("word", ["LRL", "RLR"])
def test_ccc_large_sharpness_tends_to_dubins(word):
    r = 1.0
    a, b = random_pairs(80, seed=17, span=2.0)
    compared = 0
    for p0, p1 in zip(a, b):
        ref = dubins_ccc(p0, p1, word, r)
        if ref is None or min(min(x, 2 * math.pi - x) for x in ref[1]) < 1e-2:
            continue
        try:
            got = C.path(p0, p1, word, 1 / r, 1e6).length
        except NoPathError:
            continue
        compared += 1
        assert abs(got - ref[0]) < 1e-5
    assert compared > 20


def test_shortest_with_ccc_words_never_longer():
    a, b = random_pairs(40, seed=19, span=3.0)
    for p0, p1 in zip(a, b):
        csc = C.shortest(p0, p1, 1.0, 1.0, words=C.WORDS)
        both = C.shortest(p0, p1, 1.0, 1.0)
        assert both.length <= csc.length * (1 + 1e-12)
        assert pose_err(both.end, p1) < 1e-9


def test_shortest_is_min_over_words_and_batch_lengths_agree():
    a, b = random_pairs(40, seed=9)
    k, sig = 1.0, 0.8
    batch = {w: C.lengths(a, b, w, k, sig) for w in ALL}
    batch_best = C.shortest_lengths(a, b, k, sig)
    for i, (p0, p1) in enumerate(zip(a, b)):
        per_word = {}
        for w in ALL:
            try:
                per_word[w] = C.path(p0, p1, w, k, sig).length
            except NoPathError:
                per_word[w] = math.inf
            assert batch[w][i] == pytest.approx(per_word[w], rel=1e-12) or (
                math.isinf(batch[w][i]) and math.isinf(per_word[w]))
        best = C.shortest(p0, p1, k, sig)
        assert best.length == pytest.approx(min(per_word.values()), rel=1e-12)
        assert best.length == pytest.approx(batch_best[i], rel=1e-12)
        assert best.kind == "clothoid" and isinstance(best, PiecewisePath)
        assert set(best.params) >= {"word", "kappa", "sigma", "radius"}
        assert best.params["radius"] == 1 / k and best.params["sigma"] == sig


def test_straight_ahead_is_all_straight():
    cc = C.cc_circle(1.0, 1.0)
    p = C.path((0, 0, 0), (10.0, 0.0, 0.0), "LSL", 1.0, 1.0)
    assert p.length == pytest.approx(10.0, abs=1e-12)
    assert 4 * cc.x < 10.0
    assert p.max_curvature == 0.0


def _d1(a):
    s, c = fresnel(math.sqrt(2 * a / math.pi))
    return math.cos(a) * c + math.sin(a) * s


def test_small_turn_beyond_d1_zero_is_rejected():
    # kappa^2 / sigma = 5 > 4.595: dc = 2.5, so a deflection in [4.595, 5) needs a
    # small turn with D1(delta/2) < 0, which does not exist.
    k, sig = 1.0, 0.2
    assert _d1(4.8 / 2) < 0 < _d1(4.5 / 2)
    far = 1e3
    for phi, exists in ((4.8, False), (4.5, True), (5.3, True)):
        goal = (far * math.cos(phi), far * math.sin(phi), phi)
        if exists:
            p = C.path((0, 0, 0), goal, "LSL", k, sig)
            assert pose_err(p.end, goal) < 1e-9
        else:
            with pytest.raises(NoPathError, match="D1"):
                C.path((0, 0, 0), goal, "LSL", k, sig)


def test_coincident_and_opposite_poses():
    for goal in ((0, 0, 0), (0, 0, math.pi), (1e-13, 0, 0), (0, 1e-9, 1e-12)):
        p = C.shortest((0, 0, 0), goal, 1.0, 1.0)
        assert pose_err(p.end, goal) < 1e-9
        assert np.all(np.isfinite(p.pose(p.grid(50))))


# --------------------------------------------------------------------------- properties

coord = st.floats(-50, 50, allow_nan=False)
ang = st.floats(-10, 10, allow_nan=False)
special = st.sampled_from([0.0, 1e-12, -1e-12, math.pi, -math.pi, math.pi / 2, 2 * math.pi])


@st.composite
def pose_pairs(draw):
    p0 = (draw(coord), draw(coord), draw(st.one_of(ang, special)))
    kind = draw(st.sampled_from(["random", "same", "near", "collinear", "opposite"]))
    if kind == "random":
        p1 = (draw(coord), draw(coord), draw(st.one_of(ang, special)))
    elif kind == "same":
        p1 = p0
    elif kind == "near":
        e = draw(st.floats(-1e-6, 1e-6))
        p1 = (p0[0] + e, p0[1] - e, p0[2] + draw(st.one_of(special, st.floats(-1e-6, 1e-6))))
    elif kind == "collinear":
        d = draw(st.floats(-30, 30))
        p1 = (p0[0] + d * math.cos(p0[2]), p0[1] + d * math.sin(p0[2]), p0[2])
    else:
        p1 = (p0[0], p0[1], p0[2] + math.pi)
    return p0, p1


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pose_pairs(), st.sampled_from(ALL), st.floats(0.05, 5), st.floats(0.01, 100))
def test_property_closure_or_nopath(pair, word, k, sig):
    p0, p1 = pair
    try:
        p = C.path(p0, p1, word, k, sig)
    except NoPathError:
        assert math.isinf(C.lengths(p0, p1, word, k, sig)[0])
        return
    assert math.isfinite(p.length) and p.length >= 0
    poses = p.pose(p.grid(64))
    assert np.all(np.isfinite(poses))
    assert np.all(np.isfinite(p.curvature(p.grid(64))))
    assert pose_err(p.end, p1) <= 1e-9 * max(1.0, p.length)
    assert p.max_curvature <= k * (1 + 1e-9)


# --------------------------------------------------------------------------- family


def test_family_interface():
    lim = Limits(kappa_max=0.5)
    f = C.FAMILY
    assert f.name == "clothoid" and f.dim == 2 and f.words == ALL
    assert f.param_names == ("radius",)
    assert f.param_bounds(lim) == {"radius": (2.0, lim.radius_max)}
    p = f.build((0, 0, 0), (20, 10, 1), {"word": "RSL", "radius": 3.0}, lim)
    assert p.params["word"] == "RSL" and p.params["radius"] == pytest.approx(3.0)
    assert p.params["sigma"] == lim.sigma_max
    assert p.is_flyable(lim)
    s = f.shortest((0, 0, 0), (20, 10, 1), lim)
    assert s.params["kappa"] == 0.5 and s.length <= p.length


def test_family_lengthen_hits_target():
    lim = Limits(kappa_max=1.0)
    a, b = random_pairs(40, seed=21)
    rng = np.random.default_rng(2)
    reached = 0
    for p0, p1 in zip(a, b):
        base = C.FAMILY.shortest(p0, p1, lim).length
        target = base * rng.uniform(1.0, 1.8)
        try:
            p = C.FAMILY.lengthen(p0, p1, target, lim)
        except NoPathError:
            continue
        reached += 1
        assert abs(p.length - target) <= 1e-9 * target
        assert p.is_flyable(lim)
        assert lim.r_min * (1 - 1e-12) <= p.params["radius"] <= lim.radius_max * (1 + 1e-12)
        assert max(abs(q.sigma) for q in p.parts) <= lim.sigma_max * (1 + 1e-12)
        assert pose_err(p.end, p1) <= 1e-9
    assert reached >= 30


def test_family_lengthen_picks_smallest_reaching_radius():
    # Property of the search: on a dense radius scan no word reaches the target
    # continuously at a clearly smaller radius than the one returned.
    lim = Limits(kappa_max=1.0)
    radii = np.geomspace(lim.r_min, lim.radius_max, 4001)
    a, b = random_pairs(25, seed=33)
    rng = np.random.default_rng(4)
    for p0, p1 in zip(a, b):
        target = C.FAMILY.shortest(p0, p1, lim).length * rng.uniform(1.0, 2.0)
        try:
            r = C.FAMILY.lengthen(p0, p1, target, lim).params["radius"]
        except NoPathError:
            r = math.inf
        for w in WORDS:
            f = C.lengths(p0, p1, w, 1 / radii, lim.sigma_max) - target
            fin = np.isfinite(f[:-1]) & np.isfinite(f[1:])
            g = np.where(np.isfinite(f), f, 0.0)
            fin &= np.abs(np.diff(g)) < 0.05 * target  # no wrap (L jumps ~ 2 pi r)
            hit = np.flatnonzero(fin & (f[:-1] * f[1:] <= 0))
            if hit.size:
                assert radii[hit[0]] >= r * (1 - 2e-3)


def test_family_lengthen_unreachable():
    lim = Limits(kappa_max=1.0)
    base = C.FAMILY.shortest((0, 0, 0), (20, 5, 0.5), lim).length
    with pytest.raises(NoPathError):
        C.FAMILY.lengthen((0, 0, 0), (20, 5, 0.5), 0.5 * base, lim)
    with pytest.raises(NoPathError):
        C.FAMILY.lengthen((0, 0, 0), (20, 5, 0.5), 1e4 * base, lim)


def test_family_lengthen_with_small_turns_beats_bisection_pitfall():
    # A goal nearly straight ahead: both turns small over much of the radius range,
    # where L(r) is not monotone; the result must still hit the target exactly.
    lim = Limits(kappa_max=1.0)
    p0, p1 = (0, 0, 0), (12.0, 1.0, 0.1)
    base = C.FAMILY.shortest(p0, p1, lim).length
    for factor in (1.0001, 1.001, 1.01):
        try:
            p = C.FAMILY.lengthen(p0, p1, base * factor, lim)
        except NoPathError:
            continue
        assert abs(p.length - base * factor) <= 1e-9 * base * factor


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("call,name", [
    (lambda: C.path((0, 0, 0), (1, 1, 0), "LSS", 1, 1), "word"),
    (lambda: C.shortest((0, 0, 0), (1, 1, 0), 1, 1, words="LSL"), "words"),
    (lambda: C.path((0, 0, 0), (1, 1, 0), "LSL", 0.0, 1), "kappa"),
    (lambda: C.path((0, 0, 0), (1, 1, 0), "LSL", 1, -1), "sigma"),
    (lambda: C.path((0, 0), (1, 1, 0), "LSL", 1, 1), "start"),
    (lambda: C.path((0, 0, 0), (1, math.nan, 0), "LSL", 1, 1), "goal"),
    (lambda: C.shortest((0, 0, 0), (1, 1, 0), math.inf, 1), "kappa_max"),
    (lambda: C.shortest((0, 0, 0), (1, 1, 0), 1, "x"), "sigma_max"),
    (lambda: C.cc_circle(-1, 1), "kappa"),
    (lambda: C.ClothoidSegment((0, 0, 0), 0, 1, -1), "length"),
    (lambda: C.ClothoidSegment((0, 0, 0), math.nan, 1, 1), "k0"),
    (lambda: C.ClothoidSegment((0, 0, 0), 0, math.inf, 1), "sigma"),
    (lambda: C.ClothoidSegment((0, 0), 0, 1, 1), "start_pose"),
    (lambda: C.lengths(np.zeros((3, 2)), (1, 1, 0), "LSL", 1, 1), "starts"),
    (lambda: C.lengths((0, 0, 0), (1, 1, 0), "LSL", [1, -1], 1), "kappa"),
    (lambda: C.FAMILY.build((0, 0, 0), (9, 9, 0), {"word": "LSL", "radius": 0.5},
                            Limits(1.0)), "radius"),
    (lambda: C.FAMILY.build((0, 0, 0), (9, 9, 0), {"radius": 2.0}, Limits(1.0)), "word"),
    (lambda: C.FAMILY.build((0, 0, 0), (9, 9, 0), {"word": "XYZ", "radius": 2.0},
                            Limits(1.0)), "word"),
    (lambda: C.FAMILY.lengthen((0, 0, 0), (9, 9, 0), -3.0, Limits(1.0)), "length"),
    (lambda: C.FAMILY.lengthen((0, 0, 0), (9, 9, 0), 30.0, Limits(1.0), rtol=0), "rtol"),
])
def test_bad_input_names_argument(call, name):
    with pytest.raises(ValueError, match=name) as exc:
        call()
    assert not isinstance(exc.value, NoPathError)


def test_path_clips_and_rejects_nonfinite_s():
    p = C.path((0, 0, 0), (10, 4, 1), "LSL", 1.0, 1.0)
    assert np.allclose(p.pose([-1.0, p.length + 5]), p.pose([0.0, p.length]))
    with pytest.raises(ValueError, match="s must"):
        p.pose([math.nan])
