"""bpy side of tests/test_addon_files.py: saved files, with and without the add-on."""
from __future__ import annotations

import contextlib
import io
import os

import bpy
import numpy as np

from addon import diagnostics, recognise, shader_source

from .common import cellular_nodes, cellular_scene, messages, register_addon, render_pixels, stats

GROUP = "Cellular Noise"
MATERIAL = "Cellular"


def _open(path: str) -> str:
    """Open a .blend and return what the add-on logged on load."""
    log = io.StringIO()
    with contextlib.redirect_stderr(log):
        bpy.ops.wm.open_mainfile(filepath=path)
    return log.getvalue()


def _node():
    [node] = cellular_nodes(bpy.data.materials[MATERIAL].node_tree)
    return node


def _resave(folder: str, name: str, change):
    bpy.ops.wm.open_mainfile(filepath=os.path.join(folder, "farm.blend"))
    change(bpy.data.node_groups[GROUP])
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, name + ".blend"))


def _older(group):
    """As a 0.9 file might be: older version stamp, older text, no Random output yet."""
    group[recognise.VERSION_KEY] = "0.9.0"
    text = recognise.script_node(group).script
    text.from_string(text.as_string() + "\n// written by Cellular Noise 0.9\n")
    group.interface.remove(recognise.interface_socket(group, "Random", "OUTPUT"))
    group.interface.remove(recognise.interface_socket(group, "Smoothness"))  # before Smooth F1
    feature = recognise.interface_socket(group, "Feature")
    if feature.socket_type == "NodeSocketInt":  # 4.5: codes 0..4 (F1..F2-F1) only
        feature.max_value = 4


def _newer(group):
    group[recognise.VERSION_KEY] = "99.0.0"
    text = recognise.script_node(group).script
    text.from_string(text.as_string() + "\n// written by Cellular Noise 99\n")


def _missing_text(group):
    bpy.data.texts.remove(recognise.script_node(group).script)


def make_files(folder: str) -> list[str]:
    """farm.blend (F2 Manhattan, Scale 7) and its render, then older/newer/missing variants."""
    register_addon()
    scene, tree, node, _ = cellular_scene(feature='F2', distance='MANHATTAN')
    node.inputs['Scale'].default_value = 7.0
    np.save(os.path.join(folder, "reference.npy"), render_pixels(scene, "reference"))
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, "farm.blend"))
    variants = {"older": _older, "newer": _newer, "missing": _missing_text}
    for name, change in variants.items():
        _resave(folder, name, change)
    return ["farm", *variants]


def _state(group, node) -> dict:
    import addon
    script = recognise.script_node(group)
    return {"version": group[recognise.VERSION_KEY],
            "text_is_shipped": script.script is not None
            and script.script.as_string().strip() == shader_source.shader_text().strip(),
            "outputs": [s.name for s in node.outputs],
            "inputs": [s.name for s in node.inputs],
            "feature_codes": _codes(group, "Feature"),
            "settings": addon.get_settings(node),
            "scale": node.inputs["Scale"].default_value,
            "color_linked": node.outputs["Color"].is_linked,
            "problems": messages(diagnostics.node_problems(node))}


def _codes(group, name):
    """(min, max) of an Int menu socket (4.5), None for a Menu socket."""
    socket = recognise.interface_socket(group, name)
    return [socket.min_value, socket.max_value] if socket.socket_type == "NodeSocketInt" else None


def open_with_addon(folder: str, name: str) -> dict:
    """Open ``name``.blend with the add-on: its state after load, and whether it renders
    as the original did."""
    register_addon()
    log = _open(os.path.join(folder, name + ".blend"))
    state = _state(bpy.data.node_groups[GROUP], _node())
    state["log"] = log
    state["identical"] = bool(np.array_equal(render_pixels(bpy.context.scene, name),
                                             np.load(os.path.join(folder, "reference.npy"))))
    return state


def restore_newer(folder: str) -> dict:
    """Restore Shader on a file made by a newer add-on: refused, the file unchanged."""
    register_addon()
    _open(os.path.join(folder, "newer.blend"))
    group = bpy.data.node_groups[GROUP]
    try:
        bpy.ops.node.cellular_noise_restore_shader(group=group.name)
        refusal = None
    except RuntimeError as error:
        refusal = str(error)
    return {"refusal": refusal, "marker_kept": "Cellular Noise 99" in recognise.script_node(group).script.as_string(),
            "version": group[recognise.VERSION_KEY]}


def disabled_while_open(folder: str) -> dict:
    """The add-on disabled while a file uses it: the node keeps its links and renders the same."""
    addon = register_addon()
    _open(os.path.join(folder, "farm.blend"))
    addon.unregister()
    tree = bpy.data.materials[MATERIAL].node_tree
    return {"links": len(tree.links), "color_linked": _node().outputs["Color"].is_linked,
            "identical": bool(np.array_equal(render_pixels(bpy.context.scene, "disabled"),
                                             np.load(os.path.join(folder, "reference.npy")))),
            "panel_gone": not hasattr(bpy.types, "NODE_PT_cellular_noise")}


def save_for_other_version(path: str) -> list[int]:
    """A Chebychev F3 node saved by this bpy (the 4.5 side of the 4.5-to-5.x test)."""
    cellular_scene(feature='F3', distance='CHEBYCHEV')
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return list(bpy.app.version[:2])


def open_from_45(path: str) -> dict:
    import addon
    register_addon()
    _open(path)
    node = _node()
    result = {"socket_type": next(s for s in node.inputs if s.name == "Feature").bl_idname,
              "settings": addon.get_settings(node), "problems": diagnostics.node_problems(node)}
    addon.set_settings(node, distance='MINKOWSKI')
    result["exponent_shown"] = not next(s for s in node.inputs if s.name == "Exponent").hide
    bpy.ops.node.cellular_noise_restore_shader(group=node.node_tree.name)
    result["after_restore"] = addon.get_settings(node)
    result["color_linked"] = node.outputs["Color"].is_linked
    result["stats"] = stats(render_pixels(bpy.context.scene, "from45"))
    return result


def _group_parts(group) -> dict:
    script, coordinates = recognise.script_node(group), recognise.coordinates_node(group)
    return {"script_nodes": sorted(n.name for n in group.nodes if n.bl_idname == "ShaderNodeScript"),
            "script_text": script.script.name if script and script.script else None,
            "coordinates_text": coordinates.script.name if coordinates and coordinates.script else None,
            "coordinates_shipped": bool(coordinates and coordinates.script) and
            coordinates.script.as_string().rstrip() == _shipped_coordinates().rstrip(),
            "texts": sorted(t.name for t in bpy.data.texts)}


def _shipped_coordinates() -> str:
    from addon import group_builder
    return group_builder.COORDINATES_SOURCE.read_text(encoding="utf-8")


def upgrade_saved_file(path: str) -> dict:
    """Open a file saved by an earlier add-on, rebuild its group from the installed one
    (what an upgrade does: Restore Shader runs the same code), render it, and render a
    node built fresh with the same settings next to it."""
    import addon
    register_addon()
    log = _open(path)
    group = bpy.data.node_groups[GROUP]
    node = _node()
    out = {"log": log, "made_by": group[recognise.VERSION_KEY], "settings": addon.get_settings(node),
           "before": _group_parts(group), "inputs": [s.name for s in node.inputs],
           "outputs": [s.name for s in node.outputs]}
    # Choices the file's group did not have work once the file is open (then set back).
    addon.set_settings(node, dimensions='1D', feature='SMOOTH_F1')
    out["new_choices"] = addon.get_settings(node)
    out["hidden_new"] = sorted(s.name for s in node.inputs if s.hide)
    addon.set_settings(node, **out["settings"])
    bpy.ops.node.cellular_noise_restore_shader(group=group.name)
    out["after"] = _group_parts(group)
    out["problems"] = messages(diagnostics.node_problems(node))
    scene = bpy.context.scene
    upgraded = render_pixels(scene, "upgraded")
    tree = bpy.data.materials[MATERIAL].node_tree
    color_in = node.outputs["Color"].links[0].to_socket
    tree.nodes.remove(node)
    bpy.data.node_groups.remove(group)
    fresh = addon.new_node(tree, **out["settings"])
    tree.links.new(fresh.outputs["Color"], color_in)
    out["identical_to_fresh"] = bool(np.array_equal(upgraded, render_pixels(scene, "fresh")))
    out["stats"] = stats(upgraded)
    return out
