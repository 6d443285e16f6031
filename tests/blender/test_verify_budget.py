"""Verify with a ray budget (issue 21, case 20): our trace is of the checked pixels' rays only, and
Blender's answers come object by object (verify_cast.ObjectCaster), each the answer scene.ray_cast
gives. A scene of 20,000 spheres checked at 5,000 pixels took 167 s, nearly all of it in
scene.ray_cast (89 ms a ray at 20,000 objects: docs/verify.md, "Speed")."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from conftest import EPS32, add_camera, add_cube, add_light, add_monkey, add_uv_sphere, run_steps  # noqa: E402
from raytrace_addon.blender.api import trace_scene  # noqa: E402
from raytrace_addon.blender.verify import FLT_MAX, blender_camera_rays, cast, cast_steps, finish, \
    verify_result, verify_scene  # noqa: E402
from raytrace_addon.bridge.verify_classes import SLACK_ULPS  # noqa: E402
from raytrace_addon.blender.verify_cast import ObjectCaster  # noqa: E402


def crowd(scene, n=60, seed=3):
    """n UV spheres of mixed sizes and shapes on a cube and a monkey, a point light, 64 x 48."""
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    add_camera(scene, location=(0.0, -14.0, 3.0), rotation=(1.4, 0.0, 0.0), lens=30.0)
    rng = np.random.default_rng(seed)
    for k in range(n):
        ball = add_uv_sphere(scene, f"Ball{k}", location=tuple(rng.uniform((-6, -3, -2), (6, 6, 4))),
                             radius=float(rng.uniform(0.2, 0.8)), segments=16, rings=8,
                             scale=tuple(rng.uniform(0.6, 1.4, 3)) if k % 3 == 0 else (1, 1, 1))
        ball.rotation_euler = tuple(rng.uniform(0, np.pi, 3))
    add_cube(scene, "Block", location=(2.0, 1.0, -3.0))
    add_monkey(scene, "Monkey", location=(-3.0, 2.0, -2.5))
    add_light(scene, "POINT", "Lamp", location=(3.0, -6.0, 8.0))
    return scene


def test_a_budget_traces_only_the_checked_rays(empty_scene):
    scene = crowd(empty_scene)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    budget = verify_scene(scene, depsgraph, max_rays=400, image_name=None)
    assert budget.ok, "\n".join(budget.summary())
    assert budget.rays_ours == budget.primary_rays <= 400 < 64 * 48  # before: every pixel traced
    # What it finds is what checking a whole trace at the same pixels finds.
    whole = verify_result(trace_scene(scene, depsgraph), scene, depsgraph, max_rays=400)
    for name in ("primary_class", "shadow_class", "fraction"):
        np.testing.assert_array_equal(getattr(budget, name), getattr(whole, name), err_msg=name)
    assert budget.primary_counts == whole.primary_counts and budget.shadow_counts == whole.shadow_counts
    assert budget.shadow_rays > 0 and budget.primary_counts["not_modelled"] + budget.primary_counts["agree"] > 0


def test_object_casts_are_scene_ray_casts(empty_scene):
    """Hit by hit on camera rays and on rays from anywhere (inside objects too, some short): the
    same object, face and instance, and a location within twice Blender's own float32 slack
    (verify_classes.SLACK_ULPS: 3 eps32 of |o| + |c| + |o - c| + r + t, r = 2 bounding every object here):
    each side is one float32 cast of the same triangle, so each is within one slack of it."""
    scene = crowd(empty_scene)
    source = bpy.data.collections.new("Source")
    twin = add_uv_sphere(scene, "Twin", radius=0.7)
    scene.collection.objects.unlink(twin)
    source.objects.link(twin)
    for name, place in (("CopyA", (-5.0, -2.0, 3.0)), ("CopyB", (5.0, -1.0, -1.0))):
        empty = bpy.data.objects.new(name, None)
        scene.collection.objects.link(empty)
        empty.instance_type, empty.instance_collection, empty.location = "COLLECTION", source, place
    child = add_uv_sphere(scene, "Child", location=(1.0, 0.0, 0.0), radius=0.5)
    child.parent = scene.objects["Ball0"]
    depsgraph = bpy.context.evaluated_depsgraph_get()
    caster = ObjectCaster.of(depsgraph)
    assert caster is not None
    nx, ny = 64, 48
    o, d, t_min, t_max, _ = blender_camera_rays(scene, depsgraph, np.arange(nx * ny), nx, ny)
    o = o + t_min[:, None] * d
    rng = np.random.default_rng(5)
    o2 = rng.uniform((-7, -4, -3), (7, 7, 5), (3000, 3))
    d2 = rng.normal(size=(3000, 3))
    d2 /= np.linalg.norm(d2, axis=1)[:, None]
    origin, direction = np.vstack((o, o2)), np.vstack((d, d2))
    distance = np.concatenate((np.minimum(t_max - t_min, FLT_MAX), rng.uniform(0.1, 20.0, 3000)))
    theirs, _ = cast(scene, depsgraph, origin, direction, distance)
    ours, _ = finish(cast_steps(scene, depsgraph, origin, direction, distance, caster=caster))
    found = np.array([h[0] for h in theirs])
    assert found.sum() > 1000 and (~found).sum() > 1000
    assert [h[0] for h in ours] == list(found)
    for a, b, o_i in zip(theirs, ours, origin):
        if a[0]:
            assert (a[4].name, a[3], a[5].translation[:]) == (b[4].name, b[3], tuple(b[5].translation))
            p, c = np.array(a[1][:]), np.array(a[5].translation[:])
            bound = 2 * SLACK_ULPS * EPS32 * (np.linalg.norm(o_i) + np.linalg.norm(c) + np.linalg.norm(o_i - c)
                                              + 2.0 + np.linalg.norm(p - o_i))
            assert np.linalg.norm(p - np.array(b[1][:])) <= bound


def test_scenes_the_object_casts_cannot_answer_go_to_scene_ray_cast(empty_scene):
    """A text object is met by scene.ray_cast (its evaluated mesh), not by Object.ray_cast: such a
    depsgraph has no ObjectCaster, and Verify asks scene.ray_cast."""
    scene = empty_scene
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    add_camera(scene, location=(0.0, -14.0, 1.0), rotation=(np.pi / 2, 0.0, 0.0), lens=30.0)
    add_uv_sphere(scene, "Ball", location=(2.0, 0.0, 1.0), radius=1.0)
    add_light(scene, "POINT", "Lamp", location=(3.0, -6.0, 8.0))
    text = bpy.data.objects.new("Label", bpy.data.curves.new("Label", "FONT"))
    scene.collection.objects.link(text)
    text.location, text.rotation_euler = (-4.0, 0.0, 1.0), (np.pi / 2, 0.0, 0.0)  # upright, facing the camera
    depsgraph = bpy.context.evaluated_depsgraph_get()
    assert ObjectCaster.of(depsgraph) is None
    report = verify_scene(scene, depsgraph, image_name=None)
    # Every ray checked, the ball's all agreeing (Blender's hits on the text itself come out genuine
    # on main too: 7 of 3072 here, a classifier matter of its own, not the cast's).
    ball = trace_scene(scene, depsgraph).object_index.ravel() == 0
    assert report.primary_rays == 64 * 48 and ball.sum() > 20
    assert (report.primary_class.ravel()[ball] == 0).all(), "\n".join(report.summary())


def test_classes_in_chunks_are_the_classes_in_one_pass(empty_scene, monkeypatch):
    """Verify classifies its rays CLASSIFY_CHUNK at a time, a step each, so the window gets its turn;
    each ray's class is its own, so chunks of 7 rays give the report of one pass, spheres, the
    convex cube and the skipped monkey among them."""
    from raytrace_addon.blender import verify

    scene = crowd(empty_scene)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    one_pass = verify_scene(scene, depsgraph, image_name=None)
    assert verify.CLASSIFY_CHUNK >= 64 * 48
    monkeypatch.setattr(verify, "CLASSIFY_CHUNK", 7)
    monkeypatch.setattr(verify, "STEP_SECONDS", None)  # the chunks fixed: not sized by each step's time
    seen, chunked = run_steps(verify.verify_scene_steps(scene, depsgraph, image_name=None, stepped=False))
    classified = [done for stage, done, _ in seen if stage == "classifying primary rays"]
    assert classified == list(range(7, 64 * 48, 7)) + [64 * 48]
    shadow = [(stage, done, total) for stage, done, total in seen if stage.startswith("shadow rays")]
    assert shadow and all(done <= total for _, done, total in shadow)
    for name in ("primary_class", "shadow_class", "fraction"):
        np.testing.assert_array_equal(getattr(chunked, name), getattr(one_pass, name), err_msg=name)
    assert chunked.primary_counts == one_pass.primary_counts and chunked.shadow_counts == one_pass.shadow_counts
    assert chunked.unknown_objects == one_pass.unknown_objects and chunked.shadow_rays == one_pass.shadow_rays > 0


def test_a_stage_sizes_its_steps_by_the_last_steps_time(monkeypatch):
    """Each step takes the rays the last step's time per ray gives in STEP_SECONDS, at most twice the
    last step's and the stage's chunk; the steps cover every ray once, in order."""
    from raytrace_addon.blender import verify

    monkeypatch.setattr(verify, "STEP_SECONDS", 0.02)
    size = verify.StepSize(10_000, first=256)
    assert size.size == 256
    size.took(256, 0.001)  # 0.02 s would do 5,120: twice the last at most
    assert size.size == 512
    size.took(512, 0.1)  # five times too long: a fifth
    assert size.size == 102
    size.took(102, 0.0)
    assert size.size == 204
    for _ in range(10):
        size.took(size.size, 1e-6)
    assert size.size == 10_000
    size.took(10_000, 1e3)
    assert size.size == 1
    covered = []
    steps = list(verify.chunk_steps("stage", 1_000, 300, lambda rows: covered.extend(range(1_000)[rows]), first=7))
    assert covered == list(range(1_000)) and steps[-1] == ("stage", 1_000, 1_000) and steps[0][1] == 7
    assert all(b - a <= 300 for (_, a, _), (_, b, _) in zip(steps, steps[1:]))
