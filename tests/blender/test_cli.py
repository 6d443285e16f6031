"""python -m raytrace_addon render [FILE.blend] -o out.png, run as a user runs it."""

import os
import shutil
import signal
import struct
import subprocess
import sys
import time
import zlib

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from integration_scenes import new_scene  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

pytestmark = pytest.mark.usefixtures("registered")


def cli(*args):
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("python -m raytrace_addon needs the bpy module; inside Blender use blender -b (test_engine)")
    return subprocess.run([sys.executable, "-m", "raytrace_addon", "render", *map(str, args)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)


def png_size(path):
    with open(path, "rb") as handle:
        header = handle.read(24)
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", header[16:24])


def assert_clean_failure(run, words):
    assert run.returncode == 1
    assert "Traceback" not in run.stderr + run.stdout
    message = run.stderr.strip().splitlines()[-1]
    assert message.startswith("raytrace_addon render: ") and words in message, run.stderr


@pytest.fixture
def blend(tmp_path):
    scene = new_scene(30, 20, monkey=True)
    scene.raytrace.samples = 2  # saved with the file; the command must honour it
    scene.view_settings.view_transform = "Standard"  # plain sRGB: our own 8-bit writers (another: test_cli_equals_f12)
    path = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    return path


def test_renders_a_blend_file(blend, tmp_path):
    out = tmp_path / "out.png"
    run = cli(blend, "-o", out)
    assert run.returncode == 0, run.stderr
    assert png_size(out) == (30, 20)
    assert "Skipped 1 object: Monkey" in run.stderr  # skipped objects are named, not dropped silently
    # The file's samples = 2 were used: one sample per pixel gives other edge pixels.
    single = tmp_path / "single.png"
    assert cli(blend, "-o", single, "--samples", 1).returncode == 0
    assert out.read_bytes() != single.read_bytes()


def test_resolution_option_and_demo(tmp_path):
    out = tmp_path / "demo.png"
    run = cli("-o", out, "--resolution", 32, 18, "--samples", 1)
    assert run.returncode == 0, run.stderr
    assert png_size(out) == (32, 18)


def test_missing_file(tmp_path):
    assert_clean_failure(cli(tmp_path / "nope.blend", "-o", tmp_path / "out.png"), "no such file")


def test_not_a_blend_file(tmp_path):
    text = tmp_path / "notes.blend"
    text.write_text("not a blend file")
    assert_clean_failure(cli(text, "-o", tmp_path / "out.png"), "cannot open")


def test_no_camera(tmp_path):
    new_scene(30, 20, camera=False)
    path = tmp_path / "nocamera.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    assert_clean_failure(cli(path, "-o", tmp_path / "out.png"), "no active camera")


@pytest.mark.parametrize("where", ["missing folder", "a folder"])
def test_unwritable_output(blend, tmp_path, where):
    out = tmp_path / "no" / "such" / "out.png" if where == "missing folder" else tmp_path
    run = cli(blend, "-o", out)
    assert_clean_failure(run, "cannot write")
    assert not out.exists() or out.is_dir()


# Issue 14: lose nothing, explain everything.

def folder_listing(folder):
    return sorted(os.listdir(folder))


def blender_pixels(path):
    """(ny, nx, 4) float32 as Blender's own reader gives them; the image is removed again."""
    image = bpy.data.images.load(str(path))
    try:
        pixels = np.empty(len(image.pixels), dtype=np.float32)
        image.pixels.foreach_get(pixels)
        return pixels.reshape(image.size[1], image.size[0], 4)
    finally:
        bpy.data.images.remove(image)


def png_pixels(path):
    """Decode our own PNG (8-bit RGBA, filter 0, any number of IDAT chunks) with the stdlib."""
    data = path.read_bytes()
    width, height = struct.unpack(">II", data[16:24])
    position, idat = 8, b""
    while position < len(data):
        (length,) = struct.unpack(">I", data[position:position + 4])
        if data[position + 4:position + 8] == b"IDAT":
            idat += data[position + 8:position + 8 + length]
        position += 12 + length
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(height, 1 + width * 4)
    assert not raw[:, 0].any()
    return raw[:, 1:].reshape(height, width, 4)


def traced_rgba(blend):
    """What F12 renders of the file's scene (its saved settings), in this process."""
    from raytrace_addon.blender.api import trace_scene

    bpy.ops.wm.open_mainfile(filepath=str(blend))
    return trace_scene(bpy.context.scene).rgba


MAGIC = {".jpg": (b"\xff\xd8\xff",), ".tif": (b"II*\x00", b"MM\x00*"), ".exr": (b"v/1\x01",),
         ".bmp": (b"BM",), ".png": (b"\x89PNG",)}


@pytest.mark.parametrize("extension", sorted(MAGIC))
def test_the_extension_picks_the_format(blend, tmp_path, extension):
    out = tmp_path / f"out{extension}"
    run = cli(blend, "-o", out)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes().startswith(MAGIC[extension])  # not PNG bytes under another name
    assert folder_listing(tmp_path) == sorted(["scene.blend", out.name])
    if extension != ".exr":
        ny, nx = blender_pixels(out).shape[:2]
        assert (nx, ny) == (30, 20)


def test_exr_keeps_the_linear_float_colour_and_png_is_its_srgb(blend, tmp_path):
    from raytrace_addon.core.image import to_8bit

    exr, png = tmp_path / "out.exr", tmp_path / "out.png"
    assert cli(blend, "-o", exr).returncode == 0 and cli(blend, "-o", png).returncode == 0
    rgba = traced_rgba(blend)
    # Alpha is 1 everywhere (no film transparency), so premultiplied and straight agree: exact float32.
    np.testing.assert_array_equal(blender_pixels(exr), rgba)
    np.testing.assert_array_equal(png_pixels(png), to_8bit(rgba))


@pytest.mark.parametrize("name, words", [("out", "has no extension to tell the image format"),
                                         ("out.gif", "cannot write .gif images; choose one of")])
def test_an_unknown_format_is_refused_in_one_line(blend, tmp_path, name, words):
    before = folder_listing(tmp_path)
    run = cli(blend, "-o", tmp_path / name)
    assert_clean_failure(run, words)
    assert len(run.stderr.strip().splitlines()) == 1
    assert folder_listing(tmp_path) == before


def test_a_symlinked_output_is_written_through_to_its_target(blend, tmp_path):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "target.png"
    target.write_bytes(b"old picture")
    link = tmp_path / "link.png"
    link.symlink_to(target)
    assert cli(blend, "-o", link).returncode == 0
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert png_size(target) == (30, 20)
    assert folder_listing(tmp_path / "real") == ["target.png"]


def test_a_failed_render_leaves_the_old_output_alone(tmp_path):
    new_scene(30, 20, camera=False)
    path = tmp_path / "nocamera.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    out = tmp_path / "out.png"
    out.write_bytes(b"old picture")
    before = folder_listing(tmp_path)
    assert_clean_failure(cli(path, "-o", out), "no active camera")
    assert out.read_bytes() == b"old picture" and folder_listing(tmp_path) == before


@pytest.mark.parametrize("signal_name", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_ctrl_c_removes_the_temporary_file(tmp_path, signal_name):
    """And SIGTERM and SIGHUP (issue 21, case 4): the temporary file goes, then the process ends
    by that signal, as it would have."""
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("python -m raytrace_addon needs the bpy module")
    out = tmp_path / "out.png"
    out.write_bytes(b"old picture")
    process = subprocess.Popen([sys.executable, "-m", "raytrace_addon", "render", "-o", str(out),
                                "--resolution", "1600", "1200", "--samples", "4"],
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while len(os.listdir(tmp_path)) < 2:  # the temporary file exists from the start of the render
            assert process.poll() is None and time.monotonic() < deadline, "no temporary file appeared"
            time.sleep(0.01)
        (temporary,) = set(os.listdir(tmp_path)) - {"out.png"}
        assert temporary.startswith(".out.") and temporary.endswith(".png")
        process.send_signal(getattr(signal, signal_name))
        _, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    if signal_name == "SIGINT":
        assert process.returncode == 130, stderr
        # Besides the progress lines (commands.progress), if the render had begun: one line.
        assert [line for line in stderr.splitlines() if " | Tiles " not in line] == ["raytrace_addon render: interrupted"]
    else:
        assert process.returncode == -getattr(signal, signal_name) and "Traceback" not in stderr, stderr
    assert out.read_bytes() == b"old picture" and folder_listing(tmp_path) == ["out.png"]


@pytest.fixture
def small_disk(tmp_path):
    """A 1 MiB tmpfs with all but about 4 KiB taken, mounted for the test (needs root)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        (disk / "old.png").write_bytes(b"old picture")
        free = shutil.disk_usage(disk).free
        (disk / "filler").write_bytes(b"\0" * (free - 4096))
        yield disk
    finally:
        subprocess.run(["umount", str(disk)], check=True)


@pytest.mark.parametrize("extension", [".png", ".jpg", ".exr", ".hdr", ".tif", ".bmp", ".tga", ".webp", ".jp2"])
def test_a_full_disk_loses_nothing(blend, small_disk, extension):
    """And says so in one line of its own (issue 21, case 17): Blender's writers said 'Invalid argument',
    'internal error, see console' or four lines of their own, and the BMP, Targa and WebP writers
    left a cut file in place of the old one without an error."""
    before = folder_listing(small_disk)
    for name in (f"old{extension}", f"new{extension}"):
        old = small_disk / name
        if extension != ".png" and name.startswith("old"):  # the disk's old.png is there already
            old.write_bytes(b"old picture")
        expected = old.read_bytes() if old.exists() else None
        run = cli(blend, "-o", old, "--resolution", 400, 300)
        assert run.returncode == 1 and "Traceback" not in run.stderr
        (line,) = run.stderr.strip().splitlines()[-1:]
        assert line == f"raytrace_addon render: cannot write {old}: No space left on device", run.stderr
        assert run.stderr.count("No space left") == 1 and ".part" not in run.stderr, run.stderr
        assert (old.read_bytes() if old.exists() else None) == expected
    assert folder_listing(small_disk) == sorted(before + ([] if extension == ".png" else [f"old{extension}"]))


@pytest.mark.parametrize("args, words", [
    (["--samples", "100000"], "--samples must be at most 32, not 100000"),
    (["--samples", "0"], "--samples must be at least 1, not 0"),
    (["--threads", "100000"], "--threads must be at most 1024, not 100000"),
    (["--resolution", "65536", "65536"], "a 65536 x 65536 render needs about 16.5 GiB of memory, and 2.0 GiB"),
    (["--resolution", "1", "1"], "--resolution 1 1: Blender renders 4 to 65536 pixels a side"),
    (["--resolution", "100000", "2"], "--resolution 100000 2: Blender renders 4 to 65536 pixels a side"),
])
def test_limits_are_refused_in_one_line_before_any_work(blend, tmp_path, args, words, monkeypatch):
    # The memory the render may take, capped (RAYTRACE_MEMORY_LIMIT) so the test means the same on any machine.
    monkeypatch.setenv("RAYTRACE_MEMORY_LIMIT", "2G")
    out = tmp_path / "out.png"
    run = cli(blend, "-o", out, *args)
    assert_clean_failure(run, words)
    assert len(run.stderr.strip().splitlines()) == 1 and not out.exists()


def test_notes_and_skipped_objects_are_printed(tmp_path):
    new_scene(30, 20, monkey=True)
    area = bpy.data.objects.new("Panel", bpy.data.lights.new("Panel", "AREA"))
    bpy.context.scene.collection.objects.link(area)
    path = tmp_path / "area.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    run = cli(path, "-o", tmp_path / "out.png", "--samples", 1, "--resolution", 30, 20)
    assert run.returncode == 0, run.stderr
    assert "raytrace_addon render: Skipped 1 object: Monkey" in run.stderr
    # The note of every light sampled only at its centre, said once (scene.render_notes), naming the panel.
    (soft,) = [line for line in run.stderr.splitlines() if "at 1 sample a pixel sees only" in line]
    assert soft.startswith("raytrace_addon render: note: ") and "Panel" in soft, run.stderr


def test_no_spheres_is_refused_as_the_operator_refuses_it(tmp_path):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    bpy.ops.mesh.primitive_monkey_add(location=(0.0, 0.0, -5.0))
    scene.render.resolution_x, scene.render.resolution_y = 30, 20
    path = tmp_path / "monkey.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    run = cli(path, "-o", tmp_path / "out.png")
    assert_clean_failure(run, "nothing we can trace (Skipped 1 object: Suzanne (not a sphere, a flat shape or a convex solid: ")
    bpy.ops.wm.open_mainfile(filepath=str(path))
    with pytest.raises(RuntimeError, match="nothing we can trace"):
        bpy.ops.raytrace.render_image()
    assert not (tmp_path / "out.png").exists()
