"""Verify on meshes of several parts, and a traced shape that does not sit on its mesh.

Blender's scene.ray_cast names the object and the face it hits: with Array copies or an
unmerged Mirror one object holds several spheres, and the face index says which.
"""

import math

import numpy as np
import pytest

from conftest import add_camera, add_light, add_uv_sphere, bpy  # noqa: F401

from raytrace_addon.blender import scene as reader
from raytrace_addon.blender.verify import verify_scene


def front_camera(scene, distance=8.0):
    return add_camera(scene, (0.0, -distance, 0.0), (math.pi / 2, 0.0, 0.0))


def test_overlapping_array_copies_are_told_apart_by_face(empty_scene):
    empty_scene.render.resolution_x, empty_scene.render.resolution_y = 48, 32
    front_camera(empty_scene)
    row = add_uv_sphere(empty_scene, "Row", (-1.2, 0.0, 0.0), radius=1.0, segments=32, rings=16)
    array = row.modifiers.new("Array", "ARRAY")
    array.count, array.relative_offset_displace = 3, (0.6, 0.0, 0.0)  # copies 1.2 apart: they overlap
    add_light(empty_scene, "POINT", location=(2.0, -6.0, 4.0), energy=1000.0)
    report = verify_scene(empty_scene, image_name=None)
    assert report.genuine == 0, report.summary()
    assert report.primary_counts["agree"] > 0.5 * (report.primary_rays - report.primary_counts["agree"])


def test_an_unmerged_mirror_is_checked_part_by_part(empty_scene):
    empty_scene.render.resolution_x, empty_scene.render.resolution_y = 48, 32
    front_camera(empty_scene, 10.0)
    ball = add_uv_sphere(empty_scene, "Mirrored", radius=1.0, segments=32, rings=16)
    for vertex in ball.data.vertices:
        vertex.co.x += 1.5  # off the mirror plane: two spheres, 3 apart
    mirror = ball.modifiers.new("Mirror", "MIRROR")
    mirror.use_mirror_merge = False
    read = reader.read_scene(empty_scene, bpy.context.evaluated_depsgraph_get())
    assert read.data.names == ("Mirrored", "Mirrored")
    report = verify_scene(empty_scene, image_name=None)
    assert report.genuine == 0, report.summary()
    hit = report.primary_rays - report.primary_counts["agree"] + report.primary_counts["agree"]
    assert report.primary_counts["agree"] >= 0.2 * hit  # the object is checked, not all band
    assert report.primary_counts["silhouette_band"] < report.primary_counts["agree"]


def test_a_shape_off_its_mesh_shows_as_genuine_mismatches(empty_scene, monkeypatch):
    """The band comes from the mesh's own faces around the traced shape, not from the reader's fit:
    a reader that traced the sphere 2 % too big (and claimed a band to match) is caught."""
    empty_scene.render.resolution_x, empty_scene.render.resolution_y = 40, 40
    front_camera(empty_scene, 6.0)
    add_uv_sphere(empty_scene, "Ball", radius=1.0, segments=32, rings=16)
    shapes = reader.world_shapes

    def inflated(centres, radii, matrices):
        centre, matrix, reasons = shapes(centres, radii, matrices)
        return centre, 1.02 * matrix, reasons

    monkeypatch.setattr(reader, "world_shapes", inflated)
    report = verify_scene(empty_scene, image_name=None)
    assert report.genuine > 0
    assert any("off the traced sphere" in note for note in report.notes)


def test_a_mirror_onto_itself_is_checked(empty_scene):
    """A sphere mirrored across a plane through its centre, unmerged: two coincident copies. Blender
    hits either copy's faces; both are the same sphere, so the hit is checked, not filed as band."""
    empty_scene.render.resolution_x, empty_scene.render.resolution_y = 48, 32
    front_camera(empty_scene, 6.0)
    ball = add_uv_sphere(empty_scene, "Twin", radius=1.0, segments=32, rings=16)
    ball.modifiers.new("Mirror", "MIRROR").use_mirror_merge = False
    report = verify_scene(empty_scene, image_name=None)
    assert report.genuine == 0, report.summary()
    hits = report.primary_counts["agree"] + report.primary_counts["silhouette_band"]
    assert report.primary_counts["agree"] >= 0.8 * hits, report.summary()


def test_a_wrongly_accepted_cylinder_shows_as_genuine_mismatches(empty_scene, monkeypatch):
    """Were the reader to take Blender's Cylinder for a sphere (its vertices are all on one), verify
    measures the mesh's faces itself against the traced sphere (0.704 r, closer than any sphere's)
    and allows it no band: its wrong pixels count as genuine (786 of 3072 here), not as band."""
    from raytrace_addon.bridge import fitting

    empty_scene.render.resolution_x, empty_scene.render.resolution_y = 64, 48
    add_camera(empty_scene, (0.0, -8.0, 1.0), (math.pi / 2 - 0.12, 0.0, 0.0))
    bpy.ops.mesh.primitive_cylinder_add()
    monkeypatch.setattr(fitting, "MIN_INNER_RADIUS_FRACTION", 0.5)  # the reader's rule, broken on purpose
    monkeypatch.setattr(reader, "FITS", reader.FitCache())  # and its fits forgotten after the test
    read = reader.read_scene(empty_scene, bpy.context.evaluated_depsgraph_get())
    assert read.data.names == ("Cylinder",)
    report = verify_scene(empty_scene, image_name=None)
    assert report.genuine > 0.1 * report.primary_rays, report.summary()
    assert report.primary_counts["silhouette_band"] == 0
    assert any("within 0.704" in note for note in report.notes)
