"""bpy side of tests/test_voronoi_scenes.py: the rock and flake scenes rebuilt with
Blender's Voronoi Texture and with no noise, described as plain data."""
from __future__ import annotations

import bpy

import addon
from renders import scenes, voronoi_scenes


def _upstream(socket):
    return socket.links[0].from_node if socket.is_linked else None


def _is_difference(node) -> bool:
    """A Math Subtract of two Voronoi distances (the F2-F1 built from Blender's nodes)."""
    return (node.bl_idname == "ShaderNodeMath" and node.operation == "SUBTRACT"
            and all(s.is_linked and s.links[0].from_node.bl_idname == "ShaderNodeTexVoronoi"
                    for s in node.inputs[:2]))


def _consumers() -> list:
    """(material, node type, input identifier) of every link into a node that is not noise
    machinery: what the materials do with the noise, whoever provides it."""
    out = []
    for material in bpy.data.materials:
        for link in material.node_tree.links:
            if not (addon.is_cellular_node(link.to_node) or link.to_node.label == voronoi_scenes.LABEL):
                out.append([material.name, link.to_node.bl_idname, link.to_socket.identifier])
    return sorted(out)


def _cellular_nodes() -> list[dict]:
    return [dict(material=m.name, **addon.get_settings(n),
                 scale=n.inputs["Scale"].default_value, seed=n.inputs["Seed"].default_value,
                 randomness=n.inputs["Randomness"].default_value)
            for m in bpy.data.materials for n in m.node_tree.nodes if addon.is_cellular_node(n)]


def _voronoi_nodes() -> list[dict]:
    out = []
    for material in bpy.data.materials:
        for node in material.node_tree.nodes:
            if node.bl_idname != "ShaderNodeTexVoronoi":
                continue
            mapping = _upstream(node.inputs["Vector"])
            subtract = [l.to_node for l in node.outputs["Distance"].links
                        if _is_difference(l.to_node)]
            out.append(dict(
                material=material.name, dimensions=node.voronoi_dimensions,
                feature=node.feature, distance=node.distance,
                scale=node.inputs["Scale"].default_value,
                randomness=node.inputs["Randomness"].default_value,
                mapping=mapping.bl_idname if mapping else None,
                mapping_id=mapping.name if mapping else None,
                location=list(mapping.inputs["Location"].default_value) if mapping else None,
                mapping_input=_upstream(mapping.inputs["Vector"]).bl_idname if mapping else None,
                subtract=[("Math", s.inputs[0].links[0].from_node.feature,
                           s.inputs[1].links[0].from_node.feature) for s in subtract]))
    return out


def describe_builds() -> dict:
    """Each scene as ours builds it (uniform) and rebuilt with 'voronoi' and 'empty'."""
    out = {}
    for scene_name in ("rock", "flake"):
        scenes.build(scene_name, "uniform")
        out[scene_name] = {"cellular": dict(nodes=_cellular_nodes(), consumers=_consumers(),
                                            census=voronoi_scenes.node_census())}
        for noise in voronoi_scenes.NOISES:
            scene = voronoi_scenes.build(scene_name, noise)
            out[scene_name][noise] = dict(voronoi=_voronoi_nodes(), consumers=_consumers(),
                                          census=voronoi_scenes.node_census(),
                                          scene=scene.name)
    out["seed_step"] = list(voronoi_scenes.SEED_STEP)
    return out
