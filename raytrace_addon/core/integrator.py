"""What colour a ray gets, given its hit record (knows nothing of cameras or images).

Integrator.shade is the lecture's sum, one function per term: ambient (kd Ia),
arrival (l, n . l and P of a light), shadow_test, lambert (kd P max(0, n . l)),
blinn_phong (ks P max(0, n . h)^p), and add_bounces for the mirror (km, in
secondary_bounces) and glass (refraction_terms: Snell and Fresnel) rays. An
observer (explain) sees each term through the Recorder it passes to shade.

Each term runs only where the scene needs it: no lights, no light loop; shadows
off, no shadow rays; no specular material, no highlight pass; no mirror, no
reflected rays. Every pass works on the compacted rows that still need it.
"""

import math
from dataclasses import dataclass

import numpy as np

from . import vectors
from .aggregate import Aggregate
from .face_materials import hit_material_rows
from .rays import ParallelRays, RaysToPoint, SurfaceRays
from .shading import (SUN, blinn_phong, lambert, light_directions, light_P, mirror_direction, refraction,
                      sample_light)
from .spheres import candidates_in_sweep
from .vectors import dot

# A secondary ray that starts on a shape and goes into it (seen from inside)
# must skip the root at t ~ 0: it is at most a few ulps of the point's scale,
# so a thousand ulps leaves it behind without skipping any real gap.
_INSIDE_START_ULPS = 1e3


def secondary_rays(points, directions, normal_out, object_index, t_max, dtype):
    """Rays leaving hit points (normal_out: the outward normal there), with the object each may ignore:
    rays_from_surface, each leaving its shape where direction . normal_out > 0."""
    return rays_from_surface(points, directions, dot(directions, normal_out) > 0, object_index, t_max, dtype)


def rays_from_surface(points, directions, leaving, object_index, t_max, dtype):
    """Rays from points on shapes, with the object each may ignore; leaving: per ray, whether it
    leaves its shape through the outside.

    A ray leaving a convex shape through its outside cannot meet that shape
    again, so it skips it and starts at t = 0: no offset, no acne, and no thin
    gap between two shapes is jumped. A ray going into its shape keeps it,
    starts just past the t ~ 0 root, and is marked as running inside it
    (SurfaceRays.inside).
    """
    t_min = np.zeros(len(points))
    entering = np.flatnonzero(~leaving)
    if len(entering):
        scale = vectors.norm(vectors.rows(points, entering)) + 1.0
        t_min[entering] = _INSIDE_START_ULPS * np.finfo(dtype).eps * scale
    skip = np.where(leaving, object_index, -1)
    rays = SurfaceRays(points, directions, t_min, np.broadcast_to(t_max, len(points)).astype(np.float64),
                       np.where(leaving, -1, object_index))
    return rays, skip


class Recorder:
    """What Integrator.shade tells an observer, term by term, for the rays it shades (not their
    bounces' own shading). This one keeps nothing; explain's TermRecorder keeps every term."""

    def surface(self, surface, ambient):
        """The surface being shaded (a Surface) and its ambient term kd Ia (an array shade goes on adding to)."""

    def light(self, light, l, distance, n_dot_l):
        """Light `light`'s direction l, its distance and n . l at every row."""

    def arrives(self, light, lit, P):
        """The rows facing it (n . l > 0) and what it brings, P, at every row."""

    def shadow(self, light, lit, blocked, rays, skip):
        """The shadow rays of rows `lit`, and which of them are blocked."""

    def terms(self, light, lit, diffuse, glossy, highlight):
        """The rows it lights, the Lambert term at every row, and the Blinn-Phong highlight of the
        rows `glossy` of `lit` (None without highlights)."""

    def bounces(self, rays, met, met_hits, weight, to_row, colour, reflected):
        """The reflected (the first `reflected`) and refracted rays, their hits, weights, rows and colours."""

    def total(self, L):
        """The colour of every row."""


NO_RECORDER = Recorder()


@dataclass
class Surface:
    """The hit points shade() works on (the rows that hit, compacted): shape index k, point p, the
    normal n on the side the ray sees and the outward one n_out, the ray's direction d, kd, and the
    light sample of each ray (shading.sample_light) or None."""

    k: np.ndarray
    p: np.ndarray
    n: np.ndarray
    n_out: np.ndarray
    sees_outside: np.ndarray
    d: np.ndarray
    kd: np.ndarray
    uv: np.ndarray = None
    m: np.ndarray = None  # each hit's row in the scene's material table (its face's, or k)


@dataclass
class Arrival:
    """One light at a Surface: l, distance, n . l and P at every row; the rows it reaches (a mask,
    and `lit`, their indices); sun: one P for all rows; sampled: a point sampled on the light."""

    light: int
    sampled: bool
    sun: bool
    l: np.ndarray
    distance: np.ndarray
    n_dot_l: np.ndarray
    P: np.ndarray
    P_max: np.ndarray
    reaches: np.ndarray
    lit: np.ndarray


class Integrator:
    """The colour of rays from their hits: one scene, its settings, and one aggregate of its shapes.

    Shadow rays go to the aggregate typed by their light: a sun's as
    ParallelRays, a point or spot light's as RaysToPoint, rays to points
    sampled on a light with an extent as general Rays. Only the shapes that
    cast shadows (scene.casts_shadow) are asked to block them.
    """

    def __init__(self, scene, settings, aggregate=None):
        self.scene = scene
        self.settings = settings
        self.aggregate = aggregate or Aggregate(scene.shapes, settings.root_method, settings.dtype,
                                                shadow_casters=scene.casts_shadow, solids=scene.solids)
        self.materials = scene.material_table  # indexed by each hit's material row, Surface.m
        self.shiny = (self.materials.ks > 0).any(axis=1)  # materials with a Blinn-Phong highlight
        self.highlights = settings.specular and self.materials.has_specular

    def shade(self, rays, hit, depth=0, transmissions=0, light_samples=None, recorder=NO_RECORDER):
        """Colour (n, 3) of rays with their nearest hits: the lecture's

            L = kd Ia + sum over the lights that reach p (no shadow ray blocked) of
                (kd P max(0, n . l) + ks P max(0, n . h)^p) + km L(reflected ray) (+ glass)

        depth, transmissions: reflections and refractions each ray has taken (scalars or (n,)
        arrays). light_samples: (n, 2) points of [0, 1)^2, the place on each light with an extent
        that each ray's shading samples (shading.sample_light), or None for the lights' centres
        (hard shadows). recorder: sees each term of these rays (explain's read-out).
        """
        rows = np.flatnonzero(hit.hit)
        if len(rows) == 0:
            return np.broadcast_to(self.scene.background, (len(rays), 3)).copy()
        if len(rows) == len(rays):
            rows = slice(None)  # the renderer hands over hits only: views, not copies
        surface = self.surface(rays, hit, rows, light_samples)
        L = self.ambient(surface)
        recorder.surface(surface, L)
        for light in range(len(self.scene.lights)):
            self.add_light(L, surface, light, recorder)
        if self.materials.has_mirror or self.materials.has_glass:
            rows_depth = np.broadcast_to(depth, len(rays))[rows]
            self.add_bounces(L, surface, rows_depth, np.broadcast_to(transmissions, len(rays))[rows], recorder)
        recorder.total(L)
        if isinstance(rows, slice):
            return L
        colour = vectors.empty(len(rays))
        colour[:] = self.scene.background
        colour[rows] = L
        return colour

    def surface(self, rays, hit, rows, light_samples):
        """The Surface of the rays `rows` (an index array, or slice(None) for every ray)."""
        whole = isinstance(rows, slice)
        here = hit if whole else hit.take(rows)
        d = np.asarray(rays.direction)
        d = d if whole else vectors.rows(d, rows)
        uv = None
        if light_samples is not None:
            uv = light_samples if whole else light_samples[rows]
        # Shade the side the ray sees (the camera may be inside a sphere, a ray inside glass).
        n, sees_outside = here.facing(d)
        m = hit_material_rows(self.scene, here.object_index, here.position)
        kd = vectors.rows(self.materials.kd, m)
        return Surface(here.object_index, here.position, n, here.normal, sees_outside, d, kd, uv, m)

    def ambient(self, s):
        """The ambient term kd Ia."""
        return s.kd * self.scene.ambient

    def add_light(self, L, s, light, recorder):
        """Light `light`'s Lambert and Blinn-Phong terms, added to L where it reaches unshadowed."""
        a = self.arrival(s, light, recorder)
        if a is None:
            return
        if self.settings.shadows and self.scene.lights.casts_shadow[light] and len(a.lit):
            self.shadow_test(s, a, recorder)
        if len(a.lit) == 0:
            return
        diffuse = self.lambert(s, a)
        L += diffuse
        glossy, highlight = None, None
        if self.highlights:
            glossy, rows, highlight = self.blinn_phong(s, a)
            vectors.add_to_rows(L, rows, highlight)
        recorder.terms(light, a.lit, diffuse, glossy, highlight)

    def arrival(self, s, light, recorder):
        """The Arrival of light `light` at s, or None where it reaches no row (n . l <= 0 or P = 0)."""
        lights = self.scene.lights
        sampled = s.uv is not None and lights.is_soft(light)
        if sampled:
            l, distance, P = sample_light(lights, light, s.p, s.uv)
        else:
            l, distance = light_directions(lights, light, s.p)
        n_dot_l = dot(s.n, l)
        recorder.light(light, l, distance, n_dot_l)
        lit = np.flatnonzero(n_dot_l > 0)
        if len(lit) == 0:
            return None
        sun = lights.kind[light] == SUN and not sampled
        if not sampled:
            # P on every row (a sun's is one vector, broadcast), so the Lambert term needs no gathers.
            P = light_P(lights, light, l, distance)
        recorder.arrives(light, lit, P)
        # The rows the light reaches: facing it, with P > 0 (outside a spot's cone it brings nothing).
        reaches = n_dot_l > 0
        P_max = None
        if sun:
            if not P[0].max() > 0:  # a sun brings the same P to every point
                return None
        else:
            P_max = P.max(axis=1)
            reaches &= P_max > 0
            lit = np.flatnonzero(reaches)
        return Arrival(light, sampled, sun, l, distance, n_dot_l, P, P_max, reaches, lit)

    def shadow_test(self, s, a, recorder):
        """The shadow test: a ray from each lit point towards the light; where it meets a shape
        (one that casts shadows), the light does not reach (a.reaches and a.lit updated)."""
        lit = a.lit
        # A sun's l is one vector: kept broadcast, not gathered (any_hit sees the shared direction at once).
        towards = np.broadcast_to(a.l[0], (len(lit), 3)) if a.sun else vectors.rows(a.l, lit)
        # n . l > 0 on these rows, and n = n_out where the ray sees the outside, -n_out
        # elsewhere (exactly), so l . n_out > 0 just where the ray sees the outside.
        shadow, skip = self.shadow_batch(a.light, a.sampled, vectors.rows(s.p, lit), towards, s.sees_outside[lit],
                                         s.k[lit], a.distance[lit])
        blocked = self.aggregate.occluded(shadow, skip)
        recorder.shadow(a.light, lit, blocked, shadow, skip)
        a.reaches[lit[blocked]] = False
        a.lit = lit[~blocked]

    def shadow_batch(self, light, sampled, points, towards, leaving, k, distance):
        """The typed shadow rays from points towards a light, and the shape each skips.

        leaving: whether each ray leaves its shape through the outside (l . n_out > 0).
        """
        shadow, skip = rays_from_surface(points, towards, leaving, k, distance, self.settings.dtype)
        lights = self.scene.lights
        if sampled:
            return shadow, skip
        if lights.kind[light] == SUN:
            return ParallelRays(shadow.origin, shadow.direction, shadow.t_min, shadow.t_max), skip
        return RaysToPoint(shadow.origin, shadow.direction, shadow.t_min, shadow.t_max, lights.position[light]), skip

    def lambert(self, s, a):
        """kd P max(0, n . l) over every row, 0 where the light does not reach: no gathers, no scatters."""
        with np.errstate(invalid="ignore"):
            diffuse = lambert(s.kd, a.P, np.where(a.reaches, a.n_dot_l, 0.0))
        if not a.sun and not np.isfinite(a.P_max).all():
            diffuse[~a.reaches] = 0.0  # P is inf at a point on the light, and inf * 0 is nan
        return diffuse

    def blinn_phong(self, s, a):
        """ks P max(0, n . h)^p on the lit rows whose ks > 0 (elsewhere it is exactly 0: n . h is
        finite where n . l > 0): (those rows' positions in a.lit, the rows, their highlights)."""
        materials = self.materials
        glossy = np.flatnonzero(self.shiny[s.m[a.lit]])
        rows = a.lit[glossy]
        k = s.m[rows]
        P = np.broadcast_to(a.P[0], (len(rows), 3)) if a.sun else vectors.rows(a.P, rows)
        highlight = blinn_phong(vectors.rows(materials.ks, k), materials.p[k], P, vectors.rows(s.n, rows),
                                vectors.rows(a.l, rows), -vectors.rows(s.d, rows))
        return glossy, rows, highlight

    def add_bounces(self, L, s, depth, transmissions, recorder):
        """The mirror and glass terms: the colours the reflected and refracted rays see, weighted, added to L."""
        bounces = secondary_bounces(self.scene, self.settings, s.p, s.d, s.n, s.n_out, s.k, s.sees_outside,
                                    depth, transmissions, s.m)
        if bounces is None:
            return
        bounce, skip, weight, to_row, bounce_depth, bounce_transmissions = bounces
        # Only the rays that hit are shaded, their records compacted: no scatter and gather back.
        met, met_rays, met_hits = self.aggregate.hits_only(bounce, skip)
        seen = vectors.empty(len(bounce))
        seen[:] = self.scene.background
        if len(met):
            seen[met] = self.shade(met_rays, met_hits, bounce_depth[met], bounce_transmissions[met],
                                   None if s.uv is None else s.uv[to_row[met]])
        # Each row has at most one reflected and one refracted ray, the reflected ones first:
        # two scatters add in the order np.add.at would.
        arriving = weight * seen
        reflected = np.count_nonzero(bounce_depth > depth[to_row])
        L[to_row[:reflected]] += arriving[:reflected]
        L[to_row[reflected:]] += arriving[reflected:]
        recorder.bounces(bounce, met, met_hits, weight, to_row, seen, reflected)


def shade(scene, settings, rays, hit, depth=0, transmissions=0, light_samples=None):
    """Colour (n, 3) of rays with their nearest hits (an Integrator of its own)."""
    return Integrator(scene, settings).shade(rays, hit, depth, transmissions, light_samples)


def secondary_bounces(scene, settings, p, d, n, n_out, k, sees_outside, depth, transmissions, m=None):
    """The rays that leave these hits, as one batch: mirror and glass reflections, glass refractions.

    Whitted's scheme: a mirror reflects km; glass of weight w reflects w F kr
    and refracts w (1 - F) kt (glass_terms). A reflection counts against
    reflection_depth, a refraction against transmission_depth. Returns (rays,
    skip, weight (m, 3), row of each ray, its depth, its transmissions), or
    None when no ray goes on. k: each row's shape (the one its rays skip); m: its material row
    (face_materials.hit_material_rows; default k).
    """
    m = k if m is None else m
    materials = scene.material_table
    # Only rows on a mirror or on glass send rays on (the One Weekend ground, most hits, does not).
    bounces_off = (materials.km > 0).any(axis=1) | (materials.transmission > 0)
    on = np.flatnonzero(bounces_off[m])
    reflect_weight = vectors.rows(materials.km, m[on])
    refract_rows, refracted, refract_weight = refraction_terms(scene, settings, d, n, m, sees_outside, transmissions,
                                                          on, reflect_weight)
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
                                np.inf, settings.dtype)
    is_reflected = np.arange(len(to_row)) < reflected
    return (rays, skip, weight, to_row, depth[to_row] + is_reflected, transmissions[to_row] + ~is_reflected)


def refraction_terms(scene, settings, d, n, m, sees_outside, transmissions, on, reflect_weight):
    """Glass among the rows `on`: its Fresnel reflection w F kr added to reflect_weight (in place),
    and its refracted rays (rows, directions, weights w (1 - F) kt) that go on.

    shading.refraction: Snell's law and the exact Fresnel F (1 under total internal reflection).
    The glass is entered where the ray sees the outside (d . n_out < 0), so the relative index is
    IOR there and 1 / IOR inside.
    """
    materials = scene.material_table
    none = np.zeros(0, dtype=np.intp)
    k_on = m[on]
    glass = np.flatnonzero(materials.transmission[k_on] > 0) if materials.has_glass else none
    if len(glass) == 0:
        return none, None, None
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
    return glass_rows[goes_on], vectors.rows(refracted, goes_on), vectors.rows(refract_weight, goes_on)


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
