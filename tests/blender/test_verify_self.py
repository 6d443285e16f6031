"""The verifier is itself verified: deliberately wrong tracer results must come out
as genuine mismatches, right ones must not, and the report and image say so."""

import dataclasses

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_cube, add_light, add_monkey, add_uv_sphere  # noqa: E402
from raytrace_addon.blender.api import trace_scene  # noqa: E402
from raytrace_addon.blender.verify import IMAGE_NAME, verify_result, verify_scene  # noqa: E402
from raytrace_addon.bridge.verify_classes import (  # noqa: E402
    AGREE, CLASS_COLOURS, GENUINE, NOT_MODELLED, error_image_rgba,
)
from raytrace_addon.core import AUX_OUTPUTS, Settings, Shapes, render  # noqa: E402
from raytrace_addon.core.film import FramePasses  # noqa: E402


@pytest.fixture
def spheres_scene(empty_scene):
    """Three 32 x 16 UV spheres filling much of a 24 x 18 frame, a sun and a point light."""
    scene = empty_scene
    scene.render.resolution_x, scene.render.resolution_y = 24, 18
    add_camera(scene, location=(0.0, -10.0, 0.0), rotation=(np.pi / 2, 0.0, 0.0), lens=50.0)
    add_uv_sphere(scene, "Left", location=(-1.5, 0.0, 0.0), radius=1.2)
    add_uv_sphere(scene, "Right", location=(1.6, 1.0, 0.3), radius=1.4)
    add_uv_sphere(scene, "Egg", location=(0.0, -2.0, -1.0), radius=0.6, scale=(1.0, 1.5, 0.7))
    add_light(scene, "SUN", "Sun", rotation=(0.6, 0.3, 0.0))
    add_light(scene, "POINT", "Lamp", location=(2.0, -6.0, 4.0))
    return scene


def retrace(result, camera=None, shapes=None):
    """A trace result made by the core from a changed reading: a deliberately wrong tracer."""
    reading = result.reading
    data = dataclasses.replace(reading.data, shapes=shapes) if shapes is not None else reading.data
    reading = dataclasses.replace(reading, camera=camera or reading.camera, data=data)
    out = render(reading.camera, data, Settings(), outputs=AUX_OUTPUTS)
    return dataclasses.replace(
        result, rgba=out.rgba, passes=FramePasses.kept({name: getattr(out, name) for name in AUX_OUTPUTS}),
        camera=reading.camera, reading=reading,
    )


def with_passes(result, **changed):
    """The result with some of its passes replaced (the others as they were)."""
    passes = {name: getattr(result, name) for name in AUX_OUTPUTS}
    return dataclasses.replace(result, passes=FramePasses.kept({**passes, **changed}))


def verify(scene, result):
    return verify_result(result, scene, bpy.context.evaluated_depsgraph_get(), Settings())


def test_right_result_has_no_genuine_mismatch(spheres_scene):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    report = verify(spheres_scene, trace_scene(spheres_scene, depsgraph))
    assert report.ok, "\n".join(report.summary())
    # Not vacuous: most pixels hit a sphere and agree, and shadow rays were cast.
    assert report.primary_counts["agree"] == report.primary_rays - report.primary_counts["silhouette_band"]
    assert np.isfinite(report.fraction).sum() > report.primary_rays // 5  # the spheres cover ~30 % of the frame
    assert report.shadow_rays > 100 and report.shadow_counts["agree"] > 0
    assert 0.0 < report.worst_fraction <= 1.0


def test_shifted_camera_is_genuine(spheres_scene):
    """Our viewpoint e moved by 1 mm: every pixel's ray is no longer Blender's."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = trace_scene(spheres_scene, depsgraph)
    camera = dataclasses.replace(result.camera, e=result.camera.e + 1e-3 * result.camera.u)
    report = verify(spheres_scene, retrace(result, camera=camera))
    assert report.camera_mismatches == report.primary_rays
    assert report.primary_counts["genuine"] == report.primary_rays


def test_turned_camera_is_genuine(spheres_scene):
    """A window one thousandth of a pixel too wide is caught too (float32 resolves 1e-6 of the frame)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = trace_scene(spheres_scene, depsgraph)
    c = result.camera
    pixel = (c.r - c.l) / c.nx
    camera = dataclasses.replace(c, l=c.l - 1e-2 * pixel, r=c.r + 1e-2 * pixel)
    report = verify(spheres_scene, retrace(result, camera=camera))
    # The centre column keeps its direction; pixels far from it move by up to 1/100 pixel.
    assert report.camera_mismatches >= report.primary_rays * 0.8
    assert report.genuine >= report.camera_mismatches


@pytest.mark.parametrize("factor", [1.02, 0.98])
def test_wrong_radius_is_genuine(spheres_scene, factor):
    """Sphere 'Right' traced 2 % too big (or small): its pixels are genuine mismatches.

    A 32 x 16 mesh lies at most (1 - 0.99044) r = 0.96 % r inside its sphere;
    2 % of r is past that on the outside and far past the float32 slack inside.
    """
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = trace_scene(spheres_scene, depsgraph)
    k = result.objects.index("Right")
    shapes = result.reading.data.shapes
    matrix = shapes.matrix.copy()
    matrix[k] *= factor
    wrong = retrace(result, shapes=Shapes(shapes.centre, matrix))
    report = verify(spheres_scene, wrong)
    on_right = (wrong.object_index == k) & (result.object_index == k)
    genuine = report.primary_class == GENUINE
    # Every pixel both see on 'Right', but those grazing its outline, is flagged.
    offset = wrong.position[on_right] - shapes.centre[k]
    facing = np.abs(np.einsum("ij,ij->i", offset / np.linalg.norm(offset, axis=1)[:, None],
                              wrong.direction[on_right])) > 0.3
    assert genuine[on_right][facing].all()
    # The other spheres' own pixels still agree.
    others = (result.object_index >= 0) & (result.object_index != k) & (wrong.object_index == result.object_index)
    assert (report.primary_class[others] != GENUINE).all()
    assert not report.ok


def test_wrong_distances_and_normals_are_genuine(spheres_scene):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = trace_scene(spheres_scene, depsgraph)
    hit = result.object_index >= 0
    # Past the mesh by 2 % of the smallest radius: farther than any mesh lies inside its sphere.
    later = with_passes(result, distance=result.distance + 0.02 * 0.6 * 0.7)
    assert (verify(spheres_scene, later).primary_class[hit] == GENUINE).all()
    # Normals turned by 0.3 rad: far past a 32 x 16 face's cap, arccos(0.99044) = 0.138 rad.
    turn = np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    turned = with_passes(result, normal=result.normal @ turn.T)
    report = verify(spheres_scene, turned)
    assert (report.primary_class[hit] == GENUINE).mean() > 0.9


def test_objects_we_skip_are_not_modelled(spheres_scene):
    add_monkey(spheres_scene, "Box", location=(0.0, -4.0, 0.0), size=1.0)
    report = verify_scene(spheres_scene, bpy.context.evaluated_depsgraph_get(), image_name=None)
    assert report.ok, "\n".join(report.summary())
    assert report.primary_counts["not_modelled"] > 0
    assert [name for name, _ in report.skipped] == ["Box"]
    assert (report.primary_class == NOT_MODELLED).any()


def test_report_json_and_summary(spheres_scene):
    import json

    report = verify_scene(spheres_scene, bpy.context.evaluated_depsgraph_get(), max_rays=100, image_name=None)
    assert report.primary_rays <= 100 and report.primary_rays >= 90  # strata can share a pixel
    assert (report.primary_class >= 0).sum() == report.primary_rays
    data = json.loads(report.to_json())
    assert data["ok"] is True and data["primary"] == report.primary_counts
    assert data["rays_per_second_blender"] > 0 and data["rays_per_second_ours"] > 0
    assert report.summary()[0].endswith("OK")


def test_image_marks_classes_and_touches_nothing_else(spheres_scene):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    before = set(bpy.data.images.keys())
    report = verify_scene(spheres_scene, depsgraph)
    assert set(bpy.data.images.keys()) - before == {IMAGE_NAME}
    image = bpy.data.images[IMAGE_NAME]
    assert tuple(image.size) == (24, 18)
    pixels = np.empty(24 * 18 * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    assert np.allclose(pixels.reshape(18, 24, 4), error_image_rgba(report))
    # A wrong result paints its mismatches red.
    result = trace_scene(spheres_scene, depsgraph)
    later = with_passes(result, distance=result.distance + 0.1)
    rgba = error_image_rgba(verify(spheres_scene, later))
    hit = result.object_index >= 0
    assert np.allclose(rgba[hit, :3], CLASS_COLOURS[GENUINE])
    assert np.allclose(rgba[~hit, :3], rgba[~hit, :3][0]) and (report.primary_class[~hit] == AGREE).all()


@pytest.mark.parametrize("factor", [1.03, 0.97])
def test_wrong_blocker_radius_shows_in_shadow_rays(empty_scene, factor):
    """A blocker between a lit sphere and the light, traced 3 % too big or small: the
    shadow rays passing it at 0.97 r .. 1.03 r disagree beyond its 0.96 % r mesh band."""
    scene = empty_scene
    scene.render.resolution_x, scene.render.resolution_y = 120, 90
    add_camera(scene, location=(0.0, -10.0, 0.0), rotation=(np.pi / 2, 0.0, 0.0), lens=50.0)
    add_uv_sphere(scene, "Lit", radius=2.0)
    add_uv_sphere(scene, "Blocker", location=(0.0, -3.0, 0.0), radius=0.6)
    # Off the view axis, so the blocker's shadow on 'Lit' is in view beside it.
    add_light(scene, "POINT", "Lamp", location=(1.5, -6.0, 1.0))
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = trace_scene(scene, depsgraph)
    assert verify(scene, result).ok
    k = result.objects.index("Blocker")
    shapes = result.reading.data.shapes
    matrix = shapes.matrix.copy()
    matrix[k] *= factor
    wrong = dataclasses.replace(result.reading.data, shapes=Shapes(shapes.centre, matrix))
    # Only the shadow verdicts are recomputed from the wrong blocker; the primary result stays right.
    report = verify(scene, dataclasses.replace(result, reading=dataclasses.replace(result.reading, data=wrong)))
    assert report.shadow_counts["genuine"] > 0, "\n".join(report.summary())
