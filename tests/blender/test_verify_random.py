"""Seeded random scenes, each verified ray by ray against Blender's scene.ray_cast.

Every scene: random camera (perspective or orthographic, every sensor fit,
shifts, pixel aspects, lenses from 1 mm to 5000 mm), UV spheres of random mesh
resolution, place and radius (1e-3 to 1e3), some scaled non-uniformly, some
parented, some instanced from a collection, now and then a cube or a monkey,
and point and sun lights. The claims: no genuine mismatch, and every primary
ray whose hit differs from Blender's differs in the silhouette band (or hits
an object we do not model); shadow rays likewise.

The bounds are the verifier's own (raytrace_addon/blender/verify.py,
docs/verify.md): derived from each mesh's measured inner radius plus
Blender's float32 rounding, never tuned here.
"""

import math
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
import bmesh  # noqa: E402

from raytrace_addon.blender.api import trace_scene  # noqa: E402
from raytrace_addon.blender.build import uv_sphere_mesh  # noqa: E402
from raytrace_addon.blender.scene import read_camera  # noqa: E402
from raytrace_addon.blender.verify import verify_scene  # noqa: E402
from raytrace_addon.bridge.verify_classes import CLASSES  # noqa: E402
from raytrace_addon.core.camera import viewing_rays  # noqa: E402

from conftest import add_camera, add_cube, add_light, add_uv_sphere  # noqa: E402

# Inside a real Blender (3.4, slower to build scenes) a smaller share of the seeds.
INSIDE_BLENDER = bool(os.environ.get("RAYTRACE_INSIDE_BLENDER"))
SCENES = 200 if INSIDE_BLENDER else 400


def log_uniform(rng, lo, hi):
    return float(10.0 ** rng.uniform(math.log10(lo), math.log10(hi)))


def random_camera(scene, rng, base):
    render = scene.render
    nx, ny = (12, 9) if rng.random() < 0.6 else (9, 12)
    render.resolution_x, render.resolution_y = nx, ny
    render.pixel_aspect_x = float(rng.choice([1.0, 1.0, 1.5, 3.0]))
    render.pixel_aspect_y = float(rng.choice([1.0, 1.0, 2.0]))
    ortho = rng.random() < 0.3
    lens = float(rng.choice([1.0, 5000.0])) if rng.random() < 0.15 else log_uniform(rng, 5.0, 500.0)
    data = {
        "type": "ORTHO" if ortho else "PERSP",
        "lens": lens,
        "sensor_fit": str(rng.choice(["AUTO", "HORIZONTAL", "VERTICAL"])),
        "sensor_width": float(rng.uniform(10.0, 50.0)),
        "sensor_height": float(rng.uniform(10.0, 50.0)),
        "shift_x": float(rng.uniform(-0.6, 0.6)) if rng.random() < 0.5 else 0.0,
        "shift_y": float(rng.uniform(-0.6, 0.6)) if rng.random() < 0.5 else 0.0,
        "clip_start": base * log_uniform(rng, 1e-3, 1.0),
        "clip_end": 1e7,
    }
    # Away from the world origin by up to 100 sphere radii: float32 coordinates
    # then resolve the spheres as finely at every scale (the coarse regime has its own test).
    location = tuple(base * rng.uniform(-100.0, 100.0, 3))
    rotation = tuple(rng.uniform(-math.pi, math.pi, 3))
    return add_camera(scene, location=location, rotation=rotation, **data), ortho


def place(camera, rng, radius, ortho):
    """A centre for a sphere of this radius, seen through a random raster point."""
    i, j = rng.uniform(0.0, camera.nx), rng.uniform(0.0, camera.ny)
    rays = viewing_rays(camera, np.array([i]), np.array([j]))
    if ortho:
        distance = camera.clip_start + radius * rng.uniform(1.5, 20.0)
    else:
        # The sphere subtends 3 % to 100 % of the frame's angular width.
        width = (camera.r - camera.l) / camera.d
        angle = min(width * log_uniform(rng, 0.03, 1.0), 1.5)
        distance = max(radius / math.sin(angle / 2.0), camera.clip_start + 1.5 * radius)
    return rays.origin[0] + distance * rays.direction[0]


def mesh_of(build):
    mesh = bpy.data.meshes.new("Mesh")
    bm = bmesh.new()
    build(bm)
    bm.to_mesh(mesh)
    bm.free()
    return mesh


def random_rotation(rng):
    return tuple(rng.uniform(-math.pi, math.pi, 3))


def build_scene(scene, seed):
    """A random scene; returns what it holds, for the assertions."""
    rng = np.random.default_rng(seed)
    base = log_uniform(rng, 1e-3, 1e3)
    _, ortho = random_camera(scene, rng, base)
    camera = read_camera(scene, bpy.context.evaluated_depsgraph_get())
    if ortho:
        # ortho_scale is the frame's fitted side: the spheres span 3 % to 100 % of it.
        scene.camera.data.ortho_scale = 2.0 * base / log_uniform(rng, 0.03, 1.0)
        camera = read_camera(scene, bpy.context.evaluated_depsgraph_get())
    kinds = []
    for n in range(int(rng.integers(1, 5))):
        radius = base * log_uniform(rng, 0.3, 3.0)
        segments, rings = int(rng.integers(6, 65)), int(rng.integers(4, 33))
        centre = place(camera, rng, radius, ortho)
        scale = tuple(10.0 ** rng.uniform(-0.3, 0.3, 3)) if rng.random() < 0.3 else (1.0, 1.0, 1.0)
        how = rng.choice(["plain", "plain", "parented", "instanced"])
        if how == "instanced":
            source = bpy.data.collections.new(f"Source{n}")
            ball = bpy.data.objects.new(f"Ball{n}", uv_sphere_mesh(f"Ball{n}", segments, rings, radius, smooth=False))
            source.objects.link(ball)
            copies = 2 if rng.random() < 0.5 else 1
            for c in range(copies):
                empty = bpy.data.objects.new(f"Instance{n}_{c}", None)
                scene.collection.objects.link(empty)
                empty.instance_type = "COLLECTION"
                empty.instance_collection = source
                empty.location = tuple(place(camera, rng, radius, ortho)) if c else tuple(centre)
                empty.rotation_euler = random_rotation(rng)
                empty.scale = scale
        else:
            obj = add_uv_sphere(scene, f"Sphere{n}", location=tuple(centre), radius=radius,
                                segments=segments, rings=rings, scale=scale)
            obj.rotation_euler = random_rotation(rng)
            if how == "parented":
                parent = bpy.data.objects.new(f"Parent{n}", None)
                scene.collection.objects.link(parent)
                parent.location = tuple(centre + rng.uniform(-2.0, 2.0, 3) * radius)
                parent.rotation_euler = random_rotation(rng)
                parent.scale = (float(log_uniform(rng, 0.5, 2.0)),) * 3
                bpy.context.view_layer.update()
                world = obj.matrix_world.copy()
                obj.parent = parent
                obj.matrix_world = world
        kinds.append(how)
    others = []
    if rng.random() < 0.15:
        centre = place(camera, rng, base, ortho)
        if rng.random() < 0.5:
            add_cube(scene, "Cube", location=tuple(centre), size=base)
        else:
            monkey = bpy.data.objects.new("Monkey", mesh_of(lambda bm: bmesh.ops.create_monkey(bm)))
            scene.collection.objects.link(monkey)
            monkey.location = tuple(centre)
            monkey.scale = (base,) * 3
        others.append(True)
    for n in range(int(rng.integers(1, 3))):
        if rng.random() < 0.5:
            add_light(scene, "SUN", f"Sun{n}", rotation=random_rotation(rng))
        else:
            add_light(scene, "POINT", f"Point{n}", location=tuple(place(camera, rng, base, ortho)
                                                                   + rng.uniform(-5.0, 5.0, 3) * base))
    return kinds, bool(others)


@pytest.mark.parametrize("seed", range(SCENES))
def test_random_scene_agrees_with_blender(empty_scene, seed):
    _, has_others = build_scene(empty_scene, seed)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    report = verify_scene(empty_scene, depsgraph, image_name=None)
    message = f"seed {seed}:\n" + "\n".join(report.summary())
    assert report.genuine == 0, message
    # Hits differ only where the mesh and the sphere legitimately differ.
    for counts in (report.primary_counts, report.shadow_counts):
        assert counts["float32_slack"] == 0, message
    assert report.unknown_objects == [], message
    if not has_others:  # every UV sphere of 6 x 4 segments and up is modelled (d_min >= 0.81)
        assert report.skipped == [] and report.primary_counts["not_modelled"] == 0, message
    assert report.primary_rays == empty_scene.render.resolution_x * empty_scene.render.resolution_y
    assert sum(report.primary_counts[name] for name in CLASSES) == report.primary_rays


@pytest.mark.parametrize("seed", range(0, SCENES, 4))
def test_hit_or_miss_differs_only_in_the_band(empty_scene, seed):
    """Checked without the verifier: where exactly one of us hits, the ray passes the
    sphere we hit in its band r_in <= b <= r, or Blender hits an object we do not model.

    b is measured in the unit sphere's space (ellipsoids); 1e-4 of the radius allows
    Blender's float32 rounding at the spheres' 100-radii distance (~1e-5 relative).
    """
    build_scene(empty_scene, seed)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = trace_scene(empty_scene, depsgraph)
    shapes, sources = result.reading.data.shapes, result.reading.sources
    names = {source["name"] for source in sources if source["kind"] == "sphere"}
    camera = result.camera
    for (j, i), k in np.ndenumerate(result.object_index):
        o, d = result.origin[j, i], result.direction[j, i]
        depth = -(d @ camera.w)
        t_min, t_max = camera.clip_start / depth, camera.clip_end / depth
        hit, _, _, _, obj, _ = empty_scene.ray_cast(depsgraph, tuple(o + t_min * d), tuple(d), distance=t_max - t_min)
        if k >= len(shapes):
            continue  # a cube: a convex solid, checked with no band (test_solid_meshes)
        if k >= 0 and not hit:
            o_unit = shapes.inverse[k] @ (o - shapes.centre[k])
            d_unit = shapes.inverse[k] @ d
            b = np.linalg.norm(o_unit - (o_unit @ d_unit) / (d_unit @ d_unit) * d_unit)
            rho = sources[k]["inner_radius_fraction"]
            assert rho - 1e-4 <= b <= 1.0 + 1e-4, f"seed {seed}, pixel {(i, j)}: Blender misses at b = {b}, r_in = {rho}"
        elif k < 0 and hit:
            assert obj.name not in names, f"seed {seed}, pixel {(i, j)}: Blender hits sphere {obj.name}, we miss"


def test_random_scenes_hit_spheres():
    """The generator's spheres are seen by both tracers, so the suite above is not vacuous."""
    seen = 0
    for seed in range(20):
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        scene = bpy.context.scene
        scene.render.resolution_percentage = 100
        build_scene(scene, seed)
        report = verify_scene(scene, bpy.context.evaluated_depsgraph_get(), image_name=None)
        seen += bool(np.isfinite(report.fraction).any())
    # A sphere may fall between pixel centres of a 12 x 9 raster, or behind another; most do not.
    assert seen >= 15
