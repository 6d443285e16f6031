"""Bad input that ended in an internal error (issue 21, cases 10-14): each now renders, or is refused
in one line, on real Blender scenes, through the command line (main(argv)), the API and F12."""

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_light  # noqa: E402
from integration_scenes import new_scene  # noqa: E402
from test_scene_reader import add_geometry_nodes_instances  # noqa: E402

import raytrace_addon  # noqa: E402
from raytrace_addon.__main__ import main  # noqa: E402
from raytrace_addon.blender.engine import ENGINE_ID  # noqa: E402
from raytrace_addon.core.errors import SettingError  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def saved(scene, tmp_path, name="scene.blend"):
    scene.view_settings.view_transform = "Standard"
    path = tmp_path / name
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    return str(path)


def f12(scene, tmp_path):
    """F12 (write_still) with our engine; the picture written, or Blender's error."""
    scene.render.engine = ENGINE_ID
    scene.render.filepath = str(tmp_path / "f12.png")
    bpy.ops.render.render(write_still=True)
    return (tmp_path / "f12.png").exists()


def commands_succeed(blend, tmp_path, capsys):
    for argv in (["render", blend, "-o", str(tmp_path / "out.png")], ["verify", blend]):
        status = main(argv)
        err = capsys.readouterr().err
        assert status in (0, 3) and "internal error" not in err, (argv, err)


def test_a_sun_of_180_degrees(tmp_path, capsys):
    scene = new_scene(24, 16)
    sun = bpy.data.objects["Sun"].data
    sun.angle = math.radians(180.0)  # stored as float32 pi, above float64 pi
    assert sun.angle > math.pi
    result = raytrace_addon.trace_scene(scene, samples=2)
    assert np.isfinite(result.rgba).all()
    blend = saved(scene, tmp_path)
    commands_succeed(blend, tmp_path, capsys)
    bpy.ops.wm.open_mainfile(filepath=blend)
    assert f12(bpy.context.scene, tmp_path)


@pytest.mark.parametrize("kind", ["SUN", "AREA", "SPOT"])
def test_a_light_scaled_to_zero_is_left_out_with_a_note(tmp_path, capsys, kind):
    scene = new_scene(24, 16)
    light = add_light(scene, kind, "Flat", location=(0.0, -3.0, 3.0), rotation=(0.6, 0.0, 0.0), energy=50.0)
    light.scale = (0.0, 0.0, 0.0)
    result = raytrace_addon.trace_scene(scene)
    assert any(note.startswith("light 'Flat': its object is scaled to 0") for note in result.reading.notes)
    assert np.isfinite(result.rgba).all() and result.rgba[..., :3].max() > 0  # the Sun still lights it
    blend = saved(scene, tmp_path)
    commands_succeed(blend, tmp_path, capsys)
    bpy.ops.wm.open_mainfile(filepath=blend)
    assert f12(bpy.context.scene, tmp_path)


def test_verify_of_a_geometry_nodes_instancer(tmp_path, capsys):
    scene = new_scene(32, 24)
    for name in ("Big", "Small"):
        bpy.data.objects.remove(bpy.data.objects[name])
    add_geometry_nodes_instances(scene, 3, (0.8, 0.0, 0.0), (-0.8, 0.0, 0.0))
    report = raytrace_addon.verify_scene(scene, image_name=None)
    assert report.primary_rays == 32 * 24
    assert main(["verify", saved(scene, tmp_path)]) in (0, 3), capsys.readouterr().err
    assert "internal error" not in capsys.readouterr().err


@pytest.mark.parametrize("limit", ["inf", "-1G", "nan"])
def test_a_memory_limit_that_is_no_size(tmp_path, capsys, monkeypatch, limit):
    scene = new_scene(24, 16)
    blend = saved(scene, tmp_path)
    monkeypatch.setenv("RAYTRACE_MEMORY_LIMIT", limit)
    with pytest.raises(SettingError, match="is not a positive number of bytes"):
        raytrace_addon.trace_scene(scene)
    assert main(["render", blend, "-o", str(tmp_path / "out.png")]) == 1
    err = capsys.readouterr().err
    assert "is not a positive number of bytes" in err and len(err.strip().splitlines()) == 1, err
    bpy.ops.wm.open_mainfile(filepath=blend)
    with pytest.raises(RuntimeError, match="is not a positive number of bytes"):
        f12(bpy.context.scene, tmp_path)


def test_a_small_render_fits_in_500m(tmp_path, capsys, monkeypatch):
    scene = new_scene(160, 90)
    blend = saved(scene, tmp_path)
    monkeypatch.setenv("RAYTRACE_MEMORY_LIMIT", "500M")
    assert raytrace_addon.trace_scene(scene).rgba.shape == (90, 160, 4)
    assert raytrace_addon.explain_pixel(scene, 80, 45)["pixel_colour"] is not None
    assert main(["render", blend, "-o", str(tmp_path / "out.png")]) == 0, capsys.readouterr().err


def test_a_huge_tile_size_is_a_value_error():
    scene = new_scene(24, 16)
    with pytest.raises(ValueError, match="tile_size must be at most 65536"):
        raytrace_addon.trace_scene(scene, tile_size=10**12)


# Case 19: the API's arguments, each refused or read in the words a user expects.

def test_one_output_name_is_one_pass_and_none_is_refused():
    scene = new_scene(24, 16)
    result = raytrace_addon.trace_scene(scene, outputs="distance")
    assert result.distance.shape == (16, 24) and result.normal is None
    with pytest.raises(TypeError, match=r"outputs must be pass names such as \('distance', 'normal'\) or \(\), not NoneType"):
        raytrace_addon.trace_scene(scene, outputs=None)


def test_a_removed_scene_and_a_context_without_one():
    new_scene(24, 16)
    other = bpy.data.scenes.new("Other")
    bpy.data.scenes.remove(other)
    with pytest.raises(SettingError, match="scene was removed from bpy.data"):
        raytrace_addon.trace_scene(other)
    with bpy.context.temp_override(scene=None) if hasattr(bpy.context, "temp_override") else pytest.skip("3.2+"):
        if bpy.context.scene is not None:
            pytest.skip("this Blender keeps a scene in an overridden context")
        with pytest.raises(TypeError, match="no scene given and the context has none"):
            raytrace_addon.trace_scene()


# Case 18: a ray of NaN is not "an end point equal to its origin".

def test_explain_a_ray_of_nan(capsys):
    status = main(["explain", "--ray", "0", "0", "nan", "0", "1", "0"])
    err = capsys.readouterr().err
    assert status == 1 and "a ray needs a finite origin and end point (no nan or inf)" in err, err
