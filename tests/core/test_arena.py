"""The memory shared with the workers leaves nothing behind: a file's name lives only while a
worker may still map it, a killed owner's file is swept by the next process, and an arena on
disk never takes the disk's last free space. (tests/conftest.py checks after every test that
no file of this process is left but the warm pools' scenes.)"""

import gc
import os
import re
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from raytrace_addon.core import Settings, TileTracer
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.workers import arena, pool

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

OWNER = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {root!r})
    import numpy as np
    from raytrace_addon.core.workers import arena
    arena.SHARED_MEMORY_DIRECTORIES = [{directory!r}]
    owned = arena.Arena.create({{"x": ((16,), np.float32, "C")}})
    print(owned.path, flush=True)
    {then}
""")


def owner_process(directory, then="time.sleep(600)"):
    return subprocess.Popen([sys.executable, "-c", OWNER.format(root=ROOT, directory=str(directory), then=then)],
                            stdout=subprocess.PIPE, text=True)


def test_a_tracer_dropped_before_its_first_step_removes_its_film():
    tracer = TileTracer(demo_camera(40, 24), demo_scene(), Settings(threads=2, tile_size=8))
    path = tracer.film_arena.path
    assert os.path.exists(path) and os.path.basename(path).startswith(f"raytrace-{os.getpid()}-")
    del tracer
    gc.collect()
    assert not os.path.exists(path)


def test_an_owner_that_exits_removes_its_file(tmp_path):
    owner = owner_process(tmp_path, then="")
    path = owner.stdout.readline().strip()
    assert owner.wait(timeout=120) == 0
    assert path.startswith(str(tmp_path)) and not os.path.exists(path)


def test_a_killed_owner_s_file_is_swept_and_a_living_owner_s_is_not(tmp_path):
    owner = owner_process(tmp_path)
    try:
        path = owner.stdout.readline().strip()
        name = os.path.basename(path)
        assert name.startswith(f"raytrace-{owner.pid}-")
        late = time.time() + arena.SWEEP_AGE + 1
        assert arena.sweep(str(tmp_path), now=late) == [] and os.path.exists(path)  # locked: its owner lives
        owner.kill()
        owner.wait()
        # Too young: an unlocked file this new may be one whose owner has not locked it yet.
        assert arena.sweep(str(tmp_path)) == [] and os.path.exists(path)
        assert arena.sweep(str(tmp_path), now=late) == [name] and not os.path.exists(path)
    finally:
        owner.kill()
        owner.wait()


def test_the_sweep_leaves_files_it_did_not_name(tmp_path):
    old = time.time() - 10 * arena.SWEEP_AGE
    for name in ("raytrace-abc123.arena", "raytrace-12-x.arena.txt", "notes-12-x.arena"):
        (tmp_path / name).write_bytes(b"x")
        os.utime(tmp_path / name, (old, old))
    assert arena.sweep(str(tmp_path)) == []
    assert len(os.listdir(tmp_path)) == 3


def test_the_first_arena_of_a_process_sweeps_its_directories(tmp_path):
    killed = owner_process(tmp_path)
    stale = killed.stdout.readline().strip()
    killed.kill()
    killed.wait()
    old = time.time() - 2 * arena.SWEEP_AGE
    os.utime(stale, (old, old))
    fresh = owner_process(tmp_path, then="")
    path = fresh.stdout.readline().strip()
    assert fresh.wait(timeout=120) == 0
    assert not os.path.exists(stale) and not os.path.exists(path)


def test_an_arena_on_disk_leaves_half_the_free_space_and_a_reserve(tmp_path):
    stat = os.statvfs(tmp_path)
    free = stat.f_bavail * stat.f_frsize
    if free < 4 * arena.DISK_RESERVE:
        pytest.skip("the disk has less than 4 GiB free")
    directory = str(tmp_path)
    # Sizes a few MiB either side of half the free space: other processes change it meanwhile.
    assert arena._room(directory, free // 2 - (64 << 20))
    assert not arena._room(directory, free // 2 + (64 << 20))
    assert not arena._room(directory, free)


def test_no_room_for_the_film_traces_in_this_process_and_says_why(monkeypatch, tmp_path):
    monkeypatch.setattr(pool, "enabled", True)
    monkeypatch.setattr(arena, "SHARED_MEMORY_DIRECTORIES", [])
    monkeypatch.setattr(arena, "_room", lambda directory, size: False)
    camera, scene = demo_camera(40, 24), demo_scene()
    tracer = TileTracer(camera, scene, Settings(threads=2, tile_size=8))
    for _ in tracer.run():
        pass
    expected = TileTracer(camera, scene, Settings(processes=False, threads=1))
    for _ in expected.run():
        pass
    assert tracer.film_arena is None and tracer.result.complete and len(tracer.result.notes) == 1
    assert re.fullmatch("traced in Blender's own process, not in worker processes: "
                        "no room for [0-9,]+ bytes of memory shared with the workers", tracer.result.notes[0])
    np.testing.assert_array_equal(tracer.result.rgba, expected.result.rgba)
