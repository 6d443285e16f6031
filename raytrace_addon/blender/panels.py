"""The add-on's panels: Properties > Render (our engine) and 3D View > Sidebar > Ray Tracer (any engine)."""

import bpy

from . import construction, notes
from .engine import ENGINE_ID


def draw_settings(layout, settings):
    col = layout.column()
    col.prop(settings, "samples")
    col.prop(settings, "precision")
    col.prop(settings, "method")
    col.prop(settings, "shadows")
    col.prop(settings, "specular")
    col.prop(settings, "reflection_depth")


def draw_tools(layout, settings):
    col = layout.column()
    col.prop(settings, "view_mode")
    col.prop(settings, "image_name")
    op = col.operator("raytrace.render_image", icon="RENDER_STILL")
    op.image_name = settings.image_name
    op.view_mode = settings.view_mode
    col.operator("raytrace.verify", icon="CHECKMARK")


class RaytracePanel:
    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.raytrace
        draw_settings(layout, settings)
        layout.separator()
        draw_tools(layout, settings)
        layout.separator()
        layout.label(text="Explain a pixel (i, j)")
        construction.draw_panel(layout, context.scene)
        notes.draw(layout, context.scene)


class RENDER_PT_raytrace(RaytracePanel, bpy.types.Panel):
    bl_label = "Ray Tracer"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    COMPAT_ENGINES = {ENGINE_ID}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class VIEW3D_PT_raytrace(RaytracePanel, bpy.types.Panel):
    bl_label = "Ray Tracer"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Ray Tracer"


class EnginePropertiesPanel:
    """A Properties editor panel shown only while our engine is the render engine."""

    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    COMPAT_ENGINES = {ENGINE_ID}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class VIEWLAYER_PT_raytrace_passes(EnginePropertiesPanel, bpy.types.Panel):
    bl_label = "Passes"
    bl_context = "view_layer"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        view_layer = context.view_layer
        col = layout.column(heading="Data", align=True)
        col.prop(view_layer, "use_pass_combined")
        col.prop(view_layer, "use_pass_z", text="Depth (along -w)")
        col.prop(view_layer, "use_pass_normal")
        col.prop(view_layer, "use_pass_object_index")


class DATA_PT_raytrace_light(EnginePropertiesPanel, bpy.types.Panel):
    """What the tracer reads of a light: type, colour and power become the textbook's P."""

    bl_label = "Light"
    bl_context = "data"

    @classmethod
    def poll(cls, context):
        return context.light is not None and super().poll(context)

    def draw(self, context):
        layout = self.layout
        light = context.light
        layout.row().prop(light, "type", expand=True)
        layout.use_property_split = True
        layout.use_property_decorate = False
        col = layout.column()
        col.prop(light, "color")
        col.prop(light, "energy", text="Strength" if light.type == "SUN" else "Power")
        if light.type == "SPOT":
            col.prop(light, "spot_size")
            col.prop(light, "spot_blend")
        # The extent the tracer samples for soft shadows (with 2 x 2 samples or more), and its shadow switch.
        if light.type == "AREA":
            col.prop(light, "shape")
            if light.shape in ("SQUARE", "DISK"):
                col.prop(light, "size")
            else:
                col.prop(light, "size", text="Size X")
                col.prop(light, "size_y", text="Y")
        elif light.type == "SUN":
            col.prop(light, "angle")
        else:
            col.prop(light, "shadow_soft_size", text="Radius")
            if hasattr(light, "use_soft_falloff"):
                col.prop(light, "use_soft_falloff")
        cycles = getattr(light, "cycles", None)
        if cycles is not None and hasattr(cycles, "cast_shadow"):  # Cycles' switch before 4.0
            col.prop(cycles, "cast_shadow")
        else:
            col.prop(light, "use_shadow", text="Cast Shadow")


classes = (RENDER_PT_raytrace, VIEW3D_PT_raytrace, VIEWLAYER_PT_raytrace_passes, DATA_PT_raytrace_light)
