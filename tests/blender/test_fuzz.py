"""A seeded fuzz test (issue 14): random scenes through every front end.

Each scene has a random camera (perspective with random lens, sensor fit and shift,
orthographic, sometimes panoramic, missing or scaled to nothing), UV spheres of random
resolution (some scaled unevenly into ellipsoids, some rotated), lights of every kind
(sometimes of infinite or zero energy), a world or none, random settings, and now and
then a broken object (a cube, a flattened sphere, an empty mesh, a dented sphere, a
curve) or a bad setting; lights scaled to 0 and suns of 180 degrees, objects hidden with the
eye icon, in viewports or in renders, a disabled first view layer; and render's output path is
a new name, a file or a link to one of its format, or one it must refuse before reading (a FIFO
or a link to one, a device made here, a link to another format, a read-only file, a symlink
loop, a name of 256 bytes). Each goes through trace_scene, verify_scene, explain_pixel and
the command line (render, verify or explain, in this process: main(argv)).

Every outcome must be a result or a UserError of one line (the command line: exit 0
with its file, or exit 1 with one line on stderr); nothing else (a bug) and no numpy
RuntimeWarning. bpy.data must be unchanged but for the image verify_scene is asked
to write, and no ray may be a genuine mismatch against Blender's ray_cast when we trace
in float64 (in float32 they are counted and printed: verify's bounds hold Blender's
float32 rounding, not our tracer's own).

RAYTRACE_FUZZ_SCENES and RAYTRACE_FUZZ_SEED run more scenes or others.
"""

import contextlib
import io
import math
import os
import stat
import time
import warnings

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import bmesh  # noqa: E402
from integration_scenes import addon_registered, snapshot  # noqa: E402
from mathutils import Vector  # noqa: E402

import raytrace_addon  # noqa: E402
from raytrace_addon.__main__ import main  # noqa: E402
from raytrace_addon.core.errors import UserError  # noqa: E402

SCENES = int(os.environ.get("RAYTRACE_FUZZ_SCENES", 40))
SEED = int(os.environ.get("RAYTRACE_FUZZ_SEED", 14))

BAD_SETTINGS = ({"samples": 0}, {"samples": 2.5}, {"samples": "3"}, {"samples": True}, {"shadows": "no"},
                {"dtype": "float16"}, {"method": "fast"}, {"reflection_depth": -1}, {"samples": 100},
                {"colour": "red"})
VERIFY_IMAGE = "Fuzz Verify"


def mesh_object(scene, name, build):
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    build(bm)
    bm.to_mesh(mesh)
    bm.free()
    obj = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(obj)
    return obj


def uv_sphere(scene, name, rng):
    segments, rings = int(rng.integers(6, 49)), int(rng.integers(4, 25))
    radius = float(rng.uniform(0.2, 1.5))
    return mesh_object(scene, name, lambda bm: bmesh.ops.create_uvsphere(
        bm, u_segments=segments, v_segments=rings, radius=radius))


def random_camera(scene, rng):
    kind = rng.choice(["PERSP", "ORTHO", "PANO", "NONE", "FLAT"], p=[0.55, 0.3, 0.05, 0.05, 0.05])
    if kind == "NONE":
        return str(kind)
    data = bpy.data.cameras.new("Camera")
    data.type = "PANO" if kind == "PANO" else ("ORTHO" if kind == "ORTHO" else "PERSP")
    data.lens = float(rng.uniform(18.0, 120.0))
    data.ortho_scale = float(rng.uniform(2.0, 12.0))
    data.sensor_fit = str(rng.choice(["AUTO", "HORIZONTAL", "VERTICAL"]))
    data.shift_x, data.shift_y = (float(x) for x in rng.uniform(-0.3, 0.3, 2))
    data.clip_start, data.clip_end = float(rng.uniform(0.05, 1.0)), float(rng.uniform(30.0, 200.0))
    obj = bpy.data.objects.new("Camera", data)
    scene.collection.objects.link(obj)
    direction = rng.normal(size=3)
    obj.location = Vector(direction / np.linalg.norm(direction) * rng.uniform(7.0, 14.0))
    aim = Vector(rng.uniform(-0.5, 0.5, 3)) - obj.location
    obj.rotation_euler = aim.to_track_quat("-Z", "Y").to_euler()
    obj.rotation_euler.rotate_axis("Z", float(rng.uniform(-math.pi, math.pi)))  # any roll
    if kind == "FLAT":
        obj.scale = (1.0, 0.0, 1.0)
    scene.camera = obj
    return str(kind)


def random_material(rng):
    material = bpy.data.materials.new("Material")
    material.diffuse_color = (*rng.uniform(0.0, 1.0, 3), 1.0)
    material.metallic = float(rng.choice([0.0, 0.0, 1.0]))
    material.roughness = float(rng.uniform(0.0, 1.0))
    return material


def random_spheres(scene, rng):
    for k in range(int(rng.integers(0, 6))):
        obj = uv_sphere(scene, f"Sphere{k}", rng)
        obj.location = tuple(rng.uniform(-2.5, 2.5, 3))
        if rng.random() < 0.4:  # an ellipsoid
            obj.scale = tuple(rng.uniform(0.4, 1.6, 3))
            obj.rotation_euler = tuple(rng.uniform(-math.pi, math.pi, 3))
        if rng.random() < 0.6:
            obj.data.materials.append(random_material(rng))


def broken_object(scene, rng):
    kind = str(rng.choice(["cube", "flat sphere", "empty mesh", "dented sphere", "curve"]))
    if kind == "cube":
        mesh_object(scene, "Box", lambda bm: bmesh.ops.create_cube(bm, size=1.0))
    elif kind == "flat sphere":
        uv_sphere(scene, "Flat", rng).scale = (1.0, 1.0, 0.0)
    elif kind == "empty mesh":
        mesh_object(scene, "Nothing", lambda bm: None)
    elif kind == "dented sphere":
        obj = uv_sphere(scene, "Dented", rng)
        obj.data.vertices[len(obj.data.vertices) // 2].co *= 0.7
    else:
        curve = bpy.data.curves.new("Curve", "CURVE")
        curve.splines.new("POLY")
        scene.collection.objects.link(bpy.data.objects.new("Curve", curve))
    return kind


def random_lights(scene, rng):
    for k in range(int(rng.integers(0, 4))):
        kind = str(rng.choice(["POINT", "SUN", "SPOT", "AREA"]))
        light = bpy.data.lights.new(f"Light{k}", kind)
        light.energy = float(rng.choice([0.0, float("inf"), rng.uniform(1.0, 2000.0)], p=[0.1, 0.05, 0.85]))
        light.color = tuple(rng.uniform(0.2, 1.0, 3))
        obj = bpy.data.objects.new(f"Light{k}", light)
        obj.location = tuple(rng.uniform(-6.0, 6.0, 3))
        obj.rotation_euler = tuple(rng.uniform(-math.pi, math.pi, 3))
        scene.collection.objects.link(obj)
        if rng.random() < 0.1:  # issue 21: a light scaled to nothing has no direction
            obj.scale = (0.0, 0.0, 0.0)
        if kind == "SUN" and rng.random() < 0.2:
            light.angle = math.radians(180.0)  # stored as float32 pi, above float64 pi


def random_visibility(scene, rng):
    """Issue 21: objects hidden with the eye icon, in viewports or in renders, and a disabled first view
    layer (the command line renders what F12 renders: the enabled layer, viewport-hidden objects)."""
    for obj in scene.objects:
        roll = rng.random()
        if roll < 0.08:
            obj.hide_set(True)
        elif roll < 0.14:
            obj.hide_viewport = True
        elif roll < 0.18:
            obj.hide_render = True
    if rng.random() < 0.1:
        scene.view_layers.new("Second")
        scene.view_layers[0].use = False


def random_settings(rng):
    if rng.random() < 0.15:
        return dict(BAD_SETTINGS[int(rng.integers(len(BAD_SETTINGS)))]), True
    settings = {"samples": int(rng.integers(1, 4)), "dtype": str(rng.choice(["float64", "float32"])),
                "method": str(rng.choice(["robust", "textbook"])), "shadows": bool(rng.random() < 0.7),
                "specular": bool(rng.random() < 0.7), "reflection_depth": int(rng.integers(0, 3))}
    return {key: value for key, value in settings.items() if rng.random() < 0.7}, False


def build_scene(rng):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    render = scene.render
    render.resolution_x, render.resolution_y = (int(n) for n in rng.integers(4, 25, 2))
    render.resolution_percentage = int(rng.choice([50, 100, 100, 150]))
    if rng.random() < 0.5:
        scene.world = bpy.data.worlds.new("World")
        scene.world.color = tuple(rng.uniform(0.0, 0.3, 3))
    camera = random_camera(scene, rng)
    random_spheres(scene, rng)
    broken = broken_object(scene, rng) if rng.random() < 0.3 else None
    random_lights(scene, rng)
    random_visibility(scene, rng)
    bpy.context.view_layer.update()  # matrix_world as a user's scene has it before any call
    return scene, camera, broken


class Outcomes:
    """Counts of what the calls gave; a bug or a many-line error fails the test with its scene."""

    def __init__(self):
        self.counts = {}
        self.float32_genuine = 0  # counted, not failed: see traced_in_float32

    @contextlib.contextmanager
    def call(self, what, label):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                yield
                outcome = "result"
            except UserError as error:
                assert "\n" not in str(error) and str(error), f"{label}: {what}: {error!r}"
                outcome = "user error"
            except Exception as error:  # noqa: BLE001 - any other is a bug, shown with its scene
                raise AssertionError(f"{label}: {what} raised a bug: {type(error).__name__}: {error}") from error
        runtime = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
        assert not runtime, f"{label}: {what}: numpy warned {runtime}"
        self.counts[(what, outcome)] = self.counts.get((what, outcome), 0) + 1


def traced_in_float32(settings):
    """Verify's bounds hold Blender's float32 rounding, not our tracer's own in float32 (verify.py):
    there a genuine mismatch can be our rounding (README: the lecture's roots in float32 show many)."""
    return settings.get("dtype") == "float32"


def check_api(scene, settings, rng, outcomes, label):
    """trace_scene, verify_scene and explain_pixel on the scene; bpy.data unchanged but for VERIFY_IMAGE."""
    before = snapshot()
    traced = None
    with outcomes.call("trace_scene", label):
        traced = raytrace_addon.trace_scene(scene, **settings)
        ny, nx = traced.rgba.shape[:2]
        assert (nx, ny) == (traced.camera.nx, traced.camera.ny)
        assert np.isfinite(traced.rgba).all(), f"{label}: non-finite pixels"
    image_name = VERIFY_IMAGE if rng.random() < 0.3 else None
    with outcomes.call("verify_scene", label):
        report = raytrace_addon.verify_scene(scene, max_rays=int(rng.integers(10, 60)), image_name=image_name,
                                             **settings)
        if traced_in_float32(settings):
            outcomes.float32_genuine += report.genuine
        else:
            assert report.genuine == 0, f"{label}: {report.genuine} genuine mismatches: {report.summary()}"
    if traced is not None:
        i, j = int(rng.integers(0, traced.camera.nx + 1)), int(rng.integers(0, traced.camera.ny))
    else:
        i, j = int(rng.integers(0, 30)), int(rng.integers(0, 30))
    with outcomes.call("explain_pixel", label):
        explained = raytrace_addon.explain_pixel(scene, i, j, **settings)
        if traced is not None:
            np.testing.assert_allclose(explained["pixel_colour"], traced.rgba[j, i, :3], rtol=1e-5, atol=1e-6,
                                       err_msg=f"{label}: explained pixel ({i}, {j})")
    after = snapshot()
    after.pop(("images", VERIFY_IMAGE), None)
    changed = sorted(key for key in set(before) | set(after) if before.get(key) != after.get(key))
    assert not changed, f"{label}: bpy.data changed: {changed}"


def check_command_line(scene, settings, bad, rng, tmp_path, outcomes, label, index):
    """One of render, verify, explain on the scene saved as a .blend; exit 0 with its output or 1 and one line."""
    path = tmp_path / f"fuzz{index}.blend"
    if not bad:
        props = scene.raytrace
        props.samples = settings.get("samples", props.samples)
        props.precision = settings.get("dtype", props.precision)
        props.method = settings.get("method", props.method)
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    command = str(rng.choice(["render", "render", "verify", "explain"]))
    output, refused = random_output(tmp_path, index, rng)
    before = os.lstat(output) if os.path.lexists(output) else None
    args = {"render": ["render", str(path), "-o", str(output)],
            "verify": ["verify", str(path), "--max-rays", "20"],
            "explain": ["explain", str(path), "--pixel", str(int(rng.integers(0, 30))), "0"]}[command]
    if bad and rng.random() < 0.5 and command != "explain":
        args += ["--samples", str(rng.choice([0, 33, 100000]))]
    stderr, stdout = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(stdout):
        status = main(args)
    lines = stderr.getvalue().strip().splitlines()
    if command == "render" and refused:  # refused before anything is read: the path as it was
        assert status == 1 and f"cannot write {output}: " in lines[-1] and len(lines) == 1, f"{label}: {args}: {lines}"
        after = os.lstat(output) if os.path.lexists(output) else None
        assert (before and (before.st_ino, before.st_mode, before.st_size)) == (
            after and (after.st_ino, after.st_mode, after.st_size)), f"{label}: {output} changed"
        outcome = "refused output"
    elif status == 1:
        info = (f"raytrace_addon {command}: note: ", f"raytrace_addon {command}: Skipped ")
        assert lines and all(line.startswith(info) for line in lines[:-1]), f"{label}: {args}: {lines}"
        assert lines[-1].startswith(f"raytrace_addon {command}: ") and "internal error" not in lines[-1]
        assert command != "render" or not output.exists() or output.read_bytes() == b"old picture"
        outcome = "user error"
    else:
        nothing_traced = "NOTHING TRACED" in stdout.getvalue()  # every sphere hidden from renders, say
        genuine_allowed = command == "verify" and (traced_in_float32(settings) or nothing_traced)
        assert status == 0 or (status == 3 and genuine_allowed), f"{label}: {args} exited {status}: {lines}"
        assert command != "render" or (output.stat().st_size > 0 and output.read_bytes() != b"old picture")
        outcome = "result"
    outcomes.counts[(f"cli {command}", outcome)] = outcomes.counts.get((f"cli {command}", outcome), 0) + 1


def random_output(tmp_path, index, rng):
    """(an output path for render, whether it must be refused): a new name, a file or a link to one of
    its format (written through), or one we may not replace: a link to a FIFO, a device, another
    format or a read-only file, a FIFO, a symlink loop, a name too long (issue 21's output guard)."""
    extension = str(rng.choice(["png", "exr", "jpg"]))
    out = tmp_path / f"fuzz{index}.{extension}"
    kind = str(rng.choice(["new", "new", "existing", "link", "fifo", "link to fifo", "device", "other format",
                           "read-only", "loop", "longest", "too long"]))
    if kind == "existing":
        out.write_bytes(b"old picture")
    elif kind == "link":
        (tmp_path / f"target{index}.{extension}").write_bytes(b"old picture")
        out.symlink_to(tmp_path / f"target{index}.{extension}")
    elif kind in ("fifo", "link to fifo"):
        os.mkfifo(out if kind == "fifo" else tmp_path / f"pipe{index}")
        if kind == "link to fifo":
            out.symlink_to(tmp_path / f"pipe{index}")
    elif kind == "device":
        if os.geteuid() != 0:  # mknod needs root: a FIFO stands in
            os.mkfifo(out)
        else:
            os.mknod(out, 0o666 | stat.S_IFCHR, os.makedev(1, 3))  # made here, never the machine's /dev
    elif kind == "other format":
        (tmp_path / f"other{index}.tif").write_bytes(b"a TIFF")
        out.symlink_to(tmp_path / f"other{index}.tif")
    elif kind == "read-only":
        out.write_bytes(b"old picture")
        out.chmod(0o444)
    elif kind == "loop":
        out.symlink_to(tmp_path / f"loop{index}.{extension}")
        (tmp_path / f"loop{index}.{extension}").symlink_to(out)
    elif kind in ("longest", "too long"):
        # 255 bytes, the most a name may have here, or 256 (the folder's NAME_MAX on Linux).
        out = tmp_path / ("n" * (252 - len(extension) + (kind == "too long")) + f"{index:02d}"[-2:] + "." + extension)
    return out, kind not in ("new", "existing", "link", "longest")


def test_random_scenes_through_every_front_end(tmp_path, capsys):
    rng = np.random.default_rng(SEED)
    outcomes = Outcomes()
    start = time.perf_counter()
    with addon_registered():
        for index in range(SCENES):
            scene, camera, broken = build_scene(rng)
            settings, bad = random_settings(rng)
            label = f"scene {index} (seed {SEED}: camera {camera}, broken {broken}, settings {settings})"
            check_api(scene, settings, rng, outcomes, label)
            check_command_line(scene, settings, bad, rng, tmp_path, outcomes, label, index)
    elapsed = time.perf_counter() - start
    with capsys.disabled():
        print(f"\nfuzz: {SCENES} scenes (seed {SEED}) in {elapsed:.1f} s: "
              + ", ".join(f"{what} {outcome} {n}" for (what, outcome), n in sorted(outcomes.counts.items()))
              + f"; genuine mismatches of float32 traces (not failed): {outcomes.float32_genuine}")
    # Both kinds of outcome were exercised: results and one-line refusals.
    assert any(outcome == "result" for _, outcome in outcomes.counts)
    assert any(outcome == "user error" for _, outcome in outcomes.counts)
