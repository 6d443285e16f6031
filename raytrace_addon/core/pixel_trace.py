"""The pixel-centre rays of chosen pixels, traced on their own: what a sampled check needs.

A render traces every pixel; a check of a few thousand pixels (Verify with a ray budget)
needs only their centre rays' first hits. trace_pixels gives, for those pixels, the very
values a render's passes hold there (origin, direction, distance, object_index, position,
normal: core.film.FramePasses), because each ray is the render's own (camera.viewing_rays at
i + 0.5, j + 0.5, the pixel_uv of CameraRays) and the aggregate's paths all decide a (ray,
shape) pair by the same arithmetic (core.aggregate).
"""

from dataclasses import dataclass

import numpy as np

from .aggregate import Aggregate
from .camera import viewing_rays
from .hit import MISS, HitRecord
from .solid_hits import PLANES, complete_scene_hits


@dataclass
class PixelHits:
    """Per chosen pixel (flat index pixel = j nx + i): its centre ray and that ray's first hit."""

    pixels: np.ndarray
    origin: np.ndarray  # (n, 3)
    direction: np.ndarray  # (n, 3) unit
    distance: np.ndarray  # inf on a miss
    object_index: np.ndarray  # MISS on a miss
    position: np.ndarray  # nan on a miss
    normal: np.ndarray  # nan on a miss

    PASSES = ("origin", "direction", "distance", "object_index", "position", "normal")  # of_passes reads

    def __len__(self):
        return len(self.pixels)

    @classmethod
    def of_passes(cls, passes, pixels):
        """The same values taken from a whole render's passes (an object with (ny, nx[, 3]) arrays
        origin, direction, distance, object_index, position and normal)."""
        ny, nx = passes.distance.shape
        # Every pixel in order (an unsampled check): the passes' own arrays, not a 2,073,600-row copy
        # of each (1.2 s at 1920 x 1080).
        every = len(pixels) == nx * ny and np.array_equal(pixels, np.arange(nx * ny))

        def at(name, width=None):
            array = getattr(passes, name)
            if width:
                array = np.broadcast_to(array, (ny, nx, width)).reshape(-1, width)
            array = array.reshape(-1, *([width] if width else []))
            return np.ascontiguousarray(array if every else array[pixels])

        origin, direction = (at(name, 3).astype(np.float64, copy=False) for name in ("origin", "direction"))
        return cls(pixels, origin, direction, at("distance"), at("object_index"), at("position", 3), at("normal", 3))


def trace_pixels(camera, scene, settings, pixels, aggregate=None):
    """PixelHits of the flat pixel indices `pixels` of camera's raster (aggregate: one already
    built for the scene in the settings' root method and float type, else one is made)."""
    pixels = np.asarray(pixels, dtype=np.int64)
    if aggregate is None:
        aggregate = Aggregate(scene.shapes, settings.root_method, settings.dtype,
                              shadow_casters=scene.casts_shadow, solids=scene.solids)
    j, i = np.divmod(pixels, camera.nx)
    rays = viewing_rays(camera, i + 0.5, j + 0.5)
    n = len(pixels)
    origin = np.ascontiguousarray(np.broadcast_to(rays.origin, (n, 3)), dtype=np.float64)
    direction = np.ascontiguousarray(rays.direction, dtype=np.float64)
    found = aggregate.nearest_hit(rays)
    hit = HitRecord.empty(n)
    rows = np.flatnonzero(found.object_index != MISS)
    hit.distance[rows], hit.object_index[rows] = found.distance[rows], found.object_index[rows]
    # Position and normal as the render's passes make them from its record (core.film.FramePasses).
    record = HitRecord.found(found.distance[rows], found.object_index[rows])
    complete_scene_hits(scene.shapes, scene.solids, PLANES, origin[rows], direction[rows], record)
    hit.position[rows], hit.normal[rows] = record.position, record.normal
    return PixelHits(pixels, origin, direction, hit.distance, hit.object_index,
                     np.asarray(hit.position), np.asarray(hit.normal))
