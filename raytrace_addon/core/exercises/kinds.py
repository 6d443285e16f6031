"""The four kinds of problem: inputs drawn from a seed, answers from the product's own code.

The inputs are drawn with random.Random(f"{kind}:{seed}"), and a draw that does
not make the seed's variant (a hit, a miss, a tangent ray, ...) is drawn again, so
the variant is decided by exact integer arithmetic on the inputs. The answers are
then what look_at and explain compute from the inputs (float64); exact.py checks
them against fractions.
"""

import random
from fractions import Fraction

import numpy as np

from ..camera import ORTHOGRAPHIC, PERSPECTIVE, Camera, CameraError, look_at
from ..explain import explain_pixel, explain_ray
from ..practice import Practice
from ..scene import SceneData, Settings
from ..shading import Lights, Materials
from ..spheres import Shapes
from .problem import (DISTANCES, KD, POWERS, RADII, Exercise, Step, axis_frame, in_range, num, pixel_coordinate,
                      point, rational_unit, vec, window)

# The lecture's Lambert shading has no shadow rays (an eye inside a sphere would see its
# own shadow otherwise).
SETTINGS = Settings(shadows=False)
_FRAME_RASTER = 9


def sphere_scene(c, R, kd=1.0, P=1.0, l=(0.0, 0.0, 1.0)):
    """One sphere of grey kd lit by a sun of strength P from the unit direction l."""
    return SceneData(
        Shapes.spheres([vec(c)], [float(R)]),
        Materials(kd=[(float(kd),) * 3]),
        Lights.from_list([{"kind": "SUN", "P": (float(P),) * 3, "direction": -np.asarray(vec(l))}]),
        names=("Sphere",),
    )


def _dot(a, b):
    return sum(Fraction(x) * Fraction(y) for x, y in zip(a, b))


def quadratic(e, d, c, R):
    """The lecture's A, B, C, D in exact fractions."""
    f = [Fraction(x) - Fraction(y) for x, y in zip(e, c)]
    A, B, C = _dot(d, d), 2 * _dot(d, f), _dot(f, f) - Fraction(R) ** 2
    return A, B, C, B * B - 4 * A * C


def classify(e, d, c, R):
    """'miss' (D < 0), 'tangent' (D = 0), 'inside' (C < 0), 'on' (C = 0), 'behind' (both roots < 0) or 'hit'."""
    A, B, C, D = quadratic(e, d, c, R)
    if D < 0:
        return "miss"
    if D == 0:
        return "tangent" if B < 0 else "behind"
    if C == 0:  # the eye on the sphere: t = 0 is a root, hit or not by a hair
        return "on"
    if C < 0:
        return "inside"
    return "hit" if B < 0 else "behind"


def _ints(a):
    return [int(x) for x in a]


def _add(*terms):
    """Sum of (scalar, vector) terms, exactly."""
    return [sum(Fraction(s) * Fraction(v[k]) for s, v in terms) for k in range(3)]


def _lecture_steps(prefix, ex, uses_e):
    """e, d, A, B, C, D of explain's ray, by the lecture's names (with a section prefix)."""
    s = ex["spheres"][0]
    p = prefix
    return [
        Step(f"{p}A", s["A"], "A = d . d", (f"{p}d",)),
        Step(f"{p}B", s["B"], "B = 2 d . (e - c)", (f"{p}d", uses_e, "c")),
        Step(f"{p}C", s["C"], "C = (e - c) . (e - c) - R^2", (uses_e, "c", "R")),
        Step(f"{p}D", s["D"], "D = B^2 - 4AC", (f"{p}A", f"{p}B", f"{p}C")),
    ]


def nearest_point(ex):
    """The lecture's nearest root t > 0 and its point p (None, None for no hit)."""
    s = ex["spheres"][0]
    if s["t_hit"] is None:
        return None, None
    return s["t_hit"], s["P2"] if s["root"] == "t2" else s["P1"]


# --- frame -------------------------------------------------------------------


def _frame_inputs(rng, variant):
    while True:
        e, gaze, R = point(rng, -12, 12), point(rng, -8, 8), rng.randint(1, 3)
        target = [a + g for a, g in zip(e, gaze)]
        if _dot(gaze, gaze) < (R + 2) ** 2 or not in_range(target):
            continue
        if variant == "parallel":
            divisor, k = int(np.gcd.reduce(np.abs(gaze))), rng.choice((-2, -1, 1, 2))
            up = [k * (g // divisor) for g in gaze]
        else:
            up = rng.choice(([0, 0, 1], [0, 1, 0], point(rng, -3, 3)))
            if not any(np.cross(up, gaze)):
                continue
        return {"e": e, "a": target, "up": up, "R": R}


def _frame_steps(w, u, v):
    return (
        Step("w", w, "w = -(a - e) / |a - e|", ("e", "a")),
        Step("u", u, "u = (up x w) / |up x w|", ("up", "w")),
        Step("v", v, "v = w x u", ("w", "u")),
    )


def frame(seed, variant):
    rng = random.Random(f"frame:{seed}")
    inputs = _frame_inputs(rng, variant)
    e, target, up, R = inputs["e"], inputs["a"], inputs["up"], inputs["R"]
    statement = (
        f"A camera at $\\mathbf{{e}} = {num(e)}$ looks at the point $\\mathbf{{a}} = {num(target)}$, the "
        f"centre of a sphere of radius $R = {R}$, with the up vector $\\mathbf{{up}} = {num(up)}$. "
        "Find its camera frame: the unit vectors $\\mathbf{u}$ (right), $\\mathbf{v}$ (up) and "
        "$\\mathbf{w}$ (back, opposite the view direction $\\mathbf{a} - \\mathbf{e}$), or say why there is none."
    )
    try:
        u, v, w = look_at(e, target, up)
    except CameraError:
        reason = (f"up = {num(up)} is parallel to the view direction a - e = "
                  f"{num([a - b for a, b in zip(target, e)])}: up x w = 0, so u = (up x w) / |up x w| "
                  "is undefined and there is no camera frame")
        steps = _frame_steps(None, None, None)
        return Exercise("frame", seed, variant, inputs, statement, steps, reason=reason)
    steps = _frame_steps(vec(w), vec(u), vec(v))
    half = _FRAME_RASTER // 2
    camera = Camera(e, u, v, w, -1.0, 1.0, -1.0, 1.0, _FRAME_RASTER, _FRAME_RASTER, projection=PERSPECTIVE)
    note = (f"the problem's scene: a perspective camera with this frame (d = 1, l = b = -1, r = t = 1, "
            f"{_FRAME_RASTER} x {_FRAME_RASTER} pixels); its centre pixel ({half}, {half}) looks at a")
    practice = Practice(f"frame-{seed}", statement, camera, sphere_scene(target, R, l=w),
                        (("pixel", half, half),), notes=(note,))
    ex = explain_pixel(camera, practice.scene, half, half, SETTINGS, notes=practice.notes)
    return Exercise("frame", seed, variant, inputs, statement, steps, (practice,), (ex,))


# --- plane -------------------------------------------------------------------


def _plane_sphere(rng, variant, E, U, V, W, u, v):
    """c = E + cu U + cv V - k W and R such that the pixel's ray (along -W) makes the variant."""
    while True:
        R, k = rng.randint(RADII[0], 6), rng.randint(2, 12)
        if variant == "tangent":
            du, dv = rng.choice(((R, 0), (-R, 0), (0, R), (0, -R)))
            cu, cv = u + du, v + dv
        else:
            cu, cv = round(u) + rng.randint(-R - 2, R + 2), round(v) + rng.randint(-R - 2, R + 2)
        c = _add((1, E), (cu, U), (cv, V), (-(k + R), W))
        if all(x.denominator == 1 for x in c) and in_range(c):
            origin = _add((1, E), (u, U), (v, V))
            if classify(origin, [-x for x in W], c, R) == variant:
                return _ints(c), R


def plane(seed, variant):
    rng = random.Random(f"plane:{seed}")
    U, V, W = axis_frame(rng)
    E = point(rng, -10, 10)
    sizes = (2,) if variant == "tangent" else (1, 2)  # a tangent ray needs whole u, v for a whole c
    (l, r, nx), (b, t, ny) = window(rng, sizes), window(rng, sizes)
    i, j = rng.randrange(nx), rng.randrange(ny)
    u, v = pixel_coordinate(l, r, nx, i), pixel_coordinate(b, t, ny, j)
    c, R = _plane_sphere(rng, variant, E, U, V, W, u, v)
    inputs = {"E": E, "U": U, "V": V, "W": W, "l": l, "r": r, "b": b, "t": t, "nx": nx, "ny": ny,
              "i": i, "j": j, "c": c, "R": R}
    statement = (
        f"Orthographic camera frame $\\mathbf{{E}} = {num(E)}$, $\\mathbf{{U}} = {num(U)}$, "
        f"$\\mathbf{{V}} = {num(V)}$, $\\mathbf{{W}} = {num(W)}$; image plane $l = {l}$, $r = {r}$, "
        f"$b = {b}$, $t = {t}$; raster ${nx} \\times {ny}$ ($n_x \\times n_y$). What is the area of the image "
        f"plane? Where on it is pixel $(i, j) = ({i}, {j})$ (column $i$ from the left, row $j$ from the "
        "bottom, counted from 0), and what is its ray origin $\\mathbf{e}$? Its ray goes along "
        f"$-\\mathbf{{W}}$ with $\\mathbf{{s}} = \\mathbf{{e}} - \\mathbf{{W}}$: does it meet the sphere "
        f"$\\mathbf{{c}} = {num(c)}$, $R = {R}$ (give $A$, $B$, $C$ and $D$)?"
    )
    camera = Camera(E, U, V, W, l, r, b, t, nx, ny, projection=ORTHOGRAPHIC)
    practice = Practice(f"plane-{seed}", statement, camera, sphere_scene(c, R, l=W), (("pixel", i, j),))
    ex = explain_pixel(camera, practice.scene, i, j, SETTINGS)
    steps = (
        Step("area", float((r - l) * (t - b)), "area = (r - l)(t - b)", ("l", "r", "b", "t")),
        Step("u", ex["u"], "u = l + (r - l)(i + 0.5) / nx", ("l", "r", "i", "nx")),
        Step("v", ex["v"], "v = b + (t - b)(j + 0.5) / ny", ("b", "t", "j", "ny")),
        Step("e", ex["origin"], "e = E + u U + v V", ("E", "U", "V", "u", "v")),
        Step("d", ex["d"], "d = s - e = -W", ("W",)),
        *_lecture_steps("", ex, "e"),
    )
    return Exercise("plane", seed, variant, inputs, statement, steps, (practice,), (ex,))


# --- sphere ------------------------------------------------------------------


def _sphere_inputs(rng, variant):
    while True:
        e, d, R = point(rng, -10, 10), point(rng, -6, 6), rng.randint(RADII[0], 6)
        if variant == "tangent":
            d[rng.randrange(3)] = 0  # a zero component leaves an axis perpendicular to d
        if not any(d):
            continue
        k = rng.randint(1, 4)
        offset = point(rng, -R, R)
        if variant == "tangent":
            axis = next(a for a in range(3) if d[a] == 0)
            offset = [0, 0, 0]
            offset[axis] = rng.choice((-R, R))
        along = {"inside": 0, "behind": -k - R}.get(variant, k + R)
        c = [a + along * b + o for a, b, o in zip(e, d, offset)]
        s = [a + b for a, b in zip(e, d)]
        if in_range(c) and in_range(s) and classify(e, d, c, R) == variant:
            return e, s, c, R


def _shading_steps(ex, c, R, kd, P, l):
    """p, n, L of the lecture's nearest hit (none, none, the background 0 without one).

    n is the lecture's (p - c) / R, turned towards the ray's origin when that is inside
    (C < 0), as the renderer shades it; at a tangent ray the renderer's own side is a coin
    flip (d . n = 0), so n and L are computed here by the lecture's rule.
    """
    t, p = nearest_point(ex)
    if p is None:
        return (Step("p", None, "p = e + t d: no root t > 0, no hit", ("e", "d", "t1", "t2")),
                Step("n", None, "no hit, no normal", ("p",)),
                Step("L", 0.0, "no hit: the background, 0", ("p",)))
    side = 1.0 if ex["spheres"][0]["C"] > 0 else -1.0
    n = vec(side * (np.asarray(p) - np.asarray(vec(c))) / R)
    L = float(kd) * float(P) * max(0.0, float(np.dot(n, vec(l))))
    return (Step("p", p, "p = e + t d, t the smaller root > 0", ("e", "d", "t1", "t2")),
            Step("n", n, "n = (p - c) / R, turned towards the ray's origin", ("p", "c", "R")),
            Step("L", L, "L = kd P max(0, n . l)", ("kd", "P", "n", "l")))


def sphere(seed, variant):
    rng = random.Random(f"sphere:{seed}")
    e, s, c, R = _sphere_inputs(rng, variant)
    kd, P = rng.choice(KD), rng.choice(POWERS)
    l_int, l_len = rational_unit(rng)
    l = [Fraction(x, l_len) for x in l_int]
    inputs = {"e": e, "s": s, "c": c, "R": R, "kd": kd, "P": P, "l": l}
    statement = (
        f"A ray $\\mathbf{{p}} = \\mathbf{{e}} + t(\\mathbf{{s}} - \\mathbf{{e}})$ starts at "
        f"$\\mathbf{{e}} = {num(e)}$ and passes through $\\mathbf{{s}} = {num(s)}$ at $t = 1$. The sphere "
        f"has centre $\\mathbf{{c}} = {num(c)}$ and radius $R = {R}$, colour $k_d = {num(kd)}$; a distant "
        f"light of intensity $P = {P}$ lies in the unit direction "
        f"$\\mathbf{{l}} = {num(l_int)} / {l_len}$. Find $\\mathbf{{d}}$, $A$, $B$, $C$, $D$, the roots "
        "$t_1 \\ge t_2$, the first point $\\mathbf{p}$ the ray hits (for $t > 0$), its unit normal "
        "$\\mathbf{n}$ on the side the ray comes from, and the Lambert colour "
        "$L = k_d P \\max(0, \\mathbf{n} \\cdot \\mathbf{l})$ (0, the background, if nothing is hit)."
    )
    camera_frame = _ray_camera_frame(e, s)
    camera = Camera(e, *camera_frame, -1.0, 1.0, -1.0, 1.0, _FRAME_RASTER, _FRAME_RASTER)
    note = "the problem's scene has a camera at e looking towards s, its centre pixel sees along the ray"
    practice = Practice(f"sphere-{seed}", statement, camera, sphere_scene(c, R, kd, P, l),
                        (("ray", vec(e), vec(s)),), notes=(note,))
    ex = explain_ray(practice.scene, vec(e), vec(s), SETTINGS, camera=camera, notes=practice.notes)
    root = ex["spheres"][0]
    steps = (
        Step("d", ex["d"], "d = s - e", ("e", "s")),
        *_lecture_steps("", ex, "e"),
        Step("t1", root["t1"] if root["D"] >= 0 else None, "t1 = (-B + sqrt D) / 2A", ("A", "B", "D")),
        Step("t2", root["t2"] if root["D"] >= 0 else None, "t2 = (-B - sqrt D) / 2A", ("A", "B", "D")),
        *_shading_steps(ex, c, R, kd, P, l),
    )
    return Exercise("sphere", seed, variant, inputs, statement, steps, (practice,), (ex,))


def _ray_camera_frame(e, s):
    up = (0.0, 0.0, 1.0) if any(np.cross(np.subtract(s, e), (0, 0, 1))) else (0.0, 1.0, 0.0)
    return look_at(vec(e), vec(s), up)


# --- projection --------------------------------------------------------------


def _projection_rays(E, U, V, W, u, v, dist):
    """(origin, d) of the orthographic and the perspective ray of the pixel at u, v, exactly."""
    orthographic = (_add((1, E), (u, U), (v, V)), [-x for x in W])
    perspective = (E, _add((-dist, W), (u, U), (v, V)))
    return orthographic, perspective


def _projection_sphere(rng, variant, E, U, V, W, rays):
    while True:
        R = rng.randint(RADII[0], 6)
        k, spread = (rng.randint(0, R), R) if variant == "inside" else (rng.randint(3, 14), R + 3)
        c = _add((1, E), (rng.randint(-spread, spread), U), (rng.randint(-spread, spread), V), (-k, W))
        if not in_range(c):
            continue
        seen = [classify(origin, d, c, R) for origin, d in rays]
        wanted = {
            "hit": seen == ["hit", "hit"],
            "inside": seen[1] == "inside",
            "miss": sorted(seen) == ["hit", "miss"],
        }[variant]
        if wanted:
            return _ints(c), R


def _projection_steps(prefix, ex):
    t, p = nearest_point(ex)
    return (
        Step(f"{prefix}e", ex["origin"], "e = E + u U + v V" if prefix == "orthographic." else "e = E",
             ("E", "U", "V", "u", "v")),
        Step(f"{prefix}d", ex["d"], "d = -W" if prefix == "orthographic." else "d = -d W + u U + v V",
             ("W", "U", "V", "u", "v")),
        *_lecture_steps(prefix, ex, f"{prefix}e"),
        Step(f"{prefix}t", t, "t: the smaller root (-B -+ sqrt D) / 2A that is > 0, or none",
             (f"{prefix}A", f"{prefix}B", f"{prefix}D")),
        Step(f"{prefix}p", p, "p = e + t d", (f"{prefix}e", f"{prefix}t", f"{prefix}d")),
    )


def projection(seed, variant):
    rng = random.Random(f"projection:{seed}")
    U, V, W = axis_frame(rng)
    E = point(rng, -10, 10)
    (l, r, nx), (b, t, ny) = window(rng), window(rng)
    dist = rng.randint(*DISTANCES)
    i, j = rng.randrange(nx), rng.randrange(ny)
    u, v = pixel_coordinate(l, r, nx, i), pixel_coordinate(b, t, ny, j)
    c, R = _projection_sphere(rng, variant, E, U, V, W, _projection_rays(E, U, V, W, u, v, dist))
    inputs = {"E": E, "U": U, "V": V, "W": W, "l": l, "r": r, "b": b, "t": t, "nx": nx, "ny": ny, "d": dist,
              "i": i, "j": j, "c": c, "R": R}
    statement = (
        f"Camera frame $\\mathbf{{E}} = {num(E)}$, $\\mathbf{{U}} = {num(U)}$, $\\mathbf{{V}} = {num(V)}$, "
        f"$\\mathbf{{W}} = {num(W)}$; image plane $l = {l}$, $r = {r}$, $b = {b}$, $t = {t}$ at distance "
        f"$d = {dist}$; raster ${nx} \\times {ny}$. For pixel $(i, j) = ({i}, {j})$ give $u$, $v$ and, for an "
        "orthographic camera (origin $\\mathbf{E} + u\\mathbf{U} + v\\mathbf{V}$, direction "
        "$-\\mathbf{W}$) and for a perspective one (origin $\\mathbf{E}$, direction "
        "$-d\\mathbf{W} + u\\mathbf{U} + v\\mathbf{V}$), the ray's $\\mathbf{e}$ and $\\mathbf{d}$, "
        f"$A$, $B$, $C$, $D$ for the sphere $\\mathbf{{c}} = {num(c)}$, $R = {R}$, the first $t > 0$ it "
        "hits (or none) and the point $\\mathbf{p} = \\mathbf{e} + t\\mathbf{d}$."
    )
    practices, explanations = [], []
    for projection_kind in (ORTHOGRAPHIC, PERSPECTIVE):
        camera = Camera(E, U, V, W, l, r, b, t, nx, ny, projection=projection_kind, d=float(dist))
        practice = Practice(f"projection-{seed}-{projection_kind.lower()}", statement, camera,
                            sphere_scene(c, R, l=W), (("pixel", i, j),))
        practices.append(practice)
        explanations.append(explain_pixel(camera, practice.scene, i, j, SETTINGS))
    steps = (
        Step("u", explanations[0]["u"], "u = l + (r - l)(i + 0.5) / nx", ("l", "r", "i", "nx")),
        Step("v", explanations[0]["v"], "v = b + (t - b)(j + 0.5) / ny", ("b", "t", "j", "ny")),
        *_projection_steps("orthographic.", explanations[0]),
        *_projection_steps("perspective.", explanations[1]),
    )
    return Exercise("projection", seed, variant, inputs, statement, steps, tuple(practices), tuple(explanations))


GENERATORS = {"frame": frame, "plane": plane, "sphere": sphere, "projection": projection}
