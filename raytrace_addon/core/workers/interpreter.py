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
# How long a child that reported waits for the go before it leaves (a pool starts workers ahead and
# admits them at its next render, or closes them: longer than the pool's idle time).
GO_SECONDS = 150.0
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
    env = dict(bootstrap.KEEP_MEMORY, **os.environ, **{name: "1" for name in bootstrap.THREAD_VARIABLES})
    flags = getattr(subprocess, "CREATE_NO_WINDOW", 0)
    process = subprocess.Popen(
        [executable, "-I", os.path.abspath(bootstrap.__file__), os.path.dirname(PACKAGE_DIR), PACKAGE, str(GO_SECONDS)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, close_fds=True, creationflags=flags)
    return process, PipeChannel(process)


class Launch:
    """`count` processes of one candidate started at once and checked as their reports come in
    (admit()), so the parent can go on with other work while they import numpy: a pool then starts
    in about one child's time, beside the parent's own."""

    def __init__(self, executable, count, timeout=CHECK_TIMEOUT):
        self.executable, self.count, self.timeout = executable, count, timeout
        self.started = time.monotonic()
        self.deadline = self.started + timeout
        self.waiting, self.admitted = [], 0
        try:
            for _ in range(count):
                self.waiting.append(Child(*_launch(executable), executable, None))
        except OSError as error:
            self.close()
            self.refused = f"{executable}: cannot be started ({error.strerror or error})"
        else:
            self.refused = None

    def admit(self, entry, timeout=0.0):
        """The children that reported the parent's identity within `timeout` s (None: until each has),
        each told to run module `entry`. On a difference, or no report by the deadline, every child
        of the launch is closed and self.refused says why."""
        admitted = []
        while self.waiting and not self.refused:
            left = max(0.0, self.deadline - time.monotonic())
            ready = wait_readable([c.channel for c in self.waiting], left if timeout is None else min(timeout, left))
            if not ready:
                if time.monotonic() >= self.deadline:
                    self.refused = f"{self.executable}: gave no answer in {self.timeout:.0f} s"
                break
            for child in [c for c in self.waiting if c.channel in ready]:
                self.waiting.remove(child)
                try:
                    child.identity = child.channel.recv()
                    reason = "; ".join(differences(child.identity, parent_identity())) or None
                except (EOFError, OSError, ValueError) as error:
                    reason = f"exited before it reported ({type(error).__name__})"
                if reason:
                    self.refused = f"{self.executable}: {reason}"
                    _close_all([child, *admitted], self.timeout)
                    admitted = []
                    break
                if entry is not None:
                    try:
                        child.channel.send(entry)
                    except OSError:  # it left, tired of waiting for the go (bootstrap.GO_SECONDS)
                        _close_all([child], self.timeout)
                        continue
                admitted.append(child)
            if timeout is not None:
                break
        if self.refused:
            self.close()
        self.admitted += len(admitted)
        return admitted

    def close(self):
        """Close the children not yet admitted."""
        _close_all(self.waiting, self.timeout)
        self.waiting = []


def _start(executable, count, timeout, entry=None):
    """(children, None) when `count` processes of the candidate all report the parent's identity
    (each then told to run `entry`, if given); ([], why) otherwise."""
    launch = Launch(executable, count, timeout)
    children = [] if launch.refused else launch.admit(entry, None)
    if launch.refused:
        _close_all(children, timeout)
        return [], launch.refused
    return children, None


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


def start_checked_children(entry, count, timeout=CHECK_TIMEOUT, refused=()):
    """Start `count` processes of the interpreter Blender runs, each running module `entry` of this
    package (relative, e.g. "core.workers.worker"): its main(channel) runs there with a
    bootstrap.Channel to the parent. Returns the Child objects (their channel: this side's
    PipeChannel). Raises InterpreterError, naming every candidate tried and why it was refused,
    when none passes. refused: why candidates were refused already (not tried again)."""
    refused = list(refused)
    for executable in candidate_interpreters():
        if any(why.startswith(executable + ":") for why in refused):
            continue
        children, why = _start(executable, count, timeout, entry)
        if children:
            remember(executable)
            return children
        refused.append(why)
    raise no_interpreter(refused)


def remember(executable):
    """`executable` passed: tried first from now on."""
    _accepted[:] = [executable]


def no_interpreter(refused):
    """The InterpreterError naming every candidate refused and why."""
    return InterpreterError("no Python interpreter runs Blender's own Python, numpy and core: "
                            + (" | ".join(refused) or "no candidate found"))


def launch_checked_children(count, timeout=CHECK_TIMEOUT):
    """A Launch of `count` children of the first candidate interpreter (the one accepted last, if
    any), or None when there is no candidate; Launch.admit() checks them as they report."""
    candidates = candidate_interpreters()
    return Launch(candidates[0], count, timeout) if candidates else None


def start_checked_child(entry, timeout=CHECK_TIMEOUT):
    """One child process running module `entry` (see start_checked_children): the function the
    exercises' grader and the tile pool start their children with."""
    return start_checked_children(entry, 1, timeout)[0]
