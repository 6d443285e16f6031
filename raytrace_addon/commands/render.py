"""python -m raytrace_addon render [FILE.blend] -o OUT.png|.jpg|.exr|.tif|...

With a file, the file is opened by the bpy module and traced as F12 would trace
it (its scene.raytrace settings and film transparency). Without one, the built-in
demo scene is built as a Blender scene (blender/demo.py) and traced the same way;
without bpy, core.demo's arrays go through the numpy core alone (PNG only).

The output's extension picks the format (core.image.FILE_FORMATS): PNG is written
by our own writer, every other format by Blender; EXR and HDR keep the linear
float colour, the rest get 8-bit sRGB. The file appears whole or not at all
(commands.atomic_output). The request is checked against Blender's limits and
the free memory before anything is traced.
"""

import importlib.util
import sys

from ..core import render
from ..core.errors import SettingError, check_count
from ..core.film import COLOUR_BYTES, LINEAR, SRGB8
from ..core.image import FILE_FORMATS, FLOAT_FORMATS, output_format, write_png
from ..core.limits import MAX_RESOLUTION, MAX_SAMPLES, MAX_THREADS, MIN_RESOLUTION, check_render_size
from . import CommandError, addon_registered, atomic_output, check_output, open_blend, require_bpy
from .progress import Progress, Silent

DEMO_SAMPLES = 2


def add_arguments(parser):
    parser.add_argument("blend", nargs="?", help="a .blend file; without one, the built-in demo scene")
    parser.add_argument("-o", "--output", required=True,
                        help="the image file to write; its extension picks the format: .png, .jpg, .tif, .bmp, "
                             ".tga, .webp, .jp2 (8-bit sRGB), .exr, .hdr (linear float)")
    parser.add_argument("--samples", type=int,
                        help=f"k for k x k samples per pixel, 1 to {MAX_SAMPLES} "
                             f"(default: the file's setting; {DEMO_SAMPLES} for the demo)")
    parser.add_argument("--resolution", type=int, nargs=2, metavar=("NX", "NY"),
                        help=f"raster size, {MIN_RESOLUTION} to {MAX_RESOLUTION} a side as in Blender "
                             "(default: the file's render size; 640 360 for the demo)")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress on stderr (skipped objects, notes and errors are still printed)")
    parser.add_argument("--threads", type=int,
                        help="worker processes tracing tiles (default: the file's Performance > Threads; "
                             "2 for the demo without bpy)")


def film_encoding(file_format, managed=False):
    """PNG: the film encodes 8 bits as tiles finish (core.film.SRGB8) and our writer takes them as they are;
    Blender's writers take float32 (converted to 8 bits in place for 8-bit formats, or by the file's
    colour management when `managed`)."""
    return SRGB8 if file_format == "PNG" and not managed else LINEAR


def frame_memory(file_format, managed=False):
    """(colour bytes of the film, bytes Blender's image adds) per pixel for this output: a float image
    and the 8 bits made from it when the file's colour management writes it."""
    if managed and file_format not in FLOAT_FORMATS:
        return COLOUR_BYTES[LINEAR], 16 + 4
    if file_format == "PNG":
        return COLOUR_BYTES[SRGB8], 0
    return COLOUR_BYTES[LINEAR], 16 if file_format in FLOAT_FORMATS else 4


def check_arguments(args):
    """The output's format, once every argument is known to be usable."""
    check_output(args.output, FILE_FORMATS, (args.blend,), output_format)
    file_format = output_format(args.output)
    if args.samples is not None:
        check_count("--samples", args.samples, 1, MAX_SAMPLES)
    if args.threads is not None:
        check_count("--threads", args.threads, 1, MAX_THREADS)
    if args.resolution and not all(MIN_RESOLUTION <= n <= MAX_RESOLUTION for n in args.resolution):
        nx, ny = args.resolution
        raise SettingError(f"--resolution {nx} {ny}: Blender renders {MIN_RESOLUTION} to {MAX_RESOLUTION} pixels a side")
    if file_format != "PNG":
        require_bpy(f"writing {file_format} images")
    return file_format


def overrides(args, samples=None):
    """The settings the command line sets (samples, threads) over the file's."""
    chosen = {"samples": args.samples if samples is None else samples, "threads": args.threads}
    return {name: value for name, value in chosen.items() if value is not None}


def read_demo(args, memory):
    nx, ny = args.resolution or (640, 360)
    samples = DEMO_SAMPLES if args.samples is None else args.samples
    if importlib.util.find_spec("bpy") is None:
        from ..core import Settings
        from ..core.demo import DEMO_GROUND, demo_camera, demo_scene

        print("raytrace_addon render: no bpy module: the demo scene through the numpy core alone", file=sys.stderr)
        settings = Settings(**overrides(args, samples))
        check_render_size(nx, ny, colour_bytes=memory[0], extra_bytes_per_pixel=memory[1], samples=settings.samples,
                          threads=settings.threads)
        return demo_camera(nx, ny), demo_scene(DEMO_GROUND), settings
    from ..blender.demo import build_demo_scene

    return read_frame(build_demo_scene(nx, ny), overrides(args, samples), "demo scene", memory)


def read_blend(args, file_format):
    """(camera, scene data, settings, the scene whose colour management writes the file or None)."""
    from ..blender.images import colour_managed

    scene = open_blend(args.blend, "rendering a .blend file", args.resolution)
    managed = file_format not in FLOAT_FORMATS and colour_managed(scene)
    return (*read_frame(scene, overrides(args), args.blend, frame_memory(file_format, managed)),
            scene if managed else None)


def read_frame(scene, overrides, label, memory):
    """(camera, scene data, settings) to render as F12 would (colour only), the add-on registered meanwhile.

    Refuses a scene without spheres (as Render to Image does) and a frame that
    cannot fit in memory; names skipped objects and prints the reading's notes on stderr.
    """
    from ..blender.api import require_spheres, scene_settings, skipped_message
    from ..blender.scene import read_scene, render_notes
    from ..core.errors import UserError
    from ..core.workers import pool

    try:
        with addon_registered():
            settings = scene_settings(scene, overrides, film=True)
            pool.prepare(settings)  # the workers start while the scene is read
            reading = read_scene(scene)
        require_spheres(reading)
        check_render_size(reading.camera.nx, reading.camera.ny, colour_bytes=memory[0],
                          extra_bytes_per_pixel=memory[1], samples=settings.samples, threads=settings.threads)
    except UserError as error:
        raise CommandError(f"{label}: {error}") from None
    if reading.skipped:
        print(f"raytrace_addon render: {skipped_message(reading.skipped)}", file=sys.stderr)
    for note in render_notes(reading, settings):  # what is ignored or approximated, as F12 reports it
        print(f"raytrace_addon render: note: {note}", file=sys.stderr)
    return reading.camera, reading.data, settings


def write(path, result, file_format, shown_name, scene=None):
    if file_format != "PNG" or scene is not None:
        from ..blender.images import save_file

        save_file(path, result.rgba, file_format, shown_name, scene)
        return
    try:
        write_png(path, result.rgba8)
    except OSError as error:
        raise CommandError(f"cannot write {shown_name}: {error.strerror}") from None


def run(args):
    file_format = check_arguments(args)
    if args.blend is None:
        (camera, data, settings), scene = read_demo(args, frame_memory(file_format)), None
    else:
        camera, data, settings, scene = read_blend(args, file_format)
    # Everything is read and checked: the temporary file exists while the frame is traced and written.
    with atomic_output(args.output, FILE_FORMATS, (args.blend,), output_format) as temp:
        with Silent() if args.quiet else Progress("raytrace_addon render") as progress:
            result = render(camera, data, settings, encoding=film_encoding(file_format, scene is not None),
                            progress=progress.update)
            progress.writing(args.output)
            write(temp, result, file_format, args.output, scene)
    for note in result.notes:  # how it was traced, when not as asked (no interpreter for the workers)
        print(f"raytrace_addon render: note: {note}", file=sys.stderr)
    print(f"wrote {args.output}")
    return 0
