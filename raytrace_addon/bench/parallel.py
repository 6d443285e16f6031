"""python -m raytrace_addon.bench.parallel [--size NX NY] [--rounds N] [--only FAMILY ...]

Every benchmark family's core render traced four ways side by side, in interleaved rounds: 1 and
2 worker processes (core.workers, the default) and 1 and 2 threads of this one process, at the
full benchmark's sizes (1920x1080, One Weekend 1200x675) unless --size says otherwise. Then what
the pool costs: the first render with a new pool against a warm one (One Weekend, and a render of
16 x 9 pixels), and the parent's own CPU time during a render (the serial part the workers cannot
share), with Amdahl's prediction from it; under each family the 1- and 2-worker renders' time
stamps (each worker's first tile, its time tracing, idle between tiles and after its last). Last, what the machine itself allows: One Weekend's
1-thread render in two independent processes at once against one alone (--solo runs one such
process), whose ratio bounds every 2-worker ratio above (cores that slow each other down, as two
virtual CPUs on one physical core do, give less than 2x whatever the pool does).
No Blender: the scenes as bench.scenes builds them, read_scene not included (the Blender
benchmark, `python -m raytrace_addon bench`, times the families end to end). Prints the machine's
load average at the start and the end: on a shared machine only the side-by-side ratios count.
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

from ..core import Settings, TileTracer, render
from ..core.workers import pool
from .runner import FULL, HEAVY_SPHERES, WEEKEND_SCENE
from .scenes import bench_scene

FAMILIES = tuple(spec for spec in FULL.families if spec[1] < HEAVY_SPHERES)  # (family, n, nx, ny)
WAYS = {"1 worker": Settings(threads=1), "2 workers": Settings(threads=2),
        "1 thread": Settings(processes=False, threads=1), "2 threads": Settings(processes=False, threads=2)}


def timed_render(camera, scene, settings):
    """Wall seconds of one render, and the parent's own CPU seconds during it."""
    wall, cpu = time.perf_counter(), time.process_time()
    render(camera, scene, settings)
    return time.perf_counter() - wall, time.process_time() - cpu


def family_row(family, n, nx, ny, rounds):
    bench = bench_scene(family, n, nx, ny)
    camera, scene = bench.camera, bench.data
    for settings in WAYS.values():
        render(camera, scene, settings)  # warm-up: the pool started, the scene shared
    walls = {name: [] for name in WAYS}
    parent_cpu = []
    for _ in range(rounds):
        for name, settings in WAYS.items():
            wall, cpu = timed_render(camera, scene, settings)
            walls[name].append(wall)
            if name == "1 worker":
                parent_cpu.append(cpu)
    median = {name: statistics.median(times) for name, times in walls.items()}
    return {"scene": f"{family} {n}", "spheres": len(scene.shapes), **median,
            "serial": statistics.median(parent_cpu) / median["1 worker"]}


def timeline(camera, scene, settings):
    """One render's time stamps: (wall s, {worker pid: (first tile's start after the render's, seconds
    tracing, seconds idle between its tiles, seconds after its last tile)})."""
    start = time.monotonic()
    tracer = TileTracer(camera, scene, settings)
    for _ in tracer.run():
        pass
    end = time.monotonic()
    workers = {}
    for pid, begun, ended in tracer.spans:
        workers.setdefault(pid, []).append((begun, ended))
    where = {}
    for pid, spans in workers.items():
        first, last = min(b for b, _ in spans), max(e for _, e in spans)
        busy = sum(e - b for b, e in spans)
        where[pid] = (first - start, busy, last - first - busy, end - last)
    return end - start, where


def where_line(camera, scene, rounds):
    """The 1- and 2-worker renders' time stamps, the median round by wall time, in milliseconds."""
    parts = []
    for settings in (WAYS["1 worker"], WAYS["2 workers"]):
        runs = sorted((timeline(camera, scene, settings) for _ in range(rounds)), key=lambda run: run[0])
        wall, where = runs[len(runs) // 2]
        if not where:
            parts.append(f"{settings.threads}: wall {1000 * wall:.0f}, every tile traced in this process")
            continue
        columns = zip(*where.values())
        first, busy, idle, tail = ("+".join(f"{1000 * v:.0f}" for v in column) for column in columns)
        parts.append(f"{settings.threads}: wall {1000 * wall:.0f}, first tile at {first}, tracing {busy}, "
                     f"idle between tiles {idle}, after the last {tail}")
    return "  ms, per worker, " + " | ".join(parts)


def first_and_warm(spec, rounds):
    """Medians of a first 2-worker render with a new pool (every pool closed before it) and of the
    same render through the warm pool, interleaved."""
    bench = bench_scene(*spec)
    camera, scene = bench.camera, bench.data
    first, warm = [], []
    for _ in range(rounds):
        pool.close_all()
        first.append(timed_render(camera, scene, WAYS["2 workers"])[0])
        warm.append(timed_render(camera, scene, WAYS["2 workers"])[0])
    return statistics.median(first), statistics.median(warm)


def pool_costs(rounds):
    """What starting the pool adds to a first render (One Weekend at its benchmark size, and 16 x 9
    pixels of the field), and a warm render of 16 x 9 pixels through the pool against the same in this
    process."""
    weekend = first_and_warm(WEEKEND_SCENE, rounds)
    tiny = first_and_warm(("field", 100, 16, 9), rounds)
    bench = bench_scene("field", 100, 16, 9)
    here = statistics.median(timed_render(bench.camera, bench.data, WAYS["1 thread"])[0] for _ in range(rounds))
    return weekend, tiny, here


def solo(spec, rounds, start):
    """`rounds` 1-thread renders of `spec` in this process from wall-clock time `start` on (a warm-up
    before it): [(wall s, CPU s)] of each."""
    bench = bench_scene(*spec)
    settings = WAYS["1 thread"]
    render(bench.camera, bench.data, settings)
    while time.time() < start:
        time.sleep(0.001)
    return [timed_render(bench.camera, bench.data, settings) for _ in range(rounds)]


def _solo_processes(spec, count, rounds):
    """Each of `count` processes' solo() times, the processes started together."""
    start = time.time() + 3.0  # after every process has imported numpy and warmed up
    package_parent = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    # __spec__.name: this module's name also when it runs as `python -m` (__name__ is "__main__" then)
    command = [sys.executable, "-m", __spec__.name, "--solo", str(start), str(rounds), *map(str, spec)]
    processes = [subprocess.Popen(command, stdout=subprocess.PIPE, cwd=package_parent, text=True)
                 for _ in range(count)]
    return [json.loads(process.communicate()[0]) for process in processes]


def machine_pair(spec, rounds):
    """Medians of spec's 1-thread render alone and in two processes at once (wall s, CPU s), alone and
    paired in turn: how much a second busy core slows each one down."""
    alone, paired = [], []
    for _ in range(rounds):
        alone += _solo_processes(spec, 1, 2)[0]
        for times in _solo_processes(spec, 2, 2):
            paired += times
    return tuple(tuple(statistics.median(t[k] for t in times) for k in (0, 1)) for times in (alone, paired))


def amdahl(serial, cores):
    return 1.0 / (serial + (1.0 - serial) / cores)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m raytrace_addon.bench.parallel", description=__doc__.split("\n")[2])
    parser.add_argument("--size", type=int, nargs=2, metavar=("NX", "NY"), help="every family at this size")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--only", nargs="*", help="families to time, e.g. volume_lit")
    parser.add_argument("--solo", nargs=6, metavar=("START", "ROUNDS", "FAMILY", "N", "NX", "NY"),
                        help=argparse.SUPPRESS)  # one process of machine_pair's
    args = parser.parse_args(argv)
    if args.solo:
        start, rounds, family, n, nx, ny = args.solo
        print(json.dumps(solo((family, int(n), int(nx), int(ny)), int(rounds), float(start))))
        return 0
    print(f"{platform.node()}: {os.cpu_count()} cores, {platform.processor() or platform.machine()}; "
          f"medians of {args.rounds} interleaved rounds; load average {os.getloadavg()[0]:.2f} at start")
    print(f"{'scene':<24} {'1 worker':>9} {'2 workers':>9} {'2/1':>6} {'1 thread':>9} {'2 threads':>9} {'2/1':>6} "
          f"{'serial':>7} {'8 cores':>7} {'16 cores':>8}")
    for family, n, nx, ny in FAMILIES:
        if args.only and family not in args.only:
            continue
        nx, ny = args.size or (nx, ny)
        r = family_row(family, n, nx, ny, args.rounds)
        print(f"{r['scene'] + f' {nx}x{ny}':<24} {r['1 worker']:>9.3f} {r['2 workers']:>9.3f} {r['1 worker'] / r['2 workers']:>5.2f}x "
              f"{r['1 thread']:>9.3f} {r['2 threads']:>9.3f} {r['1 thread'] / r['2 threads']:>5.2f}x "
              f"{100 * r['serial']:>6.1f}% {amdahl(r['serial'], 8):>6.2f}x {amdahl(r['serial'], 16):>7.2f}x")
        bench = bench_scene(family, n, nx, ny)
        print(where_line(bench.camera, bench.data, args.rounds))
    (first, warm), (tiny_first, tiny_warm), here = pool_costs(args.rounds)
    print(f"pool: One Weekend {WEEKEND_SCENE[2]}x{WEEKEND_SCENE[3]}, 2 workers: first render with a new pool "
          f"{first:.3f} s, warm {warm:.3f} s (+{first - warm:.3f} s); 16x9: first {tiny_first:.3f} s, "
          f"warm {tiny_warm:.4f} s, in this process {here:.4f} s")
    (alone, alone_cpu), (paired, paired_cpu) = machine_pair(WEEKEND_SCENE, args.rounds)
    print(f"machine: One Weekend's 1-thread render alone {alone:.3f} s ({alone_cpu:.3f} s CPU), two at once in "
          f"two processes {paired:.3f} s each ({paired_cpu:.3f} s CPU): at most {2 * alone / paired:.2f}x from "
          f"2 workers here")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    pool.close_all()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
