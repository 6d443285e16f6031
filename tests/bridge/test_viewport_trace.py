"""The rendered viewport's bpy-free half: a 3D View's matrices as e, u, v, w and
l, r, b, t, and the progressive trace, stepped tile by tile (no bpy here; the
window test in tests/window checks the same camera against Blender's projection)."""


import numpy as np
import pytest

from raytrace_addon.core import Settings, render
from raytrace_addon.core.camera import look_at
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.bridge.viewport_trace import (
    PASS_DIVISORS, ProgressiveTrace, camera_key, upsampled, view_camera, with_raster,
)


def gl_perspective(l, r, b, t, n, f):
    """OpenGL's glFrustum with the window l..t given at distance 1 (Blender's perspective_m4)."""
    l, r, b, t = l * n, r * n, b * n, t * n
    return np.array([
        [2 * n / (r - l), 0, (r + l) / (r - l), 0],
        [0, 2 * n / (t - b), (t + b) / (t - b), 0],
        [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)],
        [0, 0, -1, 0],
    ])


def gl_orthographic(l, r, b, t, n, f):
    return np.array([
        [2 / (r - l), 0, 0, -(r + l) / (r - l)],
        [0, 2 / (t - b), 0, -(t + b) / (t - b)],
        [0, 0, -2 / (f - n), -(f + n) / (f - n)],
        [0, 0, 0, 1],
    ])


def view_matrix(e, target):
    u, v, w = look_at(np.asarray(e, float), target)
    to_world = np.eye(4)
    to_world[:3, 0], to_world[:3, 1], to_world[:3, 2], to_world[:3, 3] = u, v, w, e
    return np.linalg.inv(to_world), (u, v, w)


def project(P, V, point, width, height):
    """Where OpenGL puts a world point in a width x height region (pixels from the lower left)."""
    clip = P @ V @ np.append(point, 1.0)
    ndc = clip[:3] / clip[3]
    return (ndc[0] + 1) * width / 2, (ndc[1] + 1) * height / 2, ndc[2]


def raster_of_point(camera, point):
    q = np.asarray(point) - camera.e
    qu, qv, qw = q @ camera.u, q @ camera.v, q @ camera.w
    if camera.is_perspective:
        return camera.raster_of_uv(-camera.d * qu / qw, -camera.d * qv / qw)
    return camera.raster_of_uv(qu, qv)


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_view_camera_puts_points_where_opengl_projects_them(projection):
    rng = np.random.default_rng(3)
    V, (u, v, w) = view_matrix((4.0, -7.0, 3.0), (0.2, 0.1, 0.5))
    width, height = 1321, 852
    # An off-centre window (a shifted or zoomed camera view makes one).
    l, r, b, t = -0.61, 0.83, -0.3, 0.62
    if projection == "perspective":
        P, near, far = gl_perspective(l, r, b, t, 0.01, 1000.0), 0.01, 1000.0
    else:
        # Blender centres an orthographic view's clip range on the eye: near < 0.
        l, r, b, t = 6 * l, 6 * r, 6 * b, 6 * t
        P, near, far = gl_orthographic(l, r, b, t, -500.0, 500.0), -500.0, 500.0
    camera = view_camera(V, P, width, height)
    assert (camera.nx, camera.ny) == (width, height)
    assert camera.projection == projection.upper()
    np.testing.assert_allclose(np.column_stack((camera.u, camera.v, camera.w)), np.column_stack((u, v, w)),
                               atol=1e-12)
    np.testing.assert_allclose([camera.l, camera.r, camera.b, camera.t], [l, r, b, t], rtol=1e-9)
    for point in rng.uniform(-3, 3, (50, 3)):
        x, y, _ = project(P, V, point, width, height)
        i, j = raster_of_point(camera, point)
        # float64 throughout: agreement to rounding, far below a pixel.
        assert abs(i - x) < 1e-6 and abs(j - y) < 1e-6
    # Clip planes: depth along -w from the (possibly moved) eye covers exactly [near, far].
    assert camera.clip_end - camera.clip_start == pytest.approx(far - near)


def test_camera_key_changes_with_every_ray_and_only_then():
    camera = demo_camera(64, 36)
    assert camera_key(camera) == camera_key(demo_camera(64, 36))
    assert camera_key(camera) != camera_key(with_raster(camera, 65, 36))
    moved = view_camera(*_moved_view())
    assert camera_key(moved) != camera_key(view_camera(*_moved_view(0.001)))


def _moved_view(dx=0.0):
    V, _ = view_matrix((1.0 + dx, -5.0, 1.0), (0.0, 0.0, 0.0))
    return V, gl_perspective(-0.5, 0.5, -0.3, 0.3, 0.1, 100.0), 100, 60


def test_upsampled_repeats_the_nearest_pixel():
    coarse = np.arange(2 * 3 * 4, dtype=np.float32).reshape(2, 3, 4)
    fine = upsampled(coarse, 4, 6)
    assert fine.shape == (4, 6, 4)
    np.testing.assert_array_equal(fine, coarse.repeat(2, axis=0).repeat(2, axis=1))


def test_passes_go_coarse_to_fine_and_end_with_the_full_render():
    camera, scene = demo_camera(96, 54), demo_scene()
    settings = Settings(samples=2)
    trace = ProgressiveTrace(camera, scene, settings)
    passes = list(trace.passes())
    assert [(c.nx, c.ny) for c, _ in passes] == [(96 // k, 54 // k) for k in PASS_DIVISORS] + [(96, 54)]
    assert [s.samples for _, s in passes] == [1] * len(PASS_DIVISORS) + [2]
    while trace.step(0.05):
        pass
    assert trace.done and trace.error is None
    assert trace.pass_number == trace.pass_count == len(passes)
    # The last pass is the F12 render of the same camera and settings, bit for bit.
    np.testing.assert_array_equal(trace.image, render(camera, scene, settings).rgba)


def test_a_step_ends_once_a_new_pass_begins_and_cancel_stops_at_once():
    camera, scene = demo_camera(320, 180), demo_scene()
    trace = ProgressiveTrace(camera, scene, Settings(), divisors=(4, 1), tile_size=32)
    # However long a step may run, it returns once the 80 x 45 pass (3 x 2 tiles) is whole
    # and the next pass (10 x 6 tiles) has its first tiles, so that each pass is drawn whole.
    # (Workers may finish tiles together: a version counts steps that brought tiles, 2 or more.)
    assert trace.step(60.0)
    assert trace.pass_number == 2 and 0 < trace.progress < 1 and trace.version >= 2
    version = trace.version
    trace.cancel()
    assert trace.stopped_at is not None and not trace.step(60.0)
    # Nothing more is traced after cancel(): one version bump on the way out.
    assert trace.cancelled and not trace.done and trace.error is None and trace.version == version + 1


def test_a_scene_error_in_the_trace_becomes_its_message():
    camera = demo_camera(8, 8)
    trace = ProgressiveTrace(camera, "not a scene", Settings())
    assert not trace.step(10.0)
    assert not trace.done and trace.error and "internal error" in trace.error.lower()
