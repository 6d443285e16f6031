"""The camera proofs: our e, u, v, w, l, r, b, t, d against Blender's own camera maths.

For every pixel whose ray hits, bpy_extras.object_utils.world_to_camera_view
(Blender's projection, in float32) must return the pixel centre
((i + 0.5) / nx, (j + 0.5) / ny); Camera.view_frame must give our window's corners.
"""

import itertools
import math
import os

import numpy as np
import pytest

from conftest import EPS32, add_camera, add_uv_sphere, bpy

from raytrace_addon import trace_scene
from raytrace_addon.blender.scene import SceneError, read_camera
from raytrace_addon.core.camera import viewing_rays

from bpy_extras.object_utils import world_to_camera_view  # noqa: E402
from mathutils import Vector  # noqa: E402

# A camera pose with no axis along a world axis.
ROTATION = (1.1, -0.35, 0.6)


def build(scene, nx, ny, projection="PERSP", fit="AUTO", shift=(0.0, 0.0), aspect=(1.0, 1.0),
          lens=50.0, ortho_scale=6.0, percentage=100):
    """A camera inside a sphere, so every pixel's ray hits (the far wall).

    Sizes scale with the frame, so float32 coordinates stay proportionate.
    """
    render = scene.render
    render.resolution_x, render.resolution_y = nx, ny
    render.resolution_percentage = percentage
    render.pixel_aspect_x, render.pixel_aspect_y = aspect
    if projection == "ORTHO":
        # Three times the window's reach from the view axis (ortho_scale units).
        elongation = max(nx * aspect[0] / (ny * aspect[1]), ny * aspect[1] / (nx * aspect[0]))
        size = 3.0 * ortho_scale * math.hypot(0.5 * elongation + abs(shift[0]), 0.5 * elongation + abs(shift[1]))
    else:
        size = 10.0
    location = np.array((0.1, -0.2, 0.05)) * size
    camera = add_camera(
        scene, location, ROTATION, type=projection, sensor_fit=fit, sensor_width=36.0, sensor_height=24.0,
        lens=lens, ortho_scale=ortho_scale, shift_x=shift[0], shift_y=shift[1],
        clip_start=max(1e-6, 1e-6 * size), clip_end=100.0 * size,
    )
    add_uv_sphere(scene, "Wall", location + np.array((0.03, 0.02, -0.01)) * size, radius=size, segments=16, rings=8)
    return camera


def projection_bound(camera, result, j, i):
    """Largest error world_to_camera_view's float32 arithmetic can make at pixel (i, j), per axis.

    co_local = normalized(matrix_world)^-1 @ hit: the hit's rounding to float32
    (eps/2), the normalised rotation and its inverse (about 2 eps per entry),
    four products summed (4 eps) and the translation column (eps |e|) give at
    most 8 eps (|hit| + |e|) per coordinate. The frame corners (view_frame,
    float32, then scaled to the hit's depth z for a perspective camera) carry
    4 eps of their size F, plus F * err(z) / z from the depth's own error.
    Dividing by the frame's width W at that depth adds 2 eps.
    """
    hit = result.position[j, i]
    co_error = 8.0 * EPS32 * (np.linalg.norm(hit) + np.linalg.norm(camera.e))
    if camera.is_perspective:
        z = float((hit - camera.e) @ -camera.w)
        scale = z / camera.d
    else:
        z, scale = None, 1.0
    corner = scale * max(abs(camera.l), abs(camera.r), abs(camera.b), abs(camera.t))
    frame_error = 4.0 * EPS32 * corner + (corner * co_error / z if z else 0.0)
    width = scale * (camera.r - camera.l)
    height = scale * (camera.t - camera.b)
    return (
        (co_error + frame_error) / width + 2.0 * EPS32,
        (co_error + frame_error) / height + 2.0 * EPS32,
    )


def check_pixels(scene, camera_object):
    """Every hit pixel maps back to its own centre; returns the worst error over its bound."""
    result = trace_scene(scene)
    camera = result.camera
    ny, nx = result.object_index.shape
    assert (result.object_index >= 0).all(), "the camera sits inside a sphere: every ray must hit"
    worst = 0.0
    for j, i in itertools.product(range(ny), range(nx)):
        projected = world_to_camera_view(scene, camera_object, Vector(result.position[j, i]))
        bound_x, bound_y = projection_bound(camera, result, j, i)
        error_x = abs(projected.x - (i + 0.5) / nx)
        error_y = abs(projected.y - (j + 0.5) / ny)
        assert error_x <= bound_x and error_y <= bound_y, (i, j, error_x, bound_x, error_y, bound_y)
        assert projected.z > 0.0
        worst = max(worst, error_x / bound_x, error_y / bound_y)
    return worst


def check_view_frame(scene, camera_object):
    """view_frame's corners (camera-local, float32) are ours: (r, t), (r, b), (l, b), (l, t)."""
    camera = read_camera(scene, bpy.context.evaluated_depsgraph_get())
    frame = np.array([tuple(v) for v in camera_object.data.view_frame(scene=scene)])
    ours = np.array([(camera.r, camera.t), (camera.r, camera.b), (camera.l, camera.b), (camera.l, camera.t)])
    size = np.abs(ours).max()
    # A handful of float32 operations per corner in BKE_camera_view_frame_ex.
    tolerance = 4.0 * EPS32 * size
    if camera.is_perspective:
        # Perspective: the frame is drawn at depth lens / sensor, where the fitted side spans 1: d.
        assert np.abs(frame[:, 2] + camera.d).max() <= 4.0 * EPS32 * camera.d
    np.testing.assert_allclose(frame[:, :2], ours, rtol=0, atol=tolerance)


COMBINATIONS = list(itertools.product(
    ("PERSP", "ORTHO"),
    ("AUTO", "HORIZONTAL", "VERTICAL"),
    ((8, 6), (6, 8)),  # landscape, portrait
    ((0.0, 0.0), (0.3, -0.2)),  # shift
    ((1.0, 1.0), (2.0, 1.0), (1.0, 3.0)),  # pixel aspect
))


@pytest.mark.parametrize("projection,fit,size,shift,aspect", COMBINATIONS)
def test_pixel_centres_and_frame_match_blender(empty_scene, projection, fit, size, shift, aspect):
    camera = build(empty_scene, *size, projection=projection, fit=fit, shift=shift, aspect=aspect)
    check_view_frame(empty_scene, camera)
    assert check_pixels(empty_scene, camera) <= 1.0


EXTREMES = [
    dict(projection="PERSP", lens=1.0),
    dict(projection="PERSP", lens=5000.0),
    dict(projection="PERSP", lens=1.0, fit="VERTICAL", shift=(0.4, 0.3), aspect=(1.0, 2.0)),
    dict(projection="ORTHO", ortho_scale=1e-3),
    dict(projection="ORTHO", ortho_scale=1e4),
    dict(projection="ORTHO", ortho_scale=1e4, fit="VERTICAL", shift=(-0.4, 0.2), aspect=(3.0, 1.0)),
]


@pytest.mark.parametrize("options", EXTREMES, ids=lambda o: "-".join(f"{k}={v}" for k, v in o.items()))
def test_extreme_lenses_and_scales(empty_scene, options):
    camera = build(empty_scene, 8, 6, **options)
    check_view_frame(empty_scene, camera)
    assert check_pixels(empty_scene, camera) <= 1.0


@pytest.mark.parametrize("projection", ("PERSP", "ORTHO"))
def test_one_by_one_raster(empty_scene, projection):
    """Blender's smallest resolution is 4 x 4; at 25 % it renders 1 x 1."""
    camera = build(empty_scene, 4, 4, projection=projection, shift=(0.1, 0.2), percentage=25)
    check_view_frame(empty_scene, camera)
    assert check_pixels(empty_scene, camera) <= 1.0
    result = trace_scene(empty_scene)
    assert result.rgba.shape == (1, 1, 4)


def test_resolution_percentage_scales_the_raster(empty_scene):
    camera = build(empty_scene, 16, 12, percentage=50, shift=(0.2, 0.0))
    result = trace_scene(empty_scene)
    assert result.rgba.shape == (6, 8, 4)
    check_view_frame(empty_scene, camera)
    assert check_pixels(empty_scene, camera) <= 1.0


def test_frame_ignores_camera_scale(empty_scene):
    """Blender normalises the camera's axes: a positively scaled camera sees what an unscaled one sees."""
    camera = build(empty_scene, 8, 6, shift=(0.1, 0.0))
    plain = read_camera(empty_scene, bpy.context.evaluated_depsgraph_get())
    camera.scale = (2.0, 0.5, 3.0)
    scaled = read_camera(empty_scene, bpy.context.evaluated_depsgraph_get())
    for axis in ("e", "u", "v", "w"):
        # Scale is removed from float32 matrix columns: a few float32 ulps.
        np.testing.assert_allclose(getattr(scaled, axis), getattr(plain, axis), rtol=0, atol=8 * EPS32 * 3.0)
    assert (scaled.l, scaled.r, scaled.b, scaled.t, scaled.d) == (plain.l, plain.r, plain.b, plain.t, plain.d)
    assert check_pixels(empty_scene, camera) <= 1.0


def test_camera_turned_by_two_negative_scales_is_a_rotation(empty_scene):
    """Scale (-1, -1, 1) is a half turn about the view axis: Blender's image turns, and so does ours."""
    camera = build(empty_scene, 8, 6, shift=(0.2, 0.1))
    camera.scale = (-1.0, -1.0, 1.0)
    assert check_pixels(empty_scene, camera) <= 1.0


@pytest.mark.parametrize("scale", [(-1.0, 1.0, 1.0), (1.0, 1.0, -1.0), (-1.0, -1.0, -1.0)])
def test_mirrored_camera_renders_blenders_mirrored_view(empty_scene, scale):
    """An odd number of negative scales mirrors Blender's view; our left-handed frame follows it."""
    camera = build(empty_scene, 8, 6, shift=(0.2, 0.1))
    camera.scale = scale
    bpy.context.view_layer.update()
    assert read_camera(empty_scene, bpy.context.evaluated_depsgraph_get()).mirrored
    assert check_pixels(empty_scene, camera) <= 1.0


def test_mirrored_camera_flips_world_to_camera_view(empty_scene):
    """One negative scale mirrors Blender's view (world_to_camera_view flips x)."""
    camera = build(empty_scene, 8, 6)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    point = Vector(read_camera(empty_scene, depsgraph).e + (1.0, 2.0, 3.0))
    before = world_to_camera_view(empty_scene, camera, point)
    camera.scale = (-1.0, 1.0, 1.0)
    bpy.context.view_layer.update()
    after = world_to_camera_view(empty_scene, camera, point)
    assert after.x == pytest.approx(1.0 - before.x, abs=1e-5) and after.y == pytest.approx(before.y, abs=1e-5)


def test_zero_scaled_camera_is_refused(empty_scene):
    camera = build(empty_scene, 8, 6)
    camera.scale = (1.0, 0.0, 1.0)
    with pytest.raises(SceneError, match="zero"):
        trace_scene(empty_scene)


def test_no_camera_panoramic_camera_and_non_camera(empty_scene):
    with pytest.raises(SceneError, match="no active camera"):
        trace_scene(empty_scene)
    camera = add_camera(empty_scene)
    camera.data.type = "PANO"
    with pytest.raises(SceneError, match="panoramic"):
        trace_scene(empty_scene)
    empty = bpy.data.objects.new("Empty", None)
    empty_scene.collection.objects.link(empty)
    empty_scene.camera = empty
    with pytest.raises(SceneError, match="'Empty' is an empty object, not a camera"):
        trace_scene(empty_scene)


def test_clipping_depths(empty_scene):
    """clip_start/clip_end are depths along the view axis: a sphere past clip_end is not seen."""
    add_camera(empty_scene, (0, 0, 0), (0, 0, 0), clip_start=0.5, clip_end=20.0)
    add_uv_sphere(empty_scene, "Near", (0.0, 0.0, -10.0), radius=1.0)
    camera = read_camera(empty_scene, bpy.context.evaluated_depsgraph_get())
    assert (camera.clip_start, camera.clip_end) == (0.5, 20.0)
    assert (trace_scene(empty_scene).object_index == 0).any()
    empty_scene.camera.data.clip_end = 8.0
    assert (trace_scene(empty_scene).object_index == -1).all()


def test_animated_camera_at_the_current_frame(empty_scene):
    camera = add_camera(empty_scene, (0.0, 0.0, 0.0))
    camera.keyframe_insert("location", frame=1)
    camera.location = (4.0, 5.0, 6.0)
    camera.keyframe_insert("location", frame=11)
    empty_scene.frame_set(11)
    np.testing.assert_array_equal(read_camera(empty_scene, bpy.context.evaluated_depsgraph_get()).e, (4.0, 5.0, 6.0))
    empty_scene.frame_set(1)
    np.testing.assert_array_equal(read_camera(empty_scene, bpy.context.evaluated_depsgraph_get()).e, (0.0, 0.0, 0.0))


def test_view_axis_is_minus_local_z(empty_scene):
    """u, v, w are the camera's local x, y, z: it looks along -z, +y up in the image."""
    add_camera(empty_scene, (1.0, 2.0, 3.0), (math.pi / 2, 0.0, 0.0))
    camera = read_camera(empty_scene, bpy.context.evaluated_depsgraph_get())
    np.testing.assert_allclose(camera.w, (0.0, -1.0, 0.0), atol=1e-7)
    np.testing.assert_allclose(camera.v, (0.0, 0.0, 1.0), atol=1e-7)
    np.testing.assert_allclose(camera.u, (1.0, 0.0, 0.0), atol=1e-7)


def cycles_alpha(scene, path):
    """Cycles' coverage per pixel from one camera ray at the pixel centre (filter width 0.01 px)."""
    scene.render.engine = "CYCLES"
    scene.render.film_transparent = True
    cycles = scene.cycles
    cycles.device, cycles.samples, cycles.use_denoising = "CPU", 1, False
    cycles.max_bounces, cycles.filter_width = 0, 0.01
    settings = scene.render.image_settings
    settings.file_format, settings.color_mode, settings.color_depth = "OPEN_EXR", "RGBA", "32"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(path)
    nx, ny = image.size
    pixels = np.empty(nx * ny * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    return pixels.reshape(ny, nx, 4)[:, :, 3]


def unit_sphere_offsets(camera, shapes, i, j):
    """Perpendicular distance b of the rays through raster points (i, j) from shape 0's centre,
    in its unit-sphere space."""
    rays = viewing_rays(camera, np.asarray(i, dtype=float), np.asarray(j, dtype=float))
    o = (np.broadcast_to(rays.origin, rays.direction.shape) - shapes.centre[0]) @ shapes.inverse[0].T
    d = rays.direction @ shapes.inverse[0].T
    d /= np.linalg.norm(d, axis=1)[:, None]
    along = np.einsum("ij,ij->i", o, d)
    return np.linalg.norm(o - along[:, None] * d, axis=1)


@pytest.mark.parametrize("options", [
    dict(projection="PERSP", fit="VERTICAL", shift=(0.2, -0.1), aspect=(1.0, 2.0), size=(16, 12)),
    dict(projection="PERSP", fit="AUTO", shift=(-0.1, 0.15), aspect=(3.0, 1.0), size=(12, 16)),
    dict(projection="ORTHO", fit="HORIZONTAL", shift=(0.1, 0.2), aspect=(2.0, 1.0), size=(12, 16)),
    dict(projection="ORTHO", fit="AUTO", shift=(0.0, -0.2), aspect=(1.0, 1.0), size=(16, 12)),
], ids=lambda o: f"{o['projection']}-{o['fit']}-aspect{o['aspect'][0]:g}x{o['aspect'][1]:g}")
def test_cycles_sees_what_our_rays_see(empty_scene, tmp_path, options):
    """A Cycles render covers exactly the pixels whose ray hits the mesh: ours must agree.

    Cycles handles shift, fit and pixel aspect by its own code (blender/camera.cpp), so this
    checks our window against the renderer, not only against world_to_camera_view.
    Pixel (i, j) is judged only when every ray within 0.01 px of its centre (Cycles' sample
    lies within 0.005 px) passes inside the mesh's inner ball (b < d_min: Cycles covers it)
    or outside the sphere (b > 1: Cycles cannot).
    """
    options = dict(options)
    nx, ny = options.pop("size")
    render = empty_scene.render
    render.resolution_x, render.resolution_y = nx, ny
    render.pixel_aspect_x, render.pixel_aspect_y = options.pop("aspect")
    projection, shift = options.pop("projection"), options.pop("shift")
    add_camera(empty_scene, (0.4, -8.0, 0.3), (1.5, 0.05, 0.1), type=projection, lens=40.0,
               sensor_width=36.0, sensor_height=24.0, sensor_fit=options.pop("fit"),
               shift_x=shift[0], shift_y=shift[1], ortho_scale=5.0)
    add_uv_sphere(empty_scene, "Ball", (0.3, 0.0, 0.5), radius=1.6, segments=32, rings=16, scale=(1.0, 1.0, 0.8))
    result = trace_scene(empty_scene)
    camera, shapes = result.camera, result.reading.data.shapes
    inner = result.reading.sources[0]["inner_radius_fraction"]
    alpha = cycles_alpha(empty_scene, os.path.join(str(tmp_path), "alpha.exr"))
    assert alpha.shape == (ny, nx)
    judged = 0
    for j, i in itertools.product(range(ny), range(nx)):
        di, dj = np.meshgrid((-0.01, 0.0, 0.01), (-0.01, 0.0, 0.01))
        b = unit_sphere_offsets(camera, shapes, i + 0.5 + di.ravel(), j + 0.5 + dj.ravel())
        if (b < inner).all():
            assert alpha[j, i] == 1.0, (i, j, alpha[j, i])
            judged += 1
        elif (b > 1.0).all():
            assert alpha[j, i] == 0.0, (i, j, alpha[j, i])
            judged += 1
    assert judged > 0.9 * nx * ny
    assert 0.1 < (alpha == 1.0).mean() < 0.9  # the sphere and the background both show


def test_sheared_camera_is_refused(empty_scene):
    """A turned camera under a non-uniformly scaled parent has skewed axes: Blender renders a skewed view."""
    parent = bpy.data.objects.new("Stretch", None)
    empty_scene.collection.objects.link(parent)
    parent.scale = (1.0, 2.0, 1.0)
    camera = add_camera(empty_scene, (0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 4))
    camera.parent = parent
    with pytest.raises(SceneError, match="not perpendicular"):
        trace_scene(empty_scene)
    parent.scale = (3.0, 3.0, 3.0)  # uniform: only a bigger camera, which Blender ignores
    assert trace_scene(empty_scene).camera.nx == 8
