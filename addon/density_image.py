# SPDX-License-Identifier: GPL-3.0-or-later
"""The Image density's file, kept per group tree and written into its Script nodes.

Shader node groups have no string sockets, so the path is a property of the Cellular Noise
group tree (``vocabulary.DENSITY_IMAGE.tree_key``), as the artist typed it, and the add-on
types it into the DensityImage input of every Script node of the tree. Cycles resolves a
path relative to the .blend (``//mask.png``) itself, against the folder of the file it
renders (4.5 and 5.3; tests/test_density_image_matches_cycles.py), so such a file travels
to a farm with the scene and renders there without the add-on. A missing file renders the
Linear density (the shader finds no size for it); the sidebar and the log say so.
"""
from __future__ import annotations

import os

import bpy

from .recognise import ERROR_KEY, TEXT_HASH_KEY, VERSION_KEY, is_cellular_tree
from .vocabulary import DENSITY_IMAGE

KEY = DENSITY_IMAGE.tree_key
PARAMETER = DENSITY_IMAGE.parameter


def typed_path(tree) -> str:
    """The path as set (relative to the .blend when it starts with //), or ''."""
    value = tree.get(KEY, "") if tree is not None else ""
    return value if isinstance(value, str) else ""


def resolved_path(tree) -> str:
    """The absolute path the renderer reads, or '' when none is set."""
    typed = typed_path(tree)
    return os.path.normpath(bpy.path.abspath(typed)) if typed else ""


def apply(tree) -> bool:
    """Type the tree's path into its Script nodes; whether any changed."""
    typed, changed = typed_path(tree), False
    for node in tree.nodes:
        socket = node.inputs.get(PARAMETER) if node.bl_idname == "ShaderNodeScript" else None
        if socket is not None and socket.default_value != typed:
            socket.default_value = typed
            changed = True
    return changed


def problem(tree) -> str:
    """Why the Image density cannot render as set, or ''."""
    typed = typed_path(tree)
    if not typed:
        return "No density image set: the Linear density renders instead"
    if not os.path.isfile(resolved_path(tree)):
        return f"Density image '{typed}' not found: the Linear density renders instead"
    return ""


def set_path(node, path: str):
    """Give ``node`` the density image ``path``. The path belongs to the node's group tree:
    the node takes a group of the same build that already reads ``path``, else its own
    group if no other node uses it, else a copy of it (its Texts shared, so it stays a
    group of its own, never folded back by ``group_builder.merge_copies``)."""
    tree = node.node_tree
    if typed_path(tree) == path:
        return node
    same_build = [t for t in bpy.data.node_groups if is_cellular_tree(t) and t is not tree
                  and typed_path(t) == path and _build(t) == _build(tree)]
    if same_build:
        node.node_tree = same_build[0]
        return node
    if tree.users > 1:
        tree = tree.copy()
        node.node_tree = tree
    tree[KEY] = path
    apply(tree)
    return node


def _build(tree):
    """What a group was built from: the add-on version and the shipped shader's hash."""
    return tree.get(VERSION_KEY), tree.get(TEXT_HASH_KEY), tree.get(ERROR_KEY)


def problems_of_file() -> list[str]:
    """The problems of every Cellular Noise tree of the file that has a density image."""
    return [f"'{tree.name}': {message}" for tree in bpy.data.node_groups
            if is_cellular_tree(tree) and typed_path(tree) and (message := problem(tree))]


def _on_change(tree, _context):
    apply(tree)


PROPERTY = bpy.props.StringProperty(
    name="Density Image", subtype="FILE_PATH", update=_on_change,
    description="Grayscale image file whose first channel scales the split probability (Image "
                "density; // is the folder of the .blend). Belongs to the node group: every node "
                "using it reads this image")


def register_property():
    bpy.types.ShaderNodeTree.cellular_density_image = PROPERTY


def unregister_property():
    if hasattr(bpy.types.ShaderNodeTree, KEY):
        del bpy.types.ShaderNodeTree.cellular_density_image
