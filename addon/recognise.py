# SPDX-License-Identifier: GPL-3.0-or-later
"""Telling Cellular Noise trees and nodes in a file, and the names that find their parts.

A Cellular Noise node is a plain ShaderNodeGroup (docs/design.md#node-group) whose tree
carries three custom properties: the add-on version that built it, the hash of the
shader text it was built from (to tell user edits), and the last compile error (shown
by the UI). Inside the tree, nodes are found by these names, which files saved by
earlier versions use too (tests/test_addon_files.py opens one).
"""
from __future__ import annotations

from functools import lru_cache

import bpy

from . import shader_source
from .shader_variants import GROUP_VARIANTS

NODE_LABEL = "Cellular Noise"
TREE_NAME = "Cellular Noise"
TEXT_NAME = "cellular_noise.osl"
SCRIPT_NODE_NAME = "Cellular Noise OSL"
COORDINATES_NODE_NAME = "Cellular Noise Coordinates"
# A second node of the coordinates Text, its inputs unlinked: only its RunsOSL is used
RUNS_OSL_NODE_NAME = "Cellular Noise Runs OSL"
COORDINATES_TEXT_NAME = "cellular_noise_coordinates.osl"
ADVANCED_PANEL = "Advanced"
VERSION_KEY = "cellular_noise_version"
TEXT_HASH_KEY = "cellular_noise_text_hash"
ERROR_KEY = "cellular_noise_compile_error"
VARIANT_NODE_NAMES = frozenset(variant.label for variant in GROUP_VARIANTS)


def is_cellular_tree(tree) -> bool:
    return tree is not None and tree.bl_idname == "ShaderNodeTree" and VERSION_KEY in tree


def is_cellular_node(node) -> bool:
    return node is not None and node.bl_idname == "ShaderNodeGroup" and is_cellular_tree(node.node_tree)


def tree_version(tree) -> tuple[int, ...]:
    return shader_source.parse_version(tree.get(VERSION_KEY, "0"))


def newer_version_problem(tree) -> str:
    """'made by Cellular Noise X, newer than the installed Y' when the tree was built by a
    newer add-on (left unchanged then: this one cannot know its format), else ''."""
    made_by, installed = tree_version(tree), shader_source.addon_version()
    if made_by <= installed:
        return ""
    return (f"made by Cellular Noise {shader_source.version_string(made_by)}, newer than the "
            f"installed {shader_source.version_string(installed)}")


def script_node(tree):
    """The group's main Script node (the one running the full shipped shader)."""
    node = tree.nodes.get(SCRIPT_NODE_NAME)
    if node is not None and node.bl_idname == "ShaderNodeScript":
        return node
    return next((n for n in tree.nodes if n.bl_idname == "ShaderNodeScript"
                 and n.name not in (COORDINATES_NODE_NAME, RUNS_OSL_NODE_NAME)
                 and n.name not in VARIANT_NODE_NAMES), None)


def variant_nodes(tree) -> list:
    """The group's Script nodes running shader variants (addon/shader_variants.py)."""
    return [n for n in tree.nodes if n.bl_idname == "ShaderNodeScript" and n.name in VARIANT_NODE_NAMES]


def coordinates_node(tree):
    """The group's helper Script node choosing Vector or Generated coordinates."""
    return tree.nodes.get(COORDINATES_NODE_NAME)


def iter_user_trees():
    """Every shader node tree that may hold Cellular Noise nodes (not our own trees)."""
    for collection in (bpy.data.materials, bpy.data.worlds, bpy.data.lights):
        for datablock in collection:
            tree = getattr(datablock, "node_tree", None)
            if tree is not None:
                yield tree
    for tree in bpy.data.node_groups:
        if tree.bl_idname == "ShaderNodeTree" and not is_cellular_tree(tree):
            yield tree


def iter_cellular_nodes(trees=None):
    for tree in (iter_user_trees() if trees is None else trees):
        for node in tree.nodes:
            if is_cellular_node(node):
                yield node


@lru_cache(maxsize=1)
def has_menu_sockets() -> bool:
    """Whether shader groups take Menu sockets (Blender 5) or only Int ones (4.5);
    docs/design.md#menu-sockets."""
    probe = bpy.data.node_groups.new(".cellular_noise_probe", "ShaderNodeTree")
    try:
        probe.interface.new_socket("probe", in_out="INPUT", socket_type="NodeSocketMenu")
        return True
    except (TypeError, RuntimeError):
        return False
    finally:
        bpy.data.node_groups.remove(probe)


def find_socket(sockets, name):
    # Iterate rather than index: names repeat across kinds and lookups by name skip
    # sockets that are unavailable in the current mode in 5.x.
    return next((s for s in sockets if s.name == name), None)


def interface_socket(tree, name, in_out="INPUT"):
    return next((item for item in tree.interface.items_tree
                 if item.item_type == "SOCKET" and item.in_out == in_out and item.name == name), None)
