"""The add-on without raytrace_addon/bench and blender/bench_scenes.py (what the extension zip ships): it registers,
renders (F12 through our engine, and trace_scene), never imports the benchmark, and
`python -m raytrace_addon bench` says in one line that the benchmark is not there."""

import ast
import json
import os
import shutil
import subprocess
import sys

import pytest

bpy = pytest.importorskip("bpy")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGE = os.path.join(ROOT, "raytrace_addon")
# The one place the add-on reaches for the benchmark: the bench subcommand's lazy import,
# which checks first that the package is there.
BENCH_COMMAND = os.path.join("commands", "bench.py")

SCRIPT = """
import json, sys
sys.path.insert(0, sys.argv[sys.argv.index("--") + 1])
import bpy
import raytrace_addon
from raytrace_addon.blender.demo import build_demo_scene
from raytrace_addon.blender.engine import ENGINE_ID

raytrace_addon.register()
scene = build_demo_scene(32, 18)
scene.render.engine = ENGINE_ID
bpy.ops.render.render()
result = raytrace_addon.trace_scene(scene)
image = bpy.data.images["Render Result"]
raytrace_addon.unregister()
print("RESULT " + json.dumps({
    "package": raytrace_addon.__file__,
    "traced": list(result.rgba.shape), "lit": bool(result.rgba[..., :3].max() > 0),
    "render_result": image.type,
    "bench_modules": sorted(name for name in sys.modules if "bench" in name),
}))
"""


@pytest.fixture(scope="module")
def without_bench(tmp_path_factory):
    """A copy of the add-on package with the benchmark (bench/, blender/bench_scenes.py) left out, as the
    zip leaves it out; returns its parent folder."""
    parent = tmp_path_factory.mktemp("shipped")
    shutil.copytree(PACKAGE, parent / "raytrace_addon",
                    ignore=shutil.ignore_patterns("bench", "bench_scenes.py", "__pycache__"))
    assert not (parent / "raytrace_addon" / "bench").exists()
    assert not (parent / "raytrace_addon" / "blender" / "bench_scenes.py").exists()
    return parent


def blender_command(script):
    """This Blender running `script`: the bpy module's python, or the blender binary (3.4's run)."""
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        return [bpy.app.binary_path, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(script)]
    return [sys.executable, str(script)]


def test_the_add_on_registers_and_renders_without_the_benchmark(without_bench, tmp_path):
    script = tmp_path / "render.py"
    script.write_text(SCRIPT)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"), PYTHONPATH="")
    run = subprocess.run(blender_command(script) + ["--", str(without_bench)], env=env, cwd=str(tmp_path),
                         capture_output=True, text=True, timeout=300)
    lines = [line for line in run.stdout.splitlines() if line.startswith("RESULT ")]
    assert run.returncode == 0 and lines, run.stdout[-3000:] + run.stderr[-3000:]
    result = json.loads(lines[0][len("RESULT "):])
    assert result["package"].startswith(str(without_bench)), result  # the copy, not the repository
    assert result["traced"] == [18, 32, 4] and result["lit"] and result["render_result"] == "RENDER_RESULT"
    assert result["bench_modules"] == []


def test_the_bench_command_says_the_benchmark_is_not_shipped(without_bench, tmp_path):
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("python -m runs under the bpy module's python")
    run = subprocess.run([sys.executable, "-m", "raytrace_addon", "bench", "--quick", "-o", str(tmp_path / "out")],
                         cwd=str(without_bench), env=dict(os.environ, PYTHONPATH=""),
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1 and run.stdout == "", run.stdout + run.stderr
    assert run.stderr.count("\n") == 1 and "not part of the extension" in run.stderr, run.stderr
    assert not (tmp_path / "out").exists()


def imported_modules(path, package):
    """Absolute names of the modules a file imports (relative imports resolved against its package)."""
    names = []
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[:len(package.split(".")) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            names += [module] + [f"{module}.{alias.name}" for alias in node.names]
    return names


def test_nothing_outside_the_benchmark_imports_it():
    """No import cycle: the benchmark imports the Blender layer, never the other way round."""
    offenders = []
    for folder, dirs, files in os.walk(PACKAGE):
        dirs[:] = [d for d in dirs if d not in ("bench", "__pycache__")]
        for name in files:
            if not name.endswith(".py"):
                continue
            path = os.path.join(folder, name)
            relative = os.path.relpath(path, PACKAGE)
            package = ".".join(["raytrace_addon"] + os.path.dirname(relative).split(os.sep)).rstrip(".")
            uses = [m for m in imported_modules(path, package)
                    if m == "raytrace_addon.bench" or m.startswith("raytrace_addon.bench.")]
            if uses and relative != BENCH_COMMAND:
                offenders.append((relative, uses))
    assert offenders == []
