"""The "Image" density: a grayscale image file sampled at (u, v), in Python and in OSL.

Coordinates are Blender's Image Texture ones: u to the right, v up, (0, 0) the
bottom-left corner of the image, 1 the opposite edges; outside [0, 1] the edge texels
extend (Blender's Extend, OIIO's "clamp"). ``closest`` 1 takes the texel under (u, v),
0 interpolates bilinearly between the four nearest texel centres (at ((i + 0.5) / w,
(j + 0.5) / h)). The value is the first channel as stored (8-bit v / 255, 16-bit
v / 65535, float as is), with no colour management.

Why the OSL does not just call ``texture(path, u, 1 - v, "interp", ..., "wrap", "clamp")``
(measured with tests/test_density_image_matches_cycles.py, bpy 4.5 and 5.3):
- Cycles 4.5 hands the call to OpenImageIO's TextureSystem: the options work and t = 0
  is the top row of the file.
- Cycles 5.3 looks the file up in its own image manager: every option ("interp", "wrap",
  "width", "firstchannel", "fill", ...) except "missingcolor" is ignored, the lookup is
  always bilinear with black outside the image (Clip), and t = 0 is the BOTTOM row.
  ``gettextureinfo`` with a constant file name and a constant data name crashes the
  whole process (segmentation fault; OSL folds it at JIT time, when Cycles 5.3 has no
  globals), with a non-constant file name it finds nothing (nor does ``texture``).
So the shader (osl/src/density_image.osl.j2, OSL_SAMPLE here) reads single texels at
their exact centres (where every interpolation gives the texel: exactly in 4.5, to ~1e-7
in 5.3's bilinear) and interpolates itself;
it asks the size with a data name the optimizer cannot fold, tells the two lookups apart
by the "fill" option (honoured only by OpenImageIO), and gets 0 for a missing file
("missingcolor"; without it a missing file reads 1.0 in both versions).
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
from numba import njit

# The shader's lookups (osl/src/density_image.osl.j2, plain OSL but for its leading
# template comment), for probe shaders: density_image(path, u, v, closest) and its parts.
OSL_SAMPLE = re.sub(r"\{#.*?#\}", "", (Path(__file__).resolve().parent.parent / "osl" / "src"
                                     / "density_image.osl.j2").read_text(), flags=re.S)


def _openimageio():
    """OpenImageIO's Python module: pip's if installed, else the one bundled in the bpy
    wheel (bpy/<X.Y>/python/lib/python3.N/site-packages, importable without bpy; the
    .venv-bpy45 has only that one). In a process that has imported bpy, whatever it
    imports (bpy's own, once addon.bpy_env put it first: pip's would clash)."""
    try:
        import OpenImageIO
        return OpenImageIO
    except ImportError:
        pass
    import runpy  # addon/bpy_env.py is standalone and bpy-free
    bpy_env = runpy.run_path(os.path.join(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__))), "addon", "bpy_env.py"))
    if bpy_env["add_bundled_site_packages"]() is None:
        raise ImportError("OpenImageIO is needed to read a density image: pip install "
                          "openimageio, or install bpy (it bundles it)")
    import OpenImageIO
    return OpenImageIO


def load(path) -> np.ndarray:
    """(height, width) float32: the first channel of the image file, row 0 the top row
    of the file (as stored; 8-bit v / 255, 16-bit v / 65535, float as is)."""
    oiio = _openimageio()
    image = oiio.ImageInput.open(os.fspath(path))
    if image is None:
        raise FileNotFoundError(f"cannot read image {path}: {oiio.geterror()}")
    try:
        spec = image.spec()
        pixels = image.read_image(0, 0, 0, 1, "float")  # subimage, miplevel, channels [0, 1)
    finally:
        image.close()
    if pixels is None:
        raise OSError(f"cannot read image {path}")
    return np.ascontiguousarray(np.asarray(pixels, np.float32).reshape(spec.height, spec.width))


@njit(cache=True)
def _texel(pixels, i, j):
    return pixels[pixels.shape[0] - 1 - j, i]  # j counts rows from the bottom


@njit(cache=True)
def sample(pixels, u, v, closest):
    """OSL_SAMPLE's density_image in float32: pixels from ``load``; (u, v) Blender image
    coordinates; closest 1 = Closest, 0 = Linear; Extend outside."""
    h, w = pixels.shape
    fw, fh = np.float32(w), np.float32(h)
    u, v = np.float32(u), np.float32(v)
    zero, one, half = np.float32(0.0), np.float32(1.0), np.float32(0.5)
    if closest:
        x = min(max(u * fw, zero), fw - one)
        y = min(max(v * fh, zero), fh - one)
        return _texel(pixels, int(np.floor(x)), int(np.floor(y)))
    x = min(max(u * fw - half, -one), fw - one)
    y = min(max(v * fh - half, -one), fh - one)
    fx, fy = np.float32(np.floor(x)), np.float32(np.floor(y))
    tx, ty = np.float32(x - fx), np.float32(y - fy)
    i0, j0 = int(fx), int(fy)
    i1, j1 = min(i0 + 1, w - 1), min(j0 + 1, h - 1)
    i0, j0 = max(i0, 0), max(j0, 0)
    a, b = _texel(pixels, i0, j0), _texel(pixels, i1, j0)
    c, d = _texel(pixels, i0, j1), _texel(pixels, i1, j1)
    bottom = a * (one - tx) + b * tx  # OSL's mix(x, y, a) = x * (1 - a) + y * a
    top = c * (one - tx) + d * tx
    return np.float32(bottom * (one - ty) + top * ty)
