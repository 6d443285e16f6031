"""Register and unregister every Blender class of the add-on, leaving nothing behind."""

import bpy

from . import construction, engine, exercise, operators, panels, pick, properties, verify_ops

# In dependency order: the PropertyGroup before what reads it, panels last.
MODULES = (properties, engine, operators, verify_ops, construction, pick, exercise, panels)

# The render engine's class is registered on its own (engine.register_engine): it must
# outlive an unregister that comes during a render.
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(
    tuple(cls for module in MODULES for cls in module.classes if cls is not engine.RaytraceRenderEngine)
)


def register():
    _register_classes()
    engine.register_engine()
    properties.register()
    engine.register()


def unregister():
    engine.unregister()
    properties.unregister()
    _unregister_classes()
    engine.unregister_engine()
