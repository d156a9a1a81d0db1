#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Build and validate the Cellular Noise extension zip with Blender's own extension tool.

    .venv/bin/python -m scripts.build_extension [--output-dir dist]

Uses the ``blender_ext.py`` that ships inside the installed bpy wheel (the same code as
``blender --command extension build``), so no Blender binary is needed. Writes
``dist/cellular_noise-<version>.zip`` and runs ``blender_ext.py validate`` on it.
"""
from __future__ import annotations

import argparse
import glob
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

from addon import bpy_env  # bpy-free

REPO = Path(__file__).resolve().parent.parent
MANIFEST = REPO / "blender_manifest.toml"


def find_blender_ext() -> Path:
    """blender_ext.py inside the installed bpy, found without importing bpy (slow, ~1 s)."""
    bpy_dir = bpy_env.bpy_package_dir()
    if bpy_dir is None:
        sys.exit(f"error: bpy is not installed for {sys.executable}; run 'make venv' first")
    found = sorted(glob.glob(f"{bpy_dir}/[0-9]*.[0-9]*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        sys.exit(f"error: no blender_ext.py inside {bpy_dir}")
    return Path(found[-1])


def check_build_paths(manifest: dict):
    """Every add-on module must be shipped: a module left out of [build] paths breaks installs."""
    listed = set(manifest["build"]["paths"])
    needed = {p.relative_to(REPO).as_posix() for pattern in ("*.py", "*.osl")
              for p in (REPO / "addon").glob(pattern)}
    needed |= {"__init__.py", "osl/cellular_noise.osl"}
    missing = sorted(needed - listed)
    if missing:
        sys.exit(f"error: blender_manifest.toml [build] paths lacks {missing}")


def run(tool: Path, *args: str):
    proc = subprocess.run([sys.executable, str(tool), *args], cwd=REPO, text=True, capture_output=True)
    sys.stdout.write(proc.stdout)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        sys.exit(f"error: blender_ext.py {args[0]} failed ({proc.returncode})")


def main(argv=None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=REPO / "dist")
    args = parser.parse_args(argv)
    with MANIFEST.open("rb") as file:
        manifest = tomllib.load(file)
    check_build_paths(manifest)
    tool = find_blender_ext()
    args.output_dir.mkdir(parents=True, exist_ok=True)
    zip_path = args.output_dir.resolve() / f"{manifest['id']}-{manifest['version']}.zip"
    zip_path.unlink(missing_ok=True)
    run(tool, "build", "--source-dir", str(REPO), "--output-filepath", str(zip_path))
    run(tool, "validate", str(zip_path))
    with zipfile.ZipFile(zip_path) as archive:
        shipped = sorted(archive.namelist())
    print(f"built {zip_path} ({len(shipped)} files: {', '.join(shipped)})")
    return zip_path


if __name__ == "__main__":
    main()
