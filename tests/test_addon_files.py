"""Farm-ready files: a saved node renders identically in a fresh process without the
add-on, and opening older, newer or damaged files with the add-on does the right thing.
"""
import pytest

from test_addon_common import run_scene

pytestmark = [pytest.mark.slow]

MAKE_FILES = r'''
from addon import node_group
addon = register_addon()
scene, plane = setup_scene()
tree, color_in = emission_material(plane)
node = addon.new_node(tree, feature='F2', distance='MANHATTAN')
node.inputs['Scale'].default_value = 7.0
tree.links.new(node.outputs['Color'], color_in)
np.save(os.path.join(OUT, "reference.npy"), render_pixels(scene, "reference"))
bpy.ops.wm.save_as_mainfile(filepath=os.path.join(OUT, "farm.blend"))

def variant(name, change):
    bpy.ops.wm.open_mainfile(filepath=os.path.join(OUT, "farm.blend"))
    change(bpy.data.node_groups["Cellular Noise"])
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(OUT, name + ".blend"))

def older(group):
    # As a 0.9 file might be: older version stamp, older text, no Random output yet.
    group[node_group.VERSION_KEY] = "0.9.0"
    text = node_group.script_node(group).script
    text.from_string(text.as_string() + "\n// written by Cellular Noise 0.9\n")
    group.interface.remove(node_group._interface_socket(group, "Random", "OUTPUT"))

def newer(group):
    group[node_group.VERSION_KEY] = "99.0.0"
    text = node_group.script_node(group).script
    text.from_string(text.as_string() + "\n// written by Cellular Noise 99\n")

def missing_text(group):
    bpy.data.texts.remove(node_group.script_node(group).script)

variant("older", older)
variant("newer", newer)
variant("missing", missing_text)
report("ok")
'''

WITHOUT_ADDON = r'''
bpy.ops.wm.open_mainfile(filepath=os.path.join(OUT, "farm.blend"))
import sys
scene = bpy.context.scene
tree = bpy.data.materials["Cellular"].node_tree
node = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeGroup")
pixels = render_pixels(scene, "farm")
reference = np.load(os.path.join(OUT, "reference.npy"))
report({"addon_loaded": [m for m in sys.modules if m == "addon" or m.startswith("addon.") or "cellular_noise" in m],
        "node_types": sorted(n.bl_idname for n in tree.nodes),
        "color_linked": node.outputs["Color"].is_linked,
        "identical": bool(np.array_equal(pixels, reference)), "stats": stats(pixels)})
'''

WITH_ADDON = r'''
import contextlib, io
from addon import diagnostics, node_group
addon = register_addon()
reference = np.load(os.path.join(OUT, "reference.npy"))
shipped = node_group.shader_source.shader_text()

def open_file(name):
    log = io.StringIO()
    with contextlib.redirect_stderr(log):
        bpy.ops.wm.open_mainfile(filepath=os.path.join(OUT, name + ".blend"))
    group = bpy.data.node_groups["Cellular Noise"]
    tree = bpy.data.materials["Cellular"].node_tree
    node = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeGroup")
    script = node_group.script_node(group)
    return log.getvalue(), group, node, {
        "version": group[node_group.VERSION_KEY],
        "text_is_shipped": script.script is not None and script.script.as_string().strip() == shipped.strip(),
        "outputs": [s.name for s in node.outputs],
        "settings": addon.get_settings(node),
        "scale": node.inputs["Scale"].default_value,
        "color_linked": node.outputs["Color"].is_linked,
        "problems": [m for _, m in diagnostics.node_problems(node)],
    }

result = {}
for name in ("older", "missing"):
    log, group, node, state = open_file(name)
    state["log"] = log
    state["identical"] = bool(np.array_equal(render_pixels(bpy.context.scene, name), reference))
    result[name] = state

log, group, node, state = open_file("newer")
state["log"] = log
state["marker_kept"] = "Cellular Noise 99" in node_group.script_node(group).script.as_string()
try:
    bpy.ops.node.cellular_noise_restore_shader(group=group.name)
    state["restore"] = "allowed"
except RuntimeError as error:
    state["restore"] = str(error)
result["newer"] = state

# The add-on disabled while a file uses it: the node keeps its links and renders the same.
bpy.ops.wm.open_mainfile(filepath=os.path.join(OUT, "farm.blend"))
addon.unregister()
tree = bpy.data.materials["Cellular"].node_tree
node = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeGroup")
result["disabled"] = {"links": len(tree.links), "color_linked": node.outputs["Color"].is_linked,
                      "identical": bool(np.array_equal(render_pixels(bpy.context.scene, "disabled"), reference)),
                      "panel_gone": not hasattr(bpy.types, "NODE_PT_cellular_noise")}
report(result)
'''


@pytest.mark.bpy45
def test_farm_file_renders_identically_without_the_addon(tmp_path):
    out = f"OUT = {str(tmp_path)!r}\n"
    assert run_scene(out + MAKE_FILES) == ["ok"]
    [farm] = run_scene(out + WITHOUT_ADDON)
    assert not farm["addon_loaded"]
    assert "NodeUndefined" not in farm["node_types"] and "ShaderNodeGroup" in farm["node_types"]
    assert farm["color_linked"]
    assert farm["stats"]["std"] > 0.01
    assert farm["identical"], "the file must render the same without the extension"

    [r] = run_scene(out + WITH_ADDON)
    older, missing, newer, disabled = r["older"], r["missing"], r["newer"], r["disabled"]
    for upgraded in (older, missing):
        assert upgraded["version"] == "1.0.0" and upgraded["text_is_shipped"]
        assert upgraded["outputs"] == ["Distance", "Color", "Position", "W", "Random"]
        assert upgraded["settings"]["feature"] == "F2" and upgraded["settings"]["distance"] == "MANHATTAN"
        assert upgraded["scale"] == 7.0 and upgraded["color_linked"]
        assert upgraded["problems"] == []
        assert upgraded["identical"]
    assert "upgraded from 0.9.0" in older["log"]
    assert "shader text was missing" in missing["log"]

    assert newer["version"] == "99.0.0" and newer["marker_kept"]
    assert "newer" in newer["log"] and "left unchanged" in newer["log"]
    assert any("newer than the installed 1.0.0" in m for m in newer["problems"])
    assert "newer Cellular Noise" in newer["restore"]
    assert newer["color_linked"] and newer["settings"]["feature"] == "F2"

    assert disabled == {"links": 2, "color_linked": True, "identical": True, "panel_gone": True}


def _bpy45_python():
    """The bpy 4.5 interpreter of `make venv` (or CELLULAR_BPY45_PYTHON), if present."""
    import os
    from pathlib import Path
    from bpy_runner import REPO
    candidate = Path(os.environ.get("CELLULAR_BPY45_PYTHON", REPO / ".venv-bpy45" / "bin" / "python"))
    return str(candidate) if candidate.exists() else None


def test_file_from_45_opens_in_5x(tmp_path):
    """An artist moving from the 4.5 LTS: Int settings keep working and stay editable."""
    from bpy_runner import bpy_version
    python45 = _bpy45_python()
    assert bpy_version() >= (5, 0), "runs in the bpy 5.x pass only (not marked bpy45)"
    if python45 is None:
        pytest.skip("needs the bpy 4.5 venv (make venv creates .venv-bpy45) or CELLULAR_BPY45_PYTHON")
    out = f"OUT = {str(tmp_path)!r}\n"
    assert run_scene(out + r'''
import addon
scene, plane = setup_scene()
tree, color_in = emission_material(plane)
node = addon.new_node(tree, feature='F3', distance='CHEBYCHEV')
tree.links.new(node.outputs['Color'], color_in)
bpy.ops.wm.save_as_mainfile(filepath=os.path.join(OUT, "from45.blend"))
report(bpy.app.version[:2])
''', python=python45) == [[4, 5]]
    [r] = run_scene(out + r'''
from addon import diagnostics
addon = register_addon()
bpy.ops.wm.open_mainfile(filepath=os.path.join(OUT, "from45.blend"))
tree = bpy.data.materials["Cellular"].node_tree
node = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeGroup")
result = {"socket_type": next(s for s in node.inputs if s.name == "Feature").bl_idname,
          "settings": addon.get_settings(node), "problems": diagnostics.node_problems(node)}
addon.set_settings(node, distance='MINKOWSKI')
result["exponent_shown"] = not next(s for s in node.inputs if s.name == "Exponent").hide
bpy.ops.node.cellular_noise_restore_shader(group=node.node_tree.name)
result["after_restore"] = addon.get_settings(node)
result["color_linked"] = node.outputs["Color"].is_linked
result["stats"] = stats(render_pixels(bpy.context.scene, "from45"))
report(result)
''')
    assert r["socket_type"] == "NodeSocketInt"
    assert r["settings"]["feature"] == "F3" and r["settings"]["distance"] == "CHEBYCHEV"
    assert r["problems"] == []
    assert r["exponent_shown"] and r["after_restore"]["distance"] == "MINKOWSKI"
    assert r["color_linked"] and r["stats"]["std"] > 0.01
