"""Camera frame, image plane and viewing rays (Shirley & Marschner 4.3).

The camera is the textbook's: a viewpoint e and an orthonormal basis u (right),
v (up), w (back); an image-plane window l, r, b, t at distance d in front of e;
a raster of nx x ny pixels. Pixel (i, j), with j counting up from the bottom row,
sits at

    u = l + (r - l)(i + 0.5) / nx,    v = b + (t - b)(j + 0.5) / ny.

Orthographic rays start at e + u*u + v*v and go along -w; perspective rays start
at e and go along -d*w + u*u + v*v. Directions are returned at unit length with a
per-ray t range, so every distance downstream is in world units.
"""

from dataclasses import dataclass

import numpy as np

from . import vectors
from .errors import UserError
from .rays import Rays

PERSPECTIVE = "PERSPECTIVE"
ORTHOGRAPHIC = "ORTHOGRAPHIC"
PROJECTIONS = (PERSPECTIVE, ORTHOGRAPHIC)

# Three vectors count as a frame when their volume is at least this (1 for an
# orthonormal one): below it the rounding in Gram-Schmidt decides the basis.
_MIN_FRAME_VOLUME = 1e-9


class CameraError(UserError, ValueError):
    """A camera description that cannot make viewing rays."""


def orthonormal_frame(u, v, w, mirrored=False):
    """Return u, v, w orthonormalised (w kept, then v, then u = v x w).

    mirrored: the frame is left-handed, u = -(v x w), as a camera scaled
    negatively along one axis has (Blender then renders a mirrored image).
    Raises CameraError for a degenerate frame (zero or parallel vectors) or
    one whose handedness is not the one asked for.
    """
    u, v, w = (np.asarray(a, dtype=np.float64).reshape(3) for a in (u, v, w))
    if not all(np.isfinite(a).all() for a in (u, v, w)):
        raise CameraError("camera frame has a non-finite component")
    lengths = [np.linalg.norm(a) for a in (u, v, w)]
    if min(lengths) == 0.0:
        raise CameraError("camera frame has a zero-length axis")
    volume = np.dot(np.cross(u, v), w) / (lengths[0] * lengths[1] * lengths[2])
    if abs(volume) < _MIN_FRAME_VOLUME:
        raise CameraError("camera frame is degenerate: u, v, w are not independent")
    w_hat = w / lengths[2]
    v_perp = v - np.dot(v, w_hat) * w_hat
    v_hat = v_perp / np.linalg.norm(v_perp)
    u_hat = np.cross(v_hat, w_hat)
    if mirrored:
        u_hat = -u_hat
    if np.dot(u_hat, u) < 0.0:
        if mirrored:
            raise CameraError("camera frame is right-handed: a mirrored frame has u = -(v x w)")
        raise CameraError("camera frame is left-handed: expected u = v x w")
    return u_hat, v_hat, w_hat


def look_at(e, target, up=(0.0, 0.0, 1.0)):
    """The textbook's frame from a gaze: w = -gaze, u = up x w, v = w x u."""
    e = np.asarray(e, dtype=np.float64)
    gaze = np.asarray(target, dtype=np.float64) - e
    if np.linalg.norm(gaze) == 0.0:
        raise CameraError("look_at: the target is the viewpoint")
    w = -gaze / np.linalg.norm(gaze)
    up = np.asarray(up, dtype=np.float64)
    if not np.linalg.norm(up) > 0.0:
        raise CameraError("look_at: up has no direction")
    # Unit up, so the parallel test below measures the angle, not up's length.
    u = np.cross(up / np.linalg.norm(up), w)
    if np.linalg.norm(u) < _MIN_FRAME_VOLUME:
        raise CameraError("look_at: up is parallel to the gaze")
    u /= np.linalg.norm(u)
    return u, np.cross(w, u), w


@dataclass(frozen=True)
class Camera:
    """A textbook camera: frame, image-plane window and raster.

    clip_start and clip_end are depths along -w (Blender's clipping planes), so
    a ray's t range depends on its angle to the view axis. mirrored: a
    left-handed frame (u = -(v x w)), the view of a negatively scaled camera.
    """

    e: np.ndarray
    u: np.ndarray
    v: np.ndarray
    w: np.ndarray
    l: float
    r: float
    b: float
    t: float
    nx: int
    ny: int
    projection: str = PERSPECTIVE
    d: float = 1.0
    clip_start: float = 0.0
    clip_end: float = np.inf
    mirrored: bool = False

    def __post_init__(self):
        u, v, w = orthonormal_frame(self.u, self.v, self.w, self.mirrored)
        object.__setattr__(self, "e", np.asarray(self.e, dtype=np.float64).reshape(3))
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "v", v)
        object.__setattr__(self, "w", w)
        if self.projection not in PROJECTIONS:
            raise CameraError(f"unknown projection {self.projection!r}")
        if int(self.nx) < 1 or int(self.ny) < 1:
            raise CameraError(f"raster must be at least 1 x 1, got {self.nx} x {self.ny}")
        object.__setattr__(self, "nx", int(self.nx))
        object.__setattr__(self, "ny", int(self.ny))
        if not (self.r > self.l and self.t > self.b):
            raise CameraError("image plane needs l < r and b < t")
        if self.projection == PERSPECTIVE and not self.d > 0.0:
            raise CameraError("perspective camera needs d > 0")
        if not (0.0 <= self.clip_start < self.clip_end):
            raise CameraError("clipping needs 0 <= clip_start < clip_end")

    @property
    def is_perspective(self):
        return self.projection == PERSPECTIVE

    def basis(self):
        """Camera-to-world rotation: the columns are u, v, w."""
        return np.column_stack((self.u, self.v, self.w))

    def pixel_uv(self, i, j):
        """Image-plane coordinates u, v of raster positions i, j.

        i and j may be fractional: the pixel centre is (i + 0.5, j + 0.5).
        """
        u = self.l + (self.r - self.l) * (np.asarray(i, dtype=np.float64)) / self.nx
        v = self.b + (self.t - self.b) * (np.asarray(j, dtype=np.float64)) / self.ny
        return u, v

    def raster_of_uv(self, u, v):
        """Inverse of pixel_uv: continuous raster coordinates of (u, v)."""
        i = (np.asarray(u) - self.l) * self.nx / (self.r - self.l)
        j = (np.asarray(v) - self.b) * self.ny / (self.t - self.b)
        return i, j


def sample_offsets(samples_per_axis):
    """k x k stratified sample positions inside a pixel, in [0, 1)^2.

    Deterministic: the centre of each of the k x k strata, so k = 1 is the
    textbook's pixel centre (i + 0.5, j + 0.5).
    """
    k = int(samples_per_axis)
    if k < 1:
        raise ValueError("samples per axis must be at least 1")
    centres = (np.arange(k) + 0.5) / k
    si, sj = np.meshgrid(centres, centres, indexing="xy")
    return np.column_stack((si.ravel(), sj.ravel()))


def viewing_rays(camera, i, j):
    """Viewing rays through continuous raster positions i, j (1-D arrays).

    Returns Rays with unit directions; t_min and t_max are the clipping depths
    turned into distances along each ray.
    """
    u, v = camera.pixel_uv(i, j)
    return rays_through(camera, u, v)


def rays_through(camera, u, v):
    """Viewing rays through image-plane points (u, v) (paired 1-D arrays)."""
    n = u.shape[0]
    if camera.is_perspective:
        direction, length = perspective_directions(camera, u, v)
        direction /= length[:, None]
        origin = np.broadcast_to(camera.e, (n, 3))
        # Depth along -w per unit of distance along the ray.
        depth_per_distance = camera.d / length
    else:
        origin = camera.e + u[:, None] * camera.u + v[:, None] * camera.v
        direction = np.broadcast_to(-camera.w, (n, 3))
        depth_per_distance = np.ones(n)
    t_min = camera.clip_start / depth_per_distance
    t_max = camera.clip_end / depth_per_distance
    return Rays(origin, direction, t_min, t_max)


@dataclass(frozen=True)
class CameraRays:
    """The viewing rays of the pixel block [i0, i1) x [j0, j1), k x k samples a pixel, as a grid.

    The samples form a grid whose columns share u and whose rows share v:
    column c is sample c % k of pixel i0 + c // k, row r likewise, and ray
    (r, c) is number r * len(U) + c. The aggregate traces a perspective
    camera's grid by separable formulas (core.accel.camera_grid).
    """

    camera: Camera
    i0: int
    i1: int
    j0: int
    j1: int
    k: int = 1

    @property
    def U(self):
        return self.camera.pixel_uv(self._positions(self.i0, self.i1), 0.0)[0]

    @property
    def V(self):
        return self.camera.pixel_uv(0.0, self._positions(self.j0, self.j1))[1]

    def _positions(self, first, last):
        offsets = (np.arange(self.k) + 0.5) / self.k
        return (np.arange(first, last)[:, None] + offsets).ravel()

    @property
    def shape(self):
        """(rows, columns) of the sample grid."""
        return ((self.j1 - self.j0) * self.k, (self.i1 - self.i0) * self.k)

    def __len__(self):
        rows, columns = self.shape
        return rows * columns

    def rays(self, index=None):
        """The general Rays of the grid's rays `index` (flat indices; all of them by default)."""
        U, V = self.U, self.V
        if index is None:
            return rays_through(self.camera, np.tile(U, len(V)), np.repeat(V, len(U)))
        r, c = np.divmod(index, len(U))
        return rays_through(self.camera, U[c], V[r])


def perspective_directions(camera, U, V):
    """The lecture's unnormalised D = U u + V v - d w and |D|, for paired 1-D image-plane U, V.

    D is (n, 3), stored column by column (core.vectors).
    """
    D = (camera.u[:, None] * U + camera.v[:, None] * V - (camera.d * camera.w)[:, None]).T
    return D, vectors.norm(D)


def pixel_rays(camera, i0, i1, j0, j1, samples_per_axis=1):
    """Viewing rays of the pixel block [i0, i1) x [j0, j1), k x k samples innermost.

    Ray index = ((j - j0) * (i1 - i0) + (i - i0)) * k^2 + sample.
    """
    offsets = sample_offsets(samples_per_axis)
    jj, ii = np.mgrid[j0:j1, i0:i1]
    ri = (ii.reshape(-1, 1) + offsets[None, :, 0]).ravel()
    rj = (jj.reshape(-1, 1) + offsets[None, :, 1]).ravel()
    return viewing_rays(camera, ri, rj)


def _tangent_extent(x, z, R):
    """Range of x'/z' over the circle of radius R about (x, z), z > R.

    The planes through the eye tangent to the sphere have slopes k solving
    k^2 (z^2 - R^2) - 2 k x z + x^2 - R^2 = 0.
    """
    denom = z * z - R * R
    root = R * np.sqrt(np.maximum(x * x + z * z - R * R, 0.0))
    return (x * z - root) / denom, (x * z + root) / denom


def sphere_raster_bounds(camera, centres, radii):
    """Pixel rectangles [i0, i1) x [j0, j1) that each sphere's outline can cover.

    The exact tangent-plane extent of the projected sphere, widened by one
    pixel for rounding; the whole raster for a sphere that reaches behind the
    eye plane, an empty rectangle for one wholly behind it or beyond clip_end.
    Returns an (n, 4) int array of (i0, i1, j0, j1).
    """
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    rel = centres - camera.e
    x, y, z = rel @ camera.u, rel @ camera.v, -(rel @ camera.w)
    n = len(radii)
    u_lo, u_hi = np.full(n, -np.inf), np.full(n, np.inf)
    v_lo, v_hi = np.full(n, -np.inf), np.full(n, np.inf)
    if camera.is_perspective:
        # Spheres wholly in front of the eye plane, with a margin against a
        # near-zero denominator; the rest keep the whole raster.
        front = z > radii * (1.0 + 1e-6)
        kx_lo, kx_hi = _tangent_extent(x[front], z[front], radii[front])
        ky_lo, ky_hi = _tangent_extent(y[front], z[front], radii[front])
        u_lo[front], u_hi[front] = camera.d * kx_lo, camera.d * kx_hi
        v_lo[front], v_hi[front] = camera.d * ky_lo, camera.d * ky_hi
    else:
        u_lo, u_hi = x - radii, x + radii
        v_lo, v_hi = y - radii, y + radii
    i_lo, j_lo = camera.raster_of_uv(u_lo, v_lo)
    i_hi, j_hi = camera.raster_of_uv(u_hi, v_hi)
    with np.errstate(invalid="ignore"):
        bounds = np.column_stack((
            np.clip(np.floor(i_lo) - 1, 0, camera.nx),
            np.clip(np.ceil(i_hi) + 1, 0, camera.nx),
            np.clip(np.floor(j_lo) - 1, 0, camera.ny),
            np.clip(np.ceil(j_hi) + 1, 0, camera.ny),
        ))
    hidden = (z + radii < camera.clip_start) | (z - radii > camera.clip_end)
    if camera.is_perspective:
        hidden |= z + radii <= 0.0
    bounds[hidden] = 0
    return bounds.astype(np.int64)
