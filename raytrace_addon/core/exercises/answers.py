"""A student's answers to a generated problem, checked by the lecture's names.

An answer is right when it agrees with the problem's to 4 significant digits: within
one unit of the 4th significant digit of the expected value (10^(floor(log10 m) - 3),
m the largest magnitude of its components, so 0.2527 and 0.2528 both pass for
0.252754, truncated or rounded), and within 1e-4 where the expected value is 0.
`null` (or "none") says there is none: no root, no hit, no frame. For the first
wrong answer the report says what it is computed from, the problem's inputs and
the student's own earlier answers, never a later step or the expected number.
"""

import math
from dataclasses import dataclass

from ..errors import UserError
from .problem import num
from .sheet import UNANSWERED

ZERO_TOLERANCE = 1e-4
ALIASES = {"P": "p"}  # the issue's and the lecture's slides' name for the hit point


class AnswerError(UserError):
    """An answer sheet that cannot be read (one line: what and where)."""


@dataclass(frozen=True)
class Verdict:
    name: str
    status: str  # "right", "wrong", "unanswered"
    given: object = None


def flatten(answers, prefix=""):
    """{"orthographic": {"e": ...}} -> {"orthographic.e": ...}; the sheet's own nesting."""
    flat = {}
    for key, value in answers.items():
        if isinstance(value, dict):
            flat.update(flatten(value, f"{prefix}{key}."))
        else:
            flat[ALIASES.get(f"{prefix}{key}", f"{prefix}{key}")] = value
    return flat


def parse_value(name, value):
    """A number, [x, y, z], None (null, "none") or UNANSWERED; AnswerError otherwise."""
    if value is None or (isinstance(value, str) and value.strip().lower() == "none"):
        return None
    if value == UNANSWERED:
        return UNANSWERED
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    if isinstance(value, list) and len(value) == 3 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in value):
        return [float(x) for x in value]
    raise AnswerError(f"answer {name!r} is {value!r}: give a number, a list [x, y, z] or null")


def tolerance(expected):
    values = expected if isinstance(expected, list) else [expected]
    m = max(abs(float(x)) for x in values)
    return ZERO_TOLERANCE if m == 0 else 10.0 ** (math.floor(math.log10(m)) - 3)


def agrees(given, expected):
    if expected is None or given is None:
        return given is None and expected is None
    if isinstance(expected, list) != isinstance(given, list):
        return False
    tol = tolerance(expected)
    pairs = zip(given, expected) if isinstance(expected, list) else [(given, expected)]
    # A small slack: the 4th digit of a value that sits on a unit's edge.
    return all(abs(g - float(e)) <= tol * (1 + 1e-9) for g, e in pairs)


def check_answers(exercise, answers):
    """Verdicts in the problem's order; AnswerError for a sheet that names what is not asked."""
    if not isinstance(answers, dict):
        raise AnswerError("the answers must be a JSON object: {\"A\": 3, ...}")
    flat = flatten(answers)
    known = {step.name for step in exercise.steps}
    unknown = sorted(set(flat) - known)
    if unknown:
        asked = ", ".join(step.name for step in exercise.steps)
        raise AnswerError(f"{exercise.name} asks for {asked}; not for {', '.join(unknown)}")
    verdicts = []
    for step in exercise.steps:
        given = parse_value(step.name, flat.get(step.name, UNANSWERED))
        if given is UNANSWERED:
            verdicts.append(Verdict(step.name, "unanswered"))
        else:
            verdicts.append(Verdict(step.name, "right" if agrees(given, step.value) else "wrong", given))
    return verdicts


def _source(exercise, name, verdicts):
    """One input of a step as the report may show it: given, or the student's own earlier answer."""
    if name in exercise.inputs:
        return f"{name} = {num(exercise.inputs[name])} (given)"
    verdict = next(v for v in verdicts if v.name == name)
    if verdict.status == "unanswered":
        return f"{name} (not answered)"
    return f"{name} = {num(verdict.given)} (your answer, {verdict.status})"


def first_wrong_hint(exercise, verdicts):
    """What the first wrong answer is computed from, or None when none is wrong."""
    wrong = next((v for v in verdicts if v.status == "wrong"), None)
    if wrong is None:
        return None
    step = exercise.step(wrong.name)
    sources = "; ".join(_source(exercise, name, verdicts) for name in step.uses)
    return f"first wrong: {step.name} = {num(wrong.given)}. It is computed as {step.formula}, from {sources}."


def report(exercise, verdicts):
    right = sum(v.status == "right" for v in verdicts)
    lines = [f"{exercise.name}: {right} of {len(verdicts)} right (to 4 significant digits)"]
    width = max(len(v.name) for v in verdicts)
    lines += [f"  {v.name:<{width}}  {v.status}" for v in verdicts]
    hint = first_wrong_hint(exercise, verdicts)
    if hint:
        lines.append(hint)
    return "\n".join(lines)
