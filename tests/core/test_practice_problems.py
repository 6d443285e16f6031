"""The lecture's practice problems and the textbook exercise, with their numbers.

Integer inputs make the lecture's A, B, C and D exact in float64, so those are
compared with ==; the textbook roots then take one square root, one addition
and one division, so they are compared to 4 eps of their size (close()). The
robust roots (and everything through the camera and Shapes) go through more
roundings and are held to the bound derived in test_hard_cases,
16 eps (|f| + R)(1 + b/h) / |d| (robust_bound()).
"""

import math

import numpy as np
import pytest

from raytrace_addon.core.camera import ORTHOGRAPHIC, Camera, CameraError, viewing_rays
from raytrace_addon.core.spheres import ROBUST_ROOTS, Shapes, robust_roots, shape_distances, textbook_roots

EPS = np.finfo(np.float64).eps


def close(a, b, scale=None):
    """Within 4 ulps of the value's size (one sqrt, one division, one add)."""
    scale = np.maximum(np.abs(b), 1.0) if scale is None else scale
    return np.all(np.abs(np.asarray(a) - np.asarray(b)) <= 4 * EPS * scale)


def robust_bound(o, d, c, R):
    """test_hard_cases' bound on a robust root, for one ray."""
    o, d, c = (np.asarray(a, dtype=np.float64).reshape(3) for a in (o, d, c))
    f = o - c
    b = np.linalg.norm(np.cross(f, d)) / np.linalg.norm(d)
    return 16 * EPS * (np.linalg.norm(f) + R) * (1 + b / math.sqrt(R * R - b * b)) / np.linalg.norm(d)


# Practice problem 3: E, U, V, W, l, r, t, b, a 13 x 11 raster, the sphere
# (x + 3)^2 + (y - 5)^2 + (z - 3)^2 = 64, the centre pixel's ray of length 25.
P3_E = np.array([-2.0, 7.0, 17.0])
P3_C = np.array([-3.0, 5.0, 3.0])
P3_R = 8.0
# The hits: x, y are the ray's; z = 3 +- sqrt(64 - 1 - 4) = 3 +- sqrt(59).
P3_HITS = np.array([[-2.0, 7.0, 3.0 + math.sqrt(59.0)], [-2.0, 7.0, 3.0 - math.sqrt(59.0)]])


def practice3_camera():
    return Camera(
        P3_E, (1, 0, 0), (0, 1, 0), (0, 0, 1), l=-15, r=15, b=-10, t=10, nx=13, ny=11,
        projection=ORTHOGRAPHIC,
    )


def test_practice3_centre_pixel_is_the_window_centre():
    camera = practice3_camera()
    # The centre pixel of 13 x 11 is (6, 5): u = -15 + 30 * 6.5 / 13 = 0, v = -10 + 20 * 5.5 / 11 = 0.
    u, v = camera.pixel_uv(6 + 0.5, 5 + 0.5)
    assert (u, v) == (0.0, 0.0)
    rays = viewing_rays(camera, np.array([6.5]), np.array([5.5]))
    np.testing.assert_array_equal(rays.origin[0], P3_E)  # e = E + u U + v V
    np.testing.assert_array_equal(rays.direction[0], [0.0, 0.0, -1.0])  # -W


def test_practice3_lecture_quantities_and_points():
    s = P3_E + 25.0 * np.array([0.0, 0.0, -1.0])  # ray end point, length 25
    d = s - P3_E
    A, B, C, D, t1, t2 = textbook_roots(P3_E, d, P3_C, P3_R)
    # A = d.d = 625, B = 2 d.(e - c) = 2 * (-25) * 14, C = 1 + 4 + 196 - 64, D = B^2 - 4AC.
    assert (A, B, C, D) == (625.0, -700.0, 137.0, 147500.0)
    assert close(t1, (700 + math.sqrt(147500)) / 1250)
    assert close(t2, (700 - math.sqrt(147500)) / 1250)
    p1, p2 = P3_E + t1 * d, P3_E + t2 * d
    # The lecture's answer: (-2, 7, -4.6811...) for t1, (-2, 7, 10.6811...) for t2.
    assert close(p1, P3_HITS[1], scale=17.0) and close(p2, P3_HITS[0], scale=17.0)
    assert round(p2[2], 4) == 10.6811 and round(p1[2], 4) == -4.6811

    near, far = robust_roots(P3_E, d, P3_C, P3_R)
    bound = robust_bound(P3_E, d, P3_C, P3_R)
    assert abs(near - t2) <= bound and abs(far - t1) <= bound
    # Points: the root's error times |d| = 25, plus one rounding of 17.
    for t, point in ((near, P3_HITS[0]), (far, P3_HITS[1])):
        assert np.abs(P3_E + t * d - point).max() <= 25 * bound + EPS * 17


def test_practice3_through_the_camera_and_the_shapes():
    camera = practice3_camera()
    rays = viewing_rays(camera, np.array([6.5]), np.array([5.5]))
    shapes = Shapes.spheres([P3_C], [P3_R])
    # Unit direction: distances are world units, 17 - z of the hit.
    t = shape_distances(shapes, 0, rays.origin, rays.direction, rays.t_min, rays.t_max)
    bound = robust_bound(rays.origin[0], rays.direction[0], P3_C, P3_R)
    assert abs(t[0] - (14.0 - math.sqrt(59.0))) <= bound
    p = rays.origin + t[:, None] * rays.direction
    assert np.abs(p - P3_HITS[:1]).max() <= bound + EPS * 17
    # The lecture's ray has length 25: within t_max = 25 both hits lie on it.
    near, far = robust_roots(rays.origin, rays.direction, P3_C, P3_R)
    assert near[0] <= far[0] <= 25.0


def test_practice1_both_rays_miss_the_radius_4_sphere():
    """e = [4, 4, 6], rays given by origin and end point, sphere x^2 + y^2 + z^2 = 16.

    ray 1: origin e + 2u + 2v = (6, 6, 6) to (6, 6, 0): d = (0, 0, -6),
      A = 36, B = -72, C = 92, D = 5184 - 13248 = -8064 < 0: a miss (it passes
      sqrt(72) = 8.49 from the axis).
    ray 2: origin e - u + v = (3, 5, 6) to (4, 4, 0): d = (1, -1, -6),
      A = 38, B = -76, C = 54, D = 5776 - 8208 = -2432 < 0: a miss (closest
      approach sqrt(32) = 5.66 > 4 at t = 1).
    """
    e, u, v = np.array([4.0, 4.0, 6.0]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    origins = np.array([e + 2 * u + 2 * v, e - u + v])
    ends = np.array([[6.0, 6.0, 0.0], [4.0, 4.0, 0.0]])
    d = ends - origins
    A, B, C, D, t1, t2 = textbook_roots(origins, d, np.zeros(3), 4.0)
    np.testing.assert_array_equal(A, [36, 38])
    np.testing.assert_array_equal(B, [-72, -76])
    np.testing.assert_array_equal(C, [92, 54])
    np.testing.assert_array_equal(D, [-8064, -2432])
    assert np.isnan(t1).all() and np.isnan(t2).all()
    near, far = robust_roots(origins, d, np.zeros(3), 4.0)
    assert np.isnan(near).all() and np.isnan(far).all()
    shapes = Shapes.spheres([(0, 0, 0)], [4.0])
    unit = d / np.linalg.norm(d, axis=1)[:, None]
    assert np.isinf(shape_distances(shapes, 0, origins, unit, np.zeros(2), np.full(2, np.inf))).all()


def test_practice2_frame_as_printed_is_degenerate_and_the_fixed_one_hits():
    """Practice 2 prints w = [0, 1, 0] = v: no camera frame. With w = [0, 0, 1],
    pixel M(4, 3) of 10 x 10 in l, r, b, t = -5, 5, -4, 4 is at
    u = -5 + 10 * 4.5 / 10 = -0.5, v = -4 + 8 * 3.5 / 10 = -1.2; its ray
    (3.5, 2.8, 8) - t w passes sqrt(3.5^2 + 2.8^2) = 4.48 < 5 from the axis of
    x^2 + y^2 + z^2 = 25, so it hits at z = sqrt(25 - 20.09)."""
    with pytest.raises(CameraError, match="degenerate"):
        Camera((4, 4, 8), (1, 0, 0), (0, 1, 0), (0, 1, 0), -5, 5, -4, 4, 10, 10, projection=ORTHOGRAPHIC)
    camera = Camera((4, 4, 8), (1, 0, 0), (0, 1, 0), (0, 0, 1), -5, 5, -4, 4, 10, 10, projection=ORTHOGRAPHIC)
    u, v = camera.pixel_uv(4.5, 3.5)
    assert close(u, -0.5) and close(v, -1.2)
    rays = viewing_rays(camera, np.array([4.5]), np.array([3.5]))
    assert close(rays.origin[0], [3.5, 2.8, 8.0], scale=8.0)
    t = shape_distances(Shapes.spheres([(0, 0, 0)], [5.0]), 0, rays.origin, rays.direction, rays.t_min, rays.t_max)
    z = 8.0 - t[0]
    # 2.8 and -1.2 are not exact floats: the origin carries 2 eps of them (pixel_uv's
    # two roundings), which moves z by (y/z) times that, within the root's bound.
    exact_z = math.sqrt(25 - 3.5**2 - 2.8**2)
    slack = robust_bound(rays.origin[0], rays.direction[0], np.zeros(3), 5.0) + (2.8 / exact_z) * 2 * EPS * 2.8
    assert abs(z - exact_z) <= slack + EPS * 8


def test_textbook_exercise_unit_sphere_roots():
    """(1, 1, 1) + t (-1, -1, -1) meets x^2 + y^2 + z^2 = 1 at t = 1 -+ 1/sqrt(3)."""
    o, d = np.array([1.0, 1.0, 1.0]), np.array([-1.0, -1.0, -1.0])
    expected = (1 - 1 / math.sqrt(3), 1 + 1 / math.sqrt(3))
    A, B, C, D, t1, t2 = textbook_roots(o, d, np.zeros(3), 1.0)
    assert (A, B, C, D) == (3.0, -6.0, 2.0, 12.0)
    assert close(t2, expected[0]) and close(t1, expected[1])
    near, far = robust_roots(o, d, np.zeros(3), 1.0)
    bound = robust_bound(o, d, np.zeros(3), 1.0)
    assert abs(near - expected[0]) <= bound and abs(far - expected[1]) <= bound
    # Both points lie on the sphere, at -+ (1/sqrt 3)(1, 1, 1) mirrored.
    # On the sphere to the root's error times |d| = sqrt(3), plus the norm's roundings.
    for t in (near, far):
        assert abs(np.linalg.norm(o + t * d) - 1.0) <= bound * math.sqrt(3) + 4 * EPS
    # The nearest-root rule: the near one from outside, the far one from the centre.
    assert ROBUST_ROOTS.nearest(near, far, 0.0, np.inf) == near
    assert ROBUST_ROOTS.nearest(near, far, 1.0, np.inf) == far
