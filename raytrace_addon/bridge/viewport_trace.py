"""bpy-free half of the rendered viewport: a 3D View's matrices as the textbook's
camera, and the progressive trace, stepped a tile at a time.

The main thread hands the tiles to the worker processes (core.workers) and collects
them, a step per timer call (where no interpreter passes, it traces a few tiles per
call itself), and no Python thread of ours runs beside Blender: Debian's Blender 3.4 (Python 3.11)
looks up Python objects on its main thread without the GIL whenever another
Python thread runs, and its window crashed (SIGSEGV in PyDict_GetItemString and
PyErr_Format, seen with gdb in the window test) while a worker thread traced.
The main thread reads the scene and the view, hands over plain arrays, and
draws what the trace has finished so far.
"""

import dataclasses
import time

import numpy as np

from ..core import Camera, TileTracer
from ..core.camera import ORTHOGRAPHIC, PERSPECTIVE
from ..core.errors import UserError, internal_error_message
from .convert import camera_frame

# Each pass traces the view at 1/divisor of its pixels per axis; the first is
# coarse so a change shows at once, the last is the full raster.
PASS_DIVISORS = (8, 2, 1)
# Tiles are small so a change cancels the running pass within one tile's time
# (a 64 x 64 tile of 1000 spheres traces in a few tens of milliseconds), and the
# window answers between two steps.
VIEWPORT_TILE = 64


def view_camera(view_matrix, window_matrix, width, height):
    """core.Camera of a 3D View: its view matrix (world -> view), its window
    (projection) matrix and its size in pixels.

    The projection matrix is OpenGL's: for a perspective view
    P[0,0] = 2/(R-L), P[0,2] = (R+L)/(R-L) with L, R the window at distance 1
    (so l = (P[0,2]-1)/P[0,0], r = (P[0,2]+1)/P[0,0], d = 1), clip planes
    n = P[2,3]/(P[2,2]-1), f = P[2,3]/(P[2,2]+1); for an orthographic one
    P[0,0] = 2/(r-l), P[0,3] = -(r+l)/(r-l), n = (P[2,3]+1)/P[2,2],
    f = (P[2,3]-1)/P[2,2]. An orthographic view's near plane may lie behind
    its eye (Blender centres its clipping range): the eye moves back along w
    to the near plane, which changes no ray's direction or window.
    """
    view = np.asarray(view_matrix, dtype=np.float64)
    P = np.asarray(window_matrix, dtype=np.float64)
    e, u, v, w, mirrored = camera_frame(np.linalg.inv(view), "the 3D View")
    nx, ny = max(int(width), 1), max(int(height), 1)
    if P[3, 3] == 0.0:  # perspective: w' = -z
        l, r = (P[0, 2] - 1.0) / P[0, 0], (P[0, 2] + 1.0) / P[0, 0]
        b, t = (P[1, 2] - 1.0) / P[1, 1], (P[1, 2] + 1.0) / P[1, 1]
        near, far = P[2, 3] / (P[2, 2] - 1.0), P[2, 3] / (P[2, 2] + 1.0)
        return Camera(e, u, v, w, l, r, b, t, nx, ny, projection=PERSPECTIVE, d=1.0,
                      clip_start=max(near, 0.0), clip_end=far, mirrored=mirrored)
    l, r = (-1.0 - P[0, 3]) / P[0, 0], (1.0 - P[0, 3]) / P[0, 0]
    b, t = (-1.0 - P[1, 3]) / P[1, 1], (1.0 - P[1, 3]) / P[1, 1]
    near, far = (P[2, 3] + 1.0) / P[2, 2], (P[2, 3] - 1.0) / P[2, 2]
    return Camera(e - near * w, u, v, w, l, r, b, t, nx, ny, projection=ORTHOGRAPHIC, d=1.0,
                  clip_start=0.0, clip_end=far - near, mirrored=mirrored)


def camera_key(camera):
    """Bytes that differ whenever two cameras would trace different rays (a view change restarts the trace)."""
    numbers = np.concatenate((camera.e, camera.u, camera.v, camera.w, [
        camera.l, camera.r, camera.b, camera.t, camera.d, camera.clip_start, camera.clip_end,
        camera.nx, camera.ny, camera.mirrored]))
    return camera.projection.encode() + numbers.tobytes()


def with_raster(camera, nx, ny):
    """The same frame and window over an nx x ny raster."""
    return dataclasses.replace(camera, nx=max(int(nx), 1), ny=max(int(ny), 1))


def upsampled(image, ny, nx):
    """An (ny, nx, 4) image of `image`'s nearest pixels: a finer pass starts from the coarser one."""
    rows = np.minimum((np.arange(ny) + 0.5) * image.shape[0] / ny, image.shape[0] - 1).astype(int)
    cols = np.minimum((np.arange(nx) + 0.5) * image.shape[1] / nx, image.shape[1] - 1).astype(int)
    return image[rows[:, None], cols[None, :]]


class ProgressiveTrace:
    """Traces one view, coarse pass first, a step (a few tiles) at a time; cancel() stops it at once.

    The caller (a timer on the main thread) calls step() until it returns False,
    and reads `image` (the pass being filled, started from the previous pass
    scaled up), `version` (bumped by every finished tile), `done` and `error`
    (a message) whenever it draws; nothing here touches bpy.
    """

    def __init__(self, camera, scene, settings, divisors=PASS_DIVISORS, tile_size=VIEWPORT_TILE):
        self.camera = camera
        self.scene = scene
        self.settings = dataclasses.replace(settings, tile_size=tile_size)
        self.divisors = divisors
        self.image = None
        self.pass_number = 0
        self.version = 0
        self.done = False
        self.error = None
        self.progress = 0.0
        self.cancelled = False
        self.cancelled_at = self.stopped_at = None  # time.perf_counter() of cancel() and of the trace's end
        self._until = 0.0  # when the current step() hands back
        self._tiles = self._trace()

    def step(self, seconds):
        """Trace tiles for about `seconds` (at least one tile), or up to the start of the next pass,
        so each pass is drawn once whole; False once the trace has ended."""
        if self.stopped_at is not None:
            return False
        self._until = until = time.perf_counter() + seconds
        number = self.pass_number or 1  # the first pass begins with the first step
        for progressed in self._tiles:
            if not progressed or time.perf_counter() >= until or self.pass_number != number:
                return True
        return False

    def cancel(self):
        if self.cancelled_at is None:
            self.cancelled_at = time.perf_counter()
        self.cancelled = True
        self._tiles.close()  # ends the trace now: its tile generators close
        if self.stopped_at is None:  # it had not begun
            self.stopped_at = time.perf_counter()

    def passes(self):
        """(camera, settings) of each pass: the divisors at 1 sample, then the scene's k x k samples."""
        settings = self.settings
        first = dataclasses.replace(settings, samples=1)
        for divisor in self.divisors:
            yield with_raster(self.camera, self.camera.nx // divisor, self.camera.ny // divisor), first
        if settings.samples > 1:
            yield self.camera, settings

    @property
    def pass_count(self):
        return len(self.divisors) + (self.settings.samples > 1)

    def _trace(self):
        """Yields True after each finished tile or tiles, False when the step's time (self._until) ran
        out waiting for the worker processes."""
        try:
            for number, (camera, settings) in enumerate(self.passes(), 1):
                tracer = TileTracer(camera, self.scene, settings)
                if self.image is not None:
                    tracer.result.rgba[...] = upsampled(self.image, camera.ny, camera.nx)
                self.image, self.pass_number = tracer.result.rgba, number
                try:
                    while not tracer.finished:
                        if tracer.step(timeout=max(0.0, self._until - time.perf_counter())):
                            self.version += 1
                            self.progress = tracer.result.tiles_done / len(tracer.tiles)
                            yield True
                        else:
                            yield False  # the step's time is up, the workers still tracing
                finally:
                    tracer.cancel(wait=False)
            self.done = True
        except UserError as error:
            self.error = str(error)
        except Exception as error:  # shown in the viewport as its status, never a traceback per redraw
            self.error = internal_error_message(error)
        finally:
            self.stopped_at = time.perf_counter()
            self.version += 1
