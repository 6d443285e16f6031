"""The ray-tracing loop: for each pixel, the viewing ray, its first hit, its colour.

The raster is cut into tiles so memory stays bounded whatever the resolution.
Each block of a tile is one CameraRays batch; the aggregate finds its hits
(core.aggregate) and the integrator their colours, for the hit rays only.
Tiles run in worker processes (core.workers.pool), or on threads of this process
(numpy releases the GIL, but its Python-side work holds it). core.reference is
the same loop with every step the plainest one.
"""

from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .aggregate import Aggregate
from .camera import CameraRays, sphere_raster_bounds
from .film import LINEAR, Film, film_buffers, filled
from .hit import MISS
from .integrator import Integrator
from .limits import BLOCK_SIDE
from .shading import light_strata
from .workers import pool
from .workers.interpreter import InterpreterError

# Samples across a block: large enough that numpy's per-call cost is shared by many rays and two
# tile threads seldom wait for each other's Python steps (the GIL), small enough to keep the
# per-block arrays modest. 256, 384 and 512 measured: docs/speed.md, "Reverted to 512". BLOCK_SIDE = 512
# is in core/limits.py, whose memory check counts the blocks in flight.
# What a pixel on a mirror or on glass costs, in pixels whose ray stops at its first hit (its
# reflected and refracted rays are general rays): an order of magnitude only, for the order of
# the tiles (docs/speed.md, "Scheduling").
BOUNCE_PIXEL_COST = 10
# A render shared by several workers (balanced_tiles): tiles a worker at least, the share of the
# estimated cost cut finer at the end, how many times, and the smallest side cut to.
TILES_PER_WORKER = 3
TAIL_SHARE = 0.25
TAIL_SPLITS = 1
MIN_TILE_SIDE = 32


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


def tile_costs(camera, scene, tiles):
    """An estimate of each tile's tracing time, in plain pixels: its pixels, and
    BOUNCE_PIXEL_COST - 1 more for each pixel that the raster bounds of a mirror
    or glass shape cover (sphere_raster_bounds of its bounding ball)."""
    lo = np.array([(tile.i0, tile.j0) for tile in tiles], dtype=np.int64)
    hi = np.array([(tile.i1, tile.j1) for tile in tiles], dtype=np.int64)
    cost = np.prod(hi - lo, axis=1).astype(np.float64)
    m = scene.materials
    bouncing = np.flatnonzero((m.km > 0).any(axis=1) | (m.transmission > 0))
    centres, radii = scene.bounding_spheres()
    bounds = sphere_raster_bounds(camera, centres[bouncing], radii[bouncing])
    covered = np.zeros(len(tiles))
    step = max(1, (1 << 20) // len(tiles))  # (tile, shape) rectangle pairs at a time: bounded memory
    for first in range(0, len(bounds), step):
        b = bounds[first:first + step]
        width = np.minimum(hi[:, None, 0], b[None, :, 1]) - np.maximum(lo[:, None, 0], b[None, :, 0])
        height = np.minimum(hi[:, None, 1], b[None, :, 3]) - np.maximum(lo[:, None, 1], b[None, :, 2])
        covered += (np.maximum(width, 0) * np.maximum(height, 0)).sum(axis=1)
    cost += (BOUNCE_PIXEL_COST - 1) * np.minimum(covered, cost)
    return cost


def split_tile(tile, side):
    """The tile cut into tiles of at most side x side pixels, bottom row first."""
    return [Tile(i0, min(i0 + side, tile.i1), j0, min(j0 + side, tile.j1))
            for j0 in range(tile.j0, tile.j1, side) for i0 in range(tile.i0, tile.i1, side)]


def balanced_tiles(camera, scene, side, workers):
    """The tiles of a render shared by `workers`: costliest first (longest processing time first: a
    costly tile left for last keeps one worker busy while the others have nothing to do), at least
    TILES_PER_WORKER a worker (the side halved until there are, down to MIN_TILE_SIDE), and the
    cheapest tiles, TAIL_SHARE of the estimated cost, cut into quarters (TAIL_SPLITS times, each
    time the cheapest TAIL_SHARE of those): the estimate is rough, and small tiles at the end even
    the workers out while the large ones before them keep numpy's per-call cost low."""
    tiles = tiles_of(camera, side)
    while len(tiles) < TILES_PER_WORKER * workers and side > MIN_TILE_SIDE:
        side = max(MIN_TILE_SIDE, side // 2)
        tiles = tiles_of(camera, side)
    costs = tile_costs(camera, scene, tiles)
    total = costs.sum()
    for level in range(1, TAIL_SPLITS + 1):
        tiles, costs = _costliest_first(tiles, costs)
        tail = np.cumsum(costs[::-1]) <= TAIL_SHARE ** level * total
        first = len(tiles) - int(np.count_nonzero(tail))
        side = max(MIN_TILE_SIDE, side // 2)
        cut = [part for tile in tiles[first:] for part in split_tile(tile, side)]
        tiles = tiles[:first] + cut
        costs = np.concatenate((costs[:first], tile_costs(camera, scene, cut) if cut else []))
    return _costliest_first(tiles, costs)[0]


def _costliest_first(tiles, costs):
    order = np.argsort(-costs, kind="stable")
    return [tiles[k] for k in order], costs[order]


def block_side(samples_per_axis):
    """Pixels across a block of about BLOCK_SIDE x BLOCK_SIDE samples."""
    return max(1, BLOCK_SIDE // samples_per_axis)


class TileRenderer:
    """What traces tiles of one camera and scene onto a Film: the shapes' aggregate, the
    integrator, the blocks. The same in this process and in a worker (core.workers.worker),
    so a tile's pixels are the same wherever it is traced; no state passes between tiles.
    aggregate: one already built for these shapes, method and float type, or None."""

    def __init__(self, camera, scene, settings, film, tile_size, aggregate=None):
        self.camera = camera
        self.scene = scene
        self.settings = settings
        self.film = film
        self.outputs = film.outputs
        self.samples_per_axis = int(settings.samples)
        self.aggregate = aggregate or Aggregate(scene.shapes, settings.root_method, settings.dtype,
                                                shadow_casters=scene.casts_shadow, solids=scene.solids)
        self.integrator = Integrator(scene, settings, self.aggregate)
        lights = scene.lights
        # Lights with an extent are sampled, one point per sample, only when there are k x k > 1 samples.
        self.samples_lights = self.samples_per_axis > 1 and any(lights.is_soft(index) for index in range(len(lights)))
        # One row of a tile's pixels before anything is hit: background, and alpha 0 when transparent.
        empty = np.append(np.asarray(scene.background, dtype=np.float32), 0.0 if settings.transparent else 1.0)
        self.empty_pixels = np.tile(empty.astype(np.float32), (tile_size, 1))

    def render_block(self, tile):
        """One block: its camera rays' nearest hits, their colours, the pixel means."""
        k = self.samples_per_axis
        h, w = tile.j1 - tile.j0, tile.i1 - tile.i0
        batch = CameraRays(self.camera, tile.i0, tile.i1, tile.j0, tile.j1, k)
        rows, rays, hit = self.aggregate.hits_only(batch)
        region = (slice(tile.j0, tile.j1), slice(tile.i0, tile.i1))
        block = self.film.pixels(region)
        transparent = self.settings.transparent
        if k == 1:
            # One sample per pixel: background and alpha first (whole rows of one repeating
            # pattern), then the hit pixels' colours, in a contiguous copy of the block where
            # each channel is one 1-D scatter (a 2-D indexed write into the film's strided
            # block took 2-3 times as long), then the copy into the film.
            pixels = np.empty((h * w, 4), dtype=np.float32)
            pixels.reshape(h, w, 4)[...] = self.empty_pixels[:w]
            if len(rows):
                colour = self.integrator.shade(rays, hit)
                for channel in range(3):
                    pixels[:, channel][rows] = colour[:, channel]
                if transparent:
                    pixels[:, 3][rows] = 1.0
            block[...] = pixels.reshape(h, w, 4)
        else:
            # Background and alpha of every pixel first: whole rows of one repeating pattern.
            block[...] = self.empty_pixels[:w]
            colour = np.empty((len(batch), 3))
            colour[:] = self.scene.background
            if len(rows):
                colour[rows] = self.integrator.shade(rays, hit, light_samples=self.light_samples(tile, k, rows))
            # Samples of a pixel in sample_offsets' order, so the mean adds them as the ray path does.
            per_pixel = colour.reshape(h, k, w, k, 3).transpose(0, 2, 1, 3, 4).reshape(h, w, k * k, 3)
            block[..., :3] = per_pixel.mean(axis=2)
            if transparent:
                covered = np.zeros(len(batch))
                covered[rows] = 1.0
                block[..., 3] = covered.reshape(h, k, w, k).mean(axis=(1, 3))
        self.film.commit(region, block)
        if self.outputs:
            if k % 2:
                # The centre sample of each pixel is among the k x k: its grid row and column.
                centre = np.arange(k // 2, k * w, k)[None, :] + (np.arange(k // 2, k * h, k) * (k * w))[:, None]
                position = np.full(len(batch), -1)
                position[rows] = np.arange(len(rows))
                kept = position[centre.ravel()]
                centre_rows = np.flatnonzero(kept >= 0)
                centre_hit = hit.take(kept[centre_rows])
            else:
                centre_rows, _, centre_hit = self.aggregate.hits_only(
                    CameraRays(self.camera, tile.i0, tile.i1, tile.j0, tile.j1, 1))
            self.write_outputs(region, CameraRays(self.camera, tile.i0, tile.i1, tile.j0, tile.j1, 1),
                               centre_rows, centre_hit)

    def light_samples(self, tile, k, rows):
        """light_strata of the grid rays `rows` (flat indices of the tile's k x k grid), or None."""
        if not self.samples_lights:
            return None
        r, c = np.divmod(rows, (tile.i1 - tile.i0) * k)
        return light_strata(tile.i0 + c // k, tile.j0 + r // k, (r % k) * k + c % k, k)

    def write_outputs(self, region, batch, rows, hit):
        """The aux outputs of the pixel-centre rays of a block (rows: those that hit)."""
        h, w = batch.shape
        rays = batch.rays()
        values = {
            "distance": np.full(h * w, np.inf), "position": np.full((h * w, 3), np.nan),
            "normal": np.full((h * w, 3), np.nan), "object_index": np.full(h * w, MISS, dtype=np.int32),
            "origin": np.broadcast_to(rays.origin, (h * w, 3)), "direction": rays.direction,
        }
        values["distance"][rows] = hit.distance
        values["position"][rows] = hit.position
        values["normal"][rows] = hit.normal
        values["object_index"][rows] = hit.object_index
        self.film.write_outputs(region, values)

    def render_tile(self, tile):
        """Render one tile, in blocks of about BLOCK_SIDE x BLOCK_SIDE samples."""
        side = block_side(self.samples_per_axis)
        for j0 in range(tile.j0, tile.j1, side):
            for i0 in range(tile.i0, tile.i1, side):
                self.render_block(Tile(i0, min(i0 + side, tile.i1), j0, min(j0 + side, tile.j1)))
        return tile



class TileTracer:
    """The tile scheduler: renders the tiles of one camera and scene onto one Film.

    outputs: the passes to keep (film.AUX_OUTPUTS); encoding: the film's
    (film.LINEAR float32, or film.SRGB8 bytes for an 8-bit file). With settings.processes
    the tiles go to the worker pool (core.workers.pool: settings.threads processes, at most one a
    core, the film in memory shared with them); without, or when no interpreter passes the check, to
    settings.threads threads of this process (the reason then in result.notes).
    run() traces every tile, blocking; step() hands out and collects tiles without blocking,
    for a caller on Blender's main thread.
    """

    def __init__(self, camera, scene, settings, outputs=(), encoding=LINEAR):
        self.camera = camera
        self.scene = scene
        self.settings = settings
        self.outputs = tuple(outputs)
        self.samples_per_axis = int(settings.samples)
        self.tile_size = int(settings.tile_size or block_side(self.samples_per_axis))
        if settings.threads == 1:
            self.tiles = tiles_of(camera, self.tile_size)
        elif settings.tile_size is None:
            tracers = pool.worker_count(settings) if settings.processes else int(settings.threads)
            self.tiles = balanced_tiles(camera, scene, self.tile_size, tracers)
        else:  # the caller's tiles (a window's steps), costliest first
            self.tiles = tiles_of(camera, self.tile_size)
            self.tiles = _costliest_first(self.tiles, tile_costs(camera, scene, self.tiles))[0]
        self.film_arena = None
        allocate = filled
        in_flight = (self.samples_per_axis, min(max(1, int(settings.threads)), len(self.tiles)))  # limits.working_bytes
        self._no_arena = None  # why the film is not in shared memory, when workers were wanted
        if settings.processes and pool.enabled and pool.unavailable() is None:
            try:
                self.film_arena = pool.film_arena(film_buffers(camera, self.outputs, encoding, *in_flight))
                allocate = pool.arena_allocator(self.film_arena)
            except MemoryError as error:
                self._no_arena = str(error)
        self.film = Film(camera, self.outputs, encoding, len(self.tiles), allocate, *in_flight)
        self.result = self.film.result
        self._renderer = None
        self._job = None
        self._here = deque(self.tiles)  # the tiles this process traces when it has no workers
        self._trace_while_starting = False  # run(): trace the cheapest tiles here while the workers start
        self.cancelled = False

    @property
    def renderer(self):
        """The TileRenderer of this process (made on first use)."""
        if self._renderer is None:
            self._renderer = TileRenderer(self.camera, self.scene, self.settings, self.film, self.tile_size)
        return self._renderer

    @property
    def aggregate(self):
        return self.renderer.aggregate

    def render_tile(self, tile):
        """Render one tile in this process."""
        return self.renderer.render_tile(tile)

    @property
    def in_workers(self):
        """Whether the tiles go to worker processes (known once the first step has started them)."""
        return bool(self._job)

    @property
    def spans(self):
        """(worker's pid, start, end) of each tile the workers traced, on time.monotonic()."""
        return list(self._job.spans) if self._job else []

    @property
    def finished(self):
        """Every tile traced, or the render cancelled: nothing more to do."""
        return self.cancelled or self.result.tiles_done == len(self.tiles)

    def _start(self):
        """The pool's job for this render, or None: tiles traced here (settings, or no interpreter)."""
        if self._job is None:
            self._job = False
            if self.settings.processes and pool.enabled:
                try:
                    if self.film_arena is None:
                        raise InterpreterError(self._no_arena or pool.unavailable())
                    self._job = pool.PoolJob(self)
                    if self._job.count < self.settings.threads:
                        self.result.notes.append(f"traced in {self._job.count} worker processes, one a core, "
                                                 f"not the {self.settings.threads} threads asked for")
                except InterpreterError as error:
                    self.result.notes.append(f"traced in Blender's own process, not in worker processes: {error}")
                    if self.film_arena is not None:
                        self.film_arena.unlink()  # no worker will map it
        return self._job or None

    def step(self, timeout=0.0):
        """The tiles finished since the last call. In the pool: those the workers finished, waiting at
        most `timeout` s (None: until one is); in this process: the next tile, traced now."""
        done = self._finished_tiles(timeout)
        self.result.tiles_done += len(done)
        return done

    def _finished_tiles(self, timeout):
        """step()'s tiles, not yet counted in tiles_done."""
        if self.finished:
            return []
        job = self._start()
        return self._step_here() if job is None else self._step_pool(job, timeout)

    def _step_here(self):
        return [self.render_tile(self._here.popleft())]

    def _step_pool(self, job, timeout):
        """The pool's finished tiles; while no worker has taken up the render yet (its pool just
        started), run() traces the queue's last tile here meanwhile, so starting costs no idle wait."""
        done = []
        try:
            if self._trace_while_starting and job.starting:
                index = job.take_last()
                if index is not None:
                    done.append(self.render_tile(self.tiles[index]))
                    timeout = 0.0
            done += [self.tiles[index] for index in job.step(timeout)]
        except InterpreterError as error:  # the pool's first candidate refused, and no other passed
            self.result.notes.append(f"traced in Blender's own process, not in worker processes: {error}")
            self._here = deque(self.tiles[index] for index in job.queue)
            self._job = False
            job.close()
        if job.done:
            job.close()
        return done

    def cancel(self, wait=True):
        """Stop: each worker finishes the tile it is tracing, the rest are not traced. wait: return
        once they have (nothing writes into the film after); without, at once."""
        self.cancelled = True
        if self._job:
            self._job.close(wait)

    def run(self):
        """Render every tile; yields each finished Tile (stop early by not iterating on)."""
        threads = max(1, int(self.settings.threads))
        self._trace_while_starting = True
        if self._start() is None and threads > 1:
            yield from self._run_threads(threads)
            return
        try:
            while not self.finished:
                for tile in self._finished_tiles(timeout=None):
                    self.result.tiles_done += 1  # each as it is handed on: a caller may stop at any one
                    yield tile
        finally:
            self.cancel()

    def _run_threads(self, threads):
        with ThreadPoolExecutor(max_workers=threads) as executor:
            # A small window of tiles in flight, so stopping early wastes little.
            pending = []
            queue = iter(self._here)
            for tile in queue:
                pending.append(executor.submit(self.render_tile, tile))
                if len(pending) >= 2 * threads:
                    break
            while pending:
                done = pending.pop(0).result()
                nxt = next(queue, None)
                if nxt is not None:
                    pending.append(executor.submit(self.render_tile, nxt))
                self.result.tiles_done += 1
                try:
                    yield done
                except GeneratorExit:
                    for future in pending:
                        future.cancel()
                    raise


def render(camera, scene, settings, outputs=(), encoding=LINEAR, progress=None):
    """Render the whole raster; returns the film's RenderResult (see core.film).

    progress(tiles done, tiles in all), if given, is called once before the first tile and
    after each one (the command line's progress on stderr).
    """
    tracer = TileTracer(camera, scene, settings, outputs, encoding)
    total = len(tracer.tiles)
    if progress is not None:
        progress(0, total)
    for done, _ in enumerate(tracer.run(), 1):
        if progress is not None:
            progress(done, total)
    return tracer.result

