"""A ray against a convex polyhedron: the intersection of its faces' half-spaces.

Face f is the half-space n_f . x <= h_f (n_f outward). The ray e + t d crosses
its plane at t_f = (h_f - n_f . e) / (n_f . d): going in where n_f . d < 0,
going out where n_f . d > 0. It is inside every half-space, so inside the
solid, from the largest t over the planes it crosses going in (t_enter) to the
smallest over those it crosses going out (t_exit); it meets the solid just
when t_enter <= t_exit (the slab method of axis-aligned boxes, for any planes).
A ray parallel to a plane (n_f . d = 0) and outside it misses. The nearest
root rule is the spheres' (RootMethod.nearest): t_enter if it is in range,
else t_exit (a ray that starts inside: a refraction in a glass cube).
"""

import numpy as np

from .spheres import RootMethod

# (ray, plane) pairs at once: bounded memory for a mesh of many faces.
PAIRS = 1 << 20


def crossings(normals, h, origin, direction):
    """(t_enter, t_exit, face_in, face_out) of each ray: the largest t over the planes crossed going
    in and the plane that gives it, the smallest over those crossed going out and its plane; t_enter
    is nan where the ray misses by running outside a plane it is parallel to."""
    n = len(direction)
    enter, leave = np.empty(n), np.empty(n)
    face_in, face_out = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    origin = np.broadcast_to(origin, (n, 3))
    step = max(1, PAIRS // max(1, len(h)))
    for first in range(0, n, step):
        rows = slice(first, first + step)
        along = direction[rows] @ normals.T
        ahead = h - origin[rows] @ normals.T
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ahead / along
        t_in = np.where(along < 0, t, -np.inf)
        t_out = np.where(along > 0, t, np.inf)
        face_in[rows], face_out[rows] = np.argmax(t_in, axis=1), np.argmin(t_out, axis=1)
        enter[rows] = np.take_along_axis(t_in, face_in[rows, None], axis=1)[:, 0]
        leave[rows] = np.take_along_axis(t_out, face_out[rows, None], axis=1)[:, 0]
        outside = ((along == 0) & (ahead < 0)).any(axis=1)
        enter[rows][outside] = np.nan
    return enter, leave, face_in, face_out


def convex_distances(normals, h, origin, direction, t_min, t_max):
    """Distance along each ray to the polyhedron (inf where missed or out of [t_min, t_max])."""
    enter, leave, _, _ = crossings(normals, h, origin, direction)
    return _first(enter, leave, t_min, t_max)


def _first(enter, leave, t_min, t_max):
    met = enter <= leave
    return RootMethod.nearest(np.where(met, enter, np.nan), np.where(met, leave, np.nan), t_min, t_max)


def hit_faces(normals, h, origin, direction, t):
    """The face each ray meets at its distance t: the entering plane where t = t_enter, else the
    leaving one (the same crossings, so any path that found t finds the same face)."""
    enter, _, face_in, face_out = crossings(normals, h, origin, direction)
    return np.where(t == enter, face_in, face_out)
