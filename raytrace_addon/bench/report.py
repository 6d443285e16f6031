"""Benchmark bookkeeping: the machine, timing statistics, the Markdown and JSON output."""

import io
import json
import os
import platform
import statistics
from contextlib import redirect_stdout

import numpy as np

from ..bridge.convert import note_subject, summarised_notes  # bpy-free
from ..outputs import JSON_FORMATS, write_text
from .scenes import WEEKEND_SPAN

# Runs of one measurement spreading wider than this (max / min) get a warning.
SPREAD_WARNING = 1.3


def cpu_model():
    try:
        with open("/proc/cpuinfo") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def blas_info():
    """numpy's BLAS/LAPACK as threadpoolctl sees it, else as numpy.show_config prints it."""
    try:
        from threadpoolctl import threadpool_info

        found = [f"{p.get('internal_api')} {p.get('version')} ({p.get('num_threads')} threads)"
                 for p in threadpool_info() if p.get("user_api") == "blas"]
        if found:
            return "; ".join(found)
    except ImportError:
        pass
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]  # numpy >= 1.25
        return f"{blas['name']} {blas['version']}"
    except (TypeError, KeyError):
        pass
    buffer = io.StringIO()
    with redirect_stdout(buffer):
        np.show_config()
    names = [line.split("=", 1)[1].strip() for line in buffer.getvalue().splitlines()
             if line.strip().startswith("libraries =")]
    return ", ".join(dict.fromkeys(names)) or "unknown"


def machine():
    """What the numbers came from."""
    info = {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "blas": blas_info(),
        "platform": platform.platform(),
    }
    try:
        info["load_average_start"] = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        pass
    return info


def summarise(times):
    """Median, spread (max / min) and a warning flag for repeated timings."""
    times = [float(t) for t in times]
    spread = max(times) / min(times) if min(times) > 0 else float("inf")
    return {"times": times, "median": statistics.median(times), "spread": spread,
            "spread_warning": len(times) > 1 and spread > SPREAD_WARNING}


def _seconds(x):
    if x is None or not np.isfinite(x):
        return "-"
    return f"{x:.3g}" if x < 100 else f"{x:.0f}"


def _error(x):
    if x is None or not np.isfinite(x):
        return "-"
    return f"{x:.1e}" if x > 0 else "0"


def config_label(row):
    return f"{row['dtype']} {row['method']} {row['samples'] ** 2} spp" + (
        f" ({row['threads']} thread)" if row.get("threads") == 1 else "")


def table_markdown(results):
    """The Markdown table: one row per scene and configuration or baseline."""
    errors = results["hard_case_errors"]
    verify = results.get("verify", {})
    lines = [
        "| scene | shadows | renderer | time (s, median) | runs spread | hard cases: max rel. err | median rel. err | max err / r | hits missed | vs ray_cast: worst dt/bound | genuine |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in results["rows"]:
        scene = f"{row['n_spheres']} @ {row['nx']}x{row['ny']}"
        shadows = "on" if row["shadows"] else "off"
        spread = f"{row['spread']:.2f}" + (" (!)" if row["spread_warning"] else "")
        if row["kind"] == "ours":
            e = errors[f"{row['dtype']} {row['method']}"]
            v = verify.get(f"{row['n_spheres']} {row['nx']}x{row['ny']} {row['dtype']} {row['method']}")
            worst = _error(v["worst_fraction"]) if v else "-"
            genuine = str(v["genuine"]) if v else "-"
            lines.append(
                f"| {scene} | {shadows} | ours: {config_label(row)} | {_seconds(row['median'])} | {spread} | "
                f"{_error(e['max_rel'])} | {_error(e['median_rel'])} | {_error(e['max_err_radius'])} | "
                f"{e['missed']} | {worst} | {genuine} |")
        else:
            name = row["name"] + (f" (from {row['rays_sampled']:,} rays)" if row.get("extrapolated") else "")
            lines.append(f"| {scene} | {shadows} | {name} | {_seconds(row['median'])} | {spread} | - | - | - | - | - | - |")
    return "\n".join(lines)


def targets_markdown(targets):
    lines = ["| target | measured | met |", "|---|---|---|"]
    for t in targets:
        met = {True: "yes", False: "**no**", None: "not measured"}[t["met"]]
        lines.append(f"| {t['target']} | {t['measured']} | {met} |")
    return "\n".join(lines)


def interleaved_markdown(interleaved):
    """The rounds the targets come from: 1920x1080, shadows on, float64 robust 1 spp."""
    lines = ["The targets' times come from interleaved rounds (each round renders once with every renderer "
             "below, so a drifting load hits all alike), 1920x1080, shadows on, ours float64 robust 1 spp; "
             "scene.ray_cast is the per-ray measurement of the full table.", "",
             "| renderer | median s | runs |", "|---|---|---|"]
    for name, stats in interleaved.items():
        runs = ", ".join(f"{t:.3g}" for t in stats["times"])
        lines.append(f"| {name} | {stats['median']:.3g}{' (!)' if stats['spread_warning'] else ''} | {runs} |")
    return "\n".join(lines)


def machine_markdown(info):
    load = info.get("load_average_start")
    parts = [f"CPU: {info['cpu']}, {info['cores']} cores; Python {info['python']}, numpy {info['numpy']} "
             f"(BLAS: {info['blas']}); {info['platform']}"]
    if "blender" in info:
        parts.append(f"Blender (bpy) {info['blender']}")
    if load:
        parts.append(f"load average at start {load}, at end {info.get('load_average_end')}")
    text = "; ".join(parts) + "."
    busiest = max(load + (info.get("load_average_end") or [])) if load else 0.0
    if busiest > info["cores"]:
        text += (f" The machine was busy (a load average of {busiest:.3g} on {info['cores']} cores): every time is "
                 "longer than on a quiet machine and the ratios are less certain.")
    return text


def warnings_markdown(results):
    noisy = [row for row in results["rows"] if row["spread_warning"]]
    notes = list(results.get("notes", []))
    if noisy:
        notes.append(f"{len(noisy)} measurements spread more than {SPREAD_WARNING}x between runs "
                     "(marked (!)): the machine was busy; their medians are less certain.")
    return "\n".join(f"- {n}" for n in notes)


BASELINE_COLUMNS = (
    ("scene.ray_cast", "Blender scene.ray_cast per ray"),
    ("BVHTree", "mathutils BVHTree per ray (build included)"),
    ("Cycles", "Cycles CPU 1 spp (default bounces)"),
    ("Cycles, 0 bounces", "Cycles CPU 1 spp (max_bounces 0)"),
    ("Workbench", "Workbench (AA off)"),
)
OURS_COLUMNS = (("ours f64 robust 1 spp", ("float64", "robust", 1)), ("ours f32 robust 1 spp", ("float32", "robust", 1)),
                ("ours f64 robust 16 spp", ("float64", "robust", 4)))


def speed_markdown(results):
    """Seconds per frame, one row per scene: ours (three configurations) and every baseline."""
    rows = results["rows"]
    scenes = list(dict.fromkeys((r["n_spheres"], r["nx"], r["ny"], r["shadows"]) for r in rows))
    head = [name for name, _ in OURS_COLUMNS] + [name for name, _ in BASELINE_COLUMNS]
    lines = ["| spheres | raster | shadows | " + " | ".join(head) + " |", "|---" * (3 + len(head)) + "|"]
    for n, nx, ny, shadows in scenes:
        cells = []
        for _, config in OURS_COLUMNS:
            r = next((r for r in rows if r["kind"] == "ours" and not r.get("threads")
                      and (r["n_spheres"], r["nx"], r["ny"], r["shadows"]) == (n, nx, ny, shadows)
                      and (r["dtype"], r["method"], r["samples"]) == config), None)
            cells.append(_timing(r))
        for _, name in BASELINE_COLUMNS:
            r = next((r for r in rows if r["kind"] == "baseline" and r["name"] == name
                      and (r["n_spheres"], r["nx"], r["ny"], r["shadows"]) == (n, nx, ny, shadows)), None)
            cells.append(_timing(r) + ("*" if r and r.get("extrapolated") else ""))
        lines.append(f"| {n} | {nx}x{ny} | {'on' if shadows else 'off'} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _timing(row):
    if row is None:
        return "-"
    return _seconds(row["median"]) + (" (!)" if row["spread_warning"] else "")


def errors_markdown(results):
    """Hard-case errors per float type and formula, and the worst verification against ray_cast."""
    verify = results.get("verify", {})
    lines = ["| configuration | hard cases: max rel. error of t | median | max error / r | worst group | "
             "hits missed | misses hit | vs scene.ray_cast: worst dt / bound | genuine mismatches |",
             "|---|---|---|---|---|---|---|---|---|"]
    for key, e in sorted(results["hard_case_errors"].items()):
        checks = [v for name, v in verify.items() if name.endswith(" " + key)]
        worst = max((v["worst_fraction"] for v in checks), default=None)
        genuine = sum(v["genuine"] for v in checks) if checks else None
        rays = sum(v["primary_rays"] + v["shadow_rays"] for v in checks)
        lines.append(
            f"| {key} | {_error(e['max_rel'])} | {_error(e['median_rel'])} | {_error(e['max_err_radius'])} | "
            f"{e['worst_group']} | {e['missed']} of {e['hits_exact']} | {e['false_hits']} | {_error(worst)} | "
            f"{'-' if genuine is None else f'{genuine} of {rays:,} rays'} |")
    return "\n".join(lines)


FAMILY_TITLES = {
    "field": "field (today's): jittered grid seen at an angle, one sun",
    "volume": "random volume in front of the camera, one point light",
    "weekend": "Ray Tracing in One Weekend rebuild (published layout, our seed), one sun",
    "mirrors": "field with every other sphere a mirror, one sun",
    "volume_lit": "random volume with its point light among the spheres",
}
PARALLEL_COLUMNS = ("ours 1 worker", "ours", "in-process 1 thread", "in-process 2 threads")


def _family_ratios(entry):
    ours = entry["times"]["ours"]["median"]
    return {name: entry["times"][name]["median"] / ours for name in ("Cycles", "Workbench")}


def worst_families(families):
    """The family keys where ours compares worst with Cycles and with Workbench."""
    if not families:
        return {}
    return {name: min(families, key=lambda key: _family_ratios(families[key])[name]) for name in ("Cycles", "Workbench")}


def _family_what(entry):
    what = FAMILY_TITLES.get(entry["family"], entry["family"])
    extra = []
    if entry["family"] == "weekend" and entry["n"] != WEEKEND_SPAN:
        extra.append(f"a reduced layout: a, b in -{entry['n']}..{entry['n'] - 1}")
    if "covered_image_areas" in entry:
        extra.append(f"covers {entry['covered_image_areas']:.1f} image areas")
    if entry.get("mirrors"):
        extra.append(f"{entry['mirrors']} mirrors/metals")
    if entry.get("glass"):
        extra.append(f"{entry['glass']} glass")
    if not entry.get("warm_up", True):
        extra.append("one cold run each")
    return what + (f" ({', '.join(extra)})" if extra else "")


def families_markdown(families):
    """Every family end to end beside Cycles and Workbench; ratios > 1: ours is faster; the worst marked."""
    worst = worst_families(families)
    lines = ["| scene | spheres | raster | ours end to end s | of it read_scene | Cycles 1 spp s | Workbench s | "
             "Cycles / ours | Workbench / ours |", "|---|---|---|---|---|---|---|---|---|"]
    for key, e in families.items():
        ratios = _family_ratios(e)
        cells = [f"{ratios[name]:.2f}x" + (" **worst**" if worst.get(name) == key else "") for name in ratios]
        times = e["times"]
        lines.append(f"| {_family_what(e)} | {e['spheres']} | {e['nx']}x{e['ny']} | {_timing(times['ours'])} | "
                     f"{_seconds(e['read']['median'])} | {_timing(times['Cycles'])} | {_timing(times['Workbench'])} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def parallel_markdown(families):
    """Every family end to end at 1 and 2 worker processes beside 1 and 2 threads of one process, timed
    side by side in the same rounds; "2 / 1": how much faster the second worker (thread) made it."""
    lines = ["| scene | spheres | raster | 1 worker s | 2 workers s | 2 / 1 | 1 thread s | 2 threads s | 2 / 1 |",
             "|---|---|---|---|---|---|---|---|---|"]
    for e in families.values():
        times = e["times"]
        if not all(name in times for name in PARALLEL_COLUMNS):
            continue  # a run from before the worker processes
        w1, w2, t1, t2 = (times[name] for name in PARALLEL_COLUMNS)
        lines.append(f"| {FAMILY_TITLES.get(e['family'], e['family'])} | {e['spheres']} | {e['nx']}x{e['ny']} | "
                     f"{_timing(w1)} | {_timing(w2)} | {w1['median'] / w2['median']:.2f}x | {_timing(t1)} | "
                     f"{_timing(t2)} | {t1['median'] / t2['median']:.2f}x |")
    return "\n".join(lines) if len(lines) > 2 else ""


def terms_markdown(terms):
    """The cost of each term: ours on the same read scene with and without it (render only)."""
    lines = ["| term | scene | with s | without s | cost s | with / without |", "|---|---|---|---|---|---|"]
    for t in terms:
        with_s, without_s = t["with"]["median"], t["without"]["median"]
        lines.append(f"| {t['term']} ({t['count']}) | {t['family']} {t['n']} @ {t['nx']}x{t['ny']} | "
                     f"{_timing(t['with'])} | {_timing(t['without'])} | {with_s - without_s:+.3g} | "
                     f"{with_s / without_s:.2f}x |")
    return "\n".join(lines)


def glass_note(families):
    """What the tracer made of Blender's glass balls in this run: the scene reader's terms, and its
    notes about the glass balls or their materials (its other notes: reading_paragraphs)."""
    for e in families.values():
        if e.get("glass_as_read"):
            read = e["glass_as_read"]
            terms = "; ".join(f"{name} {value}" for name, value in read.items())
            if "glass_subjects" in e:
                about_glass = [note for note in e["notes"] if note_subject(note) in e["glass_subjects"]]
                notes = f" (its notes about them: {'; '.join(summarised_notes(about_glass)) or 'none'})"
            else:  # results from before the subjects were kept: which notes are about glass is unknown
                notes = ""
            verdict = ("so the tracer refracts them" if read.get("transmission", 0.0) > 0.0 else
                       "transmission 0: the tracer renders them as opaque balls, not as glass")
            return (f"Glass: the {e['glass']} glass balls of the {e['family']} scene are Principled BSDFs with "
                    f"Transmission 1 and IOR 1.5 in Blender, which Cycles refracts; our scene reader read each "
                    f"as the tracer's terms {terms}{notes}, {verdict}.")
    return None


def reading_paragraphs(families):
    """The Glass paragraph, then the scene reader's notes (what it approximates or ignores) on each
    family scene it noted anything of, each kind of note said once."""
    glass = glass_note(families)
    return ([glass] if glass else []) + [
        f"The scene reader's notes on the {e['family']} scene: " + "; ".join(summarised_notes(e["notes"])) + "."
        for e in families.values() if e.get("notes")]


def families_section(results):
    """The families' part of results.md and the README: the table, the terms, how they were timed."""
    families = results.get("families") or {}
    if not families:
        return []
    parts = ["### Every family, end to end", "",
             "Each scene timed end to end in interleaved rounds (one warm-up each, then every renderer once a "
             "round): ours is the depsgraph, `read_scene` and `core.render` at the add-on's defaults (1 sample, "
             "float64 robust, shadows, Blinn-Phong, mirror depth 2); Cycles on the CPU at 1 sample with its "
             "default bounces, no denoising; Workbench with anti-aliasing off. Ratios above 1: ours is faster.",
             "", families_markdown(families), ""]
    parallel = parallel_markdown(families)
    if parallel:
        parts += ["### Worker processes against threads", "",
                  "The same families, end to end, ours traced by 1 and 2 worker processes (the default: "
                  "2 on this 2-core machine) and by 1 and 2 threads of one process, in the same rounds.", "",
                  parallel, ""]
    for paragraph in reading_paragraphs(families):
        parts += [paragraph, ""]
    if results.get("terms"):
        parts += ["### The cost of each term", "",
                  "Ours on the same read scene with the term and without it (shadows off; the mirrors or the "
                  "glass balls made diffuse in their base colour), render only, interleaved rounds:", "",
                  terms_markdown(results["terms"]), ""]
    return parts


def results_markdown(results, chart_name=None):
    parts = [
        f"Machine: {machine_markdown(results['machine'])}",
        "",
        f"Mode: {results['mode']}; each time is the median of {results['runs']} runs.",
        "",
        "### Targets",
        "",
        targets_markdown(results["targets"]),
        "",
    ]
    if results.get("interleaved"):
        parts += [interleaved_markdown(results["interleaved"]), ""]
    parts += families_section(results)
    if chart_name:
        parts += [f"![time against error]({chart_name})", ""]
    parts += ["### Seconds per frame", "", "(*: extrapolated from a sample of the rays; (!): runs spread > "
              f"{SPREAD_WARNING}x)", "", speed_markdown(results), "",
              "### Error of each configuration", "", errors_markdown(results), "",
              "### All measurements", "", "<details><summary>every scene x configuration</summary>", "",
              table_markdown(results), "", "</details>", ""]
    warnings = warnings_markdown(results)
    if warnings:
        parts += ["### Notes", "", warnings, ""]
    return "\n".join(parts)


README_BEGIN = "<!-- bench results: written by `python -m raytrace_addon bench --docs docs --readme README.md` -->"
README_END = "<!-- end of bench results -->"


def readme_markdown(results, chart_path=None):
    """The README's summary: the machine, every family with its ratios (the worst marked), the
    targets, the cost of each term, the errors in one paragraph, the chart (when there is one)."""
    errors = results["hard_case_errors"]
    verify = results.get("verify", {})
    parts = []
    for key in ("float64 robust", "float64 textbook", "float32 robust", "float32 textbook"):
        if key in errors:
            genuine = sum(v["genuine"] for name, v in verify.items() if name.endswith(" " + key))
            parts.append(f"{key} {_error(errors[key]['max_rel'])} ({genuine} genuine mismatches against ray_cast)")
    lines = [
        f"Measured on {machine_markdown(results['machine'])} {results['mode'].capitalize()} run, "
        f"medians of {results['runs']} runs; the targets' times from interleaved rounds.",
        "",
    ]
    families = results.get("families") or {}
    if families:
        worst = worst_families(families)
        lines += ["Every family, end to end (scene reading included) beside Cycles at 1 sample and Workbench; "
                  "ratios above 1: ours is faster. Worst: "
                  + "; ".join(f"against {name}, {_family_what(families[key])} "
                              f"({_family_ratios(families[key])[name]:.2f}x)" for name, key in worst.items()) + ".",
                  "", families_markdown(families), ""]
        for paragraph in reading_paragraphs(families):
            lines += [paragraph, ""]
    lines += ["Targets:", "", targets_markdown(results["targets"]), ""]
    if results.get("terms"):
        lines += ["The cost of each term (ours, the same read scene with and without it):", "",
                  terms_markdown(results["terms"]), ""]
    lines.append("Errors on the hard cases (largest relative error of t): " + "; ".join(parts) + ".")
    if chart_path:
        lines += ["", f"![Time against error]({chart_path})"]
    return "\n".join(lines)


def replace_readme_section(text, section):
    """text with the part between README_BEGIN and README_END replaced by section."""
    begin, end = text.find(README_BEGIN), text.find(README_END)
    if begin < 0 or end < begin:
        raise ValueError(f"the README has no section between {README_BEGIN!r} and {README_END!r}")
    return text[:begin + len(README_BEGIN)] + "\n" + section + "\n" + text[end:]


def _finite(value):
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, np.generic):
        return _finite(value.item())
    return value


def write_json(path, results):
    write_text(path, json.dumps(_finite(results), indent=1), JSON_FORMATS)


DOCS_INTRO = """# Benchmark: speed against error

`.venv/bin/python -m raytrace_addon bench` (needs the bpy module; matplotlib for the
chart, without it the tables are written and one line says so: the project's `.venv`
has both) builds each benchmark scene once as core objects and once in Blender from
those same objects (`raytrace_addon/blender/build.py`, so both halves are one scene:
`tests/blender/test_bench_scenes.py` reads the Blender half back), times our tracer
beside Blender's renderers in one process, and measures each configuration's error.
It prints the folder it writes (`bench_out/` by default: `results.md`, `results.json`,
`chart.png`). `--docs docs` also rewrites this page and `docs/bench.png`, `--readme
README.md` the README's summary; `--from bench_out/results.json` writes the outputs
again without measuring. A full run takes about a quarter of an hour here; `--quick`
(small rasters, one round, the weekend's layout cut to a, b in -3..2) 10 to 20 seconds.

The scene families (`raytrace_addon/bench/scenes.py`), each timed end to end:

- **field** (the first family): n UV spheres (32 x 16) on a jittered grid seen at an
  angle, one sun; their radius shrinks with n, so about as much of the image is
  covered at 1, 10, 100 or 1000 spheres. The detailed tables below are on it: 640x480
  and 1920x1080, shadows on and off, float32/float64 x textbook/robust x 1, 4, 16
  samples per pixel.
- **volume**: 100, 1000 and 10000 spheres of radius 1 uniformly in a frustum slab 4
  to 40 units in front of the camera, one point light, 1920x1080, seeded: the covered
  area and the depth complexity grow with n (1.9, 17 and 185 image areas).
- **weekend**: Ray Tracing in One Weekend's book-1 final scene (ground r = 1000 at
  (0, -1000, 0); for a, b in -11..10 a sphere of r = 0.2 at (a + 0.9 rand, 0.2,
  b + 0.9 rand) unless within 0.9 of (4, 0.2, 0), diffuse (albedo rand x rand) below
  0.8, metal (albedo 0.5..1, fuzz 0..0.5) below 0.95, else glass of IOR 1.5; glass at
  (0, 1, 0), diffuse (0.4, 0.2, 0.1) at (-4, 1, 0), metal (0.7, 0.6, 0.5) at (4, 1, 0);
  camera at (13, 2, 3) towards the origin, vertical fov 20 degrees, no defocus),
  1200x675, one sun, turned from the book's y-up to Blender's z-up in both halves.
  The book draws from an unseeded generator, so this is its published layout with
  our seed. Metal fuzz is the Principled roughness; glass is a Principled BSDF with
  Transmission 1 and IOR 1.5, rendered by our tracer as its scene reader reads it
  at the time (the report says how). The ground is a 256 x 128 UV sphere (a 32 x 16
  one would sag 9.6 units below the analytic sphere).
- **mirrors**: the field of 100 spheres at 1920x1080 with every other sphere a
  perfect mirror (a polished metal).

What is compared, in the same process on the same scene:

- **ours** in the families: end to end, as F12 renders (the evaluated depsgraph,
  `read_scene`, `core.render` at the add-on's defaults: 1 sample, float64 robust,
  shadows, Blinn-Phong, mirror depth 2). In the field tables: `core.render` on the
  scene `read_scene` read (reading not timed), Lambert with one sun, hard shadows,
  2 threads (one row with 1 thread).
- **scene.ray_cast per ray** and **mathutils BVHTree per ray** (field only): primary
  rays, one Python call per pixel; on big rasters a uniform random sample of the
  pixels is timed and scaled to the full raster (marked "from N rays").
- **Cycles** on the CPU at 1 sample, no denoising, no adaptive sampling, with
  Blender's default bounces (and, in the field tables, with `max_bounces = 0`:
  direct light only, the same primary and shadow rays as ours); **Workbench** with
  anti-aliasing off.
- **the cost of each term**: ours on the same read scene with and without shadows
  (volume of 1000), mirrors (the mirrors family, its mirrors made diffuse) and glass
  (the weekend, its glass balls made diffuse).

Errors: *hard cases* are rays where the textbook quadratic loses digits
(a radius-1 sphere 1e2 .. 1e7 away, spheres of radius 1e4 and 1e6 just below
the ray origin, rays grazing an outline 1e-3 inside it); the reference distance
is exact arithmetic on the float64 inputs (`raytrace_addon/bench/reference.py`).
*max err / r* is how far the hit lies off the true surface in sphere radii.
*vs ray_cast* is the verification (`docs/verify.md`): the largest
|t_ours - t_blender| over its bound (the UV-sphere mesh gap plus float32
slack), 1 means at the bound, and the count of unexplained ("genuine")
mismatches. Each time is the median of several runs; runs spreading more than
1.3x are marked (!). The machine is shared: its load drifts over a run, so the
families and the target ratios come from interleaved rounds (every renderer once
per round) rather than from measurements taken minutes apart.

How the core got this fast, step by step with side-by-side measurements,
and why two threads help only with large blocks: [speed.md](speed.md).

## Results
"""


def docs_markdown(results, chart_name):
    return DOCS_INTRO + "\n" + results_markdown(results, chart_name)
