"""Command-line subcommands of python -m raytrace_addon; each reports errors as
one line on stderr and a non-zero exit, never a traceback.

The helpers here are what the subcommands share: getting bpy, opening a .blend
file and registering the add-on meanwhile; raytrace_addon/outputs.py (below both the
commands and the benchmark, which writes through it too) checks and writes every output file.
"""

import contextlib
import os
import sys

from ..outputs import (BLEND_FORMATS, JSON_FORMATS, CommandError, atomic_output, check_output,  # noqa: F401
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
            bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path), load_ui=True)  # the window's view layer, as blender -b
    except RuntimeError as error:
        message = str(error).strip().splitlines()[0]
        raise CommandError(f"cannot open {path}: {message.removeprefix('Error: ')}") from None
    scene = bpy.context.scene
    if resolution:
        scene.render.resolution_x, scene.render.resolution_y = resolution
        scene.render.resolution_percentage = 100
    show_as_rendered(bpy, scene, label=path)
    return scene


def show_as_rendered(bpy, scene, label):
    """Make the window's depsgraph of the opened file (a copy in memory, never saved) hold what
    F12 renders: the view layer F12 writes to its file (blender/scene.rendered_view_layer), objects
    and collections hidden in the viewport shown (renders go by hide_render and the layer's
    exclusions), modifiers and subdivision levels as renders use them."""
    from ..blender.scene import rendered_view_layer
    from ..core.errors import UserError

    window = bpy.context.window
    try:
        layer = rendered_view_layer(scene, bpy.context.view_layer)
    except UserError as error:
        raise CommandError(f"{label}: {error}") from None
    if window is not None and window.view_layer != layer:
        window.view_layer = layer
    # Each value is set only where it differs: every set re-syncs the depsgraph's collections, which
    # made opening a file of 20,000 objects take 63 s (load 4, nearly all of it here).
    for obj in scene.objects:
        if obj.library is None:
            if obj.hide_viewport:
                obj.hide_viewport = False
            for modifier in obj.modifiers:
                if modifier.show_viewport != modifier.show_render:
                    modifier.show_viewport = modifier.show_render
                if hasattr(modifier, "render_levels") and modifier.levels != modifier.render_levels:
                    modifier.levels = modifier.render_levels
    for obj in layer.objects:
        if obj.hide_get(view_layer=layer):
            obj.hide_set(False, view_layer=layer)
    for collection in bpy.data.collections:
        if collection.library is None and collection.hide_viewport:
            collection.hide_viewport = False

    def show(layer_collection):
        if layer_collection.hide_viewport:
            layer_collection.hide_viewport = False
        for child in layer_collection.children:
            show(child)

    show(layer.layer_collection)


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
