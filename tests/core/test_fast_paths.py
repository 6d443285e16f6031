"""The renderer's fast paths give what the per-ray definitions give.

The perspective grid (core.accel.camera_grid) must reproduce viewing_rays +
nearest_hit + shade pixel for pixel, and shadow rays tested all spheres at
once, a sun's in the plane across l (accel.light_cells.ParallelBundle) and a
point light's as seen from the light (ConvergingBundle), must block exactly
the rays shape_distances says are blocked.
"""

import numpy as np
import pytest

from raytrace_addon.core import Settings, render
from raytrace_addon.core.accel.light_cells import PlaneCells
from raytrace_addon.core.aggregate import Aggregate
from raytrace_addon.core.camera import pixel_rays
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.integrator import shade
from raytrace_addon.core.rays import ParallelRays, Rays, RaysToPoint
from raytrace_addon.core.spheres import ROBUST_ROOTS, ROOT_METHODS, Shapes, nearest_hit, shape_distances


def occluded(shapes, rays, method, dtype, skip):
    return Aggregate(shapes, method, dtype).occluded(rays, skip)


def per_ray_render(camera, scene, settings):
    """Every pixel's k x k rays one by one through the general functions."""
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, settings.samples)
    hit = nearest_hit(scene.shapes, rays, settings.root_method, settings.dtype)
    colour = shade(scene, settings, rays, hit)
    s = settings.samples ** 2
    return colour.reshape(camera.ny, camera.nx, s, 3).mean(axis=2), hit


# float32 textbook is left out: its silhouettes are a coin flip between the
# two evaluations of its cancelling discriminant (1 pixel in 10^4 measured).
@pytest.mark.parametrize("settings", [
    Settings(), Settings(dtype="float32"), Settings(method="textbook"), Settings(samples=2),
    Settings(samples=3, dtype="float32", tile_size=7),
], ids=["float64", "float32", "textbook", "2x2", "3x3-float32-small-tiles"])
def test_grid_path_equals_the_per_ray_path(settings):
    scene, camera = demo_scene(), demo_camera(64, 36)
    expected, hit = per_ray_render(camera, scene, settings)
    result = render(camera, scene, settings, outputs=("distance", "object_index", "normal"))
    np.testing.assert_array_equal(result.rgba[..., :3], expected.astype(np.float32))
    if settings.samples % 2:  # the centre sample is one of the k x k
        centre = (settings.samples ** 2) // 2
        s = settings.samples ** 2
        np.testing.assert_array_equal(result.distance, hit.distance.reshape(camera.ny, camera.nx, s)[..., centre])
        np.testing.assert_array_equal(result.object_index, hit.object_index.reshape(camera.ny, camera.nx, s)[..., centre])


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("method", list(ROOT_METHODS.values()), ids=list(ROOT_METHODS))
def test_sun_shadow_rays_block_as_shape_distances_does(method, dtype):
    rng = np.random.default_rng(3)
    shapes = Shapes.spheres(rng.uniform(-5, 5, (60, 3)), rng.uniform(0.1, 1.0, 60))
    n = 4000
    points = rng.uniform(-6, 6, (n, 3))
    l = np.array([0.3, -0.4, 0.866]) / np.linalg.norm([0.3, -0.4, 0.866])
    t_min = rng.uniform(0.0, 0.5, n) * (rng.random(n) < 0.5)
    rays = ParallelRays(points, np.tile(l, (n, 1)), t_min, np.full(n, np.inf))
    skip = rng.integers(-1, len(shapes), n)
    blocked = occluded(shapes, rays, method, dtype, skip)
    expected = np.zeros(n, dtype=bool)
    for k in range(len(shapes)):
        t = shape_distances(shapes, k, points, rays.direction, t_min, rays.t_max, method, dtype)
        expected |= np.isfinite(t) & (skip != k)
    assert 0.2 * n < expected.sum() < 0.8 * n  # a mix of blocked and open rays
    np.testing.assert_array_equal(blocked, expected)


def blocked_one_shape_at_a_time(shapes, rays, method, dtype, skip):
    expected = np.zeros(len(rays), dtype=bool)
    for k in range(len(shapes)):
        t = shape_distances(shapes, k, rays.origin, rays.direction, rays.t_min, rays.t_max, method, dtype)
        expected |= np.isfinite(t) & (skip != k)
    return expected


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("method", list(ROOT_METHODS.values()), ids=list(ROOT_METHODS))
@pytest.mark.parametrize("light", [(0.5, -0.3, 0.2), (0.0, 0.0, 30.0), (3.1, 2.9, 3.05)],
                         ids=["amid-the-spheres", "far-above", "inside-a-sphere"])
def test_point_light_shadow_rays_block_as_shape_distances_does(light, method, dtype):
    """Rays from points all around (and inside) the spheres to a point light,
    which sits among them, far off, or inside one: every direction from the
    light occurs, so the cells are tested where the projection folds."""
    rng = np.random.default_rng(4)
    centres = rng.uniform(-5, 5, (60, 3))
    centres[0] = (3.0, 3.0, 3.0)  # radius 0.4 or more: it holds the third light
    shapes = Shapes.spheres(centres, np.r_[0.4, rng.uniform(0.1, 1.0, 59)])
    n = 4000
    points = rng.uniform(-6, 6, (n, 3))
    to_light = np.asarray(light) - points
    distance = np.linalg.norm(to_light, axis=1)
    t_min = rng.uniform(0.0, 0.5, n) * (rng.random(n) < 0.5)
    rays = RaysToPoint(points, to_light / distance[:, None], t_min, distance, light)
    skip = rng.integers(-1, len(shapes), n)
    blocked = occluded(shapes, rays, method, dtype, skip)
    expected = blocked_one_shape_at_a_time(shapes, rays, method, dtype, skip)
    assert 0 < expected.sum() < n  # inside a sphere, only rays that skip it get through
    np.testing.assert_array_equal(blocked, expected)


def test_grazing_shadow_rays_are_found_by_the_cells(monkeypatch):
    """Rays passing a sphere within a few ulps of its outline, to a sun and to a
    point light: the cells' margins keep every pair the exact tests decide, so
    any_hit gives what it gives with one cell (every ray against every sphere)."""
    shapes = Shapes.spheres([[0.0, 0.0, 0.0], [4.0, 1.0, 0.0]], [1.0, 0.5])
    rng = np.random.default_rng(5)
    n = 2048  # 32 x 32 cells of 1/8 over [-2, 2]^2: the outline x = -1, y = -1 lies on cell edges
    # In the plane z = -3, 1 +- a few ulps from the z axis (rays along +z graze
    # sphere 0): a third on the outline's leftmost point (-1, 0), a third on its
    # lowest (0, -1), both on cell edges, a third all round; two corners fix the cells.
    offset = rng.integers(-64, 65, n) * np.finfo(np.float64).eps
    across = rng.uniform(-1e-7, 1e-7, n)
    angle = rng.uniform(0, 2 * np.pi, n)
    side = rng.integers(0, 3, n)
    x = np.where(side == 0, -1.0 + offset, np.where(side == 1, across, np.cos(angle) * (1 + offset)))
    y = np.where(side == 0, across, np.where(side == 1, -1.0 + offset, np.sin(angle) * (1 + offset)))
    x[:2], y[:2] = (-2.0, 2.0), (-2.0, 2.0)
    points = np.column_stack((x, y, np.full(n, -3.0)))
    sun = ParallelRays(points, np.tile([0.0, 0.0, 1.0], (n, 1)), np.zeros(n), np.full(n, np.inf))
    light = np.array([0.0, 0.0, 1e6])  # far along +z: the rays to it graze sphere 0 too
    to_light = light - points
    distance = np.linalg.norm(to_light, axis=1)
    towards = RaysToPoint(points, to_light / distance[:, None], np.zeros(n), distance, light)
    skip = np.full(n, -1)
    cases = [(rays, method, dtype) for rays in (sun, towards)
             for method in ROOT_METHODS.values() for dtype in (np.float64, np.float32)]
    with_cells = [occluded(shapes, *case, skip) for case in cases]
    monkeypatch.setattr(PlaneCells, "MAX_SIDE", 1)
    for case, blocked in zip(cases, with_cells):
        np.testing.assert_array_equal(blocked, occluded(shapes, *case, skip))
    assert 0.3 < with_cells[0].mean() < 0.7  # the float64 robust sun test splits the grazing rays
    np.testing.assert_array_equal(with_cells[4], blocked_one_shape_at_a_time(shapes, towards, ROBUST_ROOTS, np.float64, skip))


@pytest.mark.parametrize("with_depth", [False, True], ids=["flat", "with-depth"])
def test_plane_cells_pair_each_point_with_every_disc_whose_square_holds_its_cell(with_depth, monkeypatch):
    """pairs() against its definition, one disc at a time: a point pairs with a disc when its
    cell lies in the disc's square of cells, it is no shallower than the disc's min_depth, and
    the disc is not the one it ignores; each such pair once, over all batches (small batches
    here, so a point's pairs are split between them)."""
    monkeypatch.setattr(PlaneCells, "MAX_PAIRS", 500)
    rng = np.random.default_rng(6)
    n, m = 3000, 40
    x, y = rng.uniform(-1, 1, n), rng.uniform(-0.5, 0.5, n)
    depth = rng.uniform(1, 10, n) if with_depth else None
    cx, cy, reach = rng.uniform(-1.2, 1.2, m), rng.uniform(-0.6, 0.6, m), rng.uniform(0.0, 0.2, m)
    min_depth = rng.uniform(0, 10, m) if with_depth else None
    # Half the points ignore a disc (as a shadow ray its own sphere), some of them one that reaches no one else.
    ignored = np.where(rng.random(n) < 0.5, rng.integers(0, m, n), -1)
    cells = PlaneCells(x, y, depth)
    found = [(int(p), int(d)) for points, disc in cells.pairs(cx, cy, reach, min_depth, ignored)
             for p, d in zip(points, disc)]
    column, row = cells._cells(x, 0), cells._cells(y, 1)
    expected = []
    for d in range(m):
        c0, c1 = cells._cell_range(cx[d:d + 1], reach[d:d + 1], 0)
        r0, r1 = cells._cell_range(cy[d:d + 1], reach[d:d + 1], 1)
        inside = (column >= c0) & (column <= c1) & (row >= r0) & (row <= r1) & (ignored != d)
        if with_depth:
            inside &= depth >= min_depth[d]
        expected += [(int(p), d) for p in np.flatnonzero(inside)]
    assert len(found) == len(set(found))
    assert set(found) == set(expected)
    assert 1000 < len(expected)


def test_shadow_rays_leaving_their_own_spheres_block_as_shape_distances_does():
    """Shadow rays as the renderer makes them: from points on the lit side of each sphere, each
    skipping its own sphere, to a point light and to a sun, among overlapping shadows. Most
    points' cells hold only their own sphere's disc, which the cells leave out before pairing."""
    rng = np.random.default_rng(7)
    m = 50
    shapes = Shapes.spheres(rng.uniform(-4, 4, (m, 3)), rng.uniform(0.3, 1.0, m))
    n = 6000
    k = rng.integers(0, m, n)
    normal = rng.normal(size=(n, 3))
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    points = shapes.centre[k] + shapes.radius[k][:, None] * normal
    light = np.array([2.0, 9.0, 7.0])
    sun = np.array([0.2, 0.5, 0.84]) / np.linalg.norm([0.2, 0.5, 0.84])
    for to_point in (True, False):
        towards = light - points if to_point else np.tile(sun, (n, 1))
        lit = np.flatnonzero(np.einsum("ij,ij->i", towards, normal) > 0)
        p, skip = points[lit], k[lit]
        if to_point:
            distance = np.linalg.norm(towards[lit], axis=1)
            rays = RaysToPoint(p, towards[lit] / distance[:, None], np.zeros(len(p)), distance, light)
        else:
            rays = ParallelRays(p, towards[lit], np.zeros(len(p)), np.full(len(p), np.inf))
        blocked = occluded(shapes, rays, ROBUST_ROOTS, np.float64, skip)
        assert 0.05 * len(rays) < blocked.sum() < 0.8 * len(rays)
        np.testing.assert_array_equal(blocked, blocked_one_shape_at_a_time(shapes, rays, ROBUST_ROOTS, np.float64, skip))
