"""bridge/construction.py without bpy: the construction's parts at the lecture's numbers.

Tolerance: each coordinate is a few float64 sums and products of the problem's small integers and
of the explained hit point, so within 1e-12 of the exact value (tests/blender/test_construction.py
checks that Blender stores the same points, to float32)."""

import math

import numpy as np
import pytest

from raytrace_addon.bridge.construction import COLOURS, construction_parts, drawing_scale, grid_indices
from raytrace_addon.core.practice import explain_practice, practice

TOLERANCE = 1e-12


def by_key(parts):
    return {part["key"]: part for part in parts}


def test_practice3_parts_lie_on_its_frame_plane_and_sphere():
    problem = practice("practice3")
    (explanation,) = explain_practice(problem)
    parts = by_key(construction_parts(problem.camera, explanation))
    # Orthographic: the plane through E = (-2, 7, 17), l, r, b, t = -15, 15, -10, 10.
    (rectangle,) = parts["image_plane"]["polylines"]
    np.testing.assert_allclose(rectangle, [(-17, -3, 17), (13, -3, 17), (13, 17, 17), (-17, 17, 17)],
                               rtol=0, atol=TOLERANCE)
    assert parts["image_plane"]["closed"]
    assert len(parts["pixel_grid"]["polylines"]) == 12 + 10  # inner lines of 13 x 11, none thinned
    np.testing.assert_allclose(parts["first_hit"]["location"], (-2, 7, 3 + math.sqrt(59)), rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(parts["second_hit"]["location"], (-2, 7, 3 - math.sqrt(59)), rtol=0, atol=TOLERANCE)
    assert parts["pixel"]["name"] == f"pixel ({explanation['query']['i']}, {explanation['query']['j']})"
    assert {part["colour"] for part in parts.values()} <= set(COLOURS)
    assert {part["kind"] for part in parts.values()} == {"curve", "point", "label"}


def test_a_miss_is_drawn_from_its_origin_for_max_of_d_and_4a():
    problem = practice("practice1")
    first, _ = explain_practice(problem)
    parts = by_key(construction_parts(problem.camera, first, scale=2.0))
    assert "first_hit" not in parts and parts["ray"]["name"] == "viewing ray (misses)"
    np.testing.assert_allclose(parts["ray"]["polylines"][0], [(6, 6, 6), (6, 6, -2)], rtol=0, atol=TOLERANCE)
    assert drawing_scale(problem.camera, 2.0) == 2.0


@pytest.mark.parametrize("n", [1, 7, 32, 33, 64, 100, 1920])
def test_grid_lines_are_thinned_to_at_most_33_with_both_borders(n):
    lines = grid_indices(n)
    assert lines[0] == 0 and lines[-1] == n and len(lines) <= 32 + 1
    assert lines == sorted(set(lines))
    steps = np.diff(lines)
    assert (steps[:-1] == steps[0]).all() and steps[-1] <= steps[0]  # even steps, the last one shorter


def test_sized_for_a_view_labels_and_lines_are_pixels_there_and_the_camera_parts_capped():
    """With a DrawingView each label's em is LABEL_PX of its pixels at the label, each line LINE_PX
    (radius) at its middle, except the parts a camera view sees at the plane's scale, never larger than
    their size relative to a (times AT_THE_CAMERA), and the pixel grid, at most GRID_CELL_FRACTION of its
    spacing; the viewing ray tapers from e. Without a view, every size is relative to a as before."""
    from raytrace_addon.bridge import construction as c

    problem = practice("practice3")
    (explanation,) = explain_practice(problem)
    a = drawing_scale(problem.camera)
    eye = np.array(explanation["nearest"]["p"]) + (0.0, 0.0, 40.0)  # 40 above the hit, looking down
    view = c.DrawingView(tuple(eye), (0.0, 0.0, -1.0), 0.01, True)
    plain, sized = (by_key(construction_parts(problem.camera, explanation, view=v)) for v in (None, view))
    assert plain["n_label"]["world_size"] == c.LABEL_SIZE * a and plain["e"]["world_radius"] == c.POINT_RADIUS * a
    for key in ("n_label", "first_hit_label"):
        depth = eye[2] - sized[key]["location"][2]
        assert sized[key]["world_size"] == pytest.approx(c.LABEL_PX * 0.01 * depth, rel=1e-12)
    middle = np.concatenate(sized["n"]["polylines"]).mean(axis=0)
    assert sized["n"]["world_radius"] == pytest.approx(c.LINE_PX * 0.01 * (eye[2] - middle[2]), rel=1e-12)
    for key, cap in c.AT_THE_CAMERA.items():
        if key in sized:
            assert sized[key].get("world_radius", sized[key].get("world_size")) <= cap * max(
                plain[key].get("world_radius", plain[key].get("world_size")), 0.0) * (1 + 1e-12), key
    assert sized["pixel_grid"]["world_radius"] <= c.GRID_CELL_FRACTION * sized["pixel_grid"]["spacing"]
    assert sized["ray"]["radii"] == c.TAPER and c.TAPER[0] == 0.0


def test_a_view_from_blender_matrices():
    """view_of: the eye and forward direction of a view matrix (world to view), and a pixel at depth 1
    from the window matrix's x scale: a 90-degree view 1000 pixels wide sees 2 units at depth 1."""
    from raytrace_addon.bridge.construction import view_of

    to_view = np.eye(4)
    to_view[:3, 3] = (0.0, 0.0, -5.0)  # the eye at z = 5, looking down -z
    view = view_of(to_view, np.diag([1.0, 1.0, 1.0, 1.0]), True, 1000)
    assert np.allclose(view.eye, (0, 0, 5)) and np.allclose(view.forward, (0, 0, -1))
    assert view.pixel_at((0.0, 0.0, 2.0)) == pytest.approx(3 * 2.0 / 1000)
    assert view.pixel_at((0.0, 0.0, 6.0)) is None  # behind the eye
