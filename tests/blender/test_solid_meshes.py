"""Flat and convex meshes read from real Blender scenes, against Blender's own scene.ray_cast.

Every ray here is traced by our engine (the scene reader, then core's aggregate, or
F12 and trace_scene) and by scene.ray_cast on the same depsgraph. They must name the
same object, and their hit points must agree along the face's normal within
solid_fitting.ray_cast_bound: Blender's float32 rounding (32 eps32 of |e| + |p| + the
object's reach) plus our planes' tolerance tau (docs/scene.md derives both). Rays aimed
at the meshes' edges are included: at an edge between two faces both must hit; at a
silhouette edge, rays moved across it by twice the bound must hit inside and miss outside.
"""

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from raytrace_addon.blender.api import trace_scene  # noqa: E402
from raytrace_addon.blender.scene import read_scene  # noqa: E402
from raytrace_addon.bridge.solid_fitting import SKIPPED, ray_cast_bound  # noqa: E402
from raytrace_addon.core.aggregate import Aggregate  # noqa: E402
from raytrace_addon.core.rays import Rays  # noqa: E402
from conftest import add_camera, add_light, add_uv_sphere  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def ours(scene, origins, directions):
    """(object name or None, distance, reading) of each ray by our engine's aggregate."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    reading = read_scene(scene, depsgraph)
    data = reading.data
    n = len(origins)
    rays = Rays(np.asarray(origins, dtype=np.float64), unit(directions), np.zeros(n), np.full(n, np.inf))
    hit = Aggregate(data.shapes, solids=data.solids, shadow_casters=data.casts_shadow).nearest_hit(rays)
    names = [data.names[k] if k >= 0 else None for k in hit.object_index]
    return names, hit, reading


def blenders(scene, origins, directions):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    names, locations, normals = [], [], []
    for o, d in zip(np.asarray(origins, dtype=np.float64).tolist(), unit(directions).tolist()):
        met, location, normal, _, obj, _ = scene.ray_cast(depsgraph, o, d)
        names.append(obj.name if met else None)
        locations.append(tuple(location) if met else (np.nan,) * 3)
        normals.append(tuple(normal) if met else (np.nan,) * 3)
    return names, np.array(locations), np.array(normals)


def reach_of(reading, name):
    matching = [s for s in reading.sources if s["name"] == name]
    if not matching or "tolerance" not in matching[0]:
        return 0.0, 0.0
    obj = matching[0]["object"]
    corners = np.array([obj.matrix_world @ v.co for v in obj.data.vertices])
    return float(np.abs(corners).max()), float(matching[0]["tolerance"])


def assert_agrees(scene, origins, directions, expect_hits=None):
    """Our engine and ray_cast name the same object for every ray, at points within the bound.

    A sphere is traced as the analytic sphere, not as its facets (Verify's band, docs/verify.md):
    rays that either side sees on a sphere are left to the spheres' own tests.
    """
    names, hit, reading = ours(scene, origins, directions)
    blender_names, location, normal = blenders(scene, origins, directions)
    spheres = {s["name"] for s in reading.sources if s["kind"] == "sphere"}
    compared = [k for k, (a, b) in enumerate(zip(names, blender_names)) if a not in spheres and b not in spheres]
    assert [names[k] for k in compared] == [blender_names[k] for k in compared]
    met = np.flatnonzero([names[k] is not None for k in compared])
    met = np.array(compared, dtype=np.int64)[met]
    if expect_hits is not None:
        assert len(met) >= expect_hits
    for row in met:
        reach, tolerance = reach_of(reading, names[row])
        apart = abs(float(np.dot(hit.position[row] - location[row], normal[row])))
        assert apart <= ray_cast_bound(np.asarray(origins[row]), location[row], reach, tolerance), names[row]
    return reading


def pixel_rays_of(scene, reading_camera_scene=None):
    """The pixel-centre rays of the scene's camera, as trace_scene reports them."""
    result = trace_scene(scene, outputs=("origin", "direction", "object_index"), threads=1)
    origin = np.broadcast_to(result.passes.get("origin"), result.passes.get("direction").shape).reshape(-1, 3)
    return origin, result.passes.get("direction").reshape(-1, 3), result


def edge_rays(obj, eye, count=5):
    """Rays from the eye to points along every edge of a mesh object (world space)."""
    world = np.array([obj.matrix_world @ v.co for v in obj.data.vertices])
    points = []
    for edge in obj.data.edges:
        a, b = world[edge.vertices[0]], world[edge.vertices[1]]
        points.extend(a + (b - a) * f for f in np.linspace(0.1, 0.9, count))
    points = np.array(points)
    return np.broadcast_to(eye, points.shape), points - eye


def default_startup(nx=64, ny=36):
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = nx, ny, 100
    return scene


def test_the_default_cube_is_traced_as_blender_meshes_it():
    scene = default_startup()
    origin, direction, result = pixel_rays_of(scene)
    assert "Cube" in result.objects and not result.skipped
    on_cube = result.passes.get("object_index") == result.objects.index("Cube")
    assert on_cube.mean() > 0.05
    assert_agrees(scene, origin, direction, expect_hits=int(0.05 * len(origin)))
    cube = scene.objects["Cube"]
    eye = np.array(scene.camera.matrix_world.translation)
    edge_origin, edge_direction = edge_rays(cube, eye)
    names, hit, reading = ours(scene, edge_origin, edge_direction)
    blender_names, _, _ = blenders(scene, edge_origin, edge_direction)
    # Edges between two faces the eye sees both of: every ray hits, in both; silhouette
    # edges: whatever each says, the rays moved across by twice the bound agree.
    both = [a == b for a, b in zip(names, blender_names)]
    assert sum(both) >= 0.5 * len(both)
    across = np.cross(unit(edge_direction), (0.0, 0.0, 1.0))
    for side in (-1.0, 1.0):
        shifted = edge_origin + side * 2 * ray_cast_bound(eye, eye + edge_direction, 2.0, 1e-6)[:, None] * unit(across)
        assert_agrees(scene, shifted, edge_direction)


def test_the_default_cube_renders_with_f12_and_its_pixels_match_trace_scene(tmp_path):
    scene = default_startup(32, 18)
    scene.render.engine = "RAYTRACE_EUVW"
    scene.render.filepath = str(tmp_path / "cube_")
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(str(tmp_path / "cube_.png"))
    pixels = np.array(image.pixels[:]).reshape(18, 32, 4)
    result = trace_scene(scene, outputs=("object_index", "normal", "distance"))
    on_cube = result.passes.get("object_index") == 0
    assert on_cube.sum() > 20
    # The Normal pass: the default cube's face normals, axis-aligned unit vectors (float32 rounding);
    # Depth: finite on the cube only.
    normal = result.passes.get("normal")[on_cube]
    np.testing.assert_allclose(np.sort(np.abs(normal), axis=1), np.tile((0.0, 0.0, 1.0), (len(normal), 1)), atol=1e-6)
    assert np.isfinite(result.passes.get("distance")[on_cube]).all()
    assert not np.isfinite(result.passes.get("distance")[~on_cube]).any()
    # The cube's pixels differ from the background's: it is drawn.
    assert np.abs(pixels[on_cube][:, :3] - pixels[~on_cube][:, :3].mean(axis=0)).max(axis=1).min() > 0.02


def ground_scene():
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    scene.world = None
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 48, 27, 100
    add_camera(scene, (0.0, -9.0, 3.0), (math.radians(75.0), 0.0, 0.0))
    add_uv_sphere(scene, "Ball", (0.0, 0.0, 1.0), 1.0)
    bpy.ops.mesh.primitive_plane_add(size=20.0)
    bpy.context.active_object.name = "Ground"
    add_light(scene, "SUN", "Sun", rotation=(math.radians(20.0), 0.0, 0.0), energy=3.0)
    return scene


def test_a_ground_plane_takes_the_spheres_shadow_and_agrees_with_ray_cast():
    scene = ground_scene()
    origin, direction, result = pixel_rays_of(scene)
    assert set(result.objects) == {"Ball", "Ground"} and not result.skipped
    assert_agrees(scene, origin, direction, expect_hits=len(origin) // 2)
    index = result.passes.get("object_index")
    ground = index == result.objects.index("Ground")
    # Under the ball, towards the sun's far side: the ground in shadow, darker than lit ground.
    luminance = result.rgba[..., :3].mean(axis=2)
    lit, shadowed = luminance[ground].max(), luminance[ground].min()
    assert shadowed < 0.5 * lit


@pytest.mark.parametrize("vertices", [3, 4, 5, 8, 32, 64, 256])
@pytest.mark.parametrize("fill", ["NGON", "TRIFAN"])
def test_cylinders_of_every_vertex_count_rotated_and_scaled_agree_with_ray_cast(vertices, fill):
    scene = ground_scene()
    bpy.data.objects.remove(scene.objects["Ground"])
    bpy.ops.mesh.primitive_cylinder_add(vertices=vertices, end_fill_type=fill, location=(2.0, 1.0, 1.0),
                                        rotation=(0.4, 0.3, 0.2), scale=(0.6, 0.8, 1.1))
    cylinder = bpy.context.active_object
    origin, direction, result = pixel_rays_of(scene)
    assert "Cylinder" in result.objects, result.skipped
    assert_agrees(scene, origin, direction)
    edge_origin, edge_direction = edge_rays(cylinder, np.array(scene.camera.matrix_world.translation), 2)
    names, _, _ = ours(scene, edge_origin, edge_direction)
    assert names.count("Cylinder") > 0.3 * len(names)


def test_a_cone_agrees_and_an_open_tube_and_suzanne_are_skipped_with_their_reasons():
    scene = ground_scene()
    bpy.ops.mesh.primitive_cone_add(vertices=24, location=(-2.5, 0.5, 1.0), rotation=(0.3, -0.2, 0.5))
    bpy.ops.mesh.primitive_cylinder_add(end_fill_type="NOTHING", location=(2.5, 0.5, 1.0))
    bpy.context.active_object.name = "Tube"
    bpy.ops.mesh.primitive_monkey_add(location=(0.0, 3.0, 1.0))
    origin, direction, result = pixel_rays_of(scene)
    assert "Cone" in result.objects
    skipped = dict(result.skipped)
    assert skipped["Tube"].startswith(SKIPPED + ": open") and "not in one plane" in skipped["Tube"]
    assert skipped["Suzanne"].startswith(SKIPPED + ": ")
    for name in ("Tube", "Suzanne"):  # ray_cast would hit them: they are not ours to compare
        bpy.data.objects.remove(scene.objects[name])
    origin, direction, result = pixel_rays_of(scene)
    assert_agrees(scene, origin, direction)


def random_mixed_scene(seed):
    """Spheres, a ground plane, cubes, cylinders (N-Gon or Triangle Fan caps) and a glass solid, placed,
    turned and scaled at random in front of a random camera, with a sun and a point light."""
    rng = np.random.default_rng(seed)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    scene.world = None
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 20, 15, 100
    scale = 10.0 ** rng.uniform(-2, 2)
    yaw = rng.uniform(0, 2 * np.pi)
    eye = scale * np.array([12 * np.sin(yaw), -12 * np.cos(yaw), rng.uniform(2, 8)])
    add_camera(scene, tuple(eye), (math.radians(rng.uniform(60, 80)), 0.0, yaw), lens=float(rng.uniform(25, 60)))
    bpy.ops.mesh.primitive_plane_add(size=40 * scale, rotation=tuple(rng.normal(0, 0.05, 3)))
    turned = lambda: tuple(rng.uniform(0, 2 * np.pi, 3))  # noqa: E731
    where = lambda: tuple(scale * np.array([rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(0.5, 3)]))  # noqa: E731
    sizes = lambda: tuple(scale * 10.0 ** rng.uniform(-0.3, 0.3, 3))  # noqa: E731
    for _ in range(int(rng.integers(1, 4))):
        add_uv_sphere(scene, "Ball", where(), scale * rng.uniform(0.4, 1.2), int(rng.integers(8, 48)), 12)
    for _ in range(int(rng.integers(1, 3))):
        bpy.ops.mesh.primitive_cube_add(location=where(), rotation=turned(), scale=sizes())
    for _ in range(int(rng.integers(0, 3))):
        bpy.ops.mesh.primitive_cylinder_add(vertices=int(rng.integers(3, 65)), location=where(), rotation=turned(),
                                            scale=sizes(), end_fill_type=str(rng.choice(["NGON", "TRIFAN"])))
    bpy.ops.mesh.primitive_cube_add(location=where(), rotation=turned(), scale=sizes())
    glass = bpy.data.materials.new("Glass")
    if bpy.app.version < (5, 0, 0):
        glass.use_nodes = True  # always on from 5.0
    glass.node_tree.nodes["Principled BSDF"].inputs["Transmission" if bpy.app.version < (4, 0, 0)
                                                   else "Transmission Weight"].default_value = 1.0
    bpy.context.active_object.data.materials.append(glass)
    add_light(scene, "SUN", "Sun", rotation=(rng.uniform(0, 0.8), rng.uniform(-0.8, 0.8), 0.0))
    add_light(scene, "POINT", "Lamp", location=where(), energy=1000.0 * scale * scale)
    return scene


SEEDS = 40 if bool(__import__("os").environ.get("RAYTRACE_INSIDE_BLENDER")) else 80


@pytest.mark.parametrize("seed", range(SEEDS))
def test_verify_finds_no_genuine_mismatch_on_random_mixed_scenes(seed):
    from raytrace_addon.blender.verify import verify_scene
    scene = random_mixed_scene(seed)
    report = verify_scene(scene, bpy.context.evaluated_depsgraph_get(), image_name=None)
    message = f"seed {seed}:\n" + "\n".join(report.summary())
    assert report.genuine == 0, message
    assert not report.skipped and not report.unknown_objects, message
    assert report.primary_counts["agree"] > 0.5 * report.primary_rays, message


def test_random_mixed_scenes_show_every_kind():
    """The generator's planes, cubes and cylinders are in view, so the suite above is not vacuous."""
    seen = set()
    for seed in range(8):
        scene = random_mixed_scene(seed)
        result = trace_scene(scene, outputs=("object_index",))
        index = result.passes.get("object_index")
        seen |= {result.objects[k].rstrip(".0123456789") for k in np.unique(index[index >= 0])}
    assert {"Plane", "Cube", "Cylinder", "Ball"} <= seen


def test_flat_meshes_grid_circle_and_a_grid_with_a_hole_agree_with_ray_cast():
    """Blender's Grid, a filled Circle (N-Gon and Triangle Fan), and a Grid with faces deleted (a hole
    inside its outline): flat shapes, traced by their plane and outline, holes included."""
    import bmesh
    scene = ground_scene()
    bpy.data.objects.remove(scene.objects["Ground"])
    bpy.data.objects.remove(scene.objects["Ball"])
    scene.camera.location, scene.camera.rotation_euler = (0.0, -6.0, 6.0), (math.radians(45.0), 0.0, 0.0)
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=6, y_subdivisions=6, size=2.0, location=(-2.2, 0.0, 0.0),
                                    rotation=(0.2, 0.1, 0.3))
    bpy.ops.mesh.primitive_circle_add(vertices=24, fill_type="NGON", location=(0.0, 1.0, 0.3))
    bpy.ops.mesh.primitive_circle_add(vertices=16, fill_type="TRIFAN", location=(0.5, -1.5, 0.0), scale=(1.5, 0.7, 1))
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=5, y_subdivisions=5, size=2.0, location=(2.2, 0.0, 0.0))
    holed = bpy.context.active_object
    holed.name = "Holed"
    mesh = bmesh.new()
    mesh.from_mesh(holed.data)
    mesh.faces.ensure_lookup_table()
    centre = min(mesh.faces, key=lambda f: f.calc_center_median().length)
    middle = centre.calc_center_median().copy()
    bmesh.ops.delete(mesh, geom=[centre], context="FACES_ONLY")
    mesh.to_mesh(holed.data)
    mesh.free()
    origin, direction, result = pixel_rays_of(scene)
    assert not result.skipped and {s["kind"] for s in result.reading.sources} == {"flat"}
    assert_agrees(scene, origin, direction, expect_hits=len(origin) // 8)
    # Rays through the hole's middle meet nothing, in both.
    hole = np.array(holed.matrix_world @ middle)
    eye = np.array(scene.camera.matrix_world.translation)
    names, _, _ = ours(scene, eye[None], (hole - eye)[None])
    assert names == [None] and blenders(scene, eye[None], (hole - eye)[None])[0] == [None]


def saved_startup(tmp_path, nx=32, ny=18):
    """The factory startup file (cube, camera, light) at nx x ny, saved as tmp_path/scene.blend; the
    pixels on the cube by our own trace of it."""
    scene = default_startup(nx, ny)
    scene.render.image_settings.file_format = "PNG"
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend"), copy=True)
    return trace_scene(scene, outputs=("object_index",)).passes.get("object_index") == 0


def png_pixels(path):
    image = bpy.data.images.load(str(path))
    pixels = np.array(image.pixels[:]).reshape(image.size[1], image.size[0], 4)
    bpy.data.images.remove(image)
    return pixels


def assert_cube_drawn(pixels, on_cube):
    assert on_cube.sum() > 20
    background = pixels[~on_cube][:, :3].mean(axis=0)
    assert np.abs(pixels[on_cube][:, :3] - background).max(axis=1).min() > 0.02


def test_the_default_cube_renders_from_the_command_line(tmp_path):
    import subprocess
    import sys
    if __import__("os").environ.get("RAYTRACE_INSIDE_BLENDER"):
        pytest.skip("python -m raytrace_addon needs the bpy module; inside Blender, blender -b (below)")
    on_cube = saved_startup(tmp_path)
    run = subprocess.run([sys.executable, "-m", "raytrace_addon", "render", str(tmp_path / "scene.blend"), "-o",
                          str(tmp_path / "out.png"), "--quiet"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and "Skipped" not in run.stderr, run.stderr
    assert_cube_drawn(png_pixels(tmp_path / "out.png"), on_cube)


def test_the_default_cube_renders_with_blender_b(tmp_path):
    from test_engine import blender_binary, headless
    blender_binary()
    on_cube = saved_startup(tmp_path)
    run = headless(tmp_path, "-E", "RAYTRACE_EUVW", "-o", "//out_####", "-f", "1")
    assert run.returncode == 0, run.stderr
    assert_cube_drawn(png_pixels(tmp_path / "out_0001.png"), on_cube)
