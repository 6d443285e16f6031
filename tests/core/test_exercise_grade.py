"""exercise grade: the issue's five student files get their verdicts; the limits hold; the
student's failures are verdicts, never ours. Each grade starts a checked child process
(workers.interpreter), so these take a few seconds each."""

import os
from pathlib import Path

import numpy as np

from raytrace_addon.__main__ import main
from raytrace_addon.core.exercises.cases import (intersect_cases, picture_scene, reference_intersect,
                                                  reference_viewing_ray, viewing_ray_cases)
from raytrace_addon.core.exercises.grade import grade, report
from raytrace_addon.core.reference import reference_render
from raytrace_addon.core.scene import SceneData, Settings
from raytrace_addon.core.shading import Lights, Materials
from raytrace_addon.core.spheres import Shapes

STUDENTS = Path(__file__).parent / "students"


def first_wrong(result, function):
    return next((r for r in result.results[function] if r.status != "right"), None)


def test_a_correct_student_passes_everything():
    result = grade(STUDENTS / "correct.py")
    assert result.passed and result.picture["differ"] == 0
    assert all(r.status == "right" for rs in result.results.values() for r in rs)
    assert "verdict: all right" in report(result)


def test_the_far_root_is_caught_at_the_lecture_ray_and_in_the_picture():
    result = grade(STUDENTS / "far_root.py")
    wrong = first_wrong(result, "intersect")
    assert (wrong.name, wrong.status) == ("practice 3: the lecture's ray of length 25", "wrong")
    assert abs(wrong.got - 0.867246) < 1e-6 and abs(wrong.expected - 0.252754) < 1e-6
    assert first_wrong(result, "viewing_ray") is None and first_wrong(result, "lambert") is None
    assert result.picture["differ"] > 0 and result.picture["errors"] == 0
    text = report(result)
    assert "t1 = 0.867246, t2 = 0.252754" in text  # explain's steps beside
    assert "verdict: not yet right" in text


def test_no_check_for_a_negative_D_fails_at_the_miss():
    result = grade(STUDENTS / "no_miss_check.py")
    wrong = first_wrong(result, "intersect")
    assert wrong.name == "practice 1, ray 1: a miss (D < 0)" and wrong.status == "error"
    assert "ValueError: math domain error (line 13 of the student's file)" in wrong.detail
    assert result.picture["errors"] > 0  # every missing ray fails in the picture


def test_an_unnormalised_n_in_lambert_is_caught():
    result = grade(STUDENTS / "unnormalised_lambert.py")
    wrong = first_wrong(result, "lambert")
    assert wrong.name == "n = 2 (p - c) of a sphere of radius 4" and wrong.status == "wrong"
    assert first_wrong(result, "intersect") is None and result.picture["differ"] > 0
    assert "n / |n| = [0, 0, 1]" in report(result)


def test_an_infinite_loop_is_stopped_at_its_time_limit_and_the_rest_is_graded():
    result = grade(STUDENTS / "infinite_loop.py", time_limit=1.0)
    wrong = first_wrong(result, "intersect")
    assert wrong.status == "stopped" and "no answer within the 1 s limit" in wrong.detail
    assert all(r.status == "stopped" for r in result.results["intersect"])
    assert first_wrong(result, "lambert") is None  # a fresh process for the next function
    assert not result.passed


def test_the_cpu_limit_ends_a_loop_the_wall_clock_would_not():
    result = grade(STUDENTS / "infinite_loop.py", time_limit=60.0, cpu_limit=1)
    assert "over its CPU time limit of 1 s" in first_wrong(result, "intersect").detail


def test_the_memory_limit_turns_a_huge_allocation_into_an_error_and_output_stays_out(capfd):
    result = grade(STUDENTS / "greedy.py", memory_limit=512 << 20)
    wrong = first_wrong(result, "lambert")
    assert wrong.status == "error" and "MemoryError" in wrong.detail
    assert first_wrong(result, "intersect") is None
    assert "the student talks" not in capfd.readouterr().out


def test_a_file_that_does_not_load_is_a_verdict(tmp_path):
    result = grade(STUDENTS / "broken.py")
    assert "SyntaxError" in result.load_failure and not result.passed
    (tmp_path / "top_loop.py").write_text("while True:\n    pass\n")
    result = grade(tmp_path / "top_loop.py")  # stopped at LOAD_LIMIT, 10 s
    assert "loading the file gave no answer within the 10 s limit" in result.load_failure
    (tmp_path / "partial.py").write_text("def lambert(kd, P, n, l):\n    return 0.0\n")
    result = grade(tmp_path / "partial.py")
    assert result.missing == ["viewing_ray", "intersect"] and result.picture is None
    assert "not defined: viewing_ray, intersect" in report(result)


def test_the_work_directory_is_temporary_and_removed(tmp_path):
    (tmp_path / "writer.py").write_text(
        (STUDENTS / "correct.py").read_text() + "\nimport os\nopen('left_behind.txt', 'w').write(os.getcwd())\n")
    result = grade(tmp_path / "writer.py")
    assert result.passed and not (tmp_path / "left_behind.txt").exists() and not Path("left_behind.txt").exists()


def test_a_student_reading_stdin_reads_nothing_of_the_grader(tmp_path):
    """stdin is the grader's pipe in the child until the student's file loads; then it reads as empty."""
    (tmp_path / "reader.py").write_text(
        "import sys\nassert sys.stdin.read() == ''\n" + (STUDENTS / "correct.py").read_text())
    assert grade(tmp_path / "reader.py").passed


def test_the_reference_is_the_lecture():
    """The grader's reference picture is core.reference's render of the same scene (Lambert, one sun,
    no shadows, float64), to 1e-12: textbook against robust roots differ far below that."""
    camera, spheres, kd, P, l = picture_scene()
    scene = SceneData(Shapes.spheres([c for c, _ in spheres], [R for _, R in spheres]), Materials(kd=kd),
                      Lights.from_list([{"kind": "SUN", "P": (P,) * 3, "direction": -l}]))
    want = reference_render(camera, scene, Settings(shadows=False, specular=False))
    from raytrace_addon.core.exercises.grade import _pipeline
    from raytrace_addon.core.exercises.cases import reference_lambert
    got, errors = _pipeline(camera, spheres, kd, P, l, lambda px: [reference_viewing_ray(camera, i, j) for i, j in px],
                            lambda calls: [reference_intersect(*c) for c in calls],
                            lambda calls: [reference_lambert(*c) for c in calls])
    assert not errors.any() and np.abs(got - want).max() <= 1e-12 and got.max() > 0.5
    assert [reference_intersect(*a) is None for _, a in intersect_cases()].count(True) == 2
    assert len(viewing_ray_cases()) == 6


def test_cli_grade(capsys):
    assert main(["exercise", "grade", str(STUDENTS / "correct.py")]) == 0
    assert "verdict: all right" in capsys.readouterr().out
    assert main(["exercise", "grade", str(STUDENTS / "far_root.py")]) == 4
    assert main(["exercise", "grade", "no-such-student.py"]) == 1
    err = capsys.readouterr().err
    assert "no such file" in err and "Traceback" not in err
    assert not os.path.exists("output.txt")
