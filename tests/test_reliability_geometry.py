"""Geometry under fire: every curve family against random and degenerate pose pairs.

Each family's ``shortest``, ``lengthen`` and ``build`` either return a path that
starts on the start pose, closes on the goal pose, has finite poses and
curvature, is flyable, and whose claimed length agrees with the length of its own
sampled polyline (an independent quadrature of the speed), or they raise a
``ValueError`` (``NoPathError`` for impossible requests) with a message. Nothing
may hang: every call runs under an alarm far above its normal cost, a detector of
unbounded searches rather than a speed goal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from independent import no_hang as _no_hang
from unison.planners import FAMILIES_2D, FAMILIES_3D, Limits, NoPathError, get_family
from unison.planners import ph as PH
from unison.planners import ph3d as PH3

PI = math.pi
ALL = FAMILIES_2D + FAMILIES_3D
HANG_S = 120  # far above any single call's cost; only an unbounded search reaches it


def no_hang(seconds: int = HANG_S):
    return _no_hang(seconds)


def wrap(a):
    return (np.asarray(a, dtype=float) + PI) % (2 * PI) - PI


def limits_for(name: str, kappa_max: float = 1.0) -> Limits:
    # torsion bounded for the spatial PH family so that its torsion search runs too
    return Limits(kappa_max=kappa_max, tau_max=kappa_max if name == "ph3d" else None)


def scale_of(a, b, length: float) -> float:
    return max(1.0, float(np.max(np.abs(a))), float(np.max(np.abs(b))), length)


def check_path(p, a, b, dim: int, limits: Limits | None, flyable: bool = True,
               climb: bool = True) -> None:
    """The properties every returned path must have (see the module docstring);
    ``climb=False`` for the Dubins airplane, which by design ignores the end poses'
    flight-path angles and flies its own constant one."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    L = p.length
    assert math.isfinite(L) and L >= 0.0, L
    kclaim = p.max_curvature
    assert math.isfinite(kclaim), kclaim
    # enough samples that a turn cannot hide between two of them (within a bound)
    s = p.grid(int(min(max(2001, 20.0 * L * kclaim), 200_001)))
    P = p.pose(s)
    K = p.curvature(s)
    assert np.all(np.isfinite(P)), "non-finite pose"
    assert np.all(np.isfinite(K)), "non-finite curvature"
    sc = scale_of(a, b, L)
    tol = 1e-7 * sc
    assert np.max(np.abs(P[0, :dim] - a[:dim])) <= tol, ("start", P[0], a)
    assert np.max(np.abs(P[-1, :dim] - b[:dim])) <= tol, ("end", P[-1], b)
    # angles only where the path has length: a zero-length path has the start's
    hd = 2 if dim == 2 else 3
    ang_tol = 1e-6 + 1e-9 * sc
    if L > 1e-9 * sc:
        assert abs(float(wrap(P[-1, hd] - b[hd]))) <= ang_tol, ("heading", P[-1], b)
        if dim == 3 and climb:
            assert abs(P[-1, 4] - b[4]) <= ang_tol, ("climb", P[-1], b)
    assert abs(float(wrap(P[0, hd] - a[hd]))) <= ang_tol or L <= 1e-9 * sc
    # the claimed length against the sampled polyline: chords never exceed arcs and
    # converge to them (an arc of curvature k loses k^2 h^3 / 24 per chord of length h)
    poly = float(np.sum(np.linalg.norm(np.diff(P[:, :dim], axis=0), axis=1)))
    assert poly <= L * (1 + 1e-9) + tol, (poly, L)
    h = L / (s.size - 1)
    kmax = max(float(np.max(np.abs(K))), kclaim)
    if kmax * h < 0.5:
        assert L - poly <= L * (kmax * h) ** 2 / 8.0 + 1e-6 * sc, (poly, L)
    assert L >= float(np.linalg.norm(b[:dim] - a[:dim])) * (1 - 1e-9) - tol
    if flyable and limits is not None:
        assert p.is_flyable(limits, tol=1e-6), (p.max_curvature, limits)


def assert_clear_error(e: ValueError) -> None:
    msg = str(e)
    assert msg and len(msg) > 10, f"error without a reason: {msg!r}"
    assert "nan" not in msg.lower().split() or "finite" in msg.lower()


def attempt(fn, *args):
    """Run ``fn(*args)`` under the hang detector: the path, or None after a clear
    ``ValueError``; any other exception fails the test."""
    with no_hang():
        try:
            return fn(*args)
        except ValueError as e:
            assert_clear_error(e)
            return None


# ------------------------------------------------------------------ strategies

_SPECIAL_HEADINGS = [0.0, PI, -PI, PI / 2, -PI / 2, 1e-12, -1e-12, 2 * PI - 1e-13, 7 * PI]
heading = st.one_of(st.sampled_from(_SPECIAL_HEADINGS), st.floats(-10.0, 10.0))
climb = st.one_of(st.sampled_from([0.0, 1e-12, 0.3, -0.3, 1.4, -1.4]),
                  st.floats(-1.5, 1.5))
magnitude = st.sampled_from([0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.1, 1.0, 2.0, 10.0, 1e3, 1e5])
origin = st.one_of(st.just(0.0), st.floats(-1e5, 1e5))


@st.composite
def pose_pair(draw, dim: int, r: float = 1.0):
    """Start and goal with a degenerate relation drawn from the issue's list:
    coincident, opposite headings, goal on a turning circle, collinear, tiny and
    huge distances, 1e-12 offsets, or unrelated."""
    x0, y0 = draw(origin), draw(origin)
    th = draw(heading)
    rel = draw(st.sampled_from(["coincident", "opposite", "circle", "collinear", "offset",
                                "random", "random"]))
    d = draw(magnitude)
    phi = draw(st.floats(-PI, PI))
    if rel == "coincident":
        x1, y1, th1 = x0, y0, th
    elif rel == "opposite":
        x1, y1, th1 = x0 + d * math.cos(phi), y0 + d * math.sin(phi), th + PI
    elif rel == "circle":
        # on the left or right turning circle of radius r, tangent to it
        s = draw(st.sampled_from([1.0, -1.0]))
        cx, cy = x0 - s * r * math.sin(th), y0 + s * r * math.cos(th)
        x1 = cx + s * r * math.sin(th + s * phi)
        y1 = cy - s * r * math.cos(th + s * phi)
        th1 = th + s * phi
    elif rel == "collinear":
        x1, y1 = x0 + d * math.cos(th), y0 + d * math.sin(th)
        th1 = draw(st.sampled_from([th, th + PI, th + 1e-12]))
    elif rel == "offset":
        e = draw(st.sampled_from([1e-12, -1e-12, 1e-9]))
        x1, y1, th1 = x0 + e, y0 - e, th + draw(st.sampled_from([0.0, e, PI]))
    else:
        x1, y1, th1 = x0 + d * math.cos(phi), y0 + d * math.sin(phi), draw(heading)
    if dim == 2:
        return (x0, y0, th), (x1, y1, th1)
    z0 = draw(origin.map(lambda v: v * 1e-2))
    dz = draw(st.one_of(st.just(0.0), magnitude, magnitude.map(lambda v: -v)))
    c0 = draw(climb)
    c1 = c0 if rel == "coincident" else draw(climb)
    z1 = z0 if rel == "coincident" else z0 + dz
    return (x0, y0, z0, th, c0), (x1, y1, z1, th1, c1)


kappa = st.sampled_from([1e-3, 0.1, 1.0, 10.0])
FAST = settings(max_examples=12, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
SLOW = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _shortest_and_lengthen(name: str, data) -> None:
    fam = get_family(name)
    k = data.draw(kappa)
    a, b = data.draw(pose_pair(fam.dim, 1.0 / k))
    lim = limits_for(name, k)
    p = attempt(fam.shortest, a, b, lim)
    if name == "dubins" and p is None:
        pytest.fail("a CSC Dubins path always exists")
    if p is None:
        return
    cl = name != "airplane"
    check_path(p, a, b, fam.dim, lim, climb=cl)
    grow = data.draw(st.sampled_from([1.0, 1.0 + 1e-9, 1.3, 3.0]))
    target = p.length * grow + (1e-9 if p.length == 0.0 else 0.0)
    assume(target > 0.0)
    q = attempt(fam.lengthen, a, b, target, lim)
    if q is not None:
        check_path(q, a, b, fam.dim, lim, climb=cl)
        assert abs(q.length - target) <= 1e-6 * max(target, 1.0), (q.length, target)


@pytest.mark.parametrize("name", ALL)
@FAST
@given(data=st.data())
def test_shortest_and_lengthen_degenerate(name, data):
    _shortest_and_lengthen(name, data)


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL)
@SLOW
@given(data=st.data())
def test_shortest_and_lengthen_degenerate_long(name, data):
    _shortest_and_lengthen(name, data)


# ------------------------------------------------------------ radii at the bounds

# The families picked by a word and a radius (ph3d's words are free angles, its
# parameters tangent scalings: test_ph_build_rejects_bad_scalings covers it).
WORDED = [n for n in ALL if get_family(n).words and "radius" in get_family(n).param_names]


def _build_at_bounds(name: str, data) -> None:
    fam = get_family(name)
    lim = limits_for(name, 1.0)
    a, b = data.draw(pose_pair(fam.dim, 1.0))
    word = data.draw(st.sampled_from(fam.words))
    lo, hi = fam.param_bounds(lim)["radius"]
    r = data.draw(st.sampled_from([lo, hi, lo * (1 - 1e-13), hi * (1 + 1e-13),
                                   math.sqrt(lo * hi)]))
    p = attempt(fam.build, a, b, {"word": word, "radius": r}, lim)
    if p is not None:
        check_path(p, a, b, fam.dim, lim, climb=name != "airplane")


@pytest.mark.parametrize("name", WORDED)
@FAST
@given(data=st.data())
def test_build_with_radii_at_the_bounds(name, data):
    _build_at_bounds(name, data)


@pytest.mark.parametrize("name", WORDED)
@pytest.mark.parametrize("radius", [0.0, -1.0, 0.5, 1e9, math.nan, math.inf, "big", None])
def test_build_rejects_bad_radii(name, radius):
    fam = get_family(name)
    lim = limits_for(name, 1.0)
    a = (0.0, 0.0, 0.0) if fam.dim == 2 else (0.0, 0.0, 0.0, 0.0, 0.0)
    b = (10.0, 3.0, 1.0) if fam.dim == 2 else (10.0, 3.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="radius"):
        fam.build(a, b, {"word": fam.words[0], "radius": radius}, lim)


@pytest.mark.parametrize("name", WORDED)
@pytest.mark.parametrize("params", [{"word": "XYZ", "radius": 1.0}, {"radius": 1.0}, "LSL",
                                    None])
def test_build_rejects_bad_words_and_params(name, params):
    fam = get_family(name)
    lim = limits_for(name, 1.0)
    a = (0.0, 0.0, 0.0) if fam.dim == 2 else (0.0, 0.0, 0.0, 0.0, 0.0)
    b = (10.0, 3.0, 1.0) if fam.dim == 2 else (10.0, 3.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="params|word"):
        fam.build(a, b, params, lim)


@pytest.mark.parametrize("name", ["ph", "ph3d"])
@pytest.mark.parametrize("scale", [0.0, -1.0, math.nan, math.inf, 1e7, "x"])
def test_ph_build_rejects_bad_scalings(name, scale):
    fam = get_family(name)
    lim = limits_for(name, 1.0)
    keys = fam.param_names
    a = (0.0, 0.0, 0.0) if fam.dim == 2 else (0.0, 0.0, 0.0, 0.0, 0.0)
    b = (10.0, 3.0, 1.0) if fam.dim == 2 else (10.0, 3.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match=keys[0]):
        fam.build(a, b, {keys[0]: scale, keys[1]: 1.0}, lim)


# ------------------------------------------------------------------ bad poses

_BAD_POSES_2D = [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf),
                 (0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), "pose", None, ("a", 0, 0),
                 # arrays, as the env passes its pose rows: 0-d, non-finite, too long
                 np.array(5.0), np.array([0.0, math.nan, 0.0]), np.zeros(4)]
_BAD_POSES_3D = [(math.nan, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, PI / 2),
                 (0.0, 0.0, 0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                 "pose", None, np.array(5.0), np.array([0.0, 0.0, math.inf, 0.0, 0.0])]


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("which", ["start", "goal"])
def test_bad_poses_raise_naming_the_pose(name, which):
    fam = get_family(name)
    lim = limits_for(name, 1.0)
    good_a = (0.0, 0.0, 0.0) if fam.dim == 2 else (0.0, 0.0, 0.0, 0.0, 0.0)
    good_b = (10.0, 3.0, 1.0) if fam.dim == 2 else (10.0, 3.0, 1.0, 1.0, 0.0)
    for bad in (_BAD_POSES_2D if fam.dim == 2 else _BAD_POSES_3D):
        a, b = (bad, good_b) if which == "start" else (good_a, bad)
        for fn, args in ((fam.shortest, (a, b, lim)), (fam.lengthen, (a, b, 50.0, lim))):
            with pytest.raises(ValueError, match=which) as e:
                fn(*args)
            assert not isinstance(e.value, NoPathError), "bad input is not an impossible path"


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("length", [0.0, -1.0, math.nan, math.inf, "long"])
def test_lengthen_rejects_bad_lengths(name, length):
    fam = get_family(name)
    lim = limits_for(name, 1.0)
    a = (0.0, 0.0, 0.0) if fam.dim == 2 else (0.0, 0.0, 0.0, 0.0, 0.0)
    b = (10.0, 3.0, 1.0) if fam.dim == 2 else (10.0, 3.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="length"):
        fam.lengthen(a, b, length, lim)


@pytest.mark.parametrize("name", ALL)
def test_lengthen_below_the_shortest_is_no_path(name):
    fam = get_family(name)
    lim = limits_for(name, 1.0)
    a = (0.0, 0.0, 0.0) if fam.dim == 2 else (0.0, 0.0, 0.0, 0.0, 0.0)
    b = (10.0, 3.0, 1.0) if fam.dim == 2 else (10.0, 3.0, 1.0, 1.0, 0.0)
    chord = math.hypot(10.0, 3.0)
    with no_hang(), pytest.raises(NoPathError) as e:
        fam.lengthen(a, b, 0.5 * chord, lim)  # shorter than the straight line
    assert_clear_error(e.value)


@pytest.mark.parametrize("kmax", [0.0, -1.0, math.nan, math.inf, "k"])
def test_limits_reject_bad_curvature_bounds(kmax):
    with pytest.raises(ValueError, match="kappa_max"):
        Limits(kappa_max=kmax)


@pytest.mark.parametrize("field, value", [("sigma_max", 0.0), ("tau_max", -1.0),
                                          ("climb_max", PI / 2), ("climb_max", 0.0),
                                          ("radius_max", 0.5), ("scale_max", 1.0),
                                          ("scale_max", math.nan)])
def test_limits_reject_bad_bounds(field, value):
    with pytest.raises(ValueError, match=field):
        Limits(kappa_max=1.0, **{field: value})


# ------------------------------------------------------------ evaluation inputs

@pytest.mark.parametrize("name", ALL)
def test_evaluation_clips_and_rejects_non_finite_arc_lengths(name):
    fam = get_family(name)
    lim = limits_for(name, 1.0)
    a = (0.0, 0.0, 0.0) if fam.dim == 2 else (0.0, 0.0, 0.0, 0.0, 0.0)
    b = (10.0, 3.0, 1.0) if fam.dim == 2 else (10.0, 3.0, 1.0, 1.0, 0.0)
    p = fam.shortest(a, b, lim)
    P = p.pose([-5.0, p.length + 5.0])
    np.testing.assert_allclose(P[0, : fam.dim], np.asarray(a)[: fam.dim], atol=1e-9)
    np.testing.assert_allclose(P[1, : fam.dim], np.asarray(b)[: fam.dim], atol=1e-7)
    for bad in ([math.nan], [0.0, math.inf]):
        for fn in (p.pose, p.curvature, p.torsion):
            with pytest.raises(ValueError, match="finite"):
                fn(bad)


# ------------------------------------------------------- PH preimage through zero

def test_planar_ph_with_an_exact_cusp_solution():
    """w(t) = (1 - 2t)^2 (w0 = w2 = 1, w1 = -1) is the preimage of the data
    p5 - p0 = int w^2 = 1/5, d0 = d1 = 1: one of the four Hermite solutions has a
    cusp at t = 1/2. hermite must return a cusp-free solution or refuse."""
    a, b = (0.0, 0.0, 0.0), (0.2, 0.0, 0.0)
    p = attempt(PH.hermite, a, b, 5.0, 5.0)  # |d| = 5 |p5 - p0| = 1
    if p is not None:
        check_path(p, a, b, 2, None)
        assert p.max_curvature < 1e6


@pytest.mark.parametrize("c", [(1.0, 1.0), (0.25, 4.0), (4.0, 0.25)])
def test_planar_ph_reversed_tangents(c):
    """Tangents opposite to the chord: sqrt(d0) on the branch cut of the square root."""
    for a, b in [((0.0, 0.0, PI), (1.0, 0.0, PI)), ((0.0, 0.0, PI), (1.0, 0.0, -PI)),
                 ((0.0, 0.0, 0.0), (1.0, 0.0, PI)), ((0.0, 0.0, PI / 2), (0.0, 1.0, -PI / 2))]:
        p = attempt(PH.hermite, a, b, *c)
        if p is not None:
            check_path(p, a, b, 2, None)


@pytest.mark.parametrize("c", [(1.0, 1.0), (0.25, 4.0)])
def test_spatial_ph_tangent_against_the_chord(c):
    """delta = -chord direction is the singular point (lambda = -1) of the preimage
    formula A(d, phi): the module must rotate the frame, not divide by 1 + lambda."""
    for a, b in [((0.0, 0.0, 0.0, PI, 0.0), (1.0, 0.0, 0.0, PI, 0.0)),
                 ((0.0, 0.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, PI, 0.0)),
                 ((0.0, 0.0, 0.0, 0.0, 1.4), (0.0, 0.0, 1.0, 0.0, -1.4)),
                 ((0.0, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0, -1.0, 0.0, 0.0))]:
        p = attempt(PH3.hermite, a, b, *c)
        if p is not None:
            check_path(p, a, b, 3, None)


@pytest.mark.parametrize("name", ["ph", "ph3d"])
def test_ph_coincident_positions_refused(name):
    fam = get_family(name)
    lim = limits_for(name, 1.0)
    a = (3.0, 4.0, 1.0) if fam.dim == 2 else (3.0, 4.0, 5.0, 1.0, 0.0)
    with pytest.raises(NoPathError, match="coincide"):
        fam.shortest(a, a, lim)
    with pytest.raises(NoPathError, match="coincide"):
        fam.build(a, a, {}, lim)


# ------------------------------------------------------------------ scale covariance

@FAST
@given(data=st.data())
def test_dubins_scale_covariance(data):
    """L(l a, l b, l r) = l L(a, b, r): a property no sign or branch error survives
    across twelve orders of magnitude."""
    fam = get_family("dubins")
    a, b = data.draw(pose_pair(2, 1.0))
    assume(max(abs(v) for v in a[:2] + b[:2]) < 1e3)
    lam = data.draw(st.sampled_from([1e-6, 1e-3, 10.0, 1e4, 1e6]))
    p = fam.shortest(a, b, Limits(kappa_max=1.0))
    sa = (a[0] * lam, a[1] * lam, a[2])
    sb = (b[0] * lam, b[1] * lam, b[2])
    q = fam.shortest(sa, sb, Limits(kappa_max=1.0 / lam))
    assert abs(q.length - lam * p.length) <= 1e-6 * lam * max(p.length, 1.0)


@FAST
@given(data=st.data())
def test_dubins_length_bounds(data):
    """chord <= L(CSC) <= chord + 2 r + 4 pi r: the straight segment is at most the
    distance between the circle centres and each arc under a full turn."""
    fam = get_family("dubins")
    a, b = data.draw(pose_pair(2, 1.0))
    L = fam.shortest(a, b, Limits(kappa_max=1.0)).length
    chord = math.hypot(b[0] - a[0], b[1] - a[1])
    sc = scale_of(np.asarray(a), np.asarray(b), L)
    assert chord - 1e-9 * sc <= L <= chord + 2.0 + 4.0 * PI + 1e-9 * sc
