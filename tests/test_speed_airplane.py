"""The compiled root search of the Dubins airplane against scipy's brentq.

The medium-altitude inserted turn and the high-altitude helix radius are found by
``_first_root`` (scipy's brentq loop compiled, on the scans' own arithmetic);
``_bracket_roots`` with ``scipy.optimize.brentq`` on the Python functions the
searches used before is the reference. Same root, bit for bit, or none in both.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from unison.planners import NoPathError, dubins
from unison.planners import airplane as ap

TWO_PI = 2.0 * math.pi


def _pairs(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        a2 = (*rng.uniform(-15, 15, 2), rng.uniform(-4, 4))
        b2 = (*rng.uniform(-15, 15, 2), rng.uniform(-4, 4))
        yield a2, b2, float(rng.uniform(0.5, 4.0)), float(rng.uniform(0.0, 1.0))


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
                assert got == ref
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
            assert got == ref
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
