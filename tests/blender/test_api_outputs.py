"""trace_scene computes only the passes asked for, and can keep 8-bit colour only."""

import numpy as np

from conftest import add_camera, add_light, add_uv_sphere

from raytrace_addon import trace_scene
from raytrace_addon.blender.api import scene_settings
from raytrace_addon.core import AUX_OUTPUTS, SRGB8, render
from raytrace_addon.core.image import to_8bit


def sphere_scene(scene):
    scene.render.resolution_x, scene.render.resolution_y = 24, 16
    add_camera(scene, location=(0.0, -6.0, 0.0), rotation=(np.pi / 2, 0.0, 0.0))
    add_uv_sphere(scene, location=(0.3, 0.0, 0.2), radius=1.2)
    add_light(scene, "SUN", rotation=(0.5, 0.2, 0.0), energy=2.0)
    return scene


def test_only_the_passes_asked_for(empty_scene):
    scene = sphere_scene(empty_scene)
    full = trace_scene(scene)
    assert all(getattr(full, name) is not None for name in AUX_OUTPUTS)
    some = trace_scene(scene, outputs=("distance", "object_index"))
    np.testing.assert_array_equal(some.rgba, full.rgba)
    np.testing.assert_array_equal(some.distance, full.distance)
    np.testing.assert_array_equal(some.object_index, full.object_index)
    assert some.position is None and some.normal is None and some.origin is None and some.direction is None
    assert (some.object_index >= 0).any() and (some.object_index < 0).any()


def test_8bit_colour(empty_scene):
    scene = sphere_scene(empty_scene)
    linear = trace_scene(scene, outputs=())
    encoded = trace_scene(scene, outputs=(), encoding=SRGB8)
    assert encoded.rgba is None and encoded.distance is None
    np.testing.assert_array_equal(encoded.rgba8, to_8bit(linear.rgba)[::-1])


def test_the_default_passes_are_the_films_own(empty_scene):
    # trace_scene renders only the hit record and makes the rest when read (core.film.FramePasses):
    # equal bit for bit to a film that keeps every pass, on a real Blender scene.
    scene = sphere_scene(empty_scene)
    traced = trace_scene(scene, samples=3)
    assert traced.passes.made == {}  # nothing made before it is read
    reading = traced.reading
    film = render(reading.camera, reading.data, scene_settings(scene, {"samples": 3}), outputs=AUX_OUTPUTS)
    for name in AUX_OUTPUTS:
        np.testing.assert_array_equal(getattr(traced, name), getattr(film, name), err_msg=name)
    np.testing.assert_array_equal(traced.rgba, film.rgba)
