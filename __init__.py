"""Blender extension entry point (blender_manifest.toml sits here); the add-on is the raytrace_addon package.

Its API is also here (bl_ext.<repository>.raytrace_addon.trace_scene ...); scripts reach it as
`import raytrace_addon` while the extension is enabled (raytrace_addon.register)."""

from .raytrace_addon import explain_pixel, register, trace_scene, unregister, verify_scene  # noqa: F401
