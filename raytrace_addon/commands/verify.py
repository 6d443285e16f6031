"""python -m raytrace_addon verify [FILE.blend] [--json OUT.json]

Traces the file's scene (without a file: the demo scene, built in Blender) and
re-casts every ray with Blender's own scene.ray_cast. Prints the report; exit
status 0 when nothing disagrees beyond what the meshes and float32 explain,
3 on any genuine mismatch, 1 when the input is unusable.
"""

import sys

from ..core.errors import UserError
from . import JSON_FORMATS, CommandError, addon_registered, check_output, open_blend, require_bpy, write_text

GENUINE_EXIT = 3


def add_arguments(parser):
    parser.add_argument("blend", nargs="?", help="a .blend file; without one, the built-in demo scene")
    parser.add_argument("--json", metavar="OUT.json", help="also write the report as JSON")
    parser.add_argument("--max-rays", type=int, help="check this many pixels, stratified (default: every pixel)")
    parser.add_argument("--samples", type=int, help="k for k x k samples per pixel of our trace (default: the file's)")
    parser.add_argument("--precision", choices=("float64", "float32"), help="our tracer's precision (default: the file's)")
    parser.add_argument("--method", choices=("robust", "textbook"), help="our root finding (default: the file's)")
    parser.add_argument("--resolution", type=int, nargs=2, metavar=("NX", "NY"),
                        help="raster size (default: the file's render resolution; 320 180 for the demo)")


def open_scene(args):
    if args.blend is None:
        require_bpy("verifying")
        from ..blender.demo import build_demo_scene

        nx, ny = args.resolution or (320, 180)
        return build_demo_scene(nx, ny)
    return open_blend(args.blend, "verifying", args.resolution)


def check_arguments(args):
    if args.json:
        check_output(args.json, JSON_FORMATS, inputs=(args.blend,))
    if args.max_rays is not None and args.max_rays < 1:
        raise CommandError("--max-rays must be at least 1")
    if args.samples is not None and args.samples < 1:
        raise CommandError("--samples must be at least 1")
    if args.resolution and min(args.resolution) < 1:
        raise CommandError("--resolution needs two positive numbers")


def verify(args):
    scene = open_scene(args)
    from ..blender.verify import verify_scene

    settings = {key: value for key, value in (
        ("samples", args.samples), ("dtype", args.precision), ("method", args.method)) if value is not None}
    try:
        with addon_registered():
            return verify_scene(scene, max_rays=args.max_rays, image_name=None, **settings)
    except UserError as error:
        raise CommandError(f"{args.blend or 'demo scene'}: {error}") from None


def run(args):
    try:
        check_arguments(args)
        report = verify(args)
        print("\n".join(report.summary()))
        if args.json:
            write_text(args.json, report.to_json(indent=1), JSON_FORMATS, inputs=(args.blend,))
    except CommandError as error:
        print(f"raytrace_addon verify: {error}", file=sys.stderr)
        return 1
    return 0 if report.ok else GENUINE_EXIT
