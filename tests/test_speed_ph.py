"""The planar PH search's shortcuts decide as the plain computations they replace.

The search (planners/ph.py) tests cusps on the least-energy candidate only,
estimates the curvature of the few points that can win, and settles a step by
the exact curvature maximum where that suffices. These tests hold each
shortcut to the direct computation on random and degenerate Hermite data.

Two computations of one value in numpy round alike on one machine but not
necessarily on another: numpy's complex product fuses its multiply-adds in its
SIMD loop and not in its scalar one, and which loop an array of some length or
stride takes depends on the CPU. So values are compared to the rounding that
follows from each computation, choices exactly where no tie is within it, and a
cusp verdict may differ only where the tested modulus is within rounding of its
threshold.
"""

import cmath
import math

import numpy as np
import pytest
from geometry import EPS, within
from unison.planners import ph
from unison.planners.base import Limits, as_pose2d
from unison.planners.chains import ChainPath


def _quintics(path):
    """The single quintics of a family path: itself, or a chain's legs."""
    return path.parts if isinstance(path, ChainPath) else (path,)


def _data(rng, n):
    """Random Hermite data in the canonical frame, a tenth of them collinear
    (energy ties: every candidate has E = 0)."""
    a0 = rng.uniform(-math.pi, math.pi, n)
    a1 = rng.uniform(-math.pi, math.pi, n)
    flat = rng.random(n) < 0.1
    a0[flat] = 0.0
    a1[flat] = 0.0
    c0 = np.exp(rng.uniform(math.log(0.05), math.log(8.0), n))
    c5 = np.exp(rng.uniform(math.log(0.05), math.log(8.0), n))
    return c0 * np.exp(1j * a0), c5 * np.exp(1j * a1)


def _reference_selection(d0, d1):
    """The rule on all four candidates: cusps and non-finite energies rejected,
    least energy, ties (1e-9 relative, 1e-12 absolute) to the shortest."""
    W = ph._candidates(d0, d1)
    n = W.shape[0]
    with np.errstate(all="ignore"):
        num, sig = ph._num_sig(W, ph._GL_M, ph._N_GL)
        e = (ph._GL_W @ (num * num / (sig * sig * sig))).reshape(n, 4)
        bad, _, _ = ph._cusps(W.reshape(-1, 3))
    e[bad.reshape(n, 4) | ~np.isfinite(e)] = np.inf
    emin = e.min(axis=1, keepdims=True)
    lengths = ph._length(W[:, :, 0], W[:, :, 1], W[:, :, 2])
    idx = np.argmin(np.where(e <= emin * (1.0 + 1e-9) + 1e-12, lengths, np.inf), axis=1)
    return idx, emin[:, 0] < np.inf, lengths[np.arange(n), idx]


def test_batch_selection_matches_the_rule_on_all_four():
    rng = np.random.default_rng(11)
    d0, d1 = _data(rng, 3000)
    idx, ok, length = _reference_selection(d0, d1)
    bt = ph._Batch(d0, d1)
    assert np.array_equal(bt.ok, ok)
    assert np.array_equal(bt.idx[ok], idx[ok])
    # the choices exactly (a tie within rounding of the 1e-9 margin would change
    # them; not met in these data). The closed-form lengths: sums of |w_i|^2 and
    # Re(w_i conj w_j), the products fused or not by the loop a strided (the
    # reference's) or contiguous (the batch's) array takes, each within 2 eps of
    # |w_i| |w_j|; the same sums after that, a few eps more: 8 eps of
    # (|w0| + |w1| + |w2|)^2 / 5, which bounds every term (on one machine the same
    # bits, which the search's ties rely on)
    w = ph._candidates(d0, d1)[np.arange(d0.size), idx][ok]
    scale = np.abs(w).sum(axis=1) ** 2 / 5.0
    assert within(bt.length[ok], length[ok], 8 * EPS, scale)


# The preimages: w1 = -3/4 (w0 + w2) +- 1/4 sqrt(base +- cross), cross = 10 w0 w2 a
# complex product fused or not (a one-element array and the batch's rows may take
# different loops of numpy's), within 2 eps of its terms; the square root turns that
# into sqrt(eps) of the preimage's size where base +- cross vanishes (a double
# root): 8 sqrt(eps) of the largest |w_i|.
PRE_TOL = 8.0 * math.sqrt(EPS)


def test_one_row_selection_is_the_batch_selection():
    # hermite's scalar path gives the search's preimages (bit for bit on one
    # machine, so that building a path from the scalings the search returned
    # reproduces it; to PRE_TOL across machines), and its choice exactly (a tie of
    # energies within rounding of the 1e-9 margin would change it; not met here)
    rng = np.random.default_rng(11)
    d0, d1 = _data(rng, 3000)
    bt = ph._Batch(d0, d1)
    for i in range(d0.size):
        sel = ph._select_one(complex(d0[i]), complex(d1[i]))
        if sel is None:
            assert not bt.ok[i]
            continue
        assert bt.ok[i]
        assert sel[3] == bt.idx[i]
        size = np.abs(bt.w[i]).max()
        assert within(np.array(sel[:3]).view(np.float64), bt.w[i].view(np.float64),
                      PRE_TOL, size)


def test_scalar_cusp_test_is_the_batch_one():
    # the one-row selection decides cusps in Python arithmetic, the batch in numpy
    d0, d1 = _data(np.random.default_rng(13), 2000)
    d0 = np.concatenate([d0, [1.0 + 0j]])
    d1 = np.concatenate([d1, [1.0 + 0j]])
    W = ph._candidates(d0, d1).reshape(-1, 3)
    with np.errstate(all="ignore"):
        bad, _, _ = ph._cusps(W)
    assert bad.any() and not bad.all()
    got = np.array([ph._cusp_scalar(*map(complex, w)) for w in W])
    # the verdict is |w(t)| <= 1e-8 (|w0| + |w1| + |w2|) at t = 0, 1 and the real
    # parts of w's roots (clipped to [0, 1]). Python's and numpy's arithmetic round
    # w's coefficients and |w(t)| within a few eps of d = sum |w_i| each (16 eps d
    # with margin); that moves a root r by d_w = 16 eps d over |w'(r)| =
    # |sqrt(b^2 - 4ac)| at a simple root, by sqrt(d_w / |a|) at a double root
    # (whichever is smaller), and |w(t)| by that times |w'(t)| = |b + 2 a t|. A
    # verdict may differ only where the tested modulus is within that of the
    # threshold.
    for j in np.flatnonzero(got != bad):
        w = W[j]
        size = np.abs(w).sum()
        c, b, a = ph._power(*w)
        dw = 16 * EPS * size
        dt = min(dw / abs(cmath.sqrt(b * b - 4 * a * c)) if b * b != 4 * a * c else math.inf,
                 math.sqrt(dw / abs(a)) if a else math.inf, 1.0)
        ts = (*ph._near_roots_scalar(c, b, a), 0.0, 1.0)
        assert any(abs(abs(c + t * (b + t * a)) - ph._CUSP_TOL * size)
                   <= dw + dt * abs(b + 2.0 * a * t) for t in ts), j
    assert np.count_nonzero(got != bad) <= 0.01 * got.size


def test_hermite_rebuilds_the_flyable_path():
    rng = np.random.default_rng(2)
    lim = Limits(kappa_max=0.3)
    for _ in range(20):
        start = (0.0, 0.0, rng.uniform(-3, 3))
        goal = (rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(-3, 3))
        try:
            p = ph.FAMILY.shortest(start, goal, lim)
        except ph.NoPathError:
            continue
        for leg in _quintics(p):
            q = ph.FAMILY.build(leg.start, leg.end, leg.params, lim)
            # the same solution; the preimage to rounding only (params hold exp of the
            # search's log scalings by math.exp, the batch took numpy's)
            assert q.params["solution"] == leg.params["solution"]
            for a, b in zip(q.preimage, leg.preimage):
                assert abs(a - b) <= 1e-12 * abs(b)


def test_exact_cusp_is_rejected_in_a_batch():
    # p5 - p0 = 1/5 with d0 = d1 = 1 (in chord units: scaled): one solution has a
    # cusp at t = 1/2 (the reliability test's case), never the one selected
    start, goal = as_pose2d((0.0, 0.0, 0.0)), as_pose2d((0.2, 0.0, 0.0))
    tg = ph._Tangents(start, goal)
    bt = tg.batch(np.array([5.0, 1.0, 2.0]), np.array([5.0, 1.0, 0.5]))
    # c0 = c5 = 1 (d0 = d1 = 1) has cusp candidates: the test is not vacuous
    W = ph._candidates(np.array([1.0 + 0j]), np.array([1.0 + 0j]))[0]
    assert any(ph._cusp(*w) for w in W)
    assert bt.ok.all()
    for q in np.flatnonzero(bt.ok):
        assert not ph._cusp(*bt.w[q])


def test_first_feasible_is_the_argmin_of_the_feasible_lengths():
    rng = np.random.default_rng(5)
    for _ in range(40):
        start = as_pose2d((0.0, 0.0, rng.uniform(-3, 3)))
        ang = rng.uniform(-math.pi, math.pi)
        D = rng.uniform(1.0, 20.0)
        goal = as_pose2d((D * math.cos(ang), D * math.sin(ang), rng.uniform(-3, 3)))
        u = rng.uniform(math.log(0.25), math.log(4.0), (2, 98))
        tg = ph._Tangents(start, goal)
        full = tg.batch(np.exp(u[0]), np.exp(u[1]))
        kmax = full.kmax()
        thr = float(np.quantile(kmax[np.isfinite(kmax)], rng.uniform(0.1, 0.9)))
        lazy = tg.batch(np.exp(u[0]), np.exp(u[1]))
        groups = []
        for k in range(2):
            rows = np.flatnonzero(lazy.ok[k * 49:(k + 1) * 49]) + k * 49
            groups.append(rows[np.argsort(lazy.length[rows], kind="stable")])
        got = lazy.first_feasible(groups, thr)
        for g, q in zip(groups, got):
            score = np.where(kmax[g] <= thr, full.length[g], np.inf)
            want = int(g[np.argmin(score)]) if np.any(score < np.inf) else -1
            assert q == want
        # no feasible row, and every row feasible (the first of each group)
        for t, want in ((0.5 * float(kmax[np.isfinite(kmax)].min()), [-1, -1]),
                        (2.0 * float(kmax[np.isfinite(kmax)].max()),
                         [int(g[0]) if g.size else -1 for g in groups])):
            assert tg.batch(np.exp(u[0]), np.exp(u[1])).first_feasible(groups, t) == want


def test_exact_maximum_bounds_the_estimate():
    rng = np.random.default_rng(7)
    d0, d1 = _data(rng, 600)
    bt = ph._Batch(d0, d1)
    rows = np.flatnonzero(bt.ok)
    est = bt.kmax()[rows]
    exact = np.array(ph._exact_max_rows(bt.cba[rows].tolist(), bt.kc[rows].tolist()))
    sure = np.isfinite(exact)
    assert sure.mean() > 0.9
    assert np.all(est[sure] <= exact[sure] * (1.0 + 1e-12))
    # and falls short of it by less than the search's margin below the bound
    assert np.all(est[sure] >= exact[sure] * (1.0 - ph._K_MARGIN))
    # and it is the path's own exact maximum
    for q in rows[sure][:50]:
        w0, w1, w2 = bt.w[q]
        p = ph.PHPath(0.0, w0, w1, w2, check=False)
        (x,) = ph._exact_max_rows([bt.cba[q].tolist()], [float(bt.kc[q])])
        assert x == pytest.approx(p.max_curvature, rel=1e-9)


def test_arc_length_inversion_is_tight_everywhere():
    rng = np.random.default_rng(3)
    lim = Limits(kappa_max=0.5)
    for _ in range(20):
        goal = (rng.uniform(5, 30), rng.uniform(-10, 10), rng.uniform(-3, 3))
        try:
            p = ph.FAMILY.shortest((0.0, 0.0, rng.uniform(-3, 3)), goal, lim)
        except ph.NoPathError:
            continue
        for leg in _quintics(p):
            s = np.concatenate([np.linspace(0.0, leg.length, 301), [leg.length, 0.0]])
            t = leg.param_of(s)
            assert np.all((t >= 0.0) & (t <= 1.0))
            assert np.max(np.abs(leg.arc_length(t) - s)) <= 1e-12 * leg.length
