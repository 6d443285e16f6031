"""The Blender layer: bpy's side of the add-on, the part of raytrace_addon that imports bpy,
mathutils, gpu and blf (beside it only the command line and the benchmark load bpy, to run in
Blender). Its bpy-free half, Blender's data as plain arrays, is raytrace_addon.bridge
(tests/test_house.py holds both statements)."""
