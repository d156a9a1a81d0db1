"""Helpers of the bpy-side add-on tests: a tiny Cycles OSL scene and float read-back.

No import of ``addon`` at module level: without_addon.py renders with these helpers in a
process that must never import it.
"""
from __future__ import annotations

import os

import numpy as np

from renders import cycles_scene


def register_addon():
    """Register the add-on from the repository, unless an earlier function of the same
    process did (it unregisters itself at exit, see docs/design.md#exit-hook: bpy 4.5
    as a module would hang)."""
    import addon
    if not addon.is_registered():
        addon.register()
    return addon


def setup_scene(size: int = 24):
    """A 2x2 plane filling an orthographic view; Cycles CPU with OSL, 1 sample, exact
    read-back. Returns (scene, plane)."""
    scene = cycles_scene.configure(cycles_scene.empty_file(), size, exact=True)
    plane = cycles_scene.plane(scene)
    cycles_scene.ortho_camera(scene, location=(0.0, 0.0, 3.0))
    return scene, plane


def emission_material(obj, name: str = "Cellular"):
    """A material on obj whose surface emits what gets linked into the returned socket;
    returns (node tree, that socket)."""
    material, tree, color_in = cycles_scene.emission_material(name)
    obj.data.materials.clear()
    obj.data.materials.append(material)
    return tree, color_in


def cellular_scene(**settings):
    """setup_scene with one Cellular Noise node (``settings``; Hash PCG unless given, the
    reference's and the bare shader's default) driving the emission: returns (scene,
    material tree, node, the emission's Color input)."""
    import addon
    scene, plane = setup_scene()
    tree, color_in = emission_material(plane)
    node = addon.new_node(tree, **{"hash": "PCG", **settings})
    tree.links.new(node.outputs["Color"], color_in)
    return scene, tree, node, color_in


def render_pixels(scene, name: str = "frame") -> np.ndarray:
    """Render into the working folder and return the float RGB pixels (a 32-bit EXR, so
    exact comparisons hold)."""
    return cycles_scene.render_float_pixels(scene, os.path.join(os.getcwd(), name + ".exr")).astype(np.float64)


def stats(pixels) -> dict:
    return {"mean": float(pixels.mean()), "std": float(pixels.std()), "finite": bool(np.isfinite(pixels).all())}


def messages(problems) -> list[str]:
    """The messages of diagnostics' (level, message) pairs."""
    return [message for _level, message in problems]


def cellular_nodes(tree) -> list:
    return [node for node in tree.nodes if node.bl_idname == "ShaderNodeGroup"]
