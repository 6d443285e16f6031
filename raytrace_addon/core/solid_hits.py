"""The solids' exact tests behind one interface, and their part of a hit record.

Two ways to decide a (ray, solid) pair, each with its distance and its normal:

- PLANES, the renderer's: a flat solid's plane equation and outline
  (core.polygons), a convex one's half-spaces (core.polyhedra);
- TRIANGLES, the reference's: every triangle of the mesh by Cramer's rule
  (core.triangles), the nearest one's normal (outward for a convex solid).

nearest_solids and any_solid are the definitions over every solid (a convex one
screened by its bounding sphere, which drops no pair that could meet; a flat one's
plane equation is as cheap as that screen and compacts to the rays in range itself); complete_scene_hits
fills position and normal of a record whose objects are spheres and solids
(solid s is object n_spheres + s). The normal of a solid's hit is found again
from the ray and its distance by the same test, so every path that found the
distance reports the same normal.
"""

import numpy as np

from . import vectors
from .hit import MISS
from .polygons import DENSE, facing_normal, flat_distances, shared_vector
from .polyhedra import convex_distances, hit_faces
from .solids import FLAT
from .spheres import complete_hits, may_meet
from .triangles import triangle_hits, triangle_normals

# How often the solids' code has run in this process (tests count it: a scene of spheres only runs none).
CALLS = {"solid": 0}


class PlaneTests:
    """The renderer's exact test of a solid: planes and outlines."""

    @staticmethod
    def distances(solids, s, origin, direction, t_min, t_max):
        CALLS["solid"] += 1
        normals, h = solids.planes(s)
        if solids.kind[s] == FLAT:
            return flat_distances(normals[0], h[0], solids.frame[s], solids.outline(s), origin, direction,
                                  t_min, t_max, solids.outline_winding(s))
        return convex_distances(normals, h, origin, direction, t_min, t_max)

    @staticmethod
    def normals(solids, s, origin, direction, t):
        normals, h = solids.planes(s)
        if solids.kind[s] == FLAT:
            return facing_normal(normals[0], direction, h[0], origin)
        return normals[hit_faces(normals, h, origin, direction, t)]


class TriangleTests:
    """The reference's exact test of a solid: every triangle by Cramer's rule."""

    @staticmethod
    def distances(solids, s, origin, direction, t_min, t_max):
        CALLS["solid"] += 1
        return triangle_hits(solids.triangles_of(s), origin, direction, t_min, t_max)[0]

    @staticmethod
    def normals(solids, s, origin, direction, t):
        triangles = solids.triangles_of(s)
        _, which = triangle_hits(triangles, origin, direction, t, t)
        normal = triangle_normals(triangles)[np.maximum(which, 0)]
        if solids.kind[s] == FLAT:
            return facing_normal(normal, direction)
        outward = vectors.dot(normal, triangles[np.maximum(which, 0), 0] - solids.centre[s]) >= 0
        return np.where(outward[:, None], normal, -normal)


PLANES, TRIANGLES = PlaneTests(), TriangleTests()


def solid_candidates(solids, s, origin, direction, rows):
    """The rows (of `rows`) whose rays (origin and direction (n, 3)) may meet solid s's bounding sphere."""
    near = may_meet(vectors.rows(origin, rows), vectors.rows(direction, rows), solids.centre[s], solids.radius[s],
                    np.float64)
    return rows[near]


def nearest_solids(solids, tests, rays, skip, found, first_index, screen=True, only=None):
    """Each ray's nearest solid (of `only`, indices into solids; all by default) where it is nearer
    than found.distance: into found.distance and found.object_index (solid s as object first_index + s)."""
    n = len(rays)
    origin = np.broadcast_to(np.asarray(rays.origin), (n, 3))
    direction = np.asarray(rays.direction)
    every = np.arange(n)
    for s in range(len(solids)) if only is None else only:
        rows = every if skip is None else every[skip != first_index + s]
        if screen and solids.kind[s] != FLAT:
            rows = solid_candidates(solids, s, origin, direction, rows)
        if len(rows) == 0:
            continue
        # Up to the nearest hit so far only: a hit beyond it changes nothing, and a flat solid
        # tests its outline on the rays whose plane lies nearer.
        t = _distances(solids, tests, s, rays, origin, direction, rows, np.minimum(rays.t_max, found.distance))
        closer = t < found.distance[rows]
        found.distance[rows[closer]] = t[closer]
        found.object_index[rows[closer]] = first_index + s
    return found


def _distances(solids, tests, s, rays, origin, direction, rows, t_max=None):
    """tests' distances to solid s of the rays `rows` (within [rays.t_min, t_max], rays.t_max by
    default; per ray of the batch); of most rays, found for every ray (each by the same arithmetic)
    rather than gathering them."""
    t_max = rays.t_max if t_max is None else t_max
    if len(rows) > DENSE * len(direction):
        t = tests.distances(solids, s, origin, direction, rays.t_min, t_max)
        return t if len(rows) == len(t) else t[rows]
    gather = _flat_rows if solids.kind[s] == FLAT else vectors.rows
    return tests.distances(solids, s, gather(origin, rows), gather(direction, rows), rays.t_min[rows], t_max[rows])


def _flat_rows(vectors_of_rays, rows):
    """vectors.rows, a vector shared by every ray (a camera's origin, a sun's direction) kept one,
    broadcast: a flat solid's arithmetic takes its product with the plane's normal once."""
    one = shared_vector(vectors_of_rays)
    return vectors.rows(vectors_of_rays, rows) if one is None else np.broadcast_to(one, (len(rows), 3))


def any_solid(solids, tests, rays, skip, casters, first_index, blocked, screen=True):
    """blocked |= meets one of the solids `casters` (indices into solids) within [t_min, t_max]."""
    n = len(rays)
    origin = np.broadcast_to(np.asarray(rays.origin), (n, 3))
    direction = np.asarray(rays.direction)
    for s in casters:
        rows = np.flatnonzero(~blocked if skip is None else ~blocked & (skip != first_index + s))
        if screen and len(rows) and solids.kind[s] != FLAT:
            rows = solid_candidates(solids, s, origin, direction, rows)
        if len(rows) == 0:
            continue
        t = _distances(solids, tests, s, rays, origin, direction, rows)
        blocked[rows[np.isfinite(t)]] = True
    return blocked


def complete_scene_hits(shapes, solids, tests, origin, direction, hit, offsets=None):
    """spheres.complete_hits for a record of spheres and solids (in place): the solids' rows by
    their own test's normal, the hit point o + t d as for spheres."""
    n_spheres = len(shapes)
    solid_rows = complete_solid_hits(solids, tests, origin, direction, hit, n_spheres)
    if len(solid_rows) == 0:
        return complete_hits(shapes, origin, direction, hit, offsets)
    if len(solid_rows) < len(hit):  # the spheres' rows too
        k = hit.object_index
        kept = k[solid_rows]
        k[solid_rows] = MISS
        complete_hits(shapes, origin, direction, hit, offsets)
        k[solid_rows] = kept
    return hit


def complete_solid_hits(solids, tests, origin, direction, hit, n_spheres):
    """Position o + t d and normal of the record's rows on solids (in place); returns those rows.
    Where they are most rows of a record of hits only, every row is filled (no gathers): the
    caller then fills the spheres' rows."""
    k = hit.object_index
    solid_rows = np.flatnonzero(k >= n_spheres)
    if len(solid_rows) == 0:
        return solid_rows
    every = len(solid_rows) > DENSE * len(hit) and not (k == MISS).any()
    rows = slice(None) if every else solid_rows
    origin = np.asarray(origin)
    if origin.ndim == 2 and origin.strides[0] == 0:  # rays from one point (a camera's): that point
        origin = origin[0]
    o = origin if origin.ndim == 1 or len(origin) != len(hit) or every else vectors.rows(origin, solid_rows)
    d = direction if every else vectors.rows(direction, solid_rows)
    t = hit.distance[rows]
    position = o + t[:, None] * d
    solid_of = k[rows] - n_spheres
    met = np.flatnonzero(np.bincount(k[solid_rows] - n_spheres, minlength=len(solids)))
    if every:
        hit.position[...] = position
    else:
        vectors.put_rows(hit.position, solid_rows, position)
    for s in met.tolist():
        # One solid met: its test on every row at once (rows on spheres are filled again later).
        mine = slice(None) if len(met) == 1 else np.flatnonzero(solid_of == s)
        o_s = o if np.ndim(o) == 1 else o[mine]
        normal = tests.normals(solids, s, o_s, d[mine], t[mine])
        if every and len(met) == 1:
            hit.normal[...] = normal
        else:
            vectors.put_rows(hit.normal, mine if every else solid_rows[mine], normal)
    return solid_rows
