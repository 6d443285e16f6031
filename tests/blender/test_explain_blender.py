"""raytrace_addon.explain_pixel on real Blender scenes: the explained colour is
the pixel trace_scene renders, and explaining changes nothing in the file.

Exactness: explain_pixel reads the scene with trace_scene's reader and settings
and computes with the renderer's own functions, so its colour, cast to the
render buffer's float32, must equal trace_scene's rgba bit for bit.
"""

import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from construction_scene import build_scene, datablock_counts, scene_state  # noqa: E402

import raytrace_addon  # noqa: E402
from raytrace_addon.__main__ import main  # noqa: E402
from raytrace_addon.blender.explain import ExplainError, explain_ray  # noqa: E402
from raytrace_addon.core.errors import UserError  # noqa: E402


def sample_pixels(result):
    """A pixel of each object seen, one background pixel, and two corners."""
    ny, nx = result.object_index.shape
    picks = {(0, 0), (nx - 1, ny - 1)}
    for k in range(-1, len(result.objects)):
        rows, cols = np.nonzero(result.object_index == k)
        if len(rows):
            picks.add((int(cols[len(rows) // 3]), int(rows[len(rows) // 3])))
    return sorted(picks)


@pytest.mark.parametrize("projection, settings", [
    ("PERSP", {}), ("ORTHO", {}), ("PERSP", {"samples": 2}), ("PERSP", {"dtype": "float32", "shadows": False}),
])
def test_explained_colour_is_the_pixel_trace_scene_renders(projection, settings):
    scene = build_scene(projection, nx=32, ny=20)
    result = raytrace_addon.trace_scene(scene, **settings)
    pixels = sample_pixels(result)
    assert len(pixels) >= 4  # both spheres, background, corners
    for i, j in pixels:
        ex = raytrace_addon.explain_pixel(scene, i, j, **settings)
        np.testing.assert_array_equal(np.float32(ex["pixel_colour"]), result.rgba[j, i, :3], err_msg=f"{(i, j)}")
        seen = -1 if ex["nearest"] is None else result.objects.index(ex["nearest"]["name"])
        assert seen == result.object_index[j, i]
        if ex["nearest"] is not None:
            np.testing.assert_array_equal(ex["nearest"]["p"], result.position[j, i])


def test_explaining_changes_nothing_in_the_file():
    scene = build_scene()
    counts, state = datablock_counts(), scene_state(scene)
    raytrace_addon.explain_pixel(scene, 24, 16)
    explain_ray(scene, (0, -8, 1), (0, 0, 0))
    assert datablock_counts() == counts and scene_state(scene) == state


def test_a_ray_by_origin_and_end_point_in_a_blender_scene():
    scene = build_scene()
    # From the camera position straight at Big's centre: D > 0, the first hit at y = -1.
    ex = explain_ray(scene, (0.0, -8.0, 0.0), (0.0, 0.0, 0.0))
    assert ex["nearest"]["name"] == "Big" and ex["nearest"]["root"] == "t2"
    big = ex["spheres"][ex["nearest"]["index"]]
    # Centre and radius come from float32 vertices: ~1e-7 of the radius.
    assert abs(ex["nearest"]["p"][1] - (big["c"][1] - big["R"])) <= 1e-6


def test_clear_errors():
    scene = build_scene()
    with pytest.raises(ExplainError, match="outside the 48 x 32 raster"):
        raytrace_addon.explain_pixel(scene, 0, 32)
    scene.camera = None
    with pytest.raises(UserError, match="no active camera"):
        raytrace_addon.explain_pixel(scene, 0, 0)
    with pytest.raises(TypeError, match="unknown setting"):
        raytrace_addon.explain_pixel(build_scene(), 0, 0, colour="red")


@pytest.mark.skipif(os.environ.get("RAYTRACE_INSIDE_BLENDER") == "1",
                    reason="opens a .blend file over the running test session's file")
def test_cli_explains_a_blend_file(tmp_path, capsys):
    scene = build_scene(nx=32, ny=20)
    result = raytrace_addon.trace_scene(scene)
    path = str(tmp_path / "spheres.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    k = result.objects.index("Big")
    rows, cols = np.nonzero(result.object_index == k)
    i, j = int(cols[0]), int(rows[0])
    assert main(["explain", path, "--pixel", str(i), str(j)]) == 0
    out = capsys.readouterr().out
    assert f"1. Pixel (i, j) = ({i}, {j}):" in out and "Nearest hit: 'Big'" in out
    assert main(["explain", path, "--pixel", "32", "0"]) == 1
    assert "outside the 32 x 20 raster" in capsys.readouterr().err
