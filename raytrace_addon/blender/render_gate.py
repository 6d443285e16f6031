"""Blender's main thread held in a timer of ours while the render thread enters the engine's Python.

Blender keeps one global flag that forbids Python to write blend data while a draw() runs. Every
Python callback saves it, sets its own value and restores the saved one when it returns
(bpy_class_call in Blender's bpy_rna.cc), on whichever thread it runs, and F12 calls the engine's
update_render_passes() and render() on the render job's thread. Entered while the main thread is
inside a Python draw() that has let the GIL go (a sleep, or a loop longer than Python's switch
interval), they save "forbidden", and, returning after that draw has ended, restore it for good:
every later write from a timer or a script fails ("can't modify blend data in this state
(drawing/rendering)"). tests/window reproduces it; docs/blender.md says what is proven. It is the
render thread's entry that races, not our tiles: with the tiles in worker processes it is needed as before.

A timer is the one place where the main thread is inside no such callback (timers leave the flag
alone). So before the render thread enters the engine's Python (the render_pre handler, and the end
of a view layer's render() before the next one's), it waits until the main thread sits in
MainThreadGate.tick; the engine's render() lets it go once entered, and so do render_post and
render_cancel. A render on the main thread (blender -b, a script's EXEC render) has nothing beside it.

The timer runs only while a scene of the file renders with our engine (or a render job runs): it
stops itself otherwise, and is started again on the main thread when a scene's engine is set (a
message bus subscription), after a file load, after an undo or redo (neither publishes the
change), and after a depsgraph update that finds a scene of ours without it (a scene appended or
linked from another file publishes nothing either). The render thread cannot start it: Blender's
timers are not thread-safe. A render that finds the timer stopped all the same does not wait for
it: it goes unguarded at once, as every render did before this guard.
"""

import threading
import time

import bpy

from .engine_id import ENGINE_ID

POLL_INTERVAL = 0.05  # seconds between two looks of the main thread's timer: a render waits about this long
# The longest a render thread waits for the main thread; busy longer, the entry goes unguarded. Timers
# run between two redraws, and under Xvfb with Mesa's software GL on a busy 2-core machine a redraw
# of the window took 1 to 2 s (the main thread waiting for llvmpipe, seen with gdb): the render
# thread waited 0.6 to 2.1 s there (8 runs). A stuck flag costs a restart, a wait only time.
HOLD_WAIT = 10.0
# The longest the main thread stays held: the render thread's C work between render_pre and
# render() (the render's depsgraph evaluated), or between two view layers.
HOLD_LIMIT = 5.0


def on_render_thread():
    return not bpy.app.background and threading.current_thread() is not threading.main_thread()


class MainThreadGate:
    """Requests (from the render thread) that the main thread wait in tick() until released.

    Requests are numbered, so a hold granted for one request never answers a later one.
    """

    def __init__(self):
        self._lock = threading.Condition()
        self._wanted = 0  # the latest request
        self._holding = 0  # the request the main thread is held for (0: none)
        self._released = 0  # requests up to this one need no hold any more
        self.holds = 0  # holds granted (the window test reads these two)
        self.misses = 0  # requests that waited HOLD_WAIT in vain
        self.unguarded = 0  # requests made while the timer was stopped (not waited for)
        self.timer_running = False  # set on the main thread as the timer starts and stops
        self.last_wait = None  # seconds the last request waited for the main thread

    def hold_main_thread(self):
        """Render thread: True once the main thread is held in tick(); False after HOLD_WAIT, or
        at once on the main thread."""
        if not on_render_thread():
            return False
        start = time.perf_counter()
        with self._lock:
            if not self.timer_running:
                self.unguarded += 1
                self.last_wait = 0.0
                return False
            self._wanted += 1
            ticket = self._wanted
            held = self._lock.wait_for(lambda: self._holding == ticket, HOLD_WAIT)
            self.last_wait = time.perf_counter() - start
            if held:
                return True
            self._released = max(self._released, ticket)  # given up: the timer must not hold for it
            self.misses += 1
            return False

    def release_main_thread(self):
        """The render thread is inside the engine's Python (or has finished): the main thread goes on."""
        with self._lock:
            self._released = self._wanted
            self._lock.notify_all()

    def tick(self):
        """The main thread's timer: held here while a request is pending; None (stopped) once no
        render of ours can start."""
        with self._lock:
            if self._wanted > self._released:
                ticket = self._holding = self._wanted
                self.holds += 1
                self._lock.notify_all()
                self._lock.wait_for(lambda: self._released >= ticket, HOLD_LIMIT)
                self._holding = 0
            self.timer_running = _renders_may_need_it()
        return POLL_INTERVAL if self.timer_running else None


gate = MainThreadGate()
_tick = gate.tick  # one bound method, so the timer is found registered


def _is_ours(scene):
    return scene is not None and scene.render.engine == ENGINE_ID


def _renders_may_need_it():
    """A render of ours may start (any scene, as a compositor's Render Layers node renders others
    too), or a render job runs (its next view layer asks again, whatever the engine is by then)."""
    return any(_is_ours(scene) for scene in bpy.data.scenes) or bpy.app.is_job_running("RENDER")


@bpy.app.handlers.persistent
def _start_timer(*_):
    """On the main thread; the timer's first tick decides whether it keeps running."""
    if not bpy.app.timers.is_registered(_tick):
        with gate._lock:
            gate.timer_running = True
        bpy.app.timers.register(_tick, first_interval=POLL_INTERVAL, persistent=True)


@bpy.app.handlers.persistent
def _depsgraph_updated(*_):
    """After every depsgraph update, so cheap: a look at the timer and at each scene's engine."""
    if not bpy.app.timers.is_registered(_tick) and _renders_may_need_it():
        _start_timer()


_ENGINE_SET = object()  # the owner of our message bus subscription


def _subscribe_to_engine_changes():
    bpy.msgbus.clear_by_owner(_ENGINE_SET)
    # Any scene's render settings: the message comes on the main thread after the change.
    bpy.msgbus.subscribe_rna(key=(bpy.types.RenderSettings, "engine"), owner=_ENGINE_SET, args=(),
                             notify=_start_timer)


@bpy.app.handlers.persistent
def _file_loaded(*_):
    _subscribe_to_engine_changes()  # a file load drops every subscription
    _start_timer()


@bpy.app.handlers.persistent
def _render_pre(scene, *_):
    if _is_ours(scene):
        gate.hold_main_thread()


@bpy.app.handlers.persistent
def _render_end(scene, *_):
    gate.release_main_thread()


_HANDLERS = (("render_pre", _render_pre), ("render_post", _render_end), ("render_cancel", _render_end))
# A window only: in background mode every render runs on the main thread (and a timer left
# registered made the bpy 4.2 module crash at exit).
_WINDOW_HANDLERS = (("load_post", _file_loaded), ("undo_post", _start_timer), ("redo_post", _start_timer),
                    ("depsgraph_update_post", _depsgraph_updated))


def register():
    for name, handler in _HANDLERS + (() if bpy.app.background else _WINDOW_HANDLERS):
        getattr(bpy.app.handlers, name).append(handler)
    if not bpy.app.background:
        _subscribe_to_engine_changes()
        _start_timer()


def unregister():
    for name, handler in _HANDLERS + _WINDOW_HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if handler in handlers:
            handlers.remove(handler)
    bpy.msgbus.clear_by_owner(_ENGINE_SET)
    if bpy.app.timers.is_registered(_tick):
        bpy.app.timers.unregister(_tick)
    gate.timer_running = False
    gate.release_main_thread()
