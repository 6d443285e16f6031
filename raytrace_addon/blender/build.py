"""Blender scenes from core objects: the one builder of the demo, the practice problems,
the benchmark and the tests' scenes.

build_scene(camera, data) turns a core Camera and SceneData into a real Blender scene:
a camera, one UV-sphere object per shape (unit meshes shared by every object of the same
resolution, each object's matrix the shape's M and centre), Principled BSDF materials, sun,
point and spot lights, and a world. Every Blender value is chosen so that the scene reader
(docs/scene.md) gives back the core numbers, to Blender's float32 storage: the reader's
rules inverted (bridge/convert.py keeps both directions), so the core objects stay the
one place a scene's numbers are written.
"""

import math
from types import SimpleNamespace

import bpy
import bmesh  # noqa: I001  (bmesh exists only once bpy is imported)
import numpy as np
from mathutils import Matrix, Vector

from ..core.shading import POINT, SPOT, SUN
from ..bridge.convert import camera_settings, frame_matrix, glass_parameters, light_strength, principled_parameters

# Fine enough that the mesh stays within 0.24 % of the analytic sphere (1 - d_min, docs/scene.md),
# which keeps verify's silhouette band thin.
SEGMENTS, RINGS = 64, 32
# Blender's smallest clip_start, and the far clip when nothing bounds the scene.
MIN_CLIP_START, DEFAULT_CLIP_END = 1e-6, 1e6


# --- materials ----------------------------------------------------------------

def principled_material(name, materials, k):
    """A node material whose Principled BSDF the scene reader reads as materials' terms of shape k.

    Glass (transmission > 0) sets Transmission (Weight) and IOR, its tint the base colour
    (convert.glass_parameters, for the running Blender); an opaque surface inverts kd, ks, p, km
    (convert.principled_parameters).
    """
    m = materials
    if m.transmission[k] > 0.0:
        base, metallic, roughness, f0, transmission, ior = glass_parameters(
            m.kd[k], m.ks[k], m.p[k], m.km[k], m.transmission[k], m.ior[k], m.kt[k], m.kr[k], bpy.app.version)
    else:
        base, metallic, roughness, f0 = principled_parameters(m.kd[k], m.ks[k], m.p[k], m.km[k])
        transmission, ior = 0.0, 1.5
    material = bpy.data.materials.new(name)
    if material.node_tree is None:  # before Blender 5.0 a new material has no nodes
        material.use_nodes = True
    material.diffuse_color = (*base, 1.0)  # the viewport's solid colour
    node = next(n for n in material.node_tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled")
    node.inputs["Base Color"].default_value = (*base, 1.0)
    node.inputs["Metallic"].default_value = metallic
    node.inputs["Roughness"].default_value = roughness
    node.inputs["IOR"].default_value = ior
    # Transmission Weight from Blender 4.0, Transmission before.
    (node.inputs.get("Transmission Weight") or node.inputs["Transmission"]).default_value = transmission
    level = node.inputs.get("Specular IOR Level")
    if level is None:  # Blender 3.x: F0 = 0.08 Specular
        node.inputs["Specular"].default_value = f0 / 0.08
    else:  # 4.x and 5.0: F0 = ((IOR - 1) / (IOR + 1))^2 2 level
        level.default_value = f0 / (2.0 * ((ior - 1.0) / (ior + 1.0)) ** 2)
    return material


# --- objects --------------------------------------------------------------------

def uv_sphere_mesh(name, segments=SEGMENTS, rings=RINGS, radius=1.0, smooth=True):
    """A UV sphere mesh, as Add > Mesh > UV Sphere makes it (Blender's own generator)."""
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=segments, v_segments=rings, radius=radius)
    for face in bm.faces:
        face.smooth = smooth
    bm.to_mesh(mesh)
    bm.free()
    return mesh


def affine(linear, origin):
    """The 4x4 world matrix with linear part `linear` (3x3) and translation `origin`."""
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = linear, origin
    return Matrix(matrix.tolist())


def add_object(scene, name, data, matrix=None):
    """A new object of `data` linked into the scene's master collection."""
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    if matrix is not None:
        obj.matrix_world = matrix
    return obj


# --- camera ---------------------------------------------------------------------

def clip_range(camera, shapes):
    """Blender's clip_start and clip_end for the camera: its own where it clips, else
    a range that leaves every shape whole (half the nearest surface's depth along -w, the
    farthest surface), since a core camera without clipping shows everything. Depth, not
    distance: Blender clips by depth, and a wide-angle pixel meets a sphere at a depth
    well below its distance."""
    reach = np.linalg.norm(shapes.centre - camera.e, axis=1)
    near, far = (shapes.centre - camera.e) @ -camera.w - shapes.radius, reach + shapes.radius
    start = camera.clip_start
    if start <= 0.0:
        start = 0.5 * float(near.min()) if len(near) and near.min() > 0.0 else MIN_CLIP_START
    end = camera.clip_end
    if not np.isfinite(end):
        end = float(far.max()) if len(far) else DEFAULT_CLIP_END
    return max(start, MIN_CLIP_START), end


def add_camera(scene, camera, shapes, name="Camera"):
    """The scene's active camera: the core camera's e, u, v, w, window, raster and clipping."""
    data = bpy.data.cameras.new(name)
    settings, (nx, ny), (aspect_x, aspect_y) = camera_settings(camera)
    for key, value in settings.items():
        setattr(data, key, value)
    data.clip_start, data.clip_end = clip_range(camera, shapes)
    render = scene.render
    render.resolution_x, render.resolution_y, render.resolution_percentage = nx, ny, 100
    render.pixel_aspect_x, render.pixel_aspect_y = aspect_x, aspect_y
    obj = add_object(scene, name, data, Matrix(frame_matrix(camera).tolist()))
    scene.camera = obj
    return obj


# --- lights and world -------------------------------------------------------------

def add_light(scene, lights, k, name=None):
    """A sun, point or spot light whose colour x power x the reader's factor is the core light's P."""
    kind = {SUN: "SUN", POINT: "POINT", SPOT: "SPOT"}[int(lights.kind[k])]
    name = name or kind.capitalize()
    colour, energy = light_strength(lights.P[k], kind)
    if not energy > 0.0:
        raise ValueError(f"light {name}: a Blender light needs a positive colour and power, P is {lights.P[k]}")
    light = bpy.data.lights.new(name, kind)
    light.color, light.energy = colour, energy
    if kind == "SUN":
        light.angle = 0.0  # a parallel light, as the core's sun
    else:
        light.shadow_soft_size = 0.0  # a point source, as the core's
    if kind == "SPOT":
        light.spot_size = 2.0 * math.acos(float(lights.spot_cos[k]))
        light.spot_blend = float(lights.spot_blend[k])
    obj = add_object(scene, name, light)
    obj.location = tuple(lights.position[k])
    if kind != "POINT":
        # A sun or spot shines along its local -z.
        obj.rotation_euler = Vector(tuple(lights.direction[k])).to_track_quat("-Z", "Y").to_euler()
    return obj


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
    return world


# --- the whole scene --------------------------------------------------------------

def new_file(factory=False):
    """Replace the open file with an empty one; returns its scene.

    factory: Blender's factory startup (render settings as shipped, whatever the
    user's startup file says), for measurements; add-ons stay enabled either way.
    """
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=factory)
    return bpy.context.scene


def add_spheres(scene, data, segments=SEGMENTS, rings=RINGS):
    """One object per shape of data, named data.names, with its material.

    segments, rings: an int for every sphere, or one per sphere; every sphere of one
    resolution shares one unit UV-sphere mesh (the reader fits it once), and the object's
    matrix is the shape's M and centre. Shapes with the same material terms share one
    material, linked to the object.
    """
    n = len(data.shapes)
    segments, rings = np.broadcast_to(segments, n), np.broadcast_to(rings, n)
    m = data.materials
    fields = [np.asarray(value) for value in vars(m).values()]  # every term the tracer's Materials has
    meshes, materials, objects = {}, {}, []
    for k, name in enumerate(data.names[:n]):
        resolution = (int(segments[k]), int(rings[k]))
        if resolution not in meshes:
            meshes[resolution] = uv_sphere_mesh("UV sphere {}x{}".format(*resolution), *resolution)
            meshes[resolution].materials.append(None)  # one slot, filled per object
        terms = tuple(np.ravel(field[k]).tobytes() for field in fields)
        if terms not in materials:
            materials[terms] = principled_material(name, m, k)
        obj = add_object(scene, name, meshes[resolution], affine(data.shapes.matrix[k], data.shapes.centre[k]))
        slot = obj.material_slots[0]
        slot.link = "OBJECT"
        slot.material = materials[terms]
        objects.append(obj)
    return objects


def solid_mesh(name, triangles):
    """A mesh of a solid's triangles (T, 3, 3), their shared corners welded, so that its faces join
    at edges as the solid's do (the reader then finds the same flat or convex shape)."""
    corners, corner_vert = np.unique(np.asarray(triangles, dtype=np.float32).reshape(-1, 3), axis=0,
                                     return_inverse=True)
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(corners.tolist(), [], np.asarray(corner_vert).reshape(-1, 3).tolist())
    mesh.update()
    return mesh


def add_solids(scene, data):
    """One object per flat or convex solid of data (world-space meshes), named and coloured as add_spheres
    names and colours the spheres."""
    n, objects = len(data.shapes), []
    for s in range(len(data.solids)):
        name = data.names[n + s]
        mesh = solid_mesh(name, data.solids.triangles_of(s))
        mesh.materials.append(principled_material(name, data.materials, n + s))
        objects.append(add_object(scene, name, mesh))
    return objects


def build_scene(camera, data, scene=None, segments=SEGMENTS, rings=RINGS, factory=False):
    """The core camera and scene as a Blender scene; returns it.

    scene: an empty scene to fill, else the open file is replaced by a new empty one.
    Raises ValueError for what a Blender scene cannot say: an ambient Ia other than the
    background (a Blender world is both), a material no Principled BSDF has, a dark light.
    """
    if not np.array_equal(data.ambient, data.background):
        raise ValueError("a Blender world is both the ambient Ia and the background: the scene must use one colour")
    if scene is None:
        scene = new_file(factory)
    centres, radii = data.bounding_spheres()  # the clip range reaches the solids too
    add_camera(scene, camera, SimpleNamespace(centre=centres, radius=radii))
    add_spheres(scene, data, segments, rings)
    add_solids(scene, data)
    for k in range(len(data.lights)):
        add_light(scene, data.lights, k)
    set_world(scene, tuple(data.background))
    bpy.context.view_layer.update()
    return scene
