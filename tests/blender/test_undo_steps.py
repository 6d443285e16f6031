"""Each operator that makes something is one undo step of its own, as Blender's own are: Ctrl-Z after
Draw Construction takes the construction away, not also the image rendered and the Text explained before
it (which, made without an undo step, were not in the step Ctrl-Z went back to)."""

import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_uv_sphere  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def as_from_the_ui(operator, **properties):
    """Run an operator as a button does: with its undo push (bpy.ops makes none unless asked)."""
    return operator("EXEC_DEFAULT", True, **properties)


def test_undo_after_draw_construction_keeps_the_image_and_the_text(empty_scene):
    add_camera(empty_scene, location=(0.0, 0.0, 5.0))
    add_uv_sphere(empty_scene)
    bpy.ops.ed.undo_push(message="scene built")
    assert as_from_the_ui(bpy.ops.raytrace.render_image, image_name="Picture") == {"FINISHED"}
    assert as_from_the_ui(bpy.ops.raytrace.verify, image_name="Classes") == {"FINISHED"}
    assert as_from_the_ui(bpy.ops.raytrace.explain_pixel, i=3, j=3) == {"FINISHED"}
    assert as_from_the_ui(bpy.ops.raytrace.draw_construction, i=3, j=3) == {"FINISHED"}
    picture = list(bpy.data.images["Picture"].pixels[:])
    assert any(picture[3::4])  # the sphere is in it
    bpy.ops.ed.undo()
    assert sorted(image.name for image in bpy.data.images) == ["Classes", "Picture"]
    assert list(bpy.data.images["Picture"].pixels[:]) == picture
    assert [text.name for text in bpy.data.texts] == ["Raytrace Explain"]
    assert not bpy.data.collections
    bpy.ops.ed.undo()  # and the explanation goes with its own step
    assert not bpy.data.texts and sorted(image.name for image in bpy.data.images) == ["Classes", "Picture"]
