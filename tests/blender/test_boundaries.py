"""Every boundary shows a UserError as its one line and anything else as a bug (issue 12 item 5)."""

import pytest

bpy = pytest.importorskip("bpy")

from integration_scenes import new_scene  # noqa: E402
from raytrace_addon.blender import engine, operators  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def broken(*args, **kwargs):
    raise ZeroDivisionError("float division by zero")


def test_the_engine_shows_a_user_error_as_its_line():
    scene = new_scene(8, 6)
    scene.render.engine = engine.ENGINE_ID
    scene.camera.data.type = "PANO"
    with pytest.raises(RuntimeError, match="camera 'Camera' is panoramic"):
        bpy.ops.render.render()


def test_the_engine_shows_a_bug_as_a_bug(monkeypatch):
    scene = new_scene(8, 6)
    scene.render.engine = engine.ENGINE_ID
    monkeypatch.setattr(engine, "read_scene", broken)
    with pytest.raises(RuntimeError, match="internal error: ZeroDivisionError: float division by zero .this is a bug"):
        bpy.ops.render.render()


def test_render_to_image_shows_a_user_error_as_its_line_and_a_bug_as_a_bug(monkeypatch):
    scene = new_scene(8, 6)
    scene.camera.data.type = "PANO"
    with pytest.raises(RuntimeError, match="camera 'Camera' is panoramic"):
        bpy.ops.raytrace.render_image()
    scene.camera.data.type = "PERSP"
    monkeypatch.setattr(operators, "read_scene", broken)
    with pytest.raises(RuntimeError, match="Ray Tracer failed: internal error: ZeroDivisionError"):
        bpy.ops.raytrace.render_image()
