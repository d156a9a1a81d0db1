"""Frames on disk, for the farm: which frames to render, their names, and the proof that
a frame is finished. No bpy and no OpenImageIO: a render node needs only Python.

A frame is finished only when its PNG decodes completely (every chunk's CRC right, the
image data inflates to exactly height rows of width pixels, an IEND chunk at the end).
Tasks render to a temporary name in the same folder and rename atomically once the
file is verified, so a killed task leaves at most a temporary file, never a PNG that
looks finished.
"""
from __future__ import annotations

import os
import re
import struct
import zlib
from pathlib import Path

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}   # PNG colour type -> samples per pixel
PARTIAL_PREFIX = ".partial-"                # temporary files of tasks in the frames' folder


class FrameSpecError(ValueError):
    pass


def parse_frames(text: str) -> list[int]:
    """'1-48' | '1-72:18' (every 18th) | '5' | '1,3,9-12' -> sorted, distinct frames."""
    frames: set[int] = set()
    for part in str(text).replace(" ", "").split(","):
        match = re.fullmatch(r"(\d+)(?:-(\d+)(?::(\d+))?)?", part)
        if not match:
            raise FrameSpecError(f"frames {text!r}: {part!r} is not N, A-B or A-B:STEP "
                                 f"(e.g. 1-48, 1-72:18, 1,5,9)")
        first = int(match.group(1))
        last = int(match.group(2) or first)
        step = int(match.group(3) or 1)
        if last < first or step < 1:
            raise FrameSpecError(f"frames {text!r}: {part!r} is an empty range")
        frames.update(range(first, last + 1, step))
    return sorted(frames)


def compact(frames: list[int]) -> str:
    """[1, 2, 3, 7, 9, 10] -> '1-3,7,9-10' (Slurm's --array syntax, and readable)."""
    runs: list[list[int]] = []
    for frame in sorted(frames):
        if runs and frame == runs[-1][1] + 1:
            runs[-1][1] = frame
        else:
            runs.append([frame, frame])
    return ",".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


def check_in_range(frames: list[int], first: int, last: int, what: str):
    outside = [f for f in frames if not first <= f <= last]
    if outside:
        raise FrameSpecError(f"frames {compact(outside)} are outside {what}'s frame range "
                             f"{first}-{last}")


def frame_path(folder: Path, stem: str, frame: int) -> Path:
    """Blender's name for ``//<stem>_####`` at ``frame``: <stem>_0001.png."""
    return Path(folder) / f"{stem}_{frame:04d}.png"


def png_is_complete(path: Path) -> bool:
    """True when ``path`` is a whole, undamaged PNG (see the module's docstring)."""
    try:
        data = Path(path).read_bytes()
    except OSError:
        return False
    if not data.startswith(PNG_SIGNATURE):
        return False
    position, header, compressed, ended = len(PNG_SIGNATURE), None, [], False
    while position + 12 <= len(data):
        length, kind = struct.unpack(">I4s", data[position:position + 8])
        body = data[position + 8:position + 8 + length]
        crc_end = position + 12 + length
        if len(body) < length or crc_end > len(data):
            return False
        (crc,) = struct.unpack(">I", data[crc_end - 4:crc_end])
        if zlib.crc32(kind + body) != crc:
            return False
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            compressed.append(body)
        elif kind == b"IEND":
            ended = True
            break
        position = crc_end
    if not (ended and header and compressed):
        return False
    width, height, depth, color_type, _, _, interlace = header
    if interlace or color_type not in CHANNELS:
        return ended  # Blender writes neither; the CRCs and IEND are the check here
    row_bytes = 1 + (width * CHANNELS[color_type] * depth + 7) // 8
    try:
        pixels = zlib.decompress(b"".join(compressed))
    except zlib.error:
        return False
    return len(pixels) == height * row_bytes


def missing_frames(folder: Path, stem: str, frames: list[int]) -> list[int]:
    """The frames of ``frames`` with no finished PNG (absent, partial or damaged)."""
    return [f for f in frames if not png_is_complete(frame_path(folder, stem, f))]


def partial_name(final: Path, attempt: str) -> Path:
    """A temporary PNG beside ``final`` (same folder, so the rename is atomic)."""
    return final.with_name(f"{PARTIAL_PREFIX}{attempt}-{final.name}")


def publish(partial: Path, final: Path):
    """Rename a verified frame to its final name, atomically; refuse a damaged one."""
    if not png_is_complete(partial):
        raise RuntimeError(f"{partial} is not a complete PNG: not published as {final.name}")
    os.replace(partial, final)
