"""The textbook's construction drawn into the scene as real Blender objects.

In a collection of its own, "Raytrace Construction": the camera frame (e and
the u, v, w axes, labelled), the image-plane rectangle at l, r, b, t with its
nx x ny pixel grid (thinned to at most MAX_GRID_LINES lines a side), the chosen
pixel's viewing ray from its origin to its first hit and on to the second root,
the end point s, the hit points, and at the first hit the normal n and the
direction l to each light. Coordinates are world space: curves and points sit
exactly at the computed positions (to Blender's float32 storage).

The collection is hidden for renders, so neither Blender's renders nor the
tracer's scene reader see it. Drawing again replaces it; clearing removes it
with every datablock it made. Nothing else in the file changes.
"""

import math

import bpy
import bmesh  # noqa: I001  (bmesh exists only once bpy is imported)
import numpy as np
from mathutils import Matrix

from ..core.explain import format_explanation
from ..core.errors import UserError
from .explain import explain_pixel, read_and_explain_pixel
from .images import OWN_IMAGE
from .notes import wrapped

COLLECTION_NAME = "Raytrace Construction"
TEXT_NAME = "Raytrace Explain"  # the Text datablock Explain Pixel writes its steps into
MAX_GRID_LINES = 32
PART_KEY = "raytrace_part"
FONTS_KEY = "raytrace_added_fonts"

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


# --- Blender objects ----------------------------------------------------------


def find_collection(scene):
    """The construction collection linked to this scene, or None."""
    for child in scene.collection.children:
        if child.get(PART_KEY) == "collection":
            return child
    return None


def clear_construction(scene):
    """Remove the construction collection and every datablock it made. True if there was one."""
    collection = find_collection(scene)
    if collection is None:
        return False
    fonts = list(collection.get(FONTS_KEY, []))
    data = []
    for obj in list(collection.objects):
        if obj.data is not None:
            data.append(obj.data)
        bpy.data.objects.remove(obj)
    materials = []
    for block in data:
        materials += [m for m in getattr(block, "materials", []) if m is not None]
        if block.users == 0:
            _remove_data(block)
    for material in set(materials):
        if material.users == 0:
            bpy.data.materials.remove(material)
    # Blender 3.4 keeps one user on a font after its last text is removed (a new text counts
    # 5 users on Bfont, its removal takes 4), so "unused" is asked of the remaining texts, and
    # the stale count is cleared before the removal, which would otherwise print
    # "ERROR (bke.lib_id_delete) ... Deleting VFont ... which still has 1 users".
    in_use = {font.name for text in bpy.data.curves if isinstance(text, bpy.types.TextCurve)
              for font in (text.font, text.font_bold, text.font_italic, text.font_bold_italic) if font}
    for name in fonts:
        font = bpy.data.fonts.get(name)
        if font is not None and name not in in_use:
            font.user_clear()
            bpy.data.fonts.remove(font)
    bpy.data.collections.remove(collection)
    return True


def _remove_data(block):
    if isinstance(block, bpy.types.Mesh):
        bpy.data.meshes.remove(block)
    elif isinstance(block, bpy.types.Curve):  # TextCurve is a Curve
        bpy.data.curves.remove(block)


class _Builder:
    """Makes the objects of construction_parts in one new collection."""

    def __init__(self, scene, camera, a):
        self.a = a
        # Labels lie in the image plane's orientation, so they read upright from the camera.
        self.basis = Matrix(np.column_stack((camera.u, camera.v, camera.w)).tolist()).to_4x4()
        self.collection = bpy.data.collections.new(COLLECTION_NAME)
        self.collection[PART_KEY] = "collection"
        self.collection.hide_render = True
        scene.collection.children.link(self.collection)
        self.materials = {}
        self.point_meshes = {}
        self.fonts_before = {font.name for font in bpy.data.fonts}

    def material(self, role):
        if role not in self.materials:
            material = bpy.data.materials.new(f"{COLLECTION_NAME} {role}")
            material.diffuse_color = COLOURS[role]
            self.materials[role] = material
        return self.materials[role]

    def link(self, part, obj, data=None):
        obj[PART_KEY] = part["key"]
        # Hidden for renders one by one as well: a curve's evaluated mesh is an
        # instance, which a reader may not trace back to the collection.
        obj.hide_render = True
        obj.color = COLOURS[part["colour"]]
        if data is not None and not data.materials:
            data.materials.append(self.material(part["colour"]))
        self.collection.objects.link(obj)
        return obj

    def curve(self, part):
        data = bpy.data.curves.new(part["name"], "CURVE")
        data.dimensions = "3D"
        data.bevel_depth = part.get("radius", LINE_RADIUS) * self.a
        data.bevel_resolution = 2
        for line in part["polylines"]:
            spline = data.splines.new("POLY")
            spline.points.add(len(line) - 1)
            for point, xyz in zip(spline.points, line):
                point.co = (xyz[0], xyz[1], xyz[2], 1.0)
            spline.use_cyclic_u = bool(part.get("closed"))
        return self.link(part, bpy.data.objects.new(part["name"], data), data)

    def point(self, part):
        size = part.get("size", 1.0)
        mesh = self.point_meshes.get((part["colour"], size))
        if mesh is None:
            mesh = bpy.data.meshes.new(f"{COLLECTION_NAME} point")
            bm = bmesh.new()
            bmesh.ops.create_icosphere(bm, subdivisions=2, radius=POINT_RADIUS * size * self.a)
            bm.to_mesh(mesh)
            bm.free()
            self.point_meshes[(part["colour"], size)] = mesh
        obj = bpy.data.objects.new(part["name"], mesh)
        obj.location = tuple(part["location"])
        return self.link(part, obj, mesh)

    def label(self, part):
        data = bpy.data.curves.new(part["name"], "FONT")
        data.body = part["text"]
        data.size = LABEL_SIZE * self.a
        data.align_x = "CENTER"
        data.align_y = "CENTER"
        obj = bpy.data.objects.new(part["name"], data)
        obj.matrix_world = Matrix.Translation(tuple(part["location"])) @ self.basis
        return self.link(part, obj, data)

    def finish(self):
        added = sorted({font.name for font in bpy.data.fonts} - self.fonts_before)
        self.collection[FONTS_KEY] = added
        return self.collection


def draw_parts(scene, camera, parts, scale=None):
    """Replace the scene's construction with objects for `parts`; returns the collection."""
    clear_construction(scene)
    builder = _Builder(scene, camera, drawing_scale(camera, scale))
    makers = {"curve": builder.curve, "point": builder.point, "label": builder.label}
    for part in parts:
        makers[part["kind"]](part)
    return builder.finish()


def draw_construction_for(scene, camera, explanation, scale=None):
    """Draw the construction of a core Camera and an explanation (core.explain) into `scene`."""
    return draw_parts(scene, camera, construction_parts(camera, explanation, scale), scale)


def draw_construction(scene, i, j, depsgraph=None, scale=None, **settings):
    """Read `scene`, explain pixel (i, j) and draw its construction; returns (collection, explanation)."""
    reading, explanation = read_and_explain_pixel(scene, i, j, depsgraph, settings)
    return draw_construction_for(scene, reading.camera, explanation, scale), explanation


# --- operators ----------------------------------------------------------------

# The last explanation per scene, for the panel read-out (never stored in the file).
LAST_EXPLANATION = {}


def _pixel(operator, scene):
    """The operator's (i, j), else the scene's explain_pixel_i / _j."""
    from .properties import chosen_pixel

    props = getattr(scene, "raytrace", None)
    scene_i, scene_j = chosen_pixel(scene) if props is not None else (0, 0)
    i = operator.i if operator.properties.is_property_set("i") or props is None else scene_i
    j = operator.j if operator.properties.is_property_set("j") or props is None else scene_j
    return int(i), int(j)


def _settings_of(scene):
    from .api import settings_from_scene

    return settings_from_scene(scene)


def _run_on_pixel(operator, context, action):
    """Run action(scene, i, j, depsgraph, **settings) for the operator's pixel; keep its explanation
    for the panel, and turn a UserError into the operator's error report."""
    scene = context.scene
    i, j = _pixel(operator, scene)
    try:
        explanation = action(scene, i, j, context.evaluated_depsgraph_get(), **_settings_of(scene))
    except UserError as error:
        operator.report({"ERROR"}, str(error))
        return {"CANCELLED"}
    # The panel's summary is of this camera's pixel: it goes when the camera does.
    explanation["camera_object"] = scene.camera.name_full if scene.camera else None
    LAST_EXPLANATION[scene.name_full] = explanation
    return {"FINISHED"}


def _poll_camera(cls, context):
    scene = getattr(context, "scene", None)
    if scene is None or scene.camera is None:
        if hasattr(cls, "poll_message_set"):
            cls.poll_message_set("The scene needs an active camera")
        return False
    return True


class _PixelOperator:
    """The pixel (i, j) an operator works on; it needs the scene's camera."""

    i: bpy.props.IntProperty(name="i", description="Column of the pixel (0 = left)", default=0, min=0)
    j: bpy.props.IntProperty(name="j", description="Row of the pixel (0 = bottom)", default=0, min=0)

    @classmethod
    def poll(cls, context):
        return _poll_camera(cls, context)


class RAYTRACE_OT_draw_construction(_PixelOperator, bpy.types.Operator):
    """Draw the camera frame, image plane, pixel grid and the chosen pixel's ray, hits, n and l into the scene"""

    bl_idname = "raytrace.draw_construction"
    bl_label = "Draw Construction"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        def draw(scene, i, j, depsgraph, **settings):
            collection, explanation = draw_construction(scene, i, j, depsgraph, **settings)
            self.report({"INFO"}, f"Drew the construction of pixel ({i}, {j}) in '{collection.name}'")
            return explanation

        return _run_on_pixel(self, context, draw)


class RAYTRACE_OT_clear_construction(bpy.types.Operator):
    """Remove the construction collection and everything it made"""

    bl_idname = "raytrace.clear_construction"
    bl_label = "Clear Construction"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        scene = getattr(context, "scene", None)
        if scene is None or find_collection(scene) is None:
            if hasattr(cls, "poll_message_set"):
                cls.poll_message_set("There is no construction to clear")
            return False
        return True

    def execute(self, context):
        clear_construction(context.scene)
        LAST_EXPLANATION.pop(context.scene.name_full, None)
        return {"FINISHED"}


class RAYTRACE_OT_explain_pixel(_PixelOperator, bpy.types.Operator):
    """The lecture's solution steps for one pixel, with this scene's numbers, into the Text datablock 'Raytrace Explain'"""

    bl_idname = "raytrace.explain_pixel"
    bl_label = "Explain Pixel"

    def execute(self, context):
        def explain(scene, i, j, depsgraph, **settings):
            explanation = explain_pixel(scene, i, j, depsgraph=depsgraph, **settings)
            text = write_explanation_text(explanation)
            shown = show_text(context, text)
            colour = ", ".join(f"{c:.4g}" for c in explanation["pixel_colour"])
            where = "in the Text Editor" if shown else "in the Text Editor (open it)"
            self.report({"INFO"}, f"Pixel ({i}, {j}): L = [{colour}]; every step in '{text.name}' {where}")
            return explanation

        return _run_on_pixel(self, context, explain)


def readout_lines(scene):
    """The last explanation of `scene` as text lines for a panel, or []."""
    explanation = LAST_EXPLANATION.get(scene.name_full)
    return format_explanation(explanation, misses=False).splitlines() if explanation else []


def summary_lines(scene):
    """Two short lines on the last explained pixel, or [] (also once its camera is gone or changed)."""
    explanation = LAST_EXPLANATION.get(scene.name_full)
    camera = getattr(scene, "camera", None)
    if not explanation or camera is None or explanation.get("camera_object") != camera.name_full:
        return []
    query, near = explanation["query"], explanation["nearest"]
    pixel = f"({query['i']}, {query['j']})" if query.get("kind") == "pixel" else "the ray"
    if near is None:
        hit = f"Pixel {pixel}: no sphere, background"
    else:
        hit = f"Pixel {pixel}: {near['name']} at t = {near['t']:.4g}"
    colour = ", ".join(f"{c:.3g}" for c in explanation["pixel_colour"])
    return [hit, f"L = [{colour}]"]


def write_explanation_text(explanation):
    """The full steps into the Text datablock TEXT_NAME (created once, then rewritten); returns it.

    A Text of that name the user made is never changed (as images, blender/images.ensure_image):
    ours carries the OWN_IMAGE mark, and is the first such Text by name ("Raytrace Explain.001", ...).
    """
    text = explanation_text()
    if text is None:
        text = bpy.data.texts.new(TEXT_NAME)
        text[OWN_IMAGE] = True
    text.from_string(format_explanation(explanation) + "\n")
    return text


def explanation_text():
    """The Text this add-on made for its explanations, or None."""
    ours = [text for text in bpy.data.texts if text.get(OWN_IMAGE) and text.name.startswith(TEXT_NAME)]
    return min(ours, key=lambda text: text.name, default=None)


def show_text(context, text):
    """Show `text` in a Text Editor: one already open, else a new window (as Blender's Info log opens)."""
    window_manager = context.window_manager
    if window_manager is None or bpy.app.background:
        return False
    for window in window_manager.windows:
        for area in window.screen.areas:
            if area.type == "TEXT_EDITOR":
                area.spaces.active.text = text
                area.tag_redraw()
                return True
    before = set(window_manager.windows[:])
    with context.temp_override(window=context.window or window_manager.windows[0]):
        bpy.ops.screen.info_log_show()
    new = [window for window in window_manager.windows if window not in before]
    if not new:
        return False
    area = new[0].screen.areas[0]
    area.type = "TEXT_EDITOR"
    space = area.spaces.active
    space.text = text
    space.show_word_wrap = True
    space.show_syntax_highlight = False  # the steps are prose and formulas, not Python
    space.top = 0
    return True


def draw_pixel_panel(layout, scene, width=None):
    """The Teaching panel: the pixel (i, j), the pick tool, Explain, and the last explanation in short,
    its lines wrapped to `width` characters (notes.label_width of the panel's region; None: 60)."""

    props = getattr(scene, "raytrace", None)
    if props is not None:
        layout.use_property_split = True
        layout.use_property_decorate = False
        col = layout.column(align=True)
        col.prop(props, "explain_pixel_i", text="Pixel i")
        col.prop(props, "explain_pixel_j", text="j")
        if props.explain_pixel_i < 0 or props.explain_pixel_j < 0:
            from .properties import chosen_pixel

            col.label(text="-1: the middle, ({}, {})".format(*chosen_pixel(scene)))
    col = layout.column()
    col.operator("raytrace.pick_pixel", icon="EYEDROPPER")
    col.operator(RAYTRACE_OT_explain_pixel.bl_idname, icon="INFO")
    lines = summary_lines(scene)
    if lines:
        box = layout.box()
        column = box.column(align=True)
        for line in lines:
            for part in wrapped(line, width or 60):
                column.label(text=part)
        # Two short lines: the one line was cut at the sidebar's default width ("All steps: T…ace Explain'").
        column.label(text="All steps: Text Editor,", icon="TEXT")
        column.label(text=f"'{TEXT_NAME}'")


def draw_construction_panel(layout):
    col = layout.column()
    col.operator(RAYTRACE_OT_draw_construction.bl_idname, icon="OUTLINER_OB_CAMERA")
    col.operator(RAYTRACE_OT_clear_construction.bl_idname, icon="X")


classes = (RAYTRACE_OT_draw_construction, RAYTRACE_OT_clear_construction, RAYTRACE_OT_explain_pixel)
