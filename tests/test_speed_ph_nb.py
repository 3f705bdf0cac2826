"""The compiled PH search (planners/ph.py, ``_nb_*``) against the numpy one.

The compiled steps must choose what :func:`ph._search` chooses and hand back
the same preimage bits: the search breaks ties between equal lengths on them,
and the winning preimage is the path the env flies.
"""

import cmath
import math

import numpy as np
import pytest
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
    assert np.array_equal(prod.view(np.float64), (a * b).view(np.float64))
    mod = np.array([ph._cabs(x) for x in a.tolist()])
    assert np.array_equal(mod, np.abs(a))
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


def test_compiled_batch_is_the_numpy_batch_bit_for_bit():
    rng = np.random.default_rng(11)
    c0, c5, u0, u1 = _data(rng, 4000)
    for i in range(0, c0.size, 100):
        s = slice(i, i + 100)
        bt = ph._Batch(c0[s] * u0[i], c5[s] * u1[i])
        W, cba, idx, ok, length = ph._nb_batch(c0[s], c5[s], complex(u0[i]), complex(u1[i]))
        assert np.array_equal(ok, bt.ok)
        assert np.array_equal(idx[ok], bt.idx[ok])
        assert np.array_equal(W[ok].view(np.float64), bt.w[ok].view(np.float64))
        assert np.array_equal(length, bt.length)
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
            assert got[:2] == want[:2] and got[5] == want[5]
            for x, y in zip(got[2:5], want[2:5]):
                assert complex(x) == complex(y)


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
            assert p.params["c5"] == best[1]
            assert p.w0 == cmath.sqrt(tg.chord) * complex(best[2])
        assert p.max_curvature <= 1.0 * (1 + 1e-12)

