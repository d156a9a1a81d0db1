"""bpy side of tests/test_fallback_without_osl.py: a Cellular Noise node and Blender's
Voronoi Texture with the same settings, rendered by an engine without OSL (Cycles SVM
or EEVEE), every output Blender's node has, compared pixel for pixel."""
from __future__ import annotations

import os
import time

import bpy
import numpy as np

from renders import cycles_scene

from .common import emission_material, register_addon, setup_scene

# The outputs of Voronoi that ours mirror: (our output socket, Voronoi's output socket)
OUTPUTS = (("Distance", "Distance"), ("Color", "Color"), ("Position", "Position"),
           ("W", "W"), ("Radius", "Radius"))
VALUES = {"Scale": 3.7, "Roughness": 0.6, "Lacunarity": 2.2, "Smoothness": 0.8,
          "Randomness": 0.9, "Exponent": 1.5, "W": 0.37}


def _engine(scene, engine: str):
    if engine == "SVM":
        scene.cycles.shading_system = False
        return
    scene.render.engine = "BLENDER_EEVEE" if bpy.app.version >= (5, 0) else "BLENDER_EEVEE_NEXT"
    scene.eevee.taa_render_samples = 1
    scene.render.filter_size = 0.01


def _render(scene, name: str) -> np.ndarray:
    return cycles_scene.render_float_pixels(scene, os.path.join(os.getcwd(), name + ".exr"))


def _voronoi(tree, dims, feature, distance, normalize, values, vector, w_input):
    node = tree.nodes.new("ShaderNodeTexVoronoi")
    node.voronoi_dimensions, node.feature, node.distance = dims, feature, distance
    node.normalize = normalize
    for socket in node.inputs:  # 5.x finds only available sockets by name
        if socket.name in values:
            socket.default_value = values[socket.name]
    if vector is not None:
        tree.links.new(vector, node.inputs["Vector"])
    if w_input is not None:
        tree.links.new(w_input, node.inputs["W"])
    return node


def compare(engine: str, cases: list[dict]) -> dict:
    """Per case: for each output Blender's node has, how many pixels differ and by how
    much at most, and whether Blender's picture varies at all (a test of the test)."""
    register_addon()
    import addon
    scene, plane = setup_scene(20)
    _engine(scene, engine)
    tree, emitted = emission_material(plane)
    results = {}
    for case in cases:
        for node in [n for n in tree.nodes if n.bl_idname in ("ShaderNodeGroup", "ShaderNodeTexVoronoi",
                                                              "ShaderNodeTexCoord", "ShaderNodeVectorMath")]:
            tree.nodes.remove(node)
        values = dict(VALUES, Detail=case.get("detail", 0.0))
        seed = case.get("seed", 0)
        ours = addon.new_node(tree, dimensions=case["dims"], feature=case["feature"],
                              distance=case["distance"], hash=case["hash"])
        for name, value in values.items():
            ours.inputs[name].default_value = value
        ours.inputs["Normalize"].default_value = case.get("normalize", False)
        ours.inputs["Seed"].default_value = seed
        vector = None
        if case.get("vector") == "object":
            coordinates = tree.nodes.new("ShaderNodeTexCoord")
            vector = coordinates.outputs["Object"]
            tree.links.new(vector, ours.inputs["Vector"])
        # A seed moves Blender's pattern by seed * SEED_CELLS cells (addon/fallback.py), in
        # float32 as the nodes compute it: (seed / Scale) * cells.
        per_unit = np.float32(seed) / np.float32(values["Scale"])
        shift = [np.float32(c) * per_unit for c in case.get("seed_cells", (0, 0, 0, 0))]
        w_input = None
        if case["dims"] == "1D":  # W alone places the query: let it vary over the image
            coordinates = tree.nodes.new("ShaderNodeTexCoord")
            split = tree.nodes.new("ShaderNodeVectorMath")
            split.operation = "DOT_PRODUCT"
            split.inputs[1].default_value = (1.0, 0.5, 0.0)
            tree.links.new(coordinates.outputs["Generated"], split.inputs[0])
            w_input = split.outputs["Value"]
            tree.links.new(w_input, ours.inputs["W"])
        if seed:
            coordinates = tree.nodes.new("ShaderNodeTexCoord")
            move = tree.nodes.new("ShaderNodeVectorMath")
            move.operation = "ADD"
            tree.links.new(vector or coordinates.outputs["Generated"], move.inputs[0])
            move.inputs[1].default_value = shift[:3]
            vector = move.outputs["Vector"]
            values["W"] = float(np.float32(values["W"]) + shift[3])
        blender_feature = case.get("blender_feature", case["feature"])
        theirs = _voronoi(tree, case["dims"], blender_feature, case["distance"],
                          case.get("normalize", False), values, vector, w_input)
        row = {}
        for ours_name, theirs_name in OUTPUTS:
            their_socket = next(s for s in theirs.outputs if s.name == theirs_name)
            if not their_socket.enabled or (case["dims"] in ("2D", "3D") and theirs_name == "W"):
                continue
            tree.links.new(ours.outputs[ours_name], emitted)
            mine = _render(scene, "ours")
            if seed and theirs_name in ("Position", "W"):  # ours is back in the Vector's space
                back = tree.nodes.new("ShaderNodeVectorMath")
                back.operation = "SUBTRACT"
                tree.links.new(their_socket, back.inputs[0])
                back.inputs[1].default_value = shift[:3] if theirs_name == "Position" else [shift[3]] * 3
                their_socket = back.outputs["Vector"]
            tree.links.new(their_socket, emitted)
            blender = _render(scene, "theirs")
            row[ours_name] = {"differ": int(np.count_nonzero(np.any(mine != blender, axis=-1))),
                              "max": float(np.max(np.abs(mine - blender))),
                              "varies": bool(np.ptp(blender) > 0)}
            if os.environ.get("FALLBACK_DEBUG") and row[ours_name]["differ"]:
                at = np.argwhere(np.any(mine != blender, axis=-1))[:3]
                row[ours_name]["examples"] = [[mine[tuple(i)].tolist(), blender[tuple(i)].tolist()] for i in at]
        results[case["name"]] = row
    return results


def first_render_seconds(engine: str, node: str) -> float:
    """Seconds of the first EEVEE render of a material with one Cellular Noise node or one
    Voronoi Texture (3D F1), this process's first: shader compilation included."""
    addon = register_addon()
    scene, plane = setup_scene(16)
    _engine(scene, engine)
    tree, emitted = emission_material(plane)
    if node == "cellular":
        source = addon.new_node(tree, dimensions="3D", feature="F1").outputs["Distance"]
    else:
        source = tree.nodes.new("ShaderNodeTexVoronoi").outputs["Distance"]
    tree.links.new(source, emitted)
    start = time.perf_counter()
    _render(scene, node)
    return time.perf_counter() - start


def mix_factor_sources() -> list[dict]:
    """Per group output: the node whose output is its Mix's Factor (RunsOSL)."""
    addon = register_addon()
    _scene, plane = setup_scene(4)
    tree, _emitted = emission_material(plane)
    group = addon.new_node(tree).node_tree
    group_out = next(n for n in group.nodes if n.bl_idname == "NodeGroupOutput")
    out = []
    for socket in group_out.inputs:
        for link in socket.links:
            mix = link.from_node
            source = mix.inputs[0].links[0].from_node if mix.inputs[0].is_linked else None
            out.append({"output": socket.name, "mix": mix.bl_idname,
                        "source": source.name if source else None,
                        "source_text": source.script.name if source is not None and source.script else None,
                        "source_linked_inputs": [s.name for s in source.inputs if s.is_linked] if source else None,
                        "source_feeds": sorted({l.to_node.bl_idname for o in source.outputs for l in o.links})
                        if source else None})
    return out
