"""bpy.ops.raytrace.render_image: the image datablock, view modes, reports, poll and partial runs."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import raytrace_addon  # noqa: E402
from raytrace_addon.blender import images  # noqa: E402
from raytrace_addon.blender.operators import RenderJob  # noqa: E402
from integration_scenes import new_scene  # noqa: E402

NX, NY = 40, 24

pytestmark = pytest.mark.usefixtures("registered")


def pixels(image):
    nx, ny = image.size
    out = np.empty(nx * ny * 4, dtype=np.float32)
    image.pixels.foreach_get(out)
    return out.reshape(ny, nx, 4)


def test_creates_a_linear_float_image_of_the_traced_picture():
    scene = new_scene(NX, NY)
    assert "Raytrace" not in bpy.data.images
    assert bpy.ops.raytrace.render_image() == {"FINISHED"}
    image = bpy.data.images["Raytrace"]
    assert image.is_float and image.source == "GENERATED"
    assert tuple(image.size) == (NX, NY)
    assert image.colorspace_settings.name == ("Linear" if bpy.app.version < (4, 0, 0) else "Linear Rec.709")
    # The same tracer on the same settings, stored as float32: identical.
    np.testing.assert_array_equal(pixels(image), raytrace_addon.trace_scene(scene).rgba)


def test_reuses_and_resizes_only_an_image_it_made(tmp_path):
    scene = new_scene(NX, NY)
    scene.render.resolution_x, scene.render.resolution_y = 7, 5
    assert bpy.ops.raytrace.render_image(image_name="Ours") == {"FINISHED"}
    # The mark is saved with the file: after a reload the image is still known as ours.
    bpy.data.images["Ours"].use_fake_user = True  # kept, as an image shown in an editor would be
    path = tmp_path / "ours.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = NX, NY
    ours = bpy.data.images["Ours"]
    count = len(bpy.data.images)
    assert bpy.ops.raytrace.render_image(image_name="Ours") == {"FINISHED"}
    assert len(bpy.data.images) == count and bpy.data.images["Ours"] == ours
    assert tuple(ours.size) == (NX, NY) and ours.is_float


def test_never_overwrites_a_generated_image_it_did_not_make():
    new_scene(NX, NY)
    painted = bpy.data.images.new("Mine", 7, 5, float_buffer=False)
    painted.pixels.foreach_set(np.linspace(0.0, 1.0, 7 * 5 * 4, dtype=np.float32))
    before = pixels(painted).copy()
    colorspace = painted.colorspace_settings.name
    with pytest.raises(RuntimeError, match="image 'Mine' is not one the Ray Tracer made .generated."):
        bpy.ops.raytrace.render_image(image_name="Mine")
    assert tuple(painted.size) == (7, 5) and not painted.is_float
    assert painted.colorspace_settings.name == colorspace and "raytrace_addon" not in painted
    np.testing.assert_array_equal(pixels(painted), before)


def test_refuses_to_overwrite_an_image_loaded_from_a_file(tmp_path):
    new_scene(NX, NY)
    picture = bpy.data.images.new("Picture", 4, 4)
    picture.filepath_raw = str(tmp_path / "picture.png")
    picture.file_format = "PNG"
    picture.save()
    loaded = bpy.data.images.load(picture.filepath_raw)
    before = pixels(loaded).copy()
    with pytest.raises(RuntimeError, match="not one the Ray Tracer made .loaded from file.+choose another image name"):
        bpy.ops.raytrace.render_image(image_name=loaded.name)
    assert tuple(loaded.size) == (4, 4)
    np.testing.assert_array_equal(pixels(loaded), before)


def test_scene_settings_choose_image_and_view_mode():
    scene = new_scene(NX, NY)
    scene.raytrace.image_name = "FromPanel"
    scene.raytrace.view_mode = "OBJECT_ID"
    bpy.ops.raytrace.render_image()
    image = pixels(bpy.data.images["FromPanel"])
    result = raytrace_addon.trace_scene(scene)
    hit = result.object_index >= 0
    colours = images.object_colours(len(result.objects)).astype(np.float32)
    np.testing.assert_array_equal(image[hit, :3], colours[result.object_index[hit]])
    np.testing.assert_array_equal(image[..., 3], hit)


def test_normals_and_depth_views():
    scene = new_scene(NX, NY)
    bpy.ops.raytrace.render_image(image_name="N", view_mode="NORMALS")
    bpy.ops.raytrace.render_image(image_name="D", view_mode="DEPTH")
    result = raytrace_addon.trace_scene(scene)
    hit = result.object_index >= 0
    normals = pixels(bpy.data.images["N"])
    # n = 2 * pixel - 1 back from [0, 1]; float32 storage costs at most 2^-24 per unit.
    np.testing.assert_allclose(2.0 * normals[hit, :3] - 1.0, result.normal[hit], atol=2.0 ** -22)
    depth = pixels(bpy.data.images["D"])[..., 0]
    t = result.distance[hit]
    assert depth[hit][np.argmin(t)] == 1.0 and depth[hit][np.argmax(t)] == 0.0
    assert np.all(np.diff(depth[hit][np.argsort(t)]) <= 0)  # nearer is brighter
    assert np.all(depth[~hit] == 0)


def test_skipped_objects_are_reported(capfd):
    new_scene(NX, NY, monkey=True)
    assert bpy.ops.raytrace.render_image() == {"FINISHED"}
    out, err = capfd.readouterr()
    assert "Skipped 1 object: Monkey (not a sphere, a flat shape or a convex solid: " in out + err


def test_errors_are_reports_not_tracebacks():
    scene = new_scene(NX, NY)
    scene.camera.data.type = "PANO"
    with pytest.raises(RuntimeError) as error:
        bpy.ops.raytrace.render_image()
    assert "Traceback" not in str(error.value) and str(error.value).startswith("Error: ")


def test_poll_says_why_not():
    new_scene(NX, NY, camera=False)
    assert not bpy.ops.raytrace.render_image.poll()
    with pytest.raises(RuntimeError, match="no active camera"):
        bpy.ops.raytrace.render_image()
    scene = new_scene(NX, NY)
    for name in ("Big", "Small"):
        bpy.data.objects.remove(scene.objects[name])
    with pytest.raises(RuntimeError, match="no mesh objects, so nothing we can trace"):
        bpy.ops.raytrace.render_image()


def test_nothing_to_trace_is_an_error():
    new_scene(NX, NY)
    for name in ("Big", "Small"):
        bpy.data.objects.remove(bpy.data.objects[name])
    bpy.ops.mesh.primitive_monkey_add()
    with pytest.raises(RuntimeError, match="nothing we can trace .*Suzanne .not a sphere, a flat shape or a convex"):
        bpy.ops.raytrace.render_image()


@pytest.mark.parametrize("threads", [1, 2])
def test_a_stopped_job_leaves_whole_tiles(threads):
    scene = new_scene(NX, NY)
    size = 8  # 5 x 3 tiles at 40 x 24
    job = RenderJob(scene, bpy.context.evaluated_depsgraph_get(), "SHADED", "Partial", tile_size=size, threads=threads)
    assert job.total == 15
    assert not job.step(budget=0.0)  # a zero budget hands tiles out (or traces one) and stops
    job.cancel()
    image = pixels(job.publish())
    full = raytrace_addon.trace_scene(scene, tile_size=size, threads=1).rgba
    whole = 0
    for j0 in range(0, NY, size):
        for i0 in range(0, NX, size):
            block = (slice(j0, j0 + size), slice(i0, i0 + size))
            if np.array_equal(image[block], full[block]):
                whole += 1
            else:  # a tile never traced: untouched, transparent black
                assert not image[block].any(), (i0, j0)
    # In the workers, the tiles in a worker's hand (pool.DEPTH) when cancel() came may be traced too.
    assert job.done <= whole <= job.done + 2 * threads
    assert job.step() is True  # nothing more to do once cancelled


def test_error_view_is_the_verify_picture():
    from raytrace_addon.blender import verify
    from raytrace_addon.bridge.verify_classes import error_image_rgba

    scene = new_scene(NX, NY)
    assert bpy.ops.raytrace.render_image(image_name="E", view_mode="ERROR") == {"FINISHED"}
    report = verify.verify_scene(scene, image_name=None)
    assert report.primary_rays == NX * NY
    np.testing.assert_array_equal(pixels(bpy.data.images["E"]), error_image_rgba(report))
