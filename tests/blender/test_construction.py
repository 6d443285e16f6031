"""The construction drawn into a real scene: objects at exactly the computed
coordinates, rerun replaces, clear restores the file, renders are unaffected.

Tolerance: Blender stores curve points and object locations in float32, so a
drawn coordinate x is the computed one rounded to float32, within half an ulp:
|x| * 2^-24. One float32 epsilon of the largest coordinate bounds that, and is
far below any drawing error (a wrong point is off by at least a pixel's width).
"""

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from construction_scene import build_scene, datablock_counts, scene_state  # noqa: E402

import raytrace_addon  # noqa: E402
from raytrace_addon.blender import construction, construction_ops, construction_panel  # noqa: E402
from raytrace_addon.blender.explain import ExplainError  # noqa: E402
from raytrace_addon.blender.scene import read_scene  # noqa: E402
from raytrace_addon.bridge.construction import drawing_scale  # noqa: E402
from raytrace_addon.core.explain import format_explanation  # noqa: E402
from raytrace_addon.core.practice import explain_practice, practice  # noqa: E402

EPS32 = float(np.finfo(np.float32).eps)


def parts_by_key(collection):
    return {obj[construction.PART_KEY]: obj for obj in collection.objects}


def curve_points(obj):
    """World coordinates of each spline's points (the object has the identity transform)."""
    assert np.allclose(np.array(obj.matrix_world), np.eye(4))
    return [np.array([tuple(p.co)[:3] for p in spline.points]) for spline in obj.data.splines]


def assert_at(drawn, expected):
    drawn, expected = np.asarray(drawn, dtype=np.float64), np.asarray(expected, dtype=np.float64)
    bound = EPS32 * max(1.0, np.abs(expected).max())
    assert drawn.shape == expected.shape and np.abs(drawn - expected).max() <= bound, (drawn, expected)


def others(scene):
    """scene_state without the construction's own objects."""
    objects, camera, children = scene_state(scene)
    mine = {obj.name for obj in scene.objects if construction.PART_KEY in obj}
    return {k: v for k, v in objects.items() if k not in mine}, camera, tuple(
        c for c in children if c != construction.COLLECTION_NAME)


def hit_pixel(scene, name="Big"):
    """A pixel whose viewing ray hits `name`, away from its silhouette (from trace_scene)."""
    result = raytrace_addon.trace_scene(scene)
    k = result.objects.index(name)
    rows, cols = np.nonzero(result.object_index == k)
    middle = len(rows) // 2
    return int(cols[middle]), int(rows[middle])


@pytest.mark.parametrize("projection", ["PERSP", "ORTHO"])
def test_objects_sit_at_the_computed_coordinates(projection):
    scene = build_scene(projection)
    i, j = hit_pixel(scene)
    collection, ex = construction.draw_construction(scene, i, j)
    assert collection.name == construction.COLLECTION_NAME and collection.hide_render
    parts = parts_by_key(collection)
    cam = read_scene(scene).camera
    a = 0.5 * max(cam.r - cam.l, cam.t - cam.b)
    depth = cam.d if projection == "PERSP" else 0.0

    def plane(u, v):
        return cam.e + u * cam.u + v * cam.v - depth * cam.w

    assert_at(parts["e"].location, cam.e)
    for axis in "uvw":
        (line,) = curve_points(parts[f"{axis}_axis"])
        assert_at(line, [cam.e, cam.e + a * getattr(cam, axis)])
        assert parts[f"{axis}_label"].data.body == axis
    (rectangle,) = curve_points(parts["image_plane"])
    assert parts["image_plane"].data.splines[0].use_cyclic_u
    assert_at(rectangle, [plane(cam.l, cam.b), plane(cam.r, cam.b), plane(cam.r, cam.t), plane(cam.l, cam.t)])
    # 48 x 32 pixels: more than MAX_GRID_LINES columns, so every 2nd column line; 31 inner row lines.
    grid = curve_points(parts["pixel_grid"])
    columns = [line for line in grid if np.allclose(line[0] - line[1], (cam.b - cam.t) * cam.v, atol=1e-6)]
    assert len(columns) == 23 and len(grid) == 23 + 31
    for k, line in enumerate(columns, 1):
        u = cam.l + (cam.r - cam.l) * 2 * k / cam.nx
        assert_at(line, [plane(u, cam.b), plane(u, cam.t)])
    (cell,) = curve_points(parts["pixel"])
    pw, ph = (cam.r - cam.l) / cam.nx, (cam.t - cam.b) / cam.ny
    u0, v0 = cam.l + i * pw, cam.b + j * ph
    assert_at(cell, [plane(u0, v0), plane(u0 + pw, v0), plane(u0 + pw, v0 + ph), plane(u0, v0 + ph)])

    # The ray: origin (e, or e + u u + v v) to the first hit, which lies on the sphere read from Blender.
    big = ex["spheres"][ex["nearest"]["index"]]
    c, R = np.array(big["c"]), big["R"]
    p = np.array(ex["nearest"]["p"])
    assert abs(np.linalg.norm(p - c) - R) <= 1e-12 * R
    origin = cam.e if projection == "PERSP" else plane(ex["u"], ex["v"])
    (ray,) = curve_points(parts["ray"])
    assert_at(ray, [origin, p])
    assert_at(parts["first_hit"].location, p)
    assert_at(parts["second_hit"].location, big["P1"])
    (inside,) = curve_points(parts["inside"])
    assert_at(inside, [p, big["P1"]])
    n = (p - c) / R
    (normal,) = curve_points(parts["n"])
    assert_at(normal, [p, p + a * n])
    # l for the sun is its local +Z (a sun shines along its -Z).
    sun = np.array(scene.objects["Sun"].matrix_world)[:3, 2]
    (to_sun,) = curve_points(parts["l0"])
    assert_at(to_sun, [p, p + a * sun / np.linalg.norm(sun)])
    lamp = np.array(scene.objects["Lamp"].location)
    (to_lamp,) = curve_points(parts["l1"])
    assert_at(to_lamp, [p, p + a * (lamp - p) / np.linalg.norm(lamp - p)])
    assert {parts[k].data.body for k in ("e_label", "n_label", "first_hit_label")} == {"e", "n", "P2"}
    # Labels face the camera: their local x, y, z are u, v, w. Blender keeps the rotation
    # as float32 Euler angles, so the axes come back through float32 sin and cos: 4 EPS32.
    label = np.array(parts["n_label"].matrix_world)
    assert np.abs(label[:3, :3] - np.column_stack((cam.u, cam.v, cam.w))).max() <= 4 * EPS32
    assert_at(label[:3, 3], p + 1.1 * a * n)


def test_practice3_drawn_from_a_core_camera_has_its_13_by_11_grid():
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    problem = practice("practice3")
    (ex,) = explain_practice(problem)
    parts = parts_by_key(construction.draw_construction_for(scene, problem.camera, ex))
    (rectangle,) = curve_points(parts["image_plane"])
    # Orthographic: the plane through E = (-2, 7, 17), l, r, b, t = -15, 15, -10, 10.
    assert_at(rectangle, [(-17, -3, 17), (13, -3, 17), (13, 17, 17), (-17, 17, 17)])
    assert len(curve_points(parts["pixel_grid"])) == 12 + 10  # inner lines of 13 x 11, none thinned
    assert_at(parts["first_hit"].location, (-2, 7, 3 + math.sqrt(59)))
    assert_at(parts["second_hit"].location, (-2, 7, 3 - math.sqrt(59)))
    (ray,) = curve_points(parts["ray"])
    assert_at(ray, [(-2, 7, 17), (-2, 7, 3 + math.sqrt(59))])
    assert_at(parts["s"].location, (-2, 7, -8))


def test_rerun_replaces_and_clear_restores_the_file():
    scene = build_scene()
    counts, state = datablock_counts(), others(scene)
    names_before = {kind: sorted(b.name for b in getattr(bpy.data, kind)) for kind in ("objects", "materials")}
    construction.draw_construction(scene, 30, 14)
    drawn = datablock_counts()
    first_names = sorted(o.name for o in construction.find_collection(scene).objects)
    assert drawn["objects"] > counts["objects"] and drawn["collections"] == counts["collections"] + 1
    construction.draw_construction(scene, 30, 14)
    assert datablock_counts() == drawn
    assert sorted(o.name for o in construction.find_collection(scene).objects) == first_names  # no ".001"
    construction.draw_construction(scene, 2, 2)  # a miss: fewer parts, still one collection
    assert "pixel (2, 2)" in construction.find_collection(scene).objects
    assert [c.name for c in scene.collection.children] == [construction.COLLECTION_NAME]
    assert others(scene) == state
    assert construction.clear_construction(scene)
    assert datablock_counts() == counts and others(scene) == state
    assert {kind: sorted(b.name for b in getattr(bpy.data, kind)) for kind in names_before} == names_before
    assert construction.find_collection(scene) is None and not construction.clear_construction(scene)


def test_the_construction_is_invisible_to_renders():
    scene = build_scene(nx=24, ny=16)
    before = raytrace_addon.trace_scene(scene)
    construction.draw_construction(scene, 12, 8)
    after = raytrace_addon.trace_scene(scene)
    np.testing.assert_array_equal(after.rgba, before.rgba)
    assert after.objects == before.objects and after.skipped == before.skipped


def test_pixel_outside_the_raster_is_a_clear_error():
    scene = build_scene()
    with pytest.raises(ExplainError, match=r"pixel \(48, 0\) is outside the 48 x 32 raster"):
        construction.draw_construction(scene, 48, 0)
    assert construction.find_collection(scene) is None


@pytest.fixture
def operators():
    """The module's operators registered (unless the add-on already did)."""
    mine = [cls for cls in construction_ops.classes if not hasattr(bpy.types, cls.__name__)]
    for cls in mine:
        bpy.utils.register_class(cls)
    yield
    for cls in reversed(mine):
        bpy.utils.unregister_class(cls)


def test_operators_draw_explain_and_clear(operators, capfd):
    scene = build_scene()
    counts = datablock_counts()
    assert bpy.ops.raytrace.clear_construction.poll() is False
    assert bpy.ops.raytrace.draw_construction(i=30, j=14) == {"FINISHED"}
    collection = construction.find_collection(scene)
    assert parts_by_key(collection)["pixel"].name == "pixel (30, 14)"
    assert bpy.ops.raytrace.explain_pixel(i=30, j=14) == {"FINISHED"}
    lines = construction_panel.readout_lines(scene)
    assert any(line.startswith("5. Nearest hit: 'Big'") for line in lines)
    # Every step goes into the add-on's own Text datablock; the panel shows two short lines.
    text = bpy.data.texts[construction.TEXT_NAME]
    assert text.as_string().splitlines() == format_explanation(
        construction_ops.LAST_EXPLANATION[scene.name_full]).splitlines()
    summary = construction_panel.summary_lines(scene)
    assert summary[0].startswith("Pixel (30, 14): Big at t = ") and summary[1].startswith("L = [")
    with pytest.raises(RuntimeError, match="outside the 48 x 32 raster"):
        bpy.ops.raytrace.explain_pixel(i=99, j=0)
    capfd.readouterr()
    assert bpy.ops.raytrace.clear_construction() == {"FINISHED"}
    # Blender 3.4 printed "ERROR (bke.lib_id_delete) ... Deleting VFont Bfont Regular which still has 1 users".
    console = capfd.readouterr()
    assert "Deleting" not in console.out + console.err
    bpy.data.texts.remove(text)
    assert datablock_counts() == counts
    assert bpy.ops.raytrace.explain_pixel(i=30, j=14) == {"FINISHED"}
    assert construction_panel.summary_lines(scene)
    scene.camera = None
    assert bpy.ops.raytrace.draw_construction.poll() is False
    assert construction_panel.summary_lines(scene) == []  # the summary goes with its camera


def test_rays_by_origin_and_end_point_and_the_scale_option():
    """Practice 1's ray 1 misses: drawn from its origin along d for max(|d|, 4a);
    with scale a = 2 the axes are 2 long."""
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    problem = practice("practice1")
    first, _ = explain_practice(problem)
    parts = parts_by_key(construction.draw_construction_for(scene, problem.camera, first, scale=2.0))
    assert "pixel" not in parts and "first_hit" not in parts and parts["ray"].name == "viewing ray (misses)"
    (ray,) = curve_points(parts["ray"])
    assert_at(ray, [(6, 6, 6), (6, 6, 6 - 8)])  # |d| = 6 < 4a = 8, along d = (0, 0, -6)
    assert_at(parts["s"].location, (6, 6, 0))
    (u_axis,) = curve_points(parts["u_axis"])
    assert_at(u_axis, [(4, 4, 6), (6, 4, 6)])


def test_the_reflected_and_refracted_rays_of_a_glass_hit_are_drawn():
    """At a glass ball the construction draws r and t from the hit, each to where its explanation says
    it meets the next thing (here the background, 4a long), along its explained direction."""
    from raytrace_addon.core import Camera, Lights, Materials, SceneData, Shapes
    from raytrace_addon.core.explain import explain_pixel

    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    camera = Camera((0, 0, 5.0), (1, 0, 0), (0, 1, 0), (0, 0, 1), -0.3, 0.3, -0.3, 0.3, 7, 7, d=1.0)
    data = SceneData(Shapes.spheres([(0, 0, 0)], [1.0]), Materials(kd=[(0, 0, 0)], transmission=[1.0], ior=[1.5]),
                     Lights())
    ex = explain_pixel(camera, data, 4, 3)
    parts = parts_by_key(construction.draw_construction_for(scene, camera, ex))
    p = np.array(ex["nearest"]["p"])
    a = drawing_scale(camera)
    for b, bounce in enumerate(ex["shading"]["bounces"]):
        (line,) = curve_points(parts[f"bounce{b}"])
        reach = bounce["distance"] if np.isfinite(bounce["distance"]) else 4 * a
        assert_at(line, [p, p + reach * np.array(bounce["direction"])])
    assert [b["kind"] for b in ex["shading"]["bounces"]] == ["reflected", "refracted"]
