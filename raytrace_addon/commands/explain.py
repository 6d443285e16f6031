"""python -m raytrace_addon explain [FILE.blend] (--pixel I J | --ray ORIGIN END | --demo NAME [--save FILE.blend])"""

import json
import math
import os
import sys

from ..core.errors import UserError
from ..core.practice import PRACTICE_NAMES as DEMOS
from . import BLEND_FORMATS, CommandError, atomic_output, blender_quiet, check_output, open_blend, require_bpy


def add_arguments(parser):
    parser.add_argument("blend", nargs="?", help="a .blend file; without one, the built-in demo scene (or --demo)")
    parser.add_argument("--pixel", type=int, nargs=2, metavar=("I", "J"),
                        help="the pixel to explain: column I from the left, row J from the bottom")
    parser.add_argument("--ray", type=float, nargs=6, metavar=("OX", "OY", "OZ", "SX", "SY", "SZ"),
                        help="a ray given by its origin e and end point s, p = e + t (s - e)")
    parser.add_argument("--demo", choices=DEMOS, help="one of the lecture's practice problems or the textbook's exercises")
    parser.add_argument("--save", metavar="FILE.blend",
                        help="with --demo: also write the problem as a .blend file, construction drawn (needs bpy)")
    parser.add_argument("--resolution", type=int, nargs=2, metavar=("NX", "NY"),
                        help="raster of the built-in demo scene (default 640 x 360)")
    # Settings left out keep the .blend file's saved ones (core defaults elsewhere).
    parser.add_argument("--samples", type=int, help="k for k x k samples per pixel (default 1)")
    parser.add_argument("--method", choices=("robust", "textbook"),
                        help="how the renderer finds roots (the shown A, B, C, D, t1, t2 are always the lecture's)")
    parser.add_argument("--precision", choices=("float64", "float32"), help="float type of the tracer (default float64)")
    parser.add_argument("--no-shadows", action="store_true", help="trace without shadow rays")
    parser.add_argument("--json", action="store_true", help="print the steps as JSON instead of text")


def _settings(args):
    """core.Settings keys of the options given."""
    if args.samples is not None and args.samples < 1:
        raise CommandError("--samples must be at least 1")
    given = {"samples": args.samples, "method": args.method, "dtype": args.precision,
             "shadows": False if args.no_shadows else None}
    return {key: value for key, value in given.items() if value is not None}


def _ray(values):
    return values[:3], values[3:]


def _core_explanations(camera, scene, args, settings, ray_length=1.0, notes=()):
    from ..core.explain import explain_pixel, explain_ray

    if args.ray is not None:
        origin, end = _ray(args.ray)
        return [explain_ray(scene, origin, end, settings, camera=camera, notes=notes)]
    i, j = args.pixel
    if not (0 <= i < camera.nx and 0 <= j < camera.ny):
        raise CommandError(f"pixel ({i}, {j}) is outside the {camera.nx} x {camera.ny} raster")
    return [explain_pixel(camera, scene, i, j, settings, ray_length=ray_length, notes=notes)]


def demo_explanations(args, settings):
    from ..core.practice import explain_practice, practice

    problem = practice(args.demo)
    header = f"{problem.name}: {problem.statement}"
    if args.pixel is None and args.ray is None:
        return header, explain_practice(problem, settings)
    return header, _core_explanations(problem.camera, problem.scene, args, settings, problem.ray_length, problem.notes)


def save_practice(name, path):
    """Write practice problem `name` as a .blend file with its construction."""
    from ..core.practice import practice

    def build(scene):
        from ..blender.practice import build_practice

        scene.name = name
        build_practice(practice(name), scene)

    write_blend(path, "saving a practice problem", build)


def write_blend(path, purpose, build):
    """A new .blend file at `path` whose empty scene build(scene) fills (needs bpy)."""
    check_output(path, BLEND_FORMATS)
    bpy = require_bpy(purpose)
    with blender_quiet():
        bpy.ops.wm.read_homefile(use_empty=True)
    build(bpy.context.scene)
    with atomic_output(path, BLEND_FORMATS) as temp:
        save_blend(bpy, temp, path)


def save_blend(bpy, temp, shown_name):
    """Save the open file as a copy into `temp`. The empty temporary file goes first: Blender would
    keep it as a backup (temp.blend1) beside it."""
    os.unlink(temp)
    try:
        with blender_quiet():
            bpy.ops.wm.save_as_mainfile(filepath=temp, copy=True)
    except RuntimeError as error:
        raise CommandError(f"cannot write {shown_name}: {str(error).strip().splitlines()[0]}") from None


def demo_scene_explanations(args, settings):
    from ..core.demo import DEMO_GROUND, demo_camera, demo_scene

    nx, ny = args.resolution or (640, 360)
    if nx < 1 or ny < 1:
        raise CommandError("--resolution needs two positive numbers")
    return "the built-in demo scene", _core_explanations(demo_camera(nx, ny), demo_scene(DEMO_GROUND), args,
                                                     settings)


def blend_explanations(args, settings):
    scene = open_blend(args.blend, "explaining a .blend file")
    from ..blender.explain import explain_pixel, explain_ray

    try:
        if args.ray is not None:
            origin, end = _ray(args.ray)
            return f"{args.blend}, scene {scene.name!r}", [explain_ray(scene, origin, end, **settings)]
        return f"{args.blend}, scene {scene.name!r}", [explain_pixel(scene, *args.pixel, **settings)]
    except UserError as error:
        raise CommandError(str(error)) from None


def _json_safe(value):
    """inf and nan as strings, so the output is standard JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(item) for item in value]
    return value


def run(args):
    try:
        if args.pixel is not None and args.ray is not None:
            raise CommandError("give either --pixel or --ray, not both")
        if args.demo is not None and args.blend is not None:
            raise CommandError("--demo builds its own scene: leave out the .blend file")
        if args.demo is None and args.pixel is None and args.ray is None:
            raise CommandError("say what to explain: --pixel I J, --ray OX OY OZ SX SY SZ, or --demo NAME")
        if args.resolution is not None and (args.demo is not None or args.blend is not None):
            raise CommandError("--resolution is for the built-in demo scene only")
        if args.save is not None and args.demo is None:
            raise CommandError("--save writes a practice problem: use it with --demo")
        if args.save is not None:
            check_output(args.save, BLEND_FORMATS)
        settings = _settings(args)
        if args.demo is not None:
            header, explanations = demo_explanations(args, settings)
            if args.save is not None:
                save_practice(args.demo, args.save)
        elif args.blend is not None:
            header, explanations = blend_explanations(args, settings)
        else:
            header, explanations = demo_scene_explanations(args, settings)
    except UserError as error:
        print(f"raytrace_addon explain: {error}", file=sys.stderr)
        return 1
    try:
        print(render_text(args, header, explanations))
        sys.stdout.flush()
    except BrokenPipeError:  # the reader stopped early (| head): not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


def render_text(args, header, explanations):
    from ..core.explain import format_explanation

    if args.json:
        return json.dumps(_json_safe({"scene": header, "explanations": explanations}), indent=1, allow_nan=False)
    lines = [header]
    if args.save is not None:
        lines.append(f"wrote {args.save}")
    for number, explanation in enumerate(explanations, 1):
        lines.append("")
        if len(explanations) > 1:
            lines.append(f"Ray {number}")
        lines.append(format_explanation(explanation))
    return "\n".join(lines)
