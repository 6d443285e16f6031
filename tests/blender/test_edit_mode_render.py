"""Objects in edit mode through every way a user renders: F12 with our engine, `blender -b`
on a file saved in edit mode, and `python -m raytrace_addon render FILE.blend`.

The scene: integration_scenes' two spheres; "Big" (radius 1) is put in edit mode and its edit
geometry scaled to radius 1.6 without leaving edit mode (F12 renders that edit geometry).
With a transparent film, alpha is coverage: a pixel whose ray passes the centre at b < 1.5
(inside the edited sphere's inner ball, 32 x 16: 0.99 r) is covered, one at 1.0 < b < 1.5 only
because of the edit.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import bmesh  # noqa: E402
from integration_scenes import new_scene  # noqa: E402
from test_engine import NX, NY, headless, read_pixels  # noqa: E402

from raytrace_addon import trace_scene  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EDITED_RADIUS = 1.6

pytestmark = pytest.mark.usefixtures("registered")


def edited_scene():
    scene = new_scene(NX, NY)
    scene.render.film_transparent = True
    big = bpy.data.objects["Big"]
    bpy.context.view_layer.objects.active = big
    big.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    edit = bmesh.from_edit_mesh(big.data)
    for vertex in edit.verts:
        vertex.co *= EDITED_RADIUS
    bmesh.update_edit_mesh(big.data)
    return scene


def ring_coverage(scene, alpha):
    """Alpha of the pixels whose viewing ray passes Big's centre at 1.1 < b < 1.45 (only the edit covers them)."""
    result = trace_scene(scene)
    origin, direction = result.origin.reshape(-1, 3), result.direction.reshape(-1, 3)
    along = np.einsum("ij,ij->i", -origin, direction)
    b = np.linalg.norm(origin + along[:, None] * direction, axis=1).reshape(NY, NX)
    ring = (b > 1.1) & (b < 1.45) & (result.object_index != 1)  # Small may stand in front
    assert ring.sum() >= 10
    return alpha[ring]


def test_f12_in_edit_mode_renders_the_edit_geometry(tmp_path):
    scene = edited_scene()
    try:
        scene.render.engine = "RAYTRACE_EUVW"
        scene.render.image_settings.file_format = "OPEN_EXR"
        scene.render.filepath = str(tmp_path / "f12.exr")
        bpy.ops.render.render(write_still=True)
        alpha = read_pixels(str(tmp_path / "f12.exr"))[..., 3]
        assert (ring_coverage(scene, alpha) == 1.0).all()
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")


def saved_in_edit_mode(tmp_path):
    scene = edited_scene()
    scene.render.image_settings.file_format = "OPEN_EXR"
    path = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    return scene, path


def test_a_file_saved_in_edit_mode_renders_with_blender_b(tmp_path):
    if not os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("runs inside blender -b (tests/blender_runner.py)")
    scene, _ = saved_in_edit_mode(tmp_path)
    try:
        run = headless(tmp_path, "-E", "RAYTRACE_EUVW", "-o", str(tmp_path / "out_####"), "-F", "OPEN_EXR", "-f", "1")
        assert run.returncode == 0, run.stderr
        alpha = read_pixels(str(tmp_path / "out_0001.exr"))[..., 3]
        assert (ring_coverage(scene, alpha) == 1.0).all()
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")


def test_a_file_saved_in_edit_mode_renders_from_the_command_line(tmp_path):
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("python -m raytrace_addon needs the bpy module; inside Blender use blender -b (above)")
    scene, path = saved_in_edit_mode(tmp_path)
    try:
        out = tmp_path / "cli.exr"
        run = subprocess.run([sys.executable, "-m", "raytrace_addon", "render", str(path), "-o", str(out)],
                             cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        alpha = read_pixels(str(out))[..., 3]
        assert (ring_coverage(scene, alpha) == 1.0).all()
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")
