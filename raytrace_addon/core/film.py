"""The film: the accumulated image of a render and its passes (pbrt's Film).

The renderer hands the film each finished block of pixels; the film keeps them
as the caller asked:

- LINEAR (the default): rgba (ny, nx, 4) float32 linear radiance, 16 bytes a pixel.
- SRGB8: rgba8 (ny, nx, 4) uint8, sRGB-encoded as each block arrives, 4 bytes a
  pixel: an 8-bit file (PNG) never needs the float image of the whole frame.

Passes (aux outputs), each describing the ray through the pixel centre, cost
per pixel: distance 8 bytes, position 24, normal 24, object_index 4,
direction 24, origin 24 (none for a perspective camera: every ray starts at e,
and the pass is that one point broadcast, a read-only view).
Row 0 is the bottom row (Blender's pixel order).

FramePasses hands the same passes out after a render from its per-pixel hit record
alone (distance and object_index, 12 bytes a pixel): position, normal, direction
and origin are computed on first access, by the formulas the render itself uses.
"""

from dataclasses import dataclass, field

import numpy as np

from .camera import CameraRays
from .errors import SettingError
from .hit import MISS, HitRecord
from .image import to_8bit
from .limits import PASS_BYTES, check_memory, check_render_size
from .solid_hits import PLANES, complete_scene_hits

# What a render can hand back besides colour; each is (ny, nx[, 3]) and
# describes the ray through the pixel centre.
AUX_OUTPUTS = ("distance", "position", "normal", "object_index", "origin", "direction")

LINEAR = "linear"
SRGB8 = "srgb8"
ENCODINGS = (LINEAR, SRGB8)
COLOUR_BYTES = {LINEAR: 16, SRGB8: 4}  # per pixel
# The per-pixel hit record of a render: with the camera and the shapes it determines every other pass.
RECORD_OUTPUTS = ("distance", "object_index")
# Pixels a FramePasses computes at a time: its temporaries stay a few MiB whatever the raster.
DERIVE_PIXELS = 1 << 17


@dataclass
class RenderResult:
    """The film's buffers. rgba: float32 linear (LINEAR films); rgba8: uint8 sRGB (SRGB8 films)."""

    rgba: np.ndarray = None
    distance: np.ndarray = None
    position: np.ndarray = None
    normal: np.ndarray = None
    object_index: np.ndarray = None
    origin: np.ndarray = None
    direction: np.ndarray = None
    tiles_done: int = 0
    tiles_total: int = 0
    rgba8: np.ndarray = None
    notes: list = field(default_factory=list)  # one line each: how the render was made, when not as asked

    @property
    def complete(self):
        return self.tiles_done == self.tiles_total


def film_buffers(camera, outputs, encoding, samples=1, threads=1):
    """The buffers a Film of `outputs` and `encoding` allocates: {name: (shape, dtype, fill)} (a
    perspective camera's origin pass is one point broadcast, no buffer). Refuses unknown names,
    and a frame that cannot fit in memory with the blocks in flight of `threads` tracing `samples`
    (limits.working_bytes)."""
    if encoding not in ENCODINGS:
        raise SettingError(f"unknown film encoding {encoding!r}; choose from {ENCODINGS}")
    ny, nx = camera.ny, camera.nx
    unknown = [name for name in outputs if name not in AUX_OUTPUTS]
    if unknown:
        raise SettingError(f"unknown render output {unknown[0]!r}; choose from {AUX_OUTPUTS}")
    # A SettingError now, not a MemoryError half-way through allocating.
    check_render_size(nx, ny, outputs, colour_bytes=COLOUR_BYTES[encoding], samples=samples, threads=threads)
    buffers = {"rgba": ((ny, nx, 4), np.float32, 0)} if encoding == LINEAR else {"rgba8": ((ny, nx, 4), np.uint8, 0)}
    for name in outputs:
        if name == "distance":
            buffers[name] = ((ny, nx), np.float64, np.inf)
        elif name == "object_index":
            buffers[name] = ((ny, nx), np.int32, MISS)
        elif not (name == "origin" and camera.is_perspective):
            buffers[name] = ((ny, nx, 3), np.float64, np.nan)
    return buffers


def filled(name, shape, dtype, fill):
    """A Film's allocator: a new array of `shape` and `dtype` holding `fill` (name: which buffer)."""
    return np.zeros(shape, dtype=dtype) if fill == 0 else np.full(shape, fill, dtype=dtype)


class Film:
    """The image and passes of one camera's raster, filled block by block.

    allocate(name, shape, dtype, fill) makes each buffer (default: filled, in this process's
    memory; the worker pool's hands out views of memory shared with the workers).
    """

    def __init__(self, camera, outputs=(), encoding=LINEAR, tiles_total=0, allocate=filled, samples=1, threads=1):
        buffers = film_buffers(camera, outputs, encoding, samples, threads)
        self.encoding = encoding
        self.outputs = tuple(outputs)
        self.result = RenderResult(tiles_total=tiles_total)
        for name, (shape, dtype, fill) in buffers.items():
            setattr(self.result, name, allocate(name, shape, dtype, fill))
        if "origin" in self.outputs and "origin" not in buffers:
            self.result.origin = np.broadcast_to(camera.e, (camera.ny, camera.nx, 3))

    def pixels(self, region):
        """A float32 (h, w, 4) linear buffer for the block `region` (row slice, column slice), to fill
        and then hand to commit(): the image itself for a LINEAR film, a scratch buffer otherwise."""
        if self.encoding == LINEAR:
            return self.result.rgba[region]
        rows, cols = region
        return np.empty((rows.stop - rows.start, cols.stop - cols.start, 4), dtype=np.float32)

    def commit(self, region, pixels):
        """The block's pixels are final: encode them (SRGB8)."""
        if self.encoding == SRGB8:
            # to_8bit turns rows over (a picture's first row is its top): turned over twice, the block's own order.
            self.result.rgba8[region] = to_8bit(pixels[::-1])

    def write_outputs(self, region, values):
        """The passes of a block: values[name] is flat over its pixels (h * w[, 3])."""
        rows, cols = region
        shape = (rows.stop - rows.start, cols.stop - cols.start)
        for name in self.outputs:
            if name == "origin" and not self.result.origin.flags.writeable:
                continue  # one point for every pixel, already there
            getattr(self.result, name)[region] = values[name].reshape(shape + values[name].shape[1:])


def record_outputs(outputs):
    """The film outputs a FramePasses of `outputs` needs: the hit record, if any pass depends on it."""
    unknown = [name for name in outputs if name not in AUX_OUTPUTS]
    if unknown:
        raise SettingError(f"unknown render output {unknown[0]!r}; choose from {AUX_OUTPUTS}")
    return RECORD_OUTPUTS if set(outputs) & {"distance", "object_index", "position", "normal"} else ()


class FramePasses:
    """The pixel-centre passes `outputs` of a finished render, each made on first access, then kept.

    Built from the render's hit record (result: a RenderResult of record_outputs(outputs)),
    its camera and its shapes (and solids): position and normal by solid_hits.complete_scene_hits and
    direction and origin by CameraRays, as the render computes them (bit for bit), a
    band of rows at a time. A pass not in `outputs` is None. Each array handed out is
    the caller's to change: while position or normal are still to be made from the
    record, distance and object_index are handed out as copies of it, and the record
    is let go once nothing more is to be made from it. FramePasses.kept hands out arrays
    already made.
    """

    def __init__(self, camera, shapes, outputs, result, made=None, solids=None):
        self.camera, self.shapes, self.solids = camera, shapes, solids
        self.outputs = tuple(outputs)
        record_outputs(self.outputs)  # unknown names refused now, not on first access
        self.record = None if result is None else (result.distance, result.object_index)
        self.made = dict(made or {})

    @classmethod
    def kept(cls, passes):
        """The passes {name: array} as they are (a film's that kept them, or arrays of one's own)."""
        return cls(None, None, tuple(passes), None, made=passes)

    def get(self, name):
        """The pass `name` (film.AUX_OUTPUTS) as the film would have kept it, or None if not asked for."""
        if name not in self.outputs:
            return None
        for _ in self.make_steps(name):
            pass
        return self.made[name]

    def make_steps(self, name, band_pixels=DERIVE_PIXELS):
        """get(name)'s making, a band of about `band_pixels` a step: yields (rows made, rows) after each
        band (for a caller that hands its thread back between two); nothing when the pass is made or
        not asked for."""
        if name in self.outputs and name not in self.made:
            self.made[name] = yield from self._make(name, band_pixels)
            if all(n in self.made for n in self.outputs if n in ("distance", "object_index", "position", "normal")):
                self.record = None

    def _make(self, name, band_pixels):
        ny, nx = self.camera.ny, self.camera.nx
        if name == "origin" and self.camera.is_perspective:
            return np.broadcast_to(self.camera.e, (ny, nx, 3))
        if name in RECORD_OUTPUTS:
            kept = self.record[RECORD_OUTPUTS.index(name)]
            pending = {"position", "normal"} & (set(self.outputs) - set(self.made))
            return kept.copy() if pending else kept
        check_memory(nx * ny * PASS_BYTES[name], f"the {name} pass of a {nx} x {ny} render")
        out = np.full((ny, nx, 3), np.nan)
        band = max(1, band_pixels // nx)
        for j0 in range(0, ny, band):
            j1 = min(j0 + band, ny)
            rays = CameraRays(self.camera, 0, nx, j0, j1, 1).rays()
            if name in ("origin", "direction"):
                out[j0:j1] = np.broadcast_to(getattr(rays, name), (len(rays), 3)).reshape(j1 - j0, nx, 3)
                yield j1, ny
                continue
            distance, object_index = (a[j0:j1].ravel() for a in self.record)
            rows = np.flatnonzero(object_index != MISS)
            hits = rays.subset(rows)
            hit = complete_scene_hits(self.shapes, self.solids, PLANES, np.asarray(hits.origin), hits.direction,
                                      HitRecord.found(distance[rows], object_index[rows]))
            out[j0:j1].reshape(-1, 3)[rows] = getattr(hit, name)
            yield j1, ny
        return out
