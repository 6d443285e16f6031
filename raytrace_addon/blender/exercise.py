"""A generated exercise as Blender scenes: one scene per camera the problem uses, each built
by blender/practice.py as the practice problems are, construction drawn; the problem's kind
and seed are kept on the scene ("raytrace_exercise") so the Teaching panel can show its
statement, and its solution only when asked."""

import bpy
import numpy as np
from mathutils import Matrix, Vector

from .build import RINGS, SEGMENTS, uv_sphere_mesh
from .practice import build_practice
from .scene import own_depsgraph

EXERCISE_KEY = "raytrace_exercise"


def build_exercise(exercise, scene):
    """Fill the empty `scene` with the exercise's first camera's scene, and a new scene for
    each further camera (projection: orthographic, then perspective); returns the scenes."""
    scenes = []
    for number, practice in enumerate(exercise.practices):
        target = scene if number == 0 else bpy.data.scenes.new(practice.name)
        target.name = practice.name
        build_practice(practice, target)
        target[EXERCISE_KEY] = exercise.name
        scenes.append(target)
    return scenes


def ray_cast_distances(cases):
    """Blender's own scene.ray_cast for each (e, d, c, R) of the grader's intersect cases, on a
    64 x 32 UV sphere of centre c and radius R in a scene of its own (removed afterwards, with
    its mesh: the open file is left as it was): t = (distance along d / |d|), None on a miss."""
    scene = bpy.data.scenes.new("raytrace grading")
    mesh = uv_sphere_mesh("raytrace grading sphere", SEGMENTS, RINGS)
    obj = bpy.data.objects.new("raytrace grading sphere", mesh)
    scene.collection.objects.link(obj)
    found = []
    try:
        for e, d, c, R in cases:
            obj.matrix_world = Matrix.LocRotScale(Vector(c), None, Vector((R, R, R)))
            depsgraph = own_depsgraph(scene)
            depsgraph.update()
            length = float(np.linalg.norm(d))
            hit, location, *_ = scene.ray_cast(depsgraph, Vector(e), Vector(np.asarray(d) / length))
            found.append(float((Vector(location) - Vector(e)).length) / length if hit else None)
    finally:
        bpy.data.objects.remove(obj)
        bpy.data.meshes.remove(mesh)
        bpy.data.scenes.remove(scene)
    return found
