"""The package: extension zip (build, validate, install, enable, render, disable),
clean register/unregister cycles, and the legacy add-on that Blender 3.4 loads."""

import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
import zipfile

import pytest

bpy = pytest.importorskip("bpy")

import addon_utils  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXTENSION_MODULE = "bl_ext.user_default.raytrace_addon"


def needs_extensions():
    if bpy.app.version < (4, 2, 0):
        pytest.skip(f"extensions need Blender 4.2+, this is {bpy.app.version_string}")
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("the extension tool and the install test run under the bpy module's python")


def extension_tool():
    return os.path.join(bpy.utils.system_resource("SCRIPTS"), "addons_core", "bl_pkg", "cli", "blender_ext.py")


@pytest.fixture(scope="module")
def built_zip(tmp_path_factory):
    needs_extensions()
    out = tmp_path_factory.mktemp("build")
    run = subprocess.run(
        [sys.executable, extension_tool(), "build", "--source-dir", ROOT, "--output-dir", str(out)],
        capture_output=True, text=True, timeout=120,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    (path,) = out.glob("raytrace_addon-*.zip")
    return path


def test_manifest_validates():
    needs_extensions()
    run = subprocess.run([sys.executable, extension_tool(), "validate", ROOT], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and "Success" in run.stdout, run.stdout + run.stderr


def test_zip_validates_and_holds_only_the_add_on(built_zip):
    run = subprocess.run([sys.executable, extension_tool(), "validate", str(built_zip)],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and "Success" in run.stdout, run.stdout + run.stderr
    names = zipfile.ZipFile(built_zip).namelist()
    assert {"blender_manifest.toml", "__init__.py", "raytrace_addon/__init__.py",
            "raytrace_addon/blender/engine.py", "raytrace_addon/bridge/convert.py",
            "raytrace_addon/core/render.py"} <= set(names)
    top = {name.split("/")[0] for name in names}
    assert top == {"blender_manifest.toml", "__init__.py", "raytrace_addon"}, top
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc") or "/." in "/" + n]
    # The benchmark is a developer tool (the bpy module from a checkout), not part of the add-on.
    assert not [n for n in names if n.startswith("raytrace_addon/bench/") or "bench_scenes" in n]
    assert not [n for n in names if n.endswith(".zip") or n.startswith("dist/")]


def add_on_source(folder):
    """The files Blender's tool packs, copied into folder (which then acts as a fresh clone)."""
    folder.mkdir()
    for name in ("blender_manifest.toml", "__init__.py"):
        shutil.copy(os.path.join(ROOT, name), folder / name)
    shutil.copytree(os.path.join(ROOT, "raytrace_addon"), folder / "raytrace_addon",
                    ignore=shutil.ignore_patterns("__pycache__"))
    return folder


def test_a_rebuild_into_dist_packs_neither_dist_nor_zips(tmp_path):
    needs_extensions()
    source = add_on_source(tmp_path / "source")
    dist = source / "dist"
    dist.mkdir()
    # A stray zip deeper in the tree must stay out too ("/*.zip" caught only the top level).
    (source / "raytrace_addon" / "old.zip").write_bytes(b"PK\x05\x06" + bytes(18))
    listings = []
    for _ in range(2):
        run = subprocess.run([sys.executable, extension_tool(), "build", "--source-dir", str(source),
                              "--output-dir", str(dist)], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr
        (path,) = dist.glob("raytrace_addon-*.zip")
        listings.append(sorted(zipfile.ZipFile(path).namelist()))
    assert listings[0] == listings[1]
    assert not [n for n in listings[1] if n.endswith(".zip") or n.startswith("dist/")], listings[1]


def test_dev_build_makes_its_output_folder(tmp_path):
    # The README's build command on a fresh clone: Blender's tool does not create dist/.
    needs_extensions()
    venv = os.environ.get("RAYTRACE_VENV", os.path.join(ROOT, ".venv"))
    if not os.path.exists(os.path.join(venv, "bin", "python")):
        pytest.skip(f"./dev build uses the project's virtual environment, and {venv} does not exist")
    out = tmp_path / "fresh" / "dist"
    run = subprocess.run([os.path.join(ROOT, "dev"), "build", str(out)], capture_output=True, text=True,
                         timeout=300, env=dict(os.environ, RAYTRACE_VENV=venv))
    assert run.returncode == 0, run.stdout + run.stderr
    assert len(list(out.glob("raytrace_addon-*.zip"))) == 1


def test_dev_build_packs_only_tracked_files(tmp_path):
    """A working tree with untracked files (a virtual environment, Xvfb's lock, a scratch module
    inside the package, which the manifest's patterns would pack): ./dev build packs the tracked
    files only, as they are in the tree (an edit to a tracked file is packed)."""
    needs_extensions()
    venv = os.environ.get("RAYTRACE_VENV", os.path.join(ROOT, ".venv"))
    if not os.path.exists(os.path.join(venv, "bin", "python")) or shutil.which("git") is None:
        pytest.skip(f"./dev build needs git and the project's virtual environment ({venv})")
    tree = tmp_path / "tree"
    subprocess.run(["git", "clone", "--quiet", "--no-hardlinks", ROOT, str(tree)], check=True, timeout=120)
    untracked = ["venv/lib/python3.11/site-packages/numpy/__init__.py", ".X99-lock", "Xvfb.log",
                 "raytrace_addon/scratch.py", "raytrace_addon/core/notes.txt"]
    for name in untracked:
        (tree / name).parent.mkdir(parents=True, exist_ok=True)
        (tree / name).write_text("# not tracked\n")
    engine = tree / "raytrace_addon" / "blender" / "engine.py"
    engine.write_text(engine.read_text() + "# edited in the tree\n")
    out = tmp_path / "dist"
    run = subprocess.run([str(tree / "dev"), "build", str(out)], capture_output=True, text=True, timeout=300,
                         env=dict(os.environ, RAYTRACE_VENV=venv))
    assert run.returncode == 0, run.stdout + run.stderr
    (path,) = out.glob("raytrace_addon-*.zip")
    with zipfile.ZipFile(path) as packed:
        names = set(packed.namelist())
        assert packed.read("raytrace_addon/blender/engine.py").endswith(b"# edited in the tree\n")
    assert not names & set(untracked) and not [n for n in names if n.startswith("venv/")], sorted(names)
    tracked = subprocess.run(["git", "ls-files"], cwd=tree, capture_output=True, text=True, check=True).stdout.split()
    assert names <= set(tracked) and "raytrace_addon/core/render.py" in names


# The scene both scripts trace: a new empty file, a camera 6 units off a unit UV sphere, 16 x 12.
ONE_SPHERE_SCENE = textwrap.dedent("""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0, -6, 0), (math.pi / 2, 0, 0)
    scene.camera = cam
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0)
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 16, 12, 100
""")


INSTALL_SCRIPT = textwrap.dedent("""
    import json, math, sys
    import bpy
    zip_path, out_png, module = sys.argv[1:4]
    result = {}
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    result["enabled"] = module in bpy.context.preferences.addons
    result["engine"] = hasattr(bpy.types, "RAYTRACE_OT_render_image") and hasattr(bpy.types.Scene, "raytrace")
    # Every module the zip ships imports without the benchmark, which it does not ship.
    import importlib, os, pkgutil
    package = importlib.import_module(module + ".raytrace_addon")
    result["bench_shipped"] = os.path.exists(os.path.join(package.__path__[0], "bench"))
    result["import_errors"] = []
    for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
        if not info.name.endswith("__main__"):
            try:
                importlib.import_module(info.name)
            except Exception as error:
                result["import_errors"].append(f"{info.name}: {error!r}")
""") + ONE_SPHERE_SCENE + textwrap.dedent("""
    scene.render.engine = "RAYTRACE_EUVW"
    scene.render.filepath = out_png
    bpy.ops.render.render(write_still=True)
    bpy.ops.raytrace.render_image()
    result["image"] = tuple(bpy.data.images["Raytrace"].size)
    bpy.ops.preferences.addon_disable(module=module)
    result["disabled"] = module not in bpy.context.preferences.addons
    result["left"] = [n for n in dir(bpy.types) if n.startswith(("RAYTRACE", "RENDER_PT_raytrace", "VIEW3D_PT_raytrace"))]
    result["scene_property"] = hasattr(bpy.types.Scene, "raytrace")
    print("RESULT " + json.dumps(result))
""")


def test_zip_installs_enables_renders_and_disables(built_zip, tmp_path):
    script = tmp_path / "install.py"
    script.write_text(INSTALL_SCRIPT)
    out_png = tmp_path / "installed.png"
    # A private user folder, so the user's own Blender configuration is never touched.
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    run = subprocess.run([sys.executable, str(script), str(built_zip), str(out_png), EXTENSION_MODULE],
                         env=env, capture_output=True, text=True, timeout=300, cwd=str(tmp_path))
    lines = [line for line in run.stdout.splitlines() if line.startswith("RESULT ")]
    assert run.returncode == 0 and lines, run.stdout[-3000:] + run.stderr[-3000:]
    result = json.loads(lines[0][len("RESULT "):])
    assert result == {"enabled": True, "engine": True, "bench_shipped": False, "import_errors": [],
                      "image": [16, 12], "disabled": True, "left": [], "scene_property": False}
    assert out_png.exists()
    assert (tmp_path / "user" / "extensions" / "user_default" / "raytrace_addon" / "blender_manifest.toml").exists()


SCRIPT_API = textwrap.dedent("""
    import importlib, json, math, os, sys
    import bpy
    zip_path, folder = sys.argv[1:3]
    before = "raytrace_addon" in sys.modules
    # A repository of the user's own, not user_default: its module name is Blender's choice.
    bpy.ops.preferences.extension_repo_add(name="Class Room", type="LOCAL", use_custom_directory=True,
                                           custom_directory=folder)
    (repo,) = [r.module for r in bpy.context.preferences.extensions.repos if r.name == "Class Room"]
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo=repo, enable_on_install=True)
    result = {"repo": repo, "before": before}
    # What a script in Blender writes, whatever the repository: the README's line.
    import raytrace_addon
    extension = importlib.import_module(f"bl_ext.{repo}.raytrace_addon")
    result["name"] = raytrace_addon.__name__
    result["same"] = [getattr(raytrace_addon, n) is getattr(extension, n)
                      for n in ("trace_scene", "verify_scene", "explain_pixel")]
""") + ONE_SPHERE_SCENE + textwrap.dedent("""
    result["traced"] = list(raytrace_addon.trace_scene(scene).rgba.shape)
    bpy.ops.preferences.addon_disable(module=f"bl_ext.{repo}.raytrace_addon")
    result["after_disable"] = "raytrace_addon" in sys.modules
    print("RESULT " + json.dumps(result))
""")


def test_a_script_reaches_the_api_as_import_raytrace_addon_in_any_repository(built_zip, tmp_path):
    """Installed as an extension in a repository that is not user_default, `import raytrace_addon`
    (the README's line) is the extension's package, while it is enabled."""
    script = tmp_path / "script_api.py"
    script.write_text(SCRIPT_API)
    (tmp_path / "repo").mkdir()
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    # cwd and PYTHONPATH without the checkout: the checkout's package must not be what is imported.
    env.pop("PYTHONPATH", None)
    run = subprocess.run([sys.executable, str(script), str(built_zip), str(tmp_path / "repo")],
                         env=env, capture_output=True, text=True, timeout=300, cwd=str(tmp_path))
    lines = [line for line in run.stdout.splitlines() if line.startswith("RESULT ")]
    assert run.returncode == 0 and lines, run.stdout[-3000:] + run.stderr[-3000:]
    result = json.loads(lines[0][len("RESULT "):])
    repo = result["repo"]
    assert repo != "user_default" and not result["before"] and not result["after_disable"], result
    assert result["name"] == f"bl_ext.{repo}.raytrace_addon.raytrace_addon" and result["same"] == [True] * 3
    assert result["traced"] == [12, 16, 4]


def footprint():
    """Everything the add-on can leave behind in Blender's Python state."""
    from raytrace_addon.blender import registration
    from raytrace_addon.blender.engine import ENGINE_ID

    return {
        "classes": sorted(cls.__name__ for module in registration.MODULES for cls in module.classes
                          if cls.is_registered),
        "engine": bpy.types.RenderEngine.bl_rna_get_subclass_py(ENGINE_ID) is not None,
        "operators": sorted(dir(bpy.ops.raytrace)),
        "types": sorted(name for name in dir(bpy.types) if "raytrace" in name.lower()),
        "scene_properties": sorted(p.identifier for p in bpy.types.Scene.bl_rna.properties),
        "scene_attribute": hasattr(bpy.types.Scene, "raytrace"),
        "handlers": {name: len(getattr(bpy.app.handlers, name)) for name in dir(bpy.app.handlers)
                     if isinstance(getattr(bpy.app.handlers, name), list)},
        "compat_panels": sorted(p.__name__ for p in bpy.types.Panel.__subclasses__()
                                if p.is_registered and ENGINE_ID in getattr(p, "COMPAT_ENGINES", ())),
    }


def test_register_unregister_twenty_times_leaves_nothing():
    import raytrace_addon

    before = footprint()
    assert not before["scene_attribute"], "the add-on was left registered by an earlier test"
    start = time.perf_counter()
    for _ in range(20):
        raytrace_addon.register()
        registered = footprint()
        raytrace_addon.unregister()
    print(f"register + unregister x20: {time.perf_counter() - start:.3f} s")
    assert footprint() == before
    assert registered["scene_attribute"] and registered["engine"] and not before["engine"]
    assert {"render_image", "verify", "draw_construction", "clear_construction", "explain_pixel"} <= set(
        registered["operators"])
    assert "RaytraceSettings" in registered["classes"]
    assert before["classes"] == []
    assert {"DATA_PT_lens", "RENDER_PT_format", "RENDER_PT_raytrace_sampling"} <= set(registered["compat_panels"])


def test_loads_as_a_legacy_add_on():
    # The repository's raytrace_addon folder on sys.path (tests/conftest.py) is
    # what Blender 3.4 finds in its scripts/addons folder: bl_info and register().
    before = footprint()
    module = addon_utils.enable("raytrace_addon", default_set=False, handle_error=None)
    try:
        assert module is not None and module.bl_info["blender"] == (3, 4, 0)
        assert footprint()["engine"] and "render_image" in dir(bpy.ops.raytrace)
    finally:
        addon_utils.disable("raytrace_addon", default_set=False)
    assert footprint() == before
