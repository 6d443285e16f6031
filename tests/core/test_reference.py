"""The renderer gives the reference renderer's image (core.reference: the
lecture's loop, every shape against every ray), pixel for pixel.

The renderer's paths (the camera grid, the lights' cells, packets for mirror
rays) only choose which pairs to test and decide each by the same arithmetic,
and the shading is the one integrator: nothing looser than equality is justified.
"""

from dataclasses import replace

import numpy as np
import pytest

from raytrace_addon.core import Camera, Lights, Materials, SceneData, Settings, Shapes, look_at, render
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.reference import reference_render


def weekend_scene(nx=48, ny=27):
    """A small One Weekend layout: small spheres, a third of them mirrors and some glass, on a
    ground of radius 1000, three big spheres (glass, diffuse, mirror); a sun and a point light;
    camera from (13, 2, 3), y up."""
    rng = np.random.default_rng(21)
    a, b = np.meshgrid(np.arange(-5, 5), np.arange(-5, 5))
    small = np.column_stack((a.ravel() + 0.9 * rng.random(a.size), np.full(a.size, 0.2), b.ravel() + 0.9 * rng.random(a.size)))
    centres = np.vstack(([0.0, -1000.0, 0.0], small, [(0, 1, 0), (-4, 1, 0), (4, 1, 0)]))
    n = len(centres)
    radii = np.r_[1000.0, np.full(len(small), 0.2), 1.0, 1.0, 1.0]
    mirror = rng.random(n) < 1 / 3
    mirror[-1], mirror[0] = True, False
    km = np.where(mirror[:, None], 0.8, 0.0) * np.ones(3)
    glass = np.zeros(n)
    glass[-3] = 1.0  # the middle big sphere is glass, as in the book
    glass[1:-3:7] = 1.0
    materials = Materials(kd=rng.random((n, 3)) * 0.8, ks=np.full((n, 3), 0.2), p=np.full(n, 40.0), km=km,
                          transmission=glass, ior=1.5)
    lights = Lights.from_list([{"kind": "SUN", "P": (2, 2, 2), "direction": (-0.3, -1.0, -0.4)},
                               {"kind": "POINT", "P": (30, 30, 30), "position": (3, 4, 2)}])
    scene = SceneData(Shapes.spheres(centres, radii), materials, lights, ambient=(0.2, 0.25, 0.3), background=(0.5, 0.7, 1))
    e = np.array([13.0, 2.0, 3.0])
    u, v, w = look_at(e, (0, 0, 0), up=(0, 1, 0))
    t = np.tan(np.radians(10))
    return Camera(e, u, v, w, -t * nx / ny, t * nx / ny, -t, t, nx, ny, d=1.0), scene


# Lights with an extent (soft shadows when k x k > 1): a rectangle, a disk, a sphere lamp, a spot
# with a radius and a sun with an angle.
SOFT_LIGHTS = Lights.from_list([
    {"kind": "AREA", "P": (20, 20, 20), "position": (2, 5, 3), "direction": (-0.3, -1, -0.2),
     "axis_u": (1.0, 0, 0), "axis_v": (0, 0, 0.6)},
    {"kind": "AREA", "P": (10, 10, 10), "position": (-3, 4, 2), "direction": (0.4, -1, 0),
     "axis_u": (0.5, 0.2, 0), "axis_v": (0, 0, 0.5), "ellipse": True},
    {"kind": "POINT", "P": (15, 15, 15), "position": (3, 4, 2), "radius": 0.7},
    {"kind": "SPOT", "P": (25, 25, 25), "position": (6, 5, 3), "direction": (-0.8, -0.6, -0.3),
     "spot_cos": 0.8, "spot_blend": 0.3, "radius": 0.4},
    {"kind": "SUN", "P": (1, 1, 1), "direction": (-0.3, -1.0, -0.4), "angle": 0.3},
])


@pytest.mark.parametrize("settings", [
    Settings(), Settings(dtype="float32"), Settings(method="textbook"), Settings(samples=2, reflection_depth=3),
], ids=["float64", "float32", "textbook", "2x2-depth3"])
@pytest.mark.parametrize("which", ["demo", "weekend", "weekend-orthographic", "weekend-soft-lights"])
def test_renderer_equals_the_reference(which, settings):
    if which == "demo":
        camera, scene = demo_camera(48, 27), demo_scene()
    else:
        camera, scene = weekend_scene()
        if which == "weekend-orthographic":
            camera = replace(camera, projection="ORTHOGRAPHIC", l=-6.0, r=6.0, b=-3.4, t=3.4)
        if which == "weekend-soft-lights":
            scene = replace(scene, lights=SOFT_LIGHTS)
    expected = reference_render(camera, scene, settings)
    result = render(camera, scene, replace(settings, tile_size=16))
    np.testing.assert_array_equal(result.rgba[..., :3], expected.astype(np.float32))
    assert len(np.unique(expected.reshape(-1, 3), axis=0)) > 100  # a real picture, not a flat colour
