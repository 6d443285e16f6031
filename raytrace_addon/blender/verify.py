"""Verification against Blender's own ray casts: every ray we trace, re-cast by scene.ray_cast.

Our primary rays (all of them or a stratified sample) and our shadow rays go
through Blender's scene.ray_cast (or each object's own, verify_cast); the meshes
are read here, and each disagreement is classified by bridge/verify_classes.py
(docs/verify.md derives every bound used).

Blender is the slow side, so nothing happens per ray in Python beyond the call:
rays are made into tuples in bulk before, and the hits classified with numpy after.
"""

import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..bridge import verify_solids
from ..bridge.verify_classes import (
    AGREE, BLENDER_MISS, EPS32, GENUINE, NORMAL_ULPS, OTHER_OBJECT, UNCHECKED, UNMATCHED, BlenderHits,
    ShapeModel, VerifyError, VerifyReport, camera_agrees, check_primary_with_solids, counts_of,
    error_image_rgba, measure_part, mesh_segments, report_notes, sample_pixels, shadow_classes,
    solid_shadow_origins, vertex_noise, worst_class_per_pixel,
)
from ..bridge.verify_solids import SolidCheck
from ..core.aggregate import Aggregate
from ..core.errors import SettingTypeError, check_count
from ..core.integrator import secondary_rays
from ..core.pixel_trace import PixelHits, trace_pixels
from ..core.scene import Settings
from ..core.shading import light_directions
from .verify_cast import ObjectCaster

IMAGE_NAME = "Raytrace Verify"
FLT_MAX = float(np.finfo(np.float32).max)


def _mesh_faces(obj, depsgraph, cache):
    """Of an object's evaluated mesh: local polygon normals, positions, each corner's vertex and
    polygon, and the shortest edge / extent (None when the object has no mesh)."""
    evaluated = obj.evaluated_get(depsgraph) if depsgraph is not None else obj
    mesh = getattr(evaluated, "data", None)
    if mesh is None or not hasattr(mesh, "polygons"):
        return None
    key = (mesh.as_pointer(), len(mesh.vertices), len(mesh.polygons))
    if key not in cache:
        def read(collection, name, width, dtype):
            array = np.empty(len(collection) * width, dtype=dtype)
            collection.foreach_get(name, array)
            return array.reshape(-1, width) if width > 1 else array

        normals = read(mesh.polygons, "normal", 3, np.float32).astype(np.float64)
        co = read(mesh.vertices, "co", 3, np.float32).astype(np.float64)
        edges = read(mesh.edges, "vertices", 2, np.int32)
        corner_vert = read(mesh.loops, "vertex_index", 1, np.int32)
        sizes = read(mesh.polygons, "loop_total", 1, np.int32)
        extent = np.abs(co).max() if len(co) else 1.0
        lengths = np.linalg.norm(co[edges[:, 0]] - co[edges[:, 1]], axis=1)
        lengths = lengths[lengths > 0]  # a collapsed edge has no direction to get wrong
        shortest = lengths.min() if len(lengths) else extent
        cache[key] = (normals, co, corner_vert, np.repeat(np.arange(len(sizes)), sizes), extent / max(shortest, 1e-300))
    return cache[key]


def _fitted_mesh(mesh, source):
    """_mesh_faces of a shape's object if it is the mesh its sphere was fitted to, else None (a
    geometry-nodes instance's mesh is not its instancer's own; then the fit's bounds apply)."""
    faces = source.get("faces")
    if mesh is None or len(mesh[0]) != source.get("polygons", len(mesh[0])):
        return None
    return None if faces is not None and len(faces) and np.max(faces) >= len(mesh[0]) else mesh


def shape_model(reading, depsgraph):
    """ShapeModel of a SceneReading's shapes, each measured against its own mesh part when a ray
    first needs it (ShapeModel.require): a scene of 20,000 spheres checked at 5,000 pixels measures
    the few it meets."""
    shapes = reading.data.shapes
    n = len(shapes)
    singular = np.linalg.svd(shapes.matrix, compute_uv=False) if n else np.zeros((0, 3))
    sources = reading.sources[:n]  # the spheres' (the solids after them: verify_solids)
    rho, outer = np.zeros(n), np.ones(n)
    translations = np.array([np.asarray(s["matrix_world"])[:3, 3] for s in sources]).reshape(n, 3)
    meshes, parts, cache = [], [], {}
    for k, source in enumerate(sources):
        mesh = _fitted_mesh(_mesh_faces(source["object"], depsgraph, cache), source)
        if mesh is None or source.get("faces") is None:
            mesh = None
            rho[k] = float(source["inner_radius_fraction"])
        meshes.append(mesh)
        parts.append(None if mesh is None else np.asarray(source["faces"]))
    # A part's vertices lie within vertex_noise of the traced sphere or it gets no band (outer 1):
    # 1 + noise bounds outer before it is measured.
    noise = vertex_noise(np.linalg.norm(shapes.centre, axis=1), singular[:, 0], singular[:, -1])

    def measure(model, k):
        unit, own, model.rho[k], model.outer[k], problem = measure_part(shapes, k, sources[k], meshes[k],
                                                                         singular[k])
        if problem is not None:
            model.off_mesh.append((sources[k]["name"], problem))
            model.rho[k], model.outer[k] = 1.0, 1.0  # no band: every disagreement is genuine
            own[~np.isnan(own)] = 1.0
        model.face_normals[k], model.face_rho[k] = unit, own
        if model.segments is not None:
            model.segments[k] = mesh_segments(meshes[k], sources[k])
        radius_per_edge = meshes[k][4]  # the part's radius over its shortest edge (_mesh_faces)
        model.normal_slack[k] = NORMAL_ULPS * EPS32 * (radius_per_edge + singular[k, 0] / singular[k, -1])

    return ShapeModel(
        centre=shapes.centre, matrix=shapes.matrix, inverse=shapes.inverse, radius=singular[:, 0] if n else np.zeros(0),
        sigma_min=singular[:, -1] if n else np.zeros(0), rho=rho, outer=outer, names=tuple(s["name"] for s in sources),
        translations=translations, face_normals=[None] * n, face_rho=[None] * n, normal_slack=np.zeros(n),
        parts=parts, measure=measure, measured=np.array([mesh is None for mesh in meshes], dtype=bool),
        outer_bound=1.0 + noise, segments=[None] * n,
    )


# Rays re-cast between two progress reports of a step-by-step verify (about 0.1 s of ray_cast), and
# with the object casts (verify_cast: 2,000 rays took up to 0.098 s, niced at load 6; half that a step).
CAST_CHUNK = 50_000
OBJECT_CAST_CHUNK = 1_000
# Rays classified (primary) or set up and classified (shadow) between two steps: each ray's class is
# its own, so chunks give the report one pass would. At 1920x1080 with 500 spheres one pass took
# 4.3 s (primary) and 17.5 s (shadows) for 2,073,600 rays (docs/verify.md, "In the window").
CLASSIFY_CHUNK = 10_000
# The chunks above are the most a step takes: each step of a stage takes as many rays as the last
# step's time per ray gives in STEP_SECONDS (from FIRST_STEP rays, growing at most twice a step), so a
# modal Verify hands the window back often whatever the scene costs a ray (10,000 rays beside a cube
# took 0.24-0.32 s of CPU to classify, 1,000 object casts up to 0.084 s). None: the chunks, fixed.
STEP_SECONDS = 0.02
FIRST_STEP = 256
# Pixels of our passes made a step after our trace (a band of the film's 131,072 took 0.12-0.17 s
# of CPU at 1920 x 1080 for position and normal, niced at load 5-6).
PASS_BAND = 1 << 15


class StepSize:
    """How many items the next step of a stage takes (at most `most`)."""

    def __init__(self, most, first=FIRST_STEP):
        self.most = most
        self.size = most if STEP_SECONDS is None else max(1, min(most, first))

    def took(self, items, seconds):
        """The last step did `items` in `seconds`."""
        if STEP_SECONDS is not None and items:
            fit = int(items * STEP_SECONDS / max(seconds, 1e-9))
            self.size = max(1, min(self.most, 2 * self.size, fit))


def chunk_steps(stage, total, most, work, first=FIRST_STEP):
    """work(rows) for slices `rows` of range(total), sized by StepSize; yields (stage, items done,
    total) after each."""
    size, begin = StepSize(most, first), 0
    while begin < total:
        rows = slice(begin, min(begin + size.size, total))
        start = time.perf_counter()
        work(rows)
        size.took(rows.stop - begin, time.perf_counter() - start)
        yield stage, rows.stop, total
        begin = rows.stop


def finish(steps):
    """Run a step generator (the *_steps functions below) to its end; its return value."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


def cast_steps(scene, depsgraph, origins, directions, distances, stage="rays", caster=None):
    """scene.ray_cast for each ray, CAST_CHUNK at a time (caster: a verify_cast.ObjectCaster, which gives
    the same answers object by object): yields (stage, rays done, rays in all) after each chunk;
    returns (hits, seconds spent in the calls)."""
    ray_cast = scene.ray_cast
    o_list = np.ascontiguousarray(origins, dtype=np.float64)
    d_list = np.ascontiguousarray(directions, dtype=np.float64)
    t_list = np.minimum(np.asarray(distances, dtype=np.float64), FLT_MAX)
    hits, seconds = [], [0.0]
    yield stage, 0, len(o_list)  # the arrays' set-up (every pixel's at once) a step of its own

    def casts(rows):
        start = time.perf_counter()
        if caster is not None:
            hits.extend(caster.cast(o_list[rows], d_list[rows], t_list[rows]))
        else:
            hits.extend(ray_cast(depsgraph, o, d, distance=t) for o, d, t in zip(
                o_list[rows].tolist(), d_list[rows].tolist(), t_list[rows].tolist()))
        seconds[0] += time.perf_counter() - start

    yield from chunk_steps(stage, len(o_list), CAST_CHUNK if caster is None else OBJECT_CAST_CHUNK, casts)
    return hits, seconds[0]


def cast(scene, depsgraph, origins, directions, distances):
    """scene.ray_cast for each ray; (hits, seconds spent in the calls)."""
    return finish(cast_steps(scene, depsgraph, origins, directions, distances))


def map_hits(hits, model, skipped_names):
    """Blender's hits as arrays, each matched to our shape by object name, instance matrix and mesh part."""
    n = len(hits)
    found = np.fromiter((h[0] for h in hits), dtype=bool, count=n)
    rows = np.flatnonzero(found)
    out = BlenderHits(np.full(n, BLENDER_MISS, dtype=np.int64), np.full((n, 3), np.nan), np.full((n, 3), np.nan),
                      np.full(n, -1, dtype=np.int64), set(), [None] * n)
    if not len(rows):
        return out
    picked = [hits[i] for i in rows]
    for i, h in zip(rows, picked):
        out.names[i] = h[4].name
    out.location[rows] = [h[1][:] for h in picked]
    out.normal[rows] = [h[2][:] for h in picked]
    out.face[rows] = [h[3] for h in picked]
    translation = np.array([h[5].translation[:] for h in picked], dtype=np.float64)
    objects = {}
    code = np.fromiter((objects.setdefault(h[4], len(objects)) for h in picked), dtype=np.int64, count=len(rows))
    shape = np.full(len(rows), UNMATCHED, dtype=np.int64)
    names = np.array(model.names, dtype=object)
    for obj, c in objects.items():
        mine = np.flatnonzero(code == c)
        candidates = np.flatnonzero(names == obj.name) if len(names) else np.zeros(0, dtype=int)
        if not len(candidates):
            shape[mine] = OTHER_OBJECT
            if obj.name not in skipped_names:
                out.unknown_objects.add(obj.name)
            continue
        gap = np.linalg.norm(translation[mine][:, None, :] - model.translations[candidates][None], axis=2)
        tolerance = 1e-5 * (np.linalg.norm(model.translations[candidates], axis=1) + model.radius[candidates])
        near = gap <= tolerance[None]
        # One mesh of several parts (Array copies, an unmerged Mirror, joined spheres): the part
        # whose polygons hold the face Blender reports.
        face = out.face[rows[mine]]
        for column, c in enumerate(candidates):
            part = model.parts[c]
            if part is not None:
                at = np.clip(np.searchsorted(part, face), 0, max(len(part) - 1, 0))
                near[:, column] &= (face < 0) | (len(part) > 0) & (part[at] == face)
        # Instances at one place (differently scaled or turned): the one whose surface the hit lies on.
        loc = out.location[rows[mine]]
        offset = loc[:, None, :] - model.centre[candidates][None]
        radial = np.linalg.norm(np.einsum("cij,ncj->nci", model.inverse[candidates], offset), axis=2)
        score = np.where(near, np.abs(radial - 1.0), np.inf)
        best = np.argmin(score, axis=1)
        ok = np.isfinite(score[np.arange(len(mine)), best])
        shape[mine] = np.where(ok, candidates[best], UNMATCHED)
    out.shape[rows] = shape
    return out


def write_error_image(report, name=IMAGE_NAME, rgba=None):
    """The float image `name` showing error_image_rgba(report) (rgba: that picture, made already); only
    that image is touched."""
    from .images import write_image

    image = write_image(name, error_image_rgba(report) if rgba is None else rgba)
    report.image_name = image.name
    return image


def _image_steps(report, name):
    """write_error_image step by step: the picture a band of rows a step, then the copy into Blender
    (one call: Image.pixels takes no band), in a step of its own."""
    rgba = np.empty((report.ny, report.nx, 4), dtype=np.float32)

    def colour(rows):
        rgba[rows] = error_image_rgba(SimpleNamespace(
            nx=report.nx, ny=rows.stop - rows.start, primary_class=report.primary_class[rows],
            shadow_class=report.shadow_class[rows], fraction=report.fraction[rows]))

    yield from chunk_steps("picture rows", report.ny, report.ny, colour, first=16)
    write_error_image(report, name, rgba)
    yield "picture rows", report.ny, report.ny


def blender_camera_rays(scene, depsgraph, pixels, nx, ny):
    """Blender's own ray through each pixel centre: origin, unit direction, t_min, t_max.

    From the projection matrix Blender computes for the rendered nx x ny raster
    (Object.calc_matrix_camera: sensor fit, shift and pixel aspect of the integer
    render size, as F12 uses; Camera.view_frame uses the size before the percentage
    is applied and truncated, so its frame is off by up to a pixel's rounding) and
    the world matrix with the scale divided out; the clip range from the camera's
    data. Independent of our scene reader.
    """
    if scene.camera is None:
        raise VerifyError(f"scene '{scene.name}' has no active camera")
    camera = scene.camera.evaluated_get(depsgraph)
    render = scene.render
    projection = np.array(camera.calc_matrix_camera(
        depsgraph, x=nx, y=ny, scale_x=render.pixel_aspect_x, scale_y=render.pixel_aspect_y), dtype=np.float64)
    matrix = np.array(camera.matrix_world, dtype=np.float64)
    rotation = matrix[:3, :3] / np.linalg.norm(matrix[:3, :3], axis=0)
    ortho = camera.data.type == "ORTHO"
    # x_ndc = (P00 x + P02 z) / -z, which is P00 x - P02 at z = -1 (perspective), or P00 x + P03
    # (orthographic); y likewise.
    offset = projection[:2, 3] if ortho else -projection[:2, 2]
    scale = np.array([projection[0, 0], projection[1, 1]])
    i, j = pixels % nx + 0.5, pixels // nx + 0.5
    x = (2.0 * i / nx - 1.0 - offset[0]) / scale[0]
    y = (2.0 * j / ny - 1.0 - offset[1]) / scale[1]
    frame_width = 2.0 / scale[0]  # at unit distance (perspective), in world units (orthographic)
    w = rotation[:, 2]
    if ortho:
        origin = matrix[:3, 3] + np.column_stack((x, y, np.zeros_like(x))) @ rotation.T
        direction = np.broadcast_to(-w, origin.shape)
    else:
        direction = np.column_stack((x, y, -np.ones_like(x))) @ rotation.T
        direction = direction / np.linalg.norm(direction, axis=1)[:, None]
        origin = np.broadcast_to(matrix[:3, 3], direction.shape)
    depth_per_distance = -(direction @ w)
    with np.errstate(divide="ignore"):
        t_min = camera.data.clip_start / depth_per_distance
        t_max = camera.data.clip_end / depth_per_distance
    return origin, direction, t_min, t_max, frame_width


def check_shadows(scene, depsgraph, reading, settings, model, checked, skipped_names, solid_check=None):
    """Our shadow verdicts against Blender's for each hit pixel (of `checked`, a PixelHits) and light:
    class per ray."""
    return finish(check_shadows_steps(scene, depsgraph, reading, settings, model, checked, skipped_names,
                                      solid_check))


def check_shadows_steps(scene, depsgraph, reading, settings, model, checked, skipped_names, solid_check=None,
                        caster=None):
    """check_shadows, yielding progress per light, CLASSIFY_CHUNK of the hit pixels at a time."""
    hit = np.flatnonzero(checked.object_index >= 0)
    # Blender's ray_cast reports only the first face a ray meets: behind a shape that casts no
    # shadow (Object.visible_shadow off) it cannot say what blocks, so such scenes go unchecked.
    if not len(hit) or not len(reading.data.lights) or not settings.shadows or not reading.data.casts_shadow.all():
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int8), 0.0
    model.require(checked.object_index[hit])
    all_pix, all_cls, seconds = [], [], 0.0
    data = reading.data
    # Our tracer's own shadow test (the aggregate's paths decide each pair as core.spheres.any_hit does).
    spheres = Aggregate(data.shapes, settings.root_method, settings.dtype)
    for light in range(len(data.lights)):
        if not data.lights.casts_shadow[light]:
            continue  # the light's shadow switch is off: our tracer casts no shadow rays for it
        size, begin = StepSize(CLASSIFY_CHUNK), 0
        while begin < len(hit):
            rows = hit[begin:begin + size.size]
            pix, cls, spent = yield from _rescaled(
                _light_shadow_steps(scene, depsgraph, settings, model, checked, rows, data.lights, light, spheres,
                                    skipped_names, solid_check, caster, size), begin, len(rows), len(hit))
            seconds += spent
            all_pix.append(pix)
            all_cls.append(cls)
            begin += len(rows)
    if not all_pix:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int8), seconds
    return np.concatenate(all_pix), np.concatenate(all_cls), seconds


def _rescaled(steps, done, size, total):
    """Re-yield a chunk's steps (stage, rays done, rays of the chunk) as progress over all `total`:
    `done` before the chunk, `size` its share; return its value."""
    while True:
        try:
            stage, end, of = next(steps)
        except StopIteration as result:
            return result.value
        yield stage, done + (size * end) // max(of, 1), total


def _light_shadow_steps(scene, depsgraph, settings, model, checked, rows, lights, light, spheres, skipped_names,
                        solid_check, caster, size):
    """The shadow rays of the hit pixels `rows` (indices into checked) towards one light: ours, Blender's
    casts and the class of each, a step each (yielding progress; size: the StepSize of `rows`, told the
    longer of the set-up and the classification); returns (pixels, classes, seconds in casts)."""
    start = time.perf_counter()
    k = checked.object_index[rows]
    p, n_out, d = checked.position[rows], checked.normal[rows], checked.direction[rows]
    n = np.where((np.einsum("ij,ij->i", n_out, d) < 0)[:, None], n_out, -n_out)
    l, distance = light_directions(lights, light, p)
    lit = np.flatnonzero(np.einsum("ij,ij->i", n, l) > 0)
    if not len(lit):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int8), 0.0
    l_lit = np.ascontiguousarray(l[lit])
    rays, skip = secondary_rays(p[lit], l_lit, n_out[lit], k[lit], distance[lit], settings.dtype)
    ours = spheres.occluded(rays, skip)
    by_spheres = ours
    if solid_check is not None:
        ours = solid_check.every_caster.occluded(rays, skip)
    q, shift, leaving = solid_shadow_origins(model, solid_check, k[lit], p[lit], n[lit], n_out[lit], l_lit)
    stage, set_up = f"shadow rays, light {light}", time.perf_counter() - start
    yield stage, 0, len(lit)
    hits, seconds = yield from cast_steps(scene, depsgraph, q, l_lit, distance[lit], stage, caster)
    start = time.perf_counter()
    bl = map_hits(hits, model, skipped_names)
    blender_blocked = bl.shape != BLENDER_MISS
    cls = np.full(len(lit), AGREE, dtype=np.int8)
    differ = np.flatnonzero(ours != blender_blocked)
    if solid_check is not None and len(differ):
        solid_check.remap(bl)
        # Our solids or Blender's hit on one decide these; the spheres' model all others.
        involved = differ[(bl.shape[differ] >= solid_check.n_spheres) | (ours[differ] & ~by_spheres[differ])]
        cls[involved] = verify_solids.classify_shadows(solid_check, rays, skip, involved, blender_blocked,
                                                       p[lit], k[lit])
        differ = np.setdiff1d(differ, involved)
    if len(differ):
        cls[differ] = shadow_classes(model, p[lit][differ], l_lit[differ], rays, skip, differ, bl, ours,
                                     k[lit][differ], shift[differ], leaving[differ])
    size.took(len(rows), max(set_up, time.perf_counter() - start))
    yield stage, len(lit), len(lit)
    return checked.pixels[rows][lit], cls, seconds


def verify_result(result, scene, depsgraph, settings=None, max_rays=None, seed=0):
    """Check a trace result (raytrace_addon.trace_scene's) against scene.ray_cast; a VerifyReport.

    result.reading supplies the shapes, their meshes' inner radii and the
    lights; result.origin/direction/distance/normal/object_index are what is checked.
    """
    return finish(verify_result_steps(result, scene, depsgraph, settings, max_rays, seed))


def verify_result_steps(result, scene, depsgraph, settings=None, max_rays=None, seed=0):
    """verify_result step by step: yields (stage, rays done, rays of the stage) as Blender's
    ray casts go (so a modal operator shows progress and stops on Esc); returns the report."""
    ny, nx = result.distance.shape
    checked = PixelHits.of_passes(result, sample_pixels(nx, ny, max_rays, seed))
    return (yield from verify_pixels_steps(checked, result.reading, nx, ny, scene, depsgraph, settings))


def verify_pixels_steps(checked, reading, nx, ny, scene, depsgraph, settings=None):
    """The check of our pixel-centre rays `checked` (core.pixel_trace.PixelHits of reading's scene
    on its nx x ny raster) against Blender's ray casts, step by step; returns the VerifyReport."""
    start = time.perf_counter()
    settings = settings or Settings()
    model = shape_model(reading, depsgraph)
    skipped_names = {name for name, _ in reading.skipped}
    pixels, o, d = checked.pixels, checked.origin, checked.direction
    t_min, t_max, camera_ok = yield from _camera_steps(scene, depsgraph, checked, nx, ny)
    caster = ObjectCaster.of(depsgraph)
    hits, seconds = yield from cast_steps(scene, depsgraph, o + t_min[:, None] * d, d, t_max - t_min, "primary rays",
                                          caster)
    solid_check = SolidCheck.of(reading, settings) if len(reading.data.solids) else None
    cls, fraction, unknown_objects = yield from _primary_classes_steps(model, solid_check, checked, t_min, t_max,
                                                                       hits, skipped_names)
    cls[~camera_ok] = GENUINE
    shadow_pix, shadow_cls, shadow_seconds = yield from check_shadows_steps(
        scene, depsgraph, reading, settings, model, checked, skipped_names, solid_check, caster)

    primary_class = np.full(nx * ny, UNCHECKED, dtype=np.int8)
    primary_class[pixels] = cls
    shadow_class = worst_class_per_pixel(nx * ny, shadow_pix, shadow_cls)
    frac = np.full(nx * ny, np.nan)
    frac[pixels] = fraction
    report = VerifyReport(
        scene=scene.name, nx=nx, ny=ny,
        primary_class=primary_class.reshape(ny, nx), shadow_class=shadow_class.reshape(ny, nx),
        fraction=frac.reshape(ny, nx), primary_counts=counts_of(cls), shadow_counts=counts_of(shadow_cls),
        primary_rays=len(pixels), shadow_rays=len(shadow_cls), time_blender=seconds + shadow_seconds,
        skipped=list(reading.skipped), unknown_objects=sorted(unknown_objects),
        camera_mismatches=int(np.count_nonzero(~camera_ok)), shapes_traced=len(reading.sources),
    )
    report.notes += report_notes(model, reading, settings)
    if np.isfinite(fraction).any():
        worst = int(np.nanargmax(fraction))
        report.worst_fraction = float(fraction[worst])
        report.worst_pixel = (int(pixels[worst] % nx), int(pixels[worst] // nx))
    report.time_verify = time.perf_counter() - start
    return report


def verify_scene(scene=None, depsgraph=None, max_rays=None, image_name=IMAGE_NAME, **settings):
    """Trace `scene` and check every ray (or max_rays of them) against Blender's scene.ray_cast.

    settings: core.Settings fields for our trace (as trace_scene). Writes the
    class picture into the image `image_name` (None: no image). Returns a VerifyReport.
    """
    return finish(verify_scene_steps(scene, depsgraph, max_rays, image_name, stepped=False, **settings))


def verify_scene_steps(scene=None, depsgraph=None, max_rays=None, image_name=IMAGE_NAME, stepped=True, **settings):
    """verify_scene step by step (see verify_result_steps); the first steps are our own trace's
    (api.trace_scene_steps; stepped=False: trace_scene, in one step, as verify_scene does). With
    max_rays below the raster's pixels, our trace is of the sampled pixels' rays only."""
    from .api import resolve_scene, scene_settings

    scene = resolve_scene(scene, depsgraph)
    if max_rays is not None:
        max_rays = check_count("max_rays", max_rays, 1)
    if image_name is not None and not isinstance(image_name, str):
        raise SettingTypeError(f"image_name must be a str or None, not {type(image_name).__name__}")
    start = time.perf_counter()
    chosen = scene_settings(scene, settings)  # validates the settings' names
    traced = yield from _our_trace(scene, depsgraph, max_rays, stepped, settings)
    seconds = time.perf_counter() - start
    checked, reading, nx, ny = traced
    report = yield from verify_pixels_steps(checked, reading, nx, ny, scene, traced.depsgraph, chosen)
    report.time_ours = seconds
    report.rays_ours = len(checked) if len(checked) < nx * ny else nx * ny * chosen.samples ** 2
    if image_name:
        yield from _image_steps(report, image_name)
    return report


def _camera_steps(scene, depsgraph, checked, nx, ny):
    """Blender's camera rays through the checked pixels, and whether ours are the same, a chunk a step;
    returns (t_min, t_max, agrees) of blender_camera_rays and camera_agrees."""
    n = len(checked)
    t_min, t_max, agrees = np.empty(n), np.empty(n), np.empty(n, dtype=bool)
    yield "Blender's camera rays", 0, n  # a step of its own after our hits are taken and the model made

    def camera(rows):
        o_bl, d_bl, t_min[rows], t_max[rows], frame_width = blender_camera_rays(
            scene, depsgraph, checked.pixels[rows], nx, ny)
        agrees[rows] = camera_agrees(checked.origin[rows], checked.direction[rows], o_bl, d_bl, frame_width)

    yield from chunk_steps("Blender's camera rays", n, CLASSIFY_CHUNK, camera)
    return t_min, t_max, agrees


def _primary_classes_steps(model, solid_check, checked, t_min, t_max, hits, skipped_names):
    """Blender's primary hits mapped to our shapes and each ray's class, CLASSIFY_CHUNK rays a step
    (yielding progress); returns (classes, fractions, the unknown objects' names)."""
    n = len(checked)
    cls, fraction, unknown = np.empty(n, dtype=np.int8), np.empty(n), set()
    o, d = checked.origin, checked.direction

    def classify(rows):
        bl = map_hits(hits[rows], model, skipped_names)
        cls[rows], fraction[rows] = check_primary_with_solids(
            model, solid_check, o[rows], d[rows], t_min[rows], t_max[rows], checked.object_index[rows],
            checked.distance[rows], checked.normal[rows], bl)
        unknown.update(bl.unknown_objects)  # after the solids' remap, which takes theirs out

    yield from chunk_steps("classifying primary rays", n, CLASSIFY_CHUNK, classify)
    return cls, fraction, unknown


@dataclass
class OurTrace:
    """What Verify checks: our pixel-centre rays of the sample, the reading, its raster."""

    checked: PixelHits
    reading: object
    nx: int
    ny: int
    depsgraph: object

    def __iter__(self):
        return iter((self.checked, self.reading, self.nx, self.ny))


def _our_trace(scene, depsgraph, max_rays, stepped, settings):
    """OurTrace of the scene: the whole raster traced (all pixels checked), or with max_rays below
    the raster's size only the sample's rays (core.pixel_trace)."""
    from .api import scene_settings, trace_scene, trace_scene_steps
    from .pick import raster_size
    from .scene import read_scene, scene_depsgraph

    depsgraph = scene_depsgraph(scene, depsgraph)  # a scene that is not the window's: its own
    nx, ny = raster_size(scene)
    if max_rays is not None and max_rays < nx * ny:
        reading = read_scene(scene, depsgraph)
        yield "our trace", 0, 1
        nx, ny = reading.camera.nx, reading.camera.ny
        pixels = sample_pixels(nx, ny, max_rays)
        checked = trace_pixels(reading.camera, reading.data, scene_settings(scene, settings), pixels)
        yield "our trace", 1, 1
        return OurTrace(checked, reading, nx, ny, depsgraph)
    if stepped:
        result = yield from trace_scene_steps(scene, depsgraph, **settings)
        for name in PixelHits.PASSES:  # made a band of rows a step (1.5 s in one at 1920 x 1080)
            made = result.passes.make_steps(name, PASS_BAND)
            yield from ((f"our {name} pass", done, rows) for done, rows in made)
    else:
        result = trace_scene(scene, depsgraph, **settings)
    ny, nx = result.distance.shape
    return OurTrace(PixelHits.of_passes(result, sample_pixels(nx, ny, max_rays)), result.reading, nx, ny, depsgraph)
