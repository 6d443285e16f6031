"""The textbook's construction as plain data: what to draw, where, in which colour (bpy-free).

construction_parts(camera, explanation) lists the parts of the drawing: the camera frame (e and
the u, v, w axes, labelled), the image-plane rectangle at l, r, b, t with its nx x ny pixel grid
(thinned to at most MAX_GRID_LINES lines a side), the chosen pixel, its viewing ray from its
origin to its first hit and on to the second root, the end point s, the hit points, and at the
first hit the normal n, the direction l to each light and the rays that go on (mirror, glass).
Coordinates are world space. blender/construction.py makes Blender objects of them.
"""

import math
from dataclasses import dataclass

import numpy as np

MAX_GRID_LINES = 32

COLOURS = {
    "u": (0.9, 0.15, 0.1, 1.0), "v": (0.15, 0.75, 0.15, 1.0), "w": (0.2, 0.35, 0.95, 1.0),
    "frame": (0.95, 0.95, 0.95, 1.0), "plane": (0.95, 0.8, 0.2, 1.0), "grid": (0.6, 0.55, 0.35, 1.0),
    "pixel": (1.0, 0.45, 0.0, 1.0), "ray": (0.95, 0.95, 0.95, 1.0), "inside": (0.5, 0.5, 0.5, 1.0),
    "hit": (1.0, 0.2, 0.8, 1.0), "n": (0.2, 0.9, 0.9, 1.0), "lit": (1.0, 0.9, 0.1, 1.0),
    "shadow": (0.35, 0.35, 0.35, 1.0), "reflected": (0.75, 0.75, 1.0, 1.0), "refracted": (0.3, 0.95, 0.6, 1.0),
}

# Sizes relative to the drawing's scale a = half the larger side of the image-plane window: the
# sizes without a view, and with one the largest of the parts a camera view sees at the plane's
# scale (the camera frame at e and the image plane), which would cover the picture there.
LINE_RADIUS = 0.012
GRID_RADIUS = 0.004
POINT_RADIUS = 0.04
LABEL_SIZE = 0.2
# Sizes on the screen of the view the drawing is made for (DrawingView), in its pixels: lines 3
# pixels wide, points 10 across, labels' letters about 16 tall, n and l at least HIT_PX long; the pixel grid's lines at most GRID_CELL_FRACTION
# of their spacing on each side (in a camera view the grid lies over the picture: 4 % of it).
LINE_PX = 1.5
POINT_PX = 5.0
LABEL_PX = 32.0  # Blender's text size is its em: a lower-case letter about half of it
GRID_PX = 0.5
GRID_CELL_FRACTION = 0.02
HIT_PX = 90.0
# The parts a camera view sees at the plane's scale (at e, in the image plane), each capped at its
# size relative to a times this; the others (the ray beyond the plane, hits, n, l) are sized by the
# view alone. e's labels lie in the plane through e, which a camera view clips (depth 0): uncapped.
# The viewing ray grows from nothing at its origin to its radius at its end: a cone from e, which a
# camera view sees as a dot of the same size all along (a cylinder from e would fill it).
TAPER = (0.0, 1.0)
AT_THE_CAMERA = {"e": 1.5, "u_axis": 2.5, "v_axis": 2.5, "w_axis": 2.5, "image_plane": 1.0, "pixel_grid": 1.0,
                 "pixel": 1.0, "lb_label": 1.0, "rt_label": 1.0, "s": 0.5, "s_label": 0.5}


@dataclass(frozen=True)
class DrawingView:
    """The view a drawing is sized for: its eye and unit forward direction (world space), and the
    world length of one of its screen pixels at depth 1 (perspective) or anywhere (orthographic)."""

    eye: tuple
    forward: tuple
    pixel: float
    perspective: bool

    def pixel_at(self, point):
        """The world length of one screen pixel at `point` (None behind a perspective view's eye)."""
        if not self.perspective:
            return self.pixel
        depth = float(np.dot(np.asarray(point, dtype=np.float64) - self.eye, self.forward))
        return self.pixel * depth if depth > 0.0 else None


def view_of(view_matrix, window_matrix, perspective, width):
    """The DrawingView of a 3D View: its view and window (projection) matrices, 4 x 4 row by row, and
    its region's width in pixels (the window matrix maps the view's width to 2 in x)."""
    to_world = np.linalg.inv(np.asarray(view_matrix, dtype=np.float64))
    pixel = 2.0 / (float(np.asarray(window_matrix)[0][0]) * width)
    return DrawingView(tuple(to_world[:3, 3]), tuple(-to_world[:3, 2]), pixel, bool(perspective))


def _step(n, max_lines=MAX_GRID_LINES):
    return max(1, math.ceil(n / max_lines))


def grid_indices(n, max_lines=MAX_GRID_LINES):
    """Grid line positions 0..n, every step-th, always with both borders."""
    step = _step(n, max_lines)
    lines = list(range(0, n, step))
    return lines + [n] if lines[-1] != n else lines


def drawing_scale(camera, scale=None):
    """a: the length of the frame axes, n and l; half the larger side of the window by default."""
    return 0.5 * max(camera.r - camera.l, camera.t - camera.b) if scale is None else float(scale)


def plane_point(camera, u, v):
    """World point at image-plane coordinates (u, v): e + u u + v v - d w (d = 0 when orthographic)."""
    depth = camera.d if camera.is_perspective else 0.0
    return camera.e + u * camera.u + v * camera.v - depth * camera.w


def construction_parts(camera, explanation, scale=None, view=None):
    """What to draw, as plain data: a list of dicts with key, name, kind and coordinates.

    kind "curve": "polylines", a list of (m, 3) arrays (closed when "closed"), "world_radius" (and
    "radii", a factor per point, where it tapers). kind "point": "location", "world_radius".
    kind "label": "location", "text", "world_size" (its height). Sizes in world units (sized).
    scale: a, the length of the frame axes, n and l (see drawing_scale).
    view: the DrawingView the sizes are for (None: sizes relative to a).
    """
    a = drawing_scale(camera, scale)
    return [sized(part, a, view) for part in _parts(camera, explanation, a, hit_scale(explanation, a, view))]


def hit_scale(explanation, a, view):
    """The length of n and l at the hit: a, or HIT_PX of the view's pixels there if that is longer."""
    near = explanation["nearest"]
    pixel = None if view is None or near is None else view.pixel_at(near["p"])
    return a if pixel is None else max(a, HIT_PX * pixel)


def sized(part, a, view):
    """The part with its world sizes: relative to a, or its size in the view's pixels at its place,
    capped for the parts a camera view sees at the plane's scale (AT_THE_CAMERA)."""
    kind = part["kind"]
    if kind == "curve":
        relative, pixels = part.get("radius", LINE_RADIUS), LINE_PX * part.get("radius", LINE_RADIUS) / LINE_RADIUS
        if part["key"] == "pixel_grid":
            pixels = GRID_PX
        anchor = np.concatenate(part["polylines"]).mean(axis=0)
    elif kind == "point":
        relative, pixels, anchor = POINT_RADIUS * part.get("size", 1.0), POINT_PX * part.get("size", 1.0), part["location"]
    else:
        relative, pixels, anchor = LABEL_SIZE, LABEL_PX, part["location"]
    size = relative * a
    pixel = None if view is None else view.pixel_at(anchor)
    if pixel is not None:
        cap = AT_THE_CAMERA.get(part["key"])
        size = pixels * pixel if cap is None else min(pixels * pixel, cap * size)
        if "spacing" in part:
            size = min(size, GRID_CELL_FRACTION * part["spacing"])
    return dict(part, **{"world_size" if kind == "label" else "world_radius": size})


def _parts(camera, explanation, a, a_hit):
    """The parts of construction_parts, their sizes relative to a ("radius", "size"); n and l a_hit long."""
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
        spacing = min((r - l) * _step(camera.nx) / camera.nx, (t - b) * _step(camera.ny) / camera.ny)
        parts.append({"key": "pixel_grid", "name": "pixel grid", "kind": "curve", "colour": "grid",
                      "polylines": grid, "radius": GRID_RADIUS, "spacing": spacing})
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
    parts += ray_parts(explanation, a_hit)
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
                      "polylines": [np.array([origin, far_end])], "radii": TAPER})
        return parts
    p = np.array(near["p"])
    parts.append({"key": "ray", "name": "viewing ray", "kind": "curve", "colour": "ray",
                  "polylines": [np.array([origin, p])], "radii": TAPER})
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
