"""raytrace_addon.explain_pixel(scene, i, j, **settings): the lecture's steps for a Blender scene.

The scene is read exactly as trace_scene reads it (scene.read_scene, the same
settings rules), and explained by core.explain, which uses the renderer's own
functions: the explained colour is the pixel trace_scene renders.
"""

from ..core.errors import UserError, check_count
from ..core.explain import explain_pixel as core_explain_pixel
from ..core.explain import explain_ray as core_explain_ray


class ExplainError(UserError, ValueError):
    """A scene or pixel that cannot be explained; the message is for the user."""


def reading_and_settings(scene, depsgraph, settings):
    """read_scene's reading and the core Settings trace_scene would use."""
    from .api import resolve_scene, scene_settings
    from .scene import read_scene

    scene = resolve_scene(scene, depsgraph)
    chosen = scene_settings(scene, settings)  # unknown names and bad values: SettingTypeError, SettingError
    reading = read_scene(scene, depsgraph)
    return reading, chosen


def _with_reading(explanation, reading):
    explanation["skipped"] = [list(item) for item in reading.skipped]
    explanation["notes"] = explanation["notes"] + list(reading.notes)
    return explanation


def explain_pixel(scene=None, i=0, j=0, depsgraph=None, **settings):
    """The lecture's solution steps for pixel (i, j) (j = 0 is the bottom row), as a dict.

    settings: core.Settings fields, over the scene's own scene.raytrace (as trace_scene).
    "pixel_colour" is the pixel trace_scene gives; raytrace_addon.core.explain.format_explanation
    prints the steps.
    """
    return read_and_explain_pixel(scene, i, j, depsgraph, settings)[1]


def read_and_explain_pixel(scene, i, j, depsgraph, settings):
    """(SceneReading, explanation) of pixel (i, j): explain_pixel, with the reading it used."""
    reading, chosen = reading_and_settings(scene, depsgraph, settings)
    camera = reading.camera
    i, j = check_count("i", i), check_count("j", j)
    if not (0 <= i < camera.nx and 0 <= j < camera.ny):
        raise ExplainError(f"pixel ({i}, {j}) is outside the {camera.nx} x {camera.ny} raster")
    return reading, _with_reading(core_explain_pixel(camera, reading.data, i, j, chosen), reading)


def explain_ray(scene=None, origin=(0.0, 0.0, 0.0), end=(0.0, 0.0, -1.0), depsgraph=None, **settings):
    """The lecture's steps for the ray from origin through end point s in a Blender scene."""
    reading, chosen = reading_and_settings(scene, depsgraph, settings)
    explanation = core_explain_ray(reading.data, origin, end, chosen, camera=reading.camera)
    return _with_reading(explanation, reading)
