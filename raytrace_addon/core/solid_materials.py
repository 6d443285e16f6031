"""The material of a hit on a flat or convex solid whose faces wear more than one: the material of
the face the hit lies on, as Cycles shows the mesh and ray_cast names its face.

A hit lies on one of the solid's planes: a flat solid has one; on a convex solid it is the plane the
point is nearest, the largest n_f . p - h_f (0 on its own plane, below 0 on every other away from
an edge, where either face is the mesh's within rounding). A plane whose triangles all wear one
material gives that material. On a plane whose triangles wear several, each material's region is
the triangles wearing it, and its outline is the edges their boundary runs (an edge between two
of its triangles is inside), with their winding; the hit lies in a region when it is inside that
outline by the nonzero winding rule in the plane's 2-D frame (core.polygons.inside_outline, as a
flat solid's own outline: faces that overlap cover their overlap). The regions of a plane are tried in order; a hit in none (on a boundary, by rounding)
wears the plane's last material.
"""

from dataclasses import dataclass

import numpy as np

from . import vectors
from .polygons import frame_coordinates, inside_outline
from .solids import FLAT, flat_frame


@dataclass
class SolidFaceMaterials:
    """Per-face materials of the solids (objects) whose faces wear more than one.

    objects (q,): their object rows (number of spheres + s); their planes: rows
    plane_start[i]:plane_start[i + 1] of plane_row, the material row of each plane (of a plane of
    several materials, its last region's). region_plane (R,): the row of plane_row a region lies
    on, region_row its material row, region_frame (R, 3, 3) the plane's frame (origin, u, v); its
    outline: rows edge_start[r]:edge_start[r + 1] of edges (ax, ay, bx, by) in that frame, and of
    edge_winding their winding weights (solids.oriented_outline's).
    Material rows are rows of FaceMaterials.materials.
    """

    objects: np.ndarray
    plane_start: np.ndarray
    plane_row: np.ndarray
    region_plane: np.ndarray
    region_row: np.ndarray
    region_frame: np.ndarray
    edge_start: np.ndarray
    edges: np.ndarray
    edge_winding: np.ndarray

    def __len__(self):
        return len(self.objects)


def solid_face_materials(solids, first_index, face_rows):
    """SolidFaceMaterials of the solids whose faces wear more than one material: face_rows[s] is
    solid s's material row of each mesh face (None: one material), first_index its object number
    less s (the number of spheres)."""
    objects, plane_start, plane_row, regions = [], [0], [], []
    for s, rows in enumerate(face_rows):
        if rows is None:
            continue
        triangles = slice(solids.triangle_start[s], solids.triangle_start[s + 1])
        worn = np.asarray(rows, dtype=np.int64)[solids.triangle_face[triangles]]
        planes = solids.triangle_plane[triangles]
        if len(np.unique(worn[planes >= 0])) < 2:
            continue
        objects.append(first_index + s)
        first_plane = solids.plane_start[s]
        for plane in range(first_plane, solids.plane_start[s + 1]):
            on = np.flatnonzero(planes == plane)
            materials = np.unique(worn[on])
            plane_row.append(int(materials[-1]) if len(materials) else int(worn[0]))
            if len(materials) > 1:
                frame = _plane_frame(solids, s, plane, solids.triangles[triangles][on[0], 0])
                corners = solids.triangles[triangles][on]
                regions.extend((len(plane_row) - 1, int(row), frame, _region_outline(corners[worn[on] == row], frame))
                               for row in materials[:-1])
        plane_start.append(len(plane_row))
    edges = [outline for _, _, _, (outline, _) in regions]
    return SolidFaceMaterials(
        np.array(objects, dtype=np.int64), np.array(plane_start, dtype=np.int64),
        np.array(plane_row, dtype=np.int64), np.array([r[0] for r in regions], dtype=np.int64),
        np.array([r[1] for r in regions], dtype=np.int64), np.array([r[2] for r in regions]).reshape(-1, 3, 3),
        np.concatenate(([0], np.cumsum([len(e) for e in edges]))).astype(np.int64),
        np.concatenate(edges) if edges else np.zeros((0, 4)),
        np.concatenate([winding for _, _, _, (_, winding) in regions]).astype(np.int64) if regions
        else np.zeros(0, dtype=np.int64))


def _plane_frame(solids, s, plane, point):
    """The 2-D frame of a plane: a flat solid's own, else one through a corner on it."""
    if solids.kind[s] == FLAT:
        return solids.frame[s]
    return np.array(flat_frame(solids.plane_normal[plane], point))


def _region_outline(corners, frame):
    """The outline (E, 4) in the frame of triangles (t, 3, 3) and its winding (E,): each triangle of
    some area run counter-clockwise about the frame's normal, each edge counted +1 from its
    lexically lower end to the other and -1 back (ends matched by their coordinates, so a vertex
    split in two is still one point); the edges whose counts do not cancel."""
    normal = np.cross(frame[1], frame[2])
    side = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]) @ normal
    corners = corners[side != 0]
    corners = np.where((side[side != 0] < 0)[:, None, None], corners[:, [0, 2, 1]], corners)
    ends = np.stack((corners, np.roll(corners, -1, axis=1)), axis=2).reshape(-1, 2, 3)
    first_is_lower = _lexically_lower(ends[:, 0], ends[:, 1])
    ordered = np.where(first_is_lower[:, None, None], ends, ends[:, ::-1])
    unique, inverse = np.unique(ordered.reshape(-1, 6), axis=0, return_inverse=True)
    winding = np.bincount(inverse.reshape(-1), weights=np.where(first_is_lower, 1, -1), minlength=len(unique))
    kept = unique[winding != 0].reshape(-1, 2, 3)
    x, y = frame_coordinates(frame, kept.reshape(-1, 3))
    return np.column_stack((x, y)).reshape(-1, 4), winding[winding != 0].astype(np.int64)


def _lexically_lower(a, b):
    """Per row, whether point a comes before point b in (x, y, z) order."""
    lower = np.zeros(len(a), dtype=bool)
    decided = np.zeros(len(a), dtype=bool)
    for axis in range(3):
        differ = ~decided & (a[:, axis] != b[:, axis])
        lower[differ] = a[differ, axis] < b[differ, axis]
        decided |= differ
    return lower


def solid_hit_rows(faces, solids, n_spheres, object_index, position, rows, offset):
    """Into rows (each hit's material row, in place) the row of every hit on one of faces' solids:
    offset (the rows before the faces' own materials) plus the material of its plane, or of the
    region of that plane it lies in."""
    for i, obj in enumerate(faces.objects):
        on = np.flatnonzero(object_index == obj)
        if not len(on):
            continue
        s = obj - n_spheres
        points = vectors.rows(position, on)
        first, last = solids.plane_start[s], solids.plane_start[s + 1]
        if solids.kind[s] == FLAT:
            plane = np.full(len(on), first)
        else:
            normals, h = solids.plane_normal[first:last], solids.plane_h[first:last]
            plane = first + np.argmax(points @ normals.T - h, axis=1)
        own = faces.plane_start[i] + (plane - first)
        worn = faces.plane_row[own]
        undecided = np.ones(len(on), dtype=bool)
        for r in np.flatnonzero((faces.region_plane >= faces.plane_start[i])
                                & (faces.region_plane < faces.plane_start[i + 1])):
            mine = np.flatnonzero(undecided & (own == faces.region_plane[r]))
            edges = slice(faces.edge_start[r], faces.edge_start[r + 1])
            inside = mine[inside_outline(faces.edges[edges], *frame_coordinates(faces.region_frame[r], points[mine]),
                                         faces.edge_winding[edges])]
            worn[inside] = faces.region_row[r]
            undecided[inside] = False
        rows[on] = offset + worn
    return rows
