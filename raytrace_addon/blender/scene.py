"""Blender scene -> the core's plain arrays: camera, spheres, materials, lights, world.

read_scene(scene, depsgraph) is the one entry point. It reads the evaluated
depsgraph (modifiers, constraints, drivers, animation at the current frame,
instances) and never writes to bpy.data. docs/scene.md explains every rule and
formula used here.
"""

from dataclasses import dataclass, field

import bpy
import numpy as np

from ..core import Camera, Lights, Materials, SceneData, Shapes
from .convert import (
    WHITE, SceneError, camera_frame, image_window, light_terms, principled_f0, projection_of, render_size,
    surface_terms,
)

# --- sphere recognition -------------------------------------------------------

# The fewest vertices of a sphere approximation: the icosahedron (Blender's ico
# sphere at 1 subdivision). A cube (8) and an octahedron (6) also have all
# vertices equidistant from their centre, with faces at 0.577 r: they are not spheres.
MIN_SPHERE_VERTICES = 12
# Faces must keep at least this fraction of the radius from the centre (d_min).
# Blender's coarsest UV sphere worth the name, 4 x 4, has 0.678; the icosahedron 0.795.
MIN_INNER_RADIUS_FRACTION = 0.5
# Vertices count as equidistant when their distances from the fitted centre
# vary by at most this times (r + |centre|). Blender's UV spheres reach a few
# float32 ulps (1e-7), but its ico sphere starts from a 5-digit vertex table
# (1.1e-5 measured at 1 subdivision); 1e-4 r is still below a pixel for any
# sphere less than 10,000 pixels across.
SPHERE_SPREAD_TOLERANCE = 1e-4
# A world matrix scales uniformly when its singular values agree to this: the
# float32 entries of matrix_world differ from a rotation by a few 1e-8.
UNIFORM_SCALE_TOLERANCE = 1e-6
# Below this ratio of smallest to largest singular value a transform is flat.
ZERO_SCALE_RATIO = 1e-12

GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES", "POINTCLOUD", "VOLUME", "GPENCIL", "GREASEPENCIL"}


@dataclass
class SceneReading:
    """What read_scene found.

    camera: core.Camera. data: core.SceneData. skipped: [(name, reason)], each
    object once. sources: per shape, a dict with "name", "object" (the original
    bpy Object), "matrix_world" (4x4 numpy), "inner_radius_fraction" (d_min).
    notes: approximations made (lights, world), as sentences.
    """

    camera: Camera
    data: SceneData
    skipped: list = field(default_factory=list)
    sources: tuple = ()
    notes: list = field(default_factory=list)


# --- camera -----------------------------------------------------------------


def read_camera(scene, depsgraph):
    """core.Camera of the scene's active camera, evaluated at the current frame."""
    camera_object = scene.camera
    if camera_object is None:
        raise SceneError(f"scene '{scene.name}' has no active camera: add one and make it active")
    if camera_object.type != "CAMERA":
        raise SceneError(f"the active camera '{camera_object.name}' is a {camera_object.type.lower()}, not a camera")
    evaluated = camera_object.evaluated_get(depsgraph) if depsgraph is not None else camera_object
    data = evaluated.data
    if data.type == "PANO":
        raise SceneError(f"camera '{camera_object.name}' is panoramic: only perspective and orthographic cameras trace")
    projection = projection_of(data.type)
    render = scene.render
    nx, ny = render_size(render.resolution_x, render.resolution_y, render.resolution_percentage)
    l, r, b, t, d = image_window(
        projection, nx, ny, (render.pixel_aspect_x, render.pixel_aspect_y), data.sensor_fit,
        data.sensor_width, data.sensor_height, data.lens, data.ortho_scale, data.shift_x, data.shift_y,
    )
    e, u, v, w, mirrored = camera_frame(np.array(evaluated.matrix_world), f"camera '{camera_object.name}'")
    if not data.clip_end > data.clip_start >= 0.0:
        raise SceneError(f"camera '{camera_object.name}' needs 0 <= clip start < clip end")
    return Camera(e, u, v, w, l, r, b, t, nx, ny, projection=projection, d=d,
                  clip_start=float(data.clip_start), clip_end=float(data.clip_end), mirrored=mirrored)


# --- spheres ----------------------------------------------------------------


@dataclass(frozen=True)
class SphereFit:
    """A mesh recognised as a sphere, in the mesh's own coordinates."""

    centre: np.ndarray
    radius: float
    inner_radius_fraction: float  # d_min: nearest triangle plane / radius


def connected_parts(n_vertices, edges):
    """Label of each vertex's connected part (the smallest vertex index in it)."""
    label = np.arange(n_vertices)
    if len(edges) == 0:
        return label
    while True:
        low = np.minimum(label[edges[:, 0]], label[edges[:, 1]])
        new = label.copy()
        np.minimum.at(new, edges[:, 0], low)
        np.minimum.at(new, edges[:, 1], low)
        new = new[new]  # pointer jumping: labels converge in O(log diameter) rounds
        if (new == label).all():
            return label
        label = new


def mesh_parts(mesh):
    """The mesh cut into connected parts: [(vertices, triangles, faces_per_edge, material_index)].

    An Array modifier or joined objects make several parts; each is judged on its own.
    """
    co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3).astype(np.float64)
    if len(mesh.polygons) and not len(mesh.loop_triangles):
        mesh.calc_loop_triangles()  # Blender 3.x computes them on demand (runtime data only)
    tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", tris)
    tris = tris.reshape(-1, 3)
    tri_material = np.empty(len(mesh.loop_triangles), dtype=np.int32)
    mesh.loop_triangles.foreach_get("material_index", tri_material)
    edges = np.empty(len(mesh.edges) * 2, dtype=np.int32)
    mesh.edges.foreach_get("vertices", edges)
    edges = edges.reshape(-1, 2)
    loop_edges = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("edge_index", loop_edges)
    faces_per_edge = np.bincount(loop_edges, minlength=len(edges))
    label = connected_parts(len(co), edges)
    parts = []
    for part in np.unique(label):
        vertex_ids = np.flatnonzero(label == part)
        local = np.full(len(co), -1)
        local[vertex_ids] = np.arange(len(vertex_ids))
        in_part = label[tris[:, 0]] == part
        materials = tri_material[in_part]
        parts.append((
            co[vertex_ids], local[tris[in_part]], faces_per_edge[label[edges[:, 0]] == part],
            int(materials[0]) if len(materials) else 0,
        ))
    return parts


def fit_sphere(vertices, triangles, faces_per_edge):
    """SphereFit of a closed mesh whose vertices lie on one sphere, else the reason it is not one.

    Centre: the least-squares sphere through the vertices (|x|^2 = 2 c.x + k is
    linear in c and k). d_min: the smallest distance of a triangle's plane from
    the centre, over the radius; the centre must lie on the inner side of all of them.
    """
    n = len(vertices)
    if n < MIN_SPHERE_VERTICES:
        return f"only {n} vertices: a sphere approximation needs at least {MIN_SPHERE_VERTICES}"
    if len(faces_per_edge) == 0 or (faces_per_edge != 2).any():
        return "the mesh is not closed (an edge without exactly two faces)"
    mean = vertices.mean(axis=0)
    x = vertices - mean
    system = np.column_stack((2.0 * x, np.ones(n)))
    solution = np.linalg.lstsq(system, np.einsum("ij,ij->i", x, x), rcond=None)[0]
    centre = mean + solution[:3]
    distance = np.linalg.norm(vertices - centre, axis=1)
    # The circumscribed sphere: the whole mesh lies inside it, as the ray-cast bounds assume.
    radius = distance.max()
    if not radius > 0.0:
        return "the mesh has no extent"
    spread = distance.max() - distance.min()
    if spread > SPHERE_SPREAD_TOLERANCE * (radius + np.linalg.norm(centre)):
        return f"not a sphere: the vertices' distances from their best centre vary by {spread / radius:.3g} of the radius"
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    length = np.linalg.norm(normal, axis=1)
    keep = length > 0.0  # zero-area triangles have no plane
    signed = np.einsum("ij,ij->i", normal[keep], a[keep] - centre) / length[keep]
    if not len(signed) or not ((signed > 0).all() or (signed < 0).all()):
        return "not a sphere: its centre is not inside the mesh"
    inner = float(np.abs(signed).min() / radius)
    if inner < MIN_INNER_RADIUS_FRACTION:
        return f"too coarse for a sphere: its faces come within {inner:.3f} r of the centre (at least {MIN_INNER_RADIUS_FRACTION} r needed)"
    return SphereFit(centre, float(radius), inner)


def shape_from_fit(fit, matrix_world):
    """(centre, 3x3 matrix) of the world-space shape, or a reason it is degenerate."""
    m = np.asarray(matrix_world, dtype=np.float64)
    linear = m[:3, :3]
    singular = np.linalg.svd(linear, compute_uv=False)
    if not np.isfinite(singular).all() or singular[-1] <= ZERO_SCALE_RATIO * max(singular[0], 1e-300):
        return "scaled to zero along an axis: nothing to render"
    centre = linear @ fit.centre + m[:3, 3]
    if singular[0] - singular[-1] <= UNIFORM_SCALE_TOLERANCE * singular[0]:
        return centre, fit.radius * float(np.mean(singular)) * np.eye(3)
    return centre, fit.radius * linear


# --- materials --------------------------------------------------------------

def _input(node, *names):
    for name in names:
        socket = node.inputs.get(name)
        if socket is not None:
            return socket
    return None


def _value(node, names, default):
    socket = _input(node, *names)
    if socket is None:
        return default
    value = socket.default_value
    return tuple(value)[:3] if hasattr(value, "__len__") else float(value)


def node_f0(node):
    """F0 of a Principled BSDF node, from the inputs of its Blender version (convert.principled_f0)."""
    level = _input(node, "Specular IOR Level")
    if level is not None:
        return principled_f0(ior=_value(node, ("IOR",), 1.5), specular_ior_level=float(level.default_value))
    return principled_f0(specular=_value(node, ("Specular",), 0.5))


def uses_nodes(block):
    """Whether a material or world renders through its node tree (always, from Blender 5.0)."""
    if block.node_tree is None:
        return False
    return bpy.app.version >= (5, 0, 0) or block.use_nodes


def _output_surface_node(tree, output_type):
    outputs = [n for n in tree.nodes if n.bl_idname == output_type]
    active = [n for n in outputs if getattr(n, "is_active_output", False)] or outputs
    for node in active:
        socket = node.inputs.get("Surface")
        if socket is not None and socket.is_linked:
            return socket.links[0].from_node
    return None


def material_terms(material):
    """(kd, ks, p, km) of a Blender material (None -> white diffuse)."""
    if material is None:
        return surface_terms(WHITE, 0.0, 1.0, 0.0)
    tree = material.node_tree if uses_nodes(material) else None
    if tree is not None:
        surface = _output_surface_node(tree, "ShaderNodeOutputMaterial")
        principled = surface if surface is not None and surface.bl_idname == "ShaderNodeBsdfPrincipled" else None
        if surface is not None and surface.bl_idname == "ShaderNodeBsdfDiffuse":
            return surface_terms(_value(surface, ("Color",), WHITE), 0.0, 1.0, 0.0)
        if principled is None:
            principled = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
        if principled is not None:
            return surface_terms(
                _value(principled, ("Base Color",), WHITE), _value(principled, ("Metallic",), 0.0),
                _value(principled, ("Roughness",), 0.5), node_f0(principled),
            )
    return surface_terms(
        tuple(material.diffuse_color)[:3], material.metallic, material.roughness,
        principled_f0(specular=material.specular_intensity),
    )


def object_material(obj, index):
    """Material `index` of an (evaluated) object: its slot, else its mesh's list, else None."""
    slots = obj.material_slots
    if index < len(slots):
        return slots[index].material
    materials = getattr(obj.data, "materials", ())
    return materials[index] if index < len(materials) else None


def fit_mesh(mesh):
    """[(SphereFit, material_index)] of every part of a mesh, or the reason it is not all spheres."""
    if len(mesh.vertices) == 0:
        return []
    fits = []
    parts = mesh_parts(mesh)
    for vertices, triangles, faces_per_edge, material_index in parts:
        fit = fit_sphere(vertices, triangles, faces_per_edge)
        if isinstance(fit, str):
            return fit if len(parts) == 1 else f"one of its {len(parts)} parts: {fit}"
        fits.append((fit, material_index))
    return fits


# --- lights and world -------------------------------------------------------

def light_entry(light, matrix_world):
    """A core light dict for a Blender light, and a note if it is approximated (convert.light_terms)."""
    colour = tuple(light.color)[:3]
    if getattr(light, "use_temperature", False):
        colour = np.array(colour) * np.array(tuple(light.temperature_color)[:3])
    spot = (light.spot_size, light.spot_blend) if light.type == "SPOT" else (None, None)
    return light_terms(light.type, colour, light.energy, getattr(light, "exposure", 0.0), matrix_world, *spot)


def world_colour(world):
    """Radiance of the world seen by a ray that misses, and a note if approximated."""
    if world is None:
        return np.zeros(3), None
    tree = world.node_tree if uses_nodes(world) else None
    if tree is None:
        return np.array(tuple(world.color)[:3], dtype=np.float64), None
    surface = _output_surface_node(tree, "ShaderNodeOutputWorld")
    if surface is None:
        return np.zeros(3), None
    if surface.bl_idname != "ShaderNodeBackground":
        return np.zeros(3), f"world shader {surface.bl_idname} is not a Background: the world is black"
    colour = np.array(_value(surface, ("Color",), (0.0, 0.0, 0.0)), dtype=np.float64)
    strength = _value(surface, ("Strength",), 1.0)
    note = None
    if surface.inputs["Color"].is_linked:
        note = "the world colour comes from a texture: its unlinked colour is used"
    return colour * strength, note


# --- visibility -------------------------------------------------------------


def render_visible_collections(view_layer):
    """Collections whose objects the view layer renders (not excluded, not hidden for render)."""
    visible = set()

    def walk(layer_collection):
        collection = layer_collection.collection
        if layer_collection.exclude or collection.hide_render:
            return
        visible.add(collection.name_full)
        for child in layer_collection.children:
            walk(child)

    walk(view_layer.layer_collection)
    return visible


def hidden_for_render(obj, visible_collections):
    """Why an original object is left out of renders, or None if it is rendered."""
    if obj.hide_render:
        return "disabled in renders"
    if not any(c.name_full in visible_collections for c in obj.users_collection):
        return "its collections are disabled in renders"
    return None


def left_out_of_renders(instance, original, visible_collections):
    """Whether a render leaves out this instance of a viewport depsgraph (which holds more).

    A plain object: by its own and its collections' render visibility. An instance:
    by the instanced object's switch and by its instancer's visibility.
    """
    if not instance.is_instance:
        return hidden_for_render(original, visible_collections) is not None
    instancer = instance.parent
    if instancer is not None and hidden_for_render(instancer.original, visible_collections):
        return True
    return original.hide_render


# --- the reader -------------------------------------------------------------


class _Collector:
    def __init__(self):
        self.centres, self.matrices, self.terms, self.sources, self.lights = [], [], [], [], []
        self.skipped = {}
        self.notes = []

    def skip(self, name, reason):
        self.skipped.setdefault(name, reason)

    def note(self, text):
        if text and text not in self.notes:
            self.notes.append(text)


def scene_depsgraph(scene, depsgraph=None):
    """The evaluated depsgraph to read `scene` through: the one given, else the context's."""
    if depsgraph is None:
        depsgraph = bpy.context.evaluated_depsgraph_get()
        if depsgraph.scene != scene:
            layer_depsgraph = scene.view_layers[0].depsgraph if len(scene.view_layers) else None
            if layer_depsgraph is None:
                raise SceneError(
                    f"scene '{scene.name}' is not the current scene and has no evaluated depsgraph: "
                    "make it the current scene, or pass its depsgraph"
                )
            depsgraph = layer_depsgraph
    if depsgraph.scene != scene:
        raise SceneError(f"the depsgraph belongs to scene '{depsgraph.scene.name}', not to '{scene.name}'")
    return depsgraph


def read_scene(scene, depsgraph=None):
    """SceneReading of `scene` through `depsgraph` (default: the context's evaluated one).

    Raises SceneError when there is no usable camera.
    """
    depsgraph = scene_depsgraph(scene, depsgraph)
    camera = read_camera(scene, depsgraph)
    out = _Collector()
    render_depsgraph = getattr(depsgraph, "mode", "VIEWPORT") == "RENDER"
    visible_collections = render_visible_collections(depsgraph.view_layer)
    fits = {}
    terms = {}  # material pointer (0: none) -> (kd, ks, p, km): spheres often share materials
    seen = set()
    for instance in depsgraph.object_instances:
        obj = instance.object
        original = obj.original
        name = obj.name
        seen.add(original.name_full)
        if obj.type not in GEOMETRY_TYPES and obj.type != "LIGHT":
            continue
        if not instance.show_self:
            continue
        if not render_depsgraph and left_out_of_renders(instance, original, visible_collections):
            continue
        matrix = np.array(instance.matrix_world, dtype=np.float64)
        if obj.type == "LIGHT":
            entry, note = light_entry(obj.data, matrix)
            out.note(note and f"{name}: {note}")
            if entry is not None:
                out.lights.append(entry)
            continue
        if getattr(obj, "is_holdout", False):
            out.skip(name, "a holdout: the tracer has no holdouts")
            continue
        if not getattr(obj, "visible_camera", True):
            out.skip(name, "invisible to camera rays")
            continue
        if obj.type != "MESH":
            out.skip(name, f"a {obj.type.lower()} object, not a mesh")
            continue
        mesh = obj.data
        # Instanced geometry can be temporary: its address alone could be reused.
        key = (mesh.as_pointer(), mesh.name, len(mesh.vertices), len(mesh.polygons))
        if key not in fits:
            fits[key] = fit_mesh(mesh)
        if isinstance(fits[key], str):
            out.skip(name, fits[key])
            continue
        for fit, material_index in fits[key]:
            shape = shape_from_fit(fit, matrix)
            if isinstance(shape, str):
                out.skip(name, shape)
                break
            out.centres.append(shape[0])
            out.matrices.append(shape[1])
            material = object_material(obj, material_index)
            pointer = 0 if material is None else material.as_pointer()
            if pointer not in terms:
                terms[pointer] = material_terms(material)
            out.terms.append(terms[pointer])
            out.sources.append({
                "name": name, "object": original, "matrix_world": matrix,
                "inner_radius_fraction": fit.inner_radius_fraction,
            })
    if not render_depsgraph:
        # Objects hidden in the viewport are not in a viewport depsgraph, yet renders show them.
        for obj in scene.objects:
            if obj.name_full in seen or (obj.type not in GEOMETRY_TYPES and obj.type != "LIGHT"):
                continue
            if hidden_for_render(obj, visible_collections) is None and obj.visible_get() is False:
                out.skip(obj.name, "hidden in the viewport, so absent from this (viewport) depsgraph")
    return _reading(scene, camera, out)


def _reading(scene, camera, out):
    n = len(out.centres)
    shapes = Shapes(np.reshape(out.centres, (n, 3)), np.reshape(out.matrices, (n, 3, 3)))
    if n:
        kd, ks, p, km = (np.array(column, dtype=np.float64) for column in zip(*out.terms))
    else:
        kd, ks, p, km = np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3))
    background, note = world_colour(scene.world)
    out.note(note)
    data = SceneData(
        shapes, Materials(kd, ks, p, km), Lights.from_list(out.lights),
        ambient=background, background=background, names=tuple(s["name"] for s in out.sources),
    )
    return SceneReading(camera, data, list(out.skipped.items()), tuple(out.sources), out.notes)
