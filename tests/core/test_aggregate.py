"""The aggregate answers as the definitions do, whatever path a batch takes.

spheres.nearest_hit and spheres.any_hit test every shape against every ray;
the aggregate's paths only choose which (ray, shape) pairs to test and decide
each pair by the same arithmetic, so nothing looser than equality is justified.
"""

import numpy as np
import pytest

from raytrace_addon.core import aggregate as aggregate_module
from raytrace_addon.core.accel import inside, packets
from raytrace_addon.core.aggregate import Aggregate
from raytrace_addon.core.camera import CameraRays
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.hit import MISS
from raytrace_addon.core.rays import ParallelRays, Rays, RaysToPoint, SurfaceRays
from raytrace_addon.core.spheres import ROBUST_ROOTS, TEXTBOOK_ROOTS, Shapes, any_hit, nearest_hit


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def weekend_like(rng, ellipsoids=True):
    """Small spheres on a ground sphere of radius 1000 (a One Weekend layout), a few big
    ones, and some ellipsoids: the huge sphere must not defeat the culling."""
    a, b = np.meshgrid(np.arange(-6, 6), np.arange(-6, 6))
    small = np.column_stack((a.ravel() + 0.9 * rng.random(a.size), np.full(a.size, 0.2),
                             b.ravel() + 0.9 * rng.random(a.size)))
    centres = np.vstack(([0.0, -1000.0, 0.0], small, [(0, 1, 0), (-4, 1, 0), (4, 1, 0)]))
    radii = np.r_[1000.0, np.full(len(small), 0.2), 1.0, 1.0, 1.0]
    matrix = radii[:, None, None] * np.eye(3)
    if ellipsoids:
        for k in range(5, len(small), 17):  # every 17th small sphere squashed and turned
            q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            matrix[k] = q @ np.diag(rng.uniform(0.1, 0.3, 3))
    return Shapes(centres, matrix)


def reflected_rays(rng, shapes, n):
    """Rays leaving points on the shapes' bounding spheres in random directions: incoherent rays."""
    k = rng.integers(1, len(shapes), n)
    normal = unit(rng.normal(size=(n, 3)))
    origin = shapes.centre[k] + shapes.radius[k, None] * normal * 1.001
    direction = unit(normal + rng.normal(size=(n, 3)))
    t_max = np.where(rng.random(n) < 0.3, rng.uniform(0.5, 5.0, n), np.inf)
    return Rays(origin, direction, rng.uniform(0, 1e-3, n), t_max), np.where(rng.random(n) < 0.5, k, -1)


@pytest.mark.parametrize("method, dtype", [(ROBUST_ROOTS, np.float64), (ROBUST_ROOTS, np.float32),
                                           (TEXTBOOK_ROOTS, np.float64), (TEXTBOOK_ROOTS, np.float32)])
def test_general_rays_nearest_hit_and_occluded_equal_the_definitions(monkeypatch, method, dtype):
    """Packets (sorted, bounded, culled, tested densely in batches): a small batch
    size so that rays' pairs span batches, a huge ground sphere, ellipsoids."""
    rng = np.random.default_rng(12)
    shapes = weekend_like(rng)
    rays, skip = reflected_rays(rng, shapes, 6000)
    monkeypatch.setattr(packets, "MAX_PAIRS", 999)
    aggregate = Aggregate(shapes, method, dtype)
    got = aggregate.nearest_hit(rays, skip)
    want = nearest_hit(shapes, rays, method, dtype, skip)
    assert 0.2 < want.hit.mean() < 0.95  # a mix of hits and misses
    assert (want.object_index == 0).any() and (~shapes.is_sphere[want.object_index[want.hit]]).any()
    np.testing.assert_array_equal(got.object_index, want.object_index)
    np.testing.assert_array_equal(got.distance, want.distance)
    np.testing.assert_array_equal(got.position, want.position)
    np.testing.assert_array_equal(got.normal, want.normal)
    blocked = aggregate.occluded(rays, skip)
    np.testing.assert_array_equal(blocked, any_hit(shapes, rays, method, dtype, skip))
    # A few rays: every pair at once, no packets (aggregate.DENSE_PAIRS).
    few = rays.subset(np.arange(150))
    assert len(few) * len(shapes) <= aggregate_module.DENSE_PAIRS
    np.testing.assert_array_equal(aggregate.nearest_hit(few, skip[:150]).distance,
                                  nearest_hit(shapes, few, method, dtype, skip[:150]).distance)
    np.testing.assert_array_equal(aggregate.nearest_hit(few, skip[:150]).object_index,
                                  nearest_hit(shapes, few, method, dtype, skip[:150]).object_index)
    np.testing.assert_array_equal(aggregate.occluded(few, skip[:150]), any_hit(shapes, few, method, dtype, skip[:150]))


def rays_into_shapes(rng, shapes, n):
    """Rays from points on the shapes' surfaces heading into them, as refractions into glass start:
    the point is the hit of a ray from outside aimed at the shape (so on the surface to rounding)."""
    k = rng.integers(1, len(shapes), n)
    aim = shapes.centre[k] + 0.9 * shapes.radius[k, None] * unit(rng.normal(size=(n, 3))) * rng.random((n, 1))
    start = aim + 3.0 * unit(rng.normal(size=(n, 3)))
    towards = Rays(start, unit(aim - start), np.zeros(n), np.full(n, np.inf))
    entry = nearest_hit(shapes, towards, skip_object=None, shape_subset=np.unique(k))
    met = np.flatnonzero(entry.object_index == k)
    k, point, normal = k[met], entry.position[met], entry.normal[met]
    direction = unit(-normal + 0.9 * rng.normal(size=(len(k), 3)))
    direction[dot_rows(direction, normal) > 0] *= -1.0
    t_min = 1e3 * np.finfo(np.float64).eps * (np.linalg.norm(point, axis=1) + 1.0)
    return SurfaceRays(point, direction, t_min, np.full(len(k), np.inf), k)


def dot_rows(a, b):
    return np.einsum("ij,ij->i", a, b)


@pytest.mark.parametrize("method, dtype", [(ROBUST_ROOTS, np.float64), (ROBUST_ROOTS, np.float32), (TEXTBOOK_ROOTS, np.float64)])
def test_rays_inside_shapes_equal_the_definition(monkeypatch, method, dtype):
    """Rays running inside their shape (accel.inside: the own shape's far side and its overlapping
    neighbours only) hit what every shape against every ray hits: balls poking into others (and into
    the ground), ellipsoids, and rays the check must leave to the packets (grazing their shape, or
    starting well outside it)."""
    rng = np.random.default_rng(14)
    shapes = weekend_like(rng)
    # Balls poking into their neighbours: every fourth small one moved halfway towards the next.
    centre = shapes.centre.copy()
    centre[1:-4:4] = 0.5 * (centre[1:-4:4] + centre[2:-3:4])
    shapes = Shapes(centre, shapes.matrix)
    rays = rays_into_shapes(rng, shapes, 5000)
    n = len(rays)
    # Some rays leave their shape (skip it, as the integrator marks them), some start outside it.
    leaving = rng.random(n) < 0.2
    rays.inside[leaving] = -1
    skip = np.where(leaving, rays.inside, -1)
    off = np.flatnonzero(~leaving & shapes.is_sphere[rays.inside])[:200]  # off a sphere is off its ball
    outward = unit(rays.origin[off] - shapes.centre[rays.inside[off]])
    rays.origin[off] += 0.05 * outward  # beyond the float32 slack (8e-3 here)
    left_to_packets = []
    original = inside.nearest

    def counting(*args):
        rest = original(*args)
        left_to_packets.append(len(rest))
        return rest

    monkeypatch.setattr(inside, "nearest", counting)
    got = Aggregate(shapes, method, dtype).nearest_hit(rays, skip)
    want = nearest_hit(shapes, rays, method, dtype, skip)
    np.testing.assert_array_equal(got.object_index, want.object_index)
    np.testing.assert_array_equal(got.distance, want.distance)
    np.testing.assert_array_equal(got.normal, want.normal)
    ran_inside = ~leaving
    ran_inside[off] = False
    # Most inside rays meet their own far side, some a neighbour first; the rest went to the packets.
    assert (want.object_index[ran_inside] == rays.inside[ran_inside]).mean() > 0.8
    assert (want.hit[ran_inside] & (want.object_index[ran_inside] != rays.inside[ran_inside])).sum() > 20
    assert np.count_nonzero(leaving) + len(off) <= left_to_packets[0] < np.count_nonzero(leaving) + len(off) + 0.05 * n


def test_rays_from_one_point_and_parallel_rays_equal_the_definitions():
    """Every batch type's nearest hit is the definition's (RaysToPoint and
    ParallelRays take the packets for nearest_hit, their cells for occluded)."""
    rng = np.random.default_rng(13)
    shapes = weekend_like(rng, ellipsoids=False)
    points = rng.uniform([-6, 0, -6], [6, 2, 6], (3000, 3))
    light = np.array([2.0, 8.0, 1.0])
    to_light = light - points
    distance = np.linalg.norm(to_light, axis=1)
    towards = RaysToPoint(points, to_light / distance[:, None], np.zeros(len(points)), distance, light)
    sun = ParallelRays.along(points, unit(np.array([0.3, 1.0, 0.2])), np.zeros(len(points)))
    aggregate = Aggregate(shapes)
    for rays in (towards, sun):
        general = Rays(rays.origin, np.ascontiguousarray(rays.direction), rays.t_min, rays.t_max)
        want = nearest_hit(shapes, general)
        np.testing.assert_array_equal(aggregate.nearest_hit(rays).distance, want.distance)
        np.testing.assert_array_equal(aggregate.nearest_hit(rays).object_index, want.object_index)
        blocked = any_hit(shapes, general)
        assert 0.05 < blocked.mean() < 0.95
        np.testing.assert_array_equal(aggregate.occluded(rays), blocked)
        np.testing.assert_array_equal(aggregate.occluded(general), blocked)


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("projection", ["PERSPECTIVE", "ORTHOGRAPHIC"])
def test_camera_rays_equal_the_definition(projection, k):
    """A camera's block of rays, by the grid (perspective) or each shape's raster
    rectangle (orthographic), hits what nearest_hit over all shapes hits."""
    from dataclasses import replace

    scene, camera = demo_scene(), replace(demo_camera(40, 24), projection=projection)
    if projection == "ORTHOGRAPHIC":
        camera = replace(camera, l=-4.0, r=4.0, b=-2.4, t=2.4)
    batch = CameraRays(camera, 3, 31, 2, 20, k)
    got = Aggregate(scene.shapes).nearest_hit(batch)
    rays = batch.rays()
    want = nearest_hit(scene.shapes, rays)
    assert len(np.unique(want.object_index)) >= 4  # the ground and several spheres
    np.testing.assert_array_equal(got.object_index, want.object_index)
    np.testing.assert_array_equal(got.distance, want.distance)
    rows = want.object_index != MISS
    np.testing.assert_array_equal(got.normal[rows], want.normal[rows])


def test_no_rays_and_no_shapes():
    empty = Rays(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0))
    shapes = Shapes.spheres([(0, 0, 0)], [1.0])
    assert len(Aggregate(shapes).nearest_hit(empty)) == 0 and len(Aggregate(shapes).occluded(empty)) == 0
    one = Rays(np.array([[0.0, 0.0, -5.0]]), np.array([[0.0, 0.0, 1.0]]), np.zeros(1), np.full(1, np.inf))
    nothing = Aggregate(Shapes.spheres(np.zeros((0, 3)), np.zeros(0)))
    assert nothing.nearest_hit(one).object_index[0] == MISS and not nothing.occluded(one)[0]
