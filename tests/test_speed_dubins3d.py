"""The compiled 3D Dubins construction against the Python one it replaces.

``path``, ``shortest`` and ``Dubins3DFamily.build_via`` run one compiled call per
leg; ``_path_py`` / ``_shortest_py`` (the initial-arc candidates, the plane by
normal of cross products and the parts built in Python, the construction checked in
tests/test_dubins3d.py) and the generic ``Family.build_via`` are the references.
Same existence decision, same params, same length and poses: numpy's BLAS sums
3-vector dot products with fused multiply-adds on this kind of CPU and the
compiled code repeats that, so floats are compared to 1e-12 here (bit for bit
where the CPU fuses, as it does in the measured runs).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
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


def same_params(p: dict, q: dict) -> None:
    assert p.keys() == q.keys()
    for k in p:
        if isinstance(q[k], float | tuple) and k not in ("branch", "radii", "waypoint"):
            assert close(p[k], q[k]), k
        else:
            assert p[k] == q[k], k


def same_path(p, q) -> None:
    same_params(p.params, q.params)
    assert close(p.length, q.length)
    assert close(p.max_curvature, q.max_curvature) and close(p.max_climb, q.max_climb)
    assert p.max_torsion == q.max_torsion == 0.0
    assert [type(a) for a in p.parts] == [type(b) for b in q.parts]
    for a, b in zip(p.parts, q.parts):
        assert close(a.length, b.length) and close(a.start, b.start) and close(a.end, b.end)
    s = np.linspace(0.0, p.length, 33)
    assert close(p.pose(s), q.pose(s), 1e-10) and close(p.curvature(s), q.curvature(s))
    rev = s[::-1].copy()  # unsorted queries take the other branch of the leaf search
    assert close(p.pose(rev), q.pose(rev), 1e-10)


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
        same_path(p, q)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(a=_pose, b=_pose, r=st.floats(0.3, 30),
       words=st.sampled_from([None, d3.CSC_WORDS, ("RSL",), ("LRL", "LSL")]))
def test_shortest_matches_the_python_construction(a, b, r, words):
    p, q = outcome(d3.shortest, a, b, r, words), outcome(d3._shortest_py, a, b, r, words)
    assert type(p) is type(q)
    if isinstance(q, str):
        assert p == q
    else:
        same_path(p, q)


def test_random_pairs_bit_for_bit_where_numpy_fuses():
    """On a CPU whose BLAS fuses (checked on the data), every float is the same."""
    rng = np.random.default_rng(4)
    u, v = rng.normal(size=(200, 3)), rng.normal(size=(200, 3))
    if any(float(x @ y) != d3._dot(x, y) for x, y in zip(u, v)):
        pytest.skip("numpy's dot does not fuse here: compared to 1e-12 above")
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
            assert p.length == q.length and p.params == q.params
            assert np.array_equal(p._table, q._table) and np.array_equal(p._cum, q._cum)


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


def test_compiled_helpers_match_numpy_and_cpython():
    rng = np.random.default_rng(0)
    for _ in range(20000):
        v = rng.normal(size=3) * 10.0 ** rng.uniform(-8, 8)
        w = rng.normal(size=3)
        x, y = float(v[0]), float(w[0] * 10.0 ** rng.uniform(-8, 8))
        assert hypot_nb(x, y) == math.hypot(x, y)
        assert close(d3._dot(v, w), float(v @ w), 1e-15) or abs(float(v @ w)) < 1e-8 * float(
            np.linalg.norm(v) * np.linalg.norm(w))
        assert close(d3._norm(v), float(np.linalg.norm(v)), 1e-15)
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
    # away from its threshold; compiled = Python, bit for bit
    rng = np.random.default_rng(3)
    flat = 0
    for rows in _coplanar_triples(rng, 3000):
        N, u = d3._plane_normal(*rows)
        Nc, uc, ok = d3._plane_normal_nb(*np.concatenate(rows))
        Nc, uc = np.array(Nc), np.array(uc)
        _, sv, vt = np.linalg.svd(np.array(rows))
        assert np.array_equal(u, uc) and (N is None) == (not ok)
        # the two rank tests differ by a factor of order one near their threshold
        if sv[1] <= 1e-13 * sv[0]:
            assert N is None
        elif sv[1] >= 1e-11 * sv[0]:
            # within the null vector's conditioning, eps sv[0] / sv[1]
            assert N is not None
            assert np.linalg.norm(np.cross(N, vt[2])) <= 64 * 2.2e-16 * sv[0] / sv[1]
        if N is None:   # the line's direction is the SVD's first vector
            assert abs(abs(u @ vt[0]) - 1.0) < 1e-12
            flat += 1
            continue
        assert np.array_equal(N, Nc) and abs(np.linalg.norm(N) - 1.0) < 1e-15
        assert np.abs(np.array(rows) @ N).max() <= 1e-12 * sv[0]
    assert flat >= 500
