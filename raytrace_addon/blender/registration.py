"""Register and unregister every Blender class of the add-on, leaving nothing behind."""

import bpy

from ..core.workers import interpreter, pool
from . import construction_ops, engine, exercise, operators, panels, pick, properties, verify_ops

# In dependency order: the PropertyGroup before what reads it, panels last.
MODULES = (properties, engine, operators, verify_ops, construction_ops, pick, exercise, panels)

# The render engine's class is registered on its own (engine.register_engine): it must
# outlive an unregister that comes during a render.
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(
    tuple(cls for module in MODULES for cls in module.classes if cls is not engine.RaytraceRenderEngine)
)


@bpy.app.handlers.persistent
def close_workers(*_):
    """A file is loaded: its scenes start their own workers (atexit closes them when Blender quits,
    which unregisters no add-on)."""
    pool.close_all()


def register():
    _register_classes()
    engine.register_engine()
    properties.register()
    engine.register()
    interpreter.blender_binary = bpy.app.binary_path  # its bundled Python, the last candidate
    bpy.app.handlers.load_pre.append(close_workers)


def unregister():
    if close_workers in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(close_workers)
    pool.close_all()
    engine.unregister()
    properties.unregister()
    _unregister_classes()
    engine.unregister_engine()
