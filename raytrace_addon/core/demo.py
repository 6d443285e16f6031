"""The built-in demo scene: spheres on a ground plane (or, for the sphere-only tests and benchmarks,
a ground sphere), a sun and a point light."""

import numpy as np

from .camera import Camera, look_at
from .scene import SceneData
from .shading import Lights, Materials
from .solids import Solids, rectangle_part
from .spheres import Shapes

GROUND_RADIUS = 1000.0
# The ground plane's half side: seen from the camera (2.6 high, 8 in front of its middle) its far
# edge, 38 away, lies 3.9 degrees below the horizontal, about where the ground sphere's horizon
# dips (sqrt(2 h / R) = 4.1 degrees at R = 1000, h = 2.6): the sky shows above it as before.
GROUND_HALF_SIDE = 30.0
# The ground the demo shows (./dev demo, the render command, Blender's demo scene, the README).
DEMO_GROUND = "plane"


def demo_scene(ground="sphere"):
    """Plain arrays for a small, recognisable scene: colour, shadows, a highlight, a mirror.

    ground: "sphere" (a ground sphere of radius GROUND_RADIUS: every object a sphere, the
    families the sphere tests and benchmarks hold bit-identical) or "plane" (DEMO_GROUND:
    a flat rectangle at z = 0, a solid after the spheres).
    """
    if ground not in ("sphere", "plane"):
        raise ValueError(f"ground must be 'sphere' or 'plane', not {ground!r}")
    centres = [
        (0.0, 0.0, -GROUND_RADIUS),  # the ground: a huge sphere, a hard case on purpose
        (0.0, 0.0, 1.0),
        (-2.2, 0.8, 0.7),
        (2.0, 0.6, 0.8),
        (0.9, -1.6, 0.45),
    ]
    radii = [GROUND_RADIUS, 1.0, 0.7, 0.8, 0.45]
    shapes = Shapes.spheres(centres, radii)
    # An egg: the last sphere squashed into an ellipsoid.
    egg_matrix = np.diag([0.45, 0.45, 0.7])
    shapes = Shapes(
        np.vstack((shapes.centre, [(-0.9, -1.8, 0.7)])),
        np.concatenate((shapes.matrix, egg_matrix[None])),
    )
    # Terms a Blender Principled BSDF has (docs/scene.md, 'Materials'), so that the
    # demo built in Blender (blender/demo.py) reads back as these numbers: a
    # dielectric's ks = F0 (p + 8) / 8 with F0 <= 0.08, and the mirror a polished
    # metal, whose highlight is the lights' own reflection: ks = km (p + 8) / 8.
    materials = Materials(
        kd=[(0.6, 0.6, 0.55), (0.8, 0.15, 0.1), (0.1, 0.35, 0.8), (0, 0, 0), (0.2, 0.7, 0.2), (0.9, 0.75, 0.2)],
        ks=[(0, 0, 0), (0.5, 0.5, 0.5), (0.4, 0.4, 0.4), (100.8, 100.8, 100.8), (0.2, 0.2, 0.2), (0.4, 0.4, 0.4)],
        p=[1, 64, 32, 1000, 16, 48],
        km=[(0, 0, 0), (0, 0, 0), (0, 0, 0), (0.8, 0.8, 0.8), (0, 0, 0), (0, 0, 0)],
    )
    lights = Lights.from_list([
        {"kind": "SUN", "P": (1.0, 0.95, 0.9), "direction": (-0.4, 0.5, -0.75)},
        {"kind": "POINT", "P": (12.0, 12.0, 14.0), "position": (3.0, -4.0, 4.0)},
    ])
    scene = SceneData(
        shapes, materials, lights,
        # One world colour: in Blender the world is both the background and the ambient Ia.
        ambient=(0.2, 0.26, 0.36), background=(0.2, 0.26, 0.36),
        names=("Ground", "Red", "Blue", "Mirror", "Green", "Egg"),
    )
    return scene if ground == "sphere" else with_ground_plane(scene)


def with_ground_plane(scene, half_side=GROUND_HALF_SIDE):
    """The scene with its shape 0 (a ground sphere, z up) replaced by a square of that half side at the
    sphere's top, of the same material: the spheres keep their order, the plane comes last (solids
    follow the spheres). The demo's and the One Weekend benchmark's ground plane."""
    top = scene.shapes.centre[0] + (0.0, 0.0, scene.shapes.radius[0])
    order = list(range(1, len(scene.shapes))) + [0]
    m = scene.materials
    materials = Materials(**{name: getattr(m, name)[order] for name in vars(m)})
    plane = rectangle_part(top, (half_side, 0.0, 0.0), (0.0, half_side, 0.0))
    names = tuple(scene.names[k] for k in order)
    return SceneData(Shapes(scene.shapes.centre[1:], scene.shapes.matrix[1:]), materials, scene.lights,
                     ambient=scene.ambient, background=scene.background, names=names,
                     casts_shadow=scene.casts_shadow[order], solids=Solids.of([plane]))


def demo_camera(nx=640, ny=360):
    """A perspective camera looking at the demo scene, 16:9, 50 mm on 36 mm film."""
    e = np.array([0.0, -8.0, 2.6])
    u, v, w = look_at(e, (0.0, 0.0, 0.6))
    d = 50.0 / 36.0  # lens / sensor width with the window's width 1
    half_w = 0.5
    half_h = half_w * ny / nx
    return Camera(e, u, v, w, -half_w, half_w, -half_h, half_h, nx, ny, d=d)
