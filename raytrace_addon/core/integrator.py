"""What colour a ray gets, given its hit record (knows nothing of cameras or images).

Each term runs only where the scene needs it: no lights, no light loop; shadows
off, no shadow rays; no specular material, no highlight pass; no mirror, no
reflected rays. Every pass works on the compacted rows that still need it.
"""

import math

import numpy as np

from . import vectors
from .aggregate import Aggregate
from .hit import HitRecord
from .rays import ParallelRays, RaysToPoint, SurfaceRays
from .shading import (SUN, blinn_phong, lambert, light_directions, light_P, mirror_direction, refraction,
                      sample_light)
from .spheres import candidates_in_sweep
from .vectors import dot

# A secondary ray that starts on a shape and goes into it (seen from inside)
# must skip the root at t ~ 0: it is at most a few ulps of the point's scale,
# so a thousand ulps leaves it behind without skipping any real gap.
_INSIDE_START_ULPS = 1e3


def secondary_rays(points, directions, normal_out, object_index, t_max, dtype, leaving=None):
    """Rays leaving hit points, with the object each may ignore.

    A ray leaving a convex shape through its outside cannot meet that shape
    again, so it skips it and starts at t = 0: no offset, no acne, and no thin
    gap between two shapes is jumped. A ray going into its shape keeps it,
    starts just past the t ~ 0 root, and is marked as running inside it
    (SurfaceRays.inside). leaving: direction . normal_out > 0 per ray, when
    the caller knows it already (then normal_out is not used).
    """
    if leaving is None:
        leaving = dot(directions, normal_out) > 0
    t_min = np.zeros(len(points))
    entering = np.flatnonzero(~leaving)
    if len(entering):
        scale = vectors.norm(vectors.rows(points, entering)) + 1.0
        t_min[entering] = _INSIDE_START_ULPS * np.finfo(dtype).eps * scale
    skip = np.where(leaving, object_index, -1)
    rays = SurfaceRays(points, directions, t_min, np.broadcast_to(t_max, len(points)).astype(np.float64),
                       np.where(leaving, -1, object_index))
    return rays, skip


class Integrator:
    """The colour of rays from their hits: one scene, its settings, and one aggregate of its shapes.

    Shadow rays go to the aggregate typed by their light: a sun's as
    ParallelRays, a point or spot light's as RaysToPoint, rays to points
    sampled on a light with an extent as general Rays. Only the shapes that
    cast shadows (scene.casts_shadow) are asked to block them.
    """

    def __init__(self, scene, settings, aggregate=None, recorder=None):
        self.scene = scene
        self.settings = settings
        self.recorder = recorder  # sees every term of the first shade() call (explain's read-out)
        self.aggregate = aggregate or Aggregate(scene.shapes, settings.root_method, settings.float_type,
                                                shadow_casters=scene.casts_shadow, solids=scene.solids)
        self.shiny = (scene.materials.ks > 0).any(axis=1)  # shapes with a Blinn-Phong highlight

    def shadow_batch(self, light, sampled, points, towards, leaving, k, distance):
        """The typed shadow rays from points towards a light, and the shape each skips.

        leaving: whether each ray leaves its shape through the outside (l . n_out > 0).
        """
        shadow, skip = secondary_rays(points, towards, None, k, distance, self.settings.float_type, leaving)
        lights = self.scene.lights
        if sampled:
            return shadow, skip
        if lights.kind[light] == SUN:
            return ParallelRays(shadow.origin, shadow.direction, shadow.t_min, shadow.t_max), skip
        return RaysToPoint(shadow.origin, shadow.direction, shadow.t_min, shadow.t_max, lights.position[light]), skip

    def shade(self, rays, hit, depth=0, transmissions=0, light_samples=None):
        """Colour (n, 3) of rays with their nearest hits.

        depth, transmissions: reflections and refractions each ray has taken
        (scalars or (n,) arrays). light_samples: (n, 2) points of [0, 1)^2, the
        place on each light with an extent that each ray's shading samples
        (shading.sample_light), or None for the lights' centres (hard shadows).
        """
        scene, settings = self.scene, self.settings
        rows = np.flatnonzero(hit.hit)
        if len(rows) == 0:
            return np.broadcast_to(scene.background, (len(rays), 3)).copy()
        every_ray_hit = len(rows) == len(rays)  # the renderer hands over hits only: views, not copies
        if every_ray_hit:
            rows = slice(None)
        here = hit if every_ray_hit else hit.take(rows)
        k, p, n_out = here.object_index, here.position, here.normal
        d = np.asarray(rays.direction)
        d = d if every_ray_hit else vectors.rows(d, rows)
        uv = None
        if light_samples is not None:
            uv = light_samples if every_ray_hit else light_samples[rows]
        # Shade the side the ray sees (the camera may be inside a sphere, a ray inside glass).
        n, sees_outside = here.facing(d)
        materials = scene.materials
        lights = scene.lights
        kd = vectors.rows(materials.kd, k)
        L = kd * scene.ambient
        specular_rows = settings.specular and materials.has_specular
        dtype = settings.float_type
        # The recorder watches this call only, not the bounces' own shading.
        record, self.recorder = self.recorder, None
        if record is not None:
            record.surface(k=k, p=p, n=n, n_out=n_out, sees_outside=sees_outside, kd=kd, ambient=L.copy(), d=d)
        for light in range(len(lights)):
            sampled = uv is not None and lights.is_soft(light)
            if sampled:
                l, distance, sampled_P = sample_light(lights, light, p, uv)
            else:
                l, distance = light_directions(lights, light, p)
            n_dot_l = dot(n, l)
            if record is not None:
                record.light(light, l=l, distance=distance, n_dot_l=n_dot_l)
            lit = np.flatnonzero(n_dot_l > 0)
            if len(lit) == 0:
                continue
            sun = lights.kind[light] == SUN and not sampled
            # P on every row (a sun's is one vector, broadcast), so the Lambert term below needs no gathers.
            P = sampled_P if sampled else light_P(lights, light, l, distance)
            if record is not None:
                record.arrives(light, lit=lit, P=vectors.rows(P, lit))
            # The rows the light reaches: facing it, with P > 0 (outside a spot's cone it brings nothing).
            reaches = n_dot_l > 0
            if sun:
                if not P[0].max() > 0:  # a sun brings the same P to every point
                    continue
            else:
                P_max = P.max(axis=1)
                reaches &= P_max > 0
                lit = np.flatnonzero(reaches)
            if settings.shadows and lights.casts_shadow[light] and len(lit):
                # A sun's l is one vector: kept broadcast, not gathered (any_hit sees the shared direction at once).
                towards = np.broadcast_to(l[0], (len(lit), 3)) if sun else vectors.rows(l, lit)
                # n . l > 0 on these rows, and n = n_out where the ray sees the outside, -n_out
                # elsewhere (exactly), so l . n_out > 0 just where the ray sees the outside.
                shadow, skip = self.shadow_batch(light, sampled, vectors.rows(p, lit), towards, sees_outside[lit],
                                                 k[lit], distance[lit])
                blocked = self.aggregate.occluded(shadow, skip)
                if record is not None:
                    record.shadow(light, lit=lit, blocked=blocked, rays=shadow, skip=skip)
                reaches[lit[blocked]] = False
                lit = lit[~blocked]
            if len(lit) == 0:
                continue
            # Lambert over every row, weight 0 where the light does not reach: no gathers, no scatters.
            with np.errstate(invalid="ignore"):
                diffuse = lambert(kd, P, np.where(reaches, n_dot_l, 0.0))
            if not sun and not np.isfinite(P_max).all():
                diffuse[~reaches] = 0.0  # P is inf at a point on the light, and inf * 0 is nan
            L += diffuse
            if record is not None:
                diffuse = vectors.rows(diffuse, lit)
            specular = None
            if specular_rows:
                # Only where ks > 0: elsewhere the term is exactly 0 (n . h is finite where n . l > 0).
                shiny = np.flatnonzero(self.shiny[k[lit]])
                glossy = lit[shiny]
                highlight = blinn_phong(vectors.rows(materials.ks, k[glossy]), materials.p[k[glossy]],
                                        np.broadcast_to(P[0], (len(glossy), 3)) if sun else vectors.rows(P, glossy),
                                        vectors.rows(n, glossy),
                                        vectors.rows(l, glossy), -vectors.rows(d, glossy))
                vectors.add_to_rows(L, glossy, highlight)
                if record is not None:
                    specular = np.zeros((len(lit), 3))
                    specular[shiny] = highlight
            if record is not None:
                record.terms(light, lit=lit, diffuse=diffuse, specular=specular)
        if materials.has_mirror or materials.has_glass:
            depth = np.broadcast_to(depth, len(rays))[rows]
            transmissions = np.broadcast_to(transmissions, len(rays))[rows]
            bounces = secondary_bounces(scene, settings, p, d, n, n_out, k, sees_outside, depth, transmissions)
            if bounces is not None:
                bounce, skip, weight, to_row, bounce_depth, bounce_transmissions = bounces
                # Only the rays that hit are shaded, their records compacted: no scatter and gather back.
                met, met_rays, met_hits = self.aggregate.hits_only(bounce, skip)
                seen = vectors.empty(len(bounce))
                seen[:] = scene.background
                if len(met):
                    seen[met] = self.shade(met_rays, met_hits, bounce_depth[met], bounce_transmissions[met],
                                           None if uv is None else uv[to_row[met]])
                # Each row has at most one reflected and one refracted ray, the reflected ones first:
                # two scatters add in the order np.add.at would.
                arriving = weight * seen
                reflected = np.count_nonzero(bounce_depth > depth[to_row])
                L[to_row[:reflected]] += arriving[:reflected]
                L[to_row[reflected:]] += arriving[reflected:]
                if record is not None:
                    record.bounces(rays=bounce, hit=HitRecord.of_rows(len(bounce), met, met_hits), weight=weight,
                                   to_row=to_row, colour=seen,
                                   refracted=bounce_transmissions > transmissions[to_row])
        if record is not None:
            record.total(L=L)
        self.recorder = record
        if every_ray_hit:
            return L
        colour = vectors.empty(len(rays))
        colour[:] = scene.background
        colour[rows] = L
        return colour


def shade(scene, settings, rays, hit, depth=0, transmissions=0, light_samples=None):
    """Colour (n, 3) of rays with their nearest hits (an Integrator of its own)."""
    return Integrator(scene, settings).shade(rays, hit, depth, transmissions, light_samples)


def secondary_bounces(scene, settings, p, d, n, n_out, k, sees_outside, depth, transmissions):
    """The rays that leave these hits, as one batch: mirror and glass reflections, glass refractions.

    Whitted's scheme: a mirror reflects km; glass of weight w reflects w F kr
    and refracts w (1 - F) kt (shading.refraction: Snell's law and the exact
    Fresnel F, 1 under total internal reflection). The glass is entered where
    the ray sees the outside (d . n_out < 0), so the relative index is IOR
    there and 1 / IOR inside. A reflection counts against reflection_depth, a
    refraction against transmission_depth. Returns (rays, skip, weight (m, 3),
    row of each ray, its depth, its transmissions), or None when no ray goes on.
    """
    materials = scene.materials
    # Only rows on a mirror or on glass send rays on (the One Weekend ground, most hits, does not).
    bounces_off = (materials.km > 0).any(axis=1) | (materials.transmission > 0)
    on = np.flatnonzero(bounces_off[k])
    k_on = k[on]
    reflect_weight = vectors.rows(materials.km, k_on)
    refract_rows = np.zeros(0, dtype=np.intp)
    glass = np.flatnonzero(materials.transmission[k_on] > 0) if materials.has_glass else refract_rows
    if len(glass):
        kg = k_on[glass]
        w = materials.transmission[kg]
        ior = materials.ior[kg]
        glass_rows = on[glass]
        eta = np.where(sees_outside[glass_rows], ior, 1.0 / ior)
        refracted, F = refraction(vectors.rows(d, glass_rows), vectors.rows(n, glass_rows), eta)
        reflect_weight[glass] += (w * F)[:, None] * vectors.rows(materials.kr, kg)
        refract_weight = (w * (1.0 - F))[:, None] * vectors.rows(materials.kt, kg)
        goes_on = np.flatnonzero((vectors.largest(refract_weight) > 0)
                                 & (transmissions[glass_rows] < settings.transmission_depth))
        refract_rows = glass_rows[goes_on]
        refracted, refract_weight = vectors.rows(refracted, goes_on), vectors.rows(refract_weight, goes_on)
    reflecting = np.flatnonzero((vectors.largest(reflect_weight) > 0) & (depth[on] < settings.reflection_depth))
    reflect_rows = on[reflecting]
    if len(reflect_rows) == 0 and len(refract_rows) == 0:
        return None
    to_row = np.concatenate((reflect_rows, refract_rows))
    reflected = len(reflect_rows)
    directions, weight = vectors.empty(len(to_row)), vectors.empty(len(to_row))
    directions[:reflected] = mirror_direction(vectors.rows(d, reflect_rows), vectors.rows(n, reflect_rows))
    weight[:reflected] = vectors.rows(reflect_weight, reflecting)
    if len(refract_rows):
        directions[reflected:] = refracted
        weight[reflected:] = refract_weight
    rays, skip = secondary_rays(vectors.rows(p, to_row), directions, vectors.rows(n_out, to_row), k[to_row],
                                np.inf, settings.float_type)
    is_reflected = np.arange(len(to_row)) < reflected
    return (rays, skip, weight, to_row, depth[to_row] + is_reflected, transmissions[to_row] + ~is_reflected)


def shadow_candidates(scene, light, points, sampled=False):
    """Shapes that cast shadows and can lie between these points and the light (or the
    points of it they sample, when `sampled`)."""
    lights = scene.lights
    if lights.kind[light] == SUN:
        spread = math.tan(0.5 * lights.angle[light]) if sampled else 0.0
        candidates = candidates_in_sweep(scene.shapes, points, direction=-lights.direction[light], spread=spread)
    else:
        candidates = candidates_in_sweep(scene.shapes, points, towards_point=lights.position[light],
                                         extent=lights.extent(light) if sampled else 0.0)
    return candidates[scene.casts_shadow[candidates]]
