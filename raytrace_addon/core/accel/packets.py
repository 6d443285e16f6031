"""General rays (any origins, any directions) against many shapes: packets.

A per-ray tree walk does not pay in numpy (facts measured here: a breadth-first
BVH walk costs about 10 us an incoherent ray, no faster than testing every
sphere at 488 spheres); coherence does. So the rays are sorted into packets
by where they go and where they start, each packet is bounded, the shapes are
culled once per packet, and each packet's rays are tested densely against its
few candidates:

1. Sort. Key: the origin's coarse cell (ORIGIN_BITS of its Morton code per
   axis), the direction's cube face and a DIRECTION_BINS x DIRECTION_BINS cell
   of it, then the rest of the Morton code. Runs of at most PACKET_RAYS
   consecutive rays of one (origin cell, direction cell) are a packet.
2. Bound. A packet's origins lie in the ball (b, r) around their box; its
   directions within the cone of half-angle theta about their mean a; its
   rays end by t_far (their largest t_max).
3. Cull. A ray of the packet can meet the bounding sphere (c, R) of a shape
   only if the ray from b along the same direction meets (c, R + r) (the two
   rays stay within r of each other), so only if |c - b| <= R + r, or the
   angle between a and c - b is at most theta + asin((R + r) / |c - b|), and
   |c - b| - (R + r) <= t_far. This is one test per (packet, shape), in
   float64, widened by the rounding of the exact test in its float type,
   applied breadth-first to (packet, node) pairs down a BallTree of the shapes'
   bounding balls; t_far is cut where the packet's rays leave the tree's box.
   A huge sphere (a ground of radius 1000) stays out of the tree and is tested
   by every packet directly, so no node around it spoils the others.
4. Test. Every (ray, candidate) pair of a packet, in batches of at most
   MAX_PAIRS pairs (bounded memory), screened in float64 by the ray's distance
   from the centre, then through spheres.own_shape_distances (in float64 with
   robust roots, spheres.robust_roots_of_offset from the screen's own dot
   products): the arithmetic of spheres.shape_distances element by element, so the nearest
   hit (smallest t, the lowest shape index on a tie) is exactly the one
   spheres.nearest_hit gives, and a shadow test exactly spheres.any_hit.
"""

import numpy as np

from .. import vectors
from .. import margins
from ..spheres import ROBUST_ROOTS, may_meet_at_offset, own_shape_distances
from ..vectors import dot

PACKET_RAYS = 32
DIRECTION_BINS = 4
ORIGIN_BITS = 4  # bits per axis of the coarse origin cell that leads the sort key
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
        morton = _origin_cell(self.origin)
        fine_bits = 3 * (_MORTON_BITS - ORIGIN_BITS)
        coarse = morton >> fine_bits
        cell = (coarse << 12) | _direction_cell(direction)  # at most 6 * 32 * 32 direction cells
        key = (cell << fine_bits) | (morton & ((1 << fine_bits) - 1))
        self.order = np.argsort(key, kind="stable")
        sorted_key = key[self.order] >> fine_bits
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
        lo = np.stack([np.minimum.reduceat(o[:, i], start) for i in range(3)]).T
        hi = np.stack([np.maximum.reduceat(o[:, i], start) for i in range(3)]).T
        self.centre = 0.5 * (lo + hi)
        self.radius = 0.5 * vectors.norm(hi - lo)
        axis = np.stack([np.add.reduceat(d[:, i], start) for i in range(3)]).T
        length = vectors.norm(axis)
        ok = length > 0
        axis[ok] /= length[ok, None]
        axis[~ok] = (1.0, 0.0, 0.0)
        cos_spread = np.minimum.reduceat(dot(d, vectors.rows(axis, self.packet_of)), start)
        # A packet whose mean cancels has no cone: theta = pi keeps every shape.
        cos_spread[~ok] = -1.0
        self.axis = axis
        theta = np.minimum(np.arccos(np.clip(cos_spread, -1.0, 1.0)) + margins.ANGLE_PAD, np.pi)
        self.sin_theta, self.cos_theta = np.sin(theta), np.cos(theta)
        self.t_max = np.asarray(self.rays.t_max, dtype=np.float64)[self.order]
        self.t_far = np.maximum.reduceat(self.t_max, start)
        self.origin_size = max(float(np.abs(o[:, i]).max()) for i in range(3))
        self._o, self._d = o, d

    def t_far_in_box(self, lo, hi):
        """Per packet, the farthest any of its rays goes inside the box [lo, hi] (a convex box
        is left once): by then, or by t_max, every shape in the box is behind it."""
        o, d = self._o, self._d
        exit_t = self.t_max.copy()
        with np.errstate(divide="ignore", invalid="ignore"):
            for i in range(3):
                far = np.where(d[:, i] > 0, hi[i], lo[i]) - o[:, i]
                t = far / d[:, i]
                np.fmin(exit_t, np.where(d[:, i] == 0, np.inf, t), out=exit_t)
        return margins.tree_widened(np.maximum.reduceat(exit_t, self.start)) + margins.coordinate_margin(self.origin_size)

    def meets(self, packet, centre, R, slack, t_far):
        """Whether the rays of each packet can meet each ball (centre, R) before t_far: pairs, elementwise.

        With v = c - b, at angle phi from the axis a: the cone of half-angle theta
        about a from b comes within |v| sin(phi - theta) of c while phi - theta is
        at most 90 degrees (phi <= theta: c is inside it), and within |v| beyond.
        |v| sin(phi - theta) = |v x a| cos(theta) - (v . a) sin(theta) is at most
        that distance for every phi, so the test keeps every ball the cone comes
        within R + r of. |v x a| is sqrt(|v|^2 - (v . a)^2): its rounding, at most
        about 3e-8 |v| as it nears 0, is covered by a margin of 1e-7 |v|.
        """
        v = centre - vectors.rows(self.centre, packet)
        v_dot_v = dot(v, v)
        along = dot(v, vectors.rows(self.axis, packet))
        dist = np.sqrt(v_dot_v)
        across = np.sqrt(np.maximum(0.0, v_dot_v - along * along))
        reach = margins.packet_reach(R, self.radius[packet], slack, dist)
        gap = across * self.cos_theta[packet] - along * self.sin_theta[packet]
        return (gap <= reach) & (dist - reach <= t_far[packet])

    def candidates(self, tree, eps, allowed=None, method=ROBUST_ROOTS):
        """(packet, shape) pairs that can meet, packet by packet, shapes in ascending order.

        tree: the shapes' BallTree. allowed: a bool per shape, the only shapes to consider, or None.
        """
        slack = culling_slack(eps, tree.size, self.origin_size, method, tree.condition)
        n_packets = len(self.start)
        found = []
        step = max(1, MAX_CULL // max(1, len(tree.top)))
        for first in range(0, n_packets, step):
            packets = np.arange(first, min(first + step, n_packets))
            found.append(tree.cull(self, packets, slack))
        packet = np.concatenate([f[0] for f in found])
        shape = np.concatenate([f[1] for f in found])
        if allowed is not None:
            keep = allowed[shape]
            packet, shape = packet[keep], shape[keep]
        order = np.argsort(packet * np.int64(tree.n_shapes) + shape, kind="stable")
        return packet[order], shape[order]

    def pair_batches(self, tree, eps, allowed=None, method=ROBUST_ROOTS):
        """Batches of (ray index, shape index) pairs, rays in sorted order, at most MAX_PAIRS a batch.

        Within a batch the pairs of one ray are consecutive, its shapes ascending.
        """
        packet, shape = self.candidates(tree, eps, allowed, method)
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


def culling_slack(eps, size, origin_size, method=ROBUST_ROOTS, condition=1.0):
    """How far beyond a bounding ball the exact test in its float type may still report a hit
    (RootMethod.rounding_slack; size: the shapes' coordinates, origin_size: the rays', condition:
    the largest cond(M) of the shapes)."""
    return float(method.rounding_slack(eps, size + origin_size, condition))


def pair_distances(shapes, rays, ray, k, method, dtype, skip):
    """Distance along ray[i] to shape k[i] (inf on a miss or where the ray skips that shape).

    A ray leaving a shape has it among its packet's candidates: such pairs are
    dropped before any arithmetic. spheres.may_meet screens the others (an
    ellipsoid's pairs all go on); the rest go to the exact test,
    spheres.own_shape_distances. In float64 with robust roots the screen's
    f = o - c, f.d and f.f are the roots' own (spheres.robust_roots_of_offset),
    so a sphere's pair computes them once, and a pair whose ray starts outside
    the sphere and moves away from it is a miss without its roots (see below).
    """
    if skip is not None:
        kept = np.flatnonzero(skip[ray] != k)
        if len(kept) < len(k):
            t = np.full(len(k), np.inf)
            t[kept] = pair_distances(shapes, rays, ray[kept], k[kept], method, dtype, None)
            return t
    o = vectors.rows(np.broadcast_to(np.asarray(rays.origin), (len(rays), 3)), ray)
    d = vectors.rows(np.asarray(rays.direction), ray)
    f = o - vectors.rows(shapes.centre, k)
    f_dot_d, f_dot_f = dot(f, d), dot(f, f)
    R = shapes.radius[k]
    sphere = shapes.is_sphere[k]
    t = np.full(len(k), np.inf)
    rows = np.flatnonzero(may_meet_at_offset(f_dot_f, f_dot_d, R, dtype) | ~sphere)
    if len(rows) == 0:
        return t
    if method.geometric and np.dtype(dtype) == np.float64:
        spheres, rows = rows[sphere[rows]], rows[~sphere[rows]]
        t_min = rays.t_min[ray[spheres]]
        # b' = f.d > 0 and |f| > R as the roots compute them: q < 0, c > 0, so both roots c / q and
        # q / a are negative, and a miss for t_min >= 0 (the ground, for most rays going up).
        ahead = np.flatnonzero((f_dot_d[spheres] <= 0) | (np.sqrt(f_dot_f[spheres]) <= R[spheres]) | (t_min < 0))
        spheres, t_min = spheres[ahead], t_min[ahead]
        d_s = vectors.rows(d, spheres)
        t_near, t_far = method.roots_of_offset(vectors.rows(f, spheres), d_s, dot(d_s, d_s), f_dot_d[spheres],
                                               f_dot_f[spheres], R[spheres])
        t[spheres] = method.nearest(t_near, t_far, t_min, rays.t_max[ray[spheres]])
    if len(rows):
        t[rows] = own_shape_distances(shapes, k[rows], vectors.rows(o, rows), vectors.rows(d, rows),
                                      rays.t_min[ray[rows]], rays.t_max[ray[rows]], method, dtype)
    return t


def every_pair(n_rays, shapes):
    """One batch of every (ray, shape) pair, ray by ray, shapes ascending: for a few rays, no packets."""
    shapes = np.asarray(shapes)
    yield np.repeat(np.arange(n_rays), len(shapes)), np.tile(shapes, n_rays)


def nearest(tree, rays, method, dtype, skip, hit, dense=False):
    """Fill hit.distance and hit.object_index with each ray's nearest shape (spheres.nearest_hit's rule).

    dense: pair every ray with every shape instead of sorting the rays into packets.
    """
    eps = float(np.finfo(dtype).eps)
    shapes = tree.shapes
    batches = (every_pair(len(rays), np.arange(len(shapes))) if dense
               else Packets(rays).pair_batches(tree, eps, method=method))
    for ray, k in batches:
        if len(ray) == 0:
            continue
        owner, best, best_k = nearest_of_pairs(ray, k, pair_distances(shapes, rays, ray, k, method, dtype, skip))
        hit.distance[owner] = best
        hit.object_index[owner] = best_k
    return hit


def nearest_of_pairs(ray, k, t):
    """(ray, smallest t, the lowest shape at it) for each ray with a finite t among its pairs.

    The pairs of one ray are consecutive, its shapes ascending (spheres.nearest_hit's tie rule).
    """
    starts = np.flatnonzero(np.r_[True, ray[1:] != ray[:-1]])
    best = np.minimum.reduceat(t, starts)
    length = np.diff(np.r_[starts, len(ray)])
    at_best = np.flatnonzero((t == np.repeat(best, length)) & np.isfinite(t))
    first = at_best[np.r_[True, ray[at_best[1:]] != ray[at_best[:-1]]]] if len(at_best) else at_best
    met = np.isfinite(best)
    return ray[starts][met], best[met], k[first]


def blocked(tree, rays, method, dtype, skip, allowed=None, dense=False):
    """True for each ray that meets a shape (an allowed one) in its range (spheres.any_hit's rule)."""
    eps = float(np.finfo(dtype).eps)
    shapes = tree.shapes
    result = np.zeros(len(rays), dtype=bool)
    if dense:
        batches = every_pair(len(rays), np.arange(len(shapes)) if allowed is None else np.flatnonzero(allowed))
    else:
        batches = Packets(rays).pair_batches(tree, eps, allowed, method)
    for ray, k in batches:
        if len(ray):
            t = pair_distances(shapes, rays, ray, k, method, dtype, skip)
            result[ray[np.isfinite(t)]] = True
    return result


class BallTree:
    """The shapes' bounding balls in a tree of BRANCHING children a node, built bottom up.

    Leaves are the shapes in the Morton order of their centres; each node's
    ball holds its children's. A huge shape (radius above HUGE_RADIUS times
    the median: a ground sphere of radius 1000 among balls of 0.2) stays out
    of the tree, or it would swell every node above it; each packet tests it
    directly. Packets are culled breadth-first as (packet, node) pairs: few
    packets, few levels, so a handful of array passes.
    """

    BRANCHING = 4
    HUGE_RADIUS = 16.0

    def __init__(self, shapes):
        self.shapes = shapes
        self.n_shapes = n = len(shapes)
        centre, R = shapes.centre, shapes.radius
        self.size = float(vectors.norm(centre).max() + R.max()) if n else 0.0
        self.condition = float(shapes.condition.max()) if n else 1.0  # the roundings' worst ellipsoid
        huge = R > self.HUGE_RADIUS * np.median(R) if n else np.zeros(0, dtype=bool)
        self.huge = np.flatnonzero(huge)
        leaves = np.flatnonzero(~huge)
        if len(leaves):
            leaves = leaves[np.argsort(_origin_cell(centre[leaves]), kind="stable")]
        self.leaves = leaves
        # The box of the tree's balls, widened by their rounding: a ray that has left it meets none of them.
        c, r = centre[leaves], R[leaves]
        margin = margins.coordinate_margin(self.size)
        self.box_lo = np.array([(c[:, i] - r).min() for i in range(3)]) - margin if len(leaves) else None
        self.box_hi = np.array([(c[:, i] + r).max() for i in range(3)]) + margin if len(leaves) else None
        # levels[0] is the top; each: (centre, radius, nodes below); node i's children are the nodes
        # (or, below the last level, the leaves) i B .. i B + B - 1 below it, B = BRANCHING.
        self.levels = []
        while len(c) > self.BRANCHING:
            first = np.arange(0, len(c), self.BRANCHING)
            count = np.diff(np.r_[first, len(c)])
            lo = np.stack([np.minimum.reduceat(c[:, i] - r, first) for i in range(3)]).T
            hi = np.stack([np.maximum.reduceat(c[:, i] + r, first) for i in range(3)]).T
            node_c = 0.5 * (lo + hi)
            gap = vectors.norm(c - np.repeat(node_c, count, axis=0)) + r
            node_r = margins.tree_widened(np.maximum.reduceat(gap, first))
            self.levels.insert(0, (node_c, node_r, len(c)))
            c, r = node_c, node_r
        self.top = np.arange(len(c))

    def cull(self, packets_, packet, slack):
        """(packet, shape) pairs of these packets whose balls meet, unsorted."""
        centre, R = self.shapes.centre, self.shapes.radius
        pk = np.repeat(packet, len(self.top))
        node = np.tile(self.top, len(packet))
        t_far = packets_.t_far_in_box(self.box_lo, self.box_hi) if len(self.leaves) else packets_.t_far
        branching = self.BRANCHING
        for node_c, node_r, below in self.levels:
            keep = packets_.meets(pk, vectors.rows(node_c, node), node_r[node], slack, t_far)
            pk, node = pk[keep], node[keep]
            pk = np.repeat(pk, branching)
            node = (node[:, None] * branching + np.arange(branching)).ravel()
            if below % branching:  # the level's last node has fewer children
                real = node < below
                pk, node = pk[real], node[real]
        shape = self.leaves[node]
        keep = packets_.meets(pk, vectors.rows(centre, shape), R[shape], slack, t_far)
        pk, shape = pk[keep], shape[keep]
        if len(self.huge):
            huge_pk = np.repeat(packet, len(self.huge))
            huge = np.tile(self.huge, len(packet))
            keep = packets_.meets(huge_pk, vectors.rows(centre, huge), R[huge], slack, packets_.t_far)
            pk, shape = np.concatenate((pk, huge_pk[keep])), np.concatenate((shape, huge[keep]))
        return pk, shape
