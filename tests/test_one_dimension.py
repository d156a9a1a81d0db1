"""1D (Dimensions 1D): cells along W alone, exact, through the same traversal as 2D-4D.

The query is W x Scale (the Vector is ignored, as in Blender's 1D); every metric is |dx|;
Position is (0, 0, 0) and W the chosen point's W. The reference equals the brute-force
oracle on the uniform and the adaptive grid (binary splits), for every hash, feature and
traversal; the OSL rendered by Cycles equals the reference.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from addon import vocabulary as vocab
from generator.oracle import brute_force
from generator.reference import Settings, evaluate, query_points, sanitize, search
from tests.probe.cache import compare_all
from tests.probe.runner import probe

HASHES = [c.code for c in vocab.HASH.choices]


def one_dimension_settings():
    for i, (hash_code, feature, grid, traversal) in enumerate(itertools.product(
            HASHES, range(5), (0, 1), (0, 1))):
        yield Settings(dimensions=1, hash=hash_code, feature=feature, grid=grid,
                       traversal=traversal, max_depth=(2, 4)[i % 2], seed=i % 5,
                       split_probability=(0.5, 0.9)[i % 2],
                       density_gradient=((0.0, 0.0, 0.0), (0.3, 0.0, 0.0))[i % 2],
                       randomness=(1.0, 0.0, 0.6)[i % 3])


def test_reference_equals_the_oracle_in_1d():
    rng = np.random.default_rng(1)
    w = np.concatenate([rng.uniform(-20.0, 20.0, 400), np.round(rng.uniform(-4, 4, 100) * 16) / 16,
                        rng.uniform(-1e6, 1e6, 20)])
    vectors = np.zeros((len(w), 3))
    checked = 0
    for s in one_dimension_settings():
        s = sanitize(s)
        q = query_points(vectors, w, s)
        assert q.shape == (len(w), 1)
        found = search(q, s)
        best, cells, levels, _ = brute_force(q, s)
        assert np.array_equal(found.best, best), s
        if s.randomness > 0:  # (Randomness 0 puts points at equal distances: ties)
            assert np.array_equal(found.levels, levels), s
        checked += 1
    assert checked == len(HASHES) * 20


def test_1d_takes_w_alone_and_reports_the_point_on_w():
    rng = np.random.default_rng(2)
    w = rng.uniform(-5.0, 5.0, 200)
    base = evaluate(rng.uniform(-5, 5, (200, 3)), w, Settings(dimensions=1))
    other = evaluate(rng.uniform(-5, 5, (200, 3)), w, Settings(dimensions=1, metric=3, exponent=3.0))
    for key in base:
        assert np.array_equal(base[key], other[key]), key  # neither Vector nor metric matter
    assert np.all(base["position"] == 0.0)
    q = (w.astype(np.float32) * np.float32(5.0)).astype(np.float64)
    assert np.allclose(base["distance"], np.abs(base["w"] * 5.0 - q), atol=1e-9)
    # and the chosen point is a real one: nearer than the cell's own point
    assert np.all(base["distance"] < 1.0)


def osl_combinations() -> list:
    combos = []
    for i, (hash_code, feature, grid) in enumerate(itertools.product(HASHES, range(5), (0, 1))):
        combos.append({"Dimensions": 1, "Hash": hash_code, "Feature": feature, "Grid": grid,
                       "Traversal": i % 2, "Seed": i % 3, "Metric": i % 4,
                       "MaxDepth": (2, 4)[i % 2], "SplitProbability": 0.7,
                       "Randomness": (1.0, 0.8)[i % 2]})
    return combos


def one_dimension_queries(n: int = 200) -> np.ndarray:
    rng = np.random.default_rng(3)
    q = rng.uniform(-4.0, 4.0, (n, 4))
    q[: n // 4, 3] = np.round(q[: n // 4, 3] * 64) / 64  # on cell faces of every level
    q[n // 4: n // 2, 3] *= 1e4
    return q.astype(np.float32)


@pytest.mark.slow
def test_osl_agrees_with_the_reference_in_1d():
    result = probe(osl_combinations(), one_dimension_queries())
    failures, ties = [], 0
    for combo, comparison in zip(result.combinations, compare_all(result)):
        ties += int(comparison.ties.sum())
        if comparison.failing.any():
            failures.append(f"{combo}: {int(comparison.failing.sum())}\n" + comparison.example(2))
        assert np.all(comparison.values["Position"] == 0.0), combo
    assert not failures, "\n".join(failures[:10])
    assert ties <= 2, ties
