"""The hit record: the only thing geometry hands to shading."""

from dataclasses import dataclass

import numpy as np

from . import vectors
from .vectors import dot

MISS = -1


@dataclass
class HitRecord:
    """Nearest hit per ray.

    distance: (n,) along the unit ray direction, inf for a miss.
    position: (n, 3) world-space hit point (nan for a miss).
    normal: (n, 3) unit outward normal (nan for a miss).
    object_index: (n,) int32, MISS (-1) for a miss.
    The 3-vectors are stored column by column (core.vectors), as empty() makes them.
    """

    distance: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    object_index: np.ndarray

    @classmethod
    def found(cls, distance, object_index):
        """The record of rays whose nearest shape and distance are known, position and normal to fill
        (spheres.complete_hits): the one memory layout of a record, 3-vectors column by column."""
        n = len(distance)
        return cls(np.asarray(distance, dtype=np.float64), vectors.empty(n), vectors.empty(n),
                   np.asarray(object_index, dtype=np.int32))

    @classmethod
    def empty(cls, n):
        """The record of n rays that have met nothing yet."""
        hit = cls.found(np.full(n, np.inf), np.full(n, MISS, dtype=np.int32))
        hit.position[:] = np.nan
        hit.normal[:] = np.nan
        return hit

    @classmethod
    def of_rows(cls, n, rows, hits):
        """The record of n rays of which the rays `rows` hit, with their record `hits`."""
        hit = cls.empty(n)
        hit.distance[rows] = hits.distance
        hit.object_index[rows] = hits.object_index
        hit.position[rows] = hits.position
        hit.normal[rows] = hits.normal
        return hit

    @property
    def hit(self):
        return self.object_index != MISS

    def __len__(self):
        return len(self.distance)

    def take(self, rows):
        """The record of the rays `rows` (an index array), in that order."""
        return HitRecord(self.distance[rows], vectors.rows(self.position, rows), vectors.rows(self.normal, rows),
                         self.object_index[rows])

    def facing(self, direction):
        """The normal on the side the ray sees, and whether that is the outside (n . d < 0).

        The camera may be inside a shape, and a refracted ray travels inside one:
        shading uses the side facing the ray.
        """
        outside = dot(self.normal, direction) < 0
        if outside.all():
            return self.normal, outside
        return np.where(outside[:, None], self.normal, -self.normal), outside
