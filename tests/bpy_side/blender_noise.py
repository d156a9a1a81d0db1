"""Blender's own Noise Texture node, and a Script node calling OSL's noise("snoise", ...),
rendered at chosen queries (bpy side of tests/test_perlin_matches_cycles.py).

``render(job_dir)`` reads ``job.json`` (the probe's layout and face attributes, and per
combination either the Noise Texture node's settings or ``{"script": true}``), builds one
material per combination: the query image (the probe's) -> Noise Texture or the Script
node -> the probe's selector -> emission, renders ONE image and saves the pixels as
``render.npy``, decoded by the probe's ``decode``. A Noise Texture's Fac goes to the
selector's Distance; the Script node's outputs go to the selector inputs of the same name.
Called in a fresh bpy process through renders.bpy_process.run_bpy_function.
"""
from __future__ import annotations


import bpy

from tests.probe import bpy_side as probe_scene

SCRIPT_OUTPUTS = ("Distance", "Color", "Position", "OutW", "Random", "Radius")


def _socket(sockets, name):
    """A socket by identifier or name (5.3 names the Noise Texture's Fac "Factor")."""
    return next((s for s in sockets if s.identifier == name or s.name == name), None)


def _new_material(name):
    material = bpy.data.materials.new(name)
    if hasattr(material, "use_nodes") and not material.node_tree:
        material.use_nodes = True
    material.node_tree.nodes.clear()
    return material


def _noise_node(nodes, noise):
    node = nodes.new("ShaderNodeTexNoise")
    node.noise_dimensions = noise["dimensions"]
    node.noise_type = "FBM"
    node.normalize = True
    for input_name, value in noise["inputs"].items():
        _socket(node.inputs, input_name).default_value = value
    return node


def _material(name, image, selector_text, script_text, case):
    material = _new_material(name)
    nodes, links = material.node_tree.nodes, material.node_tree.links
    color, alpha = probe_scene.query_sockets(nodes, links, image)
    select = probe_scene.script_node(nodes, selector_text)
    links.new(probe_scene.attribute_node(nodes, "cn_group").outputs["Fac"], select.inputs["Group"])
    links.new(color, select.inputs["VectorIn"])
    links.new(alpha, select.inputs["WIn"])
    if case.get("script"):
        node = probe_scene.script_node(nodes, script_text)
        for output_name in SCRIPT_OUTPUTS:
            links.new(node.outputs[output_name], select.inputs[output_name])
    else:
        node = _noise_node(nodes, case)
        links.new(_socket(node.outputs, "Fac"), select.inputs["Distance"])
    links.new(color, _socket(node.inputs, "Vector"))
    links.new(alpha, _socket(node.inputs, "W"))
    probe_scene.emit(nodes, links, select.outputs["Out"])
    return material


def render(job_dir: str) -> dict:
    def materials(spec, image, selector_text):
        script_text = probe_scene.text_datablock("snoise_probe.osl", spec["script"])
        return [_material(f"noise_{i}", image, selector_text, script_text, case)
                for i, case in enumerate(spec["cases"])]
    return probe_scene.render_job(job_dir, materials)
