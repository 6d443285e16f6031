"""Materials as the scene reader reads them from real node trees: the notes of what it leaves out,
what it keeps between reads (a changed material is read anew), and its shortcuts held to bpy's own
answers (inputs.get, socket.is_linked, foreach_get into int32)."""

import math

import numpy as np
import pytest

from conftest import add_camera, add_uv_sphere, bpy

import bmesh  # noqa: E402

from raytrace_addon.blender import scene as reader
from raytrace_addon.blender.scene import read_scene
from raytrace_addon.core import Settings

# Node values are float32: a colour typed as 0.3 reads back as float32(0.3).
FLOAT32 = 1e-7


def reading(scene):
    return read_scene(scene, bpy.context.evaluated_depsgraph_get())


def principled(name, base=(0.8, 0.8, 0.8)):
    material = bpy.data.materials.new(name)
    if material.node_tree is None:  # before 5.0
        material.use_nodes = True
    material.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = base + (1.0,)
    return material


def ball_with(scene, material, name="Ball", location=(0.0, 0.0, 0.0)):
    ball = add_uv_sphere(scene, name, location, segments=16, rings=8)
    ball.data.materials.append(material)
    return ball


def notes_of(read, name):
    return [note for note in read.notes if note.startswith(f"material '{name}': ")]


def emission_inputs(node):
    colour = node.inputs.get("Emission Color") or node.inputs["Emission"]
    return colour, node.inputs.get("Emission Strength")


def test_a_changed_material_is_read_anew(empty_scene):
    add_camera(empty_scene, (0.0, -10.0, 0.0), (math.pi / 2, 0.0, 0.0))
    material = principled("Paint", (0.2, 0.4, 0.6))
    ball_with(empty_scene, material)
    node = material.node_tree.nodes["Principled BSDF"]
    first = reading(empty_scene)
    np.testing.assert_allclose(first.data.materials.kd[0], (0.2, 0.4, 0.6), atol=FLOAT32)
    assert notes_of(first, "Paint") == []
    node.inputs["Base Color"].default_value = (0.9, 0.1, 0.1, 1.0)
    recoloured = reading(empty_scene)
    np.testing.assert_allclose(recoloured.data.materials.kd[0], (0.9, 0.1, 0.1), atol=FLOAT32)
    colour, strength = emission_inputs(node)
    colour.default_value = (1.0, 0.5, 0.0, 1.0)
    if strength is not None:
        strength.default_value = 2.0
    assert notes_of(reading(empty_scene), "Paint") == [
        "material 'Paint': emission is ignored (it neither shows nor lights the scene)"]
    colour.default_value = (0.0, 0.0, 0.0, 1.0)
    tree = material.node_tree
    texture = tree.nodes.new("ShaderNodeTexNoise")
    tree.links.new(texture.outputs[0], node.inputs["Roughness"])
    assert notes_of(reading(empty_scene), "Paint") == [
        "material 'Paint': Roughness is linked (a texture or node): the unlinked value is used"]
    tree.links.remove(next(link for link in tree.links if link.to_socket == node.inputs["Roughness"]))
    node.inputs["Metallic"].default_value = 1.0
    node.inputs["Roughness"].default_value = 0.25
    metal = reading(empty_scene)
    assert notes_of(metal, "Paint") == [
        "material 'Paint': rough metal (roughness 0.25): its blurred reflection is traced as a sharp mirror of "
        "(1 - roughness) its strength plus a broad highlight"]
    np.testing.assert_allclose(metal.data.materials.km[0], 0.75 * np.array((0.9, 0.1, 0.1)), atol=FLOAT32)


def test_materials_of_the_same_values_keep_their_own_names(empty_scene):
    add_camera(empty_scene, (0.0, -10.0, 0.0), (math.pi / 2, 0.0, 0.0))
    for k, name in enumerate(("Steel", "Iron")):
        material = principled(name, (0.5, 0.5, 0.5))
        node = material.node_tree.nodes["Principled BSDF"]
        node.inputs["Metallic"].default_value, node.inputs["Roughness"].default_value = 1.0, 0.5
        ball_with(empty_scene, material, name, (3.0 * k, 0.0, 0.0))
    read = reading(empty_scene)
    assert [len(notes_of(read, name)) for name in ("Steel", "Iron")] == [1, 1]
    np.testing.assert_array_equal(read.data.materials.km[0], read.data.materials.km[1])


def test_a_surface_the_tracer_does_not_model_is_named(empty_scene):
    add_camera(empty_scene, (0.0, -10.0, 0.0), (math.pi / 2, 0.0, 0.0))
    glowing = principled("Glow")  # an Emission shader in front of its Principled BSDF
    tree = glowing.node_tree
    emission = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(emission.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    ball_with(empty_scene, glowing, "Glow")
    bare = principled("Bare")  # an Emission shader alone: the viewport colour renders
    tree = bare.node_tree
    tree.nodes.remove(tree.nodes["Principled BSDF"])
    emission = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(emission.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    bare.diffuse_color = (0.1, 0.2, 0.3, 1.0)
    ball_with(empty_scene, bare, "Bare", (3.0, 0.0, 0.0))
    read = reading(empty_scene)
    assert notes_of(read, "Glow") == [
        "material 'Glow': its surface is an Emission, which the tracer does not model: its Principled BSDF is used"]
    assert notes_of(read, "Bare") == [
        "material 'Bare': its surface is an Emission, which the tracer does not model: its viewport colour is used"]
    np.testing.assert_allclose(read.data.materials.kd[1], (0.1, 0.2, 0.3), atol=FLOAT32)


def test_node_inputs_answer_as_bpy_does(empty_scene):
    """NodeInputs finds inputs by a layout per node type and links from the tree: the same sockets,
    values and linked flags as node.inputs.get(name) and socket.is_linked, node by node."""
    material = principled("Layered")
    tree = material.node_tree
    nodes = [tree.nodes["Principled BSDF"], tree.nodes.new("ShaderNodeBsdfDiffuse"),
             tree.nodes.new("ShaderNodeBsdfGlass")]
    for node, name in zip(nodes, ("Base Color", "Color", "Roughness")):
        tree.links.new(tree.nodes.new("ShaderNodeTexNoise").outputs[0], node.inputs[name])
    for node in nodes:
        inputs = reader.NodeInputs(node, tree, reader._MATERIAL_INPUTS)
        for name in reader._MATERIAL_INPUTS:
            socket = node.inputs.get(name)
            assert (inputs.socket(name) is None) == (socket is None), (node.bl_idname, name)
            if socket is not None:
                assert inputs.socket(name).as_pointer() == socket.as_pointer()
                assert inputs.is_linked(name) == socket.is_linked, (node.bl_idname, name)
        assert any(inputs.is_linked(name) for name in reader._READ_INPUTS)


def test_unsigned_index_reads_equal_int32_reads(empty_scene):
    """_read_indices (into uint32, Blender's fast path) against foreach_get into int32, on a UV sphere and
    on a mesh with an n-gon (whose triangles are read)."""
    mesh = bpy.data.meshes.new("Mixed")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=12, v_segments=6, radius=1.0)
    bmesh.ops.create_circle(bm, cap_ends=True, segments=9, radius=0.5)
    bm.to_mesh(mesh)
    bm.free()
    mesh.calc_loop_triangles()
    assert max(len(polygon.vertices) for polygon in mesh.polygons) == 9
    for collection, name, width in ((mesh.loops, "vertex_index", 1), (mesh.polygons, "loop_total", 1),
                                    (mesh.loop_triangles, "vertices", 3), (mesh.loop_triangles, "polygon_index", 1)):
        fast = reader._read_indices(collection, name, len(collection), width)
        general = reader._read(collection, name, len(collection), width, np.int32)
        assert fast.dtype == np.int32
        np.testing.assert_array_equal(fast, general, err_msg=name)


def test_material_terms_kept_between_reads_are_read_only():
    terms, _ = reader.material_from_inputs(("none",))
    with pytest.raises(ValueError):
        terms["kd"][0] = 0.5


def test_render_notes_say_notes_of_one_kind_once(empty_scene):
    """What F12, Render to Image, the panel and the command line show: one line for three rough metals."""
    add_camera(empty_scene, (0.0, -10.0, 0.0), (math.pi / 2, 0.0, 0.0))
    for k, roughness in enumerate((0.2, 0.4, 0.1)):
        material = principled(f"Metal{k}")
        node = material.node_tree.nodes["Principled BSDF"]
        node.inputs["Metallic"].default_value, node.inputs["Roughness"].default_value = 1.0, roughness
        ball_with(empty_scene, material, f"Metal{k}", (3.0 * k, 0.0, 0.0))
    read = reading(empty_scene)
    assert len(read.notes) == 3  # the reading keeps each material's own note
    (note,) = reader.render_notes(read, Settings(samples=1))
    assert note.startswith("3 materials (Metal0, Metal1, Metal2): rough metal (roughness 0.1 to 0.4): their blurred")
