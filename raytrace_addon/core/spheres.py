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
"""

import math
from dataclasses import dataclass

import numpy as np

from . import vectors
from .errors import UserError
from .hit import MISS, HitRecord
from .vectors import dot

ROBUST = "robust"
TEXTBOOK = "textbook"
METHODS = (ROBUST, TEXTBOOK)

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
    a = dot(d, d)
    b_prime = dot(f, d)
    # f_perp: the part of f across the ray; |f_perp| is the ray's distance to c.
    f_perp = f - (b_prime / a)[..., None] * d
    dist_perp = np.sqrt(dot(f_perp, f_perp))
    # Products of sums and differences keep r^2 - x^2 accurate when x ~ r.
    discriminant = a * (R - dist_perp) * (R + dist_perp)
    f_len = np.sqrt(dot(f, f))
    c_coef = (f_len - R) * (f_len + R)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = -(b_prime + np.copysign(np.sqrt(discriminant), b_prime))
        t_a = c_coef / q
        t_b = q / a
    return np.fmin(t_a, t_b), np.fmax(t_a, t_b)


def sphere_roots(o, d, c, R, method=ROBUST):
    """Near and far roots by the chosen method (nan on a miss)."""
    if method == ROBUST:
        return robust_roots(o, d, c, R)
    if method == TEXTBOOK:
        *_, t1, t2 = textbook_roots(o, d, c, R)
        return np.fmin(t1, t2), np.fmax(t1, t2)
    raise GeometryError(f"unknown intersection method {method!r}")


def first_root(t_near, t_far, t_min, t_max):
    """The nearest root in [t_min, t_max], else inf (the far one when inside)."""
    t = np.where(t_near >= t_min, t_near, t_far)
    ok = (t >= t_min) & (t <= t_max)
    return np.where(ok, t, np.inf)


@dataclass(frozen=True)
class Shapes:
    """n spheres or ellipsoids: world point = matrix @ unit-sphere point + centre.

    matrix is (n, 3, 3); radius is the bounding radius (largest singular value),
    equal to the sphere radius R for a sphere.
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
        inverse = np.linalg.inv(matrix) if len(matrix) else np.zeros((0, 3, 3))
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


def shape_distances(shapes, k, origin, direction, t_min, t_max, method=ROBUST, dtype=np.float64):
    """Distance to shape k along each ray, inf where it is missed or out of range.

    origin/direction broadcast against each other with a trailing axis of 3;
    direction is unit length in world space.
    """
    o = np.asarray(origin, dtype=dtype)
    d = np.asarray(direction, dtype=dtype)
    if shapes.is_sphere[k]:
        c = shapes.centre[k].astype(dtype)
        R = dtype(shapes.radius[k])
        t_near, t_far = sphere_roots(o, d, c, R, method)
    else:
        inverse = shapes.inverse[k].astype(dtype)
        o_unit = (o - shapes.centre[k].astype(dtype)) @ inverse.T
        d_unit = d @ inverse.T
        t_near, t_far = sphere_roots(o_unit, d_unit, np.zeros(3, dtype), dtype(1.0), method)
    return first_root(t_near.astype(np.float64, copy=False), t_far.astype(np.float64, copy=False), t_min, t_max)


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
    # The slack covers rounding in gap, so culling never drops a real blocker.
    reach = (shapes.radius + ball_radius + extent + along * spread) * (1.0 + 1e-6)
    return np.flatnonzero(gap <= reach)


def complete_hits(shapes, origin, direction, hit):
    """Fill position and normal of the hit rays (compacted, in place)."""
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
    offset = (o - vectors.rows(shapes.centre, k)) + t[:, None] * d
    # A sphere's normal is along the offset itself; only ellipsoids need M^-T M^-1.
    normal = offset
    skewed = np.flatnonzero(~shapes.is_sphere[k])
    if len(skewed):
        normal[skewed] = np.einsum("nij,nj->ni", shapes.normal_matrix[k[skewed]], offset[skewed])
    normal /= np.sqrt(dot(normal, normal))[:, None]
    hit.position[rows] = o + t[:, None] * d
    hit.normal[rows] = normal
    return hit


def nearest_hit(shapes, rays, method=ROBUST, dtype=np.float64, skip_object=None, shape_subset=None):
    """Nearest hit of each ray against all shapes (or shape_subset).

    skip_object: (n,) per-ray object index to ignore (a convex shape a ray is
    leaving cannot be met again), or None.
    """
    n = len(rays)
    hit = HitRecord.empty(n)
    candidates = np.arange(len(shapes)) if shape_subset is None else shape_subset
    for k in candidates:
        t = shape_distances(shapes, k, rays.origin, rays.direction, rays.t_min, rays.t_max, method, dtype)
        if skip_object is not None:
            t[skip_object == k] = np.inf
        closer = t < hit.distance
        hit.distance[closer] = t[closer]
        hit.object_index[closer] = k
    return complete_hits(shapes, np.asarray(rays.origin), np.asarray(rays.direction), hit)


def any_hit(shapes, rays, method=ROBUST, dtype=np.float64, skip_object=None, shape_subset=None,
            towards_point=None):
    """True for each ray that meets any shape in its [t_min, t_max]: shadow rays.

    Rays that share one direction (a sun's: no t_max) or head for one point
    (towards_point: a point or spot light) meet all candidate spheres at once,
    each sphere only the rays it can reach (ParallelRays, ConvergingRays).
    Other rays, and ellipsoids, go by shape_distances one shape at a time,
    rays already blocked not tested again.
    """
    n = len(rays)
    blocked = np.zeros(n, dtype=bool)
    candidates = np.arange(len(shapes)) if shape_subset is None else np.asarray(shape_subset)
    if n and len(candidates) and method in METHODS:
        if towards_point is None:
            bundle = ParallelRays.of(rays, dtype)
        else:
            bundle = ConvergingRays(rays, towards_point, dtype)
        if bundle is not None:
            spheres = candidates[shapes.is_sphere[candidates]]
            met, which = bundle.blockers(shapes, spheres, method)
            if skip_object is not None:
                met = met[skip_object[met] != spheres[which]]
            blocked[met] = True
            candidates = candidates[~shapes.is_sphere[candidates]]
    open_rows = np.flatnonzero(~blocked)
    for k in candidates:
        if len(open_rows) == 0:
            break
        t = shape_distances(
            shapes, k, rays.origin[open_rows], rays.direction[open_rows],
            rays.t_min[open_rows], rays.t_max[open_rows], method, dtype,
        )
        met = np.isfinite(t)
        if skip_object is not None:
            met &= skip_object[open_rows] != k
        blocked[open_rows[met]] = True
        open_rows = open_rows[~met]
    return blocked


class PlaneCells:
    """Points of a plane sorted into a grid of cells, to find the points near many discs at once.

    pairs() gives, for discs (cx, cy, reach), every point in a cell that a
    disc's square of side 2 reach touches, as (point, disc) pairs: the cells
    of each disc's column are one run of the sorted points, found by a search.
    """

    # At most 255 x 255 cells: a cell's key fits uint16, which numpy sorts by radix sort.
    MAX_SIDE = 255
    MAX_PAIRS = 1 << 18  # pairs per batch: bounded memory whatever the discs

    def __init__(self, x, y):
        self.side = int(min(self.MAX_SIDE, max(1.0, math.sqrt(len(x) / 2))))  # about 2 points a cell
        self.low = (float(x.min()), float(y.min()))
        self.high = (float(x.max()), float(y.max()))
        self.scale = tuple(self.side / (hi - lo) if hi > lo else 0.0 for lo, hi in zip(self.low, self.high))
        key = (self._cells(x, 0) * self.side + self._cells(y, 1)).astype(np.uint16)
        self.order = np.argsort(key, kind="stable")  # the point of each sorted entry
        self.key = key[self.order]

    @property
    def size(self):
        """The largest coordinate, for rounding margins."""
        return max(abs(v) for v in self.low + self.high)

    def _cells(self, values, axis):
        """Cell column (axis 0) or row (axis 1) of coordinates: floor of the scaled offset, clipped."""
        position = (np.asarray(values, dtype=np.float64) - self.low[axis]) * self.scale[axis]
        return np.clip(position, 0, self.side - 1).astype(np.int32)

    def _cell_range(self, centre, reach, axis):
        """First and last cell a disc's reach can touch, a cell wider each way for rounding."""
        first = np.maximum(self._cells(centre - reach, axis) - 1, 0)
        last = np.minimum(self._cells(centre + reach, axis) + 1, self.side - 1)
        return first, last

    def meeting_pairs(self, cx, cy, reach, meet):
        """(point index, disc index) of the pairs near each other that meet(points, discs) keeps.

        meet gets a batch of pairs and returns the positions in it that meet.
        """
        points, discs = [np.zeros(0, dtype=np.intp)], [np.zeros(0, dtype=np.intp)]
        for batch_points, batch_discs in self.pairs(cx, cy, reach):
            kept = meet(batch_points, batch_discs)
            points.append(batch_points[kept])
            discs.append(batch_discs[kept])
        return np.concatenate(points), np.concatenate(discs)

    def pairs(self, cx, cy, reach):
        """Batches of (point index, disc index) arrays covering every point near each disc."""
        column0, column1 = self._cell_range(cx, reach, 0)
        row0, row1 = self._cell_range(cy, reach, 1)
        # Segments: one per disc and cell column, a run of keys in the sorted points.
        disc, column = _runs(column0, column1 - column0 + 1)
        lo = (column * self.side + row0[disc]).astype(np.uint16)
        hi = (column * self.side + row1[disc] + 1).astype(np.uint16)
        start, stop = np.searchsorted(self.key, lo), np.searchsorted(self.key, hi)
        length = stop - start
        end = np.cumsum(length)
        first = 0
        while first < len(length):
            last = max(first + 1, int(np.searchsorted(end, end[first] - length[first] + self.MAX_PAIRS, "right")))
            segment, position = _runs(start[first:last], length[first:last])
            yield self.order[position], disc[first:last][segment]
            first = last


def _runs(first, count):
    """For runs of consecutive integers first[i] .. first[i] + count[i] - 1: (run of each, value of each)."""
    run = np.repeat(np.arange(len(count)), count)
    offset = np.arange(len(run)) - np.repeat(np.cumsum(count) - count, count)
    return run, first[run] + offset


class ParallelRays:
    """Rays p + t l, t >= t_min, sharing one direction l, seen along l.

    In the plane across l each ray is a point (x, y) and a sphere a disc; along
    l, the sphere's centre lies h = (c - p).l ahead. Robust: the ray meets the
    sphere when its gap to the centre is at most R and the far root
    h + sqrt(R^2 - gap^2) is at least t_min; the gap is the ray's perpendicular
    distance, as in the robust roots. Textbook: the lecture's B = -2h,
    C = gap^2 + h^2 - R^2 and D = B^2 - 4AC, with the cancellation that brings.
    Coordinates are taken about one of the rays' points to keep them small.
    The points are sorted into PlaneCells, so each sphere meets only the
    points near its disc.
    """

    def __init__(self, x, y, z, t_min, frame, origin):
        self.x, self.y, self.z = x, y, z  # z: (p - origin).l
        self.t_min = np.broadcast_to(t_min, x.shape)
        self.frame, self.origin = frame, origin
        self.cells = PlaneCells(x, y)
        self.eps = float(np.finfo(x.dtype).eps)
        self.z_size = max(abs(float(z.min())), abs(float(z.max())))

    @classmethod
    def of(cls, rays, dtype):
        """ParallelRays of these rays, or None unless they share one direction and have no t_max."""
        direction = np.asarray(rays.direction)
        if len(direction) == 0 or not np.isinf(rays.t_max).all():
            return None
        l = direction[0]
        if direction.strides[0] != 0 and not (direction == l).all():
            return None
        frame = _frame_along(l)
        points = np.broadcast_to(rays.origin, direction.shape)
        origin = points[0]  # any of the points keeps the coordinates as small as the points' spread
        relative = points - origin
        # dot, not @: numpy hands a large matrix-vector product to the threaded
        # BLAS, whose own threads then fight the renderer's tile threads.
        x, y, z = (dot(relative, axis).astype(dtype, copy=False) for axis in frame)
        return cls(x, y, z, np.asarray(rays.t_min, dtype=dtype), frame.astype(dtype), origin)

    def blockers(self, shapes, spheres, method=ROBUST):
        """(ray index, position in spheres) of every ray that meets one of these spheres."""
        dtype = self.x.dtype.type
        relative = (shapes.centre[spheres] - self.origin).astype(dtype)
        cx, cy, cz = (dot(relative, axis) for axis in self.frame)
        R = shapes.radius[spheres].astype(dtype)
        # The reach is wider than the disc by more than either test's rounding:
        # the textbook D can pass up to a few eps (h^2 + R^2) beyond gap^2 = R^2.
        R64, h_size = R.astype(np.float64), np.abs(cz) + self.z_size
        reach = np.sqrt(R64 * R64 + 16.0 * self.eps * (R64 * R64 + h_size * h_size)) * (1.0 + 1e-3)
        reach += 8.0 * self.eps * (np.abs(cx) + np.abs(cy) + self.cells.size)
        return self.cells.meeting_pairs(
            cx, cy, reach, lambda points, disc: self._pair_test(points, cx[disc], cy[disc], cz[disc], R[disc], method))

    def _pair_test(self, points, cx, cy, cz, R, method):
        """Which (point, sphere) pairs meet: positions into the pair arrays."""
        gap2 = self.x[points] - cx
        gap2 *= gap2
        gy = self.y[points] - cy
        gy *= gy
        gap2 += gy
        if method == TEXTBOOK:
            h = cz - self.z[points]
            C = gap2 + h * h - R * R
            D = 4 * (h * h) - 4 * C
            with np.errstate(invalid="ignore"):
                return np.flatnonzero((D >= 0) & (h + np.sqrt(D) / 2 >= self.t_min[points]))
        near = np.flatnonzero(gap2 <= R * R)
        points, R = points[near], R[near]
        g = R * R - gap2[near]
        h = (cz[near] - self.z[points]) - self.t_min[points]  # along - t_min
        return near[(h >= 0) | (g >= h * h)]


class ConvergingRays:
    """Rays from points p towards one point L (a point or spot light), seen from L.

    A ray p -> L can meet a sphere (c, R) only if its direction from L,
    u = (p - L) / |p - L|, is within asin(R / |c - L|) of s = (c - L) / |c - L|
    (L outside the sphere). Projected onto the plane across the rays' mean
    direction, which shortens every distance, such a u lies within the chord
    2 sin(angle / 2) of s, so PlaneCells finds every ray a sphere can block;
    each such (ray, sphere) pair is then decided by shape_distances' own
    arithmetic, element by element.
    """

    def __init__(self, rays, towards_point, dtype):
        self.rays, self.dtype = rays, dtype
        self.light = np.asarray(towards_point, dtype=np.float64)
        u = -np.asarray(rays.direction, dtype=np.float64)
        mean = np.array([u[:, i].sum() for i in range(3)])
        length = np.sqrt(mean @ mean)
        self.frame = _frame_along(mean / length if length > 0 else np.array([0.0, 0.0, 1.0]))
        self.cells = PlaneCells(dot(u, self.frame[0]), dot(u, self.frame[1]))
        origin = np.asarray(rays.origin)
        self.point_size = max(float(np.abs(origin[:, i]).max()) for i in range(3))

    def blockers(self, shapes, spheres, method=ROBUST):
        """(ray index, position in spheres) of every ray that meets one of these spheres."""
        centre, R = shapes.centre[spheres], shapes.radius[spheres]
        to_centre = centre - self.light
        D = vectors.norm(to_centre)
        # Rounding of the exact test in its float type: it can meet a ray a few
        # eps of the coordinates beyond R.
        eps = float(np.finfo(self.dtype).eps)
        reach = R + 16.0 * eps * (vectors.norm(centre) + R + self.point_size + float(np.sqrt(self.light @ self.light)))
        with np.errstate(invalid="ignore", divide="ignore"):
            angle = np.where(D > reach, np.arcsin(np.minimum(1.0, reach / D)), np.pi)
            s = to_centre / D[:, None]
        s[~(D > reach)] = 0.0  # a sphere around L: every direction, about any centre
        chord = 2.0 * np.sin(0.5 * angle) * (1.0 + 1e-6) + 1e-9
        sx, sy = dot(s, self.frame[0]), dot(s, self.frame[1])
        return self.cells.meeting_pairs(
            sx, sy, chord,
            lambda points, disc: np.flatnonzero(np.isfinite(self._pair_distances(points, spheres[disc], shapes, method))))

    def _pair_distances(self, points, k, shapes, method):
        """shape_distances of each (ray, sphere) pair, the same arithmetic element by element."""
        rays, dtype = self.rays, self.dtype
        o = vectors.rows(np.asarray(rays.origin), points).astype(dtype)
        d = vectors.rows(np.asarray(rays.direction), points).astype(dtype)
        c = vectors.rows(shapes.centre, k).astype(dtype)
        t_near, t_far = sphere_roots(o, d, c, shapes.radius[k].astype(dtype), method)
        return first_root(t_near.astype(np.float64, copy=False), t_far.astype(np.float64, copy=False),
                          rays.t_min[points], rays.t_max[points])


def _frame_along(l):
    """Rows a, b, l: an orthonormal frame whose third axis is the unit vector l."""
    lx, ly, lz = (float(x) for x in l)
    # a = unit(l x helper), helper the coordinate axis least along l.
    a = (0.0, lz, -ly) if abs(lx) < 0.9 else (-lz, 0.0, lx)
    scale = 1.0 / np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    ax, ay, az = a[0] * scale, a[1] * scale, a[2] * scale
    b = (ly * az - lz * ay, lz * ax - lx * az, lx * ay - ly * ax)
    return np.array(((ax, ay, az), b, (lx, ly, lz)))
