"""Rays inside a convex shape: its far side, and only the shapes that overlap it.

A ray that starts on a convex shape's surface heading into it (a refraction
into glass, a reflection inside it) runs inside that shape up to its far side.
Every point it passes before then lies in the shape's bounding ball, so the
only shapes it can meet first are those whose bounding balls meet that ball:
its neighbours (the ground a small ball rests on, a ball poking into another).
Such a ray costs the pair tests of its own shape and of its neighbours: no
packets, no culling. In the One Weekend rebuild every segment inside a glass
ball is such a ray.

Exact: each pair is decided by packets.pair_distances (the arithmetic of
spheres.shape_distances), and the nearest is the smallest distance, the lowest
shape index on a tie, as spheres.nearest_hit picks. A ray is taken only if its
own shape's distance is finite and both ends of the segment up to it lie in
the own ball within the culling's slack; any other ray (one grazing its own
shape, or starting off its surface) is left to the general path.
"""

import numpy as np

from .. import margins, vectors
from ..vectors import dot
from ..spheres import ROBUST_ROOTS
from .packets import culling_slack, nearest_of_pairs, pair_distances


class Neighbourhoods:
    """Per shape, itself and the shapes whose bounding balls come within 2 slack of its own, ascending.

    Found for a shape when a ray first runs inside it (one pass over all
    shapes), then kept. Two tile threads may find the same list at once: the
    same list, and a dict stores either whole.
    """

    def __init__(self, shapes, dtype, method=ROBUST_ROOTS):
        self.shapes = shapes
        n = len(shapes)
        self.size = float(vectors.norm(shapes.centre).max() + shapes.radius.max()) if n else 0.0
        # An origin the check accepts lies within a radius and a slack of a centre: inside `size`, plus slack.
        self.slack = culling_slack(float(np.finfo(dtype).eps), self.size, self.size + 1.0, method,
                                   float(shapes.condition.max()) if n else 1.0)
        self._lists = {}

    def lists(self, seeds):
        """The neighbourhood of each shape in `seeds` (distinct indices), as a list of arrays."""
        missing = [s for s in seeds.tolist() if s not in self._lists]
        if missing:
            centre, R = self.shapes.centre, self.shapes.radius
            for s in missing:
                gap = vectors.norm(centre - centre[s])
                self._lists[s] = np.flatnonzero(gap <= margins.tree_widened(R + R[s]) + 2.0 * self.slack)
        return [self._lists[s] for s in seeds.tolist()]


def nearest(neighbourhoods, rays, method, dtype, skip, hit):
    """Fill hit.distance and hit.object_index of the rays that run inside their shape (rays.inside);
    return the indices of the other rays, for the general path."""
    shapes = neighbourhoods.shapes
    rows = np.flatnonzero(rays.inside >= 0)
    if len(rows) == 0:
        return np.arange(len(rays))
    own = rays.inside[rows]
    t_own = pair_distances(shapes, rays, rows, own, method, dtype, skip)
    found = np.flatnonzero(np.isfinite(t_own))
    rows, own, t_own = rows[found], own[found], t_own[found]
    # Both ends of the segment [t_min, t_own] in the own ball: then all of it is (a ball is convex).
    o = vectors.rows(np.broadcast_to(np.asarray(rays.origin), (len(rays), 3)), rows)
    d = vectors.rows(np.asarray(rays.direction), rows)
    centre = vectors.rows(shapes.centre, own)
    reach = margins.tree_widened(shapes.radius[own]) + neighbourhoods.slack
    reach2 = reach * reach
    start = o + np.asarray(rays.t_min)[rows][:, None] * d - centre
    end = o + t_own[:, None] * d - centre
    inside = np.flatnonzero((dot(start, start) <= reach2) & (dot(end, end) <= reach2))
    rows, own, t_own = rows[inside], own[inside], t_own[inside]
    if len(rows):
        seeds, which = np.unique(own, return_inverse=True)
        lists = neighbourhoods.lists(seeds)
        per_seed = np.array([len(members) for members in lists])
        first_of_seed = np.cumsum(per_seed) - per_seed
        members = np.concatenate(lists)
        count = per_seed[which]
        ray = np.repeat(np.arange(len(rows)), count)
        offset = np.arange(len(ray)) - np.repeat(np.cumsum(count) - count, count)
        k = members[np.repeat(first_of_seed[which], count) + offset]
        # The own pair is decided already (one a ray, in ray order); the neighbours' pairs now.
        is_own = k == own[ray]
        t = np.empty(len(k))
        t[is_own] = t_own
        others = np.flatnonzero(~is_own)
        t[others] = pair_distances(shapes, rays, rows[ray[others]], k[others], method, dtype, skip)
        owner, best, best_k = nearest_of_pairs(ray, k, t)
        hit.distance[rows[owner]] = best
        hit.object_index[rows[owner]] = best_k
    left = np.ones(len(rays), dtype=bool)
    left[rows] = False
    return np.flatnonzero(left)
