"""The shader variants (addon/shader_variants.py): each gives the full shader's results
where it is used, and a Cellular Noise node uses the one its settings need.

Why they exist: compile + JIT follows the size of the whole shader (docs/performance.md).
The bpy side of the choice is tests/bpy_side/shader_variants_side.py.
"""
from __future__ import annotations

import functools
import itertools

import numpy as np
import pytest

from addon import shader_variants as sv
from addon import vocabulary as vocab
from generator import emit_osl
from generator.tables import tables
from renders.bpy_process import REPO, run_bpy_function
from tests.probe.cache import compare_all
from tests.probe.compare import compare
from tests.probe.runner import probe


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
        # a uniform variant: no exactness rings, no adaptive grid, no Worley's order
        for function in ("next_ring_cell_", "splits_", "next_subtree_leaf_", "worley_order_"):
            assert (function in text) == (not variant.uniform), (variant.file, function)
    full = written[sv.FULL.file]
    assert len(full) > max(len(written[v.file]) for v in sv.GROUP_VARIANTS)


def _settings(dimensions="3D", feature="F1", detail=0.0, **menus):
    return {"dimensions": dimensions, "feature": feature, "detail": detail, **menus}


def test_variant_for_picks_the_smallest_that_computes_the_settings():
    assert sv.variant_for(_settings("2D", "F1")).file == "cellular_noise_2d_uniform.osl"
    assert sv.variant_for(_settings("4D", "F2_F1", distance="CHEBYCHEV")).file == "cellular_noise_4d_uniform.osl"
    assert sv.variant_for(_settings("2D", "F3")).file == "cellular_noise_2d_uniform.osl"
    assert sv.variant_for(_settings("2D", "F3", distance="MINKOWSKI")).file == "cellular_noise_2d_core.osl"
    assert sv.variant_for(_settings("3D", "F1", distance="MANHATTAN")).file == "cellular_noise_3d_core.osl"
    assert sv.variant_for(_settings("3D", "F2", grid="ADAPTIVE")).file == "cellular_noise_3d_core.osl"
    assert sv.variant_for(_settings("4D", "F1", traversal="WORLEY")).file == "cellular_noise_4d_core.osl"
    assert sv.variant_for(_settings("1D", "F1")).file == "cellular_noise_1d_core.osl"
    assert sv.variant_for(_settings("3D", "SMOOTH_F1")).file == "cellular_noise_3d.osl"
    assert sv.variant_for(_settings("1D", "F1", 0.5)).file == "cellular_noise_1d.osl"
    assert sv.variant_for(_settings(9, "F1")).file == "cellular_noise_3d_uniform.osl"  # 3D, as the shader
    assert sv.variant_for(_settings("3D", 42)).file == "cellular_noise_3d_core.osl"  # F1, as the shader
    assert sv.variant_for(_settings("3D", "F1", distance=7)).file == "cellular_noise_3d_core.osl"
    # the same rule from settings named as the shader's parameters (benchmark, probe)
    assert sv.variant_for_parameters({"Dimensions": 2, "Feature": 1}).file == "cellular_noise_2d_uniform.osl"
    assert sv.variant_for_parameters({"Dimensions": 3, "Metric": 1}).file == "cellular_noise_3d_core.osl"
    assert sv.variant_for_parameters({"Dimensions": 4, "Detail": 2.0}).file == "cellular_noise_4d.osl"
    for dims, feature in itertools.product(vocab.DIMENSIONS.choices, vocab.FEATURE.choices):
        for detail, metric in itertools.product((0.0, 1.5), vocab.DISTANCE.choices):
            settings = _settings(dims.identifier, feature.identifier, detail, distance=metric.identifier)
            chosen = sv.variant_for(settings)
            assert chosen.handles(settings) and chosen in sv.GROUP_VARIANTS
            assert chosen.core == (feature.identifier in sv.CORE_FEATURES and detail == 0.0)
            assert chosen.uniform == (chosen.core and dims.code in sv.UNIFORM_DIMENSIONS
                                      and metric.identifier in sv.UNIFORM_METRICS)


def _far_and_near(d: int, metric: str, queries: np.ndarray):
    """Per query in [0, 1]^d: the far-corner distance of each cell of the radius-2
    neighborhood (own cell first), and the near distance of each cell outside it up to
    ring 3 (the ring-2 corners and ring 3; farther rings are farther still)."""
    inside = np.vstack([np.zeros((1, d), int), tables(d).neighbors])
    block = np.array(list(itertools.product(range(-3, 4), repeat=d)))
    known = {tuple(o) for o in inside}
    outside = np.array([o for o in block if tuple(o) not in known])
    q = queries[:, None, :]
    far = np.maximum(np.abs(inside - q), np.abs(inside + 1 - q))
    near = np.maximum(np.maximum(outside - q, q - outside - 1), 0.0)
    norm = (lambda x: np.sqrt((x * x).sum(-1))) if metric == "EUCLIDEAN" else (
        (lambda x: x.max(-1)) if metric == "CHEBYCHEV" else (lambda x: x.sum(-1)))
    return norm(far), norm(near)


@functools.lru_cache(maxsize=None)
def _bounds(d: int, metric: str):
    """On a grid over the cell and random queries: the 4 smallest far-corner distances of
    the neighborhood's cells, and the nearest outside cell's distance."""
    steps = {2: 41, 3: 21, 4: 9}[d]
    grid = np.array(list(itertools.product(np.linspace(0.0, 1.0, steps), repeat=d)))
    rng = np.random.default_rng(d)
    queries = np.vstack([grid, rng.uniform(0.0, 1.0, size=(4000, d))])
    far, near = _far_and_near(d, metric, queries)
    return np.partition(far, 3, axis=1)[:, :4], near.min(axis=1)


def _rings_can_matter(d: int, metric: str, n: int) -> bool:
    """Whether, somewhere in the cell, the n-th smallest far-corner distance of the
    neighborhood exceeds the nearest outside cell (so the rings might find a point)."""
    smallest_far, nearest_outside = _bounds(d, metric)
    nth_far = np.sort(smallest_far, axis=1)[:, n - 1]
    return bool((nth_far > nearest_outside + 1e-12).any())


def test_uniform_variants_need_no_exactness_rings():
    """rings_unneeded's inequality, checked on a grid over the cell and random queries:
    where it says so, no point outside the neighborhood can be among the n nearest; where
    it does not, the check finds queries that break the inequality (it can fail)."""
    for d in (2, 3, 4):
        for metric in ("EUCLIDEAN", "CHEBYCHEV", "MANHATTAN"):
            for n in (1, 2, 3, 4):
                if sv.rings_unneeded(d, metric, n):
                    assert not _rings_can_matter(d, metric, n), (d, metric, n)
    assert _rings_can_matter(3, "MANHATTAN", 1)
    assert _rings_can_matter(2, "MANHATTAN", 3)
    assert not sv.rings_unneeded(3, "MANHATTAN", 1) and not sv.rings_unneeded(2, "MANHATTAN", 3)


# Settings cases for the node's choice: every dimension with a core feature, an extra
# feature and octaves, and the edges of the rule (Detail a hair above 0, out-of-range codes
# on 4.5's Int sockets).
CHOICE_CASES = (
    [{"settings": {"dimensions": d, "feature": f}} for d in ("1D", "2D", "3D", "4D")
     for f in ("F1", "F4", "F2_F1", "SMOOTH_F1", "DISTANCE_TO_EDGE", "N_SPHERE_RADIUS")]
    + [{"settings": {"dimensions": d, "feature": "F2"}, "values": {"Detail": 2.0}} for d in ("2D", "4D")]
    + [{"settings": {"dimensions": "3D", "feature": "F1"}, "values": {"Detail": 1e-3}},
       {"settings": {"dimensions": "3D", "feature": "F3", "grid": "ADAPTIVE", "hash": "BLENDER_5"}}]
    # the uniform variants' edges: each menu that sends F1-F4 to the core variant
    + [{"settings": {"dimensions": "2D", "feature": "F2", "distance": "MANHATTAN"}},
       {"settings": {"dimensions": "3D", "feature": "F2", "distance": "CHEBYCHEV"}},
       {"settings": {"dimensions": "3D", "feature": "F1", "grid": "ADAPTIVE"}},
       {"settings": {"dimensions": "4D", "feature": "F2_F1", "traversal": "WORLEY"}},
       {"settings": {"dimensions": "4D", "feature": "F1", "distance": "MINKOWSKI"}}])


def _expected(case) -> int:
    settings = dict(case["settings"], detail=case.get("values", {}).get("Detail", 0.0))
    assert set(settings) <= {m.keyword for m in vocab.MENU_SETTINGS} | {"detail"}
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
    if variant.uniform:
        return [{"Dimensions": d, "Feature": vocab.FEATURE.code(feature), "Grid": 0,
                 "Metric": vocab.DISTANCE.code(metric), "Hash": (0, 3, 1)[k % 3], "Seed": k % 3,
                 "Randomness": (1.0, 0.7)[k % 2]}
                for k, (feature, metric) in enumerate(itertools.product(sv.CORE_FEATURES,
                                                                        sv.UNIFORM_METRICS))]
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
                                "distance": c["Metric"], "grid": c["Grid"],
                                "detail": c.get("Detail", 0.0)}) for c in combos)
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
