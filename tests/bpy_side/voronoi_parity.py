"""Inside bpy: Blender's Voronoi Texture and our cellular_noise Script node, side by side.

Called through renders.bpy_process.run_bpy_function by tests/test_voronoi_parity.py.
Reuses the probe's machinery (tests/probe/bpy_side.py: Text datablocks, compiled Script
nodes, attribute nodes, the pixel-aligned tile mesh; renders/cycles_scene.py: exact float
read-back). One render holds every case: one material per *family* (the settings that are
node properties in Blender: dimensions, feature, metric, normalize), with the per-case
numbers (Scale, Detail, Roughness, Lacunarity, Smoothness, Exponent, Randomness) fed to
BOTH nodes from face attributes, so each family compiles once. Each case's queries fill
one tile per output group; a selector shader emits one group of three floats per tile
(GROUPS in tests/test_voronoi_parity.py).

``hashnoise`` renders OSL's built-in hashnoise at given floats (checks the checker's model).
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import bpy
import numpy as np

from tests.probe.bpy_side import (attribute_node, float_image, query_sockets, render_tiles,
                                  script_node, text_datablock, tiles_object, tiles_scene)

NUMBERS = ("Scale", "Detail", "Roughness", "Lacunarity", "Smoothness", "Exponent", "Randomness")


def _socket(sockets, identifier):
    """By identifier: in 5.3 a socket unavailable in the node's mode is not found by name."""
    return next(s for s in sockets if s.identifier == identifier)


def _emit(tree, nodes, links, color_socket):
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    links.new(color_socket, emission.inputs["Color"])
    output = nodes.new("ShaderNodeOutputMaterial")
    links.new(emission.outputs["Emission"], output.inputs["Surface"])


def _new_material(name):
    material = bpy.data.materials.new(name)
    if material.node_tree is None:
        material.use_nodes = True
    material.node_tree.nodes.clear()
    return material


def _family_material(index, family, image, shader_text, selector_text, hash_code):
    material = _new_material(f"vp_{index}")
    tree = material.node_tree
    nodes, links = tree.nodes, tree.links
    vector, w = query_sockets(nodes, links, image)
    numbers = {name: attribute_node(nodes, f"vp_{name}").outputs["Fac"] for name in NUMBERS}

    voronoi = nodes.new("ShaderNodeTexVoronoi")
    voronoi.voronoi_dimensions = family["dimensions"]
    voronoi.feature = family["feature"]
    voronoi.distance = family["metric"]
    voronoi.normalize = bool(family["normalize"])
    links.new(vector, _socket(voronoi.inputs, "Vector"))
    links.new(w, _socket(voronoi.inputs, "W"))
    for name in NUMBERS:
        links.new(numbers[name], _socket(voronoi.inputs, name))

    ours = script_node(nodes, shader_text)
    for name, value in family["ours"].items():   # the menus, typed in as a user has them
        ours.inputs[name].default_value = value
    ours.inputs["Hash"].default_value = hash_code
    links.new(vector, ours.inputs["Vector"])
    links.new(w, ours.inputs["W"])
    for name in NUMBERS:
        links.new(numbers[name], ours.inputs[name])

    select = script_node(nodes, selector_text)
    links.new(attribute_node(nodes, "cn_group").outputs["Fac"], select.inputs["Group"])
    links.new(vector, select.inputs["VectorIn"])
    links.new(w, select.inputs["WIn"])
    for prefix, node, names in (("B", voronoi, ("Distance", "Color", "Position", "W", "Radius")),
                                ("O", ours, ("Distance", "Color", "Position", "OutW", "Radius"))):
        for name, target in zip(names, ("Distance", "Color", "Position", "W", "Radius")):
            links.new(_socket(node.outputs, name), select.inputs[prefix + target])
    _emit(tree, nodes, links, select.outputs["Out"])
    return material


def render(job_dir: str) -> dict:
    """Build the scene of job.json (families, faces, layout), render, save render.npy."""
    job = Path(job_dir)
    spec = json.loads((job / "job.json").read_text())
    lay = spec["layout"]
    scene = tiles_scene(lay)
    image = float_image("vp_queries", np.load(job / "queries.npy"))
    shader_text = text_datablock("cellular_noise.osl", spec["shader"])
    selector_text = text_datablock("vp_select.osl", spec["selector"])
    start = time.perf_counter()
    families = [_family_material(i, f, image, shader_text, selector_text, spec["hash"])
                for i, f in enumerate(spec["families"])]
    build_seconds = time.perf_counter() - start
    # one material slot per case (several slots may share a family's material)
    materials = [families[f] for f in spec["case_family"]]
    tiles_object(scene, lay, spec["faces"], materials, spec["groups"])
    seconds = render_tiles(scene, lay, job)
    return {"render_seconds": seconds, "build_seconds": build_seconds,
            "blender": list(bpy.app.version)}


HASHNOISE_OSL = """
shader vp_hashnoise(float Group = 0, vector Q = 0, float QW = 0, output color Out = 0)
{
    if (Group < 0.5) Out = color(hashnoise(Q[0]), hashnoise(Q[0], Q[1]), hashnoise(Q));
    else Out = color(hashnoise(Q, QW), hashnoise(point(QW, Q[0], Q[1]), Q[2]), 0.0);
}
"""


def hashnoise(job_dir: str) -> dict:
    """Render OSL's hashnoise at the (n, 4) floats of queries.npy: two groups of three
    values per query (see HASHNOISE_OSL), saved as hashnoise.npy."""
    job = Path(job_dir)
    spec = json.loads((job / "job.json").read_text())
    lay = spec["layout"]
    scene = tiles_scene(lay)
    image = float_image("vp_hash_queries", np.load(job / "queries.npy"))
    material = _new_material("vp_hashnoise")
    nodes, links = material.node_tree.nodes, material.node_tree.links
    vector, w = query_sockets(nodes, links, image)
    node = script_node(nodes, text_datablock("vp_hashnoise.osl", HASHNOISE_OSL))
    links.new(attribute_node(nodes, "cn_group").outputs["Fac"], node.inputs["Group"])
    links.new(vector, node.inputs["Q"])
    links.new(w, node.inputs["QW"])
    _emit(material.node_tree, nodes, links, node.outputs["Out"])
    tiles_object(scene, lay, spec["faces"], [material], spec["groups"])
    seconds = render_tiles(scene, lay, job, "hashnoise")
    return {"render_seconds": seconds, "blender": list(bpy.app.version)}
