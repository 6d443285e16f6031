"""The aggregate's paths for scenes with flat and convex solids (core.solids).

A scene's spheres keep every path of core.aggregate; the solids are added to
each answer, through their bounding spheres:

- camera rays: each solid is tested on the rays of its raster rectangle
  (camera.sphere_raster_bounds of its bounding sphere), the nearer of it and
  the spheres' answer kept;
- every other batch (rays to a sun, to a lamp, surface and general rays): the
  rays whose line passes within the bounding sphere (spheres.may_meet), and
  for shadow rays only those no sphere blocked already.

Each pair is decided by the solid's own exact test (solid_hits.PLANES), so the
paths give what the definitions in core.solid_hits give; tests hold them to
the reference's triangles (tests/core/test_solids.py). A scene without solids
never comes here (Aggregate keeps no SolidPaths then).
"""

from dataclasses import dataclass, fields

import numpy as np

from . import vectors
from .camera import CameraRays, sphere_raster_bounds
from .rays import Rays
from .hit import MISS, HitRecord
from .rays import SurfaceRays
from .solid_hits import PLANES, any_solid, complete_scene_hits, complete_solid_hits, nearest_solids


def sphere_part(rays, skip, n_spheres):
    """The rays and skip as the spheres' paths take them: a solid's index (skip, or the shape a
    surface ray runs inside) is no sphere's, so -1."""
    if skip is not None:
        skip = np.where(skip >= n_spheres, -1, skip)
    if isinstance(rays, SurfaceRays) and (rays.inside >= n_spheres).any():
        rays = SurfaceRays(rays.origin, rays.direction, rays.t_min, rays.t_max,
                           np.where(rays.inside >= n_spheres, -1, rays.inside))
    return rays, skip


@dataclass(frozen=True)
class _BlockOfRays(CameraRays):
    """A block whose rays are made already: rays(index) takes them from those."""

    made: Rays = None

    def rays(self, index=None):
        return self.made if index is None else _subset(self.made, index)


def _subset(rays, rows):
    """rays.subset(rows), rays from one point (a perspective camera's) kept so, as the spheres' camera
    path gives them."""
    origin = np.asarray(rays.origin)
    if origin.strides[0] != 0:
        return rays.subset(rows)
    return Rays(np.broadcast_to(origin[0], (len(rows), 3)), vectors.rows(rays.direction, rows), rays.t_min[rows],
                rays.t_max[rows])


class SolidPaths:
    """An aggregate's answers for spheres and solids together (aggregate.Aggregate makes one)."""

    def __init__(self, aggregate, solids, casts):
        self.aggregate, self.solids = aggregate, solids
        self.casters = np.flatnonzero(casts)
        self._bounds = {}

    @property
    def n_spheres(self):
        return len(self.aggregate.shapes)

    def hits_only(self, rays, skip):
        if isinstance(rays, CameraRays):
            if skip is not None:
                raise ValueError("camera rays skip no shape")
            return self._camera_hits(rays)
        n = len(rays)
        found = HitRecord.found(np.full(n, np.inf), np.full(n, MISS, dtype=np.int32))
        if self.n_spheres:
            self.aggregate._nearest_shapes(*sphere_part(rays, skip, self.n_spheres), found)
        nearest_solids(self.solids, PLANES, rays, skip, found, self.n_spheres)
        rows = np.flatnonzero(found.hit)
        hit_rays = rays.subset(rows)
        hits = HitRecord.found(found.distance[rows], found.object_index[rows])
        return rows, hit_rays, complete_scene_hits(self.aggregate.shapes, self.solids, PLANES,
                                                   np.asarray(hit_rays.origin), hit_rays.direction, hits)

    def occluded(self, rays, skip):
        n = len(rays)
        blocked = np.zeros(n, dtype=bool)
        if n == 0:
            return blocked
        if self.n_spheres and len(self.aggregate.casters):
            blocked = self.aggregate._sphere_occluded(*sphere_part(rays, skip, self.n_spheres))
        return any_solid(self.solids, PLANES, rays, skip, self.casters, self.n_spheres, blocked)

    def _solid_bounds(self, camera):
        key = id(camera)
        kept = self._bounds.get(key)
        if kept is None or kept[0] is not camera:
            kept = self._bounds[key] = (camera, sphere_raster_bounds(camera, self.solids.centre, self.solids.radius))
        return kept[1]

    def _camera_hits(self, batch):
        """The spheres' camera path, then each solid on its raster rectangle's rays."""
        n_spheres, size = self.n_spheres, len(batch)
        best, index = np.full(size, np.inf), np.full(size, MISS, dtype=np.int32)
        rectangles = [(s, r, c) for s, r, c in self.aggregate._rectangles(batch, self._solid_bounds(batch.camera))
                      if r.stop > r.start and c.stop > c.start]
        # The block's rays made once, for the solids and the spheres' path alike (the same numbers).
        every = batch.rays() if rectangles else None
        sphere_rows, sphere_hit = np.zeros(0, dtype=np.intp), None
        if n_spheres:
            sphere_rows, _, sphere_hit = self.aggregate._camera_hits(
                batch if every is None else _BlockOfRays(*(getattr(batch, f.name) for f in fields(batch)), every))
            best[sphere_rows], index[sphere_rows] = sphere_hit.distance, sphere_hit.object_index
        columns = batch.shape[1]
        for s, r, c in rectangles:
            # Each solid up to the nearest hit so far (as nearest_solids: the same answers, and a flat
            # solid tests its outline only where its plane is nearer).
            origin = np.broadcast_to(every.origin, (size, 3))
            if r.stop - r.start == batch.shape[0] and c.stop - c.start == columns:  # the whole block: no gathers
                t = PLANES.distances(self.solids, s, origin, every.direction, every.t_min,
                                     np.minimum(every.t_max, best))
                closer = np.flatnonzero(t < best)
                best[closer], index[closer] = t[closer], n_spheres + s
                continue
            flat = (np.arange(r.start, r.stop)[:, None] * columns + np.arange(c.start, c.stop)).ravel()
            t = PLANES.distances(self.solids, s, vectors.rows(origin, flat), vectors.rows(every.direction, flat),
                                 every.t_min[flat], np.minimum(every.t_max[flat], best[flat]))
            closer = t < best[flat]
            best[flat[closer]], index[flat[closer]] = t[closer], n_spheres + s
        rows = np.flatnonzero(index != MISS)
        rays = batch.rays(rows) if every is None else _subset(every, rows)
        hit = HitRecord.found(best[rows], index[rows])
        complete_solid_hits(self.solids, PLANES, np.asarray(rays.origin), rays.direction, hit, n_spheres)
        on_sphere = np.flatnonzero(hit.object_index < n_spheres)
        if len(on_sphere):
            # Still the spheres' hits: their point and normal as the spheres' path made them (all of
            # them, in order, where no solid came nearer).
            kept = len(on_sphere) == len(sphere_rows)
            at = None if kept else np.searchsorted(sphere_rows, rows[on_sphere])
            for made, into in ((sphere_hit.position, hit.position), (sphere_hit.normal, hit.normal)):
                vectors.put_rows(into, on_sphere, made if kept else vectors.rows(made, at))
        return rows, rays, hit
