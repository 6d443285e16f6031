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


def connected_parts(n_vertices, edges):
    """Label of each vertex's connected part (the smallest vertex index in it)."""
    label = np.arange(n_vertices)
    if len(edges) == 0:
        return label
    while True:
        low = np.minimum(label[edges[:, 0]], label[edges[:, 1]])
        new = label.copy()
        np.minimum.at(new, edges[:, 0], low)
        np.minimum.at(new, edges[:, 1], low)
        new = new[new]  # pointer jumping: labels converge in O(log diameter) rounds
        if (new == label).all():
            return label
        label = new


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
    parts: list  # per part: (vertex ids, face ids, triangles (t, 3) in mesh vertex ids, closed, valence)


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
    triangles, triangle_faces = _triangles(arrays, sizes, face_start, corner_vert)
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
        part_triangles = triangles[face_part[triangle_faces] == part]
        parts.append((vertex_ids, faces, part_triangles, closed, valence[vertex_ids]))
    return Topology(n, face_start, face_of_corner, next_corner, corner_vert, label, parts)


def _triangles(arrays, sizes, face_start, corner_vert):
    """Triangles whose planes bound every face: (t, 3) vertex ids and their faces.

    A triangle is itself; a quad gives the triangles of both diagonals, so that
    whichever way Blender splits a non-planar quad its planes are among them;
    faces of more corners use Blender's own triangles (MeshArrays.triangles).
    """
    if len(sizes) and sizes.max() > 4:
        if arrays.triangles is None:
            raise ValueError("a face has more than four corners: pass Blender's triangles")
        return np.asarray(arrays.triangles, dtype=np.int64), np.asarray(arrays.triangle_faces, dtype=np.int64)
    tri = np.flatnonzero(sizes == 3)
    quad = np.flatnonzero(sizes == 4)
    corners_of = lambda faces, offsets: corner_vert[face_start[faces][:, None] + np.array(offsets)]  # noqa: E731
    pieces = [corners_of(tri, (0, 1, 2))] + [corners_of(quad, o) for o in ((0, 1, 2), (0, 2, 3), (0, 1, 3), (1, 2, 3))]
    faces = [tri] + [quad] * 4
    return np.concatenate(pieces).reshape(-1, 3), np.concatenate(faces)


def fit_positions(vertices, triangles, valence):
    """SphereFit parts (centre, radius, d_min, outer) of one part's positions, stacked over meshes.

    vertices: (m, n, 3) positions of m meshes of one topology (in part-local
    vertex ids); triangles: (t, 3) part-local ids; valence: (n,) faces per vertex.
    Returns (centre (m, 3), radius (m,), inner (m,), outer (m,), spread (m,), inside (m,) bool).
    """
    m, n, _ = vertices.shape
    mean = vertices.mean(axis=1, keepdims=True)
    x = vertices - mean
    # Least squares: |x|^2 = 2 c.x + k is linear in (c, k); its normal equations, per mesh.
    system = np.concatenate((2.0 * x, np.ones((m, n, 1))), axis=2)
    rhs = np.einsum("mni,mni->mn", x, x)
    normal = np.einsum("mni,mnj->mij", system, system)
    # pinv, not solve: a flat part makes the system singular (and fails rule 3 afterwards).
    solution = np.einsum("mij,mj->mi", np.linalg.pinv(normal), np.einsum("mni,mn->mi", system, rhs))
    centre = mean[:, 0] + solution[:, :3]
    # The radius-carrying vertices: those of the rarest face count (a UV sphere's
    # poles, an ico sphere's 12 corners; ties: the larger face count).
    values, counts = np.unique(valence, return_counts=True)
    rarest = values[np.flatnonzero(counts == counts.min())[-1]]
    carriers = np.flatnonzero(valence == rarest)
    carrier_mean = vertices[:, carriers].mean(axis=1)
    distance = np.linalg.norm(vertices - centre[:, None], axis=2)
    scale = distance.max(axis=1)
    symmetric = np.linalg.norm(carrier_mean - centre, axis=1) <= SYMMETRIC_CENTRE_TOLERANCE * scale
    centre = np.where(symmetric[:, None], carrier_mean, centre)
    distance = np.linalg.norm(vertices - centre[:, None], axis=2)
    radius = distance[:, carriers].max(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        spread = (distance.max(axis=1) - distance.min(axis=1)) / (radius + np.linalg.norm(centre, axis=1))
        outer = distance.max(axis=1) / radius
        a, b, c = (vertices[:, triangles[:, k]] for k in range(3))
        plane = np.cross(b - a, c - a)
        length = np.linalg.norm(plane, axis=2)
        signed = np.einsum("mti,mti->mt", plane, a - centre[:, None]) / length
    signed = np.where(length > 0.0, signed, np.nan)  # zero-area triangles have no plane
    with np.errstate(invalid="ignore"):
        outward = np.nanmin(np.where(np.isnan(signed), np.inf, signed), axis=1) > 0
        inward = np.nanmax(np.where(np.isnan(signed), -np.inf, signed), axis=1) < 0
        inner = np.nanmin(np.abs(np.where(np.isnan(signed), np.inf, signed)), axis=1) / radius
    return centre, radius, inner, outer, spread, outward | inward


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
    if inner <= PRISM_BOUND * (1.0 + 1e-6):
        return (f"its faces come within {inner:.3f} r of its centre, as a cylinder's, cone's or prism's do "
                f"(at most 0.707 r): a sphere keeps every face beyond {MIN_INNER_RADIUS_FRACTION} r")
    if inner < MIN_INNER_RADIUS_FRACTION:
        return (f"too coarse for a sphere: its faces come within {inner:.3f} r of its centre "
                f"(at least {MIN_INNER_RADIUS_FRACTION} r needed; a UV sphere of 8 x 4 keeps 0.863 r)")
    return None


def fit_meshes(meshes):
    """fit_mesh for many meshes at once: meshes of one topology are fitted in one numpy pass.

    meshes: MeshArrays. Returns, per mesh, a list of SphereFit (one per part) or
    the NotASphere it raised (not raised here, so that one bad mesh costs no other).
    """
    results = [None] * len(meshes)
    groups = {}
    for index, arrays in enumerate(meshes):
        key = topology_key(arrays)
        groups.setdefault(key, []).append(index)
    for indices in groups.values():
        shape = topology(meshes[indices[0]])
        positions = np.stack([np.asarray(meshes[i].positions, dtype=np.float64) for i in indices])
        fits = [[] for _ in indices]
        errors = [None] * len(indices)
        if not shape.parts:
            for j in range(len(indices)):
                errors[j] = NotASphere("it has no faces")
        finite = np.isfinite(positions).all(axis=(1, 2))
        for j in np.flatnonzero(~finite):
            errors[j] = NotASphere("a vertex position is not finite (NaN or infinite)")
        positions[~finite] = 0.0
        for part, (vertex_ids, faces, triangles, closed, valence) in enumerate(shape.parts):
            local = np.full(shape.n_vertices, -1)
            local[vertex_ids] = np.arange(len(vertex_ids))
            reason = structural_reason(len(vertex_ids), closed and len(triangles) > 0)
            if reason is not None:
                verdicts = [reason] * len(indices)
            else:
                centre, radius, inner, outer, spread, inside = fit_positions(
                    positions[:, vertex_ids], local[triangles], valence)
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
                    int(material[faces[0]]) if material is not None else 0, faces))
        for j, index in enumerate(indices):
            results[index] = errors[j] if errors[j] is not None else fits[j]
    return results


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
    with np.errstate(invalid="ignore"):
        overflow = (reasons == None) & ~(np.isfinite(centre).all(axis=1) & np.isfinite(matrix).all(axis=(1, 2)))  # noqa: E711
    reasons[overflow] = "scaled or moved beyond the range of floating point numbers"
    return centre, matrix, reasons
