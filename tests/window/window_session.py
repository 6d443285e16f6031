"""Driven inside Blender's real window (tests/window/test_window.py starts it under Xvfb):

    blender --factory-startup EMPTY.blend --python tests/window/window_session.py -- OUT_DIR

Steps run from bpy.app.timers, so the window draws between them, and
bpy.ops.screen.screenshot saves what it shows into OUT_DIR. What the steps
measure goes to OUT_DIR/results.json; the test reads it. A failing step ends
the session with its traceback in the results (never a window left open).
"""

import json
import math
import os
import sys
import time
import traceback

import bpy
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)
OUT = sys.argv[sys.argv.index("--") + 1]

import raytrace_addon  # noqa: E402

results = {"screenshots": [], "steps": []}


def window_area(kind):
    window = bpy.context.window_manager.windows[0]
    for area in window.screen.areas:
        if area.type == kind:
            return window, area
    raise RuntimeError(f"no {kind} area in the window")


def screenshot(name):
    window, area = window_area("VIEW_3D")
    path = os.path.join(OUT, name)
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.screen.screenshot(filepath=path)
    results["screenshots"].append(path)


def view3d():
    return window_area("VIEW_3D")[1].spaces.active


def redraw():
    """What navigating with the mouse does besides changing the view: redraw the 3D View."""
    window_area("VIEW_3D")[1].tag_redraw()


def session():
    from raytrace_addon.blender.viewport import SESSIONS

    live = [s for s in SESSIONS if not s.closed]
    return live[0] if len(live) == 1 else None


def wait_until(condition, timeout):
    """Yields timer delays until condition() holds; returns the seconds it took (timeout: None)."""
    start = time.perf_counter()
    while not condition():
        if time.perf_counter() - start > timeout:
            return None
        yield 0.05
    return time.perf_counter() - start


def trace_finished():
    s = session()
    return s is not None and s.trace is not None and s.trace.done and s.texture_version == (
        id(s.trace.image), s.trace.version)


def build_scene():
    scene = bpy.context.scene
    scene.render.engine = "RAYTRACE_EUVW"
    scene.render.resolution_x, scene.render.resolution_y = 960, 540
    colours = ((0.8, 0.15, 0.1), (0.1, 0.6, 0.2), (0.15, 0.3, 0.8))
    for index, (x, colour) in enumerate(zip((-2.2, 0.0, 2.2), colours)):
        bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=1.0, location=(x, 0.0, 1.0))
        material = bpy.data.materials.new(f"Colour {index}")
        material.diffuse_color = colour + (1.0,)
        material.use_nodes = True
        material.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = colour + (1.0,)
        bpy.context.active_object.data.materials.append(material)
    camera = scene.camera
    camera.location = (0.0, -9.0, 3.0)
    camera.rotation_euler = (math.radians(75.0), 0.0, 0.0)
    return scene


def record(name, **values):
    results["steps"].append(dict(name=name, **values))


def gate_timer_follows_the_engine():
    """render_gate's timer runs only while a scene renders with our engine: it stops itself once
    none does, and starts again when one is set (a message bus notification, on the main thread)
    or comes back by an undo (which sends no notification). Seconds until each state (None: not
    within 10 s; timers run between redraws, which take 1 to 2 s on software GL here)."""
    from raytrace_addon.blender import render_gate

    def running():
        return bpy.app.timers.is_registered(render_gate._tick)

    def stopped():
        return not running()

    seconds = {"stopped with the factory engine": (yield from wait_until(stopped, 10.0))}
    bpy.context.scene.render.engine = "RAYTRACE_EUVW"
    seconds["running with ours"] = yield from wait_until(running, 10.0)
    bpy.ops.ed.undo_push(message="Ray Tracer engine")
    bpy.context.scene.render.engine = "BLENDER_WORKBENCH"
    bpy.ops.ed.undo_push(message="Workbench engine")
    seconds["stopped with Workbench"] = yield from wait_until(stopped, 10.0)
    bpy.ops.ed.undo()
    seconds["running with ours again by undo"] = yield from wait_until(running, 10.0)
    yield 0.5  # and still running: the tick keeps it while our engine is set
    still_running, engine_after_undo = running(), bpy.context.scene.render.engine
    # A scene of ours appended from another file publishes no engine change: the depsgraph
    # update after it starts the timer. The scene is written out, the engine set back to
    # Workbench (timer stopped), then the scene appended, and removed again.
    library = os.path.join(OUT, "gate_library.blend")
    bpy.data.libraries.write(library, {bpy.context.scene})
    bpy.context.scene.render.engine = "BLENDER_WORKBENCH"
    seconds["stopped with Workbench again"] = yield from wait_until(stopped, 10.0)
    with bpy.data.libraries.load(library) as (source, target):
        target.scenes = list(source.scenes)
    appended = target.scenes[0]
    appended_engine = appended.render.engine
    seconds["running with a scene of ours appended"] = yield from wait_until(running, 10.0)
    bpy.data.scenes.remove(appended)
    record("gate timer follows the engine", seconds=seconds, still_running=still_running,
           engine_after_undo=engine_after_undo, appended_engine=appended_engine)


def construction_in_the_default_scene():
    """Draw Construction on the factory scene (cube, camera, light) from the default view, as a new
    user does: how large its labels and lines come out on the screen there, and in camera view how
    much of the picture inside the camera frame the drawing covers (the screenshot with it against
    one with it hidden). Then it is cleared and the view put back."""
    from bpy_extras.view3d_utils import location_3d_to_region_2d

    window, area = window_area("VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    view = area.spaces.active.region_3d
    before = (view.view_perspective, view.view_rotation.copy(), view.view_location.copy(), view.view_distance)
    scene = bpy.context.scene
    scene.raytrace.explain_pixel_i, scene.raytrace.explain_pixel_j = 960, 540  # the middle: the cube
    with bpy.context.temp_override(window=window, area=area, region=region):
        drawn = bpy.ops.raytrace.draw_construction()
    yield 1.0
    screenshot("00a_construction_default_view.png")

    def on_screen(a, b):
        a, b = (location_3d_to_region_2d(region, view, point) for point in (a, b))
        return None if a is None or b is None else (a - b).length

    from raytrace_addon.blender.construction import PART_KEY, find_collection

    collection = find_collection(scene)
    labels, lines = {}, {}
    for obj in collection.objects:
        where = obj.matrix_world.translation
        if obj.type == "FONT":  # the em's height on the screen (the label's up is its matrix's y)
            labels[obj[PART_KEY]] = on_screen(where, where + obj.data.size * obj.matrix_world.col[1].xyz.normalized())
        elif obj.type == "CURVE":  # the line's width on the screen at its last point, across the view
            end = obj.data.splines[0].points[-1]
            tip = obj.matrix_world @ end.co.xyz
            across = view.view_rotation @ __import__("mathutils").Vector((1.0, 0.0, 0.0))
            lines[obj[PART_KEY]] = on_screen(tip, tip + 2.0 * obj.data.bevel_depth * end.radius * across)
    view.view_perspective = "CAMERA"
    redraw()
    yield 1.0
    screenshot("00b_construction_camera_view.png")
    covered = camera_frame_covered(window, area, region, collection)
    record("construction", drawn=sorted(drawn), labels_px=labels, lines_px=lines, **covered)
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.raytrace.clear_construction()
    view.view_perspective, view.view_rotation, view.view_location, view.view_distance = before
    redraw()
    yield 0.5


def camera_frame_covered(window, area, region, collection):
    """The share of the camera frame's pixels (inside its border) the construction changes on screen."""
    from bpy_extras.view3d_utils import location_3d_to_region_2d

    frame = [bpy.context.scene.camera.matrix_world @ corner for corner in bpy.context.scene.camera.data.view_frame(
        scene=bpy.context.scene)]
    corners = [location_3d_to_region_2d(region, area.spaces.active.region_3d, corner) for corner in frame]
    x0, x1 = (int(f(c.x for c in corners)) + region.x for f in (min, max))
    y0, y1 = (int(f(c.y for c in corners)) + region.y for f in (min, max))
    shown = screen_pixels(window)
    collection.hide_viewport = True
    hidden = screen_pixels(window)
    collection.hide_viewport = False
    inside = (slice(y0 + 4, y1 - 4), slice(x0 + 4, x1 - 4))  # the border itself is drawn by Blender too
    changed = (np.abs(shown[inside] - hidden[inside]).max(axis=-1) > 8)
    return {"frame_pixels": int(changed.size), "covered": float(changed.mean())}


def screen_pixels(window, name=None):
    """The main window, drawn and swapped just before (Blender's screenshot reads the front buffer,
    which under Xvfb holds nothing of a window drawn before another window was), as a screenshot
    (name: kept and listed in the results; None: removed): (height, width, 3) in 0..255, bottom row first."""
    with bpy.context.temp_override(window=window):
        bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)
    if name is not None:
        screenshot(name)
        path = results["screenshots"][-1]
    else:
        path = os.path.join(OUT, "pixels_check.png")
        with bpy.context.temp_override(window=window, area=window_area("VIEW_3D")[1]):
            bpy.ops.screen.screenshot(filepath=path)
    shot = bpy.data.images.load(path)
    width, height = shot.size
    pixels = np.empty(width * height * 4, dtype=np.float32)
    shot.pixels.foreach_get(pixels)
    bpy.data.images.remove(shot)
    if name is None:
        os.remove(path)
    return pixels.reshape(height, width, 4)[..., :3] * 255.0


def steps():
    raytrace_addon.register()
    yield from gate_timer_follows_the_engine()
    yield from construction_in_the_default_scene()
    scene = build_scene()
    space = view3d()
    space.shading.type = "RENDERED"
    view = space.region_3d
    view.view_perspective = "PERSP"
    view.view_location = (0.0, 0.0, 1.0)
    view.view_distance = 12.0
    yield 0.3
    yield from wait_until(lambda: session() is not None and session().trace is not None
                          and session().trace.image is not None, 10.0)
    first = session().trace
    record("first pass", pass_number=first.pass_number, pass_count=first.pass_count,
           raster=[first.camera.nx, first.camera.ny])
    screenshot("01_viewport_coarse.png")
    took = yield from wait_until(trace_finished, 60.0)
    record("free view refined", seconds=took, passes_drawn=session().passes_drawn)
    check_free_view(scene)
    screenshot("02_viewport_refined.png")

    # A change while a pass runs: the old trace stops within one tile.
    Euler = __import__("mathutils").Euler
    # 4 x 4 samples make a last pass long enough to change the view in the middle of it.
    before = session().trace
    scene.raytrace.samples = 4
    view.view_rotation.rotate(Euler((0.0, 0.0, math.radians(35.0))))
    redraw()
    yield from wait_until(lambda: session().trace is not before and session().trace.pass_number == 4, 20.0)
    old = session().trace
    view.view_rotation.rotate(Euler((0.0, 0.0, math.radians(10.0))))
    redraw()
    yield from wait_until(lambda: session().trace is not old, 10.0)
    stopped = old.stopped_at is not None
    record("cancelled on change", old_cancelled=old.cancelled, old_stopped=stopped, old_done=old.done,
           seconds_to_stop=old.stopped_at - old.cancelled_at, restarted=session().trace is not old)
    scene.raytrace.samples = 1
    took = yield from wait_until(trace_finished, 60.0)
    record("rotated refined", seconds=took)
    screenshot("03_viewport_rotated.png")

    view.view_perspective = "ORTHO"
    redraw()
    yield 0.1
    took = yield from wait_until(trace_finished, 60.0)
    record("orthographic refined", seconds=took, projection=session().trace.camera.projection)
    check_free_view(scene)
    screenshot("04_viewport_orthographic.png")

    view.view_perspective = "CAMERA"
    redraw()
    yield 0.1
    took = yield from wait_until(trace_finished, 60.0)
    check_camera_view(scene)
    record("camera view refined", seconds=took)
    screenshot("05_viewport_camera.png")
    yield from viewport_colour(scene)

    # A scene change restarts it too.
    bpy.data.objects["Sphere.001"].location.z += 0.8
    yield 0.1
    took = yield from wait_until(trace_finished, 60.0)
    record("scene change refined", seconds=took)
    screenshot("06_viewport_scene_change.png")
    yield from panels(scene)


def panels(scene):
    """Properties > Render and the sidebar as a user opens them; Explain, Render to Image, Pick."""
    window, properties = window_area("PROPERTIES")
    properties.spaces.active.context = "RENDER"
    space = view3d()
    space.show_region_ui = True
    properties.tag_redraw()
    redraw()
    yield 0.5
    yield from render_panels_as_laid_out(properties)
    screenshot("07_panels_render_properties.png")
    # The sidebar's Ray Tracer tab (Blender 3.4 has no API to choose a tab: click it). The tabs
    # run down the sidebar's right edge, Item, Tool, View, Ray Tracer; in the factory layout of a
    # 1600 x 1000 window the last is at (1307, 744), measured on 07_panels_render_properties.png.
    sidebar = next(r for r in window_area("VIEW_3D")[1].regions if r.type == "UI")
    x, y = sidebar.x + sidebar.width - 10, 744
    click(window, x, y)
    yield 0.5
    screenshot("07c_sidebar_ray_tracer_tab.png")
    # The whole Render tab, the Properties editor maximised (Ctrl Space), then back.
    with bpy.context.temp_override(window=window, area=properties):
        bpy.ops.screen.screen_full_area()
    yield 0.5
    screenshot_window(window, "07b_panels_render_properties_full.png")
    # Simplify opened (a click on its header, at (115, 615) in this layout: measured on 07b), then the
    # editor scrolled to its end: Blender's panels for every engine follow ours.
    click(window, 115, 615)
    yield 0.5  # laid out open before scrolling: a scroll stops at the region's height as last drawn
    for _ in range(60):
        window.event_simulate(type="WHEELDOWNMOUSE", value="PRESS", x=700, y=500)
    yield 0.5
    screenshot_window(window, "07d_panels_render_properties_simplify_and_end.png")
    _, properties = window_area("PROPERTIES")
    with bpy.context.temp_override(window=window, area=properties):
        bpy.ops.screen.screen_full_area()
    yield 0.3
    window, properties = window_area("PROPERTIES")

    # Pick: the camera view's pixel under a sphere's centre is the pixel whose ray hits it.
    from bpy_extras.view3d_utils import location_3d_to_region_2d
    from raytrace_addon.blender import pick

    _, area = window_area("VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    centre = bpy.data.objects["Sphere.002"].matrix_world.translation
    at = location_3d_to_region_2d(region, area.spaces.active.region_3d, centre)
    picked = pick.pixel_at(bpy.context, window, region.x + at.x, region.y + at.y)
    traced = raytrace_addon.trace_scene(scene)
    hit = traced.objects[traced.object_index[picked[1], picked[0]]] if picked else None
    record("pick in the camera view", pixel=picked, hits=hit,
           outside=pick.pixel_at(bpy.context, window, region.x + 2, region.y + 2))

    # Explain: the full steps in a Text Editor (a new window), two short lines in the panel.
    scene.raytrace.explain_pixel_i, scene.raytrace.explain_pixel_j = picked
    before = len(bpy.context.window_manager.windows)
    with bpy.context.temp_override(window=window, area=properties):
        result = bpy.ops.raytrace.explain_pixel()
    yield 0.5
    windows = bpy.context.window_manager.windows
    editors = [a for w in windows for a in w.screen.areas if a.type == "TEXT_EDITOR"]
    record("explain", result=sorted(result), new_windows=len(windows) - before,
           text_editor_shows=editors[0].spaces.active.text.name if editors else None,
           lines=len(bpy.data.texts["Raytrace Explain"].lines))
    if len(windows) > before:
        screenshot_window(windows[-1], "08_explain_text_editor.png")
    screenshot("09_panels_after_explain.png")
    yield from teaching_summary(window)

    # Render to Image: shown as F12 shows its result (here: a new render window), fitted. Suzanne
    # beside the spheres: an object no reader of ours models, named first in Render Notes.
    from raytrace_addon.blender import notes

    bpy.ops.mesh.primitive_monkey_add(location=(0.0, 3.0, 1.0))
    monkey = bpy.context.active_object
    scene.raytrace.view_mode = "NORMALS"
    before = len(windows)
    notes.forget(scene)
    # 2 x 2 samples: a render of a few seconds, over which the window's own timer calls (one a
    # redraw, 0.2 to 1.6 s here) look for tile threads several times (at 1 sample it was over
    # within 2 of them once).
    samples, scene.raytrace.samples = scene.raytrace.samples, 2
    times = callback_times()
    with bpy.context.temp_override(window=window, area=properties):
        bpy.ops.raytrace.render_image("INVOKE_DEFAULT")
    image = bpy.data.images.get("Raytrace")
    # The modal render remembers the render's notes when its last tile is in.
    alive = []  # tile threads found alive at each of the session's timer calls (the window's own time)
    # The main window's status bar while it runs (tiles done, seconds, Esc), at two moments, against
    # the same window with the operator's latest text set there by the test: equal, pixel for pixel,
    # if it shows the text as it is now (it stayed at a stale one when only the render window,
    # which has the focus and no status bar, was told to redraw it).
    status_checks = []
    for tiles in (3, 6):
        yield from wait_until(lambda: sampled(alive) and times.operator is not None
                              and times.operator.published >= tiles, 120.0)
        shown = status_bar_strip(window, f"10a_render_to_image_progress_{len(status_checks) + 1}.png")
        text = times.operator.progress_text
        with bpy.context.temp_override(window=window):
            bpy.context.workspace.status_text_set(text)
        expected = status_bar_strip(window, "status_bar_reference.png", keep=False)
        status_checks.append({"text": text, "pixels_differing": int((shown != expected).any(axis=-1).sum())})
    progress_shot = notes.recall(scene) is None  # still running when the screenshots were taken
    took = yield from wait_until(lambda: sampled(alive) and notes.recall(scene) is not None, 300.0)
    scene.raytrace.samples = samples
    yield 0.5
    record("render notes", lines=notes.recall(scene), progress_shot_while_running=progress_shot,
           status_bar=status_checks)
    yield from render_notes_shot(window)
    bpy.data.objects.remove(monkey)
    editors = [(w, a) for w in windows for a in w.screen.areas if a.type == "IMAGE_EDITOR"
               and a.spaces.active.image is not None and a.spaces.active.image.name == "Raytrace"]
    shown = {}
    if editors:
        render_window, editor = editors[0]
        editor_region = next(r for r in editor.regions if r.type == "WINDOW")
        # Fitted: the image's corners land inside the editor, and it fills one of its sides.
        x0, y0 = editor_region.view2d.view_to_region(0.0, 0.0, clip=False)
        x1, y1 = editor_region.view2d.view_to_region(1.0, 1.0, clip=False)
        shown = {"corners": [x0, y0, x1, y1], "region": [editor_region.width, editor_region.height]}
        # Pick on the image: the image's middle is the raster's middle pixel.
        middle = editor_region.view2d.view_to_region(0.5, 0.5, clip=False)
        shown["pick_middle"] = pick.pixel_at(bpy.context, render_window, editor_region.x + middle[0] + 0.5,
                                             editor_region.y + middle[1] + 0.5)
        screenshot_window(render_window, "10_render_to_image_normals.png")
    record("render to image", seconds=took, new_windows=len(windows) - before, tile_threads=alive,
           colorspace=image.colorspace_settings.name, **shown)
    yield from render_to_image_full_size(scene)
    yield from verify_modal(scene)


def status_bar_strip(window, name, keep=True):
    """A screenshot of the main window (kept: listed in the results, else removed), and its status
    bar's text (the bottom left) as RGB bytes."""
    pixels = screen_pixels(window, name if keep else None)
    rows = round(STATUS_BAR_HEIGHT * bpy.context.preferences.system.ui_scale)
    return np.round(pixels[:rows, :pixels.shape[1] // 2]).astype(np.uint8)


# The status bar's height at a UI scale of 1 (pixels; 3.4's factory layout, measured on 10a).
STATUS_BAR_HEIGHT = 20


def teaching_summary(window):
    """The sidebar scrolled to the Teaching panel's summary (after Explain), at the default width."""
    _, area = window_area("VIEW_3D")
    sidebar = next(r for r in area.regions if r.type == "UI")
    x, y = sidebar.x + sidebar.width // 2, sidebar.y + sidebar.height // 2
    for _ in range(12):
        window.event_simulate(type="WHEELDOWNMOUSE", value="PRESS", x=x, y=y)
    yield 0.5
    screenshot("09b_teaching_summary.png")
    from raytrace_addon.blender import construction_panel, notes

    width = notes.label_width(sidebar.width, bpy.context.preferences.system.ui_scale)
    record("teaching summary", sidebar_width=sidebar.width, characters=width,
           lines=construction_panel.summary_lines(bpy.context.scene))
    for _ in range(12):
        window.event_simulate(type="WHEELUPMOUSE", value="PRESS", x=x, y=y)
    yield 0.3


def render_notes_shot(window):
    """Properties > Render maximised and scrolled to its end, where Render Notes is ours' last panel."""
    _, properties = window_area("PROPERTIES")
    with bpy.context.temp_override(window=window, area=properties):
        bpy.ops.screen.screen_full_area()
    yield 0.5
    for _ in range(60):
        window.event_simulate(type="WHEELDOWNMOUSE", value="PRESS", x=700, y=500)
    yield 0.5
    screenshot_window(window, "10b_render_notes.png")
    _, properties = window_area("PROPERTIES")
    with bpy.context.temp_override(window=window, area=properties):
        bpy.ops.screen.screen_full_area()
    yield 0.3


class CallbackTimes:
    """Every call of an operator's invoke() and modal(), timed from inside it (the window is ours
    while it runs): wraps the registered classes' methods for the rest of the session."""

    def __init__(self, *classes):
        # (class name, method, seconds, event type, seconds of this thread's CPU, the operator's stage
        # before the call: Verify's)
        self.calls = []
        self.operator = None  # the last operator called
        self.esc_at = None
        self.esc_seen = []  # seconds from Esc pressed to the call that sees it
        self.esc_stopped = []  # seconds from Esc pressed to the end of that call (the operator stopped)
        self.starts = []  # when each call of self.calls began (perf_counter)
        self.esc_pressed = None
        for cls in classes:
            for name in ("invoke", "modal"):
                setattr(cls, name, self.timed(cls.__name__, name, getattr(cls, name)))

    def timed(self, owner, method, inner):
        def call(op, context, event):
            pressed = None
            if event.type == "ESC" and self.esc_at is not None:
                pressed, self.esc_at = self.esc_at, None
                self.esc_seen.append(time.perf_counter() - pressed)
            start, cpu = time.perf_counter(), time.thread_time()
            self.operator, stage = op, getattr(op, "stage", None)
            try:
                return inner(op, context, event)
            finally:
                end = time.perf_counter()
                self.calls.append((owner, method, end - start, event.type, time.thread_time() - cpu, stage))
                self.starts.append(start)
                if pressed is not None:
                    self.esc_stopped.append(end - pressed)
        return call

    def press_esc(self, window):
        self.esc_at = self.esc_pressed = time.perf_counter()
        window.event_simulate(type="ESC", value="PRESS")
        window.event_simulate(type="ESC", value="RELEASE")

    def since(self, mark):
        calls = self.calls[mark:]
        longest = max(calls, key=lambda c: c[2]) if calls else None
        # Wall time on a loaded machine is mostly waiting for a core: the CPU the call took beside it.
        return {"calls": len(calls), "longest": longest, "over_0.1_s": sum(c[2] > 0.1 for c in calls),
                "invoke": max([c[2] for c in calls if c[1] == "invoke"], default=None),
                "longest_cpu": max([c[4] for c in calls], default=None),
                "over_0.1_s_cpu": sum(c[4] > 0.1 for c in calls), "stages": self.by_stage(calls)}

    @staticmethod
    def by_stage(calls):
        """Per stage the call began in: calls, longest wall and CPU seconds, calls over 0.1 s wall."""
        stages = {}
        for _, _, wall, _, cpu, stage in calls:
            seen = stages.setdefault(str(stage), {"calls": 0, "longest": 0.0, "longest_cpu": 0.0, "over_0.1_s": 0})
            seen["calls"] += 1
            seen["longest"], seen["longest_cpu"] = max(seen["longest"], wall), max(seen["longest_cpu"], cpu)
            seen["over_0.1_s"] += wall > 0.1
        return stages

    def esc(self):
        """The Esc measurements since the last call, then forgotten."""
        found = {"esc_seconds": list(self.esc_seen), "esc_to_stopped": list(self.esc_stopped)}
        if self.esc_pressed is not None and self.esc_seen:
            # Our calls between the key and the call that saw it: how much of that wait was ours.
            seen = self.esc_pressed + self.esc_seen[0]
            ours = [c[2] for c, start in zip(self.calls, self.starts) if self.esc_pressed <= start < seen]
            found["ours_before_esc"] = {"calls": len(ours), "seconds": sum(ours)}
        self.esc_pressed = None
        self.esc_seen.clear()
        self.esc_stopped.clear()
        return found


TIMES = None


def callback_times():
    global TIMES
    if TIMES is None:
        from raytrace_addon.blender.operators import RAYTRACE_OT_render_image
        from raytrace_addon.blender.verify_ops import RAYTRACE_OT_verify

        TIMES = CallbackTimes(RAYTRACE_OT_render_image, RAYTRACE_OT_verify)
    return TIMES


def render_to_image_full_size(scene):
    """Render to Image at 1920 x 1080 in its render window: once copying the image every tick (as
    before), once every PUBLISH_EVERY; then stopped by Esc. Seconds and callback times, measured."""
    from raytrace_addon.blender import notes, operators

    window, properties = window_area("PROPERTIES")
    times = callback_times()
    scene.raytrace.view_mode = "SHADED"
    scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
    runs = {}
    default = operators.PUBLISH_EVERY
    # The copy every tick (as before PUBLISH_EVERY) only when asked: on a loaded machine it is minutes.
    kinds = (("copy every tick", 0.0),) if os.environ.get("RAYTRACE_WINDOW_COPY_EVERY_TICK") else ()
    for label, every in kinds + (("copy every PUBLISH_EVERY", default),):
        operators.PUBLISH_EVERY = every
        notes.forget(scene)
        mark = len(times.calls)
        with bpy.context.temp_override(window=window, area=properties):
            bpy.ops.raytrace.render_image("INVOKE_DEFAULT")
        took = yield from wait_until(lambda: notes.recall(scene) is not None, 300.0)
        runs[label] = dict(seconds=took, publish_every=every, **times.since(mark))
        yield 0.5
    operators.PUBLISH_EVERY = default
    notes.forget(scene)
    mark = len(times.calls)
    with bpy.context.temp_override(window=window, area=properties):
        bpy.ops.raytrace.render_image("INVOKE_DEFAULT")
    yield 1.0
    times.press_esc(window)
    yield 0.5
    runs["stopped by Esc"] = dict(**times.esc(), **times.since(mark))
    scene.render.resolution_x, scene.render.resolution_y = 960, 540
    record("render to image 1920 x 1080", runs=runs)


def click(window, x, y):
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)


def render_panels_as_laid_out(properties):
    """Properties > Render's top-level panels in the order Blender lays them out and draws them.

    Blender 3.4 (ED_region_panels_layout_ex) asks each panel's poll() walking the region's panel
    list backwards, closed panels too, then lays out and draws the shown ones forwards: draw_header()
    and, for open panels, draw(). So the polls reversed give every panel's place, and the draw calls,
    the panels with Python to draw, in the order they appear (no panel was dragged here). Every
    such method of every top-level render panel is wrapped for one redraw.
    """
    calls = []

    def recording_poll(inner, name):
        def poll(cls, context):  # exactly (cls, context): Blender passes as many arguments as it has
            shown = inner(context)
            calls.append(("poll", name, bool(shown)))
            return shown
        return classmethod(poll)

    def recording_draw(inner, name):
        def draw(self, context):
            calls.append(("draw", name, True))
            return inner(self, context)
        return draw

    panels = [p for p in bpy.types.Panel.__subclasses__()
              if getattr(p, "bl_space_type", "") == "PROPERTIES" and getattr(p, "bl_context", "") == "render"
              and not getattr(p, "bl_parent_id", "")]
    methods = [(p, name) for p in panels for name in ("poll", "draw_header", "draw") if hasattr(p, name)]
    own = {(p, name): p.__dict__[name] for p, name in methods if name in p.__dict__}
    try:
        for p, name in methods:
            inner = getattr(p, name)
            setattr(p, name, recording_poll(inner, p.__name__) if name == "poll" else
                    recording_draw(getattr(p, name), p.__name__))
        properties.tag_redraw()
        yield 0.5
    finally:
        for p, name in methods:
            if (p, name) in own:
                setattr(p, name, own[p, name])
            else:
                delattr(p, name)
    # The first redraw: its polls, then its draws, up to the first poll of the next one.
    first_poll = [k for k, (kind, _, _) in enumerate(calls) if kind == "poll"]
    polls_end = next((k for k in first_poll if k and calls[k - 1][0] == "draw"), len(calls))
    first = calls[:polls_end]
    polls = [(name, shown) for kind, name, shown in first if kind == "poll"][::-1]
    drawn = []
    for kind, name, _ in first:
        if kind == "draw" and name not in drawn:
            drawn.append(name)
    record("render panels as laid out", shown=[name for name, shown in polls if shown],
           hidden=[name for name, shown in polls if not shown], drawn=drawn)


def sampled(alive):
    """Notes the tile pool's threads alive now (between two of the operator's modal calls); True."""
    import threading

    alive.append(sorted(t.name for t in threading.enumerate() if t.name.startswith("ThreadPoolExecutor")))
    return True


def verify_modal(scene):
    """Verify in the window at the default 1920 x 1080, as a user starts it from the panel: every call
    of its timed (CallbackTimes, by the stage it was in). Once stopped by Esc in its first ray casts,
    after the workers' trace (nothing written); once to its end on a 40,000-ray sample (every pixel
    with RAYTRACE_WINDOW_FULL_VERIFY=1: minutes); then invoked on a scene of 500 spheres and stopped.
    The user's images stay as they were. The rendered viewport is off meanwhile (its passes at 1920 x
    1080 would compete with the calls timed)."""
    from raytrace_addon.blender.verify import IMAGE_NAME

    window, properties = window_area("PROPERTIES")
    times = callback_times()
    space = view3d()
    shading, space.shading.type = space.shading.type, "SOLID"
    scene.raytrace.view_mode = "SHADED"
    size = scene.render.resolution_x, scene.render.resolution_y
    scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
    images_before = image_digests()
    mark = len(times.calls)
    with bpy.context.temp_override(window=window, area=properties):
        started = bpy.ops.raytrace.verify("INVOKE_DEFAULT")
    casting = yield from wait_until(lambda: getattr(times.operator, "stage", None) == "primary rays", 300.0)
    yield 0.5
    status_check = verify_status_bar(window, times.operator)
    times.press_esc(window)
    yield 0.5
    stopped = dict(reached_casts=casting, **times.esc(), **times.since(mark))
    stopped_image = bpy.data.images.get(IMAGE_NAME) is not None
    mark = len(times.calls)
    sample = {} if os.environ.get("RAYTRACE_WINDOW_FULL_VERIFY") else {"max_rays": 40_000}
    with bpy.context.temp_override(window=window, area=properties):
        bpy.ops.raytrace.verify("INVOKE_DEFAULT", **sample)
    alive = []
    took = yield from wait_until(lambda: sampled(alive) and bpy.data.images.get(IMAGE_NAME) is not None, 1800.0)
    yield 0.5
    to_its_end = dict(rays=sample.get("max_rays", 1920 * 1080), seconds=took, **times.since(mark))
    images_after = image_digests()
    shown = [(w, a) for w in bpy.context.window_manager.windows for a in w.screen.areas
             if a.type == "IMAGE_EDITOR" and a.spaces.active.image is not None
             and a.spaces.active.image.name == IMAGE_NAME]
    if shown:
        screenshot_window(shown[0][0], "12_verify_image.png")
    many = yield from verify_invoked_on_many_spheres(window, properties, times)
    record("verify callback times", stopped_by_esc=stopped, to_its_end=to_its_end, spheres_500=many)
    record("verify modal", started=sorted(started), image_after_esc=stopped_image, seconds=took, tile_threads=alive,
           shown=bool(shown), status_bar=status_check,
           images_changed=sorted(name for name in images_before if images_after.get(name) != images_before[name]))
    scene.render.resolution_x, scene.render.resolution_y = size
    space.shading.type = shading
    yield from f12_error_paths(scene)


def image_digests():
    """Every image's size and a digest of its pixels (the user's images must stay as they are)."""
    import hashlib

    digests = {}
    for image in bpy.data.images:
        if image.type in ("RENDER_RESULT", "COMPOSITING") or not image.has_data:
            continue
        pixels = np.empty(len(image.pixels), dtype=np.float32)
        image.pixels.foreach_get(pixels)
        digests[image.name] = (tuple(image.size), hashlib.sha1(pixels.tobytes()).hexdigest())
    return digests


def verify_status_bar(window, operator):
    """Verify's progress in the main window's status bar (10a's check: its pixels against the same
    text set there by the test), kept as 11_verify_running.png."""
    shown = status_bar_strip(window, "11_verify_running.png")
    text = operator.progress_text
    with bpy.context.temp_override(window=window):
        bpy.context.workspace.status_text_set(text)
    expected = status_bar_strip(window, "status_bar_reference.png", keep=False)
    return {"text": text, "pixels_differing": int((shown != expected).any(axis=-1).sum())}


def verify_invoked_on_many_spheres(window, properties, times, count=500):
    """Verify invoked on a scene of `count` spheres (one UV sphere mesh, linked: 25 x 20 in the view)
    at 1920 x 1080, stopped by Esc in its trace; its calls. The scene is removed after."""
    before = window.scene
    many = bpy.data.scenes.new(f"{count} spheres")
    many.render.engine = "RAYTRACE_EUVW"
    many.render.resolution_x, many.render.resolution_y = 1920, 1080
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    camera.location, camera.rotation_euler = (0.0, -14.0, 0.0), (math.radians(90.0), 0.0, 0.0)
    many.collection.objects.link(camera)
    many.camera = camera
    light = bpy.data.objects.new("Light", bpy.data.lights.new("Light", "POINT"))
    light.location = (4.0, -8.0, 6.0)
    many.collection.objects.link(light)
    mesh = bpy.data.meshes.new("Sphere")
    import bmesh

    shape = bmesh.new()
    bmesh.ops.create_uvsphere(shape, u_segments=32, v_segments=16, radius=0.2)
    shape.to_mesh(mesh)
    shape.free()
    made = [camera, light]
    for k in range(count):
        obj = bpy.data.objects.new(f"Sphere {k}", mesh)
        obj.location = (-6.0 + 0.5 * (k % 25), 0.0, -4.75 + 0.5 * (k // 25))
        many.collection.objects.link(obj)
        made.append(obj)
    window.scene = many
    yield 0.5
    mark = len(times.calls)
    with bpy.context.temp_override(window=window, area=properties):
        bpy.ops.raytrace.verify("INVOKE_DEFAULT")
    traced = yield from wait_until(lambda: sum(c[5] == "our trace" for c in times.calls[mark:]) >= 3, 120.0)
    times.press_esc(window)
    yield 0.5
    measured = dict(spheres=count, reached_trace=traced, **times.esc(), **times.since(mark))
    window.scene = before
    yield 0.3
    bpy.data.scenes.remove(many)
    camera_data, light_data = camera.data, light.data
    for obj in made:
        bpy.data.objects.remove(obj)
    bpy.data.meshes.remove(mesh)
    bpy.data.cameras.remove(camera_data)
    bpy.data.lights.remove(light_data)
    return measured


def write_allowed():
    """Whether Python may still change blend data and call operators (False once Blender's
    'disallow writes' flag is stuck: "can't modify blend data in this state (drawing/rendering)")."""
    try:
        bpy.context.scene.frame_current = bpy.context.scene.frame_current
        bpy.ops.object.select_all(action="DESELECT")
        return True
    except (RuntimeError, AttributeError) as error:
        return str(error)


def f12_error_paths(scene):
    """F12 whose render fails in the engine (a panoramic camera), and F12 with no spheres at all,
    with the rendered viewport and our panels drawing meanwhile: afterwards Python can still
    write (issue 15 saw every later operator fail)."""
    window, _ = window_area("VIEW_3D")
    scene.render.resolution_percentage = 25
    outcomes = []
    for attempt, case in enumerate(("panoramic camera", "panoramic camera", "no spheres", "no spheres")):
        if case == "panoramic camera":
            scene.camera.data.type = "PANO"
        else:
            scene.camera.data.type = "PERSP"
            for obj in [o for o in scene.objects if o.type == "MESH"]:
                obj.hide_render = True
        try:
            with bpy.context.temp_override(window=window):
                bpy.ops.render.render("INVOKE_DEFAULT")
        except RuntimeError as error:  # the engine's error reached the call's reports before it returned
            if "panoramic" not in str(error):
                raise
        yield from wait_until(lambda: not bpy.app.is_job_running("RENDER"), 30.0)
        yield 0.3
        outcomes.append([case, write_allowed()])
    # Close the render windows F12 opened (an X server without compositing leaves what they
    # covered of the main window undrawn in its screenshot), then look at the main window.
    main = bpy.context.window_manager.windows[0]
    for other in [w for w in bpy.context.window_manager.windows if w != main]:
        with bpy.context.temp_override(window=other):
            bpy.ops.wm.window_close()
    redraw()
    yield 1.0
    screenshot("13_after_f12_errors.png")
    record("F12 error paths", outcomes=outcomes)
    yield from f12_beside_a_sleeping_draw(scene)


class SleepingDraw:
    """A test-only panel (Properties > Render, any engine) whose draw() sleeps SLEEP seconds while
    armed, letting the GIL go as any long Python draw does, and a render_pre handler, run before the
    add-on's, that keeps F12's render thread until that draw has begun: the moment the render thread
    goes on to the engine's Python, the main thread is inside a Python draw()."""

    SLEEP = 0.1

    def __init__(self):
        import threading

        self.armed = False
        self.pre_reached, self.drawing = threading.Event(), threading.Event()
        self.render_began_during_draw = None
        owner = self

        class WINDOWTEST_PT_sleeping_draw(bpy.types.Panel):
            bl_space_type, bl_region_type, bl_context = "PROPERTIES", "WINDOW", "render"
            bl_label = "Sleeping draw (window test)"

            def draw(self, context):
                self.layout.label(text="draw() sleeps while F12 starts")
                if owner.armed and owner.pre_reached.is_set() and not owner.drawing.is_set():
                    owner.drawing.set()
                    time.sleep(owner.SLEEP)
                    # Our render() counts itself running from its first line.
                    owner.render_began_during_draw = bool(engine_module()._renders["running"])

        def pre(scene, *_):
            if owner.armed:
                owner.pre_reached.set()
                owner.drawing.wait(5.0)

        self.panel, self.pre = WINDOWTEST_PT_sleeping_draw, pre
        bpy.utils.register_class(self.panel)
        bpy.app.handlers.render_pre.insert(0, pre)

    def f12(self, window):
        """F12 with the draw armed; yields until the render has ended; returns what was measured."""
        from raytrace_addon.blender.render_gate import gate

        holds, misses = gate.holds, gate.misses
        self.pre_reached.clear()
        self.drawing.clear()
        self.render_began_during_draw = None
        self.armed = True
        start = time.perf_counter()
        with bpy.context.temp_override(window=window):
            bpy.ops.render.render("INVOKE_DEFAULT")
        _, properties = window_area("PROPERTIES")
        while time.perf_counter() - start < 30.0 and (bpy.app.is_job_running("RENDER") or not self.drawing.is_set()):
            if not self.drawing.is_set():
                properties.tag_redraw()
            yield 0.02
        self.armed = False
        yield 0.3
        return {"draw_overlapped": self.drawing.is_set(), "render_began_during_draw": self.render_began_during_draw,
                "seconds": time.perf_counter() - start, "holds": gate.holds - holds, "misses": gate.misses - misses, "waited": gate.last_wait,
                "write_allowed": write_allowed()}


def engine_module():
    from raytrace_addon.blender import engine

    return engine


def f12_beside_a_sleeping_draw(scene):
    """F12 whose render thread arrives while the main thread sleeps inside a Python draw():
    guarded (render_gate), Python can still write after it, every time; then, as the very last
    step, once with the guard's render_pre handler removed, to show the hazard is real here
    (it leaves the session unable to write: nothing may follow)."""
    from raytrace_addon.blender import render_gate

    window, _ = window_area("VIEW_3D")
    scene.camera.data.type = "PERSP"
    for obj in scene.objects:
        obj.hide_render = False
    # 2 x 2 samples at 100 %: a render of about a second, ten times the draw's sleep.
    scene.render.resolution_percentage, scene.raytrace.samples = 100, 2
    sleeping = SleepingDraw()
    guarded = []
    for _ in range(3):
        guarded.append((yield from sleeping.f12(window)))
    record("F12 beside a sleeping draw, guarded", runs=guarded)
    # The timer stopped while a scene of ours renders (a case no trigger covers): F12 does not
    # wait HOLD_WAIT for it, it goes unguarded at once. The draw is not armed: nothing to guard.
    bpy.app.timers.unregister(render_gate._tick)
    render_gate.gate.timer_running = False
    unguarded, misses = render_gate.gate.unguarded, render_gate.gate.misses
    start = time.perf_counter()
    with bpy.context.temp_override(window=window):
        bpy.ops.render.render("INVOKE_DEFAULT")
    while time.perf_counter() - start < 30.0 and (bpy.app.is_job_running("RENDER") or
                                                  render_gate.gate.unguarded == unguarded):
        yield 0.02
    record("F12 with the gate's timer stopped", seconds=time.perf_counter() - start,
           unguarded=render_gate.gate.unguarded - unguarded, misses=render_gate.gate.misses - misses,
           waited=render_gate.gate.last_wait, write_allowed=write_allowed())
    render_gate._start_timer()
    bpy.app.handlers.render_pre.remove(render_gate._render_pre)
    unguarded = yield from sleeping.f12(window)
    record("F12 beside a sleeping draw, unguarded", **unguarded)


def screenshot_window(window, name):
    path = os.path.join(OUT, name)
    area = max(window.screen.areas, key=lambda a: a.width * a.height)
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.screen.screenshot(filepath=path)
    results["screenshots"].append(path)


def check_free_view(scene):
    """Our view camera against Blender's own projection of every sphere's centre."""
    from bpy_extras.view3d_utils import location_3d_to_region_2d

    _, area = window_area("VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    view = area.spaces.active.region_3d
    camera = session().trace.camera
    worst = 0.0
    for name in ("Sphere", "Sphere.001", "Sphere.002"):
        centre = bpy.data.objects[name].matrix_world.translation
        blender = location_3d_to_region_2d(region, view, centre)
        q = [centre[k] - camera.e[k] for k in range(3)]
        qu, qv, qw = (sum(q[k] * axis[k] for k in range(3)) for axis in (camera.u, camera.v, camera.w))
        if camera.is_perspective:
            u, v = -camera.d * qu / qw, -camera.d * qv / qw
        else:
            u, v = qu, qv
        i, j = camera.raster_of_uv(u, v)
        worst = max(worst, abs(i - blender.x), abs(j - blender.y))
    record("view camera vs Blender's projection", projection=camera.projection, worst_pixels=float(worst),
           raster=[camera.nx, camera.ny], region=[region.width, region.height])


def viewport_colour(scene):
    """What the screen shows of a traced pixel: the view transform of its linear value. With
    the Standard view transform that is sRGB's encoding; a background pixel near the camera
    frame's corner (flat world colour) is read back from a screenshot."""
    view = scene.view_settings
    before = view.view_transform, view.look
    view.view_transform, view.look = "Standard", "None"
    redraw()
    yield 0.1
    yield from wait_until(trace_finished, 60.0)
    yield 0.5
    trace, rectangle = session().trace, session().rectangle
    i, j = 5, 5  # raster pixel, from the bottom left
    linear = [float(v) for v in trace.image[j, i, :3]]
    _, area = window_area("VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    scale = rectangle[2] / trace.camera.nx, rectangle[3] / trace.camera.ny
    x = int(region.x + rectangle[0] + (i + 0.5) * scale[0])
    y = int(region.y + rectangle[1] + (j + 0.5) * scale[1])
    path = os.path.join(OUT, "colour_check.png")
    window, _ = window_area("VIEW_3D")
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.screen.screenshot(filepath=path)
    shot = bpy.data.images.load(path)
    width = shot.size[0]
    pixels = np.empty(shot.size[0] * shot.size[1] * 4, dtype=np.float32)
    shot.pixels.foreach_get(pixels)  # a byte image: its display values / 255, bottom row first
    bpy.data.images.remove(shot)
    os.remove(path)
    view.view_transform, view.look = before
    record("viewport colour", linear=linear, shown=[float(v) for v in pixels[(y * width + x) * 4:][:3]])


def check_camera_view(scene):
    """The camera view traces the active camera's own frame and window (as F12), at the frame's size."""
    from raytrace_addon.blender.scene import read_camera

    traced = session().trace.camera
    own = read_camera(scene, bpy.context.evaluated_depsgraph_get())
    frame = max(float(abs(getattr(traced, k) - getattr(own, k)).max()) for k in "euvw")
    window = max(abs(getattr(traced, k) - getattr(own, k)) for k in "lrbt")
    record("camera view frame", frame_difference=frame, window_difference=window,
           raster=[traced.nx, traced.ny], aspect=traced.nx / traced.ny, render_aspect=own.nx / own.ny)


def run():
    plan = steps()

    def tick():
        try:
            delay = next(plan)
        except StopIteration:
            finish()
            return None
        except Exception:
            results["error"] = traceback.format_exc()
            finish()
            return None
        return delay

    bpy.app.timers.register(tick, first_interval=1.0)


def finish():
    with open(os.path.join(OUT, "results.json"), "w") as out:
        json.dump(results, out, indent=1)
    try:
        bpy.ops.wm.quit_blender()
    except RuntimeError:  # the last step left Python unable to call operators (on purpose)
        sys.stdout.flush()
        os._exit(0)


run()
