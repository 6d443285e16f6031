"""The culling margins hold every pair the exact test meets, in its float type and root method.

Packets (general rays) and the lights' cells pair rays with shapes through the
shapes' bounding spheres, widened by how far beyond them the exact test can
still meet a ray (RootMethod.rounding_slack, core.margins). Float32 textbook roots lose digits
as |f|^2 / R grows (a small sphere far off) and an ellipsoid's as cond(M)^2:
they meet rays well off the shape, and the fast paths must meet the same ones.
An ellipsoid's bounding sphere touches it at the tips of its longest axis, so
rays grazing a tip are where the cells' margin is tested. Nothing looser than
equality with the definitions (spheres.any_hit, nearest_hit: every shape, one
at a time) is justified: the paths only choose the pairs.
"""

import numpy as np
import pytest

from raytrace_addon.core.aggregate import Aggregate
from raytrace_addon.core.rays import ParallelRays, Rays, RaysToPoint
from raytrace_addon.core.spheres import ROBUST_ROOTS, ROOT_METHODS, Shapes, any_hit, nearest_hit

SUN = np.array([0.3, -0.4, 0.866]) / np.linalg.norm([0.3, -0.4, 0.866])  # the way shadow rays go


def rotations(rng, n):
    q, r = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    return q * np.sign(np.diagonal(r, axis1=1, axis2=2))[:, None, :]


def scene_and_grazing_points(rng):
    """30 random ellipsoids (axes 0.2 .. 2, cond(M) up to 10) and a needle (axes 3, 0.003, 0.006:
    cond(M) 1000) whose longest axis lies across SUN; the points of rays that pass its tip, half
    within a few ulps either side, half up to 1 beyond (where float32 textbook roots, losing
    digits to cond(M)^2, still meet it), and the tip."""
    n = 30
    centres = rng.uniform(-5, 5, (n, 3))
    matrices = rotations(rng, n) * rng.uniform(0.2, 2.0, (n, 1, 3))
    across = np.cross(SUN, [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across)
    third = np.cross(SUN, across)
    tip_matrix = np.column_stack((3.0 * across, 0.003 * SUN, 0.006 * third))  # columns: the axes, scaled
    tip_centre = np.array([8.0, 8.0, 0.0])
    shapes = Shapes(np.vstack((centres, tip_centre)), np.concatenate((matrices, tip_matrix[None])))
    m = 1500
    offset = np.where(np.arange(m) % 2, rng.integers(-64, 65, m) * np.finfo(np.float64).eps * 3.0,
                      rng.uniform(0.0, 1.0, m))
    aside = rng.uniform(-0.002, 0.002, m) * (offset > 1e-9)  # the far ones spread across the needle
    tip = tip_centre + (3.0 + offset)[:, None] * across + aside[:, None] * third
    grazing = tip - rng.uniform(2.0, 6.0, (m, 1)) * SUN  # behind the tip, the ray passing it along SUN
    return shapes, grazing, tip_centre + 3.0 * across


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("method", list(ROOT_METHODS.values()), ids=list(ROOT_METHODS))
@pytest.mark.parametrize("light", ["sun", "point"])
def test_ellipsoids_block_shadow_rays_as_their_exact_test_does(light, method, dtype):
    rng = np.random.default_rng(8)
    shapes, grazing, tip = scene_and_grazing_points(rng)
    points = np.vstack((rng.uniform(-7, 7, (3000, 3)), grazing))
    n = len(points)
    t_min = rng.uniform(0.0, 0.5, n) * (rng.random(n) < 0.5)
    t_min[-len(grazing):] = 0.0
    skip = np.where(rng.random(n) < 0.3, rng.integers(0, len(shapes), n), -1)
    skip[-len(grazing):] = -1

    def shadow_rays(rows):
        if light == "sun":
            return ParallelRays(points[rows], np.tile(SUN, (len(rows), 1)), t_min[rows], np.full(len(rows), np.inf))
        # Far along SUN beyond the grazed tip: the rays to it pass it within ulps too.
        point = tip + 1e3 * SUN
        to_light = point - points[rows]
        distance = np.linalg.norm(to_light, axis=1)
        return RaysToPoint(points[rows], to_light / distance[:, None], t_min[rows], distance, point)

    rays = shadow_rays(np.arange(n))
    aggregate = Aggregate(shapes, method, dtype)
    expected = any_hit(shapes, rays, method, dtype, skip)
    np.testing.assert_array_equal(aggregate.occluded(rays, skip), expected)
    # The grazing rays alone, cells a few hundredths wide about the tip: the margins alone hold the
    # pairs; as the light's typed rays (the cells), and as general rays (packets).
    tip_rays = np.arange(n - len(grazing), n)
    for batch in (shadow_rays(tip_rays), rays.subset(tip_rays)):
        np.testing.assert_array_equal(aggregate.occluded(batch, skip[tip_rays]), expected[tip_rays])
    assert 0.1 * n < expected.sum() < 0.9 * n  # a mix of blocked and open rays
    grazed = expected[-len(grazing):][1::2]  # within ulps of the tip
    if dtype == np.float64 and method is ROBUST_ROOTS:
        assert 0.2 < grazed.mean() < 0.8  # split by the exact test itself


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("method", list(ROOT_METHODS.values()), ids=list(ROOT_METHODS))
def test_packets_meet_what_every_shape_meets_for_small_spheres_far_off(method, dtype):
    """200 spheres of radius 0.01 .. 0.05 up to 170 away from the rays' origins, the rays aimed
    within 0.5 .. 30 radii of them: float32 textbook roots meet many of them off the sphere."""
    rng = np.random.default_rng(3)
    n, m = 200, 8000
    centres = rng.uniform(-100, 100, (n, 3))
    radii = rng.uniform(0.01, 0.05, n)
    shapes = Shapes.spheres(centres, radii)
    k = rng.integers(0, n, m)
    origin = rng.uniform(-1, 1, (m, 3))
    target = centres[k] + rng.normal(size=(m, 3)) * radii[k][:, None] * rng.uniform(0.5, 30, (m, 1))
    direction = (target - origin) / np.linalg.norm(target - origin, axis=1)[:, None]
    rays = Rays(origin, direction, np.zeros(m), np.full(m, np.inf))
    aggregate = Aggregate(shapes, method, dtype)
    expected = any_hit(shapes, rays, method, dtype)
    np.testing.assert_array_equal(aggregate.occluded(rays), expected)
    np.testing.assert_array_equal(aggregate.nearest_hit(rays).object_index,
                                  nearest_hit(shapes, rays, method, dtype).object_index)
    assert 0.01 * m < expected.sum() < 0.5 * m


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("method", list(ROOT_METHODS.values()), ids=list(ROOT_METHODS))
@pytest.mark.parametrize("light", ["sun", "point"])
def test_the_lights_cells_block_as_any_hit_past_a_small_sphere_far_off(light, method, dtype):
    """Shadow rays passing 0.5 .. 3 radii from a sphere of radius 0.01 some 80 from the origin, from
    points 5 .. 60 before it, towards a sun along the line or a point light beyond: float32 textbook
    roots meet it off its outline, and the cells (sun: the plane test, lamp: the cones) must meet
    the same rays."""
    rng = np.random.default_rng(5)
    centre, R = np.array([60.0, 40.0, 30.0]), 0.01
    shapes = Shapes.spheres(np.vstack((centre, rng.uniform(-80, 80, (40, 3)))), np.r_[R, rng.uniform(0.01, 0.05, 40)])
    light_point = np.array([120.0, 80.0, 60.0])
    axis = (light_point - centre) / np.linalg.norm(light_point - centre)
    a = np.cross(axis, [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    b = np.cross(axis, a)
    m = 6000
    gap, angle = rng.uniform(0.5, 3.0, m) * R, rng.uniform(0.0, 2.0 * np.pi, m)
    passing = centre + (gap * np.cos(angle))[:, None] * a + (gap * np.sin(angle))[:, None] * b
    points = passing - rng.uniform(5.0, 60.0, (m, 1)) * axis
    if light == "sun":
        rays = ParallelRays(points, np.tile(axis, (m, 1)), np.zeros(m), np.full(m, np.inf))
    else:
        to_light = light_point - points
        distance = np.linalg.norm(to_light, axis=1)
        rays = RaysToPoint(points, to_light / distance[:, None], np.zeros(m), distance, light_point)
    expected = any_hit(shapes, rays, method, dtype)
    np.testing.assert_array_equal(Aggregate(shapes, method, dtype).occluded(rays), expected)
    assert 0.1 * m < expected.sum() < 0.9 * m


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_the_suns_plane_test_leaves_rays_grazing_an_outline_to_the_exact_test(dtype):
    """Sun rays passing a sphere within 64 ulps of its outline: the plane test's gap (in the frame
    along l) and the robust roots' (f_perp in world space) round differently there, so such pairs
    go to the exact test; before, 0.5-3% of them (float64) and half (float32) differed from any_hit."""
    rng = np.random.default_rng(9)
    centre, R = rng.uniform(-20, 20, 3), 1.7
    shapes = Shapes.spheres(np.vstack((centre, rng.uniform(-30, 30, (5, 3)))), np.r_[R, rng.uniform(0.1, 1, 5)])
    l = rng.normal(size=3)
    l /= np.linalg.norm(l)
    a = np.cross(l, [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    b = np.cross(l, a)
    m = 20000
    angle = rng.uniform(0.0, 2.0 * np.pi, m)
    r = R * (1.0 + rng.integers(-64, 65, m) * np.finfo(np.float64).eps)
    outline = centre + (r * np.cos(angle))[:, None] * a + (r * np.sin(angle))[:, None] * b
    points = outline - rng.uniform(1, 10, (m, 1)) * l
    rays = ParallelRays(points, np.tile(l, (m, 1)), np.zeros(m), np.full(m, np.inf))
    expected = any_hit(shapes, rays, ROBUST_ROOTS, dtype)
    np.testing.assert_array_equal(Aggregate(shapes, ROBUST_ROOTS, dtype).occluded(rays), expected)
    assert 0.2 * m < expected.sum() < 0.8 * m
