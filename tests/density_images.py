"""Density images for the tests (renders/gray_png.py writes them without OpenImageIO)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from renders.gray_png import write_gray_png


def density_test_image(path: Path) -> Path:
    """A 37 x 23 16-bit gray PNG: soft blobs, a hard edge and a black band, as a painted
    mask has; not square, not a power of two."""
    y, x = np.mgrid[0:23, 0:37].astype(np.float64)
    value = 0.5 + 0.5 * np.sin(x / 3.1) * np.cos(y / 2.3)
    value[:, 30:] = 1.0
    value[:4, :] = 0.0
    return write_gray_png(path, value, 16)
