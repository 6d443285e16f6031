"""The flat-or-convex decision of bridge.solid_fitting on float32 meshes built here (no bpy)."""

import numpy as np
import pytest

from raytrace_addon.bridge.solid_fitting import (
    EPS32, NotASolid, TOLERANCE_ULPS, fit_solids, tolerance_of, world_part)
from raytrace_addon.core.solids import CONVEX, FLAT, Solids
from raytrace_addon.core.solid_hits import PLANES


def fan(faces):
    """Corner lists, face sizes, and fan triangles with their faces, of polygon loops."""
    corner_vert = np.concatenate([np.asarray(f) for f in faces])
    sizes = np.array([len(f) for f in faces])
    triangles = [(f[0], f[i], f[i + 1]) for f in faces for i in range(1, len(f) - 1)]
    triangle_faces = [k for k, f in enumerate(faces) for _ in range(len(f) - 2)]
    return corner_vert, sizes, np.array(triangles), np.array(triangle_faces)


def cube(size=1.0, offset=(0.0, 0.0, 0.0)):
    corners = np.array([(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * size + offset
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return corners.astype(np.float32), faces


def grid_with_hole(n=4):
    """An n x n grid of unit quads in z = 0 with the middle quad(s) removed."""
    vertices = np.array([(i, j, 0.0) for j in range(n + 1) for i in range(n + 1)], dtype=np.float32)
    faces = []
    for j in range(n):
        for i in range(n):
            if (i, j) in ((1, 1), (2, 1), (1, 2), (2, 2)):
                continue
            a = j * (n + 1) + i
            faces.append((a, a + 1, a + n + 2, a + n + 1))
    return vertices, faces


def fit(vertices, faces):
    return fit_solids(vertices, *fan(faces))


def test_the_cube_is_convex_with_six_planes():
    (solid,) = fit(*cube())
    assert solid.kind == CONVEX and len(solid.h) == 6
    np.testing.assert_allclose(np.abs(solid.normals).max(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(solid.h, 1.0, atol=1e-12)
    assert solid.tolerance == TOLERANCE_ULPS * EPS32 * 1.0


def test_a_grid_is_one_flat_shape_whose_outline_holds_its_hole():
    vertices, faces = grid_with_hole()
    (solid,) = fit(vertices, faces)
    assert solid.kind == FLAT and len(solid.h) == 1
    assert len(solid.outline) == 16 + 8  # the outer square's edges and the hole's
    part = world_part(solid, vertices.astype(np.float64), np.eye(4))
    solids = Solids.of([part])
    origin = np.array([(0.5, 0.5, 1.0), (2.0, 2.0, 1.0), (3.5, 2.0, -1.0)])
    direction = np.array([(0, 0, -1.0), (0, 0, -1.0), (0, 0, 1.0)])
    t = PLANES.distances(solids, 0, origin, direction, np.zeros(3), np.full(3, np.inf))
    np.testing.assert_array_equal(t, [1.0, np.inf, 1.0])


def test_coplanar_faces_merge_within_float32_rounding_only():
    """A cube's faces rotated in float32 (each coordinate rounded) stay six planes; a dent of
    100 tau is a dent."""
    vertices, faces = cube(10.0, (100.0, 0.0, 0.0))
    turn = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0]
    rounded = (vertices.astype(np.float64) @ turn.T).astype(np.float32)
    (solid,) = fit(rounded, faces)
    assert solid.kind == CONVEX and len(solid.h) == 6
    dented = rounded.copy()
    dented[0] += (100 * tolerance_of(rounded.astype(np.float64))) * (turn @ np.ones(3) / np.sqrt(3))
    with pytest.raises(NotASolid, match="not convex"):
        fit(dented, faces)


@pytest.mark.parametrize("what,build,reason", [
    ("open tube", lambda: tube(caps=False), "open"),
    ("L-shaped prism", lambda: l_prism(), "not convex"),
])
def test_meshes_that_are_neither_are_refused_with_their_reason(what, build, reason):
    with pytest.raises(NotASolid, match=reason):
        fit(*build())


def tube(sides=12, caps=True):
    angle = 2 * np.pi * np.arange(sides) / sides
    ring = np.column_stack((np.cos(angle), np.sin(angle)))
    vertices = np.vstack((np.column_stack((ring, -np.ones(sides))), np.column_stack((ring, np.ones(sides)))))
    faces = [(i, (i + 1) % sides, sides + (i + 1) % sides, sides + i) for i in range(sides)]
    if caps:
        faces += [tuple(range(sides - 1, -1, -1)), tuple(range(sides, 2 * sides))]
    return vertices.astype(np.float32), faces


def l_prism():
    outline = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
    n = len(outline)
    vertices = np.array([(x, y, z) for z in (0, 1) for x, y in outline], dtype=np.float32)
    faces = [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
    # The caps as triangles and quads that Blender would make of the L (convex pieces).
    faces += [(0, 5, 4, 3), (0, 3, 2, 1), (6, 7, 8, 9), (6, 9, 10, 11)]
    return vertices, faces


def test_a_capped_tube_is_convex_and_its_world_planes_follow_any_transform():
    vertices, faces = tube()
    (solid,) = fit(vertices, faces)
    assert solid.kind == CONVEX and len(solid.h) == 14
    matrix = np.eye(4)
    matrix[:3, :3] = np.diag([2.0, -0.5, 3.0]) @ np.linalg.qr(np.random.default_rng(2).normal(size=(3, 3)))[0]
    matrix[:3, 3] = (5.0, -3.0, 1.0)
    part = world_part(solid, vertices.astype(np.float64), matrix)
    world = vertices.astype(np.float64) @ matrix[:3, :3].T + matrix[:3, 3]
    ahead = world @ part.normals.T - part.h
    assert ahead.max() <= part.tolerance  # every vertex behind every world plane
    centre = world.mean(axis=0)
    assert (centre @ part.normals.T - part.h).max() < 0  # outward normals, mirrored or not


@pytest.mark.parametrize("reversed_faces", [range(6), [2]], ids=["inside-out", "one-face-flipped"])
def test_a_cube_with_flipped_normals_is_the_same_convex_solid(reversed_faces):
    """Blender draws and ray_casts a face whichever way it winds (a scale of -1 applied, a face
    flipped in edit mode): the cube stays the cube, its planes outward."""
    vertices, faces = cube(0.5, (2.0, 1.0, 0.0))
    faces = [tuple(reversed(f)) if k in reversed_faces else f for k, f in enumerate(faces)]
    (solid,) = fit(vertices, faces)
    (expected,) = fit(*cube(0.5, (2.0, 1.0, 0.0)))
    assert solid.kind == CONVEX and len(solid.h) == 6
    order = np.lexsort(np.round(solid.normals, 6).T), np.lexsort(np.round(expected.normals, 6).T)
    np.testing.assert_allclose(solid.normals[order[0]], expected.normals[order[1]], atol=1e-12)
    np.testing.assert_allclose(solid.h[order[0]], expected.h[order[1]], atol=1e-12)


def test_a_loose_face_of_no_area_is_left_out_not_the_whole_mesh():
    """A stray face of no area (three points on a line, as imports leave them) is no part Blender
    can draw or ray_cast: the plane beside it stays a flat shape. A mesh of such faces only is
    refused, with its reason."""
    square = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
    sliver = [(2, 0, 0), (2.5, 0, 0), (3, 0, 0)]
    (solid,) = fit(np.array(square + sliver, dtype=np.float32), [(0, 1, 2, 3), (4, 5, 6)])
    assert solid.kind == FLAT and len(solid.outline) == 4
    with pytest.raises(NotASolid, match="no area"):
        fit(np.array(sliver, dtype=np.float32), [(0, 1, 2)])


def test_coplanar_faces_that_share_an_edge_three_ways_are_one_flat_shape():
    """Three faces in one plane on one edge (two of them folded over each other, as an extrusion
    scaled back into its plane leaves them): not a closed surface, but a flat shape, covered where
    any face covers it. Off their plane the same edge is refused. Before, both were refused."""
    vertices = np.array([(0, 0, 0), (0, 1, 0), (1, 0, 0), (1, 1, 0), (-1, 0, 0), (-1, 1, 0), (0.5, 0, 0),
                         (0.5, 1, 0)], dtype=np.float32)
    faces = [(0, 2, 3, 1), (0, 1, 5, 4), (0, 6, 7, 1)]
    (solid,) = fit(vertices, faces)
    assert solid.kind == FLAT
    solids = Solids.of([world_part(solid, vertices.astype(np.float64), np.eye(4))])
    origin = np.array([(0.75, 0.5, 1.0), (0.25, 0.5, 1.0), (-0.5, 0.5, 1.0), (1.5, 0.5, 1.0)])
    t = PLANES.distances(solids, 0, origin, np.tile((0, 0, -1.0), (4, 1)), np.zeros(4), np.full(4, np.inf))
    np.testing.assert_array_equal(t, [1.0, 1.0, 1.0, np.inf])
    bent = vertices.copy()
    bent[[4, 5], 2] = 0.5
    with pytest.raises(NotASolid, match="three or more faces"):
        fit(bent, faces)
    # A face doubled on the same corners, either way round: closed, and still the one square.
    for twin in ((3, 1, 0, 2), (0, 2, 3, 1)):
        (solid,) = fit(vertices, [faces[0], twin])
        square = Solids.of([world_part(solid, vertices.astype(np.float64), np.eye(4))])
        t = PLANES.distances(square, 0, origin, np.tile((0, 0, -1.0), (4, 1)), np.zeros(4), np.full(4, np.inf))
        assert solid.kind == FLAT and np.array_equal(t, [1.0, 1.0, np.inf, np.inf])
