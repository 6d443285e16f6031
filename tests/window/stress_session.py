"""One stress session inside Blender's window (tests/window/stress.py starts it under Xvfb):

    blender --factory-startup START.blend --python tests/window/stress_session.py -- ours|control ROUNDS

The same driving for both kinds, from bpy.app.timers at 480 x 270: ROUNDS rounds of a
modal run (ours: Render to Image and Verify alternating; control: an OpenGL render of
the viewport, Blender's own) with 7-degree orbits and redraws every 0.3 s, Rendered and
Solid shading toggled every fourth tick; then 5 F12 in a row, a double F12, 4 F12 during
a viewport pass and one during the modal run. "ours" renders with our engine (the
rendered viewport and F12 are ours); "control" never registers the add-on and renders
with Workbench. The session then quits as a user does (wm.quit_blender); stress.py reads
the exit status and the console.
"""

import math
import os
import sys
import time
import traceback

import bpy

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)
KIND, ROUNDS = sys.argv[sys.argv.index("--") + 1], int(sys.argv[sys.argv.index("--") + 2])
OURS = KIND == "ours"


def area(kind):
    window = bpy.context.window_manager.windows[0]
    return window, next(a for a in window.screen.areas if a.type == kind)


def setup():
    scene = bpy.context.scene
    if OURS:
        import raytrace_addon

        raytrace_addon.register()
        scene.render.engine = "RAYTRACE_EUVW"
    else:
        scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 480, 270, 100
    for k, x in enumerate((-2.2, 0.0, 2.2)):
        bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, location=(x, 0.0, 1.0))
    camera = scene.camera
    camera.location, camera.rotation_euler = (0.0, -9.0, 3.0), (math.radians(75.0), 0.0, 0.0)
    return scene


def modal_run(round_number):
    """One modal run from the Properties editor: ours alternate; the control renders the viewport."""
    window, properties = area("PROPERTIES")
    with bpy.context.temp_override(window=window, area=properties):
        if not OURS:
            _, view = area("VIEW_3D")
            with bpy.context.temp_override(window=window, area=view):
                bpy.ops.render.opengl("INVOKE_DEFAULT")
        elif round_number % 2:
            bpy.ops.raytrace.verify("INVOKE_DEFAULT", max_rays=20_000)
        else:
            bpy.ops.raytrace.render_image("INVOKE_DEFAULT")


def orbit_ticks(count, tick_offset=0):
    """count ticks of 0.3 s: a 7-degree orbit and a redraw each, shading toggled every fourth."""
    from mathutils import Euler

    for tick in range(count):
        _, view = area("VIEW_3D")
        space = view.spaces.active
        space.region_3d.view_rotation.rotate(Euler((0.0, 0.0, math.radians(7.0))))
        if (tick + tick_offset) % 4 == 3:
            space.shading.type = "SOLID" if space.shading.type == "RENDERED" else "RENDERED"
        view.tag_redraw()
        yield 0.3


def f12(window):
    with bpy.context.temp_override(window=window):
        bpy.ops.render.render("INVOKE_DEFAULT")


def wait_render(timeout=60.0):
    start = time.perf_counter()
    while bpy.app.is_job_running("RENDER") and time.perf_counter() - start < timeout:
        yield 0.1


def steps():
    setup()
    window, view = area("VIEW_3D")
    view.spaces.active.shading.type = "RENDERED"
    yield 1.0
    for round_number in range(ROUNDS):
        modal_run(round_number)
        yield from orbit_ticks(8, round_number)
    for _ in range(5):
        f12(window)
        yield from wait_render()
        yield 0.3
    f12(window)
    f12(window)  # a double F12: the second while the first runs
    yield from wait_render()
    view.spaces.active.shading.type = "RENDERED"
    for _ in range(4):
        area("VIEW_3D")[1].spaces.active.region_3d.view_distance += 0.5  # a new viewport pass
        area("VIEW_3D")[1].tag_redraw()
        yield 0.2
        f12(window)
        yield from wait_render()
    modal_run(0)
    yield 0.2
    f12(window)
    yield from wait_render()
    yield from orbit_ticks(4)
    yield 2.0


def run():
    plan = steps()

    def tick():
        try:
            return next(plan)
        except StopIteration:
            print("STRESS: driving done", flush=True)
        except Exception as error:
            print(f"STRESS: a step failed: {error!r}", flush=True)
            traceback.print_exc()
        bpy.ops.wm.quit_blender()
        return None

    bpy.app.timers.register(tick, first_interval=1.0)


run()
