"""How much a render may ask for, checked before anything is allocated.

The limits are Blender's own where Blender has one (the render size, the add-on's
scene.raytrace properties), so the API, the command line and the panel refuse
the same requests. The memory check compares an estimate of the frame's buffers
with the memory the machine has free, so a request that cannot fit is refused in
one line instead of ending in a MemoryError half-way.
"""

import math
import os

from .errors import SettingError

# scene.raytrace.samples has max=32 (k x k = 1024 samples a pixel); reflection_depth max=16.
MAX_SAMPLES = 32
MAX_REFLECTION_DEPTH = 16
# Cycles' transmission bounces go up to 1024; each depth is one batch, so deep glass costs only its rays.
MAX_TRANSMISSION_DEPTH = 1024

# Blender's Performance > Threads (RenderSettings.threads) goes up to 1024.
MAX_THREADS = 1024

# Blender's RenderSettings.resolution_x / resolution_y accept 4 .. 65536 (values outside are clamped).
MIN_RESOLUTION = 4
MAX_RESOLUTION = 65536

# Bytes per pixel of each pass of a film (core.film.Film): distance float64, object_index int32,
# the 3-vectors float64 x 3 (origin costs nothing for a perspective camera; counted anyway).
PASS_BYTES = {"distance": 8, "object_index": 4, "position": 24, "normal": 24, "origin": 24, "direction": 24}

# Samples are traced in blocks of about BLOCK_SIDE x BLOCK_SIDE (core/render.py's TileTracer):
# a block of side BLOCK_SIDE // k pixels at k x k samples a pixel.
BLOCK_SIDE = 512
# What a sample of a block in flight takes while it is traced (its rays, hits and shading arrays),
# besides the frame: at most 578 B measured (tracemalloc's peak less the frame; the demo scene,
# shadows and mirrors, 1 to 4 samples a pixel, 1 and 2 threads); allowed about twice that.
BYTES_PER_SAMPLE = 1024


def working_bytes(nx, ny, samples=1, threads=1):
    """Bytes the blocks in flight of an nx x ny render at k = samples take besides the frame: one block
    a thread, each no larger than the raster. bpy, numpy and Python themselves are already resident:
    the free memory that is compared with this excludes them."""
    side = max(1, BLOCK_SIDE // max(1, int(samples)))
    return max(1, int(threads)) * min(side, nx) * min(side, ny) * int(samples) ** 2 * BYTES_PER_SAMPLE


def frame_bytes(nx, ny, outputs=(), colour_bytes=16):
    """Bytes of the frame buffers of an nx x ny render: its colour (16 a pixel in float32, 4 in
    8-bit sRGB) and these passes (unknown names cost nothing here; the film refuses them)."""
    return nx * ny * (colour_bytes + sum(PASS_BYTES.get(name, 0) for name in outputs))


# A cap on the memory a render may take (bytes, or with a K, M or G suffix: "4G"), for shared
# machines and farms; the smaller of it and what the system has free applies.
MEMORY_LIMIT_VARIABLE = "RAYTRACE_MEMORY_LIMIT"


def memory_limit():
    """RAYTRACE_MEMORY_LIMIT in bytes, or None when unset; a SettingError when unreadable."""
    text = os.environ.get(MEMORY_LIMIT_VARIABLE, "").strip()
    if not text:
        return None
    factor = {"K": 2**10, "M": 2**20, "G": 2**30}.get(text[-1].upper(), 1)
    try:
        value = float(text[:-1] if factor > 1 else text) * factor
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value < 1:  # inf, nan, 0 and negative sizes are no limit one can meet
        raise SettingError(f"{MEMORY_LIMIT_VARIABLE}={text!r} is not a positive number of bytes (such as 4G)")
    return int(value)


def available_memory():
    """Bytes a render may take: the smaller of RAYTRACE_MEMORY_LIMIT and what the system can give
    without swapping (Linux: MemAvailable; elsewhere its physical memory); None if neither is known."""
    known = [n for n in (memory_limit(), system_memory()) if n is not None]
    return min(known) if known else None


def system_memory():
    """Bytes the system can give without swapping (Linux: MemAvailable), else its physical memory, else None."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None  # no way to know here (Windows): only Blender's limits are checked


def _gib(n):
    return f"{n / 2**30:.1f} GiB"


def check_memory(needed, what, available=None):
    """Refuse `what` if it needs more bytes than are available."""
    available = available_memory() if available is None else available
    if available is not None and needed > available:
        raise SettingError(f"{what} needs about {_gib(needed)} of memory, and {_gib(available)} is available")


def check_render_size(nx, ny, outputs=(), colour_bytes=16, extra_bytes_per_pixel=0, samples=1, threads=1):
    """Refuse a raster whose buffers and blocks in flight (working_bytes) cannot fit in memory; say how
    much it needs."""
    needed = (frame_bytes(nx, ny, outputs, colour_bytes) + nx * ny * extra_bytes_per_pixel
              + working_bytes(nx, ny, samples, threads))
    check_memory(needed, f"a {nx} x {ny} render")
