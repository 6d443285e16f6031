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


def lowest_neighbours_sorted(edges):
    """lowest_neighbours_at's answer as a minimum over runs of the edge ends, sorted once by vertex."""
    ends = edges.T.ravel()
    order = np.argsort(ends, kind="stable")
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
    """One connected part of a mesh: its vertices and faces (mesh ids), the triangles of its
    faces' planes, whether it is closed, each vertex's face count, and its quads' planarity checks."""

    vertex_ids: np.ndarray
    faces: np.ndarray
    triangles: np.ndarray  # (t, 3) mesh vertex ids
    closed: bool
    valence: np.ndarray
    quad_checks: np.ndarray  # (q, 2): row in triangles, fourth corner's vertex id
    other_triangles: np.ndarray  # (3q, 3): the other splits of the quads


@dataclass
class Topology:
    """What a mesh's connectivity alone decides: faces, corners, parts, triangles.

    Meshes that share it (the same corner_vert and face sizes: copies of one
    primitive, instances, an animation's frames) share one Topology, and their
    positions are fitted together.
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
    triangles, triangle_faces, other_triangles, other_faces, quad_check = _triangles(arrays, sizes, face_start, corner_vert)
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
        checks = np.column_stack((row[checks[:, 0]], checks[:, 1])) if len(checks) else checks
        parts.append(Part(vertex_ids, faces, triangles[mine], closed, valence[vertex_ids], checks,
                          other_triangles[face_part[other_faces] == part]))
    return Topology(n, face_start, face_of_corner, next_corner, corner_vert, label, parts)


def _triangles(arrays, sizes, face_start, corner_vert):
    """Triangles whose planes are the faces' planes: (t, 3) vertex ids, their faces, and for quads
    the other triangles that a non-planar quad may be split into.

    A triangle is itself; a quad (0, 1, 2, 3) gives (0, 1, 2), and its fourth
    corner is checked against that plane: if it lies off it, the quad also
    gives (0, 2, 3), (0, 1, 3) and (1, 2, 3), so that whichever way Blender
    splits it, its planes are counted. Faces of more corners use Blender's own
    triangles (MeshArrays.triangles).
    """
    if len(sizes) and sizes.max() > 4:
        if arrays.triangles is None:
            raise ValueError("a face has more than four corners: pass Blender's triangles")
        triangles = np.asarray(arrays.triangles, dtype=np.int64)
        return triangles, np.asarray(arrays.triangle_faces, dtype=np.int64), np.zeros((0, 3), dtype=np.int64), \
            np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    faces = np.flatnonzero((sizes == 3) | (sizes == 4))
    corners = lambda which, offsets: corner_vert[face_start[which][:, None] + np.array(offsets)]  # noqa: E731
    triangles = corners(faces, (0, 1, 2)).reshape(-1, 3)
    quads = np.flatnonzero(sizes[faces] == 4)  # rows of `triangles` that are quads
    fourth = corner_vert[face_start[faces[quads]] + 3]
    quad_faces = faces[quads]
    others = np.concatenate([corners(quad_faces, o) for o in ((0, 2, 3), (0, 1, 3), (1, 2, 3))]).reshape(-1, 3)
    return triangles, faces, others, np.tile(quad_faces, 3), np.column_stack((quads, fourth)) if len(quads) else \
        np.zeros((0, 2), dtype=np.int64)


# A quad whose fourth corner lies off the plane of its first three by more than
# this (of r) has its other triangulations counted too (Blender's float32 UV
# spheres: below 3e-7).
NON_PLANAR_TOLERANCE = 1e-6


def _planes(xyz, triangles, centre):
    """Signed distance from the centre of each triangle's plane (m, t) and its unit normal (3 arrays (m, t)).

    xyz: the positions' x, y and z as three (m, n) arrays (cheaper to gather
    than (m, n, 3)); nan where a triangle has no area, so no plane.
    """
    corner = [[c[:, triangles[:, k]] for c in xyz] for k in range(3)]
    (ax, ay, az), (bx, by, bz), (cx, cy, cz) = corner
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = cx - ax, cy - ay, cz - az
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    length = np.sqrt(nx * nx + ny * ny + nz * nz)
    with np.errstate(invalid="ignore", divide="ignore"):
        nx, ny, nz = nx / length, ny / length, nz / length
        signed = nx * (ax - centre[:, 0:1]) + ny * (ay - centre[:, 1:2]) + nz * (az - centre[:, 2:3])
    return signed, (nx, ny, nz)


def fit_positions(vertices, part, local):
    """The sphere of one part's positions, stacked over m meshes of one topology.

    vertices: (m, n, 3) positions in part-local vertex ids; local: mesh -> part-local ids.
    Returns (centre (m, 3), radius (m,), inner (m,), outer (m,), spread (m,), inside (m,) bool).
    """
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
    # The radius-carrying vertices: those of the rarest face count (a UV sphere's
    # poles, an ico sphere's 12 corners; ties: the larger face count).
    values, counts = np.unique(part.valence, return_counts=True)
    carriers = np.flatnonzero(part.valence == values[np.flatnonzero(counts == counts.min())[-1]])
    carrier_mean = vertices[:, carriers].mean(axis=1)
    reach = np.linalg.norm(vertices[:, carriers[0]] - centre, axis=1)
    symmetric = np.linalg.norm(carrier_mean - centre, axis=1) <= SYMMETRIC_CENTRE_TOLERANCE * reach
    centre = np.where(symmetric[:, None], carrier_mean, centre)
    distance = np.sqrt(np.einsum("mni,mni->mn", vertices - centre[:, None], vertices - centre[:, None]))
    radius = distance[:, carriers].max(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        spread = (distance.max(axis=1) - distance.min(axis=1)) / (radius + np.linalg.norm(centre, axis=1))
        outer = distance.max(axis=1) / radius
    xyz = (vertices[..., 0], vertices[..., 1], vertices[..., 2])
    triangles = local[part.triangles]
    signed, (nx, ny, nz) = _planes(xyz, triangles, centre)
    outward, inward, nearest = _sides(signed)
    checks = part.quad_checks
    if len(checks):
        rows, fourth, first = checks[:, 0], local[checks[:, 1]], triangles[checks[:, 0], 0]
        off = sum(n[:, rows] * (c[:, fourth] - c[:, first]) for n, c in zip((nx, ny, nz), xyz))
        with np.errstate(invalid="ignore", divide="ignore"):
            bent = np.flatnonzero(np.where(np.isnan(off), 0.0, np.abs(off)).max(axis=1) / radius > NON_PLANAR_TOLERANCE)
        if len(bent):
            # Only the meshes with a quad off its plane: their planes and those of every other split.
            more = _sides(_planes(tuple(c[bent] for c in xyz), local[part.other_triangles], centre[bent])[0])
            outward[bent] &= more[0]
            inward[bent] &= more[1]
            nearest[bent] = np.minimum(nearest[bent], more[2])
    with np.errstate(invalid="ignore", divide="ignore"):
        inner = nearest / radius
    return centre, radius, inner, outer, spread, outward | inward


def _sides(signed):
    """Per mesh, of the signed plane distances (m, t) (nan: no plane): whether the centre is inside
    every plane facing out, inside every plane facing in, and the nearest plane's distance."""
    with np.errstate(invalid="ignore"):
        missing = np.isnan(signed)
        outward = np.where(missing, np.inf, signed).min(axis=1) > 0
        inward = np.where(missing, -np.inf, signed).max(axis=1) < 0
        nearest = np.where(missing, np.inf, np.abs(signed)).min(axis=1)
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
    """fit_mesh for many meshes at once: meshes of one topology (once their vertices are numbered
    alike: numbered_by_corners) are fitted in one numpy pass.

    meshes: MeshArrays. Returns, per mesh, a list of SphereFit (one per part) or
    the NotASphere it raised (not raised here, so that one bad mesh costs no other).
    """
    results = [None] * len(meshes)
    groups = {}
    numberings = {}  # corner_vert's bytes -> (the order of the vertices, their numbers): one per numbering
    meshes = [numbered_by_corners(arrays, numberings) for arrays in meshes]
    for index, arrays in enumerate(meshes):
        key = topology_key(arrays)
        groups.setdefault(key, []).append(index)
    for indices in groups.values():
        shape = topology(meshes[indices[0]])
        positions = np.stack([meshes[i].positions for i in indices]).astype(np.float64)
        fits = [[] for _ in indices]
        errors = [None] * len(indices)
        if not shape.parts:
            for j in range(len(indices)):
                errors[j] = NotASphere("it has no faces")
        finite = np.isfinite(positions).all(axis=(1, 2))
        for j in np.flatnonzero(~finite):
            errors[j] = NotASphere("a vertex position is not finite (NaN or infinite)")
        positions[~finite] = 0.0
        for part in shape.parts:
            local = np.full(shape.n_vertices, -1)
            local[part.vertex_ids] = np.arange(len(part.vertex_ids))
            reason = structural_reason(len(part.vertex_ids), part.closed and len(part.triangles) > 0)
            if reason is not None:
                verdicts = [reason] * len(indices)
            else:
                centre, radius, inner, outer, spread, inside = fit_positions(
                    positions[:, part.vertex_ids], part, local)
                verdicts = [geometric_reason(radius[j], inner[j], spread[j], inside[j]) for j in range(len(indices))]
            for j, reason in enumerate(verdicts):
                if errors[j] is not None:
                    continue
                if reason is not None:
                    prefix = f"one of its {len(shape.parts)} parts: " if len(shape.parts) > 1 else ""
                    errors[j] = NotASphere(prefix + reason)
                    continue
                material = meshes[indices[j]].face_material
                fits[j].append(SphereFit(
                    centre[j], float(radius[j]), float(inner[j]), float(outer[j]),
                    int(material[part.faces[0]]) if material is not None else 0, part.faces))
        for j, index in enumerate(indices):
            results[index] = errors[j] if errors[j] is not None else fits[j]
    return results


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
        used, first = np.unique(corner_vert, return_index=True)
        unused = np.ones(n, dtype=bool)
        unused[used] = False
        order = np.concatenate((used[np.argsort(first)], np.flatnonzero(unused)))
        number = np.empty(n, dtype=np.int64)
        number[order] = np.arange(n)
        if numberings is not None:
            numberings[key] = order, number
    else:
        order, number = known
    triangles = None if arrays.triangles is None else number[np.asarray(arrays.triangles, dtype=np.int64)]
    return MeshArrays(np.asarray(arrays.positions)[order], number[corner_vert], arrays.face_sizes, triangles,
                      arrays.triangle_faces, arrays.face_material)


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
