"""The textbook's construction as plain data: what to draw, where, in which colour (bpy-free).

construction_parts(camera, explanation) lists the parts of the drawing: the camera frame (e and
the u, v, w axes, labelled), the image-plane rectangle at l, r, b, t with its nx x ny pixel grid
(thinned to at most MAX_GRID_LINES lines a side), the chosen pixel, its viewing ray from its
origin to its first hit and on to the second root, the end point s, the hit points, and at the
first hit the normal n, the direction l to each light and the rays that go on (mirror, glass).
Coordinates are world space. blender/construction.py makes Blender objects of them.
"""

import math

import numpy as np

MAX_GRID_LINES = 32

COLOURS = {
    "u": (0.9, 0.15, 0.1, 1.0), "v": (0.15, 0.75, 0.15, 1.0), "w": (0.2, 0.35, 0.95, 1.0),
    "frame": (0.95, 0.95, 0.95, 1.0), "plane": (0.95, 0.8, 0.2, 1.0), "grid": (0.6, 0.55, 0.35, 1.0),
    "pixel": (1.0, 0.45, 0.0, 1.0), "ray": (0.95, 0.95, 0.95, 1.0), "inside": (0.5, 0.5, 0.5, 1.0),
    "hit": (1.0, 0.2, 0.8, 1.0), "n": (0.2, 0.9, 0.9, 1.0), "lit": (1.0, 0.9, 0.1, 1.0),
    "shadow": (0.35, 0.35, 0.35, 1.0), "reflected": (0.75, 0.75, 1.0, 1.0), "refracted": (0.3, 0.95, 0.6, 1.0),
}

# Sizes relative to the drawing's scale a = half the larger side of the image-plane window.
LINE_RADIUS = 0.012
GRID_RADIUS = 0.004
POINT_RADIUS = 0.04
LABEL_SIZE = 0.2


def grid_indices(n, max_lines=MAX_GRID_LINES):
    """Grid line positions 0..n, every step-th, always with both borders."""
    step = max(1, math.ceil(n / max_lines))
    lines = list(range(0, n, step))
    return lines + [n] if lines[-1] != n else lines


def drawing_scale(camera, scale=None):
    """a: the length of the frame axes, n and l; half the larger side of the window by default."""
    return 0.5 * max(camera.r - camera.l, camera.t - camera.b) if scale is None else float(scale)


def plane_point(camera, u, v):
    """World point at image-plane coordinates (u, v): e + u u + v v - d w (d = 0 when orthographic)."""
    depth = camera.d if camera.is_perspective else 0.0
    return camera.e + u * camera.u + v * camera.v - depth * camera.w


def construction_parts(camera, explanation, scale=None):
    """What to draw, as plain data: a list of dicts with key, name, kind and coordinates.

    kind "curve": "polylines", a list of (m, 3) arrays (closed when "closed").
    kind "point": "location". kind "label": "location", "text".
    scale: a, the length of the frame axes, n and l (see drawing_scale).
    """
    a = drawing_scale(camera, scale)
    e = camera.e
    parts = [{"key": "e", "name": "e (viewpoint)", "kind": "point", "location": e, "colour": "frame"}]
    for axis in ("u", "v", "w"):
        tip = e + a * getattr(camera, axis)
        parts.append({"key": f"{axis}_axis", "name": f"{axis} axis", "kind": "curve", "colour": axis,
                      "polylines": [np.array([e, tip])]})
        parts.append({"key": f"{axis}_label", "name": f"label {axis}", "kind": "label", "text": axis,
                      "location": tip + 0.05 * a * getattr(camera, axis), "colour": axis})
    parts.append({"key": "e_label", "name": "label e", "kind": "label", "text": "e",
                  "location": e - 0.12 * a * (camera.u + camera.v), "colour": "frame"})
    l, r, b, t = camera.l, camera.r, camera.b, camera.t
    corners = np.array([plane_point(camera, u, v) for u, v in ((l, b), (r, b), (r, t), (l, t))])
    parts.append({"key": "image_plane", "name": "image plane l r b t", "kind": "curve", "colour": "plane",
                  "polylines": [corners], "closed": True})
    grid = []
    for i in grid_indices(camera.nx)[1:-1]:
        u = l + (r - l) * i / camera.nx
        grid.append(np.array([plane_point(camera, u, b), plane_point(camera, u, t)]))
    for j in grid_indices(camera.ny)[1:-1]:
        v = b + (t - b) * j / camera.ny
        grid.append(np.array([plane_point(camera, l, v), plane_point(camera, r, v)]))
    if grid:
        parts.append({"key": "pixel_grid", "name": "pixel grid", "kind": "curve", "colour": "grid",
                      "polylines": grid, "radius": GRID_RADIUS})
    centre = plane_point(camera, 0.5 * (l + r), 0.5 * (b + t))
    for key, corner, text in (("lb_label", corners[0], "(l, b)"), ("rt_label", corners[2], "(r, t)")):
        outward = (corner - centre) / np.linalg.norm(corner - centre)
        parts.append({"key": key, "name": f"label {text}", "kind": "label", "text": text,
                      "location": corner + 0.15 * a * outward, "colour": "plane"})
    query = explanation["query"]
    if query["kind"] == "pixel":
        i, j = query["i"], query["j"]
        u0, u1 = l + (r - l) * i / camera.nx, l + (r - l) * (i + 1) / camera.nx
        v0, v1 = b + (t - b) * j / camera.ny, b + (t - b) * (j + 1) / camera.ny
        cell = np.array([plane_point(camera, u, v) for u, v in ((u0, v0), (u1, v0), (u1, v1), (u0, v1))])
        parts.append({"key": "pixel", "name": f"pixel ({i}, {j})", "kind": "curve", "colour": "pixel",
                      "polylines": [cell], "closed": True, "radius": 1.5 * LINE_RADIUS})
    parts += ray_parts(explanation, a)
    return parts


def ray_parts(explanation, a):
    """The viewing ray, s, the hit points, n and l of one explanation."""
    origin = np.array(explanation["origin"])
    end = np.array(explanation["end"])
    d = np.array(explanation["d"])
    parts = [
        {"key": "s", "name": "s (end point)", "kind": "point", "location": end, "colour": "ray", "size": 0.6},
        {"key": "s_label", "name": "label s", "kind": "label", "text": "s",
         "location": end + 0.08 * a * _side(d), "colour": "ray"},
    ]
    near = explanation["nearest"]
    if near is None:
        length = max(float(np.linalg.norm(d)), 4.0 * a)
        far_end = origin + length * d / np.linalg.norm(d)
        parts.append({"key": "ray", "name": "viewing ray (misses)", "kind": "curve", "colour": "ray",
                      "polylines": [np.array([origin, far_end])]})
        return parts
    p = np.array(near["p"])
    parts.append({"key": "ray", "name": "viewing ray", "kind": "curve", "colour": "ray",
                  "polylines": [np.array([origin, p])]})
    spheres = explanation["spheres"]
    # A flat or convex mesh has one hit point on the ray, p (no second root to draw).
    step = spheres[near["index"]] if near["index"] < len(spheres) else {"t1": 0.0, "t2": 0.0}
    root = near.get("root")
    first_name = {"t1": "P1", "t2": "P2"}.get(root, "p")
    parts.append({"key": "first_hit", "name": f"{first_name} (first hit)", "kind": "point", "location": p,
                  "colour": "hit"})
    parts.append({"key": "first_hit_label", "name": f"label {first_name}", "kind": "label", "text": first_name,
                  "location": p + 0.1 * a * _side(d), "colour": "hit"})
    if root == "t2" and step["t1"] > step["t2"]:
        second = np.array(step["P1"])
        parts.append({"key": "inside", "name": "ray inside, to t1", "kind": "curve", "colour": "inside",
                      "polylines": [np.array([p, second])], "radius": 0.6 * LINE_RADIUS})
        parts.append({"key": "second_hit", "name": "P1 (second root)", "kind": "point", "location": second,
                      "colour": "inside"})
        parts.append({"key": "second_hit_label", "name": "label P1", "kind": "label", "text": "P1",
                      "location": second + 0.1 * a * _side(d), "colour": "inside"})
    shading = explanation["shading"]
    n = np.array(shading["n"])
    parts.append({"key": "n", "name": "n (normal)", "kind": "curve", "colour": "n",
                  "polylines": [np.array([p, p + a * n])]})
    parts.append({"key": "n_label", "name": "label n", "kind": "label", "text": "n",
                  "location": p + 1.1 * a * n, "colour": "n"})
    many = len(shading["lights"]) > 1
    for light in shading["lights"]:
        k = light["index"]
        direction = np.array(light["l"])
        text = f"l{k}" if many else "l"
        colour = "lit" if light["status"].startswith("lit") else "shadow"
        parts.append({"key": f"l{k}", "name": f"l (light {k})", "kind": "curve", "colour": colour,
                      "polylines": [np.array([p, p + a * direction])]})
        parts.append({"key": f"l{k}_label", "name": f"label l{k}", "kind": "label", "text": text,
                      "location": p + 1.1 * a * direction, "colour": colour})
    parts += bounce_parts(shading, p, a)
    return parts


def bounce_parts(shading, p, a):
    """The rays that go on from the hit (a mirror's or glass's reflected r, glass's refracted t),
    each to what it meets, or 4a long into the background."""
    parts = []
    for b, bounce in enumerate(shading.get("bounces", [])):
        direction = np.array(bounce["direction"])
        reach = bounce["distance"] if np.isfinite(bounce["distance"]) else 4.0 * a
        text = "r" if bounce["kind"] == "reflected" else "t"
        tip = p + reach * direction
        parts.append({"key": f"bounce{b}", "name": f"{text} ({bounce['kind']}, sees {bounce['sees']})", "kind": "curve",
                      "colour": bounce["kind"], "polylines": [np.array([p, tip])], "radius": 0.8 * LINE_RADIUS})
        parts.append({"key": f"bounce{b}_label", "name": f"label {text}", "kind": "label", "text": text,
                      "location": p + min(reach, a) * direction + 0.08 * a * _side(direction),
                      "colour": bounce["kind"]})
    return parts


def _side(d):
    """A unit vector across d, to set a label beside the ray."""
    d = np.asarray(d, dtype=np.float64)
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 * np.linalg.norm(d) else np.array([1.0, 0.0, 0.0])
    side = np.cross(d, helper)
    return side / np.linalg.norm(side)
