"""Run by test_viewport_session.py in a process of its own (python viewport_draw_offscreen.py):
a ViewportSession's draw_image into an offscreen framebuffer, where the gpu module can draw
without a window (gpu.init, bpy 5.3). It needs a RenderEngine for bind_display_space_shader,
so it draws from the render() of an engine of its own. Prints one JSON line: the traced
(linear) pixels and the framebuffer's, or why it could not draw.
"""

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.dirname(os.path.dirname(HERE)), HERE]

import bpy  # noqa: E402
import gpu  # noqa: E402
import numpy as np  # noqa: E402
from mathutils import Matrix  # noqa: E402

NX, NY = 16, 12


def main():
    if not hasattr(gpu, "init"):
        return {"skipped": f"Blender {bpy.app.version_string}: no gpu.init, no drawing without a window"}
    try:
        gpu.init()
    except SystemError as error:
        return {"skipped": f"gpu.init failed: {error}"}
    import raytrace_addon
    from raytrace_addon.blender import viewport
    from raytrace_addon.blender.api import scene_settings
    from raytrace_addon.blender.scene import read_scene
    from integration_scenes import new_scene

    raytrace_addon.register()
    drawn = {}

    class OffscreenDraw(bpy.types.RenderEngine):
        bl_idname = "RAYTRACE_TEST_OFFSCREEN_DRAW"
        bl_label = "draw_image into an offscreen buffer"

        def render(self, depsgraph):
            try:
                offscreen = gpu.types.GPUOffScreen(NX, NY)
                with offscreen.bind():
                    framebuffer = gpu.state.active_framebuffer_get()
                    framebuffer.clear(color=(0.0, 0.0, 0.0, 0.0))
                    with gpu.matrix.push_pop(), gpu.matrix.push_pop_projection():
                        # Pixel space, as a region draws (ED_region_pixelspace).
                        gpu.matrix.load_projection_matrix(Matrix.Identity(4))
                        gpu.matrix.load_matrix(Matrix.Translation((-1.0, -1.0, 0.0)) @ Matrix.Diagonal(
                            (2.0 / NX, 2.0 / NY, 1.0, 1.0)))
                        session.draw_image(self, depsgraph.scene, session.trace)
                    pixels = framebuffer.read_color(0, 0, NX, NY, 4, 0, "FLOAT")
                    drawn["pixels"] = np.array(pixels.to_list(), dtype=np.float32).reshape(NY, NX, 4).tolist()
                offscreen.free()
            except Exception as error:  # reported, not raised inside Blender's render job
                drawn["error"] = f"{type(error).__name__}: {error}"

    bpy.utils.register_class(OffscreenDraw)
    scene = new_scene(NX, NY)
    reading = read_scene(scene, bpy.context.evaluated_depsgraph_get())
    session = viewport.ViewportSession()
    session.settings, session.data, session.rectangle = scene_settings(scene, film=True), reading.data, (0, 0, NX, NY)
    session.restart(reading.camera)
    while not session.trace.done:
        session.poll()
    bpy.app.timers.unregister(session._timer)
    scene.render.engine = OffscreenDraw.bl_idname
    bpy.ops.render.render()
    drawn.update(traced=session.trace.image.tolist(), backend=gpu.platform.backend_type_get(),
                 renderer=gpu.platform.renderer_get(), version=bpy.app.version_string)
    session.close()
    return drawn


print("RESULT " + json.dumps(main()), flush=True)
