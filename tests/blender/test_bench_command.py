"""`python -m raytrace_addon bench --quick` end to end (the wiring of the full run, in
10 to 20 seconds), with matplotlib hidden: every table is written, one line says the
chart needs matplotlib, no traceback; then `--from` draws the chart where matplotlib is."""

import importlib.util
import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("bpy")

from raytrace_addon.bench.report import README_BEGIN, README_END, FAMILY_TITLES  # noqa: E402
from raytrace_addon.bench.runner import PARALLEL_SETTINGS, QUICK, family_key  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# A None entry in sys.modules makes `import matplotlib` raise ImportError, as if it were not installed.
WITHOUT_MATPLOTLIB = ("import sys; sys.modules['matplotlib'] = None; "
                      "from raytrace_addon.__main__ import main; sys.exit(main(sys.argv[1:]))")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("the command runs with the bpy module's python (the bpy-module run covers it)")
    folder = tmp_path_factory.mktemp("bench")
    (folder / "docs").mkdir()
    (folder / "README.md").write_text(f"# Title\n{README_BEGIN}\nold\n{README_END}\nafter\n")
    args = ["bench", "--quick", "-o", str(folder / "out"), "--docs", str(folder / "docs"),
            "--readme", str(folder / "README.md")]
    run = subprocess.run([sys.executable, "-c", WITHOUT_MATPLOTLIB, *args], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    return folder, run


def test_quick_run_without_matplotlib_writes_every_table(quick_run):
    folder, run = quick_run
    assert run.returncode == 0 and "Traceback" not in run.stderr, run.stdout[-3000:] + run.stderr[-3000:]
    said = [line for line in run.stdout.splitlines() if "matplotlib" in line]
    assert len(said) == 1 and "the chart needs matplotlib" in said[0], said
    out = folder / "out"
    assert {p.name for p in out.iterdir()} >= {"results.json", "results.md"}
    assert not (out / "chart.png").exists() and not (folder / "docs" / "bench.png").exists()
    results = json.loads((out / "results.json").read_text())
    assert set(results["families"]) == {family_key(*spec) for spec in QUICK.families}
    for entry in results["families"].values():
        assert set(entry["times"]) == {"ours", "Cycles", "Workbench", *PARALLEL_SETTINGS} and entry["skipped"] == 0
        assert all(len(t["times"]) == QUICK.family_rounds for t in entry["times"].values())
    assert {t["term"] for t in results["terms"]} == {"shadows", "mirrors", "glass"}
    markdown = (out / "results.md").read_text()
    assert "![" not in markdown and "Every family, end to end" in markdown
    # Every family at 1 and 2 worker processes beside 1 and 2 threads of one process.
    assert "### Worker processes against threads" in markdown
    assert markdown.count("| random volume with its point light among the spheres |") == 2
    readme = (folder / "README.md").read_text()
    assert readme.startswith("# Title\n") and readme.endswith(f"{README_END}\nafter\n") and "old" not in readme
    for family in FAMILY_TITLES.values():
        assert family in readme
    assert readme.count("**worst**") == 2 and "CPU:" in readme and "![" not in readme
    # The Glass paragraph says what is about glass; the reader's notes of the weekend scene (its
    # several rough metals) come in their own paragraph, said once per kind.
    (glass,) = [line for line in readme.splitlines() if line.startswith("Glass: ")]
    assert "(its notes about them: none)" in glass and "metal" not in glass, glass
    (weekend,) = [line for line in readme.splitlines() if line.startswith("The scene reader's notes on the weekend")]
    assert weekend.count("rough metal") == 1 and " materials (" in weekend, weekend
    assert "](bench.png)" not in (folder / "docs" / "bench.md").read_text()


def test_from_results_draws_the_chart_with_matplotlib(quick_run, tmp_path):
    folder, run = quick_run
    assert run.returncode == 0
    if importlib.util.find_spec("matplotlib") is None:
        pytest.skip("matplotlib is not installed here")
    again = subprocess.run([sys.executable, "-m", "raytrace_addon", "bench", "--from",
                            str(folder / "out" / "results.json"), "-o", str(tmp_path)],
                           cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "chart.png").stat().st_size > 10_000
    assert "![time against error](chart.png)" in (tmp_path / "results.md").read_text()
