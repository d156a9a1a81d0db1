"""bpy side of tests/test_replace_voronoi_files.py: what replace_voronoi refuses (a tree
linked from a library, a Geometry Nodes or Compositor Voronoi) and an append that brings
the group and its Texts a second time."""
from __future__ import annotations

import os
from types import SimpleNamespace

import bpy
import numpy as np

from .common import cellular_nodes, emission_material, register_addon, render_pixels, setup_scene
from .replace_voronoi import _editor_context, _socket


def _counts() -> dict:
    from addon.fallback import PART_KEY
    parts = [tree for tree in bpy.data.node_groups if PART_KEY in tree]
    return {"node_groups": len(bpy.data.node_groups) - len(parts), "fallback_parts": len(parts),
            "texts": len(bpy.data.texts), "materials": len(bpy.data.materials)}


def _nodes(tree) -> list:
    return sorted([node.name, node.bl_idname] for node in tree.nodes)


def _refusal(node) -> dict:
    import addon
    try:
        addon.replace_voronoi(node, [])
    except Exception as error:  # noqa: BLE001 - the test names the type
        return {"type": type(error).__name__, "message": str(error),
                "conversion_error": isinstance(error, addon.VoronoiConversionError)}
    return {"type": None, "message": "", "conversion_error": False}


def linked_library() -> dict:
    """A library .blend with a Voronoi material and a shader group holding a Voronoi,
    linked into an empty file: replace_voronoi and the operator on them."""
    from addon import ui
    library = os.path.join(os.getcwd(), "library.blend")
    setup_scene()
    material = bpy.data.materials.new("Rock")
    if material.node_tree is None:
        material.use_nodes = True  # 4.5
    material.node_tree.nodes.new("ShaderNodeTexVoronoi").name = "Cells"
    group = bpy.data.node_groups.new("Textures", "ShaderNodeTree")
    group.nodes.new("ShaderNodeTexVoronoi")
    bpy.data.libraries.write(library, {material, group}, fake_user=True)
    scene, plane = setup_scene()
    register_addon()
    with bpy.data.libraries.load(library, link=True) as (_source, target):
        target.materials, target.node_groups = ["Rock"], ["Textures"]
    plane.data.materials.append(bpy.data.materials["Rock"])  # a local object uses the linked material
    tree, group = bpy.data.materials["Rock"].node_tree, bpy.data.node_groups["Textures"]
    before = {"counts": _counts(), "material": _nodes(tree), "group": _nodes(group)}
    refusals = {"material": _refusal(tree.nodes["Cells"]), "group": _refusal(group.nodes[0])}
    tree.nodes["Cells"].select = True
    reports = []
    result = ui.CELLULAR_NOISE_OT_replace_voronoi.execute(
        SimpleNamespace(report=lambda kind, message: reports.append([sorted(kind)[0], message]),
                        make_local=False),
        _editor_context(scene, tree))
    after = {"counts": _counts(), "material": _nodes(tree), "group": _nodes(group)}
    return {"library": library, "refusals": refusals, "operator": sorted(result), "reports": reports,
            "before": before, "after": after, "linked": tree.library is not None,
            "local_copies": _local_copies(library, scene)}


def _local_copies(library: str, scene) -> dict:
    """Asked for, the linked group (replace_voronoi) and material (the operator) are made
    local and converted; saved and reopened, the conversion stays; the library is as it was."""
    import hashlib

    from addon import ui
    import addon
    digest = hashlib.sha256(open(library, "rb").read()).hexdigest()
    notes, reports = [], []
    group = addon.replace_voronoi(bpy.data.node_groups["Textures"].nodes[0], notes, make_local=True)
    bpy.data.materials["Rock"].node_tree.nodes["Cells"].select = True
    result = ui.CELLULAR_NOISE_OT_replace_voronoi.execute(
        SimpleNamespace(report=lambda kind, message: reports.append([sorted(kind)[0], message]),
                        make_local=True),
        _editor_context(scene, bpy.data.materials["Rock"].node_tree))
    converted = os.path.join(os.getcwd(), "converted.blend")
    group_node_name = group.name
    bpy.ops.wm.save_as_mainfile(filepath=converted)
    bpy.ops.wm.open_mainfile(filepath=converted)
    material, group_tree = bpy.data.materials["Rock"], bpy.data.node_groups["Textures"]
    plane = next(o for o in bpy.data.objects if o.type == "MESH")
    return {"notes": notes, "operator": sorted(result), "reports": reports,
            "reopened": {"material_linked": material.library is not None,
                         "plane_uses_it": plane.data.materials[0] == material,
                         "group_linked": group_tree.library is not None,
                         "material_cells": addon.is_cellular_node(material.node_tree.nodes.get("Cells")),
                         "group_node": addon.is_cellular_node(group_tree.nodes.get(group_node_name))},
            "library_unchanged": hashlib.sha256(open(library, "rb").read()).hexdigest() == digest}


def non_shader_trees() -> dict:
    """A Voronoi Texture node in a Geometry Nodes tree and in a Compositor tree."""
    register_addon()
    setup_scene()
    out = {}
    for kind in ("GeometryNodeTree", "CompositorNodeTree"):
        tree = bpy.data.node_groups.new(kind, kind)
        node = tree.nodes.new("ShaderNodeTexVoronoi")
        before = _counts(), _nodes(tree)
        out[kind] = dict(_refusal(node), unchanged=(_counts(), _nodes(tree)) == before)
    return out


def _rock_scene():
    """setup_scene (16 px) with 'Rock': a 3D F2 Voronoi (Scale 7.5) into the emission."""
    scene, plane = setup_scene(16)
    tree, color_in = emission_material(plane, "Rock")
    voronoi = tree.nodes.new("ShaderNodeTexVoronoi")
    voronoi.feature = "F2"
    _socket(voronoi.inputs, "Scale").default_value = 7.5
    tree.links.new(_socket(voronoi.outputs, "Color"), color_in)
    return scene, voronoi


def append_reuses_group() -> dict:
    """Save a file with a converted material; into a file that has the node of its own,
    append that material: once without the import handler (the next node added merges
    the copy), once with it (merged at once). Render the appended material."""
    import addon
    from addon import diagnostics, group_builder, recognise
    register_addon()
    path = os.path.join(os.getcwd(), "converted.blend")
    scene, voronoi = _rock_scene()
    addon.replace_voronoi(voronoi)
    before = render_pixels(scene, "converted")
    bpy.ops.wm.save_as_mainfile(filepath=path)

    scene, plane = setup_scene(16)
    own, _color_in = emission_material(plane, "Own")
    addon.new_node(own)
    handler = group_builder.on_blend_import_post
    handlers = bpy.app.handlers.blend_import_post
    out = {"registered_by_addon": handler in handlers, "own": _counts()}
    while handler in handlers:
        handlers.remove(handler)
    with bpy.data.libraries.load(path, link=False) as (_source, target):
        target.materials = ["Rock"]
    out["appended_without_handler"] = _counts()
    addon.new_node(own)
    out["after_next_node"] = _counts()

    handlers.append(handler)  # as addon/handlers.py registers it
    try:
        bpy.ops.wm.append(filepath=os.path.join(path, "Material", "Rock"),
                          directory=os.path.join(path, "Material"), filename="Rock")
    finally:
        while handler in handlers:
            handlers.remove(handler)
    out["appended_with_handler"] = _counts()
    appended = bpy.data.materials["Rock.001"]
    plane.data.materials[0] = appended
    [node] = cellular_nodes(appended.node_tree)
    after = render_pixels(scene, "appended")
    cellular_trees = [t for t in bpy.data.node_groups if recognise.is_cellular_tree(t)]
    out.update(
        groups=[t.name for t in cellular_trees], texts=sorted(t.name for t in bpy.data.texts),
        group=node.node_tree.name, settings=addon.get_settings(node),
        scale=_socket(node.inputs, "Scale").default_value,
        users=sorted(n.node_tree.name for n in recognise.iter_cellular_nodes()),
        problems=[message for _level, message in diagnostics.node_problems(node)],
        compile_error=node.node_tree.get(recognise.ERROR_KEY, ""),
        std=float(before.std()), max_difference=float(np.abs(before - after).max()))
    return out
