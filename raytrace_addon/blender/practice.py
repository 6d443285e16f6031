"""The lecture's practice problems as Blender scenes, with their construction drawn.

build_practice(problem, scene) puts a core.practice.Practice into an empty
scene through the one scene builder (blender/build.py): a camera whose frame,
window and raster the scene reader turns back into the problem's e, u, v, w,
l, r, b, t, nx x ny (non-square pixels through Blender's pixel aspect); the
sphere as a 64 x 32 UV sphere (its vertices lie on the sphere, so the reader
recovers c and R); the problem's sun; and the construction of its first query. `python -m raytrace_addon explain --demo NAME
--save FILE.blend` writes one to open in Blender.
"""

from ..core.practice import explain_practice
from .build import build_scene
from .construction import draw_construction_for


def build_practice(problem, scene):
    """Fill an empty `scene` with the problem's camera, sphere and sun, and draw its first query."""
    build_scene(problem.camera, problem.scene, scene=scene)
    explanation = explain_practice(problem)[0]
    draw_construction_for(scene, problem.camera, explanation)
    return explanation
