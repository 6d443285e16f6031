"""python -m raytrace_addon [--debug] render | verify | bench | explain | exercise

Every failure is one line on stderr. Exit status: 0 done; 1 the input or a
setting cannot be used (the line says why); 2 the command line itself is wrong;
3 verify found a genuine mismatch; 4 exercise check found an answer wrong or missing; 70 a bug in raytrace_addon (the line says
"internal error"; --debug, or RAYTRACE_DEBUG=1, adds the traceback to report);
130 interrupted (Ctrl-C).
"""

import argparse
import importlib
import os
import sys
import traceback

from .core.errors import UserError, internal_error_message

# Subcommand -> module in raytrace_addon.commands with add_arguments(parser) and run(args) -> int.
COMMANDS = {
    "render": "Render a .blend file (or the built-in demo scene) to an image file.",
    "explain": "The lecture's solution steps for one pixel or ray, with the scene's numbers.",
    "verify": "Check every ray of a .blend file's scene (or the demo) against Blender's own ray_cast.",
    "bench": "Time our tracer against Blender's renderers and measure its error (needs bpy).",
    "exercise": "New problems in the lecture's format, a student's answers checked, a student's code graded.",
}

USAGE_EXIT = 2
INTERNAL_EXIT = 70  # EX_SOFTWARE of sysexits.h
INTERRUPTED_EXIT = 130


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a wrong command line is one line (what is wrong, and where help is), exit 2."""

    def error(self, message):
        self.exit(USAGE_EXIT, f"{self.prog}: {message} (see {self.prog} --help)\n")


def main(argv=None):
    parser = OneLineParser(prog="python -m raytrace_addon", description=__doc__,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--debug", action="store_true",
                        help="on an internal error, print the traceback too (also: RAYTRACE_DEBUG=1)")
    sub = parser.add_subparsers(dest="command", required=True)
    modules = {}
    for name, summary in COMMANDS.items():
        module = importlib.import_module(f"raytrace_addon.commands.{name}")
        command_parser = sub.add_parser(name, help=summary, description=summary)
        module.add_arguments(command_parser)
        modules[name] = module
    args = parser.parse_args(argv)
    prefix = f"raytrace_addon {args.command}"
    try:
        return modules[args.command].run(args)
    except UserError as error:
        print(f"{prefix}: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{prefix}: interrupted", file=sys.stderr)
        return INTERRUPTED_EXIT
    except Exception as error:
        debug = args.debug or os.environ.get("RAYTRACE_DEBUG") == "1"
        if debug:
            traceback.print_exc()
        how = "" if debug else "; python -m raytrace_addon --debug ... shows the traceback"
        print(f"{prefix}: {internal_error_message(error)}{how}", file=sys.stderr)
        return INTERNAL_EXIT

if __name__ == "__main__":
    sys.exit(main())
