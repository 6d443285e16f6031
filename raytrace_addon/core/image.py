"""From linear radiance to a picture file: sRGB encoding, the output formats, a PNG writer (stdlib only).

8-bit pictures are never held in float64 as a whole frame: the film encodes its
blocks to 8 bits as they finish (core.film.SRGB8), and the PNG writer compresses
that 8-bit image a band of rows at a time; bands_8bit converts a float32 frame a
band at a time for Blender's writers (a 7680 x 4320 frame is 0.5 GiB in float32,
0.13 GiB in 8 bits; in float64 it was 2 GiB more).
"""

import os
import struct
import zlib

import numpy as np

from .errors import SettingError

# Output file formats by the name's extension -> Blender's ImageFormatSettings.file_format.
# PNG is written here without bpy; the others by Blender (blender/images.save_file).
FILE_FORMATS = {
    ".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".exr": "OPEN_EXR", ".hdr": "HDR",
    ".tif": "TIFF", ".tiff": "TIFF", ".bmp": "BMP", ".tga": "TARGA", ".webp": "WEBP", ".jp2": "JPEG2000",
}
# Formats that keep the linear float colour; the others get 8-bit sRGB.
FLOAT_FORMATS = ("OPEN_EXR", "HDR")

# Rows converted to 8 bits at once: about 12 MB of float64 at 7680 pixels a row.
BAND_ROWS = 64


def output_format(path):
    """Blender's file_format for the output file `path`, from its extension; a SettingError if none fits."""
    extension = os.path.splitext(path)[1].lower()
    known = ", ".join(sorted(FILE_FORMATS))
    if extension in ("", "."):
        raise SettingError(f"{path} has no extension to tell the image format: add one of {known}")
    if extension not in FILE_FORMATS:
        raise SettingError(f"{path}: cannot write {extension} images; choose one of {known}")
    return FILE_FORMATS[extension]


def linear_to_srgb(linear):
    """The sRGB transfer function (IEC 61966-2-1) of values clipped to [0, 1]."""
    x = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def to_8bit(rgba):
    """(ny, nx, 4) linear RGBA, row 0 at the bottom -> (ny, nx, 4) uint8, row 0 at the top."""
    rgba = np.asarray(rgba)
    out = np.empty(rgba.shape, dtype=np.uint8)
    out[..., :3] = np.round(linear_to_srgb(rgba[..., :3]) * 255.0)
    out[..., 3] = np.round(np.clip(rgba[..., 3], 0.0, 1.0) * 255.0)
    return out[::-1]


def bands_8bit(rgba, rows=BAND_ROWS):
    """to_8bit(rgba) as bands of at most `rows` rows, the top band first."""
    for top in range(rgba.shape[0], 0, -rows):
        yield to_8bit(rgba[max(0, top - rows):top])


def _chunk(kind, data):
    body = kind + data
    return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)


def write_png(path, rgba8):
    """Write 8-bit sRGB RGBA (ny, nx, 4) uint8, row 0 at the bottom (core.film's SRGB8 image), as a PNG."""
    ny, nx = rgba8.shape[:2]
    top_first = rgba8[::-1]
    compressor = zlib.compressobj(6)
    with open(path, "wb") as handle:
        handle.write(b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", nx, ny, 8, 6, 0, 0, 0)))
        for top in range(0, ny, BAND_ROWS):
            band = top_first[top:top + BAND_ROWS]
            raw = np.zeros((band.shape[0], 1 + nx * 4), dtype=np.uint8)  # filter byte 0 per row
            raw[:, 1:] = band.reshape(band.shape[0], nx * 4)
            data = compressor.compress(raw.tobytes())
            if data:
                handle.write(_chunk(b"IDAT", data))
        handle.write(_chunk(b"IDAT", compressor.flush()) + _chunk(b"IEND", b""))
