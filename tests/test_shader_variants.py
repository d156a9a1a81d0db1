"""The shader variants (addon/shader_variants.py): each gives the full shader's results
where it is used, and a Cellular Noise node uses the one its settings need.

Why they exist: compile + JIT follows the size of the whole shader (docs/performance.md).
The bpy side of the choice is tests/bpy_side/shader_variants_side.py.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from addon import shader_variants as sv
from addon import vocabulary as vocab
from bpy_runner import REPO, run_bpy_function
from cycles_probe import compare, compare_all, probe
from generator import emit_osl


def test_every_variant_is_written_by_the_generator():
    written = emit_osl.generate()
    assert set(written) == {v.file for v in sv.VARIANTS}
    for variant in sv.VARIANTS:
        assert f"shader {variant.shader}(" in written[variant.file]
        assert (REPO / "osl" / variant.file).read_text() == written[variant.file]


def test_a_variant_holds_only_its_dimensions_and_features():
    written = emit_osl.generate()
    for variant in sv.GROUP_VARIANTS:
        text = written[variant.file]
        for d in (1, 2, 3, 4):
            assert (f"void cellular_{d}d(" in text) == (d in variant.dimensions), (variant.file, d)
        assert ("second_pass_" in text) == (not variant.core), variant.file
        assert ("octave <= last_octave" in text) == (not variant.core), variant.file
    full = written[sv.FULL.file]
    assert len(full) > max(len(written[v.file]) for v in sv.GROUP_VARIANTS)


def _settings(dimensions="3D", feature="F1", detail=0.0):
    return {"dimensions": dimensions, "feature": feature, "detail": detail}


def test_variant_for_picks_the_smallest_that_computes_the_settings():
    assert sv.variant_for(_settings("2D", "F3")).file == "cellular_noise_2d_core.osl"
    assert sv.variant_for(_settings("4D", "F2_F1")).file == "cellular_noise_4d_core.osl"
    assert sv.variant_for(_settings("3D", "SMOOTH_F1")).file == "cellular_noise_3d.osl"
    assert sv.variant_for(_settings("1D", "F1", 0.5)).file == "cellular_noise_1d.osl"
    assert sv.variant_for(_settings(9, "F1")).file == "cellular_noise_3d_core.osl"  # 3D, as the shader
    assert sv.variant_for(_settings("3D", 42)).file == "cellular_noise_3d_core.osl"  # F1, as the shader
    for dims, feature in itertools.product(vocab.DIMENSIONS.choices, vocab.FEATURE.choices):
        for detail in (0.0, 1.5):
            settings = _settings(dims.identifier, feature.identifier, detail)
            chosen = sv.variant_for(settings)
            assert chosen.handles(settings) and chosen in sv.GROUP_VARIANTS
            assert chosen.core == (feature.identifier in sv.CORE_FEATURES and detail == 0.0)


# Settings cases for the node's choice: every dimension with a core feature, an extra
# feature and octaves, and the edges of the rule (Detail a hair above 0, out-of-range codes
# on 4.5's Int sockets).
CHOICE_CASES = (
    [{"settings": {"dimensions": d, "feature": f}} for d in ("1D", "2D", "3D", "4D")
     for f in ("F1", "F4", "F2_F1", "SMOOTH_F1", "DISTANCE_TO_EDGE", "N_SPHERE_RADIUS")]
    + [{"settings": {"dimensions": d, "feature": "F2"}, "values": {"Detail": 2.0}} for d in ("2D", "4D")]
    + [{"settings": {"dimensions": "3D", "feature": "F1"}, "values": {"Detail": 1e-3}},
       {"settings": {"dimensions": "3D", "feature": "F3", "grid": "ADAPTIVE", "hash": "BLENDER_5"}}])


def _expected(case) -> int:
    settings = dict(case["settings"], detail=case.get("values", {}).get("Detail", 0.0))
    return sv.GROUP_VARIANTS.index(sv.variant_for(settings))


@pytest.mark.bpy45
def test_a_node_uses_the_variant_its_settings_need():
    """Each variant marked by its own Distance: 5.x picks through the Menu Switches' ints,
    4.5 through the Int sockets; the Math/Mix choice agrees with variant_for."""
    chosen = run_bpy_function("tests.bpy_side.shader_variants_side:chosen_variants",
                              cases=CHOICE_CASES, timeout=300)
    expected = [_expected(case) for case in CHOICE_CASES]
    assert chosen == expected


# Probed combinations per variant: its dimension, each core feature (or each extra one and
# octaves), both grids, two metrics, two hashes (codes, as the probe takes them).
def _variant_combinations(variant) -> list:
    d = variant.dimensions[0]
    if variant.core:
        features = [vocab.FEATURE.code(f) for f in sv.CORE_FEATURES]
        details = [0.0]
    else:
        features = list(sv.EXTRA_FEATURE_CODES) + [vocab.FEATURE.code("F2")]
        details = [0.0, 2.5]
    combos = []
    for k, (feature, detail) in enumerate(itertools.product(features, details)):
        combos.append({"Dimensions": d, "Feature": feature, "Grid": k % 2, "Metric": (k // 2) % 2 * 3,
                       "Exponent": 1.5, "Detail": detail, "Roughness": 0.6, "Lacunarity": 2.2,
                       "Hash": (0, 3)[k % 2], "Seed": k % 3, "Smoothness": 0.8})
    return combos


@pytest.mark.parametrize("variant", sv.GROUP_VARIANTS, ids=[v.file for v in sv.GROUP_VARIANTS])
def test_variant_agrees_with_the_full_shader_and_the_reference(variant):
    combos = _variant_combinations(variant)
    assert all(variant.handles({"dimensions": c["Dimensions"], "feature": c["Feature"],
                                "detail": c["Detail"]}) for c in combos)
    rng = np.random.default_rng(7 + sv.GROUP_VARIANTS.index(variant))
    queries = rng.uniform(-3.0, 3.0, size=(64, 4)).astype(np.float32)
    # the same layout in both renders: under a Blender hash, Distance to Edge's Position
    # is the shading point P, as Blender's
    ours = probe(combos, queries, shader_path=REPO / "osl" / variant.file)
    full = probe(combos, queries, shader_path=REPO / "osl" / sv.FULL.file)
    for k, combo in enumerate(combos):
        for name, values in full.values[k].items():
            np.testing.assert_array_equal(ours.values[k][name], values, err_msg=f"{variant.file} {combo} {name}")
    for comparison in compare_all(ours):
        assert not comparison.failing.any(), comparison.example(2)


@pytest.mark.bpy45
def test_an_edited_text_runs_alone_until_the_shader_is_restored():
    r = run_bpy_function("tests.bpy_side.shader_variants_side:edited_text_runs_alone", timeout=300)
    n = len(sv.GROUP_VARIANTS)
    assert r["shipped"]["variant_nodes"] == n and 0.0 <= r["shipped"]["distance"] < 2.0
    assert r["recompiled"] == [True, ""]
    assert r["edited"] == {"distance": 4242.0, "variant_nodes": 0}
    assert r["restored"] == [True, ""]
    assert r["after_restore"] == r["shipped"]
