"""The public Python API: raytrace_addon.trace_scene(scene=None, depsgraph=None, outputs=..., **settings).

Reads the scene (scene.read_scene), traces it with the core and hands back
plain numpy arrays; it never writes to bpy.data.
"""

from dataclasses import dataclass

import bpy
import numpy as np

from ..core import AUX_OUTPUTS, LINEAR, Camera, render
from ..core.errors import SettingTypeError
from .convert import SETTING_NAMES, check_setting_names, resolve_settings, scene_setting_keys  # noqa: F401  (API)
from .scene import SceneError, SceneReading, read_scene


@dataclass
class TraceResult:
    """Arrays over the ny x nx raster, row 0 = the bottom row (Blender's pixel order).

    rgba (ny, nx, 4) float32 linear; distance (ny, nx) float64, inf on a miss;
    position, normal, origin, direction (ny, nx, 3) float64 world space (unit
    directions; position and normal nan on a miss); object_index (ny, nx) int32,
    -1 on a miss, indexing objects (names). skipped: [(name, reason)].
    Passes not asked for (outputs) are None; with encoding="srgb8", rgba is
    None and rgba8 (ny, nx, 4) uint8 sRGB (core.film).
    """

    rgba: np.ndarray
    distance: np.ndarray
    position: np.ndarray
    normal: np.ndarray
    object_index: np.ndarray
    origin: np.ndarray
    direction: np.ndarray
    objects: tuple
    skipped: list
    camera: Camera
    reading: SceneReading
    rgba8: np.ndarray = None


def settings_from_scene(scene):
    """core.Settings keys from scene.raytrace, or {} where the add-on's properties are not registered."""
    return scene_setting_keys(getattr(scene, "raytrace", None))


def scene_settings(scene, overrides=None, film_transparent=None):
    """convert.resolve_settings for `scene`: its scene.raytrace, then `overrides` (TypeError for unknown names)."""
    return resolve_settings(getattr(scene, "raytrace", None), overrides, film_transparent)


def skipped_message(skipped, limit=5):
    """'Skipped 7 objects: Cube (not a sphere), ... and 2 more'."""
    shown = ", ".join(f"{name} ({reason})" for name, reason in skipped[:limit])
    more = f" and {len(skipped) - limit} more" if len(skipped) > limit else ""
    return f"Skipped {len(skipped)} object{'s' if len(skipped) != 1 else ''}: {shown}{more}"


def require_spheres(reading):
    """Refuse a scene with no sphere to trace, naming what was skipped (Render to Image and the command line)."""
    if len(reading.data.shapes) == 0:
        found = f" ({skipped_message(reading.skipped)})" if reading.skipped else ""
        raise SceneError(f"no spheres to trace{found}")


def resolve_scene(scene, depsgraph=None):
    """`scene`, or the context's when None; a TypeError naming the argument for anything but a Scene."""
    if scene is None:
        scene = bpy.context.scene
    if not isinstance(scene, bpy.types.Scene):
        raise SettingTypeError(f"scene must be a bpy.types.Scene such as bpy.data.scenes['Scene'], "
                               f"not {type(scene).__name__} {scene!r}")
    if depsgraph is not None and not isinstance(depsgraph, bpy.types.Depsgraph):
        raise SettingTypeError(f"depsgraph must be a bpy.types.Depsgraph or None, not {type(depsgraph).__name__}")
    return scene


def trace_scene(scene=None, depsgraph=None, outputs=AUX_OUTPUTS, encoding=LINEAR, **settings):
    """Trace `scene` (default: the context's) through `depsgraph` (default: its evaluated one).

    outputs: the passes to compute (core.AUX_OUTPUTS, all by default; each costs
    memory per pixel, core.film says how much); encoding: core.LINEAR (float32
    rgba) or core.SRGB8 (8-bit rgba8). settings: core.Settings fields; they
    override the scene's own scene.raytrace.
    """
    scene = resolve_scene(scene, depsgraph)
    chosen = scene_settings(scene, settings)
    reading = read_scene(scene, depsgraph)
    result = render(reading.camera, reading.data, chosen, outputs=tuple(outputs), encoding=encoding)
    return TraceResult(
        rgba=result.rgba, distance=result.distance, position=result.position, normal=result.normal,
        object_index=result.object_index, origin=result.origin, direction=result.direction,
        objects=reading.data.names, skipped=list(reading.skipped), camera=reading.camera, reading=reading,
        rgba8=result.rgba8,
    )
