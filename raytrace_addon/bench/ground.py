"""The One Weekend scene on its ground sphere and on a ground plane, timed side by side.

    python -m raytrace_addon.bench.ground [--size 640x360] [--rounds 5] [--threads 1] [--workers]

Each round renders both scenes, in alternating order, in this process (the same warm
caches for both; CPU seconds with 1 thread, wall seconds with more) or with --workers in
the worker processes, as a render from Blender goes (wall seconds, the pool started
before the first round); prints each one's times, their medians and the ratio plane / sphere,
with the machine's load average at the start and the end. The plane replaces the
sphere of radius 1000 (its top at z = 0, the same material); every other sphere, light
and setting is the benchmark's.
"""

import argparse
import os
import platform
import time

import numpy as np

from ..core import Settings, render
from .scenes import weekend_scene


def timed(camera, data, settings):
    clock = time.process_time if settings.threads == 1 and not settings.processes else time.perf_counter
    start = clock()
    render(camera, data, settings)
    return clock() - start


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m raytrace_addon.bench.ground", description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--workers", action="store_true", help="trace in worker processes (wall seconds)")
    args = parser.parse_args(argv)
    nx, ny = (int(x) for x in args.size.split("x"))
    settings = Settings(threads=args.threads, processes=args.workers)
    scenes = {ground: weekend_scene(nx, ny, ground=ground) for ground in ("sphere", "plane")}
    load = os.getloadavg()
    times = {ground: [] for ground in scenes}
    if args.workers:
        render(scenes["sphere"].camera, scenes["sphere"].data, settings)  # the pool started
    for r in range(args.rounds):
        for ground in (("sphere", "plane") if r % 2 == 0 else ("plane", "sphere")):
            times[ground].append(timed(scenes[ground].camera, scenes[ground].data, settings))
    clock = (f"wall s ({args.threads} worker processes)" if args.workers
             else "CPU s (1 thread)" if args.threads == 1 else f"wall s ({args.threads} threads)")
    print(f"One Weekend at {nx} x {ny}, {clock}, {args.rounds} rounds alternating, "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    for ground, values in times.items():
        print(f"  ground {ground}: " + " ".join(f"{t:.3f}" for t in values) + f"  median {np.median(values):.3f}")
    print(f"  plane / sphere: {np.median(times['plane']) / np.median(times['sphere']):.3f}")
    print(f"  load average {load[0]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
