"""Memory shared with the workers: file-backed mappings, and the scene sent through them.

An Arena is one file mapped by the parent and every worker. It lies in /dev/shm when that
has room and elsewhere in the temporary directory (a container's /dev/shm is often 64 MiB),
there only while the disk keeps half its free space and DISK_RESERVE: posix_fallocate
reserves its pages first, so a full tmpfs is an error here, not a SIGBUS when a tile writes.
Plain files and mmap, not multiprocessing.shared_memory, whose attaching processes below
Python 3.13 may unlink a segment when they exit.

A file's name lives only while workers may still need to map it: the owner removes it once
every worker has (the mapping stays until the last array over it goes), when the Arena is
collected, and at exit. A process killed first leaves the file behind, so every file is
named raytrace-PID-....arena and its owner holds a lock on it (flock, released by the kernel
when the owner dies, whatever its PID namespace); the first arena a process creates sweeps
the unlocked ones older than SWEEP_AGE from every directory arenas use.

The scene travels generically (flatten_tree, share_arrays, rebuild_tree): every numpy array reachable from
the scene's dataclasses (SceneData, Shapes, Materials, Lights, any shape kind added later),
their derived attributes included, goes into one arena; the rest is a small skeleton pickled
once per scene change. Workers rebuild the objects without running __post_init__.
"""

import dataclasses
import hashlib
import mmap
import os
import pickle
import re
import tempfile
import time
import weakref

import numpy as np

try:
    import fcntl
except ImportError:  # Windows: no flock; a killed owner's files stay (the temporary directory's cleanup)
    fcntl = None

ALIGN = 64  # bytes: every array starts on a cache line
# Where an arena's file may lie, tried in order; the temporary directory comes last.
SHARED_MEMORY_DIRECTORIES = ["/dev/shm"] if os.path.isdir("/dev/shm") else []
DISK_RESERVE = 1 << 30  # bytes an arena on disk leaves free at least
SWEEP_AGE = 60.0  # s: a younger unlocked file may be one whose owner is about to lock it
PREFIX, SUFFIX = "raytrace-", ".arena"
_OWNED_NAME = re.compile(r"raytrace-[0-9]+-[^/]*\.arena\Z")  # PREFIX, the owner's PID, mkstemp's letters
_swept = []  # the directories this process has swept


def directories():
    """Where arenas' files may lie, in the order they are tried."""
    return [*SHARED_MEMORY_DIRECTORIES, tempfile.gettempdir()]


def _room(directory, size):
    """Whether `directory` can take a file of `size` bytes (on disk: leaving half the free space)."""
    try:
        stat = os.statvfs(directory)
    except (OSError, AttributeError):
        return True  # no statvfs (Windows): posix_fallocate or the mapping itself decides
    free = stat.f_bavail * stat.f_frsize
    if directory in SHARED_MEMORY_DIRECTORIES:
        return free >= size
    return free - size >= max(DISK_RESERVE, free // 2)


def _reserve(directory, size):
    """(descriptor, path) of a new file of `size` bytes in `directory`, locked by this process
    and its pages reserved, or None if there is no room."""
    if not _room(directory, size):
        return None
    try:
        descriptor, path = tempfile.mkstemp(prefix=f"{PREFIX}{os.getpid()}-", suffix=SUFFIX, dir=directory)
    except OSError:
        return None
    try:
        if fcntl is not None:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        if hasattr(os, "posix_fallocate"):
            os.posix_fallocate(descriptor, 0, size)
        else:
            os.ftruncate(descriptor, size)
    except OSError:
        os.close(descriptor)
        os.unlink(path)
        return None
    return descriptor, path


def _remove(path, descriptor):
    """Remove an owned file's name, then let go of its lock."""
    try:
        os.unlink(path)
    except OSError:
        pass  # gone already; on Windows a mapped file cannot be removed
    try:
        os.close(descriptor)
    except OSError:
        pass


def sweep(directory, now=None):
    """Remove the arena files in `directory` that no living process holds (their owner was
    killed before it could), leaving those younger than SWEEP_AGE; the names removed."""
    if fcntl is None:
        return []
    now = time.time() if now is None else now
    removed = []
    try:
        names = [n for n in os.listdir(directory) if _OWNED_NAME.match(n)]
    except OSError:
        return []
    for name in names:
        path = os.path.join(directory, name)
        try:
            descriptor = os.open(path, os.O_RDONLY)
        except OSError:
            continue
        try:
            status = os.fstat(descriptor)
            if now - status.st_mtime < SWEEP_AGE:
                continue
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if os.stat(path).st_ino == status.st_ino:
                os.unlink(path)
                removed.append(name)
        except OSError:
            pass  # locked: its owner lives; or gone meanwhile
        finally:
            os.close(descriptor)
    return removed


def _sweep_once():
    for directory in directories():
        if directory not in _swept:
            _swept.append(directory)
            sweep(directory)


class Arena:
    """One shared mapping holding named arrays: layout[name] = (offset, shape, dtype, order)."""

    def __init__(self, path, size, layout, mapping, descriptor=None):
        self.path, self.size, self.layout = path, size, layout
        self.mapping, self.owner = mapping, descriptor is not None
        self.arrays = {name: self._view(name) for name in layout}
        # The owner's: removes the name at unlink(), when collected, or at exit.
        self._remove = weakref.finalize(self, _remove, path, descriptor) if self.owner else None

    @classmethod
    def create(cls, specs):
        """A new arena for specs {name: (shape, dtype, order)}, its file in the first directory with room."""
        layout, size = {}, 0
        for name, (shape, dtype, order) in specs.items():
            layout[name] = (size, tuple(shape), np.dtype(dtype).str, order)
            size += -(-int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize // ALIGN) * ALIGN
        size = max(size, mmap.PAGESIZE)
        _sweep_once()
        for directory in directories():
            reserved = _reserve(directory, size)
            if reserved is not None:
                break
        else:
            raise MemoryError(f"no room for {size:,} bytes of memory shared with the workers")
        descriptor, path = reserved
        try:
            mapping = mmap.mmap(descriptor, size)
        except BaseException:
            _remove(path, descriptor)
            raise
        return cls(path, size, layout, mapping, descriptor)

    @classmethod
    def attach(cls, path, size, layout):
        """The arena `path` as a worker sees it (its arrays read-write views)."""
        with open(path, "r+b") as file:
            mapping = mmap.mmap(file.fileno(), size)
        return cls(path, size, layout, mapping)

    def _view(self, name):
        offset, shape, dtype, order = self.layout[name]
        count = int(np.prod(shape, dtype=np.int64))
        flat = np.frombuffer(self.mapping, dtype=np.dtype(dtype), count=count, offset=offset)
        return flat.reshape(shape, order=order)

    def unlink(self):
        """Remove the file's name (the owner's, once every worker has mapped it); the memory stays
        while any array over it lives."""
        if self.owner and self.path is not None:
            self._remove()
            self.path = None


# -- the scene, generically ------------------------------------------------------------------

class _Array:
    """Where an array of the tree lies in the arena."""

    def __init__(self, name):
        self.name = name


class _Object:
    """A dataclass instance: its class and every attribute in its __dict__, shared."""

    def __init__(self, cls, attributes):
        self.cls, self.attributes = cls, attributes


def _order(array):
    return "F" if array.flags.f_contiguous and not array.flags.c_contiguous else "C"


def _skeleton(value, arrays, seen):
    if isinstance(value, np.ndarray) and value.dtype != object:
        if id(value) not in seen:
            seen[id(value)] = _Array(str(len(arrays)))
            arrays.append(value)
        return seen[id(value)]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _Object(type(value), {k: _skeleton(v, arrays, seen) for k, v in vars(value).items()})
    if type(value) in (tuple, list):
        return type(value)(_skeleton(v, arrays, seen) for v in value)
    if type(value) is dict:
        return {k: _skeleton(v, arrays, seen) for k, v in value.items()}
    return value


def flatten_tree(value):
    """(arrays, skeleton, key) of `value` (a SceneData): its arrays, the rest pickled with a
    placeholder for each, and a digest of both (equal for equal scenes)."""
    arrays, seen = [], {}
    skeleton = pickle.dumps(_skeleton(value, arrays, seen), protocol=pickle.HIGHEST_PROTOCOL)
    digest = hashlib.blake2b(skeleton, digest_size=16)
    for array in arrays:
        digest.update(repr((array.shape, array.dtype.str, _order(array))).encode())
        if array.size:
            digest.update(np.ascontiguousarray(array).view(np.uint8).ravel())
    return arrays, skeleton, digest.hexdigest()


def share_arrays(arrays):
    """A new arena holding copies of `arrays` (flatten_tree's), named by their place in the list."""
    arena = Arena.create({str(k): (a.shape, a.dtype, _order(a)) for k, a in enumerate(arrays)})
    for index, array in enumerate(arrays):
        arena.arrays[str(index)][...] = array
    return arena


def rebuild_tree(skeleton, arena, loads=pickle.loads):
    """The value flatten_tree flattened, its arrays read-only views of `arena`."""
    for array in arena.arrays.values():
        array.flags.writeable = False
    return _rebuild(loads(skeleton), arena.arrays)


def _rebuild(node, arrays):
    if isinstance(node, _Array):
        return arrays[node.name]
    if isinstance(node, _Object):
        value = node.cls.__new__(node.cls)
        for name, attribute in node.attributes.items():
            object.__setattr__(value, name, _rebuild(attribute, arrays))
        return value
    if type(node) in (tuple, list):
        return type(node)(_rebuild(v, arrays) for v in node)
    if type(node) is dict:
        return {k: _rebuild(v, arrays) for k, v in node.items()}
    return node
