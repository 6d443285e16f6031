"""Small real scenes for the integration tests: a camera, UV spheres, a sun, a cube."""

import contextlib
import math

import bpy
import numpy as np

import raytrace_addon


@contextlib.contextmanager
def addon_registered():
    """The add-on registered for the duration (as Blender's add-on manager would)."""
    raytrace_addon.register()
    try:
        yield
    finally:
        raytrace_addon.unregister()


def new_scene(nx=48, ny=32, cube=False, camera=True, monkey=False):
    """An empty file with UV spheres in front of a camera (and a cube, a convex solid we trace, or a
    monkey, which we skip); returns the scene."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    if camera:
        data = bpy.data.cameras.new("Camera")
        cam = bpy.data.objects.new("Camera", data)
        scene.collection.objects.link(cam)
        cam.location = (0.0, -8.0, 1.0)
        cam.rotation_euler = (math.radians(83.0), 0.0, 0.0)
        scene.camera = cam
    add_sphere(scene, "Big", (0.0, 0.0, 0.0), 1.0, pass_index=3)
    add_sphere(scene, "Small", (1.6, -1.0, 0.6), 0.5, pass_index=5)
    if cube:
        bpy.ops.mesh.primitive_cube_add(size=0.6, location=(-1.8, 0.0, 0.4))
        bpy.context.active_object.name = "Cube"
    if monkey:
        bpy.ops.mesh.primitive_monkey_add(size=0.6, location=(-1.8, 0.0, 0.4))
        bpy.context.active_object.name = "Monkey"
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.rotation_euler = (math.radians(40.0), math.radians(20.0), 0.0)
    scene.collection.objects.link(sun)
    render = scene.render
    render.resolution_x, render.resolution_y, render.resolution_percentage = nx, ny, 100
    return scene


def add_sphere(scene, name, location, radius, pass_index=0):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=radius, location=location)
    obj = bpy.context.active_object
    obj.name = name
    obj.pass_index = pass_index
    return obj


def snapshot():
    """The state of bpy.data that a reader could disturb: every ID with its key properties."""
    state = {}
    for collection_name in ("objects", "meshes", "materials", "lights", "cameras", "worlds", "images",
                            "collections", "node_groups", "scenes"):
        for block in getattr(bpy.data, collection_name):
            entry = [block.name_full, block.users, block.is_evaluated]
            if collection_name == "objects":
                entry += [tuple(map(tuple, block.matrix_world)), block.hide_render, block.hide_get(),
                          len(block.modifiers), tuple(s.material.name if s.material else "" for s in block.material_slots)]
            elif collection_name == "meshes":
                co = np.empty(len(block.vertices) * 3, dtype=np.float32)
                block.vertices.foreach_get("co", co)
                entry += [co.tobytes(), len(block.polygons)]
            elif collection_name == "images":
                entry += [tuple(block.size), block.is_dirty]
            elif collection_name == "scenes":
                entry += [block.frame_current, block.camera.name if block.camera else None,
                          block.render.resolution_x, block.render.resolution_y]
            state[(collection_name, block.name_full)] = entry
    return state
