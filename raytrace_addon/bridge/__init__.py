"""The bpy-free half of the Blender layer: Blender's data as plain arrays to and from the core.

raytrace_addon.blender reads values out of bpy and hands them here as numbers and numpy arrays
(or objects read by attribute); what comes back goes to the core or into Blender. Nothing here
imports bpy, mathutils, gpu or blf, so all of it is tested without bpy (tests/bridge/).
"""
