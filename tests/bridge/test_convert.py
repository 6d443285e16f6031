"""bridge/convert.py without bpy: each Blender -> core conversion undone by its core -> Blender
inverse, the settings resolved in one place, and the camera frame's refusals.

Tolerances: the round trips are algebra in float64 (a few operations on numbers
of order 1), so 1e-12 relative bounds them with room; Blender's own float32 side
is checked by the Blender tests (tests/blender/test_camera_view.py, test_scene_reader.py).
"""

import itertools
import math

import numpy as np
import pytest

from raytrace_addon.bridge.convert import (
    AREA_FACTOR, POINT_FACTOR, SUN_FACTOR, SceneError, camera_frame, camera_settings, frame_matrix,
    glass_parameters, glass_terms, image_window, light_strength, light_terms, principled_f0,
    principled_parameters, render_size, resolve_settings, surface_terms,
)
from raytrace_addon.core import Camera, Settings
from raytrace_addon.core.camera import ORTHOGRAPHIC, PERSPECTIVE
from raytrace_addon.core.errors import UserError

ALGEBRA = 1e-12


def test_render_size_is_integer_arithmetic():
    # Blender renders 33 px at 150 % as 49 px (checked by a render, docs/scene.md).
    assert render_size(33, 20, 150) == (49, 30)
    assert render_size(4, 4, 25) == (1, 1)
    assert render_size(1, 1, 1) == (1, 1)  # never below one pixel


@pytest.mark.parametrize("projection, size, shift", list(itertools.product(
    (PERSPECTIVE, ORTHOGRAPHIC), ((640, 480), (300, 700), (5, 5)), ((0.0, 0.0), (0.3, -0.2)))))
def test_camera_settings_give_back_the_window(projection, size, shift):
    nx, ny = size
    half_x, half_y = 0.8, 0.8 * 0.9 * ny / nx  # non-square pixels: 0.9
    cx, cy = shift
    camera = Camera((1, 2, 3), (1, 0, 0), (0, 1, 0), (0, 0, 1), cx - half_x, cx + half_x, cy - half_y,
                    cy + half_y, nx, ny, projection=projection, d=2.5)
    data, raster, aspect = camera_settings(camera)
    assert raster == (nx, ny)
    lens = data.get("lens", 50.0)
    window = image_window(projection, nx, ny, aspect, data["sensor_fit"], data["sensor_width"], 24.0, lens,
                          data.get("ortho_scale", 1.0), data["shift_x"], data["shift_y"])
    expected = np.array((camera.l, camera.r, camera.b, camera.t))
    if projection == PERSPECTIVE:  # Blender's window spans 1 at d = lens / sensor: the same rays
        np.testing.assert_allclose(np.array(window[:4]) / window[4], expected / camera.d, rtol=ALGEBRA, atol=ALGEBRA)
    else:
        np.testing.assert_allclose(window, (*expected, 1.0), rtol=ALGEBRA, atol=ALGEBRA)


def test_image_window_fits():
    # AUTO fits the longer side; VERTICAL uses the sensor height; shift is in fitted sides.
    assert image_window(PERSPECTIVE, 200, 100, (1, 1), "AUTO", 36, 24, 50, 1, 0, 0) == (-0.5, 0.5, -0.25, 0.25, 50 / 36)
    assert image_window(PERSPECTIVE, 100, 200, (1, 1), "AUTO", 36, 24, 50, 1, 0, 0) == (-0.25, 0.25, -0.5, 0.5, 50 / 36)
    l, r, b, t, d = image_window(PERSPECTIVE, 200, 100, (1, 1), "VERTICAL", 36, 24, 50, 1, 0.5, 0)
    assert (l, r, b, t, d) == (0.5 - 1.0, 0.5 + 1.0, -0.5, 0.5, 50 / 24)
    assert image_window(ORTHOGRAPHIC, 200, 100, (1, 1), "HORIZONTAL", 36, 24, 50, 4.0, 0, 0.25) == (-2, 2, 0, 2, 1.0)


@pytest.mark.parametrize("mirrored", (False, True))
def test_frame_matrix_and_camera_frame_are_inverse(mirrored):
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    u, v = q[:, 0], q[:, 1]
    w = np.cross(u, v) * (-1.0 if mirrored else 1.0)
    camera = Camera((4, -5, 6), u, v, w, -1, 1, -1, 1, 8, 8, mirrored=mirrored)
    m = frame_matrix(camera)
    m[:3, :3] *= np.array([2.0, 3.0, 0.5])  # Blender ignores a camera's scale
    e, u2, v2, w2, mirrored2 = camera_frame(m)
    np.testing.assert_allclose(np.column_stack((e, u2, v2, w2)),
                               np.column_stack((camera.e, camera.u, camera.v, camera.w)), atol=ALGEBRA)
    assert mirrored2 == mirrored


@pytest.mark.parametrize("value, words", ((np.nan, "not finite"), (np.inf, "not finite"), (0.0, "scaled to zero")))
def test_camera_frame_refuses_a_broken_matrix_by_name(value, words):
    m = np.eye(4)
    m[0, 0] = value
    with pytest.raises(SceneError, match=f"camera 'Cam'.*{words}"):
        camera_frame(m, "camera 'Cam'")
    assert issubclass(SceneError, UserError)


def test_camera_frame_refuses_shear():
    m = np.eye(4)
    m[0, 1] = 0.1
    with pytest.raises(SceneError, match="not perpendicular"):
        camera_frame(m)


def test_principled_f0_of_both_versions():
    # Blender 3.x Specular 0.5 and 4.x IOR 1.5 with level 0.5 both give 0.04.
    assert principled_f0(specular=0.5) == pytest.approx(0.04, rel=ALGEBRA)
    assert principled_f0(ior=1.5, specular_ior_level=0.5) == pytest.approx(0.04, rel=ALGEBRA)
    assert principled_f0() == pytest.approx(0.04, rel=ALGEBRA)


@pytest.mark.parametrize("base, metallic, roughness, f0", (
    ((0.8, 0.1, 0.05), 0.25, 0.4, 0.04), ((0.2, 0.5, 0.9), 0.0, 0.7, 0.08), ((0.9, 0.9, 0.9), 1.0, 0.3, 0.0),
    ((0.3, 0.3, 0.3), 0.5, 0.0, 0.02),
    # A polished metal below the clamped p = 1000's largest roughness (the One Weekend's fuzz 0.15).
    ((0.7, 0.6, 0.5), 1.0, 0.15, 0.0)))
def test_principled_parameters_invert_surface_terms(base, metallic, roughness, f0):
    terms = surface_terms(base, metallic, roughness, f0)
    back = principled_parameters(*terms)
    again = surface_terms(*back)
    for got, want in zip(again, terms):
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)  # the inversion's own tolerance


@pytest.mark.parametrize("base, roughness, f0, transmission, ior", (
    ((1.0, 1.0, 1.0), 0.0, 0.04, 1.0, 1.5), ((0.9, 0.6, 0.3), 0.3, 0.05, 0.5, 1.33), ((0.8, 0.8, 1.0), 0.0, 0.0, 0.25, 2.4)))
@pytest.mark.parametrize("version", (None, (3, 4, 1)))
def test_glass_parameters_invert_glass_terms(base, roughness, f0, transmission, ior, version):
    terms = glass_terms(base, 0.0, roughness, f0, transmission, ior, blender_version=version)
    back = glass_parameters(*(terms[name] for name in ("kd", "ks", "p", "km", "transmission", "ior", "kt", "kr")),
                            blender_version=version)
    np.testing.assert_allclose(back[0], base, rtol=1e-9)
    again = glass_terms(*back, blender_version=version)
    for name, want in terms.items():
        np.testing.assert_allclose(again[name], want, rtol=1e-9, atol=1e-12)  # the inversion's own tolerance
    with pytest.raises(ValueError, match="no Principled BSDF"):  # a tinted reflection is a Glass BSDF's, not a Principled's
        glass_parameters(*(terms[name] for name in ("kd", "ks", "p", "km", "transmission", "ior", "kt")), (0.5, 0.5, 0.5))


def test_no_principled_bsdf_for_impossible_terms():
    with pytest.raises(ValueError, match="no Principled BSDF"):
        principled_parameters((0.05, 0.05, 0.05), (0.3, 0.3, 0.3), 128, (0.8, 0.8, 0.8))


def test_surface_terms_rules():
    kd, ks, p, km = surface_terms((0.8, 0.1, 0.05), 0.25, 0.4, 0.04)
    alpha = 0.4 ** 2
    assert p == pytest.approx(2 / alpha ** 2 - 2, rel=ALGEBRA)
    np.testing.assert_allclose(kd, np.array((0.8, 0.1, 0.05)) * 0.75, rtol=ALGEBRA)
    np.testing.assert_allclose(km, 0.25 * 0.6 * np.array((0.8, 0.1, 0.05)), rtol=ALGEBRA)
    np.testing.assert_allclose(ks, (0.75 * 0.04 + 0.25 * np.array((0.8, 0.1, 0.05))) * (p + 8) / 8, rtol=ALGEBRA)
    assert surface_terms((1, 1, 1), 0, 0.0, 0)[2] == 1000.0  # roughness 0: the clamped exponent


@pytest.mark.parametrize("kind, factor", (("SUN", SUN_FACTOR), ("POINT", POINT_FACTOR), ("SPOT", POINT_FACTOR),
                                          ("AREA", AREA_FACTOR)))
def test_light_strength_inverts_light_terms(kind, factor):
    P = np.array((3.0, 1.5, 0.75))
    colour, energy = light_strength(P, kind)
    m = np.eye(4)
    m[:3, 3] = (1, 2, 3)
    entry, notes = light_terms(kind, colour, energy, 0.0, m, spot_size=math.radians(60), spot_blend=0.1)
    np.testing.assert_allclose(entry["P"], P, rtol=ALGEBRA)
    assert max(colour) == 1.0 and energy == pytest.approx(3.0 / factor, rel=ALGEBRA)
    assert notes == []  # every kind, the area light's shape included, is modelled
    if kind != "SUN":
        np.testing.assert_array_equal(entry["position"], (1, 2, 3))
    if kind != "POINT":
        np.testing.assert_array_equal(entry["direction"], (0, 0, -1))  # a light shines along its -z


def test_light_terms_exposure_and_unknown_types():
    entry, _ = light_terms("POINT", (1, 1, 1), 10.0, 1.0, np.eye(4))
    np.testing.assert_allclose(entry["P"], 20.0 * POINT_FACTOR, rtol=ALGEBRA)
    entry, notes = light_terms("HEMI", (1, 1, 1), 10.0, 0.0, np.eye(4))
    assert entry is None and "HEMI" in notes[0]


class Group:
    """A scene.raytrace settings group as the reader sees it: attributes only."""

    samples, precision, method, shadows, specular, reflection_depth = 2, "float32", "textbook", False, True, 3


def test_resolve_settings_order_and_errors():
    assert resolve_settings() == Settings()
    chosen = resolve_settings(Group(), {"samples": 3}, film_transparent=True)
    assert (chosen.samples, chosen.dtype, chosen.method, chosen.shadows, chosen.reflection_depth,
            chosen.transparent) == (3, np.float32, "textbook", False, 3, True)
    assert resolve_settings(Group(), {"transparent": False}, film_transparent=True).transparent is False
    with pytest.raises(TypeError, match="unknown setting.*sample_count"):
        resolve_settings(None, {"sample_count": 2})
    with pytest.raises(ValueError, match="samples"):
        resolve_settings(None, {"samples": 0})
