"""bpy.ops.raytrace.verify: re-cast every ray of the scene with Blender's own ray_cast.

The panel's Verify button. The class picture goes into an image datablock
(only that one is created or changed); the summary goes to the status bar and
the Info editor.
"""

import traceback

import bpy
from bpy.props import IntProperty, StringProperty

from . import images
from ..core.errors import UserError, internal_error_message
from .operators import scene_poll
from .verify import IMAGE_NAME, verify_scene


class RAYTRACE_OT_verify(bpy.types.Operator):
    """Check every ray of the tracer against Blender's own ray_cast, and mark disagreeing pixels by class"""

    bl_idname = "raytrace.verify"
    bl_label = "Verify against Blender"
    bl_options = {"REGISTER"}

    max_rays: IntProperty(
        name="Rays", default=0, min=0,
        description="Pixels to check, stratified over the frame (0: every pixel)",
    )
    image_name: StringProperty(name="Image", default=IMAGE_NAME, description="Image that shows the classes")

    @classmethod
    def poll(cls, context):
        return scene_poll(cls, context)

    def execute(self, context):
        try:
            report = verify_scene(
                context.scene, context.evaluated_depsgraph_get(),
                max_rays=self.max_rays or None, image_name=self.image_name or IMAGE_NAME,
            )
        except UserError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        except Exception as error:  # a bug: the console gets the traceback, the user one line
            traceback.print_exc()
            self.report({"ERROR"}, f"Verify failed: {internal_error_message(error)}; the traceback is in the system console")
            return {"CANCELLED"}
        lines = report.summary()
        for line in lines[1:]:
            self.report({"INFO"}, line.strip())
        self.report({"INFO"} if report.ok else {"WARNING"}, f"{lines[0]} -> image '{report.image_name}'")
        if context.window_manager is not None:
            images.show_in_image_editor(bpy.data.images[report.image_name], context.window_manager)
        return {"FINISHED"}


classes = (RAYTRACE_OT_verify,)
