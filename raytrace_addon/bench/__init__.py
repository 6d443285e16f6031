"""The speed-against-error benchmark (python -m raytrace_addon bench).

scenes: the benchmark's scene families as core objects (Camera, SceneData), which
blender/build.py turns into the Blender scenes. reference: exact hit distances (fractions) for the hard
cases. report: machine, timings, Markdown/JSON. chart: time against error.
The Blender half (the scenes in bpy, Blender's own renderers timed) is
raytrace_addon/blender/bench_scenes.py: the benchmark imports the Blender layer,
never the other way round, and the add-on runs without this package (the extension
zip leaves it out).
"""
