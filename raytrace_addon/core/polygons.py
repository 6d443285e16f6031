"""A ray against a flat polygon: the plane equation, then the point-in-polygon test (FCG 4.4.3).

The plane n . x = h meets the ray e + t d at

    t = (h - n . e) / (n . d)

(no hit where n . d = 0: the ray runs along the plane). The hit point p is
then written in the plane's 2-D frame (origin o, axes u and v: x = (p - o) . u,
y = (p - o) . v) and tested against the mesh's outline by the even-odd rule: a
ray from p along +x crosses the outline's edges an odd number of times just
when p is inside. The outline is every edge that only one face uses, so a hole
(a Grid with faces deleted, a filled ring) is outside, and a polygon needs not
be convex.
"""

import numpy as np

from . import vectors
from .vectors import dot

# Above this fraction of the rays or points in play, a step runs on all of them (the same arithmetic
# for each element) rather than gathering the ones in play.
DENSE = 0.75

def shared_vector(a):
    """The one 3-vector of `a` when it is one (a 1-D array, or a broadcast one: a camera's origin, a
    sun's direction), else None."""
    a = np.asarray(a)
    if a.ndim == 1:
        return a
    return a[0] if len(a) and a.strides[0] == 0 else None


def plane_t(normal, h, origin, direction):
    """t = (h - n . e) / (n . d) for each ray (nan or inf where the ray runs along the plane); n . d
    once where every ray has one direction (the same number as for each)."""
    one = shared_vector(direction)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (h - dot(origin, normal)) / dot(direction if one is None else one, normal)


def frame_coordinates(frame, points):
    """(x, y) of points (n, 3) in a plane's frame (origin, u, v)."""
    relative = points - frame[0]
    return dot(relative, frame[1]), dot(relative, frame[2])


def inside_outline(edges, x, y, winding=None):
    """True where (x, y) lies inside the outline (E, 4: ax, ay, bx, by): by the even-odd rule, or
    with winding (E,) (solids.oriented_outline) by the nonzero rule: the crossed edges, each
    +winding where it rises from a to b and -winding where it falls, do not sum to 0. For faces that
    do not overlap the two agree; where faces overlap, the nonzero rule keeps what they cover.

    An edge is crossed when it straddles the line through the point (one end
    above, one not: each vertex counts on one side only, so a vertex is never
    counted twice) and meets that line right of the point. One edge at a time,
    over the points it straddles only (a horizontal edge straddles none).
    """
    count = np.zeros(len(x), dtype=np.int64)
    weights = np.ones(len(edges), dtype=np.int64) if winding is None else np.asarray(winding)
    for (ax, ay, bx, by), weight in zip(edges.tolist(), weights.tolist()):
        if ay == by:
            continue
        step = weight if by > ay else -weight
        straddles = (y < ay) != (y < by)
        rows = np.flatnonzero(straddles)
        if len(rows) > DENSE * len(x):  # most points (a ground plane's side): no gathers
            with np.errstate(invalid="ignore"):
                np.add(count, step, out=count, where=straddles & (x < ax + (y - ay) * (bx - ax) / (by - ay)))
            continue
        count[rows[x[rows] < ax + (y[rows] - ay) * (bx - ax) / (by - ay)]] += step
    return count % 2 == 1 if winding is None else count != 0


def flat_distances(normal, h, frame, edges, origin, direction, t_min, t_max, winding=None):
    """Distance along each ray to the polygon (inf where it is missed or out of [t_min, t_max]);
    winding: the outline's (inside_outline)."""
    n = len(direction)
    origin = np.asarray(origin)
    # Rays from one point (a camera's, a broadcast origin): that point once, the same arithmetic.
    start = shared_vector(origin)
    one_point = start is not None
    start = origin if start is None else start
    t = plane_t(normal, h, start, direction)
    t = np.broadcast_to(t, n)
    in_range = (t >= t_min) & (t <= t_max)
    rows = np.flatnonzero(in_range)
    out = np.full(n, np.inf)
    if len(rows) == 0:
        return out
    if len(rows) > DENSE * n:  # most rays (a ground plane's camera rays): every ray, no gathers
        with np.errstate(invalid="ignore"):
            points = (start if one_point else origin) + t[:, None] * direction
            in_range &= inside_outline(edges, *frame_coordinates(frame, points), winding)
        out[in_range] = t[in_range]
        return out
    in_range = rows
    t_in = t[in_range]
    points = (start if one_point else vectors.rows(origin, in_range)) + t_in[:, None] * vectors.rows(direction, in_range)
    met = inside_outline(edges, *frame_coordinates(frame, points), winding)
    out[in_range[met]] = t_in[met]
    return out


def facing_normal(normal, direction, h=None, origin=None):
    """The plane's normal (one, or one per ray) on the side each ray comes from (a flat shape is
    two-sided), stored column by column (core.vectors).

    Given the plane's h and one origin for every ray, for rays that met the plane (n . x = h) at
    t > 0 by plane_t: they come from the origin's side. t = (h - n . e) / (n . d) has the sign of
    both, so n . d > 0 just where h - n . e > 0, the number plane_t divided (unless it is 0)."""
    if h is not None and shared_vector(origin) is not None and np.ndim(normal) == 1:
        ahead = h - dot(shared_vector(origin), normal)
        if ahead != 0:
            return np.broadcast_to(-normal if ahead > 0 else normal, (len(direction), 3))
    away = dot(direction, normal) > 0
    if np.ndim(normal) > 1:
        return np.where(away[:, None], -normal, normal)
    # One plane: +-1 times each of its components, a column at a time (exactly n or -n; a 3-wide
    # where per ray is 4x slower).
    sign = 1.0 - 2.0 * away
    facing = vectors.empty(len(away))
    for column in range(3):
        np.multiply(sign, normal[column], out=facing[:, column])
    return facing
