"""Per-face materials on flat and convex meshes, against Blender's own ray_cast face index.

A cube whose faces wear three materials and a grid plane in a checker of two, in real Blender
scenes, seen directly, in the shadow of a sphere and in a mirror plane. Each pixel's material is
known from ray_cast: the polygon index it returns, that polygon's material_index (for a mirror
pixel, the ray reflected at Blender's own hit about Blender's normal, ray_cast again). Which
material our pixel wears: the pixel equals, exactly, the same scene rendered with the whole mesh
in that one material (the same arithmetic, core test_solid_materials.py).

They may differ only where ray_cast's hit and ours can lie on either side of an edge between faces
of different materials: ray_cast's point and ours lie within solid_fitting.ray_cast_bound (delta,
docs/scene.md) along the face normal, so within delta / |n . d| along the ray; a reflection
carries the mirror's gap over (its delta / |n . d| again) and turns by Blender's float32 normal
(a few eps32 radians: 4 eps32 of the path length). Pixels whose ray_cast point lies within that
band of such an edge are not judged; they are counted, and few.
"""

import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_light, add_uv_sphere  # noqa: E402
from test_face_materials import coloured  # noqa: E402
from test_solid_meshes import pixel_rays_of, unit  # noqa: E402

from raytrace_addon.blender.api import trace_scene  # noqa: E402
from raytrace_addon.blender.scene import read_scene  # noqa: E402
from raytrace_addon.bridge.solid_fitting import EPS32, ray_cast_bound  # noqa: E402

pytestmark = pytest.mark.usefixtures("registered")

COLOURS = [(0.9, 0.1, 0.1), (0.1, 0.8, 0.1), (0.1, 0.2, 0.9)]


def empty(nx=64, ny=40):
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    scene.world = bpy.data.worlds.new("Grey")  # an ambient light: faces in shadow show their kd too
    scene.world.color = (0.15, 0.15, 0.15)
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = nx, ny, 100
    return scene


def dress(obj, count, material_of_face):
    for m in range(count):
        obj.data.materials.append(coloured(f"{obj.name}{m}", COLOURS[m]))
    for face in obj.data.polygons:
        face.material_index = material_of_face(face)
    obj.data.update()


def mirror_plane(scene, location, rotation):
    bpy.ops.mesh.primitive_plane_add(size=6.0, location=location, rotation=rotation)
    mirror = bpy.context.active_object
    mirror.name = "Mirror"
    material = bpy.data.materials.new("Chrome")
    if material.node_tree is None:
        material.use_nodes = True
    bsdf = material.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.9, 0.9, 0.9, 1.0)
    bsdf.inputs["Metallic"].default_value = 1.0
    bsdf.inputs["Roughness"].default_value = 0.0
    mirror.data.materials.append(material)
    return mirror


def boundary_edges(obj):
    """(E, 2, 3) world-space edges between two faces of different materials."""
    faces_of = {}
    for face in obj.data.polygons:
        for key in face.edge_keys:
            faces_of.setdefault(key, []).append(face.material_index)
    world = np.array([obj.matrix_world @ v.co for v in obj.data.vertices])
    return np.array([world[list(key)] for key, worn in faces_of.items() if len(set(worn)) > 1]).reshape(-1, 2, 3)


def distance_to_edges(points, edges):
    """Each point's distance to the nearest of the segments (E, 2, 3)."""
    a, ab = edges[:, 0], edges[:, 1] - edges[:, 0]
    f = np.clip(((points[:, None] - a) * ab).sum(axis=2) / (ab * ab).sum(axis=1), 0.0, 1.0)  # (points, E)
    return np.linalg.norm(points[:, None] - (a + f[..., None] * ab), axis=2).min(axis=1)


def reach_and_tolerance(reading, obj):
    """The object's reach (largest world coordinate) and our planes' tolerance tau for it."""
    source = next(s for s in reading.sources if s["name"] == obj.name)
    return float(np.abs(np.array([obj.matrix_world @ v.co for v in obj.data.vertices])).max()), source["tolerance"]


# ray_cast again from a mirror's hit, moved this far along its normal (off the mirror's own face):
# it moves the reflected ray sideways by at most as much.
LIFT = 1e-4


def blender_materials(scene, obj, origin, direction, mirror=None):
    """Per ray: the material index ray_cast's face of obj wears (-1: obj not met), directly or by one
    reflection in `mirror`, with ray_cast's point on obj and the band (see the module's docstring)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    reading = read_scene(scene, depsgraph)
    reach, tau = reach_and_tolerance(reading, obj)
    worn, point, band = np.full(len(origin), -1), np.full((len(origin), 3), np.nan), np.zeros(len(origin))
    for k, (o, d) in enumerate(zip(np.asarray(origin, dtype=np.float64), unit(direction))):
        met, location, normal, face, hit, _ = scene.ray_cast(depsgraph, o.tolist(), d.tolist())
        gap, start = 0.0, o
        if met and mirror is not None and hit.name == mirror.name:
            p, n = np.array(location), np.array(normal)
            mirror_reach, mirror_tau = reach_and_tolerance(reading, mirror)
            gap = (ray_cast_bound(o, p, mirror_reach, mirror_tau) / max(abs(float(n @ d)), 1e-6)
                   + 4 * EPS32 * float(np.linalg.norm(p - o)) + LIFT)
            d = d - 2.0 * float(d @ n) * n
            start = p + LIFT * (n if n @ d > 0 else -n)  # on the side the reflected ray leaves to
            met, location, normal, face, hit, _ = scene.ray_cast(depsgraph, start.tolist(), d.tolist())
        if met and hit.name == obj.name:
            worn[k] = obj.data.polygons[face].material_index
            point[k] = location
            cosine = max(abs(float(np.array(normal) @ d)), 1e-6)
            band[k] = gap + ray_cast_bound(start, np.array(location), reach, tau) / cosine
    return worn, point, band


def alone_images(scene, obj, count):
    """The scene's image with every face of obj in material m, for each m (the faces put back after)."""
    kept = [face.material_index for face in obj.data.polygons]
    images = []
    for m in range(count):
        for face in obj.data.polygons:
            face.material_index = m
        obj.data.update()
        images.append(trace_scene(scene).rgba)
    for face, index in zip(obj.data.polygons, kept):
        face.material_index = index
    obj.data.update()
    return images


def assert_pixels_wear_ray_casts_faces(scene, obj, count, mirror=None, least=50, seen=None):
    origin, direction, result = pixel_rays_of(scene)
    worn, point, band = blender_materials(scene, obj, origin, direction, mirror)
    alone = alone_images(scene, obj, count)
    ours = np.array([(result.rgba == image).all(axis=-1).ravel() for image in alone])  # (count, pixels)
    # Judged: pixels that see obj (by ray_cast) and whose colour its materials change (not black).
    judged = np.flatnonzero((worn >= 0) & ~ours.all(axis=0))
    near = distance_to_edges(point[judged], boundary_edges(obj)) <= band[judged]
    assert near.mean() < 0.15, near.mean()  # the band is thin
    far = judged[~near]
    assert len(far) >= least
    assert len(set(worn[far])) >= (count if seen is None else seen)
    wrong = far[~ours[worn[far], far]]
    assert len(wrong) == 0, (len(wrong), len(far))
    return result, far


def three_material_cube(scene):
    bpy.ops.mesh.primitive_cube_add(size=2.0, location=(0.0, 0.0, 1.0), rotation=(0.15, 0.1, 0.1))
    cube = bpy.context.active_object
    cube.name = "Cube"
    dress(cube, 3, lambda face: int(np.argmax(np.abs(face.normal))))  # by axis: the eye sees one of each
    return cube


def test_a_cube_of_three_materials_wears_each_face_as_ray_cast_names_it():
    scene = empty()
    add_camera(scene, (4.5, -6.5, 4.0), (math.radians(65.0), 0.0, math.radians(35.0)))
    add_light(scene, "SUN", "Sun", rotation=(math.radians(35.0), math.radians(10.0), math.radians(20.0)), energy=3.0)
    cube = three_material_cube(scene)
    add_uv_sphere(scene, "Ball", (1.4, -1.4, 3.1), 0.5)  # its shadow falls on the cube
    reading = read_scene(scene, bpy.context.evaluated_depsgraph_get())
    assert not any("material of its first face" in note for note in reading.notes), reading.notes
    assert_pixels_wear_ray_casts_faces(scene, cube, 3, least=300)


def test_a_cube_seen_in_a_mirror_plane_wears_each_face_there_too():
    scene = empty()
    add_camera(scene, (0.0, -8.0, 2.5), (math.radians(80.0), 0.0, 0.0))
    add_light(scene, "SUN", "Sun", rotation=(math.radians(30.0), 0.0, math.radians(30.0)), energy=3.0)
    cube = three_material_cube(scene)
    cube.location = (-1.8, 0.0, 1.0)
    mirror = mirror_plane(scene, (1.6, 0.8, 1.5), (0.0, math.radians(90.0), math.radians(47.0)))
    result, far = assert_pixels_wear_ray_casts_faces(scene, cube, 3, mirror, least=200, seen=2)
    on_mirror = result.passes.get("object_index").ravel() == result.objects.index("Mirror")
    assert on_mirror[far].sum() >= 50  # the mirror's pixels judged too, of two faces or more
    worn = blender_materials(scene, cube, *pixel_rays_of(scene)[:2], mirror)[0]
    assert len(set(worn[far[on_mirror[far]]])) >= 2


def test_a_grid_plane_of_two_materials_in_a_spheres_shadow_wears_each_face():
    scene = empty()
    add_camera(scene, (0.0, -7.0, 5.0), (math.radians(55.0), 0.0, 0.0))
    add_light(scene, "SUN", "Sun", rotation=(math.radians(25.0), 0.0, math.radians(15.0)), energy=3.0)
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=5, y_subdivisions=5, size=6.0, rotation=(0.05, 0.0, 0.3))
    grid = bpy.context.active_object
    grid.name = "Grid"
    dress(grid, 2, lambda face: int(math.floor(face.center.x / 1.2) + math.floor(face.center.y / 1.2)) % 2)
    add_uv_sphere(scene, "Ball", (0.3, 0.2, 1.2), 0.9)
    origin, direction, result = pixel_rays_of(scene)
    assert result.reading.sources[result.objects.index("Grid")]["kind"] == "flat"
    luminance = result.rgba[..., :3].max(axis=2).ravel()
    on_grid = result.passes.get("object_index").ravel() == result.objects.index("Grid")
    assert luminance[on_grid].min() < 0.5 * luminance[on_grid].max()  # the ball's shadow on it
    assert_pixels_wear_ray_casts_faces(scene, grid, 2, least=400)
