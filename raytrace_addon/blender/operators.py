"""bpy.ops.raytrace.render_image: trace the scene into an image datablock.

Interactive: modal, tiles traced on Blender's main thread a few per timer tick,
progress bar, Esc keeps the tiles done so far. No thread of ours traces beside
the window (bridge/viewport_trace.py says why): a tile pool runs only inside a
call that returns when its tiles are done, as in background mode (blender -b,
the bpy module) and from scripts, where it runs to the end before returning.
"""

import time
import traceback

import bpy
from bpy.props import EnumProperty, StringProperty

from ..core import TileTracer
from . import images, notes, status, verify
from ..core.errors import UserError, internal_error_message
from .api import require_spheres, scene_settings
from .properties import VIEW_MODES
from .scene import read_scene

# Aux outputs each view mode needs from the core.
_OUTPUTS = {
    "SHADED": (),
    "NORMALS": ("normal", "object_index"),
    "DEPTH": ("distance", "object_index"),
    "OBJECT_ID": ("object_index",),
}

# How long one timer tick may trace, or wait for the workers' tiles, before handing the window
# back (seconds): traced here, it stops after the tile that passes it.
TRACE_BUDGET = 0.05
# The modal run's tiles: the window hands them to the worker processes and collects them between two
# of its events; where the workers cannot run, it traces them itself, a few 128 x 128 tiles a tick
# (one of 100 spheres at 2 x 2 samples took about 50 ms; the image is the same whatever the tile size).
_MODAL_SETTINGS = {"tile_size": 128}
# Seconds between two copies of the image into Blender, each a tick of its own: a copy writes the
# whole image (Image.pixels has no sub-rectangle), and the editor showing it uploads all of it
# again; a copy every tick made a 1920 x 1080 render 3-5 times slower in a render window of its own.
PUBLISH_EVERY = 0.5


def scene_poll(cls, context):
    """Cheap readiness check shared by the add-on's operators; says why not."""
    scene = context.scene
    if scene is None:
        cls.poll_message_set("No scene")
        return False
    if scene.camera is None:
        cls.poll_message_set("The scene has no active camera")
        return False
    # Sphere-ness is decided when the scene is read; here a mesh or an
    # instanced collection is enough to be worth trying.
    if not any(obj.type == "MESH" or obj.instance_type == "COLLECTION" for obj in scene.objects):
        cls.poll_message_set("The scene has no mesh objects, so nothing we can trace")
        return False
    return True


class RenderJob:
    """One Render to Image run: a TileTracer whose tiles land in an image as they finish."""

    def __init__(self, scene, depsgraph, view_mode, image_name, **settings):
        if view_mode not in _OUTPUTS:
            raise ValueError(f"view mode {view_mode!r} is not traced tile by tile")
        reading = read_scene(scene, depsgraph)
        require_spheres(reading)
        self.reading = reading
        self.view_mode = view_mode
        self.tracer = TileTracer(reading.camera, reading.data, scene_settings(scene, settings, film=True), _OUTPUTS[view_mode])
        self.total = len(self.tracer.tiles)
        # Created now, so an Image Editor can show it filling in.
        self.data = view_mode in images.DATA_VIEWS
        self.image = images.ensure_image(image_name, reading.camera.nx, reading.camera.ny, self.data)
        self.image_name = self.image.name

    @property
    def done(self):
        return self.tracer.result.tiles_done

    def step(self, budget=None):
        """Trace tiles for about `budget` seconds (all of them if None); True when finished. With the
        worker processes a step hands out tiles and collects those finished, waiting for them at most
        until the budget is spent."""
        if budget is None:
            for _ in self.tracer.run():
                pass
            return True
        deadline = time.perf_counter() + budget
        while not self.tracer.finished:
            self.tracer.step(timeout=max(0.0, deadline - time.perf_counter()))
            if time.perf_counter() > deadline:
                return False
        return True

    def publish(self):
        """Write the tiles traced so far; the others stay transparent black."""
        return images.write_image(self.image_name, images.view_rgba(self.tracer.result, self.view_mode), self.data)

    def cancel(self):
        self.tracer.cancel()  # back once each worker is through its tile: the film holds whole tiles only


class RAYTRACE_OT_render_image(bpy.types.Operator):
    """Trace the scene's camera and spheres into an image datablock"""

    bl_idname = "raytrace.render_image"
    bl_label = "Render to Image"
    bl_options = {"REGISTER", "UNDO"}

    image_name: StringProperty(name="Image", description="Image to write (default: the scene's setting)")
    view_mode: EnumProperty(name="View", items=VIEW_MODES, description="What to write (default: the scene's setting)")

    @classmethod
    def poll(cls, context):
        return scene_poll(cls, context)

    def chosen(self, scene):
        """Image name and view mode: the arguments given, else the scene's settings."""
        settings = scene.raytrace
        name = self.image_name if self.properties.is_property_set("image_name") else settings.image_name
        mode = self.view_mode if self.properties.is_property_set("view_mode") else settings.view_mode
        return name, mode

    def execute(self, context):
        name, mode = self.chosen(context.scene)
        try:
            if mode == "ERROR":
                return self.error_view(context, name)
            job = RenderJob(context.scene, context.evaluated_depsgraph_get(), mode, name)
            job.step()
            image = job.publish()
        except UserError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        except Exception as error:  # a bug: the console gets the traceback, the user one line
            return self.internal_error(error)
        self.finish_report(job, image, context)
        return {"FINISHED"}

    def error_view(self, context, name):
        """The 'ERROR' view: every pixel's ray re-cast by Blender, coloured by disagreement class."""
        report = verify.verify_scene(context.scene, context.evaluated_depsgraph_get(), image_name=name)
        image = bpy.data.images[report.image_name]
        if context.window_manager is not None:
            images.show_in_image_editor(image, context.window_manager)
        level = {"INFO"} if report.ok else {"WARNING"}
        self.report(level, report.summary()[0] + f" -> image '{image.name}'")
        return {"FINISHED"}

    def invoke(self, context, event):
        name, mode = self.chosen(context.scene)
        if bpy.app.background or mode not in _OUTPUTS:
            return self.execute(context)
        try:
            self.job = RenderJob(context.scene, context.evaluated_depsgraph_get(), mode, name, **_MODAL_SETTINGS)
            images.show_in_image_editor(self.job.image, context.window_manager)
        except UserError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        except Exception as error:
            return self.internal_error(error)
        wm = context.window_manager
        self.timer = wm.event_timer_add(0.02, window=context.window)
        wm.progress_begin(0, self.job.total)
        wm.modal_handler_add(self)
        self.started = self.published_at = time.perf_counter()
        self.published, self.progress_due = 0, False
        self.show_progress(context)
        return {"RUNNING_MODAL"}

    def show_progress(self, context):
        """Tiles done in the status bar (as Verify and F12 show theirs) and the progress bar."""
        job = self.job
        context.window_manager.progress_update(job.done)
        seconds = time.perf_counter() - self.started
        self.progress_text = (f"Render to Image: {job.done} of {job.total} tiles "
                              f"({100 * job.done // max(job.total, 1)} %), {seconds:.1f} s, "
                              f"into '{job.image_name}' (Esc to stop)")
        status.show(context, self.progress_text)

    def tick(self, context):
        """One timer tick: copy the image into Blender if PUBLISH_EVERY has passed since the last copy
        and tiles came in, or show the progress after a copy (each redraws what shows it; a tick of
        its own, the copy's being the longest), else trace for TRACE_BUDGET. True when every tile is in."""
        now = time.perf_counter()
        if self.job.done > self.published and now - self.published_at >= PUBLISH_EVERY:
            self.job.publish()
            self.published, self.published_at = self.job.done, now
            self.progress_due = True
            return False
        if self.progress_due:
            self.progress_due = False
            self.show_progress(context)
            return False
        return self.job.step(TRACE_BUDGET)

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self.job.cancel()
            self.job.publish()
            self.end_modal(context)
            self.report({"WARNING"}, f"Stopped: {self.job.done} of {self.job.total} tiles in '{self.job.image_name}'")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            finished = self.tick(context)
            image = self.job.publish() if finished else None
        except UserError as error:
            self.job.cancel()
            self.end_modal(context)
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        except Exception as error:
            self.job.cancel()
            self.end_modal(context)
            return self.internal_error(error)
        if not finished:
            return {"RUNNING_MODAL"}
        self.end_modal(context)
        self.finish_report(self.job, image, context)
        return {"FINISHED"}

    def cancel(self, context):
        """Blender ends the modal run itself (a file is loaded, the window closes)."""
        self.job.cancel()
        self.end_modal(context)

    def end_modal(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self.timer)
        wm.progress_end()
        status.show(context, None)

    def finish_report(self, job, image, context):
        if context.window_manager is not None:
            images.show_in_image_editor(image, context.window_manager)
        nx, ny = image.size
        self.report({"INFO"}, f"Rendered {job.reading.data.n_objects} objects into '{image.name}' ({nx} x {ny})")
        # After it: the status bar shows the last report, the skipped objects' if any.
        notes.report_render(self.report, context.scene, job.reading, job.tracer.settings)

    def internal_error(self, error):
        traceback.print_exc()
        self.report({"ERROR"}, f"Ray Tracer failed: {internal_error_message(error)}; the traceback is in the system console")
        return {"CANCELLED"}


classes = (RAYTRACE_OT_render_image,)
