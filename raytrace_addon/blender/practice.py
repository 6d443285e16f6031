"""The lecture's practice problems as Blender scenes, with their construction drawn.

build_practice(problem, scene) puts a core.practice.Practice into an empty
scene: a camera whose frame, window and raster the scene reader turns back into
the problem's e, u, v, w, l, r, b, t, nx x ny (non-square pixels through
Blender's pixel aspect); the sphere as a 64 x 32 UV sphere (its vertices lie on
the sphere, so the reader recovers c and R); the problem's sun; and the
construction of its first query. `python -m raytrace_addon explain --demo NAME
--save FILE.blend` writes one to open in Blender.
"""

import bpy
import bmesh  # noqa: I001  (bmesh exists only once bpy is imported)
from mathutils import Matrix, Vector

from ..core.practice import explain_practice
from .construction import draw_construction_for
from .convert import camera_settings, frame_matrix, light_strength

def _frame_matrix(camera):
    return Matrix(frame_matrix(camera).tolist())


def build_practice(problem, scene):
    """Fill an empty `scene` with the problem's camera, sphere and sun, and draw its first query."""
    camera = problem.camera
    data = bpy.data.cameras.new(problem.name)
    settings, (nx, ny), (aspect_x, aspect_y) = camera_settings(camera)
    for key, value in settings.items():
        setattr(data, key, value)
    camera_object = bpy.data.objects.new(f"{problem.name} camera", data)
    camera_object.matrix_world = _frame_matrix(camera)
    scene.collection.objects.link(camera_object)
    scene.camera = camera_object
    render = scene.render
    render.resolution_x, render.resolution_y, render.resolution_percentage = nx, ny, 100
    render.pixel_aspect_x, render.pixel_aspect_y = aspect_x, aspect_y
    shapes = problem.scene.shapes
    for k, name in enumerate(problem.scene.names):
        mesh = bpy.data.meshes.new(name)
        bm = bmesh.new()
        bmesh.ops.create_uvsphere(bm, u_segments=64, v_segments=32, radius=float(shapes.radius[k]))
        bm.to_mesh(mesh)
        bm.free()
        sphere = bpy.data.objects.new(name, mesh)
        sphere.location = tuple(shapes.centre[k])
        scene.collection.objects.link(sphere)
    lights = problem.scene.lights
    for k in range(len(lights)):
        sun = bpy.data.lights.new(f"Sun {k}", "SUN")
        sun.color, sun.energy = light_strength(lights.P[k], "SUN")
        sun.angle = 0.0  # the problem's parallel light: no cone of directions
        sun_object = bpy.data.objects.new(f"Sun {k}", sun)
        # A sun shines along its local -Z.
        sun_object.rotation_euler = Vector(tuple(lights.direction[k])).to_track_quat("-Z", "Y").to_euler()
        sun_object.location = tuple(camera.e)
        scene.collection.objects.link(sun_object)
    explanation = explain_practice(problem)[0]
    draw_construction_for(scene, camera, explanation)
    return explanation
