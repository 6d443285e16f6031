"""A problem as Markdown (LaTeX between $...$): the statement, what is given, an answer
sheet to fill in, and on request the solution, which is explain's own steps."""

import json
import re
from fractions import Fraction

from ..explain import format_explanation
from .problem import num

TAG = "<!-- raytrace_addon exercise {kind} {seed} -->"
TAG_PATTERN = re.compile(r"<!-- raytrace_addon exercise (\w+) (\d+) -->")
UNANSWERED = "?"

_TITLES = {
    "frame": "The camera frame from a view direction and an up vector",
    "plane": "The image plane and a pixel's position on it",
    "sphere": "A ray meets a sphere: the roots and the Lambert shading",
    "projection": "One pixel, orthographic and perspective",
}


def _latex(value):
    if isinstance(value, Fraction) and value.denominator != 1:
        return f"\\frac{{{value.numerator}}}{{{value.denominator}}}"
    if isinstance(value, list):
        return "[" + ", ".join(_latex(x) for x in value) + "]"
    return num(value)


def answer_template(exercise):
    """The answer sheet as JSON: the lecture's names, nested by section ("orthographic.e")."""
    sheet = {}
    for step in exercise.steps:
        *sections, name = step.name.split(".")
        target = sheet
        for section in sections:
            target = target.setdefault(section, {})
        target[name] = UNANSWERED
    return json.dumps(sheet, indent=1)


_SYMBOLS = {"kd": "k_d", "nx": "n_x", "ny": "n_y"}


def _symbol(name, value):
    if name in _SYMBOLS:
        return _SYMBOLS[name]
    return f"\\mathbf{{{name}}}" if isinstance(value, list) else name


def _given(exercise):
    rows = ["| given | value |", "|---|---|"]
    rows += [f"| ${_symbol(name, value)}$ | ${_latex(value)}$ |" for name, value in exercise.inputs.items()]
    return rows


def solution_lines(exercise):
    """The answers (name, formula, value) and explain's steps for each of the problem's rays."""
    lines = ["## Solution", "", "| answer | from | value |", "|---|---|---|"]
    lines += [f"| `{s.name}` | {s.formula} | {num(s.value)} |" for s in exercise.steps]
    if exercise.reason:
        lines += ["", f"There is no camera frame: {exercise.reason}."]
    for practice, explanation in zip(exercise.practices, exercise.explanations):
        lines += ["", f"explain's steps ({practice.name}):", "", "```", format_explanation(explanation), "```"]
    return lines


def markdown(exercise, solution=False):
    lines = [
        f"# Exercise {exercise.name}: {_TITLES[exercise.kind]}",
        TAG.format(kind=exercise.kind, seed=exercise.seed),
        "",
        exercise.statement,
        "",
        *_given(exercise),
        "",
        "## Your answers",
        "",
        "Replace each `\"?\"` by your number (a vector as `[x, y, z]`; `null` where there is none: no",
        "root, no hit, no frame) and check them, 4 significant digits, with",
        f"`python -m raytrace_addon exercise check {exercise.name}.md answers.json`:",
        "",
        "```json",
        answer_template(exercise),
        "```",
    ]
    if solution:
        lines += ["", *solution_lines(exercise)]
    return "\n".join(lines) + "\n"


def problem_of(text):
    """(kind, seed) of a problem written by markdown(), or None."""
    match = TAG_PATTERN.search(text)
    return (match.group(1), int(match.group(2))) if match else None
