"""The agreement with the reference notices a shader that is wrong in one small place.

Each mutant changes one thing in the generated shader (the first occurrence of a string,
which is in the 2D code the probe renders); the 2D agreement on a few hundred queries must
then fail. A mutant whose string is gone fails loudly, so the list follows the emitter.
"""
from __future__ import annotations

import pytest

from cycles_probe import SHADER_PATH, compare_all, probe
from test_osl_agrees_with_reference import random_queries

MUTANTS = {
    "hash constant": ("1013904223", "1013904225"),
    # the canonical region's row of the per-region order (2D reads region_order_2d)
    "order table entry": ("int region_order_2d(int i)\n{\n    int table[160] = {\n"
                          "        4194323, 4202522, 65563, 4206602, 61451,",
                          "int region_order_2d(int i)\n{\n    int table[160] = {\n"
                          "        4194323, 4202522, 65563, 4206602, 4206602,"),
    "stop condition": (
        "if (nth_value(settings.n, nearest) <= neighbor_gap_2d(settings, query, offset_x, offset_y)) {",
        "if (nth_value(settings.n, nearest) <= 2.0 * neighbor_gap_2d(settings, query, offset_x, offset_y)) {"),
    # the query's region: which row of the per-region order it reads
    "region row": ("query.row = (rank_code * 4 + query.flip_x + 2 * query.flip_y)",
                   "query.row = (rank_code * 4 + query.flip_y + 2 * query.flip_x)"),
    # the unrolled insertion into the n best (slot 1 compared with the wrong slot)
    "insertion": ("    if (n > 1) {\n        if (value >= nearest.value_0) {",
                  "    if (n > 1) {\n        if (value >= nearest.value_1) {"),
}


@pytest.mark.slow
@pytest.mark.parametrize("mutant", list(MUTANTS))
def test_a_corrupted_shader_is_detected(tmp_path, mutant):
    old, new = MUTANTS[mutant]
    source = SHADER_PATH.read_text()
    assert old in source, f"mutation {mutant!r}: {old!r} is no longer in the shader"
    corrupted = tmp_path / "corrupted.osl"
    corrupted.write_text(source.replace(old, new, 1))
    combos = [{"Dimensions": 2, "Feature": f, "Grid": g} for f in range(4) for g in (0, 1)]
    result = probe(combos, random_queries(400, seed=5), shader_path=corrupted)
    failing = sum(int(c.failing.sum()) for c in compare_all(result))
    assert failing > 0, f"the agreement test does not notice the {mutant} mutation"
