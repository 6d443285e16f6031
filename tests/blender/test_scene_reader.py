"""read_scene and trace_scene on real scenes: spheres from geometry, Blender's ray_cast as referee,
instances, visibility, the skip report, materials, lights (measured against Cycles), world."""

import math
import os

import numpy as np
import pytest

from conftest import (
    EPS32, add_camera, add_cube, add_ico_sphere, add_light, add_monkey, add_uv_sphere, bpy, uv_sphere_inner_fraction,
)

import bmesh  # noqa: E402
from integration_scenes import snapshot  # noqa: E402
from mathutils import Matrix, Vector  # noqa: E402

from raytrace_addon import trace_scene
from raytrace_addon.bridge.solid_fitting import SKIPPED
from raytrace_addon.bridge.convert import AREA_FACTOR, POINT_FACTOR, SUN_FACTOR, surface_terms
from raytrace_addon.blender import scene as scene_module
from raytrace_addon.blender.scene import matrix_array, read_scene, render_notes
from raytrace_addon.core import Settings
from raytrace_addon.core.shading import AREA


def reading(scene):
    return read_scene(scene, bpy.context.evaluated_depsgraph_get())


def look_at_origin(scene, distance=10.0, **data):
    """A camera on -y looking at the origin, +z up."""
    return add_camera(scene, (0.0, -distance, 0.0), (math.pi / 2, 0.0, 0.0), **data)


@pytest.mark.parametrize("has_buffer", (False, True))
def test_matrices_are_read_as_numpy_reads_them(monkeypatch, has_buffer):
    # By rows (Blender 3.4's Matrix has no buffer interface) and through the buffer where there is one:
    # both the float32 entries, exactly.
    if has_buffer and not scene_module.MATRIX_HAS_BUFFER:
        pytest.skip("this Blender's Matrix has no buffer interface")
    monkeypatch.setattr(scene_module, "MATRIX_HAS_BUFFER", has_buffer)
    rng = np.random.default_rng(4)
    for _ in range(20):
        matrix = Matrix([list(row) for row in rng.normal(scale=1e3, size=(4, 4))])
        got = matrix_array(matrix)
        assert got.dtype == np.float64 and np.array_equal(got, np.array([list(row) for row in matrix]))
        assert np.array_equal(got, np.array(matrix, dtype=np.float64))


# --- sphere recognition -------------------------------------------------------

# The inner radius is measured from float32 vertices that Blender's generator
# computes with float32 sin/cos: each vertex is off its exact place by up to
# ~2 eps r, and a triangle's plane through three of them by a few times that.
INNER_FRACTION_TOLERANCE = 16 * EPS32


@pytest.mark.parametrize("segments,rings", [(32, 16), (16, 8), (8, 4), (64, 32), (5, 4), (7, 9), (6, 4)])
def test_uv_spheres_of_any_resolution(empty_scene, segments, rings):
    look_at_origin(empty_scene)
    add_uv_sphere(empty_scene, "Ball", (1.0, 2.0, 3.0), radius=0.7, segments=segments, rings=rings)
    read = reading(empty_scene)
    assert read.skipped == [] and read.data.names == ("Ball",)
    shapes = read.data.shapes
    # Centre and radius from float32 vertices at |x| <= 4: a few float32 ulps.
    np.testing.assert_allclose(shapes.centre[0], (1.0, 2.0, 3.0), atol=8 * EPS32 * 4)
    assert shapes.radius[0] == pytest.approx(0.7, abs=8 * EPS32 * 4)
    assert bool(shapes.is_sphere[0])
    inner = read.sources[0]["inner_radius_fraction"]
    assert inner == pytest.approx(uv_sphere_inner_fraction(segments, rings), abs=INNER_FRACTION_TOLERANCE)


@pytest.mark.parametrize("segments,rings", [(5, 3), (4, 4), (4, 8), (3, 8)])
def test_uv_spheres_too_coarse_to_tell_from_a_prism(empty_scene, segments, rings):
    """d_min <= 0.75 (docs/scene.md): 5 x 3 keeps 0.701 r, 4 x 4 0.679 r, below what the sphere rule
    accepts; closed and convex, they are traced as the polyhedra they are."""
    look_at_origin(empty_scene)
    add_uv_sphere(empty_scene, "Ball", radius=0.7, segments=segments, rings=rings)
    read = reading(empty_scene)
    assert read.data.names == ("Ball",) and len(read.data.shapes) == 0 and not read.skipped
    assert read.sources[0]["kind"] == "convex"


@pytest.mark.parametrize("subdivisions,inner", [
    (1, math.sqrt((5 + 2 * math.sqrt(5)) / 15)),  # the icosahedron's inradius / circumradius
    (2, None), (3, None),
])
def test_ico_spheres(empty_scene, subdivisions, inner):
    look_at_origin(empty_scene)
    add_ico_sphere(empty_scene, "Ico", radius=1.5, subdivisions=subdivisions)
    read = reading(empty_scene)
    assert read.data.names == ("Ico",)
    assert read.data.shapes.radius[0] == pytest.approx(1.5, abs=8 * EPS32 * 1.5)
    measured = read.sources[0]["inner_radius_fraction"]
    if inner is not None:
        # Blender's ico sphere starts from a 5-digit vertex table, so its vertices
        # sit off the sphere by up to `spread`. Moving a triangle's corners along
        # the radius by at most spread moves its plane at the centroid by at most
        # that, and the radius too: d_min moves by at most 2 spread / r.
        co = np.array([tuple(v.co) for v in bpy.data.objects["Ico"].data.vertices])
        distance = np.linalg.norm(co, axis=1)
        spread = (distance.max() - distance.min()) / distance.max()
        assert measured == pytest.approx(inner, abs=2 * spread + INNER_FRACTION_TOLERANCE)
    else:
        assert 0.795 < measured < 1.0


def test_inside_out_sphere_is_a_sphere(empty_scene):
    """Flipped normals do not change the geometry: the centre is on the same side of every face."""
    look_at_origin(empty_scene)
    mesh = bpy.data.meshes.new("InsideOut")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=16, v_segments=8, radius=1.0)
    bmesh.ops.reverse_faces(bm, faces=bm.faces[:])
    bm.to_mesh(mesh)
    bm.free()
    empty_scene.collection.objects.link(bpy.data.objects.new("InsideOut", mesh))
    read = reading(empty_scene)
    assert read.data.names == ("InsideOut",)
    assert read.sources[0]["inner_radius_fraction"] == pytest.approx(
        uv_sphere_inner_fraction(16, 8), abs=INNER_FRACTION_TOLERANCE)


def add_hemisphere(scene):
    """A UV sphere with its lower half's faces deleted: vertices on a sphere, but open."""
    mesh = bpy.data.meshes.new("Bowl")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=16, v_segments=8, radius=1.0)
    bmesh.ops.delete(bm, geom=[f for f in bm.faces if f.calc_center_median().z < 0], context="FACES_ONLY")
    bm.to_mesh(mesh)
    bm.free()
    obj = bpy.data.objects.new("Bowl", mesh)
    scene.collection.objects.link(obj)
    return obj


def test_non_spheres_are_skipped_and_named_once(empty_scene):
    look_at_origin(empty_scene)
    add_monkey(empty_scene, "Box")
    add_hemisphere(empty_scene)
    bumpy = add_uv_sphere(empty_scene, "Bumpy", (3.0, 0.0, 0.0), segments=16, rings=8)
    bumpy.data.vertices[10].co *= 1.01
    add_uv_sphere(empty_scene, "Coarse", (-3.0, 0.0, 0.0), segments=3, rings=8)
    smooth = add_uv_sphere(empty_scene, "Smoothed", (0.0, 0.0, 3.0), segments=16, rings=8)
    # A Subdivision Surface pulls the vertices inwards unevenly: no longer on one sphere.
    smooth.modifiers.new("Subdivision", "SUBSURF").levels = 1
    curve = bpy.data.objects.new("Curvy", bpy.data.curves.new("Curvy", "CURVE"))
    empty_scene.collection.objects.link(curve)
    # The box also appears twice more through a collection instance: still named once.
    source = bpy.data.collections.new("Boxes")
    source.objects.link(bpy.data.objects["Box"])
    for k in range(2):
        instancer = bpy.data.objects.new(f"Boxes{k}", None)
        instancer.instance_type, instancer.instance_collection = "COLLECTION", source
        instancer.location = (0.0, 0.0, 5.0 * (k + 1))
        empty_scene.collection.objects.link(instancer)
    read = reading(empty_scene)
    # 3 x 8 keeps faces at 0.497 r: no sphere, but closed and convex, traced as the polyhedron it is.
    assert read.data.names == ("Coarse",) and read.sources[0]["kind"] == "convex"
    reasons = dict(read.skipped)
    assert len(read.skipped) == len(reasons) == 5
    assert all(reasons[name].startswith(SKIPPED + ": ") for name in ("Box", "Bowl", "Bumpy", "Smoothed"))
    assert "open" in reasons["Bowl"] and "not flat" in reasons["Bowl"]
    # A vertex pushed out, a Subdivision Surface's bent quads split by Blender: creases turned in.
    assert "not convex" in reasons["Bumpy"] and "not convex" in reasons["Smoothed"]
    assert "curve" in reasons["Curvy"]


def test_modifiers_are_evaluated(empty_scene):
    """A subdivided cube cast onto a sphere is one (geometry decides, not the name); an Array makes three."""
    look_at_origin(empty_scene)
    cube = add_cube(empty_scene, "Cube")
    subdivide = cube.modifiers.new("Subdivide", "SUBSURF")
    subdivide.subdivision_type, subdivide.levels = "SIMPLE", 3
    cast = cube.modifiers.new("Cast", "CAST")
    cast.cast_type, cast.factor = "SPHERE", 1.0
    row = add_uv_sphere(empty_scene, "Row", (0.0, 0.0, 3.0), radius=0.5, segments=16, rings=8)
    array = row.modifiers.new("Array", "ARRAY")
    array.count, array.relative_offset_displace = 3, (1.5, 0.0, 0.0)
    read = reading(empty_scene)
    assert read.skipped == []
    assert read.data.names == ("Cube", "Row", "Row", "Row")
    # The Array's relative offset 1.5 of the 1.0 wide sphere puts copies 1.5 apart.
    np.testing.assert_allclose(read.data.shapes.centre[1:], [(0, 0, 3), (1.5, 0, 3), (3.0, 0, 3)], atol=1e-6)


# --- transforms, parents, animation, instances ---------------------------------


def test_world_transforms(empty_scene):
    look_at_origin(empty_scene)
    turned = add_uv_sphere(empty_scene, "Turned", (1.0, 0.0, 0.0), radius=0.5, scale=(2.0, 2.0, 2.0))
    turned.rotation_euler = (0.3, 0.4, 0.5)
    egg = add_uv_sphere(empty_scene, "Egg", (-1.0, 0.0, 0.0), radius=0.5, scale=(1.0, 2.0, 0.5))
    egg.rotation_euler = (0.2, 0.0, 0.7)
    add_uv_sphere(empty_scene, "Mirrored", (0.0, 0.0, 2.0), radius=0.5, scale=(-1.0, 1.0, 1.0))
    add_uv_sphere(empty_scene, "Flat", (0.0, 0.0, -2.0), radius=0.5, scale=(1.0, 0.0, 1.0))
    read = reading(empty_scene)
    assert read.data.names == ("Turned", "Egg", "Mirrored")
    assert read.skipped == [("Flat", "scaled to zero along an axis: nothing to render")]
    shapes = read.data.shapes
    # float32 matrix entries and vertices: a few ulps of the size (<= 2).
    tol = 16 * EPS32 * 2
    assert bool(shapes.is_sphere[0]) and shapes.radius[0] == pytest.approx(1.0, abs=tol)
    assert not shapes.is_sphere[1]
    linear = np.array(egg.matrix_world)[:3, :3]
    np.testing.assert_allclose(shapes.matrix[1], 0.5 * linear, atol=tol)
    np.testing.assert_allclose(np.sort(np.linalg.svd(shapes.matrix[1], compute_uv=False)), (0.25, 0.5, 1.0), atol=tol)
    assert bool(shapes.is_sphere[2]) and shapes.radius[2] == pytest.approx(0.5, abs=tol)


def test_parents_and_animation(empty_scene):
    look_at_origin(empty_scene)
    parent = bpy.data.objects.new("Parent", None)
    empty_scene.collection.objects.link(parent)
    parent.location, parent.rotation_euler, parent.scale = (1.0, 2.0, 3.0), (0.0, 0.0, math.pi / 2), (2.0, 2.0, 2.0)
    child = add_uv_sphere(empty_scene, "Child", (1.0, 0.0, 0.0), radius=0.25)
    child.parent = parent
    moving = add_uv_sphere(empty_scene, "Moving", (0.0, 0.0, 0.0), radius=0.25)
    moving.keyframe_insert("location", frame=1)
    moving.location = (0.0, 0.0, 4.0)
    moving.keyframe_insert("location", frame=5)
    empty_scene.frame_set(5)
    read = reading(empty_scene)
    # Local (1, 0, 0) turned a quarter about z, doubled, moved: (1, 2, 3) + (0, 2, 0).
    np.testing.assert_allclose(read.data.shapes.centre, [(1.0, 4.0, 3.0), (0.0, 0.0, 4.0)], atol=1e-6)
    assert read.data.shapes.radius[0] == pytest.approx(0.5, abs=1e-6)
    assert read.sources[0]["object"] == child and read.sources[1]["object"] == moving


def add_collection_instances(scene, locations):
    source = bpy.data.collections.new("Source")
    sphere = add_uv_sphere(scene, "Instanced", radius=0.4, segments=16, rings=8)
    scene.collection.objects.unlink(sphere)
    source.objects.link(sphere)
    for k, location in enumerate(locations):
        instancer = bpy.data.objects.new(f"Instancer{k}", None)
        instancer.instance_type, instancer.instance_collection = "COLLECTION", source
        instancer.location = location
        scene.collection.objects.link(instancer)


def add_geometry_nodes_instances(scene, count, offset, location):
    """An object whose Geometry Nodes put `count` copies of a hidden ico sphere on a line."""
    source = add_ico_sphere(scene, "Template", radius=0.3, subdivisions=2)
    source.hide_render = True  # instances of it still render
    owner = add_uv_sphere(scene, "Scatter", location, radius=1.0, segments=8, rings=4)
    group = bpy.data.node_groups.new("Scatter", "GeometryNodeTree")
    if hasattr(group, "interface"):  # Blender 4.0+
        group.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    else:
        group.outputs.new("NodeSocketGeometry", "Geometry")
    output = group.nodes.new("NodeGroupOutput")
    line = group.nodes.new("GeometryNodeMeshLine")
    line.inputs["Count"].default_value = count
    line.inputs["Offset"].default_value = offset
    info = group.nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = source
    on_points = group.nodes.new("GeometryNodeInstanceOnPoints")
    group.links.new(line.outputs["Mesh"], on_points.inputs["Points"])
    group.links.new(info.outputs["Geometry"], on_points.inputs["Instance"])
    group.links.new(on_points.outputs["Instances"], output.inputs[0])
    owner.modifiers.new("Scatter", "NODES").node_group = group
    return source


def test_collection_and_geometry_nodes_instances(empty_scene):
    look_at_origin(empty_scene)
    add_collection_instances(empty_scene, [(-2.0, 0.0, 0.0), (-2.0, 0.0, 1.5)])
    add_geometry_nodes_instances(empty_scene, 3, (1.0, 0.0, 0.0), (1.0, 0.0, -1.0))
    read = reading(empty_scene)
    assert read.skipped == []
    # An instance is named by its instanced object; geometry-nodes copies by the object that makes them.
    assert sorted(read.data.names) == ["Instanced", "Instanced", "Scatter", "Scatter", "Scatter"]
    centres = {tuple(np.round(c, 5)) for c in read.data.shapes.centre}
    assert centres == {(-2.0, 0.0, 0.0), (-2.0, 0.0, 1.5), (1.0, 0.0, -1.0), (2.0, 0.0, -1.0), (3.0, 0.0, -1.0)}


# --- visibility ---------------------------------------------------------------


def add_hidden_spheres(scene):
    """A camera and five spheres: shown, hidden for renders, eye closed, viewport off, a holdout."""
    look_at_origin(scene)
    add_uv_sphere(scene, "Shown", (0.0, 0.0, 0.0))
    add_uv_sphere(scene, "NotRendered", (2.0, 0.0, 0.0)).hide_render = True
    add_uv_sphere(scene, "EyeClosed", (-2.0, 0.0, 0.0)).hide_set(True)
    add_uv_sphere(scene, "ViewportOff", (0.0, 0.0, 2.0)).hide_viewport = True
    add_uv_sphere(scene, "Holdout", (0.0, 0.0, -2.0)).is_holdout = True


def test_visibility_in_renders(empty_scene):
    add_hidden_spheres(empty_scene)
    add_uv_sphere(empty_scene, "NoCamera", (2.0, 0.0, 2.0)).visible_camera = False
    hidden = bpy.data.collections.new("Hidden")
    hidden.hide_render = True
    empty_scene.collection.children.link(hidden)
    inside = add_uv_sphere(empty_scene, "InHidden", (-2.0, 0.0, 2.0))
    empty_scene.collection.objects.unlink(inside)
    hidden.objects.link(inside)
    add_collection_instances(empty_scene, [(4.0, 0.0, 0.0)])
    bpy.data.objects["Instancer0"].hide_render = True  # its instances do not render either
    read = reading(empty_scene)
    assert read.data.names == ("Shown",)
    reasons = dict(read.skipped)
    # Left out by the user for renders: not reported. Rendered by Blender but not by us: reported.
    assert set(reasons) == {"EyeClosed", "ViewportOff", "Holdout", "NoCamera"}
    assert "viewport" in reasons["EyeClosed"] and "viewport" in reasons["ViewportOff"]
    assert "holdout" in reasons["Holdout"] and "camera" in reasons["NoCamera"]


class ReadingEngine(bpy.types.RenderEngine):
    """A render engine that only reads the scene, to see what a render depsgraph holds."""

    bl_idname = "RAYTRACE_TEST_READER"
    bl_label = "Scene reader test"
    readings = []

    def render(self, depsgraph):
        ReadingEngine.readings.append((depsgraph.mode, read_scene(depsgraph.scene, depsgraph)))


def test_visibility_in_a_render_depsgraph(empty_scene):
    """F12 hands the engine a render depsgraph: viewport-hidden objects are in it, render-hidden ones not."""
    add_hidden_spheres(empty_scene)
    bpy.utils.register_class(ReadingEngine)
    try:
        empty_scene.render.engine = ReadingEngine.bl_idname
        ReadingEngine.readings.clear()
        bpy.ops.render.render()
    finally:
        bpy.utils.unregister_class(ReadingEngine)
    (mode, read), = ReadingEngine.readings
    assert mode == "RENDER"
    assert sorted(read.data.names) == ["EyeClosed", "Shown", "ViewportOff"]
    assert read.skipped == [("Holdout", "a holdout: the tracer has no holdouts")]


# --- Blender's ray_cast as referee ----------------------------------------------


def ray_cast_slack(origin, shapes, k):
    """Blender's float32 ray cast: about 3 eps (|origin - centre| + r), docs/verify.md."""
    return 3.0 * EPS32 * (np.linalg.norm(origin - shapes.centre[k]) + shapes.radius[k])


def unit_space(shapes, k, origin, direction):
    """Perpendicular distance b of the ray from shape k's centre in its unit-sphere space, and
    the world distance per unit of distance there (1/|M^-1 d|)."""
    o = shapes.inverse[k] @ (origin - shapes.centre[k])
    d = shapes.inverse[k] @ direction
    scale = np.linalg.norm(d)
    d = d / scale
    return np.linalg.norm(o - (o @ d) * d), 1.0 / scale


def compare_with_ray_cast(scene, result):
    """Every pixel's ray through Blender's scene.ray_cast, judged by the UV-sphere bound of docs/verify.md.

    The evaluated mesh of shape k lies between the balls of radius d_min and 1
    (unit-sphere space), so: Blender never hits before our first hit; where our
    ray passes inside the inner ball of the shape we hit, Blender hits the same
    object, later by at most sqrt(1 - b^2) - sqrt(d_min^2 - b^2) (in world
    units); in the band d_min <= b <= 1 it may hit something else or nothing.
    Returns (pixels checked strictly, pixels in the band).
    """
    depsgraph = bpy.context.evaluated_depsgraph_get()
    shapes = result.reading.data.shapes
    inner = [s["inner_radius_fraction"] for s in result.reading.sources]
    strict = band = 0
    ny, nx = result.object_index.shape
    for j in range(ny):
        for i in range(nx):
            origin, direction = result.origin[j, i], result.direction[j, i]
            hit, location, _, _, obj, _ = scene.ray_cast(depsgraph, Vector(origin), Vector(direction))
            k = result.object_index[j, i]
            if k < 0:
                assert not hit, (i, j, obj.name if hit else None)
                continue
            ours = result.distance[j, i]
            slack = ray_cast_slack(origin, shapes, k)
            theirs = (np.array(location) - origin) @ direction if hit else np.inf
            assert theirs >= ours - slack, (i, j)
            b, world_per_unit = unit_space(shapes, k, origin, direction)
            if b >= inner[k]:
                band += 1
                continue
            strict += 1
            bound = (math.sqrt(1.0 - b * b) - math.sqrt(inner[k] ** 2 - b * b)) * world_per_unit
            assert hit and obj.name == result.objects[k], (i, j, obj.name if hit else None, result.objects[k])
            assert theirs - ours <= bound + slack, (i, j, theirs - ours, bound)
    return strict, band


@pytest.mark.parametrize("projection", ("PERSP", "ORTHO"))
def test_hits_agree_with_blender_ray_cast(empty_scene, projection):
    empty_scene.render.resolution_x, empty_scene.render.resolution_y = 40, 30
    add_camera(empty_scene, (0.5, -9.0, 2.0), (1.38, 0.0, 0.05), type=projection, lens=35.0, ortho_scale=9.0)
    add_uv_sphere(empty_scene, "Coarse", (-2.0, 0.0, 0.8), radius=1.0, segments=8, rings=4)
    add_uv_sphere(empty_scene, "Fine", (0.5, 1.0, 1.0), radius=1.2, segments=32, rings=16)
    egg = add_uv_sphere(empty_scene, "Egg", (2.5, -0.5, 0.0), radius=0.6, segments=16, rings=8, scale=(0.7, 1.0, 1.6))
    egg.rotation_euler = (0.4, 0.3, 0.2)
    add_ico_sphere(empty_scene, "Ico", (0.0, -2.0, 2.5), radius=0.5, subdivisions=2)
    parent = bpy.data.objects.new("Holder", None)
    empty_scene.collection.objects.link(parent)
    parent.location, parent.rotation_euler = (0.0, 0.0, -1.5), (0.0, 0.0, 0.5)
    add_uv_sphere(empty_scene, "Child", (1.0, 0.0, 0.0), radius=0.7, segments=16, rings=8).parent = parent
    add_collection_instances(empty_scene, [(-1.5, -1.0, -1.2), (-3.0, 1.0, 2.5)])
    template = add_geometry_nodes_instances(empty_scene, 2, (0.8, 0.0, 0.0), (1.5, -2.5, 2.2))
    row = add_uv_sphere(empty_scene, "Row", (-3.5, -1.0, -1.0), radius=0.35, segments=12, rings=6)
    array = row.modifiers.new("Array", "ARRAY")
    array.count, array.relative_offset_displace = 2, (0.0, 0.0, 1.3)
    cube = add_cube(empty_scene, "Rounded", (3.2, 0.5, 2.0), size=0.9)
    subdivide = cube.modifiers.new("Subdivide", "SUBSURF")
    subdivide.subdivision_type, subdivide.levels = "SIMPLE", 2
    cube.modifiers.new("Cast", "CAST").factor = 1.0
    # The viewport depsgraph that ray_cast sees keeps objects hidden for renders:
    # show the template, behind the camera, so both sides have the same objects.
    template.hide_render, template.location = False, (0.0, -50.0, 0.0)
    result = trace_scene(empty_scene)
    assert result.skipped == []
    assert len(result.objects) == 13
    strict, band = compare_with_ray_cast(empty_scene, result)
    # The test means something only if most hit pixels are judged strictly.
    assert strict > 4 * band > 0
    seen = {result.objects[k] for k in np.unique(result.object_index) if k >= 0}
    assert seen == set(result.objects) - {"Template"}  # the template is behind the camera
    assert (result.object_index == -1).any()


# --- materials --------------------------------------------------------------


def principled_material(name, base, metallic=0.0, roughness=0.5):
    material = bpy.data.materials.new(name)
    if material.node_tree is None:  # before 5.0
        material.use_nodes = True
    node = material.node_tree.nodes["Principled BSDF"]
    node.inputs["Base Color"].default_value = base + (1.0,)
    node.inputs["Metallic"].default_value = metallic
    node.inputs["Roughness"].default_value = roughness
    return material


def test_materials(empty_scene):
    look_at_origin(empty_scene)
    painted = add_uv_sphere(empty_scene, "Painted", (-2.0, 0.0, 0.0))
    painted.data.materials.append(principled_material("Red", (0.8, 0.1, 0.05), metallic=0.25, roughness=0.4))
    plain = add_uv_sphere(empty_scene, "Plain", (0.0, 0.0, 0.0))
    flat = bpy.data.materials.new("Flat")  # before 5.0: no node tree, the viewport colour renders
    flat.diffuse_color = (0.1, 0.6, 0.3, 1.0)
    plain.data.materials.append(flat)
    if bpy.app.version >= (5, 0, 0):  # a node tree from the start: its Principled BSDF renders
        flat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.1, 0.6, 0.3, 1.0)
    add_uv_sphere(empty_scene, "Bare", (2.0, 0.0, 0.0))
    diffuse = add_uv_sphere(empty_scene, "Matte", (0.0, 0.0, 2.0))
    matte = principled_material("Matte", (1.0, 1.0, 1.0))
    tree = matte.node_tree
    node = tree.nodes.new("ShaderNodeBsdfDiffuse")
    node.inputs["Color"].default_value = (0.2, 0.3, 0.4, 1.0)
    tree.links.new(node.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    diffuse.data.materials.append(matte)
    materials = reading(empty_scene).data.materials
    # Principled: kd = base (1 - metallic); the default specular gives F0 = 0.04 in 3.4 and 4.x alike.
    kd, ks, p, km = surface_terms((0.8, 0.1, 0.05), 0.25, 0.4, 0.04)
    tol = 1e-6  # float32 node values
    np.testing.assert_allclose(materials.kd[0], np.array((0.8, 0.1, 0.05)) * 0.75, atol=tol)
    np.testing.assert_allclose(materials.ks[0], ks, atol=1e-5)
    assert materials.p[0] == pytest.approx(2.0 / 0.4 ** 4 - 2.0, rel=1e-5)
    np.testing.assert_allclose(materials.km[0], 0.25 * 0.6 * np.array((0.8, 0.1, 0.05)), atol=tol)
    np.testing.assert_allclose(materials.kd[1], (0.1, 0.6, 0.3), atol=tol)
    np.testing.assert_allclose(materials.kd[2], (1.0, 1.0, 1.0))
    np.testing.assert_allclose(materials.kd[3], (0.2, 0.3, 0.4), atol=tol)
    assert (materials.km[1:] == 0).all() and (materials.ks[3] == 0).all()


def test_each_part_keeps_its_material(empty_scene):
    """Two spheres joined in one mesh, with material indices 0 and 1: two shapes, two colours."""
    look_at_origin(empty_scene)
    mesh = bpy.data.meshes.new("Pair")
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=16, v_segments=8, radius=0.5)
    second = bmesh.ops.create_uvsphere(bm, u_segments=16, v_segments=8, radius=0.5)
    bmesh.ops.translate(bm, verts=second["verts"], vec=(2.0, 0.0, 0.0))
    moved = set(second["verts"])
    for face in bm.faces:
        face.material_index = 1 if face.verts[0] in moved else 0
    bm.to_mesh(mesh)
    bm.free()
    mesh.materials.append(principled_material("Blue", (0.0, 0.0, 1.0)))
    mesh.materials.append(principled_material("Yellow", (1.0, 1.0, 0.0)))
    empty_scene.collection.objects.link(bpy.data.objects.new("Pair", mesh))
    read = reading(empty_scene)
    assert read.data.names == ("Pair", "Pair")
    by_x = np.argsort(read.data.shapes.centre[:, 0])
    np.testing.assert_allclose(read.data.materials.kd[by_x], [(0, 0, 1), (1, 1, 0)], atol=1e-6)


def test_specular_input_names_of_both_versions(empty_scene):
    """3.4 calls it Specular (F0 = 0.08 s); 4.x Specular IOR Level with IOR (F0 = ((n-1)/(n+1))^2 2 s)."""
    look_at_origin(empty_scene)
    ball = add_uv_sphere(empty_scene, "Shiny")
    material = principled_material("Shiny", (0.5, 0.5, 0.5), roughness=0.3)
    node = material.node_tree.nodes["Principled BSDF"]
    if "Specular IOR Level" in node.inputs:
        node.inputs["Specular IOR Level"].default_value = 1.0
        node.inputs["IOR"].default_value = 2.0
        f0 = (1.0 / 3.0) ** 2 * 2.0
    else:
        node.inputs["Specular"].default_value = 1.0
        f0 = 0.08
    ball.data.materials.append(material)
    materials = reading(empty_scene).data.materials
    p = 2.0 / 0.3 ** 4 - 2.0
    np.testing.assert_allclose(materials.ks[0], f0 * (p + 8.0) / 8.0, rtol=1e-5)


# --- lights -------------------------------------------------------------------


def test_lights(empty_scene):
    look_at_origin(empty_scene)
    add_light(empty_scene, "SUN", "Sun", rotation=(math.pi / 2, 0.0, 0.0), energy=3.0, color=(1.0, 0.5, 0.25))
    add_light(empty_scene, "POINT", "Bulb", (1.0, 2.0, 3.0), energy=100.0)
    add_light(empty_scene, "SPOT", "Spot", (0.0, 0.0, 5.0), energy=50.0, spot_size=math.radians(60), spot_blend=0.2)
    add_light(empty_scene, "AREA", "Panel", (0.0, 5.0, 0.0), (-math.pi / 2, 0.0, 0.0), energy=20.0)
    add_light(empty_scene, "POINT", "Off", (9.0, 9.0, 9.0), energy=100.0).hide_render = True
    read = reading(empty_scene)
    lights = read.data.lights
    assert len(lights) == 4
    tol = 1e-6
    # A 3.x sun of angle 2a delivers (1 + cos a) / 2 of its strength (convert.light_terms).
    cone = 1.0 if bpy.app.version >= (4, 0, 0) else 0.5 * (1.0 + math.cos(0.5 * bpy.data.lights["Sun"].angle))
    np.testing.assert_allclose(lights.P[0], np.array((1.0, 0.5, 0.25)) * 3.0 * SUN_FACTOR * cone, rtol=tol)
    np.testing.assert_allclose(lights.direction[0], (0.0, 1.0, 0.0), atol=tol)  # -z turned a quarter about x
    np.testing.assert_allclose(lights.position[1], (1.0, 2.0, 3.0))
    np.testing.assert_allclose(lights.P[1], 100.0 * POINT_FACTOR, rtol=tol)
    assert lights.spot_cos[2] == pytest.approx(math.cos(math.radians(30)), rel=tol)
    assert lights.spot_blend[2] == pytest.approx(0.2, rel=tol)
    np.testing.assert_allclose(lights.direction[2], (0.0, 0.0, -1.0), atol=tol)
    area_factor = AREA_FACTOR if bpy.app.version >= (4, 0, 0) else AREA_FACTOR * math.pi / 4  # 3.x: W / (4 A)
    np.testing.assert_allclose(lights.P[3], 20.0 * area_factor, rtol=tol)
    np.testing.assert_allclose(lights.direction[3], (0.0, -1.0, 0.0), atol=tol)
    # The area light is a square of side `size` in its local x, y plane.
    size = bpy.data.lights["Panel"].size
    assert lights.kind[3] == AREA and not lights.ellipse[3]
    np.testing.assert_allclose(lights.axis_u[3], (size / 2, 0.0, 0.0), atol=tol)
    np.testing.assert_allclose(np.abs(lights.axis_v[3]), (0.0, 0.0, size / 2), atol=tol)
    # At 1 sample its shape is not sampled (a note says so); at 2 x 2 it is.
    assert any("Panel" in note for note in render_notes(read, Settings(samples=1)))
    assert not any("Panel" in note for note in render_notes(read, Settings(samples=2)))


@pytest.mark.skipif("use_temperature" not in bpy.types.Light.bl_rna.properties,
                    reason="this Blender's lights have no colour temperature")
def test_light_temperature(empty_scene):
    look_at_origin(empty_scene)
    warm = add_light(empty_scene, "POINT", "Warm", energy=10.0, color=(1.0, 0.8, 0.6))
    warm.data.use_temperature, warm.data.temperature = True, 3000.0
    expected = np.array((1.0, 0.8, 0.6)) * np.array(tuple(warm.data.temperature_color)[:3]) * 10.0 * POINT_FACTOR
    assert expected[0] > 1.5 * expected[2]  # 3000 K is reddish
    np.testing.assert_allclose(reading(empty_scene).data.lights.P[0], expected, rtol=1e-6)


def test_light_hidden_in_viewport_is_reported(empty_scene):
    look_at_origin(empty_scene)
    add_light(empty_scene, "POINT", "Shown", energy=10.0)
    add_light(empty_scene, "POINT", "Hidden", energy=10.0).hide_set(True)
    read = reading(empty_scene)
    assert len(read.data.lights) == 1
    assert [name for name, _ in read.skipped] == ["Hidden"]


def render_cycles_exr(scene, path, samples=1, glossy_bounces=0, transmission_bounces=0):
    """A Cycles image at the pixel centre (filter 0.01 px), direct light only unless bounces are given
    (then at most that many glossy and transmission bounces): noise-free at one sample for lights
    without an extent."""
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device, cycles.samples, cycles.use_denoising, cycles.seed = "CPU", samples, False, 0
    if hasattr(cycles, "use_adaptive_sampling"):
        cycles.use_adaptive_sampling = False
    cycles.max_bounces = glossy_bounces + transmission_bounces
    cycles.glossy_bounces, cycles.transmission_bounces = glossy_bounces, transmission_bounces
    cycles.filter_width, cycles.light_sampling_threshold = 0.01, 0.0
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(path)
    nx, ny = scene.render.resolution_x, scene.render.resolution_y
    pixels = np.empty(nx * ny * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    return pixels.reshape(ny, nx, 4)


@pytest.mark.parametrize("kind", ("SUN", "POINT", "SPOT"))
def test_light_power_conversion_matches_cycles(empty_scene, tmp_path, kind):
    """Cycles' radiance off a white-ish Lambert facet, over albedo * power * (n.l) [/ r^2],
    is our factor: 1/pi for a sun, 1/(4 pi^2) for point and spot lights.
    Cycles before 4.0 also dims a spot light by the cosine of the angle from its
    axis (measured here); the core's spot follows 4.x, where that factor is gone.

    n is the facet's own normal (from ray_cast) and r the distance to the light,
    so this measures Cycles, not our sphere. Cycles renders in float32 and the
    pixel's one sample sits within 0.005 px of the centre: 1e-4 relative covers
    both (the measured spread is ~2e-5).
    """
    empty_scene.render.resolution_x = empty_scene.render.resolution_y = 16
    add_camera(empty_scene, (0.0, -5.0, 0.0), (math.pi / 2, 0.0, 0.0), type="ORTHO", ortho_scale=2.4)
    ball = add_uv_sphere(empty_scene, "Ball", radius=1.0, segments=64, rings=32)
    material = principled_material("Matte", (1.0, 1.0, 1.0))
    tree = material.node_tree
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    albedo = 0.8
    diffuse.inputs["Color"].default_value = (albedo, albedo, albedo, 1.0)
    tree.links.new(diffuse.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    ball.data.materials.append(material)
    turn = (math.radians(60), 0.0, math.radians(-30))
    if kind == "SUN":
        light = add_light(empty_scene, "SUN", "Light", rotation=turn, energy=2.0, angle=0.0)
        factor = SUN_FACTOR
    else:
        light = add_light(empty_scene, kind, "Light", (1.5, -3.0, 2.0), turn, energy=500.0, shadow_soft_size=0.0)
        if kind == "SPOT":
            light.data.spot_size = math.radians(170)
        factor = POINT_FACTOR
    pixels = render_cycles_exr(empty_scene, os.path.join(str(tmp_path), "cycles.exr"))
    result = trace_scene(empty_scene)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    light_z = np.array(light.matrix_world)[:3, 2]  # towards a sun; a spot shines along -z
    old_spot = kind == "SPOT" and bpy.app.version < (4, 0, 0)
    ratios = []
    for j, i in np.ndindex(16, 16):
        hit, location, normal, _, _, _ = empty_scene.ray_cast(
            depsgraph, Vector(result.origin[j, i]), Vector(result.direction[j, i]))
        if not hit:
            continue
        if kind == "SUN":
            irradiance = light.data.energy * max(0.0, np.dot(normal, light_z))
        else:
            to_light = np.array(light.location) - np.array(location)
            r2 = to_light @ to_light
            irradiance = light.data.energy * max(0.0, np.dot(normal, to_light) / math.sqrt(r2)) / r2
            if old_spot:
                irradiance *= np.dot(light_z, to_light) / math.sqrt(r2)
        if irradiance > 1e-3 * light.data.energy:
            ratios.append(pixels[j, i, 0] / (albedo * irradiance))
    assert len(ratios) > 50
    np.testing.assert_allclose(ratios, factor, rtol=1e-4)


# --- world --------------------------------------------------------------------


def test_world_colour_is_background_and_ambient(empty_scene):
    look_at_origin(empty_scene)
    world = bpy.data.worlds.new("Sky")
    empty_scene.world = world
    if world.node_tree is None:  # before 5.0
        world.use_nodes = True
    background = next(n for n in world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    background.inputs["Color"].default_value = (0.2, 0.4, 0.6, 1.0)
    background.inputs["Strength"].default_value = 0.5
    data = reading(empty_scene).data
    np.testing.assert_allclose(data.background, (0.1, 0.2, 0.3), atol=1e-7)
    np.testing.assert_allclose(data.ambient, data.background)
    if bpy.app.version < (5, 0, 0):  # 5.0 worlds always use nodes
        world.use_nodes = False
        world.color = (0.3, 0.2, 0.1)
        np.testing.assert_allclose(reading(empty_scene).data.background, (0.3, 0.2, 0.1), atol=1e-7)


def test_world_ambient_matches_cycles(empty_scene, tmp_path):
    """A lone sphere (convex: it cannot hide the sky from itself) in a uniform world of radiance Lw:
    Cycles renders kd Lw on the sphere and Lw around it; we render kd Ia and the background, Ia = Lw.

    With the world's light sampling off, each Cycles sample is a cosine-weighted BSDF sample,
    whose estimate f L cos / pdf = (kd / pi) Lw cos / (cos / pi) = kd Lw is exact: no noise,
    only float32 rounding (1e-6 relative).
    """
    empty_scene.render.resolution_x = empty_scene.render.resolution_y = 12
    add_camera(empty_scene, (0.0, -5.0, 0.0), (math.pi / 2, 0.0, 0.0), type="ORTHO", ortho_scale=3.0)
    ball = add_uv_sphere(empty_scene, "Ball", radius=1.0, segments=32, rings=16)
    material = principled_material("Matte", (1.0, 1.0, 1.0))
    tree = material.node_tree
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (0.7, 0.5, 0.3, 1.0)
    tree.links.new(diffuse.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    ball.data.materials.append(material)
    world = bpy.data.worlds.new("Sky")
    if world.node_tree is None:  # before 5.0
        world.use_nodes = True
    background = next(n for n in world.node_tree.nodes if n.bl_idname == "ShaderNodeBackground")
    background.inputs["Color"].default_value = (0.2, 0.4, 0.8, 1.0)
    background.inputs["Strength"].default_value = 1.5
    world.cycles.sampling_method = "NONE"
    empty_scene.world = world
    pixels = render_cycles_exr(empty_scene, os.path.join(str(tmp_path), "sky.exr"))[:, :, :3]
    ours = trace_scene(empty_scene)
    hit = ours.object_index >= 0
    assert 0 < hit.sum() < hit.size
    np.testing.assert_allclose(ours.rgba[..., :3], pixels, rtol=1e-5)
    np.testing.assert_allclose(pixels[hit], np.array((0.7, 0.5, 0.3)) * (0.3, 0.6, 1.2) * np.ones((hit.sum(), 3)), rtol=1e-5)


def test_no_world_is_black(empty_scene):
    look_at_origin(empty_scene)
    data = reading(empty_scene).data
    assert (data.background == 0).all() and (data.ambient == 0).all()


# --- trace_scene --------------------------------------------------------------


def test_trace_scene_arrays(empty_scene):
    empty_scene.render.resolution_x, empty_scene.render.resolution_y = 12, 8
    look_at_origin(empty_scene)
    add_uv_sphere(empty_scene, "Low", (0.0, 0.0, -1.5), radius=1.0)
    add_monkey(empty_scene, "Box", (3.0, 0.0, 0.0), size=0.5)
    add_light(empty_scene, "SUN", "Sun", energy=3.0)
    result = trace_scene(empty_scene, samples=2)
    ny, nx = 8, 12
    assert result.rgba.shape == (ny, nx, 4) and result.rgba.dtype == np.float32
    assert result.distance.shape == (ny, nx) and result.distance.dtype == np.float64
    for name in ("position", "normal", "origin", "direction"):
        array = getattr(result, name)
        assert array.shape == (ny, nx, 3) and array.dtype == np.float64
    assert result.object_index.dtype == np.int32
    assert result.objects == ("Low",) and result.skipped == [("Box", result.skipped[0][1])]
    hit = result.object_index >= 0
    assert np.isinf(result.distance[~hit]).all() and np.isfinite(result.distance[hit]).all()
    np.testing.assert_allclose(np.linalg.norm(result.direction, axis=2), 1.0, atol=1e-12)
    # Row 0 is the bottom row: the low sphere fills the bottom rows, not the top.
    assert hit[0].any() and not hit[-1].any()
    np.testing.assert_allclose(result.position[hit], (result.origin + result.distance[..., None] * result.direction)[hit])
    with pytest.raises(TypeError, match="unknown setting"):
        trace_scene(empty_scene, colour="red")


def test_scene_and_depsgraph_must_match(empty_scene):
    from raytrace_addon.blender.scene import SceneError

    look_at_origin(empty_scene)
    other = bpy.data.scenes.new("Other")
    other.camera = empty_scene.camera
    # A scene that is not the window's is read through its own depsgraph (issue 14).
    other.render.resolution_x, other.render.resolution_y, other.render.resolution_percentage = 12, 10, 100
    assert (trace_scene(other).camera.nx, trace_scene(other).camera.ny) == (12, 10)
    with pytest.raises(SceneError, match="belongs to scene"):
        read_scene(other, bpy.context.evaluated_depsgraph_get())


def test_trace_scene_changes_nothing(empty_scene):
    look_at_origin(empty_scene)
    add_uv_sphere(empty_scene, "Ball")
    add_cube(empty_scene, "Box", (3.0, 0.0, 0.0))
    add_collection_instances(empty_scene, [(-2.0, 0.0, 0.0)])
    add_geometry_nodes_instances(empty_scene, 2, (1.0, 0.0, 0.0), (0.0, 0.0, 2.0))
    add_light(empty_scene, "POINT", "Bulb", (0.0, -3.0, 3.0), energy=100.0)
    empty_scene.world = bpy.data.worlds.new("World")
    bpy.data.images.new("Untouched", 4, 4)
    bpy.context.view_layer.update()
    before = snapshot()
    result = trace_scene()
    assert len(result.objects) == 5  # the box a convex solid
    assert snapshot() == before
