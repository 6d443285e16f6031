"""The core, the bridge and the Blender layer's bpy-free modules never import bpy or mathutils:
importing them in a fresh interpreter leaves bpy, mathutils and bmesh out of
sys.modules (whether or not bpy is installed)."""

import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# Verify's model and classifier: plain values in, plain values out, so they are tested here
# without bpy (the bridge's conversions and fittings: every module of raytrace_addon.bridge).
BPY_FREE_BLENDER_MODULES = ("verify",)

PROBE = """
import importlib, pkgutil, sys
import raytrace_addon.bridge as bridge
import raytrace_addon.core as core
for package in (core, bridge):
    for module in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
        importlib.import_module(module.name)
for name in sys.argv[1:]:
    importlib.import_module("raytrace_addon.blender." + name)
print(sorted(name for name in ("bpy", "mathutils", "bmesh") if name in sys.modules))
"""


def test_core_bridge_and_verify_import_without_bpy():
    if os.environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("inside Blender bpy is always loaded; the bpy-module run checks this")
    run = subprocess.run([sys.executable, "-c", PROBE, *BPY_FREE_BLENDER_MODULES], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"
