"""The entry point of every child process the add-on starts (tile workers, the exercises' grader).

Run by path as a script of the interpreter Blender runs, in isolated mode (`python -I
bootstrap.py ROOT PACKAGE GO_SECONDS`): never a fork of Blender and never Blender's `__main__`
re-imported, so it behaves alike under fork and spawn semantics (Linux, macOS, Windows).
It imports nothing of the add-on until the parent has accepted it: it sets the BLAS
libraries to one thread, imports numpy, reports what it runs (identity()), and waits for
the parent's go, which names the add-on module to run (its main(channel)). End of file on
its pipe (the parent refused it, closed it, or died) ends it.

Standard library only: the parent imports this module too, for identity() and Channel.
"""

import hashlib
import os
import pickle
import select
import struct
import sys

# Each BLAS or OpenMP pool at one thread, before numpy is imported: the workers are the
# parallelism, and a BLAS thread of every worker waiting for a busy core stalls it.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
# glibc's malloc told to keep the memory a child frees (read at its start, so set by the parent): a
# block's arrays are megabytes, which glibc otherwise hands back to the system after each block and
# faults in again on the next (18,000-37,000 page faults a render, 5-25 % of its CPU time; the
# numbers in docs/speed.md). A child's peak memory stays what it was. Other C libraries ignore them.
KEEP_MEMORY = {"MALLOC_MMAP_THRESHOLD_": str(32 << 20), "MALLOC_TRIM_THRESHOLD_": str(1 << 40)}
# What must be equal in the parent and the child for the child to run the parent's code.
CHECKED = ("python", "numpy", "numpy_location", "core")
_HEADER = struct.Struct("<Q")


class Channel:
    """Length-prefixed frames over two file descriptors: bytes, or pickles of plain values."""

    closed = False

    def __init__(self, read_fd, write_fd):
        self.read_fd, self.write_fd = read_fd, write_fd

    def fileno(self):
        return self.read_fd

    def send_bytes(self, data):
        view = memoryview(_HEADER.pack(len(data)) + data)
        while view:
            view = view[os.write(self.write_fd, view):]

    def recv_bytes(self):
        (size,) = _HEADER.unpack(self._read(_HEADER.size))
        return self._read(size)

    def send(self, value):
        self.send_bytes(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))

    def recv(self):
        return pickle.loads(self.recv_bytes())

    def _read(self, size):
        parts = []
        while size:
            part = os.read(self.read_fd, min(size, 1 << 20))
            if not part:
                raise EOFError("the other process closed its pipe")
            parts.append(part)
            size -= len(part)
        return b"".join(parts)


def source_hash(package_dir):
    """SHA-256 of the core's sources (every .py file under PACKAGE/core, by relative path)."""
    core = os.path.join(package_dir, "core")
    digest = hashlib.sha256()
    for folder, dirs, files in os.walk(core):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(f for f in files if f.endswith(".py")):
            path = os.path.join(folder, name)
            digest.update(os.path.relpath(path, core).replace(os.sep, "/").encode() + b"\0")
            with open(path, "rb") as source:
                digest.update(source.read() + b"\0")
    return digest.hexdigest()


def identity(package_dir):
    """What this interpreter runs: its Python, its numpy and where it lies, the core's hash."""
    import numpy

    return {
        "python": sys.version,
        "numpy": numpy.__version__,
        "numpy_location": os.path.realpath(os.path.dirname(numpy.__file__)),
        "core": source_hash(package_dir),
        "executable": sys.executable,
    }


def main():
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"
    root, package, go_seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [root] + [p for p in sys.path if p and os.path.abspath(p) != here]
    # The protocol owns the original stdout; anything printed goes to stderr instead.
    channel = Channel(0, os.dup(1))
    os.dup2(2, 1)
    try:
        channel.send(identity(os.path.join(root, package)))
        if os.name != "nt" and not select.select([channel], [], [], go_seconds)[0]:
            return  # the parent never came to it (it starts workers ahead and admits them at its next render)
        entry = channel.recv()
    except (EOFError, BrokenPipeError):
        return  # refused, or the parent has gone
    import importlib

    importlib.import_module(f"{package}.{entry}").main(channel)


if __name__ == "__main__":
    main()
