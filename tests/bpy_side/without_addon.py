"""A saved file rendered in a bpy process that never imports the add-on (a farm).

Keep this module free of any import of ``addon``: the test checks that none happened.
"""
from __future__ import annotations

import os
import sys

import bpy
import numpy as np

from .common import cellular_nodes, render_pixels, stats

MATERIAL = "Cellular"


def render_without_addon(folder: str) -> dict:
    bpy.ops.wm.open_mainfile(filepath=os.path.join(folder, "farm.blend"))
    tree = bpy.data.materials[MATERIAL].node_tree
    pixels = render_pixels(bpy.context.scene, "farm")
    return {"addon_loaded": [m for m in sys.modules if m == "addon" or m.startswith("addon.")
                             or "cellular_noise" in m],
            "node_types": sorted(n.bl_idname for n in tree.nodes),
            "color_linked": cellular_nodes(tree)[0].outputs["Color"].is_linked,
            "identical": bool(np.array_equal(pixels, np.load(os.path.join(folder, "reference.npy")))),
            "stats": stats(pixels)}


def render_density_file(folder: str) -> dict:
    """density.blend (tests/bpy_side/density_files.py) where it was copied with its
    '//mask.png': the same pixels as where it was made."""
    bpy.ops.wm.open_mainfile(filepath=os.path.join(folder, "density.blend"))
    pixels = render_pixels(bpy.context.scene, "farm")
    return {"addon_loaded": [m for m in sys.modules if m == "addon" or m.startswith("addon.")
                             or "cellular_noise" in m],
            "identical": bool(np.array_equal(pixels, np.load(os.path.join(folder, "image.npy"))))}
