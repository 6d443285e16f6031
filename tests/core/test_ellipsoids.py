"""Ellipsoids (a sphere under a non-uniform scale and a rotation) and the hit record.

Reference: the ray mapped exactly (fractions) into the unit sphere's space by
the exact inverse of the float matrix M; t is shared by both spaces, so the
exact world distance along the unit direction comes out directly.

Bound on t, and why: the core maps the ray with a computed inverse X of M,
|X - M^-1| <~ eps cond(M) |M^-1|, which moves the unit-space origin by about
eps cond(M) |f| / s_min (f = o - c, s_min the smallest scale); then it solves a
unit-sphere problem with the sphere bound of test_hard_cases,
16 eps (|f_u| + 1)(1 + b/h) / |d_u| (f_u, d_u, b, h in unit space). Both
perturbations act on the unit-space origin, so

    |t - t_exact| <= 16 eps (1 + b/h) (|f_u| + 1 + cond(M) |f| / s_min) / |d_u|.

Normals by the inverse transpose, n ~ M^-T M^-1 (p - c), are compared with
the analytic gradient of the axis-aligned form in the ellipsoid's own frame,
Rot (q_x / s_x^2, q_y / s_y^2, q_z / s_z^2), q = Rot^T (p - c). A point moved
by dp along the surface turns the normal by at most kappa_max |dp|, with the
largest curvature kappa_max = s_max / s_min^2; the normal's own arithmetic
(a product of two inverses) adds about 16 eps cond(M)^2.
"""

import numpy as np
import pytest

from highprec import ellipsoid_roots
from raytrace_addon.core.camera import Rays
from raytrace_addon.core.hit import MISS
from raytrace_addon.core.spheres import Shapes, inverse_3x3, nearest_hit, shape_distances

BOUND_ULPS = 16


def unit(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def random_ellipsoid_and_rays(rng, n=48):
    scales = rng.uniform(0.5, 3.0, size=3)
    rot = rotation(rng)
    matrix = rot @ np.diag(scales)
    centre = rng.uniform(-20, 20, size=3)
    # Aim at points of the ellipsoid's image of the unit disc of radius 0.9
    # across the ray, from 10 to 40 units away: b <= 0.9 in unit space.
    d = unit(rng.normal(size=(n, 3)))
    d_unit = d @ np.linalg.inv(matrix).T
    across = unit(np.cross(d_unit, rng.normal(size=(n, 3))))
    target_unit = 0.9 * np.sqrt(rng.random(n))[:, None] * across
    target = centre + target_unit @ matrix.T
    o = target - rng.uniform(10, 40, size=(n, 1)) * d
    return scales, rot, matrix, centre, o, d


@pytest.mark.parametrize("dtype", [np.float64, np.float32], ids=["float64", "float32"])
def test_ellipsoid_distances_against_exact_fractions(dtype):
    rng = np.random.default_rng(10)
    eps = np.finfo(dtype).eps
    worst = 0.0
    for _ in range(6):
        scales, rot, matrix, centre, o, d = random_ellipsoid_and_rays(rng)
        shapes = Shapes([centre], [matrix])
        assert not shapes.is_sphere[0]
        n = len(d)
        t = shape_distances(shapes, 0, o, d, np.zeros(n), np.full(n, np.inf), dtype=dtype)
        inv = np.linalg.inv(matrix)
        cond = scales.max() / scales.min()
        for i in range(n):
            # The exact problem is the one the core was given after its cast.
            oi, di = o[i].astype(dtype), d[i].astype(dtype)
            ci, mi = centre.astype(dtype), matrix.astype(dtype)
            t_exact, _ = ellipsoid_roots(oi, di, ci, mi)
            f = o[i] - centre
            f_u, d_u = inv @ f, inv @ d[i]
            b = np.linalg.norm(np.cross(f_u, d_u)) / np.linalg.norm(d_u)
            h = np.sqrt(1 - b * b)
            bound = BOUND_ULPS * eps * (1 + b / h) * (
                np.linalg.norm(f_u) + 1 + cond * np.linalg.norm(f) / scales.min()
            ) / np.linalg.norm(d_u)
            assert abs(t[i] - t_exact) <= bound
            worst = max(worst, abs(t[i] - t_exact) / bound)
    assert worst > 0  # the comparison saw real rounding, not identical arithmetic


def test_ellipsoid_normals_by_inverse_transpose_match_the_gradient():
    rng = np.random.default_rng(11)
    eps = np.finfo(np.float64).eps
    for _ in range(6):
        scales, rot, matrix, centre, o, d = random_ellipsoid_and_rays(rng)
        shapes = Shapes([centre], [matrix])
        n = len(d)
        rays = Rays(o, d, np.zeros(n), np.full(n, np.inf))
        hit = nearest_hit(shapes, rays)
        assert (hit.object_index == 0).all()
        t_exact = np.array([ellipsoid_roots(o[i], d[i], centre, matrix)[0] for i in range(n)])
        p_exact = o + t_exact[:, None] * d
        q = (p_exact - centre) @ rot  # rows: Rot^T (p - c)
        gradient = unit((q / scales**2) @ rot.T)
        cond = scales.max() / scales.min()
        kappa = scales.max() / scales.min() ** 2
        # |dp| <= |dt| (unit d) plus the position's rounding, eps |p|.
        dp = np.abs(hit.distance - t_exact) + eps * np.linalg.norm(p_exact, axis=1)
        bound = kappa * dp + BOUND_ULPS * eps * cond**2
        assert (np.linalg.norm(hit.normal - gradient, axis=1) <= bound).all()
        assert np.allclose(np.linalg.norm(hit.normal, axis=1), 1.0, rtol=0, atol=4 * eps)
        # Outward: the normal faces back along the entering ray.
        assert (np.einsum("ij,ij->i", hit.normal, d) < 0).all()


def test_ellipsoid_distance_is_in_world_units():
    """Semi-axes (2, 1, 1): from (10, 0, 0) along -x the hit is at x = 2, t = 8
    (in the unit sphere's space the same ray has length 1/2 per t and meets
    x = 1 at t = 8 too). Rotated by 90 degrees about z, the long axis is y:
    from (0, 10, 0) along -y, t = 8 again, and along -x from (10, 0, 0), t = 9."""
    shapes = Shapes([(0, 0, 0)], [np.diag([2.0, 1.0, 1.0])])
    t = shape_distances(shapes, 0, np.array([[10.0, 0, 0]]), np.array([[-1.0, 0, 0]]), np.zeros(1), np.full(1, np.inf))
    assert t[0] == 8.0
    quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    turned = Shapes([(0, 0, 0)], [quarter @ np.diag([2.0, 1.0, 1.0])])
    o = np.array([[0.0, 10.0, 0.0], [10.0, 0.0, 0.0]])
    d = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0]])
    t = shape_distances(turned, 0, o, d, np.zeros(2), np.full(2, np.inf))
    np.testing.assert_allclose(t, [8.0, 9.0], rtol=0, atol=8 * np.finfo(float).eps * 10)
    hit = nearest_hit(turned, Rays(o, d, np.zeros(2), np.full(2, np.inf)))
    np.testing.assert_allclose(hit.normal, [[0, 1, 0], [1, 0, 0]], atol=8 * np.finfo(float).eps)


def test_rotated_sphere_is_a_sphere():
    """R * Rot is still a sphere of radius R: same distances as the plain one
    (to 16 eps of the scene's size: the SVD and the rotation round)."""
    rng = np.random.default_rng(12)
    rot = rotation(rng)
    plain = Shapes.spheres([(1.0, 2.0, 3.0)], [2.5])
    turned = Shapes([(1.0, 2.0, 3.0)], [2.5 * rot])
    assert turned.is_sphere[0] and abs(turned.radius[0] - 2.5) <= 16 * np.finfo(float).eps * 2.5
    o = rng.uniform(-10, 10, size=(64, 3))
    d = unit((1.0, 2.0, 3.0) + rng.uniform(-1.5, 1.5, size=(64, 3)) - o)
    t0 = shape_distances(plain, 0, o, d, np.zeros(64), np.full(64, np.inf))
    t1 = shape_distances(turned, 0, o, d, np.zeros(64), np.full(64, np.inf))
    assert np.isfinite(t0).sum() > 32
    np.testing.assert_array_equal(np.isfinite(t0), np.isfinite(t1))
    hits = np.isfinite(t0)
    assert np.abs(t0[hits] - t1[hits]).max() <= 16 * np.finfo(float).eps * 40 * 10


def test_hit_record_fields():
    """distance along the unit direction (inf on a miss), world position, unit
    outward normal, object index (-1 on a miss); the nearest of two shapes."""
    shapes = Shapes.spheres([(0, 0, 0), (0, 0, -5)], [1.0, 2.0])
    o = np.array([[0.0, 0.0, 10.0], [5.0, 5.0, 10.0], [0.0, 0.0, -20.0]])
    d = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    hit = nearest_hit(shapes, Rays(o, d, np.zeros(3), np.full(3, np.inf)))
    np.testing.assert_array_equal(hit.object_index, [0, MISS, 1])
    np.testing.assert_array_equal(hit.distance, [9.0, np.inf, 13.0])
    np.testing.assert_array_equal(hit.position[[0, 2]], [[0, 0, 1], [0, 0, -7]])
    np.testing.assert_array_equal(hit.normal[[0, 2]], [[0, 0, 1], [0, 0, -1]])
    assert np.isnan(hit.position[1]).all() and np.isnan(hit.normal[1]).all()
    np.testing.assert_array_equal(hit.hit, [True, False, True])
    # skip_object: ray 0 ignores shape 0 and goes on to shape 1 behind it.
    hit = nearest_hit(shapes, Rays(o[:1], d[:1], np.zeros(1), np.full(1, np.inf)), skip_object=np.array([0]))
    assert hit.object_index[0] == 1 and hit.distance[0] == 13.0


def test_mirrored_scale_keeps_distances_and_outward_normals():
    """A negative scale (Blender's mirror, det M < 0) describes the same point
    set: M diag(-1, 1, 1) maps the unit sphere onto itself first. Distances
    equal the unmirrored ellipsoid's, normals still point outward (the inverse
    transpose product M^-T M^-1 does not see the sign). Both go through the same
    arithmetic up to signs (LU pivots on absolute values, so the LU of
    M diag(-1, 1, 1) is M's with one column's signs flipped), so distances
    agree to 4 eps of their size (< 40), allowing for a reordered sum."""
    rng = np.random.default_rng(13)
    scales, rot, matrix, centre, o, d = random_ellipsoid_and_rays(rng)
    n = len(d)
    rays = Rays(o, d, np.zeros(n), np.full(n, np.inf))
    plain = nearest_hit(Shapes([centre], [matrix]), rays)
    mirrored_matrix = matrix @ np.diag([-1.0, 1.0, 1.0])
    assert np.linalg.det(mirrored_matrix) < 0
    mirrored = nearest_hit(Shapes([centre], [mirrored_matrix]), rays)
    eps = np.finfo(float).eps
    np.testing.assert_allclose(mirrored.distance, plain.distance, rtol=0, atol=4 * eps * 40)
    # Normals: each is within 16 eps cond^2 of the exact one at its own point
    # (see the module's note), and the points differ by |dt|: kappa |dt| more.
    cond, kappa = scales.max() / scales.min(), scales.max() / scales.min() ** 2
    bound = 2 * BOUND_ULPS * eps * cond**2 + kappa * np.abs(mirrored.distance - plain.distance)
    assert (np.linalg.norm(mirrored.normal - plain.normal, axis=1) <= bound).all()
    assert (np.einsum("ij,ij->i", mirrored.normal, d) < 0).all()


def test_the_closed_form_inverse_is_within_4_cond_eps_of_lapacks():
    """spheres.inverse_3x3 (the adjugate over the determinant, then one step of refinement) against
    np.linalg.inv: every element within 4 cond(M) eps of the largest (the adjugate alone is off by
    up to 13,800 cond eps at cond 1e6, its error growing as cond^2; refined, 2.84 at most measured
    over 800,000 random rotations times scales of 1e-3 to 1e3, Gaussian matrices, uniform scales
    and scaled rotations)."""
    rng = np.random.default_rng(1)
    n = 20_000
    q = np.linalg.qr(rng.normal(size=(n, 3, 3)))[0]
    scales = 10.0 ** rng.uniform(-3, 3, (n, 3))
    cases = [q @ (scales[:, :, None] * np.linalg.qr(rng.normal(size=(n, 3, 3)))[0]),
             rng.normal(size=(n, 3, 3)) * 10.0 ** rng.uniform(-3, 3, (n, 1, 1)),
             np.eye(3) * 10.0 ** rng.uniform(-3, 3, (n, 1, 1)), q * 10.0 ** rng.uniform(-3, 3, (n, 1, 1))]
    for m in cases:
        lapack = np.linalg.inv(m)
        gap = np.abs(inverse_3x3(m) - lapack).max(axis=(1, 2))
        assert (gap <= 4 * np.linalg.cond(m) * np.finfo(float).eps * np.abs(lapack).max(axis=(1, 2))).all()


@pytest.mark.parametrize("kind", ["ellipsoids", "ellipsoids f32", "ellipsoids f32 textbook"])
def test_images_with_the_closed_form_inverse_are_lapacks(kind):
    """The image of every ellipsoid kind of bench.sweep (and the demo's egg, test_pool) is bit for bit
    the one LAPACK's inverse gives; the distance pass moves by ulps (float64: 61 eps at most measured
    at 320 x 180): a last-bit change of M^-1 moves t by the root's conditioning times it, so 2^-40
    relative is stated here, far above that and far below anything a pixel shows."""
    from dataclasses import replace

    from raytrace_addon.bench.sweep import KINDS
    from raytrace_addon.core import Settings, render

    build, settings = KINDS[kind]
    camera, scene = build(160, 90)
    settings = replace(settings, processes=False, threads=1)
    ours = render(camera, scene, settings, outputs=("distance", "object_index"))
    shapes = scene.shapes
    inverse = np.linalg.inv(shapes.matrix)
    object.__setattr__(shapes, "inverse", inverse)
    object.__setattr__(shapes, "normal_matrix", np.einsum("nji,njk->nik", inverse, inverse))
    theirs = render(camera, scene, settings, outputs=("distance", "object_index"))
    np.testing.assert_array_equal(ours.rgba, theirs.rgba)
    np.testing.assert_array_equal(ours.object_index, theirs.object_index)
    np.testing.assert_allclose(ours.distance, theirs.distance, rtol=2.0 ** -40)
