"""Command-line subcommands of python -m raytrace_addon; each reports errors as
one line on stderr and a non-zero exit, never a traceback.

The helpers here are what the subcommands share: checking an output path,
getting bpy, opening a .blend file and registering the add-on meanwhile.
"""

import contextlib
import os
import sys

from ..core.errors import UserError


class CommandError(UserError):
    """A user-facing failure: printed as one line, exit status 1."""


def check_output(path):
    """Refuse an output path that cannot be written, before any work is done."""
    folder = os.path.dirname(os.path.abspath(path)) or "."
    if not os.path.isdir(folder):
        raise CommandError(f"cannot write {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise CommandError(f"cannot write {path}: folder {folder} is not writable")
    if os.path.isdir(path):
        raise CommandError(f"cannot write {path}: it is a folder")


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
    if not os.path.isfile(path):
        raise CommandError(f"{path}: no such file")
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
