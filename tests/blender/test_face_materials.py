"""Per-face materials on spheres (issue 21, case 7): a UV sphere whose upper faces wear one
material and lower faces another is traced with each hit in the material of the face over which it
lies (the face a ray from the centre leaves through), no longer all in the first face's material.
A sphere of one material shades as before (tests/core/test_fast_paths.py keeps the images)."""

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_light, add_uv_sphere  # noqa: E402

import raytrace_addon  # noqa: E402
from raytrace_addon.core.face_materials import leaving_face  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def coloured(name, colour):
    material = bpy.data.materials.new(name)
    material.diffuse_color = (*colour, 1.0)
    if material.node_tree is None:  # Blender before 5.0 makes the tree on request
        material.use_nodes = True
    material.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*colour, 1.0)
    return material


def two_material_sphere(scene, location=(0.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.0)):
    ball = add_uv_sphere(scene, "Ball", location=location, radius=1.5, segments=24, rings=12)
    ball.rotation_euler = rotation
    ball.data.materials.append(coloured("Red", (0.9, 0.0, 0.0)))
    ball.data.materials.append(coloured("Blue", (0.0, 0.0, 0.9)))
    for face in ball.data.polygons:
        face.material_index = int(face.center.z < 0.0)  # the upper half red, the lower blue
    return ball


@pytest.mark.parametrize("rotation", [(0.0, 0.0, 0.0), (0.4, 0.3, 0.2)])
def test_each_hit_wears_its_face_material(empty_scene, rotation):
    scene = empty_scene
    scene.render.resolution_x, scene.render.resolution_y = 48, 48
    add_camera(scene, (0.0, -7.0, 0.0), (math.pi / 2, 0.0, 0.0))
    add_light(scene, "SUN", "Sun", rotation=(math.radians(70.0), 0.0, 0.0), energy=3.0)
    ball = two_material_sphere(scene, location=(0.2, 0.0, 0.1), rotation=rotation)
    result = raytrace_addon.trace_scene(scene, outputs=("object_index", "position"))
    hit = result.object_index >= 0
    # Which half each hit lies over, in the mesh's own frame; the hits within a face's width
    # (pi / 12 of the 12 rings) of the equator may lie over either half's faces: left out.
    # matrix_world's 3x3 R is a rotation here (scale 1): local = R^T (world - t), as rows (world - t) R.
    local = (result.position[hit] - np.array(ball.location)) @ np.array(ball.matrix_world.to_3x3())
    latitude = np.arcsin(np.clip(local[:, 2] / np.linalg.norm(local, axis=1), -1.0, 1.0))
    upper, lower = latitude > math.pi / 12, latitude < -math.pi / 12
    assert upper.sum() > 50 and lower.sum() > 50
    # The same scene with the whole ball in one material, then the other: a hit over the upper half
    # is shaded exactly as on the all-red ball, over the lower half as on the all-blue one.
    alone = {}
    for index in (0, 1):
        for face in ball.data.polygons:
            face.material_index = index
        ball.data.update()
        alone[index] = raytrace_addon.trace_scene(scene).rgba[hit]
    np.testing.assert_array_equal(result.rgba[hit][upper], alone[0][upper])
    np.testing.assert_array_equal(result.rgba[hit][lower], alone[1][lower])
    assert not np.array_equal(alone[0][lower], alone[1][lower])  # the two materials do differ there


def test_the_leaving_face_is_the_nearest_plane_along_the_direction():
    # A cube of half-width 1 around the centre: a direction leaves through the face of its largest component.
    normal = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
    u = np.random.default_rng(21).normal(size=(1000, 3))
    expected = np.argmax(np.abs(u), axis=1) * 2 + (np.take_along_axis(u, np.argmax(np.abs(u), axis=1)[:, None], 1)[:, 0] < 0)
    np.testing.assert_array_equal(leaving_face(normal, np.ones(6), u), expected)
