"""Lights with an extent: area lights, a sun's angle, a lamp's radius; shadow switches.

The sampled irradiance is held to closed forms (a coaxial disk's view factor, the
cosine law a sun's or a sphere light's cone keeps); the sampling pattern to its
definition (each of a pixel's k x k samples takes one stratum of the light).
"""

import math

import numpy as np
import pytest

from raytrace_addon.core.aggregate import Aggregate
from raytrace_addon.core.camera import Camera, pixel_rays
from raytrace_addon.core.integrator import shade
from raytrace_addon.core.render import render
from raytrace_addon.core.scene import SceneData, Settings
from raytrace_addon.core.shading import AREA, Lights, Materials, light_strata, sample_light
from raytrace_addon.core.spheres import Shapes, nearest_hit
from raytrace_addon.core.vectors import dot

EPS32 = float(np.finfo(np.float32).eps)


@pytest.mark.parametrize("k", [2, 3, 5])
def test_a_pixels_samples_take_each_stratum_of_the_light_once(k):
    i, j = np.meshgrid(np.arange(40), np.arange(30))
    i, j = np.repeat(i.ravel(), k * k), np.repeat(j.ravel(), k * k)
    s = np.tile(np.arange(k * k), 40 * 30)
    uv = light_strata(i, j, s, k)
    assert ((uv >= 0) & (uv < 1)).all()
    stratum = (np.floor(uv[:, 1] * k) * k + np.floor(uv[:, 0] * k)).astype(int).reshape(-1, k * k)
    np.testing.assert_array_equal(np.sort(stratum, axis=1), np.tile(np.arange(k * k), (40 * 30, 1)))
    # Neighbouring pixels do not repeat one pattern, and the same pixel always gets the same points.
    per_pixel = uv.reshape(-1, k * k, 2)
    assert not np.allclose(per_pixel[0], per_pixel[1])
    np.testing.assert_array_equal(light_strata(i, j, s, k), uv)


def uniform_grid(m):
    c = (np.arange(m) + 0.5) / m
    u, v = np.meshgrid(c, c)
    return np.column_stack((u.ravel(), v.ravel()))


# A stratified (midpoint) mean over m x m cells is off by at most the largest
# oscillation of the integrand within a cell. The integrand varies by at most its
# range across the light, and the square -> light maps here (affine; concentric
# disk then the cone's equal-area map) stretch a cell's side 1/m at most pi/2 x
# (the disk map's largest stretch) times sqrt 2 (the diagonal): so the error is
# below range * pi / sqrt(2) / m.
def quadrature_bound(values, m):
    return (values.max() - values.min()) * math.pi / math.sqrt(2) / m


def mean_irradiance(lights, point, normal, m=512):
    uv = uniform_grid(m)
    points = np.broadcast_to(point, (len(uv), 3))
    l, _, P = sample_light(lights, 0, points, uv)
    values = P[:, 0] * np.maximum(0.0, dot(l, normal))
    return values.mean(), quadrature_bound(values, m)


@pytest.mark.parametrize("radius, height", [(0.5, 2.0), (1.0, 1.0), (2.0, 0.5)])
def test_disk_light_irradiance_is_its_view_factor(radius, height):
    """A disk of radius r, power W, facing a point at height h on its axis: E = pi Le r^2 / (r^2 + h^2),
    Le = W / (pi A); in the core's units (L = kd P n.l, P0 = W / pi^2) the mean of P n.l is P0 / (r^2 + h^2)."""
    P0 = 3.0
    lights = Lights(kind=[AREA], position=[(0, 0, height)], direction=[(0, 0, -1)], P=[(P0,) * 3],
                    axis_u=[(radius, 0, 0)], axis_v=[(0, radius, 0)], ellipse=[True])
    got, bound = mean_irradiance(lights, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    area = math.pi * radius ** 2
    expected = P0 * math.pi * radius ** 2 / (area * (radius ** 2 + height ** 2))
    assert abs(got - expected) <= bound
    assert bound < 0.1 * expected  # the check has teeth


def test_rectangle_light_irradiance_is_its_view_factor():
    """A rectangle 2a x 2b at height c, centred above the point: four corner rectangles of the
    classic view factor F = (1/2pi)(A/sqrt(1+A^2) atan(B/sqrt(1+A^2)) + B/sqrt(1+B^2) atan(A/sqrt(1+B^2)))."""
    a, b, c, P0 = 1.0, 0.5, 1.5, 2.0
    lights = Lights(kind=[AREA], position=[(0, 0, c)], direction=[(0, 0, -1)], P=[(P0,) * 3],
                    axis_u=[(a, 0, 0)], axis_v=[(0, b, 0)])
    got, bound = mean_irradiance(lights, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    A, B = a / c, b / c
    F = 4 / (2 * math.pi) * (A / math.sqrt(1 + A * A) * math.atan(B / math.sqrt(1 + A * A))
                             + B / math.sqrt(1 + B * B) * math.atan(A / math.sqrt(1 + B * B)))
    expected = P0 * math.pi * F / (4 * a * b)  # Le F with Le = P0 pi / A
    assert abs(got - expected) <= bound


@pytest.mark.parametrize("tilt", [0.0, 0.4, 1.0])
def test_a_suns_cone_and_a_sphere_light_keep_the_cosine_law(tilt):
    """Above the horizon a sun of any angle delivers P0 cos(tilt), and a sphere light of any radius
    P0 cos(tilt) / D^2 (its irradiance is the point light's: pi Le sin^2(a) cos = W cos / (4 pi D^2))."""
    normal = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    sun = Lights(kind=[1], direction=[(0, 0, -1)], P=[(2.0,) * 3], angle=[math.radians(20)])
    got, bound = mean_irradiance(sun, np.zeros(3), normal)
    assert abs(got - 2.0 * math.cos(tilt)) <= bound
    D, R = 4.0, 1.0
    lamp = Lights(kind=[0], position=[(0, 0, D)], P=[(5.0,) * 3], radius=[R])
    got, bound = mean_irradiance(lamp, np.zeros(3), normal)
    assert abs(got - 5.0 * math.cos(tilt) / D ** 2) <= bound


def test_the_centre_sample_is_the_light_as_a_point():
    """uv = (0.5, 0.5): an area light's centre, a sun's axis, a lamp's centre (and its P0 / D^2 x 2 / (1 + cos a))."""
    points = np.array([[0.3, -0.2, 0.0]])
    centre = np.full((1, 2), 0.5)
    area = Lights(kind=[AREA], position=[(1, 2, 3)], direction=[(0, 0, -1)], P=[(1,) * 3],
                  axis_u=[(0.4, 0, 0)], axis_v=[(0, 0.2, 0)], ellipse=[True])
    l, distance, _ = sample_light(area, 0, points, centre)
    np.testing.assert_allclose(points + distance[:, None] * l, [[1, 2, 3]], atol=1e-15)
    sun = Lights(kind=[1], direction=[(0, 0.6, -0.8)], P=[(1,) * 3], angle=[0.3])
    l, distance, _ = sample_light(sun, 0, points, centre)
    np.testing.assert_allclose(l, [[0, -0.6, 0.8]], atol=1e-15)
    assert np.isinf(distance).all()


def soft_shadow_scene(light):
    """A small ball over a big ground ball, one light above."""
    shapes = Shapes.spheres([(0, 0, 1.0), (0, 0, -100.0)], [0.5, 100.0])
    return SceneData(shapes, Materials(kd=[(0.8, 0.8, 0.8), (0.8, 0.8, 0.8)]), Lights.from_list([light]))


LIGHTS = {
    "area": {"kind": "AREA", "P": (30.0,) * 3, "position": (0, 0, 4.0), "direction": (0, 0, -1),
             "axis_u": (1.0, 0, 0), "axis_v": (0, 0.6, 0)},
    "disk": {"kind": "AREA", "P": (30.0,) * 3, "position": (0, 0, 4.0), "direction": (0, 0, -1),
             "axis_u": (1.0, 0, 0), "axis_v": (0, 1.0, 0), "ellipse": True},
    "sun": {"kind": "SUN", "P": (1.0,) * 3, "direction": (0, 0, -1), "angle": math.radians(25)},
    "lamp": {"kind": "POINT", "P": (30.0,) * 3, "position": (0, 0, 4.0), "radius": 0.8},
    "spot": {"kind": "SPOT", "P": (30.0,) * 3, "position": (0, 0, 4.0), "direction": (0, 0, -1),
             "spot_cos": 0.5, "radius": 0.8},
}
GROUND_CAMERA = Camera((0, 0, 8.0), (1, 0, 0), (0, 1, 0), (0, 0, 1), -0.3, 0.3, -0.3, 0.3, 48, 48, d=1.0)


@pytest.mark.parametrize("name", sorted(LIGHTS))
def test_soft_shadows_have_a_penumbra_and_one_sample_is_hard(name):
    """With k x k samples the ball's shadow has pixels between lit and umbra; with 1, none (the centre)."""
    scene = soft_shadow_scene(LIGHTS[name])
    hard = render(GROUND_CAMERA, scene, Settings(samples=1), outputs=("object_index",))
    no_shadow = render(GROUND_CAMERA, scene, Settings(samples=1, shadows=False)).rgba[..., 0]
    ground = hard.object_index == 1
    lit = no_shadow[ground]
    fraction_hard = hard.rgba[..., 0][ground] / lit
    assert set(np.unique(np.round(fraction_hard, 5))) <= {0.0, 1.0}
    soft = render(GROUND_CAMERA, scene, Settings(samples=4), outputs=("object_index",))
    ground = (soft.object_index == 1) & (hard.object_index == 1)
    soft_lit = render(GROUND_CAMERA, scene, Settings(samples=4, shadows=False)).rgba[..., 0]
    fraction = soft.rgba[..., 0][ground] / soft_lit[ground]
    between = (fraction > 0.02) & (fraction < 0.98)
    assert between.sum() > 30


@pytest.mark.parametrize("name", sorted(LIGHTS))
def test_soft_lights_are_the_same_whatever_the_tiles_and_path(name):
    """The grid path equals viewing rays + nearest_hit + shade with each sample's light_strata,
    and tiles of any size give the same image."""
    scene = soft_shadow_scene(LIGHTS[name])
    camera = Camera((0, 0, 8.0), (1, 0, 0), (0, 1, 0), (0, 0, 1), -0.3, 0.3, -0.3, 0.3, 20, 16, d=1.0)
    k = 3
    settings = Settings(samples=k)
    image = render(camera, scene, settings).rgba
    np.testing.assert_array_equal(render(camera, scene, Settings(samples=k, tile_size=7, threads=1)).rgba, image)
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, k)
    j, i, s = np.meshgrid(np.arange(camera.ny), np.arange(camera.nx), np.arange(k * k), indexing="ij")
    uv = light_strata(i.ravel(), j.ravel(), s.ravel(), k)
    hit = nearest_hit(scene.shapes, rays)
    colour = shade(scene, settings, rays, hit, light_samples=uv)
    expected = colour.reshape(camera.ny, camera.nx, k * k, 3).mean(axis=2)
    np.testing.assert_array_equal(image[..., :3], expected.astype(np.float32))


def test_a_lights_shadow_switch_and_an_objects_shadow_visibility(monkeypatch):
    light = dict(LIGHTS["lamp"], radius=0.0)
    scene = soft_shadow_scene(light)
    no_shadows = render(GROUND_CAMERA, scene, Settings(shadows=False)).rgba
    with_shadows = render(GROUND_CAMERA, scene, Settings()).rgba
    assert not np.array_equal(no_shadows, with_shadows)
    switched_off = soft_shadow_scene(dict(light, casts_shadow=False))
    calls = []
    original = Aggregate.occluded
    monkeypatch.setattr(Aggregate, "occluded", lambda *a, **kw: calls.append(1) or original(*a, **kw))
    np.testing.assert_array_equal(render(GROUND_CAMERA, switched_off, Settings()).rgba, no_shadows)
    assert not calls  # no shadow rays at all for that light
    # The ball casts no shadow, yet is seen; the ground still shadows (nothing here to shadow).
    hidden = SceneData(scene.shapes, scene.materials, scene.lights, casts_shadow=[False, True])
    np.testing.assert_array_equal(render(GROUND_CAMERA, hidden, Settings()).rgba, no_shadows)


def test_explain_says_its_steps_use_the_lights_centres():
    """At k x k > 1 samples, a soft light's pixel is the mean over sampled light points, the explained
    steps use the centre: the explanation says so; at 1 sample it equals the pixel."""
    from raytrace_addon.core.explain import explain_pixel

    scene = soft_shadow_scene(LIGHTS["area"])
    camera = Camera((0, 0, 8.0), (1, 0, 0), (0, 1, 0), (0, 0, 1), -0.3, 0.3, -0.3, 0.3, 9, 9, d=1.0)
    one = explain_pixel(camera, scene, 2, 2, Settings(samples=1))
    np.testing.assert_allclose(one["colour"], one["pixel_colour"], rtol=EPS32)
    assert not any("centre" in note for note in one["notes"])
    four = explain_pixel(camera, scene, 2, 2, Settings(samples=2))
    assert any("each light's centre" in note for note in four["notes"])
