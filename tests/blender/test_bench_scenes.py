"""The benchmark's two halves are one scene: each family's core objects (bench/scenes.py),
built in Blender by blender/build.py and read back by the scene reader, give the core
camera, shapes, materials, lights and world again, to the float32 bounds of
scene_round_trip.py. (The sun once came back 1/pi too dim: the builder skipped the
reader's light-unit factor.)"""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from raytrace_addon.bench import scenes  # noqa: E402
from raytrace_addon.bench.runner import FULL, QUICK, build_blender, without_term  # noqa: E402
from raytrace_addon.blender import bench_scenes  # noqa: E402
from raytrace_addon.blender.scene import read_scene  # noqa: E402
from raytrace_addon.core import Settings, render  # noqa: E402
from raytrace_addon.core.shading import SUN  # noqa: E402
from scene_round_trip import (  # noqa: E402
    assert_camera_round_trip, assert_lights_and_world_round_trip, assert_materials_round_trip,
    assert_shapes_round_trip,
)

# Small members of every family (the weekend's span 2: the book's layout for a, b in -2..1).
SMALL = [("field", 10, 64, 48), ("volume", 30, 64, 36), ("mirrors", 10, 64, 48), ("weekend", 2, 64, 36)]


@pytest.fixture(scope="module", params=SMALL, ids=lambda spec: spec[0])
def built(request):
    bench = scenes.bench_scene(*request.param)
    scene = build_blender(bench_scenes, bench)
    return bench, scene, read_scene(scene)


def test_the_blender_half_reads_back_as_the_core_half(built):
    bench, _, reading = built
    assert reading.skipped == []
    assert_camera_round_trip(reading, bench.camera, bench.data)
    assert_shapes_round_trip(reading, bench.data)
    assert_materials_round_trip(reading, bench.data)
    assert_lights_and_world_round_trip(reading, bench.data)


def test_the_blender_sun_is_the_core_sun(built):
    """The bug this builder fixed: Blender's sun strength S gives P = S / pi, so a core P of 1 needs S = pi."""
    bench, scene, reading = built
    suns = [obj.data for obj in scene.objects if obj.type == "LIGHT" and obj.data.type == "SUN"]
    for sun, P in zip(suns, bench.data.lights.P[bench.data.lights.kind == SUN]):
        assert sun.energy == pytest.approx(np.pi * P.max(), rel=1e-6)


def test_glass_is_principled_glass_in_blender(built):
    bench, scene, _ = built
    for k in bench.glass:
        node = next(n for n in scene.objects[bench.data.names[k]].material_slots[0].material.node_tree.nodes
                    if n.bl_idname == "ShaderNodeBsdfPrincipled")
        transmission = node.inputs.get("Transmission Weight") or node.inputs["Transmission"]
        assert transmission.default_value == 1.0
        assert node.inputs["IOR"].default_value == pytest.approx(1.5)


def test_each_term_taken_out_leaves_the_rest(built):
    """without_term: the mirrors (or glass) made diffuse, every other sphere untouched; the image differs."""
    bench, _, reading = built
    for term, which in (("mirrors", bench.mirrors), ("glass", bench.glass)):
        if not len(which):
            continue
        plain, settings = without_term(term, bench, reading)
        names = {bench.data.names[k] for k in which}
        changed = np.array([name in names for name in reading.data.names])
        np.testing.assert_array_equal(plain.materials.kd[~changed], reading.data.materials.kd[~changed])
        assert not plain.materials.km[changed].any() and not plain.materials.ks[changed].any()
        before = render(reading.camera, reading.data, Settings()).rgba
        after = render(reading.camera, plain, settings).rgba
        assert not np.array_equal(before, after)


def test_the_weekend_layout_is_the_books():
    """Book 1's final scene: the r = 1000 ground, small spheres of r = 0.2 on a jittered
    22 x 22 grid (none within 0.9 of (4, 0.2, 0)), the three r = 1 spheres; y-up turned z-up."""
    centres, radii, kinds, albedo, fuzz = scenes.weekend_layout()
    small = radii == 0.2
    assert radii[0] == 1000.0 and tuple(centres[0]) == (0.0, -1000.0, 0.0)
    assert 22 * 22 - 10 < small.sum() <= 22 * 22
    assert (np.linalg.norm(centres[small] - (4.0, 0.2, 0.0), axis=1) > 0.9).all()
    assert np.allclose(centres[small, 1], 0.2)
    assert (centres[small, 0] >= -11).all() and (centres[small, 0] < 10 + 0.9).all()
    big = [tuple(c) for c in centres[radii == 1.0]]
    assert big == [(0.0, 1.0, 0.0), (-4.0, 1.0, 0.0), (4.0, 1.0, 0.0)]
    assert list(kinds[radii == 1.0]) == [scenes.GLASS, scenes.DIFFUSE, scenes.METAL]
    metal = kinds == scenes.METAL
    assert (albedo[metal] >= 0.5).all() and (fuzz[metal] <= 0.5).all()
    bench = scenes.weekend_scene(120, 68)
    # The camera at (13, 2, 3) y-up is (13, -3, 2) z-up, its up +z; vertical fov 20 degrees.
    np.testing.assert_allclose(bench.camera.e, (13.0, -3.0, 2.0))
    assert bench.camera.v[2] > 0.9
    assert 2 * np.degrees(np.arctan(bench.camera.t / bench.camera.d)) == pytest.approx(20.0)
    np.testing.assert_allclose(bench.data.shapes.centre[0], (0.0, 0.0, -1000.0))


def test_the_volume_grows_in_covered_area_with_n():
    areas = [scenes.covered_image_areas(b.camera, b.data.shapes)
             for b in (scenes.volume_scene(n, 192, 108) for n in (100, 1000))]
    assert 1.0 < areas[0] < 3.0 and 8 * areas[0] < areas[1] < 12 * areas[0]


def test_the_plans_name_every_family():
    for plan in (FULL, QUICK):
        assert {spec[0] for spec in plan.families} == set(scenes.FAMILIES)
        assert {term for term, *_ in plan.terms} == {"shadows", "mirrors", "glass"}
