"""The layout of the paper's Figure 1 and its composition with OpenImageIO's oiiotool.

No bpy here: the figure is composed in a separate process (``oiiotool``), so pip's
OpenImageIO never meets the one bundled with bpy (see docs/design.md#openimageio-clash).
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from renders.catalogue import SCENES, VARIANTS, still_name  # rows, columns

REPO = Path(__file__).resolve().parent.parent

GRID_WORDS = {"uniform": "uniform", "adaptive": "non-uniform"}
DENSITY_WORDS = {"adaptive": "linear density", "noise": "Noise density",
                 "painted": "painted Image density"}


def caption(scene: str, variant: str) -> str:
    """'(a) Rock, uniform cellular noise', lettered row by row like the paper."""
    letter = "abcd"[SCENES.index(scene) * len(VARIANTS) + VARIANTS.index(variant)]
    return f"({letter}) {scene.capitalize()}, {GRID_WORDS[variant]} cellular noise"


def image_name(scene: str, variant: str) -> str:
    return f"{still_name(scene, variant)}.png"


class ToolMissing(RuntimeError):
    pass


def find_oiio_tool(name: str) -> str:
    """``oiiotool``/``idiff`` from pip's openimageio: $CELLULAR_OIIO_BIN, beside this
    Python, the project's .venv (the bpy 4.5 venv and a real Blender have none), PATH."""
    folders = [os.environ.get("CELLULAR_OIIO_BIN"), Path(sys.executable).parent,
               REPO / ".venv" / "bin"]
    for folder in filter(None, folders):
        candidate = Path(folder) / name
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    found = shutil.which(name)
    if found:
        return found
    raise ToolMissing(f"{name} (OpenImageIO) not found: run `make venv` (it installs "
                      f"openimageio into .venv), `pip install openimageio`, or set "
                      f"CELLULAR_OIIO_BIN to the folder holding {name}")


def oiiotool(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([find_oiio_tool("oiiotool"), *args], capture_output=True, text=True)


def image_size(path: Path) -> tuple[int, int]:
    result = oiiotool("--info", str(path))
    match = re.search(r"(\d+)\s*x\s*(\d+)", result.stdout)
    if result.returncode != 0 or not match:
        raise RuntimeError(f"cannot read the size of {path}: {result.stderr or result.stdout}")
    return int(match.group(1)), int(match.group(2))


def tile_args(path: Path, text: str, size: tuple[int, int]) -> list[str]:
    """oiiotool arguments that push one image grown by a white caption strip below it."""
    width, height = size
    strip = max(18, width // 14)
    return [str(path), "--ch", "R,G,B", "--crop", f"{width}x{height + strip}+0+0",
            "--fullpixels", "--fill:color=1,1,1", f"{width}x{strip}+0+{height}",
            f"--text:x={strip // 3}:y={height + int(strip * 0.7)}:size={int(strip * 0.5)}"
            ":color=0,0,0", text]


def _mosaic(tiles: list[tuple[Path, str]], columns: int, rows: int, out: Path) -> Path:
    size = image_size(tiles[0][0])
    args = [arg for path, text in tiles for arg in tile_args(path, text, size)]
    args += [f"--mosaic:pad={max(4, size[0] // 64)}", f"{columns}x{rows}", "-o", str(out)]
    result = oiiotool(*args)
    if result.returncode != 0 or not out.is_file():
        raise RuntimeError(f"oiiotool could not compose {out}:\n{result.stderr}{result.stdout}")
    return out


def compose_row(images: dict[tuple[str, str], Path], out: Path) -> Path:
    """One row of stills with captions (the density figure: linear, Noise, painted)."""
    tiles = [(path, f"({'abc'[k]}) {scene.capitalize()}, {DENSITY_WORDS.get(variant, variant)}")
             for k, ((scene, variant), path) in enumerate(images.items())]
    return _mosaic(tiles, len(tiles), 1, out)


def compose_figure(images: dict[tuple[str, str], Path], out: Path) -> Path:
    """Write the 2x2 figure (rows: scenes, columns: variants) with captions to ``out``."""
    missing = [f"{s}_{v}" for s in SCENES for v in VARIANTS if (s, v) not in images]
    if missing:
        raise ValueError(f"the figure needs all four images; missing {missing}")
    tiles = [(images[scene, variant], caption(scene, variant))
             for scene in SCENES for variant in VARIANTS]
    return _mosaic(tiles, len(VARIANTS), len(SCENES), out)
