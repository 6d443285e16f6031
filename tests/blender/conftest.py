"""Shared fixtures for tests that need Blender (the bpy module or a real blender -b).

- registered: the add-on registered for a whole module, as Blender's add-on manager would; a
  module opts in with `pytestmark = pytest.mark.usefixtures("registered")` (modules that test
  the add-on unregistered, or register parts of it themselves, do not).
- empty_scene: a fresh, empty scene (factory startup file, no objects), an
  8 x 6 raster at 100 %, no world. Add-ons that are enabled stay enabled.
- add_camera(scene, ...), add_uv_sphere(scene, ...), add_ico_sphere(scene, ...),
  add_light(scene, ...): small builders that link new objects into the scene.
- EPS32: the float32 machine epsilon, for tolerances on Blender's float32 maths.
"""

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
import bmesh  # noqa: E402  (only after bpy is known to exist)

from integration_scenes import addon_registered  # noqa: E402
from raytrace_addon.blender.build import uv_sphere_mesh  # noqa: E402

EPS32 = float(np.finfo(np.float32).eps)


@pytest.fixture(scope="module")
def registered():
    with addon_registered():
        yield


@pytest.fixture
def empty_scene():
    """A new empty scene made active; returns bpy.context.scene."""
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 8, 6
    scene.render.resolution_percentage = 100
    scene.world = None
    return scene


def link(scene, obj):
    scene.collection.objects.link(obj)
    return obj


def add_camera(scene, location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), name="Camera", **data):
    """A camera object at location with Euler XYZ rotation (radians), made the active camera.

    data: Camera datablock properties (type, lens, sensor_width, shift_x, ...).
    """
    camera = bpy.data.cameras.new(name)
    for key, value in data.items():
        setattr(camera, key, value)
    obj = link(scene, bpy.data.objects.new(name, camera))
    obj.location = location
    obj.rotation_euler = rotation
    scene.camera = obj
    return obj


def _mesh_object(scene, name, build, location, scale):
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    build(bm)
    bm.to_mesh(mesh)
    bm.free()
    obj = link(scene, bpy.data.objects.new(name, mesh))
    obj.location = location
    obj.scale = scale
    return obj


def add_uv_sphere(scene, name="Sphere", location=(0.0, 0.0, 0.0), radius=1.0, segments=32, rings=16, scale=(1, 1, 1)):
    """A UV sphere mesh object (Blender's generator, as Add > Mesh > UV Sphere; blender/build.py's mesh)."""
    obj = link(scene, bpy.data.objects.new(name, uv_sphere_mesh(name, segments, rings, radius, smooth=False)))
    obj.location = location
    obj.scale = scale
    return obj


def add_ico_sphere(scene, name="Ico", location=(0.0, 0.0, 0.0), radius=1.0, subdivisions=2, scale=(1, 1, 1)):
    """An ico sphere mesh object."""
    build = lambda bm: bmesh.ops.create_icosphere(bm, subdivisions=subdivisions, radius=radius)  # noqa: E731
    return _mesh_object(scene, name, build, location, scale)


def add_cube(scene, name="Cube", location=(0.0, 0.0, 0.0), size=2.0):
    build = lambda bm: bmesh.ops.create_cube(bm, size=size)  # noqa: E731
    return _mesh_object(scene, name, build, location, (1, 1, 1))


def add_monkey(scene, name="Monkey", location=(0.0, 0.0, 0.0), size=2.0):
    """Suzanne: neither a sphere, a flat shape nor a convex solid, so the reader skips it."""
    build = lambda bm: bmesh.ops.create_monkey(bm)  # noqa: E731
    return _mesh_object(scene, name, build, location, (0.5 * size,) * 3)


def add_light(scene, kind="POINT", name="Light", location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0), **data):
    light = bpy.data.lights.new(name, kind)
    for key, value in data.items():
        setattr(light, key, value)
    obj = link(scene, bpy.data.objects.new(name, light))
    obj.location = location
    obj.rotation_euler = rotation
    return obj


def uv_sphere_inner_fraction(segments, rings):
    """d_min of a UV sphere (docs/scene.md): c = cos(pi/S), h = pi/(2R)."""
    c, h = math.cos(math.pi / segments), math.pi / (2 * rings)
    if rings % 2:
        return c * math.cos(h)
    return c * math.cos(h) / math.sqrt(c * c * math.sin(h) ** 2 + math.cos(h) ** 2)


def run_steps(steps):
    """Run a step generator (a *_steps function's) to its end: what it yielded, and its return value."""
    seen = []
    while True:
        try:
            seen.append(next(steps))
        except StopIteration as done:
            return seen, done.value
