"""exercise check: a right sheet passes, a wrong answer is named first with what it is
computed from, and nothing later is given away."""

import json

import pytest

from raytrace_addon.__main__ import main
from raytrace_addon.core.exercises import KINDS, generate
from raytrace_addon.core.exercises.answers import AnswerError, check_answers, first_wrong_hint, report
from raytrace_addon.core.exercises.problem import num
from test_exercises import wrong

SEEDS = range(10)  # every variant of every kind


def rounded(value, digits=4):
    """What a student writes: each number to 4 significant digits."""
    if value is None:
        return None
    if isinstance(value, list):
        return [rounded(x, digits) for x in value]
    return float(f"{value:.{digits}g}")


def sheet(exercise, **changes):
    """The answers as nested JSON, like the template, with some changed."""
    answers = {}
    for step in exercise.steps:
        *sections, name = step.name.split(".")
        target = answers
        for section in sections:
            target = target.setdefault(section, {})
        target[name] = changes.get(step.name, rounded(step.value))
    return answers


@pytest.mark.parametrize("kind", KINDS)
def test_a_right_sheet_passes(kind):
    for seed in SEEDS:
        exercise = generate(kind, seed)
        verdicts = check_answers(exercise, sheet(exercise))
        assert [v.status for v in verdicts] == ["right"] * len(exercise.steps), (kind, seed)
        assert first_wrong_hint(exercise, verdicts) is None


@pytest.mark.parametrize("kind", KINDS)
def test_each_quantity_perturbed_in_turn_is_named_first(kind):
    for seed in SEEDS:
        exercise = generate(kind, seed)
        for number, step in enumerate(exercise.steps):
            verdicts = check_answers(exercise, sheet(exercise, **{step.name: wrong(rounded(step.value))}))
            assert [v.name for v in verdicts if v.status != "right"] == [step.name], (kind, seed, step.name)
            hint = first_wrong_hint(exercise, verdicts)
            assert hint.startswith(f"first wrong: {step.name} = "), hint
            # Nothing later is shown, nor the expected value itself (unless it is a given: d = -W).
            givens = {num(value) for value in exercise.inputs.values()}
            for later in exercise.steps[number:]:
                shown = num(later.value)
                if len(shown) >= 5 and later.value is not None and shown not in givens:
                    assert shown not in hint, (kind, seed, step.name, later.name, hint)


def test_the_hint_names_what_the_answer_is_computed_from():
    exercise = generate("sphere", 5)
    verdicts = check_answers(exercise, sheet(exercise, B=9.0))
    hint = first_wrong_hint(exercise, verdicts)
    assert "B = 2 d . (e - c)" in hint and "d = [-6, 3, -1] (your answer, right)" in hint
    assert "c = [-1, -3, -1] (given)" in hint
    verdicts = check_answers(exercise, {"B": 9.0})
    assert "d (not answered)" in first_wrong_hint(exercise, verdicts)
    assert report(exercise, verdicts).splitlines()[0] == "sphere-5: 0 of 10 right (to 4 significant digits)"


def test_four_significant_digits():
    exercise = generate("sphere", 5)  # t1 = 0.625477, L = 0.883155
    for t1, status in ((0.6255, "right"), (0.6254, "right"), (0.6253, "wrong"), (0.63, "wrong")):
        verdict = check_answers(exercise, {"t1": t1})[5]
        assert (verdict.name, verdict.status) == ("t1", status), t1
    assert check_answers(exercise, {"t1": None})[5].status == "wrong"
    miss = generate("sphere", 1)
    assert check_answers(miss, {"t1": "none", "L": 0})[5].status == "right"
    assert check_answers(miss, {"t1": 0.0})[5].status == "wrong"


@pytest.mark.parametrize("answers, message", [
    ({"Q": 1}, "not for Q"),
    ({"A": "three"}, "give a number"),
    ({"d": [1, 2]}, "give a number"),
    ([1, 2], "must be a JSON object"),
])
def test_unreadable_sheets_are_refused(answers, message):
    with pytest.raises(AnswerError, match=message):
        check_answers(generate("sphere", 5), answers)


def test_cli_check(tmp_path, capsys):
    exercise = generate("projection", 1)
    problem = tmp_path / "projection-1.md"
    assert main(["exercise", "new", "projection", "--seed", "1", "-o", str(problem)]) == 0
    answers = tmp_path / "answers.json"
    answers.write_text(json.dumps(sheet(exercise)))
    capsys.readouterr()
    assert main(["exercise", "check", str(problem), str(answers)]) == 0
    assert "18 of 18 right" in capsys.readouterr().out
    wrong = exercise.step("perspective.B").value
    answers.write_text(json.dumps(sheet(exercise, **{"perspective.B": wrong + 1})))
    assert main(["exercise", "check", "projection-1", str(answers)]) == 4
    assert "first wrong: perspective.B" in capsys.readouterr().out
    answers.write_text("{\"u\": 1,")
    for argv, message in ((["exercise", "check", str(problem), str(answers)], "is not JSON"),
                          (["exercise", "check", str(tmp_path / "none.md"), str(answers)], "no such file"),
                          (["exercise", "check", str(answers), str(answers)], "not a problem written by")):
        assert main(argv) == 1
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
