"""Per-face materials on flat and convex solids (core.solid_materials): each hit wears the material
of the mesh face it lies on.

The truth is the reference's: the triangle Cramer's rule finds (core.triangles) and that triangle's
mesh face. Our lookup works from the hit point alone (its plane, then the material regions of that
plane). The two can differ only for a hit within float64 rounding of an edge between faces of
different materials (a few ulps of the scene's size, 1e-15 of it); rays drawn at random meet such a
band with probability about 1e-13 each, so on these rays they agree exactly.
"""

import numpy as np

from raytrace_addon.core import Settings, render
from raytrace_addon.core.aggregate import Aggregate
from raytrace_addon.core.camera import pixel_rays
from raytrace_addon.core.demo import demo_camera
from raytrace_addon.core.face_materials import FaceMaterials, hit_material_rows
from raytrace_addon.core.integrator import secondary_rays
from raytrace_addon.core.rays import Rays
from raytrace_addon.core.reference import EveryShape, reference_render
from raytrace_addon.core.scene import SceneData
from raytrace_addon.core.shading import Lights, Materials
from raytrace_addon.core.solid_materials import solid_face_materials
from raytrace_addon.core.solids import CONVEX, FLAT, SolidPart, Solids, box_part, faces_part
from raytrace_addon.core.spheres import ROBUST_ROOTS, Shapes
from raytrace_addon.core.triangles import triangle_hits

COLOURS = [(0.9, 0.1, 0.1), (0.1, 0.8, 0.1), (0.1, 0.2, 0.9)]


def merged(part):
    """The part with its coplanar faces' planes merged into one (as the Blender side merges a mesh's
    coplanar triangles), triangles of no area on no plane."""
    key = np.round(np.column_stack((part.normals, part.h)), 12)
    planes, first, plane_of = np.unique(key, axis=0, return_index=True, return_inverse=True)
    plane_of = plane_of.reshape(-1)
    corners = np.asarray(part.triangles)
    area = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    triangle_plane = np.where(area > 1e-12, plane_of[part.triangle_plane], -1)
    return SolidPart(part.kind, np.asarray(part.normals)[first], np.asarray(part.h)[first], corners, part.outline,
                     np.asarray(part.face)[first], part.tolerance, triangle_plane, part.triangle_face, part.winding)


def split_box():
    """A box whose top (z = 1) is two faces and whose front (y = -1) is four: both faces merged into
    one plane each, whose faces wear different materials."""
    v = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1),
         (0, -1, 1), (0, 1, 1), (0, -1, -1), (-1, -1, 0), (1, -1, 0), (0, -1, 0)]
    faces = [(0, 3, 2, 1, 10), (4, 8, 9, 7), (8, 5, 6, 9),  # bottom; the top's two halves
             (0, 10, 13, 11), (10, 1, 12, 13), (11, 13, 8, 4), (13, 12, 5, 8),  # the front's four quarters
             (1, 2, 6, 5, 12), (2, 3, 7, 6, 9), (3, 0, 11, 4, 7)]  # right, back, left
    return merged(faces_part(CONVEX, v, faces)), [0, 1, 2, 0, 1, 2, 0, 1, 1, 2]


def checker_grid():
    """A flat 3 x 3 grid of unit squares at z = 0.5 without its middle square (a hole), in a checker of
    two materials, and a third on one corner square."""
    v = [(x, y, 0.5) for y in range(4) for x in range(4)]
    faces, rows = [], []
    for j in range(3):
        for i in range(3):
            if (i, j) != (1, 1):
                faces.append((4 * j + i, 4 * j + i + 1, 4 * j + i + 5, 4 * j + i + 4))
                rows.append(2 if (i, j) == (2, 2) else (i + j) % 2)
    return faces_part(FLAT, np.array(v, dtype=float) - (1.5, 1.5, 0), faces), rows


def scene_of(parts_and_rows, spheres=((0.0, 3.5, 0.6), 0.6), mirror=True):
    """Spheres (one, a mirror) and the solids, each solid's own material its first face's, with
    face materials from the rows given (None: one material)."""
    solids = Solids.of([part for part, _ in parts_and_rows])
    shapes = Shapes.spheres([spheres[0]], [spheres[1]])
    n = len(shapes) + len(solids)
    km = np.zeros((n, 3))
    km[0] = 0.8 if mirror else 0.0
    own = [COLOURS[0]] + [COLOURS[rows[0]] if rows is not None else COLOURS[0] for _, rows in parts_and_rows]
    materials = Materials(kd=own, ks=np.full((n, 3), 0.2), km=km)
    faces = FaceMaterials(np.zeros(0), [0], np.zeros((0, 3)), np.zeros(0), np.zeros(0), Materials(kd=COLOURS, ks=np.full((3, 3), 0.2)),
                          solid_face_materials(solids, len(shapes), [rows for _, rows in parts_and_rows]))
    lights = Lights.from_list([{"kind": "SUN", "P": (1.0, 1.0, 1.0), "direction": (-0.3, 0.4, -0.8)}])
    return SceneData(shapes, materials, lights, ambient=(0.2, 0.2, 0.2), background=(0.1, 0.1, 0.1),
                     solids=solids, face_materials=faces)


def true_rows(scene, hit, origin, direction, face_rows):
    """Each solid hit's material row by the reference's own triangle and its mesh face."""
    rows = np.full(len(hit), -1)
    n = len(scene.shapes)
    for s in range(len(scene.solids)):
        on = np.flatnonzero(hit.object_index == n + s)
        t = hit.distance[on]
        _, which = triangle_hits(scene.solids.triangles_of(s), origin[on], direction[on], t, t)
        face = scene.solids.triangle_face[scene.solids.triangle_start[s] + which]
        rows[on] = scene.n_objects + np.asarray(face_rows[s])[face]
    return rows


def test_each_hit_wears_the_material_of_the_face_it_lies_on():
    (box, box_rows), (grid, grid_rows) = split_box(), checker_grid()
    box = SolidPart(box.kind, box.normals, box.h + np.asarray(box.normals) @ (3.0, 0, 1.0), np.asarray(box.triangles)
                    + (3.0, 0, 1.0), None, box.face, 0.0, box.triangle_plane, box.triangle_face)
    scene = scene_of([(box, box_rows), (grid, grid_rows)])
    rng = np.random.default_rng(23)
    n = 20000
    target = np.where(rng.random((n, 1)) < 0.5, (3.0, 0.0, 1.0), (0.0, 0.0, 0.5)) + rng.uniform(-1.6, 1.6, (n, 3))
    origin = rng.uniform(-6, 6, (n, 3)) + (0, 0, 3)
    direction = (target - origin) / np.linalg.norm(target - origin, axis=1)[:, None]
    rays = Rays(origin, direction, np.zeros(n), np.full(n, np.inf))
    hit = Aggregate(scene.shapes, solids=scene.solids, shadow_casters=scene.casts_shadow).nearest_hit(rays)
    reference = EveryShape(scene, ROBUST_ROOTS, np.float64).nearest_hit(rays)
    np.testing.assert_array_equal(hit.object_index, reference.object_index)
    on_solid = np.flatnonzero(hit.object_index >= 1)
    rows = hit_material_rows(scene, hit.object_index, hit.position)
    expected = true_rows(scene, reference, origin, direction, [box_rows, grid_rows])
    np.testing.assert_array_equal(rows[on_solid], expected[on_solid])
    # Every material on each solid, and rays through the grid's hole pass it.
    for k in (1, 2):
        assert set(np.unique(rows[hit.object_index == k])) == {3, 4, 5}
    # Rays leaving those hits (the integrator's secondary rays) meet faces the same way.
    bounce = rng.normal(size=(len(on_solid), 3))
    bounce /= np.linalg.norm(bounce, axis=1)[:, None]
    surface, skip = secondary_rays(hit.position[on_solid], bounce, hit.normal[on_solid], hit.object_index[on_solid],
                                   np.inf, np.float64)
    again = Aggregate(scene.shapes, solids=scene.solids, shadow_casters=scene.casts_shadow).nearest_hit(surface, skip)
    again_on = np.flatnonzero(again.object_index >= 1)
    assert len(again_on) > 500
    reference = EveryShape(scene, ROBUST_ROOTS, np.float64).nearest_hit(surface, skip)
    expected = true_rows(scene, reference, np.asarray(surface.origin), np.asarray(surface.direction),
                         [box_rows, grid_rows])
    np.testing.assert_array_equal(hit_material_rows(scene, again.object_index, again.position)[again_on],
                                  expected[again_on])


def test_pixels_seen_directly_in_shadow_and_in_a_mirror_wear_their_face():
    """Each pixel of the image with per-face materials is the pixel of the image with the box in one
    of its materials throughout (exactly: the same arithmetic), and where the box is hit directly
    the one of the face the reference's triangle names; the renderer draws what the reference draws."""
    box, rows = split_box()
    camera = demo_camera(96, 54)
    scene = scene_of([(box, rows)], spheres=((1.9, 1.2, 0.3), 0.7))
    settings = Settings(processes=False)
    result = render(camera, scene, settings, outputs=("object_index",))
    np.testing.assert_allclose(result.rgba[..., :3], reference_render(camera, scene, settings), rtol=2.0 ** -22,
                               atol=1e-7)
    np.testing.assert_array_equal(render(camera, scene, Settings(processes=True)).rgba, result.rgba)  # the pool's
    alone = [render(camera, scene_of([(box, [m] * len(rows))], spheres=((1.9, 1.2, 0.3), 0.7)), settings).rgba
             for m in range(3)]
    equal = np.array([(result.rgba == a).all(axis=-1) for a in alone])  # (3, ny, nx)
    assert equal.any(axis=0).all()
    pixel = pixel_rays(camera, 0, camera.nx, 0, camera.ny, 1)
    hit = EveryShape(scene, ROBUST_ROOTS, np.float64).nearest_hit(pixel)
    expected = true_rows(scene, hit, np.broadcast_to(np.asarray(pixel.origin), (len(pixel), 3)),
                         np.asarray(pixel.direction), [rows]) - scene.n_objects
    direct = np.flatnonzero(hit.object_index == 1)
    assert {0, 1, 2} <= set(expected[direct])
    wears = equal.reshape(3, -1)[:, direct]
    assert wears[expected[direct], np.arange(len(direct))].all()
    mirror = (result.object_index.ravel() == 0) & ~equal.reshape(3, -1).all(axis=0)
    assert mirror.sum() > 20  # the box's faces seen in the mirror differ by material


def test_one_material_solids_keep_their_rows():
    box, rows = split_box()
    scene = scene_of([(box, [1] * len(rows))])
    assert scene.face_materials.empty
    index = np.array([0, 1, -1])
    assert hit_material_rows(scene, index, np.zeros((3, 3))) is index


def test_faces_that_overlap_wear_their_material_in_the_overlap():
    """Two connected squares of one material that overlap (one turned about their shared corner, as
    a face duplicated and turned), beside a square of another material in their plane: hits in the
    overlap wear the first material. By the even-odd rule the overlap was outside the first
    material's region and wore the plane's last material."""
    c, s = np.cos(0.5), np.sin(0.5)
    vertices = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (c, s, 0), (c - s, s + c, 0), (-s, c, 0),
                (3, 0, 0), (4, 0, 0), (4, 1, 0), (3, 1, 0)]
    part = faces_part(FLAT, vertices, [(0, 1, 2, 3), (0, 4, 5, 6), (7, 8, 9, 10)])
    scene = scene_of([(part, [0, 0, 1])], mirror=False)
    grid = np.array([(0.1 + 0.1 * i, 0.55 + 0.1 * j) for i in range(4) for j in range(4)])
    points = np.column_stack((grid, np.zeros(len(grid))))
    origin = points + (0.0, 0.0, 2.0)
    direction = np.tile((0.0, 0.0, -1.0), (len(points), 1))
    hit = Aggregate(scene.shapes, solids=scene.solids).nearest_hit(Rays(origin, direction, np.zeros(len(points)),
                                                                        np.full(len(points), np.inf)))
    assert (hit.object_index == 1).all()
    np.testing.assert_array_equal(hit_material_rows(scene, hit.object_index, hit.position), scene.n_objects + 0)
