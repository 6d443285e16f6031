"""How long read_scene takes on 500 sphere objects: a first read, then a second after moving
every object (none re-modelled). A measurement, not a test (timings on shared machines are
not assertions):

    python tests/blender/read_speed.py [--copies | --shared] [--rounds N] [--root CHECKOUT]
    blender -b --factory-startup --python tests/blender/read_speed.py -- [--copies | --shared] [--rounds N] [--root CHECKOUT]

Each of the 500 objects is a 32 x 16 UV sphere with its own mesh, of its own radius, and its own
material, a Principled BSDF, placed at random: 500 geometries to fit. --copies: the meshes are
copies of one unit sphere (as Shift+D makes them: one geometry to fit); --shared: one mesh and one
material for all. Prints the best of N rounds (default 3; more on a loaded machine, where other
processes on the same cores stretch even the CPU time of a run): the CPU time of the reading thread,
beside the process's CPU time and the wall time (a loaded machine stretches the wall time most).
A first read starts with nothing kept (scene.clear_caches).
"""

import math
import os
import sys
import time

args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
root = args[args.index("--root") + 1] if "--root" in args else os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__))))
sys.path.insert(0, root)

import bpy  # noqa: E402
import bmesh  # noqa: E402
import numpy as np  # noqa: E402

from raytrace_addon.blender import scene as reader  # noqa: E402

COUNT = 500


def build(shared, copies):
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    camera.location, camera.rotation_euler = (0.0, -60.0, 0.0), (math.pi / 2, 0.0, 0.0)
    rng = np.random.default_rng(0)
    mesh = None
    for k in range(COUNT):
        if mesh is None or not shared:
            if copies and mesh is not None:
                mesh = mesh.copy()
                mesh.materials.clear()
            else:
                mesh = bpy.data.meshes.new(f"Sphere{k}")
                bm = bmesh.new()
                bmesh.ops.create_uvsphere(bm, u_segments=32, v_segments=16, radius=1.0 + k / COUNT)
                bm.to_mesh(mesh)
                bm.free()
            material = bpy.data.materials.new(f"Material{k}")
            if material.node_tree is None:  # Blender 3.4: a Principled BSDF, as its New button makes
                material.use_nodes = True
            mesh.materials.append(material)
        obj = bpy.data.objects.new(f"Sphere{k}", mesh)
        obj.location, obj.scale = rng.uniform(-20.0, 20.0, 3), (0.3, 0.3, 0.3)
        scene.collection.objects.link(obj)
    return scene


def timed_read(scene):
    """(thread CPU, process CPU, wall) seconds of one read_scene. The reader runs on this thread
    alone; the process's CPU time also counts Blender's worker threads, which may still be spinning
    after the depsgraph evaluation that comes before the read (up to twice the wall time seen)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    wall, cpu, thread = time.perf_counter(), time.process_time(), time.thread_time()
    reading = reader.read_scene(scene, depsgraph)
    assert len(reading.data.names) == COUNT, reading.skipped[:3]
    return time.thread_time() - thread, time.process_time() - cpu, time.perf_counter() - wall


def move_all(scene, dz):
    for obj in scene.objects:
        if obj.type == "MESH":
            obj.location.z += dz


def main():
    shared, copies = "--shared" in args, "--copies" in args
    scene = build(shared, copies)
    first, second = [], []
    for _ in range(int(args[args.index("--rounds") + 1]) if "--rounds" in args else 3):
        # An older checkout (--root, to compare with) keeps only the fits.
        (reader.clear_caches if hasattr(reader, "clear_caches") else reader.FITS.clear)()
        move_all(scene, 0.01)
        first.append(timed_read(scene))
        move_all(scene, 0.5)
        second.append(timed_read(scene))
    (t1, c1, w1), (t2, c2, w2) = min(first), min(second)
    print(f"read_scene, {COUNT} spheres ({'one shared mesh' if shared else 'copies of one mesh' if copies else 'a mesh each'}), Blender "
          f"{bpy.app.version_string}: first read {1e3 * t1:.0f} ms CPU ({1e3 * c1:.0f} ms process CPU, "
          f"{1e3 * w1:.0f} ms wall), second read, all moved {1e3 * t2:.0f} ms CPU ({1e3 * c2:.0f} ms process "
          f"CPU, {1e3 * w2:.0f} ms wall); load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


main()
