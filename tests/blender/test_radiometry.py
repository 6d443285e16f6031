"""Radiometry as Blender's: Cycles' lit intensity of a plain diffuse sphere against the core's model
of each light kind with an extent, as the scene reader converts it.

Per pixel, the expected value is the core's own light model (shading.sample_light, averaged
over a fine grid of the light) at the point and facet normal where Cycles' pixel-centre ray
meets the mesh (scene.ray_cast along our ray): so the comparison measures the two light
models, not our sphere against Blender's facets.

The tolerance, derived, not tuned:
- Cycles' noise. With multiple importance sampling off and no bounces, each of Cycles' N
  samples of a pixel is one light sample, an estimate of the pixel's value bounded to a range
  of width w: the spread of the estimator over the light (for the densities Cycles may sample
  with: by area, or by solid angle; a sun's cone, or its disk). Hoeffding's inequality bounds
  the mean of N such samples: |mean - value| <= w sqrt(ln(2 / delta) / (2 N)) with probability
  1 - delta; with delta = 1e-3 / pixels, no pixel fails by chance one run in a thousand. The
  mean over all pixels (N x pixels samples) gets the same bound with N x pixels.
- The grid: the midpoint rule over m x m cells is off by at most the integrand's range times
  pi / (sqrt 2 m) (tests/core/test_soft_lights.py derives it).
- Cycles' float32 and its pixel sample 0.005 px from the centre: 1e-4 relative, as the point
  light test measures.

Which Blender: the tracer follows Cycles 4.x and later, where a point or spot light of radius R
is a sphere light (an irradiance of W cos / (4 pi D^2) where it is wholly above the horizon).
Cycles before 4.0 made it a disk of radius R facing the shading point; on those Blenders the
test holds Cycles to that disk model (computed here) and reports how far it is from ours.
"""

import math
import os

import numpy as np
import pytest

from conftest import add_camera, add_light, add_uv_sphere, bpy
from mathutils import Vector  # noqa: E402

from raytrace_addon import trace_scene
from raytrace_addon.core.shading import sample_light
from raytrace_addon.core.vectors import dot

from test_scene_reader import principled_material

CYCLES_SAMPLES = 1024
GRID = 128  # m: the light's m x m grid for the expected value
ALBEDO = 0.8
RESOLUTION = 12
FLOAT_SLACK = 1e-4
LIGHT_AT = (1.5, -3.0, 2.0)

LIGHTS = {
    "square": ("AREA", {"shape": "SQUARE", "size": 1.0, "energy": 300.0}),
    "rectangle": ("AREA", {"shape": "RECTANGLE", "size": 1.2, "size_y": 0.5, "energy": 300.0}),
    "disk": ("AREA", {"shape": "DISK", "size": 1.0, "energy": 300.0}),
    "ellipse": ("AREA", {"shape": "ELLIPSE", "size": 1.2, "size_y": 0.6, "energy": 300.0}),
    "sun": ("SUN", {"angle": math.radians(20.0), "energy": 2.0}),
    "point": ("POINT", {"shadow_soft_size": 0.5, "energy": 300.0}),
    "spot": ("SPOT", {"shadow_soft_size": 0.5, "energy": 300.0, "spot_size": math.radians(170.0), "spot_blend": 0.0}),
}


def uniform_grid(m):
    c = (np.arange(m) + 0.5) / m
    u, v = np.meshgrid(c, c)
    return np.column_stack((u.ravel(), v.ravel()))


def render_cycles(scene, path, samples):
    """Cycles, direct light by light sampling only, the pixel centre (filter 0.01 px), a float EXR."""
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device, cycles.samples, cycles.use_denoising, cycles.seed = "CPU", samples, False, 0
    cycles.max_bounces, cycles.filter_width, cycles.light_sampling_threshold = 0, 0.01, 0.0
    if hasattr(cycles, "use_adaptive_sampling"):
        cycles.use_adaptive_sampling = False
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(path)
    nx, ny = scene.render.resolution_x, scene.render.resolution_y
    pixels = np.empty(nx * ny * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    return pixels.reshape(ny, nx, 4)


def disk_model_3x(light, point, normal, m):
    """Cycles 3.x's lamp of radius R: a disk of radius R at the centre, facing the point, radiance
    W / (4 pi * pi R^2) (so P = W / (4 pi^2) x its cos_light cos / d^2 averaged over the disk, x pi R^2)."""
    centre, R = light.position[0], light.radius[0]
    w = centre - point
    D = np.linalg.norm(w)
    w /= D
    a = np.cross(w, [1.0, 0, 0] if abs(w[0]) < 0.9 else [0, 1.0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(w, a)
    from raytrace_addon.core.shading import concentric_disk

    x, y = concentric_disk(uniform_grid(m))
    q = centre + R * (x[:, None] * a + y[:, None] * b)
    to = q - point
    d = np.linalg.norm(to, axis=1)
    l = to / d[:, None]
    cos_light = np.maximum(0.0, dot(l, w))  # the disk faces the point
    values = light.P[0, 0] * cos_light * np.maximum(0.0, l @ normal) / (d * d)
    return values


@pytest.mark.parametrize("name", sorted(LIGHTS))
def test_light_with_an_extent_matches_cycles(empty_scene, tmp_path, name):
    kind, data = LIGHTS[name]
    scene = empty_scene
    scene.render.resolution_x = scene.render.resolution_y = RESOLUTION
    add_camera(scene, (0.0, -5.0, 0.0), (math.pi / 2, 0.0, 0.0), type="ORTHO", ortho_scale=2.4)
    ball = add_uv_sphere(scene, "Ball", radius=1.0, segments=64, rings=32)
    material = principled_material("Matte", (1.0, 1.0, 1.0))
    tree = material.node_tree
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (ALBEDO, ALBEDO, ALBEDO, 1.0)
    tree.links.new(diffuse.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    ball.data.materials.append(material)
    towards = -Vector(LIGHT_AT)  # every light looks at the ball's centre
    rotation = towards.to_track_quat("-Z", "Y").to_euler()
    light = add_light(scene, kind, "Light", LIGHT_AT, rotation, **data)
    light.data.cycles.use_multiple_importance_sampling = False
    pixels = render_cycles(scene, os.path.join(str(tmp_path), "cycles.exr"), CYCLES_SAMPLES)
    result = trace_scene(scene)
    lights = result.reading.data.lights
    assert len(lights) == 1
    depsgraph = bpy.context.evaluated_depsgraph_get()
    old_lamp = kind in ("POINT", "SPOT") and bpy.app.version < (4, 0, 0)
    uv = uniform_grid(GRID)
    n_pixels = RESOLUTION * RESOLUTION
    log_term = math.log(2.0 / (1e-3 / n_pixels))
    got, expected, noise, grid_error, widths = [], [], [], [], []
    for j, i in np.ndindex(RESOLUTION, RESOLUTION):
        hit, location, normal, _, _, _ = scene.ray_cast(depsgraph, Vector(result.origin[j, i]),
                                                        Vector(result.direction[j, i]))
        if not hit:
            continue
        p, n = np.array(location, dtype=np.float64), np.array(normal, dtype=np.float64)
        points = np.broadcast_to(p, (len(uv), 3))
        l, distance, P = sample_light(lights, 0, points, uv)
        cos_p = l @ n
        if not cos_p.min() > 0.05:  # part of the light below this facet's horizon: a terminator pixel
            continue
        values = ALBEDO * P[:, 0] * cos_p
        if old_lamp:
            values = ALBEDO * disk_model_3x(lights, p, n, GRID)
        value = values.mean()
        # The estimator's spread over the light for each density Cycles may sample by.
        spreads = [values.max() - values.min()]
        if kind == "AREA" or old_lamp:  # by solid angle instead of area: Le Omega cos_p
            spreads.append(value * (cos_p.max() - cos_p.min()) / cos_p.mean())
        else:  # by area (a sun's disk: cos^3 of the angle from its axis; a sphere's cap)
            axis_cos = l @ (l.mean(axis=0) / np.linalg.norm(l.mean(axis=0)))
            spreads.append(value * (values / axis_cos ** 3).ptp() / (values / axis_cos ** 3).mean())
        width = max(spreads)
        got.append(float(pixels[j, i, 0]))
        expected.append(value)
        widths.append(width)
        noise.append(width * math.sqrt(log_term / (2 * CYCLES_SAMPLES)))
        grid_error.append((values.max() - values.min()) * math.pi / (math.sqrt(2) * GRID))
    got, expected, noise, grid_error = map(np.array, (got, expected, noise, grid_error))
    assert len(got) > 40
    tolerance = noise + grid_error + FLOAT_SLACK * expected
    difference = got - expected
    report = (f"{name}: Cycles / ours - 1 per pixel: mean {np.mean(got / expected - 1):+.2e}, "
              f"largest {np.max(np.abs(got / expected - 1)):.2e}; tolerance per pixel {np.median(tolerance / expected):.2e}")
    print(report)
    assert (np.abs(difference) <= tolerance).all(), report
    # The mean over the pixels: Hoeffding over all their samples together.
    pooled = math.sqrt(np.sum(np.square(widths)) * math.log(2e3) / (2 * CYCLES_SAMPLES)) / len(got)
    mean_tolerance = pooled + grid_error.mean() + FLOAT_SLACK * expected.mean()
    assert abs(difference.mean()) <= mean_tolerance, f"{report}; mean tolerance {mean_tolerance / expected.mean():.2e}"
