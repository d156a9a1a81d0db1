"""The traversal tables: sizes of the paper, permutations, and safe optimal orders."""
import itertools

import numpy as np
import pytest

from generator.tables import DIMENSIONS, canonical_to_real, region_of, tables

# (neighbors, primaries, regions); 1D (not in the paper): +-1, +-2, two half-cells
PAPER_SIZES = {1: (4, 4, 2), 2: (20, 8, 8), 3: (116, 12, 48), 4: (608, 16, 384)}


@pytest.mark.parametrize("d", DIMENSIONS)
def test_table_sizes_match_the_paper(d):
    T = tables(d)
    assert (T.n_neighbors, T.n_primaries, T.n_regions) == PAPER_SIZES[d]
    assert T.optimal_orders.shape == (PAPER_SIZES[d][2], PAPER_SIZES[d][0])
    assert T.depth_orders.shape == (PAPER_SIZES[d][0], 2 ** d)


@pytest.mark.parametrize("d", DIMENSIONS)
def test_neighborhood_is_radius_two_without_corners(d):
    """Without the 2^d corners in 2D-4D; in 1D the whole block -2..2 (its ends are on the
    axis: primaries, and the exactness rings do not visit them again)."""
    T = tables(d)
    expected = {o for o in itertools.product(range(-2, 3), repeat=d)
                if any(o) and (d == 1 or not all(abs(c) == 2 for c in o))}
    assert {tuple(o) for o in T.neighbors} == expected
    for i, o in enumerate(T.neighbors):
        on_axis = np.count_nonzero(o) == 1
        assert T.is_primary(i) == on_axis


@pytest.mark.parametrize("d", DIMENSIONS)
def test_every_order_is_a_permutation_of_all_neighbors(d):
    T = tables(d)
    everyone = np.arange(T.n_neighbors)
    for order in T.optimal_orders:
        assert np.array_equal(np.sort(order), everyone)
    assert np.array_equal(np.sort(T.worley_order), everyone)
    for children in T.depth_orders:
        assert np.array_equal(np.sort(children), np.arange(2 ** d))


@pytest.mark.parametrize("d", DIMENSIONS)
def test_region_numbering_round_trips(d):
    T = tables(d)
    assert np.array_equal(region_of(T.region_centres), np.arange(T.n_regions))
    # every region's order is the canonical order seen through the region's symmetry
    for r in range(0, T.n_regions, max(1, T.n_regions // 24)):
        mapped = [T.neighbor_id(canonical_to_real(T.neighbors[n], r, d)) for n in T.canonical_order]
        assert np.array_equal(T.optimal_orders[r], mapped)


def _box_chebychev(u, offsets):
    """(K, N): Chebychev distance from points u (K, d) to the boxes of offsets (N, d)."""
    o = offsets[None, :, :]
    uu = u[:, None, :]
    gap = np.where(o > 0, o - uu, np.where(o < 0, uu - o - 1, 0.0))
    return gap.max(axis=2)


def _points_in_region(d, region, count, rng):
    """Uniform samples of one region: canonical samples mapped by its symmetry."""
    w = np.sort(rng.uniform(0.0, 0.5, (count, d)), axis=1)[:, ::-1]   # canonical: w0 >= w1 >= ...
    real = np.array([canonical_to_real(row, region, d) for row in w])
    return 0.5 + real


@pytest.mark.parametrize("d", DIMENSIONS)
def test_optimal_orders_are_safe_to_stop_at_every_primary(d):
    """Stopping before a primary neighbor once F_n <= its threshold is exact: no neighbor
    after it in the order has a box nearer than that threshold, anywhere in the region."""
    T = tables(d)
    rng = np.random.default_rng(d)
    samples = {1: 400, 2: 400, 3: 120, 4: 12}[d]
    for region in range(T.n_regions):
        u = _points_in_region(d, region, samples, rng)
        assert np.all(region_of(u) == region)
        box = _box_chebychev(u, T.neighbors[T.optimal_orders[region]])
        later_min = np.minimum.accumulate(box[:, ::-1], axis=1)[:, ::-1]
        for k, nid in enumerate(T.optimal_orders[region][:-1]):
            if T.is_primary(nid):
                assert np.all(later_min[:, k + 1] >= box[:, k] - 1e-12), (region, k, nid)


@pytest.mark.parametrize("d", DIMENSIONS)
def test_orders_are_sorted_by_chebychev_distance_from_the_region_centre(d):
    T = tables(d)
    for region in range(0, T.n_regions, max(1, T.n_regions // 16)):
        centre = T.region_centres[region][None]
        order = T.optimal_orders[region]
        box = _box_chebychev(centre, T.neighbors[order])[0]
        assert np.all(np.diff(box) >= -1e-12)
        ties = np.isclose(box[:-1], box[1:])
        primary = np.array([T.is_primary(n) for n in order])
        # on ties, a primary never comes after a secondary
        assert not np.any(ties & ~primary[:-1] & primary[1:])


@pytest.mark.parametrize("d", DIMENSIONS)
def test_depth_orders_visit_nearer_children_first(d):
    T = tables(d)
    centre = T.region_centres[0]
    for nid, children in enumerate(T.depth_orders):
        o = T.neighbors[nid]
        lo = np.array([[o[k] + 0.5 * ((c >> k) & 1) for k in range(d)] for c in children])
        gap = np.maximum(np.maximum(lo - centre, centre - lo - 0.5), 0.0).max(axis=1)
        assert np.all(np.diff(gap) >= -1e-12), nid


@pytest.mark.parametrize("d", DIMENSIONS)
def test_worley_order_goes_shell_by_shell(d):
    T = tables(d)
    offsets = T.neighbors[T.worley_order]
    ring = np.abs(offsets).max(axis=1)
    nonzero = np.count_nonzero(offsets, axis=1)
    assert np.all(np.diff(ring) >= 0)
    inner = ring == 1
    assert np.all(np.diff(nonzero[inner]) >= 0)  # faces, then edges, then corners
