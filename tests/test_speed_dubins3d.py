"""The compiled 3D Dubins construction against the Python one it replaces.

``path``, ``shortest`` and ``Dubins3DFamily.build_via`` run one compiled call per
leg; ``_path_py`` / ``_shortest_py`` (the initial-arc candidates, the plane by
normal of cross products and the parts built in Python, the construction checked in
tests/test_dubins3d.py) and the generic ``Family.build_via`` are the references.
Same existence decision and the same path as geometry (tests/geometry.py), to a
tolerance: the compiled 3-vector dot product always fuses its multiply-adds,
numpy's BLAS does or does not depending on the CPU, so the floats differ in the
last bits on some machines, and where two candidates or words tie, or the plane is
vertical (its "upwards" orientation, hence which side is L, decided by the sign
of a rounding error), either may be returned.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from geometry import EPS, geometry_gap, is_path_between, significant_max_curvature
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from unison.planners import Limits, NoPathError
from unison.planners import dubins3d as d3
from unison.planners.base import Family
from unison.planners.kernels import hypot_nb

_coord = st.floats(-40, 40, allow_nan=False)
_head = st.floats(-4, 4, allow_nan=False)
_climb = st.sampled_from([0.0, 0.3, -0.3, 1.5, -1.5]) | st.floats(-1.55, 1.55)
_pose = st.tuples(_coord, _coord, _coord, _head, _climb)


def close(x, y, tol=1e-12) -> bool:
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return x.shape == y.shape and bool(np.all(np.abs(x - y) <= tol * (1.0 + np.abs(y))))


# The construction's square roots (acos of the coplanarity condition, the 2D words'
# sqrt(d^2 - 4 r^2)) turn a last-bit difference of their argument into one of
# sqrt(eps) ~ 1.5e-8 relative where their argument is at a double root (tangent
# initial arcs, words at the edge of existence); elsewhere the two agree to ~1e-13.
TOL = 8.0 * math.sqrt(EPS)
MIRROR = {"LSL": "RSR", "RSR": "LSL", "LSR": "RSL", "RSL": "LSR", "LRL": "RLR", "RLR": "LRL"}


def same_params(p: dict, q: dict) -> None:
    """The same path's params. Not compared: the initial-arc normal and branch key
    (where the chord is zero or along the tangent the normal's sign is that of a
    rounding error, which relabels the same candidates) and the word (words whose
    arcs have rounding length are one curve: a zero-length LSL is an LSR)."""
    assert p.keys() == q.keys()
    assert p["radius"] == q["radius"] and p["radii"] == q["radii"]
    for k in ("initial_angle", "length_2d", "max_climb"):
        assert abs(p[k] - q[k]) <= TOL * (1.0 + abs(q[k])), k


def same_path(p, q) -> None:
    """The same curve (length, sampled positions, tangents and curvature) and the
    same params, to TOL; the part types are not compared, a zero-length part is a
    Line3D or an Arc3D by rounding."""
    assert geometry_gap(p, q, 33) <= TOL
    same_params(p.params, q.params)
    kp, kq = significant_max_curvature(p, TOL), significant_max_curvature(q, TOL)
    assert abs(kp - kq) <= TOL * kq
    assert abs(p.max_climb - q.max_climb) <= TOL * (1.0 + q.max_climb)
    assert p.max_torsion == q.max_torsion == 0.0


def same_or_tied(p, q, a, b, r_min, mirror=None) -> None:
    """``p`` is the reference ``q`` (same_path), or the two tie: two candidates or
    words of one length (either is the answer: then ``p`` must be a valid path of
    that length), or a vertical plane whose orientation rounding decided, where
    ``p`` is the reference's path of the ``mirror`` word."""
    if geometry_gap(p, q, 33) <= TOL:
        same_path(p, q)
        return
    if mirror is not None and abs(q.params["plane_normal"][2]) <= TOL:
        q = mirror
        if geometry_gap(p, q, 33) <= TOL:
            assert p.params["length_2d"] == pytest.approx(q.params["length_2d"], rel=TOL)
            return
    assert abs(p.length - q.length) <= TOL * max(1.0, q.length)
    assert is_path_between(p, a, b, r_min, TOL)


def outcome(f, *args, **kw):
    try:
        return f(*args, **kw)
    except NoPathError as e:
        return str(e)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=_pose, b=_pose, word=st.sampled_from(("LSL", "RSR", "LSR", "RSL", "LRL", "RLR")),
       r=st.floats(0.3, 30), same_pos=st.booleans())
def test_path_matches_the_python_construction(a, b, word, r, same_pos):
    if same_pos:
        b = (*a[:3], *b[3:])
    p, q = outcome(d3.path, a, b, word, r), outcome(d3._path_py, a, b, word, r)
    assert type(p) is type(q)
    if isinstance(q, str):
        assert p == q
    else:
        same_or_tied(p, q, a, b, r, outcome(d3._path_py, a, b, MIRROR[word], r))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=_pose, b=_pose, r=st.floats(0.3, 30),
       words=st.sampled_from([None, d3.CSC_WORDS, ("RSL",), ("LRL", "LSL")]))
# one position, climbs apart: a vertical plane, whose orientation rounding decides
@example(a=(0.0, 0.0, 0.0, 3.2109375, 0.3), b=(0.0, 0.0, 0.0, 3.2109375, 0.0), r=1.0,
         words=("LRL", "LSL"))
def test_shortest_matches_the_python_construction(a, b, r, words):
    p, q = outcome(d3.shortest, a, b, r, words), outcome(d3._shortest_py, a, b, r, words)
    assert type(p) is type(q)
    if isinstance(q, str):
        assert p == q
    else:
        # in a vertical plane left and right swap with the normal's sign: a subset
        # of the words may then be answered by the reference's mirrored subset
        mirror = None
        if words is not None:
            mirror = outcome(d3._shortest_py, a, b, r, tuple(MIRROR[w] for w in words))
            mirror = None if isinstance(mirror, str) else mirror
        same_or_tied(p, q, a, b, r, mirror)


def test_random_pairs_hold_the_same_part_tables():
    """Away from ties (random poses), the same parts row for row, to TOL."""
    rng = np.random.default_rng(4)
    for _ in range(300):
        a = (*rng.uniform(-30, 30, 3), rng.uniform(-4, 4), rng.uniform(-0.6, 0.6))
        b = (*rng.uniform(-30, 30, 3), rng.uniform(-4, 4), rng.uniform(-0.6, 0.6))
        r = float(rng.uniform(0.5, 10))
        for p, q in ((d3.shortest(a, b, r), d3._shortest_py(a, b, r)),
                     (outcome(d3.path, a, b, "LSR", radii=(r, 2 * r)),
                      outcome(d3._path_py, a, b, "LSR", radii=(r, 2 * r)))):
            if isinstance(q, str):
                assert p == q
                continue
            assert p.params["word"] == q.params["word"]
            assert p.params["branch"] == q.params["branch"]
            assert close(p._table, q._table, TOL) and close(p._cum, q._cum, TOL)


def test_branches_and_radii_follow_the_reference():
    rng = np.random.default_rng(8)
    for _ in range(40):
        a = (*rng.uniform(-20, 20, 3), rng.uniform(-4, 4), rng.uniform(-0.5, 0.5))
        b = (*rng.uniform(-20, 20, 3), rng.uniform(-4, 4), rng.uniform(-0.5, 0.5))
        for branch in [(1, 0), (1, 1), (-1, 0), (-1, 1), (2, 0), (0, 0), (1, 0, 0), (1, "x"),
                       (1.0, 1.0), [-1, 0]]:
            p = outcome(d3.path, a, b, "RSL", radii=(2.0, 3.5), branch=branch)
            q = outcome(d3._path_py, a, b, "RSL", radii=(2.0, 3.5), branch=branch)
            assert type(p) is type(q)
            if isinstance(q, str):
                assert p == q
            else:
                same_path(p, q)
    with pytest.raises(ValueError, match="CCC"):
        d3.path((0, 0, 0, 0, 0), (9, 3, 1, 0, 0), "LRL", radii=(1.0, 2.0))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=_pose, w=_pose, b=_pose, word=st.sampled_from(d3.CSC_WORDS),
       r=st.floats(1.0, 20.0), climb_max=st.sampled_from([None, 0.3, 1.0]),
       wp_at=st.sampled_from(["free", "start", "goal"]))
def test_build_via_matches_the_generic_two_leg_path(a, w, b, word, r, climb_max, wp_at):
    if wp_at == "start":
        w = a
    elif wp_at == "goal":
        w = b
    lim = Limits(1.0, climb_max=climb_max)
    params = {"word": word, "radius": r}
    for fo in (False, True):
        p = outcome(d3.FAMILY.build_via, a, w, b, dict(params), lim, fo)
        q = outcome(Family.build_via, d3.FAMILY, a, w, b, dict(params), lim, fo)
        assert isinstance(p, str) == isinstance(q, str)
        if isinstance(q, str):
            assert p == q
            continue
        same_path(p, q)
        assert close(p._cum, q._cum)
        assert p.is_flyable(lim) == q.is_flyable(lim)
        for leg_p, leg_q in zip(p.parts, q.parts):
            same_path(leg_p, leg_q)


def test_build_via_bad_input_names_the_argument():
    lim = Limits(1.0)
    a, b = (0, 0, 0, 0, 0), (30, 0, 5, 0, 0)
    with pytest.raises(ValueError, match="word"):
        d3.FAMILY.build_via(a, (10, 5, 2, 0, 0), b, {"word": "LXL"}, lim)
    with pytest.raises(ValueError, match="start"):  # the waypoint starts the second leg
        d3.FAMILY.build_via(a, (10, 5, math.nan, 0, 0), b, {"word": "LSL"}, lim)
    with pytest.raises(ValueError, match="radius"):
        d3.FAMILY.build_via(a, (10, 5, 2, 0, 0), b, {"word": "LSL", "radius": 0.2}, lim)


def test_compiled_helpers_match_exact_arithmetic_and_cpython():
    # _dot / _norm against the exact rational value: any order of the three
    # products, fused or not, is within gamma_3 ~ 1.5 eps of it relative to
    # sum |v_i w_i| (Higham, Accuracy and Stability, 3.1); numpy's v @ w is held to
    # the same bound, as the twin the Python construction uses.
    rng = np.random.default_rng(0)
    for _ in range(5000):
        v = rng.normal(size=3) * 10.0 ** rng.uniform(-8, 8)
        w = rng.normal(size=3) * 10.0 ** rng.uniform(-8, 8)
        exact = sum(Fraction(x) * Fraction(y) for x, y in zip(v.tolist(), w.tolist()))
        bound = 1.5 * EPS * float(np.abs(v) @ np.abs(w))
        assert abs(Fraction(d3._dot(v, w)) - exact) <= Fraction(bound)
        assert abs(Fraction(float(v @ w)) - exact) <= Fraction(bound)
        # sqrt adds half an ulp and halves the sum's relative error
        nv = math.sqrt(float(sum(Fraction(x) ** 2 for x in v.tolist())))
        assert abs(d3._norm(v) - nv) <= 1.5 * EPS * nv
    # hypot_nb repeats CPython's algorithm: IEEE operations only, each correctly
    # rounded and none contracted (numba fuses no multiply-add unless asked), and
    # the exact products of dl_mul, so the same bits on every x86-64 CPU
    for _ in range(20000):
        x = float(rng.normal() * 10.0 ** rng.uniform(-8, 8))
        y = float(rng.normal() * 10.0 ** rng.uniform(-8, 8))
        assert hypot_nb(x, y) == math.hypot(x, y)
    for x, y in [(0.0, 0.0), (0.0, -3.0), (5e-324, 1e-310), (1e300, 1e300), (3.0, 4.0)]:
        assert hypot_nb(x, y) == math.hypot(x, y)


def test_length_tables_match_the_python_ones():
    """lengthen's scans: the compiled table of every candidate's word lengths, and
    of one candidate, against _length_table on the Python planes."""
    from unison.planners.base import as_pose3d

    rng = np.random.default_rng(12)
    for _ in range(150):
        a = as_pose3d((*rng.uniform(-30, 30, 3), rng.uniform(-4, 4), rng.uniform(-0.6, 0.6)))
        b = as_pose3d((*rng.uniform(-30, 30, 3), rng.uniform(-4, 4), rng.uniform(-0.6, 0.6)))
        r = float(rng.uniform(0.5, 15.0))
        for words in (d3.CSC_WORDS, ("RSL",), ("LRL", "RSR")):
            ref = d3._length_table(dict(d3._planes(a, b, r)), r, words)
            got = d3._lengths(a, b, r, words)
            assert list(got) == list(ref)
            assert all(close(got[k], ref[k]) for k in ref)
            for key in {k for k, _ in ref} | {(1, 1), (-1, 1)}:
                one = d3._lengths(a, b, r, words, key)
                assert one == {k: v for k, v in got.items() if k[0] == key}


def _coplanar_triples(rng, n):
    """Coplanar 3-vectors as the planes see them (a chord and two tangents scaled
    by a length), with tiny chords, parallel and antiparallel tangents among them."""
    for _ in range(n):
        e = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        ang = rng.uniform(-math.pi, math.pi, 3)
        kind = rng.integers(4)
        if kind == 1:
            ang[2] = ang[1]
        elif kind == 2:
            ang[2] = ang[1] + math.pi
        ls = rng.uniform(5.0, 200.0)
        scale = [10.0 ** rng.uniform(-10, 2), ls, ls]
        if kind == 3:
            ang[:] = ang[0]  # all three collinear
        yield [sc * (math.cos(t) * e[0] + math.sin(t) * e[1]) for sc, t in zip(scale, ang)]


def test_plane_normal_is_the_svd_null_vector():
    # the normal from cross products is the SVD's null vector (up to sign), holds
    # the three to rounding, and the collinear verdict is the SVD's rank test
    # away from its threshold; compiled = Python to rounding: the same cross
    # products, normalized by norms that differ by the fusing of their sums
    # (within 1.5 eps each, see the helpers' test), so 4 eps on unit vectors
    rng = np.random.default_rng(3)
    flat = 0
    for rows in _coplanar_triples(rng, 3000):
        N, u = d3._plane_normal(*rows)
        Nc, uc, ok = d3._plane_normal_nb(*np.concatenate(rows))
        # N up to sign: _plane orients it upwards afterwards, and where two cross
        # products tie in norm with opposite signs (antiparallel tangents)
        # rounding picks the largest; u is the direction of a largest vector, which
        # two of equal norm (both tangents scaled by one length) tie for
        Nc, uc = np.array(Nc), np.array(uc)
        if N is not None and Nc @ N < 0.0:
            Nc = -Nc
        _, sv, vt = np.linalg.svd(np.array(rows))
        norms = np.linalg.norm(rows, axis=1)
        for dirn in (u, uc):
            assert min(np.abs(dirn - v / nv).max() for v, nv in zip(rows, norms)
                       if nv >= norms.max() * (1 - 4 * EPS)) <= 4 * EPS
        if (N is None) != (not ok):
            # the verdict "largest cross product <= 1e-12 |largest vector|^2" met
            # within the norms' rounding: a tie, either answer is right
            ratio = max(np.linalg.norm(np.cross(rows[i], rows[j]))
                        for i, j in ((0, 1), (0, 2), (1, 2))) / max(map(np.linalg.norm, rows)) ** 2
            assert abs(ratio - 1e-12) <= 1e-12 * 8 * EPS
            continue
        # the two rank tests differ by a factor of order one near their threshold
        if sv[1] <= 1e-13 * sv[0]:
            assert N is None
        elif sv[1] >= 1e-11 * sv[0]:
            # within the null vector's conditioning, eps sv[0] / sv[1]
            assert N is not None
            assert np.linalg.norm(np.cross(N, vt[2])) <= 64 * 2.2e-16 * sv[0] / sv[1]
        if N is None:   # the line's direction is the SVD's first vector
            assert abs(abs(u @ vt[0]) - 1.0) < 1e-12 and abs(abs(uc @ vt[0]) - 1.0) < 1e-12
            flat += 1
            continue
        assert np.abs(N - Nc).max() <= 4 * EPS and abs(np.linalg.norm(N) - 1.0) < 1e-15
        assert np.abs(np.array(rows) @ N).max() <= 1e-12 * sv[0]
    assert flat >= 500
