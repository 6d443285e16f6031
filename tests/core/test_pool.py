"""The worker pool (core.workers): the image of every worker count, tile size and tile order
is the in-process image bit for bit; the scene travels generically; only a tile's bounds go
per tile; the film falls back to a file when /dev/shm has no room; cancelling, a killed
worker and a killed parent leave nothing behind."""

import dataclasses
import errno
import gc
import os
import random
import signal
import subprocess
import sys
import textwrap
import threading
import time
from dataclasses import replace

import numpy as np
import pytest

from raytrace_addon.bench.sweep import KINDS
from raytrace_addon.core import SRGB8, Settings, TileTracer, render
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.errors import UserError
from raytrace_addon.core.workers import arena, interpreter, pool

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUTPUTS = ("distance", "object_index", "normal", "position", "direction")


def same(a, b):
    """Every buffer of two RenderResults equal bit for bit (nan where nan)."""
    for name in ("rgba", "rgba8") + OUTPUTS:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert x.dtype == y.dtype and x.shape == y.shape, name
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name


def shuffled(tracer, seed):
    random.Random(seed).shuffle(tracer.tiles)
    return tracer


def traced(camera, scene, settings, outputs=OUTPUTS, encoding="linear", seed=None):
    tracer = TileTracer(camera, scene, settings, outputs, encoding)
    if seed is not None:
        shuffled(tracer, seed)
    for _ in tracer.run():
        pass
    assert tracer.result.complete and not tracer.result.notes
    return tracer.result


KIND_NAMES = ("soft 2x2 f32 textbook", "nested glass", "ellipsoids f32 textbook", "transparent glass 2x2",
              "orthographic 2x2", "sizes f32 textbook")


@pytest.mark.parametrize("kind", KIND_NAMES)
def test_the_image_is_the_in_process_image_whatever_the_workers_tiles_and_order(kind):
    build, settings = KINDS[kind]
    camera, scene = build(48, 27)
    here = traced(camera, scene, replace(settings, processes=False, threads=1))
    cores, pool.CORES = pool.CORES, 3  # three workers even on a 2-core machine
    try:
        for workers, tile_size, seed in ((1, None, None), (2, 7, 1), (3, 16, 2), (2, 5, 3)):
            chosen = replace(settings, processes=True, threads=workers, tile_size=tile_size)
            same(traced(camera, scene, chosen, seed=seed), here)
    finally:
        pool.CORES = cores
        pool.close_all()  # no pool of more workers than cores left for the next tests


def test_a_render_starts_at_most_one_worker_a_core_and_says_so():
    camera, scene = demo_camera(40, 24), demo_scene()
    pool.close_all()
    result = render(camera, scene, Settings(threads=pool.CORES + 3, tile_size=8))
    assert result.complete and all(p.size <= pool.CORES for p in pool._every)
    assert result.notes == [f"traced in {pool.CORES} worker processes, one a core, not the {pool.CORES + 3} "
                            "threads asked for"]
    same(result, render(camera, scene, Settings(processes=False, threads=1)))


def test_flat_shapes_travel_to_the_workers_too():
    from test_solids import mixed_scene

    camera, scene = demo_camera(48, 27), mixed_scene()
    here = traced(camera, scene, Settings(processes=False, threads=1))
    same(traced(camera, scene, Settings(threads=2, tile_size=6, dtype="float32", method="textbook"), seed=5),
         traced(camera, scene, Settings(processes=False, threads=1, dtype="float32", method="textbook")))
    same(traced(camera, scene, Settings(threads=2, tile_size=6), seed=6), here)


def test_8_bit_films_are_the_in_process_film():
    camera, scene = demo_camera(64, 36), demo_scene()
    here = traced(camera, scene, Settings(processes=False, threads=1), (), SRGB8)
    same(traced(camera, scene, Settings(threads=2, tile_size=9), (), SRGB8, seed=4), here)
    assert here.rgba is None and here.rgba8 is not None


def test_render_and_its_threads_setting_go_to_the_workers():
    camera, scene = demo_camera(40, 24), demo_scene()
    pool.close_all()
    result = render(camera, scene, Settings(threads=2, tile_size=8), outputs=("distance",))
    assert result.complete and not result.notes
    assert [p.size for p in pool._idle] == [2]
    same_as = render(camera, scene, Settings(processes=False, threads=1), outputs=("distance",))
    assert np.array_equal(result.rgba, same_as.rgba) and np.array_equal(result.distance, same_as.distance)


@dataclasses.dataclass
class Boxes:  # a shape kind the pool has never heard of
    corner: np.ndarray

    def __post_init__(self):
        self.extent = self.corner * 2.0  # derived, like Shapes.inverse


def test_the_scene_travels_generically_derived_arrays_included():
    scene = demo_scene()
    scene.boxes = Boxes(np.arange(6.0).reshape(2, 3))
    arrays, skeleton, key = arena.flatten_tree(scene)
    shared = arena.share_arrays(arrays)
    try:
        again = arena.rebuild_tree(skeleton, shared)
    finally:
        shared.unlink()
    assert np.array_equal(again.boxes.extent, scene.boxes.extent)
    for name, value in vars(scene.shapes).items():
        assert np.array_equal(getattr(again.shapes, name), value), name
    assert np.shares_memory(again.shapes.inverse, np.frombuffer(shared.mapping, np.uint8))
    assert not again.shapes.inverse.flags.writeable and again.names == scene.names
    assert arena.flatten_tree(again)[2] == key
    scene.boxes.corner[0, 0] = 9.0
    assert arena.flatten_tree(scene)[2] != key  # a changed array is a changed scene


def test_per_tile_only_the_bounds_are_sent(monkeypatch):
    monkeypatch.setattr(pool, "enabled", True)
    pool.prepare(Settings(threads=2))
    for started in pool._idle:
        started.admit(None)  # every worker running (a starting pool's run() traces tiles here)
    sent = []
    original = pool.Pool.send
    monkeypatch.setattr(pool.Pool, "send", lambda self, child, data: (sent.append(bytes(data)), original(self, child, data))[1])
    camera, scene = demo_camera(40, 24), demo_scene()
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=8))
    while not tracer.finished:
        tracer.step(None)  # steps trace nothing here: every tile goes to a worker
    tiles = [frame for frame in sent if frame[:1] == b"T"]
    assert len(tiles) == len(tracer.tiles) and all(len(frame) == pool.TILE.size for frame in tiles)
    # Besides them, at most the scene (once per change) and one job message per worker.
    assert len(sent) - len(tiles) <= 2 * 2


def test_each_tile_a_worker_traced_comes_back_with_when_it_traced_it():
    """tracer.spans: one (pid, start, end) per tile a worker traced, on the parent's monotonic clock,
    within the render, by the render's workers (bench.parallel's time stamps)."""
    camera, scene = demo_camera(96, 54), demo_scene()
    pool.prepare(Settings(threads=2))
    for started in pool._idle:
        started.admit(None)
    start = time.monotonic()
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=8))
    while not tracer.finished:
        tracer.step(None)  # steps trace nothing here: every tile goes to a worker
    end = time.monotonic()
    pids = {child.process.pid for child in tracer._job.children}
    assert len(tracer.spans) == len(tracer.tiles)
    assert all(pid in pids and start <= begun <= ended <= end for pid, begun, ended in tracer.spans)


def test_the_film_goes_to_a_file_when_shared_memory_has_no_room(monkeypatch, tmp_path):
    monkeypatch.setattr(pool, "enabled", True)
    full = str(tmp_path / "shm")
    os.mkdir(full)
    real_fallocate = os.posix_fallocate

    def no_room(descriptor, offset, length):
        if os.readlink(f"/proc/self/fd/{descriptor}").startswith(full):
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fallocate(descriptor, offset, length)

    monkeypatch.setattr(arena, "SHARED_MEMORY_DIRECTORIES", [full])
    monkeypatch.setattr(os, "posix_fallocate", no_room)
    camera, scene = demo_camera(40, 24), demo_scene()
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=8))
    assert os.path.dirname(tracer.film_arena.path) != full and not os.listdir(full)
    for _ in tracer.run():
        pass
    same(tracer.result, traced(camera, scene, Settings(processes=False, threads=1), ()))


def test_a_small_tmpfs_is_not_used_beyond_its_room(tmp_path):
    """A real tmpfs of 1 MiB (root only): a 2 MiB film lands in the temporary directory."""
    small = tmp_path / "small"
    small.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(small)],
                      capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        saved = arena.SHARED_MEMORY_DIRECTORIES
        arena.SHARED_MEMORY_DIRECTORIES = [str(small)]
        big = arena.Arena.create({"rgba": ((256, 512, 4), np.float32, "C")})
        fits = arena.Arena.create({"rgba": ((16, 16, 4), np.float32, "C")})
        assert not big.path.startswith(str(small)) and fits.path.startswith(str(small))
        big.arrays["rgba"][...] = 1.0  # every page written: no SIGBUS
        big.unlink(), fits.unlink()
        del big, fits
        gc.collect()
    finally:
        arena.SHARED_MEMORY_DIRECTORIES = saved
        assert subprocess.run(["umount", str(small)]).returncode == 0


def test_no_helper_thread_in_the_parent():
    camera, scene = demo_camera(40, 24), demo_scene()
    before = threading.active_count()
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=8))
    while not tracer.finished:
        tracer.step(timeout=None)
        assert threading.active_count() == before


def wait_until_gone(pids, seconds=60.0):
    deadline = time.monotonic() + seconds
    alive = set(pids)
    while alive and time.monotonic() < deadline:
        for pid in list(alive):
            try:
                os.kill(pid, 0)
                with open(f"/proc/{pid}/stat") as stat:
                    if stat.read().split(")")[-1].split()[0] == "Z":
                        alive.discard(pid)
            except (ProcessLookupError, FileNotFoundError):
                alive.discard(pid)
        time.sleep(0.1)
    return alive


def worker_pids():
    return [process.pid for p in pool._every for process in p.processes]


def test_cancelling_stops_within_a_tile_per_worker_and_the_next_render_is_whole():
    camera, scene = demo_camera(96, 54), demo_scene()
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=4))
    assert len(tracer.tiles) > 100
    collected = tracer.step(timeout=None)
    workers = tracer._job.pool
    tracer.cancel()
    # Once cancel() is back, nothing more is written: each worker traced at most the tiles it held.
    assert not any(child.in_hand for child in workers.children)
    rgba = tracer.result.rgba.copy()
    touched = [t for t in tracer.tiles if (rgba[t.j0:t.j1, t.i0:t.i1, 3] == 1).all()]
    untouched = [t for t in tracer.tiles if (rgba[t.j0:t.j1, t.i0:t.i1] == 0).all()]
    assert len(touched) + len(untouched) == len(tracer.tiles)
    assert all(t in touched for t in collected)
    assert len(touched) <= len(collected) + workers.size * pool.DEPTH
    time.sleep(0.5)
    assert np.array_equal(tracer.result.rgba, rgba)
    same(traced(camera, scene, Settings(threads=2, tile_size=4), ()),
         traced(camera, scene, Settings(processes=False, threads=1), ()))


def test_a_film_is_kept_for_the_next_render_once_no_result_holds_it():
    """The pool keeps a film's file for the next render of its size and passes: not while any view
    of the last result lives, and a film used again holds its fill values wherever no tile was traced."""
    camera, scene = demo_camera(96, 54), demo_scene()
    settings, outputs = Settings(threads=2, tile_size=4), ("distance",)
    here = traced(camera, scene, Settings(processes=False, threads=1), outputs)
    first = TileTracer(camera, scene, settings, outputs)
    kept = first.film_arena
    for _ in first.run():
        pass
    corner = first.result.rgba[:4, :4][::2]  # a view of a view keeps the film in use
    del first
    gc.collect()
    second = TileTracer(camera, scene, settings, outputs)
    assert second.film_arena is not kept
    for _ in second.run():
        pass
    same(second.result, here)
    del corner
    gc.collect()
    third = TileTracer(camera, scene, settings, outputs)  # second's result still held
    assert third.film_arena is kept
    collected = third.step(timeout=None)
    third.cancel()
    rgba, distance = third.result.rgba, third.result.distance
    touched = [t for t in third.tiles if (rgba[t.j0:t.j1, t.i0:t.i1, 3] == 1).all()]
    untouched = [t for t in third.tiles if (rgba[t.j0:t.j1, t.i0:t.i1] == 0).all()
                 and np.isposinf(distance[t.j0:t.j1, t.i0:t.i1]).all()]
    assert len(touched) + len(untouched) == len(third.tiles)
    assert all(t in touched for t in collected) and len(touched) <= len(collected) + 2 * pool.DEPTH
    del third, rgba, distance
    gc.collect()
    same(traced(camera, scene, settings, outputs), here)


def test_a_killed_worker_is_a_clear_error_and_the_next_render_starts_new_workers():
    camera, scene = demo_camera(96, 54), demo_scene()
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=4))
    tracer.step(timeout=None)
    victim = tracer._job.pool.children[0].process
    others = [child.process.pid for child in tracer._job.pool.children[1:]]
    os.kill(victim.pid, signal.SIGKILL)
    with pytest.raises(pool.WorkerDied) as died:
        while not tracer.finished:
            tracer.step(timeout=None)
    assert str(died.value) == ("a worker process ended during the render (killed by SIGKILL); the render stopped, "
                               "and the next render starts new workers")
    assert not wait_until_gone(others)
    assert victim.pid not in worker_pids()
    same(traced(camera, scene, Settings(threads=2, tile_size=4), ()),
         traced(camera, scene, Settings(processes=False, threads=1), ()))


PARENT = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {root!r})
    from raytrace_addon.core import Settings, TileTracer
    from raytrace_addon.core.demo import demo_camera, demo_scene
    from raytrace_addon.core.workers import pool
    tracer = TileTracer(demo_camera(320, 180), demo_scene(), Settings(threads=2, tile_size=8))
    film = tracer.film_arena.path
    tracer.step(timeout=None)
    print(" ".join(str(process.pid) for process in tracer._job.pool.processes), film, flush=True)
    {then}
""")


@pytest.mark.parametrize("then", ["time.sleep(600)", "[tracer.step(None) for _ in range(10**6)]"])
def test_no_worker_outlives_a_killed_parent(then):
    parent = subprocess.Popen([sys.executable, "-c", PARENT.format(root=ROOT, then=then)],
                              stdout=subprocess.PIPE, text=True)
    try:
        *pids, film = parent.stdout.readline().split()
        pids = [int(pid) for pid in pids]
        assert len(pids) == 2
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        assert not wait_until_gone(pids)
        assert not os.path.exists(film)
    finally:
        parent.kill()
        parent.wait()


def test_workers_leave_after_the_idle_time(monkeypatch):
    monkeypatch.setattr(pool, "enabled", True)
    pool.close_all()
    monkeypatch.setattr(pool, "WORKER_IDLE_SECONDS", 1.0)
    monkeypatch.setattr(pool, "IDLE_SECONDS", 0.5)
    camera, scene = demo_camera(40, 24), demo_scene()
    render(camera, scene, Settings(threads=2, tile_size=8))
    for started in pool._idle:
        started.admit(None)  # workers the render did not wait for (it was traced here) are told to run
    processes = [child.process for p in pool._every for child in p.children]
    deadline = time.monotonic() + 60
    while any(p.poll() is None for p in processes) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert [p.returncode for p in processes] == [0, 0]
    # The next render starts new workers.
    assert render(camera, scene, Settings(threads=2, tile_size=8)).complete
    assert not set(p.pid for p in processes) & set(worker_pids())


def test_without_a_passing_interpreter_the_render_is_made_here_and_says_so(monkeypatch):
    monkeypatch.setattr(pool, "enabled", True)
    pool.close_all()
    monkeypatch.setattr(interpreter, "candidate_interpreters", lambda: [])
    camera, scene = demo_camera(40, 24), demo_scene()
    try:
        for _ in range(2):
            result = render(camera, scene, Settings(threads=2, tile_size=8), outputs=("distance",))
            assert result.notes == ["traced in Blender's own process, not in worker processes: no Python "
                                    "interpreter runs Blender's own Python, numpy and core: no candidate found"]
            assert np.array_equal(result.rgba, render(camera, scene, Settings(processes=False)).rgba)
    finally:
        pool.close_all()


def test_exit_leaves_no_worker_and_no_file():
    script = PARENT.format(root=ROOT, then="[tracer.step(None) for _ in iter(lambda: tracer.finished, True)]")
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    *pids, film = run.stdout.split()
    assert not wait_until_gone([int(pid) for pid in pids]) and not os.path.exists(film)


def test_processes_is_a_flag():
    with pytest.raises(UserError, match="processes"):
        Settings(processes="yes")


def test_renders_of_1_and_2_workers_in_turn_start_no_process():
    """A pool never shrinks: a render of fewer workers uses the first ones (a worker started per
    render would cost seconds on a busy machine)."""
    pool.close_all()
    camera, scene = demo_camera(40, 24), demo_scene()
    first = render(camera, scene, Settings(threads=2, tile_size=8))
    pids = worker_pids()
    for threads in (1, 2, 1):
        result = render(camera, scene, Settings(threads=threads, tile_size=8))
        assert result.complete and not result.notes and np.array_equal(result.rgba, first.rgba)
    assert sorted(worker_pids()) == sorted(pids) and len(pids) == 2


def test_a_scene_replaced_before_a_worker_read_it_costs_nothing():
    """A 2-worker render of one tile ends before the second worker has read the scene's message;
    the next render's scene replaces that scene's file. The late worker skips the gone scene and
    takes the new one: every render here is the in-process one, none ends in WorkerDied."""
    camera = demo_camera(4, 3)
    scenes = [demo_scene(), dataclasses.replace(demo_scene(), ambient=np.full(3, 0.25))]
    for round_ in range(30):
        scene = scenes[round_ % 2]
        threads = 1 if round_ % 3 == 1 else 2
        image = render(camera, scene, Settings(threads=threads, tile_size=8)).rgba
        np.testing.assert_array_equal(image, render(camera, scene, Settings(processes=False, threads=1)).rgba)


class _Child:
    def __init__(self, name):
        self.name, self.in_hand = name, 0


class _Sent:
    """A stand-in for the pool's pipes: which tile went to which worker (no process needed)."""

    def __init__(self):
        self.to = []

    def send(self, child, frame):
        self.to.append((child.name, pool.TILE.unpack(frame)[2]))


def _job(tiles, workers):
    from collections import deque

    job = object.__new__(pool.PoolJob)
    job.tiles, job.queue, job.id = tiles, deque(range(len(tiles))), 1
    job.children, job.pool = [_Child(name) for name in range(workers)], _Sent()
    return job


def test_the_first_tiles_go_one_to_each_worker_and_none_waits_at_the_end(monkeypatch):
    """The costliest tiles come first: each worker gets one of them before any gets a second (with
    4 tiles and 2 workers handed out 2 a worker, one worker got both costly tiles: 1.02x); a
    worker holds only the tile it traces (DEPTH 1: the next goes to whoever finishes first); and
    with DEPTH 2, once fewer tiles are left than workers, a tile goes only to a worker with none."""
    from raytrace_addon.core.render import Tile

    assert pool.DEPTH == 1
    job = _job([Tile(k, k + 1, 0, 1) for k in range(3)], workers=2)
    job._hand_out()
    assert job.pool.to == [(0, 0), (1, 1)]
    job.children[1].in_hand -= 1
    job._hand_out()
    assert job.pool.to[-1] == (1, 2)
    monkeypatch.setattr(pool, "DEPTH", 2)
    job = _job([Tile(k, k + 1, 0, 1) for k in range(5)], workers=2)
    job._hand_out()
    assert job.pool.to == [(0, 0), (1, 1), (0, 2), (1, 3)]
    job.children[1].in_hand -= 1  # worker 1 finished a tile: one left, and both workers busy
    job._hand_out()
    assert len(job.pool.to) == 4 and list(job.queue) == [4]
    job.children[1].in_hand -= 1  # worker 1 has nothing: the last tile is its
    job._hand_out()
    assert job.pool.to[-1] == (1, 4) and not job.queue


def test_while_a_new_pool_starts_run_traces_the_cheapest_tiles_here():
    """The first render of a session need not wait for its workers to import numpy: run() traces the
    queue's last (cheapest) tiles in this process until the workers are up (a child reports no
    sooner than its interpreter has started, so the first tile is always the parent's); the image is
    the in-process one, and the workers then take the rest."""
    camera, scene = demo_camera(96, 54), demo_scene()
    pool.close_all()
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=8), OUTPUTS)
    here = []
    original = tracer.render_tile
    tracer.render_tile = lambda tile: (here.append(tile), original(tile))[1]
    for _ in tracer.run():
        pass
    assert tracer.result.complete and not tracer.result.notes
    assert here and here[0] == tracer.tiles[-1] and len(here) < len(tracer.tiles)
    same(tracer.result, traced(camera, scene, Settings(processes=False, threads=1, tile_size=8)))
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=8), OUTPUTS)  # the pool is warm now
    tracer.render_tile = lambda tile: pytest.fail("a warm pool's render traced a tile in the parent")
    for _ in tracer.run():
        pass


def test_steps_never_trace_in_the_parent_while_the_pool_starts():
    """A windowed caller's step() only hands out and collects: with a new pool it waits for the
    workers, tracing nothing on Blender's main thread."""
    camera, scene = demo_camera(48, 27), demo_scene()
    pool.close_all()
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=8))
    tracer.render_tile = lambda tile: pytest.fail("step() traced a tile in the parent")
    while not tracer.finished:
        tracer.step(timeout=0.01)
    assert tracer.result.complete


def test_prepare_starts_the_workers_without_waiting_and_the_render_uses_them(monkeypatch):
    """pool.prepare (called before a front end reads its scene) starts the workers and returns; the
    render after it starts none."""
    pool.close_all()
    started = []
    original = interpreter._launch
    monkeypatch.setattr(interpreter, "_launch", lambda executable: (started.append(executable), original(executable))[1])
    monkeypatch.setattr(pool, "enabled", True)
    pool.prepare(Settings(threads=2))
    assert len(started) == 2 and len(worker_pids()) == 2
    assert render(demo_camera(40, 24), demo_scene(), Settings(threads=2, tile_size=8)).complete
    assert len(started) == 2
    pool.prepare(Settings(threads=2, processes=False))
    assert len(started) == 2


def test_a_refused_first_candidate_is_made_up_by_the_next(monkeypatch, tmp_path):
    """The first candidate (sys.executable in Debian's Blender 3.4: a pyenv Python with its own numpy)
    is refused when its children report; the next candidate's workers render instead, the image
    the in-process one, with no note."""
    fake = tmp_path / "python3"
    fake.write_text("#!/bin/sh\nexit 3\n")
    fake.chmod(0o755)
    pool.close_all()
    monkeypatch.setattr(pool, "enabled", True)
    monkeypatch.setattr(interpreter, "_accepted", [])
    # Then the real candidates (in Debian's Blender 3.4 sys.executable is refused too, and the next passes).
    candidates = interpreter.candidate_interpreters()
    passing = next(path for path in candidates if interpreter.check_interpreter(path) is None)
    monkeypatch.setattr(interpreter, "candidate_interpreters", lambda: [str(fake), *candidates])
    camera, scene = demo_camera(40, 24), demo_scene()
    try:
        for _ in range(2):  # the first may be over (traced here) before the refusal is read
            result = render(camera, scene, Settings(threads=2, tile_size=8))
            assert result.complete and not result.notes
            assert np.array_equal(result.rgba, render(camera, scene, Settings(processes=False)).rgba)
        # The next candidates are launched without waiting (both renders may end before they
        # report, in Blender 3.4 two are refused in turn): wait here for every report.
        for idle in list(pool._idle):
            idle.admit(None)
        assert interpreter._accepted == [passing]
        assert {child.executable for p in pool._every for child in p.children} == {passing}
    finally:
        pool.close_all()


def test_a_worker_started_ahead_and_never_told_to_run_leaves_by_itself(monkeypatch):
    """A child that reported and was never admitted (its parent busy elsewhere) leaves after
    interpreter.GO_SECONDS; the pool then starts another for the next render."""
    assert interpreter.GO_SECONDS > pool.IDLE_SECONDS
    pool.close_all()
    monkeypatch.setattr(pool, "enabled", True)
    monkeypatch.setattr(interpreter, "GO_SECONDS", 0.5)
    pool.prepare(Settings(threads=1))
    processes = [process for p in pool._idle for process in p.processes]
    assert len(processes) == 1 and processes[0].wait(60) == 0
    camera, scene = demo_camera(40, 24), demo_scene()
    tracer = TileTracer(camera, scene, Settings(threads=1, tile_size=8))
    while not tracer.finished:
        tracer.step(None)  # no tile traced here: a new worker traces them
    assert tracer.result.complete and not tracer.result.notes
    assert worker_pids() and processes[0].pid not in worker_pids()
