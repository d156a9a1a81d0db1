# SPDX-License-Identifier: GPL-3.0-or-later
"""Where the shipped OSL shader and the add-on version come from.

Both layouts keep ``osl/`` and ``blender_manifest.toml`` next to ``addon/``: the
repository and the built extension zip (see the manifest's [build] paths).
"""
from __future__ import annotations

import hashlib
import os
import re
import tomllib
from functools import lru_cache
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parent.parent
MANIFEST_PATH = PACKAGE_ROOT / "blender_manifest.toml"
# CELLULAR_NOISE_OSL points at another shader file: for shader development and tests.
SHADER_ENV = "CELLULAR_NOISE_OSL"


def shader_path() -> Path:
    return Path(os.environ.get(SHADER_ENV) or PACKAGE_ROOT / "osl" / "cellular_noise.osl")


def shader_text() -> str:
    """The shipped OSL source, read fresh each time (the generator may rewrite it)."""
    return _read_shader(shader_path())


def variant_text(variant) -> str:
    """The shipped OSL source of a shader variant (addon/shader_variants.py)."""
    return _read_shader(PACKAGE_ROOT / "osl" / variant.file)


def _read_shader(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as error:
        raise FileNotFoundError(f"Cellular Noise: cannot read the shader {path}: {error}") from error


def text_hash(text: str) -> str:
    """Hash of a shader text that ignores trailing whitespace (Text datablocks add newlines)."""
    return hashlib.sha1(text.rstrip().encode("utf-8")).hexdigest()


def shipped_hash() -> str:
    """Hash of the shipped shader, re-read only when the file changes (the UI asks often)."""
    path = shader_path()
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        return ""
    return _hash_of_file(str(path), stamp)


@lru_cache(maxsize=4)
def _hash_of_file(path: str, _mtime_ns: int) -> str:
    return text_hash(Path(path).read_text(encoding="utf-8"))


@lru_cache(maxsize=1)
def addon_version() -> tuple[int, ...]:
    with MANIFEST_PATH.open("rb") as manifest:
        return parse_version(tomllib.load(manifest)["version"])


def parse_version(text: str) -> tuple[int, ...]:
    return tuple(int(part) for part in re.findall(r"\d+", str(text))[:3]) or (0,)


def version_string(version: tuple[int, ...]) -> str:
    return ".".join(str(part) for part in version)
