"""The scene reader on glass, metal and shadow switches in a real Blender (3.4 and 5.0 input names)."""

import math

import numpy as np
import pytest

from conftest import add_camera, add_light, add_uv_sphere, bpy

from raytrace_addon import trace_scene
from raytrace_addon.blender.scene import read_scene, render_notes
from raytrace_addon.core import Settings

from test_scene_reader import principled_material

EPS32 = float(np.finfo(np.float32).eps)


def reading(scene):
    return read_scene(scene, bpy.context.evaluated_depsgraph_get())


def transmission_input(node):
    return node.inputs.get("Transmission Weight") or node.inputs["Transmission"]  # 4.x+ / 3.x


def glass_material(name, base=(1.0, 1.0, 1.0), ior=1.5, transmission=1.0, roughness=0.0):
    material = principled_material(name, base, roughness=roughness)
    node = material.node_tree.nodes["Principled BSDF"]
    transmission_input(node).default_value = transmission
    node.inputs["IOR"].default_value = ior
    return material


def glass_bsdf(name, colour=(0.9, 0.8, 0.7), ior=1.33, roughness=0.0):
    material = principled_material(name, (1.0, 1.0, 1.0))
    tree = material.node_tree
    glass = tree.nodes.new("ShaderNodeBsdfGlass")
    glass.inputs["Color"].default_value = colour + (1.0,)
    glass.inputs["IOR"].default_value = ior
    glass.inputs["Roughness"].default_value = roughness
    tree.links.new(glass.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    return material


def scene_with(empty_scene, *materials):
    add_camera(empty_scene, (0.0, -10.0, 0.0), (math.pi / 2, 0.0, 0.0))
    for k, material in enumerate(materials):
        ball = add_uv_sphere(empty_scene, f"Ball{k}", (3.0 * k, 0.0, 0.0))
        ball.data.materials.append(material)
    return reading(empty_scene)


def test_principled_transmission_and_ior_make_glass(empty_scene):
    read = scene_with(empty_scene, glass_material("Glass", (0.8, 0.9, 1.0), ior=1.45),
                      glass_material("Half", transmission=0.5), principled_material("Metal", (0.9, 0.6, 0.2), metallic=1.0,
                                                                                     roughness=0.0))
    m = read.data.materials
    np.testing.assert_allclose(m.transmission, [1.0, 0.5, 0.0], atol=EPS32)
    assert m.ior[0] == pytest.approx(1.45, rel=EPS32)
    tint = np.array((0.8, 0.9, 1.0))  # through two interfaces: the base colour (4.x+), its square (3.x)
    np.testing.assert_allclose(m.kt[0], tint if bpy.app.version < (4, 0, 0) else np.sqrt(tint), rtol=EPS32)
    np.testing.assert_allclose(m.kd[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(m.kd[1], 0.5, rtol=4 * EPS32)  # half the white base stays diffuse
    # The metal: a mirror tinted by its base colour (roughness 0), no diffuse, no glass.
    np.testing.assert_allclose(m.km[2], (0.9, 0.6, 0.2), rtol=EPS32)
    np.testing.assert_allclose(m.kd[2], 0.0, atol=1e-12)
    assert not any("Glass" in note for note in read.notes)  # smooth glass is modelled: no note


def test_glass_bsdf_and_rough_glass_note(empty_scene):
    read = scene_with(empty_scene, glass_bsdf("Water", roughness=0.25))
    m = read.data.materials
    assert m.transmission[0] == 1.0 and m.ior[0] == pytest.approx(1.33, rel=EPS32)
    np.testing.assert_allclose(m.kr[0], (0.9, 0.8, 0.7), rtol=EPS32)
    np.testing.assert_allclose(m.kt[0], (0.9, 0.8, 0.7), rtol=EPS32)
    assert any("Water" in note and "rough glass" in note for note in read.notes)


def test_shadow_switches(empty_scene):
    add_camera(empty_scene, (0.0, -10.0, 0.0), (math.pi / 2, 0.0, 0.0))
    add_uv_sphere(empty_scene, "Caster", (0.0, 0.0, 0.0))
    add_uv_sphere(empty_scene, "Ghost", (3.0, 0.0, 0.0)).visible_shadow = False
    on = add_light(empty_scene, "POINT", "On", (0.0, 0.0, 5.0), energy=10.0)
    off = add_light(empty_scene, "POINT", "Off", (0.0, 0.0, 5.0), energy=10.0)
    if hasattr(off.data.cycles, "cast_shadow"):  # Cycles' switch before 4.0
        off.data.cycles.cast_shadow = False
    else:
        off.data.use_shadow = False
    data = reading(empty_scene).data
    assert list(data.casts_shadow) == [True, False]
    assert list(data.lights.casts_shadow) == [True, False]
    assert data.lights.casts_shadow[0] == on.data.use_shadow


def test_a_glass_ball_refracts_what_is_behind_it(empty_scene):
    """A red ball behind a glass ball, seen through it: the glass pixels take the red ball's colour (by
    the lens, from another place of it) and the background; never the white of an opaque ball."""
    empty_scene.render.resolution_x = empty_scene.render.resolution_y = 24
    add_camera(empty_scene, (0.0, -10.0, 0.0), (math.pi / 2, 0.0, 0.0), type="ORTHO", ortho_scale=2.4)
    add_uv_sphere(empty_scene, "Glass", (0.0, 0.0, 0.0)).data.materials.append(glass_material("Glass"))
    red = add_uv_sphere(empty_scene, "Red", (0.0, 6.0, 0.0), radius=3.0)
    red.data.materials.append(principled_material("Red", (1.0, 0.0, 0.0)))
    world = bpy.data.worlds.new("Grey")
    empty_scene.world = world
    if world.node_tree is None:
        world.use_nodes = True
    background = next(n for n in world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    background.inputs["Color"].default_value = (0.1, 0.1, 0.1, 1.0)
    result = trace_scene(empty_scene, samples=1)
    glass = result.object_index == 0
    assert glass.sum() > 100
    rgb = result.rgba[..., :3][glass]
    assert (rgb[:, 0] > 5 * rgb[:, 1]).mean() > 0.5  # most see the red ball through the glass
    assert render_notes(result.reading, Settings(samples=1)) == []
