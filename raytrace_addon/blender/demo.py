"""The built-in demo scene as a real Blender scene, built from core.demo's numbers.

build_demo_scene(nx, ny) makes a new empty file holding core.demo's spheres
(64 x 32 UV sphere meshes) on its ground plane (a flat mesh), camera, lights and world through the one scene
builder (blender/build.py), so that the scene reader (docs/scene.md) gives back
core.demo's numbers: core.demo stays the one place they are written down.
"""

from ..core.demo import DEMO_GROUND, demo_camera, demo_scene
from .build import build_scene


def build_demo_scene(nx=640, ny=360):
    """core.demo's scene in a new empty file (the current one is replaced); returns the scene.

    Raises ValueError when core.demo holds something a Blender scene cannot say
    (an ambient Ia other than the background, a material no Principled BSDF has).
    """
    return build_scene(demo_camera(nx, ny), demo_scene(DEMO_GROUND))
