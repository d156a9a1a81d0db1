"""The rock and flake scenes rebuilt with Blender's Voronoi Texture for the paper's Arnold
comparison (renders/voronoi_scenes.py): every Cellular Noise node becomes Blender's nodes
with the same settings, F2-F1 an F1 and an F2 node and a Subtract, the Seed a Mapping
offset; the empty build has no noise at all; the rest of each material is unchanged."""
from __future__ import annotations

from collections import Counter

import pytest

from renders.bpy_process import run_bpy_function

pytestmark = pytest.mark.bpy45


@pytest.fixture(scope="module")
def builds() -> dict:
    return run_bpy_function("tests.bpy_side.voronoi_scenes_side:describe_builds", timeout=600)


@pytest.mark.parametrize("scene", ["rock", "flake"])
def test_every_cellular_node_becomes_voronoi_nodes_with_its_settings(builds, scene):
    ours, voronoi = builds[scene]["cellular"], builds[scene]["voronoi"]
    assert ours["nodes"], "the scene has no Cellular Noise node to replace"
    assert "Cellular Noise" not in voronoi["census"]
    expected = Counter()
    for node in ours["nodes"]:
        features = ["F1", "F2"] if node["feature"] == "F2_F1" else [node["feature"]]
        location = tuple(round(node["seed"] * step, 5) for step in builds["seed_step"])
        for feature in features:
            expected[(node["material"], node["dimensions"], feature, node["distance"],
                      round(node["scale"], 5), node["randomness"], location)] += 1
    built = Counter((v["material"], v["dimensions"], v["feature"], v["distance"],
                     round(v["scale"], 5), v["randomness"],
                     tuple(round(c, 5) for c in v["location"])) for v in voronoi["voronoi"])
    assert built == expected
    # one Mapping per Cellular node, fed by the node's coordinates
    assert voronoi["census"]["ShaderNodeMapping"] == len(ours["nodes"])
    assert {v["mapping"] for v in voronoi["voronoi"]} == {"ShaderNodeMapping"}
    assert {v["mapping_input"] for v in voronoi["voronoi"]} == {"ShaderNodeTexCoord"}


def test_f2_minus_f1_is_an_f1_and_an_f2_node_sharing_a_mapping_and_a_subtract(builds):
    ours, voronoi = builds["rock"]["cellular"], builds["rock"]["voronoi"]
    differences = sum(node["feature"] == "F2_F1" for node in ours["nodes"])
    assert differences == 2  # the rock's two octaves of cracks
    subtracts = [tuple(s) for v in voronoi["voronoi"] for s in v["subtract"]]
    # each Subtract is reached from its F2 and its F1 node: F2 - F1
    assert Counter(subtracts) == Counter({("Math", "F2", "F1"): 2 * differences})
    by_mapping = Counter(v["mapping_id"] for v in voronoi["voronoi"])
    assert sorted(by_mapping.values()) == sorted(
        [2] * differences + [1] * (len(ours["nodes"]) - differences))
    assert voronoi["census"]["ShaderNodeMath"] == ours["census"]["ShaderNodeMath"] + differences


@pytest.mark.parametrize("scene", ["rock", "flake"])
@pytest.mark.parametrize("noise", ["voronoi", "empty"])
def test_the_rest_of_each_material_is_wired_as_before(builds, scene, noise):
    assert builds[scene][noise]["consumers"] == builds[scene]["cellular"]["consumers"]


@pytest.mark.parametrize("scene", ["rock", "flake"])
def test_the_empty_build_has_no_noise(builds, scene):
    census = builds[scene]["empty"]["census"]
    assert "Cellular Noise" not in census and "ShaderNodeTexVoronoi" not in census
    assert census["ShaderNodeSeparateXYZ"] == len(builds[scene]["cellular"]["nodes"])
