"""Grayscale PNG files written without OpenImageIO (the 4.5 environment has none outside
bpy): a zlib stream of filtered rows, a few lines of Python. The painted mask of the rock
(``python -m renders.gray_png`` writes renders/data/rock_mask.png) and the tests' density
images are made with it."""
from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

ROCK_MASK = Path(__file__).resolve().parent / "data" / "rock_mask.png"


def write_gray_png(path: Path, values: np.ndarray, bits: int = 16) -> Path:
    """values (rows top first, 0..1) as a grayscale PNG of 8 or 16 bits per pixel."""
    height, width = values.shape
    top = (1 << bits) - 1
    pixels = np.round(np.clip(values, 0.0, 1.0) * top).astype(">u2" if bits == 16 else "u1")
    raw = b"".join(b"\0" + row.tobytes() for row in pixels)  # filter 0 (None) per row

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", width, height, bits, 0, 0, 0, 0)  # gray, no interlace
    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
                           + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    return Path(path)


def brush_strokes(size: int = 256) -> np.ndarray:
    """What a painted mask looks like: a few soft white strokes on black (a band across
    the rock's top, a dab on its side), as Texture Paint's soft brush leaves them."""
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size
    strokes = (((0.05, 0.85), (0.95, 0.5), 0.12), ((0.3, 0.25), (0.5, 0.3), 0.09))
    value = np.zeros((size, size))
    for (x0, y0), (x1, y1), radius in strokes:
        t = np.clip(((x - x0) * (x1 - x0) + (y - y0) * (y1 - y0))
                    / ((x1 - x0) ** 2 + (y1 - y0) ** 2), 0.0, 1.0)
        distance = np.hypot(x - (x0 + t * (x1 - x0)), y - (y0 + t * (y1 - y0)))
        value = np.maximum(value, np.clip(1.5 - distance / radius, 0.0, 1.0))
    return value


if __name__ == "__main__":
    ROCK_MASK.parent.mkdir(parents=True, exist_ok=True)
    print(write_gray_png(ROCK_MASK, brush_strokes(), bits=8))
