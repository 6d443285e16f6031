"""What the panels show and set, without a window (tests/window draws them in one):
the default pixel, the pick tool's mapping, the image colour spaces of the views."""

import pytest

bpy = pytest.importorskip("bpy")

from integration_scenes import addon_registered, new_scene  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def registered():
    with addon_registered():
        yield


def test_the_pixel_to_explain_is_the_middle_until_chosen():
    scene = new_scene(48, 32)
    settings = scene.raytrace
    assert (settings.explain_pixel_i, settings.explain_pixel_j) == (24, 16)
    # It follows the render size (integer arithmetic, as Blender's: 48 * 50 // 100).
    scene.render.resolution_percentage = 50
    assert (settings.explain_pixel_i, settings.explain_pixel_j) == (12, 8)
    settings.explain_pixel_i = 3
    scene.render.resolution_percentage = 100
    assert (settings.explain_pixel_i, settings.explain_pixel_j) == (3, 16)
    assert bpy.ops.raytrace.explain_pixel() == {"FINISHED"}


def test_pick_maps_fractions_to_the_raster():
    from raytrace_addon.blender.pick import pixel_of_fraction

    assert pixel_of_fraction(0.0, 0.0, 48, 32) == (0, 0)
    assert pixel_of_fraction(0.5, 0.5, 48, 32) == (24, 16)
    assert pixel_of_fraction(0.9999, 0.9999, 48, 32) == (47, 31)
    assert pixel_of_fraction(1.0, 0.5, 48, 32) is None and pixel_of_fraction(-0.01, 0.5, 48, 32) is None


@pytest.mark.parametrize("mode, colorspace", [("NORMALS", "Non-Color"), ("DEPTH", "Non-Color"),
                                              ("SHADED", "linear"), ("OBJECT_ID", "linear")])
def test_data_views_are_stored_as_non_color(mode, colorspace):
    from raytrace_addon.blender.images import linear_colorspace

    new_scene(16, 12)
    assert bpy.ops.raytrace.render_image(view_mode=mode, image_name="Views") == {"FINISHED"}
    expected = linear_colorspace() if colorspace == "linear" else colorspace
    assert bpy.data.images["Views"].colorspace_settings.name == expected
