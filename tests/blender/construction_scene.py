"""A small real scene for the explain and construction tests: a camera, two UV
spheres, a sun and a point light, built with bpy.data (no operators)."""

import math

import bpy

from raytrace_addon.blender.build import uv_sphere_mesh


def build_scene(projection="PERSP", nx=48, ny=32):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.0, -8.0, 1.0)
    camera.rotation_euler = (math.radians(83.0), 0.0, math.radians(4.0))
    if projection == "ORTHO":
        camera.data.type = "ORTHO"
        camera.data.ortho_scale = 5.0
    scene.camera = camera
    for name, location, radius in (("Big", (0.0, 0.0, 0.0), 1.0), ("Small", (1.6, -1.0, 0.6), 0.5)):
        obj = bpy.data.objects.new(name, uv_sphere_mesh(name, 32, 16, radius, smooth=False))
        obj.location = location
        scene.collection.objects.link(obj)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.rotation_euler = (math.radians(40.0), math.radians(20.0), 0.0)
    scene.collection.objects.link(sun)
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
    lamp.location = (3.0, -4.0, 4.0)
    scene.collection.objects.link(lamp)
    render = scene.render
    render.resolution_x, render.resolution_y, render.resolution_percentage = nx, ny, 100
    bpy.context.view_layer.update()
    return scene


DATA_KINDS = ("objects", "meshes", "curves", "fonts", "materials", "collections", "cameras", "lights",
              "images", "worlds", "node_groups", "texts", "scenes")


def datablock_counts():
    return {kind: len(getattr(bpy.data, kind)) for kind in DATA_KINDS}


def scene_state(scene):
    """What drawing must leave alone: every other object's name, transform, visibility and data."""
    return {
        obj.name: (tuple(map(tuple, obj.matrix_basis)), obj.hide_render, obj.hide_viewport,
                   obj.data.name if obj.data else None, tuple(c.name for c in obj.users_collection))
        for obj in scene.objects
    }, scene.camera.name, tuple(c.name for c in scene.collection.children)
