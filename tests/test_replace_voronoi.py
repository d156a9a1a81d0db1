"""A Voronoi Texture replaced by Cellular Noise (issue 11): addon.replace_voronoi and the
"Replace with Cellular Noise" operator carry over settings, values, links, look,
keyframes and drivers, report what renders differently, and render the same.

The bpy side is tests/bpy_side/replace_voronoi.py; its functions run in one bpy process.
"""
import pytest

from renders.bpy_process import bpy_version, run_bpy_module

pytestmark = pytest.mark.bpy45
HASH = "BLENDER_5" if bpy_version() >= (5, 0) else "BLENDER_4"
SIDE = "tests.bpy_side.replace_voronoi"
FUNCTIONS = ("convert_with_operator", "poll_and_menus", "undo_restores_voronoi", "texture_mapping",
             "clamped_values", "default_voronoi", "operator_on_a_group")


@pytest.fixture(scope="module")
def facts() -> dict:
    return run_bpy_module(SIDE, FUNCTIONS, timeout=600)


def test_operator_converts_the_selected_voronoi_and_says_so(facts):
    r = facts["convert_with_operator"]
    assert r["polled"] and r["result"] == ["FINISHED"]
    assert r["voronoi_left"] == [] and r["is_cellular"] and r["problems"] == []
    kinds = [kind for kind, _ in r["reports"]]
    texts = [text for _, text in r["reports"]]
    assert texts[0] == "Converted 1 Voronoi Texture node to Cellular Noise" and kinds[0] == "INFO"
    assert any("Cycles with Open Shading Language" in t and "EEVEE" in t for t in texts)
    exponent = [t for t in texts if t.startswith("'My Voronoi': Exponent 0.25 is used as 0.5")]
    assert len(exponent) == 1 and "no visible change" in exponent[0]  # Chebychev: Exponent unused


def test_settings_values_and_look_carry_over(facts):
    r = facts["convert_with_operator"]
    assert r["settings"] == dict(dimensions="2D", feature="F1", distance="CHEBYCHEV", grid="UNIFORM",
                                 hash=HASH, traversal="OPTIMAL", density="LINEAR",
                                 image_interpolation="LINEAR")
    assert r["normalize"] is True
    expected = {"Scale": 6.5, "Detail": 0.0, "Roughness": 0.7, "Lacunarity": 3.0, "Smoothness": 0.4,
                "Exponent": 0.25, "Randomness": 0.8}
    assert r["values"] == pytest.approx(expected, abs=1e-6)  # kept, even the Exponent we clamp
    assert (r["name"], r["label"], r["parent"]) == ("My Voronoi", "Cells", "Cells Frame")
    assert r["location"] == [-320.0, 140.0] and r["width"] == 190.0


def test_links_in_and_out_carry_over(facts):
    r = facts["convert_with_operator"]
    assert r["links_after"] == r["links_before"]
    assert len(r["links_before"]["in"]) == 2 and len(r["links_before"]["out"]) == 2


def test_keyframes_and_drivers_follow_the_inputs(facts):
    r = facts["convert_with_operator"]
    assert r["paths_before"]["keyframes"] != r["paths_after"]["keyframes"]  # the socket index moved
    paths = r["socket_paths"]
    # Normalize's keyframe follows to our socket; the Distance dropdown's is dropped (said).
    assert r["paths_after"] == {"keyframes": sorted([paths["Randomness"], paths["Normalize"]]),
                                "drivers": sorted([paths["Scale"], 'nodes["Value"].outputs[0].default_value'])}
    assert r["reader_target"] == "node_tree." + paths["Scale"]  # a driver reading Scale follows it
    texts = [text for _, text in r["reports"]]
    assert "'My Voronoi': the animation of distance is not carried over (Cellular Noise has no such socket)" \
        in texts
    assert r["randomness_at_10"] == pytest.approx(r["voronoi_randomness_at_10"], abs=1e-7)
    assert r["randomness_at_10"] not in (0.8, 1.0)  # frame 10 lies between the keys
    assert r["scale_driven"] == pytest.approx(6.5)


def _same_pixels(pixels):
    assert pixels["std_before"] > 0.02  # a pattern, not a flat image
    assert pixels["differing"] == 0, (
        f"{pixels['differing']} of {pixels['count']} pixels differ, by up to {pixels['max_difference']:.4g}")


def test_default_voronoi_renders_as_before(facts):
    """Blender's default Voronoi (3D F1 Euclidean, Vector unlinked); needs the Blender 5 /
    Blender 4 hashes in the shader (issue 11)."""
    r = facts["default_voronoi"]
    assert r["changes"] == []
    assert (r["name"], r["label"]) == ("Voronoi Texture", "Cellular Noise")  # unlabelled: ours
    _same_pixels(r)


def test_converted_material_renders_as_before(facts):
    """2D Chebychev F1, Normalize on, Object coordinates; needs the Blender 5 / Blender 4
    hashes and Normalize in the shader (issue 11)."""
    pixels = facts["convert_with_operator"]["pixels"]
    assert pixels["std_before"] > 0.02  # a pattern, not a flat image
    assert pixels["differing"] == 0, (
        f"{pixels['differing']} of {pixels['count']} pixels differ, by up to {pixels['max_difference']:.4g}")


def test_operator_is_offered_only_for_a_selected_voronoi(facts):
    r = facts["poll_and_menus"]
    assert r["not_selected"] is False and r["selected"] is True
    assert r["drawn"] == ["node.cellular_noise_replace_voronoi"] * 2  # Node menu and context menu
    assert "UNDO" in r["options"]


def test_undo_cannot_run_in_bpy_as_a_module(facts):
    """bpy as a module has no window: neither the operator through bpy.ops (its poll needs
    a shader editor) nor ed.undo can run, so undo is left to the UNDO flag and Blender's
    memfile undo (the operator changes only file data, in one execute). Seen here so that
    the test notices when this changes and undo becomes testable."""
    r = facts["undo_restores_voronoi"]
    assert "poll()" in r["operator"] and "poll() failed" in r["undo"]
    assert r["voronoi_after_undo"] == ["My Voronoi"]


def test_texture_mapping_becomes_equivalent_nodes(facts):
    r = facts["texture_mapping"]
    assert r["std"] > 0.02
    assert r["max_difference"] == 0.0, "the inserted nodes must map as the Texture Mapping did"
    assert r["chain"] == ["ShaderNodeCombineXYZ", "ShaderNodeMapping", "ShaderNodeSeparateXYZ",
                          "ShaderNodeTexCoord"]
    assert any("Texture Mapping became a Mapping node" in c for c in r["changes"])
    assert any("Color Mapping is not carried over" in c for c in r["changes"])
    assert "Normal" in r["refusal"] and r["unchanged"]


def test_values_used_differently_are_reported(facts):
    r = facts["clamped_values"]
    assert r["hash"] == HASH
    assert r["vector_linked"] is False  # Generated coordinates in both (tests/test_addon_node.py)
    assert r["one_d"]["dimensions"] == "1D" and r["one_d"]["feature"] == "DISTANCE_TO_EDGE"
    assert r["nodes"] == 6  # Emission, Output, Value, the 3 converted: no Mapping for 1D
    # Exponent 0.25: no share of points where Blender's search misses (every point changes,
    # as the first sentence says), but ours runs at 0.5, slower (tests/test_replace_voronoi_reports.py)
    assert r["changes"] == [
        "'Voronoi Texture': Exponent 0.25 is used as 0.5 by Cellular Noise (Voronoi uses 0.25)",
        "'Voronoi Texture': Cellular Noise renders 3D Minkowski at Exponent 0.5 about 2-2.5× slower than "
        "Blender's Voronoi (measured on the CPU in Blender 5.3): its search is exact, also beyond "
        "Blender's 3×3×3 window",
        "'Voronoi Texture.001': Lacunarity is linked: Cellular Noise clamps its values to 0..1000, "
        "Voronoi does not"]


def test_operator_converts_what_it_can_and_says_what_it_refused(facts):
    r = facts["operator_on_a_group"]
    assert r["result"] == ["FINISHED"]
    assert r["kinds"] == ["ShaderNodeGroup", "ShaderNodeGroup", "ShaderNodeTexVoronoi", "ShaderNodeTexVoronoi"]
    errors = [text for kind, text in r["reports"] if kind == "ERROR"]
    assert len(errors) == 1 and "Voronoi Texture.002" in errors[0] and "Normal" in errors[0]
    assert ["INFO", "Converted 2 Voronoi Texture nodes to Cellular Noise"] in r["reports"]
