"""The benchmark run: scenes x configurations x baselines, then errors, targets and output.

Needs bpy (Blender as a module, or run inside Blender). Every number in one run
comes from the same process, the same scenes and the same machine.
"""

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..outputs import atomic_output, write_text
from ..core import Materials, SceneData, Settings, render
from ..core.spheres import ROOT_METHODS
from . import report
from .reference import exact_distance, hard_case_errors, hard_cases
from .scenes import bench_scene, covered_image_areas

RESOLUTIONS = ((640, 480), (1920, 1080))
SPHERE_COUNTS = (1, 10, 100, 1000)
ALL_CONFIGS = tuple((dtype, method, k) for dtype in ("float64", "float32")
                    for method in ("robust", "textbook") for k in (1, 2, 4))
TARGET_SCENE = (100, 1920, 1080, True)
BIG_SCENE = (1000, 1920, 1080, True)
MEMORY_SCENE = (1000, 3840, 2160)
MEMORY_LIMIT = 1 << 30


@dataclass(frozen=True)
class Plan:
    mode: str
    scenes: tuple  # (n_spheres, nx, ny)
    shadows: tuple
    configs: tuple  # (dtype, method, k)
    runs: int
    ray_cast_rays: int  # at most this many rays per per-ray baseline, the rest extrapolated
    bvh_rays: int
    verify_rays: int
    chart_scene: tuple
    families: tuple  # (family, n, nx, ny): timed end to end beside Cycles and Workbench
    family_rounds: int
    terms: tuple  # (term, family, n, nx, ny): ours with and without the term


FULL = Plan(
    mode="full", scenes=tuple((n, nx, ny) for nx, ny in RESOLUTIONS for n in SPHERE_COUNTS),
    shadows=(True, False), configs=ALL_CONFIGS, runs=3, ray_cast_rays=40_000, bvh_rays=200_000,
    verify_rays=10_000, chart_scene=TARGET_SCENE,
    families=(("field", 100, 1920, 1080), ("volume", 100, 1920, 1080), ("volume", 1000, 1920, 1080),
              ("volume", 10000, 1920, 1080), ("volume_lit", 100, 1920, 1080), ("volume_lit", 1000, 1920, 1080),
              ("weekend", 11, 1200, 675), ("mirrors", 100, 1920, 1080)),
    family_rounds=3,
    terms=(("shadows", "volume", 1000, 1920, 1080), ("mirrors", "mirrors", 100, 1920, 1080),
           ("glass", "weekend", 11, 1200, 675)),
)
QUICK = Plan(
    mode="quick", scenes=((1, 640, 480), (100, 640, 480)), shadows=(True,),
    configs=(("float64", "robust", 1), ("float32", "robust", 1), ("float64", "textbook", 1),
             ("float32", "textbook", 1), ("float64", "robust", 2)),
    runs=3, ray_cast_rays=10_000, bvh_rays=50_000, verify_rays=4_000, chart_scene=(100, 640, 480, True),
    families=(("field", 100, 480, 270), ("volume", 100, 480, 270), ("volume_lit", 100, 480, 270),
              ("weekend", 3, 400, 225), ("mirrors", 100, 480, 270)),
    family_rounds=1,
    terms=(("shadows", "volume", 100, 480, 270), ("mirrors", "mirrors", 100, 480, 270),
           ("glass", "weekend", 3, 400, 225)),
)
# From this many spheres a family scene is timed once per renderer without a warm-up
# (the volume of 10000: about a minute per renderer on 2 cores), to keep the full run short.
HEAVY_SPHERES = 10_000
# What ours traces in the families: the add-on's default settings (as F12 renders on 2 cores).
FAMILY_SETTINGS = Settings()
# Ours again, end to end, in the other ways of tracing tiles: "ours" is 2 worker processes.
PARALLEL_SETTINGS = {"ours 1 worker": Settings(threads=1), "in-process 1 thread": Settings(processes=False, threads=1),
                     "in-process 2 threads": Settings(processes=False, threads=2)}
# The families' targets (issue 12), on the full run's scenes.
WEEKEND_SCENE = ("weekend", 11, 1200, 675)
VOLUME_SCENE, BIG_VOLUME_SCENE = ("volume", 100, 1920, 1080), ("volume", 1000, 1920, 1080)


_STARTED = time.perf_counter()


def log(message):
    print(f"[{time.perf_counter() - _STARTED:6.1f} s] {message}", flush=True)


def timed(fn, runs):
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return times


def settings_of(dtype, method, k, shadows, threads=None):
    extra = {} if threads is None else {"threads": threads}
    return Settings(samples=k, dtype=dtype, method=method, shadows=shadows, specular=False,
                    reflection_depth=0, **extra)


def scene_row(kind, name, n, nx, ny, shadows, times, **extra):
    return {"kind": kind, "name": name, "n_spheres": n, "nx": nx, "ny": ny, "shadows": shadows,
            **report.summarise(times), **extra}


def build_blender(blender_side, bench):
    """The Blender half of a benchmark scene (bench.scenes.BenchScene), built from its core objects."""
    return blender_side.build_scene(bench.camera, bench.data, bench.segments, bench.rings)


def per_ray_baselines(blender_side, scene, n, nx, ny, plan):
    """scene.ray_cast and BVHTree loops over all pixels, or a sample of them scaled up."""
    total = nx * ny
    rows = []
    pixels = blender_side.sample_pixels(nx, ny, plan.ray_cast_rays)
    seconds = blender_side.ray_cast_loop(scene, pixels)
    rows.append(dict(name="Blender scene.ray_cast per ray", seconds=seconds * total / len(pixels),
                     extrapolated=len(pixels) < total, rays_sampled=len(pixels)))
    pixels = blender_side.sample_pixels(nx, ny, plan.bvh_rays)
    build, cast = blender_side.bvh_loop(scene, pixels)
    rows.append(dict(name="mathutils BVHTree per ray (build included)", seconds=build + cast * total / len(pixels),
                     extrapolated=len(pixels) < total, rays_sampled=len(pixels), build_seconds=build))
    return rows


def verify_errors(scene, depsgraph, plan, dtype, method):
    """Worst |t_ours - t_blender| / bound and genuine mismatches from the verification classes."""
    from ..blender.api import trace_scene
    from ..blender.verify import verify_result

    settings = dict(samples=1, dtype=dtype, method=method, shadows=True, specular=False, reflection_depth=0)
    result = trace_scene(scene, depsgraph, **settings)
    checked = verify_result(result, scene, depsgraph, Settings(**settings), plan.verify_rays)
    return {"worst_fraction": checked.worst_fraction, "genuine": checked.genuine,
            "primary": checked.primary_counts, "shadow": checked.shadow_counts,
            "primary_rays": checked.primary_rays, "shadow_rays": checked.shadow_rays}


def measure_memory():
    """Peak memory of a fresh process tracing MEMORY_SCENE (the field built in Blender) with
    trace_scene's default outputs and settings, then reading every pass it hands back.

    VmHWM from /proc: the peak resident set of this process image (getrusage's
    ru_maxrss would carry over the parent's peak through fork). Run by the same
    Python (bpy as a module) or the same Blender binary as the benchmark.
    """
    import bpy

    n, nx, ny = MEMORY_SCENE
    code = (
        "import json, sys, time\n"
        f"sys.path.insert(0, {root_folder()!r})\n"
        "def peak_kib():\n"
        "    for line in open('/proc/self/status'):\n"
        "        if line.startswith('VmHWM:'):\n"
        "            return int(line.split()[1])\n"
        "import raytrace_addon\n"
        "from raytrace_addon.bench.scenes import bench_scene\n"
        "from raytrace_addon.blender import bench_scenes\n"
        f"bench = bench_scene('field', {n}, {nx}, {ny})\n"
        "scene = bench_scenes.build_scene(bench.camera, bench.data, bench.segments, bench.rings)\n"
        "depsgraph = bench_scenes.evaluated_depsgraph()\n"
        "before = peak_kib()\n"
        "start = time.perf_counter()\n"
        "result = raytrace_addon.trace_scene(scene, depsgraph)\n"
        "seconds = time.perf_counter() - start\n"
        "peak = peak_kib()\n"
        "passes = [getattr(result, name) for name in raytrace_addon.core.AUX_OUTPUTS]\n"
        "print('MEMORY ' + json.dumps({'rss_before_kib': before, 'peak_rss_kib': peak, 'seconds': seconds,\n"
        "                              'every_pass_peak_rss_kib': peak_kib()}))\n"
    )
    if bpy.app.binary_path:
        command = [bpy.app.binary_path, "-b", "--factory-startup", "--python-exit-code", "1", "--python-expr", code]
    else:
        command = [sys.executable, "-c", code]
    done = subprocess.run(command, capture_output=True, text=True, check=True)
    line = next(line for line in done.stdout.splitlines()[::-1] if line.startswith("MEMORY "))
    return json.loads(line[len("MEMORY "):])


def root_folder():
    """The checkout the benchmark runs from (the folder holding raytrace_addon)."""
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


ENGINES = (("Cycles CPU 1 spp (default bounces)", "CYCLES", None),
           ("Cycles CPU 1 spp (max_bounces 0)", "CYCLES", 0),
           ("Workbench (AA off)", "BLENDER_WORKBENCH", None))


def interleaved_rounds(blender_side, readings, rounds):
    """The target comparisons measured round by round, each round every renderer once.

    The machine's load drifts over a long run; within a round it is much the
    same for every renderer, so these ratios are steadier than ones between
    measurements minutes apart.
    """
    n, nx, ny, shadows = TARGET_SCENE
    scene = build_blender(blender_side, bench_scene("field", n, nx, ny))
    settings = settings_of("float64", "robust", 1, shadows)
    jobs = {
        f"ours, {n} spheres": lambda: render(*readings[TARGET_SCENE[:3]], settings),
        f"ours, {BIG_SCENE[0]} spheres": lambda: render(*readings[BIG_SCENE[:3]], settings),
    }
    for name, engine, bounces in ENGINES:
        jobs[name] = lambda engine=engine, bounces=bounces: blender_side.render_seconds(scene, engine, shadows, bounces)
    for job in jobs.values():
        job()  # warm-up
    times = {name: [] for name in jobs}
    for _ in range(rounds):
        for name, job in jobs.items():
            times[name] += timed(job, 1)
    return {name: report.summarise(t) for name, t in times.items()}


FAMILY_ENGINES = (("Cycles", "CYCLES"), ("Workbench", "BLENDER_WORKBENCH"))


def family_key(family, n, nx, ny):
    return f"{family} {n} {nx}x{ny}"


def names_at(reading_names, names):
    """Indices in a reading (the depsgraph's order) of the spheres called `names`."""
    where = {name: k for k, name in enumerate(reading_names)}
    return np.array([where[name] for name in names], dtype=int)


def material_fields(materials, k):
    """Every field of the tracer's Materials for sphere k, as plain numbers (whatever fields it has now)."""
    values = {}
    for name, value in vars(materials).items():
        if isinstance(value, np.ndarray) and len(value) > k:
            values[name] = np.round(np.asarray(value[k], dtype=np.float64), 4).tolist()
    return values


def measure_family(blender_side, read_scene, spec, rounds):
    """One family scene timed end to end: ours (depsgraph, read_scene, render) beside Cycles at
    1 sample (default bounces) and Workbench, in interleaved rounds after one warm-up each."""
    bench = bench_scene(*spec)
    start = time.perf_counter()
    scene = build_blender(blender_side, bench)
    built = time.perf_counter() - start
    read_times, last = [], {}

    def ours(settings=FAMILY_SETTINGS):
        t0 = time.perf_counter()
        reading = read_scene(scene, blender_side.evaluated_depsgraph())
        read_times.append(time.perf_counter() - t0)
        last["reading"] = reading
        render(reading.camera, reading.data, settings)

    jobs = {"ours": ours}
    jobs.update({name: lambda settings=settings: ours(settings) for name, settings in PARALLEL_SETTINGS.items()})
    for name, engine in FAMILY_ENGINES:
        jobs[name] = lambda engine=engine: blender_side.render_seconds(scene, engine, True)
    heavy = len(bench.data.shapes) >= HEAVY_SPHERES
    if heavy:
        rounds = 1  # minutes a round: once each, cold (every renderer syncs the whole scene anyway)
    else:
        for job in jobs.values():
            job()  # warm-up: kernels, shaders, the first scene sync, the first read of every mesh
    times = {name: [] for name in jobs}
    for _ in range(rounds):
        for name, job in jobs.items():
            times[name] += timed(job, 1)
    reading = last["reading"]
    glass = names_at(reading.data.names, [bench.data.names[k] for k in bench.glass])
    entry = {
        "family": bench.family, "n": bench.n, "spheres": len(bench.data.shapes), "nx": bench.nx, "ny": bench.ny,
        "build_seconds": built, "read": report.summarise(read_times[1:] or read_times), "warm_up": not heavy,
        "times": {name: report.summarise(t) for name, t in times.items()},
        "glass": len(bench.glass), "mirrors": len(bench.mirrors),
        "lights": [int(k) for k in bench.data.lights.kind],
        "notes": list(reading.notes), "skipped": len(reading.skipped),
        "glass_as_read": material_fields(reading.data.materials, int(glass[0])) if len(glass) else None,
        # What the reader's notes about the glass balls name: the objects and their materials.
        "glass_subjects": blender_side.note_subjects(scene, [bench.data.names[k] for k in bench.glass]),
    }
    if bench.family == "volume":
        entry["covered_image_areas"] = covered_image_areas(bench.camera, bench.data.shapes)
    return scene, bench, reading, entry


def without_term(term, bench, reading):
    """(data, settings) of the same scene with the term taken out: shadows off, or the
    mirrors / glass balls made diffuse in their base colour (the textbook's four terms only:
    no transmission anywhere)."""
    data = reading.data
    if term == "shadows":
        return data, Settings(**{**vars(FAMILY_SETTINGS), "shadows": False})
    which = names_at(data.names, [bench.data.names[k] for k in (bench.mirrors if term == "mirrors" else bench.glass)])
    m = data.materials
    kd, ks, p, km = m.kd.copy(), m.ks.copy(), m.p.copy(), m.km.copy()
    # The base colour: a polished metal's km, a glass's tint kt (its kd is what transmission leaves).
    base = m.kd[which] + (m.km[which] if term == "mirrors" else m.kt[which] * m.transmission[which, None])
    kd[which], ks[which], p[which], km[which] = np.clip(base, 0.0, 1.0), 0.0, 32.0, 0.0
    plain = SceneData(data.shapes, Materials(kd, ks, p, km), data.lights, data.ambient, data.background, data.names)
    return plain, FAMILY_SETTINGS


def measure_term(term, bench, reading, rounds):
    """Ours on the read scene with and without the term (render only: the reading is the same), interleaved;
    no warm-up: the family's rounds have just rendered the scene."""
    plain, plain_settings = without_term(term, bench, reading)
    jobs = {"with": lambda: render(reading.camera, reading.data, FAMILY_SETTINGS),
            "without": lambda: render(reading.camera, plain, plain_settings)}
    times = {name: [] for name in jobs}
    for _ in range(rounds):
        for name, job in jobs.items():
            times[name] += timed(job, 1)
    return {"term": term, "family": bench.family, "n": bench.n, "nx": bench.nx, "ny": bench.ny,
            "count": {"shadows": len(bench.data.lights), "mirrors": len(bench.mirrors),
                      "glass": len(bench.glass)}[term],
            "with": report.summarise(times["with"]), "without": report.summarise(times["without"])}


def measure_families(blender_side, read_scene, plan):
    """Every family scene of the plan, and the cost of each term on the scenes the plan names."""
    families, terms = {}, []
    for spec in plan.families:
        log(f"  family {family_key(*spec)}: ours end to end, Cycles, Workbench")
        _, bench, reading, entry = measure_family(blender_side, read_scene, spec, plan.family_rounds)
        families[family_key(*spec)] = entry
        log(f"    ours {entry['times']['ours']['median']:.3f} s (reading {entry['read']['median']:.3f} s), "
            f"Cycles {entry['times']['Cycles']['median']:.3f} s, Workbench {entry['times']['Workbench']['median']:.3f} s")
        for term, *term_spec in plan.terms:
            if tuple(term_spec) == spec:
                log(f"    cost of {term}")
                terms.append(measure_term(term, bench, reading, plan.family_rounds))
    return families, terms


def second_worker_target(families):
    """Issue 22's: a second worker makes every family whose 1-worker render takes >= 0.3 s 1.8x faster."""
    ratios = {key: e["times"]["ours 1 worker"]["median"] / e["times"]["ours"]["median"]
              for key, e in families.items() if "ours 1 worker" in e["times"]
              and e["times"]["ours 1 worker"]["median"] >= 0.3}
    worst = min(ratios, key=ratios.get) if ratios else None
    return {"target": "a second worker process: 1-worker / 2-worker time >= 1.8 on every family of >= 0.3 s",
            "measured": f"worst {worst}: {ratios[worst]:.2f}x" if worst else "no family of >= 0.3 s",
            "met": (ratios[worst] >= 1.8) if worst else None}


def family_targets(families):
    """Issue 12's targets on the families (end to end, scene reading included)."""
    out = []

    def entry(spec):
        return families.get(family_key(*spec))

    def ratio(spec, engine, text, at_least):
        e = entry(spec)
        if e is None:
            out.append({"target": text, "measured": "-", "met": None})
            return
        ours, base = e["times"]["ours"]["median"], e["times"][engine]["median"]
        out.append({"target": text, "measured": f"ours {ours:.3g} s, {engine} {base:.3g} s: {base / ours:.2f}x",
                    "met": base / ours >= at_least})

    ratio(WEEKEND_SCENE, "Cycles", "One Weekend rebuild 1200x675: >= 3x faster than Cycles at 1 sample", 3)
    ratio(WEEKEND_SCENE, "Workbench", "One Weekend rebuild 1200x675: within 2x of Workbench (AA off)", 0.5)
    ratio(VOLUME_SCENE, "Cycles", "random volume, 100 spheres 1920x1080: >= 3x faster than Cycles at 1 sample", 3)
    ratio(VOLUME_SCENE, "Workbench", "random volume, 100 spheres 1920x1080: no slower than Workbench (AA off)", 1)
    small, big = entry(VOLUME_SCENE), entry(BIG_VOLUME_SCENE)
    text = "random volume: 1000 spheres take at most 2.5x the time of 100 (1920x1080)"
    if small and big:
        a, b = small["times"]["ours"]["median"], big["times"]["ours"]["median"]
        out.append({"target": text, "measured": f"{b:.3g} s / {a:.3g} s = {b / a:.2f}x", "met": b / a <= 2.5})
    else:
        out.append({"target": text, "measured": "-", "met": None})
    return out


def find_row(rows, scene, kind, name=None, config=None):
    n, nx, ny, shadows = scene
    for r in rows:
        if (r["n_spheres"], r["nx"], r["ny"], r["shadows"], r["kind"]) != (n, nx, ny, shadows, kind):
            continue
        if name is not None and r["name"] != name:
            continue
        if config is not None and ((r["dtype"], r["method"], r["samples"]) != config or r.get("threads")):
            continue
        return r
    return None


def targets(rows, memory, interleaved=None):
    """The issue's speed targets against this run's numbers (the interleaved rounds where measured)."""
    config = ("float64", "robust", 1)
    ours = find_row(rows, TARGET_SCENE, "ours", config=config)
    big = find_row(rows, BIG_SCENE, "ours", config=config)

    def median(name):
        if interleaved and name in interleaved:
            return interleaved[name]["median"]
        row = find_row(rows, TARGET_SCENE, "baseline", name=name)
        return row["median"] if row else None

    ours_s = interleaved[f"ours, {TARGET_SCENE[0]} spheres"]["median"] if interleaved else (ours or {}).get("median")
    big_s = interleaved[f"ours, {BIG_SCENE[0]} spheres"]["median"] if interleaved else (big or {}).get("median")
    out = []

    def ratio_target(text, baseline_name, faster_by):
        base = median(baseline_name)
        if ours_s is None or base is None:
            out.append({"target": text, "measured": "-", "met": None})
            return
        ratio = base / ours_s
        out.append({"target": text, "measured": f"ours {ours_s:.3g} s, {baseline_name} {base:.3g} s: {ratio:.2f}x",
                    "met": ratio >= faster_by})

    ratio_target("100 spheres 1920x1080: >= 50x faster than the scene.ray_cast loop",
                 "Blender scene.ray_cast per ray", 50)
    ratio_target("100 spheres 1920x1080: >= 3x faster than Cycles at 1 sample",
                 "Cycles CPU 1 spp (default bounces)", 3)
    ratio_target("100 spheres 1920x1080: >= 3x faster than Cycles at 1 sample, direct light only",
                 "Cycles CPU 1 spp (max_bounces 0)", 3)
    ratio_target("100 spheres 1920x1080: no slower than Workbench (AA off)", "Workbench (AA off)", 1)
    text = "1000 spheres take at most 2.5x the time of 100 (1920x1080)"
    if ours_s is not None and big_s is not None:
        out.append({"target": text, "measured": f"{big_s:.3g} s / {ours_s:.3g} s = {big_s / ours_s:.2f}x",
                    "met": big_s / ours_s <= 2.5})
    else:
        out.append({"target": text, "measured": "-", "met": None})
    if memory:
        peak = memory["peak_rss_kib"] * 1024
        every = memory.get("every_pass_peak_rss_kib")
        then = f"; {every / 1024:.0f} MiB once every pass is read" if every else ""
        out.append({"target": "trace_scene at 3840x2160 with 1000 spheres, default outputs, within 1 GiB "
                              "of process memory",
                    "measured": f"peak RSS {peak / 2**20:.0f} MiB ({memory['rss_before_kib'] / 1024:.0f} MiB bpy and "
                    f"the scene before tracing), {memory['seconds']:.3g} s{then}", "met": peak <= MEMORY_LIMIT})
    return out


def run_notes(plan):
    """What the report says of how each row was measured."""
    return [
        "Ours, in the field tables: core.render on the scene read from Blender (read_scene), Lambert with one sun, "
        "no specular, no mirrors, 2 threads unless marked; read_scene itself is not timed there. "
        "In the families: end to end (the depsgraph, read_scene and core.render with the add-on's default "
        "settings: 1 sample, float64 robust, shadows, Blinn-Phong, mirror depth 2), as F12 renders.",
        "Cycles and Workbench: bpy.ops.render.render of the same scene (wall time, image kept in memory, "
        "one untimed warm-up render first). scene.ray_cast and BVHTree: primary rays only, called from Python.",
        f"Per-ray baselines time at most {plan.ray_cast_rays:,} (ray_cast) / {plan.bvh_rays:,} (BVHTree) rays "
        "picked uniformly at random and scale to the full raster; they are run once (each ray is its own sample).",
        "Hard-case errors depend on the float type and the formula only (every sample count has the same per-ray "
        "arithmetic); 'vs ray_cast' is verify_result on the 1-sample render with shadows, "
        f"{plan.verify_rays:,} sampled pixels plus their shadow rays.",
    ]


def field_rows(blender_side, scene, reading, plan, n, nx, ny):
    """The rows of one field scene: the per-ray baselines, Blender's renderers and ours in each config."""
    camera, data = reading.camera, reading.data
    log(f"  {n} spheres {nx}x{ny}: per-ray baselines")
    per_ray = per_ray_baselines(blender_side, scene, n, nx, ny, plan)
    rows = []
    for shadows in plan.shadows:
        for extra in per_ray:
            rows.append(scene_row("baseline", extra["name"], n, nx, ny, shadows, [extra["seconds"]],
                                  **{k: v for k, v in extra.items() if k not in ("name", "seconds")}))
        for name, engine, bounces in ENGINES:
            log(f"  {n} spheres {nx}x{ny} shadows {shadows}: {name}")

            def once(engine=engine, bounces=bounces):
                return blender_side.render_seconds(scene, engine, shadows, bounces)

            once()  # warm-up: kernels, shaders, the first scene sync
            rows.append(scene_row("baseline", name, n, nx, ny, shadows, [once() for _ in range(plan.runs)]))
        configs = list(plan.configs)
        if (n, nx, ny, shadows) == TARGET_SCENE:
            configs.append(("float64", "robust", 1, 1))
        for config in configs:
            dtype, method, samples = config[:3]
            threads = config[3] if len(config) > 3 else None
            settings = settings_of(dtype, method, samples, shadows, threads)
            times = timed(lambda: render(camera, data, settings), plan.runs)
            row = scene_row("ours", "ours", n, nx, ny, shadows, times, dtype=dtype, method=method,
                            samples=samples, threads=threads)
            rows.append(row)
            log(f"  {n} spheres {nx}x{ny} shadows {shadows}: {report.config_label(row)} "
                f"{row['median']:.3f} s (spread {row['spread']:.2f})")
    return rows


def run(plan, out_dir, docs_dir=None, readme=None):
    """Run `plan`; writes results.json, results.md and chart.png into out_dir. Returns results."""
    from ..blender import bench_scenes as blender_side
    from ..blender.scene import read_scene

    os.makedirs(out_dir, exist_ok=True)
    info = report.machine()
    info["blender"] = blender_side.blender_version()
    log(f"bench ({plan.mode}) -> {out_dir}")
    cases = hard_cases()
    exact = [exact_distance(c) for c in cases]
    pairs = sorted({(dtype, method) for dtype, method, _ in plan.configs})
    errors = {f"{d} {m}": hard_case_errors(ROOT_METHODS[m], np.dtype(d).type, cases, exact) for d, m in pairs}
    rows, verify, readings = [], {}, {}
    for n, nx, ny in plan.scenes:
        scene = build_blender(blender_side, bench_scene("field", n, nx, ny))
        depsgraph = blender_side.evaluated_depsgraph()
        reading = read_scene(scene, depsgraph)
        readings[(n, nx, ny)] = ((reading.camera, reading.data) if (n, nx, ny, True) in (TARGET_SCENE, BIG_SCENE)
                                 else None)
        rows += field_rows(blender_side, scene, reading, plan, n, nx, ny)
        for dtype, method in pairs:
            log(f"  {n} spheres {nx}x{ny}: verify {dtype} {method}")
            verify[f"{n} {nx}x{ny} {dtype} {method}"] = verify_errors(scene, depsgraph, plan, dtype, method)
        # What is measured so far, should a long run be stopped.
        report.write_json(os.path.join(out_dir, "partial.json"), {"rows": rows, "verify": verify})
    interleaved = None
    if readings.get(TARGET_SCENE[:3]) and readings.get(BIG_SCENE[:3]):
        log("  targets: ours and Blender's renderers in interleaved rounds")
        interleaved = interleaved_rounds(blender_side, readings, plan.runs + 2)
    families, terms = measure_families(blender_side, read_scene, plan)
    log("  memory: 3840x2160, 1000 spheres in a fresh process")
    memory = measure_memory()
    try:
        info["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        pass
    results = {"mode": plan.mode, "runs": plan.runs, "machine": info, "rows": rows,
               "hard_case_errors": errors, "verify": verify, "memory": memory,
               "interleaved": interleaved, "families": families, "terms": terms,
               "targets": targets(rows, memory, interleaved) + family_targets(families) + [second_worker_target(families)],
               "notes": run_notes(plan),
               "chart_scene": list(plan.chart_scene)}
    write_outputs(results, out_dir, docs_dir, readme)
    return results


def write_outputs(results, out_dir, docs_dir=None, readme=None):
    """results.json, results.md and chart.png in out_dir; bench.md and bench.png in docs_dir;
    the summary section of the readme. Without matplotlib the tables are written all the
    same, without the chart, and one line says so. Every text is made before anything is
    written; each file through raytrace_addon.outputs (whole or not at all)."""
    try:
        from .chart import write_chart
    except ImportError as error:
        log(f"no chart: the chart needs matplotlib (pip install -r requirements.txt): {error}")
        write_chart = None
    chart = write_chart and os.path.join(out_dir, "chart.png")
    docs_chart = docs_dir and chart and os.path.join(docs_dir, "bench.png")
    texts = {os.path.join(out_dir, "results.md"): report.results_markdown(results, chart and "chart.png")}
    if docs_dir:
        texts[os.path.join(docs_dir, "bench.md")] = report.docs_markdown(results, docs_chart and "bench.png")
    if readme:
        link = docs_chart and os.path.relpath(docs_chart, os.path.dirname(os.path.abspath(readme)))
        with open(readme) as source:
            texts[readme] = report.replace_readme_section(source.read(), report.readme_markdown(results, link))
    os.makedirs(out_dir, exist_ok=True)
    report.write_json(os.path.join(out_dir, "results.json"), results)
    for chart_path in filter(None, (chart, docs_chart)):
        with atomic_output(chart_path, {".png": "PNG"}) as temp:
            write_chart(temp, results, tuple(results["chart_scene"]))
    for path, text in texts.items():
        write_text(path, text, {os.path.splitext(path)[1].lower(): "text"})


def rewrite(results, out_dir, docs_dir=None, readme=None):
    """The outputs again from the results of a results.json (no measuring): after editing the report's text."""
    results.setdefault("chart_scene", list(TARGET_SCENE if results["mode"] == "full" else QUICK.chart_scene))
    write_outputs(results, out_dir, docs_dir, readme)
    return results
