"""The render engine RAYTRACE_EUVW: F12 into the Render Result, passes for the
compositor, animation frames, and headless blender -b runs."""

import os
import subprocess

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import raytrace_addon  # noqa: E402
from raytrace_addon.blender.api import settings_from_scene  # noqa: E402
from integration_scenes import new_scene  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
NX, NY = 24, 16

pytestmark = pytest.mark.usefixtures("registered")


def engine_scene(**kw):
    scene = new_scene(NX, NY, **kw)
    scene.render.engine = "RAYTRACE_EUVW"
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"  # float32: the Render Result's own values, unrounded
    return scene


def read_pixels(path):
    image = bpy.data.images.load(path)
    nx, ny = image.size
    pixels = np.empty(nx * ny * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    bpy.data.images.remove(image)
    return pixels.reshape(ny, nx, 4)


def route_to_output(scene, socket):
    """Compositor: Render Layers' `socket` straight to the output.

    Blender 5.0 takes a node group in Scene.compositing_node_group; 5.3 keeps that
    only until 6.0 and takes the group as a compositor effect (Scene.compositor_effects);
    before 5.0 the scene has its own node tree.
    """
    properties = scene.bl_rna.properties  # hasattr would read the deprecated property
    if "compositor_effects" in properties or "compositing_node_group" in properties:
        tree = bpy.data.node_groups.new("Route", "CompositorNodeTree")
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
        if "compositor_effects" in properties:
            scene.compositor_effects.new(name="Route").node_group = tree
        else:
            scene.compositing_node_group = tree
        sink = tree.nodes.new("NodeGroupOutput").inputs[0]
    else:
        scene.use_nodes = True
        tree = scene.node_tree
        tree.nodes.clear()
        sink = tree.nodes.new("CompositorNodeComposite").inputs["Image"]
    layers = tree.nodes.new("CompositorNodeRLayers")
    tree.links.new(layers.outputs[socket], sink)


def test_engine_is_listed():
    render = new_scene(NX, NY).render
    render.engine = "RAYTRACE_EUVW"  # an unknown engine would raise TypeError
    assert bpy.types.UILayout.enum_item_name(render, "engine", "RAYTRACE_EUVW") == "Ray Tracer (e/u/v/w)"


def test_f12_writes_the_traced_image(tmp_path):
    scene = engine_scene(cube=True)
    scene.render.filepath = str(tmp_path / "still.exr")
    bpy.ops.render.render(write_still=True)
    written = read_pixels(scene.render.filepath)
    expected = raytrace_addon.trace_scene(scene, **settings_from_scene(scene))
    # Same tracer, same settings, float32 EXR: the Render Result holds our float32
    # values and nothing in between (no compositor, no view transform) rounds them.
    np.testing.assert_array_equal(written, expected.rgba)
    assert (expected.object_index >= 0).any() and (expected.object_index < 0).any()


def test_film_transparent_makes_alpha_coverage(tmp_path):
    scene = engine_scene()
    scene.render.film_transparent = True
    scene.render.filepath = str(tmp_path / "alpha.exr")
    bpy.ops.render.render(write_still=True)
    alpha = read_pixels(scene.render.filepath)[..., 3]
    hit = raytrace_addon.trace_scene(scene).object_index >= 0
    # Pixels whose centre ray misses can still be partly covered at their corners only
    # with more than one sample; at 1 sample alpha is exactly hit-or-miss.
    assert scene.raytrace.samples == 1
    np.testing.assert_array_equal(alpha, hit.astype(np.float32))


@pytest.mark.parametrize("socket", ["Depth", "Normal", "IndexOB"])
def test_passes_reach_the_compositor(tmp_path, socket):
    scene = engine_scene()
    layer = scene.view_layers[0]
    layer.use_pass_z = layer.use_pass_normal = layer.use_pass_object_index = True
    route_to_output(scene, socket)
    scene.render.filepath = str(tmp_path / f"{socket}.exr")
    bpy.ops.render.render(write_still=True)
    written = read_pixels(scene.render.filepath)
    ours = raytrace_addon.trace_scene(scene)
    hit = ours.object_index >= 0
    if socket == "Depth":
        # Depth along the view axis -w, as Cycles and EEVEE write it; 1e10 where nothing is hit.
        z = ours.distance * (ours.direction @ -ours.camera.w)
        expected = np.where(hit, z, 1e10)
        # float32 storage of a float64 value: half an ulp, 2^-24 relative.
        np.testing.assert_allclose(written[..., 0], expected, rtol=2.0 ** -24)
    elif socket == "Normal":
        expected = np.where(hit[..., None], ours.normal, 0.0)
        np.testing.assert_allclose(written[..., :3], expected, rtol=0, atol=2.0 ** -24)
    else:
        names = [scene.objects[name].pass_index for name in ours.objects]
        expected = np.where(hit, np.array(names)[ours.object_index], 0)
        assert set(np.unique(expected)) == {0, 3, 5}  # both spheres seen, and the background
        np.testing.assert_array_equal(written[..., 0], expected)


def test_animation_writes_each_frame(tmp_path):
    scene = engine_scene()
    small = scene.objects["Small"]
    small.location.x = -1.6
    small.keyframe_insert("location", frame=1)
    small.location.x = 1.6
    small.keyframe_insert("location", frame=2)
    scene.frame_start, scene.frame_end = 1, 2
    scene.render.filepath = str(tmp_path / "anim_")
    bpy.ops.render.render(animation=True)
    frames = []
    for frame in (1, 2):
        path = tmp_path / f"anim_{frame:04d}.exr"
        assert path.exists()
        frames.append(read_pixels(str(path)))
        scene.frame_set(frame)
        np.testing.assert_array_equal(frames[-1], raytrace_addon.trace_scene(scene).rgba)
    assert not np.array_equal(frames[0], frames[1])  # the small sphere moved


def blender_binary():
    binary = bpy.app.binary_path
    if not binary or not os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("the bpy module has no blender executable; this runs inside blender -b (tests/blender_runner.py)")
    return binary


def headless(tmp_path, *args):
    """blender -b with the add-on installed as a user add-on, as on a render-farm worker."""
    addons = tmp_path / "scripts" / "addons"
    addons.mkdir(parents=True)
    os.symlink(os.path.join(ROOT, "raytrace_addon"), addons / "raytrace_addon")
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(tmp_path / "scripts"))
    # --addons before the file, so the engine exists when the file names it.
    command = [blender_binary(), "-b", "--factory-startup", "--addons", "raytrace_addon",
               str(tmp_path / "scene.blend")] + list(args)
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=120)


def saved_scene(tmp_path, engine="BLENDER_WORKBENCH"):
    scene = new_scene(NX, NY)
    scene.render.engine = engine
    scene.render.image_settings.file_format = "PNG"
    scene.frame_start, scene.frame_end = 3, 4
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend"), copy=True)


def test_headless_single_frame(tmp_path):
    blender_binary()
    saved_scene(tmp_path)
    run = headless(tmp_path, "-E", "RAYTRACE_EUVW", "-o", "//out_####", "-f", "1")
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "out_0001.png").exists(), run.stdout[-2000:]
    # Our engine's status line: the file names Workbench, -E picked us.
    assert run.stdout.count("| Ray Tracer | Tile 1/1") == 1, run.stdout[-2000:]


def test_headless_frame_range(tmp_path):
    blender_binary()
    saved_scene(tmp_path)
    run = headless(tmp_path, "-E", "RAYTRACE_EUVW", "-o", "//out_####", "-a")
    assert run.returncode == 0, run.stderr
    written = sorted(p.name for p in tmp_path.glob("out_*.png"))
    assert written == ["out_0003.png", "out_0004.png"], run.stdout[-2000:]
    assert run.stdout.count("| Ray Tracer | Tile 1/1") == 2, run.stdout[-2000:]


def test_panels_follow_the_engine():
    from raytrace_addon.blender import panels

    scene = new_scene(NX, NY)
    for engine, shown in (("RAYTRACE_EUVW", True), ("BLENDER_WORKBENCH", False)):
        scene.render.engine = engine
        assert bpy.context.engine == engine
        for panel in panels.classes:
            if panel.__name__.startswith("RENDER_PT_raytrace"):
                assert panel.poll(bpy.context) is shown, panel.__name__
        assert panels.VIEWLAYER_PT_raytrace_passes.poll(bpy.context) is shown
        # Blender's own camera lens and output format panels serve our engine too.
        assert ("RAYTRACE_EUVW" in bpy.types.DATA_PT_lens.COMPAT_ENGINES) and (
            "RAYTRACE_EUVW" in bpy.types.RENDER_PT_format.COMPAT_ENGINES)
    # Our own light panel replaces Blender's generic one, which would repeat the type.
    assert "RAYTRACE_EUVW" in panels.DATA_PT_raytrace_light.COMPAT_ENGINES
    assert "RAYTRACE_EUVW" not in bpy.types.DATA_PT_light.COMPAT_ENGINES
    # The sidebar tab is there for any engine, with the same sections.
    sidebar = [p for p in panels.classes if p.__name__.startswith("VIEW3D_PT_raytrace")]
    assert not any(hasattr(p, "poll") for p in sidebar)
    render = [p for p in panels.classes if p.__name__.startswith("RENDER_PT_raytrace")]
    assert len(sidebar) == len(render) + 1
    assert {"RENDER_PT_raytrace_sampling", "RENDER_PT_raytrace_light_paths", "RENDER_PT_raytrace_film",
            "RENDER_PT_raytrace_verify", "RENDER_PT_raytrace_teaching"} <= {p.__name__ for p in render}


def test_headless_engine_saved_in_the_file(tmp_path):
    # What a render farm runs: the file names our engine, no -E.
    blender_binary()
    saved_scene(tmp_path, engine="RAYTRACE_EUVW")
    run = headless(tmp_path, "--render-output", "//farm_####", "--render-frame", "4")
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "farm_0004.png").exists(), run.stdout[-2000:]
    assert "not available" not in run.stdout and run.stdout.count("| Ray Tracer | Tile 1/1") == 1, run.stdout[-2000:]


def test_f12_keeps_the_renders_notes_for_the_panel(tmp_path):
    """After F12 the panel shows one line per feature the tracer approximated (here a rough glass ball)."""
    from raytrace_addon.blender import notes

    scene = engine_scene()
    material = bpy.data.materials.new("Frosted")
    if material.node_tree is None:
        material.use_nodes = True
    node = material.node_tree.nodes["Principled BSDF"]
    (node.inputs.get("Transmission Weight") or node.inputs["Transmission"]).default_value = 1.0
    node.inputs["Roughness"].default_value = 0.3
    for obj in scene.objects:
        if obj.type == "MESH":
            obj.data.materials.clear()
            obj.data.materials.append(material)
    scene.render.filepath = str(tmp_path / "still.exr")
    bpy.ops.render.render(write_still=True)
    shown = notes.recall(scene)
    assert any("Frosted" in note and "rough glass" in note for note in shown)
