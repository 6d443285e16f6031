"""A generated exercise as Blender scenes: one scene per camera the problem uses, each built
by blender/practice.py as the practice problems are, construction drawn; the problem's kind
and seed are kept on the scene ("raytrace_exercise") so the Teaching panel can show its
statement, and its solution only when asked."""

import bpy

from .practice import build_practice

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
