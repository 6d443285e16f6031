"""The rendered viewport: Viewport Shading "Rendered" in a 3D View traces the view live.

RaytraceRenderEngine.view_update (the scene changed) and view_draw (the view
is drawn) call a ViewportSession. It reads the scene and the view, traces
(viewport_trace.ProgressiveTrace: coarse pass first, refined while the view
stands still, restarted on any change) from a timer a few tiles at a time, so
the window answers between steps, and draws the pass being filled with
Blender's gpu module through the scene's view transform, as Cycles' viewport
does. Everything runs on the main thread (viewport_trace says why no worker
thread).
"""

import math
import time
import weakref

import bpy
import numpy as np

from ..core.errors import UserError, internal_error_message
from .api import scene_settings, skipped_message
from .scene import read_camera, read_scene
from ..bridge.viewport_trace import ProgressiveTrace, camera_key, view_camera, with_raster

REDRAW_INTERVAL = 0.1  # seconds between two redraws while the trace fills in
STEP_SECONDS = 0.04  # tracing per timer call: the window answers between two calls
# The sessions of the 3D Views in Rendered shading (what the window test inspects).
SESSIONS = weakref.WeakSet()


def camera_view_rectangle(context, scene, depsgraph):
    """(x, y, width, height) in region pixels of the active camera's frame as the camera view draws it."""
    from bpy_extras.view3d_utils import location_3d_to_region_2d

    camera = scene.camera.evaluated_get(depsgraph)
    corners = [camera.matrix_world @ corner for corner in camera.data.view_frame(scene=scene)]
    points = [location_3d_to_region_2d(context.region, context.region_data, corner) for corner in corners]
    if any(point is None for point in points):
        return None
    xs, ys = [p.x for p in points], [p.y for p in points]
    return min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys)


def view_of(context, scene, depsgraph):
    """(core.Camera, rectangle) of what the 3D View shows.

    In the camera view: the active camera's own frame and window (as F12 traces
    it) over the frame's rectangle, at no more pixels than the region has. In a
    free view: the view's own matrices over the whole region.
    """
    region, view = context.region, context.region_data
    if view.view_perspective == "CAMERA" and scene.camera is not None and scene.camera.type == "CAMERA":
        rectangle = camera_view_rectangle(context, scene, depsgraph)
        if rectangle is not None and rectangle[2] >= 1 and rectangle[3] >= 1:
            x, y, width, height = rectangle
            scale = min(1.0, math.sqrt(region.width * region.height / (width * height)))
            camera = with_raster(read_camera(scene, depsgraph), round(width * scale), round(height * scale))
            return camera, rectangle
    camera = view_camera(np.array(view.view_matrix), np.array(view.window_matrix), region.width, region.height)
    return camera, (0, 0, region.width, region.height)


class ViewportSession:
    """One 3D View's live trace: the scene read last, the running ProgressiveTrace, the texture drawn."""

    def __init__(self):
        self.data = None  # core.SceneData of the last scene update
        self.settings = None
        self.message = ""  # why nothing is traced, or what was skipped
        self.trace = None
        self.key = None
        self.rectangle = None
        self.texture = None
        self.texture_version = None
        self.passes_drawn = []  # pass numbers of the current trace in the order they were drawn
        self.closed = False
        self.redrawn_at, self.redrawn_pass = 0.0, None
        self._timer = self.poll  # one bound method, so the timer is found registered
        SESSIONS.add(self)

    # --- main thread: scene and view -------------------------------------

    def update(self, context, depsgraph):
        """The scene changed: read it again and restart."""
        scene = depsgraph.scene
        try:
            self.settings = scene_settings(scene, film=True)
            camera, self.rectangle = view_of(context, scene, depsgraph)
            reading = read_scene(scene, depsgraph, camera=camera)
        except UserError as error:
            self.stop(str(error))
            return
        self.data = reading.data
        self.message = skipped_message(reading.skipped) if reading.skipped else ""
        self.restart(camera)

    def restart(self, camera):
        if self.trace is not None:
            self.trace.cancel()
        self.key = camera_key(camera)
        self.passes_drawn = []
        self.trace = ProgressiveTrace(camera, self.data, self.settings)
        self.ensure_timer()

    def stop(self, message):
        if self.trace is not None:
            self.trace.cancel()
        self.trace, self.data, self.key, self.message = None, None, None, message

    def close(self):
        self.closed = True
        if self.trace is not None:
            self.trace.cancel()

    def draw(self, engine, context, depsgraph):
        """Draw the latest pass; a changed view (navigation, region size, camera view zoom) restarts the trace."""
        scene = depsgraph.scene
        if self.data is None:
            # The last reading failed (no camera for the camera view, say): the view may have changed since.
            self.update(context, depsgraph)
        else:
            self.follow_view(context, scene, depsgraph)
        trace = self.trace
        if trace is not None and trace.image is not None:
            self.draw_image(engine, scene, trace)
        engine.update_stats("", self.status())

    def follow_view(self, context, scene, depsgraph):
        """Restart when the view or the add-on's settings differ from the running trace's."""
        try:
            # The add-on's own settings change no datablock the depsgraph watches: compare them here.
            settings = scene_settings(scene, film=True)
            camera, rectangle = view_of(context, scene, depsgraph)
        except UserError as error:
            self.stop(str(error))
            return
        self.rectangle = rectangle
        if camera_key(camera) != self.key or settings != self.settings:
            self.settings = settings
            self.restart(camera)

    def status(self):
        trace = self.trace
        if trace is None:
            return f"Ray Tracer: {self.message}" if self.message else "Ray Tracer"
        if trace.error:
            return f"Ray Tracer: {trace.error}"
        camera = trace.camera
        if trace.done:
            text = f"Ray Tracer | {camera.nx} x {camera.ny}, done"
        else:
            text = (f"Ray Tracer | Pass {trace.pass_number}/{trace.pass_count} "
                    f"{100 * trace.progress:.0f} %")
        return f"{text} | {self.message}" if self.message else text

    # --- main thread: drawing -------------------------------------------

    def draw_image(self, engine, scene, trace):
        import gpu
        from gpu_extras.presets import draw_texture_2d

        image = trace.image
        version = (id(image), trace.version)
        if self.texture is None or self.texture_version != version:
            ny, nx = image.shape[:2]
            pixels = gpu.types.Buffer("FLOAT", nx * ny * 4, np.ascontiguousarray(image).ravel())
            self.texture = gpu.types.GPUTexture((nx, ny), format="RGBA16F", data=pixels)
            self.texture_version = version
        if not self.passes_drawn or self.passes_drawn[-1] != trace.pass_number:
            self.passes_drawn.append(trace.pass_number)
        x, y, width, height = self.rectangle
        gpu.state.blend_set("ALPHA_PREMULT")
        engine.bind_display_space_shader(scene)
        draw_texture_2d(self.texture, (x, y), width, height)
        engine.unbind_display_space_shader()
        gpu.state.blend_set("NONE")

    # --- the timer: the trace's steps and the redraws --------------------

    def ensure_timer(self):
        if not bpy.app.timers.is_registered(self._timer):
            bpy.app.timers.register(self._timer, first_interval=0.0)

    def poll(self):
        """Timer: trace the next tiles, redraw the 3D Views when there are tiles not drawn yet; stop when idle."""
        trace = self.trace
        if self.closed or trace is None:
            return None
        tracing = trace.step(STEP_SECONDS)
        drawn = (id(trace.image), trace.version) == self.texture_version
        now = time.perf_counter()
        new_pass = trace.pass_number != self.redrawn_pass
        if not drawn and (not tracing or new_pass or now - self.redrawn_at >= REDRAW_INTERVAL):
            self.redrawn_at, self.redrawn_pass = now, trace.pass_number
            for window in bpy.context.window_manager.windows:
                for area in window.screen.areas:
                    if area.type == "VIEW_3D":
                        area.tag_redraw()
        if tracing:
            return 0.0
        return None if drawn else REDRAW_INTERVAL


def draw_failure(engine, error):
    """A bug while drawing becomes the viewport's status line, not a traceback per redraw."""
    engine.update_stats("", f"Ray Tracer: {internal_error_message(error)}")


@bpy.app.handlers.persistent
def stop_sessions_before_load(*_):
    """A file is about to load, and its 3D Views with it: every session stops and drops its timer
    (one left registered across a file load made the bpy 4.2 module crash at exit, SIGSEGV in
    bpy_class_free; tests/blender/test_viewport_session.py)."""
    for session in list(SESSIONS):
        session.close()
        if bpy.app.timers.is_registered(session._timer):
            bpy.app.timers.unregister(session._timer)


def register():
    if stop_sessions_before_load not in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.append(stop_sessions_before_load)


def unregister():
    stop_sessions_before_load()
    if stop_sessions_before_load in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(stop_sessions_before_load)
