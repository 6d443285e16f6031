"""The render engine "Ray Tracer (e/u/v/w)": F12, animation renders and headless blender -b.

Each finished tile of the core's TileTracer becomes one begin_result/end_result
block, so the Render Result fills in tile by tile and a cancelled render keeps
exactly the tiles that were finished.
"""

import threading
import traceback

import bpy
import numpy as np

from ..core import TileTracer
from ..core.errors import UserError, internal_error_message
from ..core.workers import pool
from . import images, notes, render_gate, viewport
from .api import scene_settings, skipped_message
from .engine_id import ENGINE_ID
from .scene import read_scene

# Blender crashes when an engine type is freed under a running render, so the add-on's
# unregister (registration.unregister_engine) stops running renders and leaves the engine
# class registered until the last one has ended.
_renders = {"running": 0, "stop": False, "unregister_pending": False}
_renders_lock = threading.Lock()

# Built-in panels whose settings the tracer honours (camera, lights, world and
# material colour, output and colour management): they get our engine added to
# COMPAT_ENGINES while the add-on is registered. Panels marked for every engine
# ('BLENDER_RENDER') are added as a family, the EEVEE node panels by name.
_NODE_PANELS = ("EEVEE_MATERIAL_PT_context_material", "EEVEE_MATERIAL_PT_surface", "EEVEE_WORLD_PT_surface")
# Previews need bl_use_preview; the light's type is in our own light panel; Simplify is drawn by
# panels.SimplifySection with what of it the tracer reads, among our panels (Blender's would show
# above them: panels.py says why, before its RENDER_PT_ classes).
_SKIP_PANELS = {"DATA_PT_preview", "TEXTURE_PT_preview", "DATA_PT_light", "RENDER_PT_simplify",
                "RENDER_PT_simplify_viewport", "RENDER_PT_simplify_render", "RENDER_PT_simplify_greasepencil"}
_added_to = []


def pass_outputs(view_layer):
    """The core's aux outputs that the view layer's enabled passes need."""
    outputs = []
    if view_layer.use_pass_z:
        outputs += ["distance", "direction"]
    if view_layer.use_pass_normal:
        outputs.append("normal")
    if view_layer.use_pass_object_index or view_layer.use_pass_z or view_layer.use_pass_normal:
        outputs.append("object_index")
    return tuple(outputs)


def depth_along_view(distance, direction, camera):
    """Blender's Depth (Z) pass: distance along the view axis -w, not along the ray."""
    z = distance * (direction @ -camera.w)
    return np.where(np.isfinite(distance), z, images.MISS_DEPTH)


def is_last_view_layer(depsgraph):
    """Whether this render() is the frame's last (Blender renders each used view layer in turn)."""
    scene = depsgraph.scene
    if scene.render.use_single_layer:
        return True
    used = [layer.name for layer in scene.view_layers if layer.use]
    return not used or depsgraph.view_layer.name == used[-1]


class RaytraceRenderEngine(bpy.types.RenderEngine):
    bl_idname = ENGINE_ID
    bl_label = "Ray Tracer (e/u/v/w)"
    bl_use_preview = False  # material and light thumbnails are not spheres in a camera's view
    bl_use_postprocess = True  # the compositor and sequencer run on our result
    bl_use_eevee_viewport = True  # Material Preview shading in the 3D View uses EEVEE
    bl_use_shading_nodes_custom = False  # the standard material nodes (Principled BSDF)

    # --- the rendered viewport (blender/viewport.py) ---------------------

    def view_update(self, context, depsgraph):
        """The scene changed while a 3D View shows Rendered shading: read it again, restart the trace."""
        try:
            self.viewport_session().update(context, depsgraph)
        except Exception as error:
            traceback.print_exc()
            viewport.draw_failure(self, error)

    def view_draw(self, context, depsgraph):
        """Draw what the trace has so far (restarting it when the view moved)."""
        try:
            self.viewport_session().draw(self, context, depsgraph)
        except Exception as error:
            traceback.print_exc()
            viewport.draw_failure(self, error)

    def viewport_session(self):
        session = getattr(self, "_viewport_session", None)
        if session is None:
            session = self._viewport_session = viewport.ViewportSession()
        return session

    def __del__(self):
        # Blender frees the engine when the 3D View leaves Rendered shading: stop its trace.
        session = getattr(self, "_viewport_session", None)
        if session is not None:
            session.close()

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", "COLOR")
        if renderlayer.use_pass_z:
            self.register_pass(scene, renderlayer, "Depth", 1, "Z", "VALUE")
        if renderlayer.use_pass_normal:
            self.register_pass(scene, renderlayer, "Normal", 3, "XYZ", "VECTOR")
        if renderlayer.use_pass_object_index:
            self.register_pass(scene, renderlayer, "IndexOB", 1, "X", "VALUE")

    def render(self, depsgraph):
        """A UserError becomes the render's error message; anything else is reported as a bug.

        Entered on F12's render thread, with Blender's main thread held in a timer
        (render_gate says why); held again before the next view layer's entry.
        """
        render_gate.gate.release_main_thread()
        with _renders_lock:
            _renders["running"] += 1
        try:
            self.render_frame(depsgraph)
        except UserError as error:
            self.fail(str(error))
        except Exception as error:
            traceback.print_exc()
            self.fail(f"{internal_error_message(error)}; the traceback is in the system console")
        finally:
            with _renders_lock:
                _renders["running"] -= 1
            if not is_last_view_layer(depsgraph):
                render_gate.gate.hold_main_thread()

    def fail(self, message):
        self.error_set(message)
        self.report({"ERROR"}, message)

    def render_frame(self, depsgraph):
        scene = depsgraph.scene
        view_layer = depsgraph.view_layer
        settings = scene_settings(scene, film=True)
        pool.prepare(settings)  # the workers start while the scene is read
        reading = read_scene(scene, depsgraph)
        tracer = TileTracer(reading.camera, reading.data, settings, pass_outputs(view_layer))
        camera = reading.camera
        if (camera.nx, camera.ny) != (self.resolution_x, self.resolution_y):
            self.report({"ERROR"}, f"raster {camera.nx} x {camera.ny} differs from the render size "
                        f"{self.resolution_x} x {self.resolution_y} (border renders are not supported)")
            return
        notes.report_render(self.report, scene, reading, settings)
        # One entry per shape, and a last 0 that object index -1 (a miss) picks.
        pass_index = np.array([source["object"].pass_index for source in reading.sources] + [0])
        total = len(tracer.tiles)
        tiles = tracer.run()
        try:
            for done, tile in enumerate(tiles, 1):
                self.write_tile(tracer, tile, view_layer, pass_index)
                self.update_progress(done / total)
                self.update_stats("", f"Ray Tracer | Tile {done}/{total}")
                if _renders["stop"] or self.test_break():  # the add-on is being unregistered, or Esc
                    break
        finally:
            tiles.close()
        for note in tracer.result.notes:  # traced in Blender's process: no interpreter passed the check
            self.report({"WARNING"}, note)

    def write_tile(self, tracer, tile, view_layer, pass_index):
        """One tile of every pass into the Render Result."""
        region = (slice(tile.j0, tile.j1), slice(tile.i0, tile.i1))
        result = self.begin_result(tile.i0, tile.j0, tile.i1 - tile.i0, tile.j1 - tile.j0, layer=view_layer.name)
        passes = result.layers[0].passes
        out = tracer.result
        images.set_pass(passes["Combined"], out.rgba[region])
        if view_layer.use_pass_z:
            images.set_pass(passes["Depth"], depth_along_view(out.distance[region], out.direction[region], tracer.camera))
        if view_layer.use_pass_normal:
            normal = np.where(out.object_index[region][..., None] >= 0, out.normal[region], 0.0)
            images.set_pass(passes["Normal"], normal)
        if view_layer.use_pass_object_index:
            # Like Cycles: the object's pass index, 0 where the ray misses (index -1).
            images.set_pass(passes["IndexOB"], pass_index[out.object_index[region]])
        self.end_result(result)


def _compatible_panels():
    # Subclassed panels share their parent's set (NODE_DATA_PT_light is a DATA_PT_light).
    panels = bpy.types.Panel.__subclasses__()
    skipped = {id(panel.COMPAT_ENGINES) for panel in panels if panel.__name__ in _SKIP_PANELS}
    for panel in panels:
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if engines is None or id(engines) in skipped:
            continue
        if "BLENDER_RENDER" in engines or panel.__name__ in _NODE_PANELS:
            yield panel


def register_engine():
    """Register the engine class, unless it is still registered, waiting for a render to end."""
    _renders["stop"] = False
    if _renders["unregister_pending"]:
        _renders["unregister_pending"] = False
        # A timer left pending to the end made the bpy 4.2 module crash at exit (SIGSEGV).
        if bpy.app.timers.is_registered(_unregister_when_idle):
            bpy.app.timers.unregister(_unregister_when_idle)
        return
    bpy.utils.register_class(RaytraceRenderEngine)
    render_gate.register()


def unregister_engine():
    """Unregister the engine class now, or, while a render runs, stop it and unregister after it."""
    with _renders_lock:
        if _renders["running"]:
            _renders["stop"] = _renders["unregister_pending"] = True
    if _renders["unregister_pending"]:
        bpy.app.timers.register(_unregister_when_idle, first_interval=0.1)
    else:
        _unregister_engine_class()


def _unregister_engine_class():
    render_gate.unregister()
    bpy.utils.unregister_class(RaytraceRenderEngine)


def _unregister_when_idle():
    """A timer on the main thread: unregister the engine once no render job holds it (None: done)."""
    if not _renders["unregister_pending"]:
        return None  # registered again meanwhile
    job_running = getattr(bpy.app, "is_job_running", None)
    if _renders["running"] or (job_running is not None and job_running("RENDER")):
        return 0.2
    _renders["unregister_pending"] = False
    _unregister_engine_class()
    return None


def register():
    viewport.register()
    for panel in _compatible_panels():
        if ENGINE_ID not in panel.COMPAT_ENGINES:
            panel.COMPAT_ENGINES.add(ENGINE_ID)
            _added_to.append(panel)


def unregister():
    viewport.unregister()
    while _added_to:
        _added_to.pop().COMPAT_ENGINES.discard(ENGINE_ID)


classes = (RaytraceRenderEngine,)
