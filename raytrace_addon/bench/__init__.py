"""The speed-against-error benchmark (python -m raytrace_addon bench).

scenes: the benchmark scenes as plain parameters, turned into core data and
Blender scenes alike. reference: exact hit distances (fractions) for the hard
cases. report: machine, timings, Markdown/JSON. chart: time against error.
The Blender half (the scenes in bpy, Blender's own renderers timed) is
raytrace_addon/blender/bench_scenes.py; only the bench command loads it.
"""
