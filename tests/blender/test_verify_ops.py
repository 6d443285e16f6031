"""The Verify button (bpy.ops.raytrace.verify) and `python -m raytrace_addon verify`."""

import json

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_cube, add_light, add_monkey, add_uv_sphere  # noqa: E402
from raytrace_addon.__main__ import main  # noqa: E402
from raytrace_addon.blender import verify_ops  # noqa: E402
from raytrace_addon.blender.verify import IMAGE_NAME  # noqa: E402


@pytest.fixture
def operator():
    """The operator class registered (unless the whole add-on already is)."""
    own = not hasattr(bpy.types, "RAYTRACE_OT_verify")
    if own:
        for cls in verify_ops.classes:
            bpy.utils.register_class(cls)
    yield bpy.ops.raytrace.verify
    if own:
        for cls in reversed(verify_ops.classes):
            bpy.utils.unregister_class(cls)


def spheres(scene):
    scene.render.resolution_x, scene.render.resolution_y = 16, 12
    add_camera(scene, location=(0.0, -8.0, 0.0), rotation=(np.pi / 2, 0.0, 0.0), lens=50.0)
    add_uv_sphere(scene, "Ball", radius=1.5)
    add_uv_sphere(scene, "Egg", location=(1.2, -2.0, 0.5), radius=0.5, scale=(1.0, 0.6, 1.4))
    add_light(scene, "POINT", "Lamp", location=(3.0, -5.0, 3.0))
    return scene


def state(scene):
    """What the operator must leave alone: every object's matrix and every datablock but its image."""
    bpy.context.view_layer.update()  # new objects get their matrix_world here
    matrices = {obj.name: np.array(obj.matrix_world) for obj in scene.objects}
    blocks = {name: len(getattr(bpy.data, name)) for name in ("objects", "meshes", "materials", "cameras", "lights", "scenes")}
    return matrices, blocks


def test_operator_verifies_and_changes_only_its_image(empty_scene, operator):
    scene = spheres(empty_scene)
    matrices, blocks = state(scene)
    images_before = set(bpy.data.images.keys())
    assert operator() == {"FINISHED"}
    assert set(bpy.data.images.keys()) - images_before == {IMAGE_NAME}
    assert tuple(bpy.data.images[IMAGE_NAME].size) == (16, 12)
    after_matrices, after_blocks = state(scene)
    assert after_blocks == blocks
    assert all(np.array_equal(matrices[name], after_matrices[name]) for name in matrices)


def test_operator_sample_and_image_name(empty_scene, operator):
    spheres(empty_scene)
    assert operator(max_rays=20, image_name="Check") == {"FINISHED"}
    assert "Check" in bpy.data.images and IMAGE_NAME not in bpy.data.images
    pixels = np.empty(16 * 12 * 4, dtype=np.float32)
    bpy.data.images["Check"].pixels.foreach_get(pixels)
    # Unchecked pixels are transparent: about 20 of the 192 are opaque.
    assert 15 <= int((pixels.reshape(-1, 4)[:, 3] > 0).sum()) <= 20


def test_operator_needs_a_camera(empty_scene, operator):
    add_uv_sphere(empty_scene, "Ball")
    assert not operator.poll()


def test_operator_reports_unusable_camera(empty_scene, operator):
    scene = spheres(empty_scene)
    scene.camera.data.type = "PANO"
    with pytest.raises(RuntimeError, match="panoramic"):
        operator()


def save(scene, path):
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    return str(path)


def test_command_verifies_a_file(empty_scene, tmp_path, capsys):
    scene = spheres(empty_scene)
    add_monkey(scene, "Box", location=(-1.5, -3.0, -0.5), size=0.8)
    blend = save(scene, tmp_path / "spheres.blend")
    out = tmp_path / "report.json"
    assert main(["verify", blend, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["ok"] and data["primary_rays"] == 16 * 12 and data["primary"]["not_modelled"] > 0
    assert "OK" in capsys.readouterr().out


def test_command_exits_non_zero_on_a_genuine_mismatch(empty_scene, tmp_path, capsys):
    """float32 textbook roots lose a radius-1 sphere 10,000 units away (docs/core-accuracy.md: beyond ~4,096)."""
    scene = empty_scene
    scene.render.resolution_x, scene.render.resolution_y = 8, 8
    add_camera(scene, location=(0.0, -10000.0, 0.0), rotation=(np.pi / 2, 0.0, 0.0), lens=20000.0, clip_end=1e5)
    add_uv_sphere(scene, "Far", radius=1.0)
    blend = save(scene, tmp_path / "far.blend")
    assert main(["verify", blend]) == 0
    assert main(["verify", blend, "--precision", "float32", "--method", "textbook"]) == 3
    assert "GENUINE" in capsys.readouterr().out


def test_command_demo_scene(capsys):
    assert main(["verify", "--resolution", "32", "18"]) == 0
    assert "OK" in capsys.readouterr().out


@pytest.mark.parametrize("problem, message", [
    ("missing", "no such file"),
    ("not_blend", "cannot open"),
    ("json_folder", "does not exist"),
    ("max_rays", "--max-rays must be at least 1"),
])
def test_command_bad_input(tmp_path, capsys, problem, message):
    text = tmp_path / "notes.blend"
    text.write_text("not a blend file")
    argv = {
        "missing": ["verify", str(tmp_path / "nothing.blend")],
        "not_blend": ["verify", str(text)],
        "json_folder": ["verify", "--json", str(tmp_path / "no" / "such" / "r.json")],
        "max_rays": ["verify", "--max-rays", "0"],
    }[problem]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.startswith("raytrace_addon verify: ") and message in err and "Traceback" not in err
