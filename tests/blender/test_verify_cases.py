"""Hand-built hard cases for the verifier: the camera inside a sphere, clip planes
through spheres, touching spheres, instances sharing a place, and float32-coarse
coordinates. Each: no genuine mismatch, and the case really happens (asserted)."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import add_camera, add_light, add_uv_sphere, link  # noqa: E402
from raytrace_addon.blender.api import trace_scene  # noqa: E402
from raytrace_addon.blender import verify_cast  # noqa: E402
from raytrace_addon.blender.verify import verify_result, verify_scene  # noqa: E402
from raytrace_addon.core import Shapes  # noqa: E402
from test_verify_self import retrace  # noqa: E402


def front_camera(scene, distance=8.0, **data):
    scene.render.resolution_x, scene.render.resolution_y = 40, 30
    return add_camera(scene, location=(0.0, -distance, 0.0), rotation=(np.pi / 2, 0.0, 0.0), **data)


def verified(scene):
    report = verify_scene(scene, bpy.context.evaluated_depsgraph_get(), image_name=None)
    assert report.ok, "\n".join(report.summary())
    return report


def test_camera_inside_a_sphere(empty_scene):
    """Every ray leaves through the far side; shadow rays start inward (toward a light outside)."""
    front_camera(empty_scene, distance=0.5, lens=20.0)
    add_uv_sphere(empty_scene, "Room", radius=5.0, segments=24, rings=12)
    add_uv_sphere(empty_scene, "Ball", location=(0.5, 2.5, 0.0), radius=0.6)
    add_light(empty_scene, "POINT", "Lamp", location=(0.0, 0.0, 2.0))
    add_light(empty_scene, "SUN", "Sun", rotation=(0.3, 0.2, 0.0))
    report = verified(empty_scene)
    result = trace_scene(empty_scene)
    assert (result.object_index >= 0).all()  # inside the room every ray hits
    assert report.primary_counts["agree"] > 0.9 * report.primary_rays
    assert report.shadow_rays > 0


@pytest.mark.parametrize("clip", ["start", "end"])
def test_clip_plane_through_a_sphere(empty_scene, clip):
    """Clip start or end at the sphere's centre: rays begin (or end) inside it."""
    camera = front_camera(empty_scene, lens=35.0)
    add_uv_sphere(empty_scene, "Ball", radius=2.0, segments=16, rings=8)
    if clip == "start":
        camera.data.clip_start = 8.0
    else:
        camera.data.clip_start, camera.data.clip_end = 0.1, 8.0
    report = verified(empty_scene)
    result = trace_scene(empty_scene)
    hit = result.object_index >= 0
    assert hit.any()
    if clip == "start":
        # Our hits are the far side, which the mesh's exit matches.
        assert (result.distance[hit] > 8.0).all()
    else:
        assert (result.distance[hit] < 8.0 / 0.9).all()
    assert report.primary_counts["agree"] > 0


def test_touching_spheres(empty_scene):
    """Two spheres in contact and one resting on a big one: contact shadows."""
    front_camera(empty_scene, lens=35.0)
    add_uv_sphere(empty_scene, "A", location=(-1.0, 0.0, 0.0), radius=1.0)
    add_uv_sphere(empty_scene, "B", location=(1.0, 0.0, 0.0), radius=1.0)
    add_uv_sphere(empty_scene, "Ground", location=(0.0, 0.0, -101.0), radius=100.0, segments=128, rings=64)
    add_light(empty_scene, "POINT", "Lamp", location=(4.0, -3.0, 3.0))
    add_light(empty_scene, "SUN", "Sun", rotation=(1.2, 0.0, 0.8))
    report = verified(empty_scene)
    assert report.shadow_rays > 100


def test_instances_at_one_place(empty_scene):
    """Two instances of one sphere at one location, one stretched and turned so it pokes
    out of the other: Blender's hits map to the right one by the surface they lie on."""
    front_camera(empty_scene, lens=50.0)
    source = bpy.data.collections.new("Source")
    ball = add_uv_sphere(empty_scene, "Ball", radius=1.0)
    empty_scene.collection.objects.unlink(ball)
    source.objects.link(ball)
    for name, scale, rotation in (("Round", (1.0, 1.0, 1.0), 0.0), ("Long", (0.5, 0.5, 2.0), 0.7)):
        empty = bpy.data.objects.new(name, None)
        empty_scene.collection.objects.link(empty)
        empty.instance_type, empty.instance_collection = "COLLECTION", source
        empty.scale, empty.rotation_euler = scale, (0.0, rotation, 0.0)
    report = verified(empty_scene)
    result = trace_scene(empty_scene)
    assert len(result.objects) == 2 and set(np.unique(result.object_index)) == {-1, 0, 1}
    assert report.primary_counts["agree"] > 0


def test_float32_coarse_coordinates(empty_scene):
    """1 mm spheres 100 units from the origin: float32 resolves them to ~1e-5, 1 % of r.

    Differences explained only by that rounding are float32_slack, never genuine.
    """
    scene = empty_scene
    scene.render.resolution_x, scene.render.resolution_y = 20, 15
    centre = np.array([60.0, 70.0, 40.0])
    add_camera(scene, location=tuple(centre + (0.0, -0.01, 0.0)), rotation=(np.pi / 2, 0.0, 0.0),
               lens=50.0, clip_start=1e-4)
    add_uv_sphere(scene, "A", location=tuple(centre + (-0.001, 0.0, 0.0)), radius=0.001)
    add_uv_sphere(scene, "B", location=tuple(centre + (0.001, 0.0005, 0.0)), radius=0.001)
    add_light(scene, "POINT", "Lamp", location=tuple(centre + (0.004, -0.006, 0.003)))
    report = verified(scene)
    assert report.primary_counts["agree"] > 0 and report.shadow_rays > 0


def test_shadow_switches_and_glass_are_said_not_hidden(empty_scene):
    """A light whose shadow switch is off gets no shadow rays to check; an object that casts no
    shadow stops the shadow check (ray_cast's first hit cannot see past it), and the report says so;
    glass's refracted rays are named as unverified."""
    front_camera(empty_scene)
    ball = add_uv_sphere(empty_scene, "Ball", radius=1.0)
    add_uv_sphere(empty_scene, "Ghost", location=(1.5, 0.0, 1.5), radius=0.5)
    add_light(empty_scene, "POINT", "Lamp", location=(2.0, -2.0, 3.0))
    dark = add_light(empty_scene, "POINT", "Dark", location=(-2.0, -2.0, 3.0))
    if hasattr(dark.data.cycles, "cast_shadow"):
        dark.data.cycles.cast_shadow = False
    else:
        dark.data.use_shadow = False
    with_both = verified(empty_scene)
    assert with_both.shadow_rays > 0 and any("shadow switch" in note for note in with_both.notes)
    empty_scene.objects["Ghost"].visible_shadow = False
    material = bpy.data.materials.new("Glass")
    if material.node_tree is None:
        material.use_nodes = True
    node = material.node_tree.nodes["Principled BSDF"]
    (node.inputs.get("Transmission Weight") or node.inputs["Transmission"]).default_value = 1.0
    ball.data.materials.append(material)
    report = verified(empty_scene)
    assert report.shadow_rays == 0 and any("shadow visibility" in note for note in report.notes)
    assert any("refracted rays are not verified" in note for note in report.notes)


def tiny_window(scene):
    """Issue 21, case 16: an orthographic camera of scale 1e-6 aimed at a 32 x 16 sphere's centre (a
    vertex of its mesh) at t = 9, 120 x 120 rays all within 1e-6 of that vertex."""
    scene.render.resolution_x = scene.render.resolution_y = 120
    add_camera(scene, location=(0.0, -10.0, 0.0), rotation=(np.pi / 2, 0.0, 0.0), type="ORTHO", ortho_scale=1e-6)
    add_uv_sphere(scene, "Ball", radius=1.0)
    add_light(scene, "SUN", "Sun", rotation=(0.5, 0.2, 0.0))
    return scene


@pytest.mark.parametrize("caster", ["objects", "scene.ray_cast"])
def test_a_tiny_orthographic_window_falls_through_cracks(empty_scene, monkeypatch, caster):
    """Blender's float32 triangle test lets rays within its slack of an edge fall between the faces
    (scene.ray_cast missed 3840 of these 14,400, the object casts 480 in bpy 5.0.1 and Blender 3.4;
    bpy 5.3.1's object casts miss none): float32_slack, not genuine."""
    if caster == "scene.ray_cast":
        monkeypatch.setattr(verify_cast.ObjectCaster, "of", classmethod(lambda cls, depsgraph: None))
    report = verified(tiny_window(empty_scene))
    if caster == "scene.ray_cast" or bpy.app.version < (5, 3, 0):
        assert report.primary_counts["float32_slack"] > 100  # the cracks happen (before: genuine)
    assert report.primary_counts["agree"] > 0.7 * report.primary_rays


def test_a_tiny_orthographic_window_still_catches_a_wrong_sphere(empty_scene):
    """The same window with our sphere 2 % too big: its hits come 0.02 early, past the mesh's faces
    (at most 0.96 % of r inside the sphere) and past any crack's excuse (Blender's own hit is on the
    near side): genuine."""
    scene = tiny_window(empty_scene)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = trace_scene(scene, depsgraph)
    shapes = result.reading.data.shapes
    wrong = retrace(result, shapes=Shapes(shapes.centre, shapes.matrix * 1.02))
    report = verify_result(wrong, scene, depsgraph)
    assert report.primary_counts["genuine"] > 0.7 * report.primary_rays, "\n".join(report.summary())


def test_a_text_is_traced_as_its_letters_and_verified_letter_by_letter(empty_scene):
    """Blender meshes a text object (as curves and metaballs) into an instance of its own: its
    letters, flat parts in one plane, are traced by the mesh rules and not reported skipped, and
    Verify matches each of Blender's hits to the letter it lies on (their shared plane cannot tell
    them apart). A curve with no surface (no fill, bevel or extrusion) is skipped, saying so."""
    front_camera(empty_scene)
    add_uv_sphere(empty_scene, location=(0.0, 0.0, 0.0))
    add_light(empty_scene, location=(2.0, -4.0, 3.0))
    curve = bpy.data.curves.new("Words", "FONT")
    curve.body = "Hello"
    text = link(empty_scene, bpy.data.objects.new("Words", curve))
    text.location, text.rotation_euler = (-1.5, -2.0, -0.3), (np.pi / 2, 0.0, 0.0)
    wire = link(empty_scene, bpy.data.objects.new("Wire", bpy.data.curves.new("Wire", "CURVE")))
    spline = wire.data.splines.new("POLY")
    spline.points.add(1)
    spline.points[1].co = (1.0, 0.0, 0.0, 1.0)
    traced = trace_scene(empty_scene)
    letters = [k for k, name in enumerate(traced.objects) if name == "Words"]
    assert len(letters) == 5 and np.isin(traced.object_index, letters).sum() > 20
    assert dict(traced.skipped) == {
        "Wire": "a curve with no surface Blender makes a mesh of: the tracer traces meshes only "
                "(spheres, flat shapes and convex solids)"}
    report = verified(empty_scene)
    assert [name for name, _ in report.skipped] == ["Wire"] and not report.unknown_objects
