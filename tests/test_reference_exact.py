"""The traversals equal brute force, for every dimension, feature, metric and grid."""
import dataclasses
import os

import numpy as np
import pytest

import generator.reference as reference
from generator.oracle import brute_force
from generator.reference import Settings, query_points, sanitize, search
from generator.stats import random_queries
from generator.tables import tables

METRICS = {"euclidean": (0, 0.5), "manhattan": (1, 0.5), "chebyshev": (2, 0.5),
           "minkowski-0.5": (3, 0.5), "minkowski-3": (3, 3.0)}
SAMPLE = {2: 240, 3: 100, 4: 30}  # queries per case in make test; see test-exhaustive


def _check(settings, count, seed=3):
    s = sanitize(settings)
    vectors, w = random_queries(count, seed)
    q = query_points(vectors, w, s)
    truth = brute_force(q, s)[0]
    for traversal in (0, 1):
        found = search(q, dataclasses.replace(s, traversal=traversal))
        wrong = np.nonzero((found.best != truth).any(axis=1))[0]
        assert len(wrong) == 0, (
            f"{len(wrong)} of {count} queries differ from brute force ({settings}, traversal "
            f"{traversal}); first q={q[wrong[0]]}: {found.best[wrong[0]]} != {truth[wrong[0]]}")
    return truth


CASES = [(d, m, g, f) for d in (2, 3, 4) for m in METRICS for g in (0, 1) for f in range(4)]
# make test: every case in 2D and 3D, F1 and F4 in 4D (the reference is slowest there)
SAMPLE_CASES = [c for c in CASES if c[0] < 4 or c[3] in (0, 3)]


@pytest.mark.parametrize("d, metric, grid, feature", SAMPLE_CASES)
def test_traversals_equal_brute_force_sample(d, metric, grid, feature):
    kind, p = METRICS[metric]
    _check(Settings(dimensions=d, metric=kind, exponent=p, grid=grid, feature=feature,
                    max_depth=2, scale=1.0), SAMPLE[d])


@pytest.mark.parametrize("d", (2, 3, 4))
def test_deep_adaptive_grid_with_density_field_is_exact(d):
    _check(Settings(dimensions=d, grid=1, feature=3, max_depth=4 if d < 4 else 3,
                    split_probability=0.9, density_gradient=(0.05, -0.02, 0.01),
                    density_offset=0.5, scale=1.0, hash=1), SAMPLE[d])


@pytest.mark.exhaustive
@pytest.mark.parametrize("d, metric, grid, feature", CASES)
def test_traversals_equal_brute_force_exhaustive(d, metric, grid, feature):
    count = int(os.environ.get("CELLULAR_EXHAUSTIVE_QUERIES", "100000"))
    kind, p = METRICS[metric]
    for start in range(0, count, 5000):  # bounded memory
        _check(Settings(dimensions=d, metric=kind, exponent=p, grid=grid, feature=feature,
                        max_depth=2, scale=1.0), min(5000, count - start), seed=1000 + start)


def test_both_traversals_are_bit_identical():
    s = sanitize(Settings(dimensions=3, feature=3, grid=1))
    q = query_points(*random_queries(300, 5), s)
    a = search(q, s)
    b = search(q, dataclasses.replace(s, traversal=1))
    assert np.array_equal(a.best, b.best) and np.array_equal(a.cells, b.cells)
    assert a.visits.sum() < b.visits.sum()  # and the optimal order computes fewer points


def test_a_corrupted_order_is_caught(monkeypatch):
    """The comparison would fail if one table entry were wrong: move the first secondary
    neighbor of the canonical order to the end."""
    good = tables(2)
    order = good.optimal_orders.copy()
    row = list(order[0])
    first_secondary = next(n for n in row if not good.is_primary(n))
    row.remove(first_secondary)
    order[0] = row + [first_secondary]
    bad = dataclasses.replace(good, optimal_orders=order)
    monkeypatch.setattr(reference, "tables", lambda d: bad if d == 2 else tables(d))
    with pytest.raises(AssertionError, match="differ from brute force"):
        _check(Settings(dimensions=2, feature=1, scale=1.0), 2000)


def test_the_extension_search_is_what_makes_minkowski_exact():
    """With p = 0.5 the radius-2 neighborhood misses points (about 1% of 2D F4 queries)."""
    s = sanitize(Settings(dimensions=2, metric=3, exponent=0.5, feature=3, scale=1.0))
    q = query_points(*random_queries(2000, 9), s)
    truth = brute_force(q, s)[0]
    without = search(q, s, exact=False)
    assert (without.best != truth).any(axis=1).sum() > 0
    assert np.array_equal(search(q, s).best, truth)
