"""The time-against-error chart: one point per configuration, Blender's renderers as lines."""

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402

MARKERS = {("float64", "robust"): "o", ("float64", "textbook"): "s",
           ("float32", "robust"): "^", ("float32", "textbook"): "v"}
COLOURS = {1: "tab:blue", 2: "tab:orange", 4: "tab:red"}


def write_chart(path, results, scene):
    """Time on `scene` (n_spheres, nx, ny, shadows) against the hard-case error of each configuration."""
    n, nx, ny, shadows = scene
    rows = [r for r in results["rows"]
            if (r["n_spheres"], r["nx"], r["ny"], r["shadows"]) == (n, nx, ny, shadows)]
    ours = [r for r in rows if r["kind"] == "ours" and r.get("threads") != 1]
    errors = results["hard_case_errors"]
    fig, ax = plt.subplots(figsize=(11, 5.2), dpi=110)
    for r in ours:
        e = errors[f"{r['dtype']} {r['method']}"]["max_rel"]
        ax.scatter(r["median"], e, marker=MARKERS[(r["dtype"], r["method"])], s=60,
                   color=COLOURS.get(r["samples"], "black"), zorder=3)
        # Robust labels below their points, textbook above: float32's two errors lie close together.
        ax.annotate(f"{r['dtype'][5:]} {r['method'][:4]} {r['samples'] ** 2}spp", (r["median"], e),
                    textcoords="offset points", xytext=(6, -11 if r["method"] == "robust" else 4), fontsize=7)
    lines = [("--", "tab:gray"), (":", "tab:purple"), ("-.", "tab:green"), ((0, (5, 1, 1, 1)), "tab:olive"),
             ((0, (1, 1)), "tab:brown")]
    for (style, colour), r in zip(lines, [r for r in rows if r["kind"] == "baseline"]):
        label = r["name"] + (" (extrapolated)" if r.get("extrapolated") else "")
        ax.axvline(r["median"], color=colour, linestyle=style, label=f"{label}: {r['median']:.3g} s")
    for (dtype, method), marker in MARKERS.items():
        ax.scatter([], [], marker=marker, color="black", label=f"ours {dtype} {method}")
    for k, colour in COLOURS.items():
        ax.scatter([], [], marker="o", color=colour, label=f"ours {k * k} spp")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("render time, seconds (median)")
    ax.set_ylabel("hard cases: max relative error of t")
    ax.set_title(f"{n} UV spheres, {nx}x{ny}, shadows {'on' if shadows else 'off'}: time against error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
