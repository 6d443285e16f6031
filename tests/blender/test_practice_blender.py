"""The practice problems as Blender scenes: the scene reader gives back the
problem's camera and sphere, and the Blender explanation gives the lecture's answer.

Tolerances: Blender stores matrices, pixel aspect and vertices in float32. A
camera quantity x comes back within a couple of float32 ulps of |x| (2 EPS32
|x|, at least of the frame's scale 1). The reader fits c and R to float32
vertices that Blender's generator places within a few ulps of the sphere: 8
EPS32 of |c| + R. A hit point inherits that: 8 EPS32 times the scene's size.
"""

import math
import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import raytrace_addon  # noqa: E402
from raytrace_addon.__main__ import main  # noqa: E402
from raytrace_addon.blender import construction  # noqa: E402
from raytrace_addon.blender.practice import build_practice  # noqa: E402
from raytrace_addon.blender.scene import read_scene  # noqa: E402
from raytrace_addon.core.practice import PRACTICE_NAMES, practice  # noqa: E402

EPS32 = float(np.finfo(np.float32).eps)


def practice_scene(name):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    problem = practice(name)
    explanation = build_practice(problem, scene)
    bpy.context.view_layer.update()
    return scene, problem, explanation


@pytest.mark.parametrize("name", PRACTICE_NAMES)
def test_the_reader_gives_back_the_problem(name):
    scene, problem, _ = practice_scene(name)
    reading = read_scene(scene)
    got, want = reading.camera, problem.camera
    assert (got.projection, got.nx, got.ny) == (want.projection, want.nx, want.ny)
    for axis in ("e", "u", "v", "w"):
        a, b = getattr(got, axis), getattr(want, axis)
        assert np.abs(a - b).max() <= 2 * EPS32 * max(1.0, np.abs(b).max()), axis
    # A perspective window is read at the distance d Blender's lens gives: the same frustum, l / d.
    got_d, want_d = (got.d, want.d) if want.projection == "PERSPECTIVE" else (1.0, 1.0)
    for side in ("l", "r", "b", "t"):
        a, b = getattr(got, side) / got_d, getattr(want, side) / want_d
        assert abs(a - b) <= 2 * EPS32 * max(1.0, abs(b)), side
    shapes, expected = reading.data.shapes, problem.scene.shapes
    assert len(shapes) == len(expected) and reading.skipped == []
    assert len(reading.data.solids) == len(problem.scene.solids)
    for k in range(len(expected)):
        size = np.abs(expected.centre[k]).max() + expected.radius[k]
        assert np.abs(shapes.centre[k] - expected.centre[k]).max() <= 8 * EPS32 * size
        assert abs(shapes.radius[k] - expected.radius[k]) <= 8 * EPS32 * size
    for s in range(len(problem.scene.solids)):  # the same planes, to the float32 vertices
        got_solid, want_solid = reading.data.solids, problem.scene.solids
        assert got_solid.kind[s] == want_solid.kind[s]
        (n_got, h_got), (n_want, h_want) = got_solid.planes(s), want_solid.planes(s)
        sign = np.sign(np.sum(n_got * n_want, axis=1))[:, None]  # a flat shape's plane either way up
        assert np.abs(sign * n_got - n_want).max() <= 8 * EPS32 and np.abs(sign[:, 0] * h_got - h_want).max() <= 8 * EPS32
    # The sun: P = 1 along -w, as the core problem has it.
    np.testing.assert_allclose(reading.data.lights.P, problem.scene.lights.P, rtol=2 * EPS32)
    np.testing.assert_allclose(reading.data.lights.direction, problem.scene.lights.direction, atol=2 * EPS32)


def test_practice3_in_blender_gives_the_lecture_answer():
    scene, problem, core_ex = practice_scene("practice3")
    ex = raytrace_addon.explain_pixel(scene, 6, 5)
    assert ex["nearest"]["root"] == "t2"
    p2 = np.array([-2.0, 7.0, 3.0 + math.sqrt(59.0)])
    assert np.abs(np.array(ex["nearest"]["p"]) - p2).max() <= 8 * EPS32 * 17
    p1 = np.array(ex["spheres"][0]["P1"])
    assert np.abs(p1 - (-2.0, 7.0, 3.0 - math.sqrt(59.0))).max() <= 8 * EPS32 * 17
    result = raytrace_addon.trace_scene(scene)
    np.testing.assert_array_equal(np.float32(ex["pixel_colour"]), result.rgba[5, 6, :3])
    # The saved scene carries the problem's own construction (s = e + 25 (-w)).
    parts = {obj[construction.PART_KEY]: obj for obj in construction.find_collection(scene).objects}
    assert np.abs(np.array(parts["s"].location) - (-2, 7, -8)).max() == 0.0
    assert np.abs(np.array(parts["first_hit"].location) - core_ex["nearest"]["p"]).max() <= EPS32 * 17


def test_exercise1_in_blender_the_centre_pixel_meets_the_textbook_points():
    """The camera looks along the exercise's ray: pixel (5, 5) of 11 x 11 hits (1/sqrt(3))(1, 1, 1)
    and leaves at its opposite (8 EPS32 of the scene's size, 2: the reader's fit of c and R)."""
    scene, _, _ = practice_scene("exercise1")
    ex = raytrace_addon.explain_pixel(scene, 5, 5)
    point = np.full(3, 1.0 / math.sqrt(3.0))
    assert ex["nearest"]["root"] == "t2"
    assert np.abs(np.array(ex["nearest"]["p"]) - point).max() <= 8 * EPS32 * 2
    assert np.abs(np.array(ex["spheres"][0]["P1"]) + point).max() <= 8 * EPS32 * 2


@pytest.mark.skipif(os.environ.get("RAYTRACE_INSIDE_BLENDER") == "1",
                    reason="opens a .blend file over the running test session's file")
def test_cli_saves_a_practice_file_to_open(tmp_path, capsys):
    path = str(tmp_path / "practice2.blend")
    assert main(["explain", "--demo", "practice2", "--save", path]) == 0
    out = capsys.readouterr().out
    assert f"wrote {path}" in out and "parallel to v" in out
    assert main(["explain", path, "--pixel", "4", "3"]) == 0
    out = capsys.readouterr().out
    assert "u = l + (r - l)(i + 0.5) / nx = -0.5" in out and "Nearest hit: 'Sphere' at t2" in out
    assert main(["explain", "--pixel", "0", "0", "--save", path]) == 1
    assert "use it with --demo" in capsys.readouterr().err
