"""Image names: one longer than Blender keeps (63 bytes in 3.4, 255 in 5.0) is refused in one line: Blender
would cut it, so each run would look the name up in vain and make one more image ('...001', '.002').
Blender's Render Result is refused as what it is."""

import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_uv_sphere  # noqa: E402

import raytrace_addon  # noqa: E402
from raytrace_addon.blender.engine import ENGINE_ID  # noqa: E402
from raytrace_addon.core.errors import UserError  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")

# Blender's longest ID name in bytes (UTF-8): the RNA length counts the closing NUL.
LONGEST = bpy.types.ID.bl_rna.properties["name"].length_max - 1


@pytest.mark.parametrize("name", ["L" * (LONGEST + 1), "é" * (LONGEST // 2 + 1)],
                         ids=["ascii", "two-byte characters"])
def test_a_name_blender_would_cut_is_refused(empty_scene, name):
    add_camera(empty_scene, location=(0.0, 0.0, 5.0))
    add_uv_sphere(empty_scene)
    for run in (lambda: bpy.ops.raytrace.render_image(image_name=name),
                lambda: bpy.ops.raytrace.render_image(image_name=name, view_mode="ERROR"),
                lambda: bpy.ops.raytrace.verify(image_name=name)):
        with pytest.raises(RuntimeError, match=f"longer than the {LONGEST} bytes Blender keeps"):
            run()
    with pytest.raises(UserError, match="choose a shorter image name"):
        raytrace_addon.verify_scene(empty_scene, image_name=name)
    assert len(bpy.data.images) == 0


def test_the_longest_name_blender_keeps_is_reused(empty_scene):
    add_camera(empty_scene, location=(0.0, 0.0, 5.0))
    add_uv_sphere(empty_scene)
    name = "é" * (LONGEST // 2)
    for _ in range(2):
        assert bpy.ops.raytrace.render_image(image_name=name) == {"FINISHED"}
        assert bpy.ops.raytrace.verify(image_name=name) == {"FINISHED"}
    assert [image.name for image in bpy.data.images] == [name]


def test_blenders_render_result_is_refused_for_what_it_is(empty_scene):
    add_camera(empty_scene, location=(0.0, 0.0, 5.0))
    add_uv_sphere(empty_scene)
    empty_scene.render.engine = ENGINE_ID
    bpy.ops.render.render()
    assert bpy.data.images["Render Result"].source == "VIEWER"
    with pytest.raises(RuntimeError, match=r"'Render Result' is not one the Ray Tracer made "
                                           r"\(Blender's render result or viewer\)"):
        bpy.ops.raytrace.render_image(image_name="Render Result")
