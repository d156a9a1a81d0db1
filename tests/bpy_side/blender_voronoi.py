"""Blender's own Voronoi Texture node rendered at chosen queries (bpy side of
tests/test_blender_hashes.py).

``render(job_dir)`` reads ``job.json`` (the probe's layout and face attributes, and per
combination the Voronoi node's settings), builds one material per combination: the query
image (the probe's) -> Voronoi Texture -> the probe's selector -> emission, renders ONE
image and saves the pixels as ``render.npy``, decoded by the probe's ``decode``. The
selector's Distance, Color, Position and OutW are the node's Distance, Color, Position
and W; its Random input is left 0.
Called in a fresh bpy process through renders.bpy_process.run_bpy_function.
"""
from __future__ import annotations


import bpy

from tests.probe import bpy_side as probe_scene


def _socket(sockets, name):
    """A socket by identifier or name (an unavailable one is not found by name in 5.3)."""
    return next((s for s in sockets if s.identifier == name or s.name == name), None)


def _material(name, image, selector_text, voronoi):
    material = bpy.data.materials.new(name)
    if hasattr(material, "use_nodes") and not material.node_tree:
        material.use_nodes = True
    nodes, links = material.node_tree.nodes, material.node_tree.links
    nodes.clear()
    color, alpha = probe_scene.query_sockets(nodes, links, image)
    node = nodes.new("ShaderNodeTexVoronoi")
    node.voronoi_dimensions = voronoi["dimensions"]
    node.feature = voronoi["feature"]
    node.distance = voronoi["distance"]
    for input_name, value in voronoi["inputs"].items():
        _socket(node.inputs, input_name).default_value = value
    links.new(color, _socket(node.inputs, "Vector"))
    links.new(alpha, _socket(node.inputs, "W"))
    select = probe_scene.script_node(nodes, selector_text)
    links.new(probe_scene.attribute_node(nodes, "cn_group").outputs["Fac"], select.inputs["Group"])
    links.new(color, select.inputs["VectorIn"])
    links.new(alpha, select.inputs["WIn"])
    for theirs, ours in (("Distance", "Distance"), ("Color", "Color"), ("Position", "Position"),
                         ("W", "OutW")):
        socket = _socket(node.outputs, theirs)
        if socket is not None and socket.enabled:
            links.new(socket, select.inputs[ours])
    probe_scene.emit(nodes, links, select.outputs["Out"])
    return material


def render(job_dir: str) -> dict:
    return probe_scene.render_job(job_dir, lambda spec, image, selector_text: [
        _material(f"voronoi_{i}", image, selector_text, voronoi)
        for i, voronoi in enumerate(spec["voronoi"])])
