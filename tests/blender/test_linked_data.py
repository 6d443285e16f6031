"""Datablocks linked from a library are read-only: our operators never write into them (a linked image
or Text of our own name, a linked scene), and say so in one line instead of a traceback."""

import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_uv_sphere  # noqa: E402

from raytrace_addon.blender.construction import COLLECTION_NAME, TEXT_NAME  # noqa: E402
from raytrace_addon.blender.exercise import own_text  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def small_scene(scene, name="Library scene"):
    scene.name = name
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 8, 6, 100
    add_camera(scene, location=(0.0, 0.0, 5.0))
    add_uv_sphere(scene)
    return scene


def library_with(empty_scene, tmp_path, make):
    """A .blend made by make() in a scene with a camera and a sphere, saved as a library; then a new
    empty file is opened (as empty_scene does) and the library's path is returned."""
    make(small_scene(empty_scene))
    path = str(tmp_path / "library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path, copy=True)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    return path


def linked(path, kind, name):
    with bpy.data.libraries.load(path, link=True) as (_, into):
        setattr(into, kind, [name])
    block = getattr(into, kind)[0]
    assert block.library is not None
    return block


def test_an_image_linked_from_a_library_is_not_written(empty_scene, tmp_path):
    def make(scene):
        bpy.ops.raytrace.verify(image_name="Shared")  # an image the Ray Tracer made, in the library
        bpy.data.images["Shared"].use_fake_user = True

    path = library_with(empty_scene, tmp_path, make)
    image = linked(path, "images", "Shared")
    small_scene(bpy.context.scene, "Here")
    bpy.context.scene.objects["Sphere"].location.x = 0.5  # another picture than the library's
    before = list(image.pixels[:])
    for write in (lambda: bpy.ops.raytrace.render_image(image_name="Shared"),
                  lambda: bpy.ops.raytrace.verify(image_name="Shared")):
        with pytest.raises(RuntimeError, match="linked from library 'library.blend'.*choose another image name"):
            write()
    assert list(image.pixels[:]) == before
    assert [(i.name, i.library is not None) for i in bpy.data.images] == [("Shared", True)]


def test_an_explanation_text_linked_from_a_library_is_not_rewritten(empty_scene, tmp_path):
    def make(scene):
        bpy.ops.raytrace.explain_pixel(i=3, j=3)
        bpy.data.texts[TEXT_NAME].use_fake_user = True

    path = library_with(empty_scene, tmp_path, make)
    text = linked(path, "texts", TEXT_NAME)
    before = text.as_string()
    small_scene(bpy.context.scene, "Here")
    assert bpy.ops.raytrace.explain_pixel(i=1, j=1) == {"FINISHED"}
    assert text.as_string() == before
    ours = [t for t in bpy.data.texts if t.library is None]
    assert len(ours) == 1 and "(1, 1)" in ours[0].as_string() and "(1, 1)" not in before


def test_an_exercise_text_linked_from_a_library_is_not_rewritten(empty_scene, tmp_path):
    path = library_with(empty_scene, tmp_path, lambda scene: setattr(own_text("Exercise x", "the library's\n"),
                                                                     "use_fake_user", True))
    text = linked(path, "texts", "Exercise x")
    ours = own_text("Exercise x", "this file's\n")
    assert ours.library is None and ours.as_string().startswith("this file's")
    assert text.as_string().startswith("the library's")
    assert own_text("Exercise x", "again\n") == ours


def test_draw_construction_on_a_linked_scene_is_refused_in_one_line(empty_scene, tmp_path):
    path = library_with(empty_scene, tmp_path, lambda scene: bpy.ops.raytrace.draw_construction(i=1, j=1))
    scene = linked(path, "scenes", "Library scene")
    collections = set(bpy.data.collections)
    objects = set(bpy.data.objects)
    with bpy.context.temp_override(scene=scene):
        assert not bpy.ops.raytrace.clear_construction.poll()  # the library's construction stays
        with pytest.raises(RuntimeError, match="scene 'Library scene' is linked from library 'library.blend'") as error:
            bpy.ops.raytrace.draw_construction(i=2, j=2)
        assert "Traceback" not in str(error.value)
        # What reads the scene only still works on it.
        assert bpy.ops.raytrace.explain_pixel(i=2, j=2) == {"FINISHED"}
    assert set(bpy.data.collections) == collections and set(bpy.data.objects) == objects
    assert [c.library is not None for c in bpy.data.collections if c.name == COLLECTION_NAME] == [True]
