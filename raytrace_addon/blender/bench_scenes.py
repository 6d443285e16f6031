"""The Blender half of the benchmark (raytrace_addon.bench): the same scene in bpy, and Blender's own timings.

Only the bench command loads it; nothing in the add-on does. Baselines:
- scene.ray_cast called per primary ray from Python,
- one world-space mathutils BVHTree (built from the evaluated meshes) cast per ray,
- Cycles on the CPU at 1 sample, no denoising, no adaptive sampling,
- Workbench with anti-aliasing off.
"""

import time

import bpy  # first: bmesh and mathutils load with it
import bmesh
import numpy as np
from mathutils import Matrix, Vector
from mathutils.bvhtree import BVHTree

from ..bench import scenes

SEGMENTS = 32
RINGS = 16


def blender_version():
    return bpy.app.version_string


def evaluated_depsgraph():
    return bpy.context.evaluated_depsgraph_get()


def _matrix(u, v, w, origin):
    """4x4 world matrix whose columns are u, v, w and origin."""
    m = Matrix.Identity(4)
    for row in range(3):
        m[row][0], m[row][1], m[row][2], m[row][3] = u[row], v[row], w[row], origin[row]
    return m


def build_scene(n_spheres, nx, ny):
    """Replace the open file with the benchmark scene; returns the bpy scene."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = nx, ny
    scene.render.resolution_percentage = 100
    mesh = bpy.data.meshes.new("bench_uv_sphere")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=SEGMENTS, v_segments=RINGS, radius=1.0)
    bm.to_mesh(mesh)
    bm.free()
    material = bpy.data.materials.new("bench_diffuse")
    material.diffuse_color = (*scenes.KD, 1.0)
    mesh.materials.append(material)
    centres, radii = scenes.sphere_layout(n_spheres)
    for k, (centre, radius) in enumerate(zip(centres, radii)):
        obj = bpy.data.objects.new(f"sphere_{k}", mesh)
        obj.location = centre
        obj.scale = (radius, radius, radius)
        scene.collection.objects.link(obj)
    camera_data = bpy.data.cameras.new("bench_camera")
    camera_data.lens, camera_data.sensor_width, camera_data.sensor_fit = scenes.LENS_MM, scenes.SENSOR_MM, "AUTO"
    camera_data.clip_start, camera_data.clip_end = 0.1, 1000.0
    camera = bpy.data.objects.new("bench_camera", camera_data)
    e, u, v, w = scenes.camera_frame()
    camera.matrix_world = _matrix(u, v, w, e)
    scene.collection.objects.link(camera)
    scene.camera = camera
    sun_data = bpy.data.lights.new("bench_sun", type="SUN")
    sun_data.energy = scenes.SUN_P[0]
    sun_data.angle = 0.0  # a point-like sun: hard shadows, as ours
    sun = bpy.data.objects.new("bench_sun", sun_data)
    # A sun shines along its local -z.
    w = -scenes.sun_direction()
    u = np.cross((0.0, 0.0, 1.0), w) if abs(w[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    sun.matrix_world = _matrix(u, np.cross(w, u), w, (0.0, 0.0, 10.0))
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("bench_world")
    world.color = scenes.BACKGROUND
    scene.world = world
    bpy.context.view_layer.update()
    return scene


def render_seconds(scene, engine, shadows, bounces=None):
    """Wall time of one still render by a Blender engine, the image kept in memory.

    Cycles: CPU, 1 sample, no denoising, no adaptive sampling; bounces None
    keeps Blender's default light paths, 0 leaves direct light only (the
    primary and shadow rays ours traces). Workbench: anti-aliasing off.
    """
    scene.render.engine = engine
    if engine == "CYCLES":
        cycles = scene.cycles
        cycles.device = "CPU"
        cycles.samples = 1
        cycles.use_denoising = False
        cycles.use_adaptive_sampling = False
        default = cycles.bl_rna.properties["max_bounces"].default
        cycles.max_bounces = default if bounces is None else bounces
        sun = scene.objects["bench_sun"].data
        # Cycles' shadow switch moved from light.cycles.cast_shadow (3.x) to light.use_shadow (4.x+).
        if hasattr(sun.cycles, "cast_shadow"):
            sun.cycles.cast_shadow = shadows
        else:
            sun.use_shadow = shadows
    else:
        scene.display.render_aa = "OFF"
        scene.display.shading.show_shadows = shadows
    start = time.perf_counter()
    bpy.ops.render.render(write_still=False)
    return time.perf_counter() - start


def camera_rays(scene, pixels):
    """World-space origins and unit directions of Blender's camera through pixel centres.

    pixels: (m, 2) integer (i, j), j counted from the bottom row.
    """
    camera = scene.camera
    frame = [camera.matrix_world @ v for v in camera.data.view_frame(scene=scene)]
    # view_frame: top-right, bottom-right, bottom-left, top-left corners of the image plane.
    top_right, bottom_right, bottom_left = (np.array(v) for v in frame[:3])
    nx, ny = scene.render.resolution_x, scene.render.resolution_y
    e = np.array(camera.matrix_world.translation)
    s = (pixels[:, 0] + 0.5) / nx
    t = (pixels[:, 1] + 0.5) / ny
    points = bottom_left + s[:, None] * (bottom_right - bottom_left) + t[:, None] * (top_right - bottom_right)
    direction = points - e
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    return e, direction


def all_pixels(nx, ny):
    jj, ii = np.mgrid[0:ny, 0:nx]
    return np.column_stack((ii.ravel(), jj.ravel()))


def ray_vectors(scene, pixels):
    """The camera's origin, one direction Vector per pixel and clip_end, made before any clock starts."""
    e, direction = camera_rays(scene, pixels)
    return Vector(e), [Vector(d) for d in direction.tolist()], scene.camera.data.clip_end


def ray_cast_loop(scene, pixels):
    """Seconds for scene.ray_cast per ray (directions made into Vectors before the clock starts)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    origin, vectors, clip_end = ray_vectors(scene, pixels)
    cast = scene.ray_cast
    start = time.perf_counter()
    for d in vectors:
        cast(depsgraph, origin, d, distance=clip_end)
    return time.perf_counter() - start


def world_bvh(scene):
    """One BVHTree over every mesh object's evaluated, world-space triangles."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    vertices, polygons = [], []
    for obj in scene.objects:
        if obj.type != "MESH":
            continue
        evaluated = obj.evaluated_get(depsgraph)
        mesh = evaluated.to_mesh()
        matrix = evaluated.matrix_world
        offset = len(vertices)
        vertices.extend(matrix @ v.co for v in mesh.vertices)
        polygons.extend([offset + i for i in p.vertices] for p in mesh.polygons)
        evaluated.to_mesh_clear()
    return BVHTree.FromPolygons(vertices, polygons)


def bvh_loop(scene, pixels):
    """(build seconds, cast seconds) for one world BVHTree cast per ray."""
    start = time.perf_counter()
    tree = world_bvh(scene)
    built = time.perf_counter()
    origin, vectors, clip_end = ray_vectors(scene, pixels)
    cast = tree.ray_cast
    cast_start = time.perf_counter()
    for d in vectors:
        cast(origin, d, clip_end)
    return built - start, time.perf_counter() - cast_start


def sample_pixels(nx, ny, count, seed=0):
    """All pixels when there are at most `count`, else a uniform random subset of them."""
    pixels = all_pixels(nx, ny)
    if len(pixels) <= count:
        return pixels
    rng = np.random.default_rng(seed)
    return pixels[np.sort(rng.choice(len(pixels), count, replace=False))]
