"""The add-on's panels: Properties > Render (our engine) and 3D View > Sidebar > Ray Tracer (any engine)."""

import bpy

from ..core.workers import pool as workers
from . import construction_panel, exercise, notes
from .engine_id import ENGINE_ID


# --- the sections: one draw each, shown in Properties > Render and in the sidebar ----------


def split(layout):
    """Labels left, values right, as Blender's own render panels."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    return layout.column()


class SamplingSection:
    bl_label = "Sampling"

    def draw(self, context):
        split(self.layout).prop(context.scene.raytrace, "samples")


class SamplingAdvancedSection:
    bl_label = "Advanced"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        col = split(self.layout)
        settings = context.scene.raytrace
        col.prop(settings, "precision")
        col.prop(settings, "method")


class LightPathsSection:
    bl_label = "Light Paths"

    def draw(self, context):
        col = split(self.layout).column(heading="Rays")
        settings = context.scene.raytrace
        col.prop(settings, "shadows")
        col.prop(settings, "specular")


class MaxBouncesSection:
    bl_label = "Max Bounces"

    def draw(self, context):
        split(self.layout).prop(context.scene.raytrace, "reflection_depth", text="Reflection")


class SimplifySection:
    """Blender's Simplify, the part of it the tracer reads (as Cycles draws its own Simplify): the
    evaluated meshes (a capped Subdivision Surface may leave a sphere a sphere) and the instances
    (child particles). Volumes, normals and grease pencil are nothing the tracer renders."""

    bl_label = "Simplify"
    bl_options = {"DEFAULT_CLOSED"}

    def draw_header(self, context):
        self.layout.prop(context.scene.render, "use_simplify", text="")

    def draw(self, context):
        pass


def _simplify_limits(layout, render, subdivision, child_particles):
    col = split(layout)
    col.active = render.use_simplify
    col.prop(render, subdivision, text="Max Subdivision")
    col.prop(render, child_particles, text="Max Child Particles")


class SimplifyViewportSection:
    bl_label = "Viewport"
    # They read the view layer's (viewport) evaluation, as the 3D View shows it.
    bl_description = "What the rendered viewport, Render to Image and Verify read"

    def draw(self, context):
        _simplify_limits(self.layout, context.scene.render, "simplify_subdivision", "simplify_child_particles")


class SimplifyRenderSection:
    bl_label = "Render"
    bl_description = "What F12, animation and blender -b renders read"

    def draw(self, context):
        _simplify_limits(self.layout, context.scene.render, "simplify_subdivision_render",
                         "simplify_child_particles_render")


class FilmSection:
    bl_label = "Film"

    def draw(self, context):
        # The tracer reads it: alpha becomes the pixel's coverage, the background transparent.
        split(self.layout).prop(context.scene.render, "film_transparent", text="Transparent")


class PerformanceSection:
    bl_label = "Performance"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        pass  # its sections say it all, as Cycles' Performance


class PerformanceThreadsSection:
    bl_label = "Threads"
    bl_description = "Worker processes tracing the tiles: Blender's own setting, as Cycles reads it"

    def draw(self, context):
        render = context.scene.render
        column = split(self.layout)
        column.prop(render, "threads_mode")
        fixed = column.column(align=True)
        fixed.enabled = render.threads_mode == "FIXED"
        fixed.prop(render, "threads")
        if workers.unavailable() is not None:
            column.label(text="In Blender's process: no interpreter passed the check", icon="ERROR")


class RenderToImageSection:
    """The scene traced into an image datablock: what to write (a view) and where, and the button."""

    bl_label = "Render to Image"

    def draw(self, context):
        settings = context.scene.raytrace
        col = split(self.layout)
        col.prop(settings, "view_mode")
        col.prop(settings, "image_name")
        op = self.layout.column().operator("raytrace.render_image", icon="RENDER_STILL")
        op.image_name = settings.image_name
        op.view_mode = settings.view_mode


class VerifySection:
    bl_label = "Verify"

    def draw(self, context):
        self.layout.column().operator("raytrace.verify", icon="CHECKMARK")


# Verify's picture, class by class (bridge/verify_classes.error_image_rgba draws them).
LEGEND = (
    ("Grey", "agrees"),
    ("Blue", "silhouette band"),
    ("Purple", "not modelled"),  # Blender hit an object the reader skipped
    ("Yellow", "float32 slack"),
    ("Red", "mismatch"),
    ("Clear", "not checked"),
)


class VerifyLegendSection:
    """The colours of Verify's picture (and of the Error vs Blender view)."""

    bl_label = "Legend"

    def draw(self, context):
        col = self.layout.column(align=True)
        for colour, meaning in LEGEND:
            row = col.split(factor=0.35)
            row.label(text=colour)
            row.label(text=meaning)
        # Two short lines: one was cut at the sidebar's default width (07c_sidebar_ray_tracer_tab.png).
        col.label(text="Brighter grey:")
        col.label(text="nearer the tolerance")


class TeachingSection:
    bl_label = "Teaching"

    def draw(self, context):
        region = context.region
        width = notes.label_width(region.width if region is not None else None, context.preferences.system.ui_scale)
        construction_panel.draw_pixel_panel(self.layout, context.scene, width)


class ConstructionSection:
    bl_label = "Construction"

    def draw(self, context):
        construction_panel.draw_construction_panel(self.layout)


class ExerciseSection:
    bl_label = "Exercise"

    def draw(self, context):
        exercise.draw_exercise_panel(self.layout, context.scene)


class NotesSection:
    """Open by default: an object the render left out is named here first, with the reason."""

    bl_label = "Render Notes"

    def draw(self, context):
        if notes.recall(context.scene) is None:
            self.layout.label(text="Notes appear after a render")
        region = context.region
        notes.draw(self.layout, context.scene, region.width if region is not None else None,
                   context.preferences.system.ui_scale)


class EnginePropertiesPanel:
    """A Properties editor panel shown only while our engine is the render engine."""

    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    COMPAT_ENGINES = {ENGINE_ID}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES


class RenderPropertiesPanel(EnginePropertiesPanel):
    """Properties > Render, while our engine is the render engine (as Cycles' panels)."""

    bl_context = "render"


class SidebarPanel:
    """3D View > Sidebar > Ray Tracer, for any render engine."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Ray Tracer"


class VIEW3D_PT_raytrace(SidebarPanel, bpy.types.Panel):
    """The sidebar's tab: the same sections as Properties > Render, as its subpanels."""

    bl_label = "Ray Tracer"

    def draw(self, context):
        # Two short lines: the one line was cut at the sidebar's default width
        # ("Checked against Blender's ra…", 07c_sidebar_ray_tracer_tab.png).
        col = self.layout.column(align=True)
        col.label(text="Checked against")
        col.label(text="Blender's ray casts")


# Each section twice, in the order they show: in Properties > Render and in the sidebar. Panels of
# equal bl_order show in the order they were registered; ours keep the default order 0 (bl_order is
# unsigned: a negative one is clamped to 0) and are registered after Blender's own. In Properties >
# Render the only panel of Blender's at order 0 that lists our engine is the Render Engine chooser
# (engine.py leaves Blender's Simplify out: SimplifySection draws it), so ours follow it, and Grease
# Pencil and Freestyle (order 10) and Color Management (100) follow ours, as with Cycles.


class RENDER_PT_raytrace_sampling(SamplingSection, RenderPropertiesPanel, bpy.types.Panel):
    pass


class RENDER_PT_raytrace_sampling_advanced(SamplingAdvancedSection, RenderPropertiesPanel, bpy.types.Panel):
    bl_parent_id = "RENDER_PT_raytrace_sampling"


class RENDER_PT_raytrace_light_paths(LightPathsSection, RenderPropertiesPanel, bpy.types.Panel):
    pass


class RENDER_PT_raytrace_max_bounces(MaxBouncesSection, RenderPropertiesPanel, bpy.types.Panel):
    bl_parent_id = "RENDER_PT_raytrace_light_paths"


class RENDER_PT_raytrace_simplify(SimplifySection, RenderPropertiesPanel, bpy.types.Panel):
    pass


class RENDER_PT_raytrace_simplify_viewport(SimplifyViewportSection, RenderPropertiesPanel, bpy.types.Panel):
    bl_parent_id = "RENDER_PT_raytrace_simplify"


class RENDER_PT_raytrace_simplify_render(SimplifyRenderSection, RenderPropertiesPanel, bpy.types.Panel):
    bl_parent_id = "RENDER_PT_raytrace_simplify"


class RENDER_PT_raytrace_film(FilmSection, RenderPropertiesPanel, bpy.types.Panel):
    pass


class RENDER_PT_raytrace_performance(PerformanceSection, RenderPropertiesPanel, bpy.types.Panel):
    pass


class RENDER_PT_raytrace_performance_threads(PerformanceThreadsSection, RenderPropertiesPanel, bpy.types.Panel):
    bl_parent_id = "RENDER_PT_raytrace_performance"


class RENDER_PT_raytrace_render_to_image(RenderToImageSection, RenderPropertiesPanel, bpy.types.Panel):
    pass


class RENDER_PT_raytrace_verify(VerifySection, RenderPropertiesPanel, bpy.types.Panel):
    pass


class RENDER_PT_raytrace_verify_legend(VerifyLegendSection, RenderPropertiesPanel, bpy.types.Panel):
    bl_parent_id = "RENDER_PT_raytrace_verify"


class RENDER_PT_raytrace_teaching(TeachingSection, RenderPropertiesPanel, bpy.types.Panel):
    pass


class RENDER_PT_raytrace_construction(ConstructionSection, RenderPropertiesPanel, bpy.types.Panel):
    bl_parent_id = "RENDER_PT_raytrace_teaching"


class RENDER_PT_raytrace_exercise(ExerciseSection, RenderPropertiesPanel, bpy.types.Panel):
    bl_parent_id = "RENDER_PT_raytrace_teaching"


class RENDER_PT_raytrace_notes(NotesSection, RenderPropertiesPanel, bpy.types.Panel):
    pass


class VIEW3D_PT_raytrace_sampling(SamplingSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace"


class VIEW3D_PT_raytrace_sampling_advanced(SamplingAdvancedSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace_sampling"


class VIEW3D_PT_raytrace_light_paths(LightPathsSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace"


class VIEW3D_PT_raytrace_max_bounces(MaxBouncesSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace_light_paths"


class VIEW3D_PT_raytrace_simplify(SimplifySection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace"


class VIEW3D_PT_raytrace_simplify_viewport(SimplifyViewportSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace_simplify"


class VIEW3D_PT_raytrace_simplify_render(SimplifyRenderSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace_simplify"


class VIEW3D_PT_raytrace_film(FilmSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace"


class VIEW3D_PT_raytrace_performance(PerformanceSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace"


class VIEW3D_PT_raytrace_performance_threads(PerformanceThreadsSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace_performance"


class VIEW3D_PT_raytrace_render_to_image(RenderToImageSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace"


class VIEW3D_PT_raytrace_verify(VerifySection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace"


class VIEW3D_PT_raytrace_verify_legend(VerifyLegendSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace_verify"


class VIEW3D_PT_raytrace_teaching(TeachingSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace"


class VIEW3D_PT_raytrace_construction(ConstructionSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace_teaching"


class VIEW3D_PT_raytrace_exercise(ExerciseSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace_teaching"


class VIEW3D_PT_raytrace_notes(NotesSection, SidebarPanel, bpy.types.Panel):
    bl_parent_id = "VIEW3D_PT_raytrace"


RENDER_PANELS = (
    RENDER_PT_raytrace_sampling, RENDER_PT_raytrace_sampling_advanced, RENDER_PT_raytrace_light_paths,
    RENDER_PT_raytrace_max_bounces, RENDER_PT_raytrace_simplify, RENDER_PT_raytrace_simplify_viewport,
    RENDER_PT_raytrace_simplify_render, RENDER_PT_raytrace_film, RENDER_PT_raytrace_performance,
    RENDER_PT_raytrace_performance_threads, RENDER_PT_raytrace_render_to_image, RENDER_PT_raytrace_verify,
    RENDER_PT_raytrace_verify_legend, RENDER_PT_raytrace_teaching, RENDER_PT_raytrace_construction,
    RENDER_PT_raytrace_exercise, RENDER_PT_raytrace_notes,
)
SIDEBAR_PANELS = (
    VIEW3D_PT_raytrace_sampling, VIEW3D_PT_raytrace_sampling_advanced, VIEW3D_PT_raytrace_light_paths,
    VIEW3D_PT_raytrace_max_bounces, VIEW3D_PT_raytrace_simplify, VIEW3D_PT_raytrace_simplify_viewport,
    VIEW3D_PT_raytrace_simplify_render, VIEW3D_PT_raytrace_film, VIEW3D_PT_raytrace_performance,
    VIEW3D_PT_raytrace_performance_threads, VIEW3D_PT_raytrace_render_to_image, VIEW3D_PT_raytrace_verify,
    VIEW3D_PT_raytrace_verify_legend, VIEW3D_PT_raytrace_teaching, VIEW3D_PT_raytrace_construction,
    VIEW3D_PT_raytrace_exercise, VIEW3D_PT_raytrace_notes,
)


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
        # The extent the tracer samples for soft shadows (with 2 x 2 samples or more; an area light's
        # shape and size are in Blender's own Area Shape panel), and its shadow switch.
        if light.type == "SUN":
            col.prop(light, "angle")
        elif light.type != "AREA":
            col.prop(light, "shadow_soft_size", text="Radius")
            if hasattr(light, "use_soft_falloff"):
                col.prop(light, "use_soft_falloff")
        if hasattr(light, "normalize"):  # 4.x+: off, the power is per unit of the light's size
            col.prop(light, "normalize")
        cycles = getattr(light, "cycles", None)
        if cycles is not None and hasattr(cycles, "cast_shadow"):  # Cycles' switch before 4.0
            col.prop(cycles, "cast_shadow")
        else:
            col.prop(light, "use_shadow", text="Cast Shadow")


classes = (VIEW3D_PT_raytrace,) + RENDER_PANELS + SIDEBAR_PANELS + (VIEWLAYER_PT_raytrace_passes, DATA_PT_raytrace_light)
