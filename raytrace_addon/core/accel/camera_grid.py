"""Primary rays of a perspective camera against spheres, on a separable sample grid.

A perspective viewing ray is e + tau D with D = U u + V v - d w: the lecture's
unnormalised direction to the image-plane point (U, V). Within a tile the
sample positions form a grid whose columns share U and whose rows share V, so
for a sphere with f = e - c written in the camera frame as (fu, fv, fw)

    f . D  = fu U + (fv V - fw d)                      (column term + row term)
    f x D  = (-fv d - fw V,  fw U + fu d,  fu V - fv U)
    |D|^2  = U^2 + (V^2 + d^2)

and every per-ray quantity of both root formulas is a column term plus a row
term plus at most one product of the two. The robust discriminant is the
ray's perpendicular distance to the centre, A R^2 - |f x D|^2 (Ray Tracing
Gems, chapter 7), summed from those parts. tau counts in units of |D|, so the
nearest hit along a ray is the smallest tau and the world distance is
t = tau |D|; clipping at depths clip_start and clip_end is the same tau range
clip / d for every ray.

The grid decides which shape each ray meets first. The distance to it is then
found again, for the hit rays only, by the general per-ray formula
(spheres.own_shape_distances), so every distance the renderer reports is the one
nearest_hit would give that ray, in every float type.
"""

import numpy as np

from ..camera import perspective_directions
from .. import vectors
from .. import margins
from ..spheres import own_shape_distances, shape_distances
from ..vectors import dot


class SphereFrames:
    """Per-shape constants of the grid formulas for one camera, in one float type.

    f: f = e - c in this float type, and offset: in float64 (what
    spheres.complete_hits subtracts), both (n, 3) column by column.
    fu, fv, fw: f in the camera frame. C: |f|^2 - R^2 as the root method
    computes it. clear: the sphere lies wholly between the clipping depths, so
    a ray meeting it meets it first at the near root, in range.
    """

    def __init__(self, camera, shapes, method, dtype):
        self.dtype = dtype
        self.method = method
        self.offset = vectors.empty(len(shapes))
        self.offset[:] = camera.e - shapes.centre
        e = camera.e.astype(dtype)
        self.f = f = vectors.empty(len(shapes), dtype)
        f[:] = e - shapes.centre.astype(dtype)
        basis = np.stack((camera.u, camera.v, camera.w)).astype(dtype)
        self.fu, self.fv, self.fw = (f @ basis.T).T
        R = shapes.radius.astype(dtype)
        self.R = R
        self.C = method.C(dot(f, f), R)
        depth = self.fw.astype(np.float64)
        margin = margins.clear_margin(np.finfo(dtype).eps, depth, shapes.radius)
        near, far = depth - shapes.radius - margin, depth + shapes.radius + margin
        self.clear = shapes.is_sphere & (near > camera.clip_start) & (far < camera.clip_end)
        self.delta = dtype(camera.d)
        # Culled by the ball's near distance: geometric roots only (the textbook's can lose every digit).
        self.near = margins.grid_near(np.sqrt(dot(camera.e - shapes.centre, camera.e - shapes.centre)),
                                      shapes.radius, np.finfo(dtype).eps)
        self.cull = method.geometric
        self.tau_min = camera.clip_start / camera.d
        self.tau_max = camera.clip_end / camera.d


# A sphere whose raster rectangle holds at most this many grid samples is tested with the other
# small ones in one pass of (sample, sphere) pairs: per sphere, the loop's dozen numpy calls cost
# more than the arithmetic of a few hundred samples (0, 64, 256, 1024 measured: docs/speed.md).
SMALL_RECTANGLE = 256


def grid_A(U, V, delta):
    """|D|^2 on the grid (rows V, columns U)."""
    return (V * V + delta * delta)[:, None] + (U * U)[None, :]


def _outer(row_term, column_term):
    """row term + column term on the grid (rows V, columns U)."""
    return row_term[:, None] + column_term[None, :]


def _paired(row_term, column_term):
    """row term + column term of each (row, column) pair: the same additions, element by element."""
    return row_term + column_term


def robust_tau(frames, k, U, V, A, combine=_outer):
    """Nearest tau of sphere k on the grid (nan or inf where missed).

    spheres.robust_roots rearranged: b' = f.D and the discriminant A R^2 - |f x D|^2
    as column term + row term + one product, then q = -(b' + sign(b') sqrt), tau = C/q or q/A.
    combine=_paired: k, U and V are per (sample, sphere) pair, and so is the result.
    """
    fu, fv, fw, R = frames.fu[k], frames.fv[k], frames.fw[k], frames.R[k]
    delta = frames.delta
    R2 = R * R
    X = -fv * delta - fw * V
    Y = fw * U + fu * delta
    P = combine(fu * V, -(fv * U))
    disc = combine(R2 * (V * V + delta * delta) - X * X, R2 * (U * U) - Y * Y)
    disc -= P * P
    np.sqrt(disc, out=disc)
    b = combine(fv * V - fw * delta, fu * U)
    C = frames.C[k]
    clear = frames.clear[k]
    if np.all(clear):
        # b < 0 wherever the ray meets a sphere wholly in front: q = sqrt - b > 0.
        disc -= b
        return np.divide(C, disc, out=disc)
    q = -(b + np.copysign(disc, b))
    t_a, t_b = C / q, q / A
    tau = frames.method.nearest(np.fmin(t_a, t_b), np.fmax(t_a, t_b), frames.tau_min, frames.tau_max)
    if np.any(clear):  # pairs of clear and other spheres
        np.copyto(tau, C / (disc - b), where=clear)
    return tau


def textbook_tau(frames, k, U, V, A, combine=_outer):
    """The lecture's t = (-B - sqrt(B^2 - 4AC)) / 2A on the grid, D unnormalised (combine: as robust_tau)."""
    fu, fv, fw = frames.fu[k], frames.fv[k], frames.fw[k]
    delta = frames.delta
    minus_B = combine(-2 * (fv * V - fw * delta), -2 * (fu * U))
    disc = minus_B * minus_B
    disc -= 4 * frames.C[k] * A
    np.sqrt(disc, out=disc)
    two_A = 2 * A
    clear = frames.clear[k]
    if np.all(clear):
        near = minus_B - disc
        return np.divide(near, two_A, out=near)
    t1, t2 = (minus_B + disc) / two_A, (minus_B - disc) / two_A
    tau = frames.method.nearest(np.fmin(t1, t2), np.fmax(t1, t2), frames.tau_min, frames.tau_max)
    if np.any(clear):
        np.copyto(tau, (minus_B - disc) / two_A, where=clear)
    return tau


def ellipsoid_tau(camera, shapes, frames, k, U, V):
    """tau of a non-spherical shape on the grid, through the general intersection."""
    uu, vv = np.meshgrid(U, V)
    D, length = perspective_directions(camera, uu.ravel(), vv.ravel())
    scale = camera.d / length
    t = shape_distances(shapes, k, camera.e, D / length[:, None], camera.clip_start / scale,
                        camera.clip_end / scale, frames.method, frames.dtype)
    return (t / length).reshape(uu.shape)


def grid_hits(camera, shapes, frames, U, V, rectangles):
    """Nearest tau and shape index on the grid of U (columns) and V (rows).

    rectangles: (shape index, row slice, column slice) for each shape whose
    outline can reach the grid. Returns tau (H, W) and index (H, W), -1 = miss.

    Spheres of small rectangles (SMALL_RECTANGLE) go first, all in one pass of
    (sample, sphere) pairs (small_sphere_hits). The other shapes go nearest
    first, and one whose rectangle is already covered by nearer hits everywhere
    (every tau there below the least tau any ray of the rectangle can have on
    it: its nearest distance over the largest |D|) is skipped: it cannot be the
    nearest there. Ties go to the lower shape index, as they would in index
    order, so the choice is the same.
    """
    dtype = frames.dtype
    Ud, Vd = U.astype(dtype), V.astype(dtype)
    best = np.full((len(V), len(U)), np.inf, dtype=dtype)
    index = np.full(best.shape, -1, dtype=np.int32)
    kernel = robust_tau if frames.method.geometric else textbook_tau
    # The robust roots of a clear sphere never need A = |D|^2.
    A = grid_A(Ud, Vd, frames.delta) if kernel is textbook_tau or not frames.clear.all() else None
    small, large = [], []
    for r in rectangles:
        is_small = shapes.is_sphere[r[0]] and (r[1].stop - r[1].start) * (r[2].stop - r[2].start) <= SMALL_RECTANGLE
        (small if is_small else large).append(r)
    drawn = -1  # the largest shape index drawn so far
    if small:
        small_sphere_hits(frames, kernel, Ud, Vd, small, best, index)
        drawn = max(r[0] for r in small)
    rectangles = sorted(large, key=lambda r: frames.near[r[0]])
    U2, V2 = U * U, V * V
    with np.errstate(invalid="ignore", divide="ignore"):
        for k, rows, cols in rectangles:
            best_view = best[rows, cols]
            if frames.cull and drawn >= 0:
                D_max = np.sqrt(U2[cols].max() + V2[rows].max() + camera.d * camera.d)
                if best_view.max() < frames.near[k] / D_max:
                    continue
            if shapes.is_sphere[k]:
                tau = kernel(frames, k, Ud[cols], Vd[rows], None if A is None else A[rows, cols])
            else:
                tau = ellipsoid_tau(camera, shapes, frames, k, U[cols], V[rows])
            index_view = index[rows, cols]
            closer = tau < best_view
            if k < drawn:
                closer |= (tau == best_view) & (index_view > k)
            drawn = max(drawn, k)
            np.copyto(best_view, tau, where=closer)
            np.copyto(index_view, k, where=closer)
    return best, index


# (sample, sphere) pairs a pass of small_sphere_hits holds at most: bounded memory whatever the spheres.
SMALL_PAIRS = 1 << 18


def small_sphere_hits(frames, kernel, U, V, small, best, index):
    """The nearest of these spheres (rectangles of a few samples) on each grid sample, into best and
    index (a grid no sphere has been drawn on yet): the kernel's arithmetic per (sample, sphere) pair,
    element by element, so each pair's tau is the one the grid loop computes; per sample the least
    tau, the lowest sphere index on a tie."""
    k = np.array([r[0] for r in small])
    row0 = np.array([r[1].start for r in small])
    col0 = np.array([r[2].start for r in small])
    columns = np.array([r[2].stop for r in small]) - col0
    count = (np.array([r[1].stop for r in small]) - row0) * columns
    end = np.cumsum(count)
    width = best.shape[1]
    flat_best, flat_index = best.reshape(-1), index.reshape(-1)
    first = 0
    while first < len(small):
        last = max(first + 1, int(np.searchsorted(end, end[first] - count[first] + SMALL_PAIRS, "right")))
        n = count[first:last]
        sphere = np.repeat(np.arange(first, last), n)
        within = np.arange(len(sphere)) - np.repeat(np.cumsum(n) - n, n)
        row = row0[sphere] + within // columns[sphere]
        col = col0[sphere] + within % columns[sphere]
        shape = k[sphere]
        Up, Vp = U[col], V[row]
        A = None
        if kernel is textbook_tau or not frames.clear[shape].all():
            A = _paired(Vp * Vp + frames.delta * frames.delta, Up * Up)  # grid_A's sums, pair by pair
        with np.errstate(invalid="ignore", divide="ignore"):
            tau = kernel(frames, shape, Up, Vp, A, combine=_paired)
        met = np.flatnonzero(tau < np.inf)  # nan and inf are misses
        first = last
        if len(met) == 0:
            continue
        sample = row[met] * width + col[met]
        tau, shape = tau[met], shape[met]
        # Per sample: the least tau, then the lowest shape; then against what earlier passes found.
        order = np.lexsort((shape, tau, sample))
        sample, tau, shape = sample[order], tau[order], shape[order]
        lead = np.flatnonzero(np.r_[True, sample[1:] != sample[:-1]])
        sample, tau, shape = sample[lead], tau[lead], shape[lead]
        held = flat_best[sample]
        closer = (tau < held) | ((tau == held) & (shape < flat_index[sample]))
        flat_best[sample[closer]] = tau[closer]
        flat_index[sample[closer]] = shape[closer]


def hit_distances(frames, shapes, k, rays):
    """The distance from each camera ray to its grid-chosen shape k[row] by the per-ray formula.

    spheres.own_shape_distances' arithmetic, element by element; for geometric
    roots on spheres f = e - c and c are gathered from the frames, where the
    same subtractions and products were done once per sphere.
    """
    if not frames.method.geometric or not shapes.is_sphere[k].all():
        return own_shape_distances(shapes, k, rays.origin, rays.direction, rays.t_min, rays.t_max,
                                   frames.method, frames.dtype)
    d = np.asarray(rays.direction, dtype=frames.dtype)
    f = vectors.rows(frames.f, k)
    t_near, t_far = frames.method.roots_of_offset(f, d, dot(d, d), dot(f, d), None, frames.R[k], frames.C[k])
    return frames.method.nearest(t_near.astype(np.float64, copy=False), t_far.astype(np.float64, copy=False),
                      rays.t_min, rays.t_max)
