"""The ray-tracing loop: for each pixel, the viewing ray, its first hit, its colour.

The raster is cut into tiles so memory stays bounded whatever the resolution.
Within a tile each shape is tested only against the pixels its projected
outline can cover (camera.sphere_raster_bounds); the hits then go, compacted,
to the integrator. A perspective camera's samples form a separable grid per
tile, and its spheres are intersected by the grid formulas of core.primary;
other cameras build every ray. Tiles run on a small thread pool: numpy
releases the GIL.
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from . import vectors
from .camera import Rays, block_rays, perspective_directions, sample_offsets, sphere_raster_bounds
from .errors import SettingError
from .hit import MISS, HitRecord
from .integrator import shade
from .shading import light_strata
from .primary import SphereFrames, grid_hits, own_shape_distances
from .spheres import complete_hits, shape_distances

# What a render can hand back besides colour; each is (ny, nx[, 3]) and
# describes the ray through the pixel centre.
AUX_OUTPUTS = ("distance", "position", "normal", "object_index", "origin", "direction")

# Samples across a block: large enough that numpy's per-call cost is shared by
# many rays and two tile threads seldom wait for each other's Python steps
# (the GIL), small enough to stay in cache. Of 128..1024 measured at 1920x1080,
# 1 spp, 2 threads, 512 was fastest at 100 and 1000 spheres.
BLOCK_SIDE = 512


@dataclass
class RenderResult:
    """Row 0 is the bottom row (Blender's pixel order)."""

    rgba: np.ndarray
    distance: np.ndarray = None
    position: np.ndarray = None
    normal: np.ndarray = None
    object_index: np.ndarray = None
    origin: np.ndarray = None
    direction: np.ndarray = None
    tiles_done: int = 0
    tiles_total: int = 0

    @property
    def complete(self):
        return self.tiles_done == self.tiles_total


@dataclass(frozen=True)
class Tile:
    i0: int
    i1: int
    j0: int
    j1: int


def tiles_of(camera, size):
    """Tiles covering the raster, bottom row first."""
    return [
        Tile(i0, min(i0 + size, camera.nx), j0, min(j0 + size, camera.ny))
        for j0 in range(0, camera.ny, size)
        for i0 in range(0, camera.nx, size)
    ]


def allocate_result(camera, outputs, n_tiles):
    ny, nx = camera.ny, camera.nx
    result = RenderResult(rgba=np.zeros((ny, nx, 4), dtype=np.float32), tiles_total=n_tiles)
    for name in outputs:
        if name not in AUX_OUTPUTS:
            raise SettingError(f"unknown render output {name!r}; choose from {AUX_OUTPUTS}")
        if name == "distance":
            buffer = np.full((ny, nx), np.inf)
        elif name == "object_index":
            buffer = np.full((ny, nx), MISS, dtype=np.int32)
        else:
            buffer = np.full((ny, nx, 3), np.nan)
        setattr(result, name, buffer)
    return result


class TileTracer:
    """Renders tiles of one camera and scene into one RenderResult."""

    def __init__(self, camera, scene, settings, outputs=()):
        self.camera = camera
        self.scene = scene
        self.settings = settings
        self.outputs = tuple(outputs)
        k = int(settings.samples)
        self.offsets = sample_offsets(k)
        self.colour_samples = len(self.offsets)
        # The aux outputs describe the pixel-centre ray: an odd k has it among
        # its samples, an even k gets it as one extra, uncounted sample.
        self.centre_sample = None
        if self.outputs:
            centre = np.flatnonzero(np.all(np.isclose(self.offsets, 0.5), axis=1))
            if len(centre):
                self.centre_sample = int(centre[0])
            else:
                self.offsets = np.vstack((self.offsets, [[0.5, 0.5]]))
                self.centre_sample = len(self.offsets) - 1
        lights = scene.lights
        # Lights with an extent are sampled, one point per sample, only when there are k x k > 1 samples.
        self.samples_lights = k > 1 and any(lights.is_soft(index) for index in range(len(lights)))
        self.bounds = sphere_raster_bounds(camera, scene.shapes.centre, scene.shapes.radius)
        self.samples_per_axis = k
        self.frames = None
        if camera.is_perspective:
            self.frames = SphereFrames(camera, scene.shapes, settings.method, settings.float_type)
        tile_size = int(settings.tile_size or self.block_side)
        self.tiles = tiles_of(camera, tile_size)
        self.result = allocate_result(camera, self.outputs, len(self.tiles))
        # One row of a tile's pixels before anything is hit: background, and alpha 0 when transparent.
        empty = np.append(np.asarray(scene.background, dtype=np.float32), 0.0 if settings.transparent else 1.0)
        self.empty_pixels = np.tile(empty.astype(np.float32), (tile_size, 1))

    def shapes_in(self, tile):
        b = self.bounds
        overlap = (b[:, 0] < tile.i1) & (b[:, 1] > tile.i0) & (b[:, 2] < tile.j1) & (b[:, 3] > tile.j0)
        return np.flatnonzero(overlap)

    def tile_rays(self, tile):
        return block_rays(self.camera, tile.i0, tile.i1, tile.j0, tile.j1, self.offsets)

    def primary_hits(self, tile, rays):
        """Nearest hits of a tile's rays, each shape against its own rectangle."""
        h, w, s = tile.j1 - tile.j0, tile.i1 - tile.i0, len(self.offsets)
        grid = (h, w, s)
        direction = rays.direction.reshape(grid + (3,))
        per_ray_origin = not self.camera.is_perspective
        origin = rays.origin.reshape(grid + (3,)) if per_ray_origin else self.camera.e
        t_min = rays.t_min.reshape(grid)
        t_max = rays.t_max.reshape(grid)
        best = np.full(grid, np.inf)
        index = np.full(grid, MISS, dtype=np.int32)
        shapes = self.scene.shapes
        dtype = self.settings.float_type
        for k in self.shapes_in(tile):
            i0, i1, j0, j1 = self.bounds[k]
            rows = slice(max(j0, tile.j0) - tile.j0, min(j1, tile.j1) - tile.j0)
            cols = slice(max(i0, tile.i0) - tile.i0, min(i1, tile.i1) - tile.i0)
            o = origin[rows, cols] if per_ray_origin else origin
            t = shape_distances(
                shapes, k, o, direction[rows, cols], t_min[rows, cols], t_max[rows, cols],
                self.settings.method, dtype,
            )
            best_view, index_view = best[rows, cols], index[rows, cols]
            closer = t < best_view
            best_view[closer] = t[closer]
            index_view[closer] = k
        hit = HitRecord.empty(len(rays))
        hit.distance[:] = best.ravel()
        hit.object_index[:] = index.ravel()
        return complete_hits(shapes, np.asarray(rays.origin), np.asarray(rays.direction), hit)

    def grid_uv(self, tile, k):
        """U of the grid's columns and V of its rows: k x k stratum centres per pixel."""
        offsets = (np.arange(k) + 0.5) / k
        x = (np.arange(tile.i0, tile.i1)[:, None] + offsets).ravel()
        y = (np.arange(tile.j0, tile.j1)[:, None] + offsets).ravel()
        return self.camera.pixel_uv(x, y)

    def rectangles(self, tile, k):
        """(shape, grid rows, grid columns) of each shape's outline within the tile."""
        for s in self.shapes_in(tile):
            i0, i1, j0, j1 = self.bounds[s]
            rows = slice((max(j0, tile.j0) - tile.j0) * k, (min(j1, tile.j1) - tile.j0) * k)
            cols = slice((max(i0, tile.i0) - tile.i0) * k, (min(i1, tile.i1) - tile.i0) * k)
            yield s, rows, cols

    def grid_primary(self, tile, k):
        """Grid U, V and nearest (tau, index) of a tile sampled k x k per pixel."""
        U, V = self.grid_uv(tile, k)
        tau, index = grid_hits(self.camera, self.scene.shapes, self.frames, self.settings, U, V,
                               self.rectangles(tile, k))
        return U, V, tau, index

    def grid_hit_record(self, U, V, tau, index, rows):
        """Rays and completed HitRecord of the grid rays `rows` (flat indices) that hit.

        Returns the rows kept (rows whose hit the per-ray formula confirms), their
        rays and hits; rows it drops are set to MISS in index.
        """
        camera = self.camera
        r, c = np.divmod(rows, len(U))
        D, length = perspective_directions(camera, U[c], V[r])
        d = D / length[:, None]
        # viewing_rays' arithmetic, so these are the very rays it would make.
        depth_per_distance = camera.d / length
        t_min, t_max = camera.clip_start / depth_per_distance, camera.clip_end / depth_per_distance
        k = index.ravel()[rows]
        settings = self.settings
        t = own_shape_distances(self.scene.shapes, k, camera.e[None, :], d, t_min, t_max,
                                settings.method, settings.float_type)
        # A silhouette ray the grid counted as a hit and the per-ray formula not: a miss.
        met = np.isfinite(t)
        if not met.all():
            index.ravel()[rows[~met]] = MISS
            rows, d, t_min, t_max, k, t = rows[met], d[met], t_min[met], t_max[met], k[met], t[met]
        n = len(rows)
        hit = HitRecord(t, vectors.empty(n), vectors.empty(n), k)
        complete_hits(self.scene.shapes, camera.e[None, :], d, hit)
        return rows, Rays(np.broadcast_to(camera.e, (n, 3)), d, t_min, t_max), hit

    def render_grid_block(self, tile):
        k = self.samples_per_axis
        h, w = tile.j1 - tile.j0, tile.i1 - tile.i0
        U, V, tau, index = self.grid_primary(tile, k)
        rows = np.flatnonzero(index.ravel() != MISS)
        region = (slice(tile.j0, tile.j1), slice(tile.i0, tile.i1))
        block = self.result.rgba[region]
        # Background and alpha of every pixel first: whole rows of one repeating pattern.
        block[...] = self.empty_pixels[:w]
        transparent = self.settings.transparent
        if k == 1:
            # One sample per pixel: the hit pixels' colours in place.
            if len(rows):
                rows, rays, hit = self.grid_hit_record(U, V, tau, index, rows)
                r, c = np.divmod(rows, w)
                block[r, c, :3] = shade(self.scene, self.settings, rays, hit)
                if transparent:
                    block[r, c, 3] = 1.0
        else:
            colour = np.empty((len(V) * len(U), 3))
            colour[:] = self.scene.background
            if len(rows):
                rows, rays, hit = self.grid_hit_record(U, V, tau, index, rows)
                colour[rows] = shade(self.scene, self.settings, rays, hit,
                                     light_samples=self.grid_light_samples(tile, k, rows))
            # Samples of a pixel in sample_offsets' order, so the mean adds them as the ray path does.
            per_pixel = colour.reshape(h, k, w, k, 3).transpose(0, 2, 1, 3, 4).reshape(h, w, k * k, 3)
            block[..., :3] = per_pixel.mean(axis=2)
            if transparent:
                block[..., 3] = (index != MISS).reshape(h, k, w, k).mean(axis=(1, 3))
        if self.outputs:
            if k % 2:
                centre = slice(k // 2, None, k)
                U, V, tau, index = U[centre], V[centre], tau[centre, centre], index[centre, centre]
            else:
                U, V, tau, index = self.grid_primary(tile, 1)
            self.write_grid_outputs(region, U, V, tau, index)

    def grid_light_samples(self, tile, k, rows):
        """light_strata of the grid rays `rows` (flat indices of the tile's k x k grid), or None."""
        if not self.samples_lights:
            return None
        r, c = np.divmod(rows, (tile.i1 - tile.i0) * k)
        return light_strata(tile.i0 + c // k, tile.j0 + r // k, (r % k) * k + c % k, k)

    def ray_light_samples(self, block):
        """light_strata of a ray block's samples (pixel by pixel, sample_offsets' order), or None.

        The extra centre sample of an even k (aux outputs only) sees the lights' centres.
        """
        if not self.samples_lights:
            return None
        k = self.samples_per_axis
        jj, ii, s = np.meshgrid(np.arange(block.j0, block.j1), np.arange(block.i0, block.i1),
                                np.arange(len(self.offsets)), indexing="ij")
        uv = light_strata(ii.ravel(), jj.ravel(), s.ravel(), k)
        uv[s.ravel() >= k * k] = 0.5
        return uv

    def write_grid_outputs(self, region, U, V, tau, index):
        """The aux outputs of the pixel-centre grid (one ray per pixel)."""
        camera = self.camera
        h, w = len(V), len(U)
        uu, vv = np.meshgrid(U, V)
        D, length = perspective_directions(camera, uu.ravel(), vv.ravel())
        values = {
            "distance": np.full(h * w, np.inf), "position": np.full((h * w, 3), np.nan),
            "normal": np.full((h * w, 3), np.nan), "object_index": index.ravel(),
            "origin": np.broadcast_to(camera.e, (h * w, 3)), "direction": D / length[:, None],
        }
        rows = np.flatnonzero(index.ravel() != MISS)
        if len(rows):
            rows, _, hit = self.grid_hit_record(U, V, tau, index, rows)
            values["distance"][rows] = hit.distance
            values["position"][rows] = hit.position
            values["normal"][rows] = hit.normal
        for name in self.outputs:
            getattr(self.result, name)[region] = values[name].reshape((h, w) + values[name].shape[1:])

    @property
    def block_side(self):
        """Pixels across a block of about BLOCK_SIDE x BLOCK_SIDE samples."""
        return max(1, BLOCK_SIDE // self.samples_per_axis)

    def render_tile(self, tile):
        """Render one tile, in blocks of about BLOCK_SIDE x BLOCK_SIDE samples."""
        side = self.block_side
        render_block = self.render_grid_block if self.frames is not None else self.render_ray_block
        for j0 in range(tile.j0, tile.j1, side):
            for i0 in range(tile.i0, tile.i1, side):
                render_block(Tile(i0, min(i0 + side, tile.i1), j0, min(j0 + side, tile.j1)))
        return tile

    def render_ray_block(self, block):
        """A block by the general path: every sample's viewing ray, nearest_hit's arithmetic."""
        rays = self.tile_rays(block)
        hit = self.primary_hits(block, rays)
        colour = shade(self.scene, self.settings, rays, hit, light_samples=self.ray_light_samples(block))
        h, w, s = block.j1 - block.j0, block.i1 - block.i0, len(self.offsets)
        colour = colour.reshape(h, w, s, 3)[:, :, : self.colour_samples]
        covered = hit.hit.reshape(h, w, s)[:, :, : self.colour_samples]
        region = (slice(block.j0, block.j1), slice(block.i0, block.i1))
        result = self.result
        result.rgba[region + (slice(0, 3),)] = colour.mean(axis=2)
        result.rgba[region + (3,)] = covered.mean(axis=2) if self.settings.transparent else 1.0
        if self.outputs:
            c = self.centre_sample
            per_sample = {
                "distance": hit.distance, "position": hit.position, "normal": hit.normal,
                "object_index": hit.object_index, "origin": np.broadcast_to(rays.origin, (len(rays), 3)),
                "direction": rays.direction,
            }
            for name in self.outputs:
                values = per_sample[name]
                getattr(result, name)[region] = values.reshape((h, w, s) + values.shape[1:])[:, :, c]

    def run(self):
        """Render every tile; yields each finished Tile (stop early by not iterating on)."""
        threads = max(1, int(self.settings.threads))
        if threads == 1:
            for tile in self.tiles:
                done = self.render_tile(tile)
                self.result.tiles_done += 1
                yield done
            return
        with ThreadPoolExecutor(max_workers=threads) as pool:
            # A small window of tiles in flight, so stopping early wastes little.
            pending = []
            queue = iter(self.tiles)
            for tile in queue:
                pending.append(pool.submit(self.render_tile, tile))
                if len(pending) >= 2 * threads:
                    break
            while pending:
                done = pending.pop(0).result()
                nxt = next(queue, None)
                if nxt is not None:
                    pending.append(pool.submit(self.render_tile, nxt))
                self.result.tiles_done += 1
                try:
                    yield done
                except GeneratorExit:
                    for future in pending:
                        future.cancel()
                    raise


def render(camera, scene, settings, outputs=()):
    """Render the whole raster; returns a RenderResult."""
    tracer = TileTracer(camera, scene, settings, outputs)
    for _ in tracer.run():
        pass
    return tracer.result

