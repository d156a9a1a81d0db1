"""bpy side of tests/test_addon_node.py: the node as scripts and artists use it."""
from __future__ import annotations

import contextlib
import io
import os
from types import SimpleNamespace

import bpy
import numpy as np

import addon
from addon import diagnostics, recognise, shader_source, ui

from .common import (cellular_scene, emission_material, messages, register_addon, render_pixels,
                     setup_scene, stats)


def _hidden(sockets) -> list[str]:
    return sorted(s.name for s in sockets if s.hide)


def new_node_sockets() -> dict:
    scene, plane = setup_scene()
    tree, _ = emission_material(plane)
    node = addon.new_node(tree, dimensions='4D', feature='F2_F1', distance='MINKOWSKI', grid='ADAPTIVE')
    return {"type": node.bl_idname, "label": node.label,
            "inputs": [(s.name, s.bl_idname) for s in node.inputs],
            "outputs": [s.name for s in node.outputs]}


def settings_round_trip() -> dict:
    _scene, tree, node, _ = cellular_scene(dimensions='4D', feature='F2_F1', distance='MINKOWSKI',
                                           grid='ADAPTIVE')
    out = {"4d": addon.get_settings(node), "hidden_4d": _hidden(node.inputs)}
    addon.set_settings(node, dimensions='2D', feature='F2-F1', distance='EUCLIDEAN', grid='UNIFORM')
    out.update({"2d": addon.get_settings(node), "hidden_2d": _hidden(node.inputs),
                "hidden_outputs_2d": _hidden(node.outputs)})
    addon.set_settings(node, dimensions='1D')
    out["hidden_1d"] = _hidden(node.inputs)
    addon.set_settings(node, dimensions='3D', feature='N_SPHERE_RADIUS', distance='MINKOWSKI')
    out.update({"hidden_radius": _hidden(node.inputs), "hidden_outputs_radius": _hidden(node.outputs)})
    addon.set_settings(node, feature='SMOOTH_F1')
    out["hidden_smooth"] = _hidden(node.inputs)
    out["normalize_type"] = next(s for s in node.inputs if s.name == 'Normalize').bl_idname
    return out


def bad_settings() -> dict:
    _scene, tree, node, _ = cellular_scene()
    before = addon.get_settings(node)
    errors = []
    for bad in (dict(feature='F5'), dict(distance='HAMMING'), dict(colour='RED')):
        try:
            addon.set_settings(node, **bad)
        except (ValueError, TypeError) as error:
            errors.append(str(error))
    for bad_tree in (bpy.data.materials[0], bpy.data.node_groups.new("Geo", "GeometryNodeTree")):
        try:
            addon.new_node(bad_tree)
        except TypeError as error:
            errors.append(str(error))
    return {"errors": errors, "unchanged": addon.get_settings(node) == before}


def two_nodes() -> dict:
    _scene, tree, first, _ = cellular_scene(dimensions='2D')
    second = addon.new_node(tree, distance='chebyshev', hash='MCG', traversal='WORLEY')
    script = recognise.script_node(first.node_tree)
    return {"shared_tree": second.node_tree == first.node_tree,
            "first": addon.get_settings(first), "second": addon.get_settings(second),
            "script_mode": script.mode,
            "text_is_shipped": script.script.as_string().strip() == shader_source.shader_text().strip(),
            "version": first.node_tree[recognise.VERSION_KEY]}


def sidebar_dropdown() -> dict:
    register_addon()
    _scene, tree, node, _ = cellular_scene()
    node.cellular_noise_grid = 'ADAPTIVE'
    out = {"grid": addon.get_settings(node)["grid"], "hidden": _hidden(node.inputs)}
    # The highest codes (N-Sphere Radius 7, Blender 4 hash 4) reach the socket too (4.5: Int).
    node.cellular_noise_feature, node.cellular_noise_hash = 'N_SPHERE_RADIUS', 'BLENDER_4'
    out.update({"radius": addon.get_settings(node), "hidden_radius": _hidden(node.inputs),
                "feature_socket": next(s for s in node.inputs if s.name == 'Feature').default_value})
    return out


def socket_edit() -> dict:
    """An edit through the socket itself (as on the node) reaches the depsgraph handler."""
    register_addon()
    _scene, tree, node, _ = cellular_scene()
    socket = next(s for s in node.inputs if s.name == 'Dimensions')
    w_hidden_before = next(s for s in node.inputs if s.name == 'W').hide
    socket.default_value = '4D' if socket.type == 'MENU' else 4
    bpy.context.view_layer.update()
    return {"w_hidden_before": w_hidden_before,
            "w_hidden_after": next(s for s in node.inputs if s.name == 'W').hide}


class _Layout:
    """Records what a draw function asks the UI layout for (there is no GUI here)."""

    def __init__(self, log):
        self.log, self.alert = log, False

    def row(self, **_):
        return _Layout(self.log)

    box = column = row

    def label(self, text="", icon="NONE"):
        self.log.append(("label", text, icon, self.alert))

    def operator(self, idname, text="", icon="NONE"):
        self.log.append(("operator", idname, text, self.alert))

    def prop(self, data, name, **_):
        self.log.append(("prop", name, getattr(data, name)))


def _editor_context(scene, tree):
    space = SimpleNamespace(type='NODE_EDITOR', tree_type='ShaderNodeTree', edit_tree=tree,
                            cursor_location=(40.0, 80.0))
    return SimpleNamespace(space_data=space, scene=scene, preferences=bpy.context.preferences)


def _drawn(draw, context) -> list:
    log = []
    draw(SimpleNamespace(layout=_Layout(log)), context)
    return log


def editor_drawing() -> dict:
    register_addon()
    scene, tree, node, _ = cellular_scene(dimensions='4D', distance='CHEBYCHEV', grid='ADAPTIVE',
                                          hash='MCG', traversal='WORLEY')
    tree.nodes.active = node
    context = _editor_context(scene, tree)
    scene.cycles.shading_system = False
    out = {"header_no_osl": _drawn(ui.draw_header_warning, context),
           "panel_no_osl": _drawn(ui.CELLULAR_NOISE_PT_node.draw, context)}
    scene.cycles.shading_system = True
    out.update({"header_ok": _drawn(ui.draw_header_warning, context),
                "panel_ok": _drawn(ui.CELLULAR_NOISE_PT_node.draw, context)})
    addon.set_settings(node, dimensions='1D')
    out["panel_1d"] = _drawn(ui.CELLULAR_NOISE_PT_node.draw, context)
    out["feature_items"] = [item.identifier for item in
                            node.bl_rna.properties['cellular_noise_feature'].enum_items]
    return out


def add_operator() -> dict:
    register_addon()
    scene, plane = setup_scene()
    tree, _ = emission_material(plane)
    reports = []
    count = len(tree.nodes)
    ui.CELLULAR_NOISE_OT_add_node.execute(SimpleNamespace(report=lambda kind, msg: reports.append(msg)),
                                          _editor_context(scene, tree))
    active = tree.nodes.active
    return {"added": len(tree.nodes) - count, "location": list(active.location), "label": active.label,
            "reports": reports, "hash": addon.get_settings(active)["hash"]}


def new_node_patterns() -> dict:
    """The hash of a new node: by default, asked for, and of the group added as a plain
    group node (Add > Group), which takes the interface's defaults."""
    scene, plane = setup_scene()
    tree, _ = emission_material(plane)
    default = addon.new_node(tree)
    asked = addon.new_node(tree, hash="PCG")
    plain = tree.nodes.new("ShaderNodeGroup")
    plain.node_tree = default.node_tree
    return {"default": addon.get_settings(default)["hash"], "asked": addon.get_settings(asked)["hash"],
            "plain_group": addon.get_settings(plain)["hash"],
            "replace_voronoi": addon.get_settings(addon.replace_voronoi(
                tree.nodes.new("ShaderNodeTexVoronoi")))["hash"]}


def register_unregister_three_times() -> dict:
    if addon.is_registered():  # by an earlier function of this process
        addon.unregister()

    def snapshot():
        handlers = [f.__module__ for name in ('load_post', 'render_pre', 'depsgraph_update_post')
                    for f in getattr(bpy.app.handlers, name)]
        menu = [f.__module__ for m in ('NODE_MT_category_shader_texture', 'NODE_MT_node', 'NODE_MT_context_menu')
                for f in getattr(bpy.types, m)._dyn_ui_initialize()]
        header = [f.__module__ for f in bpy.types.NODE_HT_header._dyn_ui_initialize()]
        return {"handlers": sum(m.startswith('addon') for m in handlers),
                "menu": sum(m.startswith('addon') for m in menu),
                "header": sum(m.startswith('addon') for m in header),
                "operators": [hasattr(bpy.types, n) for n in ('NODE_OT_cellular_noise_add', 'NODE_PT_cellular_noise',
                                                              'NODE_OT_cellular_noise_replace_voronoi')],
                "dropdown": hasattr(bpy.types.ShaderNodeGroup, 'cellular_noise_feature')}
    out = {"before": snapshot(), "registered": [], "after": []}
    for _ in range(3):
        addon.register()
        out["registered"].append(snapshot())
        addon.unregister()
        out["after"].append(snapshot())
    return out


def coordinates() -> dict:
    """Renders with the Vector unlinked, linked to Generated and to Object coordinates,
    and of the bare shader (a Script node, no group) fed Object coordinates."""
    scene, tree, node, color_in = cellular_scene()
    pixels = {"unlinked": render_pixels(scene, "unlinked")}
    coords = tree.nodes.new('ShaderNodeTexCoord')
    for name in ("Generated", "Object"):
        link = tree.links.new(coords.outputs[name], node.inputs['Vector'])
        pixels[name] = render_pixels(scene, name)
        tree.links.remove(link)
    bare = tree.nodes.new('ShaderNodeScript')
    bare.mode = 'INTERNAL'
    bare.script = recognise.script_node(node.node_tree).script
    tree.links.new(coords.outputs['Object'], bare.inputs['Vector'])
    tree.links.new(bare.outputs['Color'], color_in)
    pixels["bare_object"] = render_pixels(scene, "bare_object")
    return {"same_as_generated": bool(np.array_equal(pixels["unlinked"], pixels["Generated"])),
            "differs_from_object": bool(np.abs(pixels["unlinked"] - pixels["Object"]).max() > 0.05),
            "linked_passes_through": bool(np.array_equal(pixels["Object"], pixels["bare_object"])),
            "stats": stats(pixels["unlinked"])}


def wrong_socket_types() -> dict:
    """A shader output into Vector (cannot drive it), a colour into Seed (converted)."""
    scene, tree, node, _ = cellular_scene()
    bsdf = tree.nodes.new('ShaderNodeBsdfDiffuse')
    tree.links.new(bsdf.outputs[0], node.inputs['Vector'])
    rgb = tree.nodes.new('ShaderNodeRGB')
    tree.links.new(rgb.outputs[0], node.inputs['Seed'])
    return {"problems": messages(diagnostics.node_problems(node)),
            "render": stats(render_pixels(scene, "wrong")),
            "links_kept": sorted((l.from_node.bl_idname, l.to_socket.name) for l in tree.links if l.to_node == node)}


def scale_zero() -> dict:
    scene, tree, node, _ = cellular_scene()
    node.inputs['Scale'].default_value = 0.0
    return {"problems": messages(diagnostics.node_problems(node)), "render": stats(render_pixels(scene, "scale0"))}


def workbench_scene() -> dict:
    """Workbench stands for every engine but Cycles (EEVEE starts slowly without a GPU)."""
    return _scene_without_osl("workbench", lambda scene: setattr(scene.render, "engine", "BLENDER_WORKBENCH"))


def osl_off_scene() -> dict:
    return _scene_without_osl("osl_off", lambda scene: setattr(scene.cycles, "shading_system", False))


def _scene_without_osl(change: str, make) -> dict:
    """The warnings, the render log and the one-click fix."""
    register_addon()
    scene, *_ = cellular_scene()
    make(scene)
    problems = messages(diagnostics.scene_problems(scene))
    log = io.StringIO()
    with contextlib.redirect_stderr(log):
        scene.render.filepath = os.path.join(os.getcwd(), change)
        bpy.ops.render.render()
    fix = bpy.ops.scene.cellular_noise_enable_osl()
    return {"problems": problems, "log": log.getvalue(), "fix": list(fix),
            "after_fix": diagnostics.scene_problems(scene),
            "engine": scene.render.engine, "osl": scene.cycles.shading_system}


def gpu_backends() -> dict:
    register_addon()
    scene, *_ = cellular_scene()
    cycles_prefs = bpy.context.preferences.addons["cycles"].preferences
    scene.cycles.device = 'GPU'
    out = {}
    for backend in ("OPTIX", "CUDA"):
        cycles_prefs.compute_device_type = backend
        out[backend] = messages(diagnostics.scene_problems(scene))
    bpy.ops.scene.cellular_noise_enable_osl()
    out["device_after_fix"] = scene.cycles.device
    cycles_prefs.compute_device_type = 'NONE'
    return out


def _break_text(node):
    text = recognise.script_node(node.node_tree).script
    text.from_string(text.as_string().replace("shader cellular_noise(", "shader cellular_noise(\n"
                                              "    flaot Broken = 1.0,", 1))
    return text


def edited_text_that_fails() -> dict:
    register_addon()
    _scene, tree, node, _ = cellular_scene()
    _break_text(node)
    out = {"edited_problems": messages(diagnostics.node_problems(node))}
    try:
        bpy.ops.node.cellular_noise_recompile(group=node.node_tree.name)
        out["recompile_raised"] = None
    except RuntimeError as error:  # operators that report ERROR raise in background mode
        out["recompile_raised"] = str(error)
    out["broken_problems"] = messages(diagnostics.node_problems(node))
    return out


def pragma_once_text() -> dict:
    from addon import group_builder
    _scene, tree, node, _ = cellular_scene()
    text = recognise.script_node(node.node_tree).script
    text.from_string("#pragma once\n" + text.as_string())
    return {"problems": messages(diagnostics.node_problems(node)),
            "recompile": list(group_builder.recompile_tree(node.node_tree))}


def restore_shader() -> dict:
    """Restore Shader after an edit that failed to compile (the group's links are gone)."""
    from addon import group_builder
    register_addon()
    scene, tree, node, _ = cellular_scene()
    before = render_pixels(scene, "before")
    _break_text(node)
    failed = group_builder.recompile_tree(node.node_tree)[0] is False
    bpy.ops.node.cellular_noise_restore_shader(group=node.node_tree.name)
    return {"edit_failed": failed, "problems": diagnostics.node_problems(node),
            "color_linked": node.outputs['Color'].is_linked,
            "same": bool(np.array_equal(render_pixels(scene, "restored"), before))}


def broken_shipped_shader() -> dict:
    """A shipped shader that does not compile: new_node raises with the message, node kept."""
    scene, plane = setup_scene()
    tree, _ = emission_material(plane)
    broken = os.path.join(os.getcwd(), "broken.osl")
    with open(broken, "w") as f:
        f.write("shader cellular_noise(output float Distance = 0) { Distance = undefined_thing; }\n")
    os.environ[shader_source.SHADER_ENV] = broken
    try:
        addon.new_node(tree)
    except addon.ShaderCompileError as error:
        return {"message": error.message, "node": error.node.bl_idname,
                "in_tree": error.node.name in tree.nodes}
    finally:
        del os.environ[shader_source.SHADER_ENV]
    return {"message": None}
