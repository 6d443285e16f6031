"""Benchmark bookkeeping: the machine, timing statistics, the Markdown and JSON output."""

import io
import json
import os
import platform
import statistics
from contextlib import redirect_stdout

import numpy as np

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
    return "; ".join(parts) + "."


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


def readme_markdown(results, chart_path):
    """The README's summary: the machine, the targets, the errors in one paragraph, the chart."""
    errors = results["hard_case_errors"]
    verify = results.get("verify", {})
    parts = []
    for key in ("float64 robust", "float64 textbook", "float32 robust", "float32 textbook"):
        if key in errors:
            genuine = sum(v["genuine"] for name, v in verify.items() if name.endswith(" " + key))
            parts.append(f"{key} {_error(errors[key]['max_rel'])} ({genuine} genuine mismatches against ray_cast)")
    return "\n".join([
        f"Measured on {machine_markdown(results['machine'])} {results['mode'].capitalize()} run, "
        f"medians of {results['runs']} runs; the targets' times from interleaved rounds:",
        "",
        targets_markdown(results["targets"]),
        "",
        "Errors on the hard cases (largest relative error of t): " + "; ".join(parts) + ".",
        "",
        f"![Time against error]({chart_path})",
    ])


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
    with open(path, "w") as out:
        json.dump(_finite(results), out, indent=1)


DOCS_INTRO = """# Benchmark: speed against error

`.venv/bin/python -m raytrace_addon bench` (needs the bpy module and
matplotlib: the project's `.venv`; a full run takes about 11 minutes here)
builds the same scenes in Blender and for our tracer, times both side by side
and measures each configuration's error. It prints the folder it writes
(`bench_out/` by default: `results.md`, `results.json`, `chart.png`).
`--quick` takes about 10 seconds (640x480, 1 and 100 spheres, five configurations);
the full run covers 1, 10, 100 and 1000 UV spheres (32 x 16) at 640x480 and
1920x1080, shadows on and off, float32/float64 x textbook/robust x 1, 4, 16
samples per pixel. `--docs docs` also rewrites this page and `docs/bench.png`,
`--readme README.md` the README's summary; `--from bench_out/results.json`
writes the outputs again without measuring.

What is compared, in the same process on the same scene:

- **ours**: `core.render` on the scene `read_scene` reads from Blender: primary
  rays, Lambert with one sun, hard shadows, 2 threads (one row with 1 thread).
- **scene.ray_cast per ray** and **mathutils BVHTree per ray**: primary rays only,
  one Python call per pixel; on big rasters a uniform random sample of the
  pixels is timed and scaled to the full raster (marked "from N rays").
- **Cycles** on the CPU at 1 sample, no denoising, no adaptive sampling, with
  Blender's default bounces and with `max_bounces = 0` (direct light only: the
  same primary and shadow rays as ours); **Workbench** with anti-aliasing off.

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
target ratios come from extra interleaved rounds (every renderer once per
round) rather than from measurements taken minutes apart.

How the core got this fast, step by step with side-by-side measurements,
and why two threads help only with large blocks: [speed.md](speed.md).

## Results
"""


def docs_markdown(results, chart_name):
    return DOCS_INTRO + "\n" + results_markdown(results, chart_name)
