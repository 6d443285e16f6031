"""Shadow rays of one light, tested against every candidate shape at once.

A sun's shadow rays share one direction (ParallelBundle: seen along it, a ray
is a point and a sphere a disc); a point or spot light's converge on one point
(ConvergingBundle: seen from the light, a ray is a direction and a sphere a
cone). Either way PlaneCells sorts the rays into cells of a plane so that each
sphere meets only the rays near its disc. An ellipsoid takes part through its
bounding sphere, widened by its own test's rounding (core.margins), and its
pairs are decided by its exact test. The aggregate uses them for ParallelRays
and RaysToPoint batches; tests hold them to spheres.any_hit.
"""

import math

import numpy as np

from .. import vectors
from .. import margins
from ..spheres import may_meet, own_shape_distances
from ..vectors import dot


class PlaneCells:
    """Points of a plane in a grid of cells, to find the points near many discs at once.

    pairs() gives, for discs (cx, cy, reach), every point in a cell that a
    disc's square of side 2 reach touches, as (point, disc) pairs: the
    squares' cells are listed by cell (a radix sort of uint16 keys), and each
    point pairs with the discs listed for its own cell. Given a depth per
    point and a min_depth per disc, a pair whose point is shallower than the
    disc's min_depth is left out; given the disc each point ignores (a shadow
    ray's own sphere), so is that pair.
    """

    # At most 255 x 255 cells: a cell's column and row fit uint8, its key uint16, which numpy
    # sorts by radix sort.
    MAX_SIDE = 255
    MAX_PAIRS = 1 << 18  # pairs per batch: bounded memory whatever the discs
    # The grid spans the points but this fraction of them at each end of each axis: the far points
    # (a ground plane's, out to its horizon) go to the edge cells, and the cells where most points
    # lie stay small. Any span pairs the same: a point and a disc's reach go to cells by one
    # monotone rule, clipped alike (docs/speed.md has the measurement).
    OUTLYING = 0.01

    def __init__(self, x, y, depth=None):
        self.x, self.y, self.depth = x, y, depth
        self.size = max(abs(float(v)) for v in (x.min(), x.max(), y.min(), y.max()))  # for rounding margins
        self.low, self.high = zip(*(_span(values, self.OUTLYING) for values in (x, y)))
        self.side = None  # the grid is laid when the discs are known (pairs)

    def _lay(self, reach):
        """The grid: about 2 points a cell, or finer, down to cells as wide as the discs' median
        reach (at most 8 cells a point), so a disc's square holds few cells' points where the points
        crowd (a tile of far ground reflected in the spheres: its points spread, its discs small)."""
        x, y = self.x, self.y
        span = max(hi - lo for lo, hi in zip(self.low, self.high))
        median = float(np.median(reach))
        fine = min(span / median, math.sqrt(8 * len(x))) if median > 0 else 0.0
        self.side = int(min(self.MAX_SIDE, max(1.0, math.sqrt(len(x) / 2), fine)))
        self.scale = tuple(self.side / (hi - lo) if hi > lo else 0.0 for lo, hi in zip(self.low, self.high))
        self.cell = self._cells(x, 0).astype(np.uint16) * np.uint16(self.side) + self._cells(y, 1)

    def _cells(self, values, axis):
        """Cell column (axis 0) or row (axis 1) of coordinates: floor of the scaled offset, clipped."""
        position = (np.asarray(values, dtype=np.float64) - self.low[axis]) * self.scale[axis]
        return np.clip(position, 0, self.side - 1).astype(np.uint8)

    def _cell_range(self, centre, reach, axis):
        """First and last cell a disc's reach can touch, a cell wider each way for rounding."""
        first = np.maximum(self._cells(centre - reach, axis).astype(np.intp) - 1, 0)
        last = np.minimum(self._cells(centre + reach, axis).astype(np.intp) + 1, self.side - 1)
        return first, last

    def pairs(self, cx, cy, reach, min_depth=None, ignored=None):
        """Batches of (point index, disc index) arrays covering every point near each disc
        (and, given min_depth per disc, no shallower than it); ignored: per point, the disc
        it pairs with in no batch, or -1 (None: none)."""
        if len(cx) == 0:
            return
        if self.side is None:
            self._lay(reach)
        column0, column1 = self._cell_range(cx, reach, 0)
        row0, row1 = self._cell_range(cy, reach, 1)
        # Every cell of every disc's square, listed by cell; the discs of a cell keep their order.
        disc, column = _runs(column0, column1 - column0 + 1)
        segment, row = _runs(row0[disc], row1[disc] - row0[disc] + 1)
        cell = (column[segment] * self.side + row).astype(np.uint16)
        listed = disc[segment][np.argsort(cell, kind="stable")]
        count = np.bincount(cell, minlength=self.side * self.side)
        discs_here = count[self.cell]  # per point: the discs listed for its cell, from first_here on
        first_here = (np.cumsum(count) - count)[self.cell]
        if ignored is None:
            points = np.flatnonzero(discs_here)
        else:
            # A point whose cell lists only the disc it ignores has no pair: left out before any pairing.
            alone = (discs_here == 1) & (np.take(listed, first_here, mode="clip") == ignored)
            points = np.flatnonzero(discs_here > alone)
        per_point = discs_here[points]
        end = np.cumsum(per_point)
        first = 0
        while first < len(points):
            last = max(first + 1, int(np.searchsorted(end, end[first] - per_point[first] + self.MAX_PAIRS, "right")))
            batch, per_batch = points[first:last], per_point[first:last]
            point = np.repeat(batch, per_batch)
            disc = listed[_run_values(first_here[batch], per_batch)]  # the discs listed for each point's cell
            keep = None
            if min_depth is not None:
                keep = self.depth[point] >= min_depth[disc]
            if ignored is not None:
                other = ignored[point] != disc
                keep = other if keep is None else keep & other
            if keep is not None:
                point, disc = point[keep], disc[keep]
            yield point, disc
            first = last


def _span(values, outlying):
    """(low, high): the values' range less the fraction `outlying` of them at each end."""
    values = np.asarray(values, dtype=np.float64)
    cut = int(outlying * len(values))
    if cut == 0:
        return float(values.min()), float(values.max())
    ends = np.partition(values, (cut, len(values) - 1 - cut))
    return float(ends[cut]), float(ends[len(values) - 1 - cut])


def _run_values(first, count):
    """The runs of consecutive integers first[i] .. first[i] + count[i] - 1, one after another."""
    values = np.repeat(first - (np.cumsum(count) - count), count)
    values += np.arange(len(values))
    return values


def _runs(first, count):
    """For runs of consecutive integers first[i] .. first[i] + count[i] - 1: (run of each, value of each)."""
    return np.repeat(np.arange(len(count)), count), _run_values(first, count)


class ParallelBundle:
    """Rays p + t l, t >= t_min, sharing one direction l, seen along l.

    In the plane across l each ray is a point (x, y) and a sphere a disc; along
    l, the sphere's centre lies h = (c - p).l ahead. Robust: the ray meets the
    sphere when its gap to the centre is at most R and the far root
    h + sqrt(R^2 - gap^2) is at least t_min; the gap is the ray's perpendicular
    distance, as in the robust roots. Textbook roots are decided by their own
    arithmetic (spheres.own_shape_distances): in float32 the lecture's B and C
    rearranged along l cancel differently (hundreds of rays of 6,000 past a
    small far sphere). Coordinates are taken about one of the rays' points.
    The points are sorted into PlaneCells, so each sphere meets only the
    points near its disc.
    """

    def __init__(self, x, y, z, t_min, frame, origin, rays=None):
        self.x, self.y, self.z = x, y, z  # z: (p - origin).l
        self.rays = rays  # the ParallelRays themselves, for the exact test of ellipsoids and textbook roots
        self.t_min = np.broadcast_to(t_min, x.shape)
        self.frame, self.origin = frame, origin
        self.cells = PlaneCells(x, y)
        self.eps = float(np.finfo(x.dtype).eps)
        self.z_size = max(abs(float(z.min())), abs(float(z.max())))

    @classmethod
    def of(cls, rays, dtype):
        """The bundle of a ParallelRays batch (one direction, no t_max)."""
        direction = np.asarray(rays.direction)
        frame = frame_along(rays.shared_direction)
        points = np.broadcast_to(rays.origin, direction.shape)
        origin = points[0]  # any of the points keeps the coordinates as small as the points' spread
        relative = points - origin
        # dot, not @: numpy hands a large matrix-vector product to the threaded
        # BLAS, whose own threads then fight the renderer's tile threads.
        x, y, z = (dot(relative, axis).astype(dtype, copy=False) for axis in frame)
        return cls(x, y, z, np.asarray(rays.t_min, dtype=dtype), frame.astype(dtype), origin, rays)

    def block(self, shapes, candidates, method, skip, blocked):
        """Mark in `blocked` every ray that meets one of these shapes (skipping its own)."""
        candidates = candidates[np.argsort(-shapes.radius[candidates], kind="stable")]  # the largest shadows first
        dtype = self.x.dtype.type
        relative = (shapes.centre[candidates] - self.origin).astype(dtype)
        cx, cy, cz = (dot(relative, axis) for axis in self.frame)
        R = shapes.radius[candidates].astype(dtype)
        # The reach is wider than the disc by more than either test's rounding.
        R64, h_size = R.astype(np.float64), np.abs(cz) + self.z_size
        reach = margins.disc_reach(self.eps, R64, h_size, cx, cy, self.cells.size)
        # Geometric roots on a sphere: the plane test. Anything else (an ellipsoid, textbook roots,
        # whose rearrangement along l would round differently): the exact test, a wider reach.
        planar = shapes.is_sphere[candidates] & method.geometric
        # A ray point's offset from the centre: at most the centre's coordinates and the points' spread.
        offset = np.abs(cx) + np.abs(cy) + h_size + self.cells.size
        if not planar.all():
            reach += np.where(planar, 0.0, method.rounding_slack(self.eps, offset + R64, shapes.condition[candidates]))
        # The plane test and the robust roots round differently: near the outline (in gap^2) or the
        # far root meeting t_min, the exact test decides.
        band64 = margins.plane_band(self.eps, R64, offset)
        reach = np.maximum(reach, np.sqrt(R64 * R64 + band64))  # the cells pair every pair in the band
        band = band64.astype(dtype)
        rays = self.rays
        origin, direction = np.asarray(rays.origin), np.asarray(rays.direction)

        def decide_exactly(ray, shape):
            t = own_shape_distances(shapes, shape, vectors.rows(origin, ray), vectors.rows(direction, ray),
                                    rays.t_min[ray], rays.t_max[ray], method, dtype)
            blocked[ray[np.isfinite(t)]] = True

        def meet(points, disc):
            points, disc = _open_pairs(points, disc, candidates, skip, blocked)
            on_plane = planar[disc]
            if not on_plane.all():
                rest = np.flatnonzero(~on_plane)
                decide_exactly(points[rest], candidates[disc[rest]])
                keep = np.flatnonzero(on_plane)
                points, disc = points[keep], disc[keep]
            kept, unsure = self._pair_test(points, cx[disc], cy[disc], cz[disc], R[disc], band[disc])
            blocked[points[kept]] = True
            if len(unsure):
                decide_exactly(points[unsure], candidates[disc[unsure]])

        for points, disc in self.cells.pairs(cx, cy, reach, ignored=_skipped_discs(candidates, skip, len(shapes))):
            meet(points, disc)

    def _pair_test(self, points, cx, cy, cz, R, band):
        """(pairs that meet, pairs to decide by the exact test): positions into the pair arrays.

        spheres.robust_roots with d = l, f = p - c written in the frame along l:
        |f_perp|^2 = gap^2, b' = -h, so only the far root's sign against t_min is needed. A pair
        within `band` of either decision's edge is left to the exact test.
        """
        gap2 = self.x[points] - cx
        gap2 *= gap2
        gy = self.y[points] - cy
        gy *= gy
        gap2 += gy
        R2 = R * R
        near = np.flatnonzero(gap2 <= R2 + band)
        points, band = points[near], band[near]
        g = R2[near] - gap2[near]
        h = (cz[near] - self.z[points]) - self.t_min[points]  # along - t_min
        unsure = (np.abs(g) <= band) | ((h < 0) & (np.abs(g - h * h) <= band))
        meets = ~unsure & (g > 0) & ((h >= 0) | (g >= h * h))
        return near[meets], near[unsure]


class ConvergingBundle:
    """Rays from points p towards one point L (a point or spot light), seen from L.

    A ray p -> L can meet a sphere (c, R) only if its direction from L,
    u = (p - L) / |p - L|, is within asin(R / |c - L|) of s = (c - L) / |c - L|
    (L outside the sphere). Projected onto the plane across the rays' mean
    direction, which shortens every distance, such a u lies within the chord
    2 sin(angle / 2) of s, so PlaneCells finds every ray a sphere can block;
    each such (ray, sphere) pair is then decided by shape_distances' own
    arithmetic, element by element (spheres.own_shape_distances).
    """

    def __init__(self, rays, towards_point, dtype):
        self.rays, self.dtype = rays, dtype
        self.light = np.asarray(towards_point, dtype=np.float64)
        # u = -d, the direction from L to each ray's point: its sum and its coordinates
        # u . a = d . (-a) are the negated ones of d, exactly.
        d = np.asarray(rays.direction, dtype=np.float64)
        mean = -np.array([d[:, i].sum() for i in range(3)])
        length = np.sqrt(mean @ mean)
        self.frame = frame_along(mean / length if length > 0 else np.array([0.0, 0.0, 1.0]))
        # Depth: each ray's length, the distance from its point to L; a sphere
        # whose nearest point lies farther from L than a ray's point cannot block it.
        self.cells = PlaneCells(dot(d, -self.frame[0]), dot(d, -self.frame[1]),
                                np.asarray(rays.t_max, dtype=np.float64))
        origin = np.asarray(rays.origin)
        self.point_size = max(max(-float(origin[:, i].min()), float(origin[:, i].max())) for i in range(3))

    def block(self, shapes, candidates, method, skip, blocked):
        """Mark in `blocked` every ray that meets one of these shapes (skipping its own)."""
        spheres = candidates  # bounding spheres, for an ellipsoid
        centre, R = shapes.centre[spheres], shapes.radius[spheres]
        to_centre = centre - self.light
        D = vectors.norm(to_centre)
        # Rounding of the exact test in its float type: it can meet a ray a few
        # eps of the coordinates beyond R.
        eps = float(np.finfo(self.dtype).eps)
        offset = vectors.norm(centre) + R + self.point_size + float(np.sqrt(self.light @ self.light))
        sphere = shapes.is_sphere[spheres]
        reach = margins.cone_reach(method, eps, R, offset, sphere, shapes.condition[spheres])
        with np.errstate(invalid="ignore", divide="ignore"):
            angle = np.where(D > reach, np.arcsin(np.minimum(1.0, reach / D)), np.pi)
            s = to_centre / D[:, None]
        s[~(D > reach)] = 0.0  # a sphere around L: every direction, about any centre
        chord = margins.cone_chord(angle)
        sx, sy = dot(s, self.frame[0]), dot(s, self.frame[1])
        largest_first = np.argsort(-angle, kind="stable")  # the widest shadows first: later pairs find rays blocked
        spheres, sx, sy, chord = spheres[largest_first], sx[largest_first], sy[largest_first], chord[largest_first]
        sphere = sphere[largest_first]
        rays = self.rays
        origin, direction = np.asarray(rays.origin), np.asarray(rays.direction)

        def meet(points, disc):
            points, disc = _open_pairs(points, disc, spheres, skip, blocked)
            k = spheres[disc]
            o, d = vectors.rows(origin, points), vectors.rows(direction, points)
            # The screen's margin is a sphere's test's: an ellipsoid's pairs all go to its exact test.
            near = np.flatnonzero(may_meet(o, d, vectors.rows(shapes.centre, k), shapes.radius[k], self.dtype)
                                  | ~sphere[disc])
            t = own_shape_distances(shapes, k[near], vectors.rows(o, near), vectors.rows(d, near),
                                    rays.t_min[points[near]], rays.t_max[points[near]], method, self.dtype)
            blocked[points[near[np.isfinite(t)]]] = True

        min_depth = margins.cone_min_depth(D[largest_first], reach[largest_first], R[largest_first])
        for points, disc in self.cells.pairs(sx, sy, chord, min_depth, _skipped_discs(spheres, skip, len(shapes))):
            meet(points, disc)


def _skipped_discs(spheres, skip, n_shapes):
    """Per ray, the disc (position in `spheres`) of the shape it skips, or -1; None without skips."""
    if skip is None:
        return None
    disc_of = np.full(n_shapes + 1, -1, dtype=np.intp)  # the last entry answers skip = -1
    disc_of[spheres] = np.arange(len(spheres))
    return disc_of[skip]


def _open_pairs(points, disc, spheres, skip, blocked):
    """The (point, disc) pairs still to decide: the ray not blocked yet, the sphere not the one it skips."""
    open_ = ~blocked[points]
    if skip is not None:
        open_ &= skip[points] != spheres[disc]
    return points[open_], disc[open_]


def frame_along(l):
    """Rows a, b, l: an orthonormal frame whose third axis is the unit vector l."""
    lx, ly, lz = (float(x) for x in l)
    # a = unit(l x helper), helper the coordinate axis least along l.
    a = (0.0, lz, -ly) if abs(lx) < 0.9 else (-lz, 0.0, lx)
    scale = 1.0 / np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    ax, ay, az = a[0] * scale, a[1] * scale, a[2] * scale
    b = (ly * az - lz * ay, lz * ax - lx * az, lx * ay - ly * ax)
    return np.array(((ax, ay, az), b, (lx, ly, lz)))
