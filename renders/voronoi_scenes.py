"""The rock and flake scenes built a second time with Blender's own nodes: `make bench`
sets them against ours (the paper's Arnold comparison, with Blender's Voronoi Texture).

``build(scene, noise)`` builds ``renders/scenes.py``'s scene on the uniform grid and then
replaces every Cellular Noise node, keeping the rest of the material as it is:

* ``noise='voronoi'``: by Blender's Voronoi Texture with the same dimensions, feature,
  metric, exponent, scale and randomness. Where Blender lacks the feature it is built
  from what it has: F2-F1 is an F1 and an F2 node and a Math Subtract; the Seed becomes
  an offset of a Mapping node (one per Cellular node, shared by the F1 and F2 of an
  F2-F1), as a Blender user would write it. Blender's Voronoi has no Random output: its
  Color goes where Random went (Cycles converts it to a float);
* ``noise='empty'``: by the node's vector times its Scale wrapped to 0..1 (Distance its
  X, Random its Y, Color and Position the vector), so the scene renders everything but
  the noise: what the benchmark subtracts to get a scene's time net of its noise.

This is the paper's Arnold comparison (its Table 2 renders the scenes with Arnold's
cellular noise too), with Blender's node in Arnold's place. Needs bpy.
"""
from __future__ import annotations

import bpy

import addon
from renders import scenes

NOISES = ("voronoi", "empty")
BLENDER_FEATURES = ("F1", "F2", "F2_F1")  # what can be built from Voronoi Texture nodes
# Seed s moves the Voronoi's input by s times this (object units): an offset of the
# Mapping node per Cellular node in place of our Seed input.
SEED_STEP = (0.618034, 0.414214, 0.732051)


# The label of every node a replacement adds (so that a reader, or a test, can tell them).
LABEL = "replaces Cellular Noise"


def _new(tree, kind: str):
    node = tree.nodes.new(kind)
    node.label = LABEL
    return node


def seed_offset(seed: int) -> tuple[float, float, float]:
    return tuple(seed * step for step in SEED_STEP)


def build(scene_name: str, noise: str, seed: int = 0) -> bpy.types.Scene:
    """``scenes.build(scene_name, 'uniform', seed)`` with every Cellular Noise node
    replaced by ``noise`` ('voronoi' | 'empty')."""
    if noise not in NOISES:
        raise ValueError(f"unknown noise {noise!r}: {NOISES}")
    scene = scenes.build(scene_name, "uniform", seed)
    scene.name = f"{scene_name}_{noise}"
    replaced = replace_cellular_nodes(noise)
    if not replaced:
        raise RuntimeError(f"the {scene_name} scene has no Cellular Noise node to replace")
    return scene


def replace_cellular_nodes(noise: str) -> int:
    """Replace every Cellular Noise node of every material; return how many."""
    count = 0
    for material in bpy.data.materials:
        tree = material.node_tree
        for node in [n for n in tree.nodes if addon.is_cellular_node(n)] if tree else ():
            outputs = (voronoi_outputs if noise == "voronoi" else empty_outputs)(tree, node)
            relink_outputs(tree, node, outputs)
            tree.nodes.remove(node)
            count += 1
    return count


def relink_outputs(tree, node, outputs: dict) -> None:
    """Every link leaving ``node`` leaves the replacement's socket of that output name."""
    for link in [l for l in tree.links if l.from_node == node]:
        name = link.from_socket.name
        if name not in outputs:
            raise ValueError(f"no replacement for the Cellular Noise output {name!r}")
        tree.links.new(outputs[name], link.to_socket)


def vector_source(tree, node):
    """The socket feeding the node's Vector (Generated coordinates if none, as ours)."""
    links = node.inputs["Vector"].links
    if links:
        return links[0].from_socket
    return _new(tree, "ShaderNodeTexCoord").outputs["Generated"]


def voronoi_outputs(tree, node) -> dict:
    """Blender's Voronoi Texture nodes in place of ``node``: {output name: socket}."""
    settings = addon.get_settings(node)
    feature = settings["feature"]
    if feature not in BLENDER_FEATURES:
        raise ValueError(f"Blender's Voronoi Texture has no {feature} to build")
    mapping = _new(tree, "ShaderNodeMapping")
    mapping.vector_type = "POINT"
    mapping.inputs["Location"].default_value = seed_offset(int(node.inputs["Seed"].default_value))
    tree.links.new(vector_source(tree, node), mapping.inputs["Vector"])

    def voronoi(which: str):
        texture = _new(tree, "ShaderNodeTexVoronoi")
        texture.voronoi_dimensions = settings["dimensions"]
        texture.feature = which
        texture.distance = settings["distance"]
        for name in ("Scale", "Randomness", "Exponent", "W"):
            socket = next((s for s in texture.inputs if s.identifier == name), None)
            if socket is not None and name in node.inputs:
                socket.default_value = node.inputs[name].default_value
        tree.links.new(mapping.outputs["Vector"], texture.inputs["Vector"])
        return texture

    first = voronoi("F1" if feature == "F2_F1" else feature)
    outputs = {"Distance": first.outputs["Distance"], "Color": first.outputs["Color"],
               "Random": first.outputs["Color"], "Position": first.outputs["Position"]}
    if "W" in first.outputs:
        outputs["W"] = first.outputs["W"]
    if feature == "F2_F1":
        second = voronoi("F2")
        difference = _new(tree, "ShaderNodeMath")
        difference.operation = "SUBTRACT"
        tree.links.new(second.outputs["Distance"], difference.inputs[0])
        tree.links.new(first.outputs["Distance"], difference.inputs[1])
        outputs["Distance"] = difference.outputs[0]
    return outputs


def empty_outputs(tree, node) -> dict:
    """No noise in place of ``node``: its vector times its Scale, wrapped to 0..1 (two
    Vector Math nodes), so the material downstream sees values of the noise's range that
    vary at the noise's scale (a constant would fold the material away, and unwrapped
    coordinates would lean the flakes' normals far beyond what the noise does)."""
    scaled = _new(tree, "ShaderNodeVectorMath")
    scaled.operation = "SCALE"
    scaled.inputs["Scale"].default_value = node.inputs["Scale"].default_value
    tree.links.new(vector_source(tree, node), scaled.inputs[0])
    wrapped = _new(tree, "ShaderNodeVectorMath")
    wrapped.operation = "FRACTION"
    tree.links.new(scaled.outputs["Vector"], wrapped.inputs[0])
    split = _new(tree, "ShaderNodeSeparateXYZ")
    tree.links.new(wrapped.outputs["Vector"], split.inputs[0])
    vector = wrapped.outputs["Vector"]
    return {"Distance": split.outputs["X"], "Random": split.outputs["Y"], "Color": vector,
            "Position": vector, "W": split.outputs["Z"]}


def node_census() -> dict[str, int]:
    """How many nodes of each kind the file's materials hold (for the tests and logs)."""
    census: dict[str, int] = {}
    for material in bpy.data.materials:
        for node in material.node_tree.nodes if material.node_tree else ():
            kind = "Cellular Noise" if addon.is_cellular_node(node) else node.bl_idname
            census[kind] = census.get(kind, 0) + 1
    return census
