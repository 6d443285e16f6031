"""Ray-sphere roots where the textbook formula fails, against exact fractions.

The reference (highprec.Quadratic) solves |f + t d|^2 = R^2 exactly for the
float inputs the core was given, so every difference is the algorithm's error.

The bound asserted for the robust roots, and why
-------------------------------------------------
With unit roundoff u = eps/2, a first-order count of the robust path
(f = o - c: 1 rounding; b' = f.d and a = d.d: 3 each; f_perp = f - (b'/a) d:
3; |f_perp| and |f|: 3 each plus the sqrt; (R - |f_perp|)(R + |f_perp|): 3;
q, c/q, q/a: 3) gives roots that are exact for a ray whose origin is moved by
at most about 16 u (|f| + R). Moving the origin by delta moves a root by
delta / |d| along the ray, and by delta * b / (h |d|) across it (b the ray's
distance to the centre, h = sqrt(R^2 - b^2) the half chord: d h / d b = -b/h).
So we assert

    |t - t_exact| <= 16 eps (|f| + R) (1 + b/h) / |d|          (BOUND_ULPS = 16)

i.e. twice the first-order count (second-order terms and the c/q route have
a few more roundings). The same backward error can turn a hit into a miss (or
back) only for a ray passing within 16 eps (|f| + R) of the silhouette, so the
hit/miss decision must agree with the reference everywhere else.

Why the textbook fails it: D = B^2 - 4AC is a difference of two numbers of
size 4 |f|^2 |d|^2, so it carries an absolute error of about 8 u |f|^2 |d|^2,
and sqrt(D)/2A an error of about 2 u |f|^2 / (h |d|): larger than the bound
above by about |f| / (16 R). Beyond |f| ~ 50 R it must fail, and the tests of
the naive path below are expected failures (strict: if one passes, it is
reported).
"""

import math

import numpy as np
import pytest

from highprec import quadratics
from raytrace_addon.core.spheres import ROBUST_ROOTS, TEXTBOOK_ROOTS, Shapes, robust_roots, shape_distances

BOUND_ULPS = 16


def unit(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def roots_in(dtype, method, o, d, c, R):
    o, d, c = (np.asarray(a).astype(dtype) for a in (o, d, c))
    near, far = method.roots(o, d, c, dtype(R))
    # The reference is taken from the same cast inputs.
    return near.astype(np.float64), far.astype(np.float64), (o, d, c, dtype(R))


def errors(dtype, method, o, d, c, R):
    """Per-ray (error / bound) of both roots, and the hit/miss disagreements.

    Returns (worst ratio over rays that hit, rays whose hit/miss differs from
    the reference although they are farther than the bound from the silhouette,
    the largest relative error |t - t_exact| / |t_exact|).
    """
    near, far, cast = roots_in(dtype, method, o, d, c, R)
    exact = quadratics(*cast)
    eps = np.finfo(dtype).eps
    worst, wrong_hits, worst_rel = 0.0, 0, 0.0
    for i, q in enumerate(exact):
        slack = BOUND_ULPS * eps * (q.f_len + q.R)
        got_hit = not math.isnan(near[i])
        if got_hit != q.hit:
            if abs(q.silhouette_gap) > slack:
                wrong_hits += 1
            continue
        if not q.hit:
            continue
        bound = slack * q.amplification() / q.d_len
        err = max(abs(near[i] - q.t_near), abs(far[i] - q.t_far))
        worst = max(worst, err / bound)
        for t, t_exact in ((near[i], q.t_near), (far[i], q.t_far)):
            if t_exact != 0:
                worst_rel = max(worst_rel, abs(t - t_exact) / abs(t_exact))
    return worst, wrong_hits, worst_rel


def assert_within_bound(dtype, method, o, d, c, R):
    worst, wrong_hits, _ = errors(dtype, method, o, d, c, R)
    assert wrong_hits == 0, f"{wrong_hits} rays decided hit/miss against the reference"
    assert worst <= 1.0, f"error reached {worst:.3g} x the bound"


def far_sphere_rays(distance, n=64, seed=0):
    """Rays from the origin to a radius-1 sphere `distance` away, in a random
    direction, aimed at points of its central disc of radius 0.9 (so b <= 0.9,
    1 + b/h <= 3.1: the distance alone makes these hard)."""
    rng = np.random.default_rng(seed)
    axis = unit(rng.normal(size=3))
    c = distance * axis
    side = unit(np.cross(axis, rng.normal(size=(n, 3))))
    radius = 0.9 * np.sqrt(rng.random(n))
    d = unit(c + radius[:, None] * side)
    return np.zeros((n, 3)), d, c, 1.0


FAR64 = [1e3, 1e4, 1e5, 1e6, 1e7]
FAR32 = [1e2, 1e3, 1e4]
FAR_CASES = [(np.float64, x) for x in FAR64] + [(np.float32, x) for x in FAR32]
FAR_IDS = [f"{dt.__name__}-{x:g}" for dt, x in FAR_CASES]


@pytest.mark.parametrize("dtype, distance", FAR_CASES, ids=FAR_IDS)
def test_far_small_sphere_robust(dtype, distance):
    assert_within_bound(dtype, ROBUST_ROOTS, *far_sphere_rays(distance))


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="the textbook's B^2 - 4AC cancels: error ~ |f|/(16 R) x the bound")
@pytest.mark.parametrize("dtype, distance", FAR_CASES, ids=FAR_IDS)
def test_far_small_sphere_textbook_fails(dtype, distance):
    assert_within_bound(dtype, TEXTBOOK_ROOTS, *far_sphere_rays(distance))


def test_far_sphere_through_shape_distances_and_hit_points():
    """The same far rays through Shapes/shape_distances (unit directions, world
    units, t range): t within the bound, and hit points on the sphere to
    16 eps (|f| + R) (the bound on t times |d| = 1, plus the point's rounding)."""
    o, d, c, R = far_sphere_rays(1e7)
    shapes = Shapes.spheres([c], [R])
    t = shape_distances(shapes, 0, o, d, np.zeros(len(d)), np.full(len(d), np.inf))
    eps = np.finfo(np.float64).eps
    for ti, q in zip(t, quadratics(o, d, c, R)):
        assert abs(ti - q.t_near) <= BOUND_ULPS * eps * (q.f_len + R) * q.amplification()
    p = o + t[:, None] * d
    radius_error = np.abs(np.linalg.norm(p - c, axis=1) - R)
    assert radius_error.max() <= BOUND_ULPS * eps * 1e7 * 3.1


def huge_sphere_rays(n=64, seed=1):
    """A sphere of radius 6.4e6 (the Earth in metres) with ray origins one unit
    above its surface near the top, rays going down at random angles (so t ~ 1
    to a few units), and some going up (misses)."""
    rng = np.random.default_rng(seed)
    R = 6.4e6
    c = np.array([0.0, 0.0, -R])
    normal = unit(np.column_stack((1e-3 * rng.normal(size=(n, 2)), np.ones(n))))
    o = c + (R + 1.0) * normal
    d = unit(rng.normal(size=(n, 3)))
    d[: n * 3 // 4, 2] = -np.abs(d[: n * 3 // 4, 2]) - 0.2
    return o, unit(d), c, R


@pytest.mark.parametrize("dtype", [np.float64, np.float32], ids=["float64", "float32"])
def test_huge_sphere_origin_one_unit_above(dtype):
    """float64: the bound is 16 eps * 1.28e7 * (1 + b/h) ~ 4.5e-8 (1 + b/h)
    for a hit at t ~ 1: a relative error of a few 1e-8 at worst.
    float32: the bound holds too, but it exceeds t itself: |o - c| = 6.4e6 has
    an ulp of 0.5 in float32, so no float32 method can place a hit one unit
    away; the core's default float64 is the precision for such scenes."""
    assert_within_bound(dtype, ROBUST_ROOTS, *huge_sphere_rays())


def grazing_rays(k, distance, n=64, seed=2):
    """Rays whose distance from a unit sphere's centre is b = (1 - 10^-k) R,
    starting `distance` before the closest approach: h = sqrt(1 - b^2) ~
    sqrt(2) 10^(-k/2), so the roots' condition number 1 + b/h ~ 1/sqrt(2 (1 - b/R))
    is about 8, 72 and 708 for k = 2, 4, 6."""
    rng = np.random.default_rng(seed + k)
    d = unit(rng.normal(size=(n, 3)))
    across = unit(np.cross(d, rng.normal(size=(n, 3))))
    b = 1.0 - 10.0 ** -k
    return -distance * d - b * across, d, np.zeros(3), 1.0


GRAZE_CASES = [(dt, k) for dt in (np.float64, np.float32) for k in (2, 4, 6)]
GRAZE_IDS = [f"{dt.__name__}-k{k}" for dt, k in GRAZE_CASES]


@pytest.mark.parametrize("dtype, k", GRAZE_CASES, ids=GRAZE_IDS)
def test_grazing_rays_robust(dtype, k):
    """At 4 R (near) and 50 R (farther) from the sphere. In float32 at k = 6 the
    silhouette gap 1e-6 is below 16 eps (|f| + R), so there a miss is allowed
    (the ray is within rounding of tangent); at every other case hits must be
    hits."""
    for distance in (4.0, 50.0):
        assert_within_bound(dtype, ROBUST_ROOTS, *grazing_rays(k, distance))


# float32 at k = 6 is beyond float32's resolution at 50 R for any method (see
# above), so the textbook's loss there is not a failure the bound can show.
GRAZE_TEXTBOOK = [case for case in GRAZE_CASES if case != (np.float32, 6)]


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="B^2 - 4AC cancels: at 50 R the error is ~3x the bound")
@pytest.mark.parametrize(
    "dtype, k", GRAZE_TEXTBOOK, ids=[f"{dt.__name__}-k{k}" for dt, k in GRAZE_TEXTBOOK],
)
def test_grazing_rays_textbook_fails(dtype, k):
    assert_within_bound(dtype, TEXTBOOK_ROOTS, *grazing_rays(k, 50.0))


@pytest.mark.parametrize("dtype", [np.float64, np.float32], ids=["float64", "float32"])
@pytest.mark.parametrize("R", [1.0, 1e3])
def test_origin_on_the_sphere(dtype, R):
    """Origins on the surface (rounded to the float grid, so within an ulp on
    either side), random directions: the roots are 0 and the chord (or minus
    it), each within the bound; |f| ~ R so the bound is 32 eps R (1 + b/h)."""
    rng = np.random.default_rng(3)
    n = 64
    c = np.array([0.3, -0.2, 0.1]) * R
    o = c + R * unit(rng.normal(size=(n, 3)))
    d = unit(rng.normal(size=(n, 3)))
    assert_within_bound(dtype, ROBUST_ROOTS, o, d, c, R)


def test_origin_exactly_on_the_sphere():
    """o = (1, 0, 0) on the unit sphere: C = 0 exactly, so one root is exactly 0
    and the other is -2 b'/a; the nearest-root rule from t_min = 0 returns the hit at 0
    (why secondary rays skip their own convex shape instead)."""
    o = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    d = unit(np.array([[-1.0, 0.5, 0.0], [1.0, 0.5, 0.0]]))  # into, out of the sphere
    near, far = robust_roots(o, d, np.zeros(3), 1.0)
    chord = 2 * abs(d[:, 0])
    assert near[0] == 0.0 and abs(far[0] - chord[0]) <= 4 * np.finfo(float).eps
    assert far[1] == 0.0 and abs(near[1] + chord[1]) <= 4 * np.finfo(float).eps
    t = ROBUST_ROOTS.nearest(near, far, 0.0, np.inf)
    assert (t == 0.0).all()


def test_origin_exactly_at_the_centre():
    """f = 0: b' = 0, so sign(b') is +1 by copysign, q = -sqrt(a) R, and the
    roots are -+ R / |d| exactly up to the sqrt and division (4 eps)."""
    d = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 1e-3]])
    near, far = robust_roots(np.zeros((2, 3)), d, np.zeros(3), 2.0)
    expected = 2.0 / np.linalg.norm(d, axis=1)
    np.testing.assert_allclose(far, expected, rtol=4 * np.finfo(float).eps)
    np.testing.assert_allclose(near, -expected, rtol=4 * np.finfo(float).eps)


@pytest.mark.parametrize("dtype", [np.float64, np.float32], ids=["float64", "float32"])
def test_origin_inside_the_sphere(dtype):
    """Origins anywhere inside (|f| <= R): near root negative, far positive,
    both within the bound (here 16 eps (|f| + R) <= 32 eps R times 1 + b/h);
    the nearest-root rule from t_min = 0 returns the far root."""
    rng = np.random.default_rng(4)
    n, R = 64, 5.0
    c = np.array([10.0, -3.0, 2.0])
    o = c + R * 0.999 * rng.random(n)[:, None] ** (1 / 3) * unit(rng.normal(size=(n, 3)))
    d = unit(rng.normal(size=(n, 3)))
    assert_within_bound(dtype, ROBUST_ROOTS, o, d, c, R)
    near, far, _ = roots_in(dtype, ROBUST_ROOTS, o, d, c, R)
    assert (near < 0).all() and (far > 0).all()
    np.testing.assert_array_equal(ROBUST_ROOTS.nearest(near, far, 0.0, np.inf), far)


def test_sphere_behind_the_origin():
    """A sphere behind the ray: both roots negative (accurate, within the
    bound), and no hit in t >= 0."""
    rng = np.random.default_rng(5)
    n = 64
    d = unit(rng.normal(size=(n, 3)))
    c = np.array([1.0, 2.0, 3.0])
    o = c + 10.0 * d + 0.5 * unit(np.cross(d, rng.normal(size=(n, 3))))
    assert_within_bound(np.float64, ROBUST_ROOTS, o, d, c, 1.0)
    near, far = robust_roots(o, d, c, 1.0)
    assert (far < 0).all()
    assert np.isinf(ROBUST_ROOTS.nearest(near, far, 0.0, np.inf)).all()
    shapes = Shapes.spheres([c], [1.0])
    assert np.isinf(shape_distances(shapes, 0, o, d, np.zeros(n), np.full(n, np.inf))).all()


@pytest.mark.parametrize("length", [1e-3, 1e3])
@pytest.mark.parametrize("method", [ROBUST_ROOTS, TEXTBOOK_ROOTS])
def test_direction_lengths(length, method):
    """Non-unit directions: roots scale as 1/|d|, and so does the bound, so
    neither method may lose accuracy to the length (1e-3 and 1e3 are not
    powers of two, so scaling rounds: that is in the bound's count). At
    |f| = 4 R the textbook's expected error, |f|/(16 R) of the bound, is 1/4
    of it, so both methods are held to the bound here."""
    o, d, c, R = far_sphere_rays(4.0, seed=6)
    assert_within_bound(np.float64, method, o, length * d, c, R)
    assert_within_bound(np.float32, method, o, length * d, c, R)


def test_t_max_and_t_min_exactly_at_the_hit():
    """The t range is closed: t_max = t_near keeps the hit, the next float
    below drops it (the far root is farther still); t_min = t_near keeps the
    near root, the next float above moves to the far root."""
    o, d, c, R = np.array([[-2.0, 7.0, 17.0]]), np.array([[0.0, 0.0, -1.0]]), np.array([-3.0, 5.0, 3.0]), 8.0
    shapes = Shapes.spheres([c], [R])
    near, far = robust_roots(o, d, c, R)
    inf = np.full(1, np.inf)
    at = shape_distances(shapes, 0, o, d, np.zeros(1), near)
    assert at[0] == near[0]
    below = shape_distances(shapes, 0, o, d, np.zeros(1), np.nextafter(near, -np.inf))
    assert np.isinf(below[0])
    assert shape_distances(shapes, 0, o, d, near, inf)[0] == near[0]
    assert shape_distances(shapes, 0, o, d, np.nextafter(near, np.inf), inf)[0] == far[0]
    # The far root as t_max from inside the range: both ends inclusive.
    assert shape_distances(shapes, 0, o, d, np.nextafter(near, np.inf), far)[0] == far[0]
    assert np.isinf(shape_distances(shapes, 0, o, d, np.nextafter(near, np.inf), np.nextafter(far, -np.inf))[0])
