"""Blender's real window, as a user sees it: Debian's Blender 3.4 under Xvfb.

window_session.py drives the window from bpy.app.timers and saves screenshots
(bpy.ops.screen.screenshot) into out/screenshots/ (RAYTRACE_SCREENSHOTS
overrides it) for a reviewer to open; this test checks what it measured and
that the console shows no error. It runs once per suite run, from the
blender -b run (which has the blender binary), never under the bpy module.
"""

import json
import os
import shutil
import subprocess

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SCREENSHOTS = os.environ.get("RAYTRACE_SCREENSHOTS", os.path.join(ROOT, "out", "screenshots"))
# Lines Blender or Mesa print in any healthy windowed session under Xvfb.
HARMLESS = ("ALSA", "AL lib", "Color management", "Saved session recovery", "Blender quit", "libdecor",
            "Read blend", "Warning: Could not find a matching GPU")
# The reports the session provokes on purpose (F12 with a panoramic camera).
EXPECTED = ("Error: camera 'Camera' is panoramic",)


def console_errors(text):
    lines = text.splitlines()
    bad = [line for line in lines if any(word in line for word in ("Traceback", "Error", "ERROR", "error:"))]
    return [line for line in bad if not any(ok in line for ok in HARMLESS + EXPECTED)]


@pytest.fixture(scope="module")
def window_run(tmp_path_factory):
    if not os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("the window test runs once, from the blender -b run (tests/blender_runner.py)")
    blender, xvfb = shutil.which("blender"), shutil.which("xvfb-run")
    if blender is None or xvfb is None:
        pytest.skip("needs Debian's blender and xvfb-run (./dev installs both)")
    tmp = tmp_path_factory.mktemp("window")
    # A file on the command line keeps the splash screen away; the factory scene: cube, camera, light.
    start = tmp / "start.blend"
    subprocess.run([blender, "-b", "--factory-startup", "--python-expr",
                    f"import bpy; bpy.ops.wm.save_as_mainfile(filepath={str(start)!r})"],
                   check=True, capture_output=True, timeout=120)
    shutil.rmtree(SCREENSHOTS, ignore_errors=True)
    os.makedirs(SCREENSHOTS)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp / "user"))
    env.pop("RAYTRACE_INSIDE_BLENDER", None)
    run = subprocess.run(
        # --enable-event-simulate: the session presses Esc with Window.event_simulate.
        [xvfb, "-a", "-s", "-screen 0 1600x1000x24", blender, "--factory-startup", "--enable-event-simulate",
         str(start),
         "--python", os.path.join(HERE, "window_session.py"), "--", SCREENSHOTS],
        capture_output=True, text=True, timeout=1800, env=env, cwd=str(tmp),
    )
    console = run.stdout + run.stderr
    results_path = os.path.join(SCREENSHOTS, "results.json")
    assert os.path.exists(results_path), f"exit status {run.returncode}: {console[-4000:]}"
    with open(results_path) as results:
        return json.load(results), console


def step(results, name):
    (found,) = [s for s in results["steps"] if s["name"] == name]
    return found


def test_the_session_ran_without_errors_in_the_console(window_run):
    results, console = window_run
    assert "error" not in results, results.get("error")
    assert console_errors(console) == [], console[-4000:]
    for path in results["screenshots"]:
        assert os.path.getsize(path) > 10_000, path


def test_the_viewport_starts_coarse_and_refines(window_run):
    results, _ = window_run
    first = step(results, "first pass")
    assert first["pass_count"] >= 3
    refined = step(results, "free view refined")
    # Drawn in order, ending with the full raster (a fast coarse pass may finish between two redraws).
    drawn = refined["passes_drawn"]
    assert refined["seconds"] is not None and drawn == sorted(drawn) and drawn[-1] == first["pass_count"], drawn


def test_a_change_cancels_the_running_pass(window_run):
    results, _ = window_run
    change = step(results, "cancelled on change")
    assert change["restarted"] and change["old_cancelled"] and change["old_stopped"] and not change["old_done"]
    # Within one tile: a 64 x 64 tile of three spheres takes milliseconds; a second is generous
    # for a shared 2-core machine drawing a software-GL window at the same time.
    assert change["seconds_to_stop"] < 1.0
    for name in ("rotated refined", "orthographic refined", "camera view refined", "scene change refined"):
        assert step(results, name)["seconds"] is not None, name


def srgb_encoded(c):
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055


def test_the_viewport_shows_the_view_transform_of_the_traced_values(window_run):
    results, _ = window_run
    colour = step(results, "viewport colour")
    # The screenshot is 8-bit: half a step of rounding, and up to a step of Blender's dither.
    for linear, shown in zip(colour["linear"], colour["shown"]):
        assert 0.0 < linear < 1.0 and abs(shown - srgb_encoded(linear)) <= 1.5 / 255, colour


def test_the_free_view_traces_the_views_own_matrices(window_run):
    results, _ = window_run
    perspective, orthographic = [s for s in results["steps"] if s["name"] == "view camera vs Blender's projection"]
    assert perspective["projection"] == "PERSPECTIVE" and orthographic["projection"] == "ORTHOGRAPHIC"
    for check in (perspective, orthographic):
        assert check["raster"] == check["region"]
        # Blender projects in float32 (location_3d_to_region_2d); a hundredth of a pixel is far above that.
        assert check["worst_pixels"] < 0.01, check


def test_the_camera_view_traces_the_cameras_frame(window_run):
    results, _ = window_run
    check = step(results, "camera view frame")
    assert check["frame_difference"] == 0.0 and check["window_difference"] == 0.0
    # The raster is the camera frame's rectangle on screen, so its aspect is the render's.
    assert abs(check["aspect"] - check["render_aspect"]) < 0.01


def test_our_panels_come_first_in_properties_render(window_run):
    """As Cycles': the engine's own panels (with its own Simplify), then Blender's that serve every engine."""
    from raytrace_addon.blender.panels import RENDER_PANELS

    results, _ = window_run
    laid_out = step(results, "render panels as laid out")
    ours = [panel.__name__ for panel in RENDER_PANELS if not hasattr(panel, "bl_parent_id")]
    shown, drawn = laid_out["shown"], laid_out["drawn"]
    # What Blender drew with Python (open panels' draw, and draw_header) came in the laid-out order.
    assert drawn == [name for name in shown if name in drawn] and "RENDER_PT_raytrace_simplify" in drawn, laid_out
    assert shown[0] == "RENDER_PT_context"  # the Render Engine chooser
    assert shown[1:1 + len(ours)] == ours, shown
    assert set(shown[1 + len(ours):]) == {"RENDER_PT_gpencil", "RENDER_PT_freestyle", "RENDER_PT_color_management"}
    assert "RENDER_PT_simplify" in laid_out["hidden"]  # Blender's: ours draws Simplify


def test_panels_pick_explain_and_render_to_image_as_a_user_sees_them(window_run):
    results, _ = window_run
    picked = step(results, "pick in the camera view")
    # A click on a sphere's centre in the camera view picks a pixel whose ray hits that sphere.
    assert picked["hits"] == "Sphere.002" and picked["outside"] is None
    explain = step(results, "explain")
    assert explain["result"] == ["FINISHED"] and explain["text_editor_shows"] == "Raytrace Explain"
    assert explain["new_windows"] == 1 and explain["lines"] > 20
    render = step(results, "render to image")
    assert render["seconds"] is not None and render["new_windows"] == 1
    assert render["colorspace"] == "Non-Color"  # the Normals view is data
    # Fitted, as F12's result: inside the editor and filling its width or its height.
    x0, y0, x1, y1 = render["corners"]
    width, height = render["region"]
    assert 0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height
    assert max((x1 - x0) / width, (y1 - y0) / height) > 0.95
    # Picking on the image: its middle is the raster's middle pixel (960 x 540 at 100 %).
    assert render["pick_middle"] == [480, 270]
    # Traced on the main thread: no tile thread of ours runs while the window runs its own code
    # (a Python thread beside it crashed Debian's Blender 3.4: viewport_trace.py).
    assert len(render["tile_threads"]) >= 3 and not any(render["tile_threads"]), render["tile_threads"]


def test_verify_is_modal_and_esc_stops_it(window_run):
    """At 1920 x 1080: stopped by Esc in its ray casts it writes nothing; run to its end it writes its
    own image only (every other image's pixels as they were) and shows it; its progress was in the
    main window's status bar (11_verify_running.png: the status bar's pixels equal those of the
    operator's latest text set there)."""
    results, _ = window_run
    verify = step(results, "verify modal")
    assert verify["started"] == ["RUNNING_MODAL"]
    assert verify["image_after_esc"] is False  # stopped: nothing written
    assert verify["seconds"] is not None and verify["shown"]
    assert verify["images_changed"] == [], verify
    shown = verify["status_bar"]
    assert shown["text"].startswith("Verify: primary rays ") and shown["pixels_differing"] == 0, shown
    # Its trace's tile pool lives inside one modal call: none of its threads between two calls.
    assert len(verify["tile_threads"]) >= 3 and not any(verify["tile_threads"]), verify["tile_threads"]


def test_f12_error_paths_leave_python_free_to_write(window_run):
    results, _ = window_run
    outcomes = step(results, "F12 error paths")["outcomes"]
    assert [allowed for _, allowed in outcomes] == [True] * 4, outcomes


def test_f12_beside_a_sleeping_draw_leaves_python_free_to_write(window_run):
    """The render thread reaches the engine's Python while the main thread sleeps inside a Python
    draw(): guarded, the render begins only after that draw (the main thread held in render_gate's
    timer), and Python can still write afterwards."""
    results, _ = window_run
    for run in step(results, "F12 beside a sleeping draw, guarded")["runs"]:
        assert run["draw_overlapped"] and run["holds"] >= 1 and run["misses"] == 0, run
        assert run["render_began_during_draw"] is False, run
        assert run["write_allowed"] is True, run


def test_f12_does_not_wait_for_a_stopped_gate_timer(window_run):
    """F12 of a scene of ours with render_gate's timer stopped (unregistered by the test): the
    render thread does not wait HOLD_WAIT (10 s) for a timer that will not come; it goes unguarded
    at once, and the render (about a second) ends well within that."""
    from raytrace_addon.blender.render_gate import HOLD_WAIT

    results, _ = window_run
    run = step(results, "F12 with the gate's timer stopped")
    assert run["unguarded"] == 1 and run["misses"] == 0 and run["waited"] == 0.0, run
    assert run["seconds"] < HOLD_WAIT and run["write_allowed"] is True, run


def test_the_gate_timer_runs_only_while_a_scene_renders_with_our_engine(window_run):
    """A window session that never renders with our engine runs no timer of ours (the F12 tests
    above show the timer holding the main thread when it does); it starts when our engine is set,
    comes back by an undo, and by a scene of ours appended from another file."""
    results, _ = window_run
    timer = step(results, "gate timer follows the engine")
    assert timer["engine_after_undo"] == "RAYTRACE_EUVW" and timer["still_running"], timer
    assert timer["appended_engine"] == "RAYTRACE_EUVW", timer
    assert None not in timer["seconds"].values(), timer


def test_unguarded_the_same_f12_leaves_writes_forbidden(window_run):
    """The same F12 with the guard's render_pre handler removed: the render's Python was entered
    during the draw, and Blender's write flag stays "forbidden" after it (the cause, reproduced)."""
    results, _ = window_run
    run = step(results, "F12 beside a sleeping draw, unguarded")
    assert run["draw_overlapped"] and run["render_began_during_draw"] is True, run
    assert "not allowed" in str(run["write_allowed"]) or "can't modify" in str(run["write_allowed"]), run


def test_render_notes_name_the_skipped_object_first(window_run):
    """Suzanne beside the spheres (no reader of ours models it): the first line of Render Notes
    (10b_render_notes.png shows the panel), and Render to Image's progress was in the main
    window's status bar while it ran, as it was then (10a_render_to_image_progress_1.png and _2.png,
    3 and 6 tiles in: the status bar's pixels equal those of the operator's latest text set there)."""
    results, _ = window_run
    shown = step(results, "render notes")
    assert shown["lines"][0].startswith("'Suzanne' not rendered: "), shown
    assert shown["progress_shot_while_running"], shown
    for check in shown["status_bar"]:
        assert check["text"].startswith("Render to Image: ") and check["pixels_differing"] == 0, shown


def test_the_teaching_summary_fits_the_sidebar(window_run):
    """Every summary line (wrapped to the sidebar's width, 09b_teaching_summary.png) is at most the
    characters a label shows there."""
    from raytrace_addon.blender.notes import wrapped

    summary = step(results_of(window_run), "teaching summary")
    assert summary["lines"], summary
    assert all(len(part) <= max(16, summary["characters"]) for line in summary["lines"]
               for part in wrapped(line, summary["characters"])), summary


def results_of(window_run):
    return window_run[0]


def test_callback_times_are_measured_and_esc_stops_the_modal_runs(window_run):
    """The window is ours only inside our callbacks: each invoke() and modal() call is timed from
    inside it and reported (a measurement; the numbers go to docs/blender.md, not into an assertion).
    Esc reaches the running operator, which stops."""
    results = results_of(window_run)
    full = step(results, "render to image 1920 x 1080")["runs"]
    for label in [label for label in ("copy every tick", "copy every PUBLISH_EVERY") if label in full]:
        assert full[label]["seconds"] is not None and full[label]["calls"] > 3, full
    assert "copy every PUBLISH_EVERY" in full
    assert len(full["stopped by Esc"]["esc_seconds"]) == 1, full
    verify = step(results, "verify callback times")
    for run in (verify["stopped_by_esc"], verify["spheres_500"]):
        assert len(run["esc_seconds"]) == 1 and len(run["esc_to_stopped"]) == 1, verify
    assert verify["stopped_by_esc"]["reached_casts"] is not None and verify["spheres_500"]["reached_trace"] is not None
    assert verify["to_its_end"]["calls"] > 3, verify
    write_callback_log(full, verify)


def write_callback_log(render, verify):
    """The measured times, printed (pytest -s shows them) and kept in callback_times.log beside the
    screenshots: per run the longest call and the calls over 0.1 s (wall; CPU beside), per Verify
    stage, and the seconds from Esc to the operator's stop."""
    import subprocess as sp

    lines = [f"load average: {os.getloadavg()[0]:.1f} {os.getloadavg()[1]:.1f} {os.getloadavg()[2]:.1f}",
             sp.run(["nproc"], capture_output=True, text=True).stdout.strip() + " cores"]
    runs = {f"Render to Image 1920 x 1080, {label}": run for label, run in render.items()}
    runs.update({"Verify 1920 x 1080, stopped by Esc in its casts": verify["stopped_by_esc"],
                 f"Verify 1920 x 1080 to its end, {verify['to_its_end']['rays']:,} rays": verify["to_its_end"],
                 "Verify invoked on 500 spheres, stopped by Esc": verify["spheres_500"]})
    for label, run in runs.items():
        longest = run["longest"]
        lines.append(f"{label}: {run['calls']} calls, longest {longest[2]:.3f} s wall ({longest[1]}, "
                     f"{longest[3]}), {run['over_0.1_s']} over 0.1 s; longest CPU {run['longest_cpu']:.3f} s; "
                     f"invoke {run['invoke'] or 0:.3f} s")
        if run.get("esc_to_stopped"):
            ours = run.get("ours_before_esc", {"calls": 0, "seconds": 0.0})
            lines.append(f"  Esc to stopped: {run['esc_to_stopped'][0]:.3f} s "
                         f"(to the call that saw it {run['esc_seconds'][0]:.3f} s, of which {ours['calls']} "
                         f"calls of ours before it: {ours['seconds']:.3f} s)")
        for stage, seen in run.get("stages", {}).items():
            if stage != "None":
                lines.append(f"  {stage}: {seen['calls']} calls, longest {seen['longest']:.3f} s wall, "
                             f"{seen['longest_cpu']:.3f} s CPU, {seen['over_0.1_s']} over 0.1 s")
    text = "\n".join(lines) + "\n"
    with open(os.path.join(SCREENSHOTS, "callback_times.log"), "w") as log:
        log.write(text)
    print(text)


def test_the_construction_reads_at_the_default_view_and_leaves_the_camera_view_clear(window_run):
    """Draw Construction on the factory scene from the default view (00a_construction_default_view.png):
    the labels of the frame and of the hit have an em of LABEL_PX (32) pixels on the screen there, and
    the axes, n and l are 2 LINE_PX (3) wide; before they were sized to the image plane (5.5 and 0.7
    pixels at the hit). The plane's own labels stay at its scale. In camera view
    (00b_construction_camera_view.png) the drawing changes at most a fifth of the camera frame's pixels
    (0.12 measured: grid lines 4 % of their spacing, the ray's dot, n, l and their labels; 0.41 before)."""
    results = results_of(window_run)
    drawn = step(results, "construction")
    assert drawn["drawn"] == ["FINISHED"], drawn
    # 24 px: a quarter below the size asked for, for a label whose em is not square to the view.
    for key in ("e_label", "u_label", "v_label", "w_label", "first_hit_label", "n_label", "l0_label"):
        assert drawn["labels_px"][key] >= 24.0, (key, drawn)
    for key in ("u_axis", "v_axis", "n", "l0"):
        assert drawn["lines_px"][key] >= 2.0, (key, drawn)
    assert drawn["covered"] <= 0.2, drawn
