"""scene.raytrace: the tracer's settings, saved with the .blend file.

Field names follow core.Settings where they map one to one; api.settings_from_scene
turns them into Settings keys (precision -> dtype).
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, PointerProperty, StringProperty

from ..bridge.convert import render_size

VIEW_MODES = (
    ("SHADED", "Shaded", "The shaded image: L = ka Ia + sum of kd I max(0, n.l) + ks I max(0, n.h)^p, plus mirror"),
    ("NORMALS", "Normals", "The unit normal n at the first hit, mapped from [-1, 1] to [0, 1] per axis"),
    ("DEPTH", "Depth", "The hit distance t along each viewing ray, near white, far dark"),
    ("OBJECT_ID", "Object ID", "A distinct flat colour per sphere that the viewing ray hits first"),
    ("ERROR", "Error vs Blender", "Hit-distance disagreement with Blender's own ray_cast, by class"),
)


def chosen_pixel(scene):
    """The pixel (i, j) to explain and draw: -1 (the default) is the middle of the raster.

    The corner (0, 0) is usually background, and the middle follows the render size. (A
    computed default through get/set functions crashed the bpy 4.2 module at exit.)
    """
    settings = scene.raytrace
    render = scene.render
    nx, ny = render_size(render.resolution_x, render.resolution_y, render.resolution_percentage)
    i, j = settings.explain_pixel_i, settings.explain_pixel_j
    return (nx // 2 if i < 0 else i), (ny // 2 if j < 0 else j)


class RaytraceSettings(bpy.types.PropertyGroup):
    samples: IntProperty(
        name="Samples",
        description="k: k x k stratified samples per pixel (1 = the textbook's pixel centre)",
        default=1, min=1, soft_max=8, max=32,
    )
    precision: EnumProperty(
        name="Precision",
        description="Floating-point type of the ray-sphere arithmetic",
        items=(
            ("float64", "float64", "Double precision"),
            ("float32", "float32", "Single precision, as Blender's own ray casts"),
        ),
        default="float64",
    )
    method: EnumProperty(
        name="Roots",
        description="How t1, t2 are solved from A t^2 + B t + C = 0",
        items=(
            ("robust", "Robust", "Discriminant from the ray's distance to the centre, stable roots"),
            ("textbook", "Textbook", "D = B^2 - 4AC and t = (-B -+ sqrt(D)) / 2A, as in the lecture"),
        ),
        default="robust",
    )
    shadows: BoolProperty(name="Shadows", description="Cast a shadow ray towards every light", default=True)
    specular: BoolProperty(name="Specular", description="Blinn-Phong highlights ks max(0, n.h)^p", default=True)
    reflection_depth: IntProperty(
        name="Reflection Depth", description="Mirror bounces r = d - 2(d.n)n followed (Light Paths > Max Bounces)",
        default=2, min=0, max=16,
    )
    view_mode: EnumProperty(
        name="View", description="What Render to Image writes into the image", items=VIEW_MODES, default="SHADED",
    )
    image_name: StringProperty(
        name="Image", description="Image datablock that Render to Image writes into", default="Raytrace",
    )
    explain_pixel_i: IntProperty(
        name="i", description="Column of the pixel to explain and draw (0 = left; -1: the middle column)",
        default=-1, min=-1,
    )
    explain_pixel_j: IntProperty(
        name="j", description="Row of the pixel to explain and draw (0 = bottom; -1: the middle row)",
        default=-1, min=-1,
    )
    exercise_kind: EnumProperty(
        name="Exercise", description="Which of the lecture's practice problems to set",
        items=(("frame", "Camera Frame", "u, v, w from a view direction and an up vector"),
               ("plane", "Image Plane", "The image plane's area, a pixel's u, v and ray origin"),
               ("sphere", "Ray and Sphere", "A, B, C, D, t1, t2, the hit, n and Lambert's L"),
               ("projection", "Projections", "One pixel's orthographic and perspective rays")),
        default="sphere",
    )
    exercise_seed: IntProperty(name="Seed", description="Which problem of the kind: the same on every machine",
                               default=0, min=0)
    exercise_answers: StringProperty(name="Answers", description="The Text with a student's answers (JSON)")
    exercise_student: StringProperty(name="Student Code",
                                     description="The Text with a student's viewing_ray, intersect and lambert")

def register():
    bpy.types.Scene.raytrace = PointerProperty(type=RaytraceSettings, name="Ray Tracer")


def unregister():
    del bpy.types.Scene.raytrace


classes = (RaytraceSettings,)
