"""The core, and the Blender layer's bpy-free modules, never import bpy or mathutils:
importing them in a fresh interpreter leaves bpy, mathutils and bmesh out of
sys.modules (whether or not bpy is installed)."""

import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# The Blender layer's conversions, sphere fitting and verify's model and classifier:
# plain values in, plain values out, so they are tested here without bpy.
BPY_FREE_BLENDER_MODULES = ("convert", "fitting", "verify", "viewport_trace")

PROBE = """
import importlib, pkgutil, sys
import raytrace_addon.core as core
for module in pkgutil.iter_modules(core.__path__):
    importlib.import_module("raytrace_addon.core." + module.name)
for name in sys.argv[1:]:
    importlib.import_module("raytrace_addon.blender." + name)
print(sorted(name for name in ("bpy", "mathutils", "bmesh") if name in sys.modules))
"""


def test_core_and_conversions_import_without_bpy():
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("inside Blender bpy is always loaded; the bpy-module run checks this")
    run = subprocess.run([sys.executable, "-c", PROBE, *BPY_FREE_BLENDER_MODULES], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"
