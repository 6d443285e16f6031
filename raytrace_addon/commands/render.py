"""python -m raytrace_addon render [FILE.blend] -o OUT.png

With a file, the file is opened by the bpy module and traced with trace_scene,
using the scene.raytrace settings saved in it. Without one, the built-in demo
scene is built as a Blender scene (blender/demo.py) and traced the same way;
without bpy, core.demo's arrays go through the numpy core alone.
"""

import importlib.util
import sys

from ..core.errors import UserError
from . import CommandError, addon_registered, check_output, open_blend

DEMO_SAMPLES = 2


def add_arguments(parser):
    parser.add_argument("blend", nargs="?", help="a .blend file; without one, the built-in demo scene")
    parser.add_argument("-o", "--output", required=True, help="the image file to write (PNG, sRGB)")
    parser.add_argument("--samples", type=int,
                        help=f"k for k x k samples per pixel (default: the file's setting; {DEMO_SAMPLES} for the demo)")
    parser.add_argument("--resolution", type=int, nargs=2, metavar=("NX", "NY"),
                        help="raster size (default: the file's render resolution; 640 360 for the demo)")


def render_demo(args):
    nx, ny = args.resolution or (640, 360)
    samples = DEMO_SAMPLES if args.samples is None else args.samples
    if importlib.util.find_spec("bpy") is None:
        from ..core import SRGB8, Settings, render
        from ..core.demo import demo_camera, demo_scene

        print("raytrace_addon render: no bpy module: the demo scene through the numpy core alone", file=sys.stderr)
        return render(demo_camera(nx, ny), demo_scene(), Settings(samples=samples), encoding=SRGB8).rgba8
    from ..blender.demo import build_demo_scene

    return trace_with_addon(build_demo_scene(nx, ny), {"samples": samples}, "demo scene")


def render_blend(args):
    scene = open_blend(args.blend, "rendering a .blend file", args.resolution)
    settings = {} if args.samples is None else {"samples": args.samples}
    return trace_with_addon(scene, settings, args.blend)


def trace_with_addon(scene, settings, label):
    """trace_scene's 8-bit sRGB colour (no passes: a PNG needs none), the add-on registered meanwhile;
    skipped objects named on stderr."""
    from ..blender.api import trace_scene
    from ..core import SRGB8
    from ..blender.engine import skipped_message

    try:
        with addon_registered():
            result = trace_scene(scene, outputs=(), encoding=SRGB8, **settings)
    except UserError as error:
        raise CommandError(f"{label}: {error}") from None
    if result.skipped:
        print(f"raytrace_addon render: {skipped_message(result.skipped)}", file=sys.stderr)
    return result.rgba8


def run(args):
    from ..core.image import png_bytes

    try:
        check_output(args.output)
        if args.samples is not None and args.samples < 1:
            raise CommandError("--samples must be at least 1")
        if args.resolution and min(args.resolution) < 1:
            raise CommandError("--resolution needs two positive numbers")
        # 8-bit sRGB bytes, encoded tile by tile as the frame is traced: never the float frame.
        rgba8 = render_demo(args) if args.blend is None else render_blend(args)
        try:
            with open(args.output, "wb") as handle:
                handle.write(png_bytes(rgba8[::-1]))  # the film's row 0 is the bottom, a PNG's first row its top
        except OSError as error:
            raise CommandError(f"cannot write {args.output}: {error.strerror}") from None
    except CommandError as error:
        print(f"raytrace_addon render: {error}", file=sys.stderr)
        return 1
    print(f"wrote {args.output}")
    return 0
