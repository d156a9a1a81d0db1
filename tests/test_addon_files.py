"""Farm-ready files: a saved node renders identically in a fresh process without the
add-on, and opening older, newer or damaged files with the add-on does the right thing.

The bpy side is tests/bpy_side/addon_files.py (and without_addon.py).
"""
import os
from pathlib import Path

import pytest

from addon.shader_source import addon_version, version_string
from addon.shader_variants import GROUP_VARIANTS
from renders.bpy_process import REPO, bpy_version, run_bpy_function, run_bpy_functions

pytestmark = [pytest.mark.slow]
SIDE = "tests.bpy_side.addon_files"
# Saved by the add-on 1.0.0 (commit 7602bc2) with bpy 5.3: one material, one node.
MADE_BY_1_0_0 = REPO / "tests" / "data" / "made_by_1_0_0.blend"
# Saved by the add-on 1.1.0 (commit c2a325b) with bpy 5.3: one material, one node (F2,
# Euclidean), before the uniform variants of 1.2.0.
MADE_BY_1_1_0 = REPO / "tests" / "data" / "made_by_1_1_0.blend"
INSTALLED = version_string(addon_version())  # of blender_manifest.toml
RUNS_OSL = "Cellular Noise Runs OSL"  # 1.5.0's second coordinates node (feeds the fallback's Mix)


@pytest.fixture(scope="module")
def farm_files(tmp_path_factory) -> str:
    folder = str(tmp_path_factory.mktemp("farm"))
    assert run_bpy_function(f"{SIDE}:make_files", folder=folder, timeout=180) == [
        "farm", "older", "newer", "missing"]
    return folder


@pytest.fixture(scope="module")
def opened(farm_files) -> dict:
    """Each variant opened with the add-on, in one bpy process."""
    calls = {name: ("open_with_addon", {"name": name}) for name in ("older", "missing", "newer")}
    calls.update(restore_newer=("restore_newer", {}), disabled=("disabled_while_open", {}))
    results = run_bpy_functions([(f"{SIDE}:{function}", {"folder": farm_files, **kwargs})
                                 for function, kwargs in calls.values()], timeout=300)
    return dict(zip(calls, results))


@pytest.mark.bpy45
def test_saved_file_renders_identically_without_the_addon(farm_files):
    farm = run_bpy_function("tests.bpy_side.without_addon:render_without_addon", folder=farm_files, timeout=180)
    assert not farm["addon_loaded"]
    assert "NodeUndefined" not in farm["node_types"] and "ShaderNodeGroup" in farm["node_types"]
    assert farm["color_linked"]
    assert farm["stats"]["std"] > 0.01
    assert farm["identical"], "the file must render the same without the extension"


@pytest.mark.bpy45
@pytest.mark.parametrize("variant, logged", [("older", "upgraded from 0.9.0"),
                                             ("missing", "shader text was missing")])
def test_older_or_damaged_file_is_rebuilt_keeping_settings_and_look(opened, variant, logged):
    upgraded = opened[variant]
    assert logged in upgraded["log"]
    assert upgraded["version"] == INSTALLED and upgraded["text_is_shipped"]
    # 'older' lost its Random output: the upgrade appends it after the outputs it has.
    assert upgraded["outputs"] == ["Distance", "Color", "Position", "W", "Radius", "Random"]
    assert "Smoothness" in upgraded["inputs"]  # 'older' lacked it
    assert upgraded["feature_codes"] in (None, [0, 7])  # 4.5 Int: widened to N-Sphere Radius
    assert upgraded["settings"]["feature"] == "F2" and upgraded["settings"]["distance"] == "MANHATTAN"
    assert upgraded["scale"] == 7.0 and upgraded["color_linked"]
    assert upgraded["problems"] == []
    assert upgraded["identical"]


@pytest.mark.bpy45
def test_file_from_a_newer_addon_is_left_unchanged(opened):
    newer, restore = opened["newer"], opened["restore_newer"]
    assert "newer" in newer["log"] and "left unchanged" in newer["log"]
    assert newer["version"] == "99.0.0"
    assert any(f"newer than the installed {INSTALLED}" in m for m in newer["problems"])
    assert newer["color_linked"] and newer["settings"]["feature"] == "F2"
    assert f"newer than the installed {INSTALLED}" in restore["refusal"]
    assert restore["marker_kept"] and restore["version"] == "99.0.0"


@pytest.mark.bpy45
def test_disabling_the_addon_keeps_the_node_rendering(opened):
    assert opened["disabled"] == {"links": 2, "color_linked": True, "identical": True, "panel_gone": True}


def test_file_saved_by_1_0_0_upgrades_and_renders_like_a_new_node():
    """Found again by their names after the helper shader's file was renamed
    (generated_fallback.osl -> cellular_noise_coordinates.osl): the group's two Script
    nodes and their Texts, rebuilt in place, render as a node made today."""
    assert bpy_version() >= (5, 3), "the file was saved by bpy 5.3"
    r = run_bpy_function(f"{SIDE}:upgrade_saved_file", path=str(MADE_BY_1_0_0), timeout=180)
    # Opening it upgraded it: the sockets 1.0.0 lacked added after its own (links keep
    # their sockets), its menus rebuilt with the new choices, the shader variants added.
    assert "upgraded from 1.0.0" in r["log"] and r["made_by"] == INSTALLED
    assert r["inputs"][:14] == ["Dimensions", "Feature", "Distance", "Grid", "Vector", "W", "Scale", "Randomness",
                                "Exponent", "Seed", "Max Depth", "Split Probability", "Density Gradient",
                                "Density Offset"]
    assert sorted(r["inputs"][14:]) == sorted([
        "Detail", "Roughness", "Lacunarity", "Smoothness", "Normalize", "Hash", "Traversal",
        "Density", "Image Interpolation", "Noise Scale", "Noise Detail", "Noise Roughness",
        "Noise Lacunarity", "Noise Offset", "Noise Contrast", "Image Scale", "Image Offset"])
    assert r["outputs"] == ["Distance", "Color", "Position", "W", "Random", "Radius"]
    assert r["new_choices"]["dimensions"] == "1D" and r["new_choices"]["feature"] == "SMOOTH_F1"
    assert "Distance" in r["hidden_new"] and "Smoothness" not in r["hidden_new"]
    assert r["settings"] == dict(dimensions="3D", feature="F1", distance="EUCLIDEAN", grid="UNIFORM",
                                 hash="PCG", traversal="OPTIMAL", density="LINEAR",
                                 image_interpolation="LINEAR")
    nodes = ["Cellular Noise Coordinates", "Cellular Noise OSL"]
    texts = ["cellular_noise.osl", "cellular_noise_coordinates.osl"]
    # the two found again and kept; the shader variants (1.1.0) added beside them
    nodes = sorted(nodes + [v.label for v in GROUP_VARIANTS])
    texts = sorted(texts + [v.file for v in GROUP_VARIANTS])
    assert r["before"]["script_nodes"] == r["after"]["script_nodes"] == sorted(nodes + [RUNS_OSL])
    assert r["before"]["texts"] == r["after"]["texts"] == texts
    assert r["after"]["script_text"] == "cellular_noise.osl"
    assert r["after"]["coordinates_text"] == "cellular_noise_coordinates.osl" and r["after"]["coordinates_shipped"]
    assert r["problems"] == []
    assert r["stats"]["std"] > 0.01
    assert r["identical_to_fresh"]


def test_file_saved_by_1_1_0_upgrades_to_the_uniform_variants_and_renders_like_a_new_node():
    """A 1.1.0 group has a core and a full variant per dimension; opening it with 1.2.0
    adds the uniform ones (which its F2 Euclidean node then runs) and keeps the rest."""
    assert bpy_version() >= (5, 3), "the file was saved by bpy 5.3"
    r = run_bpy_function(f"{SIDE}:upgrade_saved_file", path=str(MADE_BY_1_1_0), timeout=180)
    assert "upgraded from 1.1.0" in r["log"] and r["made_by"] == INSTALLED
    assert r["settings"] == dict(dimensions="3D", feature="F2", distance="EUCLIDEAN", grid="UNIFORM",
                                 hash="PCG", traversal="OPTIMAL", density="LINEAR",
                                 image_interpolation="LINEAR")
    nodes = sorted(["Cellular Noise Coordinates", "Cellular Noise OSL"] + [v.label for v in GROUP_VARIANTS])
    texts = sorted(["cellular_noise.osl", "cellular_noise_coordinates.osl"] + [v.file for v in GROUP_VARIANTS])
    assert any(v.uniform for v in GROUP_VARIANTS)
    assert r["before"]["script_nodes"] == r["after"]["script_nodes"] == sorted(nodes + [RUNS_OSL])
    assert r["before"]["texts"] == r["after"]["texts"] == texts
    assert r["problems"] == []
    assert r["stats"]["std"] > 0.01
    assert r["identical_to_fresh"]


def _bpy45_python():
    """The bpy 4.5 interpreter of `make venv` (or CELLULAR_BPY45_PYTHON), if present."""
    candidate = Path(os.environ.get("CELLULAR_BPY45_PYTHON", REPO / ".venv-bpy45" / "bin" / "python"))
    return str(candidate) if candidate.exists() else None


def test_file_from_45_opens_in_5x(tmp_path):
    """An artist moving from the 4.5 LTS: Int settings keep working and stay editable."""
    python45 = _bpy45_python()
    assert bpy_version() >= (5, 0), "runs in the bpy 5.x pass only (not marked bpy45)"
    if python45 is None:
        pytest.skip("needs the bpy 4.5 venv (make venv creates .venv-bpy45) or CELLULAR_BPY45_PYTHON")
    path = str(tmp_path / "from45.blend")
    assert run_bpy_function(f"{SIDE}:save_for_other_version", path=path, python=python45, timeout=180) == [4, 5]
    r = run_bpy_function(f"{SIDE}:open_from_45", path=path, timeout=180)
    assert r["socket_type"] == "NodeSocketInt"
    assert r["settings"]["feature"] == "F3" and r["settings"]["distance"] == "CHEBYCHEV"
    assert r["problems"] == []
    assert r["exponent_shown"] and r["after_restore"]["distance"] == "MINKOWSKI"
    assert r["color_linked"] and r["stats"]["std"] > 0.01
