"""Float pixel buffers in and out of Blender: image datablocks and render passes.

Everything here takes arrays over the ny x nx raster with row 0 at the bottom,
which is also Blender's pixel order, so no flipping happens anywhere.
"""

import contextlib
import errno
import os
import sys
import tempfile

import bpy
import numpy as np

from ..core.errors import UserError
from ..core.image import BAND_ROWS, FLOAT_FORMATS, bands_8bit

# Names of the scene-linear Rec.709 colour space: Blender 4.0 renamed it.
_LINEAR_NAMES = ("Linear Rec.709", "Linear")

# Blender's Cycles writes this depth where a ray hits nothing.
MISS_DEPTH = 1e10


class ImageError(UserError):
    """An image that cannot be written (a user-facing message)."""


def linear_colorspace():
    """The name of the linear Rec.709 colour space in this Blender."""
    enum = bpy.types.ColorManagedInputColorspaceSettings.bl_rna.properties["name"]
    available = {item.identifier for item in enum.enum_items}
    for name in _LINEAR_NAMES:
        if name in available:
            return name
    raise ImageError("this Blender has no linear Rec.709 colour space")


# Views that are data, not colour: stored as Non-Color, so no view transform washes them out
# (as Blender's own Normal and Depth passes).
DATA_VIEWS = ("NORMALS", "DEPTH")
NON_COLOR = "Non-Color"
# The custom property that marks an image as made by this add-on: only such images are overwritten.
OWN_IMAGE = "raytrace_addon"


# What an image of each source is, in the refusal's words.
_ORIGINS = {"GENERATED": "generated", "SEQUENCE": "an image sequence",
            "MOVIE": "a movie", "TILED": "UDIM tiles", "VIEWER": "Blender's render result or viewer"}


def ensure_image(name, nx, ny, data=False):
    """The float image `name` at nx x ny: created (and marked as ours) if missing, resized if ours.

    An image of that name that this add-on did not make (one the user painted,
    loaded or generated) is never changed: an ImageError asks for another name.
    data: store it as Non-Color data (the Normals and Depth views), else as linear colour.
    """
    if not name:
        raise ImageError("no image name given")
    longest = bpy.types.ID.bl_rna.properties["name"].length_max - 1  # bytes; the RNA length counts the NUL
    if len(name.encode("utf-8")) > longest:  # Blender would cut it: each run would make one more image
        raise ImageError(f"image name '{name[:20]}...' is longer than the {longest} bytes Blender keeps: "
                         "choose a shorter image name")
    image = bpy.data.images.get((name, None))  # this file's own: a library's is read-only
    if image is None:
        refuse_linked(bpy.data.images, name, "image", "choose another image name")
        image = bpy.data.images.new(name, nx, ny, alpha=True, float_buffer=True)
        image[OWN_IMAGE] = True
    elif not image.get(OWN_IMAGE) or image.source != "GENERATED":
        origin = _ORIGINS.get(image.source, f"loaded from {image.source.lower()}")
        raise ImageError(f"image '{name}' is not one the Ray Tracer made ({origin}), so it is left as it is: "
                         "choose another image name")
    else:
        if not image.use_generated_float:
            image.use_generated_float = True
        if tuple(image.size) != (nx, ny):
            image.generated_width, image.generated_height = nx, ny
    colorspace = NON_COLOR if data else linear_colorspace()
    if image.colorspace_settings.name != colorspace:
        image.colorspace_settings.name = colorspace
    return image


def refuse_linked(blocks, name, kind, advice):
    """An ImageError if `blocks` (e.g. bpy.data.images) has a datablock `name` linked from a library:
    read-only, and a local one of that name would leave `name` meaning either."""
    library = next((block.library for block in blocks if block.name == name and block.library), None)
    if library is not None:
        raise ImageError(f"{kind} '{name}' is linked from library '{library.name}', so it cannot be written: {advice}")


def write_image(name, rgba, data=False):
    """Write linear RGBA (ny, nx, 4) into the float image `name` (data: as Non-Color); returns it."""
    rgba = np.asarray(rgba)
    ny, nx = rgba.shape[:2]
    image = ensure_image(name, nx, ny, data)
    image.pixels.foreach_set(np.ascontiguousarray(rgba, dtype=np.float32).reshape(-1))
    image.update()
    return image


# The view settings under which a file's 8-bit colour is plain sRGB (our own encoding, core.image).
PLAIN_VIEW = {"view_transform": "Standard", "look": "None", "exposure": 0.0, "gamma": 1.0, "use_curve_mapping": False}


def colour_managed(scene):
    """Whether `scene`'s colour management turns linear colour into 8 bits otherwise than plain sRGB
    (a view transform such as Filmic or AgX, a look, exposure, gamma, curves, another display)."""
    view = scene.view_settings
    return (scene.display_settings.display_device != "sRGB"
            or any(getattr(view, key) != value for key, value in PLAIN_VIEW.items()))


def save_file(path, rgba, file_format, shown_name=None, scene=None):
    """Write linear RGBA (ny, nx, 4) float32, row 0 at the bottom, as an image file through Blender.

    Float formats (EXR, HDR) keep the linear values; the others get 8-bit sRGB,
    converted here a band at a time (as core.image.write_png does), in place in
    `rgba`, which is therefore consumed; or, given a `scene`, through that scene's own
    colour management, as F12 writes its files. The image datablock made for it is removed.
    shown_name: the file's name in error messages (default: path).
    """
    shown_name = shown_name or path
    available = {item.identifier for item in bpy.types.Image.bl_rna.properties["file_format"].enum_items}
    if file_format not in available:
        raise ImageError(f"cannot write {shown_name}: this Blender has no {file_format} writer")
    ny, nx = rgba.shape[:2]
    float_buffer = file_format in FLOAT_FORMATS or scene is not None
    if not float_buffer:
        for top, band in zip(range(ny, 0, -BAND_ROWS), bands_8bit(rgba)):
            rgba[max(0, top - BAND_ROWS):top] = band[::-1] / np.float32(255.0)  # Blender stores these bytes
    image = bpy.data.images.new(".raytrace_addon output", nx, ny, alpha=True, float_buffer=float_buffer)
    said = []  # what Blender's writers print on stderr, kept for our one line
    try:
        image.pixels.foreach_set(np.ascontiguousarray(rgba, dtype=np.float32).reshape(-1))
        image.filepath_raw = path
        with stderr_kept(said):
            if file_format in FLOAT_FORMATS:
                save_float(image, path, file_format)
            elif scene is not None:
                save_colour_managed(image, path, file_format, scene)
            else:
                image.file_format = file_format
                image.save()  # a byte image's bytes as they are
    except RuntimeError as error:
        raise ImageError(f"cannot write {shown_name}: {write_failure(str(error), said, path)}") from None
    finally:
        bpy.data.images.remove(image)
    if any(NO_SPACE in line for line in said) or disk_full(path):
        # Blender's BMP, Targa and WebP writers leave a cut file without an error on a full disk.
        raise ImageError(f"cannot write {shown_name}: {NO_SPACE}")


NO_SPACE = os.strerror(errno.ENOSPC)


def disk_full(path):
    """Whether the file system of `path` has no block left for us (root may use the reserved ones)."""
    try:
        info = os.statvfs(os.path.dirname(os.path.abspath(path)))
    except (AttributeError, OSError):  # no statvfs (Windows): the writers' own errors only
        return False
    return (info.f_bfree if os.geteuid() == 0 else info.f_bavail) == 0


def write_failure(message, said, path):
    """The reason of a failed save, in one line: the disk being full if it is (or Blender's writer
    printed so), else Blender's own words ('internal error, see console' replaced by what it printed)."""
    if any(NO_SPACE in line for line in said) or disk_full(path):
        return NO_SPACE
    message = (message.strip().splitlines() or ["Blender could not save it"])[0].removeprefix("Error: ")
    printed = [line.strip() for line in said if line.strip()]
    if "see console" in message and printed:
        message = f"Blender could not write it ({printed[-1]})"
    return message


@contextlib.contextmanager
def stderr_kept(lines):
    """Lines written to the process's stderr (fd 2: Blender's C code) during the block, appended to
    `lines` instead of shown: the command line says one line of its own."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as kept:
        os.dup2(kept.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            kept.seek(0)
            lines.extend(kept.read().decode("utf-8", "replace").splitlines())


def save_float(image, path, file_format):
    """Save a float image's linear values as they are: 32-bit float, alpha premultiplied as the tracer
    renders it (and as EXR stores it). Image.save() would write 3.4's EXR through a colour transform;
    save_render with a scene of our own (removed after) keeps the values exactly, in 3.4 and 5.0."""
    image.alpha_mode = "PREMUL"
    scene = bpy.data.scenes.new(".raytrace_addon output")
    try:
        image_settings = scene.render.image_settings
        image_settings.file_format = file_format
        if file_format == "OPEN_EXR":
            image_settings.color_depth = "32"
            image_settings.color_mode = "RGBA"
        image.save_render(path, scene=scene)
    finally:
        bpy.data.scenes.remove(scene)


def save_colour_managed(image, path, file_format, scene):
    """Save a float image's linear colour in 8 bits through `scene`'s view and display settings,
    as F12 writes its output (its file format set to ours meanwhile)."""
    image.alpha_mode = "PREMUL"
    settings = scene.render.image_settings
    kept = settings.file_format, settings.color_mode
    settings.file_format = file_format  # Blender keeps the colour mode if the format has it
    try:
        image.save_render(path, scene=scene)
    finally:
        settings.file_format, settings.color_mode = kept


def show_in_image_editor(image, window_manager):
    """Show `image` as F12 shows its result: in an Image Editor already showing it, else in the
    first open one, else in a new render window (Blender's Render > View Render, which follows
    the user's Preferences > Interface > Temporary Editors > Render In); fitted to the editor
    when newly shown. True if an editor shows it."""
    if window_manager is None or bpy.app.background:
        return False
    editors = [(window, area) for window in window_manager.windows for area in window.screen.areas
               if area.type == "IMAGE_EDITOR"]
    if not editors:
        window = window_manager.windows[0]
        with bpy.context.temp_override(window=window):
            bpy.ops.render.view_show("INVOKE_DEFAULT")
        editors = [(window, area) for window in window_manager.windows for area in window.screen.areas
                   if area.type == "IMAGE_EDITOR"]
        if not editors:
            return False
    showing = [(window, area) for window, area in editors if area.spaces.active.image == image]
    window, area = (showing or editors)[0]
    if not showing:
        area.spaces.active.image = image
        # Fitted once the editor has drawn and knows its size (a new window has not yet).
        name = image.name
        bpy.app.timers.register(lambda: _fit(name), first_interval=0.05)
    area.tag_redraw()
    return True


def _fit(name):
    """Timer: View > Frame All with fit, in every Image Editor showing the image `name`."""
    image = bpy.data.images.get(name)
    window_manager = bpy.context.window_manager
    if image is None or window_manager is None:
        return None
    for window in window_manager.windows:
        for area in window.screen.areas:
            if area.type == "IMAGE_EDITOR" and area.spaces.active.image == image:
                region = next(r for r in area.regions if r.type == "WINDOW")
                with bpy.context.temp_override(window=window, area=area, region=region):
                    bpy.ops.image.view_all(fit_view=True)
    return None


def set_pass(render_pass, values):
    """Fill a render pass from (h, w[, channels]) float values."""
    values = np.ascontiguousarray(values, dtype=np.float32)
    try:
        render_pass.rect.foreach_set(values.reshape(-1))
    except TypeError:  # Blender 3.x wants one row per pixel
        render_pass.rect.foreach_set(values.reshape(-1, render_pass.channels))


# The view modes: what a render result looks like as an image.

def object_colours(n):
    """n distinct, fixed colours (golden-ratio hues), linear RGB."""
    hue = (np.arange(n) * 0.618033988749895) % 1.0
    k = (np.array([5.0, 3.0, 1.0]) + hue[:, None] * 6.0) % 6.0
    return 0.9 - 0.75 * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)


def view_rgba(result, mode):
    """The RGBA picture of a trace result for a view mode other than ERROR.

    NORMALS: n mapped from [-1, 1] to [0, 1]. DEPTH: the hit distance t from
    white at the nearest hit to black at the farthest. OBJECT_ID: a flat colour
    per object. Misses are transparent black in all three.
    """
    if mode == "SHADED":
        return result.rgba
    ny, nx = result.rgba.shape[:2]
    out = np.zeros((ny, nx, 4), dtype=np.float32)
    hit = result.object_index >= 0
    out[..., 3] = hit
    if mode == "NORMALS":
        out[hit, :3] = 0.5 * (result.normal[hit] + 1.0)
    elif mode == "DEPTH":
        if hit.any():
            t = result.distance[hit]
            near, far = t.min(), t.max()
            out[hit, :3] = (1.0 - (t - near) / (far - near if far > near else 1.0))[:, None]
    elif mode == "OBJECT_ID":
        colours = object_colours(int(result.object_index.max()) + 1 if hit.any() else 0)
        out[hit, :3] = colours[result.object_index[hit]]
    else:
        raise ValueError(f"unknown view mode {mode!r}")
    return out
