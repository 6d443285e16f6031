"""General rays (any origins, any directions) against many shapes: packets.

A per-ray tree walk does not pay in numpy (facts measured here: a breadth-first
BVH walk costs about 10 us an incoherent ray, no faster than testing every
sphere at 488 spheres); coherence does. So the rays are sorted into packets
by where they go and where they start, each packet is bounded, the shapes are
culled once per packet, and each packet's rays are tested densely against its
few candidates:

1. Sort. Key: the direction's cube face and a DIRECTION_BINS x DIRECTION_BINS
   cell of it, then the origin's Morton code in the rays' bounding box. Runs of
   at most PACKET_RAYS consecutive rays of one direction cell are a packet.
2. Bound. A packet's origins lie in the ball (b, r) around their box; its
   directions within the cone of half-angle theta about their mean a; its
   rays end by t_far (their largest t_max).
3. Cull. A ray of the packet can meet the bounding sphere (c, R) of a shape
   only if the ray from b along the same direction meets (c, R + r) (the two
   rays stay within r of each other), so only if |c - b| <= R + r, or the
   angle between a and c - b is at most theta + asin((R + r) / |c - b|), and
   |c - b| - (R + r) <= t_far. This is one test per (packet, shape), in
   float64, widened by the rounding of the exact test in its float type. A
   huge sphere (a ground of radius 1000) is just a sphere here: every packet
   that looks towards it keeps it, and no box around it spoils the others.
4. Test. Every (ray, candidate) pair of a packet, in batches of at most
   MAX_PAIRS pairs (bounded memory), through spheres.own_shape_distances: the
   arithmetic of spheres.shape_distances element by element, so the nearest
   hit (smallest t, the lowest shape index on a tie) is exactly the one
   spheres.nearest_hit gives, and a shadow test exactly spheres.any_hit.
"""

import numpy as np

from .. import vectors
from ..spheres import own_shape_distances
from ..vectors import dot

PACKET_RAYS = 64
DIRECTION_BINS = 4
MAX_PAIRS = 1 << 17
MAX_CULL = 1 << 20  # (packet, shape) tests per culling batch
_MORTON_BITS = 10


def _spread_bits(x):
    """Interleave two zero bits after each of 10 bits (for a 3-D Morton code)."""
    x = x.astype(np.int64)
    x = (x | (x << 16)) & 0x030000FF
    x = (x | (x << 8)) & 0x0300F00F
    x = (x | (x << 4)) & 0x030C30C3
    x = (x | (x << 2)) & 0x09249249
    return x


def _direction_cell(direction):
    """Cube face (0..5) and cell on it of each unit direction, as one integer."""
    dx, dy, dz = direction[:, 0], direction[:, 1], direction[:, 2]
    ax, ay, az = np.abs(dx), np.abs(dy), np.abs(dz)
    x_major = (ax >= ay) & (ax >= az)
    y_major = ~x_major & (ay >= az)
    z_major = ~(x_major | y_major)
    face = np.where(x_major, 0, np.where(y_major, 2, 4)) + (
        np.where(x_major, dx, np.where(y_major, dy, dz)) < 0)
    major = np.where(x_major, ax, np.where(y_major, ay, az))
    s = np.where(x_major, dy, dx) / major
    t = np.where(z_major, dy, dz) / major
    bins = DIRECTION_BINS
    si = np.clip(((s + 1.0) * (0.5 * bins)).astype(np.int64), 0, bins - 1)
    ti = np.clip(((t + 1.0) * (0.5 * bins)).astype(np.int64), 0, bins - 1)
    return (face * bins + si) * bins + ti


def _origin_cell(origin):
    """Morton code of each origin in the origins' bounding box."""
    code = np.zeros(len(origin), dtype=np.int64)
    scale = (1 << _MORTON_BITS) - 1
    for axis in range(3):
        x = origin[:, axis]
        lo, hi = float(x.min()), float(x.max())
        q = np.zeros(len(x), dtype=np.int64) if not hi > lo else ((x - lo) * (scale / (hi - lo))).astype(np.int64)
        code |= _spread_bits(np.clip(q, 0, scale)) << axis
    return code


class Packets:
    """General rays sorted into bounded packets (see the module docstring)."""

    def __init__(self, rays):
        n = len(rays)
        self.rays = rays
        self.origin = np.broadcast_to(np.asarray(rays.origin), (n, 3))
        direction = np.asarray(rays.direction)
        key = (_direction_cell(direction) << (3 * _MORTON_BITS)) | _origin_cell(self.origin)
        self.order = np.argsort(key, kind="stable")
        sorted_key = key[self.order] >> (3 * _MORTON_BITS)
        # Packet starts: where the direction cell changes, and every PACKET_RAYS within a cell.
        cell_start = np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])
        cell_length = np.diff(np.r_[cell_start, n])
        per_cell = -(-cell_length // PACKET_RAYS)
        cell_of_packet = np.repeat(np.arange(len(cell_start)), per_cell)
        first_packet = np.cumsum(per_cell) - per_cell
        self.start = cell_start[cell_of_packet] + (np.arange(len(cell_of_packet)) - first_packet[cell_of_packet]) * PACKET_RAYS
        self.count = np.diff(np.r_[self.start, n])
        self.packet_of = np.repeat(np.arange(len(self.start)), self.count)  # per sorted ray
        self._bound(direction)

    def _bound(self, direction):
        start = self.start
        o = vectors.rows(self.origin, self.order)
        d = vectors.rows(direction, self.order)
        lo = np.column_stack([np.minimum.reduceat(o[:, i], start) for i in range(3)])
        hi = np.column_stack([np.maximum.reduceat(o[:, i], start) for i in range(3)])
        self.centre = 0.5 * (lo + hi)
        self.radius = 0.5 * vectors.norm(hi - lo)
        axis = np.column_stack([np.add.reduceat(d[:, i], start) for i in range(3)])
        length = vectors.norm(axis)
        ok = length > 0
        axis[ok] /= length[ok, None]
        axis[~ok] = (1.0, 0.0, 0.0)
        cos_spread = np.minimum.reduceat(dot(d, vectors.rows(axis, self.packet_of)), start)
        # A packet whose mean cancels has no cone: theta = pi keeps every shape.
        cos_spread[~ok] = -1.0
        self.axis = axis
        self.theta = np.arccos(np.clip(cos_spread, -1.0, 1.0)) + 1e-6
        self.t_far = np.maximum.reduceat(np.asarray(self.rays.t_max, dtype=np.float64)[self.order], start)
        self.origin_size = max(float(np.abs(o[:, i]).max()) for i in range(3))

    def candidates(self, shapes, eps, subset=None):
        """(packet, shape) pairs that can meet, packet by packet, shapes in ascending order.

        subset: the indices (ascending) of the only shapes to consider, or None for all.
        """
        centre, R = shapes.centre, shapes.radius
        if subset is not None:
            centre, R = centre[subset], R[subset]
        n_shapes = len(R)
        # Rounding of the exact test in its float type: a few eps of the coordinates beyond R.
        slack = 16.0 * eps * (vectors.norm(centre) + R + self.origin_size)
        packets, found = [], []
        step = max(1, MAX_CULL // max(1, n_shapes))
        for first in range(0, len(self.start), step):
            p = slice(first, first + step)
            v = centre[None, :, :] - self.centre[p, None, :]
            dist = np.sqrt(dot(v, v))
            reach = (R[None, :] + self.radius[p, None]) * (1.0 + 1e-6) + slack[None, :]
            with np.errstate(invalid="ignore", divide="ignore"):
                cos_va = dot(v, self.axis[p, None, :]) / dist
                sin_beta = np.minimum(1.0, reach / dist)
            cos_beta = np.sqrt(1.0 - sin_beta * sin_beta)
            theta = self.theta[p, None]
            sin_t, cos_t = np.sin(theta), np.cos(theta)
            # angle(a, v) <= theta + beta, written as cosines (theta + beta < pi when theta < pi/2).
            within = cos_va >= cos_t * cos_beta - sin_t * sin_beta - 1e-12
            within |= (theta >= 0.5 * np.pi) & (sin_beta >= sin_t)
            keep = ((dist <= reach) | within) & (dist - reach <= self.t_far[p, None])
            pk, sk = np.nonzero(keep)
            packets.append(pk + first)
            found.append(sk if subset is None else subset[sk])
        return np.concatenate(packets), np.concatenate(found)

    def pair_batches(self, shapes, eps, subset=None):
        """Batches of (ray index, shape index) pairs, rays in sorted order, at most MAX_PAIRS a batch.

        Within a batch the pairs of one ray are consecutive, its shapes ascending.
        """
        packet, shape = self.candidates(shapes, eps, subset)
        per_packet = np.bincount(packet, minlength=len(self.start))
        first_candidate = np.cumsum(per_packet) - per_packet
        per_ray = per_packet[self.packet_of]  # pairs of each sorted ray
        end = np.cumsum(per_ray)
        n = len(per_ray)
        first = 0
        while first < n:
            last = max(first + 1, int(np.searchsorted(end, end[first] - per_ray[first] + MAX_PAIRS, "right")))
            count = per_ray[first:last]
            ray_pos = np.repeat(np.arange(first, last), count)
            offset = np.arange(len(ray_pos)) - np.repeat(np.cumsum(count) - count, count)
            k = shape[first_candidate[self.packet_of[ray_pos]] + offset]
            yield self.order[ray_pos], k
            first = last


def pair_distances(shapes, rays, ray, k, method, dtype, skip):
    """Distance along ray[i] to shape k[i] (inf on a miss or where the ray skips that shape)."""
    o = vectors.rows(np.broadcast_to(np.asarray(rays.origin), (len(rays), 3)), ray)
    t = own_shape_distances(shapes, k, o, vectors.rows(np.asarray(rays.direction), ray),
                            rays.t_min[ray], rays.t_max[ray], method, dtype)
    if skip is not None:
        t[skip[ray] == k] = np.inf
    return t


def nearest(shapes, rays, method, dtype, skip, hit):
    """Fill hit.distance and hit.object_index with each ray's nearest shape (spheres.nearest_hit's rule)."""
    eps = float(np.finfo(dtype).eps)
    for ray, k in Packets(rays).pair_batches(shapes, eps):
        if len(ray) == 0:
            continue
        t = pair_distances(shapes, rays, ray, k, method, dtype, skip)
        # Pairs of one ray are consecutive: segment minima, then the first pair reaching it.
        starts = np.flatnonzero(np.r_[True, ray[1:] != ray[:-1]])
        best = np.minimum.reduceat(t, starts)
        owner = ray[starts]
        length = np.diff(np.r_[starts, len(ray)])
        at_best = np.flatnonzero((t == np.repeat(best, length)) & np.isfinite(t))
        first = at_best[np.r_[True, ray[at_best[1:]] != ray[at_best[:-1]]]] if len(at_best) else at_best
        met = np.isfinite(best)
        hit.distance[owner[met]] = best[met]
        hit.object_index[ray[first]] = k[first]
    return hit


def blocked(shapes, rays, method, dtype, skip, subset=None):
    """True for each ray that meets a shape (of subset) in its range (spheres.any_hit's rule)."""
    eps = float(np.finfo(dtype).eps)
    result = np.zeros(len(rays), dtype=bool)
    for ray, k in Packets(rays).pair_batches(shapes, eps, subset):
        if len(ray):
            t = pair_distances(shapes, rays, ray, k, method, dtype, skip)
            result[ray[np.isfinite(t)]] = True
    return result
