"""Tiles: the image does not depend on how the raster is cut or how many
threads render it, and memory stays bounded by the tile, not the raster."""

import sys
import tracemalloc
from dataclasses import replace

import numpy as np
import pytest

from raytrace_addon.core import AUX_OUTPUTS, Settings, render
from raytrace_addon.core.camera import ORTHOGRAPHIC, Camera
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.render import TileTracer

render_module = sys.modules["raytrace_addon.core.render"]  # the package exports a function of the same name
from raytrace_addon.core.scene import SceneData
from raytrace_addon.core.shading import Lights, Materials
from raytrace_addon.core.spheres import Shapes


def test_tile_size_and_threads_do_not_change_the_image():
    """The demo scene (spheres, an ellipsoid, a mirror, highlights, shadows from
    a sun and a point light) at 37 x 23 (not a multiple of any tile), 2 x 2
    samples, every aux output: bit-identical for tile sizes 1, 7, 64 and 1 or 2
    threads. Each ray's arithmetic is independent of its neighbours, so nothing
    looser than equality is justified."""
    scene, camera = demo_scene(), demo_camera(37, 23)
    reference = render(camera, scene, Settings(samples=2, tile_size=64, threads=1), outputs=AUX_OUTPUTS)
    assert reference.complete
    for tile_size, threads in ((1, 1), (7, 1), (7, 2), (64, 2)):
        result = render(camera, scene, Settings(samples=2, tile_size=tile_size, threads=threads), outputs=AUX_OUTPUTS)
        assert result.complete and result.tiles_total == len(TileTracer(camera, scene, Settings(tile_size=tile_size)).tiles)
        np.testing.assert_array_equal(result.rgba, reference.rgba)
        for name in AUX_OUTPUTS:
            np.testing.assert_array_equal(getattr(result, name), getattr(reference, name))


@pytest.mark.parametrize("camera", [demo_camera(37, 23), replace(demo_camera(37, 23), projection=ORTHOGRAPHIC)],
                         ids=["perspective", "orthographic"])
def test_blocks_inside_a_tile_do_not_change_the_image(monkeypatch, camera):
    """A tile is rendered in blocks of about BLOCK_SIDE x BLOCK_SIDE samples:
    with BLOCK_SIDE = 6 and 2 x 2 samples, 3 x 3-pixel blocks (and ragged
    ones at the tile's edges) give the image of one block per tile, exactly."""
    scene = demo_scene()
    settings = Settings(samples=2, tile_size=64, threads=1)
    reference = render(camera, scene, settings, outputs=AUX_OUTPUTS)
    monkeypatch.setattr(render_module, "BLOCK_SIDE", 6)
    result = render(camera, scene, settings, outputs=AUX_OUTPUTS)
    np.testing.assert_array_equal(result.rgba, reference.rgba)
    for name in AUX_OUTPUTS:
        np.testing.assert_array_equal(getattr(result, name), getattr(reference, name))


@pytest.mark.parametrize("samples, side", [(1, 512), (2, 256), (4, 128), (5, 102)])
def test_default_tiles_hold_about_the_same_number_of_samples(samples, side):
    """tile_size None: BLOCK_SIDE // k pixels a side, so a tile's work (and the
    wait for progress or Esc) does not grow with the samples per pixel."""
    camera = demo_camera(1920, 1080)
    tiles = TileTracer(camera, demo_scene(), Settings(samples=samples, threads=1)).tiles
    assert (tiles[0].i1 - tiles[0].i0, tiles[0].j1 - tiles[0].j0) == (side, side) == (render_module.BLOCK_SIDE // samples,) * 2
    assert len(tiles) == -(-1920 // side) * -(-1080 // side)
    shared = TileTracer(camera, demo_scene(), Settings(samples=samples, threads=2)).tiles
    assert max(max(t.i1 - t.i0, t.j1 - t.j0) for t in shared) == side  # shared: no tile larger


def covers_once(tiles, nx, ny):
    count = np.zeros((ny, nx), dtype=int)
    for t in tiles:
        count[t.j0:t.j1, t.i0:t.i1] += 1
    return (count == 1).all()


@pytest.mark.parametrize("nx, ny, workers", [(1920, 1080, 2), (960, 540, 2), (1200, 675, 3), (1920, 1080, 16), (33, 7, 2)])
def test_tiles_shared_by_workers_are_many_enough_and_finer_at_the_end(nx, ny, workers):
    """Default tiles of a render shared by several workers (render.balanced_tiles): the raster
    covered once; at least TILES_PER_WORKER a worker unless the tiles are down to MIN_TILE_SIDE;
    the largest tiles a halving of the default side, the smallest halved TAIL_SPLITS times or more
    (the cheapest tiles quartered); the estimated costs never rising along the schedule."""
    camera, scene = demo_camera(nx, ny), demo_scene()
    tiles = TileTracer(camera, scene, Settings(threads=workers, processes=False)).tiles
    assert covers_once(tiles, nx, ny)
    sides = [max(t.i1 - t.i0, t.j1 - t.j0) for t in tiles]
    side, smallest = max(sides), min(sides)
    assert side in (render_module.BLOCK_SIDE >> halved for halved in range(10))
    assert len(tiles) >= render_module.TILES_PER_WORKER * workers or side <= render_module.MIN_TILE_SIDE
    finer = side >> render_module.TAIL_SPLITS
    if finer >= render_module.MIN_TILE_SIDE:
        assert smallest <= finer and sides[0] > smallest
    costs = render_module.tile_costs(camera, scene, tiles)
    assert (np.diff(costs) <= 0).all()


def test_shared_tiles_do_not_change_the_image():
    """The demo scene at 2 x 2 samples, every aux output, traced in the balanced tiles of 2 and 3
    threads: the image of one thread's square tiles, bit for bit."""
    scene, camera = demo_scene(), demo_camera(300, 170)
    reference = render(camera, scene, Settings(samples=2, threads=1, processes=False), outputs=AUX_OUTPUTS)
    for threads in (2, 3):
        tracer = TileTracer(camera, scene, Settings(samples=2, threads=threads, processes=False), outputs=AUX_OUTPUTS)
        assert len({max(t.i1 - t.i0, t.j1 - t.j0) for t in tracer.tiles}) >= 2
        for _ in tracer.run():
            pass
        np.testing.assert_array_equal(tracer.result.rgba, reference.rgba)
        for name in AUX_OUTPUTS:
            np.testing.assert_array_equal(getattr(tracer.result, name), getattr(reference, name))


@pytest.mark.parametrize("threads", [1, 2])
def test_stopping_early_counts_and_bounds_the_rendered_tiles(threads):
    """Tiles come back one by one, each already counted in tiles_done; stopping
    after two leaves tiles_done = 2 and at most the tiles in flight (2 per
    thread) rendered besides; the rest of the image untouched (zero)."""
    scene, camera = demo_scene(), demo_camera(32, 16)
    tracer = TileTracer(camera, scene, Settings(tile_size=8, threads=threads))
    run = tracer.run()
    done = [next(run)]
    assert tracer.result.tiles_done == 1
    done.append(next(run))
    run.close()
    rgba = tracer.result.rgba
    touched = [t for t in tracer.tiles if (rgba[t.j0:t.j1, t.i0:t.i1, 3] == 1).all()]
    untouched = [t for t in tracer.tiles if (rgba[t.j0:t.j1, t.i0:t.i1] == 0).all()]
    assert len(touched) + len(untouched) == len(tracer.tiles)
    assert all(t in touched for t in done)
    assert len(touched) <= len(done) + 2 * threads
    assert tracer.result.tiles_done == 2 and not tracer.result.complete


# Bytes a ray in flight needs while its tile renders, counted from the core's
# arrays: the ray (origin, direction, t_min, t_max: 64), its hit record (60)
# and nearest-hit grid (12), shading rows (p, d, n, n_out, kd, L, l, colour:
# 8 x 24 = 192), a shadow ray and its skip/distance (80), and the distance
# temporaries (f, f_perp and six scalars: 96): about 500 bytes. numpy
# temporaries can double that, so 1 KiB per ray.
BYTES_PER_RAY = 1024
RGBA_BYTES_PER_PIXEL = 16  # float32 rgba, the only raster-sized buffer without outputs
FIXED_BYTES = 1 << 20  # bounds, tile list, thread pool: independent of the raster


def test_memory_is_bounded_by_the_tile_not_the_raster():
    """1024 x 1024 with outputs=(): tracemalloc's peak (numpy reports its array
    memory to it) stays within 16 bytes/pixel for the rgba buffer plus
    BYTES_PER_RAY for each ray of the tiles in flight (one per thread) plus a
    fixed 1 MiB: 16 + 8 + 1 = 25 MiB here. A whole-raster pass would need
    ~500 bytes for each of 1M rays: ~500 MiB."""
    n, tile, threads = 1024, 64, 2
    camera = Camera((0, 0, 10), (1, 0, 0), (0, 1, 0), (0, 0, 1), -2, 2, -2, 2, n, n, projection=ORTHOGRAPHIC)
    scene = SceneData(
        Shapes.spheres([(0.5, 0.3, 0.0), (0.0, 0.0, -100.0)], [1.2, 99.0]), Materials.uniform(2),
        Lights.from_list([{"kind": "SUN", "P": (1, 1, 1), "direction": (0.3, 0.2, -1.0)}]), ambient=(0.1, 0.1, 0.1),
    )
    tracemalloc.start()
    try:
        result = render(camera, scene, Settings(tile_size=tile, threads=threads), outputs=())
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert result.complete and result.rgba.nbytes == RGBA_BYTES_PER_PIXEL * n * n
    bound = RGBA_BYTES_PER_PIXEL * n * n + threads * tile * tile * BYTES_PER_RAY + FIXED_BYTES
    assert peak <= bound, f"peak {peak / 2**20:.1f} MiB > bound {bound / 2**20:.1f} MiB"
    # The scene was really shaded: the sphere, its shadow on the ground, the lit ground.
    values = np.unique(np.round(result.rgba[..., 0], 3))
    assert len(values) > 100


@pytest.mark.parametrize("tile_size", [0, -1])
def test_tile_size_must_be_positive(tile_size):
    with pytest.raises(ValueError):
        Settings(tile_size=tile_size)


def rounding_decides(scene, k, o, d, t_min, t_max, eps):
    """Whether rounding may decide if the ray o + t d meets shape k in [t_min, t_max]:
    in the unit sphere's space it passes within 16 eps (|f| + 1) of the
    silhouette, or a root lies within 16 eps (|f| + 1)(1 + b/h) / |d| of a
    range end (the bound of test_hard_cases)."""
    f = scene.shapes.inverse[k] @ (o - scene.shapes.centre[k])
    du = scene.shapes.inverse[k] @ d
    a = du @ du
    b = np.linalg.norm(f - (f @ du) / a * du)
    slack = 16 * eps * (np.linalg.norm(f) + 1)
    if abs(b - 1) <= slack:
        return True
    if b > 1:
        return False
    h = np.sqrt(1 - b * b)
    roots = (-(f @ du) + np.array([-h, h]) * np.sqrt(a)) / a
    t_slack = slack * (1 + b / h) / np.sqrt(a)
    return any(abs(t - end) <= t_slack for t in roots for end in (t_min, t_max) if np.isfinite(end))


def brute_force_mismatches(camera, scene, settings):
    """Pixel-centre rays whose rendered hit (shape, distance) differs from
    nearest_hit over all shapes (no raster bounds, no grid), and how many of
    them rounding cannot explain (rounding_decides for neither shape, and not a
    tie within the bound)."""
    from raytrace_addon.core.camera import pixel_rays
    from raytrace_addon.core.spheres import nearest_hit

    result = render(camera, scene, settings, outputs=("distance", "object_index"))
    dtype = settings.dtype
    eps = np.finfo(dtype).eps
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny)
    hit = nearest_hit(scene.shapes, rays, settings.root_method, dtype)
    got_k, got_t = result.object_index.ravel(), result.distance.ravel()
    differ = np.flatnonzero((got_k != hit.object_index) | (got_t != hit.distance))
    unexplained = 0
    for i in differ:
        o, d = rays.origin[i], rays.direction[i]
        shapes = {int(got_k[i]), int(hit.object_index[i])} - {-1}
        # Two shapes at the same distance to within the hit bound (|o - c| <= |o| + |c|).
        reach = max(np.linalg.norm(o) + np.linalg.norm(scene.shapes.centre[k]) + scene.shapes.radius[k] for k in shapes)
        tie = len(shapes) == 2 and abs(got_t[i] - hit.distance[i]) <= 16 * eps * reach
        if not (tie or any(rounding_decides(scene, k, o, d, rays.t_min[i], rays.t_max[i], eps) for k in shapes)):
            unexplained += 1
    return unexplained, len(differ)


@pytest.mark.parametrize("dtype", ["float64", "float32"])
@pytest.mark.parametrize("method", ["robust", "textbook"])
def test_rendered_primary_hits_equal_brute_force(dtype, method):
    """The renderer's raster bounds and tile paths only skip work: for every
    pixel-centre ray, the shape it reports and the distance are those of
    nearest_hit over all shapes, exactly (the renderer refines distances with
    the same per-ray formula), except where rounding may decide (see
    brute_force_mismatches). Demo scene (perspective, with an
    ellipsoid) and random spheres around orthographic and perspective cameras
    with clipping planes cutting through some."""
    settings = Settings(dtype=dtype, method=method, samples=2, tile_size=16)
    scenes = [(demo_camera(80, 45), demo_scene())]
    rng = np.random.default_rng(40)
    for projection in ("PERSPECTIVE", "ORTHOGRAPHIC"):
        e = np.array([0.0, -10.0, 1.0])
        camera = Camera(e, (1, 0, 0), (0, 0, 1), (0, -1, 0), -0.6, 0.8, -0.5, 0.4, 48, 36,
                        projection=projection, d=1.1, clip_start=2.0, clip_end=16.0)
        if projection == "ORTHOGRAPHIC":
            camera = Camera(e, (1, 0, 0), (0, 0, 1), (0, -1, 0), -6, 8, -5, 4, 48, 36,
                            projection=projection, clip_start=2.0, clip_end=16.0)
        centres = rng.uniform([-6, -9, -5], [6, 8, 5], size=(30, 3))
        radii = rng.uniform(0.2, 1.8, size=30)
        scenes.append((camera, SceneData(Shapes.spheres(centres, radii), Materials.uniform(30),
                                         ambient=(0.2, 0.2, 0.2))))
    for camera, scene in scenes:
        unexplained, differ = brute_force_mismatches(camera, scene, settings)
        # Measured: no pixel differs at all in these scenes.
        assert unexplained == 0, f"{unexplained} of {differ} differing pixels are not rounding cases"


def test_with_threads_the_costliest_tiles_go_first():
    """With more tiles than threads, a tile covered by a mirror goes first (a
    costly tile left for last keeps one thread busy while the others idle); the
    tiles still cover the raster once each, and the image is the one thread's."""
    camera = Camera((0, 0, 10), (1, 0, 0), (0, 1, 0), (0, 0, 1), -2, 2, -2, 2, 64, 64, projection=ORTHOGRAPHIC)
    materials = Materials(np.full((3, 3), 0.8), km=[(0, 0, 0), (0, 0, 0), (0.8, 0.8, 0.8)])  # the third: a mirror
    scene = SceneData(
        # The mirror in the top-right quarter of the raster, a diffuse ball in each bottom quarter.
        Shapes.spheres([(-1.0, -1.0, 0.0), (1.0, -1.0, 0.0), (1.0, 1.0, 0.0)], [0.9, 0.9, 0.9]), materials,
        Lights.from_list([{"kind": "SUN", "P": (1, 1, 1), "direction": (0.3, 0.2, -1.0)}]),
    )
    one = TileTracer(camera, scene, Settings(tile_size=32, threads=1))
    two = TileTracer(camera, scene, Settings(tile_size=32, threads=2))
    assert [(t.i0, t.j0) for t in one.tiles] == [(0, 0), (32, 0), (0, 32), (32, 32)]  # bottom row first
    assert (two.tiles[0].i0, two.tiles[0].j0) == (32, 32)
    assert sorted(two.tiles, key=lambda t: (t.j0, t.i0)) == one.tiles
    for tracer in (one, two):
        for _ in tracer.run():
            pass
    np.testing.assert_array_equal(two.result.rgba, one.result.rgba)
