"""The Teaching panel's pixel read-out and the Construction panel's buttons (drawing only)."""

from ..core.explain import format_explanation
from .construction import TEXT_NAME
from .construction_ops import (
    LAST_EXPLANATION,
    RAYTRACE_OT_clear_construction,
    RAYTRACE_OT_draw_construction,
    RAYTRACE_OT_explain_pixel,
)
from .notes import wrapped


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
