"""Brute force: every leaf whose box could hold one of the n nearest points.

Independent of the traversal tables and orders; it shares only the grid's definition
(splits, feature points) with the reference. For each query an upper bound U on F_n
comes from n actual points (one leaf per level-0 cell of the 3^d block around q); a
level-0 cell in ring r lies at Chebyshev distance >= r - 1 + m0 from q, so the rings
with r - 1 + m0 < U hold every candidate. Those cells are expanded to their leaves,
keeping only boxes nearer than U, and the n smallest distances are taken.
"""
from __future__ import annotations

import itertools

import numpy as np

from .reference import EUCLIDEAN, Grid, Metric, Search, Settings, n_searched


def _first_leaf(grid: Grid, cells: np.ndarray):
    """A leaf inside each level-0 cell: follow child 0 until the cell does not split."""
    level = np.zeros(len(cells), dtype=np.int64)
    cells = cells.copy()
    pending = np.arange(len(cells))
    for k in range(grid.depth):
        split = grid.splits(cells[pending], k)
        pending = pending[split]
        cells[pending] *= 2
        level[pending] += 1
    return cells, level


def _block(d: int, r: int) -> np.ndarray:
    return np.array(list(itertools.product(range(-r, r + 1), repeat=d)), dtype=np.int64)


def brute_force(q: np.ndarray, s: Settings, chunk: int = 2048):
    """(best metric values (m, n), cells (m, n, d), levels (m, n), oracle visits (m,))."""
    m, d = q.shape
    n = n_searched(s.feature)
    grid, metric = Grid(s), Metric(s.metric, s.exponent)
    best = np.empty((m, n))
    best_cells = np.empty((m, n, d), dtype=np.int64)
    best_levels = np.empty((m, n), dtype=np.int64)
    visits = np.empty(m, dtype=np.int64)
    for start in range(0, m, chunk):
        sl = slice(start, min(start + chunk, m))
        best[sl], best_cells[sl], best_levels[sl], visits[sl] = _chunk(q[sl], n, grid, metric)
    return best, best_cells, best_levels, visits


def _chunk(q, n, grid: Grid, metric: Metric):
    m, d = q.shape
    helper = Search(q, n, grid, metric)  # for its box distance only
    c0 = np.floor(q).astype(np.int64)
    near = _block(d, 1)
    qi = np.repeat(np.arange(m), len(near))
    cells, level = _first_leaf(grid, (c0[:, None, :] + near[None]).reshape(-1, d))
    value = metric.value(grid.points(cells, level) - q[qi]).reshape(m, len(near))
    upper = np.sort(value, axis=1)[:, n - 1]
    u0 = q - c0
    m0 = np.minimum(u0, 1.0 - u0).min(axis=1)
    # rings r with lower bound r - 1 + m0 below U; metric >= Chebyshev
    cheb_upper = metric.distance(upper) if metric.code != EUCLIDEAN else np.sqrt(upper)
    radius = int(np.max(np.floor(cheb_upper + 1.0 - m0))) if m else 0
    offsets = _block(d, max(radius, 1))
    qi = np.repeat(np.arange(m), len(offsets))
    cells = (c0[:, None, :] + offsets[None]).reshape(-1, d)
    level = np.zeros(len(cells), dtype=np.int64)
    leaf_q, leaf_cells, leaf_level, leaf_box = [], [], [], []
    while len(qi):
        box = helper.box_value(qi, cells, level)
        keep = box < upper[qi]
        qi, cells, level, box = qi[keep], cells[keep], level[keep], box[keep]
        split = grid.splits(cells, level)
        leaf_q.append(qi[~split]); leaf_cells.append(cells[~split])
        leaf_level.append(level[~split]); leaf_box.append(box[~split])
        qi, cells, level = qi[split], cells[split], level[split]
        kids = np.array(list(itertools.product((0, 1), repeat=d)), dtype=np.int64)
        qi = np.repeat(qi, len(kids))
        cells = (2 * cells[:, None, :] + kids[None]).reshape(-1, d)
        level = np.repeat(level + 1, len(kids))
    qi = np.concatenate(leaf_q)
    cells = np.concatenate(leaf_cells)
    level = np.concatenate(leaf_level)
    box = np.concatenate(leaf_box)
    value = metric.value(grid.points(cells, level) - q[qi])
    order = np.lexsort((value, qi))
    qi, cells, level, value, box = qi[order], cells[order], level[order], value[order], box[order]
    first = np.searchsorted(qi, np.arange(m))
    take = first[:, None] + np.arange(n)[None]
    fn = value[take[:, -1]]
    visits = np.bincount(qi[box < fn[qi]], minlength=m)
    return value[take], cells[take], level[take], visits
