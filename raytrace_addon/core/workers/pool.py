"""The pool of worker processes that trace tiles with the core.

Each worker is a process of the interpreter Blender runs (interpreter.start_checked_children)
running core.workers.worker. Per scene change the scene's arrays go once into shared memory
(arena.flatten_tree: generic over the scene's dataclasses); per render a small job message (the
camera, the settings, where the film lies); per tile only its bounds (TILE), and back its index
and when it was traced (REPLY). The film is shared: workers write their tiles into it, the parent
copies nothing.

No thread of the parent's: the parent hands out tiles and collects replies over pipes it polls
(PoolJob.step), so Blender's main thread can do it in steps; a worker keeps DEPTH tiles in
hand so it never waits for the parent. A pool stays warm between renders and is closed after
IDLE_SECONDS unused (at its next use, or by close_idle()), by close_all() (unregister, file
load, and atexit), and a worker leaves by itself WORKER_IDLE_SECONDS after its last message or
at end of file on its pipe (the parent closed it, or died: no orphan survives a killed Blender).
A worker that dies mid-render ends the render with WorkerDied; the next render starts a new pool.
"""

import atexit
import os
import pickle
import signal
import struct
import threading
import time
import weakref
from collections import deque

import numpy as np

from ..errors import UserError
from . import arena as shared
from .channel import wait_readable
from .interpreter import (InterpreterError, Launch, candidate_interpreters, launch_checked_children,
                          no_interpreter, remember)

IDLE_SECONDS = 120.0
WORKER_IDLE_SECONDS = IDLE_SECONDS + 30.0  # later than the parent's, so it never sends to a leaving worker
DEPTH = 1  # tiles a worker holds: the one it traces (a waiting one would be given before the parent knows who finishes first)
TILE = struct.Struct("<ciiiiii")  # b"T", job, tile index, i0, i1, j0, j1
# b"D" (done) or b"S" (skipped: its job was cancelled), job, tile index, and when the worker began and
# ended tracing it (time.monotonic(), one clock for every process of the machine; 0 when skipped).
REPLY = struct.Struct("<ciidd")
# A film's arena up to KEEP_FILM_BYTES is kept for the next render of the same size and passes (a
# 1920x1080 colour film is 33 MB): creating one costs the parent posix_fallocate's zeroing, and every
# worker its mapping and a page fault a page (numbers in docs/speed.md, "The pool").
KEEP_FILM_BYTES = 64 << 20
KEPT_FILMS = 2  # the F12 size and the viewport's, say
# The most workers a render starts: one a core this process may run on (threads=1024 on a 2-core
# machine would start 1024 processes of 50 MB and more each, for no speed).
CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
PACKAGE = __name__.rsplit(".core.", 1)[0]
ENTRY = "core.workers.worker"

# False: every render traces in this process (code that patches the core's functions, which no
# worker process would see, turns the workers off for itself).
enabled = True
_lock = threading.Lock()  # F12 (Blender's render thread) and the window may both want a pool
_idle = []  # pools not in use, most recently used last
_every = []  # every open pool, in use or not (closed at exit)
_unavailable = []  # why no interpreter passed, once found (until close_all)
_films = []  # FilmArenas kept between renders, most recently used first


class WorkerDied(UserError):
    """A worker process ended during a render (killed, or out of memory)."""


class WorkerFailed(RuntimeError):
    """An error inside a worker that is not the user's: a bug; carries the worker's traceback."""


def _died_message(process):
    try:
        code = process.wait(2.0)
    except Exception:  # still running: it closed its pipe
        code = None
    if code is not None and code < 0:
        try:
            how = f"killed by {signal.Signals(-code).name}"
        except ValueError:
            how = f"killed by signal {-code}"
    else:
        how = "its pipe closed" if code is None else f"exit status {code}"
    return (f"a worker process ended during the render ({how}); the render stopped, "
            "and the next render starts new workers")


class Pool:
    """count worker processes, and what they hold: the scene (by key) and the tiles in hand. Workers
    are started without waiting (launches); admit() takes them in as they pass the check."""

    def __init__(self, count):
        self.children, self.launches = [], []
        self.scene_key, self.scene_arena, self.scene_message = None, None, None
        self.jobs = 0
        self.broken = False
        self.refused = []  # why candidates were refused (not tried again by this pool)
        self.grow(count)

    @property
    def size(self):
        """Workers running or starting."""
        return len(self.children) + sum(len(launch.waiting) for launch in self.launches)

    def grow(self, count):
        """Start workers until there are at least `count`, running or starting (a render of fewer uses
        the first ones: a pool never shrinks, so renders of 1 and 2 workers in turn start no process)."""
        missing = count - self.size
        if missing > 0:
            launch = launch_checked_children(missing)
            if launch is None:
                raise no_interpreter([])
            self.launches.append(launch)
            self.admit()

    def admit(self, timeout=0.0):
        """The workers that passed the interpreter check within `timeout` s, each sent its config. A
        refused launch is made up by a launch of the next candidate, admitted as it reports like any
        (the first start of a session whose first candidate is not Blender's Python: the window's
        thread never waits for it); InterpreterError when none passes and the pool has no worker."""
        added, pending = [], list(self.launches)
        while pending:
            launch = pending.pop(0)
            admitted = launch.admit(ENTRY, timeout)
            if launch.refused:
                instead = self._instead(launch)
                if instead is not None and timeout is None:  # until each has reported
                    pending.append(instead)
            if not launch.waiting:
                self.launches.remove(launch)
            if admitted:
                remember(admitted[0].executable)
            config = pickle.dumps(("config", PACKAGE, WORKER_IDLE_SECONDS))
            for child in admitted:
                child.in_hand, child.scene_key, child.job = 0, None, None
                self.send(child, config)
            added += admitted
        self.children += added
        return added

    def _instead(self, launch):
        """A Launch of the next candidate not refused yet, for the workers `launch` did not start (in
        self.launches), or None when no candidate is left and the workers already running go on."""
        count = launch.count - launch.admitted
        while launch.refused:
            self.refused.append(launch.refused)
            left = [path for path in candidate_interpreters()
                    if not any(why.startswith(path + ":") for why in self.refused)]
            if not left:
                if self.children:
                    return None
                error = no_interpreter(self.refused)
                _unavailable[:] = [str(error)]
                raise error
            launch = Launch(left[0], count)
        self.launches.append(launch)
        return launch

    @property
    def processes(self):
        """Every worker process, running or starting."""
        return [child.process for child in self.children] + [
            child.process for launch in self.launches for child in launch.waiting]

    def waiting_channels(self):
        return [child.channel for launch in self.launches for child in launch.waiting]

    def close(self):
        for launch in self.launches:
            launch.close()
        self.launches = []
        farewell = pickle.dumps(("close",))
        for child in self.children:
            try:
                child.channel.send_bytes(farewell)  # so it leaves the files' names to us
            except OSError:
                pass
            child.channel.close()
        for child in self.children:
            child.close()
        self.children = []
        if self.scene_arena is not None:
            self.scene_arena.unlink()
        self.scene_arena = None

    def send(self, child, data):
        child.sent = time.monotonic()
        try:
            child.channel.send_bytes(data)
        except OSError:
            self.fail(child)

    def idle_for(self):
        """Seconds since the last message to any worker (each leaves WORKER_IDLE_SECONDS after its last)."""
        last = [child.sent for child in self.children] + [launch.started for launch in self.launches]
        return time.monotonic() - min(last, default=time.monotonic())

    def fail(self, child):
        self.broken = True
        message = _died_message(child.process)
        self.close()
        raise WorkerDied(message)

    def share_scene(self, scene):
        """The scene into the pool's arena, unless it holds an equal one; a new scene goes at once to
        every worker of the pool, so none is left with a message naming a removed file. Its file keeps
        its name while it is the pool's scene (a worker that joins a later render maps it then); a
        worker that outlives a killed parent removes it."""
        arrays, skeleton, key = shared.flatten_tree(scene)
        if key != self.scene_key:
            if self.scene_arena is not None:
                self.scene_arena.unlink()
            self.scene_arena = shared.share_arrays(arrays)
            a = self.scene_arena
            self.scene_message = pickle.dumps(("scene", key, a.path, a.size, a.layout, skeleton),
                                              protocol=pickle.HIGHEST_PROTOCOL)
            self.scene_key = key
            self.send_scene(self.children)

    def send_scene(self, children):
        """The pool's scene to those of `children` that do not hold it already."""
        for child in children:
            if child.scene_key != self.scene_key:
                self.send(child, self.scene_message)
                child.scene_key = self.scene_key

    def receive(self, timeout):
        """Every reply the workers have sent, waiting at most `timeout` s for one (or for a starting
        worker's report: admit() takes it)."""
        replies = []
        ready = wait_readable([child.channel for child in self.children] + self.waiting_channels(), timeout)
        for child in [c for c in self.children if c.channel in ready]:
            while True:
                try:
                    frame = child.channel.recv_bytes()
                except (EOFError, OSError):
                    self.fail(child)
                if frame[:1] in (b"D", b"S"):
                    child.in_hand -= 1
                    replies.append((*REPLY.unpack(frame), child.process.pid))
                else:
                    replies.append(pickle.loads(frame))
                    if replies[-1][0] == "attached":
                        child.job = replies[-1][1]
                if not wait_readable([child.channel], 0):
                    break
        return replies


class PoolJob:
    """One render's tiles in the pool (tracer: a core.render.TileTracer with a film arena)."""

    def __init__(self, tracer):
        self.tiles = tracer.tiles
        self.film_arena = tracer.film_arena
        self.queue = deque(range(len(self.tiles)))
        self.remaining = len(self.tiles)
        self.spans = []  # (worker's pid, start, end) of each tile traced, time.monotonic()
        self.open = True
        self.id = 0
        self.count = worker_count(tracer.settings)
        self.pool = acquire(self.count)
        self.children = []  # this render's workers, joined as they start
        try:
            pool = self.pool
            pool.share_scene(tracer.scene)
            pool.jobs += 1
            self.id = pool.jobs
            f = self.film_arena.arena
            self.message = pickle.dumps(("job", self.id, tracer.camera, tracer.settings, tracer.film.outputs,
                                         tracer.film.encoding, tracer.tile_size, f.path, f.size, f.layout),
                                        protocol=pickle.HIGHEST_PROTOCOL)
            self._join()
        except BaseException:
            self.close()
            raise

    def _join(self):
        """The pool's workers, up to this render's count, that have started since the last call."""
        self.pool.admit()
        self.pool.grow(self.count)  # in place of a worker that left before it was admitted
        for child in self.pool.children[len(self.children):self.count]:
            self.pool.send_scene([child])
            self.pool.send(child, self.message)
            self.children.append(child)

    @property
    def starting(self):
        """Whether some of this render's workers are still starting (not yet running, or not yet through
        their first render's setup: the film mapped, the aggregate built)."""
        return len(self.children) < self.count or any(c.job is None for c in self.children)

    def take_last(self):
        """The index of the queue's last tile (the cheapest), taken out for the parent to trace, or None."""
        if not self.queue:
            return None
        self.remaining -= 1
        return self.queue.pop()

    @property
    def done(self):
        return self.remaining == 0

    def _hand_out(self):
        """A tile to every worker with none, then a waiting one to each while the queue still holds a
        tile for every worker: the first tiles (the costliest) go one to each worker, and at the end
        no tile waits in one worker's hand while another has nothing to do."""
        for depth in range(1, DEPTH + 1):
            for child in self.children:
                if child.in_hand < depth and self.queue and (depth == 1 or len(self.queue) >= len(self.children)):
                    index = self.queue.popleft()
                    t = self.tiles[index]
                    self.pool.send(child, TILE.pack(b"T", self.id, index, t.i0, t.i1, t.j0, t.j1))
                    child.in_hand += 1

    def step(self, timeout):
        """Hand out tiles, then the indices of the tiles finished, waiting at most `timeout` s for one
        (None: until one is)."""
        try:
            finished = []
            deadline = None if timeout is None else time.monotonic() + timeout
            while not finished and self.remaining:
                self._join()
                self._hand_out()
                wait = None if deadline is None else max(0.0, deadline - time.monotonic())
                for reply in self.pool.receive(wait):
                    finished += self._take(reply)
                if deadline is not None and time.monotonic() >= deadline:
                    break
            self._hand_out()
        except BaseException:
            self.close()
            raise
        self.remaining -= len(finished)
        return finished

    def _take(self, reply):
        kind, job = reply[0], reply[1]
        if job != self.id:
            return []  # a cancelled render's tile
        if kind == b"D":
            self.spans.append((reply[5], reply[3], reply[4]))
            return [reply[2]]
        if kind == "error":
            _, _, user, message, trace = reply
            raise UserError(message) if user else WorkerFailed(f"{message}\n(in a worker process)\n{trace}")
        return []

    def close(self, wait=True):
        """End the job (finished or not): workers skip its tiles still in hand, and the pool goes back.
        wait: until the workers are through the tile each is tracing (at most one each), so nothing
        writes into the film after; without, a caller that drops the film need not wait."""
        if not self.open:
            return
        self.open = False
        pool = self.pool
        try:
            if not self.done:
                for child in self.children:
                    pool.send(child, pickle.dumps(("cancel", self.id)))
                while wait and any(child.in_hand for child in self.children):
                    pool.receive(None)
        except WorkerDied:
            pass  # the pool is closed; the next render starts another
        finally:
            if pool.broken or any(child.in_hand for child in self.children):
                self.film_arena.unlink()  # a worker may still write a tile into it
            else:
                keep_film(self.film_arena)  # its file stays named: a worker that joins later maps it
            release(pool)


def unavailable():
    """Why no interpreter passed the check (InterpreterError's message), or None if none has failed."""
    return _unavailable[0] if _unavailable else None


class FilmArena:
    """A film's arena and whether a render's film still uses it: its buffers are handed out as new
    views of the mapping each render (views()), so once every array over them (the RenderResult's,
    and any view a caller took of them) is gone, the arena may hold the next render's film."""

    def __init__(self, specs):
        self.arena = shared.Arena.create(specs)
        self.specs = specs
        self.inode = os.stat(self.arena.path).st_ino
        self._views = []  # weak references to the arrays that own the last render's views

    @property
    def path(self):
        return self.arena.path

    def unlink(self):
        self.arena.unlink()

    @property
    def named(self):
        """Its file's name is still its own (a worker that joins a render maps it by name)."""
        try:
            return self.path is not None and os.stat(self.path).st_ino == self.inode
        except OSError:
            return False

    @property
    def free(self):
        """No array over the last render's views lives (a view's base is the array over the mapping
        that every view of it, and every view of those, keeps alive)."""
        return not any(view() is not None for view in self._views)

    def views(self, buffers):
        """New views of the arena, each holding its buffer's fill value."""
        arrays = {}
        for name, (_, _, fill) in buffers.items():
            view = self.arena._view(name)
            arrays[name] = view
            if fill != 0 or self._views:  # a new file's pages are zero; a kept one holds the last film
                view[...] = fill
        self._views = [weakref.ref(view.base if isinstance(view.base, np.ndarray) else view)
                       for view in arrays.values()]
        return arrays


def film_arena(buffers):
    """A FilmArena for a film's buffers (film.film_buffers), each holding its fill value, and
    `handout`, the views to hand the Film: the kept arena of the same buffers no film uses any more
    (its file still named, so every worker of the pool may map it), else a new one."""
    specs = {name: (shape, dtype, "C") for name, (shape, dtype, _) in buffers.items()}
    with _lock:
        kept = next((f for f in _films if f.specs == specs and f.free and f.named), None)
        if kept is not None:
            _films.remove(kept)
    film = kept or FilmArena(specs)
    film.handout = film.views(buffers)  # arena_allocator's, once each: the arena holds no view itself
    return film


def keep_film(film):
    """`film` (a FilmArena whose render is over) kept for a next render of its buffers, if it is small
    enough; the oldest kept beyond KEPT_FILMS go (their files' names removed)."""
    if film.arena.size > KEEP_FILM_BYTES or film.path is None:
        film.unlink()
        return
    with _lock:
        _films.insert(0, film)
        dropped = _films[KEPT_FILMS:]
        del _films[KEPT_FILMS:]
    for old in dropped:
        old.unlink()


def drop_films():
    """Every kept film let go (their files' names removed; the memory goes with the last view)."""
    with _lock:
        dropped = list(_films)
        _films.clear()
    for film in dropped:
        film.unlink()


def arena_allocator(film):
    """A Film allocator handing out film_arena's views."""
    return lambda name, shape, dtype, fill: film.handout.pop(name)


def acquire(count):
    """A pool of at least `count` workers for one render (release() it after): the smallest idle one
    that has them, else the largest, grown, else a new one. Raises InterpreterError (and remembers
    why) when no interpreter passes."""
    with _lock:
        for pool in [p for p in _idle if p.broken or p.idle_for() > IDLE_SECONDS]:
            _close(pool)
        enough = [p for p in _idle if p.size >= count]
        pool = min(enough, key=lambda p: p.size) if enough else max(_idle, key=lambda p: p.size, default=None)
        if pool is not None:
            _idle.remove(pool)
        elif _unavailable:
            raise InterpreterError(_unavailable[0])
    try:
        if pool is None:
            pool = Pool(count)
            with _lock:
                _every.append(pool)
        else:
            pool.grow(count)
    except InterpreterError as error:
        _unavailable[:] = [str(error)]
        raise
    return pool


def worker_count(settings):
    """The workers a render of `settings` (core.Settings) uses: its threads, at most CORES."""
    return max(1, min(int(settings.threads), CORES))


def prepare(settings):
    """Start the workers a render of `settings` (core.Settings) will use, without waiting for them:
    a caller that reads its scene next overlaps their start with the reading."""
    if settings.processes and enabled and unavailable() is None:
        try:
            release(acquire(worker_count(settings)))
        except InterpreterError:
            pass  # remembered: the render says so in its notes


def release(pool):
    with _lock:
        if pool.broken:
            _close(pool)
        else:
            _idle.append(pool)


def _close(pool):
    pool.close()
    for group in (_idle, _every):
        if pool in group:
            group.remove(pool)


def close_idle():
    """Close the pools unused for IDLE_SECONDS (a timer's call)."""
    with _lock:
        for pool in [p for p in _idle if p.idle_for() > IDLE_SECONDS]:
            _close(pool)
        idle = not _every
    if idle:
        drop_films()


def close_all():
    """Close every pool (unregister, file load, exit); one a render is using closes when that render
    lets it go. The next render starts afresh, the interpreter checked again."""
    with _lock:
        for pool in list(_every):
            if pool in _idle:
                _close(pool)
            else:
                pool.broken = True  # release() closes it
        _unavailable.clear()
    drop_films()


atexit.register(close_all)
