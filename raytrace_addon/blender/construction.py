"""The textbook's construction drawn into the scene as real Blender objects.

In a collection of its own, "Raytrace Construction": the parts bridge/construction.py lists (the
camera frame, the image plane and its pixel grid, the chosen pixel's ray, hits, n and l), each
a curve, a point or a label. Coordinates are world space: curves and points sit exactly at the
computed positions (to Blender's float32 storage).

The collection is hidden for renders, so neither Blender's renders nor the
tracer's scene reader see it. Drawing again replaces it; clearing removes it
with every datablock it made. Nothing else in the file changes. Explain Pixel's steps go
into a Text datablock of ours (write_explanation_text).
"""

import bpy
import bmesh  # noqa: I001  (bmesh exists only once bpy is imported)
import numpy as np
from mathutils import Matrix

from ..bridge.construction import COLOURS, construction_parts, view_of
from ..core.errors import UserError
from ..core.explain import format_explanation
from .explain import read_and_explain_pixel
from .images import OWN_IMAGE

COLLECTION_NAME = "Raytrace Construction"
TEXT_NAME = "Raytrace Explain"  # the Text datablock Explain Pixel writes its steps into
PART_KEY = "raytrace_part"
FONTS_KEY = "raytrace_added_fonts"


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
    _hand_back(scene, collection)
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
        if material.users == 0 and PART_KEY in material:  # a material the user gave a line stays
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


def _hand_back(scene, collection):
    """What the user put into the construction collection (objects it did not make, collections) goes
    to the scene's own collection if it is in no other: it outlives the construction."""
    for obj in [obj for obj in collection.objects if PART_KEY not in obj]:
        if len(obj.users_collection) == 1:
            scene.collection.objects.link(obj)
        collection.objects.unlink(obj)
    for child in list(collection.children):
        if child.users == 1:
            scene.collection.children.link(child)
        collection.children.unlink(child)


def _remove_data(block):
    if isinstance(block, bpy.types.Mesh):
        bpy.data.meshes.remove(block)
    elif isinstance(block, bpy.types.Curve):  # TextCurve is a Curve
        bpy.data.curves.remove(block)


class _Builder:
    """Makes the objects of construction_parts in one new collection."""

    def __init__(self, scene, camera):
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
            material[PART_KEY] = "material"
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
        data.bevel_depth = part["world_radius"]
        data.bevel_resolution = 2
        for line in part["polylines"]:
            spline = data.splines.new("POLY")
            spline.points.add(len(line) - 1)
            for point, xyz, radius in zip(spline.points, line, part.get("radii", [1.0] * len(line))):
                point.co = (xyz[0], xyz[1], xyz[2], 1.0)
                point.radius = radius
            spline.use_cyclic_u = bool(part.get("closed"))
        return self.link(part, bpy.data.objects.new(part["name"], data), data)

    def point(self, part):
        radius = part["world_radius"]
        mesh = self.point_meshes.get((part["colour"], radius))
        if mesh is None:
            mesh = bpy.data.meshes.new(f"{COLLECTION_NAME} point")
            bm = bmesh.new()
            bmesh.ops.create_icosphere(bm, subdivisions=2, radius=radius)
            bm.to_mesh(mesh)
            bm.free()
            self.point_meshes[(part["colour"], radius)] = mesh
        obj = bpy.data.objects.new(part["name"], mesh)
        obj.location = tuple(part["location"])
        return self.link(part, obj, mesh)

    def label(self, part):
        data = bpy.data.curves.new(part["name"], "FONT")
        data.body = part["text"]
        data.size = part["world_size"]
        data.align_x = "CENTER"
        data.align_y = "CENTER"
        obj = bpy.data.objects.new(part["name"], data)
        obj.matrix_world = Matrix.Translation(tuple(part["location"])) @ self.basis
        return self.link(part, obj, data)

    def finish(self):
        added = sorted({font.name for font in bpy.data.fonts} - self.fonts_before)
        self.collection[FONTS_KEY] = added
        return self.collection


def draw_parts(scene, camera, parts):
    """Replace the scene's construction with objects for `parts` (construction_parts); returns the collection."""
    if scene.library is not None:
        raise UserError(linked_scene_message(scene))
    clear_construction(scene)
    builder = _Builder(scene, camera)
    makers = {"curve": builder.curve, "point": builder.point, "label": builder.label}
    for part in parts:
        makers[part["kind"]](part)
    return builder.finish()


def linked_scene_message(scene):
    """Why a scene linked from a library gets no construction (its collections are read-only)."""
    return (f"scene '{scene.name}' is linked from library '{scene.library.name}', so no construction can be "
            "drawn into it: make the scene local first, or draw in a scene of this file")


def draw_construction_for(scene, camera, explanation, scale=None, view=None):
    """Draw the construction of a core Camera and an explanation (core.explain) into `scene`, sized
    for `view` (a DrawingView, e.g. drawing_view(context); None: relative to the drawing's scale)."""
    return draw_parts(scene, camera, construction_parts(camera, explanation, scale, view))


def draw_construction(scene, i, j, depsgraph=None, scale=None, view=None, **settings):
    """Read `scene`, explain pixel (i, j) and draw its construction; returns (collection, explanation)."""
    reading, explanation = read_and_explain_pixel(scene, i, j, depsgraph, settings)
    return draw_construction_for(scene, reading.camera, explanation, scale, view), explanation


def drawing_view(context):
    """The DrawingView of the 3D View an operator runs in, else of the largest in its screen (None
    without one: from a script or in the background)."""
    area = context.area if context.area is not None and context.area.type == "VIEW_3D" else None
    if area is None and context.screen is not None:
        views = [a for a in context.screen.areas if a.type == "VIEW_3D"]
        area = max(views, key=lambda a: a.width * a.height, default=None)
    region = None if area is None else next((r for r in area.regions if r.type == "WINDOW"), None)
    if region is None or region.width <= 0:
        return None
    view = area.spaces.active.region_3d
    return view_of([list(row) for row in view.view_matrix], [list(row) for row in view.window_matrix],
                   view.is_perspective, region.width)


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
    ours = [text for text in bpy.data.texts
            if text.get(OWN_IMAGE) and text.name.startswith(TEXT_NAME) and text.library is None]
    return min(ours, key=lambda text: text.name, default=None)
