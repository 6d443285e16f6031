"""What the user put into the construction collection is theirs: redrawing or clearing the construction
removes only what it made; their objects and collections stay in the file, in the scene."""

import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_uv_sphere  # noqa: E402

from raytrace_addon.blender.construction import COLLECTION_NAME  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def users_things_moved_into_the_construction(scene):
    add_camera(scene, location=(0.0, 0.0, 5.0))
    add_uv_sphere(scene)
    assert bpy.ops.raytrace.draw_construction(i=1, j=1) == {"FINISHED"}
    construction = bpy.data.collections[COLLECTION_NAME]
    sphere = scene.objects["Sphere"]
    construction.objects.link(sphere)  # dragged there in the Outliner
    scene.collection.objects.unlink(sphere)
    note = bpy.data.objects.new("Note", None)  # an Empty also kept in a collection of its own
    mine = bpy.data.collections.new("Mine")
    mine.objects.link(note)
    construction.children.link(mine)


@pytest.mark.parametrize("operator", ["draw_construction", "clear_construction"])
def test_the_users_objects_and_collections_are_kept(empty_scene, operator):
    users_things_moved_into_the_construction(empty_scene)
    kwargs = {"i": 2, "j": 2} if operator == "draw_construction" else {}
    assert getattr(bpy.ops.raytrace, operator)(**kwargs) == {"FINISHED"}
    assert "Sphere" in bpy.data.objects and "Mine" in bpy.data.collections and "Note" in bpy.data.objects
    assert bpy.data.objects["Sphere"].data is not None and "Sphere" in bpy.data.meshes
    assert "Sphere" in empty_scene.objects and "Note" in empty_scene.objects
    assert bpy.data.collections["Mine"].users > 0


def test_a_material_the_user_gave_a_construction_line_is_kept(empty_scene):
    add_camera(empty_scene, location=(0.0, 0.0, 5.0))
    add_uv_sphere(empty_scene)
    assert bpy.ops.raytrace.draw_construction(i=1, j=1) == {"FINISHED"}
    line = next(obj for obj in bpy.data.collections[COLLECTION_NAME].objects if obj.type == "CURVE")
    line.data.materials[0] = bpy.data.materials.new("Chalk")  # recoloured by the teacher
    made = {m.name for m in bpy.data.materials} - {"Chalk"}
    assert bpy.ops.raytrace.clear_construction() == {"FINISHED"}
    assert [m.name for m in bpy.data.materials] == ["Chalk"] and made
