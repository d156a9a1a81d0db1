"""bpy side of tests/test_shader_variants.py: which variant's Script node a Cellular Noise
node's outputs come from, for given settings.

Each variant's Text gets one line at the end of its shader body, ``Distance = MARK + k``
(k: the variant's index in GROUP_VARIANTS), and is recompiled; then one node per settings
case renders its Distance into a row of pixels, read back exactly.
"""
from __future__ import annotations

import bpy
import numpy as np

from renders import cycles_scene
from tests.bpy_side.common import register_addon, render_pixels

MARK = 1000.0


def _mark_variants(tree):
    from addon import osl_compiler, recognise
    from addon.shader_variants import GROUP_VARIANTS
    nodes = {node.name: node for node in recognise.variant_nodes(tree)}
    for k, variant in enumerate(GROUP_VARIANTS):
        node = nodes[variant.label]
        source = node.script.as_string().rstrip()
        assert source.endswith("}")
        node.script.from_string(source[:-1] + f"    Distance = {MARK + k:.1f};\n}}\n")
        osl_compiler.compile_or_raise(node)


def chosen_variants(cases: list) -> list:
    """Per case ({"settings": keywords, "values": {socket: value}}), the index of the
    variant whose outputs the node gives (or -1: none of them)."""
    addon = register_addon()
    size = len(cases)
    scene = cycles_scene.configure(cycles_scene.empty_file(), size, 1, exact=True)
    plane = cycles_scene.plane(scene)
    cycles_scene.ortho_camera(scene, location=(0.0, 0.0, 3.0))
    material, tree, color_in = cycles_scene.emission_material("variants")
    plane.data.materials.append(material)
    # pixel i (x in -1..1 across the plane) shows case i: a chain of Greater Than steps
    coords = tree.nodes.new("ShaderNodeTexCoord")
    separate = tree.nodes.new("ShaderNodeSeparateXYZ")
    tree.links.new(coords.outputs["Object"], separate.inputs[0])
    result = None
    for i, case in enumerate(cases):
        node = addon.new_node(tree, **{"hash": "PCG", **case["settings"]})  # the reference's default
        for name, value in case.get("values", {}).items():
            node.inputs[name].default_value = value
        if i == 0:
            _mark_variants(node.node_tree)
            result = node.outputs["Distance"]
            continue
        step = tree.nodes.new("ShaderNodeMath")
        step.operation = "GREATER_THAN"
        tree.links.new(separate.outputs["X"], step.inputs[0])
        step.inputs[1].default_value = -1.0 + 2.0 * i / size
        mix = tree.nodes.new("ShaderNodeMix")
        mix.data_type = "FLOAT"
        tree.links.new(step.outputs[0], mix.inputs[0])
        tree.links.new(result, mix.inputs[2])
        tree.links.new(node.outputs["Distance"], mix.inputs[3])
        result = mix.outputs[0]
    tree.links.new(result, color_in)
    pixels = render_pixels(scene, "variants")
    row = pixels.reshape(-1, 3)[:, 0][:size]
    chosen = np.round(row - MARK)
    return [int(k) if abs(v - MARK - k) < 1e-3 else -1 for v, k in zip(row, chosen)]


def edited_text_runs_alone() -> dict:
    """A node's Distance before and after its main Text is edited (to a constant) and
    recompiled, then after the shipped shader is restored; the variant nodes each time."""
    addon = register_addon()
    from addon import group_builder, recognise
    scene = cycles_scene.configure(cycles_scene.empty_file(), 4, 1, exact=True)
    plane = cycles_scene.plane(scene)
    cycles_scene.ortho_camera(scene, location=(0.0, 0.0, 3.0))
    material, tree, color_in = cycles_scene.emission_material("edited")
    plane.data.materials.append(material)
    node = addon.new_node(tree, dimensions="3D", feature="F1", hash="PCG")
    tree.links.new(node.outputs["Distance"], color_in)
    group = node.node_tree

    def state(name):
        return {"distance": float(render_pixels(scene, name).reshape(-1, 3)[0, 0]),
                "variant_nodes": len(recognise.variant_nodes(group))}

    out = {"shipped": state("shipped")}
    text = recognise.script_node(group).script
    text.from_string(text.as_string().rstrip()[:-1] + "    Distance = 4242.0;\n}\n")
    out["recompiled"] = list(group_builder.recompile_tree(group))
    out["edited"] = state("edited")
    out["restored"] = list(group_builder.refresh_tree(group))
    out["after_restore"] = state("restored")
    return out
