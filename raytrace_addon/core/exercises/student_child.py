"""The grader's child process: the student's file loaded and its functions called.

Started by grading.StudentProcess through workers.interpreter.start_checked_child (the
interpreter Blender runs, checked), so numpy arrays pass as pickles. The parent's first
message sets the limits (resource.setrlimit: CPU seconds and address space, where the
system has them), the working directory (a temporary one) and the file; the student's
output goes to a file there, not to the parent's terminal. Each request is then a list
of calls of one function, answered one message per call: {"value": ...} with the result
as plain floats and lists, or {"error": "Type: message", "line": N}. This is no sandbox:
the student's code can do what the user running it can do.
"""

import importlib.util
import os
import sys
import traceback

FUNCTIONS = ("viewing_ray", "intersect", "lambert")
OUTPUT = "output.txt"


def set_limits(cpu_seconds, memory_bytes):
    """CPU time (SIGXCPU ends the process) and address space beyond what it uses now."""
    try:
        import resource
    except ImportError:  # Windows: the parent's wall-clock limit is all there is
        return
    resource.setrlimit(resource.RLIMIT_CPU, (cpu_seconds, cpu_seconds + 1))
    try:
        with open("/proc/self/statm") as statm:
            used = int(statm.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        resource.setrlimit(resource.RLIMIT_AS, (used + memory_bytes, used + memory_bytes))
    except (OSError, ValueError):  # no /proc (macOS): the data segment instead
        resource.setrlimit(resource.RLIMIT_DATA, (memory_bytes, memory_bytes))


def plain(value):
    """The student's result as floats and lists (None stays); anything else says its type."""
    if value is None:
        return None
    if isinstance(value, (bool, str, bytes)):
        raise TypeError(f"returned {type(value).__name__} {value!r}, not a number")
    if isinstance(value, (list, tuple)):
        return [plain(item) for item in value]
    if hasattr(value, "tolist"):  # a numpy array or number: lists of Python numbers, or one
        items = value.tolist()
        return [plain(item) for item in items] if isinstance(items, list) else plain(items)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise TypeError(f"returned {type(value).__name__}, not a number") from None


def student_line(error, path):
    """The line of the student's file where the error was raised (the innermost such frame)."""
    frames = [f for f in traceback.extract_tb(error.__traceback__) if os.path.abspath(f.filename) == path]
    return frames[-1].lineno if frames else None


def call(function, args, path):
    try:
        return {"value": plain(function(*args))}
    except BaseException as error:  # noqa: B036 (SystemExit and all: the student's code must not end us)
        if isinstance(error, KeyboardInterrupt):
            raise
        return {"error": f"{type(error).__name__}: {error}", "line": student_line(error, path)}


def load(path):
    sys.path.insert(0, os.path.dirname(path))
    spec = importlib.util.spec_from_file_location("student", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(channel):
    config = channel.recv()
    os.chdir(config["cwd"])
    # The protocol's pipe moves off stdin, which reads as empty: the student's input() or
    # sys.stdin.read() must not eat our messages (nor wait for them).
    channel.read_fd = os.dup(channel.read_fd)
    os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
    output = os.open(OUTPUT, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.dup2(output, 1)
    os.dup2(output, 2)
    set_limits(config["cpu"], config["memory"])
    path = config["path"]
    try:
        module = load(path)
    except BaseException as error:  # noqa: B036
        channel.send({"error": f"{type(error).__name__}: {error}", "line": student_line(error, path)})
        return
    functions = {name: getattr(module, name, None) for name in FUNCTIONS}
    channel.send({"missing": [name for name, f in functions.items() if not callable(f)]})
    while True:
        try:
            name, calls = channel.recv()
        except EOFError:
            return
        for args in calls:
            channel.send(call(functions[name], args, path))
