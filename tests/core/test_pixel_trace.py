"""core.pixel_trace: the centre rays of chosen pixels, traced on their own, hold exactly what a
whole render's passes hold at those pixels (bit for bit: the same rays, the same arithmetic)."""

import dataclasses
import types

import numpy as np
import pytest

from raytrace_addon.core import Settings, render
from raytrace_addon.core.camera import ORTHOGRAPHIC
from raytrace_addon.core.demo import demo_camera, demo_scene, with_ground_plane
from raytrace_addon.core.film import AUX_OUTPUTS, FramePasses
from raytrace_addon.core.pixel_trace import PixelHits, trace_pixels

PASSES = ("origin", "direction", "distance", "object_index", "position", "normal")


def orthographic(camera):
    """The demo camera made orthographic, its window the perspective's at the scene's depth."""
    return dataclasses.replace(camera, projection=ORTHOGRAPHIC, l=5 * camera.l, r=5 * camera.r,
                               b=5 * camera.b, t=5 * camera.t)


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
@pytest.mark.parametrize("samples,dtype,method", [(2, "float64", "robust"), (3, "float32", "textbook")])
@pytest.mark.parametrize("ground", ["sphere", "plane"])
def test_sampled_pixels_hold_the_renders_passes(kind, samples, dtype, method, ground):
    camera = demo_camera(64, 36)
    if kind == "orthographic":
        camera = orthographic(camera)
    scene = demo_scene() if ground == "sphere" else with_ground_plane(demo_scene())
    settings = Settings(samples=samples, dtype=dtype, method=method)
    result = render(camera, scene, settings, outputs=("distance", "object_index"))
    frame = FramePasses(camera, scene.shapes, AUX_OUTPUTS, result, solids=scene.solids)
    passes = types.SimpleNamespace(**{name: frame.get(name) for name in PASSES})
    pixels = np.unique(np.random.default_rng(7).integers(0, camera.nx * camera.ny, 500))
    whole = PixelHits.of_passes(passes, pixels)
    alone = trace_pixels(camera, scene, settings, pixels)
    assert len(np.unique(alone.object_index)) >= 3  # several objects (and the sky, in perspective)
    for name in PASSES:
        np.testing.assert_array_equal(getattr(alone, name), getattr(whole, name), err_msg=name)
