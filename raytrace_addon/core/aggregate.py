"""The scene's shapes behind two questions, for every kind of ray.

    aggregate = Aggregate(shapes, method=ROBUST_ROOTS, dtype=np.float64)
    hit = aggregate.nearest_hit(rays, skip=None)      # HitRecord, one row per ray
    rows, hit_rays, hits = aggregate.hits_only(rays)   # only the rays that hit, and their record
    blocked = aggregate.occluded(rays, skip=None)      # bool per ray: meets a shape in [t_min, t_max]

rays is a typed batch (core.rays, core.camera.CameraRays); its type, not a
flag, decides how it is traced:

| batch                    | nearest_hit                          | occluded                         |
|--------------------------|--------------------------------------|----------------------------------|
| CameraRays (perspective) | separable grid (accel.camera_grid)   | -                                |
| CameraRays (orthographic)| each shape on its raster rectangle   | -                                |
| ParallelRays (a sun)     | packets                              | plane cells (accel.light_cells)  |
| RaysToPoint (a lamp)     | packets                              | cells seen from the point        |
| SurfaceRays              | inside a shape: its neighbours       | packets                          |
|                          | (accel.inside); the others: packets  |                                  |
| Rays (general)           | packets (accel.packets)              | packets                          |

skip: per ray, a shape index the ray ignores (the convex shape a secondary ray
leaves), or -1; None for none. shadow_casters: which shapes block shadow rays
(an object's shadow visibility); occluded() asks only those.

Every path gives exactly what the definitions in core.spheres give
(spheres.nearest_hit, spheres.any_hit: every shape against every ray): the
paths only decide which (ray, shape) pairs to test, and each pair is decided
by the same arithmetic. Tests hold each path to the definitions
(tests/core/test_fast_paths.py, test_aggregate.py). Shapes join the aggregate
through their bounding spheres (centre, radius), which is all the culling
uses; the exact test of a pair is the shape's own (a sphere's roots, an
ellipsoid's in its unit-sphere space).

solids: the scene's flat and convex meshes (core.solids), objects
len(shapes) + s; with any, core.solid_paths adds them to every answer, and
without, none of its code runs.
"""

import threading

import numpy as np

from . import vectors
from .accel import camera_grid, inside, light_cells, packets
from .camera import CameraRays, sphere_raster_bounds
from .hit import MISS, HitRecord
from .rays import ParallelRays, RaysToPoint, SurfaceRays
from .solid_paths import SolidPaths
from .spheres import ROBUST_ROOTS, candidates_in_sweep, complete_hits, nearest_shapes, shape_distances

# Up to this many shapes, testing every shape in turn for nearest hits costs less than sorting
# rays into packets (docs/speed.md, "Two thresholds keep small cases cheap").
BRUTE_FORCE_SHAPES = 32
# Up to this many (ray, shape) pairs, all pairs go through the pair test at once, no packets
# (a few deep glass rays among hundreds of shapes).
DENSE_PAIRS = 1 << 15


class Aggregate:
    """All shapes of a scene, traced in one float type by one root method."""

    def __init__(self, shapes, method=ROBUST_ROOTS, dtype=np.float64, shadow_casters=None, solids=None):
        self.shapes = shapes
        self.method = method
        self.dtype = dtype
        n_solids = 0 if solids is None else len(solids)
        casts = (np.ones(len(shapes) + n_solids, dtype=bool) if shadow_casters is None
                 else np.asarray(shadow_casters, dtype=bool))
        self.solid_paths = SolidPaths(self, solids, casts[len(shapes):]) if n_solids else None
        casts = casts[:len(shapes)]
        self.casters = np.flatnonzero(casts)
        self.all_cast = bool(casts.all())
        self._casts = casts
        self._tree = None
        self._neighbourhoods = None
        self._views = {}
        self._lock = threading.Lock()

    def __len__(self):
        return len(self.shapes)

    @property
    def tree(self):
        """The shapes' BallTree, built on first use (two tile threads may both build it: the same tree)."""
        if self._tree is None:
            self._tree = packets.BallTree(self.shapes)
        return self._tree

    @property
    def neighbourhoods(self):
        """The shapes' overlapping neighbours (accel.inside), found as rays run inside shapes."""
        if self._neighbourhoods is None:
            self._neighbourhoods = inside.Neighbourhoods(self.shapes, self.dtype, self.method)
        return self._neighbourhoods

    # --- nearest hit --------------------------------------------------------

    def nearest_hit(self, rays, skip=None):
        """The nearest hit of every ray of the batch (a HitRecord in the batch's ray order)."""
        rows, _, hits = self.hits_only(rays, skip)
        return HitRecord.of_rows(len(rays), rows, hits)

    def hits_only(self, rays, skip=None):
        """(rows, rays, hits): the indices of the rays that hit something, their Rays and HitRecord.

        For camera rays only the rays that hit are ever built; for the others only
        the hits get a position and a normal.
        """
        if self.solid_paths is not None:
            return self.solid_paths.hits_only(rays, skip)
        return self._sphere_hits_only(rays, skip)

    def _sphere_hits_only(self, rays, skip):
        if isinstance(rays, CameraRays):
            if skip is not None:
                raise ValueError("camera rays skip no shape")
            return self._camera_hits(rays)
        found = HitRecord.found(np.full(len(rays), np.inf), np.full(len(rays), MISS, dtype=np.int32))
        self._nearest_shapes(rays, skip, found)
        rows = np.flatnonzero(found.hit)
        hit_rays = rays.subset(rows)
        hits = HitRecord.found(found.distance[rows], found.object_index[rows])
        return rows, hit_rays, complete_hits(self.shapes, np.asarray(hit_rays.origin), hit_rays.direction, hits)

    def _nearest_shapes(self, rays, skip, hit):
        """Each ray's nearest distance and shape into hit.distance and hit.object_index."""
        if len(rays) == 0 or len(self.shapes) == 0:
            return
        if len(self.shapes) <= BRUTE_FORCE_SHAPES:
            nearest_shapes(self.shapes, rays, self.method, self.dtype, skip, hit)
            return
        rest = None
        if isinstance(rays, SurfaceRays):
            rest = inside.nearest(self.neighbourhoods, rays, self.method, self.dtype, skip, hit)
        if rest is None or len(rest) == len(rays):
            self._general_nearest(rays, skip, hit)
        elif len(rest):
            part = HitRecord.found(np.full(len(rest), np.inf), np.full(len(rest), MISS, dtype=np.int32))
            self._general_nearest(rays.subset(rest), None if skip is None else skip[rest], part)
            hit.distance[rest], hit.object_index[rest] = part.distance, part.object_index

    def _general_nearest(self, rays, skip, hit):
        """Distance and shape of each ray's nearest hit into `hit`: packets, or every pair for a few rays."""
        packets.nearest(self.tree, rays, self.method, self.dtype, skip, hit,
                        dense=len(rays) * len(self.shapes) <= DENSE_PAIRS)

    # --- shadows ------------------------------------------------------------

    def occluded(self, rays, skip=None):
        """True for each ray that meets a shape within [t_min, t_max] (a shadow ray's question)."""
        if isinstance(rays, CameraRays):
            raise TypeError("occluded() answers for shadow rays, not camera rays")
        if self.solid_paths is not None:
            return self.solid_paths.occluded(rays, skip)
        return self._sphere_occluded(rays, skip)

    def _sphere_occluded(self, rays, skip):
        n = len(rays)
        if n == 0 or len(self.casters) == 0:
            return np.zeros(n, dtype=bool)
        if isinstance(rays, (ParallelRays, RaysToPoint)):
            return self._light_occluded(rays, skip)
        # General shadow rays (to points sampled on lights) go to packets however few the casters:
        # short and coherent, they cull well (docs/speed.md, the sweep's soft lights).
        return packets.blocked(self.tree, rays, self.method, self.dtype, skip, None if self.all_cast else self._casts,
                               dense=n * len(self.casters) <= DENSE_PAIRS)

    def _light_occluded(self, rays, skip):
        """Shadow rays of one light: the shapes the rays' sweep can reach, all at once."""
        shapes = self.shapes
        points = np.asarray(rays.origin)
        if isinstance(rays, ParallelRays):
            candidates = candidates_in_sweep(shapes, points, direction=rays.shared_direction)
            bundle = light_cells.ParallelBundle.of(rays, self.dtype)
        else:
            candidates = candidates_in_sweep(shapes, points, towards_point=rays.point)
            bundle = light_cells.ConvergingBundle(rays, rays.point, self.dtype)
        candidates = np.intersect1d(candidates, self.casters, assume_unique=True)
        blocked = np.zeros(len(rays), dtype=bool)
        if len(candidates):  # spheres and ellipsoids (through their bounding spheres) alike
            bundle.block(shapes, candidates, self.method, skip, blocked)
        return blocked

    # --- camera rays --------------------------------------------------------

    def _view(self, camera):
        """Per-camera constants: each shape's raster rectangle, and the grid's per-shape terms."""
        key = id(camera)
        with self._lock:
            view = self._views.get(key)
            if view is None or view[0] is not camera:
                bounds = sphere_raster_bounds(camera, self.shapes.centre, self.shapes.radius)
                frames = (camera_grid.SphereFrames(camera, self.shapes, self.method, self.dtype)
                          if camera.is_perspective else None)
                view = (camera, bounds, frames)
                self._views[key] = view
        return view[1], view[2]

    def _rectangles(self, batch, bounds):
        """(shape, grid rows, grid columns) of each shape's raster rectangle within the block."""
        b, per_axis = bounds, batch.k  # samples per pixel along each axis
        overlap = np.flatnonzero((b[:, 0] < batch.i1) & (b[:, 1] > batch.i0)
                                 & (b[:, 2] < batch.j1) & (b[:, 3] > batch.j0))
        # Clipped to the block as arrays, then plain ints: per shape, Python work only to yield
        # (numpy ints clipped one by one cost more than tracing the block: docs/speed.md).
        b = b[overlap]
        r0 = (np.maximum(b[:, 2], batch.j0) - batch.j0) * per_axis
        r1 = (np.minimum(b[:, 3], batch.j1) - batch.j0) * per_axis
        c0 = (np.maximum(b[:, 0], batch.i0) - batch.i0) * per_axis
        c1 = (np.minimum(b[:, 1], batch.i1) - batch.i0) * per_axis
        for s, *ends in zip(overlap.tolist(), r0.tolist(), r1.tolist(), c0.tolist(), c1.tolist()):
            yield s, slice(ends[0], ends[1]), slice(ends[2], ends[3])

    def _camera_hits(self, batch):
        camera, shapes = batch.camera, self.shapes
        bounds, frames = self._view(camera)
        rectangles = self._rectangles(batch, bounds)
        if frames is not None:
            # The grid decides each ray's shape; its distance is the per-ray formula's.
            _, index = camera_grid.grid_hits(camera, shapes, frames, batch.U, batch.V, rectangles)
            rows = np.flatnonzero(index.ravel() != MISS)
            rays = batch.rays(rows)
            k = index.ravel()[rows]
            t = camera_grid.hit_distances(frames, shapes, k, rays)
            met = np.isfinite(t)
            if not met.all():
                # A silhouette ray the grid counted as a hit on a shape and the per-ray formula not
                # may meet what lies behind it: the general path traces it again.
                again = rows[~met]
                found = HitRecord.found(np.full(len(again), np.inf), np.full(len(again), MISS, dtype=np.int32))
                self._nearest_shapes(batch.rays(again), None, found)
                behind = np.flatnonzero(found.hit)
                rows, k, t = (np.r_[rows[met], again[behind]], np.r_[k[met], found.object_index[behind]],
                              np.r_[t[met], found.distance[behind]])
                order = np.argsort(rows, kind="stable")
                rows, k, t = rows[order], k[order], t[order]
                rays = batch.rays(rows)
            offsets = vectors.rows(frames.offset, k)  # e - c of each ray's sphere, as complete_hits takes it
        else:
            rays = batch.rays()
            grid = batch.shape
            origin, direction = rays.origin.reshape(grid + (3,)), rays.direction.reshape(grid + (3,))
            t_min, t_max = rays.t_min.reshape(grid), rays.t_max.reshape(grid)
            best = np.full(grid, np.inf)
            index = np.full(grid, MISS, dtype=np.int32)
            for s, r, c in rectangles:
                t = shape_distances(shapes, s, origin[r, c], direction[r, c], t_min[r, c], t_max[r, c],
                                    self.method, self.dtype)
                best_view, index_view = best[r, c], index[r, c]
                closer = t < best_view
                best_view[closer] = t[closer]
                index_view[closer] = s
            rows = np.flatnonzero(index.ravel() != MISS)
            rays = rays.subset(rows)
            t, k = best.ravel()[rows], index.ravel()[rows]
            offsets = None
        hit = HitRecord.found(t, k)
        complete_hits(shapes, np.asarray(rays.origin), rays.direction, hit, offsets)
        return rows, rays, hit
