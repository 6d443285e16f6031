"""Glass against Cycles: a tinted ball in a uniform world, every path ending in the world.

Seen against a uniform world of radiance B, a pixel through the ball is B times the sum over
its paths (reflected, refracted, reflected inside, ...) of their Fresnel weights and tints, up to
the depths (Cycles: 2 glossy and 12 transmission bounces; ours: reflection_depth 2,
transmission_depth 12, the same paths). Cycles picks one path per sample, each worth at most B
(weights and tints are at most 1), so Hoeffding's inequality bounds the mean of its N samples
over the P pixels: |mean - value| <= B sqrt(ln(2 / delta) / (2 N P)), delta = 1e-3. The sphere
is a smooth-shaded 64 x 32 mesh: its normals differ from ours by less than 1e-3 rad, which moves
F (about 0.04 near normal incidence, d F / d theta <= 0.01 here) by less than 1e-5.
"""

import math
import os

import numpy as np
import pytest

from conftest import add_camera, add_uv_sphere, bpy

from raytrace_addon import trace_scene

from test_scene_reader import render_cycles_exr

SAMPLES = 1024
B = 0.8
NX = 8


def glass_ball_scene(scene, glass_bsdf):
    scene.render.resolution_x = scene.render.resolution_y = NX
    add_camera(scene, (0.0, -5.0, 0.0), (math.pi / 2, 0.0, 0.0), type="ORTHO", ortho_scale=0.4)
    ball = add_uv_sphere(scene, "Ball", radius=1.0, segments=64, rings=32)
    for polygon in ball.data.polygons:
        polygon.use_smooth = True
    material = bpy.data.materials.new("Glass")
    if material.node_tree is None:
        material.use_nodes = True
    tree = material.node_tree
    tint = (1.0, 0.5, 0.25, 1.0)
    if glass_bsdf:
        node = tree.nodes.new("ShaderNodeBsdfGlass")
        tree.links.new(node.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
        node.inputs["Color"].default_value = tint
    else:
        node = tree.nodes["Principled BSDF"]
        (node.inputs.get("Transmission Weight") or node.inputs["Transmission"]).default_value = 1.0
        node.inputs["Base Color"].default_value = tint
    node.inputs["IOR"].default_value = 1.5
    node.inputs["Roughness"].default_value = 0.0
    ball.data.materials.append(material)
    world = bpy.data.worlds.new("Uniform")
    scene.world = world
    if world.node_tree is None:
        world.use_nodes = True
    background = next(n for n in world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    background.inputs["Color"].default_value = (B, B, B, 1.0)


@pytest.mark.parametrize("glass_bsdf", [False, True], ids=["principled", "glass-bsdf"])
def test_tinted_glass_ball_matches_cycles(empty_scene, tmp_path, glass_bsdf):
    glass_ball_scene(empty_scene, glass_bsdf)
    cycles = render_cycles_exr(empty_scene, os.path.join(str(tmp_path), "glass.exr"), SAMPLES,
                               glossy_bounces=2, transmission_bounces=12)[..., :3]
    ours = trace_scene(empty_scene, reflection_depth=2, transmission_depth=12)
    assert (ours.object_index == 0).all()  # every pixel looks through the ball
    tolerance = B * math.sqrt(math.log(2e3) / (2 * SAMPLES * NX * NX)) + 1e-5
    difference = cycles.reshape(-1, 3).mean(axis=0) - ours.rgba[..., :3].reshape(-1, 3).mean(axis=0)
    print(f"{'Glass BSDF' if glass_bsdf else 'Principled'} (Blender {bpy.app.version_string}): Cycles - ours "
          f"{difference} (tolerance {tolerance:.2e})")
    assert (np.abs(difference) <= tolerance).all()
