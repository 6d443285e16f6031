"""Spheres and ellipsoids, and their intersection with rays (4.4.1).

A shape is the unit sphere under an affine map x -> M x + c. A sphere has
M = R * (a rotation); anything else is an ellipsoid (a Blender object scaled
non-uniformly), which is intersected in the unit sphere's space: the ray
parameter t is the same in both spaces, so distances stay in world units.

Two ways to find the roots of A t^2 + B t + C = 0:

- textbook: the lecture's formula, t = (-B -+ sqrt(B^2 - 4AC)) / (2A). It loses
  every digit when a small sphere is far away or a huge one is close.
- robust (Ray Tracing Gems, 2019, chapter 7): the discriminant from the ray's
  perpendicular distance to the centre, and the two roots from
  q = -(b' + sign(b') sqrt(...)) as c/q and q/a, so neither root is a
  difference of nearly equal numbers.

Each is a RootMethod (ROBUST_ROOTS, TEXTBOOK_ROOTS; Settings.root_method picks
one by its name), which owns its roots, the one nearest-root rule (the root a ray
meets first in its range) and its rounding slack, from which core.margins derives
every culling margin. This module is the only place these formulas live: the
aggregate's paths (core.accel) ask the method they are given, or say in one line
which rearrangement of its roots they evaluate. nearest_hit and any_hit here are the definitions, every shape
tested against every ray; core.aggregate answers the same questions fast.
"""

import math
from dataclasses import dataclass

import numpy as np

from . import margins, vectors
from .errors import UserError
from .hit import MISS, HitRecord
from .vectors import dot

ROBUST = "robust"  # the root methods' names, as Settings.method gives them
TEXTBOOK = "textbook"

# A map counts as a sphere when M^T M = R^2 I to this relative tolerance.
_SPHERE_TOLERANCE = 1e-9


class GeometryError(UserError, ValueError):
    """Shape data that cannot be intersected."""


def textbook_roots(e, d, c, R):
    """The lecture's A, B, C, D, t1, t2 for rays e + t d and a sphere (c, R).

    All arrays broadcast; t1 = (-B + sqrt(D)) / 2A, t2 = (-B - sqrt(D)) / 2A,
    nan where D < 0.
    """
    e_c = e - c
    A = dot(d, d)
    B = 2.0 * dot(d, e_c)
    C = dot(e_c, e_c) - R * R
    D = B * B - 4.0 * A * C
    with np.errstate(invalid="ignore"):
        sqrt_D = np.sqrt(D)
    t1 = (-B + sqrt_D) / (2.0 * A)
    t2 = (-B - sqrt_D) / (2.0 * A)
    return A, B, C, D, t1, t2


def robust_roots(o, d, c, R):
    """Near and far roots (t_near <= t_far) of rays o + t d against (c, R).

    Ray Tracing Gems chapter 7; nan where the ray misses. d need not be unit.
    """
    f = o - c
    return robust_roots_of_offset(f, d, dot(d, d), dot(f, d), dot(f, f), R)


def robust_c(f_dot_f, R):
    """The robust roots' c = |f|^2 - R^2 (f = o - c) from f.f: a product of sum and difference
    keeps it accurate when |f| ~ R."""
    f_len = np.sqrt(f_dot_f)
    return (f_len - R) * (f_len + R)


def robust_roots_of_offset(f, d, a, b_prime, f_dot_f, R, c_coef=None):
    """robust_roots from f = o - c and its dot products a = d.d, b' = f.d and f.f, for a caller
    that has them already (a pair test that screened with them): the same numbers. c_coef:
    robust_c(f.f, R), for a caller that has that too (rays from one point, f and c per shape;
    f_dot_f is then not used)."""
    # f_perp: the part of f across the ray; |f_perp| is the ray's distance to c.
    f_perp = f - (b_prime / a)[..., None] * d
    dist_perp = np.sqrt(dot(f_perp, f_perp))
    # Products of sums and differences keep r^2 - x^2 accurate when x ~ r.
    discriminant = a * (R - dist_perp) * (R + dist_perp)
    if c_coef is None:
        c_coef = robust_c(f_dot_f, R)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = -(b_prime + np.copysign(np.sqrt(discriminant), b_prime))
        t_a = c_coef / q
        t_b = q / a
    return np.fmin(t_a, t_b), np.fmax(t_a, t_b)


class RootMethod:
    """A way to find a ray's roots against a sphere: its roots, its one nearest-root rule and how far
    its rounding can carry a hit beyond the sphere. Every path asks the one it is given
    (Settings.root_method turns the settings' name into it).

    geometric: the discriminant is the ray's perpendicular distance to the centre, from
    f = o - c and f.d, so the fast paths' geometric tests (a ray's gap to the centre, a ball's
    near distance, a grid reusing f and C) round as the roots do. A method that is not
    geometric has its pairs decided by its own arithmetic (roots).
    """

    name = ""
    geometric = False

    def __repr__(self):
        return f"<{self.name} roots>"

    def roots(self, o, d, c, R):
        """Near and far roots (t_near <= t_far) of rays o + t d against (c, R), nan on a miss."""
        raise NotImplementedError

    def C(self, f_dot_f, R):
        """C = |f|^2 - R^2 (f = o - c) as this method computes it."""
        raise NotImplementedError

    @staticmethod
    def nearest(t_near, t_far, t_min, t_max):
        """The nearest-root rule: the nearest root in [t_min, t_max], else inf (the far one when inside)."""
        with np.errstate(invalid="ignore"):
            t = np.where(t_near >= t_min, t_near, t_far)
            ok = (t >= t_min) & (t <= t_max)
        return np.where(ok, t, np.inf)

    def rounding_slack(self, eps, scale, condition=1.0):
        """How far beyond its bounding sphere a shape's exact test, in the float type of eps, can still
        meet a ray, for rays and shapes with |o - c| + R <= scale: the margin a culling test adds.

        condition: cond(M) of an ellipsoid's map (per shape or the largest; 1 for a sphere).
        Robust roots: 16 eps scale (the rounding of f, f.d and the perpendicular distance).
        An ellipsoid is solved in the unit sphere's space, where |f_u| <= cond |f| / R: the same
        terms there and the map's own rounding, eps cond |f_u| (tests/core/test_ellipsoids.py),
        scaled back by at most R: cond times the sphere's terms, plus eps cond^2 scale
        (docs/core-accuracy.md, "Culling margins").
        """
        cond = np.asarray(condition, dtype=np.float64)
        return (margins.ROUNDING_ULPS * eps * cond * scale
                + np.where(cond > 1.0, eps * cond * cond * scale, 0.0))


class RobustRoots(RootMethod):
    """Ray Tracing Gems chapter 7 (robust_roots)."""

    name = ROBUST
    geometric = True

    def roots(self, o, d, c, R):
        return robust_roots(o, d, c, R)

    def C(self, f_dot_f, R):
        return robust_c(f_dot_f, R)

    @staticmethod
    def roots_of_offset(f, d, a, b_prime, f_dot_f, R, c_coef=None):
        """The roots from f = o - c and its dot products (robust_roots_of_offset)."""
        return robust_roots_of_offset(f, d, a, b_prime, f_dot_f, R, c_coef)


class TextbookRoots(RootMethod):
    """The lecture's t = (-B -+ sqrt(B^2 - 4AC)) / (2A) (textbook_roots)."""

    name = TEXTBOOK

    def roots(self, o, d, c, R):
        *_, t1, t2 = textbook_roots(o, d, c, R)
        return np.fmin(t1, t2), np.fmax(t1, t2)

    def C(self, f_dot_f, R):
        return f_dot_f - R * R

    def rounding_slack(self, eps, scale, condition=1.0):
        """RootMethod's, and: D = B^2 - 4AC carries 16 eps (|f|^2 + R^2), so a ray is met up to
        sqrt(R^2 + 16 eps (|f|^2 + R^2)) <= R + 4 sqrt(eps) scale from the centre."""
        cond = np.asarray(condition, dtype=np.float64)
        return (super().rounding_slack(eps, scale, condition)
                + margins.TEXTBOOK_ROOT_ULPS * math.sqrt(eps) * cond * scale)


ROBUST_ROOTS = RobustRoots()
TEXTBOOK_ROOTS = TextbookRoots()
ROOT_METHODS = {method.name: method for method in (ROBUST_ROOTS, TEXTBOOK_ROOTS)}
METHODS = tuple(ROOT_METHODS)


def _product_3x3(x, y):
    """x @ y for (n, 3, 3) stacks, written out (numpy's matmul of small stacks goes to BLAS)."""
    return np.stack([np.stack([x[:, i, 0] * y[:, 0, j] + x[:, i, 1] * y[:, 1, j] + x[:, i, 2] * y[:, 2, j]
                               for j in range(3)], axis=1) for i in range(3)], axis=1)


def inverse_3x3(m):
    """The inverses of (n, 3, 3) matrices in closed form: the columns of M^-1 are (b x c, c x a,
    a x b) / det M for M's rows a, b, c, then one step of refinement X + X (I - M X), which takes the
    adjugate's error (growing as cond(M)^2) to within 4 cond(M) eps of LAPACK's
    (tests/core/test_ellipsoids.py). np.linalg.inv hands each 3x3 to LAPACK, whose BLAS threads
    waited 0.16-1.7 s for a busy core on 487 matrices (docs/speed.md). Spheres never use it."""
    a, b, c = m[:, 0], m[:, 1], m[:, 2]
    columns = []
    for x, y in ((b, c), (c, a), (a, b)):
        columns.append(np.stack((x[:, 1] * y[:, 2] - x[:, 2] * y[:, 1], x[:, 2] * y[:, 0] - x[:, 0] * y[:, 2],
                                 x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]), axis=1))
    det = a[:, 0] * columns[0][:, 0] + a[:, 1] * columns[0][:, 1] + a[:, 2] * columns[0][:, 2]
    inverse = np.stack(columns, axis=2) / det[:, None, None]
    return inverse + _product_3x3(inverse, np.eye(3) - _product_3x3(m, inverse))


@dataclass(frozen=True)
class Shapes:
    """n spheres or ellipsoids: world point = matrix @ unit-sphere point + centre.

    matrix is (n, 3, 3); radius is the bounding radius (largest singular value),
    equal to the sphere radius R for a sphere; condition is cond(M), 1 for a sphere.
    """

    centre: np.ndarray
    matrix: np.ndarray

    def __post_init__(self):
        centre = np.asarray(self.centre, dtype=np.float64).reshape(-1, 3)
        matrix = np.asarray(self.matrix, dtype=np.float64).reshape(-1, 3, 3)
        if len(centre) != len(matrix):
            raise GeometryError("centre and matrix counts differ")
        if not (np.isfinite(centre).all() and np.isfinite(matrix).all()):
            raise GeometryError("shape data are not finite")
        singular = np.linalg.svd(matrix, compute_uv=False) if len(matrix) else np.zeros((0, 3))
        if len(matrix) and singular[:, -1].min() <= 0.0:
            raise GeometryError("a shape is degenerate (zero scale)")
        object.__setattr__(self, "centre", centre)
        object.__setattr__(self, "matrix", matrix)
        radius = singular[:, 0] if len(matrix) else np.zeros(0)
        object.__setattr__(self, "radius", radius)
        # cond(M) = s_max / s_min: how much an ellipsoid's exact test rounds beyond a sphere's (1 for one).
        object.__setattr__(self, "condition", singular[:, 0] / singular[:, -1] if len(matrix) else np.zeros(0))
        inverse = inverse_3x3(matrix)
        object.__setattr__(self, "inverse", inverse)
        # Normals go by the inverse transpose: n ~ M^-T M^-1 (p - c).
        object.__setattr__(self, "normal_matrix", np.einsum("nji,njk->nik", inverse, inverse))
        is_sphere = np.ones(len(matrix), dtype=bool)
        if len(matrix):
            is_sphere = (singular[:, 0] - singular[:, -1]) <= _SPHERE_TOLERANCE * singular[:, 0]
        object.__setattr__(self, "is_sphere", is_sphere)

    @classmethod
    def spheres(cls, centres, radii):
        centres = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
        radii = np.asarray(radii, dtype=np.float64).reshape(-1)
        if len(radii) and not (radii > 0).all():
            raise GeometryError("sphere radii must be positive")
        return cls(centres, radii[:, None, None] * np.eye(3))

    def __len__(self):
        return len(self.centre)


def shape_distances(shapes, k, origin, direction, t_min, t_max, method=ROBUST_ROOTS, dtype=np.float64):
    """Distance to shape k along each ray, inf where it is missed or out of range.

    origin/direction broadcast against each other with a trailing axis of 3;
    direction is unit length in world space.
    """
    o = np.asarray(origin, dtype=dtype)
    d = np.asarray(direction, dtype=dtype)
    if shapes.is_sphere[k]:
        c = shapes.centre[k].astype(dtype)
        R = dtype(shapes.radius[k])
        t_near, t_far = method.roots(o, d, c, R)
    else:
        o_unit, d_unit = unit_space(shapes.inverse[k].astype(dtype), shapes.centre[k].astype(dtype), o, d)
        t_near, t_far = method.roots(o_unit, d_unit, np.zeros(3, dtype), dtype(1.0))
    return method.nearest(t_near.astype(np.float64, copy=False), t_far.astype(np.float64, copy=False), t_min, t_max)


def unit_space(inverse, centre, o, d):
    """Rays o + t d in the unit sphere's space of an ellipsoid: M^-1 (o - c), M^-1 d.

    Written out as sums of products, so one shape's inverse (3, 3) and a
    gathered inverse per ray (n, 3, 3) give the same numbers (a matrix
    product's rounding depends on its shape).
    """
    f = o - centre

    def apply(v):
        out = np.empty(np.broadcast_shapes(v.shape, inverse.shape[:-1]), dtype=v.dtype)
        for i in range(3):
            out[..., i] = inverse[..., i, 0] * v[..., 0] + inverse[..., i, 1] * v[..., 1] + inverse[..., i, 2] * v[..., 2]
        return out

    return apply(f), apply(d)


def own_shape_distances(shapes, k, origin, direction, t_min, t_max, method=ROBUST_ROOTS, dtype=np.float64):
    """Distance from each ray to its own shape k[row] (inf where it misses it): (ray, shape) pairs.

    The same arithmetic, element by element, as shape_distances of that shape,
    so a fast path that pairs rays with candidate shapes reports the very
    distance the definition does.
    """
    k = np.asarray(k)
    o = np.asarray(origin, dtype=dtype)
    d = np.asarray(direction, dtype=dtype)
    t = np.empty(len(k))
    spheres = shapes.is_sphere[k]
    groups = [(np.flatnonzero(spheres), True), (np.flatnonzero(~spheres), False)]
    for rows, sphere in groups:
        if len(rows) == 0:
            continue
        if len(rows) == len(k):
            rows = slice(None)  # one kind only: views, not copies
        whole = isinstance(rows, slice)
        o_rows = o if o.shape[0] != len(k) or whole else vectors.rows(o, rows)
        d_rows = d if whole else vectors.rows(d, rows)
        centre = vectors.rows(shapes.centre, k[rows]).astype(dtype)
        if sphere:
            t_near, t_far = method.roots(o_rows, d_rows, centre, shapes.radius[k[rows]].astype(dtype))
        else:
            o_unit, d_unit = unit_space(shapes.inverse[k[rows]].astype(dtype), centre, o_rows, d_rows)
            t_near, t_far = method.roots(o_unit, d_unit, np.zeros(3, dtype), dtype(1.0))
        t[rows] = method.nearest(t_near.astype(np.float64, copy=False), t_far.astype(np.float64, copy=False),
                             np.broadcast_to(t_min, len(k))[rows], np.broadcast_to(t_max, len(k))[rows])
    return t


def may_meet(o, d, centre, R, dtype):
    """False where a ray o + t d (unit d) clearly passes outside the ball (centre, R): a screen.

    The ray's squared distance from the centre is |f|^2 - (f.d)^2 (f = o - c),
    the textbook's C - B^2 / 4A rearranged. In float64 it is kept when within
    16 eps of |f|^2 + R^2 of R^2, eps the exact test's float type: more than
    the rounding of this screen or of either root method, so a pair it drops
    is one the exact test misses too.
    """
    f = o - centre
    return may_meet_at_offset(dot(f, f), dot(f, d), R, dtype)


def may_meet_at_offset(f_dot_f, f_dot_d, R, dtype):
    """may_meet from f.f and f.d (f = o - c), for a caller that has them."""
    R2 = R * R
    return f_dot_f - f_dot_d * f_dot_d <= margins.screen_limit(f_dot_f, R2, dtype)


def candidates_in_sweep(shapes, points, towards_point=None, direction=None, extent=0.0, spread=0.0):
    """Indices of shapes that could block segments from `points` to a light.

    The segments either converge on one point (a point or spot light) or run
    along one direction to infinity (a sun). Either way they stay inside the
    ball around `points` swept along one segment from the ball's centre, so a
    shape whose bounding sphere is farther from that segment than the two radii
    together cannot block any of them. Sampled lights widen the sweep: segments
    ending anywhere within `extent` of the light's point stay within the larger
    of the two radii (here their sum); rays within a cone of half angle a
    about `direction` drift at most tan(a) = `spread` across per unit along.
    """
    if len(shapes) == 0 or len(points) == 0:
        return np.zeros(0, dtype=np.intp)
    if not np.isfinite(spread):
        return np.arange(len(shapes))
    # Column by column: numpy reduces an (n, 3) array along either axis ten times slower.
    lo = np.array([points[:, i].min() for i in range(3)])
    hi = np.array([points[:, i].max() for i in range(3)])
    ball_centre = 0.5 * (lo + hi)
    ball_radius = 0.5 * np.linalg.norm(hi - lo)
    if towards_point is not None:
        span = np.asarray(towards_point, dtype=np.float64) - ball_centre
        length = np.linalg.norm(span)
        direction = span / length if length > 0 else np.array([0.0, 0.0, 1.0])
    else:
        direction = np.asarray(direction, dtype=np.float64)
        length = np.inf
    to_shape = shapes.centre - ball_centre
    along = np.clip(to_shape @ direction, 0.0, length)
    across = to_shape - along[:, None] * direction
    gap = np.sqrt(dot(across, across))
    # Widened past the rounding of gap, so culling never drops a real blocker.
    reach = margins.widened(shapes.radius + ball_radius + extent + along * spread)
    return np.flatnonzero(gap <= reach)


def complete_hits(shapes, origin, direction, hit, offsets=None):
    """Fill position and normal of the hit rays (compacted, in place).

    offsets: origin - centre of each hit ray's shape, for a caller that has it per shape
    (rays from one point); it is the subtraction done here otherwise.
    """
    rows = np.flatnonzero(hit.object_index != MISS)
    n = len(rows)
    if n == 0:
        return hit
    if n == len(hit):
        rows = slice(None)  # every ray hit (a compacted record): views, not copies
    k = hit.object_index[rows]
    whole = isinstance(rows, slice)
    if origin.shape[0] != len(hit):
        o = np.broadcast_to(origin, (n, 3))
    else:
        o = origin if whole else vectors.rows(origin, rows)
    d = direction if whole else vectors.rows(direction, rows)
    t = hit.distance[rows]
    along = np.multiply(t[:, None], d, out=vectors.empty(n))
    if offsets is None:
        offsets = o - vectors.rows(shapes.centre, k)
    elif not whole:
        offsets = vectors.rows(offsets, rows)
    # Every ray hit (a compacted record): straight into the record's arrays, no copies.
    position = hit.position if whole else vectors.empty(n)
    offset = np.add(offsets, along, out=hit.normal if whole else vectors.empty(n))
    # A sphere's normal is along the offset itself; only ellipsoids need M^-T M^-1.
    normal = offset
    skewed = np.flatnonzero(~shapes.is_sphere[k])
    if len(skewed):
        normal[skewed] = np.einsum("nij,nj->ni", shapes.normal_matrix[k[skewed]], offset[skewed])
    normal /= np.sqrt(dot(normal, normal))[:, None]
    np.add(o, along, out=position)
    if not whole:
        hit.position[rows] = position
        hit.normal[rows] = normal
    return hit


def nearest_hit(shapes, rays, method=ROBUST_ROOTS, dtype=np.float64, skip_object=None, shape_subset=None):
    """Nearest hit of each ray against all shapes (or shape_subset).

    skip_object: (n,) per-ray object index to ignore (a convex shape a ray is
    leaving cannot be met again), or None.
    """
    hit = nearest_shapes(shapes, rays, method, dtype, skip_object, HitRecord.empty(len(rays)), shape_subset)
    return complete_hits(shapes, np.asarray(rays.origin), np.asarray(rays.direction), hit)


def nearest_shapes(shapes, rays, method, dtype, skip_object, hit, shape_subset=None):
    """nearest_hit's loop: each ray's nearest distance and shape into hit.distance and hit.object_index
    (a record of misses to begin with); position and normal left to complete_hits."""
    candidates = np.arange(len(shapes)) if shape_subset is None else shape_subset
    for k in candidates:
        t = shape_distances(shapes, k, rays.origin, rays.direction, rays.t_min, rays.t_max, method, dtype)
        if skip_object is not None:
            t[skip_object == k] = np.inf
        closer = t < hit.distance
        hit.distance[closer] = t[closer]
        hit.object_index[closer] = k
    return hit


def any_hit(shapes, rays, method=ROBUST_ROOTS, dtype=np.float64, skip_object=None, shape_subset=None):
    """True for each ray that meets any shape in its [t_min, t_max]: the definition of a shadow test.

    One shape at a time, rays already blocked not tested again.
    """
    n = len(rays)
    blocked = np.zeros(n, dtype=bool)
    candidates = np.arange(len(shapes)) if shape_subset is None else np.asarray(shape_subset)
    open_rows = np.arange(n)
    origin = np.broadcast_to(rays.origin, (n, 3))
    for k in candidates:
        if len(open_rows) == 0:
            break
        t = shape_distances(
            shapes, k, origin[open_rows], rays.direction[open_rows],
            rays.t_min[open_rows], rays.t_max[open_rows], method, dtype,
        )
        met = np.isfinite(t)
        if skip_object is not None:
            met &= skip_object[open_rows] != k
        blocked[open_rows[met]] = True
        open_rows = open_rows[~met]
    return blocked
