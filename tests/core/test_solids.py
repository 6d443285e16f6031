"""Flat polygons and convex polyhedra (core.solids) against their definitions and the reference.

The renderer decides a (ray, solid) pair by planes (a polygon's plane equation
and outline, a polyhedron's half-spaces); the reference renderer by every
triangle of the mesh with Cramer's rule. Both are exact up to float64 rounding:
for rays drawn at random (none within 1e-9 of an edge, but with probability
about 1e-7) they name the same object, and their distances agree to a few
float64 ulps of the scene's scale (|e| + the distance: 1e-12 of it is over a
thousand ulps).
"""

import numpy as np
import pytest

from raytrace_addon.core import Settings, render, solid_hits
from raytrace_addon.core.aggregate import Aggregate
from raytrace_addon.core.camera import CameraRays, pixel_rays
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.integrator import secondary_rays
from raytrace_addon.core.rays import ParallelRays, Rays, RaysToPoint
from raytrace_addon.core.reference import EveryShape, reference_render
from raytrace_addon.core.scene import SceneData
from raytrace_addon.core.shading import Lights, Materials
from raytrace_addon.core.solids import CONVEX, FLAT, SolidError, Solids, box_part, faces_part, prism_part, rectangle_part
from raytrace_addon.core.spheres import ROBUST_ROOTS, Shapes
from raytrace_addon.core.triangles import cramer

SCALE_TOLERANCE = 1e-12


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def mixed_scene():
    """Spheres on a ground plane with a cube, a rotated box, a 16-sided prism and a flat ring (each
    a little above the ground: faces in one plane are a tie either test may break its own way)."""
    turn = np.array([[np.cos(0.5), -np.sin(0.5), 0], [np.sin(0.5), np.cos(0.5), 0], [0, 0, 1]])
    ring = [(-3, -3, 0.01), (-1, -3, 0.01), (-1, -1, 0.01), (-3, -1, 0.01),
            (-2.5, -2.5, 0.01), (-1.5, -2.5, 0.01), (-1.5, -1.5, 0.01), (-2.5, -1.5, 0.01)]
    ring_faces = [(0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]  # a square with a square hole
    solids = Solids.of([rectangle_part((0, 0, 0), (10, 0, 0), (0, 10, 0)), box_part((1.5, 1.5, 0.51), (0.5, 0.5, 0.5)),
                        box_part((-1.5, 2.0, 0.61), (0.3, 0.6, 0.6), turn), prism_part(16, 0.5, 1.0, (2.5, -1.0, 0.52)),
                        faces_part(FLAT, ring, ring_faces)])
    shapes = Shapes.spheres([(0, 0, 1), (-2.2, 0.8, 0.7), (0.5, -2.0, 0.4)], [1.0, 0.7, 0.4])
    n = len(shapes) + len(solids)
    kd = np.tile((0.6, 0.5, 0.4), (n, 1))
    km = np.zeros((n, 3))
    km[1] = 0.8  # a mirror sphere
    transmission = np.zeros(n)
    transmission[len(shapes) + 1] = 1.0  # a glass cube
    materials = Materials(kd=kd, ks=np.full((n, 3), 0.3), p=np.full(n, 32.0), km=km, transmission=transmission)
    lights = Lights.from_list([{"kind": "SUN", "P": (1.0, 1.0, 1.0), "direction": (-0.4, 0.5, -0.75)},
                               {"kind": "POINT", "P": (12.0, 12.0, 14.0), "position": (3.0, -4.0, 4.0)}])
    return SceneData(shapes, materials, lights, ambient=(0.2, 0.2, 0.3), background=(0.2, 0.2, 0.3), solids=solids)


# --- the exact tests ----------------------------------------------------------


def test_cramer_solves_the_lectures_exercise():
    """FCG ch. 4's exercise: (1, 1, 1) + t (-1, -1, -1) against (1, 0, 0), (0, 1, 0), (0, 0, 1)."""
    beta, gamma, t, _ = cramer(np.eye(3)[None], np.ones((1, 3)), -np.ones((1, 3)))
    np.testing.assert_allclose([beta[0, 0], gamma[0, 0], t[0, 0]], [1 / 3, 1 / 3, 2 / 3], rtol=1e-15)


def test_a_box_is_met_at_its_faces_from_outside_and_inside():
    solids = Solids.of([box_part((0, 0, 0), (1, 2, 3))])
    origin = np.array([(-5, 0, 0), (0, 0, 0), (0, 5, 0), (0, 5, 0), (0, 0, 10)], dtype=float)
    direction = unit([(1, 0, 0), (0, 0, 1), (0, -1, 0), (1, 0, 0), (0, 0, -1)])
    t = solid_hits.PLANES.distances(solids, 0, origin, direction, np.zeros(5), np.full(5, np.inf))
    np.testing.assert_array_equal(t, [4.0, 3.0, 3.0, np.inf, 7.0])
    normal = solid_hits.PLANES.normals(solids, 0, origin[[0, 1, 4]], direction[[0, 1, 4]], t[[0, 1, 4]])
    np.testing.assert_array_equal(normal, [(-1, 0, 0), (0, 0, 1), (0, 0, 1)])


def test_a_flat_ring_has_a_hole_and_two_sides():
    scene = mixed_scene()
    s = 4
    origin = np.array([(-2, -2, 1), (-2.75, -2, 1), (-2.75, -2, -1), (-0.5, -2, 1)], dtype=float)
    direction = unit([(0, 0, -1), (0, 0, -1), (0, 0, 1), (0, 0, -1)])
    for tests in (solid_hits.PLANES, solid_hits.TRIANGLES):
        t = tests.distances(scene.solids, s, origin, direction, np.zeros(4), np.full(4, np.inf))
        np.testing.assert_allclose(t, [np.inf, 0.99, 1.01, np.inf], rtol=1e-15)
        normal = tests.normals(scene.solids, s, origin[1:3], direction[1:3], t[1:3])
        np.testing.assert_allclose(normal, [(0, 0, 1), (0, 0, -1)], atol=1e-15)


@pytest.mark.parametrize("height", [1.0, -0.5, 0.0], ids=["above", "below", "on"])
def test_rays_from_one_point_get_the_normal_each_ray_would_get(height):
    """The plane's facing normal and t for rays from one point (a camera's, a broadcast) and along
    one direction (a sun's) are the numbers each ray's own arithmetic gives, bit for bit: the
    shortcuts (n . e once, n . d once, the origin's side for the side) change no decision."""
    rng = np.random.default_rng(11)
    n = 20000
    corners, turn = square_turned(rng)
    solids = Solids.of([faces_part(FLAT, corners, [(0, 1, 2, 3)])])
    e = turn @ (0.3, -0.2, height)
    direction = unit(rng.normal(size=(n, 3)))
    lo, hi = np.zeros(n), np.full(n, np.inf)
    one_point = solid_hits.PLANES.distances(solids, 0, np.broadcast_to(e, (n, 3)), direction, lo, hi)
    each = solid_hits.PLANES.distances(solids, 0, np.tile(e, (n, 1)), direction, lo, hi)
    np.testing.assert_array_equal(one_point, each)
    met = np.flatnonzero(np.isfinite(each))
    assert 0.1 * n < len(met) < 0.9 * n or height == 0.0
    t, d = each[met], direction[met]
    np.testing.assert_array_equal(solid_hits.PLANES.normals(solids, 0, e, d, t),
                                  solid_hits.PLANES.normals(solids, 0, np.tile(e, (len(met), 1)), d, t))
    # One direction, many origins (a sun's shadow rays).
    points = rng.uniform(-1, 1, (n, 3))
    sun = unit([0.3, -0.4, 0.8])
    shared = solid_hits.PLANES.distances(solids, 0, points, np.broadcast_to(sun, (n, 3)), lo, hi)
    np.testing.assert_array_equal(shared, solid_hits.PLANES.distances(solids, 0, points, np.tile(sun, (n, 1)), lo, hi))
    assert np.isfinite(shared).any()


def square_turned(rng):
    """A square of half side 5 about the origin in a random plane through it (a slanted ground),
    and the rotation that turned it from z = 0."""
    turn, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return 5.0 * np.array([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], dtype=float) @ turn.T, turn


def overlapping_squares(turn=0.5):
    """Two unit squares in z = 0 sharing vertex 0, the second turned about it (they overlap), the
    second wound the other way (a flipped face), and a third square overlapping both in the
    middle, sharing an edge with the first and folded back over it."""
    c, s = np.cos(turn), np.sin(turn)
    vertices = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (c, s, 0), (c - s, s + c, 0), (-s, c, 0), (0.5, 0, 0),
                (0.5, 1, 0)]
    return vertices, [(0, 1, 2, 3), (0, 6, 5, 4), (1, 2, 8, 7)]


def test_overlapping_faces_cover_their_overlap_as_every_triangle_does():
    """Faces of one flat mesh that overlap (connected, as a duplicated face turned in edit mode):
    the outline's even-odd rule would cut their overlap out as a hole; the nonzero winding rule
    keeps every point some triangle covers, as Blender draws it."""
    vertices, faces = overlapping_squares()
    solids = Solids.of([faces_part(FLAT, vertices, faces)])
    rng = np.random.default_rng(12)
    n = 20000
    target = np.column_stack((rng.uniform(-1, 1.5, n), rng.uniform(-0.2, 1.5, n), np.zeros(n)))
    origin = target + (0.1, 0.2, 1.0)
    direction = unit(target - origin)
    lo, hi = np.zeros(n), np.full(n, np.inf)
    planes = solid_hits.PLANES.distances(solids, 0, origin, direction, lo, hi)
    triangles = solid_hits.TRIANGLES.distances(solids, 0, origin, direction, lo, hi)
    # Rays within 1e-9 of an edge may be decided either way (probability about 1e-8 here).
    np.testing.assert_array_equal(np.isfinite(planes), np.isfinite(triangles))
    overlap = (target[:, 0] > 0.05) & (target[:, 0] < 0.45) & (target[:, 1] > 0.6) & (target[:, 1] < 0.95)
    assert overlap.sum() > 100 and np.isfinite(planes[overlap]).all()


def test_bad_solid_data_is_refused():
    with pytest.raises(SolidError):
        Solids.of([box_part((np.nan, 0, 0), (1, 1, 1))])


# --- the fast paths against the reference ---------------------------------------


def random_rays(rng, n):
    origin = rng.uniform(-4, 4, (n, 3)) + (0, 0, 2)
    return origin, unit(rng.normal(size=(n, 3)))


def assert_same_hits(fast, reference, scale):
    np.testing.assert_array_equal(fast.object_index, reference.object_index)
    met = reference.hit
    assert np.abs(fast.distance[met] - reference.distance[met]).max() <= SCALE_TOLERANCE * scale
    np.testing.assert_allclose(fast.normal[met], reference.normal[met], atol=1e-12)


def test_general_and_surface_rays_meet_what_every_triangle_meets():
    scene = mixed_scene()
    rng = np.random.default_rng(5)
    origin, direction = random_rays(rng, 6000)
    t_min = rng.uniform(0, 1, len(origin)) * (rng.random(len(origin)) < 0.5)
    rays = Rays(origin, direction, t_min, np.full(len(origin), np.inf))
    skip = rng.integers(-1, scene.n_objects, len(origin))
    aggregate = Aggregate(scene.shapes, solids=scene.solids, shadow_casters=scene.casts_shadow)
    reference = EveryShape(scene, ROBUST_ROOTS, np.float64)
    expected = reference.nearest_hit(rays, skip)
    assert 0.3 < (expected.object_index >= len(scene.shapes)).mean() < 0.95
    assert_same_hits(aggregate.nearest_hit(rays, skip), expected, 20.0)
    # Rays leaving hit points (the integrator's secondary rays), some into the glass cube.
    met = np.flatnonzero(expected.hit)
    bounce = unit(rng.normal(size=(len(met), 3)))
    surface, bounce_skip = secondary_rays(expected.position[met], bounce, expected.normal[met],
                                          expected.object_index[met], np.inf, np.float64)
    assert (surface.inside >= len(scene.shapes)).any()
    assert_same_hits(aggregate.nearest_hit(surface, bounce_skip), reference.nearest_hit(surface, bounce_skip), 20.0)


@pytest.mark.parametrize("kind", ["sun", "lamp", "general"])
def test_shadow_rays_are_blocked_as_every_triangle_blocks_them(kind):
    scene = mixed_scene()
    rng = np.random.default_rng(6)
    n = 5000
    points = rng.uniform(-4, 4, (n, 3)) + (0, 0, 1)
    light = np.array([0.5, 0.4, 3.0])
    if kind == "sun":
        rays = ParallelRays.along(points, unit([0.4, -0.5, 0.75]), np.zeros(n))
    else:
        to_light = light - points
        distance = np.linalg.norm(to_light, axis=1)
        rays = (RaysToPoint(points, to_light / distance[:, None], np.zeros(n), distance, light) if kind == "lamp"
                else Rays(points, to_light / distance[:, None], np.zeros(n), distance))
    skip = rng.integers(-1, scene.n_objects, n)
    casts = rng.random(scene.n_objects) < 0.7
    casts[len(scene.shapes):len(scene.shapes) + 2] = True
    shadowed = SceneData(scene.shapes, scene.materials, scene.lights, casts_shadow=casts, solids=scene.solids)
    blocked = Aggregate(scene.shapes, solids=scene.solids, shadow_casters=casts).occluded(rays, skip)
    expected = EveryShape(shadowed, ROBUST_ROOTS, np.float64).occluded(rays, skip)
    assert 0.1 * n < expected.sum() < 0.9 * n
    np.testing.assert_array_equal(blocked, expected)


@pytest.mark.parametrize("settings", [Settings(), Settings(samples=2), Settings(dtype="float32", tile_size=16)],
                         ids=["float64", "2x2", "float32-small-tiles"])
def test_the_renderer_draws_what_the_reference_draws(settings):
    """Camera rays, shadows, a mirror and a glass cube: the reference's triangles and the
    renderer's planes give one picture, to the float32 film's rounding (2^-23 of a pixel's value)."""
    scene, camera = mixed_scene(), demo_camera(96, 54)
    result = render(camera, scene, settings, outputs=("object_index", "normal", "distance"))
    expected = reference_render(camera, scene, settings)
    np.testing.assert_allclose(result.rgba[..., :3], expected, rtol=2.0 ** -22, atol=1e-7)
    if settings.samples == 1:
        rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, 1)
        hit = EveryShape(scene, settings.root_method, settings.dtype).nearest_hit(rays)
        np.testing.assert_array_equal(result.object_index.ravel(), hit.object_index)
        met = hit.hit
        np.testing.assert_allclose(result.normal.reshape(-1, 3)[met], hit.normal[met], atol=1e-12)
        assert (result.object_index >= len(scene.shapes)).mean() > 0.3


def test_a_scene_of_solids_alone_renders():
    scene = mixed_scene()
    n = len(scene.shapes)
    materials = Materials(kd=scene.materials.kd[n:])
    solids_only = SceneData(Shapes.spheres(np.zeros((0, 3)), np.zeros(0)), materials, scene.lights, solids=scene.solids)
    camera = demo_camera(48, 27)
    result = render(camera, solids_only, Settings(), outputs=("object_index",))
    np.testing.assert_allclose(result.rgba[..., :3], reference_render(camera, solids_only, Settings()), rtol=2.0 ** -22)
    assert set(np.unique(result.object_index)) >= {0, 1}


def test_a_scene_of_spheres_runs_no_solid_code():
    before = solid_hits.CALLS["solid"]
    scene = demo_scene()
    # In this process: the counter is this process's.
    render(demo_camera(64, 36), scene, Settings(samples=2, processes=False), outputs=("normal",))
    assert Aggregate(scene.shapes).solid_paths is None
    assert solid_hits.CALLS["solid"] == before
    render(demo_camera(16, 9), mixed_scene(), Settings(processes=False))
    assert solid_hits.CALLS["solid"] > before  # the counter counts


def test_orthographic_camera_rays_meet_the_solids():
    from raytrace_addon.core.camera import ORTHOGRAPHIC, Camera, look_at
    scene = mixed_scene()
    e = np.array([0.0, -8.0, 4.0])
    u, v, w = look_at(e, (0, 0, 0.5))
    camera = Camera(e, u, v, w, -4, 4, -2.25, 2.25, 64, 36, projection=ORTHOGRAPHIC)
    fast = Aggregate(scene.shapes, solids=scene.solids).nearest_hit(CameraRays(camera, 0, 64, 0, 36, 1))
    reference = EveryShape(scene, ROBUST_ROOTS, np.float64).nearest_hit(CameraRays(camera, 0, 64, 0, 36, 1).rays())
    assert_same_hits(fast, reference, 20.0)


# --- explain ------------------------------------------------------------------


def test_explain_demo_exercise2_gives_the_textbooks_answer():
    from raytrace_addon.core.explain import format_explanation
    from raytrace_addon.core.practice import explain_practice, practice
    (ex,) = explain_practice(practice("exercise2"))
    (step,) = ex["solids"]
    cramer_step = step["cramer"]
    np.testing.assert_allclose([cramer_step["beta"], cramer_step["gamma"], cramer_step["t"]], [1 / 3, 1 / 3, 2 / 3],
                               rtol=1e-15)
    np.testing.assert_allclose(step["t"], 2 / 3, rtol=1e-15)  # the plane equation's t agrees
    assert step["crossings"] % 2 == 1
    assert ex["nearest"]["name"] == "Triangle" and abs(ex["nearest"]["t"] - 2 / 3) < 1e-15
    text = format_explanation(ex)
    assert "beta = 0.333333, gamma = 0.333333, t = 0.666667" in text
    assert "t = (h - n.e) / (n.d)" in text


def test_explain_a_pixel_on_a_cube_prints_its_half_spaces_and_triangle():
    from raytrace_addon.core.explain import explain_pixel, format_explanation
    scene, camera = mixed_scene(), demo_camera(64, 36)
    index = render(camera, scene, Settings(), outputs=("object_index",)).object_index
    cube = len(scene.shapes) + 1
    j, i = np.argwhere(index == cube)[0]
    ex = explain_pixel(camera, scene, i, j)
    assert ex["nearest"]["index"] == cube
    step = ex["solids"][1]
    assert step["kind"] == "convex" and step["t_enter"] <= step["t_exit"]
    # The triangle's Cramer t is the half-spaces' t_enter, in the lecture's t (fractions of d).
    np.testing.assert_allclose(step["cramer"]["t"], step["t_enter"], rtol=1e-12)
    np.testing.assert_allclose(ex["nearest"]["t"], step["t_enter"], rtol=1e-12)
    assert "Cramer's rule" in format_explanation(ex) and "t_enter" in format_explanation(ex)


def test_worker_processes_trace_the_solids_as_this_process_does():
    """The pool ships the scene's arrays generically (core.workers.arena): Solids among them."""
    scene, camera = mixed_scene(), demo_camera(48, 27)
    outputs = ("object_index", "normal")
    pooled = render(camera, scene, Settings(threads=2, processes=True), outputs=outputs)
    here = render(camera, scene, Settings(threads=1, processes=False), outputs=outputs)
    np.testing.assert_array_equal(pooled.rgba, here.rgba)
    np.testing.assert_array_equal(pooled.object_index, here.object_index)
    assert (here.object_index >= len(scene.shapes)).any()
