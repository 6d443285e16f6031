"""Bad values of the memory limit and of tile_size (issue 21, cases 13 and 14), and the allowance for
the blocks in flight, derived from the block size instead of a fixed 512 MiB that refused small renders."""

import numpy as np
import pytest

from raytrace_addon.core import Settings, render
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.errors import SettingError
from raytrace_addon.core.explain import explain_pixel
from raytrace_addon.core.limits import BLOCK_SIDE, BYTES_PER_SAMPLE, memory_limit, working_bytes


@pytest.mark.parametrize("text", ["inf", "-inf", "nan", "-1G", "0", "1e400", "-5"])
def test_a_limit_that_is_no_size_is_refused(monkeypatch, text):
    monkeypatch.setenv("RAYTRACE_MEMORY_LIMIT", text)
    with pytest.raises(SettingError, match=r"RAYTRACE_MEMORY_LIMIT=.* is not a positive number of bytes"):
        memory_limit()


def test_a_small_render_and_one_pixel_fit_in_500m(monkeypatch):
    monkeypatch.setenv("RAYTRACE_MEMORY_LIMIT", "500M")
    assert render(demo_camera(160, 90), demo_scene(), Settings()).rgba.shape == (90, 160, 4)
    assert explain_pixel(demo_camera(160, 90), demo_scene(), 80, 45, Settings())["pixel_colour"] is not None


def test_the_allowance_is_the_blocks_in_flight():
    # One block a thread, BLOCK_SIDE // k pixels a side, no larger than the raster.
    assert working_bytes(160, 90) == 160 * 90 * BYTES_PER_SAMPLE
    assert working_bytes(4000, 3000, samples=1, threads=2) == 2 * BLOCK_SIDE ** 2 * BYTES_PER_SAMPLE
    assert working_bytes(4000, 3000, samples=4, threads=1) == (BLOCK_SIDE // 4 * 4) ** 2 * BYTES_PER_SAMPLE


@pytest.mark.parametrize("tile_size", [10**12, 65537, np.int64(2**40)])
def test_a_tile_larger_than_any_raster_is_a_value_error(tile_size):
    with pytest.raises(ValueError, match="tile_size must be at most 65536"):
        Settings(tile_size=tile_size)
