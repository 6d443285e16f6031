"""Blender scene -> the core's plain arrays: camera, spheres, materials, lights, world.

read_scene(scene, depsgraph) is the one entry point. It reads the evaluated
depsgraph (modifiers, constraints, drivers, animation at the current frame,
instances) and never writes to bpy.data. docs/scene.md explains every rule and
formula used here.
"""

import functools
import math
import os
from collections import OrderedDict
from dataclasses import dataclass, field

import bpy
import mathutils
import numpy as np

from ..core import Camera, Lights, Materials, SceneData, Shapes
from ..bridge.convert import (
    WHITE, SceneError, camera_frame, glass_terms, image_window, light_terms, material_note_texts, principled_f0,
    projection_of, render_size, summarised_notes, surface_terms,
)
from ..core.face_materials import FaceMaterials
from ..core.solid_materials import solid_face_materials
from ..core.solids import KIND_NAMES, Solids
from ..bridge.fitting import MeshArrays, NotASphere, fit_meshes, world_shapes
from ..bridge.solid_fitting import SKIPPED, NotASolid, SolidFits, decide_solid, world_part

GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "CURVES", "POINTCLOUD", "VOLUME", "GPENCIL", "GREASEPENCIL"}


@dataclass
class SceneReading:
    """What read_scene found.

    camera: core.Camera. data: core.SceneData. skipped: [(name, reason)], each
    object once. sources: per shape, a dict with "name", "object" (the original
    bpy Object), "matrix_world" (4x4 numpy), "inner_radius_fraction" (d_min),
    "outer_radius_fraction" (farthest vertex / radius) and "faces" (the indices
    of the evaluated mesh's faces that make this shape's part).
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


def _matrix_has_buffer():
    try:
        memoryview(mathutils.Matrix())
    except TypeError:
        return False
    return True


MATRIX_HAS_BUFFER = _matrix_has_buffer()


def matrix_array(matrix):
    """A mathutils Matrix as a float64 array, as np.array(matrix) gives it. Blender 3.4's Matrix has no
    buffer interface, and numpy reads it number by number: 9.5 us a 4 x 4 matrix, against 2.4 us by
    rows (Blender 5.0's, a buffer: 0.9 us)."""
    if MATRIX_HAS_BUFFER:
        return np.array(matrix, dtype=np.float64)
    return np.array([row[:] for row in matrix], dtype=np.float64)


# --- camera -----------------------------------------------------------------


def read_camera(scene, depsgraph):
    """core.Camera of the scene's active camera, evaluated at the current frame."""
    camera_object = scene.camera
    if camera_object is None:
        raise SceneError(f"scene '{scene.name}' has no active camera: add one and make it active")
    if camera_object.type != "CAMERA":
        kind = camera_object.bl_rna.properties["type"].enum_items[camera_object.type].name.lower()  # "light probe"
        raise SceneError(f"the active camera '{camera_object.name}' is {'an' if kind[0] in 'aeiou' else 'a'} {kind} "
                         "object, not a camera: make a camera the scene's camera (Scene properties)")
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


def _read(collection, name, count, width, dtype):
    array = np.empty(count * width, dtype=dtype)
    collection.foreach_get(name, array)
    return array.reshape(-1, width) if width > 1 else array


def _read_indices(collection, name, count, width=1):
    """An unsigned index property (loops' vertex_index, faces' loop_total, triangles' vertices and
    polygon_index) as int32. Into uint32, the type Blender declares them with, foreach_get is 2 to 14
    times faster than into int32, which it converts item by item (Blender 3.4, 500 UV spheres 32 x 16:
    vertex_index 2 ms against 28 ms). Indices are below 2^31: the same bits either way."""
    return _read(collection, name, count, width, np.uint32).view(np.int32)


def _attribute(mesh, name, count, width, dtype, field):
    """A mesh attribute by the generic attribute API (Blender 4.x: one memory copy), or None."""
    attribute = mesh.attributes.get(name)
    if attribute is None:
        return None
    return _read(attribute.data, field, count, width, dtype)


def geometry_of(mesh):
    """(positions float32 (n, 3), corner_vert int32, face_material int32 or None): what tells one
    mesh's geometry (and which faces wear which material) from another's.

    Blender 4.x and 5.x keep all three as attributes ('position', '.corner_vert',
    'material_index'), read in one copy each (2 us a mesh); 3.x reads them through
    vertices, loops and polygons. Material indices only matter, and are only read,
    when the mesh has more than one material.
    """
    n, corners, n_faces = len(mesh.vertices), len(mesh.loops), len(mesh.polygons)
    positions = _attribute(mesh, "position", n, 3, np.float32, "vector")
    if positions is None:
        positions = _read(mesh.vertices, "co", n, 3, np.float32)
    corner_vert = _attribute(mesh, ".corner_vert", corners, 1, np.int32, "value")
    if corner_vert is None:
        corner_vert = _read_indices(mesh.loops, "vertex_index", corners)
    face_material = None
    if len(mesh.materials) > 1:
        face_material = _attribute(mesh, "material_index", n_faces, 1, np.int32, "value")
        if face_material is None:  # Blender 3.x, or 4.x with every index 0 (no attribute then)
            face_material = _read(mesh.polygons, "material_index", n_faces, 1, np.int32)
    return positions, corner_vert, face_material


def mesh_arrays(mesh, positions, corner_vert, face_material):
    """fitting.MeshArrays of a mesh: only what the sphere rule needs beyond its geometry.

    Face sizes come from the triangles' faces where Blender 4.1+ has them as one
    array (each face of k corners makes k - 2 triangles), else from the faces;
    Blender's triangles only when a face has more than four corners; material
    indices only when the mesh has more than one material.
    """
    n_faces = len(mesh.polygons)
    if n_faces and not len(mesh.loop_triangles):
        mesh.calc_loop_triangles()  # Blender 3.x computes them on demand (runtime data only)
    triangle_faces = None
    if hasattr(mesh, "loop_triangle_polygons"):
        triangle_faces = _read(mesh.loop_triangle_polygons, "value", len(mesh.loop_triangle_polygons), 1, np.int32)
        face_sizes = np.bincount(triangle_faces, minlength=n_faces) + 2
    else:
        face_sizes = _read_indices(mesh.polygons, "loop_total", n_faces)
    triangles = None
    if n_faces and face_sizes.max() > 4:
        triangles = _read_indices(mesh.loop_triangles, "vertices", len(mesh.loop_triangles), 3)
        if triangle_faces is None:
            triangle_faces = _read_indices(mesh.loop_triangles, "polygon_index", len(mesh.loop_triangles))
    return MeshArrays(positions, corner_vert, face_sizes, triangles, triangle_faces, face_material)


class FitCache:
    """Fits kept between reads, found by the mesh's geometry (positions and face corners).

    An evaluated mesh is a new datablock in every depsgraph (a render makes its
    own, and a modifier's result has no lasting address), so its address cannot
    find its fit again: its geometry does. The key holds the vertex, corner and
    face counts and independent 64-bit hashes of the positions', the corners' and
    (with more than one material) the faces' material indices' bytes. Moving, turning or scaling an object changes no geometry and
    keeps its fit; editing the mesh (or a modifier's result) changes the key.
    Bounded: the least recently used entries go once more than MAX_VERTICES
    vertices are held.
    """

    MAX_VERTICES = 4_000_000

    def __init__(self):
        self.entries = OrderedDict()  # key -> fits
        self.vertices = 0
        self.hits = self.misses = 0  # how often get() found a fit, and did not

    @staticmethod
    def key(positions, corner_vert, face_material, n_faces):
        materials = None if face_material is None else hash(face_material.tobytes())
        return (len(positions), len(corner_vert), n_faces, hash(positions.tobytes()), hash(corner_vert.tobytes()),
                materials)

    def get(self, key):
        fits = self.entries.get(key)
        if fits is None:
            self.misses += 1
            return None
        self.hits += 1
        self.entries.move_to_end(key)
        return fits

    def put(self, key, fits):
        if key not in self.entries:
            self.vertices += key[0]
        self.entries[key] = fits
        while self.vertices > self.MAX_VERTICES and len(self.entries) > 1:
            self.vertices -= self.entries.popitem(last=False)[0][0]

    def clear(self):
        self.entries.clear()
        self.vertices = 0


FITS = FitCache()


def clear_caches():
    """Forget what earlier reads kept (mesh fits, material terms): the next read is a first read."""
    FITS.clear()
    material_from_inputs.cache_clear()


# --- materials --------------------------------------------------------------
#
# A material is read in two steps: material_inputs reads what the tracer uses of it
# from bpy (its surface node's kind and input values: one hashable tuple), and
# material_from_inputs turns those values into terms and notes. The second step is
# kept per distinct set of values: materials that share their values, or a material
# read again unchanged, cost only the reading; a changed material has other values,
# so it is never served an old result.


class NodeInputs:
    """The inputs `names` of one shader node (the first input of a name, as inputs.get()), and which of
    them are linked.

    Which of `names` a node has is found once per node type (inputs.keys()): a built-in node's
    inputs are fixed in a given Blender (and a node whose inputs are not the ones found is looked
    at anew). Links are found from the tree's links into the node (most materials have none)
    rather than by asking each input.
    """

    def __init__(self, node, tree, names):
        inputs = node.inputs
        layout = (node.bl_idname, names)
        present = _PRESENT_INPUTS.get(layout)
        if present is None:
            found = set(inputs.keys())
            present = _PRESENT_INPUTS[layout] = tuple(name for name in names if name in found)
        self.sockets = {name: inputs.get(name) for name in present}
        if None in self.sockets.values():  # not the layout it was taken for
            del _PRESENT_INPUTS[layout]
            self.__init__(node, tree, names)
            return
        self.linked_sockets = {link.to_socket.as_pointer() for link in tree.links if link.to_node == node}

    def socket(self, *names):
        """The first of `names` the node has, or None."""
        for name in names:
            socket = self.sockets.get(name)
            if socket is not None:
                return socket
        return None

    def value(self, names, default):
        """The unlinked value of the first of `names` the node has (a colour as an RGB tuple), else default."""
        socket = self.socket(*names)
        return default if socket is None else _socket_value(socket)

    def is_linked(self, name):
        socket = self.sockets.get(name)
        return socket is not None and socket.as_pointer() in self.linked_sockets

    def noted_values(self):
        """The values of the inputs material_notes looks at, and which read inputs are linked, as a tuple
        of pairs in a fixed order (hashable: material_from_inputs is kept per distinct values)."""
        values = tuple((name, _socket_value(self.sockets[name])) for name in _NOTED_INPUTS if name in self.sockets)
        return values + (("linked", tuple(name for name in _READ_INPUTS
                                          if self.linked_sockets and self.is_linked(name))),)


_PRESENT_INPUTS = {}  # (node type, names) -> the names such a node has


def _socket_value(socket):
    value = socket.default_value
    return float(value) if isinstance(value, (float, int)) else tuple(value[:3])


def node_f0(inputs):
    """F0 of a Principled BSDF node's NodeInputs, from the inputs of its Blender version (convert.principled_f0)."""
    level = inputs.socket("Specular IOR Level")
    if level is not None:
        return principled_f0(ior=inputs.value(("IOR",), 1.5), specular_ior_level=float(level.default_value))
    return principled_f0(specular=inputs.value(("Specular",), 0.5))


ALWAYS_NODES = bpy.app.version >= (5, 0, 0)


def uses_nodes(block):
    """Whether a material or world renders through its node tree (always, from Blender 5.0)."""
    if block.node_tree is None:
        return False
    return ALWAYS_NODES or block.use_nodes


def _active_outputs(tree, output_type):
    # Blender's own choice of the active output (one C call), else a scan of the nodes.
    active = tree.get_output_node("ALL") if hasattr(tree, "get_output_node") else None
    if active is not None and active.bl_idname == output_type:
        return [active]
    outputs = [n for n in tree.nodes if n.bl_idname == output_type]
    return [n for n in outputs if getattr(n, "is_active_output", False)] or outputs


def _output_surface_node(tree, output_type):
    for node in _active_outputs(tree, output_type):
        socket = node.inputs.get("Surface")
        if socket is not None and socket.is_linked:
            # The tree's links, not socket.links: that one sorts every link of the tree (12 us a material).
            return next(link.from_node for link in tree.links if link.to_socket == socket)
    return None


def _output_has_volume(tree, output_type):
    return any(node.inputs.get("Volume") is not None and node.inputs["Volume"].is_linked
               for node in _active_outputs(tree, output_type))


# Inputs whose value the tracer reads: linked to a texture or node, only the unlinked value is used.
_READ_INPUTS = ("Base Color", "Metallic", "Roughness", "IOR", "Transmission", "Transmission Weight", "Color",
                "Specular", "Specular IOR Level")
# Inputs of features the tracer leaves out (material_notes says which are in use).
_NOTED_INPUTS = ("Emission", "Emission Color", "Emission Strength", "Subsurface", "Subsurface Weight",
                 "Clearcoat", "Coat Weight", "Sheen", "Sheen Weight", "Alpha", "Anisotropic", "Transmission Roughness")
_MATERIAL_INPUTS = _READ_INPUTS + _NOTED_INPUTS


def _opaque(terms):
    kd, ks, p, km = terms
    return {"kd": kd, "ks": ks, "p": p, "km": km, "transmission": 0.0, "ior": 1.5, "kt": WHITE, "kr": WHITE}


def material_inputs(material):
    """(name, values): the name of a Blender material (None: no material) and what the tracer reads
    of it, a hashable tuple whose first item says which surface it is: ("none",), ("diffuse",
    colour, noted), ("glass", node kind, colour, roughness, ior, noted), ("principled", other
    surface's label or None, base colour, metallic, roughness, F0, transmission, ior, noted), or
    ("no surface", whether a Volume is linked) for a tree whose Material Output has no Surface, or
    ("viewport", other surface's label or None, diffuse colour, metallic, roughness, F0) for a
    material without a node tree or without a Principled BSDF in it."""
    if material is None:
        return None, ("none",)
    name = material.name
    tree = material.node_tree if uses_nodes(material) else None
    other = None
    if tree is not None:
        surface = _output_surface_node(tree, "ShaderNodeOutputMaterial")
        kind = None if surface is None else surface.bl_idname
        if kind == "ShaderNodeBsdfDiffuse":
            inputs = NodeInputs(surface, tree, _MATERIAL_INPUTS)
            return name, ("diffuse", inputs.value(("Color",), WHITE), inputs.noted_values())
        if kind in ("ShaderNodeBsdfGlass", "ShaderNodeBsdfRefraction"):
            inputs = NodeInputs(surface, tree, _MATERIAL_INPUTS)
            return name, ("glass", kind, inputs.value(("Color",), WHITE), inputs.value(("Roughness",), 0.0),
                    inputs.value(("IOR",), 1.5), inputs.noted_values())
        if surface is None:  # no surface linked to the Material Output (an emptied tree): Cycles renders black
            return name, ("no surface", _output_has_volume(tree, "ShaderNodeOutputMaterial"))
        principled = surface if kind == "ShaderNodeBsdfPrincipled" else None
        if principled is None:
            principled = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
            other = None if surface is None else surface.bl_label
        if principled is not None:
            inputs = NodeInputs(principled, tree, _MATERIAL_INPUTS)
            return name, ("principled", other, inputs.value(("Base Color",), WHITE), inputs.value(("Metallic",), 0.0),
                    inputs.value(("Roughness",), 0.5), node_f0(inputs),
                    inputs.value(("Transmission Weight", "Transmission"), 0.0), inputs.value(("IOR",), 1.5),
                    inputs.noted_values())
    return name, ("viewport", other, tuple(material.diffuse_color)[:3], float(material.metallic),
            float(material.roughness), principled_f0(specular=material.specular_intensity))


@functools.lru_cache(maxsize=4096)
def material_from_inputs(inputs):
    """(terms, notes) of material_inputs' values: the core's Materials fields as a dict, and one text per
    feature the tracer ignores or approximates (without the material's name: materials of the same
    values share them). Kept per distinct values: the terms' arrays are read-only."""
    kind = inputs[0]
    if kind == "none":  # no material: white diffuse
        terms, notes = _opaque(surface_terms(WHITE, 0.0, 1.0, 0.0)), []
    elif kind == "no surface":
        terms = _opaque(surface_terms((0.0, 0.0, 0.0), 0.0, 1.0, 0.0))
        notes = ["its Material Output has a Volume but no Surface linked: Cycles renders a volume (fog, smoke) "
                 "there, the tracer has no volumes and traces it black" if inputs[1] else
                 "its Material Output has no surface linked: black, as Cycles renders it"]
    elif kind == "diffuse":
        _, colour, noted = inputs
        terms, notes = _opaque(surface_terms(colour, 0.0, 1.0, 0.0)), material_note_texts(dict(noted))
    elif kind == "glass":
        _, node, colour, roughness, ior, noted = inputs
        values = dict(noted, transmission=1.0, Roughness=roughness)
        if node == "ShaderNodeBsdfRefraction":
            values["node"] = "a Refraction BSDF is traced as a Glass BSDF (its Fresnel reflection added)"
        terms = glass_terms(colour, 0.0, roughness, 0.0, 1.0, ior, tint_reflection=True)
        notes = material_note_texts(values)
    elif kind == "principled":
        _, other, base, metallic, roughness, f0, transmission, ior, noted = inputs
        values = dict(noted, transmission=transmission, Roughness=roughness, Metallic=metallic)
        terms = glass_terms(base, metallic, roughness, f0, transmission, ior, blender_version=bpy.app.version)
        notes = _other_surface_note(other, "its Principled BSDF") + material_note_texts(values)
    else:
        _, other, colour, metallic, roughness, f0 = inputs
        terms = _opaque(surface_terms(colour, metallic, roughness, f0))
        notes = _other_surface_note(other, "its viewport colour")
    if not all(np.isfinite(value).all() for value in terms.values()):  # a nan or inf colour: nan pixels
        terms = _opaque(surface_terms((0.0, 0.0, 0.0), 0.0, 1.0, 0.0))
        notes = ["its values are not all finite (a nan or inf colour, metallic, roughness or IOR): traced black"]
    for value in terms.values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return terms, tuple(notes)


def _other_surface_note(label, used):
    if label is None:
        return []
    article = "an" if label[:1].upper() in "AEIOU" else "a"
    return [f"its surface is {article} {label}, which the tracer does not model: {used} is used"]


def material_terms(material):
    """(terms, notes) of a Blender material (None -> white diffuse): material_from_inputs of material_inputs,
    each note naming the material."""
    name, inputs = material_inputs(material)
    terms, texts = material_from_inputs(inputs)
    return terms, [f"material '{name}': {text}" for text in texts]


def object_material(obj, index):
    """Material `index` of an (evaluated) object: its slot, else its mesh's list, else None."""
    slots = obj.material_slots
    if index < len(slots):
        return slots[index].material
    materials = getattr(obj.data, "materials", ())
    return materials[index] if index < len(materials) else None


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
        soft_falloff=getattr(light, "use_soft_falloff", None), normalize=getattr(light, "normalize", True),
        factors={name: getattr(light, f"{name}_factor") for name in ("diffuse", "specular", "transmission")
                 if hasattr(light, f"{name}_factor")},
        blender_version=bpy.app.version,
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
    inputs = NodeInputs(surface, tree, ("Color", "Strength"))
    colour = np.array(inputs.value(("Color",), (0.0, 0.0, 0.0)), dtype=np.float64)
    strength = inputs.value(("Strength",), 1.0)
    note = None
    if inputs.is_linked("Color"):
        note = "the world colour comes from a texture: its unlinked colour is used"
    return colour * strength, note


# --- visibility -------------------------------------------------------------


def render_visible_objects(view_layer):
    """Names of the objects in collections that the view layer renders (not excluded, not hidden for render).

    One walk over the collections: Object.users_collection scans every
    collection and scene per call, which made reading n objects cost n^2.
    """
    visible = set()

    def walk(layer_collection):
        collection = layer_collection.collection
        if layer_collection.exclude or collection.hide_render:
            return
        visible.update(obj.name_full for obj in collection.objects)
        for child in layer_collection.children:
            walk(child)

    walk(view_layer.layer_collection)
    return visible


def linking_notes(obj, name):
    """What of an object's ray visibility and a light's linking (Object > Visibility, Light Linking,
    Shadow Linking) the tracer leaves out: Cycles hides it from reflected or refracted rays, or
    lights or shadows only some objects. (Per object of a scene: two attribute reads for a mesh.)"""
    if obj.type != "LIGHT":
        if obj.visible_glossy and obj.visible_transmission:
            return []
        hidden = " and ".join(rays for rays, visible in (("glossy", obj.visible_glossy),
                                                          ("transmission", obj.visible_transmission)) if not visible)
        return [f"object '{name}' is invisible to {hidden} rays in Cycles: the tracer shows it in mirrors and "
                "through glass"]
    linking = getattr(obj, "light_linking", None)  # Blender 4.0+
    if linking is None:
        return []
    return [f"object '{name}' links its {what} to collection '{collection.name}': the tracer {does}"
            for what, collection, does in (("light", linking.receiver_collection, "lights every object"),
                                           ("shadows", linking.blocker_collection, "lets every object cast them"))
            if collection is not None]


def hidden_for_render(obj, visible_objects):
    """Why an original object is left out of renders, or None if it is rendered."""
    if obj.hide_render:
        return "disabled in renders"
    if obj.name_full not in visible_objects:
        return "its collections are disabled in renders"
    return None


def left_out_of_renders(instance, original, visible_objects):
    """Whether a render leaves out this instance of a viewport depsgraph (which holds more).

    A plain object: by its own and its collections' render visibility; an instancer (vertices,
    faces, particles) by its Show Instancer > Render switch; the child its parent puts on its
    vertices or faces is drawn where it stands in the viewport only. An instance: by the instanced
    object's switch and by its instancer's visibility.
    """
    if not instance.is_instance:
        parent = original.parent
        return (hidden_for_render(original, visible_objects) is not None
                or (original.is_instancer and not original.show_instancer_for_render)
                or (parent is not None and parent.instance_type in ("VERTS", "FACES")))
    instancer = instance.parent
    if instancer is not None and hidden_for_render(instancer.original, visible_objects):
        return True
    return original.hide_render


# --- the reader -------------------------------------------------------------


class _Collector:
    def __init__(self):
        self.lights, self.light_names, self.skipped, self.notes = [], [], {}, []

    def skip(self, name, reason):
        self.skipped.setdefault(name, reason)

    def note(self, text):
        if text and text not in self.notes:
            self.notes.append(text)


@dataclass
class _MeshInstance:
    """One mesh instance met in the depsgraph, until its mesh's fits are known."""

    name: str
    original: object
    matrix: np.ndarray
    mesh: int  # index into this read's meshes
    terms: tuple  # the material terms of each material slot (at least one)
    casts_shadow: bool
    polygons: int  # of the mesh fitted: a geometry-nodes instance's is not its original object's
    face_data: tuple = None  # (normals, centres, material indices) of its faces when they wear several materials


def scene_depsgraph(scene, depsgraph=None):
    """The evaluated depsgraph to read `scene` through: the one given, else the context's when it
    is that scene's, else that scene's own, evaluated for its first rendered view layer."""
    if depsgraph is None:
        depsgraph = bpy.context.evaluated_depsgraph_get()
        if depsgraph.scene != scene:
            depsgraph = own_depsgraph(scene)
    if depsgraph.scene != scene:
        raise SceneError(f"the depsgraph belongs to scene '{depsgraph.scene.name}', not to '{scene.name}'")
    return depsgraph


def rendered_view_layer(scene, active=None):
    """The view layer whose picture F12 writes to its output file (measured with write_still in
    Blender 3.4 and 5.0): with Render Single Layer the active one if it renders, else the last that
    renders; otherwise the first that renders. A SceneError when none renders (F12 refuses too)."""
    used = [layer for layer in scene.view_layers if layer.use]
    if not used:
        raise SceneError(f"scene '{scene.name}' renders no view layer: every one has Use for Rendering off")
    if scene.render.use_single_layer and active is not None:
        return active if active.use else used[-1]
    return used[0]


def own_depsgraph(scene):
    """The evaluated depsgraph of a scene that is not the window's: Blender evaluates it on request
    for a context whose scene and view layer are that scene's (Context.temp_override, Blender 3.2+)."""
    layers = [layer for layer in scene.view_layers if layer.use] or list(scene.view_layers)
    if not layers or not hasattr(bpy.context, "temp_override"):
        raise SceneError(
            f"scene '{scene.name}' is not the current scene and this Blender cannot evaluate it: "
            "make it the current scene, or pass its depsgraph"
        )
    with bpy.context.temp_override(scene=scene, view_layer=layers[0]):
        return bpy.context.evaluated_depsgraph_get()


def scene_notes(scene):
    """What of the scene as a whole the tracer leaves out: motion blur, libraries whose file is missing."""
    notes = []
    if scene.render.use_motion_blur:
        notes.append("motion blur is on: the tracer renders the frame's own instant, without it")
    for library in bpy.data.libraries:
        # Blender 3.4 does not flag a missing library (is_missing): its file is looked for.
        if getattr(library, "is_missing", False) or not os.path.exists(bpy.path.abspath(library.filepath)):
            notes.append(f"library '{library.filepath}' is missing: what the scene links from it is left out")
    return notes


def camera_notes(scene):
    """What of the scene's camera and render region the tracer leaves out (F12 and the command
    line, which trace the scene's camera)."""
    notes = []
    dof = getattr(getattr(scene.camera, "data", None), "dof", None)
    if dof is not None and dof.use_dof:
        notes.append(f"the camera's depth of field is on (F-stop {dof.aperture_fstop:g}): the tracer's camera "
                     "is a pinhole, everything in focus")
    if scene.render.use_border and not scene.render.use_crop_to_border:
        notes.append("a render region is set: the tracer renders the whole frame")
    return notes


def read_scene(scene, depsgraph=None, camera=None):
    """SceneReading of `scene` through `depsgraph` (default: the context's evaluated one).

    camera: a core.Camera to trace instead of the scene's active camera (the
    rendered viewport's own view, which needs no camera object).
    Raises SceneError when there is no usable camera. Any one object that cannot
    be traced is skipped with its name and reason; the rest is read.
    """
    depsgraph = scene_depsgraph(scene, depsgraph)
    walk = _InstanceWalk(depsgraph)
    if camera is None:
        camera = read_camera(scene, depsgraph)
        for text in camera_notes(scene):
            walk.out.note(text)
    for instance in depsgraph.object_instances:
        walk.read(instance)
    walk.skip_unmeshed()
    walk.fit_pending()
    if not walk.render_depsgraph:
        # Objects hidden in the viewport are not in a viewport depsgraph, yet renders show them.
        for obj in scene.objects:
            if obj.name_full in walk.seen or (obj.type not in GEOMETRY_TYPES and obj.type != "LIGHT"):
                continue
            if hidden_for_render(obj, walk.visible_objects) is None and obj.visible_get() is False:
                walk.out.skip(obj.name, "hidden in the viewport, so absent from this (viewport) depsgraph")
    return _reading(scene, camera, walk.out, walk.instances, walk.mesh_fits)


class _InstanceWalk:
    """read_scene's pass over the depsgraph's object instances, and what it has read so far."""

    def __init__(self, depsgraph):
        self.out = _Collector()
        self.render_depsgraph = getattr(depsgraph, "mode", "VIEWPORT") == "RENDER"
        self.visible_objects = render_visible_objects(depsgraph.view_layer)
        self.meshes = {}  # evaluated mesh address -> index: stable while the depsgraph lives
        self.mesh_fits = []  # per mesh: fits (or SolidFits, or NotASphere, or None until fitted)
        self.empty = set()  # evaluated mesh addresses of geometry-nodes objects that output only instances
        self.blocks = []  # per mesh: the evaluated mesh (its triangles are read only if it is not a sphere)
        self.pending = {}  # geometry key -> (the meshes of that geometry, MeshArrays), each geometry fitted once
        self.terms = {}  # material address (0: none) -> (kd, ks, p, km): spheres often share materials
        self.instances = []
        self.face_cache = {}  # evaluated mesh address -> _face_data
        self.seen = set()
        self.noted = set()  # original name_full of the objects whose linking notes were taken
        # Text, curves, metaballs: Blender meshes them into an instance of their own that follows
        # (traced by the mesh rules); those that have none meanwhile are skipped at the end.
        self.unmeshed = {}  # original name_full -> (name, type) of such objects
        self.meshed = set()  # original name_full of the objects whose mesh was read

    def read(self, instance):
        """One object instance: a light, a mesh instance to fit, or a skip with its reason."""
        obj = instance.object
        original = obj.original
        name = obj.name
        self.seen.add(original.name_full)
        kind = obj.type
        if kind not in GEOMETRY_TYPES and kind != "LIGHT":
            return
        if not instance.show_self:
            return
        if not self.render_depsgraph and left_out_of_renders(instance, original, self.visible_objects):
            return
        matrix = matrix_array(instance.matrix_world)
        if original.name_full not in self.noted:  # an object's notes once, not per instance
            self.noted.add(original.name_full)
            for text in linking_notes(original, name):
                self.out.note(text)
        if not np.isfinite(matrix).all():
            self.out.skip(name, "its transform is not finite (a NaN or infinite location, rotation or scale)")
        elif kind == "LIGHT":
            self.light(obj, name, matrix)
        elif getattr(obj, "is_holdout", False):
            self.out.skip(name, "a holdout: the tracer has no holdouts")
        elif getattr(obj, "is_shadow_catcher", False):
            self.out.skip(name, "a shadow catcher: the tracer has no shadow catchers (nor the shadows it catches)")
        elif not getattr(obj, "visible_camera", True):
            self.out.skip(name, "invisible to camera rays")
        elif kind != "MESH":
            self.unmeshed.setdefault(original.name_full, (name, kind))
        else:
            self.meshed.add(original.name_full)
            self.mesh_instance(obj, original, name, matrix)

    def skip_unmeshed(self):
        """Skip the objects of another type than mesh for which Blender made no mesh to trace."""
        for key, (name, kind) in self.unmeshed.items():
            if key not in self.meshed:
                self.out.skip(name, f"a {_TYPE_WORDS.get(kind, kind.lower() + ' object')} with no surface "
                                    "Blender makes a mesh of: the tracer traces meshes only (spheres, flat "
                                    "shapes and convex solids)")

    def light(self, obj, name, matrix):
        entry, notes = light_entry(obj.data, matrix)
        if entry is not None and not np.isfinite(entry["P"]).all():  # inf or nan energy: NaN pixels
            colour = ", ".join(f"{c:g}" for c in tuple(obj.data.color)[:3])
            entry, notes = None, [f"its power is not finite (energy {obj.data.energy:g}, colour ({colour})): "
                                  "the light is left out"]
        for note in notes:
            self.out.note(f"light '{name}': {note}")
        if entry is not None:
            self.out.lights.append(entry)
            self.out.light_names.append(name)

    def mesh_instance(self, obj, original, name, matrix):
        """A mesh object's instance, its mesh's fits found once (or pending) and its slots' material terms."""
        mesh = obj.data
        address = mesh.as_pointer()
        if address not in self.meshes and address not in self.empty:
            if not len(mesh.vertices) and not _in_edit_mode(original):
                self.empty.add(address)
            else:
                self.meshes[address] = len(self.mesh_fits)
                self.blocks.append(mesh)
                self.mesh_fits.append(None)
                self.find_fits(obj, mesh, self.meshes[address])
        if address in self.empty:
            return  # a geometry-nodes object whose output is only instances: nothing of its own to render
        slot_terms = []
        for material in [slot.material for slot in obj.material_slots] or [object_material(obj, 0)]:
            pointer = 0 if material is None else material.as_pointer()
            if pointer not in self.terms:
                self.terms[pointer], notes = material_terms(material)
                for note in notes:
                    self.out.note(note)
            slot_terms.append(self.terms[pointer])
        for ray_kind in ("glossy", "transmission"):
            if not getattr(obj, f"visible_{ray_kind}", True):
                self.out.note(f"object '{name}': Blender hides it from {ray_kind} rays; "
                              "the tracer's reflected and refracted rays still see it")
        face_data = _face_data(mesh, self.face_cache) if len({id(terms) for terms in slot_terms}) > 1 else None
        self.instances.append(_MeshInstance(name, original, matrix, self.meshes[address], tuple(slot_terms),
                                            bool(getattr(obj, "visible_shadow", True)), len(mesh.polygons),
                                            face_data))

    def find_fits(self, obj, mesh, index):
        """Mesh number `index`'s fits into mesh_fits when known (the cache, or an edit geometry with
        no vertices), else its geometry queued in `pending` (meshes of one geometry, such as copies of
        one sphere by Shift+D, queued once).

        An object in edit mode has an empty evaluated mesh until something asks for
        it: to_mesh() gives the edit geometry that F12 renders (and to_mesh_clear frees it).
        """
        if not len(mesh.vertices):
            mesh = obj.to_mesh()
            try:
                if not len(mesh.vertices):
                    self.mesh_fits[index] = NotASphere("in edit mode, and its edit geometry has no vertices")
                    return
                arrays = mesh_arrays(mesh, *geometry_of(mesh))
                arrays.triangles, arrays.triangle_faces = loop_triangles(mesh)  # the mesh is freed below
                self.pending[_EditGeometry(index)] = ([index], arrays)
            finally:
                obj.to_mesh_clear()
            return
        geometry = geometry_of(mesh)
        key = FitCache.key(*geometry, len(mesh.polygons))
        fits = FITS.get(key)
        if fits is not None:
            self.mesh_fits[index] = fits
        elif key in self.pending:
            self.pending[key][0].append(index)
        else:
            self.pending[key] = ([index], mesh_arrays(mesh, *geometry))

    def fit_pending(self):
        """Fit every geometry met for the first time, all in one fit_meshes call; what is no sphere
        may be a flat or convex solid (solid_or_reason)."""
        if not self.pending:
            return
        fitted = fit_meshes([arrays for _, arrays in self.pending.values()])
        for (key, (indices, arrays)), fits in zip(self.pending.items(), fitted):
            if isinstance(fits, NotASphere):
                fits = solid_or_reason(arrays, None if isinstance(key, _EditGeometry) else self.blocks[indices[0]],
                                       fits)
            for index in indices:
                self.mesh_fits[index] = fits
            if not isinstance(key, _EditGeometry):
                FITS.put(key, fits)


MATERIAL_FIELDS = ("kd", "ks", "p", "km", "transmission", "ior", "kt", "kr")
_TYPE_WORDS = {"META": "metaball", "CURVE": "curve", "SURFACE": "NURBS surface", "FONT": "text object",
               "CURVES": "hair curves object", "POINTCLOUD": "point cloud", "VOLUME": "volume",
               "GPENCIL": "grease pencil object", "GREASEPENCIL": "grease pencil object"}


class _EditGeometry(int):
    """The key in read_scene's pending fits of an edit mesh (its mesh index): edits change, so it is not cached."""


def _in_edit_mode(original):
    """Whether the original object is a mesh in edit mode (its evaluated mesh is then empty)."""
    return original.type == "MESH" and original.data.is_editmode


def _reading(scene, camera, out, instances, mesh_fits):
    """The SceneReading: every sphere part of every mesh instance placed in the world, then every flat
    or convex part (core.solids: objects after the spheres), in one pass."""
    rows, solid_rows = [], []  # (instance, fit), (instance, SolidFits)
    for instance in instances:
        fits = mesh_fits[instance.mesh]
        if isinstance(fits, NotASphere):
            out.skip(instance.name, str(fits))
        elif isinstance(fits, SolidFits):
            solid_rows.append((instance, fits))
        else:
            rows.extend((instance, fit) for fit in fits)
    shapes, sphere_entries = _placed_spheres(out, rows)
    solids, solid_entries = _placed_solids(out, solid_rows)
    entries = sphere_entries + solid_entries  # (source, material terms, casts a shadow), one per object
    terms = [terms for _, terms, _ in entries]
    if terms:
        materials = Materials(**{key: np.array([t[key] for t in terms], dtype=np.float64) for key in MATERIAL_FIELDS})
    else:
        materials = Materials(np.zeros((0, 3)))
    background, note = world_colour(scene.world)
    for text in (note, *scene_notes(scene)):
        out.note(text)
    sources = tuple(source for source, _, _ in entries)
    data = SceneData(
        shapes, materials, Lights.from_list(out.lights),
        ambient=background, background=background, names=tuple(s["name"] for s in sources),
        casts_shadow=np.array([casts for _, _, casts in entries], dtype=bool), solids=solids,
        face_materials=_face_materials(shapes, solids, sources),
    )
    return SceneReading(camera, data, list(out.skipped.items()), sources, out.notes, tuple(out.light_names))


def _face_data(mesh, cache):
    """(normals, centres, material indices) of a mesh's faces, read once a read (face_materials)."""
    key = mesh.as_pointer()
    if key not in cache:
        n = len(mesh.polygons)
        cache[key] = (_read(mesh.polygons, "normal", n, 3, np.float32).astype(np.float64),
                      _read(mesh.polygons, "center", n, 3, np.float32).astype(np.float64),
                      _read(mesh.polygons, "material_index", n, 1, np.int32))
    return cache[key]


def _face_materials(shapes, solids, sources):
    """core FaceMaterials of the objects whose faces wear more than one material, their materials in
    one table: for a sphere each face's plane in the shape's unit frame, u = M^-1 (x - c), and its
    material; for a flat or convex solid its faces' materials (core/solid_materials.py)."""
    extra = {}  # id(terms) -> (row, terms): each material once

    def row_of(terms):
        return extra.setdefault(id(terms), (len(extra), terms))[0]

    spheres = _sphere_faces(shapes, sources[:len(shapes)], row_of)
    solid_faces = solid_face_materials(solids, len(shapes), [_solid_face_rows(solids, s, source, row_of)
                                                             for s, source in enumerate(sources[len(shapes):])])
    if not spheres[0] and not len(solid_faces):
        return None
    table = [t for _, t in sorted(extra.values(), key=lambda item: item[0])]
    materials = Materials(**{key: np.array([t[key] for t in table], dtype=np.float64) for key in MATERIAL_FIELDS})
    return FaceMaterials(*spheres, materials, solids=solid_faces)


def _sphere_faces(shapes, sources, row_of):
    """(objects, start, normals, heights, material rows) of the spheres whose faces wear more than one."""
    objects, start, normals, heights, rows = [], [0], [], [], []
    for k, source in enumerate(sources):
        if source["face_data"] is None:
            continue
        normal, centre, index = (array[source["faces"]] for array in source["face_data"])
        terms = [source["slot_terms"][i] for i in np.minimum(index, len(source["slot_terms"]) - 1)]
        if len({id(t) for t in terms}) < 2:
            continue
        world = np.asarray(source["matrix_world"], dtype=np.float64)
        a_matrix = shapes.inverse[k] @ world[:3, :3]  # local -> unit: x_u = A x + a
        offset = shapes.inverse[k] @ (world[:3, 3] - shapes.centre[k])
        unit = normal @ np.linalg.inv(a_matrix)  # normals go by A^-T
        unit /= np.maximum(np.linalg.norm(unit, axis=1), 1e-300)[:, None]
        objects.append(k)
        normals.append(unit)
        heights.append(np.einsum("ij,ij->i", unit, centre @ a_matrix.T + offset))
        rows.extend(row_of(t) for t in terms)
        start.append(start[-1] + len(terms))
    if not objects:
        return [], [0], np.zeros((0, 3)), np.zeros(0), []
    return objects, start, np.concatenate(normals), np.concatenate(heights), rows


def _solid_face_rows(solids, s, source, row_of):
    """Solid s's material row of each mesh face, or None when its faces wear one material."""
    index = source["face_material"]
    if index is None:
        return None
    slots = source["slot_terms"]
    slot = np.minimum(index, len(slots) - 1)
    worn = np.unique(slot[solids.triangle_face[solids.triangle_start[s]:solids.triangle_start[s + 1]]])
    if len({id(slots[i]) for i in worn.tolist()}) < 2:
        return None
    return np.array([row_of(terms) for terms in slots], dtype=np.int64)[slot]


def _placed_spheres(out, rows):
    """core.Shapes of the sphere fits (instance, fit) in the world, and per shape its (source, terms,
    casts a shadow); an instance with a part that cannot be placed is skipped whole."""
    n = len(rows)
    centre, matrix, reasons = world_shapes(
        np.reshape([fit.centre for _, fit in rows], (n, 3)), np.array([fit.radius for _, fit in rows]),
        np.reshape([instance.matrix for instance, _ in rows], (n, 4, 4)))
    broken = {id(instance) for (instance, _), reason in zip(rows, reasons) if reason is not None}
    for (instance, _), reason in zip(rows, reasons):
        if reason is not None:
            out.skip(instance.name, reason)
    keep = [k for k, (instance, _) in enumerate(rows) if id(instance) not in broken]  # all parts or none
    entries = [({
        "name": instance.name, "object": instance.original, "matrix_world": instance.matrix, "kind": "sphere",
        "inner_radius_fraction": fit.inner_radius_fraction, "outer_radius_fraction": fit.outer_radius_fraction,
        "faces": fit.faces, "polygons": instance.polygons, "face_data": instance.face_data,
        "slot_terms": instance.terms,
    }, instance.terms[min(fit.material_index, len(instance.terms) - 1)], instance.casts_shadow)
        for instance, fit in (rows[k] for k in keep)]
    m = len(keep)
    return Shapes(centre[keep].reshape(m, 3), matrix[keep].reshape(m, 3, 3)), entries


def _placed_solids(out, solid_rows):
    """core.Solids of the flat and convex fits (instance, SolidFits) in the world, and per solid its
    (source, terms, casts a shadow); a transform that cannot be placed skips the instance."""
    n = len(solid_rows)
    _, _, reasons = world_shapes(np.zeros((n, 3)), np.ones(n),
                                 np.reshape([instance.matrix for instance, _ in solid_rows], (n, 4, 4)))
    parts, entries = [], []
    for (instance, fits), reason in zip(solid_rows, reasons):
        if reason is not None:
            out.skip(instance.name, reason)
            continue
        for fit in fits.fits:
            part = world_part(fit, fits.points, instance.matrix)
            parts.append(part)
            entries.append(({"name": instance.name, "object": instance.original, "matrix_world": instance.matrix,
                             "kind": KIND_NAMES[fit.kind], "tolerance": part.tolerance, "faces": fit.face,
                             "face_material": fits.face_material, "slot_terms": instance.terms},
                            instance.terms[min(fits.material_of(fit), len(instance.terms) - 1)],
                            instance.casts_shadow))
    return Solids.of(parts), entries


def loop_triangles(mesh):
    """(triangles (T, 3) vertex ids, their faces (T,)) of a mesh: Blender's own triangulation."""
    if len(mesh.polygons) and not len(mesh.loop_triangles):
        mesh.calc_loop_triangles()
    count = len(mesh.loop_triangles)
    return (_read_indices(mesh.loop_triangles, "vertices", count, 3),
            _read_indices(mesh.loop_triangles, "polygon_index", count))


# Sphere reasons worth keeping beside the solid's: the part is closed and big enough, but its vertices
# or faces are not a sphere's (fitting.geometric_reason), which says what to change to make it one.
NEAR_SPHERE_REASONS = ("its vertices are not on one sphere", "its faces come within", "its centre is not inside")


def solid_or_reason(arrays, mesh, not_a_sphere=None):
    """What a mesh the sphere rule refused (with NotASphere not_a_sphere) is: SolidFits, or a NotASphere
    saying why it is none of the shapes we trace (solid_fitting.SKIPPED). mesh: the evaluated mesh, for
    its triangles when `arrays` does not hold them."""
    if arrays.triangles is not None:  # read already: a face of more than four corners, or edit mode
        triangles, faces = arrays.triangles, arrays.triangle_faces
    elif mesh is not None:
        triangles, faces = loop_triangles(mesh)
    else:
        return NotASphere(f"{SKIPPED}: its triangles could not be read")
    result = decide_solid(arrays, triangles, faces)
    if not isinstance(result, NotASolid):
        return result
    sphere = str(not_a_sphere or "")
    near = any(reason in sphere for reason in NEAR_SPHERE_REASONS)
    return NotASphere(str(result) + (f"; as a sphere: {sphere}" if near else ""))


def render_notes(reading, settings):
    """The reading's notes and those that depend on the settings: one line per scene feature
    the tracer ignores or approximates in this render, those of one kind about many materials
    or lights said once (convert.summarised_notes): what F12, Render to Image, the panel and the
    command line show."""
    notes = list(reading.notes)
    lights = reading.data.lights
    if settings.samples == 1:
        for index, name in enumerate(reading.light_names):
            if lights.is_soft(index):
                notes.append(f"light '{name}': at 1 sample a pixel sees only the light's centre, so its "
                             "shadows are hard; 2 x 2 samples or more sample its shape, angle or radius")
    if not settings.shadows and len(lights):
        notes.append("shadows are off in the settings")
    return summarised_notes(notes)
