"""Spheres of a few pixels, tested all at once as (sample, sphere) pairs, give what the grid loop gives.

camera_grid.small_sphere_hits evaluates the grid kernels' arithmetic pair by
pair: each pair's tau must be the loop's, bit for bit, and the choice per
sample the same (least tau, lowest index on a tie), so the render is
identical whether a sphere goes through the pairs or the loop (SMALL_RECTANGLE
= 0), in every float type and root method, and equal to the per-ray
definitions (viewing rays + nearest_hit + shade) where test_fast_paths holds
the grid to them. Nothing looser than equality is justified.
"""

import numpy as np
import pytest

from raytrace_addon.bench import sweep
from raytrace_addon.core import MISS, Camera, Lights, Materials, SceneData, Settings, Shapes, look_at, render
from raytrace_addon.core.accel import camera_grid
from raytrace_addon.core.camera import pixel_rays
from raytrace_addon.core.integrator import shade
from raytrace_addon.core.spheres import nearest_hit

OUTPUTS = ("distance", "object_index")


def small_spheres_scene(nx=64, ny=36):
    """1500 spheres of radius 0.01 .. 0.08 in front of the camera, some overlapping, the 40 nearest
    repeated at a higher index (exact ties, which the lower index wins), 20 straddling the near
    clipping plane (not clear: their far root counts), two big spheres behind; a sun and a lamp.
    Returns the camera, the scene and the indices of the repeated spheres' first copies."""
    rng = np.random.default_rng(31)
    e = np.array([0.0, -6.0, 1.0])
    u, v, w = look_at(e, (0.0, 0.0, 0.5))
    camera = Camera(e, u, v, w, -0.5, 0.5, -0.5 * ny / nx, 0.5 * ny / nx, nx, ny, d=1.2, clip_start=0.5,
                    clip_end=100.0)
    n = 1500
    depth = rng.uniform(1.0, 12.0, n)
    across = rng.uniform(-0.45, 0.45, (n, 2)) * depth[:, None] * np.array([1.0, ny / nx]) / 1.2
    centres = e - depth[:, None] * w + across[:, :1] * u + across[:, 1:] * v
    radii = rng.uniform(0.01, 0.08, n)
    straddling = e - 0.5 * w + rng.uniform(-0.15, 0.15, (20, 1)) * u + rng.uniform(-0.08, 0.08, (20, 1)) * v
    repeated = np.argsort(depth)[:40]
    centres = np.vstack((centres, centres[repeated], straddling, [(0.0, 4.0, 0.5), (1.5, 6.0, 1.0)]))
    radii = np.r_[radii, radii[repeated], np.full(20, 0.03), 1.5, 2.0]
    m = len(radii)
    materials = Materials(rng.uniform(0.1, 0.9, (m, 3)), ks=np.full((m, 3), 0.3), p=np.full(m, 30.0))
    lights = Lights.from_list([{"kind": "SUN", "P": (1.0, 1.0, 1.0), "direction": (0.3, 0.5, -0.8)},
                               {"kind": "POINT", "P": (20.0,) * 3, "position": (2.0, -4.0, 4.0)}])
    scene = SceneData(Shapes.spheres(centres, radii), materials, lights, ambient=(0.1, 0.1, 0.1),
                      background=(0.2, 0.3, 0.4))
    return camera, scene, repeated


@pytest.mark.parametrize("samples", [1, 3])
@pytest.mark.parametrize("method", ["robust", "textbook"])
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_small_spheres_render_as_the_grid_loop_renders_them(dtype, method, samples, monkeypatch):
    camera, scene, repeated = small_spheres_scene()
    settings = Settings(samples=samples, dtype=dtype, method=method)
    pairs = []
    paired = camera_grid.small_sphere_hits

    def counted(frames, kernel, U, V, small, best, index):
        pairs.append(len(small))
        return paired(frames, kernel, U, V, small, best, index)

    monkeypatch.setattr(camera_grid, "small_sphere_hits", counted)
    result = render(camera, scene, settings, outputs=OUTPUTS)
    assert sum(pairs) > 1000  # most spheres went through the pairs
    monkeypatch.setattr(camera_grid, "SMALL_RECTANGLE", 0)
    looped = render(camera, scene, settings, outputs=OUTPUTS)
    np.testing.assert_array_equal(result.rgba, looped.rgba)
    np.testing.assert_array_equal(result.distance, looped.distance)
    np.testing.assert_array_equal(result.object_index, looped.object_index)
    seen = np.unique(result.object_index)
    assert np.isin(repeated, seen).sum() > 10 and not np.isin(np.arange(1500, 1540), seen).any()
    assert np.isin(np.arange(1540, 1560), seen).any()  # some straddling spheres are seen


@pytest.mark.parametrize("settings", [Settings(), Settings(dtype="float32"), Settings(method="textbook")],
                         ids=["float64", "float32", "textbook"])
def test_small_spheres_render_as_the_per_ray_definitions(settings):
    """As test_fast_paths holds the grid to them (float32 textbook left out there: its silhouettes
    are a coin flip between the two evaluations of its cancelling discriminant)."""
    camera, scene, _ = small_spheres_scene()
    result = render(camera, scene, settings, outputs=OUTPUTS)
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, 1)
    hit = nearest_hit(scene.shapes, rays, settings.root_method, settings.dtype)
    colour = shade(scene, settings, rays, hit).reshape(camera.ny, camera.nx, 3)
    np.testing.assert_array_equal(result.rgba[..., :3], colour.astype(np.float32))
    np.testing.assert_array_equal(result.object_index, hit.object_index.reshape(camera.ny, camera.nx))
    np.testing.assert_array_equal(result.distance, hit.distance.reshape(camera.ny, camera.nx))


def test_spheres_smaller_than_a_sample_spacing_can_all_be_missed():
    """Sub-pixel spheres whose rectangles (a pixel wider each way) no sample centre meets: a pass
    of pairs with no hit at all leaves the grid as it was."""
    camera, scene, _ = small_spheres_scene()
    tiny = Shapes.spheres(scene.shapes.centre[:1500], np.full(1500, 1e-4))
    materials = Materials(scene.materials.kd[:1500])
    result = render(camera, SceneData(tiny, materials, scene.lights), Settings(), outputs=OUTPUTS)
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, 1)
    expected = nearest_hit(tiny, rays).object_index.reshape(camera.ny, camera.nx)
    np.testing.assert_array_equal(result.object_index, expected)
    assert (expected >= 0).sum() < 20  # next to no sample meets them


def test_a_silhouette_ray_the_grid_alone_counts_as_a_hit_sees_what_is_behind(monkeypatch):
    """10,000 sub-pixel spheres over a ground, float32 textbook roots: the grid's rearranged
    discriminant and the per-ray one disagree at many silhouettes. Where the grid picks a sphere the
    per-ray formula misses, the ray is traced again by the general path and meets the ground behind
    (it became a miss, the background, before), so no pixel the definitions see something on is
    empty. (The grid picking one of two spheres the definitions order the other way is the coin
    flip test_fast_paths leaves out.)"""
    camera, scene = sweep.thin_sheet(40, 24)
    settings = Settings(dtype="float32", method="textbook")
    lost = []
    per_ray = camera_grid.hit_distances

    def counted(frames, shapes, k, rays):
        t = per_ray(frames, shapes, k, rays)
        lost.append(int((~np.isfinite(t)).sum()))
        return t

    monkeypatch.setattr(camera_grid, "hit_distances", counted)
    result = render(camera, scene, settings, outputs=OUTPUTS)
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, 1)
    expected = nearest_hit(scene.shapes, rays, settings.root_method, settings.dtype)
    seen = expected.object_index.reshape(camera.ny, camera.nx)
    assert sum(lost) >= 5  # the grid chose spheres the per-ray formula misses
    assert not ((result.object_index == MISS) & (seen != MISS)).any()
    agree = result.object_index == seen
    assert agree.mean() > 0.99
    np.testing.assert_array_equal(result.distance[agree], expected.distance.reshape(camera.ny, camera.nx)[agree])
