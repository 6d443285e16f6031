"""Command-line subcommands of python -m raytrace_addon; each reports errors as
one line on stderr and a non-zero exit, never a traceback.

The helpers here are what the subcommands share: getting bpy, opening a .blend
file and registering the add-on meanwhile; outputs.py checks and writes every
output file.
"""

import contextlib
import os
import sys

from .outputs import (BLEND_FORMATS, JSON_FORMATS, CommandError, atomic_output, check_output,  # noqa: F401
                      interrupts_deferred, write_text)


def require_bpy(purpose):
    """The bpy module, or a CommandError saying what needs it."""
    try:
        import bpy
    except ImportError:
        raise CommandError(f"{purpose} needs Blender's bpy module (pip install bpy==5.0.1) or blender -b") from None
    return bpy


@contextlib.contextmanager
def blender_quiet():
    """Blender prints "Read blend" / "Saved as" to the process's stdout: keep it out of ours (and --json)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def open_blend(path, purpose, resolution=None):
    """Open a .blend file with the bpy module and return its scene.

    resolution (nx, ny) changes only the copy in memory; the file is never saved.
    """
    if not os.path.exists(path):
        raise CommandError(f"{path}: no such file")
    if not os.path.isfile(path):
        kind = "a folder" if os.path.isdir(path) else "not a regular file"
        raise CommandError(f"{path}: {kind}, not a .blend file")
    bpy = require_bpy(purpose)
    try:
        with blender_quiet():
            bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path), load_ui=False)
    except RuntimeError as error:
        message = str(error).strip().splitlines()[0]
        raise CommandError(f"cannot open {path}: {message.removeprefix('Error: ')}") from None
    scene = bpy.context.scene
    if resolution:
        scene.render.resolution_x, scene.render.resolution_y = resolution
        scene.render.resolution_percentage = 100
    return scene


@contextlib.contextmanager
def addon_registered():
    """The add-on registered for the duration (unless it already is), so
    scene.raytrace reads the settings saved in the file."""
    import bpy

    from .. import register, unregister

    own_registration = not hasattr(bpy.types.Scene, "raytrace")
    if own_registration:
        register()
    try:
        yield
    finally:
        if own_registration:
            unregister()
