"""Batches of rays, typed by what they share: the type decides how the aggregate traces them.

- Rays: general rays, any origins and directions.
- SurfaceRays: general rays leaving points on shapes (reflected and refracted
  rays), each knowing the convex shape it travels inside, if any.
- RaysToPoint: rays from points towards one point, t_max the distance to it
  (the shadow rays of a point or spot light).
- ParallelRays: rays sharing one direction, unbounded (a sun's shadow rays).
- camera.CameraRays: a block of a camera's viewing rays on their sample grid.

Every batch has per-ray unit directions and a distance range [t_min, t_max],
so every distance downstream is in world units.
"""

from dataclasses import dataclass

import numpy as np

from . import vectors


@dataclass
class Rays:
    """A batch of general rays."""

    origin: np.ndarray  # (n, 3), or one point broadcast
    direction: np.ndarray  # (n, 3), unit length
    t_min: np.ndarray  # (n,)
    t_max: np.ndarray  # (n,)

    def __len__(self):
        return len(self.direction)

    def subset(self, index):
        """The rays `index` (indices or a mask), their 3-vectors column by column (core.vectors)."""
        index = np.flatnonzero(index) if np.asarray(index).dtype == bool else index
        return Rays(vectors.rows(np.broadcast_to(self.origin, self.direction.shape), index),
                    vectors.rows(self.direction, index), self.t_min[index], self.t_max[index])


@dataclass
class SurfaceRays(Rays):
    """General rays leaving points on shapes.

    inside: per ray, the convex shape it starts on heading into it (a refraction
    into glass, a reflection inside it), so that it travels inside that shape up
    to the shape's far side; -1 for a ray leaving its shape.
    """

    inside: np.ndarray = None

    def __post_init__(self):
        self.inside = np.full(len(self.direction), -1) if self.inside is None else np.asarray(self.inside)

    def subset(self, index):
        rays = Rays.subset(self, index)
        return SurfaceRays(rays.origin, rays.direction, rays.t_min, rays.t_max, self.inside[index])


@dataclass
class RaysToPoint(Rays):
    """Rays from each origin towards one point, which lies t_max along each."""

    point: np.ndarray = None

    def __post_init__(self):
        self.point = np.asarray(self.point, dtype=np.float64).reshape(3)


@dataclass
class ParallelRays(Rays):
    """Rays along one shared direction, with no end (t_max = inf)."""

    @classmethod
    def along(cls, origin, direction, t_min):
        """Rays from each origin along the one unit direction."""
        origin = np.asarray(origin)
        d = np.broadcast_to(np.asarray(direction, dtype=np.float64).reshape(-1, 3)[0], origin.shape)
        return cls(origin, d, np.asarray(t_min, dtype=np.float64), np.full(len(origin), np.inf))

    @property
    def shared_direction(self):
        return np.asarray(self.direction).reshape(-1, 3)[0]
