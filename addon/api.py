# SPDX-License-Identifier: GPL-3.0-or-later
"""The public Python API of the Cellular Noise node (``addon.new_node`` and friends).

The node is a plain ShaderNodeGroup around an internal OSL Script node, not a node
class of its own, so that saved files render the same without the add-on
(docs/design.md#node-group). All settings are inputs of the group node, so they travel
with the file as well.
"""
from __future__ import annotations

from . import density_image, group_builder, voronoi_replace
from .node_settings import get_settings, running_blender_hash, set_settings
from .osl_compiler import ShaderCompileError
from .recognise import ERROR_KEY, NODE_LABEL, is_cellular_node
from .vocabulary import MENU_BY_KEYWORD
from .voronoi_replace import VoronoiConversionError

__all__ = ["ShaderCompileError", "VoronoiConversionError", "get_settings", "is_cellular_node", "new_node",
           "replace_voronoi", "set_density_image", "set_settings"]


def new_node(node_tree, dimensions="3D", feature="F1", distance="EUCLIDEAN", grid="UNIFORM",
             *, hash=None, traversal="OPTIMAL", density="LINEAR", image_interpolation="LINEAR"):
    """Add a Cellular Noise node to ``node_tree`` (a material's or a group's shader tree).

    Keywords take Blender-style enum spellings: dimensions '1D' | '2D' | '3D' | '4D';
    feature 'F1' | 'F2' | 'F3' | 'F4' | 'F2_F1' (also 'F2-F1', the difference F2 - F1) |
    'SMOOTH_F1' | 'DISTANCE_TO_EDGE' | 'N_SPHERE_RADIUS'; distance 'EUCLIDEAN' |
    'MANHATTAN' | 'CHEBYCHEV' | 'MINKOWSKI'; grid 'UNIFORM' | 'ADAPTIVE'; hash 'PCG' |
    'MCG' | 'PERMUTATION' | 'BLENDER_5' | 'BLENDER_4' (default: the running Blender's own,
    BLENDER_5 under 5.x and BLENDER_4 under 4.x, the pattern its Voronoi Texture and the
    fallback of engines without OSL show); traversal 'OPTIMAL' | 'WORLEY'; density
    'LINEAR' | 'NOISE' | 'IMAGE' and image_interpolation 'LINEAR' | 'CLOSEST' (adaptive;
    the image's file: ``set_density_image``).
    Value inputs are ordinary sockets: ``node.inputs['Scale'].default_value = 8``.

    Returns the ShaderNodeGroup. Raises ValueError for an unknown choice and
    ShaderCompileError (node attached, left in the tree) when the shader does not compile.
    """
    if getattr(node_tree, "bl_idname", None) != "ShaderNodeTree":
        raise TypeError(f"Cellular Noise: new_node needs a shader node tree (e.g. material.node_tree), "
                        f"not {node_tree!r}")
    requested = dict(dimensions=dimensions, feature=feature, distance=distance, grid=grid,
                     hash=hash or running_blender_hash(), traversal=traversal, density=density,
                     image_interpolation=image_interpolation)
    for keyword, name in requested.items():
        MENU_BY_KEYWORD[keyword].choice(name)  # validate before touching the file
    tree = group_builder.reusable_tree() or group_builder.new_tree()
    node = node_tree.nodes.new("ShaderNodeGroup")
    node.node_tree = tree
    node.label = NODE_LABEL
    node.width = 170
    set_settings(node, **requested)
    if tree.get(ERROR_KEY):
        raise ShaderCompileError(f"Cellular Noise shader failed to compile: {tree[ERROR_KEY]}", node)
    return node


def replace_voronoi(node, changes: list | None = None, *, make_local: bool = False):
    """Replace the Voronoi Texture ``node`` by a Cellular Noise node rendering the same
    pattern (Hash Blender 5 on 5.x, Blender 4 on 4.x); return the new node.

    Settings, input values, links, label, name, frame, location, width, mute, a Texture
    Mapping (as a Mapping node) and the keyframes and drivers of its inputs carry over.
    What renders differently or is dropped (an Exponent below 0.5, which Cellular Noise
    clamps) is described in sentences appended to ``changes``, if given. Raises
    VoronoiConversionError before any change for what cannot be converted.
    ``make_local=True`` converts a node of data linked from a library in a local copy
    (the library file is not changed).
    """
    return voronoi_replace.replace_voronoi(node, changes, make_local=make_local)



def set_density_image(node, path: str):
    """Set the file the Image density of ``node`` reads (``//`` is the .blend's folder):
    its first channel at (X, Y) x Image Scale + Image Offset, as an Image Texture with
    Extend reads it at that UV. The path belongs to the node's group: a group other nodes
    share is copied for this node first. Returns the node; a missing file renders the
    Linear density (``diagnostics.node_problems`` says so)."""
    if not is_cellular_node(node):
        raise TypeError(f"Cellular Noise: set_density_image needs a Cellular Noise node, not {node!r}")
    return density_image.set_path(node, str(path))
