"""Blender's Simplify as the tracer reads it (the Simplify panel among ours says so): a
Subdivision Surface pulls a UV sphere's vertices off its sphere, so the object is skipped,
unless Simplify caps the subdivision at 0; the viewport's cap governs what the view layer's
depsgraph holds (Render to Image, Verify, the rendered viewport), the render's cap F12."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from raytrace_addon.blender.scene import read_scene  # noqa: E402
from integration_scenes import new_scene  # noqa: E402

NX, NY = 24, 16

pytestmark = pytest.mark.usefixtures("registered")


def subdivided_scene():
    """new_scene's two spheres, the big one under a Subdivision Surface (1 level in the viewport, 2 in renders)."""
    scene = new_scene(NX, NY)
    smooth = scene.objects["Big"].modifiers.new("Subdivision", "SUBSURF")
    smooth.levels, smooth.render_levels = 1, 2
    return scene


def traced_names(scene):
    return read_scene(scene, bpy.context.evaluated_depsgraph_get()).data.names


def test_the_viewport_cap_decides_what_the_view_layer_holds():
    scene = subdivided_scene()
    assert "Big" not in traced_names(scene)
    render = scene.render
    render.use_simplify, render.simplify_subdivision = True, 0
    assert "Big" in traced_names(scene)
    render.simplify_subdivision, render.simplify_subdivision_render = 1, 0  # the render's cap is not the viewport's
    assert "Big" not in traced_names(scene)


def rendered_alpha(scene, tmp_path):
    """F12 with Film > Transparent: alpha 1 where a sphere is hit, 0 on the background."""
    scene.render.engine = "RAYTRACE_EUVW"
    scene.render.film_transparent = True
    settings = scene.render.image_settings
    settings.file_format, settings.color_depth = "OPEN_EXR", "32"
    scene.render.filepath = str(tmp_path / "still.exr")
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(scene.render.filepath)
    pixels = np.empty(NX * NY * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    bpy.data.images.remove(image)
    return pixels.reshape(NY, NX, 4)[..., 3]


def test_the_render_cap_decides_what_f12_traces(tmp_path):
    scene = subdivided_scene()
    # The big sphere (radius 1 at the origin, 8 units before the camera) covers the raster's middle.
    middle = (NY // 2, NX // 2)
    assert rendered_alpha(scene, tmp_path)[middle] == 0.0  # skipped: not on one sphere
    render = scene.render
    render.use_simplify, render.simplify_subdivision, render.simplify_subdivision_render = True, 1, 0
    assert rendered_alpha(scene, tmp_path)[middle] == 1.0
