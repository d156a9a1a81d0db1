"""The Cellular Noise node as scripts and artists use it: API, sockets, dropdowns,
hidden sockets, warnings, bad input, and register/unregister hygiene.

Each test asserts on what one function of tests/bpy_side/addon_node.py returned; the
functions run one after the other in one fresh bpy process (a start of bpy costs 1-2 s).
"""
import pytest

from addon.shader_source import addon_version, version_string
from renders.bpy_process import bpy_version, run_bpy_module

pytestmark = pytest.mark.bpy45
MENU = bpy_version() >= (5, 0)
RUNNING_HASH = "BLENDER_5" if MENU else "BLENDER_4"  # Blender's own Voronoi's
# Voronoi Texture's inputs in its order (Vector .. Randomness), then ours.
INPUTS = ["Dimensions", "Feature", "Distance", "Grid", "Density", "Image Interpolation", "Vector", "W",
          "Scale", "Detail", "Roughness", "Lacunarity", "Smoothness", "Exponent", "Randomness",
          "Normalize", "Seed", "Max Depth", "Split Probability", "Density Gradient", "Density Offset",
          "Noise Scale", "Noise Detail", "Noise Roughness", "Noise Lacunarity", "Noise Offset",
          "Noise Contrast", "Image Scale", "Image Offset", "Hash", "Traversal"]
# The Noise and Image densities' inputs (and the Density menu), hidden unless chosen.
NOISE_AND_IMAGE = ["Image Interpolation", "Image Offset", "Image Scale", "Noise Contrast",
                   "Noise Detail", "Noise Lacunarity", "Noise Offset", "Noise Roughness",
                   "Noise Scale"]


# The bpy-side functions, in the order they run.
FUNCTIONS = ("register_unregister_three_times", "new_node_sockets", "settings_round_trip", "bad_settings",
             "two_nodes", "sidebar_dropdown", "socket_edit", "editor_drawing", "add_operator",
             "new_node_patterns", "coordinates",
             "wrong_socket_types", "scale_zero", "workbench_scene", "osl_off_scene", "gpu_backends",
             "edited_text_that_fails", "pragma_once_text", "restore_shader", "broken_shipped_shader")


@pytest.fixture(scope="module")
def facts() -> dict:
    return run_bpy_module("tests.bpy_side.addon_node", FUNCTIONS, timeout=600)


def test_new_node_is_a_group_with_voronoi_like_sockets(facts):
    r = facts["new_node_sockets"]
    assert r["type"] == "ShaderNodeGroup" and r["label"] == "Cellular Noise"
    assert [name for name, _ in r["inputs"]] == INPUTS
    menu_type = "NodeSocketMenu" if MENU else "NodeSocketInt"
    assert {t for name, t in r["inputs"] if name in ("Dimensions", "Feature", "Hash")} == {menu_type}
    assert r["outputs"] == ["Distance", "Color", "Position", "W", "Radius", "Random"]


def test_settings_read_back_as_set_and_unused_sockets_hide(facts):
    r = facts["settings_round_trip"]
    assert r["4d"] == dict(dimensions="4D", feature="F2_F1", distance="MINKOWSKI", grid="ADAPTIVE",
                           density="LINEAR", image_interpolation="LINEAR", hash="PCG",
                           traversal="OPTIMAL")
    assert r["hidden_4d"] == sorted(["Smoothness", *NOISE_AND_IMAGE])
    assert r["2d"]["dimensions"] == "2D" and r["2d"]["feature"] == "F2_F1"  # 'F2-F1' is an alias
    assert r["hidden_2d"] == sorted(["Density", "Density Gradient", "Density Offset", "Exponent",
                                     "Max Depth", "Smoothness", "Split Probability", "W",
                                     *NOISE_AND_IMAGE])
    assert r["hidden_outputs_2d"] == ["Radius", "W"]
    # 1D has one distance: the Distance menu hides with the Vector, as in Voronoi.
    assert r["hidden_1d"] == sorted(["Density", "Density Gradient", "Density Offset", "Distance",
                                     "Exponent", "Max Depth", "Smoothness", "Split Probability",
                                     "Vector", *NOISE_AND_IMAGE])
    # N-Sphere Radius is Euclidean and has no octaves: Distance (even if Minkowski) and
    # Exponent hide, and the octave inputs; the Radius output shows.
    assert r["hidden_radius"] == sorted(["Density", "Density Gradient", "Density Offset", "Detail",
                                         "Distance", "Exponent", "Lacunarity", "Max Depth",
                                         "Normalize", "Roughness", "Smoothness",
                                         "Split Probability", "W", *NOISE_AND_IMAGE])
    assert r["hidden_outputs_radius"] == ["W"]
    assert "Smoothness" not in r["hidden_smooth"] and "Exponent" not in r["hidden_smooth"]
    assert r["normalize_type"] == "NodeSocketBool"


def test_bad_settings_and_trees_raise_and_change_nothing(facts):
    r = facts["bad_settings"]
    errors = r["errors"]
    assert len(errors) == 5 and "'F1'" in errors[0] and "colour" in errors[2]
    assert all("needs a shader node tree" in e for e in errors[3:])
    assert r["unchanged"]


def test_nodes_share_one_group_embedding_the_shipped_shader(facts):
    r = facts["two_nodes"]
    assert r["shared_tree"]
    assert r["first"]["dimensions"] == "2D" and r["first"]["distance"] == "EUCLIDEAN"
    assert r["second"]["distance"] == "CHEBYCHEV" and r["second"]["hash"] == "MCG"  # 'chebyshev' too
    assert r["second"]["traversal"] == "WORLEY"
    assert r["script_mode"] == "INTERNAL" and r["text_is_shipped"] and r["version"] == version_string(addon_version())


def test_sidebar_dropdown_writes_the_socket(facts):
    """4.5's only dropdowns; on 5.x they mirror the Menu sockets."""
    r = facts["sidebar_dropdown"]
    assert r["grid"] == "ADAPTIVE"
    assert "Max Depth" not in r["hidden"] and "W" in r["hidden"]
    assert r["radius"]["feature"] == "N_SPHERE_RADIUS" and r["radius"]["hash"] == "BLENDER_4"
    assert r["feature_socket"] == ("N-Sphere Radius" if MENU else 7)
    assert "Distance" in r["hidden_radius"] and "Detail" in r["hidden_radius"]


def test_socket_edit_updates_hidden_sockets(facts):
    r = facts["socket_edit"]
    assert r == {"w_hidden_before": True, "w_hidden_after": False}


def test_editor_says_in_header_and_panel_what_renders_while_osl_is_off(facts):
    r = facts["editor_drawing"]
    assert r["header_no_osl"] == [["operator", "scene.cellular_noise_enable_osl",
                                   "Cellular Noise: Voronoi preview (no OSL)", False]]
    assert ["label", "Cycles' Open Shading Language is off: Cellular Noise renders Blender's Voronoi "
            "Texture (approximate)", "INFO", False] in r["panel_no_osl"]
    assert ["operator", "scene.cellular_noise_enable_osl", "", False] in r["panel_no_osl"]
    assert r["header_ok"] == []
    # what Material Preview and EEVEE show in place of an adaptive MCG node, in one line
    assert [e for e in r["panel_ok"] if e[0] == "label" and e[1].startswith("Without OSL")] == [
        ["label", "Without OSL it shows uniform cells, the Blender %d pattern, not the Park-Miller "
                  "MCG one" % bpy_version()[0], "INFO", False]]
    dropdowns = [entry for entry in r["panel_ok"] if entry[0] == "prop"]
    assert dropdowns == [["prop", "cellular_noise_dimensions", "4D"], ["prop", "cellular_noise_feature", "F1"],
                         ["prop", "cellular_noise_distance", "CHEBYCHEV"], ["prop", "cellular_noise_grid", "ADAPTIVE"],
                         ["prop", "cellular_noise_density", "LINEAR"],
                         ["prop", "cellular_noise_hash", "MCG"], ["prop", "cellular_noise_traversal", "WORLEY"]]
    assert not any(entry[0] == "operator" and "enable_osl" in entry[1] for entry in r["panel_ok"])
    # The sidebar hides the Distance dropdown as the node hides its socket (1D).
    assert [entry[1] for entry in r["panel_1d"] if entry[0] == "prop"] == [
        "cellular_noise_dimensions", "cellular_noise_feature", "cellular_noise_grid",
        "cellular_noise_density", "cellular_noise_hash", "cellular_noise_traversal"]
    assert r["feature_items"] == ["F1", "F2", "F3", "F4", "F2_F1", "SMOOTH_F1", "DISTANCE_TO_EDGE",
                                  "N_SPHERE_RADIUS"]


def test_add_operator_puts_one_node_at_the_cursor(facts):
    r = facts["add_operator"]
    assert r == {"added": 1, "location": [40.0, 80.0], "label": "Cellular Noise", "reports": [],
                 "hash": RUNNING_HASH}


def test_new_nodes_take_the_running_blenders_pattern_unless_asked(facts):
    """So that the fallback of engines without OSL shows the final render's cells."""
    assert facts["new_node_patterns"] == {"default": RUNNING_HASH, "asked": "PCG",
                                          "plain_group": RUNNING_HASH, "replace_voronoi": RUNNING_HASH}


def test_register_unregister_three_times_leaves_nothing(facts):
    r = facts["register_unregister_three_times"]
    empty = {"handlers": 0, "menu": 0, "header": 0, "operators": [False, False, False], "dropdown": False}
    assert r["before"] == empty
    assert r["after"] == [empty] * 3
    # menu: Add > Texture, and Replace with Cellular Noise in the Node and context menus
    assert r["registered"] == [{"handlers": 3, "menu": 3, "header": 1, "operators": [True, True, True],
                                "dropdown": True}] * 3


def test_unlinked_vector_means_generated_coordinates(facts):
    r = facts["coordinates"]
    assert r["same_as_generated"], "an unconnected Vector must mean generated coordinates"
    assert r["differs_from_object"]
    assert r["linked_passes_through"], "a linked Vector must reach the shader unchanged"
    assert r["stats"]["std"] > 0.01 and r["stats"]["finite"]


def test_wrong_socket_type_warns_keeps_the_link_and_renders(facts):
    r = facts["wrong_socket_types"]
    assert any("'Vector' is linked from a Shader" in m for m in r["problems"])
    assert not any("'Seed'" in m for m in r["problems"])  # colour -> int converts
    assert r["render"]["finite"]
    assert r["links_kept"] == [["ShaderNodeBsdfDiffuse", "Vector"], ["ShaderNodeRGB", "Seed"]]


def test_scale_zero_warns_and_renders_finite(facts):
    r = facts["scale_zero"]
    assert any("Scale is 0" in m for m in r["problems"])
    assert r["render"]["finite"]


@pytest.mark.parametrize("function, problem, logged", [
    ("workbench_scene", "Render engine is Workbench", "does not run OSL"),
    ("osl_off_scene", "Open Shading Language is off", "Open Shading Language is off")])
def test_scene_without_osl_says_what_renders_logs_and_is_fixed_in_one_click(facts, function, problem, logged):
    r = facts[function]
    assert problem in r["problems"][0]
    assert "Cellular Noise:" in r["log"] and logged in r["log"]
    assert r["fix"] == ["FINISHED"] and r["after_fix"] == []
    assert r["engine"] == "CYCLES" and r["osl"]


def test_gpu_back_end_without_osl_is_flagged_and_fixed(facts):
    r = facts["gpu_backends"]
    assert r["OPTIX"] == []
    assert r["CUDA"] == ["GPU rendering with CUDA: OSL runs only on the CPU and with OptiX; "
                         "Cellular Noise renders Blender's Voronoi Texture (approximate)"]
    assert r["device_after_fix"] == "CPU"


def test_edited_text_that_fails_shows_the_compiler_message(facts):
    r = facts["edited_text_that_fails"]
    assert any("was edited" in m for m in r["edited_problems"])
    assert r["recompile_raised"] and ("flaot" in r["recompile_raised"] or "syntax" in r["recompile_raised"])
    assert "cellular_noise.osl:" in r["recompile_raised"]   # names the Text, not a temp file
    assert any("failed to compile" in m for m in r["broken_problems"])


def test_pragma_once_text_is_refused_without_compiling(facts):
    """Compiling it would crash the process (docs/design.md#pragma-once): this one survives."""
    r = facts["pragma_once_text"]
    assert any("#pragma once" in m for m in r["problems"])
    assert r["recompile"][0] is False and "pragma once" in r["recompile"][1]


def test_restore_shader_undoes_a_failed_edit(facts):
    r = facts["restore_shader"]
    assert r["edit_failed"]
    assert r["problems"] == [] and r["color_linked"] and r["same"]


def test_broken_shipped_shader_raises_with_the_message_and_keeps_the_node(facts):
    r = facts["broken_shipped_shader"]
    assert r["message"] and "undefined_thing" in r["message"]
    assert r["node"] == "ShaderNodeGroup" and r["in_tree"]
