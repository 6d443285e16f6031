"""The built-in demo scene as a real Blender scene, built from core.demo's numbers.

build_demo_scene(nx, ny) makes a new empty file holding core.demo's spheres
(64 x 32 UV sphere meshes), camera, lights and world, with every Blender value
chosen so that the scene reader (docs/scene.md) gives back core.demo's numbers:
core.demo stays the one place they are written down.
"""

import bpy
import bmesh  # after bpy: the bpy module provides bmesh only once imported
import numpy as np
from mathutils import Matrix, Vector

from ..core.demo import demo_camera, demo_scene
from ..core.shading import POINT, SUN
from .convert import light_strength, principled_parameters

# Fine enough that the mesh stays within 0.24 % of the analytic sphere (1 - d_min, facts.md),
# which keeps verify's silhouette band thin.
SEGMENTS, RINGS = 64, 32
def principled_material(name, kd, ks, p, km):
    """A node material whose Principled BSDF the scene reader reads as kd, ks, p, km."""
    base, metallic, roughness, f0 = principled_parameters(kd, ks, p, km)
    material = bpy.data.materials.new(name)
    if material.node_tree is None:  # before Blender 5.0 a new material has no nodes
        material.use_nodes = True
    material.diffuse_color = (*base, 1.0)  # the viewport's solid colour
    node = next(n for n in material.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
    node.inputs["Base Color"].default_value = (*base, 1.0)
    node.inputs["Metallic"].default_value = metallic
    node.inputs["Roughness"].default_value = roughness
    level = node.inputs.get("Specular IOR Level")
    if level is None:  # Blender 3.x: F0 = 0.08 Specular
        node.inputs["Specular"].default_value = f0 / 0.08
    else:  # 4.x and 5.0: F0 = ((IOR - 1) / (IOR + 1))^2 2 level
        ior = node.inputs["IOR"].default_value
        level.default_value = f0 / (2.0 * ((ior - 1.0) / (ior + 1.0)) ** 2)
    return material


def sphere_mesh(name):
    """A smooth-shaded unit UV sphere, as Add > Mesh > UV Sphere makes it."""
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=SEGMENTS, v_segments=RINGS, radius=1.0)
    for face in bm.faces:
        face.smooth = True
    bm.to_mesh(mesh)
    bm.free()
    return mesh


def affine(linear, origin):
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = linear, origin
    return Matrix(matrix.tolist())


def add_object(scene, name, data, matrix):
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    obj.matrix_world = matrix
    return obj


def add_camera(scene, camera, data):
    """A Blender camera with the core camera's e, u, v, w and d.

    core.demo's window (centred, r - l = 1, t - b = ny / nx) is Blender's
    horizontally fitted one at d = lens / sensor width (docs/scene.md, 'Camera').
    Clipping spans every shape, so no ray is clipped (core.demo clips nothing).
    """
    cam = bpy.data.cameras.new("Camera")
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width = 36.0
    cam.lens = camera.d * cam.sensor_width
    reach = np.linalg.norm(data.shapes.centre - camera.e, axis=1)
    extent = np.linalg.norm(data.shapes.matrix, ord=2, axis=(1, 2))  # the longest semi-axis
    cam.clip_start = 0.5 * float((reach - extent).min())
    cam.clip_end = float((reach + extent).max())
    obj = add_object(scene, "Camera", cam, affine(camera.basis(), camera.e))
    scene.camera = obj
    return obj


def add_light(scene, name, lights, k):
    """A sun or point light whose colour x power is the core light's P (docs/scene.md, 'Lights')."""
    kind = {SUN: "SUN", POINT: "POINT"}.get(lights.kind[k])
    if kind is None:
        raise ValueError(f"light {name}: the demo builder makes suns and point lights only")
    colour, energy = light_strength(lights.P[k], kind)
    light = bpy.data.lights.new(name, kind)
    light.energy, light.color = energy, colour
    if kind == "SUN":
        light.angle = 0.0  # a parallel light, as the core's sun
        # A sun shines along its -z.
        rotation = Vector(-lights.direction[k]).to_track_quat("Z", "Y").to_matrix()
        matrix = affine(np.array(rotation), (0.0, 0.0, 0.0))
    else:
        light.shadow_soft_size = 0.0  # a point source, as the core's
        matrix = affine(np.eye(3), lights.position[k])
    return add_object(scene, name, light, matrix)


def set_world(scene, colour):
    """A world whose Background colour is both what missing rays see and the ambient Ia."""
    world = bpy.data.worlds.new("World")
    if world.node_tree is None:  # before Blender 5.0 a new world has no nodes
        world.use_nodes = True
    background = next(n for n in world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    background.inputs["Color"].default_value = (*colour, 1.0)
    background.inputs["Strength"].default_value = 1.0
    world.color = colour  # the viewport's
    scene.world = world


def build_demo_scene(nx=640, ny=360):
    """core.demo's scene in a new empty file (the current one is replaced); returns the scene.

    Raises ValueError when core.demo holds something a Blender scene cannot say
    (an ambient Ia other than the background, a material no Principled BSDF has).
    """
    data = demo_scene()
    camera = demo_camera(nx, ny)
    if not np.array_equal(data.ambient, data.background):
        raise ValueError("a Blender world is both the ambient Ia and the background: core.demo must use one colour")
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    render = scene.render
    render.resolution_x, render.resolution_y, render.resolution_percentage = nx, ny, 100
    add_camera(scene, camera, data)
    materials = data.materials
    for k, name in enumerate(data.names):
        mesh = sphere_mesh(name)
        mesh.materials.append(principled_material(
            name, materials.kd[k], materials.ks[k], materials.p[k], materials.km[k]))
        add_object(scene, name, mesh, affine(data.shapes.matrix[k], data.shapes.centre[k]))
    for k in range(len(data.lights)):
        add_light(scene, "Sun" if data.lights.kind[k] == SUN else "Point", data.lights, k)
    set_world(scene, tuple(data.background))
    return scene
