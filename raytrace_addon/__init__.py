"""raytrace_addon: the textbook ray tracer (Shirley & Marschner, chapter 4) for Blender.

raytrace_addon.core is the bpy-free tracer; raytrace_addon.bridge turns Blender's
data into the core's plain arrays and back, without bpy; raytrace_addon.blender is
the add-on's part that imports bpy, and is loaded only when Blender registers the
add-on or when the public API below is called.
"""

bl_info = {
    "name": "Ray Tracer (e/u/v/w)",
    "author": "raytrace_addon developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Properties > Render, and 3D View > Sidebar > Ray Tracer",
    "description": "The textbook ray tracer on the scene's camera and UV spheres, checked against Blender",
    "category": "Render",
}


# The name scripts import the API by. The legacy add-on is this package; an extension's is
# bl_ext.<repository>.raytrace_addon.raytrace_addon, whose repository differs from one
# installation to the next: while it is enabled, this name points at it.
SCRIPT_NAME = "raytrace_addon"


def register():
    import sys

    from .blender import registration

    registration.register()
    if __name__ != SCRIPT_NAME and sys.modules.get(SCRIPT_NAME) is None:
        sys.modules[SCRIPT_NAME] = sys.modules[__name__]


def unregister():
    import sys

    from .blender import registration

    registration.unregister()
    if __name__ != SCRIPT_NAME and sys.modules.get(SCRIPT_NAME) is sys.modules[__name__]:
        del sys.modules[SCRIPT_NAME]


def trace_scene(scene=None, depsgraph=None, **settings):
    """Trace a Blender scene; see README.md, 'Python API'."""
    from .blender.api import trace_scene as _trace_scene

    return _trace_scene(scene=scene, depsgraph=depsgraph, **settings)


def verify_scene(scene=None, depsgraph=None, max_rays=None, **settings):
    """Check our rays against Blender's scene.ray_cast; see README.md."""
    from .blender.verify import verify_scene as _verify_scene

    return _verify_scene(scene=scene, depsgraph=depsgraph, max_rays=max_rays, **settings)


def explain_pixel(scene, i, j, **settings):
    """The lecture's solution steps for pixel (i, j) of a Blender scene."""
    from .blender.explain import explain_pixel as _explain_pixel

    return _explain_pixel(scene, i, j, **settings)
