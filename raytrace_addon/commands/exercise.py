"""python -m raytrace_addon exercise new KIND --seed N [--solution] [-o FILE.md] [--blend FILE.blend]
python -m raytrace_addon exercise check PROBLEM ANSWERS.json
python -m raytrace_addon exercise grade STUDENT.py [--time-limit S]

check and grade exit 0 when everything is right, 4 when something is wrong or missing (the
report says which). grade runs the student's code in a child process with limits; it is no
sandbox (docs/teaching.md).
"""

import json
import os
import re
import sys

from ..core.exercises import KINDS
from . import BLEND_FORMATS, CommandError, check_output, write_text

ACTIONS = {
    "new": "A new problem in the lecture's format (Markdown with LaTeX), the same for a seed on every machine.",
    "check": "A student's answers (JSON, by the lecture's names) checked to 4 significant digits.",
    "grade": "A student's viewing_ray, intersect and lambert run case by case and compared with the reference "
             "(and Blender's ray_cast, with bpy): not a sandbox, the code runs as you.",
}
NOT_ALL_RIGHT_EXIT = 4
_SPEC = re.compile(r"^(\w+)[-:](\d+)$")


def add_arguments(parser):
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    new = actions.add_parser("new", help=ACTIONS["new"], description=ACTIONS["new"])
    new.add_argument("kind", choices=KINDS, help="which of the lecture's practice problems")
    new.add_argument("--seed", type=int, required=True, help="which problem of the kind (a whole number >= 0)")
    new.add_argument("--solution", action="store_true", help="add the worked solution: explain's own steps")
    new.add_argument("-o", "--output", metavar="FILE.md", help="write the problem here instead of printing it")
    new.add_argument("--blend", metavar="FILE.blend",
                     help="also save the problem's scene to open in Blender, construction drawn (needs bpy)")

    check = actions.add_parser("check", help=ACTIONS["check"], description=ACTIONS["check"])
    check.add_argument("problem", metavar="PROBLEM",
                       help="the problem's Markdown file written by `exercise new`, or KIND-SEED (sphere-5)")
    check.add_argument("answers", metavar="ANSWERS.json", help="the answers, by the lecture's names")
    grade = actions.add_parser("grade", help=ACTIONS["grade"], description=ACTIONS["grade"])
    grade.add_argument("student", metavar="STUDENT.py", help="the student's file defining the lecture's functions")
    grade.add_argument("--time-limit", type=float, default=None, metavar="S",
                       help="seconds of wall-clock time a call may take before it is stopped (default 2)")


# What exercise new -o writes: the problem sheet in Markdown.
MARKDOWN_FORMATS = {".md": "Markdown", ".markdown": "Markdown", ".txt": "Markdown"}


def _write_text(path, text):
    write_text(path, text, MARKDOWN_FORMATS)


def save_exercise_blend(exercise, path):
    """The exercise's scenes as a .blend file (blender/exercise.py)."""
    from .explain import write_blend

    if not exercise.practices:
        raise CommandError(f"{exercise.name} has no scene to save: {exercise.reason}")

    def build(scene):
        from ..blender.exercise import build_exercise

        build_exercise(exercise, scene)

    write_blend(path, "saving an exercise's scene", build)


def run_new(args):
    from ..core.exercises import generate
    from ..core.exercises.sheet import markdown

    exercise = generate(args.kind, args.seed)
    text = markdown(exercise, solution=args.solution)
    # Both outputs refused before either is written.
    if args.output is not None:
        check_output(args.output, MARKDOWN_FORMATS)
    if args.blend is not None:
        check_output(args.blend, BLEND_FORMATS)
    if args.blend is not None:
        save_exercise_blend(exercise, args.blend)
    if args.output is not None:
        _write_text(args.output, text)
        print(f"wrote {args.output}" + (f" and {args.blend}" if args.blend else ""))
    else:
        sys.stdout.write(text)
    return 0


def _read(path, what):
    try:
        with open(path, encoding="utf-8") as handle:
            return handle.read()
    except FileNotFoundError:
        raise CommandError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise CommandError(f"cannot read {what} {path}: {getattr(error, 'strerror', None) or error}") from None


def problem_from(spec):
    """The Exercise a PROBLEM argument names: a file written by `exercise new`, or KIND-SEED."""
    from ..core.exercises import generate
    from ..core.exercises.sheet import problem_of

    match = _SPEC.match(spec)
    if match and not os.path.exists(spec):
        return generate(match.group(1), int(match.group(2)))
    found = problem_of(_read(spec, "the problem"))
    if found is None:
        raise CommandError(f"{spec} is not a problem written by `exercise new` (its tag line is missing)")
    return generate(*found)


def answers_from(path):
    text = _read(path, "the answers")
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise CommandError(f"{path} is not JSON: {error.msg} at line {error.lineno}, column {error.colno}") from None


def run_check(args):
    from ..core.exercises.answers import check_answers, report

    exercise = problem_from(args.problem)
    verdicts = check_answers(exercise, answers_from(args.answers))
    print(report(exercise, verdicts))
    return 0 if all(v.status == "right" for v in verdicts) else NOT_ALL_RIGHT_EXIT


def _blender_distances():
    """Blender's ray_cast for the intersect cases, when bpy is there (else None)."""
    try:
        import bpy  # noqa: F401
    except ImportError:
        return None
    from ..blender.exercise import ray_cast_distances

    return ray_cast_distances


def run_grade(args):
    from ..core.exercises.grade import grade, report
    from ..core.exercises.grading import TIME_LIMIT

    if not os.path.isfile(args.student):
        raise CommandError(f"{args.student}: no such file")
    time_limit = TIME_LIMIT if args.time_limit is None else args.time_limit
    if not time_limit > 0:
        raise CommandError("--time-limit must be more than 0 seconds")
    result = grade(args.student, _blender_distances(), time_limit=time_limit)
    print(report(result))
    return 0 if result.passed else NOT_ALL_RIGHT_EXIT


RUNS = {"new": run_new, "check": run_check, "grade": run_grade}


def run(args):
    try:
        return RUNS[args.action](args)
    except BrokenPipeError:  # the reader stopped early (| head): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
