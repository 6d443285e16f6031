"""The lecture's solution steps for one ray, with the scene's own numbers.

For a pixel (i, j) the steps are the lecture's (practice problem 3):

    u = l + (r - l)(i + 0.5) / nx,   v = b + (t - b)(j + 0.5) / ny
    ray origin e, end point s, d = s - e
    per sphere: A = d.d, B = 2 d.(e - c), C = (e - c).(e - c) - R^2,
                D = B^2 - 4AC, t1 = (-B + sqrt D) / 2A, t2 = (-B - sqrt D) / 2A,
                P1 = e + t1 d, P2 = e + t2 d
    the nearest hit, n, and per light l, n.l, L = kd * P * max(0, n.l)

A, B, C, D, t1, t2 are shown as the lecture's formula gives them
(spheres.textbook_roots, in float64, with the lecture's d = s - e, which need
not be unit length). Which hit is nearest, its point and normal, and every
shading term are the renderer's own: its aggregate finds the hit, and its
integrator's shade() runs with a TermRecorder that keeps each term as it is
added, so the explained colour is the colour the renderer gives the pixel.

Everything returned is plain Python (floats, lists, dicts): it prints as text
(format_explanation) and serialises as JSON.
"""

from dataclasses import replace

import numpy as np

from . import vectors
from .camera import CameraRays
from .errors import SettingError
from .hit import HitRecord
from .rays import Rays
from .integrator import Integrator, Recorder, shade
from .render import Tile, TileTracer
from .scene import Settings
from .shading import AREA, POINT, SPOT, SUN, refraction
from .explain_solids import format_solid_steps, solid_steps
from .reference import EveryShape
from .solid_hits import TRIANGLES, nearest_solids
from .spheres import TEXTBOOK_ROOTS, nearest_hit, textbook_roots

LIGHT_KIND_NAMES = {POINT: "point", SUN: "sun", SPOT: "spot", AREA: "area"}


def _vec(a):
    return [float(x) for x in np.asarray(a, dtype=np.float64).reshape(-1)]


def _settings(settings):
    if settings is None:
        return Settings()
    if isinstance(settings, Settings):
        return settings
    return Settings(**settings)


def camera_summary(camera):
    return {
        "projection": camera.projection,
        "e": _vec(camera.e), "u": _vec(camera.u), "v": _vec(camera.v), "w": _vec(camera.w),
        "l": float(camera.l), "r": float(camera.r), "b": float(camera.b), "t": float(camera.t),
        "nx": camera.nx, "ny": camera.ny, "d": float(camera.d),
        "pixel_width": float((camera.r - camera.l) / camera.nx),
        "pixel_height": float((camera.t - camera.b) / camera.ny),
        "clip_start": float(camera.clip_start), "clip_end": float(camera.clip_end),
    }


def lecture_pixel_ray(camera, i, j, ray_length=1.0):
    """The lecture's u, v, ray origin e, end point s and d = s - e for pixel (i, j).

    Perspective: origin e, d = -d w + u u + v v, so s is the pixel's point on the
    image plane. Orthographic: origin e + u u + v v, s = origin + ray_length (-w).
    """
    u, v = camera.pixel_uv(i + 0.5, j + 0.5)
    u, v = float(u), float(v)
    if camera.is_perspective:
        origin = camera.e
        d = u * camera.u + v * camera.v - camera.d * camera.w
    else:
        origin = camera.e + u * camera.u + v * camera.v
        d = -ray_length * camera.w
    return u, v, origin, origin + d, d


def _unit_space(shapes, k, origin, d):
    """Ray and shape in the space where shape k is a sphere (c, R).

    A sphere stays in world space; an ellipsoid is the unit sphere at 0 after
    x -> M^-1 (x - c). t is the same in both spaces.
    """
    if shapes.is_sphere[k]:
        return origin, d, shapes.centre[k], float(shapes.radius[k])
    inverse = shapes.inverse[k]
    return inverse @ (origin - shapes.centre[k]), inverse @ d, np.zeros(3), 1.0


def sphere_steps(shapes, names, origin, d, t_min, t_max):
    """A, B, C, D, t1, t2, P1, P2 of the lecture for every shape.

    t_min, t_max: the ray's range in the lecture's t (fractions of d).
    """
    steps = []
    for k in range(len(shapes)):
        e_k, d_k, c_k, R_k = _unit_space(shapes, k, origin, d)
        A, B, C, D, t1, t2 = (float(x) for x in textbook_roots(e_k, d_k, c_k, R_k))
        step = {
            "index": k, "name": names[k],
            "kind": "sphere" if shapes.is_sphere[k] else "ellipsoid",
            "c": _vec(shapes.centre[k]), "R": float(shapes.radius[k]),
            "A": A, "B": B, "C": C, "D": D, "t1": t1, "t2": t2,
            "P1": None, "P2": None, "t_hit": None,
        }
        if not shapes.is_sphere[k]:
            step["unit_space"] = {"e": _vec(e_k), "d": _vec(d_k)}
        if D < 0:
            step["status"] = "misses: D < 0, no real root"
        else:
            step["P1"] = _vec(origin + t1 * d)
            step["P2"] = _vec(origin + t2 * d)
            t = float(TEXTBOOK_ROOTS.nearest(np.float64(t2), np.float64(t1), t_min, t_max))
            if np.isfinite(t):
                step["t_hit"] = t
                step["root"] = "t2" if t == t2 else "t1"
                step["status"] = (
                    "D = 0: the ray grazes it at one point" if D == 0 else
                    "enters at t2 (P2), leaves at t1 (P1)" if t == t2 else
                    "the ray starts inside: it leaves at t1 (P1)"
                )
            elif t1 < t_min:
                step["status"] = "both roots behind the ray origin"
            else:
                step["status"] = "both roots outside the ray's range (clipping)"
        steps.append(step)
    return steps


class TermRecorder(Recorder):
    """What the integrator's shade() did for one ray, term by term (shade(..., recorder=...))."""

    def __init__(self):
        self.lights = {}
        self.bounce = None

    def surface(self, surface, ambient):
        self.at = {"k": surface.k, "p": surface.p, "n": surface.n, "n_out": surface.n_out,
                   "sees_outside": surface.sees_outside, "kd": surface.kd, "ambient": ambient.copy(), "d": surface.d,
                   "m": surface.k if surface.m is None else surface.m}

    def light(self, light, l, distance, n_dot_l):
        self.lights[light] = {"l": l, "distance": distance, "n_dot_l": n_dot_l}

    def arrives(self, light, lit, P):
        self.lights[light]["arrives"] = {"lit": lit, "P": vectors.rows(P, lit)}

    def shadow(self, light, lit, blocked, rays, skip):
        self.lights[light]["shadow"] = {"lit": lit, "blocked": blocked, "rays": rays, "skip": skip}

    def terms(self, light, lit, diffuse, glossy, highlight):
        specular = None
        if highlight is not None:
            specular = np.zeros((len(lit), 3))
            specular[glossy] = highlight
        self.lights[light]["terms"] = {"lit": lit, "diffuse": vectors.rows(diffuse, lit), "specular": specular}

    def bounces(self, rays, met, met_hits, weight, to_row, colour, reflected):
        self.bounce = {"rays": rays, "hit": HitRecord.of_rows(len(rays), met, met_hits), "weight": weight,
                       "to_row": to_row, "colour": colour, "refracted": np.arange(len(rays)) >= reflected}

    def total(self, L):
        self.L = L


def _light_status(scene, settings, light, seen):
    """The read-out of one light's terms for the explained ray."""
    if not seen["n_dot_l"][0] > 0:
        return "faces away from the light: max(0, n.l) = 0"
    arrives = seen.get("arrives")
    if arrives is None or not arrives["P"].max() > 0:
        return "outside the light's cone: P = 0"
    shadow = seen.get("shadow")
    if shadow is not None and shadow["blocked"][0]:
        casters, n = np.flatnonzero(scene.casts_shadow), len(scene.shapes)
        blocker = nearest_hit(scene.shapes, shadow["rays"], settings.root_method, settings.dtype, shadow["skip"],
                              casters[casters < n])
        if len(scene.solids):
            nearest_solids(scene.solids, TRIANGLES, shadow["rays"], shadow["skip"], blocker, n, screen=False,
                           only=casters[casters >= n] - n)
        name, at = scene.names[int(blocker.object_index[0])], float(blocker.distance[0])
        return f"in shadow: the shadow ray meets {name!r} at distance {at:.6g}"
    if shadow is not None:
        return "lit: the shadow ray reaches the light"
    if settings.shadows:
        return "lit (the light casts no shadows)"
    return "lit (shadows off)"


def shading_steps(scene, settings, rays, hit, depth=0, transmissions=0):
    """The shading terms of the renderer for one ray and its hit, term by term.

    The integrator's own shade() runs, and a TermRecorder keeps each term as
    it is added, so the terms are the renderer's and their sum its colour.
    """
    recorder = TermRecorder()
    Integrator(scene, settings).shade(rays, hit, depth, transmissions, recorder=recorder)
    at = recorder.at
    k = int(at["k"][0])
    # The hit's own material: its face's where the object's faces wear several (core.face_materials).
    m = int(at["m"][0])
    sees_outside = bool(at["sees_outside"][0])
    materials = scene.material_table
    specular_on = settings.specular and materials.has_specular
    lights = []
    for light in range(len(scene.lights)):
        seen = recorder.lights[light]
        arrives, terms = seen.get("arrives"), seen.get("terms")
        entry = {
            "index": light, "kind": LIGHT_KIND_NAMES[int(scene.lights.kind[light])],
            "l": _vec(seen["l"][0]), "distance": float(seen["distance"][0]), "n_dot_l": float(seen["n_dot_l"][0]),
            "P_source": _vec(scene.lights.P[light]),
            "P": _vec(arrives["P"][0]) if arrives is not None and len(arrives["lit"]) else None,
            "diffuse": [0.0, 0.0, 0.0], "specular": [0.0, 0.0, 0.0],
            "status": _light_status(scene, settings, light, seen),
        }
        if terms is not None and len(terms["lit"]):
            entry["diffuse"] = _vec(terms["diffuse"][0])
            if terms["specular"] is not None:
                entry["specular"] = _vec(terms["specular"][0])
        lights.append(entry)
    steps = {
        "object": scene.names[k], "index": k,
        "p": _vec(at["p"][0]), "n": _vec(at["n"][0]), "seen_from": "outside" if sees_outside else "inside (n flipped)",
        "sphere": bool(k < len(scene.shapes) and scene.shapes.is_sphere[k]),
        "solid": None if k < len(scene.shapes) else _solid_kind(scene, k),
        "kd": _vec(at["kd"][0]), "Ia": _vec(scene.ambient), "ambient": _vec(at["ambient"][0]),
        "material_row": m, "face_material": m != k,
        "ks": _vec(materials.ks[m]), "phong_p": float(materials.p[m]), "specular_on": bool(specular_on),
        "lights": lights, "glass": _glass_steps(materials, m, at, sees_outside), "bounces": [],
    }
    bounce = recorder.bounce
    if bounce is not None:
        for b in range(len(bounce["rays"])):
            term = bounce["weight"][b] * bounce["colour"][b]
            seen = int(bounce["hit"].object_index[b])
            steps["bounces"].append({
                "kind": "refracted" if bounce["refracted"][b] else "reflected",
                "direction": _vec(bounce["rays"].direction[b]), "weight": _vec(bounce["weight"][b]),
                "sees": scene.names[seen] if seen >= 0 else "background",
                "distance": float(bounce["hit"].distance[b]), "colour": _vec(bounce["colour"][b]), "term": _vec(term),
            })
    steps["L"] = _vec(recorder.L[0])
    return steps


def _glass_steps(materials, m, at, sees_outside):
    """The glass terms of material row m at the recorded hit `at`, or None for an opaque one."""
    if not materials.transmission[m] > 0:
        return None
    ior = float(materials.ior[m])
    eta = ior if sees_outside else 1.0 / ior
    return {
        "transmission": float(materials.transmission[m]), "ior": ior, "eta": eta,
        "F": float(refraction(at["d"][:1], at["n"][:1], np.array([eta]))[1][0]),
        "kr": _vec(materials.kr[m]), "kt": _vec(materials.kt[m]),
    }


def _solid_kind(scene, k):
    from .solids import KIND_NAMES
    return KIND_NAMES[int(scene.solids.kind[k - len(scene.shapes)])]


def renderer_pixel(camera, scene, settings, i, j):
    """Pixel (i, j) as the renderer makes it: a one-pixel tile of its TileTracer.

    Returns the centre ray and its hit, as the renderer's aggregate finds them
    for camera rays, and the pixel's rendered colour (float32, the mean of its
    k x k samples).
    """
    tile = Tile(i, i + 1, j, j + 1)
    centre = TileTracer(camera, scene, replace(settings, samples=1))
    batch = CameraRays(camera, i, i + 1, j, j + 1, 1)
    rows, rays, hit = centre.aggregate.hits_only(batch)
    if not len(rows):
        rays, hit = batch.rays(), HitRecord.empty(1)
    tracer = centre if int(settings.samples) == 1 else TileTracer(camera, scene, settings)
    tracer.render_tile(tile)
    return rays, hit, tracer.result.rgba[j, i, :3].copy()


def _nearest(scene, settings, rays, d_length, hit=None):
    """The nearest hit of one ray (the renderer's, or nearest_hit's), and its colour."""
    if hit is None:
        hit = EveryShape(scene, settings.root_method, settings.dtype).nearest_hit(rays)
    colour = shade(scene, settings, rays, hit)[0]
    k = int(hit.object_index[0])
    if k < 0:
        return hit, None, colour
    nearest = {
        "index": k, "name": scene.names[k],
        "distance": float(hit.distance[0]),
        "t": float(hit.distance[0]) / d_length,
        "p": _vec(hit.position[0]), "n_out": _vec(hit.normal[0]),
    }
    return hit, nearest, colour


def _explain(scene, settings, rays, origin, end, d, notes, hit=None):
    d_length = float(np.linalg.norm(d))
    t_min = float(rays.t_min[0]) / d_length
    t_max = float(rays.t_max[0]) / d_length
    spheres = sphere_steps(scene.shapes, scene.names, origin, d, t_min, t_max)
    solids = solid_steps(scene.solids, scene.names, len(scene.shapes), origin, d, t_min, t_max)
    hit, nearest, colour = _nearest(scene, settings, rays, d_length, hit)
    explanation = {
        "origin": _vec(origin), "end": _vec(end), "d": _vec(d), "d_length": d_length,
        "t_range": [t_min, t_max], "spheres": spheres, "solids": solids, "nearest": nearest,
        "method": settings.method, "dtype": np.dtype(settings.dtype).name, "notes": list(notes),
    }
    if nearest is None:
        explanation["shading"] = None
        explanation["colour"] = _vec(scene.background)
    else:
        n_spheres = len(spheres)
        step = spheres[nearest["index"]] if nearest["index"] < n_spheres else solids[nearest["index"] - n_spheres]
        nearest["root"] = step.get("root", "t")
        if step["t_hit"] is None and nearest["index"] < n_spheres:
            notes.append(
                f"the lecture's formula finds no hit on {nearest['name']!r} in float64, the renderer's "
                f"{settings.method} roots do: the textbook quadratic has lost its digits here"
            )
        shading = shading_steps(scene, settings, rays, hit)
        explanation["shading"] = shading
        explanation["colour"] = shading["L"]
    explanation["renderer_colour"] = _vec(colour)
    explanation["notes"] = list(notes)
    return explanation


def explain_pixel(camera, scene, i, j, settings=None, ray_length=1.0, notes=()):
    """The lecture's steps for the viewing ray of pixel (i, j) (j = 0 is the bottom row).

    ray_length: |s - e| of an orthographic ray (practice 3 uses 25); the
    perspective end point s is the pixel's point on the image plane.
    Returns a dict. The hit is the renderer's (its own primary path); "colour"
    is the sum of the shading terms of the centre ray, "pixel_colour" the
    rendered pixel (float32, the mean of its k x k samples): equal for k = 1.
    """
    settings = _settings(settings)
    i, j = int(i), int(j)
    if not (0 <= i < camera.nx and 0 <= j < camera.ny):
        raise SettingError(f"pixel ({i}, {j}) is outside the {camera.nx} x {camera.ny} raster")
    u, v, origin, end, d = lecture_pixel_ray(camera, i, j, ray_length)
    rays, hit, rendered = renderer_pixel(camera, scene, settings, i, j)
    notes = list(notes)
    lights = scene.lights
    if int(settings.samples) > 1 and any(lights.is_soft(k) for k in range(len(lights))):
        notes.append("the steps shade the centre ray by each light's centre; the pixel's samples each see "
                     "one point of a light with an extent (soft shadows), so the pixel colour is their mean")
    explanation = _explain(scene, settings, rays, origin, end, d, notes, hit)
    explanation.update({"query": {"kind": "pixel", "i": i, "j": j}, "camera": camera_summary(camera), "u": u, "v": v})
    explanation["ray_direction_unit"] = _vec(rays.direction[0])
    explanation["pixel_colour"] = _vec(rendered)
    explanation["samples"] = int(settings.samples)
    return explanation


def explain_ray(scene, origin, end, settings=None, camera=None, notes=()):
    """The lecture's steps for the ray from origin through end (p = e + t (s - e), t >= 0)."""
    settings = _settings(settings)
    origin = np.asarray(origin, dtype=np.float64).reshape(3)
    end = np.asarray(end, dtype=np.float64).reshape(3)
    if not (np.isfinite(origin).all() and np.isfinite(end).all()):
        raise SettingError("a ray needs a finite origin and end point (no nan or inf)")
    d = end - origin
    length = float(np.linalg.norm(d))
    if not (np.isfinite(length) and length > 0):
        raise SettingError("a ray needs an end point different from its origin")
    rays = Rays(origin[None], (d / length)[None], np.zeros(1), np.full(1, np.inf))
    explanation = _explain(scene, settings, rays, origin, end, d, list(notes))
    explanation["query"] = {"kind": "ray"}
    if camera is not None:
        explanation["camera"] = camera_summary(camera)
    return explanation


# --- text -------------------------------------------------------------------


def _n(x, digits=6):
    if x is None:
        return "-"
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_n(c, digits) for c in x) + "]"
    x = float(x)
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def format_explanation(ex, digits=6, misses=True):
    """The explanation as the lecture's numbered solution steps.

    misses=False lists only the spheres the ray's line meets (D >= 0) and counts
    the others in one line (for a panel, with many spheres).
    """
    def n(x):
        return _n(x, digits)

    lines = _camera_lines(ex, n)
    step = _ray_lines(ex, n, lines)
    step = _intersection_lines(ex, n, lines, misses, step)
    step += 1
    near = ex["nearest"]
    if near is None:
        lines.append(f"{step}. Nearest hit: none; the pixel gets the background {n(ex['colour'])}")
    else:
        root = near.get("root") or "renderer's root"
        lines.append(
            f"{step}. Nearest hit: {near['name']!r} at {root} = {n(near['t'])} "
            f"(distance t |d| = {n(near['distance'])}), p = {n(near['p'])}"
        )
        step = _shading_lines(ex["shading"], n, lines, step)
        step += 1
        lines.append(f"{step}. Colour L = {n(ex['colour'])}")
    if ex.get("samples", 1) > 1:
        k = ex["samples"]
        lines.append(f"   Pixel colour, the mean of its {k} x {k} samples = {n(ex['pixel_colour'])}")
    for name, reason in ex.get("skipped", []):
        lines.append(f"Not traced: {name!r}, {reason}")
    for note in ex["notes"]:
        lines.append(f"Note: {note}")
    return "\n".join(lines)


def _camera_lines(ex, n):
    """The camera's frame and image plane (none for a ray without a camera)."""
    cam = ex.get("camera")
    if cam is None:
        return []
    plane = f"l = {n(cam['l'])}, r = {n(cam['r'])}, b = {n(cam['b'])}, t = {n(cam['t'])}"
    if cam["projection"] == "PERSPECTIVE":
        plane += f", d = {n(cam['d'])}"
    return [
        f"Camera ({cam['projection'].lower()}): e = {n(cam['e'])}, u = {n(cam['u'])}, "
        f"v = {n(cam['v'])}, w = {n(cam['w'])}",
        f"Image plane: {plane}; raster nx x ny = {cam['nx']} x {cam['ny']} "
        f"(pixel {n(cam['pixel_width'])} x {n(cam['pixel_height'])})",
    ]


def _ray_lines(ex, n, lines):
    """The steps from the pixel (or the given ray) to d = s - e; returns the last step's number."""
    query, cam = ex["query"], ex.get("camera")
    step = 1
    if query["kind"] == "pixel":
        i, j = query["i"], query["j"]
        lines.append(f"{step}. Pixel (i, j) = ({i}, {j}):")
        lines.append(f"   u = l + (r - l)(i + 0.5) / nx = {n(ex['u'])}")
        lines.append(f"   v = b + (t - b)(j + 0.5) / ny = {n(ex['v'])}")
        step += 1
        if cam["projection"] == "PERSPECTIVE":
            lines.append(f"{step}. Ray origin e = {n(ex['origin'])} (the viewpoint)")
            lines.append(f"   End point s = e + u u + v v - d w = {n(ex['end'])} (on the image plane)")
        else:
            lines.append(f"{step}. Ray origin e = E + u U + v V = {n(ex['origin'])}  (E, U, V: the camera's e, u, v)")
            lines.append(f"   End point s = e + {n(ex['d_length'])} (-w) = {n(ex['end'])}")
    else:
        lines.append(f"{step}. Ray origin e = {n(ex['origin'])}, end point s = {n(ex['end'])}")
    step += 1
    lines.append(f"{step}. d = s - e = {n(ex['d'])}   (|d| = {n(ex['d_length'])})")
    return step


def _intersection_lines(ex, n, lines, misses, step):
    """The ray against each sphere and each flat or convex mesh; returns the last step's number."""
    if ex["spheres"] or not ex.get("solids"):
        step += 1
        lines.append(f"{step}. Per sphere: A = d.d, B = 2 d.(e - c), C = (e - c).(e - c) - R^2, D = B^2 - 4AC")
        lines.append("   t1 = (-B + sqrt D) / 2A, t2 = (-B - sqrt D) / 2A, P1 = e + t1 d, P2 = e + t2 d")
    _sphere_lines(ex, n, lines, misses)
    if ex.get("solids"):
        step += 1
        lines.append(f"{step}. Per flat or convex mesh: its plane equation (or its faces' half-spaces), and "
                     "the triangle met by Cramer's rule (FCG 4.4.2)")
        lines.extend(format_solid_steps(ex["solids"], n))
    return step


def _sphere_lines(ex, n, lines, misses):
    """Each sphere's A, B, C, D, t1, t2 (misses=False: those with D < 0 counted in one line)."""
    missed = 0
    for s in ex["spheres"]:
        if not misses and s["D"] < 0:
            missed += 1
            continue
        head = f"   {s['name']!r}: c = {n(s['c'])}, R = {n(s['R'])}"
        if s["kind"] == "ellipsoid":
            head += (
                f" (ellipsoid: in its unit-sphere space e' = {n(s['unit_space']['e'])}, "
                f"d' = {n(s['unit_space']['d'])}, c = 0, R = 1)"
            )
        lines.append(head)
        lines.append(f"      A = {n(s['A'])}, B = {n(s['B'])}, C = {n(s['C'])}, D = {n(s['D'])}")
        if s["D"] >= 0:
            lines.append(f"      t1 = {n(s['t1'])}, t2 = {n(s['t2'])}; P1 = {n(s['P1'])}, P2 = {n(s['P2'])}")
        lines.append(f"      {s['status']}")
    if missed:
        lines.append(f"   ({missed} more sphere{'s' if missed > 1 else ''}: D < 0, missed)")


def _shading_lines(sh, n, lines, step):
    """The normal and every shading term at the nearest hit; returns the last step's number."""
    step += 1
    rule = ("(p - c) / R" if sh["sphere"] else "M^-T M^-1 (p - c), normalised" if sh.get("solid") is None
            else "the plane's n, facing the ray" if sh["solid"] == "flat" else "the met face's outward n")
    lines.append(f"{step}. Unit normal n = {rule} = {n(sh['n'])}  (seen from {sh['seen_from']})")
    step += 1
    own = " (the material of the face the hit lies on)" if sh.get("face_material") else ""
    lines.append(f"{step}. Shading{own}: kd = {n(sh['kd'])}; ambient kd * Ia = {n(sh['kd'])} * {n(sh['Ia'])} = "
                 f"{n(sh['ambient'])}")
    for light in sh["lights"]:
        _light_lines(light, sh, n, lines)
    glass = sh.get("glass")
    if glass is not None:
        lines.append(
            f"   glass: IOR {n(glass['ior'])}, relative index eta = {n(glass['eta'])} "
            f"({'entering' if sh['seen_from'] == 'outside' else 'leaving'}); Fresnel F = {n(glass['F'])}"
            + (" (total internal reflection)" if glass["F"] == 1.0 else "")
        )
    for bounce in sh.get("bounces", []):
        rule = "r = d - 2 (d.n) n" if bounce["kind"] == "reflected" else "t = (d + cos_i n) / eta - cos_t n"
        lines.append(
            f"   {bounce['kind']}: {rule} = {n(bounce['direction'])} sees {bounce['sees']!r} "
            f"(colour {n(bounce['colour'])}); L += {n(bounce['weight'])} * colour = {n(bounce['term'])}"
        )
    return step


def _light_lines(light, sh, n, lines):
    """One light's l, n.l, P, its status and its Lambert and Blinn-Phong terms."""
    arriving = n(light["P"])
    if light["kind"] != "sun" and light["P"] is not None:
        cone = " x cone" if light["kind"] == "spot" else ""
        arriving = f"{n(light['P_source'])} / {n(light['distance'])}^2{cone} = {arriving}"
    lines.append(
        f"   light {light['index']} ({light['kind']}): l = {n(light['l'])}, n.l = {n(light['n_dot_l'])}, "
        f"P = {arriving}"
    )
    lines.append(f"      {light['status']}")
    if any(light["diffuse"]):
        lines.append(f"      L += kd * P * max(0, n.l) = {n(light['diffuse'])}")
    if any(light["specular"]):
        lines.append(
            f"      L += ks * P * max(0, n.h)^p = {n(light['specular'])}  "
            f"(ks = {n(sh['ks'])}, p = {n(sh['phong_p'])})"
        )
