"""What the panels show and set, without a window (tests/window draws them in one):
the default pixel, the pick tool's mapping, the image colour spaces of the views."""

import pytest

bpy = pytest.importorskip("bpy")

from conftest import run_steps  # noqa: E402
from integration_scenes import new_scene  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def test_the_pixel_to_explain_is_the_middle_until_chosen():
    from raytrace_addon.blender.properties import chosen_pixel

    scene = new_scene(48, 32)
    settings = scene.raytrace
    assert (settings.explain_pixel_i, settings.explain_pixel_j) == (-1, -1)
    assert chosen_pixel(scene) == (24, 16)
    # It follows the render size (integer arithmetic, as Blender's: 48 * 50 // 100).
    scene.render.resolution_percentage = 50
    assert chosen_pixel(scene) == (12, 8)
    settings.explain_pixel_i = 3
    scene.render.resolution_percentage = 100
    assert chosen_pixel(scene) == (3, 16)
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


def test_verify_goes_step_by_step_and_a_stopped_run_writes_nothing(monkeypatch):
    from raytrace_addon.blender import verify

    scene = new_scene(40, 30)
    # Our trace goes tile by tile too: 40 x 30 in tiles of 16 is 3 x 2 tiles.
    steps = verify.verify_scene_steps(scene, image_name="Stepped", tile_size=16, processes=False)
    stages = [next(steps) for _ in range(7)]
    assert stages == [("our trace", done, 6) for done in range(7)], stages
    # Then our passes made a band of rows a step, Blender's camera rays of the 1,200 pixels in steps
    # sized by their time, then its casts.
    while stages[-1][0] != "primary rays" and len(stages) < 7 + 1200:
        stages.append(next(steps))
    kinds = [stage for stage, _, _ in stages[7:-1]]
    passes = [kind for kind in kinds if kind != "Blender's camera rays"]
    assert passes and all(kind.startswith("our ") and kind.endswith(" pass") for kind in passes), stages
    camera = stages[7 + len(passes):-1]
    assert camera and all(stage == "Blender's camera rays" for stage, _, _ in camera), stages
    assert camera[-1][1:] == (1200, 1200), stages
    steps.close()  # Esc
    assert "Stepped" not in bpy.data.images
    # Progress every 300 rays, whether the rays go to scene.ray_cast or to each object's own (the
    # chunks fixed: not sized by each step's time).
    monkeypatch.setattr(verify, "STEP_SECONDS", None)
    monkeypatch.setattr(verify, "CAST_CHUNK", 300)
    monkeypatch.setattr(verify, "OBJECT_CAST_CHUNK", 300)
    seen, report = run_steps(verify.verify_scene_steps(scene, image_name="Stepped"))
    primary = [done for stage, done, total in seen if stage == "primary rays"]
    assert primary == [0, 300, 600, 900, 1200]  # 40 x 30 pixels, 300 at a time, after their set-up
    assert any(stage.startswith("shadow rays") for stage, _, _ in seen)
    # The same report as the one-call verify_scene.
    whole = verify.verify_scene(scene, image_name=None)
    assert report.primary_counts == whole.primary_counts and report.shadow_counts == whole.shadow_counts
    assert "Stepped" in bpy.data.images
