"""A tile worker: the loop each process of the pool runs (core.workers.pool says the protocol).

It holds the scene and the film as views of the parent's shared memory, traces the tiles it is
sent with the same TileRenderer as the parent would, and answers each with its index. It
leaves at end of file on its pipe (the parent closed it or died) or after an idle time, and
then removes the names of the shared files it mapped if the parent could not (killed early).
"""

import os
import pickle
import signal
import sys
import time
import traceback
from collections import deque

from ..errors import UserError
from ..film import Film
from ..render import Tile, TileRenderer
from .arena import Arena, rebuild_tree
from .bootstrap import KEEP_MEMORY, THREAD_VARIABLES
from .channel import wait_readable
from .pool import REPLY, TILE

PACKAGE = __name__.rsplit(".core.", 1)[0]


class _Unpickler(pickle.Unpickler):
    """Classes under the parent's package name (in Blender an extension's is bl_ext.REPO.NAME) are ours."""

    def __init__(self, data, parent_package):
        import io

        super().__init__(io.BytesIO(data))
        self.parent_package = parent_package

    def find_class(self, module, name):
        if module == self.parent_package or module.startswith(self.parent_package + "."):
            module = PACKAGE + module[len(self.parent_package):]
        return super().find_class(module, name)


class Worker:
    def __init__(self, channel, parent_package):
        self.channel = channel
        self.parent_package = parent_package
        self.scene, self.scene_key, self.scene_arena = None, None, None
        self.job, self.film_arena, self.renderer = 0, None, None
        self.aggregates = {}  # (scene key, method, dtype): the aggregate, kept across renders of one scene
        self.cancelled = 0
        self.closed = False
        self.mapped = {}  # path: inode, of the shared files mapped

    def loads(self, frame):
        return _Unpickler(frame, self.parent_package).load()

    def serve(self, idle_seconds):
        pending = deque()
        while True:
            if not pending:
                if not wait_readable([self.channel], idle_seconds):
                    return  # idle
                pending.append(self.read())
            while wait_readable([self.channel], 0):
                pending.append(self.read())
            message = pending.popleft()
            if message[0] == "close":
                return
            if message[0] == b"T":
                self.tile(*message[1:])
            else:
                getattr(self, "on_" + message[0])(*message[1:])

    def read(self):
        """The next message, decoded; a cancel takes effect at once (tiles already waiting are skipped)."""
        frame = self.channel.recv_bytes()
        message = TILE.unpack(frame) if frame[:1] == b"T" else self.loads(frame)
        if message[0] == "cancel":
            self.cancelled = max(self.cancelled, message[1])
        elif message[0] == "close":
            self.closed = True
        return message

    def map(self, path, size, layout):
        arena = Arena.attach(path, size, layout)
        try:
            self.mapped[path] = os.stat(path).st_ino
        except OSError:
            pass
        return arena

    def holds(self, arena, path):
        """Whether `arena` is the mapping of the file `path` names now (the parent keeps a film's file
        for the next render of its size: its pages stay mapped here, no fault per page)."""
        try:
            return arena is not None and arena.path == path and os.stat(path).st_ino == self.mapped.get(path)
        except OSError:
            return False

    def on_ping(self):
        names = THREAD_VARIABLES + tuple(KEEP_MEMORY)
        self.channel.send(("pong", os.getpid(), {name: os.environ.get(name) for name in names}))

    def on_cancel(self, job):
        pass  # taken in read()

    def on_scene(self, key, path, size, layout, skeleton):
        try:
            self.scene_arena = self.map(path, size, layout)
        except FileNotFoundError:
            # A newer scene replaced it before this worker came to it; that one's message follows.
            self.scene, self.scene_key, self.scene_arena, self.aggregates = None, None, None, {}
            return
        self.scene = rebuild_tree(skeleton, self.scene_arena, self.loads)
        self.scene_key = key
        self.aggregates = {}

    def on_job(self, job, camera, settings, outputs, encoding, tile_size, path, size, layout):
        self.job, self.renderer = job, None
        try:
            if not self.holds(self.film_arena, path):
                self.film_arena = None  # the last film's mapping goes before the next is made
                self.film_arena = self.map(path, size, layout)
        except FileNotFoundError:
            return  # the render was over (its film let go) before this worker came to it
        try:
            film = Film(camera, outputs, encoding, allocate=lambda name, *_: self.film_arena.arrays[name])
            key = (self.scene_key, settings.method, settings.dtype)
            self.renderer = TileRenderer(camera, self.scene, settings, film, tile_size, self.aggregates.get(key))
            self.aggregates = {key: self.renderer.aggregate}
            self.channel.send(("attached", job))
        except Exception as error:
            self.fail(job, error)

    def tile(self, job, index, i0, i1, j0, j1):
        if job != self.job or job <= self.cancelled or self.renderer is None:
            self.channel.send_bytes(REPLY.pack(b"S", job, index, 0.0, 0.0))
            return
        start = time.monotonic()
        try:
            self.renderer.render_tile(Tile(i0, i1, j0, j1))
        except Exception as error:
            self.channel.send_bytes(REPLY.pack(b"S", job, index, 0.0, 0.0))
            self.fail(job, error)
            return
        self.channel.send_bytes(REPLY.pack(b"D", job, index, start, time.monotonic()))

    def fail(self, job, error):
        """Tell the parent (a UserError's message is the user's), and trace no more of this job."""
        self.renderer = None
        trace = traceback.format_exc()
        if not isinstance(error, UserError):
            print(trace, file=sys.stderr)
        self.channel.send(("error", job, isinstance(error, UserError), str(error), trace))

    def forget_files(self):
        """Remove the shared files' names the parent left: it died (end of file with no "close" first)
        before it could. A parent that closed us removes its own, and may keep some for its next pool."""
        if self.closed:
            return
        for path, inode in self.mapped.items():
            try:
                if os.stat(path).st_ino == inode:
                    os.unlink(path)
            except OSError:
                pass


def main(channel):
    """Serve the parent until its pipe ends or the pool has been idle long enough."""
    # A Ctrl-C in the terminal reaches the whole process group: the parent decides, and closes us.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _, parent_package, idle_seconds = channel.recv()
    worker = Worker(channel, parent_package)
    try:
        worker.serve(idle_seconds)
    except (EOFError, BrokenPipeError):
        pass  # the parent has gone
    finally:
        worker.forget_files()
