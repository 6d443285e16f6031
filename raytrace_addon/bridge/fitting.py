"""Which meshes are spheres, and their exact shape (bpy-free).

The scene reader hands over plain arrays of an evaluated mesh: vertex positions,
each face corner's vertex, each face's corner count (and Blender's own
triangles when a face has more than four corners). fit_mesh cuts the mesh into
connected parts, decides for each whether it is a sphere (raising NotASphere
with a reason a user understands when one is not) and fits the sphere the user
made. docs/scene.md states the rule and the reason for each threshold.

The rule (fit_part):
1. at least 12 vertices (the icosahedron is the smallest sphere approximation);
2. closed: every edge of its faces belongs to exactly two faces;
3. all vertices at one distance from one centre, to 1e-4 of the radius;
4. the centre inside every face's plane, each plane at least 0.75 r away.
   Every cylinder, prism, cone and frustum inscribed in a sphere has a face at
   most r / sqrt(2) = 0.7071 r from the centre, whatever its vertex count and
   proportions; Blender's coarsest ico sphere (1 subdivision, the icosahedron)
   keeps 0.7947 r and its coarsest UV sphere of 8 x 4 keeps 0.8629 r.

The radius is the intended one, not the circumscribed one: the vertices that
Blender places without accumulated rotations (a UV sphere's two poles, an ico
sphere's twelve icosahedron corners: in both, the vertices of the rarest face
count) carry it, measured to 8e-8 of the typed radius (docs/scene.md).
"""

from dataclasses import dataclass

import numpy as np

from ..core.errors import UserError

# The fewest vertices of a sphere approximation: the icosahedron (Blender's ico
# sphere at 1 subdivision).
MIN_SPHERE_VERTICES = 12
# Faces must keep at least this fraction of the radius from the centre (d_min).
# Any cylinder, prism, cone or frustum has d_min <= 1/sqrt(2) = 0.7071; the
# icosahedron has 0.7947, Blender's UV sphere of 8 x 4 0.8629: 0.75 lies between.
MIN_INNER_RADIUS_FRACTION = 0.75
# The largest face distance a cylinder, prism, cone or frustum can keep (over the radius).
PRISM_BOUND = 1.0 / np.sqrt(2.0)
# Vertices count as equidistant when their distances from the fitted centre
# vary by at most this times (r + |centre|). Blender's UV spheres reach 1.7e-6,
# its ico sphere at 1 subdivision 1.1e-5 (a 5-digit vertex table); 1e-4 r is
# below a pixel for any sphere less than 10,000 pixels across.
SPHERE_SPREAD_TOLERANCE = 1e-4
# The mean of the radius-carrying vertices replaces the least-squares centre when
# they agree to this (of r): the poles and the icosahedron's corners are symmetric
# about the centre Blender built around, while the least-squares centre of a UV
# sphere's float32 vertices wanders by up to 4.1e-7 r (measured, 8 x 4 to 256 x 128).
SYMMETRIC_CENTRE_TOLERANCE = 1e-5


class NotASphere(UserError):
    """A mesh (or one of its parts) that is not a sphere; str() is the reason, for the user."""


@dataclass(frozen=True)
class SphereFit:
    """A mesh part recognised as a sphere, in the mesh's own coordinates.

    inner_radius_fraction: d_min, the nearest face plane over the radius (the
    part holds the ball d_min r). outer_radius_fraction: the farthest vertex over
    the radius (>= 1 by Blender's float32 vertex noise, at most 1 + 1e-4).
    faces: the indices of the mesh's faces that make this part.
    """

    centre: np.ndarray
    radius: float
    inner_radius_fraction: float
    outer_radius_fraction: float
    material_index: int
    faces: np.ndarray


@dataclass
class MeshArrays:
    """What fit_mesh reads of a mesh: positions (n, 3), corner_vert (corners,),
    face_sizes (faces,), and optionally Blender's triangles (t, 3) with their
    faces (t,) (needed when a face has more than four corners) and each face's
    material index (None: all 0)."""

    positions: np.ndarray
    corner_vert: np.ndarray
    face_sizes: np.ndarray
    triangles: np.ndarray = None
    triangle_faces: np.ndarray = None
    face_material: np.ndarray = None


def lowest_neighbours_at(edges):
    """label -> each vertex's smallest label over itself and its neighbours: np.minimum.at over both
    ends of every edge."""
    a, b = edges[:, 0], edges[:, 1]

    def lowest(label):
        low = np.minimum(label[a], label[b])
        new = label.copy()
        np.minimum.at(new, a, low)
        np.minimum.at(new, b, low)
        return new
    return lowest


def stable_order(ids, n):
    """np.argsort(ids, kind="stable") of vertex ids in [0, n): as uint16 where they fit, which numpy sorts
    by radix in linear time (7.6 us for a 32 x 16 UV sphere's 1,984 corners, 25-28 us as int64, numpy
    1.24 and 1.26)."""
    return np.argsort(ids.astype(np.uint16) if n <= 1 << 16 else ids, kind="stable")


def lowest_neighbours_sorted(edges):
    """lowest_neighbours_at's answer as a minimum over runs of the edge ends, sorted once by vertex."""
    ends = edges.T.ravel()
    order = stable_order(ends, int(ends.max()) + 1)
    other = np.concatenate((edges[:, 1], edges[:, 0]))[order]
    ends = ends[order]
    starts = np.flatnonzero(np.concatenate(([True], ends[1:] != ends[:-1])))
    touched = ends[starts]

    def lowest(label):
        new = label.copy()
        new[touched] = np.minimum(label[touched], np.minimum.reduceat(label[other], starts))
        return new
    return lowest


# np.minimum.at is fast from numpy 1.25: on a 32 x 16 UV sphere's connectivity it took 0.15 ms in
# numpy 1.26 (the sorted runs 0.25 ms) and 1.7 ms in 1.24, Blender 3.4's (the sorted runs 0.28 ms;
# 500 such meshes: 54 of 165 ms of fitting there).
LOWEST_NEIGHBOURS = (lowest_neighbours_at if np.lib.NumpyVersion(np.__version__) >= "1.25.0"
                     else lowest_neighbours_sorted)


def connected_parts(n_vertices, edges, lowest_neighbours=None):
    """Label of each vertex's connected part (the smallest vertex index in it).

    lowest_neighbours: how a round takes each vertex's smallest label over its edges
    (LOWEST_NEIGHBOURS, the faster in this numpy; tests pass each).
    """
    label = np.arange(n_vertices)
    if len(edges) == 0:
        return label
    lowest = (lowest_neighbours or LOWEST_NEIGHBOURS)(edges)
    while True:
        new = lowest(label)
        new = new[new]  # pointer jumping: labels converge in O(log diameter) rounds
        if (new == label).all():
            return label
        label = new


@dataclass
class Part:
    """One connected part of a mesh: its vertices and faces (mesh ids), whether it is closed, and in
    part-local vertex ids (rows of part.vertex_ids) what a fit reads: the radius-carrying vertices, the
    triangles of its faces' planes and its quads' planarity checks.

    Each index array is contiguous: numpy gathers through a strided index array (a column of a
    (t, 3) array) 3 times slower (0.13 ms against 0.046 ms for 16 UV spheres' corners).
    """

    vertex_ids: np.ndarray
    faces: np.ndarray
    closed: bool
    carriers: np.ndarray  # the vertices of the rarest face count (fit_positions)
    corners: np.ndarray  # (3, t): corner k of every triangle
    quad_rows: np.ndarray  # (q,): the triangle (column of corners) of each quad, its first three corners
    quad_fourth: np.ndarray  # (q,): each quad's fourth corner


@dataclass
class Topology:
    """What a mesh's connectivity alone decides: faces, corners, parts, triangles.

    Meshes that share it (the same corner_vert and face sizes: copies of one
    primitive, instances, an animation's frames) share one Topology.
    """

    n_vertices: int
    face_start: np.ndarray
    face_of_corner: np.ndarray
    next_corner: np.ndarray
    corner_vert: np.ndarray
    part_of_vertex: np.ndarray
    parts: list  # of Part


def topology(arrays):
    """Topology of MeshArrays (positions are not looked at)."""
    sizes = np.asarray(arrays.face_sizes, dtype=np.int64)
    corner_vert = np.asarray(arrays.corner_vert, dtype=np.int64)
    n = len(arrays.positions)
    face_start = np.concatenate(([0], np.cumsum(sizes)[:-1])) if len(sizes) else np.zeros(0, dtype=np.int64)
    face_of_corner = np.repeat(np.arange(len(sizes)), sizes)
    corner = np.arange(len(corner_vert))
    last = face_start + sizes - 1
    next_corner = corner + 1
    if len(sizes):
        next_corner[last] = face_start
    # Every face ties its corners' vertices together.
    edges = np.column_stack((corner_vert, corner_vert[face_start[face_of_corner]])) if len(corner_vert) else \
        np.zeros((0, 2), dtype=np.int64)
    label = connected_parts(n, edges)
    triangles, triangle_faces, quad_check = _triangles(arrays, sizes, face_start, corner_vert)
    face_part = label[corner_vert[face_start]] if len(sizes) else np.zeros(0, dtype=np.int64)
    # Each side of a face, as an undirected edge: a closed surface has each exactly twice.
    a, b = corner_vert, corner_vert[next_corner]
    edge_key = np.minimum(a, b) * n + np.maximum(a, b)
    valence = np.bincount(corner_vert, minlength=n)
    parts = []
    for part in np.unique(face_part):
        faces = np.flatnonzero(face_part == part)
        vertex_ids = np.flatnonzero(label == part)
        in_part = face_part[face_of_corner] == part
        _, counts = np.unique(edge_key[in_part], return_counts=True)
        closed = bool(len(counts)) and bool((counts == 2).all())
        mine = face_part[triangle_faces] == part
        # A quad's check: (its row among this part's triangles, its fourth corner).
        row = np.cumsum(mine) - 1
        checks = quad_check[mine[quad_check[:, 0]]] if len(quad_check) else quad_check
        local = np.full(n, -1)
        local[vertex_ids] = np.arange(len(vertex_ids))
        part_valence = valence[vertex_ids]
        # The radius-carrying vertices: those of the rarest face count (a UV sphere's
        # poles, an ico sphere's 12 corners; ties: the larger face count).
        values, how_many = np.unique(part_valence, return_counts=True)
        carriers = np.flatnonzero(part_valence == values[np.flatnonzero(how_many == how_many.min())[-1]])
        parts.append(Part(
            vertex_ids, faces, closed, carriers, np.ascontiguousarray(local[triangles[mine]].T),
            row[checks[:, 0]] if len(checks) else np.zeros(0, dtype=np.int64),
            local[checks[:, 1]] if len(checks) else np.zeros(0, dtype=np.int64)))
    return Topology(n, face_start, face_of_corner, next_corner, corner_vert, label, parts)


def _triangles(arrays, sizes, face_start, corner_vert):
    """Triangles whose planes are the faces' planes: (t, 3) vertex ids, their faces, and each quad's
    check (q, 2): its row in the triangles and its fourth corner.

    A triangle is itself; a quad (0, 1, 2, 3) gives (0, 1, 2), and its fourth
    corner is checked against that plane: if it lies off it, the quad's other
    triangles (0, 2, 3), (0, 1, 3) and (1, 2, 3) count too (OTHER_SPLITS), so that
    whichever way Blender splits it, its planes are counted. Faces of more corners
    use Blender's own triangles (MeshArrays.triangles).
    """
    if len(sizes) and sizes.max() > 4:
        if arrays.triangles is None:
            raise ValueError("a face has more than four corners: pass Blender's triangles")
        triangles = np.asarray(arrays.triangles, dtype=np.int64)
        return triangles, np.asarray(arrays.triangle_faces, dtype=np.int64), np.zeros((0, 2), dtype=np.int64)
    faces = np.flatnonzero((sizes == 3) | (sizes == 4))
    corners = lambda which, offsets: corner_vert[face_start[which][:, None] + np.array(offsets)]  # noqa: E731
    triangles = corners(faces, (0, 1, 2)).reshape(-1, 3)
    quads = np.flatnonzero(sizes[faces] == 4)  # rows of `triangles` that are quads
    fourth = corner_vert[face_start[faces[quads]] + 3]
    return triangles, faces, np.column_stack((quads, fourth)) if len(quads) else np.zeros((0, 2), dtype=np.int64)


# A quad whose fourth corner lies off the plane of its first three by more than
# this (of r) has its other triangulations counted too (Blender's float32 UV
# spheres: below 3e-7).
NON_PLANAR_TOLERANCE = 1e-6
# A quad (0, 1, 2, 3)'s triangles other than (0, 1, 2).
OTHER_SPLITS = np.array([(0, 2, 3), (0, 1, 3), (1, 2, 3)])


def _planes(a, b, c):
    """Of triangles with corners a, b and c (each (3, ...): x, y and z about the fitted centre): each
    triangle's plane's signed distance from the centre, its normal (3, ...) and that normal's length.

    The normal is (b - a) x (c - a), not normalised; the distance is nan where a
    triangle has no area, so no plane.
    """
    u, v = b - a, c - a
    normal = np.empty_like(u)
    for axis, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):  # (u x v)[axis] = u_i v_j - u_j v_i
        np.multiply(u[i], v[j], out=normal[axis])
        normal[axis] -= u[j] * v[i]
    length = np.sqrt(np.einsum("i...,i...->...", normal, normal))
    with np.errstate(invalid="ignore", divide="ignore"):
        signed = np.einsum("i...,i...->...", normal, a) / length
    return signed, normal, length


# Meshes whose plane arrays hold about this many triangles are fitted in one block: 16,384 float64s
# (128 KiB) an array keep a block's two dozen temporaries in the 2 MiB L2 cache of a core. Fitting
# 500 UV spheres of 32 x 16 in blocks of 32 meshes instead of all at once took a third of the time for
# the planes (measured, bpy 5.0.1 and Blender 3.4's numpy 1.24); the fits do not depend on the blocks.
BLOCK_TRIANGLES = 16_384


@dataclass
class PartStack:
    """The index arrays of parts of as many vertices, triangles, quads and radius carriers, stacked (one
    row a part), so that the parts of meshes of different topologies are fitted in one pass (Blender 3.4
    orders the faces of its UV spheres differently for different radii: 500 radii made 37 topologies,
    each fitted apart before)."""

    carriers: np.ndarray  # (R, c)
    corners: np.ndarray  # (3, R, t)
    quad_rows: np.ndarray  # (R, q)
    quad_fourth: np.ndarray  # (R, q)

    @classmethod
    def of(cls, parts):
        return cls(np.stack([part.carriers for part in parts]), np.stack([part.corners for part in parts], axis=1),
                   np.stack([part.quad_rows for part in parts]), np.stack([part.quad_fourth for part in parts]))


def part_shape(part):
    """Parts of equal shapes stack into one PartStack."""
    return len(part.vertex_ids), part.corners.shape[1], len(part.quad_rows), len(part.carriers)


def fit_positions(vertices, parts, part_of_row):
    """The spheres of m parts' positions, fitted in blocks of rows (BLOCK_TRIANGLES).

    vertices: (m, n, 3), each row the positions of one part's vertices (Part.vertex_ids, in that order);
    parts: the PartStack of the parts; part_of_row: (m,) each row's part (a row of the stack).
    Returns (centre (m, 3), radius (m,), inner (m,), outer (m,), spread (m,), inside (m,) bool).
    """
    block = max(1, BLOCK_TRIANGLES // max(1, parts.corners.shape[2]))
    blocks = [_fit_block(vertices[start:start + block], parts, part_of_row[start:start + block])
              for start in range(0, len(vertices), block)]
    return tuple(np.concatenate(values) for values in zip(*blocks))


def _fit_block(vertices, parts, part_of_row):
    """fit_positions of one block of rows."""
    m, n = vertices.shape[:2]
    row = np.arange(m)[:, None]
    mean = vertices.mean(axis=1, keepdims=True)
    x = vertices - mean
    # Least squares: |x|^2 = 2 c.x + k is linear in (c, k); with x centred on its
    # mean the normal equations split, and 2 X^T X c = X^T |x|^2 is 3 x 3 per mesh.
    xt = x.transpose(0, 2, 1)
    square = np.einsum("mni,mni->mn", x, x)
    gram, moment = np.matmul(xt, x), np.matmul(xt, square[..., None])
    try:
        offset = 0.5 * np.linalg.solve(gram, moment)[..., 0]
    except np.linalg.LinAlgError:  # a flat part (it fails rule 3 afterwards)
        offset = 0.5 * np.matmul(np.linalg.pinv(gram), moment)[..., 0]
    centre = mean[:, 0] + offset
    carriers = parts.carriers[part_of_row]
    carrier_positions = vertices[row, carriers]
    carrier_mean = carrier_positions.mean(axis=1)
    reach = np.linalg.norm(carrier_positions[:, 0] - centre, axis=1)
    symmetric = np.linalg.norm(carrier_mean - centre, axis=1) <= SYMMETRIC_CENTRE_TOLERANCE * reach
    centre = np.where(symmetric[:, None], carrier_mean, centre)
    relative = vertices - centre[:, None]
    distance = np.sqrt(np.einsum("mni,mni->mn", relative, relative))
    radius = distance[row, carriers].max(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        spread = (distance.max(axis=1) - distance.min(axis=1)) / (radius + np.linalg.norm(centre, axis=1))
        outer = distance.max(axis=1) / radius
    # x, y and z each contiguous, all rows' vertices in one (3, m n) array (row k's vertex i in column
    # k n + i): gathering a triangle corner of every row is one take.
    about = np.ascontiguousarray(relative.transpose(2, 0, 1)).reshape(3, m * n)
    corners = [np.take(about, parts.corners[k][part_of_row] + row * n, axis=1) for k in range(3)]  # (3, m, t)
    signed, normal, length = _planes(*corners)
    outward, inward, nearest = _sides(signed)
    if parts.quad_rows.shape[1]:
        # A quad's fourth corner off the plane of its first three: n.(fourth - first) / |n|, over r.
        quads = parts.quad_rows[part_of_row] + row * signed.shape[1]  # into the (m t) triangles of the block
        triangle_corners = lambda array: np.take(array.reshape(len(array), -1), quads, axis=1)  # noqa: E731
        off = np.take(about, parts.quad_fourth[part_of_row] + row * n, axis=1) - triangle_corners(corners[0])
        off = np.abs(np.einsum("i...,i...->...", triangle_corners(normal), off))
        with np.errstate(invalid="ignore"):
            bent_mesh, bent_quad = np.nonzero(
                off > NON_PLANAR_TOLERANCE * radius[:, None] * np.take(length, quads))
        if len(bent_mesh):
            # Only the quads off their plane: the planes of their other splits, the nearest per mesh.
            bent_part = part_of_row[bent_mesh]
            bent_rows = parts.quad_rows[bent_part, bent_quad]
            quad = np.concatenate((parts.corners[:, bent_part, bent_rows], parts.quad_fourth[None, bent_part, bent_quad]))
            other = quad[OTHER_SPLITS].transpose(1, 2, 0) + bent_mesh[:, None] * n  # (corner, bent quad, split)
            more = _sides(_planes(*(np.take(about, other[k], axis=1) for k in range(3)))[0])
            starts = np.flatnonzero(np.concatenate(([True], bent_mesh[1:] != bent_mesh[:-1])))
            meshes = bent_mesh[starts]
            outward[meshes] &= np.logical_and.reduceat(more[0], starts)
            inward[meshes] &= np.logical_and.reduceat(more[1], starts)
            nearest[meshes] = np.minimum(nearest[meshes], np.minimum.reduceat(more[2], starts))
    with np.errstate(invalid="ignore", divide="ignore"):
        inner = nearest / radius
    return centre, radius, inner, outer, spread, outward | inward


def _sides(signed):
    """Per row of the signed plane distances (rows, t) (nan: no plane): whether the centre is inside
    every plane facing out, inside every plane facing in, and the nearest plane's distance (fmin and
    fmax pass over the nan)."""
    outward = np.fmin.reduce(signed, axis=1, initial=np.inf) > 0
    inward = np.fmax.reduce(signed, axis=1, initial=-np.inf) < 0
    nearest = np.fmin.reduce(np.abs(signed), axis=1, initial=np.inf)
    return outward, inward, nearest


def structural_reason(n_vertices, closed):
    """Why a part's connectivity is not a sphere's (rules 1 and 2), or None."""
    if n_vertices < MIN_SPHERE_VERTICES:
        return f"only {n_vertices} vertices: a sphere approximation needs at least {MIN_SPHERE_VERTICES} (an ico sphere has 12)"
    if not closed:
        return "not closed: it has a hole or an open edge (an edge that does not join exactly two faces)"
    return None


def geometric_reason(radius, inner, spread, inside):
    """Why a part's shape is not a sphere's (rules 3 and 4), or None."""
    if not radius > 0.0:
        return "it has no extent (all its vertices at one point)"
    if not spread <= SPHERE_SPREAD_TOLERANCE:
        return (f"its vertices are not on one sphere: their distances from the best centre vary by {spread:.2g} "
                "of the radius (a Subdivision Surface or a sculpt moves them so; a sphere's vary by less than 1e-4)")
    if not inside:
        return "its centre is not inside all its faces (a dent, or faces turned different ways)"
    if inner < MIN_INNER_RADIUS_FRACTION:
        return (f"its faces come within {inner:.3f} r of its centre: a cylinder, cone or prism (never beyond "
                f"0.707 r), or too coarse a sphere; a sphere keeps every face beyond {MIN_INNER_RADIUS_FRACTION} r "
                "(the coarsest ico sphere 0.795 r, a UV sphere of 8 x 4 0.863 r)")
    return None


def fit_meshes(meshes):
    """fit_mesh for many meshes at once: the parts of all meshes of equal shapes (part_shape) are fitted
    in one numpy pass, and meshes of one topology (once their vertices are numbered alike:
    numbered_by_corners) share its computation.

    meshes: MeshArrays. Returns, per mesh, a list of SphereFit (one per part) or
    the NotASphere it raised (not raised here, so that one bad mesh costs no other).
    """
    numberings = {}  # corner_vert's bytes -> (the order of the vertices, their numbers): one per numbering
    meshes = [numbered_by_corners(arrays, numberings) for arrays in meshes]
    failed, verdicts, parts_of, stacks = _stack_parts(meshes)
    for jobs in stacks.values():
        _fit_stack(jobs, meshes, verdicts)
    results = []
    for index in range(len(meshes)):
        if index in failed:
            results.append(failed[index])
            continue
        reason = next((verdict for verdict in verdicts[index] if isinstance(verdict, str)), None)
        if reason is None:
            results.append(verdicts[index])
        else:
            count = len(parts_of[index])
            results.append(NotASphere((f"one of its {count} parts: " if count > 1 else "") + reason))
    return results


def _stack_parts(meshes):
    """fit_meshes' first step, by topology: the meshes that fail whole (mesh -> NotASphere), the
    verdicts so far (mesh -> per part: a structural reason, or None until fitted), each mesh's
    parts, and the parts to fit stacked by part_shape: [(part, its number in its mesh, the
    meshes, their positions of its vertices)]."""
    groups = {}
    for index, arrays in enumerate(meshes):
        groups.setdefault(topology_key(arrays), []).append(index)
    failed, verdicts, parts_of, stacks = {}, {}, {}, {}
    for indices in groups.values():
        shape = topology(meshes[indices[0]])
        positions = np.stack([meshes[i].positions for i in indices])
        finite = np.isfinite(positions).all(axis=(1, 2))
        for j, index in enumerate(indices):
            if not finite[j]:
                failed[index] = NotASphere("a vertex position is not finite (NaN or infinite)")
            elif not shape.parts:
                failed[index] = NotASphere("it has no faces")
            else:
                verdicts[index], parts_of[index] = [None] * len(shape.parts), shape.parts
        rows = np.flatnonzero(finite)
        for number, part in enumerate(shape.parts):
            reason = structural_reason(len(part.vertex_ids), part.closed and part.corners.shape[1] > 0)
            if reason is not None:
                for j in rows:
                    verdicts[indices[j]][number] = reason
            elif len(rows):
                stacks.setdefault(part_shape(part), []).append(
                    (part, number, [indices[j] for j in rows], positions[rows][:, part.vertex_ids]))
    return failed, verdicts, parts_of, stacks


def _fit_stack(jobs, meshes, verdicts):
    """Fit the parts of one part_shape in one pass (fit_positions); each verdict into `verdicts`."""
    stacked = {}  # id(part) -> its row in the PartStack
    for part, _, _, _ in jobs:
        stacked.setdefault(id(part), (len(stacked), part))
    parts = PartStack.of([part for _, part in stacked.values()])
    part_of_row = np.concatenate([np.full(len(owners), stacked[id(part)][0]) for part, _, owners, _ in jobs])
    centre, radius, inner, outer, spread, inside = fit_positions(
        np.concatenate([vertices for _, _, _, vertices in jobs]).astype(np.float64), parts, part_of_row)
    k = 0
    for part, number, owners, _ in jobs:
        for index in owners:
            reason = geometric_reason(radius[k], inner[k], spread[k], inside[k])
            material = meshes[index].face_material
            verdicts[index][number] = reason if reason is not None else SphereFit(
                centre[k], float(radius[k]), float(inner[k]), float(outer[k]),
                int(material[part.faces[0]]) if material is not None else 0, part.faces)
            k += 1


def numbered_by_corners(arrays, numberings=None):
    """The same mesh with its vertices numbered in the order its face corners first name them (vertices
    no face uses last, in their order).

    Meshes that differ only in how their vertices are numbered then share one topology and are fitted
    in one pass: Blender numbers the vertices of its UV spheres in a different order for different radii
    (its vertex welding): 500 of 32 x 16 made 349 topologies, 80 of every 100 radii a numbering of
    its own (bpy 5.0.1; 100 of 100 in Blender 3.4). A fit does not depend on the numbering (the
    faces, their corners' order and every vertex stay; only sums over vertices add in another order).
    numberings: {corner_vert's bytes: (order, number)}, kept across calls for meshes numbered alike.
    """
    corner_vert = np.asarray(arrays.corner_vert, dtype=np.int64)
    n = len(arrays.positions)
    key = (n, corner_vert.tobytes())
    known = None if numberings is None else numberings.get(key)
    if known is None:
        order, number = first_use_numbering(corner_vert, n)
        if numberings is not None:
            numberings[key] = order, number
    else:
        order, number = known
    triangles = None if arrays.triangles is None else number[np.asarray(arrays.triangles, dtype=np.int64)]
    return MeshArrays(np.asarray(arrays.positions)[order], number[corner_vert], arrays.face_sizes, triangles,
                      arrays.triangle_faces, arrays.face_material)


def first_use_numbering(corner_vert, n):
    """(order, number) of n vertices named by corner_vert (int64): `order` lists the vertices in the order
    the corners first name them, then those no corner names (in their own order); number[order[k]] = k.

    A stable sort of the corners by vertex (stable_order) starts each vertex's run at its first corner;
    the vertices sorted by their first corners (a vertex no corner names after every corner) are the
    order. 500 UV spheres of 32 x 16: 18 ms against 30-35 ms for np.unique's first indices and their
    argsort (numpy 1.24 and 1.26, load 4-7).
    """
    corners = len(corner_vert)
    by_vertex = stable_order(corner_vert, n)
    sorted_vertices = corner_vert[by_vertex]
    run_starts = np.empty(corners, dtype=bool)
    run_starts[:1] = True
    np.not_equal(sorted_vertices[1:], sorted_vertices[:-1], out=run_starts[1:])
    first = np.arange(corners, corners + n)  # each vertex's first corner; past the corners, in order, if none
    first[sorted_vertices[run_starts]] = by_vertex[run_starts]
    order = stable_order(first, corners + n)
    number = np.empty(n, dtype=np.int64)
    number[order] = np.arange(n)
    return order, number


def fit_mesh(arrays):
    """[SphereFit] of every part of a mesh (MeshArrays); raises NotASphere with the reason when one is not."""
    result = fit_meshes([arrays])[0]
    if isinstance(result, NotASphere):
        raise result
    return result


def topology_key(arrays):
    """Meshes with equal keys share a Topology (and their materials' face layout)."""
    material = arrays.face_material
    return (len(arrays.positions), np.asarray(arrays.corner_vert).tobytes(), np.asarray(arrays.face_sizes).tobytes(),
            None if arrays.triangles is None else np.asarray(arrays.triangles).tobytes(),
            None if material is None else np.asarray(material).tobytes())


# A world matrix scales uniformly when its singular values agree to this: the
# float32 entries of matrix_world differ from a rotation by a few 1e-8.
UNIFORM_SCALE_TOLERANCE = 1e-6
# Below this ratio of smallest to largest singular value a transform is flat.
ZERO_SCALE_RATIO = 1e-12
FLT_MAX = float(np.finfo(np.float32).max)


def world_shapes(centres, radii, matrices):
    """World-space shapes of fits (mesh-space centre (n, 3), radius (n,)) under 4x4 world matrices (n, 4, 4).

    Returns (centre (n, 3), matrix (n, 3, 3), reason (n,) of str or None): a
    sphere of radius r x scale where the scale is uniform (any rotation, also
    mirrored), else the ellipsoid W (r I). Matrices are checked finite before
    anything else is computed from them.
    """
    m = np.asarray(matrices, dtype=np.float64).reshape(-1, 4, 4)
    n = len(m)
    reasons = np.full(n, None, dtype=object)
    finite = np.isfinite(m).all(axis=(1, 2))
    reasons[~finite] = "its transform is not finite (a NaN or infinite location, rotation or scale)"
    # Blender stores an infinite scale or location as float32's largest value.
    clamped = finite & (np.abs(m) >= FLT_MAX).any(axis=(1, 2))
    reasons[clamped] = ("its transform holds float32's largest number (an infinite location or scale, which "
                        "Blender clamps): nothing Blender renders")
    finite &= ~clamped
    linear = np.where(finite[:, None, None], m[:, :3, :3], np.eye(3))
    singular = np.linalg.svd(linear, compute_uv=False) if n else np.zeros((0, 3))
    flat = finite & ~(singular[:, -1] > ZERO_SCALE_RATIO * np.maximum(singular[:, 0], 1e-300))
    reasons[flat] = "scaled to zero along an axis: nothing to render"
    radii = np.asarray(radii, dtype=np.float64)
    centre = np.einsum("nij,nj->ni", linear, np.asarray(centres, dtype=np.float64)) + np.where(
        finite[:, None], m[:, :3, 3], 0.0)
    uniform = singular[:, 0] - singular[:, -1] <= UNIFORM_SCALE_TOLERANCE * singular[:, 0]
    matrix = np.where(uniform[:, None, None], (radii * singular.mean(axis=1))[:, None, None] * np.eye(3),
                      radii[:, None, None] * linear)
    return centre, matrix, reasons
