"""Explain's read-out shows the material of the face the hit lies on (core.face_materials, the
lookup the renderer shades with), for a sphere and for a flat or convex solid whose faces wear
several materials: kd, ks, p as explaining the same hit on the object all in that face's material
gives them, not the object's first material's."""

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_cube, add_light, add_uv_sphere  # noqa: E402
from raytrace_addon.blender.explain import explain_ray  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def material(name, colour, roughness):
    """A Principled material: base colour and roughness (which sets our ks and p)."""
    m = bpy.data.materials.new(name)
    if m.node_tree is None:
        m.use_nodes = True
    node = m.node_tree.nodes["Principled BSDF"]
    node.inputs["Base Color"].default_value = (*colour, 1.0)
    node.inputs["Roughness"].default_value = roughness
    return m


def dressed(obj, material_of_face):
    obj.data.materials.append(material("Matte", (0.8, 0.1, 0.1), 0.9))
    obj.data.materials.append(material("Glossy", (0.1, 0.1, 0.8), 0.15))
    for face in obj.data.polygons:
        face.material_index = material_of_face(face)
    obj.data.update()
    return obj


def read_out(scene, obj, end):
    """The shading read-out of the ray from the camera to `end` (which must hit obj)."""
    shading = explain_ray(scene, origin=tuple(scene.camera.location), end=end)["shading"]
    assert shading is not None and shading["object"] == obj.name
    return shading


def assert_reads_out_the_faces_material(scene, obj, end, face_material):
    shading = read_out(scene, obj, end)
    for face in obj.data.polygons:
        face.material_index = face_material
    obj.data.update()
    alone = read_out(scene, obj, end)
    assert shading["face_material"] and not alone["face_material"]
    for key in ("kd", "ks", "phong_p"):
        np.testing.assert_array_equal(shading[key], alone[key], err_msg=key)
    first = obj.data.materials[0]
    assert shading["ks"] != read_out_first(scene, obj, end, first)["ks"]  # the two materials differ


def read_out_first(scene, obj, end, first):
    for face in obj.data.polygons:
        face.material_index = 0
    obj.data.update()
    return read_out(scene, obj, end)


def lit_scene(scene):
    scene.render.resolution_x, scene.render.resolution_y = 32, 32
    add_camera(scene, (0.0, -7.0, 0.0), (math.pi / 2, 0.0, 0.0))
    add_light(scene, "SUN", "Sun", rotation=(math.radians(60.0), 0.0, math.radians(20.0)), energy=3.0)
    return scene


def test_a_spheres_lower_faces_material_is_read_out(empty_scene):
    scene = lit_scene(empty_scene)
    ball = dressed(add_uv_sphere(scene, "Ball", radius=1.5, segments=24, rings=12),
                   lambda face: int(face.center.z < 0.0))
    assert_reads_out_the_faces_material(scene, ball, (0.0, 0.0, -0.9), 1)


def test_a_cubes_top_faces_material_is_read_out(empty_scene):
    scene = lit_scene(empty_scene)
    scene.camera.location, scene.camera.rotation_euler = (0.0, -7.0, 4.0), (math.radians(60.0), 0.0, 0.0)
    cube = dressed(add_cube(scene, "Block"), lambda face: int(face.normal.z > 0.5))
    assert_reads_out_the_faces_material(scene, cube, (0.0, 0.0, 1.0), 1)
