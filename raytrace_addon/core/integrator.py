"""What colour a ray gets, given its hit record (knows nothing of cameras or images).

Each term runs only where the scene needs it: no lights, no light loop; shadows
off, no shadow rays; no specular material, no highlight pass; no mirror, no
reflected rays. Every pass works on the compacted rows that still need it.
"""

import numpy as np

from . import vectors
from .camera import Rays
from .shading import SUN, blinn_phong, lambert, light_directions, light_P, mirror_direction
from .spheres import any_hit, candidates_in_sweep, nearest_hit
from .vectors import dot

# A secondary ray that starts on a shape and goes into it (seen from inside)
# must skip the root at t ~ 0: it is at most a few ulps of the point's scale,
# so a thousand ulps leaves it behind without skipping any real gap.
_INSIDE_START_ULPS = 1e3


def secondary_rays(points, directions, normal_out, object_index, t_max, dtype):
    """Rays leaving hit points, with the object each may ignore.

    A ray leaving a convex shape through its outside cannot meet that shape
    again, so it skips it and starts at t = 0: no offset, no acne, and no thin
    gap between two shapes is jumped. A ray going into its shape keeps it and
    starts just past the t ~ 0 root.
    """
    leaving = dot(directions, normal_out) > 0
    t_min = np.zeros(len(points))
    entering = np.flatnonzero(~leaving)
    if len(entering):
        scale = vectors.norm(vectors.rows(points, entering)) + 1.0
        t_min[entering] = _INSIDE_START_ULPS * np.finfo(dtype).eps * scale
    skip = np.where(leaving, object_index, -1)
    return Rays(points, directions, t_min, np.broadcast_to(t_max, len(points)).astype(np.float64)), skip


def shade(scene, settings, rays, hit, depth=0):
    """Colour (n, 3) of rays with their nearest hits."""
    rows = np.flatnonzero(hit.hit)
    if len(rows) == 0:
        return np.broadcast_to(scene.background, (len(rays), 3)).copy()
    every_ray_hit = len(rows) == len(rays)  # the renderer hands over hits only: views, not copies
    if every_ray_hit:
        rows = slice(None)
    k = hit.object_index[rows]
    p, d, n_out = (v if every_ray_hit else vectors.rows(v, rows)
                   for v in (hit.position, np.asarray(rays.direction), hit.normal))
    # Shade the side the ray sees (the camera may be inside a sphere).
    sees_outside = dot(n_out, d) < 0
    n = n_out if sees_outside.all() else np.where(sees_outside[:, None], n_out, -n_out)
    materials = scene.materials
    kd = vectors.rows(materials.kd, k)
    L = kd * scene.ambient
    specular_rows = settings.specular and materials.has_specular
    dtype = settings.float_type
    for light in range(len(scene.lights)):
        l, distance = light_directions(scene.lights, light, p)
        n_dot_l = dot(n, l)
        lit = np.flatnonzero(n_dot_l > 0)
        if len(lit) == 0:
            continue
        sun = scene.lights.kind[light] == SUN
        # A sun's l is one vector: kept broadcast, not gathered (any_hit sees the shared direction at once).
        towards = np.broadcast_to(l[0], (len(lit), 3)) if sun else vectors.rows(l, lit)
        P = light_P(scene.lights, light, towards, distance[lit])
        if sun:
            if not P[0].max() > 0:  # a sun brings the same P to every point
                continue
        else:
            carries = P.max(axis=1) > 0
            if not carries.all():
                lit, P, towards = lit[carries], P[carries], towards[carries]
        shadowed = None
        if settings.shadows and len(lit):
            points = vectors.rows(p, lit)
            shadow, skip = secondary_rays(points, towards, vectors.rows(n_out, lit), k[lit], distance[lit], dtype)
            subset = shadow_candidates(scene, light, points)
            blocked = any_hit(scene.shapes, shadow, settings.method, dtype, skip, subset,
                              towards_point=None if sun else scene.lights.position[light])
            shadowed = lit[blocked]
            lit = lit[~blocked]
            P = np.broadcast_to(P[0], (len(lit), 3)) if sun else P[~blocked]
        if len(lit) == 0:
            continue
        if sun:
            # One P for every row: Lambert over all rows, weight 0 where unlit or shadowed, no gathers.
            weight = np.maximum(0.0, n_dot_l)
            if shadowed is not None:
                weight[shadowed] = 0.0
            L += lambert(kd, P[0], weight)
        else:
            L[lit] += lambert(vectors.rows(kd, lit), P, n_dot_l[lit])
        if specular_rows:
            L[lit] += blinn_phong(vectors.rows(materials.ks, k[lit]), materials.p[k[lit]], P,
                                  vectors.rows(n, lit), vectors.rows(l, lit), -vectors.rows(d, lit))
    if materials.has_mirror and depth < settings.reflection_depth:
        km = materials.km[k]
        mirror = np.flatnonzero(km.max(axis=1) > 0)
        if len(mirror):
            r = mirror_direction(d[mirror], n[mirror])
            bounce, skip = secondary_rays(p[mirror], r, n_out[mirror], k[mirror], np.inf, dtype)
            bounce_hit = nearest_hit(scene.shapes, bounce, settings.method, dtype, skip)
            L[mirror] += km[mirror] * shade(scene, settings, bounce, bounce_hit, depth + 1)
    if every_ray_hit:
        return L
    colour = vectors.empty(len(rays))
    colour[:] = scene.background
    colour[rows] = L
    return colour


def shadow_candidates(scene, light, points):
    """Shapes that can lie between these points and the light."""
    lights = scene.lights
    if lights.kind[light] == SUN:
        return candidates_in_sweep(scene.shapes, points, direction=-lights.direction[light])
    return candidates_in_sweep(scene.shapes, points, towards_point=lights.position[light])
