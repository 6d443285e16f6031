"""The Blender half of the benchmark (raytrace_addon.bench): its core scenes built in bpy, and Blender's own timings.

The benchmark imports this module, never the other way round: it knows only core
objects (Camera, SceneData), which blender/build.py turns into the Blender scene.
Nothing in the add-on loads it. Baselines:
- scene.ray_cast called per primary ray from Python,
- one world-space mathutils BVHTree (built from the evaluated meshes) cast per ray,
- Cycles on the CPU at 1 sample, no denoising, no adaptive sampling,
- Workbench with anti-aliasing off.
"""

import time

import bpy  # first: mathutils loads with it
import numpy as np
from mathutils import Vector
from mathutils.bvhtree import BVHTree

from . import build

# The benchmark's spheres: Blender's default UV sphere resolution.
SEGMENTS = 32
RINGS = 16


def blender_version():
    return bpy.app.version_string


def evaluated_depsgraph():
    return bpy.context.evaluated_depsgraph_get()


def build_scene(camera, data, segments=SEGMENTS, rings=RINGS):
    """Replace the open file with the core scene built by blender/build.py (factory settings); returns it."""
    return build.build_scene(camera, data, segments=segments, rings=rings, factory=True)


def note_subjects(scene, object_names):
    """The names the scene reader's notes give these objects by: their own and their materials'."""
    names = set(object_names)
    for name in object_names:
        names.update(slot.material.name for slot in scene.objects[name].material_slots if slot.material is not None)
    return sorted(names)


def set_shadows(scene, shadows):
    """Every light's shadow switch: Cycles' moved from light.cycles.cast_shadow (3.x) to light.use_shadow (4.x+)."""
    for obj in scene.objects:
        if obj.type != "LIGHT":
            continue
        if hasattr(obj.data.cycles, "cast_shadow"):
            obj.data.cycles.cast_shadow = shadows
        else:
            obj.data.use_shadow = shadows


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
        set_shadows(scene, shadows)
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
