"""Speed of verification against the ray_cast calls it makes (a measurement, not a test).

    .venv/bin/python tests/blender/verify_speed.py [NX NY SPHERES]
    blender -b --factory-startup --python tests/blender/verify_speed.py -- [NX NY SPHERES]

Builds SPHERES 32 x 16 UV spheres in front of a camera (default 640 x 480, 100
spheres) with one point light, verifies every pixel and prints how long the
scene.ray_cast calls took, how long everything else did, and their ratio.
"""

import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

import bpy  # noqa: E402
import numpy as np  # noqa: E402

from raytrace_addon.blender.build import uv_sphere_mesh  # noqa: E402
from raytrace_addon.blender.verify import verify_scene  # noqa: E402


def build(nx, ny, count, seed=0):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = nx, ny, 100
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    camera.location, camera.rotation_euler = (0.0, -30.0, 0.0), (np.pi / 2, 0.0, 0.0)
    mesh = uv_sphere_mesh("Ball", 32, 16, smooth=False)
    rng = np.random.default_rng(seed)
    for k in range(count):
        ball = bpy.data.objects.new(f"Ball{k}", mesh)
        scene.collection.objects.link(ball)
        ball.location = (rng.uniform(-10, 10), rng.uniform(-5, 15), rng.uniform(-7, 7))
        ball.scale = (rng.uniform(0.5, 2.0),) * 3
    light = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
    scene.collection.objects.link(light)
    light.location = (8.0, -20.0, 12.0)
    return scene


def main():
    # A Blender binary passes its own options in sys.argv; its script's come after "--".
    if "--" in sys.argv or "--python" in sys.argv:
        args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    else:
        args = sys.argv[1:]
    nx, ny, count = (int(a) for a in args) if args else (640, 480, 100)
    scene = build(nx, ny, count)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    start = time.perf_counter()
    report = verify_scene(scene, depsgraph, image_name=None)
    total = time.perf_counter() - start
    print("\n".join(report.summary()))
    print(f"Blender {bpy.app.version_string}, {nx} x {ny}, {count} spheres: "
          f"{report.primary_rays + report.shadow_rays} ray_cast calls in {report.time_blender:.2f} s; "
          f"our trace {report.time_ours:.2f} s; verify_scene in all {total:.2f} s = "
          f"{total / report.time_blender:.2f} x the ray_cast time "
          f"({report.overhead_ratio:.2f} x without our trace)")


main()
