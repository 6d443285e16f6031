import gc
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


@pytest.fixture
def monkeypatch(monkeypatch):
    """A test that patches the core's functions or constants traces its tiles in this process:
    no worker process would see the patch (a test of the pool turns the pool back on)."""
    from raytrace_addon.core.workers import pool

    monkeypatch.setattr(pool, "enabled", False)
    return monkeypatch


def _arena_files_of_this_process(arena):
    prefix = f"{arena.PREFIX}{os.getpid()}-"
    found = set()
    for directory in arena.directories():
        try:
            found.update(os.path.join(directory, n) for n in os.listdir(directory)
                         if n.startswith(prefix) and n.endswith(arena.SUFFIX))
        except OSError:
            pass
    return found


def _held_arena_files(pool):
    """The files this process's pools still hold by design: each pool's scene while it is warm, and
    the films kept for the next render of their size."""
    scenes = {p.scene_arena.path for p in pool._every if p.scene_arena is not None and p.scene_arena.path}
    return scenes | {film.path for film in pool._films if film.path}


@pytest.fixture(autouse=True)
def no_arena_file_left():
    """Every test leaves no shared-memory file of this process behind but what the pools keep:
    a render, finished, cancelled, failed or dropped unstarted, removes its film's file."""
    from raytrace_addon.core.workers import arena, pool

    before = _arena_files_of_this_process(arena)
    yield
    left = _arena_files_of_this_process(arena) - before - _held_arena_files(pool)
    if left:
        gc.collect()  # a dropped tracer in a reference cycle lets go of its film here
        left = _arena_files_of_this_process(arena) - before - _held_arena_files(pool)
    if left:
        pytest.fail(f"the test left {len(left)} shared-memory file(s): {sorted(left)}")
