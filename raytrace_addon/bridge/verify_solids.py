"""Verify for flat and convex meshes: our planes against scene.ray_cast, no band.

A solid is traced as the mesh itself (bridge.solid_fitting), so there is no
silhouette band: a ray that both sides see on one solid agrees when the two hit
points lie within solid_fitting.ray_cast_bound along Blender's face normal
(Blender's float32 rounding and our planes' tolerance tau, docs/scene.md); a
ray on which the two sides name different objects, a solid one of them, is
explained only by that rounding: float32_slack when our own tracer, given the
ray moved across by twice the bound, names Blender's object, genuine otherwise.
What a sphere's band explains keeps its class once our solid behind the sphere
is where Blender meets it.
"""

from dataclasses import dataclass

import numpy as np

from ..core.aggregate import Aggregate
from ..core.hit import MISS
from ..core.rays import Rays
from ..core.solid_hits import PLANES
from .solid_fitting import ray_cast_bound

AGREE, SILHOUETTE_BAND, NOT_MODELLED, FLOAT32_SLACK, GENUINE = range(5)
OTHER_OBJECT = -2


def surface_gap(triangles, point):
    """How far `point` lies from the surface of `triangles` (m, 3, 3): over the triangles, the least
    of its distance from the triangle's plane plus how far outside the triangle it falls (its
    barycentric overshoot times the longer edge); 0 on the surface."""
    a = triangles[:, 0]
    e1, e2, w = triangles[:, 1] - a, triangles[:, 2] - a, point - a
    d00, d01, d11 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    d20, d21 = (w * e1).sum(1), (w * e2).sum(1)
    denominator = d00 * d11 - d01 * d01
    n = np.cross(e1, e2)
    with np.errstate(divide="ignore", invalid="ignore"):
        beta = (d11 * d20 - d01 * d21) / denominator
        gamma = (d00 * d21 - d01 * d20) / denominator
        plane = np.abs((n * w).sum(1)) / np.linalg.norm(n, axis=1)
        outside = np.maximum.reduce([np.zeros_like(beta), -beta, -gamma, beta + gamma - 1.0])
        gap = plane + outside * np.sqrt(np.maximum(d00, d11))
    gap = gap[denominator > 0]  # a triangle of no area has no surface
    return float(gap.min()) if len(gap) else np.inf


@dataclass
class SolidCheck:
    """The reading's solids and our own tracer over the whole scene, for classifying rays."""

    n_spheres: int
    solids: object
    names: tuple
    reach: np.ndarray
    aggregate: Aggregate
    every_caster: Aggregate

    @classmethod
    def of(cls, reading, settings):
        """The check of a reading's solids, our tracer in the settings' root method and float type."""
        data = reading.data
        n = len(data.shapes)
        solids = data.solids
        reach = np.array([np.abs(solids.triangles_of(s)).max() for s in range(len(solids))])
        traced = (settings.root_method, settings.dtype)
        return cls(n, solids, tuple(data.names[n:]), reach,
                   Aggregate(data.shapes, *traced, shadow_casters=data.casts_shadow, solids=solids),
                   Aggregate(data.shapes, *traced, solids=solids))

    def __len__(self):
        return len(self.solids)

    def bound(self, s, origin, point):
        """ray_cast_bound for solid s (index arrays) at points."""
        return ray_cast_bound(origin, point, self.reach[s], self.solids.tolerance[s])

    def remap(self, bl):
        """Blender's hits on our solids, found as other objects by the spheres' mapping: the solid of that
        name whose triangles the hit lies nearest (a mesh of several parts: the part it hit; coplanar
        parts, the letters of a text, share their plane but not their triangles)."""
        names = np.array(self.names, dtype=object)
        for row in np.flatnonzero(bl.shape == OTHER_OBJECT):
            candidates = np.flatnonzero(names == bl.names[row])
            if len(candidates):
                gaps = [surface_gap(self.solids.triangles_of(s), bl.location[row]) for s in candidates]
                bl.shape[row] = self.n_spheres + candidates[int(np.argmin(gaps))]
        bl.unknown_objects.difference_update(self.names)

    def explained_by_rounding(self, o, d, t_min, t_max, want, scale, shadow=False, skip=None):
        """Whether our tracer, given each ray moved across itself by `scale` (4 ways), names Blender's
        object `want` (a shape index or MISS) on one of them, or (shadow) its verdict `want` (bool)."""
        across = np.cross(d, np.where(np.abs(d[:, 2:3]) < 0.9, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)))
        across /= np.linalg.norm(across, axis=1)[:, None]
        other = np.cross(d, across)
        explained = np.zeros(len(d), dtype=bool)
        for shift in (across, -across, other, -other):
            rays = Rays(o + scale[:, None] * shift, d, t_min, t_max)
            if shadow:
                explained |= self.every_caster.occluded(rays, skip) == want
            else:
                explained |= self.aggregate.nearest_hit(rays).object_index == want
        return explained


def blender_shape(shape):
    """Blender's hit as one of our indices: a miss is MISS, an object we do not model OTHER_OBJECT."""
    return np.where(shape < 0, np.where(shape == -1, MISS, OTHER_OBJECT), shape)


def classify_primary(check, cls, fraction, o, d, t_min, t_max, ours_k, ours_t, bl, blender_t):
    """The classes (in place) of the rays that either side sees on one of our solids."""
    n = check.n_spheres
    rows = np.flatnonzero((ours_k >= n) | (bl.shape >= n))
    if not len(rows):
        return
    same = rows[ours_k[rows] == bl.shape[rows]]
    if len(same):
        point = o[same] + ours_t[same, None] * d[same]
        apart = np.abs(np.einsum("ij,ij->i", point - bl.location[same], bl.normal[same]))
        allowed = check.bound(ours_k[same] - n, o[same], bl.location[same])
        cls[same] = np.where(apart <= allowed, AGREE, GENUINE)
        fraction[same] = apart / allowed
    differ = rows[ours_k[rows] != bl.shape[rows]]
    if not len(differ):
        return
    # A sphere's band in front, Blender's hit on our solid behind it: ours must be there too.
    behind_sphere = differ[(ours_k[differ] >= 0) & (ours_k[differ] < n) & (bl.shape[differ] >= n)
                           & np.isin(cls[differ], (SILHOUETTE_BAND, NOT_MODELLED, FLOAT32_SLACK))]
    for row in behind_sphere:
        s = bl.shape[row] - n
        t = PLANES.distances(check.solids, s, o[row:row + 1], d[row:row + 1], t_min[row:row + 1],
                             t_max[row:row + 1])[0]
        apart = abs((t - blender_t[row]) * float(d[row] @ bl.normal[row]))
        ok = apart <= check.bound(np.array([s]), o[row:row + 1], bl.location[row:row + 1])[0]
        cls[row] = (SILHOUETTE_BAND if cls[row] != FLOAT32_SLACK else FLOAT32_SLACK) if ok else GENUINE
    rest = np.setdiff1d(differ, behind_sphere)
    if not len(rest):
        return
    want = blender_shape(bl.shape[rest])
    # Blender meets an object we do not model in front of our solid: that object's doing.
    t_o = np.where(ours_k[rest] >= 0, ours_t[rest], np.inf)
    solid = np.where(ours_k[rest] >= n, ours_k[rest], bl.shape[rest]) - n
    point = o[rest] + np.fmin(t_o, np.where(np.isfinite(blender_t[rest]), blender_t[rest], t_o))[:, None] * d[rest]
    point = np.where(np.isfinite(point), point, o[rest])
    scale = 2.0 * check.bound(np.maximum(solid, 0), o[rest], point)
    unmodelled_in_front = (want == OTHER_OBJECT) & (blender_t[rest] <= t_o + scale)
    explained = check.explained_by_rounding(o[rest], d[rest], t_min[rest], t_max[rest], want, scale)
    cls[rest] = np.where(unmodelled_in_front, NOT_MODELLED, np.where(explained, FLOAT32_SLACK, GENUINE))


def classify_shadows(check, rays, skip, rows, blender_blocked, p, k):
    """Classes of the shadow rays `rows` whose verdicts differ where a solid takes part (our blocker or
    Blender's): float32_slack when the ray moved across by twice the bound at its
    start gets Blender's verdict from our tracer, genuine otherwise."""
    # The largest solid's bound: the receiver may be a sphere, the solid taking part any of them.
    scale = 2.0 * ray_cast_bound(p[rows], p[rows], check.reach.max(), check.solids.tolerance.max())
    explained = check.explained_by_rounding(
        np.broadcast_to(rays.origin, (len(rays), 3))[rows], rays.direction[rows], rays.t_min[rows],
        rays.t_max[rows], blender_blocked[rows], scale, shadow=True, skip=None if skip is None else skip[rows])
    return np.where(explained, FLOAT32_SLACK, GENUINE)
