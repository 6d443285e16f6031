"""explain: the lecture's solution steps reproduce the practice problems' answers,
and the explained colour is the colour the renderer gives the pixel.

Exactness: the explanation calls the renderer's own functions (viewing_rays,
nearest_hit, the integrator's shadow rays, lambert, blinn_phong, shade) on the
same numbers in the same order, so its colour must equal the rendered pixel bit
for bit once cast to the render buffer's float32; any difference means it took
another path. Lecture quantities with integer inputs are exact in float64 (==);
roots and points involve one sqrt and a division: 4 ulps of their size.
"""

import json
import math

import numpy as np
import pytest

from raytrace_addon.__main__ import main
from raytrace_addon.core import Lights, Materials, SceneData, Settings, Shapes, render
from raytrace_addon.core.demo import demo_camera, demo_scene
from raytrace_addon.core.explain import explain_pixel, explain_ray, format_explanation, lecture_pixel_ray
from raytrace_addon.core.practice import explain_practice, practice

EPS = np.finfo(np.float64).eps


def close(a, b, scale=None):
    scale = np.maximum(np.abs(b), 1.0) if scale is None else scale
    return np.all(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float)) <= 4 * EPS * scale)


def test_practice3_reproduces_the_lecture_answer():
    (ex,) = explain_practice(practice("practice3"))
    assert ex["query"] == {"kind": "pixel", "i": 6, "j": 5}  # centre of 13 x 11
    assert ex["camera"]["pixel_width"] == 30 / 13 and ex["camera"]["pixel_height"] == 20 / 11
    assert (ex["u"], ex["v"]) == (0.0, 0.0)
    assert ex["origin"] == [-2.0, 7.0, 17.0] and ex["end"] == [-2.0, 7.0, -8.0] and ex["d"] == [0.0, 0.0, -25.0]
    (s,) = ex["spheres"]
    assert (s["A"], s["B"], s["C"], s["D"]) == (625.0, -700.0, 137.0, 147500.0)
    assert close(s["t1"], (700 + math.sqrt(147500)) / 1250) and close(s["t2"], (700 - math.sqrt(147500)) / 1250)
    # z = 3 -+ sqrt(64 - 1 - 4): the lecture's (-2, 7, -4.6811...) and (-2, 7, 10.6811...).
    assert close(s["P1"], [-2, 7, 3 - math.sqrt(59)], scale=17.0)
    assert close(s["P2"], [-2, 7, 3 + math.sqrt(59)], scale=17.0)
    near = ex["nearest"]
    assert near["root"] == "t2" and close(near["p"], s["P2"], scale=17.0)
    text = format_explanation(ex)
    for line in ("A = 625, B = -700, C = 137, D = 147500", "t1 = 0.867246, t2 = 0.252754",
                 "P1 = [-2, 7, -4.68115], P2 = [-2, 7, 10.6811]", "s = e + 25 (-w) = [-2, 7, -8]"):
        assert line in text


def test_practice2_notes_the_parallel_w_and_hits_with_w_u_cross_v():
    problem = practice("practice2")
    assert list(problem.camera.w) == [0.0, 0.0, 1.0]
    assert any("parallel to v" in note and "w = u x v = [0, 0, 1]" in note for note in problem.notes)
    (ex,) = explain_practice(problem)
    assert close(ex["u"], -0.5) and close(ex["v"], -1.2)  # M(4, 3) on the image plane
    assert close(ex["origin"], [3.5, 2.8, 8.0], scale=8.0)
    (s,) = ex["spheres"]
    # A = 1, B = 2 (-1)(8) = -16, C = 3.5^2 + 2.8^2 + 64 - 25; 2.8 is inexact: a few ulps.
    assert (s["A"], s["B"]) == (1.0, -16.0) and close(s["C"], 59.09, scale=64.0)
    assert close(s["D"], 256 - 4 * 59.09, scale=256.0)
    assert ex["nearest"]["root"] == "t2"
    z = ex["nearest"]["p"][2]
    assert abs(z - math.sqrt(25 - 3.5**2 - 2.8**2)) <= 8 * EPS * 8
    assert "parallel to v" in format_explanation(ex)


def test_practice1_rays_by_origin_and_end_point_both_miss():
    problem = practice("practice1")
    first, second = explain_practice(problem)
    assert first["origin"] == [6.0, 6.0, 6.0] and first["end"] == [6.0, 6.0, 0.0]
    assert second["origin"] == [3.0, 5.0, 6.0] and second["end"] == [4.0, 4.0, 0.0]
    assert [(s["A"], s["B"], s["C"], s["D"]) for s in first["spheres"] + second["spheres"]] == [
        (36.0, -72.0, 92.0, -8064.0), (38.0, -76.0, 54.0, -2432.0)]
    assert first["nearest"] is None and second["nearest"] is None
    # The chosen window makes ray 1's origin the centre of pixel (5, 5), ray 2's of (2, 4).
    assert list(lecture_pixel_ray(problem.camera, 5, 5)[2]) == first["origin"]
    assert list(lecture_pixel_ray(problem.camera, 2, 4)[2]) == second["origin"]


def test_exercise1_the_textbook_exercise_gives_its_roots_and_points(capsys):
    """FCG ch. 4 exercise 1: (1, 1, 1) + t(-1, -1, -1) and the unit sphere: A = 3, B = -6, C = 2,
    D = 12 exactly; t = 1 -+ 1/sqrt(3) and p = (1 - t)(1, 1, 1) to 4 ulps (one sqrt, one division)."""
    problem = practice("exercise1")
    (ex,) = explain_practice(problem)
    assert ex["origin"] == [1.0, 1.0, 1.0] and ex["d"] == [-1.0, -1.0, -1.0]
    (s,) = ex["spheres"]
    assert (s["A"], s["B"], s["C"], s["D"]) == (3.0, -6.0, 2.0, 12.0)
    assert close(s["t1"], 1 + 1 / math.sqrt(3)) and close(s["t2"], 1 - 1 / math.sqrt(3))
    assert close(s["P2"], [1 / math.sqrt(3)] * 3) and close(s["P1"], [-1 / math.sqrt(3)] * 3)
    assert ex["nearest"]["root"] == "t2" and close(ex["nearest"]["p"], s["P2"])
    # Its camera's centre pixel sees along the exercise's ray.
    assert close(lecture_pixel_ray(problem.camera, 5, 5)[4], np.array(ex["d"]) / math.sqrt(3))
    assert main(["explain", "--demo", "exercise1"]) == 0
    out = capsys.readouterr().out
    assert "t1 = 1.57735, t2 = 0.42265" in out
    assert "P1 = [-0.57735, -0.57735, -0.57735], P2 = [0.57735, 0.57735, 0.57735]" in out


def demo_pixels(camera, scene, result):
    """One pixel per object seen, a background pixel, and corners."""
    index = result.object_index
    picks = {(0, 0), (camera.nx - 1, camera.ny - 1)}
    for k in list(range(len(scene.shapes))) + [-1]:
        rows, cols = np.nonzero(index == k)
        if len(rows):
            middle = len(rows) // 2
            picks.add((int(cols[middle]), int(rows[middle])))
    return sorted(picks)


@pytest.mark.parametrize("settings", [
    Settings(), Settings(dtype="float32"), Settings(method="textbook"), Settings(samples=2, specular=False),
], ids=["float64", "float32", "textbook", "2x2-samples"])
def test_explained_colour_is_the_rendered_pixel(settings):
    scene, camera = demo_scene(), demo_camera(48, 27)
    result = render(camera, scene, settings, outputs=("object_index",))
    pixels = demo_pixels(camera, scene, result)
    assert len(pixels) >= len(scene.shapes) + 1
    for i, j in pixels:
        ex = explain_pixel(camera, scene, i, j, settings)
        rendered = result.rgba[j, i, :3]
        np.testing.assert_array_equal(np.float32(ex["pixel_colour"]), rendered, err_msg=f"pixel {(i, j)}")
        # The sum of the explained terms is the renderer's colour of the centre ray.
        assert ex["colour"] == ex["renderer_colour"]
        if settings.samples == 1:
            np.testing.assert_array_equal(np.float32(ex["colour"]), rendered)
        seen = -1 if ex["nearest"] is None else ex["nearest"]["index"]
        assert seen == result.object_index[j, i]


def test_every_demo_object_is_explained_with_matching_lecture_roots():
    """The lecture's textbook root t times |d| is the renderer's distance, to the
    rounding of the quadratic: a root moves by (dA t^2 + dB t + dC) / |2At + B|
    with |2At + B| = sqrt(D), and float64 perturbs A, B, C by a few ulps of
    the terms that make them: A, 2 |d| |e - c|, |e - c|^2 + R^2."""
    scene, camera = demo_scene(), demo_camera(48, 27)
    result = render(camera, scene, Settings(), outputs=("object_index",))
    kinds = set()
    for i, j in demo_pixels(camera, scene, result):
        ex = explain_pixel(camera, scene, i, j)
        near = ex["nearest"]
        if near is None:
            assert ex["colour"] == list(scene.background)
            continue
        s = ex["spheres"][near["index"]]
        kinds.add(s["kind"])
        t = s["t_hit"]
        R = s["R"] if s["kind"] == "sphere" else 1.0  # an ellipsoid is solved as the unit sphere
        ec2 = s["C"] + R * R  # |e - c|^2
        terms = s["A"] * t * t + 2 * math.sqrt(s["A"] * ec2) * abs(t) + ec2 + R * R
        bound = 8 * EPS * (terms / math.sqrt(s["D"]) + abs(t))
        assert abs(t - near["distance"] / ex["d_length"]) <= bound, (i, j, near["name"])
        if near["name"] == "Mirror":
            assert [b["kind"] for b in ex["shading"]["bounces"]] == ["reflected"]
    assert kinds == {"sphere", "ellipsoid"}


def shadow_scene():
    """A unit sphere under another, lit from straight above by a sun."""
    return SceneData(
        Shapes.spheres([(0, 0, 0), (0, 0, 3)], [1.0, 1.0]),
        Materials(kd=[(0.5, 0.5, 0.5), (0.9, 0.1, 0.1)]),
        Lights.from_list([{"kind": "SUN", "P": (1.0, 1.0, 1.0), "direction": (0, 0, -1)}]),
        ambient=(0.1, 0.1, 0.1), names=("Low", "High"),
    )


def test_shadow_status_names_the_blocker_and_leaves_only_ambient():
    # The ray meets Low at x = 0.3, z = 0.5; straight up from there it passes
    # sqrt(0.3^2 + y^2) = 0.866 < 1 from High's axis: in High's shadow.
    scene = shadow_scene()
    ex = explain_ray(scene, (0.3, -5.0, 0.5), (0.3, 0.0, 0.5))
    assert ex["nearest"]["name"] == "Low"
    (light,) = ex["shading"]["lights"]
    assert light["n_dot_l"] > 0 and "in shadow" in light["status"] and "'High'" in light["status"]
    assert ex["colour"] == [0.05, 0.05, 0.05] == ex["renderer_colour"]  # kd * Ia only
    lit = explain_ray(scene, (0.3, -5.0, 0.5), (0.3, 0.0, 0.5), Settings(shadows=False))
    (light,) = lit["shading"]["lights"]
    n_dot_l = lit["shading"]["n"][2]
    assert light["status"] == "lit (shadows off)" and light["n_dot_l"] == n_dot_l
    assert close(lit["colour"], [0.05 + 0.5 * n_dot_l] * 3)


def test_ray_from_inside_leaves_at_t1_and_shades_the_inner_side():
    scene = shadow_scene()
    ex = explain_ray(scene, (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    s = ex["spheres"][0]
    assert s["t2"] == -1.0 and s["t1"] == 1.0 and "inside" in s["status"]
    assert ex["nearest"]["root"] == "t1" and ex["shading"]["seen_from"].startswith("inside")
    assert ex["shading"]["n"] == [0.0, -1.0, 0.0]


def test_perspective_end_point_is_on_the_image_plane():
    camera = demo_camera(32, 18)
    ex = explain_pixel(camera, demo_scene(), 5, 7)
    u, v = ex["u"], ex["v"]
    expected = camera.e + u * camera.u + v * camera.v - camera.d * camera.w
    assert close(ex["end"], expected, scale=10.0)
    assert close(np.asarray(ex["d"]) / ex["d_length"], ex["ray_direction_unit"])


def test_errors_are_clear():
    scene, camera = demo_scene(), demo_camera(8, 6)
    with pytest.raises(ValueError, match="outside the 8 x 6 raster"):
        explain_pixel(camera, scene, 8, 0)
    with pytest.raises(ValueError, match="different from its origin"):
        explain_ray(scene, (1, 2, 3), (1, 2, 3))
    with pytest.raises(ValueError, match="unknown practice problem"):
        practice("practice9")


def test_cli_demo_practice3_prints_the_steps(capsys):
    assert main(["explain", "--demo", "practice3"]) == 0
    out = capsys.readouterr().out
    assert "u = l + (r - l)(i + 0.5) / nx = 0" in out
    assert "P1 = [-2, 7, -4.68115], P2 = [-2, 7, 10.6811]" in out


def test_cli_json_and_rays(capsys):
    assert main(["explain", "--demo", "practice1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [ex["spheres"][0]["D"] for ex in data["explanations"]] == [-8064.0, -2432.0]
    assert main(["explain", "--demo", "practice3", "--ray", "-2", "7", "17", "-2", "7", "-8"]) == 0
    assert "D = 147500" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["explain"], "say what to explain"),
    (["explain", "--pixel", "1", "1", "--ray", "0", "0", "0", "1", "1", "1"], "either --pixel or --ray"),
    (["explain", "--pixel", "99", "0", "--resolution", "16", "9"], "outside the 16 x 9 raster"),
    (["explain", "--ray", "0", "0", "0", "0", "0", "0"], "different from its origin"),
    (["explain", "missing.blend", "--pixel", "0", "0"], "no such file"),
    (["explain", "--demo", "practice3", "--resolution", "4", "4"], "for the built-in demo scene only"),
    (["explain", "--pixel", "0", "0", "--samples", "0"], "--samples must be at least 1"),
])
def test_cli_errors_exit_non_zero_without_traceback(capsys, argv, message):
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
