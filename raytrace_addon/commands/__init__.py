"""Command-line subcommands of python -m raytrace_addon; each reports errors as
one line on stderr and a non-zero exit, never a traceback.

The helpers here are what the subcommands share: checking an output path,
getting bpy, opening a .blend file and registering the add-on meanwhile.
"""

import contextlib
import os
import signal
import sys
import tempfile
import threading

from ..core.errors import UserError


class CommandError(UserError):
    """A user-facing failure: printed as one line, exit status 1."""


def check_output(path):
    """Refuse an output path that cannot be written, before any work is done.

    A symlink is checked where it points: the file is written through to its target.
    """
    target = os.path.realpath(path)
    folder = os.path.dirname(target)
    if not os.path.isdir(folder):
        raise CommandError(f"cannot write {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise CommandError(f"cannot write {path}: folder {folder} is not writable")
    if os.path.isdir(target):
        raise CommandError(f"cannot write {path}: it is a folder")


def _new_file_mode():
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_output(path):
    """A temporary file to write `path` into, renamed onto it when the block ends without an error.

    The temporary file is in the target's own folder (a rename never crosses file
    systems), so the old file is replaced whole or not at all: on a full disk, an
    error or Ctrl-C it is untouched, a new output is not created, and the temporary
    file is removed. A symlinked output is written through to its target and stays
    a link. The block writes into the yielded path and turns its own OSErrors into
    CommandErrors (it knows what it was writing).
    """
    check_output(path)
    target = os.path.realpath(path)
    stem, extension = os.path.splitext(os.path.basename(target))
    temp = None
    try:
        # A Ctrl-C between the file's creation and `temp` naming it would leave it behind
        # (seen once under load): the signal waits until the name is kept.
        with interrupts_deferred():
            try:
                handle, temp = tempfile.mkstemp(prefix=f".{stem}.", suffix=f".part{extension}",
                                                dir=os.path.dirname(target))
                os.close(handle)
            except OSError as error:
                raise CommandError(f"cannot write {path}: {error.strerror}") from None
        yield temp
        try:
            mode = os.stat(target).st_mode & 0o7777 if os.path.exists(target) else _new_file_mode()
            os.chmod(temp, mode)
            with open(temp, "rb+") as written:
                os.fsync(written.fileno())  # on the disk before the name points at it
            os.replace(temp, target)
        except OSError as error:
            raise CommandError(f"cannot write {path}: {error.strerror}") from None
    finally:
        if temp is not None and os.path.lexists(temp):
            os.unlink(temp)


@contextlib.contextmanager
def interrupts_deferred():
    """A Ctrl-C during the block is held back until it ends, then raised as usual. On the main
    thread only (where Python handles signals), and only where Python's handler is in charge;
    elsewhere the block runs as it is.

    The Python-level handler is swapped, not the signal mask: a signal sent to the process goes
    to any thread that does not block it (numpy's OpenBLAS threads), and Python then raises on
    the main thread whatever that thread's mask.
    """
    # None: a handler set outside Python (Blender's own, inside Blender), which Python cannot restore.
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is None:
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda *_: caught.append(True))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        signal.raise_signal(signal.SIGINT)  # to the handler there was: KeyboardInterrupt, as a rule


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
