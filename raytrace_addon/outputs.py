"""Output paths are files we may replace: the one check and the one writer every output of
the command line goes through (render -o, verify --json, explain --save, bench's files).

We write only to a regular file or a new name. A symlink is followed only to a regular
file whose extension names the same format (it stays a link; its target is replaced). A
folder, a device, a FIFO, a socket, a symlink loop or a link to nothing, a read-only file,
an input of the same command, a name too long for its folder: each is refused in one
line, before anything is read or traced. The file appears whole or not at all: it is
written to a temporary file in its own folder and renamed; an error, Ctrl-C, SIGTERM or
SIGHUP removes the temporary file.
"""

import contextlib
import errno
import os
import signal
import stat
import tempfile
import threading

from .core.errors import UserError


class CommandError(UserError):
    """A user-facing failure: printed as one line, exit status 1."""


# What a file that is not a regular one is, in a refusal.
_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"))
JSON_FORMATS = {".json": "JSON"}
BLEND_FORMATS = {".blend": "BLEND"}
# The temporary name adds a dot, the 8 random characters of mkstemp and ".part" to the stem.
_TEMP_EXTRA = len("..") + 8 + len(".part")


def _name_max(folder):
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _extension_format(path, formats):
    return formats.get(os.path.splitext(path)[1].lower())


def _refuse(path, why):
    raise CommandError(f"cannot write {path}: {why}")


def _check_existing(path):
    """os.stat of what `path` names (itself or a symlink's target), if it is a regular file; else a refusal."""
    try:
        info = os.stat(path)
    except OSError as error:
        if os.path.islink(path):
            _refuse(path, "it is a symlink loop" if error.errno == errno.ELOOP else
                    f"it is a symlink to {os.readlink(path)}, which does not exist")
        _refuse(path, error.strerror)
    for test, kind in _KINDS:
        if test(info.st_mode):
            _refuse(path, f"{_what(path)} {kind}, not a file we may replace")
    return info


def _what(path):
    target = os.path.realpath(path)
    return "it is" if target == os.path.abspath(path) else f"it is a symlink to {target},"


def _format_in(formats):
    def format_of(path):
        file_format = _extension_format(path, formats)
        if file_format is None:
            _refuse(path, f"the name must end in {', '.join(sorted(formats))}")
        return file_format
    return format_of


def check_output(path, formats, inputs=(), format_of=None):
    """Refuse, in one line, an output path we may not replace; returns the file to write (the
    target of a symlink). formats: the extensions (lower case) this output may have -> the format
    they name; format_of(path): that format, or an error of its own wording (default: from formats);
    inputs: the files the command reads (never written onto)."""
    format_of = format_of or _format_in(formats)
    info = _check_existing(path) if os.path.lexists(path) else None
    file_format = format_of(path)
    target = os.path.realpath(path) if info else os.path.abspath(path)
    if info:
        if _extension_format(target, formats) != file_format:
            _refuse(path, f"{_what(path)} a {os.path.splitext(target)[1] or 'extension-less'} file, "
                          f"not a {file_format} file we may replace")
        if not os.access(target, os.W_OK) or not info.st_mode & 0o222:  # root may write anything: the mode says
            _refuse(path, "it is read-only" if _what(path) == "it is" else f"{_what(path)} which is read-only")
    folder = os.path.dirname(target)
    if not os.path.isdir(folder):
        _refuse(path, f"folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        _refuse(path, f"folder {folder} is not writable")
    if len(os.fsencode(os.path.basename(target))) > _name_max(folder):
        _refuse(path, f"the name is longer than the {_name_max(folder)} bytes its folder allows")
    for source in inputs:
        if source and info and os.path.exists(source) and os.path.samefile(source, target):
            _refuse(path, f"it is {source}, an input of this command")
    return target


def _temporary_stem(stem, extension, name_max):
    """The stem cut (on a character boundary) so the temporary name fits in name_max bytes."""
    room = name_max - _TEMP_EXTRA - len(os.fsencode(extension))
    while len(os.fsencode(stem)) > room:
        stem = stem[:-1]
    return stem


def _new_file_mode():
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_output(path, formats, inputs=(), format_of=None):
    """A temporary file to write `path` into, renamed onto it when the block ends without an error.

    check_output first. The temporary file is in the target's own folder (a rename never
    crosses file systems), so the old file is replaced whole or not at all: on a full disk,
    an error, Ctrl-C, SIGTERM or SIGHUP it is untouched, a new output is not created, and
    the temporary file is removed. The block writes into the yielded path and turns its own
    OSErrors into CommandErrors (it knows what it was writing).
    """
    target = check_output(path, formats, inputs, format_of)
    folder = os.path.dirname(target)
    stem, extension = os.path.splitext(os.path.basename(target))
    stem = _temporary_stem(stem, extension, _name_max(folder))
    temp = None
    with terminations_raised():
        try:
            # A signal between the file's creation and `temp` naming it would leave it behind
            # (seen once under load): it waits until the name is kept.
            with interrupts_deferred():
                try:
                    handle, temp = tempfile.mkstemp(prefix=f".{stem}.", suffix=f".part{extension}", dir=folder)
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


def write_text(path, text, formats, inputs=()):
    """`text` into `path` through atomic_output."""
    with atomic_output(path, formats, inputs) as temp:
        try:
            with open(temp, "w", encoding="utf-8") as out:
                out.write(text)
        except OSError as error:
            raise CommandError(f"cannot write {path}: {error.strerror}") from None


def _on_main_thread():
    return threading.current_thread() is threading.main_thread()


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived inside terminations_raised (a BaseException, as KeyboardInterrupt)."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_terminated(signum, _frame):
    raise Terminated(signum)


TERMINATIONS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


@contextlib.contextmanager
def terminations_raised():
    """SIGTERM and SIGHUP during the block raise Terminated, so the blocks inside clean up as they
    do on Ctrl-C; after the block the process ends by that signal, as it would have. Only signals
    left at their default (never a handler someone else set, such as Blender's), on the main thread."""
    if not _on_main_thread():
        yield
        return
    previous = {number: signal.getsignal(number) for number in TERMINATIONS}
    ours = [number for number, handler in previous.items() if handler == signal.SIG_DFL]
    for number in ours:
        signal.signal(number, _raise_terminated)
    try:
        yield
    except Terminated as stop:
        for number in ours:
            signal.signal(number, previous[number])
        signal.raise_signal(stop.signum)  # the default action: the process ends here
        raise
    finally:
        for number in ours:
            signal.signal(number, previous[number])


@contextlib.contextmanager
def interrupts_deferred():
    """A Ctrl-C (or a SIGTERM or SIGHUP that terminations_raised handles) during the block is held
    back until it ends, then raised as usual. On the main thread only (where Python handles signals),
    and only where Python's handler is in charge; elsewhere the block runs as it is.

    The Python-level handler is swapped, not the signal mask: a signal sent to the process goes
    to any thread that does not block it (numpy's OpenBLAS threads), and Python then raises on
    the main thread whatever that thread's mask.
    """
    if not _on_main_thread():
        yield
        return
    # None: a handler set outside Python (Blender's own, inside Blender), which Python cannot restore.
    previous = {number: signal.getsignal(number) for number in (signal.SIGINT, *TERMINATIONS)}
    held = [number for number, handler in previous.items() if callable(handler)]
    caught = []
    for number in held:
        signal.signal(number, lambda number, _: caught.append(number))
    try:
        yield
    finally:
        for number in held:
            signal.signal(number, previous[number])
    for number in caught[:1]:
        signal.raise_signal(number)  # to the handler there was: KeyboardInterrupt, as a rule
