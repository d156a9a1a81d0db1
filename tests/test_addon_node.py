"""The Cellular Noise node as scripts and artists use it: API, sockets, dropdowns,
hidden sockets, warnings, bad input, and register/unregister hygiene.

One bpy process per test (each start costs 1-2 s), so every test batches its checks.
"""
import pytest

from bpy_runner import bpy_version
from test_addon_common import run_scene

pytestmark = pytest.mark.bpy45
MENU = bpy_version() >= (5, 0)


def test_api_sockets_settings_and_hidden_sockets():
    [r] = run_scene(r'''
import addon
from addon import node_group
scene, plane = setup_scene()
tree, _ = emission_material(plane)
out = {}
node = addon.new_node(tree, dimensions='4D', feature='F2_F1', distance='MINKOWSKI', grid='ADAPTIVE')
out["type"] = node.bl_idname
out["label"] = node.label
out["inputs"] = [(s.name, s.bl_idname) for s in node.inputs]
out["outputs"] = [s.name for s in node.outputs]
out["settings_4d"] = addon.get_settings(node)
out["hidden_4d"] = sorted(s.name for s in node.inputs if s.hide)
addon.set_settings(node, dimensions='2D', feature='F2-F1', distance='EUCLIDEAN', grid='UNIFORM')
out["settings_2d"] = addon.get_settings(node)
out["hidden_2d"] = sorted(s.name for s in node.inputs if s.hide)
out["hidden_outputs_2d"] = sorted(s.name for s in node.outputs if s.hide)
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
out["errors"] = errors
out["unchanged_after_errors"] = addon.get_settings(node) == out["settings_2d"]
second = addon.new_node(tree, distance='chebyshev', hash='MCG', traversal='WORLEY')
out["shared_tree"] = second.node_tree == node.node_tree
out["second"] = addon.get_settings(second)
out["first_kept"] = addon.get_settings(node) == out["settings_2d"]
out["script_mode"] = node_group.script_node(node.node_tree).mode
out["text_is_shipped"] = node_group.script_node(node.node_tree).script.as_string().strip() == \
    node_group.shader_source.shader_text().strip()
out["version"] = node.node_tree[node_group.VERSION_KEY]
# Sidebar dropdowns (4.5's only dropdowns) write the same sockets.
register_addon()
second.cellular_noise_grid = 'ADAPTIVE'
out["dropdown_grid"] = addon.get_settings(second)["grid"]
out["dropdown_hidden"] = sorted(s.name for s in second.inputs if s.hide)
# An edit through the socket itself (as on the node) is picked up by the depsgraph handler.
socket = next(s for s in second.inputs if s.name == 'Dimensions')
socket.default_value = '4D' if socket.type == 'MENU' else 4
bpy.context.view_layer.update()
out["handler_shows_w"] = not next(s for s in second.inputs if s.name == 'W').hide

# What the shader editor draws, through a layout that records the calls (no GUI here).
from types import SimpleNamespace
from addon import ui
class Layout:
    def __init__(self, log): self.log, self.alert = log, False
    def row(self, **_): return Layout(self.log)
    box = column = row
    def label(self, text="", icon="NONE"): self.log.append(("label", text, icon, self.alert))
    def operator(self, idname, text="", icon="NONE"): self.log.append(("operator", idname, text, self.alert))
    def prop(self, data, name, **_): self.log.append(("prop", name, getattr(data, name)))
def drawn(draw, scene_fix=None):
    log = []
    draw(SimpleNamespace(layout=Layout(log)), context)
    return log
space = SimpleNamespace(type='NODE_EDITOR', tree_type='ShaderNodeTree', edit_tree=tree, cursor_location=(40.0, 80.0))
context = SimpleNamespace(space_data=space, scene=scene, preferences=bpy.context.preferences)
tree.nodes.active = second
scene.cycles.shading_system = False
out["header_no_osl"] = drawn(ui.draw_header_warning)
out["panel_no_osl"] = drawn(ui.CELLULAR_NOISE_PT_node.draw)
scene.cycles.shading_system = True
out["header_ok"] = drawn(ui.draw_header_warning)
out["panel_ok"] = drawn(ui.CELLULAR_NOISE_PT_node.draw)
reports = []
count = len(tree.nodes)
ui.CELLULAR_NOISE_OT_add_node.execute(SimpleNamespace(report=lambda kind, msg: reports.append(msg)), context)
out["add_operator"] = [len(tree.nodes) - count, tuple(tree.nodes.active.location), tree.nodes.active.label, reports]
report(out)
''')
    names = [name for name, _ in r["inputs"]]
    assert r["type"] == "ShaderNodeGroup" and r["label"] == "Cellular Noise"
    assert names == ["Dimensions", "Feature", "Distance", "Grid", "Vector", "W", "Scale", "Randomness",
                     "Exponent", "Seed", "Max Depth", "Split Probability", "Density Gradient",
                     "Density Offset", "Hash", "Traversal"]
    menu_type = "NodeSocketMenu" if MENU else "NodeSocketInt"
    assert {t for name, t in r["inputs"] if name in ("Dimensions", "Feature", "Hash")} == {menu_type}
    assert r["outputs"] == ["Distance", "Color", "Position", "W", "Random"]
    assert r["settings_4d"] == dict(dimensions="4D", feature="F2_F1", distance="MINKOWSKI", grid="ADAPTIVE",
                                    hash="PCG", traversal="OPTIMAL")
    assert r["hidden_4d"] == []
    assert r["settings_2d"]["dimensions"] == "2D" and r["settings_2d"]["feature"] == "F2_F1"
    assert r["hidden_2d"] == ["Density Gradient", "Density Offset", "Exponent", "Max Depth",
                              "Split Probability", "W"]
    assert r["hidden_outputs_2d"] == ["W"]
    assert len(r["errors"]) == 5 and "'F1'" in r["errors"][0] and "colour" in r["errors"][2]
    assert all("needs a shader node tree" in e for e in r["errors"][3:])
    assert r["unchanged_after_errors"]
    assert r["shared_tree"] and r["first_kept"]
    assert r["second"]["distance"] == "CHEBYCHEV" and r["second"]["hash"] == "MCG"
    assert r["second"]["traversal"] == "WORLEY"
    assert r["script_mode"] == "INTERNAL" and r["text_is_shipped"] and r["version"] == "1.0.0"
    assert r["dropdown_grid"] == "ADAPTIVE"
    assert "Max Depth" not in r["dropdown_hidden"] and "W" in r["dropdown_hidden"]
    assert r["handler_shows_w"]

    assert r["header_no_osl"] == [["operator", "scene.cellular_noise_enable_osl",
                                   "Cellular Noise needs Cycles OSL", True]]
    assert ["label", "Cycles' Open Shading Language is off: Cellular Noise renders black", "ERROR", True] \
        in r["panel_no_osl"]
    assert ["operator", "scene.cellular_noise_enable_osl", "", False] in r["panel_no_osl"]
    assert r["header_ok"] == []
    dropdowns = [entry for entry in r["panel_ok"] if entry[0] == "prop"]
    assert dropdowns == [["prop", "cellular_noise_dimensions", "4D"], ["prop", "cellular_noise_feature", "F1"],
                         ["prop", "cellular_noise_distance", "CHEBYCHEV"], ["prop", "cellular_noise_grid", "ADAPTIVE"],
                         ["prop", "cellular_noise_hash", "MCG"], ["prop", "cellular_noise_traversal", "WORLEY"]]
    assert not any(entry[0] == "operator" and "enable_osl" in entry[1] for entry in r["panel_ok"])
    assert r["add_operator"] == [1, [40.0, 80.0], "Cellular Noise", []]


def test_register_unregister_three_times_leaves_nothing():
    [r] = run_scene(r'''
import addon
def snapshot():
    handlers = [f.__module__ for name in ('load_post', 'render_pre', 'depsgraph_update_post')
                for f in getattr(bpy.app.handlers, name)]
    menu = [f.__module__ for f in bpy.types.NODE_MT_category_shader_texture._dyn_ui_initialize()]
    header = [f.__module__ for f in bpy.types.NODE_HT_header._dyn_ui_initialize()]
    return {"handlers": sum(m.startswith('addon') for m in handlers),
            "menu": sum(m.startswith('addon') for m in menu),
            "header": sum(m.startswith('addon') for m in header),
            "operators": [hasattr(bpy.types, n) for n in ('NODE_OT_cellular_noise_add', 'NODE_PT_cellular_noise')],
            "dropdown": hasattr(bpy.types.ShaderNodeGroup, 'cellular_noise_feature')}
out = {"before": snapshot(), "registered": [], "after": []}
for _ in range(3):
    addon.register()
    out["registered"].append(snapshot())
    addon.unregister()
    out["after"].append(snapshot())
report(out)
''')
    empty = {"handlers": 0, "menu": 0, "header": 0, "operators": [False, False], "dropdown": False}
    assert r["before"] == empty
    assert r["after"] == [empty] * 3
    assert r["registered"] == [{"handlers": 3, "menu": 1, "header": 1, "operators": [True, True],
                                "dropdown": True}] * 3


def test_generated_coordinates_warnings_and_bad_input():
    [r] = run_scene(r'''
import addon, contextlib, io
from addon import diagnostics, node_group
scene, plane = setup_scene()
register_addon()
tree, color_in = emission_material(plane)
node = addon.new_node(tree)
tree.links.new(node.outputs['Color'], color_in)
out = {"unconnected": render_pixels(scene, "unconnected")}
coords = tree.nodes.new('ShaderNodeTexCoord')
link = tree.links.new(coords.outputs['Generated'], node.inputs['Vector'])
out["generated"] = render_pixels(scene, "generated")
tree.links.remove(link)
link = tree.links.new(coords.outputs['Object'], node.inputs['Vector'])
out["object"] = render_pixels(scene, "object")
tree.links.remove(link)
# The same shader as a bare Script node fed Object coordinates: the group passes a linked
# Vector through unchanged.
bare = tree.nodes.new('ShaderNodeScript')
bare.mode = 'INTERNAL'
bare.script = node_group.script_node(node.node_tree).script
tree.links.new(coords.outputs['Object'], bare.inputs['Vector'])
tree.links.new(bare.outputs['Color'], color_in)
out["bare_object"] = render_pixels(scene, "bare_object")
tree.nodes.remove(bare)
tree.links.new(node.outputs['Color'], color_in)
res = {"same_as_generated": bool(np.array_equal(out["unconnected"], out["generated"])),
       "differs_from_object": bool(np.abs(out["unconnected"] - out["object"]).max() > 0.05),
       "linked_passes_through": bool(np.array_equal(out["object"], out["bare_object"])),
       "stats": stats(out["unconnected"])}

# Wrong socket types: a shader output into Vector, a colour into Scale (converted, fine).
bsdf = tree.nodes.new('ShaderNodeBsdfDiffuse')
tree.links.new(bsdf.outputs[0], node.inputs['Vector'])
rgb = tree.nodes.new('ShaderNodeRGB')
tree.links.new(rgb.outputs[0], node.inputs['Seed'])
res["wrong_link_problems"] = [m for _, m in diagnostics.node_problems(node)]
res["wrong_link_render"] = stats(render_pixels(scene, "wrong"))
res["links_kept"] = sorted((l.from_node.bl_idname, l.to_socket.name) for l in tree.links if l.to_node == node)
for l in list(tree.links):
    if l.from_node in (bsdf, rgb):
        tree.links.remove(l)

# Scale 0: flat but finite, with a warning.
node.inputs['Scale'].default_value = 0.0
res["scale0_problems"] = [m for _, m in diagnostics.node_problems(node)]
res["scale0_render"] = stats(render_pixels(scene, "scale0"))
node.inputs['Scale'].default_value = 5.0

# Scenes that cannot run OSL: warnings, a render log, and the one-click fix.
logs = {}
# (Workbench stands for every engine but Cycles: EEVEE starts slowly without a GPU.)
for label, change in (("workbench", lambda: setattr(scene.render, 'engine', 'BLENDER_WORKBENCH')),
                      ("osl_off", lambda: setattr(scene.cycles, 'shading_system', False))):
    scene.render.engine = 'CYCLES'; scene.cycles.shading_system = True
    change()
    problems = [m for _, m in diagnostics.scene_problems(scene)]
    captured = io.StringIO()
    with contextlib.redirect_stderr(captured):
        scene.render.filepath = os.path.join(os.getcwd(), label)
        bpy.ops.render.render()
    result = bpy.ops.scene.cellular_noise_enable_osl()
    logs[label] = {"problems": problems, "log": captured.getvalue(), "fix": list(result),
                   "after_fix": diagnostics.scene_problems(scene),
                   "engine": scene.render.engine, "osl": scene.cycles.shading_system}
res["scenes"] = logs
# GPU back ends: OptiX runs OSL, CUDA does not (the fix picks the CPU).
cycles_prefs = bpy.context.preferences.addons["cycles"].preferences
scene.cycles.device = 'GPU'
gpu = {}
for backend in ("OPTIX", "CUDA"):
    cycles_prefs.compute_device_type = backend
    gpu[backend] = [m for _, m in diagnostics.scene_problems(scene)]
bpy.ops.scene.cellular_noise_enable_osl()
gpu["device_after_fix"] = scene.cycles.device
cycles_prefs.compute_device_type = 'NONE'
res["gpu"] = gpu

# An edited Text that does not compile: the compiler's message reaches the operator
# report and the node's warnings; Restore Shader brings the shipped one back.
text = node_group.script_node(node.node_tree).script
text.from_string(text.as_string().replace("shader cellular_noise(", "shader cellular_noise(\n    flaot Broken = 1.0,", 1))
res["edited_problems"] = [m for _, m in diagnostics.node_problems(node)]
try:
    bpy.ops.node.cellular_noise_recompile(group=node.node_tree.name)
    res["recompile_raised"] = None
except RuntimeError as error:  # operators that report ERROR raise in background mode
    res["recompile_raised"] = str(error)
res["broken_problems"] = [m for _, m in diagnostics.node_problems(node)]
text.from_string("#pragma once\n" + text.as_string())
res["pragma"] = node_group.recompile_tree(node.node_tree)
bpy.ops.node.cellular_noise_restore_shader(group=node.node_tree.name)
res["restored_problems"] = diagnostics.node_problems(node)
res["restored_link"] = node.outputs['Color'].is_linked
res["restored_same"] = bool(np.array_equal(render_pixels(scene, "restored"), out["unconnected"]))
# A shipped shader that does not compile: new_node raises with the message, node kept.
broken = os.path.join(os.getcwd(), "broken.osl")
with open(broken, "w") as f:
    f.write("shader cellular_noise(output float Distance = 0) { Distance = undefined_thing; }\n")
os.environ["CELLULAR_NOISE_OSL"] = broken
node.node_tree[node_group.VERSION_KEY] = "0.1.0"   # not reusable: a new group is built
try:
    addon.new_node(tree)
    res["new_node_error"] = None
except addon.ShaderCompileError as error:
    res["new_node_error"] = error.message
    res["new_node_error_node"] = error.node.bl_idname
report(res)
''')
    assert r["same_as_generated"], "an unconnected Vector must mean generated coordinates"
    assert r["differs_from_object"] and r["linked_passes_through"]
    assert r["stats"]["std"] > 0.01 and r["stats"]["finite"]

    assert any("'Vector' is linked from a Shader" in m for m in r["wrong_link_problems"])
    assert not any("'Seed'" in m for m in r["wrong_link_problems"])  # colour -> int converts
    assert r["wrong_link_render"]["finite"]
    assert r["links_kept"] == [["ShaderNodeBsdfDiffuse", "Vector"], ["ShaderNodeRGB", "Seed"]]

    assert any("Scale is 0" in m for m in r["scale0_problems"])
    assert r["scale0_render"]["finite"]

    workbench, osl_off = r["scenes"]["workbench"], r["scenes"]["osl_off"]
    assert "Render engine is Workbench" in workbench["problems"][0]
    assert "Cellular Noise:" in workbench["log"] and "only Cycles" in workbench["log"]
    assert "Open Shading Language is off" in osl_off["problems"][0]
    assert "Open Shading Language is off" in osl_off["log"]
    for fixed in (workbench, osl_off):
        assert fixed["fix"] == ["FINISHED"] and fixed["after_fix"] == []
        assert fixed["engine"] == "CYCLES" and fixed["osl"]

    assert r["gpu"]["OPTIX"] == []
    assert r["gpu"]["CUDA"] == ["GPU rendering with CUDA: OSL runs only on the CPU and with OptiX; "
                                "Cellular Noise renders black"]
    assert r["gpu"]["device_after_fix"] == "CPU"

    assert any("was edited" in m for m in r["edited_problems"])
    assert r["recompile_raised"] and "flaot" in r["recompile_raised"] or "syntax" in r["recompile_raised"]
    assert "cellular_noise.osl:" in r["recompile_raised"]   # names the Text, not a temp file
    assert any("failed to compile" in m for m in r["broken_problems"])
    assert r["pragma"][0] is False and "pragma once" in r["pragma"][1]
    assert r["restored_problems"] == [] and r["restored_link"] and r["restored_same"]
    assert r["new_node_error"] and "undefined_thing" in r["new_node_error"]
    assert r["new_node_error_node"] == "ShaderNodeGroup"
