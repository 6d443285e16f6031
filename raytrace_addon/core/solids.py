"""Flat polygons and convex polyhedra: meshes traced face for face (FCG 4.4.2-4.4.3).

Two kinds of solid, in world space, float64:

- FLAT: faces in one plane n . x = h. A ray meets the plane at
  t = (h - n . e) / (n . d) (the plane equation), and the polygon where that
  point lies inside the mesh's own outline (core.polygons: the even-odd rule
  over the outline's edges, so holes are holes). Two-sided: the normal reported
  is the one facing the ray.
- CONVEX: a closed convex mesh, the intersection of its faces' half-spaces
  n_f . x <= h_f (core.polyhedra: the slab method generalised).

Each solid also keeps its triangles (Blender's loop triangles), which the
reference renderer tests by Cramer's rule (core.triangles), and its bounding
sphere (centre, radius), through which it joins the aggregate's culling.
In a scene, solid s is object number len(scene.shapes) + s: the spheres come
first. docs/scene.md says which meshes become solids and with what tolerance.
"""

from dataclasses import dataclass

import numpy as np

from .errors import UserError

FLAT = 0
CONVEX = 1
KIND_NAMES = {FLAT: "flat", CONVEX: "convex"}


class SolidError(UserError, ValueError):
    """Solid data that cannot be intersected."""


@dataclass(frozen=True)
class SolidPart:
    """One solid before it joins the others: planes (normals (k, 3) unit, offsets h (k,)), for a
    CONVEX solid outward and one per face; for a FLAT one its single plane and its outline's
    edges (E, 2, 3). triangles: (T, 3, 3) world-space corners. face: (k,) a mesh face each plane
    came from. tolerance: how far this surface may lie from the mesh's own triangles (world units;
    docs/scene.md). triangle_plane (T,): the plane each triangle lies on (-1: it has no area;
    None: all on plane 0); triangle_face (T,): its mesh face (per-face materials; None: all 0).
    winding (E,): a FLAT outline's edge's winding weight (oriented_outline)."""

    kind: int
    normals: np.ndarray
    h: np.ndarray
    triangles: np.ndarray
    outline: np.ndarray = None
    face: np.ndarray = None
    tolerance: float = 0.0
    triangle_plane: np.ndarray = None
    triangle_face: np.ndarray = None
    winding: np.ndarray = None


def oriented_outline(triangles, points, normal):
    """A flat shape's outline from its triangles (T, 3 vertex ids into points): (edges (E, 2) ids,
    winding (E,) ints). Each triangle of some area runs its edges counter-clockwise about the
    normal, whichever way Blender winds it; an edge's winding is how many times they run it from
    its lower id to its higher, less the other way. Inner edges (two neighbours run them both
    ways) cancel; what is left is the boundary, an edge twice where two faces overlap. A point is
    inside where the edges a ray from it crosses, each +winding going up and -winding going down,
    do not sum to 0 (polygons.inside_outline): covered by some face, as Blender draws it."""
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    corners = np.asarray(points, dtype=np.float64)[triangles]
    side = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]) @ np.asarray(normal)
    loops = triangles[side != 0]
    turned = side[side != 0] < 0
    loops[turned, 1], loops[turned, 2] = triangles[side != 0][turned, 2], triangles[side != 0][turned, 1]
    a, b = loops.ravel(), np.roll(loops, -1, axis=1).ravel()
    pairs, which = np.unique(np.column_stack((np.minimum(a, b), np.maximum(a, b))), axis=0, return_inverse=True)
    winding = np.bincount(which.ravel(), weights=np.where(a < b, 1, -1), minlength=len(pairs)).astype(np.int64)
    return pairs[winding != 0], winding[winding != 0]


def _starts(counts):
    return np.concatenate(([0], np.cumsum(counts))).astype(np.int64)


def flat_frame(normal, point):
    """(origin, u, v): 2-D coordinates in a plane through `point` with unit normal n, u and v
    unit and across n (u along the coordinate axis most across n)."""
    axis = np.zeros(3)
    axis[int(np.argmin(np.abs(normal)))] = 1.0
    u = np.cross(normal, axis)
    u /= np.linalg.norm(u)
    return np.asarray(point, dtype=np.float64), u, np.cross(normal, u)


@dataclass(frozen=True)
class Solids:
    """m solids' arrays (plain numpy, so a worker process gets them like any scene array).

    Planes of solid s: rows plane_start[s]:plane_start[s + 1] of plane_normal, plane_h and
    plane_face. A flat solid's 2-D frame: frame[s] = (origin, u, v); its outline's edges in
    those coordinates: rows edge_start[s]:edge_start[s + 1] of edges (ax, ay, bx, by), with
    their winding weights edge_winding (oriented_outline).
    Its triangles: rows triangle_start[s]:triangle_start[s + 1] of triangles (T, 3, 3), each one's
    plane (triangle_plane: a row of plane_normal, -1 for a triangle of no area) and mesh face.
    centre, radius: the bounding sphere (every triangle inside, with room for rounding).
    """

    kind: np.ndarray
    plane_normal: np.ndarray
    plane_h: np.ndarray
    plane_face: np.ndarray
    plane_start: np.ndarray
    frame: np.ndarray
    edges: np.ndarray
    edge_start: np.ndarray
    edge_winding: np.ndarray
    triangles: np.ndarray
    triangle_start: np.ndarray
    triangle_plane: np.ndarray
    triangle_face: np.ndarray
    tolerance: np.ndarray
    centre: np.ndarray
    radius: np.ndarray

    def __len__(self):
        return len(self.kind)

    @classmethod
    def empty(cls):
        return cls.of([])

    @classmethod
    def of(cls, parts):
        """The Solids of SolidParts, in their order."""
        parts = list(parts)
        for part in parts:
            _check(part)
        frames, edges = [], []
        for part in parts:
            frame, part_edges = _outline_in_frame(part)
            frames.append(frame)
            edges.append(part_edges)
        triangles = [np.asarray(p.triangles, dtype=np.float64).reshape(-1, 3, 3) for p in parts]
        centre, radius = _bounding_spheres(triangles)
        cat = lambda arrays, shape: np.concatenate(arrays) if arrays else np.zeros(shape)  # noqa: E731
        plane_start = _starts([len(p.h) for p in parts])
        triangle_plane = [np.where(plane < 0, -1, plane + first) for plane, first in
                          zip((_per_triangle(p, p.triangle_plane) for p in parts), plane_start)]
        return cls(
            kind=np.array([p.kind for p in parts], dtype=np.int8),
            plane_normal=cat([np.asarray(p.normals, dtype=np.float64).reshape(-1, 3) for p in parts], (0, 3)),
            plane_h=cat([np.asarray(p.h, dtype=np.float64).reshape(-1) for p in parts], (0,)),
            plane_face=cat([np.zeros(len(p.h), dtype=np.int64) if p.face is None
                            else np.asarray(p.face, dtype=np.int64) for p in parts], (0,)).astype(np.int64),
            plane_start=plane_start,
            frame=np.array(frames, dtype=np.float64).reshape(-1, 3, 3),
            edges=cat(edges, (0, 4)), edge_start=_starts([len(e) for e in edges]),
            edge_winding=cat([np.zeros(0, dtype=np.int64) if p.kind != FLAT
                              else np.asarray(p.winding, dtype=np.int64).reshape(-1) for p in parts], (0,)).astype(np.int64),
            triangles=cat(triangles, (0, 3, 3)), triangle_start=_starts([len(t) for t in triangles]),
            triangle_plane=cat(triangle_plane, (0,)).astype(np.int64),
            triangle_face=cat([_per_triangle(p, p.triangle_face) for p in parts], (0,)).astype(np.int64),
            tolerance=np.array([float(p.tolerance) for p in parts], dtype=np.float64),
            centre=centre, radius=radius)

    def planes(self, s):
        """(normals (k, 3), h (k,)) of solid s."""
        rows = slice(self.plane_start[s], self.plane_start[s + 1])
        return self.plane_normal[rows], self.plane_h[rows]

    def outline(self, s):
        return self.edges[self.edge_start[s]:self.edge_start[s + 1]]

    def outline_winding(self, s):
        return self.edge_winding[self.edge_start[s]:self.edge_start[s + 1]]

    def triangles_of(self, s):
        return self.triangles[self.triangle_start[s]:self.triangle_start[s + 1]]


def _per_triangle(part, values):
    """A part's per-triangle index array (zeros when not given)."""
    count = len(np.asarray(part.triangles).reshape(-1, 9))
    if values is None:
        return np.zeros(count, dtype=np.int64)
    values = np.asarray(values, dtype=np.int64).reshape(-1)
    if len(values) != count:
        raise SolidError("one plane and one face per triangle are needed")
    return values


def _check(part):
    arrays = [part.normals, part.h, part.triangles] + ([] if part.outline is None else [part.outline])
    if not all(np.isfinite(np.asarray(a, dtype=np.float64)).all() for a in arrays):
        raise SolidError("solid data are not finite")
    if part.kind not in KIND_NAMES:
        raise SolidError(f"unknown solid kind {part.kind!r}")
    if len(np.asarray(part.triangles).reshape(-1, 9)) == 0:
        raise SolidError("a solid needs at least one triangle")
    if part.kind == FLAT and (len(np.asarray(part.h).reshape(-1)) != 1 or part.outline is None or part.winding is None
                              or len(np.asarray(part.winding).reshape(-1)) != len(np.asarray(part.outline).reshape(-1, 6))):
        raise SolidError("a flat solid has one plane and an outline with a winding weight per edge")


def _outline_in_frame(part):
    """A flat part's frame (3, 3) and its outline's edges in it (E, 4); zeros and no edges for a convex one."""
    if part.kind != FLAT:
        return np.zeros((3, 3)), np.zeros((0, 4))
    normal = np.asarray(part.normals, dtype=np.float64).reshape(3)
    outline = np.asarray(part.outline, dtype=np.float64).reshape(-1, 2, 3)
    origin, u, v = flat_frame(normal, np.asarray(part.triangles, dtype=np.float64).reshape(-1, 3)[0])
    relative = outline - origin
    coordinates = np.stack((relative @ u, relative @ v), axis=-1)  # (E, 2 ends, 2)
    return np.array((origin, u, v)), coordinates.reshape(-1, 4)


# The bounding radius is widened by this much of (|centre| + radius): more than the float64 rounding
# of any exact test's hit point (a few eps of that scale), so culling by the ball drops no hit.
BOUNDING_SLACK = 1e-9


def _bounding_spheres(triangles):
    centres, radii = np.zeros((len(triangles), 3)), np.zeros(len(triangles))
    for s, corners in enumerate(triangles):
        points = corners.reshape(-1, 3)
        centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
        radius = np.sqrt(((points - centre) ** 2).sum(axis=1)).max()
        centres[s], radii[s] = centre, radius + BOUNDING_SLACK * (np.linalg.norm(centre) + radius) + 1e-300
    return centres, radii


# --- builders for scenes made without Blender (tests, the demo) ---------------


def faces_part(kind, vertices, faces, tolerance=0.0):
    """A SolidPart from vertices (n, 3) and faces (vertex index loops, counter-clockwise seen from
    outside for a convex solid), each face one plane (Newell's normal) and fanned into triangles
    (a flat part's faces all on the first one's plane).
    A flat part's outline: oriented_outline of its triangles."""
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    normals, h, fans, face_of, triangle_face = [], [], [], [], []
    for f, loop in enumerate(faces):
        points = vertices[list(loop)]
        newell = np.cross(points, np.roll(points, -1, axis=0)).sum(axis=0)
        n = newell / np.linalg.norm(newell)
        normals.append(n)
        h.append(float((points @ n).mean()))
        face_of.append(f)
        fans.extend((loop[0], loop[i], loop[i + 1]) for i in range(1, len(loop) - 1))
        triangle_face.extend([f] * (len(loop) - 2))
    triangle_face = np.array(triangle_face, dtype=np.int64)
    triangles = vertices[np.array(fans, dtype=np.int64)]
    if kind == FLAT:
        outline, winding = oriented_outline(fans, vertices, normals[0])
        return SolidPart(FLAT, normals[:1], h[:1], triangles, vertices[outline], None, tolerance,
                         np.zeros_like(triangle_face), triangle_face, winding)
    return SolidPart(CONVEX, np.array(normals), np.array(h), triangles, None, np.array(face_of), tolerance,
                     triangle_face, triangle_face)


def box_part(centre, half_extents, rotation=None):
    """A convex box (Blender's Cube is box_part((0, 0, 0), (1, 1, 1)))."""
    x, y, z = np.asarray(half_extents, dtype=np.float64)
    corners = np.array([(sx * x, sy * y, sz * z) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    turn = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    vertices = corners @ turn.T + np.asarray(centre, dtype=np.float64)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return faces_part(CONVEX, vertices, faces)


def prism_part(sides, radius, depth, centre=(0.0, 0.0, 0.0)):
    """A convex prism about the z axis (Blender's Cylinder of `sides` vertices, capped)."""
    angle = 2.0 * np.pi * np.arange(sides) / sides
    ring = np.column_stack((radius * np.cos(angle), radius * np.sin(angle)))
    low = np.column_stack((ring, np.full(sides, -0.5 * depth)))
    high = np.column_stack((ring, np.full(sides, 0.5 * depth)))
    vertices = np.vstack((low, high)) + np.asarray(centre, dtype=np.float64)
    faces = [(i, (i + 1) % sides, sides + (i + 1) % sides, sides + i) for i in range(sides)]
    faces += [tuple(range(sides - 1, -1, -1)), tuple(range(sides, 2 * sides))]
    return faces_part(CONVEX, vertices, faces)


def rectangle_part(centre, half_u, half_v):
    """A flat rectangle centre +- half_u +- half_v (a ground plane: half_u, half_v along x and y)."""
    c, a, b = (np.asarray(x, dtype=np.float64) for x in (centre, half_u, half_v))
    return faces_part(FLAT, [c - a - b, c + a - b, c + a + b, c - a + b], [(0, 1, 2, 3)])
