"""The fast paths of the clothoid family agree with the generic code they replace:
ClothoidPath's own constructor with PiecewisePath's, the one-pass sampler with the
pieces' own evaluation, the scalar word evaluation with the vectorized one."""

from __future__ import annotations

import math

import numpy as np
import pytest
from unison.planners import clothoid as C
from unison.planners.base import Limits, NoPathError, PiecewisePath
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
    for p in _paths(n=10):
        ref = PiecewisePath(p.parts, kind="clothoid", params=p.params)
        mine = {k: v for k, v in vars(p).items() if k not in ("_tab", "_max_k")}
        theirs = {k: v for k, v in vars(ref).items() if k != "_chain"}
        assert mine.keys() == theirs.keys()
        for k, v in theirs.items():
            if k == "_leaves":
                assert v == p.parts and mine[k] == (p,)
            elif k == "_cum":
                assert np.array_equal(v, mine[k])
            else:
                assert mine[k] == v, k


@pytest.mark.parametrize("k,sig", [(1.0, 0.7), (0.5, 0.1), (2.0, 10.0), (0.2, 5.0)])
def test_one_pass_sampler_matches_pieces(k, sig):
    rng = np.random.default_rng(3)
    for p in _paths(k, sig, n=15, seed=int(10 * k + sig)):
        ref = PiecewisePath(p.parts, kind="clothoid")   # evaluates piece by piece
        for s in (np.linspace(0, p.length, 257), rng.uniform(-1, p.length + 1, 64),
                  np.concatenate([p._cum, p._cum[::-1]])):
            pose, kappa = p.sample(s)
            rp, rk = ref.sample(s)
            scale = 1.0 + p.length
            assert np.max(np.abs(pose - rp)) <= 1e-12 * scale
            assert np.max(np.abs(kappa - rk)) <= 1e-14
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
