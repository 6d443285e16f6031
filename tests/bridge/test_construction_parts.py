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
