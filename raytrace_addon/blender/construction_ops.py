"""The construction's operators: Draw Construction, Clear Construction and Explain Pixel.

Each works on the pixel (i, j) the operator is given, else the scene's Teaching pixel; a
UserError becomes the operator's error report. The last explanation per scene is kept here
(LAST_EXPLANATION) for the Teaching panel (blender/construction_panel.py).
"""

import bpy

from ..core.errors import UserError
from .construction import clear_construction, draw_construction, drawing_view, find_collection, write_explanation_text
from .explain import explain_pixel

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
            collection, explanation = draw_construction(scene, i, j, depsgraph, view=drawing_view(context), **settings)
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
        if scene.library is not None:  # its collections are read-only
            if hasattr(cls, "poll_message_set"):
                cls.poll_message_set(f"The scene is linked from library '{scene.library.name}'")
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
    bl_options = {"REGISTER", "UNDO"}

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


classes = (RAYTRACE_OT_draw_construction, RAYTRACE_OT_clear_construction, RAYTRACE_OT_explain_pixel)
