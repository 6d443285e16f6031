"""The material of a hit, looked up per hit, not per shape: an object whose faces wear more than one
material gives each hit the material of the face a ray from the object's centre leaves through.

For a convex mesh around its centre that face is the one whose plane n_f . x = h_f (h_f > 0) the
ray x = t u meets first: the smallest positive h_f / (n_f . u). A sphere traced from a UV sphere's
faces gets, at each hit, the material of the face over which the hit lies, as Cycles shows the mesh.
leaving_face is the spheres' lookup; a hit on a flat or convex solid wears the material of the
face it lies on (core.solid_materials). hit_material_rows is the one lookup for both.
"""

from dataclasses import dataclass, fields

import numpy as np

from . import vectors
from .shading import Materials
from .solid_materials import SolidFaceMaterials, solid_hit_rows

# Directions x faces compared at once: bounded memory (8 MiB of float64).
_PAIRS = 1 << 20


@dataclass
class FaceMaterials:
    """Per-face materials of the spheres (objects) whose faces wear more than one.

    objects: (s,) the object rows; start: (s + 1,) each one's faces in the face arrays;
    normal (F, 3) unit normals and height (F,) plane distances of the faces in the object's
    own unit-sphere frame (u = M^-1 (p - c)); material: (F,) row of each face in `materials`,
    the table of these faces' own materials (the scene's material table appends it).
    solids: the flat and convex solids' faces (core.solid_materials; None: none), whose material
    rows are rows of `materials` too.
    """

    objects: np.ndarray
    start: np.ndarray
    normal: np.ndarray
    height: np.ndarray
    material: np.ndarray
    materials: Materials
    solids: SolidFaceMaterials = None

    def __post_init__(self):
        self.objects = np.asarray(self.objects, dtype=np.int64).reshape(-1)
        self.start = np.asarray(self.start, dtype=np.int64).reshape(-1)
        self.normal = np.asarray(self.normal, dtype=np.float64).reshape(-1, 3)
        self.height = np.asarray(self.height, dtype=np.float64).reshape(-1)
        self.material = np.asarray(self.material, dtype=np.int64).reshape(-1)
        if len(self.start) != len(self.objects) + 1 or self.start[-1] != len(self.normal):
            raise ValueError("start must hold each object's first face and the face count")

    @property
    def empty(self):
        """Whether no object has per-face materials."""
        return not len(self.objects) and (self.solids is None or not len(self.solids))


def leaving_face(normal, height, u):
    """Of directions u (m, 3) from a convex mesh's centre, the face each leaves through: the index
    into normal (F, 3) and height (F,) of the smallest positive h_f / (n_f . u)."""
    u = np.asarray(u, dtype=np.float64).reshape(-1, 3)
    out = np.zeros(len(u), dtype=np.int64)
    step = max(1, _PAIRS // max(1, len(height)))
    for first in range(0, len(u), step):
        cosine = u[first:first + step] @ normal.T
        with np.errstate(divide="ignore", invalid="ignore"):
            reach = np.where(cosine > 0, height / cosine, np.inf)
        out[first:first + step] = np.argmin(reach, axis=1)
    return out


def material_table(materials, face_materials):
    """The materials every hit's row indexes: the objects' own, then the faces' (one table, so the
    integrator gathers once)."""
    if face_materials is None or face_materials.empty:
        return materials
    extra = face_materials.materials
    return Materials(**{name: np.concatenate((getattr(materials, name), getattr(extra, name)))
                        for name in (field.name for field in fields(Materials))})


def hit_material_rows(scene, object_index, position):
    """Per hit, its row in scene.material_table: its object's own, or for a sphere with per-face
    materials the face its direction from the centre leaves through, for a solid the face it lies
    on (object_index itself when no object has them, so single-material scenes shade exactly as
    before)."""
    faces = scene.face_materials
    if faces is None or faces.empty:
        return object_index
    rows = np.array(object_index, dtype=np.int64)
    if faces.solids is not None:
        solid_hit_rows(faces.solids, scene.solids, len(scene.shapes), object_index, position, rows, scene.n_objects)
    shapes = scene.shapes
    for s, obj in enumerate(faces.objects):
        on = np.flatnonzero(object_index == obj)
        if not len(on):
            continue
        u = (vectors.rows(position, on) - shapes.centre[obj]) @ shapes.inverse[obj].T
        own = slice(faces.start[s], faces.start[s + 1])
        rows[on] = scene.n_objects + faces.material[own][leaving_face(faces.normal[own], faces.height[own], u)]
    return rows
