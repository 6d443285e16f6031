"""The film keeps what it is asked for: an 8-bit film holds the bytes an 8-bit
file gets from the float image, and costs 4 bytes a pixel instead of 16."""

import tracemalloc

import numpy as np

from raytrace_addon.core import AUX_OUTPUTS, SRGB8, Camera, Settings, render
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.image import to_8bit
from test_tiling import BYTES_PER_RAY, FIXED_BYTES


def test_an_8bit_film_holds_the_bytes_of_the_float_image():
    scene, camera = demo_scene(), demo_camera(50, 31)
    for settings in (Settings(tile_size=16), Settings(samples=2, transparent=True, tile_size=7)):
        linear = render(camera, scene, settings)
        encoded = render(camera, scene, settings, encoding=SRGB8)
        assert encoded.rgba is None and encoded.complete
        np.testing.assert_array_equal(encoded.rgba8, to_8bit(linear.rgba)[::-1])


def test_an_8bit_film_costs_4_bytes_a_pixel():
    """1024 x 1024, outputs=(): the peak is the 4-byte film plus the tiles in flight."""
    n, tile, threads = 1024, 64, 2
    camera = Camera((0, 0, 10), (1, 0, 0), (0, 1, 0), (0, 0, 1), -2, 2, -2, 2, n, n, projection="ORTHOGRAPHIC")
    tracemalloc.start()
    try:
        result = render(camera, demo_scene(), Settings(tile_size=tile, threads=threads), encoding=SRGB8)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert result.rgba8.nbytes == 4 * n * n
    bound = 4 * n * n + threads * tile * tile * BYTES_PER_RAY + FIXED_BYTES
    assert peak <= bound, f"peak {peak / 2**20:.1f} MiB > bound {bound / 2**20:.1f} MiB"


def test_a_perspective_cameras_origin_pass_is_its_one_point():
    """Every perspective ray starts at e: the origin pass is e broadcast (no memory), read-only."""
    scene, camera = demo_scene(), demo_camera(20, 12)
    result = render(camera, scene, Settings(), outputs=AUX_OUTPUTS)
    assert result.origin.shape == (12, 20, 3) and not result.origin.flags.writeable
    np.testing.assert_array_equal(result.origin, np.broadcast_to(camera.e, (12, 20, 3)))
