"""What a student's functions are graded on, and the reference they are held to.

The functions, as the README gives them:

    viewing_ray(camera, i, j) -> (e, d)   d = s - e as the lecture writes it: for a perspective
                                          camera -d w + u u + v v from e; for an orthographic one
                                          along -w from e + u u + v v (any length: compared as a
                                          direction)
    intersect(e, d, c, R) -> t or None    the nearest t > 0 with p = e + t d on the sphere
    lambert(kd, P, n, l) -> L             kd P max(0, n.l) with n normalised first (n may be the
                                          gradient 2 (p - c)); l is a unit vector to the light

`camera` has the lecture's names as attributes: e, u, v, w (numpy arrays), l, r, b, t, d,
nx, ny and projection ("perspective" or "orthographic"). The cases are the lecture's own
rays and the hard ones: a miss, a tangent, the eye inside, a sphere behind the eye, far and
huge spheres, a grazing ray.
"""

import math
from types import SimpleNamespace

import numpy as np

from ..camera import ORTHOGRAPHIC, Camera, look_at
from ..explain import lecture_pixel_ray
from ..practice import practice
from ..spheres import robust_roots, textbook_roots

EPS = float(np.finfo(np.float64).eps)


def student_camera(camera):
    """The camera as the student's viewing_ray receives it."""
    return SimpleNamespace(
        e=camera.e.copy(), u=camera.u.copy(), v=camera.v.copy(), w=camera.w.copy(),
        l=float(camera.l), r=float(camera.r), b=float(camera.b), t=float(camera.t), d=float(camera.d),
        nx=camera.nx, ny=camera.ny, projection="orthographic" if camera.projection == ORTHOGRAPHIC else "perspective")


def reference_viewing_ray(camera, i, j):
    _, _, origin, _, d = lecture_pixel_ray(camera, i, j)
    return origin, d


def reference_intersect(e, d, c, R):
    """The nearest root t > 0 by the robust roots (Ray Tracing Gems ch. 7), or None."""
    e, d, c = (np.asarray(x, dtype=np.float64) for x in (e, d, c))
    t_near, t_far = robust_roots(e, d, c, R)
    if not np.isfinite(t_near):
        return None
    for t in (float(t_near), float(t_far)):
        if t > 0:
            return t
    return None


def reference_lambert(kd, P, n, l):
    n = np.asarray(n, dtype=np.float64)
    return np.asarray(kd, dtype=np.float64) * P * max(0.0, float(np.dot(n / np.linalg.norm(n), l)))


def _array(*values):
    return np.array(values, dtype=np.float64)


def intersect_cases():
    """(name, (e, d, c, R)) the lecture's rays first, then the hard ones."""
    return [
        ("practice 3: the lecture's ray of length 25", (_array(-2, 7, 17), _array(0, 0, -25), _array(-3, 5, 3), 8.0)),
        ("exercise 1: the textbook's ray", (_array(1, 1, 1), _array(-1, -1, -1), _array(0, 0, 0), 1.0)),
        ("practice 1, ray 1: a miss (D < 0)", (_array(6, 6, 6), _array(0, 0, -6), _array(0, 0, 0), 4.0)),
        ("a tangent ray (D = 0)", (_array(0, 1, 5), _array(0, 0, -1), _array(0, 0, 0), 1.0)),
        ("the eye inside the sphere", (_array(0, 0, 0), _array(1, 0, 0), _array(0, 0, 0), 2.0)),
        ("a sphere behind the eye", (_array(0, 0, 5), _array(0, 0, 1), _array(0, 0, 0), 1.0)),
        ("a far sphere", (_array(0, 0, 0), _array(0, 0, -1), _array(0, 0, -1e6), 1.0)),
        ("a huge sphere", (_array(0, 0, 0), _array(0, 0, -1), _array(0, 0, -2e6), 1e6)),
        ("a grazing ray", (_array(0.9999, 0, 10), _array(0, 0, -1), _array(0, 0, 0), 1.0)),
        ("a short d, a long way", (_array(3, -4, 12), _array(-0.003, 0.004, -0.012), _array(0, 0, 0), 5.0)),
    ]


def viewing_ray_cases():
    """(name, (camera, i, j)) for the practice problems' cameras and a perspective one at an angle."""
    p2, p3, ex1 = practice("practice2").camera, practice("practice3").camera, practice("exercise1").camera
    angled = Camera(_array(0, -8, 2.6), *look_at((0, -8, 2.6), (0, 0, 0.8)), -0.5, 0.5, -0.28125, 0.28125, 32, 18,
                    d=0.9)
    return [
        ("practice 3: the centre of the 13 x 11 raster", (p3, 6, 5)),
        ("practice 3: the bottom-left pixel", (p3, 0, 0)),
        ("practice 2: M(4, 3)", (p2, 4, 3)),
        ("exercise 1's perspective camera, centre", (ex1, 5, 5)),
        ("exercise 1's perspective camera, top-left", (ex1, 0, 10)),
        ("a perspective camera at an angle, pixel (11, 9)", (angled, 11, 9)),
    ]


def lambert_cases():
    """(name, (kd, P, n, l)); n is the lecture's gradient 2 (p - c) in most, not of unit length."""
    l = _array(2, 3, 6) / 7
    return [
        ("a unit n facing the light", (_array(0.8, 0.5, 0.2), 1.0, _array(0, 0, 1), l)),
        ("n = 2 (p - c) of a sphere of radius 4", (_array(1, 1, 1), 2.0, _array(0, 0, 8), l)),
        ("n = 2 (p - c), at an angle", (_array(0.5, 0.5, 0.5), 1.0, _array(2, -4, 4), l)),
        ("facing away: max(0, n.l) = 0", (_array(1, 1, 1), 1.0, _array(0, 0, -2), l)),
        ("n perpendicular to l", (_array(1, 1, 1), 1.0, _array(3, -2, 0), l)),
    ]


def root_tolerance(e, d, c, R, t):
    """How far a float64 evaluation of the lecture's formula may put t: A, B, C each rounded
    within 4 eps of their terms' magnitudes move the root by dq / sqrt D (or by sqrt(dq / A) at a
    tangent, D = 0), and the root formula rounds 4 times within eps of (|B| + sqrt D) / 2A."""
    e, d, c = (np.asarray(x, dtype=np.float64) for x in (e, d, c))
    f = e - c
    A, B, C, D = (float(x) for x in textbook_roots(e, d, c, R)[:4])
    dA = 4 * EPS * float(np.dot(np.abs(d), np.abs(d)))
    dB = 8 * EPS * float(np.dot(np.abs(d), np.abs(e) + np.abs(c)))
    dC = 4 * EPS * (float(np.dot(np.abs(e) + np.abs(c), np.abs(e) + np.abs(c))) + R * R)
    moved = dA * t * t + dB * abs(t) + dC
    shift = min(moved / math.sqrt(D), 2 * math.sqrt(moved / A)) if D > 0 else 2 * math.sqrt(moved / A)
    return 2 * (shift + 4 * EPS * (abs(B) + math.sqrt(max(D, 0.0))) / (2 * A)) + 4 * EPS * abs(t)


# --- the picture ----------------------------------------------------------------


def picture_scene():
    """A small perspective view of three spheres and a sun, for rendering with the student's functions."""
    e = (0.0, -8.0, 2.6)
    camera = Camera(_array(*e), *look_at(e, (0, 0, 0.8)), -0.5, 0.5, -0.28125, 0.28125, 32, 18, d=0.9)
    spheres = [(_array(0, 0, 1), 1.0), (_array(-2.2, 0.8, 0.7), 0.7), (_array(0.9, -1.6, 0.45), 0.45)]
    kd = [_array(0.8, 0.15, 0.1), _array(0.1, 0.3, 0.8), _array(0.2, 0.7, 0.2)]
    light = _array(-0.35, -0.57, 0.74)
    return camera, spheres, kd, 1.0, light / np.linalg.norm(light)


