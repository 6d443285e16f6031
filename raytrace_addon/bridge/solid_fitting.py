"""Which meshes are flat shapes or convex solids, and their planes (bpy-free).

A mesh that the sphere rule (bridge.fitting) refuses is decided here, part by
connected part, from its float32 vertices and Blender's own loop triangles:

1. the triangles' planes are merged where they are one plane within the
   tolerance tau (below): the largest triangle left seeds a plane, every
   triangle whose corners lie within tau of it (tau grown by the seed's tilt
   for corners far from a thin seed) joins, and the plane is fitted again to
   all their vertices (least squares);
2. FLAT: one plane holds every vertex within tau, however its faces join. Its
   outline is the edges its triangles' boundary runs, with their winding
   (core.solids.oriented_outline: holes are holes, overlapping faces cover);
3. CONVEX: closed (every edge joins exactly two faces), and every vertex lies
   behind every merged plane within tau (each triangle turned away from the centre);
4. anything else is skipped: "not a sphere, a flat shape or a convex solid"
   and why.

tau = TOLERANCE_ULPS * eps32 * L, L the part's largest vertex coordinate (its
reach from the object's origin): docs/scene.md derives it.
"""

from dataclasses import dataclass

import numpy as np

from ..core.errors import UserError
from ..core.solids import CONVEX, FLAT, SolidPart, oriented_outline
from .fitting import connected_parts

EPS32 = float(np.finfo(np.float32).eps)
# A stored float32 coordinate is within half an ulp, 2^-24 L = eps32 L / 2, of the value Blender
# computed, and Blender's primitives compute theirs in float32 (a few roundings more): a vertex of
# a face meant to be flat lies within 4 eps32 L of the face's plane; two of them, on either side,
# 8 eps32 L apart.
TOLERANCE_ULPS = 8.0
SKIPPED = "not a sphere, a flat shape or a convex solid"


class NotASolid(UserError):
    """A mesh part that is neither flat nor convex; str() is the reason."""


@dataclass(frozen=True)
class SolidFit:
    """A mesh part decided flat or convex, in the mesh's own coordinates.

    normals (k, 3) unit and h (k,): its merged planes n . x = h (outward for CONVEX; one for FLAT);
    face (k,): a mesh face of each plane; triangles (T, 3): vertex ids, with triangle_faces (T,)
    their mesh faces and triangle_plane (T,) the plane each lies on (-1: no area), by which a hit
    wears its face's material; outline (E, 2): vertex ids of a FLAT part's outline, with
    outline_winding (E,) their winding weights (core.solids.oriented_outline); tolerance: tau in
    mesh units.
    """

    kind: int
    normals: np.ndarray
    h: np.ndarray
    face: np.ndarray
    triangles: np.ndarray
    outline: np.ndarray
    tolerance: float
    reach: float
    triangle_faces: np.ndarray = None
    triangle_plane: np.ndarray = None
    outline_winding: np.ndarray = None


def tolerance_of(points):
    """tau for a part's vertices (float64 copies of float32 positions)."""
    return TOLERANCE_ULPS * EPS32 * float(np.abs(points).max())


def edge_uses(corner_vert, face_sizes):
    """(edges (e, 2) sorted vertex ids, how many faces use each)."""
    sizes = np.asarray(face_sizes, dtype=np.int64)
    start = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    corner = np.arange(len(corner_vert))
    following = corner + 1
    following[start + sizes - 1] = start
    a, b = corner_vert[corner], corner_vert[following]
    pairs = np.column_stack((np.minimum(a, b), np.maximum(a, b)))
    return np.unique(pairs, axis=0, return_counts=True)


def _seed_tolerance(points, seed, tau):
    """Per vertex, how far from the seed triangle's plane a vertex of its face may lie: tau, and the
    seed's tilt (its corners' rounding over its smallest altitude) carried out to the vertex."""
    reach = np.linalg.norm(points - points[seed].mean(axis=0), axis=1)
    return tau * (1.0 + 2.0 * reach / max(_altitudes(points[seed][None])[0], 1e-300))


def _altitudes(corners):
    """The smallest altitude of each triangle (T, 3, 3): twice its area over its longest side."""
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    sides = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)
    return np.linalg.norm(cross, axis=1) / np.maximum(sides, 1e-300)


def _fitted_plane(points, ids, towards):
    """The least-squares plane (n, h) through points[ids], n on the side of `towards`."""
    chosen = points[np.unique(ids)]
    centre = chosen.mean(axis=0)
    normal = np.linalg.svd(chosen - centre, full_matrices=False)[2][-1]
    if normal @ towards < 0:
        normal = -normal
    return normal, float(normal @ centre)


# More merged planes than this and a part is refused (the merging costs planes x triangles).
MAX_PLANES = 4096


def merged_planes(points, triangles, tau, stop=None, oriented=True, first_only=False):
    """The merged planes of triangles (T, 3) over points: (normals (k, 3), h (k,), plane of each
    triangle (T,)); triangles of no area join no plane (-1), those not merged when first_only ends
    it after one plane none (-2). stop(normal, h) may end the merging early by raising (a convexity
    test). oriented: only triangles facing the seed's way join its plane (a closed part's faces)."""
    corners = points[triangles]
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    area = np.linalg.norm(cross, axis=1)
    unit = np.divide(cross, area[:, None], out=np.zeros_like(cross), where=area[:, None] > 0)
    # How far each triangle's own normal may turn by its corners' rounding (radians): tau / altitude.
    turn = tau / np.maximum(_altitudes(corners), 1e-300)
    plane_of = np.where(area > 0, -2, -1)
    normals, offsets = [], []
    for seed in np.argsort(-area, kind="stable"):
        if plane_of[seed] != -2:
            continue
        open_rows = np.flatnonzero(plane_of == -2)
        n0 = unit[seed]
        facing = unit[open_rows] @ n0
        aligned = np.sqrt(np.maximum(1.0 - facing ** 2, 0.0)) <= turn[open_rows] + turn[seed]
        allowed = _seed_tolerance(points, triangles[seed], tau)
        near = (np.abs(corners[open_rows] @ n0 - n0 @ corners[seed, 0]) <= allowed[triangles[open_rows]]).all(axis=1)
        sided = (facing > 0) if oriented else (facing != 0)
        normal, h = _fitted_plane(points, triangles[open_rows[near & aligned & sided]], n0)
        group = _within(corners, unit, open_rows, normal, h, tau, oriented)
        if seed not in group:  # the fit strayed from its seed: the seed's own plane
            normal, h = n0, float(n0 @ corners[seed].mean(axis=0))
            group = np.union1d(_within(corners, unit, open_rows, normal, h, tau, oriented), [seed])
        plane_of[group] = len(normals)
        normals.append(normal)
        offsets.append(h)
        if stop is not None:
            stop(normal, h)
        if first_only:
            break
        if len(normals) > MAX_PLANES:
            raise NotASolid(f"more than {MAX_PLANES} distinct face planes: too many for a convex solid")
    return np.array(normals).reshape(-1, 3), np.array(offsets), plane_of


def _within(corners, unit, rows, normal, h, tau, oriented):
    """The triangles `rows` whose three corners lie within tau of the plane (normal, h), facing its way
    when oriented."""
    facing = unit[rows] @ normal
    sided = (facing > 0) if oriented else (facing != 0)
    return rows[sided & (np.abs(corners[rows] @ normal - h) <= tau).all(axis=1)]


def _facing_out(points, triangles, centre):
    """The triangles wound to face away from the centre: Blender draws and ray_casts a face either
    way it winds (a scale of -1 applied, a face flipped), and a convex solid has its centre behind
    every face. Turning them so decides nothing wrongly: a mesh with every vertex behind every
    triangle's plane turned so lies on its convex hull's boundary, and closed, is that hull."""
    corners = points[triangles]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    inward = np.einsum("ij,ij->i", normal, centre - corners[:, 0]) > 0
    turned = triangles.copy()
    turned[inward, 1], turned[inward, 2] = triangles[inward, 2], triangles[inward, 1]
    return turned


def fit_solid_part(points, triangles, triangle_faces, edges, uses):
    """SolidFit of one part: points (n, 3) float64 (the mesh's, all of them), triangles (T, 3) and
    their faces, the part's edges and their face counts; NotASolid with the reason otherwise."""
    ids = np.unique(triangles)
    tau = tolerance_of(points[ids])
    reach = float(np.abs(points[ids]).max())
    if not reach > 0 or len(triangles) == 0:
        raise NotASolid("it has no area")
    # Flat first, however its faces join (the winding rule covers faces folded over one another,
    # an edge three faces share, a face doubled): Blender draws each.
    normals, h, plane_of = merged_planes(points, triangles, tau, oriented=False, first_only=True)
    if len(normals) == 0:
        raise NotASolid("it has no area")
    if not (plane_of == -2).any():
        outline, winding = oriented_outline(triangles, points, normals[0])
        face = triangle_faces[np.flatnonzero(plane_of == 0)[:1]]
        return SolidFit(FLAT, normals, h, face, triangles, outline, tau, reach, triangle_faces, plane_of, winding)
    if (uses > 2).any():
        raise NotASolid("an edge joins three or more faces")
    if not (uses == 2).all():
        raise NotASolid("open (an edge joins one face only) and not flat: its faces are not in one plane "
                        "(a tube without caps, a bowl, a terrain)")
    centre = points[ids].mean(axis=0)
    triangles = _facing_out(points, triangles, centre)

    def behind(normal, h):
        ahead = points[ids] @ normal - h
        if ahead.max() > tau:  # a convex part has no vertex in front of any of its planes
            raise NotASolid(f"not convex: a vertex lies {ahead.max():.3g} in front of a face's plane "
                            f"(a dent, a hole through it or faces at an inward angle; allowed {tau:.2g})")

    normals, h, plane_of = merged_planes(points, triangles, tau, stop=behind)
    face = np.array([triangle_faces[np.flatnonzero(plane_of == k)[0]] for k in range(len(normals))])
    outward = (centre @ normals.T - h) < 0
    if not outward.all():
        raise NotASolid("its faces do not enclose it (faces turned different ways)")
    return SolidFit(CONVEX, normals, h, face, triangles, np.zeros((0, 2), dtype=np.int64), tau, reach, triangle_faces,
                    plane_of)


def fit_solids(positions, corner_vert, face_sizes, triangles, triangle_faces):
    """[SolidFit] of every connected part of a mesh (float32 positions, its corners and face sizes,
    Blender's loop triangles (T, 3) and their faces); NotASolid naming the first part that is not."""
    points = np.asarray(positions, dtype=np.float64)
    if not np.isfinite(points).all():
        raise NotASolid("a vertex position is not finite (NaN or infinite)")
    corner_vert = np.asarray(corner_vert, dtype=np.int64)
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    triangle_faces = np.asarray(triangle_faces, dtype=np.int64)
    if len(triangles) == 0:
        raise NotASolid("it has no faces")
    edges, uses = edge_uses(corner_vert, face_sizes)
    label = connected_parts(len(points), edges)
    corners = points[triangles]
    has_area = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]).any(axis=1)
    # A part of no area (a stray face on a line) is nothing Blender draws or ray_casts: left out.
    parts = np.unique(label[triangles[has_area, 0]])
    if len(parts) == 0:
        raise NotASolid("it has no area")
    fits = []
    for part in parts:
        mine = label[triangles[:, 0]] == part
        in_part = label[edges[:, 0]] == part
        try:
            fits.append(fit_solid_part(points, triangles[mine], triangle_faces[mine], edges[in_part], uses[in_part]))
        except NotASolid as reason:
            raise NotASolid((f"one of its {len(parts)} parts: " if len(parts) > 1 else "") + str(reason)) from None
    return fits


def world_part(fit, points, matrix):
    """The core.SolidPart of a fit under a 4 x 4 world matrix: planes by the inverse transpose
    (n_w ~ M^-T n, h_w = h + n_w . c, both over |M^-T n|), triangles and outline moved, and tau
    grown by the matrix's largest stretch."""
    m = np.asarray(matrix, dtype=np.float64)
    linear, shift = m[:3, :3], m[:3, 3]
    world = points @ linear.T + shift
    n_w = fit.normals @ np.linalg.inv(linear)
    length = np.linalg.norm(n_w, axis=1)
    h_w = (fit.h + n_w @ shift) / length
    stretch = float(np.linalg.svd(linear, compute_uv=False)[0])
    tolerance = fit.tolerance * stretch + TOLERANCE_ULPS * EPS32 * float(np.abs(shift).max())
    outline = world[fit.outline] if fit.kind == FLAT else None
    return SolidPart(fit.kind, n_w / length[:, None], h_w, world[fit.triangles], outline, fit.face, tolerance,
                     fit.triangle_plane, fit.triangle_faces, fit.outline_winding)


@dataclass(frozen=True)
class SolidFits:
    """A mesh decided flat or convex, part by part: its fits, its vertices (float64) and each
    face's material index (None: all 0)."""

    fits: list
    points: np.ndarray
    face_material: np.ndarray = None

    def material_of(self, fit):
        """The material index of a fit as one object (its first plane's face's); each hit wears its
        own face's (core.solid_materials)."""
        return 0 if self.face_material is None else int(self.face_material[fit.face[0]])


def decide_solid(arrays, triangles, triangle_faces):
    """SolidFits of fitting.MeshArrays with Blender's loop triangles, or NotASolid with the wording
    a skipped object shows: SKIPPED and the reason."""
    try:
        fits = fit_solids(arrays.positions, arrays.corner_vert, arrays.face_sizes, triangles, triangle_faces)
    except NotASolid as reason:
        return NotASolid(f"{SKIPPED}: {reason}")
    return SolidFits(fits, np.asarray(arrays.positions, dtype=np.float64), arrays.face_material)


# Blender's ray_cast works in float32 in the object's own space: the ray carried there by the
# inverse world matrix, the triangle test, the hit carried back, each a few roundings of at most
# eps32 / 2 of the magnitudes involved (the eye, the hit point, the object's reach). 32 eps32 of
# their sum bounds them (docs/scene.md).
RAY_CAST_ULPS = 32.0


def ray_cast_bound(origin, point, reach, tolerance):
    """How far apart, along the face's normal, our hit point and ray_cast's may lie: Blender's float32
    rounding (RAY_CAST_ULPS eps32 of |e| + |p| + reach) and our planes' own tolerance tau."""
    size = np.linalg.norm(origin, axis=-1) + np.linalg.norm(point, axis=-1) + reach
    return RAY_CAST_ULPS * EPS32 * size + tolerance
