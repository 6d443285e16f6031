"""bpy.ops.raytrace.verify: re-cast every ray of the scene with Blender's own ray_cast.

The panel's Verify button. The class picture goes into an image datablock
(only that one is created or changed); the summary goes to the status bar and
the Info editor. In the window it is modal: Blender's ray casts go in steps
between redraws, with a progress bar and the stage in the status bar, and Esc
stops it (nothing is written then). In background mode it runs to the end.
"""

import time
import traceback

import bpy
from bpy.props import IntProperty, StringProperty

from . import images, status
from ..core.errors import UserError, internal_error_message
from .operators import scene_poll
from .verify import IMAGE_NAME, verify_scene_steps

# How long one timer tick may verify before handing the window back (seconds): it stops after the
# step that passes it (one tile of our trace, one batch of Blender's ray casts).
TICK_BUDGET = 0.05
# The modal run's own trace in steps (api.trace_scene_steps), tiles of 64 x 64 so that one traced in
# this process (no worker processes) is short (the picture is the same whatever the tile size).
MODAL_SETTINGS = {"tile_size": 64}
PROGRESS_STEPS = 1000


class RAYTRACE_OT_verify(bpy.types.Operator):
    """Check every ray of the tracer against Blender's own ray_cast, and mark disagreeing pixels by class"""

    bl_idname = "raytrace.verify"
    bl_label = "Verify against Blender"
    bl_options = {"REGISTER", "UNDO"}

    max_rays: IntProperty(
        name="Rays", default=0, min=0,
        description="Pixels to check, stratified over the frame (0: every pixel)",
    )
    image_name: StringProperty(name="Image", default=IMAGE_NAME, description="Image that shows the classes")

    @classmethod
    def poll(cls, context):
        return scene_poll(cls, context)

    def steps(self, context, **settings):
        return verify_scene_steps(context.scene, context.evaluated_depsgraph_get(),
                                  max_rays=self.max_rays or None, image_name=self.image_name or IMAGE_NAME, **settings)

    def execute(self, context):
        steps = self.steps(context)
        while True:
            try:
                next(steps)
            except StopIteration as done:
                return self.finished(context, done.value)
            except Exception as error:
                return self.failed(error)

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        self.verifying = self.steps(context, **MODAL_SETTINGS)
        wm = context.window_manager
        self.timer = wm.event_timer_add(0.02, window=context.window)
        wm.progress_begin(0, PROGRESS_STEPS)
        wm.modal_handler_add(self)
        self.stage, self.started = "starting", time.perf_counter()
        self.show_progress(context, "Verify: starting (Esc to stop)")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self.end_modal(context)
            self.report({"WARNING"}, "Verify stopped: nothing was written")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        deadline = time.perf_counter() + TICK_BUDGET
        try:
            while time.perf_counter() < deadline:
                self.stage, done, total = next(self.verifying)
        except StopIteration as finished:
            self.end_modal(context)
            return self.finished(context, finished.value)
        except Exception as error:
            self.end_modal(context)
            return self.failed(error)
        context.window_manager.progress_update(int(PROGRESS_STEPS * done / max(total, 1)))
        seconds = time.perf_counter() - self.started
        self.show_progress(context, f"Verify: {self.stage} {done:,} of {total:,} ({100 * done // max(total, 1)} %), "
                                    f"{seconds:.1f} s (Esc to stop)")
        return {"RUNNING_MODAL"}

    def show_progress(self, context, text):
        """The stage in the status bar of every window showing the workspace (as Render to Image's)."""
        self.progress_text = text
        status.show(context, text)

    def cancel(self, context):
        """Blender ends the modal run itself (a file is loaded, the window closes)."""
        self.end_modal(context)

    def end_modal(self, context):
        self.verifying.close()
        wm = context.window_manager
        wm.event_timer_remove(self.timer)
        wm.progress_end()
        status.show(context, None)

    def failed(self, error):
        if isinstance(error, UserError):
            self.report({"ERROR"}, str(error))
        else:  # a bug: the console gets the traceback, the user one line
            traceback.print_exception(type(error), error, error.__traceback__)
            self.report({"ERROR"}, f"Verify failed: {internal_error_message(error)}; "
                        "the traceback is in the system console")
        return {"CANCELLED"}

    def finished(self, context, report):
        lines = report.summary()
        for line in lines[1:]:
            self.report({"INFO"}, line.strip())
        self.report({"INFO"} if report.ok else {"WARNING"}, f"{lines[0]} -> image '{report.image_name}'")
        if context.window_manager is not None:
            images.show_in_image_editor(bpy.data.images[report.image_name], context.window_manager)
        return {"FINISHED"}


classes = (RAYTRACE_OT_verify,)
