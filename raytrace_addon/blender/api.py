"""The public Python API: raytrace_addon.trace_scene(scene=None, depsgraph=None, outputs=..., **settings).

Reads the scene (scene.read_scene), traces it with the core and hands back
plain numpy arrays; it never writes to bpy.data.
"""

from dataclasses import dataclass, field

import bpy
import numpy as np

from ..core import AUX_OUTPUTS, LINEAR, Camera, TileTracer, render
from ..core.errors import SettingError, SettingTypeError
from ..core.film import FramePasses, record_outputs
from ..core.workers import pool
from ..bridge.convert import SETTING_NAMES, check_setting_names, resolve_settings, scene_setting_keys  # noqa: F401  (API)
from .scene import SceneError, SceneReading, read_scene


def _frame_pass(name, meaning):
    """A TraceResult field made on first access (core.film.FramePasses)."""
    return property(lambda self: self.passes.get(name), doc=meaning)


@dataclass
class TraceResult:
    """Arrays over the ny x nx raster, row 0 = the bottom row (Blender's pixel order).

    rgba (ny, nx, 4) float32 linear; distance (ny, nx) float64, inf on a miss;
    position, normal, origin, direction (ny, nx, 3) float64 world space (unit
    directions; position and normal nan on a miss); object_index (ny, nx) int32,
    -1 on a miss, indexing objects (names). skipped: [(name, reason)].
    Passes not asked for (outputs) are None. The render keeps only its hit record
    (distance, object_index); position, normal, origin and direction are made from
    it on first access, the same values as the render's own (core.film.FramePasses).
    With encoding="srgb8", rgba is None and rgba8 (ny, nx, 4) uint8 sRGB (core.film).
    """

    rgba: np.ndarray
    objects: tuple
    skipped: list
    camera: Camera
    reading: SceneReading
    passes: FramePasses = field(repr=False)
    rgba8: np.ndarray = None

    distance = _frame_pass("distance", "(ny, nx) float64: t along the unit direction, inf on a miss")
    position = _frame_pass("position", "(ny, nx, 3) float64: the world-space hit point, nan on a miss")
    normal = _frame_pass("normal", "(ny, nx, 3) float64: the unit outward normal, nan on a miss")
    object_index = _frame_pass("object_index", "(ny, nx) int32: index into objects, -1 on a miss")
    origin = _frame_pass("origin", "(ny, nx, 3) float64: where the pixel-centre ray starts")
    direction = _frame_pass("direction", "(ny, nx, 3) float64: the pixel-centre ray's unit direction")


def settings_from_scene(scene):
    """core.Settings keys from scene.raytrace, or {} where the add-on's properties are not registered."""
    return scene_setting_keys(getattr(scene, "raytrace", None))


def scene_settings(scene, overrides=None, film=False):
    """convert.resolve_settings for `scene`: its scene.raytrace and Performance > Threads (render.threads:
    the cores with threads_mode AUTO, as Cycles counts them), then `overrides` (TypeError for unknown
    names). film: a render's (F12, the rendered viewport, Render to Image, the command line), whose
    transparency is the film's (Film > Transparent)."""
    return resolve_settings(getattr(scene, "raytrace", None), overrides,
                            scene.render.film_transparent if film else None, threads=scene.render.threads)


def skipped_message(skipped, limit=5):
    """'Skipped 7 objects: Cube (not a sphere), ... and 2 more'."""
    shown = ", ".join(f"{name} ({reason})" for name, reason in skipped[:limit])
    more = f" and {len(skipped) - limit} more" if len(skipped) > limit else ""
    return f"Skipped {len(skipped)} object{'s' if len(skipped) != 1 else ''}: {shown}{more}"


def require_spheres(reading):
    """Refuse a scene with nothing to trace (no sphere, flat shape or convex solid), naming what was
    skipped (Render to Image and the command line)."""
    if reading.data.n_objects == 0:
        found = f" ({skipped_message(reading.skipped)})" if reading.skipped else ""
        raise SceneError(f"nothing we can trace{found}")


def resolve_scene(scene, depsgraph=None):
    """`scene`, or the context's when None; a TypeError naming the argument for anything but a Scene."""
    if scene is None:
        scene = getattr(bpy.context, "scene", None)
        if scene is None:
            raise SettingTypeError("no scene given and the context has none: pass scene=bpy.data.scenes['Scene']")
    if not isinstance(scene, bpy.types.Scene):
        raise SettingTypeError(f"scene must be a bpy.types.Scene such as bpy.data.scenes['Scene'], "
                               f"not {type(scene).__name__} {scene!r}")
    try:
        scene.name
    except ReferenceError:  # bpy.data.scenes.remove(scene) leaves the Python object behind
        raise SettingError("scene was removed from bpy.data: pass a scene that exists") from None
    if depsgraph is not None and not isinstance(depsgraph, bpy.types.Depsgraph):
        raise SettingTypeError(f"depsgraph must be a bpy.types.Depsgraph or None, not {type(depsgraph).__name__}")
    return scene


def output_names(outputs):
    """outputs as a tuple of pass names: one name ("distance") is one pass, not its letters."""
    if isinstance(outputs, str):
        return (outputs,)
    try:
        return tuple(outputs)
    except TypeError:
        raise SettingTypeError(f"outputs must be pass names such as ('distance', 'normal') or (), "
                               f"not {type(outputs).__name__} {outputs!r}") from None


def trace_scene(scene=None, depsgraph=None, outputs=AUX_OUTPUTS, encoding=LINEAR, **settings):
    """Trace `scene` (default: the context's) through `depsgraph` (default: its evaluated one).

    outputs: the passes to hand back (core.AUX_OUTPUTS, all by default): the
    render keeps its hit record (distance and object_index, 12 bytes a pixel) if
    any of them needs it, and each other pass costs its memory only once read
    (core.film says how much); encoding: core.LINEAR (float32 rgba) or core.SRGB8
    (8-bit rgba8). settings: core.Settings fields; they override the scene's own
    scene.raytrace.
    """
    scene = resolve_scene(scene, depsgraph)
    chosen = scene_settings(scene, settings)
    outputs = output_names(outputs)
    pool.prepare(chosen)  # the workers start while the scene is read
    reading = read_scene(scene, depsgraph)
    result = render(reading.camera, reading.data, chosen, outputs=record_outputs(outputs), encoding=encoding)
    return _trace_result(reading, outputs, result)


# Seconds a step of trace_scene_steps waits for the worker processes' tiles.
STEP_WAIT = 0.02


def trace_scene_steps(scene=None, depsgraph=None, outputs=AUX_OUTPUTS, encoding=LINEAR, **settings):
    """trace_scene in short steps, for a modal operator to hand the window back between two:
    yields ("our trace", tiles done, tiles in all) after each; returns the TraceResult. A step
    collects the worker processes' tiles (waiting STEP_WAIT s at most) or, in this process,
    traces one tile (core.render.TileTracer.step): no thread of ours runs between two steps."""
    scene = resolve_scene(scene, depsgraph)
    chosen = scene_settings(scene, settings)
    outputs = output_names(outputs)
    pool.prepare(chosen)  # the workers start while the scene is read
    reading = read_scene(scene, depsgraph)
    tracer = TileTracer(reading.camera, reading.data, chosen, record_outputs(outputs), encoding)
    total = len(tracer.tiles)
    yield "our trace", 0, total
    try:
        while not tracer.finished:
            tracer.step(timeout=STEP_WAIT)
            yield "our trace", tracer.result.tiles_done, total
    finally:
        tracer.cancel()
    return _trace_result(reading, outputs, tracer.result)


def _trace_result(reading, outputs, result):
    return TraceResult(
        rgba=result.rgba, objects=reading.data.names, skipped=list(reading.skipped), camera=reading.camera,
        reading=reading, passes=FramePasses(reading.camera, reading.data.shapes, outputs, result,
                                                     solids=reading.data.solids),
        rgba8=result.rgba8,
    )
