"""The image files and limits of the core, without bpy: formats by name, a banded PNG writer, memory checks."""

import struct
import zlib

import numpy as np
import pytest

from raytrace_addon.core import Camera, Settings, TileTracer, render
from raytrace_addon.core.demo import demo_scene
from raytrace_addon.core.errors import SettingError
from raytrace_addon.core.image import BAND_ROWS, FILE_FORMATS, output_format, to_8bit, write_png
from raytrace_addon.core.demo import demo_camera
from raytrace_addon.core.film import (
    AUX_OUTPUTS, COLOUR_BYTES, LINEAR, SRGB8, Film, FramePasses, record_outputs,
)
from raytrace_addon.core.limits import PASS_BYTES, available_memory, check_memory, frame_bytes


def camera(nx, ny):
    return Camera(e=np.zeros(3), u=np.array([1.0, 0, 0]), v=np.array([0, 1.0, 0]), w=np.array([0, 0, 1.0]),
                  nx=nx, ny=ny, l=-1.0, r=1.0, b=-1.0, t=1.0, d=1.0)


def test_formats_by_extension():
    assert output_format("a/b.PNG") == "PNG" and output_format("x.jpeg") == "JPEG"
    assert output_format("x.exr") == "OPEN_EXR" and set(FILE_FORMATS.values()) >= {"TIFF", "OPEN_EXR", "JPEG"}
    with pytest.raises(SettingError, match="no extension"):
        output_format("picture")
    with pytest.raises(SettingError, match="cannot write .gif images"):
        output_format("picture.gif")


def test_png_in_bands_is_the_films_8_bit_image(tmp_path):
    rgba = np.random.default_rng(3).random((2 * BAND_ROWS + 5, 9, 4)).astype(np.float32) * 1.2
    top_first = to_8bit(rgba)
    path = tmp_path / "x.png"
    write_png(path, top_first[::-1])  # the film's SRGB8 image: row 0 at the bottom
    data = path.read_bytes()
    assert struct.unpack(">II", data[16:24]) == (9, 2 * BAND_ROWS + 5)
    chunks, position = [], 8
    while position < len(data):
        (length,) = struct.unpack(">I", data[position:position + 4])
        kind, body = data[position + 4:position + 8], data[position + 8:position + 8 + length]
        assert struct.unpack(">I", data[position + 8 + length:position + 12 + length])[0] == zlib.crc32(kind + body)
        chunks.append((kind, body))
        position += 12 + length
    raw = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
    rows = np.frombuffer(raw, dtype=np.uint8).reshape(2 * BAND_ROWS + 5, 1 + 9 * 4)
    np.testing.assert_array_equal(rows[:, 1:].reshape(-1, 9, 4), top_first)
    assert chunks[-1][0] == b"IEND"


def test_the_films_8_bit_image_is_the_float_image_encoded():
    linear = render(camera(37, 21), demo_scene(), Settings(samples=2, tile_size=8))
    encoded = render(camera(37, 21), demo_scene(), Settings(samples=2, tile_size=8), encoding=SRGB8)
    np.testing.assert_array_equal(encoded.rgba8, to_8bit(linear.rgba)[::-1])


def test_frame_bytes_are_what_the_film_allocates():
    orthographic = Camera(e=np.zeros(3), u=np.array([1.0, 0, 0]), v=np.array([0, 1.0, 0]), w=np.array([0, 0, 1.0]),
                          nx=5, ny=3, l=-1.0, r=1.0, b=-1.0, t=1.0, projection="ORTHOGRAPHIC")
    for encoding, colour in ((LINEAR, "rgba"), (SRGB8, "rgba8")):
        result = Film(orthographic, AUX_OUTPUTS, encoding).result
        allocated = sum(getattr(result, name).nbytes for name in (colour,) + AUX_OUTPUTS)
        assert frame_bytes(5, 3, AUX_OUTPUTS, COLOUR_BYTES[encoding]) == allocated
    assert set(PASS_BYTES) == set(AUX_OUTPUTS)


def test_the_memory_limit_variable(monkeypatch):
    monkeypatch.setenv("RAYTRACE_MEMORY_LIMIT", "1.5G")
    assert available_memory() == int(1.5 * 2**30)
    with pytest.raises(SettingError, match=r"a 9000 x 9000 render needs about 1.7 GiB of memory, and 1.5 GiB is available"):
        TileTracer(camera(9000, 9000), demo_scene(), Settings())
    monkeypatch.setenv("RAYTRACE_MEMORY_LIMIT", "lots")
    with pytest.raises(SettingError, match="RAYTRACE_MEMORY_LIMIT='lots' is not a positive number of bytes"):
        available_memory()


def test_a_frame_too_big_is_refused_before_allocating():
    with pytest.raises(SettingError, match=r"a 65536 x 65536 render needs about 6\d.\d GiB of memory"):
        TileTracer(camera(65536, 65536), demo_scene(), Settings())
    with pytest.raises(SettingError, match="needs about 2.0 GiB of memory, and 1.0 GiB is available"):
        check_memory(2 * 2**30, "this", available=2**30)
    assert render(camera(4, 4), demo_scene(), Settings()).rgba.shape == (4, 4, 4)


def orthographic_demo_camera(nx, ny):
    perspective = demo_camera(nx, ny)
    return Camera(e=perspective.e, u=perspective.u, v=perspective.v, w=perspective.w, nx=nx, ny=ny,
                  l=-4.0, r=4.0, b=-4.0 * ny / nx, t=4.0 * ny / nx, projection="ORTHOGRAPHIC")


@pytest.mark.parametrize("make_camera", (demo_camera, orthographic_demo_camera))
@pytest.mark.parametrize("samples, dtype, tile_size", ((1, "float64", None), (2, "float32", 8), (3, "float64", 13)))
def test_passes_made_from_the_hit_record_are_the_films_own(make_camera, samples, dtype, tile_size, monkeypatch):
    # Bit for bit, not within a tolerance: both are the same formulas on the same numbers. The demo has a
    # sphere, an ellipsoid (normals through M^-T M^-1), misses and a ground a ray meets far away; bands of
    # 3 rows (DERIVE_PIXELS) cut the raster unlike any tile.
    monkeypatch.setattr("raytrace_addon.core.film.DERIVE_PIXELS", 3 * 37)
    settings = Settings(samples=samples, dtype=dtype, tile_size=tile_size, reflection_depth=0)
    camera, scene = make_camera(37, 23), demo_scene()
    full = render(camera, scene, settings, outputs=AUX_OUTPUTS)
    recorded = render(camera, scene, settings, outputs=record_outputs(AUX_OUTPUTS))
    assert recorded.position is None and recorded.direction is None
    passes = FramePasses(camera, scene.shapes, AUX_OUTPUTS, recorded)
    for name in ("direction", "normal", "origin", "position", "object_index", "distance"):
        made = passes.get(name)
        np.testing.assert_array_equal(made, getattr(full, name), err_msg=name)
        assert made.dtype == getattr(full, name).dtype and made.shape == getattr(full, name).shape
    egg, index = scene.names.index("Egg"), passes.get("object_index")
    # (An orthographic view of the demo is all ground and spheres: no miss.)
    assert (index == egg).any() and ((index < 0).any() or not camera.is_perspective)


def test_frame_passes_are_each_made_once_and_the_callers_to_change():
    camera, scene = demo_camera(16, 9), demo_scene()
    recorded = render(camera, scene, Settings(reflection_depth=0), outputs=record_outputs(AUX_OUTPUTS))
    passes = FramePasses(camera, scene.shapes, AUX_OUTPUTS, recorded)
    distance = passes.get("distance")
    assert passes.get("distance") is distance
    expected = passes.get("position").copy()
    # position made: normal is still to come from the record, so distance was a copy of it.
    distance[:] = 0.0
    passes.get("object_index")[:] = -1
    normal = passes.get("normal")
    assert np.isfinite(normal).any() and passes.record is None  # nothing more to make from it
    np.testing.assert_array_equal(passes.get("position"), expected)
    assert not passes.get("origin").flags.writeable  # perspective: one point for every pixel, as the film keeps it
    only = FramePasses(camera, scene.shapes, ("distance",), recorded)
    assert only.get("distance") is recorded.distance and only.get("normal") is None  # nothing derived: no copy
    assert record_outputs(("direction", "origin")) == ()
    with pytest.raises(SettingError, match="unknown render output 'depth'"):
        record_outputs(("distance", "depth"))
