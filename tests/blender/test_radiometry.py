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

Which Blender: a point or spot light of radius R is a disk of radius R facing the shading point in
Cycles 3.x, a sphere in 4.0, and from 4.1 a sphere whose "Soft Falloff" (on by default) gives the
disk's falloff back; the reader follows the Blender it runs in (convert.light_terms), and this test
runs on each: in 5.0 both the default (disk) and Soft Falloff off (sphere), in 3.4 the disk.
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

from test_scene_reader import principled_material, render_cycles_exr

CYCLES_SAMPLES = 1024
GRID = 128  # m: the light's m x m grid for the expected value
ALBEDO = 0.8
RESOLUTION = 16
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
if "use_soft_falloff" in bpy.types.PointLight.bl_rna.properties:  # Blender 4.1+: the sphere light too
    LIGHTS["point, sphere"] = ("POINT", dict(LIGHTS["point"][1], use_soft_falloff=False))
    LIGHTS["spot, sphere"] = ("SPOT", dict(LIGHTS["spot"][1], use_soft_falloff=False))
if "normalize" in bpy.types.Light.bl_rna.properties:  # Normalize off: the power is per unit of size
    for key in ("disk", "rectangle", "point", "point, sphere", "spot", "sun"):
        if key in LIGHTS:
            LIGHTS[f"{key}, not normalized"] = (LIGHTS[key][0], dict(LIGHTS[key][1], normalize=False))


def uniform_grid(m):
    c = (np.arange(m) + 0.5) / m
    u, v = np.meshgrid(c, c)
    return np.column_stack((u.ravel(), v.ravel()))


def one_facet(scene, depsgraph, result, i, j, face):
    """Whether every point within twice Cycles' sample spread (0.005 px) of the pixel centre sees one facet.

    Cycles' sample may land on either side of a facet edge near the centre, and
    the two facets' normals differ by the mesh's angle step: such a pixel is left out.
    """
    camera = result.camera
    step = 0.01 * (camera.r - camera.l) / camera.nx
    for du, dv in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        origin = result.origin[j, i] + step * (du * camera.u + dv * camera.v)
        hit, _, _, other, _, _ = scene.ray_cast(depsgraph, Vector(origin), Vector(result.direction[j, i]))
        if not hit or other != face:
            return False
    return True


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
    pixels = render_cycles_exr(scene, os.path.join(str(tmp_path), "cycles.exr"), CYCLES_SAMPLES)
    result = trace_scene(scene)
    lights = result.reading.data.lights
    assert len(lights) == 1
    depsgraph = bpy.context.evaluated_depsgraph_get()
    uv = uniform_grid(GRID)
    n_pixels = RESOLUTION * RESOLUTION
    log_term = math.log(2.0 / (1e-3 / n_pixels))
    got, expected, noise, grid_error, widths = [], [], [], [], []
    for j, i in np.ndindex(RESOLUTION, RESOLUTION):
        hit, location, normal, face, _, _ = scene.ray_cast(depsgraph, Vector(result.origin[j, i]),
                                                           Vector(result.direction[j, i]))
        if not hit or not one_facet(scene, depsgraph, result, i, j, face):
            continue
        p, n = np.array(location, dtype=np.float64), np.array(normal, dtype=np.float64)
        points = np.broadcast_to(p, (len(uv), 3))
        l, distance, P = sample_light(lights, 0, points, uv)
        cos_p = l @ n
        if not cos_p.min() > 0.05:  # part of the light below this facet's horizon: a terminator pixel
            continue
        values = ALBEDO * P[:, 0] * cos_p
        value = values.mean()
        # The estimator's spread over the light for each density Cycles may sample it by: ours (by
        # area for an area light or a lamp's disk, by solid angle for a sun's or a sphere's cone), by
        # solid angle (Le Omega cos_p), or a sun's disk (cos^3 of the angle from its axis).
        axis = l.mean(axis=0) / np.linalg.norm(l.mean(axis=0))
        by_disk = values / (l @ axis) ** 3
        spreads = [np.ptp(values), value * np.ptp(cos_p) / cos_p.mean(), value * np.ptp(by_disk) / by_disk.mean()]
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
    # The mean over the pixels: Hoeffding over all their samples together.
    pooled = math.sqrt(np.sum(np.square(widths)) * math.log(2e3) / (2 * CYCLES_SAMPLES)) / len(got)
    mean_tolerance = pooled + grid_error.mean() + FLOAT_SLACK * expected.mean()
    report = (f"{name} (Blender {bpy.app.version_string}, {len(got)} pixels): Cycles / ours - 1: "
              f"mean of the pixels {difference.mean() / expected.mean():+.2e} (tolerance {mean_tolerance / expected.mean():.2e}), "
              f"largest pixel {np.max(np.abs(got / expected - 1)):.2e} (its tolerance, median {np.median(tolerance / expected):.2e})")
    print(report)
    assert (np.abs(difference) <= tolerance).all(), report
    assert abs(difference.mean()) <= mean_tolerance, report
