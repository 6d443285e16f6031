"""Unregistering the add-on during an F12 render (issue 14): no ReferenceError, no crash.

Blender crashed (rc 139) when the engine's class was unregistered under a running
render, so the scenario runs in a process of its own: the bpy module, or inside
Blender a blender -b of the same binary. A render_stats handler unregisters the
add-on after the first tile, as a user disabling it mid-render would.
"""

import os
import subprocess
import sys
import textwrap

import pytest

bpy = pytest.importorskip("bpy")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

SCRIPT = textwrap.dedent("""
    import sys
    sys.path[:0] = [{root!r}, {tests!r}]
    import bpy
    import raytrace_addon
    from integration_scenes import new_scene

    raytrace_addon.register()
    scene = new_scene(64, 48)
    scene.render.engine = "RAYTRACE_EUVW"
    calls = []

    def unregister_after_first_tile(*args):
        calls.append(args)
        if len(calls) == 1:
            raytrace_addon.unregister()

    bpy.app.handlers.render_stats.append(unregister_after_first_tile)
    scene.render.filepath = {out!r}
    bpy.ops.render.render(write_still=True)
    bpy.app.handlers.render_stats.remove(unregister_after_first_tile)
    assert not hasattr(bpy.types.Scene, "raytrace")
    # The add-on can come back, render again, and go.
    raytrace_addon.register()
    scene.render.engine = "RAYTRACE_EUVW"
    bpy.ops.render.render()
    raytrace_addon.unregister()
    assert not hasattr(bpy.types.Scene, "raytrace")
    print("RENDERS DONE", len(calls) >= 1)
""")


def test_unregister_during_a_render(tmp_path):
    script = tmp_path / "unregister_during_render.py"
    out = tmp_path / "frame.png"
    script.write_text(SCRIPT.format(root=ROOT, tests=os.path.join(ROOT, "tests", "blender"), out=str(out)))
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        command = [bpy.app.binary_path, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(script)]
    else:
        command = [sys.executable, str(script)]
    run = subprocess.run(command, capture_output=True, text=True, timeout=300)
    output = run.stdout + run.stderr
    assert run.returncode == 0, output[-3000:]
    assert "ReferenceError" not in output and "Traceback" not in output, output[-3000:]
    assert "RENDERS DONE True" in run.stdout
