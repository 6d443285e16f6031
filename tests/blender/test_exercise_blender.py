"""A generated exercise as Blender scenes: the reader gives back the problem's camera and
sphere, and explaining the scene's pixel gives the problem's answers.

Tolerances as test_practice_blender: a camera quantity within 4 EPS32 of its size
(at least 1: a general frame's matrix is stored to half an ulp a component and the reader
orthonormalises it, 2 EPS32 for the axis-aligned frames there); c and R within 8 EPS32 of |c| + R, and a hit point with them; to the
answers' 4 significant digits that is far inside.
"""

import os

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import raytrace_addon  # noqa: E402
from raytrace_addon.__main__ import main  # noqa: E402
from raytrace_addon.blender.exercise import EXERCISE_KEY, build_exercise  # noqa: E402
from raytrace_addon.blender.scene import read_scene  # noqa: E402
from raytrace_addon.core.exercises import generate  # noqa: E402
from raytrace_addon.core.exercises.cases import intersect_cases  # noqa: E402

EPS32 = float(np.finfo(np.float32).eps)


def exercise_scenes(kind, seed):
    bpy.ops.wm.read_homefile(use_empty=True)
    exercise = generate(kind, seed)
    scenes = build_exercise(exercise, bpy.context.scene)
    bpy.context.view_layer.update()
    return exercise, scenes


@pytest.mark.parametrize("kind, seed", [("projection", 0), ("plane", 0), ("sphere", 0), ("frame", 0)])
def test_the_reader_gives_back_each_camera_and_sphere(kind, seed):
    exercise, scenes = exercise_scenes(kind, seed)
    assert [s.name for s in scenes] == [p.name for p in exercise.practices]
    for scene, practice in zip(scenes, exercise.practices):
        assert scene[EXERCISE_KEY] == exercise.name
        reading = read_scene(scene)
        got, want = reading.camera, practice.camera
        assert (got.projection, got.nx, got.ny) == (want.projection, want.nx, want.ny)
        for axis in ("e", "u", "v", "w"):
            assert np.abs(getattr(got, axis) - getattr(want, axis)).max() <= 4 * EPS32 * max(
                1.0, np.abs(getattr(want, axis)).max()), axis
        size = np.abs(practice.scene.shapes.centre[0]).max() + practice.scene.shapes.radius[0]
        assert np.abs(reading.data.shapes.centre[0] - practice.scene.shapes.centre[0]).max() <= 8 * EPS32 * size
        assert abs(reading.data.shapes.radius[0] - practice.scene.shapes.radius[0]) <= 8 * EPS32 * size


def test_the_perspective_scene_explains_the_problem_answer():
    exercise, scenes = exercise_scenes("projection", 0)
    i, j = exercise.inputs["i"], exercise.inputs["j"]
    ex = raytrace_addon.explain_pixel(scenes[1], i, j)
    p = exercise.step("perspective.p").value
    size = np.abs(exercise.inputs["c"]).max() + exercise.inputs["R"] + np.abs(exercise.inputs["E"]).max()
    assert np.abs(np.array(ex["nearest"]["p"]) - p).max() <= 8 * EPS32 * size


@pytest.mark.skipif(os.environ.get("RAYTRACE_INSIDE_BLENDER") == "1",
                    reason="opens a .blend file over the running test session's file")
def test_cli_saves_the_exercise_to_open(tmp_path, capsys):
    path = str(tmp_path / "sphere-2.blend")
    assert main(["exercise", "new", "sphere", "--seed", "2", "--blend", path]) == 0
    assert "# Exercise sphere-2" in capsys.readouterr().out
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    assert [s.name for s in bpy.data.scenes] == ["sphere-2"]
    assert bpy.data.scenes[0][EXERCISE_KEY] == "sphere-2"


def test_grade_compares_with_blenders_ray_cast_and_leaves_the_file_alone():
    from raytrace_addon.blender.exercise import ray_cast_distances
    from raytrace_addon.core.exercises.grade import grade, report

    counts = (len(bpy.data.scenes), len(bpy.data.objects), len(bpy.data.meshes))
    students = os.path.join(os.path.dirname(os.path.dirname(__file__)), "core", "students")
    result = grade(os.path.join(students, "far_root.py"), ray_cast_distances)
    assert (len(bpy.data.scenes), len(bpy.data.objects), len(bpy.data.meshes)) == counts
    expected = [r.expected for r in result.results["intersect"]]
    # The mesh lies inside its sphere, by at most R (1 - cos(pi / 32)) < 0.0049 R: hits and misses
    # agree but at the tangent ray, which passes the mesh by; a hit moves by that gap over the
    # cosine mu of the ray with the normal, plus Blender's float32 (4 EPS32 of the point's size).
    assert [b is None for b in result.blender] == [t is None for t in expected[:3]] + [True] + [
        t is None for t in expected[4:]]
    for (_, (e, d, c, R)), b, t in zip(intersect_cases(), result.blender, expected):
        if b is not None:
            p = e + t * d
            mu = abs(np.dot((p - c) / R, d / np.linalg.norm(d)))
            assert abs(b - t) * np.linalg.norm(d) <= 0.0049 * R / mu + 4 * EPS32 * np.abs(p).max(), (b, t)
    assert "Blender's ray_cast on a 64 x 32 UV sphere: 0.252937" in report(result)


@pytest.fixture
def registered():
    bpy.ops.wm.read_homefile(use_empty=True)
    own = not hasattr(bpy.types.Scene, "raytrace")
    if own:
        raytrace_addon.register()
    yield bpy.context.scene
    if own:
        raytrace_addon.unregister()


def test_the_panel_opens_an_exercise_with_its_solution_hidden_until_asked(registered):
    scene = registered
    scene.raytrace.exercise_kind, scene.raytrace.exercise_seed = "sphere", 5
    assert not bpy.ops.raytrace.exercise_solution.poll()  # not an exercise's scene
    before = set(bpy.data.scenes)
    assert bpy.ops.raytrace.exercise_open() == {"FINISHED"}
    (opened,) = set(bpy.data.scenes) - before
    assert opened.name == "sphere-5" and opened[EXERCISE_KEY] == "sphere-5" and scene.name in bpy.data.scenes
    assert opened.render.engine == "RAYTRACE_EUVW"  # its Teaching panel in Properties > Render
    statement = bpy.data.texts["Exercise sphere-5"].as_string()
    assert "## Solution" not in statement and "0.625477" not in statement
    assert "Exercise sphere-5 solution" not in bpy.data.texts
    with bpy.context.temp_override(scene=opened):
        assert bpy.ops.raytrace.exercise_solution() == {"FINISHED"}
    assert "0.625477" in bpy.data.texts["Exercise sphere-5 solution"].as_string()


def test_the_panel_checks_answers_and_grades_a_text(registered):
    from raytrace_addon.blender.exercise import LAST

    scene = registered
    build_exercise(generate("sphere", 5), scene)
    answers = bpy.data.texts.new("answers.json")
    answers.from_string('{"d": [-6, 3, -1], "A": 46, "B": 9}')
    scene.raytrace.exercise_answers = answers.name
    assert bpy.ops.raytrace.exercise_check() == {"FINISHED"}
    assert any("first wrong: B = 9" in line for line in LAST[scene.name_full]["check"])
    answers.from_string("{not json")
    with pytest.raises(RuntimeError, match="'answers.json' is not JSON"):  # the operator's one-line report
        bpy.ops.raytrace.exercise_check()
    students = os.path.join(os.path.dirname(os.path.dirname(__file__)), "core", "students")
    student = bpy.data.texts.new("student.py")
    student.from_string(open(os.path.join(students, "unnormalised_lambert.py")).read().replace(
        "from correct import intersect, viewing_ray  # noqa: F401",
        open(os.path.join(students, "correct.py")).read().split("def lambert")[0]))
    scene.raytrace.exercise_student = student.name
    assert bpy.ops.raytrace.exercise_grade(use_text=True) == {"FINISHED"}
    grade_text = bpy.data.texts["Raytrace Grade"].as_string()
    assert "lambert: 3 of 5 cases right" in grade_text and "verdict: not yet right" in grade_text
    assert bpy.ops.raytrace.exercise_grade(filepath=os.path.join(students, "correct.py")) == {"FINISHED"}
    assert "verdict: all right" in bpy.data.texts["Raytrace Grade"].as_string()
