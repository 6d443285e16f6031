"""The lecture's ray-tracing loop in a screenful: read this first.

    for each pixel do:
        compute viewing ray
        find first object hit by ray and its surface normal n
        set pixel color computed from hit point, light, and n

Here it is with every step the plainest one: the viewing rays of all pixels'
samples (camera.pixel_rays: e, u, v, w, l, r, b, t, d), the first hit of
each by testing every shape (spheres.nearest_hit: A, B, C, D, t1, t2 and the
nearest-root rule; every triangle of every flat and convex mesh by Cramer's
rule, triangles.cramer: beta, gamma, t), and the colour by the integrator (Lambert, ambient,
Blinn-Phong, shadows, mirrors, glass), whose shadow and reflected rays also
test every shape. With k x k > 1 samples, each sample sees one point of each
light with an extent (shading.light_strata: soft shadows), as in the renderer.
The renderer (core.render) gives the same image with its aggregate's fast
paths; tests hold it to this one, pixel for pixel.
"""

import numpy as np

from .camera import pixel_rays
from .integrator import Integrator
from .shading import light_strata
from .hit import HitRecord
from .solid_hits import TRIANGLES, any_solid, complete_scene_hits, nearest_solids
from .spheres import any_hit, nearest_hit, nearest_shapes


class EveryShape:
    """The aggregate's two questions answered by their definitions: every shape against every ray
    (every shape that casts shadows, for a shadow ray), and every triangle of every solid."""

    def __init__(self, scene, method, dtype):
        self.shapes, self.solids, self.method, self.dtype = scene.shapes, scene.solids, method, dtype
        self.casters = np.flatnonzero(scene.casts_shadow)

    def nearest_hit(self, rays, skip=None):
        if not len(self.solids):
            return nearest_hit(self.shapes, rays, self.method, self.dtype, skip)
        hit = nearest_shapes(self.shapes, rays, self.method, self.dtype, skip, HitRecord.empty(len(rays)))
        nearest_solids(self.solids, TRIANGLES, rays, skip, hit, len(self.shapes), screen=False)
        return complete_scene_hits(self.shapes, self.solids, TRIANGLES, np.asarray(rays.origin),
                                   np.asarray(rays.direction), hit)

    def hits_only(self, rays, skip=None):
        hit = self.nearest_hit(rays, skip)
        rows = np.flatnonzero(hit.hit)
        return rows, rays.subset(rows), hit.take(rows)

    def occluded(self, rays, skip=None):
        n = len(self.shapes)
        blocked = any_hit(self.shapes, rays, self.method, self.dtype, skip, self.casters[self.casters < n])
        if len(self.solids):
            any_solid(self.solids, TRIANGLES, rays, skip, self.casters[self.casters >= n] - n, n, blocked,
                      screen=False)
        return blocked


def reference_render(camera, scene, settings):
    """The (ny, nx, 3) colour image, row 0 at the bottom: the mean of each pixel's k x k samples."""
    integrator = Integrator(scene, settings, EveryShape(scene, settings.root_method, settings.dtype))
    k = settings.samples
    rays = pixel_rays(camera, 0, camera.nx, 0, camera.ny, k)  # each pixel's k x k viewing rays
    hit = integrator.aggregate.nearest_hit(rays)  # the first object hit, its point and normal
    light_samples = None
    if k > 1:  # sample s of pixel (i, j): ray ((j * nx) + i) * k^2 + s
        j, i, s = np.meshgrid(np.arange(camera.ny), np.arange(camera.nx), np.arange(k * k), indexing="ij")
        light_samples = light_strata(i.ravel(), j.ravel(), s.ravel(), k)
    colour = integrator.shade(rays, hit, light_samples=light_samples)  # from the hit point, the lights and n
    return colour.reshape(camera.ny, camera.nx, k * k, 3).mean(axis=2)
