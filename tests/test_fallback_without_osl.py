"""Where OSL does not run, the node renders Blender's Voronoi Texture (addon/fallback.py).

Cycles without OSL (SVM, what GPUs other than OptiX run) and EEVEE drop the links that
leave a Script node, so the group's outputs pass its Voronoi nodes. Here a Cellular Noise
node and a Voronoi Texture with the same settings are rendered side by side in that
engine, and every output Blender's node has must be the same float in every pixel:
1D-4D, each feature Blender has, Detail 0 and 2.5, each metric, Normalize, a linked and
an unlinked Vector, and a Seed (Blender's pattern moved by whole cells, built here by a
Vector Math node of the test's own). F3 shows Blender's F2. A case whose Blender picture
is constant would prove nothing: each must vary.

EEVEE runs on Mesa's software OpenGL here; its cases are in ``make test-eevee`` (slow:
seconds per render), and without a GL context they fail with the reason, never pass.
The bpy side is tests/bpy_side/fallback_render.py.
"""
from __future__ import annotations

import pytest

from addon import fallback
from addon import vocabulary as vocab
from renders.bpy_process import bpy_version, run_bpy_function

pytestmark = pytest.mark.bpy45
RUNNING_HASH = "BLENDER_5" if bpy_version() >= (5, 0) else "BLENDER_4"
METRICS = [c.identifier for c in vocab.DISTANCE.choices]


def _cases(features, details, every_metric: bool) -> list[dict]:
    cases = []
    for d in ("1D", "2D", "3D", "4D"):
        for f_index, feature in enumerate(features):
            for detail in details:
                if feature == "N_SPHERE_RADIUS" and detail:
                    continue  # no octaves, in Blender as here
                metrics = METRICS if every_metric and d != "1D" else [
                    METRICS[(f_index + int(detail) + int(d[0])) % len(METRICS)]]
                for metric in metrics:
                    cases.append({"name": f"{d} {feature} {metric} detail {detail}", "dims": d,
                                  "feature": feature, "distance": metric, "detail": detail,
                                  "hash": RUNNING_HASH})
    return cases


SVM_CASES = _cases(("F1", "F2", "SMOOTH_F1", "DISTANCE_TO_EDGE", "N_SPHERE_RADIUS"), (0.0, 2.5),
                   every_metric=False)
SVM_CASES += [
    {"name": "3D F1 Euclidean normalized detail 2.5", "dims": "3D", "feature": "F1",
     "distance": "EUCLIDEAN", "detail": 2.5, "normalize": True, "hash": RUNNING_HASH},
    {"name": "2D Distance to Edge normalized detail 2.5", "dims": "2D", "feature": "DISTANCE_TO_EDGE",
     "distance": "EUCLIDEAN", "detail": 2.5, "normalize": True, "hash": RUNNING_HASH},
    {"name": "4D F2 Minkowski, Object coordinates", "dims": "4D", "feature": "F2",
     "distance": "MINKOWSKI", "vector": "object", "hash": RUNNING_HASH},
    {"name": "3D F1, seed 3", "dims": "3D", "feature": "F1", "distance": "EUCLIDEAN", "seed": 3,
     "seed_cells": fallback.SEED_CELLS, "hash": RUNNING_HASH},
    {"name": "4D F1, seed -2, Object coordinates", "dims": "4D", "feature": "F1",
     "distance": "EUCLIDEAN", "seed": -2, "vector": "object", "seed_cells": fallback.SEED_CELLS,
     "hash": RUNNING_HASH},
    {"name": "3D F3 shows F2, PCG hash", "dims": "3D", "feature": "F3", "blender_feature": "F2",
     "distance": "EUCLIDEAN", "hash": "PCG"},
]
# EEVEE takes seconds per render: every dimension's F1 or F2, one with octaves, one of
# each Vector kind and a seed
EEVEE_CASES = [case for case in SVM_CASES if case["feature"] in ("F1", "F2")
               and case.get("detail") == 0.0] + [SVM_CASES[1], SVM_CASES[-3]]


def _check(results: dict, cases: list[dict]):
    assert set(results) == {case["name"] for case in cases}
    wrong = {name: {o: r for o, r in row.items() if r["differ"]} for name, row in results.items()}
    wrong = {name: row for name, row in wrong.items() if row}
    assert not wrong, f"the fallback differs from Blender's Voronoi: {wrong}"
    flat = [name for name, row in results.items() if not row or not any(r["varies"] for r in row.values())]
    assert not flat, f"Blender's picture is constant (the case proves nothing): {flat}"


def test_under_osl_every_mix_factor_is_a_constant_osl_folds(tmp_path):
    """Each output's Mix takes RunsOSL from a helper node with nothing linked, so that every
    output of that layer is a constant which OSL puts into the Mix and folds (from the
    helper whose Coordinates vary, the Mix stayed: 84 instructions a query, docs/design.md)."""
    rows = run_bpy_function("tests.bpy_side.fallback_render:mix_factor_sources", cwd=tmp_path)
    assert {row["output"] for row in rows} == {o.socket for o in vocab.OUTPUTS}
    for row in rows:
        assert row["mix"] == "ShaderNodeMix" and row["source"] == "Cellular Noise Runs OSL", row
        assert row["source_text"] == "cellular_noise_coordinates.osl" and row["source_linked_inputs"] == []
        assert row["source_feeds"] == ["ShaderNodeMath", "ShaderNodeMix"], row  # the gate, the Mixes


@pytest.mark.slow
def test_without_osl_cycles_renders_blenders_voronoi_pixel_for_pixel(tmp_path):
    results = run_bpy_function("tests.bpy_side.fallback_render:compare", cwd=tmp_path,
                               engine="SVM", cases=SVM_CASES, timeout=1200)
    _check(results, SVM_CASES)


@pytest.mark.eevee
def test_eevee_renders_blenders_voronoi_pixel_for_pixel(tmp_path):
    results = run_bpy_function("tests.bpy_side.fallback_render:compare", cwd=tmp_path,
                               engine="EEVEE", cases=EEVEE_CASES, timeout=3000)
    _check(results, EEVEE_CASES)


def test_the_sidebar_line_names_what_the_fallback_cannot_show():
    major = bpy_version()[0]
    assert fallback.differences({"feature": "F1", "hash": RUNNING_HASH}, major) == ""
    line = fallback.differences({"feature": "F4", "grid": "ADAPTIVE", "hash": "PCG"}, major)
    assert "F2 in place of F4" in line and "uniform cells" in line and "PCG" in line
    other = "BLENDER_4" if RUNNING_HASH == "BLENDER_5" else "BLENDER_5"
    assert vocab.HASH.choice(other).label in fallback.differences({"hash": other}, major)
    # the directed densities: uniform cells there too, and the line says which is missing
    for density, words in (("NOISE", "no Noise density"), ("IMAGE", "no Image density")):
        line = fallback.differences({"grid": "ADAPTIVE", "density": density,
                                     "hash": RUNNING_HASH}, major)
        assert line == f"Without OSL it shows uniform cells ({words})", line


def test_the_group_holds_one_voronoi_per_setting_blender_has_f1_in_smooth_f1():
    """Per dimension, 2D-4D: F2 and Smooth F1 (which renders F1 with Smoothness 0) x 4
    metrics x Normalize, Distance to Edge x Normalize, N-Sphere Radius; 1D, no metrics."""
    leaves = fallback.leaves()
    assert len(leaves) == len(set(leaves)) == 3 * (2 * 4 * 2 + 2 + 1) + (2 * 2 + 2 + 1)  # 64
    assert fallback.leaf_key("1D", "F1", "MANHATTAN", True) == ("1D", "SMOOTH_F1", "EUCLIDEAN", True)
    assert fallback.leaf_key("3D", "N_SPHERE_RADIUS", "CHEBYCHEV", True) in leaves
