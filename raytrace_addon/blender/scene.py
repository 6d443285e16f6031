"""Blender scene -> the core's plain arrays: camera, spheres, materials, lights, world.

read_scene(scene, depsgraph) is the one entry point. It reads the evaluated
depsgraph (modifiers, constraints, drivers, animation at the current frame,
instances) and never writes to bpy.data. docs/scene.md explains every rule and
formula used here.
"""

import math
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..core import Camera, Lights, Materials, SceneData, Shapes
from .convert import (
    WHITE, SceneError, camera_frame, glass_terms, image_window, light_terms, material_notes, principled_f0,
    projection_of, render_size, surface_terms,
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
    notes: one line per feature of the scene the tracer ignores or approximates
    (materials, lights, world, visibility); render_notes adds those of the settings.
    light_names: the object name of each light in data.lights.
    """

    camera: Camera
    data: SceneData
    skipped: list = field(default_factory=list)
    sources: tuple = ()
    notes: list = field(default_factory=list)
    light_names: tuple = ()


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


# Inputs whose value the tracer reads: linked to a texture or node, only the unlinked value is used.
_READ_INPUTS = ("Base Color", "Metallic", "Roughness", "IOR", "Transmission", "Transmission Weight", "Color",
                "Specular", "Specular IOR Level")
# Inputs of features the tracer leaves out (material_notes says which are in use).
_NOTED_INPUTS = ("Emission", "Emission Color", "Emission Strength", "Subsurface", "Subsurface Weight",
                 "Clearcoat", "Coat Weight", "Sheen", "Sheen Weight", "Alpha", "Anisotropic", "Transmission Roughness")


def _noted_values(node):
    values = {}
    for name in _NOTED_INPUTS:
        socket = node.inputs.get(name)
        if socket is not None:
            values[name] = _value(node, (name,), 0.0)
    values["linked"] = [name for name in _READ_INPUTS if (s := node.inputs.get(name)) is not None and s.is_linked]
    return values


def _opaque(terms):
    kd, ks, p, km = terms
    return {"kd": kd, "ks": ks, "p": p, "km": km, "transmission": 0.0, "ior": 1.5, "kt": WHITE, "kr": WHITE}


def material_terms(material):
    """(terms, notes) of a Blender material: the core's Materials fields as a dict (None -> white
    diffuse), and one line per feature it has that the tracer ignores or approximates."""
    if material is None:
        return _opaque(surface_terms(WHITE, 0.0, 1.0, 0.0)), []
    name = material.name
    tree = material.node_tree if uses_nodes(material) else None
    if tree is not None:
        surface = _output_surface_node(tree, "ShaderNodeOutputMaterial")
        kind = None if surface is None else surface.bl_idname
        if kind == "ShaderNodeBsdfDiffuse":
            return _opaque(surface_terms(_value(surface, ("Color",), WHITE), 0.0, 1.0, 0.0)), \
                material_notes(name, _noted_values(surface))
        if kind in ("ShaderNodeBsdfGlass", "ShaderNodeBsdfRefraction"):
            colour, roughness = _value(surface, ("Color",), WHITE), _value(surface, ("Roughness",), 0.0)
            values = dict(_noted_values(surface), transmission=1.0, Roughness=roughness)
            if kind == "ShaderNodeBsdfRefraction":
                values["node"] = "a Refraction BSDF is traced as a Glass BSDF (its Fresnel reflection added)"
            return glass_terms(colour, 0.0, roughness, 0.0, 1.0, _value(surface, ("IOR",), 1.5), tint_reflection=True), \
                material_notes(name, values)
        principled = surface if kind == "ShaderNodeBsdfPrincipled" else None
        notes = []
        if principled is None:
            principled = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
            if surface is not None:
                what = "its Principled BSDF" if principled is not None else "its viewport colour"
                notes = [f"material '{name}': its surface is a {surface.bl_label}, which the tracer "
                         f"does not model: {what} is used"]
        if principled is not None:
            transmission = _value(principled, ("Transmission Weight", "Transmission"), 0.0)
            roughness = _value(principled, ("Roughness",), 0.5)
            values = dict(_noted_values(principled), transmission=transmission, Roughness=roughness)
            terms = glass_terms(
                _value(principled, ("Base Color",), WHITE), _value(principled, ("Metallic",), 0.0),
                roughness, node_f0(principled), transmission, _value(principled, ("IOR",), 1.5),
            )
            return terms, notes + material_notes(name, values)
    return _opaque(surface_terms(
        tuple(material.diffuse_color)[:3], material.metallic, material.roughness,
        principled_f0(specular=material.specular_intensity),
    )), []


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
    """A core light dict for a Blender light, and notes on what is approximated (convert.light_terms)."""
    colour = tuple(light.color)[:3]
    if getattr(light, "use_temperature", False):
        colour = np.array(colour) * np.array(tuple(light.temperature_color)[:3])
    spot = (light.spot_size, light.spot_blend) if light.type == "SPOT" else (None, None)
    # Cycles' shadow switch: light.cycles.cast_shadow before 4.0, light.use_shadow from 4.0.
    cycles = getattr(light, "cycles", None)
    casts_shadow = getattr(cycles, "cast_shadow", None)
    if casts_shadow is None:
        casts_shadow = getattr(light, "use_shadow", True)
    return light_terms(
        light.type, colour, light.energy, getattr(light, "exposure", 0.0), matrix_world, *spot,
        shape=getattr(light, "shape", "SQUARE"), size=getattr(light, "size", 0.0), size_y=getattr(light, "size_y", 0.0),
        angle=getattr(light, "angle", 0.0) if light.type == "SUN" else 0.0,
        radius=getattr(light, "shadow_soft_size", 0.0) if light.type in ("POINT", "SPOT") else 0.0,
        casts_shadow=bool(casts_shadow), spread=getattr(light, "spread", math.pi),
        soft_falloff=getattr(light, "use_soft_falloff", None), blender_version=bpy.app.version,
    )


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
        self.casts_shadow, self.light_names = [], []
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
            entry, notes = light_entry(obj.data, matrix)
            for note in notes:
                out.note(f"light '{name}': {note}")
            if entry is not None:
                out.lights.append(entry)
                out.light_names.append(name)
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
                terms[pointer], notes = material_terms(material)
                for note in notes:
                    out.note(note)
            out.terms.append(terms[pointer])
            out.casts_shadow.append(bool(getattr(obj, "visible_shadow", True)))
            for ray_kind in ("glossy", "transmission"):
                if not getattr(obj, f"visible_{ray_kind}", True):
                    out.note(f"object '{name}': Blender hides it from {ray_kind} rays; "
                             "the tracer's reflected and refracted rays still see it")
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


MATERIAL_FIELDS = ("kd", "ks", "p", "km", "transmission", "ior", "kt", "kr")


def _reading(scene, camera, out):
    n = len(out.centres)
    shapes = Shapes(np.reshape(out.centres, (n, 3)), np.reshape(out.matrices, (n, 3, 3)))
    if n:
        materials = Materials(**{key: np.array([t[key] for t in out.terms], dtype=np.float64) for key in MATERIAL_FIELDS})
    else:
        materials = Materials(np.zeros((0, 3)))
    background, note = world_colour(scene.world)
    out.note(note)
    data = SceneData(
        shapes, materials, Lights.from_list(out.lights),
        ambient=background, background=background, names=tuple(s["name"] for s in out.sources),
        casts_shadow=np.array(out.casts_shadow, dtype=bool),
    )
    return SceneReading(camera, data, list(out.skipped.items()), tuple(out.sources), out.notes,
                        tuple(out.light_names))


def render_notes(reading, settings):
    """The reading's notes and those that depend on the settings: one line per scene feature
    the tracer ignores or approximates in this render."""
    notes = list(reading.notes)
    lights = reading.data.lights
    if settings.samples == 1:
        for index, name in enumerate(reading.light_names):
            if lights.is_soft(index):
                notes.append(f"light '{name}': at 1 sample a pixel sees only the light's centre, so its "
                             "shadows are hard; 2 x 2 samples or more sample its shape, angle or radius")
    if not settings.shadows and len(lights):
        notes.append("shadows are off in the settings")
    return notes
