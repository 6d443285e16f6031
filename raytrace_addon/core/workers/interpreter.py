"""The interpreter Blender runs, found and proven before any child process runs our code.

start_checked_child() is the one way the add-on starts a child process (the tile workers,
the exercises' grader): it tries the candidates of candidate_interpreters() in turn, starts
each with the isolated entry point (bootstrap.py, `python -I`), and accepts the first whose
Python version, numpy version, numpy location and core sources (a hash) equal the parent's.
In Debian's Blender 3.4 sys.executable is whichever python3.11 comes first on PATH (a
pyenv one, with its own numpy), while sys.prefix's bin/python3.11 is Blender's own: a
candidate is never assumed, always checked.
"""

import os
import subprocess
import sys
import time

from ..errors import UserError
from . import bootstrap
from .channel import PipeChannel, wait_readable

# How long a candidate may take to start and report (importing numpy on a loaded machine).
CHECK_TIMEOUT = 60.0
PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGE = os.path.basename(PACKAGE_DIR)
# The Blender binary (the Blender layer sets it from bpy.app.binary_path), for its bundled Python.
blender_binary = None
_accepted = []  # the interpreter that passed last, tried first next time
_parent_identity = []
# The core's sources as this process imported them (this module comes with the core): a file changed
# on disk since (an add-on updated while Blender runs) is not the code the parent runs.
CORE_HASH = bootstrap.source_hash(PACKAGE_DIR)


class InterpreterError(UserError):
    """No interpreter runs the parent's Python, numpy and core."""


def parent_identity():
    """identity() of this process, computed once (the core's sources as imported)."""
    if not _parent_identity:
        _parent_identity.append(dict(bootstrap.identity(PACKAGE_DIR), core=CORE_HASH))
    return _parent_identity[0]


def candidate_interpreters():
    """Where the interpreter Blender runs may be, in the order tried: sys.executable, sys.prefix's
    bin/pythonX.Y (and python3, python.exe), then the Python bundled beside Blender's binary."""
    version = f"{sys.version_info[0]}.{sys.version_info[1]}"
    names = (["python.exe"] if os.name == "nt" else [f"python{version}", f"python{sys.version_info[0]}"])
    found = [*_accepted, sys.executable]
    found += [os.path.join(sys.prefix, "bin", name) for name in names]
    found += [os.path.join(sys.prefix, name) for name in names]
    if blender_binary:
        # Official builds: <dir>/<major.minor>/python/bin (Linux, Windows), macOS Contents/Resources/<major.minor>.
        base = os.path.dirname(os.path.abspath(blender_binary))
        for top in (base, os.path.join(os.path.dirname(base), "Resources")):
            if os.path.isdir(top):
                for entry in sorted(os.listdir(top)):
                    found += [os.path.join(top, entry, "python", "bin", name) for name in names]
    unique = []
    for path in found:
        if path and path not in unique and os.path.isfile(path) and os.access(path, os.X_OK):
            unique.append(path)
    return unique


def differences(child, parent):
    """Why a child's identity is not the parent's, one phrase per difference ([] when equal)."""
    said = {
        "python": lambda i: f"Python {i['python'].split()[0]}",
        "numpy": lambda i: f"numpy {i['numpy']}",
        "numpy_location": lambda i: f"numpy at {i['numpy_location']}",
        "core": lambda i: f"core sources {i['core'][:12]}",
    }
    return [f"{said[key](child)} (Blender runs {said[key](parent).split(' ', 1)[-1]})"
            for key in bootstrap.CHECKED if child.get(key) != parent.get(key)]


class Child:
    """A started, accepted child: its process, its channel, its interpreter and identity."""

    def __init__(self, process, channel, executable, identity):
        self.process, self.channel = process, channel
        self.executable, self.identity = executable, identity

    def close(self, timeout=5.0):
        """Close its pipes (it exits on end of file), then wait; kill it if it does not go."""
        self.channel.close()
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def _launch(executable):
    env = dict(os.environ, **{name: "1" for name in bootstrap.THREAD_VARIABLES})
    flags = getattr(subprocess, "CREATE_NO_WINDOW", 0)
    process = subprocess.Popen(
        [executable, "-I", os.path.abspath(bootstrap.__file__), os.path.dirname(PACKAGE_DIR), PACKAGE],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, close_fds=True, creationflags=flags)
    return process, PipeChannel(process)


def _start(executable, count, timeout):
    """(children, None) when `count` processes of the candidate all report the parent's identity;
    ([], why) otherwise. They start at once, so a pool starts in about one child's time."""
    started = []
    try:
        for _ in range(count):
            started.append(_launch(executable))
    except OSError as error:
        _close_all([Child(p, c, executable, None) for p, c in started], timeout)
        return [], f"{executable}: cannot be started ({error.strerror or error})"
    deadline = time.monotonic() + timeout
    children, reason = [], None
    for process, channel in started:
        children.append(Child(process, channel, executable, None))
        if reason:
            continue
        try:
            if not wait_readable([channel], max(0.0, deadline - time.monotonic())):
                reason = f"gave no answer in {timeout:.0f} s"
                continue
            children[-1].identity = channel.recv()
            reason = "; ".join(differences(children[-1].identity, parent_identity())) or None
        except (EOFError, OSError, ValueError) as error:
            reason = f"exited before it reported ({type(error).__name__})"
    if reason is None:
        return children, None
    _close_all(children, timeout)
    return [], f"{executable}: {reason}"


def _close_all(children, timeout):
    for child in children:
        child.channel.close()
    for child in children:
        child.close(timeout)


def check_interpreter(executable, timeout=CHECK_TIMEOUT):
    """None when `executable` runs the parent's Python, numpy and core; otherwise why not."""
    children, why = _start(executable, 1, timeout)
    _close_all(children, timeout)
    return why


def start_checked_children(entry, count, timeout=CHECK_TIMEOUT):
    """Start `count` processes of the interpreter Blender runs, each running module `entry` of this
    package (relative, e.g. "core.workers.worker"): its main(channel) runs there with a
    bootstrap.Channel to the parent. Returns the Child objects (their channel: this side's
    PipeChannel). Raises InterpreterError, naming every candidate tried and why it was refused,
    when none passes."""
    refused = []
    for executable in candidate_interpreters():
        children, why = _start(executable, count, timeout)
        if children:
            if executable not in _accepted:
                _accepted[:] = [executable]
            for child in children:
                child.channel.send(entry)
            return children
        refused.append(why)
    raise InterpreterError("no Python interpreter runs Blender's own Python, numpy and core: "
                           + (" | ".join(refused) or "no candidate found"))


def start_checked_child(entry, timeout=CHECK_TIMEOUT):
    """One child process running module `entry` (see start_checked_children): the function the
    exercises' grader and the tile pool start their children with."""
    return start_checked_children(entry, 1, timeout)[0]
