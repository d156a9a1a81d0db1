"""The agreement with the reference notices a shader that is wrong in one small place.

Each mutant changes one thing in the generated shader (the first occurrence of a string
after a marker: the 2D code the probe renders, or PCG3D, the hash 2D uses); the 2D
agreement on a few hundred queries must then fail. A mutant whose string is gone fails
loudly, so the list follows the emitter.
"""
from __future__ import annotations

import pytest

from tests.probe.cache import compare_all
from tests.probe.runner import SHADER_PATH, probe
from test_osl_agrees_with_reference import random_queries

MUTANTS = {
    "hash constant": ("1013904223", "1013904225", "void pcg3d("),
    # the canonical region's row of the per-region order (2D reads region_order_2d)
    "order table entry": ("int region_order_2d(int i)\n{\n    int table[160] = {\n"
                          "        4194323, 4202522, 65563, 4206602, 61451,",
                          "int region_order_2d(int i)\n{\n    int table[160] = {\n"
                          "        4194323, 4202522, 65563, 4206602, 4206602,"),
    "stop condition": ("= neighbor_gap_2d(settings, query, offset_x, offset_y);",
                       "= 2.0 * neighbor_gap_2d(settings, query, offset_x, offset_y);"),
    # a neighbor's gap computed from its offset: the far side of a negative slab's cell
    "gap of a slab": ("local - float(offset + 1)) * size", "local - float(offset)) * size",
                      "float gap_term("),
    # Worley's order skips ring 2 once F_n is within its gap (made 4 times too eager)
    "worley ring 2": ("<= query.ring2_gap) {", "<= 4.0 * query.ring2_gap) {"),
    # the rings entered only when F_n exceeds the bound of everything outside (too high)
    "ring entry": ("query.outside = min(", "query.outside = 4.0 * min("),
    # a ring's axis given up once a cell's gap reaches F_n on its negative side too (where
    # the gaps still shrink toward the query)
    "ring axis cut": ("                if (walk.ring_x > 0)\n                    walk.ring_x = walk.ring;",
                      "                if (walk.ring_x > -walk.ring - 1)\n                    walk.ring_x = walk.ring;"),
    # Manhattan's block (metrics.window_walk): x's far side never stepped to, and the rest
    # of the block skipped while F_n still reaches ring 2
    "block offsets": ("((step_x & 1) ? near_x : -near_x)", "((step_x & 1) ? near_x : near_x)"),
    "window exit": ("<= chebychev_bound(settings, 1.0 + query.margin))",
                    "<= chebychev_bound(settings, 2.0 + query.margin))"),
    # Minkowski p < 1's block (metrics.star_walk) cut to the 3^d window, Blender's extent
    "star block extent": ("visit_block_2d(settings, query, walk, 1, 2 * settings.ring_limit + 1,",
                          "visit_block_2d(settings, query, walk, 1, 3,"),
    # the query's region: which row of the per-region order it reads
    "region row": ("query.row = (rank_code * 4 + query.flip_x + 2 * query.flip_y)",
                   "query.row = (rank_code * 4 + query.flip_y + 2 * query.flip_x)"),
    # the unrolled insertion into the n best (slot 1 compared with the wrong slot)
    "insertion": ("    if (n > 1) {\n        if (value >= nearest.value_0) {",
                  "    if (n > 1) {\n        if (value >= nearest.value_1) {"),
    # Distance to Edge's shrinking bound d1 + 2 E (triangle inequality) made too tight
    "edge bound": ("float bound = nearest.f1 + 2.0 * edge;", "float bound = nearest.f1 + 0.5 * edge;"),
    # Smooth F1 on the adaptive grid: a coarse leaf counted once per neighbor reaching it
    "coarse leaf once": (": (home_x != walk.via_x || home_y != walk.via_y))", ": 0)"),
    # octaves: the fractional last octave taken whole
    "fractional octave": ("float remainder = detail - floor(detail);", "float remainder = 1.0;"),
    # N-Sphere Radius: p1 itself taken as its own nearest point
    "n-sphere point": ("return;  // N-Sphere Radius: p1 itself", ";  // N-Sphere Radius: p1 itself"),
}
MUTANTS.update({
    # the Noise density read at the cell's corner, not its centre
    "noise density at the corner": ("(float(cell_x) + 0.5) * size * settings.noise_scale",
                                    "float(cell_x) * size * settings.noise_scale"),
    # the density image read with t from the other end (every 2D variant shares the lookup)
    "image rows flipped": ("float t = top_down ? (h - float(j) - 0.5) / h : (float(j) + 0.5) / h;",
                           "float t = top_down ? (float(j) + 0.5) / h : (h - float(j) - 0.5) / h;",
                           "float density_image_texel("),
})
SECTION_2D = "// ---- 2D tables"  # where the 2D code starts (after 1D's)
# 2D, every feature and grid, Worley's order, Manhattan, Minkowski, octaves, and a finely split
# adaptive grid for Smooth F1
COMBINATIONS = ([{"Dimensions": 2, "Feature": f, "Grid": g} for f in range(8) for g in (0, 1)]
                + [{"Dimensions": 2, "Feature": f, "Traversal": 1} for f in (0, 3)]
                # Manhattan F3, F4: points the rings find (not under Euclidean in 2D)
                + [{"Dimensions": 2, "Feature": f, "Metric": 1, "Grid": g} for f in (2, 3) for g in (0, 1)]
                # Minkowski 0.5, whose star-shaped ball the block follows (metrics.star_walk)
                + [{"Dimensions": 2, "Feature": f, "Metric": 3, "Exponent": 0.5} for f in (0, 3)]
                + [{"Dimensions": 2, "Feature": f, "Detail": 2.5} for f in (0, 6)]
                + [{"Dimensions": 2, "Feature": 5, "Grid": 1, "MaxDepth": 3,
                    "SplitProbability": 0.7, "Scale": 1.0}]
                # the directed densities (the image: tests/density_images.py, one per render)
                + [{"Dimensions": 2, "Feature": f, "Grid": 1, "MaxDepth": 3, "SplitProbability": 0.9,
                    "Density": density, "NoiseScale": 1.5, "NoiseContrast": 3.0,
                    "ImageScale": 0.2, "ImageOffset": [0.5, 0.5, 0.0]}
                   for f in (0, 1) for density in (1, 2)])


@pytest.fixture(scope="module")
def combinations(tmp_path_factory) -> list:
    from tests.density_images import density_test_image
    image = str(density_test_image(tmp_path_factory.mktemp("mutants") / "mask.png"))
    return [{**combo, "DensityImage": image} for combo in COMBINATIONS]


@pytest.mark.slow
def test_the_unmutated_shader_agrees(combinations):
    """Else every mutant would be "detected"."""
    result = probe(combinations, random_queries(400, seed=5))
    assert sum(int(c.failing.sum()) for c in compare_all(result)) == 0


@pytest.mark.slow
@pytest.mark.parametrize("mutant", list(MUTANTS))
def test_a_corrupted_shader_is_detected(tmp_path, mutant, combinations):
    old, new, after = (*MUTANTS[mutant], SECTION_2D)[:3]
    source = SHADER_PATH.read_text()
    start = source.find(after)
    assert start >= 0 and old in source[start:], (
        f"mutation {mutant!r}: {old!r} is no longer in the shader after {after!r}")
    corrupted = tmp_path / "corrupted.osl"
    corrupted.write_text(source[:start] + source[start:].replace(old, new, 1))
    result = probe(combinations, random_queries(400, seed=5), shader_path=corrupted)
    failing = sum(int(c.failing.sum()) for c in compare_all(result))
    assert failing > 0, f"the agreement test does not notice the {mutant} mutation"
