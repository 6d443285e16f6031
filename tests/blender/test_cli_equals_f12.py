"""The command line equals F12 (issue 21, cases 5 and 6, and the guard): for each saved scene,
`python -m raytrace_addon render FILE -o cli.png` (main(argv), in this process) and Blender's own
`bpy.ops.render.render(write_still=True)` with our engine, after opening the file as `blender -b
FILE -f 1` opens it, write the same picture: every 8-bit value equal. Within one Blender (the bpy
module, or a real blender -b), so the same numpy on both sides.

The scenes: view layers (the first disabled; Render Single Layer), objects and collections hidden
in the viewport, per-face and emptied materials, instances (a collection instance, linked
duplicates, a vertex instancer not shown in renders), data linked from a library file, an animated
frame, a view transform other than Standard with exposure, a modifier shown in renders only.

The one exception is the README's: dither (Output > Post Processing) adds Blender's own noise to
F12's 8-bit files and the command line adds none. The scenes here have dither 0; the last test
bounds the difference at dither 1. Blender adds n = r * 0.0033 * intensity to each display value
in [0, 1] before rounding to 8 bits, r in [-0.5, 1.5] (3.4: two uniform hashes, a triangle) or
narrower (5.0): |n| * 255 <= 1.5 * 0.0033 * 255 = 1.26 levels, so a value moves by at most 2.
"""

import math
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_light  # noqa: E402
from integration_scenes import add_sphere, new_scene  # noqa: E402

from raytrace_addon.__main__ import main  # noqa: E402
from raytrace_addon.blender.engine import ENGINE_ID  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def move_to(collection_name, scene, *names):
    collection = bpy.data.collections.get(collection_name) or bpy.data.collections.new(collection_name)
    if collection.name not in scene.collection.children:
        scene.collection.children.link(collection)
    for name in names:
        obj = bpy.data.objects[name]
        for owner in list(obj.users_collection):
            owner.objects.unlink(obj)
        collection.objects.link(obj)
    return collection


def material(name, colour):
    block = bpy.data.materials.new(name)
    block.diffuse_color = (*colour, 1.0)
    if block.node_tree is None:  # Blender before 5.0 makes the node tree on request
        block.use_nodes = True
    node = next((n for n in block.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if node is not None:
        node.inputs["Base Color"].default_value = (*colour, 1.0)
    return block


def view_layers(scene, tmp_path):
    move_to("A", scene, "Big")
    move_to("B", scene, "Small")
    first = scene.view_layers[0]
    second = scene.view_layers.new("Second")
    first.layer_collection.children["B"].exclude = True
    second.layer_collection.children["A"].exclude = True
    first.use = False  # F12 renders Second; the command line traced the first layer


def single_layer(scene, tmp_path):
    view_layers(scene, tmp_path)
    scene.view_layers[0].use = True
    scene.view_layers.new("Third").use = True
    scene.render.use_single_layer = True
    bpy.context.window.view_layer = scene.view_layers["Second"]  # saved as the window's layer


def hidden(scene, tmp_path):
    bpy.data.objects["Big"].hide_set(True)  # the eye icon
    bpy.data.objects["Small"].hide_viewport = True
    add_sphere(scene, "InHidden", (-1.8, 0.0, 0.4), 0.5)
    move_to("Hidden", scene, "InHidden").hide_viewport = True
    add_sphere(scene, "InLayerHidden", (-0.6, -2.0, -0.6), 0.4)
    move_to("LayerHidden", scene, "InLayerHidden")
    bpy.context.view_layer.layer_collection.children["LayerHidden"].hide_viewport = True
    add_sphere(scene, "NotRendered", (0.8, -2.0, 1.0), 0.4).hide_render = True


def materials(scene, tmp_path):
    big = bpy.data.objects["Big"]
    big.data.materials.append(material("Red", (0.8, 0.1, 0.1)))
    big.data.materials.append(material("Blue", (0.1, 0.2, 0.9)))
    for face in big.data.polygons:
        face.material_index = int(face.center.z > 0.2)
    emptied = material("Emptied", (0.2, 0.9, 0.2))
    emptied.node_tree.nodes.clear()
    bpy.data.objects["Small"].data.materials.append(emptied)


def instances(scene, tmp_path):
    proto = move_to("Proto", scene, "Small")
    bpy.context.view_layer.layer_collection.children["Proto"].exclude = True
    for k, x in enumerate((-1.8, 1.8)):
        empty = bpy.data.objects.new(f"Instance{k}", None)
        empty.instance_type = "COLLECTION"
        empty.instance_collection = proto
        empty.location = (x - 1.6, 0.0, 0.0)
        scene.collection.objects.link(empty)
    twin = bpy.data.objects["Big"].copy()  # a linked duplicate (Alt+D): the same mesh
    twin.location = (0.0, 3.0, 1.5)
    scene.collection.objects.link(twin)


def linked(scene, tmp_path):
    library = tmp_path / "library.blend"
    move_to("Shared", scene, "Small")
    bpy.data.libraries.write(str(library), {bpy.data.collections["Shared"]}, fake_user=True)
    bpy.data.objects.remove(bpy.data.objects["Small"])
    bpy.data.collections.remove(bpy.data.collections["Shared"])
    with bpy.data.libraries.load(str(library), link=True) as (source, target):
        target.collections = ["Shared"]
    empty = bpy.data.objects.new("SharedInstance", None)
    empty.instance_type = "COLLECTION"
    empty.instance_collection = target.collections[0]
    scene.collection.objects.link(empty)
    empty.location = (-1.0, 0.0, 0.5)


def animation(scene, tmp_path):
    big = bpy.data.objects["Big"]
    big.location = (-1.0, 0.0, 0.0)
    big.keyframe_insert("location", frame=1)
    big.location = (1.0, 0.0, 0.5)
    big.keyframe_insert("location", frame=11)
    sun = bpy.data.objects["Sun"]
    sun.data.energy = 1.0
    sun.data.keyframe_insert("energy", frame=1)
    sun.data.energy = 4.0
    sun.data.keyframe_insert("energy", frame=11)
    scene.frame_set(7)


def view_transform(scene, tmp_path):
    names = {item.identifier for item in scene.view_settings.bl_rna.properties["view_transform"].enum_items}
    scene.view_settings.view_transform = "AgX" if "AgX" in names else "Filmic"
    scene.view_settings.exposure = 0.5
    scene.view_settings.gamma = 1.2
    scene.render.film_transparent = True


def render_only_modifier(scene, tmp_path):
    array = bpy.data.objects["Small"].modifiers.new("Array", "ARRAY")
    array.relative_offset_displace = (0.0, 0.0, 2.2)
    array.show_viewport = False  # rendered, not drawn: the viewport depsgraph has one sphere


def instancer_not_rendered(scene, tmp_path):
    """A triangle that puts copies of Small on its corners (Instancing > Vertices), itself unticked for
    renders (Instancing > Show Instancer > Render): F12 draws the copies, not the triangle."""
    mesh = bpy.data.meshes.new("Corners")
    mesh.from_pydata([(-1.5, -1.0, 0.0), (1.5, -1.0, 0.0), (0.0, 1.5, 1.0)], [], [(0, 1, 2)])
    holder = bpy.data.objects.new("Holder", mesh)
    scene.collection.objects.link(holder)
    holder.instance_type = "VERTS"
    holder.show_instancer_for_render = False
    bpy.data.objects["Small"].parent = holder


SCENES = [view_layers, single_layer, hidden, materials, instances, linked, animation, view_transform,
          render_only_modifier, instancer_not_rendered]


def build(tmp_path, make, dither=0.0):
    scene = new_scene(48, 32)
    add_light(scene, "POINT", "Lamp", location=(2.0, -3.0, 3.0), energy=300.0)
    scene.world = bpy.data.worlds.new("World")
    scene.world.color = (0.05, 0.1, 0.2)
    scene.render.engine = ENGINE_ID
    scene.render.dither_intensity = dither
    scene.render.image_settings.file_format = "PNG"
    make(scene, tmp_path)
    path = tmp_path / f"{make.__name__}.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def f12(blend, out):
    """The file opened as blender -b opens it (its window's view layer), F12, written as F12 writes."""
    bpy.ops.wm.open_mainfile(filepath=str(blend), load_ui=True)
    scene = bpy.context.scene
    scene.render.filepath = str(out)
    scene.render.use_file_extension = False
    bpy.ops.render.render(write_still=True)
    return out


def pixels(path):
    image = bpy.data.images.load(str(path))
    try:
        values = np.array(image.pixels[:], dtype=np.float64).reshape(image.size[1], image.size[0], 4)
    finally:
        bpy.data.images.remove(image)
    return np.round(values * 255.0).astype(int)


def cli_and_f12(tmp_path, make, capsys, dither=0.0):
    blend = build(tmp_path, make, dither)
    cli = tmp_path / "cli.png"
    status = main(["render", str(blend), "-o", str(cli)])
    assert status == 0, capsys.readouterr().err
    return pixels(cli), pixels(f12(blend, tmp_path / "f12.png"))


@pytest.mark.parametrize("make", SCENES, ids=[make.__name__ for make in SCENES])
def test_the_command_line_writes_what_f12_writes(tmp_path, capsys, make):
    cli, rendered = cli_and_f12(tmp_path, make, capsys)
    assert cli.shape == rendered.shape
    differ = np.argwhere((cli != rendered).any(axis=-1))
    assert not len(differ), f"{len(differ)} pixels differ, first at (row, column) {differ[0].tolist()}: " \
                            f"{cli[tuple(differ[0])].tolist()} against F12's {rendered[tuple(differ[0])].tolist()}"
    assert (rendered[..., :3] > 0).any()  # a picture, not an empty frame


def test_with_dither_f12_differs_by_its_noise_only(tmp_path, capsys):
    cli, rendered = cli_and_f12(tmp_path, hidden, capsys, dither=1.0)
    assert np.abs(cli - rendered).max() <= 2  # the noise's bound, in the module's docstring
    assert math.isfinite(cli.sum())
    assert os.path.exists(tmp_path / "f12.png")
