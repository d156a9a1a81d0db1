"""Converting a material in real files (issue 'Converting a material, fixed', item 4):
replace_voronoi refuses a tree linked from a library (read-only: the change would be lost
on save) and a Voronoi outside shader trees, before anything changes; appending a
converted material into a file that has the node keeps one group and one set of Texts.

The bpy side is tests/bpy_side/replace_voronoi_files.py; its functions run in one bpy process.
"""
import pytest

from renders.bpy_process import run_bpy_module

pytestmark = pytest.mark.bpy45
SIDE = "tests.bpy_side.replace_voronoi_files"
FUNCTIONS = ("linked_library", "non_shader_trees", "append_reuses_group")
TEXTS = 13  # cellular_noise.osl, its 11 variants and cellular_noise_coordinates.osl
PARTS = 4 + 4 * 4  # the fallback's inner groups: per dimension, and per dimension and Voronoi feature


@pytest.fixture(scope="module")
def facts() -> dict:
    return run_bpy_module(SIDE, FUNCTIONS, timeout=600)


def test_a_linked_tree_is_refused_naming_the_library(facts):
    r = facts["linked_library"]
    assert r["linked"]
    for what, name in (("material", "material 'Rock'"), ("group", "node group 'Textures'")):
        refusal = r["refusals"][what]
        assert refusal["conversion_error"], refusal
        assert r["library"] in refusal["message"] and name in refusal["message"]
        assert "read-only" in refusal["message"] and "replace_voronoi" in refusal["message"]


def test_nothing_changes_in_linked_data(facts):
    r = facts["linked_library"]
    assert r["after"] == r["before"]  # node names and kinds, groups, Texts, materials
    assert ["Cells", "ShaderNodeTexVoronoi"] in r["before"]["material"]


def test_asked_for_a_local_copy_converts_it_and_leaves_the_library_alone(facts):
    r = facts["linked_library"]["local_copies"]
    library = facts["linked_library"]["library"]
    assert r["reopened"] == {"material_linked": False, "plane_uses_it": True, "group_linked": False,
                             "material_cells": True, "group_node": True}
    assert r["library_unchanged"]
    [note] = [n for n in r["notes"] if "local copy" in n]
    assert "node group 'Textures'" in note and library in note
    assert "fake user" in note  # nothing used the group: kept all the same
    assert r["operator"] == ["FINISHED"]
    assert any("local copy of the material 'Rock'" in message for _, message in r["reports"])


def test_the_operator_reports_the_refusal_as_an_error(facts):
    r = facts["linked_library"]
    assert r["operator"] == ["CANCELLED"]
    [(kind, message)] = r["reports"]
    assert kind == "ERROR" and r["library"] in message and "'Cells'" in message


def test_a_geometry_nodes_or_compositor_voronoi_is_refused_by_replace_voronoi(facts):
    for kind, r in facts["non_shader_trees"].items():
        assert r["conversion_error"] and r["type"] == "VoronoiConversionError", (kind, r)
        assert "replace_voronoi" in r["message"] and "new_node" not in r["message"]
        assert ("Geometry Nodes" if kind == "GeometryNodeTree" else "Compositor") in r["message"]
        assert r["unchanged"]


def test_an_append_brings_the_group_and_texts_twice_without_the_handler(facts):
    """What Blender does by itself (the state the import handler and the next node fix)."""
    r = facts["append_reuses_group"]
    assert r["own"]["node_groups"] == 1 and r["own"]["texts"] == TEXTS
    assert r["own"]["fallback_parts"] == PARTS
    assert r["appended_without_handler"]["node_groups"] == 2
    assert r["appended_without_handler"]["texts"] == 2 * TEXTS
    assert r["appended_without_handler"]["fallback_parts"] == 2 * PARTS


def test_the_next_node_folds_an_appended_copy_into_the_files_group(facts):
    r = facts["append_reuses_group"]
    assert r["after_next_node"]["node_groups"] == 1 and r["after_next_node"]["texts"] == TEXTS
    assert r["after_next_node"]["fallback_parts"] == PARTS


def test_the_import_handler_reuses_the_files_group_and_texts(facts):
    r = facts["append_reuses_group"]
    assert r["appended_with_handler"]["node_groups"] == 1
    assert r["appended_with_handler"]["texts"] == TEXTS
    assert r["appended_with_handler"]["fallback_parts"] == PARTS
    assert r["groups"] == ["Cellular Noise"] and r["group"] == "Cellular Noise"
    assert not any(name.endswith((".001", ".002")) for name in r["texts"]), r["texts"]
    assert r["users"] == ["Cellular Noise"] * 4  # Own (two nodes), Rock and Rock.001


def test_the_appended_material_keeps_its_settings_and_renders_as_saved(facts):
    r = facts["append_reuses_group"]
    assert r["settings"]["feature"] == "F2" and r["scale"] == pytest.approx(7.5)
    assert r["problems"] == [] and r["compile_error"] == ""
    assert r["std"] > 0.02
    assert r["max_difference"] == 0.0


def test_the_addon_registers_the_import_handler(facts):
    assert facts["append_reuses_group"]["registered_by_addon"]
