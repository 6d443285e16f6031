"""The rendered viewport's Blender half (blender/viewport.py) as far as a Blender without a
window runs it, on every Blender of the suite (3.4 -b, bpy 4.2, 5.0, 5.3).

Not run here: view_of (it reads the 3D View's region); it runs in Debian's Blender 3.4 window
(tests/window). draw_image: without a window the gpu module refuses to draw (every call raised
SystemError in Blender 3.4 -b and bpy 4.2 and 5.0, even gpu.types.Buffer from 5.0; bpy 5.3 asks
for gpu.init first), so it is drawn only where gpu.init exists (bpy 5.3), into an offscreen
framebuffer. Checked on every Blender: the drawing calls
draw_image makes exist with the arguments it passes, and a ViewportSession, given a view's
camera and the scene's reading as view_update hands them over, traces the view to its end
from its timer callback, as in a window.
"""

import inspect

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
gpu = pytest.importorskip("gpu")

from raytrace_addon.core import render  # noqa: E402
from raytrace_addon.blender import viewport  # noqa: E402
from raytrace_addon.blender.api import scene_settings  # noqa: E402
from raytrace_addon.blender.scene import read_scene  # noqa: E402
from raytrace_addon.bridge.viewport_trace import view_camera  # noqa: E402
from integration_scenes import new_scene  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def test_the_drawing_calls_exist_with_the_arguments_draw_image_passes():
    functions = bpy.types.RenderEngine.bl_rna.functions
    parameters = {name: [p.identifier for p in functions[name].parameters]
                  for name in ("bind_display_space_shader", "unbind_display_space_shader", "update_stats")}
    assert parameters == {"bind_display_space_shader": ["scene"], "unbind_display_space_shader": [],
                          "update_stats": ["stats", "info"]}
    assert callable(gpu.types.Buffer) and callable(gpu.types.GPUTexture) and callable(gpu.state.blend_set)
    from gpu_extras.presets import draw_texture_2d

    # draw_texture_2d(texture, position, width, height): any later parameter has a default
    # (5.0 added is_scene_linear_with_rec709_srgb_target=False, the plain image shader as before).
    signature = list(inspect.signature(draw_texture_2d).parameters.values())
    assert [p.name for p in signature[:4]] == ["texture", "position", "width", "height"]
    assert all(p.default is not inspect.Parameter.empty for p in signature[4:])


def scene_and_view(nx=64, ny=48):
    """new_scene's spheres, and the camera a 3D View looking through the scene's camera would
    have: its view matrix and Blender's own projection matrix of that camera."""
    scene = new_scene(nx, ny)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return scene, depsgraph, camera_view(scene, depsgraph, nx, ny)


def camera_view(scene, depsgraph, nx, ny):
    """The view through the scene's camera of a region of nx x ny pixels."""
    camera = scene.camera
    window = camera.calc_matrix_camera(depsgraph, x=nx, y=ny)
    view = camera.matrix_world.inverted()
    return view_camera(np.array(view), np.array(window), nx, ny)


@pytest.fixture
def started():
    """A ViewportSession started as update() starts it after view_of: the settings, the reading
    with the view's camera, restart(camera); its timer unregistered afterwards (a timer left
    registered crashed the bpy 4.2 module at exit)."""
    scene, depsgraph, camera = scene_and_view()
    session = viewport.ViewportSession()
    session.settings = scene_settings(scene, film=True)
    session.data = read_scene(scene, depsgraph, camera=camera).data
    session.restart(camera)
    yield session
    session.close()
    if bpy.app.timers.is_registered(session._timer):
        bpy.app.timers.unregister(session._timer)


def test_a_session_traces_the_view_to_its_end_from_its_timer(started):
    session, camera = started, started.trace.camera
    assert bpy.app.timers.is_registered(session._timer)
    assert session.status().startswith("Ray Tracer | Pass ")
    for _ in range(10_000):  # the timer's calls (a window would make them)
        if session.trace.done:
            break
        assert session.poll() is not None
    trace = session.trace
    assert trace.done and trace.error is None
    assert session.status() == f"Ray Tracer | {camera.nx} x {camera.ny}, done"
    # Its last pass is the full render of that camera (the same whatever the tile size).
    expected = render(camera, session.data, session.settings).rgba
    np.testing.assert_array_equal(trace.image, expected)
    # Nothing was drawn (no window), so the timer goes on asking for a redraw.
    assert session.poll() == viewport.REDRAW_INTERVAL
    session.stop("The scene has no active camera")
    assert session.trace is None and session.status() == "Ray Tracer: The scene has no active camera"
    assert session.poll() is None  # the timer ends


def test_a_new_view_cancels_the_running_trace(started):
    session = started
    session.poll()
    first = session.trace
    scene = bpy.context.scene
    resized = camera_view(scene, bpy.context.evaluated_depsgraph_get(), 32, 24)  # the region resized
    session.restart(resized)
    assert first.cancelled and first.stopped_at is not None and not first.done
    assert session.trace is not first and (session.trace.camera.nx, session.trace.camera.ny) == (32, 24)


def test_a_file_load_stops_every_session_and_its_timer(started):
    """Loading a file (here: the next scene's empty home file) stops the running sessions
    and unregisters their timers before the load (the add-on's load_pre handler); with the
    timer left registered across the load, the bpy 4.2 module crashed at exit (SIGSEGV)."""
    session = started
    assert bpy.app.timers.is_registered(session._timer)
    scene_and_view(32, 24)  # bpy.ops.wm.read_homefile
    assert session.closed and session.trace.cancelled
    assert not bpy.app.timers.is_registered(session._timer)


def test_draw_image_draws_the_trace_where_the_gpu_module_can_draw_without_a_window():
    """draw_image itself, where a Blender can draw without a window (bpy 5.3: gpu.init; here
    Vulkan on Mesa's llvmpipe), into an 8-bit offscreen framebuffer, in a process of its own (a
    GPU left initialised is no state for the rest of the suite).

    What comes out is the traced linear values themselves, to the framebuffer's 8 bits (half a
    step, 0.5/255, plus RGBA16F's rounding of values <= 1, 2**-11): the upload, the texture,
    the quad at the session's rectangle and the premultiplied blend. The view transform is not
    applied there: draw_texture_2d binds its own image shader. In Debian's Blender 3.4 window the
    same draw shows the traced values through the view transform (tests/window checks a pixel
    against sRGB's encoding): the window applies it; a 5.x window is not available here.
    """
    import json
    import os
    import subprocess
    import sys

    if not hasattr(gpu, "init"):
        pytest.skip(f"Blender {bpy.app.version_string}: no gpu.init, no drawing without a window")
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "viewport_draw_offscreen.py")
    run = subprocess.run([sys.executable, script], capture_output=True, text=True, timeout=300)
    lines = [line for line in run.stdout.splitlines() if line.startswith("RESULT ")]
    assert lines, run.stdout[-2000:] + run.stderr[-2000:]
    result = json.loads(lines[-1][len("RESULT "):])
    if "skipped" in result:
        pytest.skip(result["skipped"])
    assert "error" not in result, result["error"]
    traced, drawn = np.array(result["traced"]), np.array(result["pixels"])
    assert traced.shape == drawn.shape
    assert np.abs(drawn - np.clip(traced, 0.0, 1.0)).max() <= 0.5 / 255 + 2.0 ** -11
