"""What a conversion says about the picture and the render time (issue 'Converting a
material, fixed', item 4): where Blender's Voronoi searches too few cells (Minkowski,
Manhattan, F2), the converted node, exact, differs, and replace_voronoi says at about how
many points; Minkowski and Manhattan render slower, and it says about how much.

The share is an estimate the add-on computes (addon/voronoi_replace.py:
blender_miss_share, uniform random points); it is checked here against a brute force on
Blender's own points (tests/voronoi_truth.py: that version's hash, a window proven wide
enough), Blender's 3^d window replayed on the same points.
The bpy side is tests/bpy_side/replace_voronoi_reports.py.
"""
import math

import numpy as np
import pytest

from renders.bpy_process import bpy_version, run_bpy_function
from tests import voronoi_truth as truth

pytestmark = pytest.mark.bpy45
VERSION = 5 if bpy_version() >= (5, 0) else 4
# name of the bpy side's SHARES: brute-force queries, octaves (Detail 2: 3 octaves)
MEASURED = {"minkowski_f1": (8192, 1), "manhattan_f2": (8192, 1), "minkowski_2d_f2": (8192, 1),
            "minkowski_f2": (4096, 3), "minkowski_4d_f2": (2048, 1)}
LACUNARITY = np.float32(2.0)


@pytest.fixture(scope="module")
def facts() -> dict:
    return run_bpy_function("tests.bpy_side.replace_voronoi_reports:reports", timeout=600)


def percent(share: float) -> str:
    return f"{100.0 * share:.2g}%"


def blender_misses(dimensions, nth, metric, exponent, randomness, queries, octaves) -> float:
    """Share of queries (random, far from the origin) where Blender's 3^d window gets
    F_nth wrong in at least one of ``octaves`` octaves (Lacunarity 2), on Blender's points."""
    rng = np.random.default_rng(11)
    coord = rng.uniform(-300.0, 300.0, (queries, dimensions)).astype(np.float32)
    metric = metric.lower()
    missed = np.zeros(queries, bool)
    scale = np.float32(1.0)
    for _ in range(octaves):
        octave = (coord * scale).astype(np.float32)
        exact = truth.exact_fn(octave, nth, metric, exponent, randomness, VERSION).distance
        window = truth.window_points(octave, randomness, VERSION, 1)
        found = np.sort(truth.metric_distance(window.rel - window.local[:, None, :], metric, exponent),
                        axis=1)[:, nth - 1]
        missed |= found - exact > 1e-7 * np.maximum(1.0, exact)
        scale = np.float32(scale * LACUNARITY)
    return float(missed.mean())


@pytest.mark.parametrize("name", sorted(MEASURED))
def test_the_estimate_agrees_with_a_brute_force_on_blenders_points(facts, name):
    dimensions, nth, metric, exponent, randomness = facts["share_arguments"][name]
    queries, octaves = MEASURED[name]
    per_octave = facts["shares"][name]
    estimate = 1.0 - (1.0 - per_octave) ** octaves
    measured = blender_misses(dimensions, nth, metric, exponent, randomness, queries, octaves)
    estimated_queries = facts["queries"][str(dimensions)]
    # 3 standard errors of both (the estimate's grows by up to `octaves` when combined);
    # both seeds are fixed, so this does not flicker
    p = max((estimate + measured) / 2.0, 1e-3)
    tolerance = 3.0 * math.sqrt(p * (1 - p) / queries + octaves ** 2 * p * (1 - p) / estimated_queries)
    assert measured > 0.003, "a case where Blender's window is wrong"
    assert abs(estimate - measured) <= tolerance + 0.001, (name, estimate, measured, tolerance)


def _one(changes, start) -> str:
    [sentence] = [c for c in changes if c.startswith(start)]
    return sentence


def test_minkowski_says_where_and_how_much_slower(facts):
    changes = facts["changes"]["minkowski_f1"]
    assert len(changes) == 2
    miss = _one(changes, "'minkowski_f1': Blender's Voronoi searches only the 3×3×3 cells")
    assert "(3D F1, Minkowski, Exponent 0.5, Randomness 1)" in miss
    assert f"at about {percent(facts['shares']['minkowski_f1'])} of shading points" in miss
    assert "Cellular Noise finds the exact one" in miss
    slow = _one(changes, "'minkowski_f1': Cellular Noise renders 3D Minkowski at Exponent 0.5 ")
    assert "about 2-2.5× slower than Blender's Voronoi" in slow


def test_manhattan_f2_says_where_and_how_much_slower(facts):
    changes = facts["changes"]["manhattan_f2"]
    miss = _one(changes, "'manhattan_f2': Blender's Voronoi searches only the 3×3×3 cells")
    assert f"(3D F2, Manhattan, Randomness 1) misses a nearer point at about " \
           f"{percent(facts['shares']['manhattan_f2'])} of shading points" in miss
    assert "about 2× slower" in _one(changes, "'manhattan_f2': Cellular Noise renders 3D Manhattan")


def test_randomness_dimensions_and_octaves_are_in_the_share(facts):
    two_d = _one(facts["changes"]["minkowski_2d_f2"], "'minkowski_2d_f2': Blender's")
    assert "only the 3×3 cells" in two_d and "Randomness 0.5" in two_d
    assert f"about {percent(facts['shares']['minkowski_2d_f2'])} of shading points" in two_d
    share = facts["shares"]["minkowski_f2"]
    octaves = _one(facts["changes"]["minkowski_f2_octaves"], "'minkowski_f2_octaves': Blender's")
    assert (f"in about {percent(share)} of the lookups of each octave, so at about "
            f"{percent(1 - (1 - share) ** 3)} of shading points over its 3 octaves") in octaves
    four_d = facts["changes"]["minkowski_4d_f2"]
    assert "only the 3×3×3×3 cells" in _one(four_d, "'minkowski_4d_f2': Blender's")
    assert "about 3-4×" in _one(four_d, "'minkowski_4d_f2': Cellular Noise renders 4D")


def test_a_linked_exponent_is_taken_at_its_worst(facts):
    changes = facts["changes"]["linked_exponent"]
    assert "(taking the linked Exponent as 0.5)" in _one(changes, "'linked_exponent': Blender's")
    slow = _one(changes, "'linked_exponent': Cellular Noise renders 3D Minkowski ")
    assert "with a linked Exponent up to about 2-2.5× slower than Blender's Voronoi (at Exponent 0.5;" in slow


@pytest.mark.parametrize("name", ["minkowski_2", "chebychev_f2", "euclidean_f1", "distance_to_edge"])
def test_exact_or_faster_settings_say_nothing(facts, name):
    """Minkowski 2 and Chebychev F2 (Blender's window misses below 1 in 10,000), Euclidean
    F1, a Minkowski Distance to Edge (no metric): nothing changes, nothing said."""
    assert facts["changes"][name] == []


def test_the_operator_shows_both_sentences(facts):
    warnings = [text for kind, text in facts["operator"] if kind == "WARNING"]
    for start in ("'selected': Blender's Voronoi searches only the 3×3×3 cells",
                  "'selected': Cellular Noise renders 3D Minkowski at Exponent 0.5"):
        assert any(text.startswith(start) for text in warnings), start
