"""Verify's classifier, without bpy: what each shape's mesh allows, and the class of each ray.

blender/verify.py casts our rays through Blender's ray_cast and reads the meshes; here,
on plain arrays, each disagreement gets a class (docs/verify.md derives every bound used):

- agree: same hit or miss, same object, distance and normal within the
  bounds the object's own mesh allows.
- silhouette_band: hit/miss or object differ, and the mesh-inside-sphere
  geometry explains it: the ray passes a sphere at r_in <= b <= r (in the unit
  sphere's space for an ellipsoid), or meets the thin shell between a mesh and
  its sphere where another object or a clip plane is.
- not_modelled: Blender hits an object the reading does not model (a cube,
  a monkey), consistently with our spheres.
- float32_slack: the difference is explained only once Blender's float32
  rounding is allowed for.
- genuine: nothing explains it: a bug.

Flat and convex solids are classified by bridge/verify_solids.py.
"""

import json
from dataclasses import dataclass, field

import numpy as np

from ..core.errors import UserError
from ..core.hit import MISS
from ..core.spheres import ROBUST_ROOTS, inverse_3x3, robust_roots, unit_space
from . import verify_solids
from .fitting import MIN_INNER_RADIUS_FRACTION


CLASSES = ("agree", "silhouette_band", "not_modelled", "float32_slack", "genuine")
AGREE, SILHOUETTE_BAND, NOT_MODELLED, FLOAT32_SLACK, GENUINE = range(len(CLASSES))
UNCHECKED = -1  # a pixel outside the sample
# How bad each class is, for the one colour a pixel gets from all its rays.
SEVERITY = np.array([0, 2, 1, 3, 4])
CLASS_COLOURS = np.array([
    (0.0, 0.0, 0.0),  # agree: a grey level, see error_image_rgba
    (0.1, 0.35, 1.0),  # silhouette band: blue
    (0.7, 0.2, 0.9),  # not modelled: purple
    (1.0, 0.8, 0.0),  # float32 slack: yellow
    (1.0, 0.0, 0.0),  # genuine mismatch: red
], dtype=np.float32)

EPS32 = float(np.finfo(np.float32).eps)
# Blender's float32 slack, in ulps of every magnitude a cast involves: the
# ray's origin and the object's place (both rounded to float32 world
# coordinates, then moved into the object's space), and the distance travelled
# and the radius (the triangle test). 3 ulps of the last two held on 20,000 rays (docs/verify.md).
SLACK_ULPS = 3.0
# A face normal computed from float32 vertices turns by about (coordinate
# rounding) / (edge length); this many ulps of radius / shortest edge bound it.
NORMAL_ULPS = 4.0
# Our camera rays against Blender's camera matrices (float32): the projection's P00 and P02
# carry about 3 roundings each (the view plane's corners, their difference and quotient),
# the rotation about 3 more, normalising 2; measured at most 9.4 ulps over test_verify_random's
# 400 scenes (the view_frame corners used before gave 4.2, but for the size before truncation).
CAMERA_ULPS = 12.0
# How far a mesh's vertices may lie off the sphere traced for it (unit space): the
# scene reader's own rule (fitting.SPHERE_SPREAD_TOLERANCE). Blender's UV spheres
# measure 1.7e-6 and its ico spheres 1.1e-5 at most.
MAX_VERTEX_NOISE = 1e-4

# Blender's hit, mapped to our shapes: an index >= 0, or one of these.
BLENDER_MISS = -1
OTHER_OBJECT = -2  # an object the reading does not model
UNMATCHED = -3  # an object we model, but no instance of it sits where Blender's does


class VerifyError(UserError):
    """A scene that cannot be verified (a user-facing message)."""


@dataclass
class ShapeModel:
    """What the classifier knows of each shape, all in the unit sphere's space.

    Every bound comes from the shape's own mesh (the evaluated mesh's faces and
    vertices of its part, taken into the unit space of the shape we trace), never
    from the scene reader's fit: a shape that does not sit on its mesh shows as
    genuine mismatches. rho: the nearest face plane (the part holds the ball rho);
    outer: the farthest vertex (the part lies in the ball outer, >= 1 by the
    vertices' measured noise). face_normals[k] and face_rho[k]: per polygon of the
    mesh, its unit-space normal and its own plane distance (nan outside the part;
    None when the mesh is unknown). normal_slack[k]: radians. parts[k]: the mesh
    polygons of shape k's part (sorted), for telling Array copies apart.
    """

    centre: np.ndarray
    matrix: np.ndarray
    inverse: np.ndarray
    radius: np.ndarray  # largest semi-axis (world)
    sigma_min: np.ndarray  # smallest semi-axis (world)
    rho: np.ndarray
    outer: np.ndarray
    names: tuple
    translations: np.ndarray  # instance matrix translations (world)
    face_normals: list
    face_rho: list
    normal_slack: np.ndarray
    parts: list
    off_mesh: list = field(default_factory=list)  # (name, why its traced sphere is not its mesh's)
    # Shapes measured only when a ray needs them (shape_model): measure(model, k) fills shape k's
    # rho, outer, face_normals, face_rho and normal_slack; outer_bound: what outer can be at most.
    measure: object = None
    measured: np.ndarray = None
    outer_bound: np.ndarray = None
    # Per shape, its mesh part's segments between two corners of one face, (m, 2, 3) world (the
    # edges and the diagonals a face's triangles may have), None where unknown (mesh_segments).
    segments: list = None

    def __len__(self):
        return len(self.centre)

    def require(self, shapes):
        """Measure the shapes `shapes` (indices; negative ones are no shape) not measured yet."""
        if self.measure is None:
            return
        shapes = np.asarray(shapes, dtype=np.int64).ravel()
        for k in np.unique(shapes[(shapes >= 0) & (shapes < len(self))]).tolist():
            if not self.measured[k]:
                self.measure(self, k)
                self.measured[k] = True

    def bound_radius(self):
        """Per shape, the world radius of a ball that holds the ball `outer` (measured or not)."""
        return self.radius * (self.outer if self.outer_bound is None else np.maximum(self.outer, self.outer_bound))


def vertex_noise(centre_size, sigma_max, sigma_min):
    """How far (unit space) a mesh's vertices may lie off the sphere traced for it: the vertex noise
    the reader accepts (1e-4) plus the float32 rounding of placing them in the world."""
    return MAX_VERTEX_NOISE + SLACK_ULPS * EPS32 * (centre_size + sigma_max) / sigma_min


def measure_part(shapes, k, source, mesh, singular):
    """Shape k's mesh part in the unit space of the sphere we trace: its face normals there, each
    face's own plane distance (nan for faces of other parts), rho (the nearest), outer (the
    farthest vertex) and why the traced sphere is no approximation of it (None if it is)."""
    local_normals, co, corner_vert, face_of_corner, _ = mesh
    # Local -> unit space: x_u = A x + a, with A = M^-1 W and a = M^-1 (t - c).
    world = np.asarray(source["matrix_world"], dtype=np.float64)
    a_matrix = shapes.inverse[k] @ world[:3, :3]
    offset = shapes.inverse[k] @ (world[:3, 3] - shapes.centre[k])
    # Normals go by A^-T = M^T W^-T.
    unit = local_normals @ (shapes.matrix[k].T @ inverse_3x3(world[None, :3, :3])[0].T).T
    unit /= np.maximum(np.linalg.norm(unit, axis=1), 1e-300)[:, None]
    in_part = np.zeros(len(local_normals), dtype=bool)
    in_part[source["faces"]] = True
    corners = np.flatnonzero(in_part[face_of_corner])
    u = co[corner_vert[corners]] @ a_matrix.T + offset
    distance = np.linalg.norm(u, axis=1)
    # Each face's own plane distance: the nearest of its corners along its normal
    # (all equal for a planar face); abs: an inside-out mesh's normals point in.
    along = np.abs(np.einsum("ij,ij->i", unit[face_of_corner[corners]], u))
    own = np.full(len(local_normals), np.inf)
    np.minimum.at(own, face_of_corner[corners], along)
    own[~in_part] = np.nan
    rho, outer = min(float(np.nanmin(own)), 1.0), max(float(distance.max()), 1.0)
    noise = vertex_noise(np.linalg.norm(shapes.centre[k]), singular[0], singular[-1])
    off = max(distance.max() - 1.0, 1.0 - distance.min())
    # ... and its faces must keep a sphere's distance (the rule of docs/scene.md), or the
    # traced shape is no approximation of this mesh, whatever the reader decided.
    problem = None
    if off > noise:
        problem = f"its mesh's vertices lie {off:.2g} of the radius off the traced sphere"
    elif rho < MIN_INNER_RADIUS_FRACTION:
        problem = (f"its mesh's faces come within {rho:.3f} of the traced sphere's radius from its centre, "
                   f"closer than a sphere's ({MIN_INNER_RADIUS_FRACTION})")
    return unit, own, rho, outer, problem


def mesh_segments(mesh, source):
    """The segments between any two corners of one face of a shape's mesh part, (m, 2, 3) in world
    space: the face's edges and every diagonal its triangles can have."""
    _, co, corner_vert, face_of_corner, _ = mesh
    in_part = np.zeros(int(face_of_corner.max()) + 1 if len(face_of_corner) else 0, dtype=bool)
    in_part[source["faces"]] = True
    first = np.flatnonzero(np.r_[True, face_of_corner[1:] != face_of_corner[:-1]])
    size = np.diff(np.r_[first, len(face_of_corner)])
    first, size = first[in_part[face_of_corner[first]]], size[in_part[face_of_corner[first]]]
    pairs = [(first[size > b] + a, first[size > b] + b) for b in range(1, int(size.max(initial=0)))
             for a in range(b)]
    if not pairs:
        return np.zeros((0, 2, 3))
    a = np.concatenate([p[0] for p in pairs])
    b = np.concatenate([p[1] for p in pairs])
    world = np.asarray(source["matrix_world"], dtype=np.float64)
    points = co[corner_vert[np.stack((a, b), axis=1)]]
    return points @ world[:3, :3].T + world[:3, 3]


def near_mesh_edge(model, k, origin, direction, reach):
    """Whether each ray's line passes within `reach` (world) of a segment of shape k's mesh part
    (per-ray k; False where the segments are unknown): Blender's float32 triangle test is not
    watertight, so a ray that close to an edge may fall between the faces that share it."""
    out = np.zeros(len(k), dtype=bool)
    if model.segments is None:
        return out
    model.require(k)
    for kk in np.unique(k[k >= 0]).tolist():
        segments = model.segments[kk]
        if segments is None or not len(segments):
            continue
        a, e = segments[:, 0], segments[:, 1] - segments[:, 0]
        for rows in np.array_split(np.flatnonzero(k == kk), max(1, np.count_nonzero(k == kk) // 256)):
            w = a[None] - origin[rows, None]  # (rays, segments, 3)
            de = e @ direction[rows].T  # (segments, rays)
            ee = np.einsum("ij,ij->i", e, e)
            dw = np.einsum("rsi,ri->rs", w, direction[rows])
            ew = np.einsum("rsi,si->rs", w, e)
            with np.errstate(divide="ignore", invalid="ignore"):
                u = np.clip(np.nan_to_num((de.T * dw - ew) / (ee - de.T ** 2)), 0.0, 1.0)
            closest = w + u[..., None] * e[None]
            along = np.einsum("rsi,ri->rs", closest, direction[rows])
            gap = np.linalg.norm(closest - along[..., None] * direction[rows, None], axis=2)
            out[rows] = (gap <= reach[rows, None]).any(axis=1)
    return out


def slack(model, k, origin, travel=0.0):
    """Blender's float32 error in world distance for rays from `origin` at shape k."""
    c = model.centre[k]
    o_len = np.linalg.norm(origin, axis=-1)
    return SLACK_ULPS * EPS32 * (o_len + np.linalg.norm(c, axis=-1) + np.linalg.norm(origin - c, axis=-1)
                                 + model.radius[k] + travel)


@dataclass
class Passage:
    """A ray against shape k in the unit sphere's space (t is the world distance)."""

    t_near: np.ndarray
    t_far: np.ndarray
    b: np.ndarray  # distance of the ray's line from the centre (unit space)
    beta: np.ndarray  # how far the mesh may lie behind the sphere along the ray (world t)
    rho: np.ndarray
    d_unit: np.ndarray


def passage(model, k, origin, direction, grow=0.0, radius=1.0, rho=None):
    """The ray against shape k (per-row array or one index) in its unit space: the ball of `radius`
    (1: our sphere; model.outer: the ball the mesh lies in) grown by `grow`, and the mesh's
    inner ball rho (default: the shape's; per ray: the face Blender hit)."""
    o_u, d_u = unit_space(model.inverse[k], model.centre[k], np.asarray(origin, dtype=np.float64),
                          np.asarray(direction, dtype=np.float64))
    t_near, t_far = robust_roots(o_u, d_u, np.zeros(3), radius + grow)
    a = np.einsum("...i,...i->...", d_u, d_u)
    along = np.einsum("...i,...i->...", o_u, d_u) / a
    b = np.linalg.norm(o_u - along[..., None] * d_u, axis=-1)
    rho = model.rho[k] if rho is None else rho
    speed = np.sqrt(a)
    half_chord = np.sqrt(np.maximum((radius + grow) ** 2 - b * b, 0.0))
    beta = (half_chord - np.sqrt(np.maximum(rho * rho - b * b, 0.0))) / speed
    return Passage(t_near, t_far, b, beta, np.broadcast_to(rho, b.shape), d_u)


def mesh_reach(p, band, t_min, t_max):
    """Where Blender's first hit on the mesh can be, [E, U], and L: by when it must have happened.

    The mesh holds the ball rho and lies in the unit ball, so its entry point is
    in [t_near, t_near + beta] and its exit in [t_far - beta, t_far]; in the
    band (b >= rho) it may be missed altogether. L = inf: it may be missed in
    [t_min, t_max]. E = inf: it cannot be met there.
    """
    n = np.shape(p.b)
    E, U, L = np.full(n, np.inf), np.full(n, np.inf), np.full(n, np.inf)
    t_near, t_far, beta = p.t_near, p.t_far, p.beta
    met = np.isfinite(t_near)
    with np.errstate(invalid="ignore"):
        ahead = met & (t_near >= t_min)
        E[ahead] = t_near[ahead]
        U[ahead] = np.where(band, t_far, t_near + beta)[ahead]
        L[ahead] = np.where(band, np.inf, t_near + beta)[ahead]
        # The ray starts inside the sphere: maybe in the shell outside the mesh.
        inside = met & (t_near < t_min) & (t_far >= t_min)
        shell = band | (t_min <= t_near + beta) | (t_min >= t_far - beta)
        E[inside] = np.where(shell, t_min, t_far - beta)[inside]
        U[inside] = t_far[inside]
        may_miss = band | (t_min > t_far - beta)
        L[inside] = np.where(may_miss, np.inf, t_far)[inside]
        L[L > t_max] = np.inf
        out_of_range = E > t_max
    E[out_of_range] = np.inf
    U[out_of_range] = np.inf
    return E, U, L


def reach_with_slack(model, k, origin, direction, t_min, t_max, s, rho=None):
    """mesh_reach exactly and with float32 slack s (world): (E, U, L), (E_s, U_s, L_s), and our sphere's passage.

    The mesh lies between its ball rho and its ball outer (its vertices' noise
    puts outer a little above our unit sphere), so its reach is taken from those.
    """
    exact = passage(model, k, origin, direction)
    outer = model.outer[k]
    mesh = passage(model, k, origin, direction, radius=outer, rho=rho)
    E, U, L = mesh_reach(mesh, mesh.b >= mesh.rho, t_min, t_max)
    s_unit = s / model.sigma_min[k]
    grown = passage(model, k, origin, direction, grow=s_unit, radius=outer, rho=rho)
    band = grown.b >= grown.rho - s_unit
    E1, U1, L1 = mesh_reach(grown, band, t_min - s, t_max + s)
    E2, U2, L2 = mesh_reach(grown, band, t_min + s, t_max - s)
    with np.errstate(invalid="ignore"):
        loose = (np.fmin(E1, E2) - s, np.fmax(U1, U2) + s, np.fmax(L1, L2) + s)
    if rho is not None:
        exact = Passage(exact.t_near, exact.t_far, exact.b, exact.beta, mesh.rho, exact.d_unit)
    return (E, U, L), loose, exact


@dataclass
class Scan:
    """Every shape against a set of rays: what the classifier needs of all of them."""

    must_by: np.ndarray  # min L over shapes (exact)
    must_by_slack: np.ndarray  # min L over shapes (with slack)
    target_exact: tuple  # (E, U) of the Blender-hit shape, inf where none
    target_slack: tuple
    nearest_root: np.ndarray  # min over shapes of (first root + slack)
    certain_root: np.ndarray  # min first root over shapes the ray surely meets (b < 1 - slack)
    claimed_root: np.ndarray  # first root of our claimed shape, nan where none
    claimed_slack: np.ndarray


def scan_shapes(model, origin, direction, t_min, t_max, blender_k, ours_k, skip=None, extra_slack=0.0):
    """Run every shape over the rays (only the disagreeing few reach here): the pairs of a ray and a
    shape it can come near (scan_pairs), all at once, each ray's minima gathered over its pairs."""
    n = len(direction)
    must, must_s = np.full(n, np.inf), np.full(n, np.inf)
    te, tu, se, su = (np.full(n, np.inf) for _ in range(4))
    nearest, certain = np.full(n, np.inf), np.full(n, np.inf)
    claimed, claimed_s = np.full(n, np.nan), np.full(n, np.nan)
    extra = np.broadcast_to(np.asarray(extra_slack, dtype=np.float64), (n,))
    ray, k = scan_pairs(model, origin, direction, t_min, t_max, extra, (blender_k, ours_k))
    if len(ray):
        model.require(k)
        o, d, lo, hi = origin[ray], direction[ray], t_min[ray], t_max[ray]
        s = slack(model, k, o, lo) + extra[ray]
        (E, U, L), (E_s, U_s, L_s), p = reach_with_slack(model, k, o, d, lo, hi, s)
        root = ROBUST_ROOTS.nearest(p.t_near, p.t_far, lo, hi)
        if skip is not None:
            skipped = skip[ray] == k
            L, L_s, root = np.where(skipped, np.inf, L), np.where(skipped, np.inf, L_s), np.where(skipped, np.inf, root)
        np.minimum.at(must, ray, L)
        np.minimum.at(must_s, ray, L_s)
        np.minimum.at(nearest, ray, root + s)
        sure = p.b < 1.0 - s / model.sigma_min[k]
        np.minimum.at(certain, ray, np.where(sure, root - s, np.inf))
        hit_here = np.flatnonzero(blender_k[ray] == k)
        te[ray[hit_here]], tu[ray[hit_here]], se[ray[hit_here]], su[ray[hit_here]] = (
            E[hit_here], U[hit_here], E_s[hit_here], U_s[hit_here])
        mine = np.flatnonzero(ours_k[ray] == k)
        claimed[ray[mine]], claimed_s[ray[mine]] = root[mine], s[mine]
    return Scan(must, must_s, (te, tu), (se, su), nearest, certain, claimed, claimed_s)


# (ray, shape) pairs scan_pairs tests at a time: its temporaries stay some tens of MiB.
PAIR_CHUNK = 1 << 20


def scan_pairs(model, origin, direction, t_min, t_max, extra_slack, named):
    """(ray, shape) pairs to scan, each pair once: every shape whose ball (bound_radius grown by the
    largest slack any of these rays gives it) a ray's segment [0, t_max + slack] passes through, and
    each ray's shapes in `named` (index arrays, negative: none).
    A shape a ray does not come near has no root and no reach on it: it changes no minimum."""
    n = len(direction)
    if not n or not len(model):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    o_size = float(np.linalg.norm(origin, axis=-1).max()) if np.ndim(origin) > 1 else float(np.linalg.norm(origin))
    c_size = np.linalg.norm(model.centre, axis=1)
    finite_min = float(np.max(np.where(np.isfinite(t_min), np.abs(t_min), 0.0)))
    s_max = SLACK_ULPS * EPS32 * (2.0 * o_size + 2.0 * c_size + model.radius + finite_min) + float(extra_slack.max())
    grow = s_max / model.sigma_min
    radius = (model.bound_radius() + model.radius * grow) * (1.0 + 1e-9) + s_max
    far = t_max + float(s_max.max())
    ray, shape = [], []
    step = max(1, PAIR_CHUNK // len(model))
    for first in range(0, n, step):
        rows = np.arange(first, min(first + step, n))
        v = model.centre[None, :, :] - np.broadcast_to(origin, (n, 3))[rows, None, :]
        along = np.clip(np.einsum("rki,ri->rk", v, direction[rows]), 0.0, far[rows, None])
        gap = np.linalg.norm(v - along[..., None] * direction[rows, None, :], axis=2)
        r, k = np.nonzero(gap <= radius[None, :])
        ray.append(rows[r])
        shape.append(k)
    ours = [np.flatnonzero((k >= 0) & (k < len(model))) for k in named]
    ray += ours
    shape += [k[rows] for k, rows in zip(named, ours)]
    pairs = np.unique(np.concatenate(ray).astype(np.int64) * len(model) + np.concatenate(shape).astype(np.int64))
    return np.divmod(pairs, len(model))


def explain(scan, blender_k, blender_t):
    """Whether the model explains Blender's result exactly, and with slack."""
    t = np.where(blender_k == BLENDER_MISS, np.inf, blender_t)
    modelled = blender_k >= 0
    with np.errstate(invalid="ignore"):
        exact = scan.must_by >= t
        loose = scan.must_by_slack >= t
        exact &= ~modelled | ((scan.target_exact[0] <= t) & (t <= scan.target_exact[1]))
        loose &= ~modelled | ((scan.target_slack[0] <= t) & (t <= scan.target_slack[1]))
    return exact, loose


def class_of(exact, loose, claim_ok, blender_k):
    cls = np.full(len(exact), GENUINE, dtype=np.int8)
    cls[loose] = FLOAT32_SLACK
    cls[exact] = SILHOUETTE_BAND
    other = blender_k == OTHER_OBJECT
    cls[other & loose] = NOT_MODELLED
    cls[(blender_k == UNMATCHED) | ~claim_ok] = GENUINE
    return cls


@dataclass
class BlenderHits:
    shape: np.ndarray  # index into our shapes, or BLENDER_MISS / OTHER_OBJECT / UNMATCHED
    location: np.ndarray  # (n, 3), nan on a miss
    normal: np.ndarray  # (n, 3) world face normal as Blender returns it
    face: np.ndarray  # polygon index, -1 unknown
    unknown_objects: set  # names hit that the reading neither models nor reports skipped
    names: list = None  # per ray, the name of the object hit, None for a miss


@dataclass
class VerifyReport:
    """What verify_scene found. Arrays are (ny, nx), row 0 the bottom row."""

    scene: str
    nx: int
    ny: int
    primary_class: np.ndarray  # int8 class per pixel, UNCHECKED outside the sample
    shadow_class: np.ndarray  # worst class over the pixel's shadow rays, UNCHECKED where none
    fraction: np.ndarray  # |delta distance| / its bound on agreeing pixels, nan elsewhere
    primary_counts: dict
    shadow_counts: dict
    worst_fraction: float = 0.0
    worst_pixel: tuple = None
    primary_rays: int = 0
    shadow_rays: int = 0
    time_ours: float = float("nan")  # our whole trace (shading included)
    rays_ours: int = 0  # primary samples our trace shot
    time_blender: float = 0.0  # inside scene.ray_cast only
    time_verify: float = 0.0  # everything verify did besides our trace
    unknown_objects: list = field(default_factory=list)
    camera_mismatches: int = 0  # pixels whose ray is not Blender's (counted genuine)
    skipped: list = field(default_factory=list)
    image_name: str = None
    notes: list = field(default_factory=list)
    shapes_traced: int = 0  # the shapes our trace modelled (reading.sources): with none, nothing was verified

    @property
    def genuine(self):
        return self.primary_counts["genuine"] + self.shadow_counts["genuine"]

    @property
    def traced_nothing(self):
        return self.shapes_traced == 0

    @property
    def ok(self):
        """No genuine mismatch, and something traced: a scene of skipped objects only does not pass."""
        return self.genuine == 0 and not self.traced_nothing

    def verdict(self):
        if self.traced_nothing:
            return "NOTHING TRACED: no object in the scene is one our tracer renders"
        return "OK" if self.ok else f"{self.genuine} GENUINE MISMATCHES"

    @property
    def rays_per_second_blender(self):
        total = self.primary_rays + self.shadow_rays
        return total / self.time_blender if self.time_blender > 0 else float("nan")

    @property
    def rays_per_second_ours(self):
        return self.rays_ours / self.time_ours if self.time_ours > 0 else float("nan")

    @property
    def overhead_ratio(self):
        """Time verify spent (our trace excluded) over the time inside ray_cast."""
        return self.time_verify / self.time_blender if self.time_blender > 0 else float("nan")

    def summary(self):
        def counts(c):
            return ", ".join(f"{name} {c[name]}" for name in CLASSES)

        lines = [
            f"Verify '{self.scene}' ({self.nx} x {self.ny}): {self.verdict()}",
            f"  primary rays {self.primary_rays}: {counts(self.primary_counts)}",
            f"  shadow rays {self.shadow_rays}: {counts(self.shadow_counts)}",
        ]
        if self.worst_pixel is not None:
            lines.append(f"  largest |delta t| / bound: {self.worst_fraction:.3g} at pixel (i, j) = {self.worst_pixel}")
        lines.append(
            f"  speed: ours {self.rays_per_second_ours:,.0f} rays/s, Blender ray_cast {self.rays_per_second_blender:,.0f} rays/s; "
            f"verify took {self.overhead_ratio:.2f} x the ray_cast time"
        )
        if self.camera_mismatches:
            lines.append(f"  {self.camera_mismatches} pixels look elsewhere than Blender's camera does")
        if self.unknown_objects:
            lines.append(f"  hit but neither modelled nor reported skipped: {', '.join(self.unknown_objects)}")
        if self.skipped:
            lines.append("  not modelled: " + "; ".join(f"{name} ({reason})" for name, reason in self.skipped))
        lines.extend(f"  {note}" for note in self.notes)
        return lines

    def to_dict(self):
        return {
            "scene": self.scene, "nx": self.nx, "ny": self.ny, "ok": self.ok, "genuine": self.genuine,
            "shapes_traced": self.shapes_traced,
            "primary_rays": self.primary_rays, "shadow_rays": self.shadow_rays,
            "primary": dict(self.primary_counts), "shadow": dict(self.shadow_counts),
            "worst_fraction": self.worst_fraction,
            "worst_pixel": list(self.worst_pixel) if self.worst_pixel is not None else None,
            "rays_per_second_ours": self.rays_per_second_ours, "rays_per_second_blender": self.rays_per_second_blender,
            "time_ours": self.time_ours, "time_blender": self.time_blender, "time_verify": self.time_verify,
            "overhead_ratio": self.overhead_ratio, "camera_mismatches": self.camera_mismatches,
            "genuine_pixels": [list(map(int, ij[::-1])) for ij in np.argwhere(
                (self.primary_class == GENUINE) | (self.shadow_class == GENUINE))[:100]],
            "unknown_objects": list(self.unknown_objects), "skipped": [list(s) for s in self.skipped],
            "image": self.image_name, "notes": list(self.notes),
        }

    def to_json(self, **kwargs):
        def finite(x):
            return None if isinstance(x, float) and not np.isfinite(x) else x

        data = {key: finite(value) for key, value in self.to_dict().items()}
        return json.dumps(data, **kwargs)


def error_image_rgba(report):
    """(ny, nx, 4) float32 picture of a VerifyReport: the view mode 'ERROR'.

    Each checked pixel shows its worst class over its primary and shadow rays:
    agreeing pixels in grey, brighter the closer |delta t| comes to its bound
    (0.1 at 0, 0.6 at the bound); silhouette band blue, not modelled purple,
    float32 slack yellow, genuine mismatch red. Unchecked pixels are transparent.
    """
    both = np.stack((report.primary_class, report.shadow_class))
    rank = np.where(both >= 0, SEVERITY[np.maximum(both, 0)], -1)
    pick = np.argmax(rank, axis=0)
    worst = np.where(pick == 0, report.primary_class, report.shadow_class)
    worst = np.where(rank.max(axis=0) < 0, UNCHECKED, worst)
    rgba = np.zeros((report.ny, report.nx, 4), dtype=np.float32)
    checked = worst >= 0
    rgba[checked, :3] = CLASS_COLOURS[worst[checked]]
    rgba[checked, 3] = 1.0
    agree = worst == AGREE
    level = 0.1 + 0.5 * np.clip(np.nan_to_num(report.fraction[agree]), 0.0, 1.0)
    rgba[agree, :3] = level[:, None]
    return rgba


def sample_pixels(nx, ny, max_rays, seed=0):
    """Flat pixel indices: all, or max_rays of them stratified over the raster."""
    total = nx * ny
    if max_rays is None or max_rays >= total:
        return np.arange(total)
    if max_rays < 1:
        raise VerifyError("max_rays must be at least 1")
    m = int(max_rays)
    jitter = np.random.default_rng(seed).random(m)
    return np.unique(((np.arange(m) + jitter) * total / m).astype(np.int64))


def _gather_normals(model, shape, face, world_normal, rows):
    """Unit-space face normals of Blender's hits (from the mesh's own polygons)."""
    out = np.full((len(rows), 3), np.nan)
    k, f = shape[rows], face[rows]
    for kk in np.unique(k):
        these = np.flatnonzero(k == kk)
        table = model.face_normals[kk]
        valid = (table is not None) & (f[these] >= 0)
        if table is not None:
            valid = valid & (f[these] < len(table))
            out[these[valid]] = table[f[these[valid]]]
        rest = these[~valid]
        if len(rest):  # no polygon to look up: Blender's world normal, taken to the unit space
            n = world_normal[rows[rest]] @ model.matrix[kk]
            out[rest] = n / np.linalg.norm(n, axis=1)[:, None]
    return out


def coincident(model, a, b):
    """Whether shapes a and b (index arrays; negative: none) are one sphere twice: parts of one
    object at one place and size (a Mirror onto itself, an Array with no offset), within float32."""
    both = (a >= 0) & (b >= 0) & (a != b)
    out = np.zeros(len(a), dtype=bool)
    if not both.any():
        return out
    i, j = a[both], b[both]
    names = np.array(model.names, dtype=object)
    scale = SLACK_ULPS * EPS32 * (np.linalg.norm(model.centre[i], axis=1) + model.radius[i])
    same_place = np.linalg.norm(model.centre[i] - model.centre[j], axis=1) <= scale
    same_shape = np.abs(model.matrix[i] - model.matrix[j]).max(axis=(1, 2)) <= scale
    out[both] = (names[i] == names[j]) & same_place & same_shape
    return out


def _hit_face_rho(model, k, face):
    """Per ray: the plane distance of the face Blender hit on shape k[i], else the shape's rho."""
    rho = model.rho[k].copy()
    for kk in np.unique(k):
        table = model.face_rho[kk]
        if table is None:
            continue
        these = np.flatnonzero((k == kk) & (face >= 0) & (face < len(table)))
        own = table[face[these]]
        rho[these] = np.where(np.isfinite(own), np.minimum(own, 1.0), rho[these])
    return rho


def camera_agrees(o, d, o_bl, d_bl, frame_width):
    """Our viewing rays are Blender's to float32 precision (its camera matrices are float32).

    Directions: 8 ulps (corner rounding, rotation rounding, normalising).
    Origins: 8 ulps of the coordinates and of the frame's width (orthographic offsets).
    """
    angle_ok = np.linalg.norm(d - d_bl, axis=1) <= CAMERA_ULPS * EPS32
    scale = np.linalg.norm(o_bl, axis=1) + frame_width
    origin_ok = np.linalg.norm(o - o_bl, axis=1) <= CAMERA_ULPS * EPS32 * scale
    return angle_ok & origin_ok


def check_primary(model, o, d, t_min, t_max, ours_k, ours_t, ours_n, bl):
    """Class of each primary ray and |delta t| / bound where they agree."""
    n = len(d)
    cls = np.full(n, GENUINE, dtype=np.int8)
    fraction = np.full(n, np.nan)
    blender_t = np.einsum("ij,ij->i", bl.location - o, d)
    model.require(ours_k)
    model.require(bl.shape)
    both_miss = (ours_k == MISS) & (bl.shape == BLENDER_MISS)
    cls[both_miss] = AGREE
    matched = (ours_k >= 0) & ((bl.shape == ours_k) | coincident(model, ours_k, bl.shape))
    rays = (o, d, t_min, t_max, ours_k, ours_t, ours_n, bl, blender_t)
    same = np.flatnonzero(matched)
    if len(same):
        cls[same], fraction[same] = _classify_matched(model, same, *rays)
    rest = np.flatnonzero(~both_miss & ~matched)
    if len(rest):
        cls[rest] = _classify_rest(model, rest, *rays)
    return cls, fraction


def _classify_matched(model, same, o, d, t_min, t_max, ours_k, ours_t, ours_n, bl, blender_t):
    """check_primary's rays `same` (ours and Blender's on one shape): their class and fraction."""
    k = ours_k[same]
    s = slack(model, k, o[same], t_min[same])
    # The bounds of the very face Blender met (its own plane distance), else the shape's.
    rho = _hit_face_rho(model, k, bl.face[same])
    (E, U, _), (E_s, U_s, _), p = reach_with_slack(model, k, o[same], d[same], t_min[same], t_max[same], s, rho)
    root = ROBUST_ROOTS.nearest(p.t_near, p.t_far, t_min[same], t_max[same])
    t_o, t_b = ours_t[same], blender_t[same]
    with np.errstate(invalid="ignore"):
        distance_ok = (np.abs(t_o - root) <= s) & (E_s <= t_b) & (t_b <= U_s)
        delta = t_b - t_o
        # The bound on each side, from our sphere's own root (E <= root <= U).
        fraction = np.where(delta >= 0, delta / (U - root + s), -delta / (root - E + s))
    # The face Blender meets lies under a cap of the sphere that holds our hit point.
    ours_unit = np.einsum("nji,nj->ni", model.matrix[k], ours_n[same])  # M^T n
    ours_unit /= np.linalg.norm(ours_unit, axis=1)[:, None]
    face_unit = _gather_normals(model, bl.shape, bl.face, bl.normal, same)
    cos_angle = np.einsum("ij,ij->i", ours_unit, face_unit)
    # Only an entry can be compared with an entry, an exit with an exit (a ray
    # starting between mesh and sphere enters the mesh where we leave the
    # sphere). A mesh whose faces point inwards is never compared: no false alarm.
    same_side = np.sign(np.einsum("ij,ij->i", p.d_unit, ours_unit)) == np.sign(
        np.einsum("ij,ij->i", p.d_unit, face_unit))
    allowed = np.arccos(np.clip(p.rho, -1.0, 1.0)) + model.normal_slack[k] + s / model.sigma_min[k]
    with np.errstate(invalid="ignore"):
        normal_ok = ~same_side | (np.arccos(np.clip(cos_angle, -1.0, 1.0)) <= allowed)
        cls = np.where(distance_ok & normal_ok, AGREE, GENUINE).astype(np.int8)
        # Blender on the far side of the mesh we both meet, our hit right: through a crack at an edge?
        through = (cls == GENUINE) & (np.abs(t_o - root) <= s) & (t_b >= p.t_far - p.beta - s)
    excuse_cracks(model, cls, through, k, o[same], d[same], t_o)
    return cls, fraction


def _classify_rest(model, rest, o, d, t_min, t_max, ours_k, ours_t, ours_n, bl, blender_t):
    """check_primary's rays `rest` (not both missing, not on one shape): their class."""
    scan = scan_shapes(model, o[rest], d[rest], t_min[rest], t_max[rest], bl.shape[rest], ours_k[rest])
    t_o, k_o = ours_t[rest], ours_k[rest]
    with np.errstate(invalid="ignore"):
        claim_ok = np.where(
            k_o >= 0,
            (np.abs(t_o - scan.claimed_root) <= scan.claimed_slack) & (t_o <= scan.nearest_root + scan.claimed_slack),
            ~np.isfinite(scan.certain_root),
        )
    exact, loose = explain(scan, bl.shape[rest], blender_t[rest])
    cls = class_of(exact, loose, claim_ok, bl.shape[rest])
    # Our hit right, Blender's beyond it or none: through a crack at an edge?
    with np.errstate(invalid="ignore"):
        through = (cls == GENUINE) & (k_o >= 0) & claim_ok & ~(blender_t[rest] <= t_o)
    excuse_cracks(model, cls, through, k_o, o[rest], d[rest], t_o)
    return cls


def excuse_cracks(model, cls, through, k, o, d, t):
    """cls FLOAT32_SLACK for the rays `through` (a mask: our hit on shape k at t right, Blender's
    beyond it) that pass within Blender's float32 slack of an edge of k's mesh (near_mesh_edge):
    its triangle test may let them fall between two faces (docs/verify.md, "Cracks at edges")."""
    rows = np.flatnonzero(through)
    if len(rows):
        near = near_mesh_edge(model, k[rows], o[rows], d[rows], slack(model, k[rows], o[rows], t[rows]))
        cls[rows[near]] = FLOAT32_SLACK


def check_primary_with_solids(model, solid_check, o, d, t_min, t_max, ours_k, ours_t, ours_n, bl):
    """check_primary, and the rays that meet our flat and convex solids by verify_solids: the spheres'
    model sees the solids as objects it does not model, then verify_solids decides those rays."""
    if solid_check is None:
        return check_primary(model, o, d, t_min, t_max, ours_k, ours_t, ours_n, bl)
    solid_check.remap(bl)
    n = solid_check.n_spheres
    spheres_only = BlenderHits(np.where(bl.shape >= n, OTHER_OBJECT, bl.shape), bl.location, bl.normal, bl.face,
                               bl.unknown_objects, bl.names)
    on_solid = ours_k >= n
    cls, fraction = check_primary(model, o, d, t_min, t_max, np.where(on_solid, MISS, ours_k),
                                  np.where(on_solid, np.inf, ours_t), ours_n, spheres_only)
    blender_t = np.einsum("ij,ij->i", bl.location - o, d)
    verify_solids.classify_primary(solid_check, cls, fraction, o, d, t_min, t_max, ours_k, ours_t, bl, blender_t)
    return cls, fraction


def shadow_origins(model, k, p, n_out, l):
    """Where Blender's shadow ray starts: off the mesh, on the side the ray goes.

    A ray re-cast from a surface hits it again at t in [0, float32 slack], so a
    ray leaving the sphere starts at c + outer (1 + 2 s_u)(p - c), outside the
    ball the mesh lies in (its vertices' noise puts that a little beyond our
    sphere) by twice Blender's error (unit space); one going in starts at
    c + rho (1 - 2 s_u)(p - c), inside the ball the mesh surely holds. The
    shift |q - p| joins the slack of the classification.
    """
    s_unit = slack(model, k, p) / model.sigma_min[k]
    leaving = np.einsum("ij,ij->i", l, n_out) > 0
    scale = np.where(leaving, model.outer[k] * (1.0 + 2.0 * s_unit), model.rho[k] * (1.0 - 2.0 * s_unit))
    c = model.centre[k]
    q = c + scale[:, None] * (p - c)
    return q, np.linalg.norm(q - p, axis=1), leaving


def solid_shadow_origins(model, solid_check, k, p, n, n_out, l):
    """shadow_origins for rays from spheres and solids alike: a ray from a solid starts off it by twice
    ray_cast_bound along the normal on the light's side (n, the side the viewing ray saw)."""
    if solid_check is None:
        return shadow_origins(model, k, p, n_out, l)
    q, shift, leaving = p.copy(), np.zeros(len(p)), np.ones(len(p), dtype=bool)
    on_sphere = np.flatnonzero(k < solid_check.n_spheres)
    if len(on_sphere):
        q[on_sphere], shift[on_sphere], leaving[on_sphere] = shadow_origins(
            model, k[on_sphere], p[on_sphere], n_out[on_sphere], l[on_sphere])
    on_solid = np.flatnonzero(k >= solid_check.n_spheres)
    shift[on_solid] = 2.0 * solid_check.bound(k[on_solid] - solid_check.n_spheres, p[on_solid], p[on_solid])
    q[on_solid] = p[on_solid] + shift[on_solid, None] * n[on_solid]
    return q, shift, leaving


def shadow_classes(model, o, d, rays, skip, differ, bl, ours, k, shift, leaving):
    """The class of each shadow ray `differ` (from o along d, of the ray batch `rays`) on which our
    tracer and Blender's hits `bl` disagree, judged by the spheres' model; k: its own shape, shift:
    how far Blender's cast was moved off the surface, leaving: whether that left our own mesh."""
    t_min, t_max = rays.t_min[differ], rays.t_max[differ]
    scan = scan_shapes(model, o, d, t_min, t_max, bl.shape[differ], np.full(len(differ), MISS),
                       skip=skip[differ], extra_slack=shift)
    t_b = np.einsum("ij,ij->i", bl.location[differ] - o, d)
    with np.errstate(invalid="ignore"):
        # ours blocked: some shape must meet the ray in range; ours clear: none surely does.
        claim_ok = np.where(ours[differ], np.isfinite(scan.nearest_root) & (scan.nearest_root >= t_min),
                            ~np.isfinite(scan.certain_root))
    exact, loose = explain(scan, bl.shape[differ], t_b)
    own = bl.shape[differ] == k
    claim_ok &= ~(own & leaving)  # the offset must have left our own mesh behind
    return class_of(exact, loose, claim_ok, bl.shape[differ])


def counts_of(cls):
    return {name: int(np.count_nonzero(cls == c)) for c, name in enumerate(CLASSES)}


def worst_class_per_pixel(n_pixels, pixel, cls):
    """Per pixel, the most severe class of its rays (`pixel`, `cls`: one entry a ray), UNCHECKED without."""
    per_pixel = np.full(n_pixels, UNCHECKED, dtype=np.int8)
    if len(pixel):
        rank = np.full(n_pixels, -1)
        np.maximum.at(rank, pixel, SEVERITY[cls])
        from_rank = np.argsort(SEVERITY)
        per_pixel[rank >= 0] = from_rank[rank[rank >= 0]]
    return per_pixel


def report_notes(model, reading, settings):
    """What the report says it could not check, and why."""
    notes = [f"'{name}': {problem}, so no silhouette band is allowed for it" for name, problem in model.off_mesh]
    if not settings.shadows:
        notes.append("shadows are off in the settings: our tracer casts no shadow rays to verify")
    elif not len(reading.data.lights):
        notes.append("the scene has no lights: no shadow rays to verify")
    elif not reading.data.casts_shadow.all():
        notes.append("some objects cast no shadow (their shadow visibility is off): Blender's first hit "
                     "cannot tell what blocks behind them, so shadow rays are not verified")
    if not reading.data.lights.casts_shadow.all():
        notes.append("lights whose shadow switch is off cast no shadow rays: nothing to verify for them")
    if reading.data.materials.has_mirror or reading.data.materials.has_glass:
        notes.append("reflected and refracted rays are not verified: only viewing and shadow rays are")
    if any(reading.data.lights.is_soft(k) for k in range(len(reading.data.lights))):
        notes.append("shadow rays are verified towards each light's centre (its 1-sample shadow)")
    return notes
