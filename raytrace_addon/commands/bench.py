"""python -m raytrace_addon bench [--quick] [-o DIR] [--docs DIR [--readme README.md]] [--from RESULTS.json]"""

import importlib.util
import json
import os
import sys

from ..core.errors import UserError
from . import CommandError

NOT_SHIPPED = ("the benchmark (raytrace_addon/bench) is a developer tool, not part of the extension: "
               "run it from a clone of the repository")


def add_arguments(parser):
    parser.add_argument("--quick", action="store_true",
                        help="10 to 20 seconds: small rasters, every family once, five configurations")
    parser.add_argument("-o", "--output", default="bench_out", help="folder for results.md, results.json, chart.png")
    parser.add_argument("--docs", metavar="DIR", help="also write DIR/bench.md and DIR/bench.png (e.g. docs)")
    parser.add_argument("--readme", metavar="FILE",
                        help="with --docs: also rewrite FILE's bench results section (e.g. README.md)")
    parser.add_argument("--from", dest="source", metavar="RESULTS.json",
                        help="measure nothing: write the outputs again from an earlier run's results.json")


def run(args):
    try:
        # The add-on never needs the benchmark; only this command looks for it (the zip leaves it out).
        if importlib.util.find_spec("..bench", __package__) is None:
            raise CommandError(NOT_SHIPPED)
        if os.path.lexists(args.output) and not os.path.isdir(args.output):
            raise CommandError(f"-o {args.output}: not a folder (bench writes results.md, results.json "
                               "and chart.png into a folder)")
        if args.docs and not os.path.isdir(args.docs):
            raise CommandError(f"--docs {args.docs}: no such folder")
        if args.readme:
            if not args.docs:
                raise CommandError("--readme needs --docs (the README shows the chart from there)")
            check_readme(args.readme)
        if args.source:
            from ..bench import runner

            results = rewrite(runner, args)
        else:
            try:
                import bpy  # noqa: F401
            except ImportError as error:
                raise CommandError(f"the benchmark needs bpy (Blender as a module, or run it inside Blender): {error}")
            from ..bench import runner

            results = runner.run(runner.QUICK if args.quick else runner.FULL, args.output, args.docs, args.readme)
    except CommandError as error:
        print(f"raytrace_addon bench: {error}", file=sys.stderr)
        return 1
    for target in results["targets"]:
        met = {True: "met", False: "NOT MET", None: "not measured"}[target["met"]]
        print(f"  {met:12} {target['target']}: {target['measured']}")
    print(f"wrote {os.path.abspath(args.output)}")
    return 0


def check_readme(path):
    """Fail before measuring, not after the whole run, if the README cannot take the results."""
    from ..bench import report

    try:
        with open(path) as readme:
            report.replace_readme_section(readme.read(), "")
    except OSError as error:
        raise CommandError(f"--readme {path}: {error.strerror}")
    except ValueError as error:
        raise CommandError(f"--readme {path}: {error}")


# What a results.json of a bench run holds at its top level, and of what type.
RESULT_KEYS = {"mode": str, "runs": int, "machine": dict, "rows": list, "hard_case_errors": dict,
               "verify": dict, "memory": dict, "targets": list, "notes": list}


def read_results(path):
    """The results of an earlier run from `path` (a results.json), checked, before anything is written."""
    if not os.path.isfile(path):
        raise CommandError(f"--from {path}: no such file")
    try:
        with open(path, encoding="utf-8") as source:
            results = json.load(source)
    except (ValueError, UnicodeDecodeError) as error:  # JSONDecodeError is a ValueError
        raise CommandError(f"--from {path}: not JSON ({error})") from None
    except OSError as error:
        raise CommandError(f"--from {path}: {error.strerror}") from None
    wrong = [key for key, kind in RESULT_KEYS.items()
             if not isinstance(results, dict) or not isinstance(results.get(key), kind)]
    if wrong:
        raise CommandError(f"--from {path}: not the results.json of a bench run "
                           f"(no {', '.join(wrong[:3])}{' ...' if len(wrong) > 3 else ''})")
    return results


def rewrite(runner, args):
    """runner.rewrite of --from's results; results whose rows or targets are not a bench run's
    (found as the report is made, before any file is written but results.json) are refused."""
    results = read_results(args.source)
    try:
        runner.rewrite(results, args.output, args.docs, args.readme)
        for target in results["targets"]:
            target["target"], target["measured"], bool(target["met"] in (True, False, None))
    except UserError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as error:
        raise CommandError(f"--from {args.source}: not the results.json of a bench run "
                           f"({type(error).__name__}: {' '.join(str(error).split())})") from None
    return results
