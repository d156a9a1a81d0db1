# SPDX-License-Identifier: GPL-3.0-or-later
"""bpy's bundled Python modules on sys.path, for bpy as a pip module.

The wheel ships ``oslquery`` (Cycles imports it to read a Script node's parameters) and
the OpenImageIO that bpy was built with in ``bpy/<X.Y>/python/lib/python3.N/site-packages``,
a folder that is not on sys.path when bpy is imported as a module
(docs/design.md#bpy-site-packages). In a real Blender it is on sys.path already, and
nothing here changes anything.

No bpy import here: fresh processes call this before ``import bpy``. The bpy subprocess
runner loads this file by path (renders/bpy_process.py), so keep it standalone.
"""
from __future__ import annotations

import glob
import importlib.util
import os
import sys


def bpy_package_dir() -> str | None:
    """The folder of the bpy package this interpreter imports (or has imported)."""
    module = sys.modules.get("bpy")
    if module is not None:
        return os.path.dirname(module.__file__) if getattr(module, "__file__", None) else None
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        return None
    return list(spec.submodule_search_locations)[0]


def bundled_site_packages() -> str | None:
    """bpy's own site-packages folder, or None (a real Blender has none of this shape)."""
    bpy_dir = bpy_package_dir()
    found = sorted(glob.glob(os.path.join(bpy_dir, "[0-9]*.[0-9]*", "python", "lib", "python3*",
                                          "site-packages"))) if bpy_dir else []
    return found[0] if found else None


def add_bundled_site_packages() -> str | None:
    """Put bpy's bundled site-packages on sys.path; returns the folder, None if none.

    Before ``import bpy`` (a fresh process) it goes first, so that bpy's OpenImageIO wins
    over pip's (docs/design.md#openimageio-clash). Once bpy is loaded (the add-on, inside
    a running process) it goes last: the modules that process already finds stay the
    same, and only what was missing (oslquery) is added.
    """
    folder = bundled_site_packages()
    if folder is None or folder in sys.path:
        return folder
    if "bpy" in sys.modules:
        sys.path.append(folder)
    else:
        sys.path.insert(0, folder)
    return folder
