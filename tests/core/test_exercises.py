"""Generated exercises: every answer passes the independent exact check, the check catches
a wrong answer, degenerate seeds come early, inputs stay in their ranges, and a few seeds'
problems are golden files (the same text on every machine: Python's random only)."""

import dataclasses
import json
import math
from fractions import Fraction
from pathlib import Path

import pytest

from raytrace_addon.__main__ import main
from raytrace_addon.core.exercises import DEGENERATE, KINDS, VARIANTS, generate
from raytrace_addon.core.exercises.exact import check_exercise
from raytrace_addon.core.exercises.problem import COORDINATE, DISTANCES, KD, POWERS, RADII, RASTER, WINDOW
from raytrace_addon.core.exercises.sheet import markdown

GOLDEN = Path(__file__).parent / "exercise_golden"
GOLDEN_CASES = [("frame", 0, False), ("frame", 2, True), ("plane", 3, True), ("sphere", 5, True),
                ("sphere", 1, False), ("projection", 1, True)]


@pytest.mark.parametrize("kind", KINDS)
def test_100_seeds_of_every_kind_pass_the_exact_check(kind):
    for seed in range(100):
        exercise = generate(kind, seed)
        assert check_exercise(exercise) == [], (kind, seed)


def wrong(value):
    """A value off by 1 % (a vector in its first component), a number for none, none for a number."""
    if value is None:
        return 1.0
    if isinstance(value, list):
        return [value[0] + 0.01 * max(1.0, *map(abs, value))] + value[1:]
    return value + 0.01 * max(1.0, abs(value))


def with_answer(exercise, name, value):
    steps = tuple(dataclasses.replace(s, value=value) if s.name == name else s for s in exercise.steps)
    return dataclasses.replace(exercise, steps=steps)


@pytest.mark.parametrize("kind", KINDS)
def test_the_exact_check_names_each_wrong_answer(kind):
    """Every seed of the first 10 (every variant), every answer changed in turn: that answer fails."""
    for seed in range(10):
        exercise = generate(kind, seed)
        for step in exercise.steps:
            failures = check_exercise(with_answer(exercise, step.name, wrong(step.value)))
            assert step.name in [name for name, *_ in failures], (kind, seed, step.name)


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_has_a_degenerate_seed_among_the_first_10(kind):
    variants = {generate(kind, seed).variant for seed in range(10)}
    assert variants == set(VARIANTS[kind]) and variants & DEGENERATE


def test_the_degenerate_answers_say_there_is_none():
    frame = generate("frame", 2)
    assert frame.variant == "parallel" and frame.answers() == {"w": None, "u": None, "v": None}
    assert "parallel to the view direction" in frame.reason and frame.practices == ()
    miss = generate("sphere", 1)
    assert miss.variant == "miss" and miss.step("D").value < 0 and miss.step("t1").value is None
    tangent = generate("sphere", 3)
    assert tangent.step("D").value == 0 and tangent.step("t1").value == tangent.step("t2").value
    inside = generate("sphere", 5)
    assert inside.step("C").value < 0 and inside.step("t2").value < 0 < inside.step("t1").value
    behind = generate("sphere", 7)
    assert behind.step("t1").value < 0 and behind.step("p").value is None and behind.step("L").value == 0


def _integers(vector, limit):
    return all(isinstance(x, int) and -limit <= x <= limit for x in vector)


def inputs_in_range(kind, inputs):
    """The ranges the package docstring states."""
    checks = []
    for name, value in inputs.items():
        if name in ("l", "r", "b", "t") and not isinstance(value, list):
            checks.append(isinstance(value, int) and -WINDOW <= value <= WINDOW)
        elif name == "l":  # the light's direction: rational, unit length exactly
            checks.append(sum(Fraction(x) ** 2 for x in value) == 1 and all(abs(x) <= 1 for x in value))
        elif isinstance(value, list):
            checks.append(_integers(value, COORDINATE))
        elif name == "R":
            checks.append(RADII[0] <= value <= RADII[1])
        elif name in ("nx", "ny"):
            checks.append(RASTER[0] <= value <= RASTER[1])
        elif name == "d":
            checks.append(DISTANCES[0] <= value <= DISTANCES[1])
        elif name == "kd":
            checks.append(value in KD)
        elif name == "P":
            checks.append(value in POWERS)
        elif name in ("i", "j"):
            checks.append(0 <= value < inputs["nx" if name == "i" else "ny"])
        else:
            checks.append(False)  # an input this test does not know
    if "r" in inputs:
        for low, high, n in (("l", "r", "nx"), ("b", "t", "ny")):
            checks.append((inputs[high] - inputs[low]) / inputs[n] in (1, 2))  # u, v end in .5 or .0
    return all(checks)


@pytest.mark.parametrize("kind", KINDS)
def test_no_input_outside_the_stated_ranges(kind):
    for seed in range(100):
        inputs = generate(kind, seed).inputs
        assert inputs_in_range(kind, inputs), (kind, seed, inputs)


def test_the_range_test_can_fail():
    inputs = dict(generate("sphere", 0).inputs)
    assert inputs_in_range("sphere", inputs)
    assert not inputs_in_range("sphere", {**inputs, "c": [21, 0, 0]})
    assert not inputs_in_range("sphere", {**inputs, "R": 9})


@pytest.mark.parametrize("kind, seed, solution", GOLDEN_CASES)
def test_golden_problems(kind, seed, solution):
    """The same seed gives the same problem, word for word (python -m ... exercise new wrote these)."""
    name = f"{kind}-{seed}{'-solution' if solution else ''}.md"
    assert markdown(generate(kind, seed), solution=solution) == (GOLDEN / name).read_text(encoding="utf-8")


def test_cli_new_prints_writes_and_refuses_in_one_line(tmp_path, capsys):
    assert main(["exercise", "new", "sphere", "--seed", "5"]) == 0
    out = capsys.readouterr().out
    assert out == markdown(generate("sphere", 5)) and "## Solution" not in out
    path = tmp_path / "sphere-5.md"
    assert main(["exercise", "new", "sphere", "--seed", "5", "--solution", "-o", str(path)]) == 0
    assert path.read_text(encoding="utf-8") == markdown(generate("sphere", 5), solution=True)
    for argv, message in ((["exercise", "new", "sphere", "--seed", "-3"], "whole number >= 0"),
                          (["exercise", "new", "sphere", "--seed", "1", "-o", str(tmp_path / "no" / "x.md")],
                           "does not exist")):
        assert main(argv) == 1
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    blend = tmp_path / "sphere-1.blend"
    assert main(["exercise", "new", "sphere", "--seed", "1", "-o", str(tmp_path / "x.png"), "--blend", str(blend)]) == 1
    assert not blend.exists()  # the sheet's name is refused before the scene is written
    capsys.readouterr()
    assert main(["exercise", "new", "frame", "--seed", "2", "--blend", str(tmp_path / "f.blend")]) == 1
    assert "no scene to save" in capsys.readouterr().err and not (tmp_path / "f.blend").exists()


def test_the_answer_template_names_every_step():
    exercise = generate("projection", 0)
    sheet = json.loads(markdown(exercise).split("```json\n")[1].split("```")[0])
    assert set(sheet) == {"u", "v", "orthographic", "perspective"}
    assert set(sheet["perspective"]) == {"e", "d", "A", "B", "C", "D", "t", "p"}
    assert not math.isnan(exercise.step("perspective.A").value)
