"""A student's viewing_ray, intersect and lambert graded against the reference, case by case.

The student's file runs in a child process of the interpreter Blender runs (the worker
pool's checked start, workers.interpreter.start_checked_child), in a temporary working
directory, with limits: TIME_LIMIT seconds of wall-clock time a call (then the process is
killed), CPU_LIMIT seconds of CPU time in all and MEMORY_LIMIT bytes of address space
beyond what it starts with (resource.setrlimit in the child, where the system has it). An
exception, an infinite loop, a crash or a wrong type is a verdict, never our failure.
This is not a sandbox: the student's code can read and write what the user can.
"""

import math
import os
import shutil
import signal
import tempfile
from dataclasses import dataclass, field

import numpy as np

from ..workers.channel import wait_readable
from ..workers.interpreter import start_checked_child
from .cases import EPS, root_tolerance

TIME_LIMIT = 2.0
# Loading the file is no call of the student's: it may take longer on a busy machine (whatever the
# per-call limit), but not forever (a loop at the file's top level).
LOAD_LIMIT = 10.0
CPU_LIMIT = 30
MEMORY_LIMIT = 1 << 30
CHILD = "core.exercises.student_child"


@dataclass
class Result:
    """One call's verdict: status "right", "wrong", "error" (it raised), "stopped" (no answer)."""

    function: str
    name: str
    args: tuple
    expected: object
    got: object = None
    status: str = "right"
    detail: str = ""
    extra: dict = field(default_factory=dict)


class StudentProcess:
    """The student's file in a checked child process; calls() runs one function on many inputs."""

    def __init__(self, path, time_limit=TIME_LIMIT, cpu_limit=CPU_LIMIT, memory_limit=MEMORY_LIMIT):
        self.path = os.path.abspath(path)
        self.time_limit, self.cpu_limit, self.memory_limit = time_limit, cpu_limit, memory_limit
        self.workdir = tempfile.mkdtemp(prefix="raytrace-grade-")
        self.child = None
        self.failure = None  # why the running child stopped answering
        self.missing = []
        self.executable = None

    def start(self):
        """A fresh child with the file loaded; False (and self.failure) when loading failed."""
        self.stop()
        self.failure = None
        self.child = start_checked_child(CHILD)
        self.executable = self.child.executable
        self.child.channel.send({"path": self.path, "cwd": self.workdir, "cpu": self.cpu_limit,
                                 "memory": self.memory_limit})
        reply = self._receive("loading the file", max(self.time_limit, LOAD_LIMIT))
        if reply is None:
            return False
        if "error" in reply:
            self.failure = f"loading the file raised {reply['error']}{_at(reply.get('line'))}"
            self.stop()
            return False
        self.missing = reply["missing"]
        return True

    def _receive(self, doing, limit=None):
        channel, limit = self.child.channel, limit or self.time_limit
        if not wait_readable([channel], limit):
            self.child.process.kill()
            self.failure = f"{doing} gave no answer within the {limit:g} s limit (an infinite loop?): stopped"
            self.stop()
            return None
        try:
            return channel.recv()
        except (EOFError, OSError):
            self.failure = f"{doing}: the process ended, {self._exit_reason()}"
            self.stop()
            return None

    def _exit_reason(self):
        code = self.child.process.wait()
        if code == -getattr(signal, "SIGXCPU", -1000):
            return f"over its CPU time limit of {self.cpu_limit} s"
        if code < 0:
            return f"killed by signal {signal.Signals(-code).name} (over its memory limit of "\
                   f"{self.memory_limit >> 20} MiB?)"
        return f"exit status {code}"

    def calls(self, function, arguments):
        """One reply per call ({"value"}, {"error", "line"} or {"stopped": why})."""
        if self.child is None:
            return [{"stopped": self.failure}] * len(arguments)
        self.child.channel.send((function, list(arguments)))
        replies = []
        for number, _ in enumerate(arguments):
            reply = self._receive(f"{function}, call {number + 1}")
            if reply is None:
                return replies + [{"stopped": self.failure}] * (len(arguments) - len(replies))
            replies.append(reply)
        return replies

    def stop(self):
        if self.child is not None:
            self.child.close(timeout=1.0)
            self.child = None

    def close(self):
        self.stop()
        shutil.rmtree(self.workdir, ignore_errors=True)


def _at(line):
    return f" (line {line} of the student's file)" if line else ""


def judge(result, reply, agrees):
    """Fill in result from the child's reply; agrees(got, expected) decides a value."""
    if "stopped" in reply:
        result.status, result.detail = "stopped", reply["stopped"] or "not run"
    elif "error" in reply:
        result.status, result.detail = "error", f"raised {reply['error']}{_at(reply.get('line'))}"
    else:
        result.got = reply["value"]
        try:
            right = agrees(result.got, result.expected, result.args)
        except (TypeError, ValueError, IndexError):
            right, result.detail = False, f"returned {result.got!r}, not the values asked for"
        result.status = "right" if right else "wrong"
    return result


def _finite_vector(x):
    return isinstance(x, list) and len(x) == 3 and all(isinstance(c, float) and math.isfinite(c) for c in x)


def agrees_t(got, expected, args):
    if expected is None or got is None:
        return expected is None and got is None
    if not isinstance(got, float):
        raise TypeError(got)
    return math.isfinite(got) and abs(got - expected) <= root_tolerance(*args, expected)


def agrees_ray(got, expected, args):
    """e within 64 eps of the camera's size; d likewise (a perspective d as given, an
    orthographic one as a direction: its length is the ray's, which the camera does not fix)."""
    e, d = got
    if not (_finite_vector(e) and _finite_vector(d)):
        raise TypeError(got)
    camera = args[0]
    scale = 64 * EPS * (np.abs(camera.e).max() + max(abs(camera.l), abs(camera.r), abs(camera.b), abs(camera.t))
                        + camera.d + 1.0)
    e_ref, d_ref = expected
    d, d_ref = np.asarray(d), np.asarray(d_ref)
    if camera.projection == "ORTHOGRAPHIC":
        if not np.linalg.norm(d) > 0:
            return False
        d, d_ref, scale_d = d / np.linalg.norm(d), d_ref / np.linalg.norm(d_ref), 64 * EPS
    else:
        scale_d = scale
    return np.abs(np.asarray(e) - e_ref).max() <= scale and np.abs(d - d_ref).max() <= scale_d


def agrees_L(got, expected, args):
    """L (a number or a colour) within 16 eps of kd P: one normalisation, one dot, two products."""
    L = np.broadcast_to(np.asarray(got, dtype=np.float64), (3,))
    return bool(np.all(np.isfinite(L))) and np.abs(L - expected).max() <= 16 * EPS * max(1.0, float(
        np.max(np.abs(args[0])) * args[1]))
