"""Every reason in sight: an object the tracer leaves out is named first in Render Notes, its
report is the one the status bar keeps (the last), and a Verify that traced nothing says so
and does not pass.

The left-out object is Suzanne (bmesh's monkey): not a sphere, not flat and not convex, so no
reader of ours models it; the wording of the reason is the reader's, not these tests'.
"""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
import bmesh  # noqa: E402

from conftest import add_camera, add_light, add_uv_sphere, link, run_steps  # noqa: E402
from raytrace_addon.__main__ import main  # noqa: E402
from raytrace_addon.blender import notes  # noqa: E402
from raytrace_addon.blender.scene import read_scene  # noqa: E402
from raytrace_addon.blender.verify import verify_scene  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def add_monkey(scene, name="Monkey", location=(0.0, 0.0, 0.0)):
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_monkey(bm)
    bm.to_mesh(mesh)
    bm.free()
    obj = link(scene, bpy.data.objects.new(name, mesh))
    obj.location = location
    return obj


def monkey_and_ball(scene, ball=True):
    """A monkey beside a ball, a soft point light (1 sample: the reader adds its hard-shadow note)."""
    scene.render.engine = "RAYTRACE_EUVW"
    scene.render.resolution_x, scene.render.resolution_y = 16, 12
    add_camera(scene, location=(0.0, -8.0, 0.0), rotation=(np.pi / 2, 0.0, 0.0), lens=35.0)
    if ball:
        add_uv_sphere(scene, "Ball", location=(1.5, 0.0, 0.0))
    add_monkey(scene, location=(-1.5, 0.0, 0.0))
    add_light(scene, "POINT", "Lamp", location=(3.0, -5.0, 3.0), shadow_soft_size=0.5)
    scene.raytrace.samples = 1
    return scene


def skipped_reason(scene):
    (skipped,) = read_scene(scene).skipped
    assert skipped[0] == "Monkey"
    return skipped[1]


def test_render_to_image_lists_the_skipped_object_first_in_its_notes(empty_scene):
    scene = monkey_and_ball(empty_scene)
    reason = skipped_reason(scene)
    notes.forget(scene)
    assert bpy.ops.raytrace.render_image(view_mode="SHADED") == {"FINISHED"}
    shown = notes.recall(scene)
    # First the monkey in the reader's words, then the light's note (there is one: a soft light at 1 sample).
    assert shown[0] == f"'Monkey' not rendered: {reason}" and len(shown) >= 2, shown
    assert any("Lamp" in line for line in shown[1:]), shown


def test_f12_lists_the_skipped_object_first_in_its_notes(empty_scene, tmp_path):
    scene = monkey_and_ball(empty_scene)
    reason = skipped_reason(scene)
    notes.forget(scene)
    scene.render.filepath = str(tmp_path / "still.png")
    bpy.ops.render.render(write_still=True)
    shown = notes.recall(scene)
    assert shown[0] == f"'Monkey' not rendered: {reason}" and any("Lamp" in line for line in shown[1:]), shown


def test_the_skipped_objects_are_reported_last_so_the_status_bar_keeps_them(empty_scene):
    """Blender's status bar shows a window's last report: the skipped objects' warning comes after every note."""
    from raytrace_addon.blender.api import scene_settings

    scene = monkey_and_ball(empty_scene)
    reading = read_scene(scene)
    reports = []
    lines = notes.report_render(lambda level, text: reports.append((level, text)), scene, reading,
                                scene_settings(scene, film=True))
    assert len(lines) >= 1 and [level for level, _ in reports] == [{"INFO"}] * len(lines) + [{"WARNING"}]
    assert "Monkey" in reports[-1][1] and reading.skipped[0][1] in reports[-1][1], reports


def test_a_scene_with_nothing_modelled_shows_no_skip_line(empty_scene):
    scene = monkey_and_ball(empty_scene)
    bpy.data.objects.remove(bpy.data.objects["Monkey"])
    notes.forget(scene)
    assert bpy.ops.raytrace.render_image(view_mode="SHADED") == {"FINISHED"}
    assert not any("not rendered" in line for line in notes.recall(scene))


def test_a_verify_that_traced_nothing_says_so_and_does_not_pass(empty_scene):
    scene = monkey_and_ball(empty_scene, ball=False)
    report = verify_scene(scene, image_name=None)
    # Every checked ray that Blender hits is the monkey's, "not modelled": no mismatch, yet nothing was checked.
    assert report.genuine == 0 and report.primary_counts["not_modelled"] > 0
    assert not report.ok and report.traced_nothing and report.to_dict()["ok"] is False
    assert "NOTHING TRACED" in report.summary()[0] and "OK" not in report.summary()[0]
    assert any("Monkey" in line for line in report.summary())


def test_a_verify_of_a_modelled_scene_still_passes(empty_scene):
    report = verify_scene(monkey_and_ball(empty_scene), image_name=None)
    assert report.ok and not report.traced_nothing and report.summary()[0].endswith(": OK")


def test_the_command_line_verify_of_nothing_traced_exits_non_zero(empty_scene, tmp_path, capsys):
    scene = monkey_and_ball(empty_scene, ball=False)
    blend = str(tmp_path / "monkey.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend, copy=True)
    assert main(["verify", blend]) == 3
    assert "NOTHING TRACED" in capsys.readouterr().out



def test_the_stepped_trace_is_the_trace(empty_scene):
    """Verify's modal run traces in steps (api.trace_scene_steps): the same arrays as trace_scene;
    in this process (processes=False) one step per tile."""
    from raytrace_addon.blender.api import trace_scene, trace_scene_steps

    scene = monkey_and_ball(empty_scene)
    seen, stepped = run_steps(trace_scene_steps(scene, processes=False, tile_size=4))
    whole = trace_scene(scene)
    assert seen == [("our trace", k, 12) for k in range(13)]  # 16 x 12 in tiles of 4: 4 x 3
    np.testing.assert_array_equal(stepped.rgba, whole.rgba)
    np.testing.assert_array_equal(stepped.distance, whole.distance)
    np.testing.assert_array_equal(stepped.object_index, whole.object_index)
