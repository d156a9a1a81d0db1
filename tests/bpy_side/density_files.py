"""bpy side of tests/test_density_files.py: the Image density in saved files."""
from __future__ import annotations

import contextlib
import io
import os
import shutil

import bpy
import numpy as np

from addon import diagnostics, vocabulary as vocab

from .common import cellular_nodes, cellular_scene, messages, register_addon, render_pixels, stats

MATERIAL = "Cellular"
# A 2x2 plane of object coordinates -1..1 onto the image's 0..1; every cell splits where
# the image is white (Split Probability 1), none where it is black.
INPUTS = {"Scale": 3.0, "Max Depth": 3, "Split Probability": 1.0, "Image Scale": 0.5,
          "Image Offset": (0.5, 0.5, 0.0)}


def _node():
    [node] = cellular_nodes(bpy.data.materials[MATERIAL].node_tree)
    return node


def _render(folder: str, name: str) -> np.ndarray:
    pixels = render_pixels(bpy.context.scene, name)
    np.save(os.path.join(folder, name + ".npy"), pixels)
    return pixels


def make_file(folder: str, mask: str) -> dict:
    """Save density.blend beside mask.png, its node reading '//mask.png'; render it with
    the image, with the Linear density and with a file that is not there."""
    addon = register_addon()
    shutil.copyfile(mask, os.path.join(folder, "mask.png"))
    scene, tree, node, _ = cellular_scene(grid="ADAPTIVE", dimensions="2D")
    for name, value in INPUTS.items():
        node.inputs[name].default_value = value
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, "density.blend"))  # // is here
    linear = _render(folder, "linear")
    addon.set_settings(node, density="IMAGE")
    unset = messages(diagnostics.node_problems(node))
    addon.set_density_image(node, "//gone.png")
    gone = _render(folder, "gone")
    missing = messages(diagnostics.node_problems(node))
    addon.set_density_image(node, "//mask.png")
    image = _render(folder, "image")
    found = messages(diagnostics.node_problems(node))
    script_paths = sorted({n.inputs[vocab.DENSITY_IMAGE.parameter].default_value
                           for n in node.node_tree.nodes if n.bl_idname == "ShaderNodeScript"
                           and vocab.DENSITY_IMAGE.parameter in n.inputs})
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, "density.blend"))
    return {"unset": unset, "missing": missing, "found": found, "script_paths": script_paths,
            "gone_is_linear": bool(np.array_equal(gone, linear)),
            "image_differs": float(np.mean(np.any(image != linear, axis=-1))),
            "stats": stats(image)}


def open_without_mask(folder: str) -> dict:
    """The file moved without its image: the log and the sidebar say so, and it renders
    the Linear density."""
    register_addon()
    log = io.StringIO()
    with contextlib.redirect_stderr(log):
        bpy.ops.wm.open_mainfile(filepath=os.path.join(folder, "density.blend"))
        pixels = render_pixels(bpy.context.scene, "moved")
    return {"log": log.getvalue(), "problems": messages(diagnostics.node_problems(_node())),
            "is_linear": bool(np.array_equal(pixels, np.load(os.path.join(folder, "linear.npy"))))}


def two_images_two_groups() -> dict:
    """Two nodes of one group, one given an image: it gets a group of its own; a third
    node given the same image shares that group; a new node takes the plain group."""
    addon = register_addon()
    scene, tree, first, _ = cellular_scene(grid="ADAPTIVE")
    second = addon.new_node(tree, grid="ADAPTIVE")
    third = addon.new_node(tree, grid="ADAPTIVE")
    shared_before = first.node_tree == second.node_tree == third.node_tree
    addon.set_density_image(second, "//a.png")
    addon.set_density_image(third, "//a.png")
    fourth = addon.new_node(tree)
    return {"shared_before": shared_before,
            "second_own": second.node_tree != first.node_tree,
            "third_with_second": third.node_tree == second.node_tree,
            "fourth_plain": fourth.node_tree == first.node_tree,
            "paths": [n.node_tree.get(vocab.DENSITY_IMAGE.tree_key, "")
                      for n in (first, second, third, fourth)]}


def preview_node() -> dict:
    """Add Density Preview on a 4D node with a linked Vector and typed Noise settings."""
    addon = register_addon()
    from addon import ui
    scene, tree, node, _ = cellular_scene(grid="ADAPTIVE", dimensions="4D", density="NOISE")
    coords = tree.nodes.new("ShaderNodeTexCoord")
    tree.links.new(coords.outputs["Object"], node.inputs["Vector"])
    values = {"Noise Scale": 2.5, "Noise Detail": 3.5, "Noise Roughness": 0.3,
              "Noise Lacunarity": 2.7, "W": 0.75}
    for name, value in values.items():
        node.inputs[name].default_value = value
    noise = ui.add_density_preview(node)
    vector = noise.inputs["Vector"]
    return {"type": noise.bl_idname, "dimensions": noise.noise_dimensions,
            "fbm": getattr(noise, "noise_type", "FBM"), "normalize": getattr(noise, "normalize", True),
            "vector_from": [link.from_socket.name for link in vector.links],
            "vector_node": [link.from_node.bl_idname for link in vector.links],
            "values": {theirs: round(noise.inputs[theirs].default_value, 6)
                       for theirs in ("Scale", "Detail", "Roughness", "Lacunarity", "W")},
            "settings": addon.get_settings(node)}
