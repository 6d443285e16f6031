"""The demo scene built in Blender (blender/demo.py) is core.demo's scene.

read_scene gives back core.demo's shapes, materials, lights, world and camera to
the rounding of Blender's float32 storage; the traced image equals the core's
demo image except where a sample can flip across an edge; the render command
goes through it. (verify on the demo: test_verify_ops.test_command_demo_scene.)
"""

import os
import struct
import subprocess

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from raytrace_addon.blender.build import RINGS, SEGMENTS  # noqa: E402
from raytrace_addon.bridge.convert import principled_parameters  # noqa: E402
from raytrace_addon.blender.demo import build_demo_scene  # noqa: E402
from raytrace_addon.blender.scene import read_scene  # noqa: E402
from raytrace_addon.core import AUX_OUTPUTS, Settings, render  # noqa: E402
from raytrace_addon.core.camera import Rays  # noqa: E402
from raytrace_addon.core.demo import DEMO_GROUND, demo_camera, demo_scene  # noqa: E402
from raytrace_addon.core.shading import SUN  # noqa: E402
from raytrace_addon.core.spheres import any_hit  # noqa: E402
from scene_round_trip import (  # noqa: E402
    U, assert_camera_round_trip, assert_lights_and_world_round_trip, assert_materials_round_trip,
    assert_shapes_round_trip, vertex_error,
)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def demo():
    """(scene, reading, core scene, core camera) at 320 x 180."""
    scene = build_demo_scene(320, 180)
    return scene, read_scene(scene), demo_scene(DEMO_GROUND), demo_camera(320, 180)


def test_shapes_are_the_demo_spheres_to_the_vertex_rounding(demo):
    scene, reading, data, _ = demo
    assert reading.skipped == [] and reading.notes == []
    for name in data.names[:len(data.shapes)]:
        assert len(bpy.data.objects[name].data.vertices) == SEGMENTS * (RINGS - 1) + 2  # a 64 x 32 UV sphere
    assert reading.sources[reading.data.names.index("Ground")]["kind"] == "flat"
    assert_shapes_round_trip(reading, data)
    assert not reading.data.shapes.is_sphere[reading.data.names.index("Egg")]  # the ellipsoid stays one


def test_materials_lights_and_world_round_trip(demo):
    _, reading, data, _ = demo
    assert_materials_round_trip(reading, data)
    assert_lights_and_world_round_trip(reading, data)


def test_camera_round_trip(demo):
    _, reading, data, camera = demo
    assert_camera_round_trip(reading, camera, data)


def dilate(mask):
    """mask grown by one pixel in all eight directions."""
    padded = np.pad(mask, 1)
    ny, nx = mask.shape
    return np.logical_or.reduce([padded[1 + dj:1 + dj + ny, 1 + di:1 + di + nx]
                                 for dj in (-1, 0, 1) for di in (-1, 0, 1)])


def edge_pixels(data, reference):
    """Pixels within one pixel of a change, between 4-neighbours' centre rays, of the object
    seen or of any light's shadow: where the k x k samples can straddle an edge."""
    index = reference.object_index
    hit = index >= 0
    points = reference.position[hit]
    labels = [index]
    for k in range(len(data.lights)):
        if data.lights.kind[k] == SUN:
            direction = np.broadcast_to(-data.lights.direction[k], points.shape)
            t_max = np.full(len(points), np.inf)
        else:
            to_light = data.lights.position[k] - points
            t_max = np.linalg.norm(to_light, axis=1)
            direction = to_light / t_max[:, None]
        rays = Rays(points, np.ascontiguousarray(direction), np.zeros(len(points)), t_max)
        shadowed = np.zeros(index.shape, dtype=bool)
        shadowed[hit] = any_hit(data.shapes, rays, skip_object=index[hit])
        labels.append(shadowed.astype(np.int32))
    edge = np.zeros(index.shape, dtype=bool)
    for label in labels:
        across = label[:, 1:] != label[:, :-1]
        edge[:, 1:] |= across
        edge[:, :-1] |= across
        up = label[1:] != label[:-1]
        edge[1:] |= up
        edge[:-1] |= up
    return dilate(edge)


def test_blender_demo_renders_the_core_demo(demo):
    """The traced Blender demo against core.demo's render, 320 x 180, 2 x 2 samples.

    The inputs differ by eta relative to each shape's size (the bounds above:
    eta = 7 epsilon + U |t| / r, 64 U here). The most sensitive term is a highlight
    (n.h)^p: a normal off by 2 eta changes it by p 2 eta relative, so every pixel whose
    samples all see the same objects and shadows differs by at most tau = 2 p_max eta
    of its brightest channel (p_max = 1000, the mirror; the ground's point light, off
    by 2 eta R / d with R / d < 250, stays below). A sample within eta R of an edge can
    flip (for the ground, R = 1000, that is a third of a pixel): only next to a
    silhouette or a shadow's outline, or inside the mirror, whose reflections carry
    edges too. So the flipped fraction is at most that of those pixels (24 % here,
    most of it the mirror). Measured: 0.064 % flipped, all on the ground's shadow
    outlines; the others within 2.3e-4 relative (tau = 7.7e-3).
    """
    scene, reading, data, camera = demo
    from raytrace_addon.blender.api import trace_scene

    ours = trace_scene(scene, samples=2)
    reference = render(camera, data, Settings(samples=2), outputs=AUX_OUTPUTS)
    assert ours.rgba.shape == reference.rgba.shape == (camera.ny, camera.nx, 4)
    epsilon = max(vertex_error(bpy.data.objects[name].data) for name in data.names[:len(data.shapes)])
    radius = np.linalg.norm(data.shapes.matrix, ord=2, axis=(1, 2))
    eta = 7 * epsilon + U * (np.linalg.norm(data.shapes.centre, axis=1) / radius).max()
    tau = 2 * data.materials.p.max() * eta
    difference = np.abs(ours.rgba[..., :3].astype(np.float64) - reference.rgba[..., :3]).max(axis=2)
    brightness = np.abs(reference.rgba[..., :3]).max(axis=2)
    flipped = difference > tau * brightness
    mirror = reference.object_index == data.names.index("Mirror")
    may_flip = edge_pixels(data, reference) | mirror
    assert not (flipped & ~may_flip).any(), np.argwhere(flipped & ~may_flip)[:10]


def test_a_material_no_principled_bsdf_has_is_refused():
    """The demo's old mirror (ks 0.3 at p 128 beside km 0.8): a metal's highlight is
    its base colour times (p + 8) / 8, so no Principled BSDF gives these terms."""
    with pytest.raises(ValueError, match="no Principled BSDF"):
        principled_parameters((0.05, 0.05, 0.05), (0.3, 0.3, 0.3), 128, (0.8, 0.8, 0.8))


def png_size(path):
    with open(path, "rb") as handle:
        header = handle.read(24)
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", header[16:24])


def test_render_command_writes_the_demo(tmp_path):
    """`python -m raytrace_addon render -o X.png` as the README runs it (./dev demo)."""
    python = os.path.join(ROOT, ".venv", "bin", "python")
    if os.environ.get("RAYTRACE_INSIDE_BLENDER") or not os.path.exists(python):
        pytest.skip("the command runs with the bpy module of the project's .venv (the bpy-module run covers it)")
    out = tmp_path / "demo.png"
    run = subprocess.run([python, "-m", "raytrace_addon", "render", "-o", str(out), "--resolution", "64", "36"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "no bpy module" not in run.stderr  # the Blender path, not the fallback
    assert png_size(out) == (64, 36)


def test_render_command_without_bpy_renders_the_core_demo(tmp_path):
    """Without the bpy module (the system Python), the demo still renders, said in one line."""
    python = "/usr/bin/python3"
    probe = "import importlib.util as u; import numpy; raise SystemExit(u.find_spec('bpy') is not None)"
    if not os.path.exists(python) or subprocess.run([python, "-c", probe], capture_output=True).returncode:
        pytest.skip("needs a Python with numpy and without bpy")
    out = tmp_path / "demo.png"
    run = subprocess.run([python, "-m", "raytrace_addon", "render", "-o", str(out), "--resolution", "64", "36",
                          "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    # --quiet: no progress lines (commands.progress), the one line still said.
    assert run.stderr.strip() == "raytrace_addon render: no bpy module: the demo scene through the numpy core alone"
    assert png_size(out) == (64, 36)
