"""The Python API under bad input (issue 14): every refusal names its argument, nothing is lost."""

import warnings

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import raytrace_addon  # noqa: E402
from integration_scenes import new_scene  # noqa: E402
from raytrace_addon.core.errors import UserError  # noqa: E402


@pytest.mark.parametrize("settings, error, words", [
    ({"samples": 2.5}, TypeError, "samples must be a whole number, not float 2.5"),
    ({"samples": "3"}, TypeError, "samples must be a whole number, not str '3'"),
    ({"samples": True}, TypeError, "samples must be a whole number, not bool True"),
    ({"shadows": "no"}, TypeError, "shadows must be True or False, not str 'no'"),
    ({"reflection_depth": 1.0}, TypeError, "reflection_depth must be a whole number"),
    ({"samples": 1000}, ValueError, "samples must be at most 32, not 1000"),
    ({"dtype": "float16"}, ValueError, "dtype must be one of float32, float64"),
])
def test_trace_scene_refuses_bad_settings_by_name(settings, error, words):
    scene = new_scene(8, 6)
    for call in (raytrace_addon.trace_scene, raytrace_addon.verify_scene):
        with pytest.raises(error, match=words) as caught:
            call(scene, **settings)
        assert isinstance(caught.value, UserError)
    with pytest.raises(error, match=words):
        raytrace_addon.explain_pixel(scene, 0, 0, **settings)


def test_numpy_scalars_are_accepted():
    scene = new_scene(8, 6)
    plain = raytrace_addon.trace_scene(scene, samples=2, shadows=False)
    numpy_typed = raytrace_addon.trace_scene(scene, samples=np.int64(2), shadows=np.bool_(False))
    np.testing.assert_array_equal(plain.rgba, numpy_typed.rgba)
    assert raytrace_addon.explain_pixel(scene, np.int64(4), np.int32(3))["query"] == {"kind": "pixel", "i": 4, "j": 3}
    assert raytrace_addon.verify_scene(scene, max_rays=np.int64(5), image_name=None).ok


def test_pixel_and_scene_types():
    scene = new_scene(8, 6)
    with pytest.raises(TypeError, match="i must be a whole number, not float 1.9"):
        raytrace_addon.explain_pixel(scene, 1.9, 2.9)
    with pytest.raises(TypeError, match="j must be a whole number"):
        raytrace_addon.explain_pixel(scene, 1, True)
    for call in (raytrace_addon.trace_scene, raytrace_addon.verify_scene):
        with pytest.raises(TypeError, match="scene must be a bpy.types.Scene .*not str 'Scene'"):
            call("Scene")
        with pytest.raises(TypeError, match="depsgraph must be a bpy.types.Depsgraph"):
            call(scene, "depsgraph")
    with pytest.raises(TypeError, match="scene must be a bpy.types.Scene"):
        raytrace_addon.explain_pixel("Scene", 0, 0)
    with pytest.raises(TypeError, match="max_rays must be a whole number"):
        raytrace_addon.verify_scene(scene, max_rays=2.5)


def test_a_scene_that_is_not_the_windows_is_read_through_its_own_depsgraph():
    first = new_scene(8, 6)
    second = bpy.data.scenes.new("Second")
    for obj in first.objects:
        second.collection.objects.link(obj)
    second.camera = first.camera
    second.render.resolution_x, second.render.resolution_y, second.render.resolution_percentage = 12, 10, 100
    bpy.data.objects["Big"].location.x = 0.25  # changed since the last evaluation: evaluated afresh
    assert bpy.context.scene == first
    traced = raytrace_addon.trace_scene(second)
    assert traced.rgba.shape == (10, 12, 4)
    report = raytrace_addon.verify_scene(second, image_name=None)
    assert report.ok and report.primary_rays == 120
    explained = raytrace_addon.explain_pixel(second, 6, 5)
    np.testing.assert_allclose(explained["pixel_colour"], traced.rgba[5, 6, :3], rtol=1e-6)
    centre = traced.reading.data.shapes.centre[list(traced.objects).index("Big")]
    np.testing.assert_allclose(centre, (0.25, 0.0, 0.0), atol=1e-6)


def test_a_render_too_big_for_memory_is_refused_before_allocating():
    scene = new_scene(8, 6)
    scene.render.resolution_x = scene.render.resolution_y = 65536
    for call in (raytrace_addon.trace_scene, raytrace_addon.verify_scene):
        with pytest.raises(ValueError, match="a 65536 x 65536 render needs about .* GiB of memory"):
            call(scene)


def test_a_light_of_infinite_energy_is_left_out_with_a_note():
    scene = new_scene(16, 12)
    point = bpy.data.objects.new("Flash", bpy.data.lights.new("Flash", "POINT"))
    point.location = (0.0, -4.0, 3.0)
    scene.collection.objects.link(point)
    point.data.energy = float("inf")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning either
        result = raytrace_addon.trace_scene(scene)
    assert np.isfinite(result.rgba).all()
    assert "light 'Flash': its power is not finite (energy inf, colour (1, 1, 1)): the light is left out" in result.reading.notes
    point.data.energy = 1000.0
    assert not np.array_equal(raytrace_addon.trace_scene(scene).rgba, result.rgba)
