"""bpy side of tests/test_replace_voronoi.py: a Voronoi Texture replaced by Cellular Noise."""
from __future__ import annotations

from types import SimpleNamespace

import bpy
import numpy as np

from .common import emission_material, register_addon, render_pixels, setup_scene

# What the test material's Voronoi carries (none of it Voronoi's default).
SETTINGS = dict(voronoi_dimensions="2D", feature="F1", distance="CHEBYCHEV", normalize=True)
VALUES = {"Scale": 6.5, "Detail": 0.0, "Roughness": 0.7, "Lacunarity": 3.0, "Smoothness": 0.4,
          "Exponent": 0.25, "Randomness": 0.8}
LABEL, NAME, LOCATION, WIDTH = "Cells", "My Voronoi", (-320.0, 140.0), 190.0
KEYS = ((1, 0.8), (20, 1.0))      # Randomness keyframes (frame, value)
DRIVER = ("6.5 * 1", 6.5)          # Scale driver: simple expression and its value


def _socket(sockets, name):
    return next(s for s in sockets if s.name == name)


def _voronoi_material(scene, plane):
    """The emission shows Voronoi's Color times its Distance; Vector from Object
    coordinates, W from a Value node; a frame around the Voronoi; keyframes on Randomness
    and a driver on Scale."""
    tree, color_in = emission_material(plane)
    emission = color_in.node
    voronoi = tree.nodes.new("ShaderNodeTexVoronoi")
    voronoi.name, voronoi.label, voronoi.width = NAME, LABEL, WIDTH
    for key, value in SETTINGS.items():
        setattr(voronoi, key, value)
    for key, value in VALUES.items():
        _socket(voronoi.inputs, key).default_value = value
    frame = tree.nodes.new("NodeFrame")
    frame.name = "Cells Frame"
    voronoi.parent = frame
    voronoi.location = LOCATION
    coords = tree.nodes.new("ShaderNodeTexCoord")
    tree.links.new(coords.outputs["Object"], _socket(voronoi.inputs, "Vector"))
    value = tree.nodes.new("ShaderNodeValue")
    value.outputs[0].default_value = 0.3
    tree.links.new(value.outputs[0], _socket(voronoi.inputs, "W")).is_muted = True  # stays muted
    tree.links.new(_socket(voronoi.outputs, "Color"), color_in)
    tree.links.new(_socket(voronoi.outputs, "Distance"), emission.inputs["Strength"])
    randomness = _socket(voronoi.inputs, "Randomness")
    for frame_number, key_value in KEYS:
        randomness.default_value = key_value
        randomness.keyframe_insert("default_value", frame=frame_number)
    curve = _socket(voronoi.inputs, "Scale").driver_add("default_value")
    curve.driver.type = "SCRIPTED"
    curve.driver.expression = DRIVER[0]
    voronoi.keyframe_insert("normalize", frame=1)   # moves to our Normalize socket
    voronoi.keyframe_insert("distance", frame=1)    # a dropdown: dropped, reported
    # A driver elsewhere that reads the Voronoi's Scale (the Value node's W: 0.3 + 0*Scale).
    reader = value.outputs[0].driver_add("default_value")
    reader.driver.type = "SCRIPTED"
    variable = reader.driver.variables.new()
    variable.name, variable.type = "scale", "SINGLE_PROP"
    variable.targets[0].id_type = "MATERIAL"
    variable.targets[0].id = plane.data.materials[0]
    variable.targets[0].data_path = "node_tree." + _socket(voronoi.inputs, "Scale").path_from_id("default_value")
    reader.driver.expression = "0.3 + 0 * scale"
    scene.frame_set(1)
    return tree, voronoi


def _editor_context(scene, tree):
    space = SimpleNamespace(type="NODE_EDITOR", tree_type="ShaderNodeTree", edit_tree=tree)
    return SimpleNamespace(space_data=space, scene=scene)


def _anim_paths(tree) -> dict:
    from addon import voronoi_replace
    anim = tree.animation_data
    fcurves = voronoi_replace._channelbag_fcurves(anim)
    return {"keyframes": sorted(c.data_path for c in fcurves),
            "drivers": sorted(c.data_path for c in anim.drivers)}


def _link_names(tree, node) -> dict:
    return {"in": sorted([link.from_node.bl_idname, link.from_socket.name, link.to_socket.name, link.is_muted]
                         for s in node.inputs for link in s.links),
            "out": sorted([link.from_socket.name, link.to_node.bl_idname, link.to_socket.name, link.is_muted]
                          for s in node.outputs for link in s.links)}


def _reader_target(tree) -> str:
    [reader] = [c for c in tree.animation_data.drivers if c.driver.variables]
    return reader.driver.variables[0].targets[0].data_path


def convert_with_operator() -> dict:
    """Render the Voronoi material, run the operator's execute on it, render again."""
    import addon
    from addon import ui
    register_addon()
    scene, plane = setup_scene(32)
    tree, voronoi = _voronoi_material(scene, plane)
    voronoi.select = True
    before_links = _link_names(tree, voronoi)
    before_paths = _anim_paths(tree)
    scene.frame_set(10)
    voronoi_randomness_at_10 = _socket(voronoi.inputs, "Randomness").default_value
    scene.frame_set(1)
    before = render_pixels(scene, "voronoi")
    context = _editor_context(scene, tree)
    polled = ui.CELLULAR_NOISE_OT_replace_voronoi.poll(context)
    reports = []
    result = ui.CELLULAR_NOISE_OT_replace_voronoi.execute(
        SimpleNamespace(report=lambda kind, message: reports.append([sorted(kind)[0], message]),
                        make_local=False), context)
    [node] = [n for n in tree.nodes if n.bl_idname == "ShaderNodeGroup"]
    scene.frame_set(10)
    randomness_at_10 = _socket(node.inputs, "Randomness").default_value
    scene.frame_set(1)
    after = render_pixels(scene, "cellular")
    from addon import diagnostics
    return {"polled": polled, "result": sorted(result), "reports": reports,
            "problems": [message for _level, message in diagnostics.node_problems(node)],
            "voronoi_left": [n.name for n in tree.nodes if n.bl_idname == "ShaderNodeTexVoronoi"],
            "is_cellular": addon.is_cellular_node(node),
            "settings": addon.get_settings(node),
            "normalize": bool(_socket(node.inputs, "Normalize").default_value),
            "values": {k: _socket(node.inputs, k).default_value for k in VALUES},
            "name": node.name, "label": node.label, "parent": node.parent.name if node.parent else None,
            "location": list(node.location), "width": node.width,
            "links_before": before_links, "links_after": _link_names(tree, node),
            "paths_before": before_paths, "paths_after": _anim_paths(tree),
            "socket_paths": {k: _socket(node.inputs, k).path_from_id("default_value")
                             for k in ("Randomness", "Scale", "Normalize", "W")},
            "reader_target": _reader_target(tree),
            "randomness_at_10": randomness_at_10,
            "voronoi_randomness_at_10": voronoi_randomness_at_10,
            "scale_driven": _socket(node.inputs, "Scale").default_value,
            "pixels": {"max_difference": float(np.abs(before - after).max()),
                       "differing": int((np.abs(before - after) > 1e-4).any(axis=2).sum()),
                       "count": int(before.shape[0] * before.shape[1]),
                       "std_before": float(before.std())}}


def poll_and_menus() -> dict:
    """Poll without a selected Voronoi; the menu entries (drawn into a recorder)."""
    from addon import ui
    register_addon()
    scene, plane = setup_scene()
    tree, voronoi = _voronoi_material(scene, plane)
    context = _editor_context(scene, tree)
    voronoi.select = False
    not_selected = ui.CELLULAR_NOISE_OT_replace_voronoi.poll(context)
    voronoi.select = True
    selected = ui.CELLULAR_NOISE_OT_replace_voronoi.poll(context)
    drawn = []
    layout = SimpleNamespace(separator=lambda: None,
                             operator=lambda idname, **_: drawn.append(idname))
    for menu in ("NODE_MT_node", "NODE_MT_context_menu"):
        for draw in getattr(bpy.types, menu)._dyn_ui_initialize():
            if draw.__module__.startswith("addon"):
                draw(SimpleNamespace(layout=layout), context)
    return {"not_selected": not_selected, "selected": selected, "drawn": drawn,
            "options": sorted(ui.CELLULAR_NOISE_OT_replace_voronoi.bl_options)}


def undo_restores_voronoi() -> dict:
    """The operator through bpy.ops with an undo step pushed before, then ed.undo."""
    register_addon()
    scene, plane = setup_scene()
    tree, voronoi = _voronoi_material(scene, plane)
    voronoi.select = True
    out = {}
    try:
        bpy.ops.ed.undo_push(message="before")
        out["push"] = "ok"
    except RuntimeError as error:
        out["push"] = str(error)
    try:
        with bpy.context.temp_override(space_data=_editor_context(scene, tree).space_data):
            out["operator"] = sorted(bpy.ops.node.cellular_noise_replace_voronoi())
    except (RuntimeError, TypeError) as error:
        out["operator"] = str(error)
    try:
        out["undo"] = sorted(bpy.ops.ed.undo())
    except RuntimeError as error:
        out["undo"] = str(error)
    tree = bpy.data.materials["Cellular"].node_tree
    out["voronoi_after_undo"] = [n.name for n in tree.nodes if n.bl_idname == "ShaderNodeTexVoronoi"]
    return out


def texture_mapping() -> dict:
    """A Voronoi with a Texture Mapping (Texture type, axes swapped) and an unlinked
    Vector: the Mapping nodes the conversion inserts, fed into a plain Voronoi, render
    as the mapped Voronoi did (so this does not depend on the hashes)."""
    register_addon()
    scene, plane = setup_scene()
    tree, color_in = emission_material(plane)
    voronoi = tree.nodes.new("ShaderNodeTexVoronoi")
    mapping = voronoi.texture_mapping
    mapping.vector_type = "TEXTURE"
    mapping.translation, mapping.rotation, mapping.scale = (0.3, -0.2, 0.1), (0.4, 0.1, 0.9), (1.5, 0.6, 2.0)
    mapping.mapping_x, mapping.mapping_y, mapping.mapping_z = "Y", "X", "NONE"
    voronoi.color_mapping.brightness = 1.5
    tree.links.new(_socket(voronoi.outputs, "Color"), color_in)
    before = render_pixels(scene, "mapped")
    import addon
    changes = []
    node = addon.replace_voronoi(voronoi, changes)
    chain = _socket(node.inputs, "Vector").links[0].from_socket
    plain = tree.nodes.new("ShaderNodeTexVoronoi")
    tree.links.new(chain, _socket(plain.inputs, "Vector"))
    tree.links.new(_socket(plain.outputs, "Color"), color_in)
    after = render_pixels(scene, "chain")
    normal = tree.nodes.new("ShaderNodeTexVoronoi")
    normal.texture_mapping.vector_type = "NORMAL"
    normal.texture_mapping.scale = (2.0, 1.0, 1.0)
    count = len(tree.nodes)
    try:
        addon.replace_voronoi(normal)
        refusal = None
    except addon.VoronoiConversionError as error:
        refusal = str(error)
    return {"changes": changes, "max_difference": float(np.abs(before - after).max()),
            "std": float(before.std()), "refusal": refusal, "unchanged": len(tree.nodes) == count,
            "chain": sorted(n.bl_idname for n in tree.nodes if n.bl_idname in (
                "ShaderNodeMapping", "ShaderNodeSeparateXYZ", "ShaderNodeCombineXYZ", "ShaderNodeTexCoord"))}


def clamped_values() -> dict:
    """Values Cellular Noise uses differently are named; equal ones are not."""
    import addon
    register_addon()
    scene, plane = setup_scene()
    tree, color_in = emission_material(plane)
    voronoi = tree.nodes.new("ShaderNodeTexVoronoi")
    voronoi.distance = "MINKOWSKI"
    _socket(voronoi.inputs, "Exponent").default_value = 0.25   # we clamp to 0.5
    _socket(voronoi.inputs, "Randomness").default_value = 0.5  # the same in both
    value = tree.nodes.new("ShaderNodeValue")
    tree.links.new(value.outputs[0], _socket(voronoi.inputs, "Lacunarity"))  # Detail 0: unused
    octaves = tree.nodes.new("ShaderNodeTexVoronoi")
    for name in ("Detail", "Lacunarity", "Roughness"):  # Roughness: clamped alike
        tree.links.new(value.outputs[0], _socket(octaves.inputs, name))
    one = tree.nodes.new("ShaderNodeTexVoronoi")  # 1D: the Vector and its mapping unused
    one.voronoi_dimensions, one.feature = "1D", "DISTANCE_TO_EDGE"
    one.texture_mapping.translation = (1.0, 2.0, 3.0)
    changes = []
    node = addon.replace_voronoi(voronoi, changes)
    addon.replace_voronoi(octaves, changes)
    one_node = addon.replace_voronoi(one, changes)
    return {"changes": changes, "hash": addon.get_settings(node)["hash"],
            # unlinked stays unlinked: both nodes then take Generated coordinates
            "vector_linked": _socket(node.inputs, "Vector").is_linked,
            "one_d": addon.get_settings(one_node), "nodes": len(tree.nodes),
            "version": list(bpy.app.version[:2])}


def default_voronoi() -> dict:
    """A Voronoi Texture with Blender's defaults (3D F1 Euclidean, Vector unlinked),
    rendered before and after replace_voronoi: the simplest drop-in case, beside the
    test material's (which tells a settings problem from a hash problem)."""
    import addon
    register_addon()
    scene, plane = setup_scene(32)
    tree, color_in = emission_material(plane)
    voronoi = tree.nodes.new("ShaderNodeTexVoronoi")
    tree.links.new(_socket(voronoi.outputs, "Color"), color_in)
    tree.links.new(_socket(voronoi.outputs, "Distance"), color_in.node.inputs["Strength"])
    before = render_pixels(scene, "default_voronoi")
    changes = []
    addon.replace_voronoi(voronoi, changes)
    after = render_pixels(scene, "default_cellular")
    [node] = [n for n in tree.nodes if n.bl_idname == "ShaderNodeGroup"]
    return {"changes": changes, "max_difference": float(np.abs(before - after).max()),
            "label": node.label, "name": node.name,
            "differing": int((np.abs(before - after) > 1e-4).any(axis=2).sum()),
            "count": int(before.shape[0] * before.shape[1]), "std_before": float(before.std())}


def operator_on_a_group() -> dict:
    """The operator inside a shader node group: two selected Voronoi nodes, one refused
    (Normal texture mapping), one not selected."""
    from addon import ui
    register_addon()
    scene, _plane = setup_scene()
    group = bpy.data.node_groups.new("Textures", "ShaderNodeTree")
    nodes = [group.nodes.new("ShaderNodeTexVoronoi") for _ in range(4)]
    nodes[2].texture_mapping.vector_type = "NORMAL"
    nodes[2].texture_mapping.rotation = (0.0, 0.0, 1.0)
    for node in group.nodes:
        node.select = True
    nodes[3].select = False
    reports = []
    result = ui.CELLULAR_NOISE_OT_replace_voronoi.execute(
        SimpleNamespace(report=lambda kind, message: reports.append([sorted(kind)[0], message]),
                        make_local=False),
        _editor_context(scene, group))
    return {"result": sorted(result), "reports": reports,
            "kinds": sorted(n.bl_idname for n in group.nodes)}
