"""Scene features that changed the picture without a word (issue 21, cases 8 and 9), on real scenes:
an emptied node tree renders black, as Cycles renders it; a shadow catcher is skipped with its
reason; negative light energy, motion blur and a missing linked library each get a note."""

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_light, add_uv_sphere  # noqa: E402

import raytrace_addon  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def lit_sphere(scene):
    scene.render.resolution_x, scene.render.resolution_y = 16, 16
    add_camera(scene, (0.0, -6.0, 0.0), (math.pi / 2, 0.0, 0.0))
    add_light(scene, "SUN", "Sun", rotation=(math.radians(60.0), 0.0, 0.0), energy=3.0)
    return add_uv_sphere(scene, "Ball", radius=1.5)


def test_an_emptied_node_tree_renders_black(empty_scene):
    ball = lit_sphere(empty_scene)
    material = bpy.data.materials.new("Emptied")
    if material.node_tree is None:  # Blender before 5.0 makes the tree on request
        material.use_nodes = True
    material.node_tree.nodes.clear()
    material.diffuse_color = (1.0, 1.0, 1.0, 1.0)  # the viewport colour, which was rendered
    ball.data.materials.append(material)
    result = raytrace_addon.trace_scene(empty_scene, outputs=("object_index",))
    on_ball = result.object_index >= 0
    assert on_ball.sum() > 50
    assert np.all(result.rgba[on_ball][:, :3] == 0.0)
    assert "material 'Emptied': its Material Output has no surface linked: black, as Cycles renders it" \
        in result.reading.notes


def test_a_volume_without_a_surface_is_said_not_called_black_as_cycles(empty_scene):
    """Cycles renders fog where a Material Output has a Volume and no Surface: the tracer has no
    volumes, so its note says that, not that Cycles renders it black."""
    ball = lit_sphere(empty_scene)
    material = bpy.data.materials.new("Fog")
    if material.node_tree is None:
        material.use_nodes = True
    tree = material.node_tree
    tree.nodes.clear()
    output = tree.nodes.new("ShaderNodeOutputMaterial")
    fog = tree.nodes.new("ShaderNodeVolumePrincipled")
    tree.links.new(fog.outputs[0], output.inputs["Volume"])
    ball.data.materials.append(material)
    notes = raytrace_addon.trace_scene(empty_scene).reading.notes
    assert ("material 'Fog': its Material Output has a Volume but no Surface linked: Cycles renders a "
            "volume (fog, smoke) there, the tracer has no volumes and traces it black") in notes
    assert not any("as Cycles renders it" in note for note in notes)


def test_a_shadow_catcher_is_skipped_with_its_reason(empty_scene):
    lit_sphere(empty_scene)
    catcher = add_uv_sphere(empty_scene, "Catcher", location=(0.0, 2.0, -2.0), radius=1.0)
    catcher.is_shadow_catcher = True
    result = raytrace_addon.trace_scene(empty_scene)
    assert ("Catcher", "a shadow catcher: the tracer has no shadow catchers (nor the shadows it catches)") \
        in result.reading.skipped


def test_negative_energy_and_motion_blur_are_noted(empty_scene):
    lit_sphere(empty_scene)
    add_light(empty_scene, "POINT", "Dark", location=(2.0, -2.0, 2.0), energy=-500.0)
    empty_scene.render.use_motion_blur = True
    notes = raytrace_addon.trace_scene(empty_scene).reading.notes
    assert "light 'Dark': its power is negative (energy -500): the light is left out" in notes
    assert "motion blur is on: the tracer renders the frame's own instant, without it" in notes


def test_depth_of_field_and_a_render_region_are_noted(empty_scene):
    lit_sphere(empty_scene)
    empty_scene.camera.data.dof.use_dof = True
    empty_scene.camera.data.dof.aperture_fstop = 1.4
    empty_scene.render.use_border, empty_scene.render.use_crop_to_border = True, False
    notes = raytrace_addon.trace_scene(empty_scene).reading.notes
    assert ("the camera's depth of field is on (F-stop 1.4): the tracer's camera is a pinhole, everything "
            "in focus") in notes
    assert "a render region is set: the tracer renders the whole frame" in notes


def test_ray_visibility_and_light_linking_are_noted(empty_scene):
    ball = lit_sphere(empty_scene)
    ball.visible_glossy = False
    notes = raytrace_addon.trace_scene(empty_scene).reading.notes
    assert ("object 'Ball' is invisible to glossy rays in Cycles: the tracer shows it in mirrors and "
            "through glass") in notes
    light = empty_scene.objects["Sun"]
    if not hasattr(light, "light_linking"):
        pytest.skip("light linking is Blender 4.0's")
    light.light_linking.receiver_collection = bpy.data.collections.new("Lit")
    light.light_linking.blocker_collection = bpy.data.collections.new("Blockers")
    notes = raytrace_addon.trace_scene(empty_scene).reading.notes
    assert "object 'Sun' links its light to collection 'Lit': the tracer lights every object" in notes
    assert ("object 'Sun' links its shadows to collection 'Blockers': the tracer lets every object cast them"
            in notes)


def test_a_missing_library_is_noted(empty_scene, tmp_path):
    library = tmp_path / "library.blend"
    lit_sphere(empty_scene)
    shared = add_uv_sphere(empty_scene, "Shared", location=(2.0, 0.0, 0.0), radius=0.5)
    bpy.data.libraries.write(str(library), {shared}, fake_user=True)
    bpy.data.objects.remove(shared)
    with bpy.data.libraries.load(str(library), link=True) as (_, target):
        target.objects = ["Shared"]
    empty_scene.collection.objects.link(target.objects[0])
    blend = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    library.unlink()
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    notes = raytrace_addon.trace_scene(bpy.context.scene).reading.notes
    assert any(note.startswith("library '") and note.endswith("is missing: what the scene links from it is left out")
               for note in notes), notes


def test_a_nan_colour_is_traced_black_with_a_note(empty_scene):
    ball = lit_sphere(empty_scene)
    material = bpy.data.materials.new("NotANumber")
    material.diffuse_color = (float("nan"), 0.5, 0.5, 1.0)
    if material.node_tree is None:
        material.use_nodes = True
    material.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (float("nan"), 0.5, 0.5, 1.0)
    ball.data.materials.append(material)
    result = raytrace_addon.trace_scene(empty_scene)
    assert np.isfinite(result.rgba).all()
    assert any(note.startswith("material 'NotANumber': its values are not all finite") for note in result.reading.notes)
