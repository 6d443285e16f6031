"""A correct student: the lecture's formulas."""
import math

import numpy as np


def viewing_ray(camera, i, j):
    u = camera.l + (camera.r - camera.l) * (i + 0.5) / camera.nx
    v = camera.b + (camera.t - camera.b) * (j + 0.5) / camera.ny
    if camera.projection == "orthographic":
        return camera.e + u * camera.u + v * camera.v, -camera.w
    return camera.e, -camera.d * camera.w + u * camera.u + v * camera.v


def quadratic(e, d, c, R):
    A = np.dot(d, d)
    B = 2 * np.dot(d, e - c)
    C = np.dot(e - c, e - c) - R * R
    return A, B, B * B - 4 * A * C


def intersect(e, d, c, R):
    A, B, D = quadratic(e, d, c, R)
    if D < 0:
        return None
    t2 = (-B - math.sqrt(D)) / (2 * A)
    t1 = (-B + math.sqrt(D)) / (2 * A)
    for t in (t2, t1):
        if t > 0:
            return t
    return None


def lambert(kd, P, n, l):
    n = n / np.linalg.norm(n)
    return kd * P * max(0.0, np.dot(n, l))
