"""Blender's own Voronoi Texture with octaves, Normalize and the Radius output (bpy side
of tests/test_features_match_blender.py): tests/bpy_side/blender_voronoi.py's scene, with
each node's ``normalize`` property set and its Radius output linked to the selector.
Called in a fresh bpy process through renders.bpy_process.run_bpy_function.
"""
from __future__ import annotations

from tests.bpy_side import blender_voronoi as base


def render(job_dir: str) -> dict:
    plain = base._material

    def material(name, image, selector_text, voronoi):
        made = plain(name, image, selector_text, voronoi)
        nodes, links = made.node_tree.nodes, made.node_tree.links
        node = next(n for n in nodes if n.bl_idname == "ShaderNodeTexVoronoi")
        node.normalize = bool(voronoi.get("normalize", 0))
        select = next(n for n in nodes if n.bl_idname == "ShaderNodeScript")
        radius = base._socket(node.outputs, "Radius")
        if radius is not None and radius.enabled:
            links.new(radius, select.inputs["Radius"])
        return made

    base._material = material
    try:
        return base.render(job_dir)
    finally:
        base._material = plain
