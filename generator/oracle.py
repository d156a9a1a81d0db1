"""Brute force: every leaf whose box could hold one of the n nearest points.

Independent of the traversal tables, orders, thresholds and ring search; it shares only
the grid's definition (splits, feature points, box values in ``kernels``) with the
reference. For each query:
1. an upper bound U on F_n: the n-th smallest value of n actual points, one leaf in
   each level-0 cell of the 3^d block around q (in 1D the 5 cells around q);
2. every level-0 cell whose box value is <= U (the box of any nearer point is nearer
   still), enumerated over the block of Chebyshev radius floor(distance(U)) + 2 axis by
   axis, a block of cells dropped once its gaps on the axes chosen so far exceed U;
3. those cells, nearest box first, expanded depth first to their leaves, dropping
   boxes farther than the n-th smallest point value found so far (at most U);
4. the n smallest point values of all those leaves, sorted.
``visits`` counts the leaves whose box is nearer than the true F_n: any exact method
must compute their points.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from . import kernels
from .kernels import MAX_D, box_value, point_value, splits
from .reference import CHEBYSHEV, EUCLIDEAN, MANHATTAN, Settings, n_searched


@njit(cache=True)
def _upper_bound(P, q, c0):
    """The n-th smallest point value over one leaf (child 0 down) per cell of the 3^d block."""
    side = 5 if P.d == 1 else 3  # 1D: 3 cells hold fewer than n = 4 points
    values = np.empty(side ** P.d)
    x = np.zeros(MAX_D, np.int64)
    for b in range(side ** P.d):
        for k in range(P.d):
            x[k] = c0[k] + (b // side ** k) % side - side // 2
        level = 0
        while splits(P, x, level):
            x[:P.d] *= 2
            level += 1
        values[b] = point_value(P, q, x, level)
    return np.sort(values)[P.n - 1]


@njit(cache=True)
def _level0_cells(P, q, c0, radius, bound):
    """Level-0 cells (c, d) within Chebyshev radius of c0 whose box value is <= bound."""
    d = P.d
    found = np.empty((64, d), np.int64)
    count = 0
    x = np.zeros(MAX_D, np.int64)
    gaps = np.zeros(MAX_D + 1)  # gaps[k]: value of the gaps on axes k..d-1
    k = d - 1
    x[k] = c0[k] - radius - 1
    while k < d:
        x[k] += 1
        if x[k] > c0[k] + radius:
            k += 1
            continue
        gap = kernels.axis_gap(q[k], float(x[k]), 1.0)
        gaps[k] = kernels.combine(P, gaps[k + 1], kernels.term(P, gap))
        if gaps[k] > bound:
            continue
        if k > 0:
            k -= 1
            x[k] = c0[k] - radius - 1
            continue
        if count == len(found):
            found = np.concatenate((found, np.empty_like(found)))
        found[count] = x[:d]
        count += 1
    return found[:count]


@njit(cache=True)
def _one(P, q, best, best_cells, best_levels):
    d = P.d
    c0 = np.floor(q).astype(np.int64)
    bound = _upper_bound(P, q, c0)
    if P.metric == EUCLIDEAN:
        reach = np.sqrt(bound)
    elif P.metric == MANHATTAN or P.metric == CHEBYSHEV:
        reach = bound
    else:
        reach = bound ** (1.0 / P.p)
    cells = _level0_cells(P, q, c0, int(np.floor(reach)) + 2, bound)
    # nearest level-0 cells first, so that the running bound shrinks early
    boxes = np.empty(len(cells))
    x = np.zeros(MAX_D, np.int64)
    for i in range(len(cells)):
        x[:d] = cells[i]
        boxes[i] = box_value(P, q, x, 0)
    cells = cells[np.argsort(boxes)[::-1]].copy()
    stack, stack_levels, top = cells, np.zeros(len(cells), np.int64), len(cells)
    nearest = np.full(P.n, bound)  # the n smallest point values so far, ascending
    leaves = np.empty((64, d), np.int64)
    leaf_levels = np.empty(64, np.int64)
    leaf_boxes = np.empty(64)
    leaf_values = np.empty(64)
    count = 0
    child_boxes = np.empty(1 << d)
    while top > 0:
        top -= 1
        x[:d] = stack[top]
        level = stack_levels[top]
        box = box_value(P, q, x, level)
        if box > nearest[P.n - 1]:
            continue
        if splits(P, x, level):  # push the children, the nearest last (popped first)
            while top + (1 << d) > len(stack):
                stack = np.concatenate((stack, np.empty_like(stack)))
                stack_levels = np.concatenate((stack_levels, np.empty_like(stack_levels)))
            parent = x.copy()
            for c in range(1 << d):
                for k in range(d):
                    x[k] = 2 * parent[k] + ((c >> k) & 1)
                child_boxes[c] = box_value(P, q, x, level + 1)
            for c in np.argsort(child_boxes)[::-1]:
                for k in range(d):
                    stack[top, k] = 2 * parent[k] + ((c >> k) & 1)
                stack_levels[top] = level + 1
                top += 1
            continue
        if count == len(leaves):
            leaves = np.concatenate((leaves, np.empty_like(leaves)))
            leaf_levels = np.concatenate((leaf_levels, np.empty_like(leaf_levels)))
            leaf_boxes = np.concatenate((leaf_boxes, np.empty_like(leaf_boxes)))
            leaf_values = np.concatenate((leaf_values, np.empty_like(leaf_values)))
        value = point_value(P, q, x, level)
        leaves[count] = x[:d]
        leaf_levels[count] = level
        leaf_boxes[count] = box
        leaf_values[count] = value
        count += 1
        j = P.n - 1
        if value < nearest[j]:
            while j > 0 and nearest[j - 1] > value:
                nearest[j] = nearest[j - 1]
                j -= 1
            nearest[j] = value
    order = np.argsort(leaf_values[:count], kind="mergesort")[:P.n]
    for j in range(P.n):
        best[j] = leaf_values[order[j]]
        best_cells[j] = leaves[order[j]]
        best_levels[j] = leaf_levels[order[j]]
    return np.sum(leaf_boxes[:count] < best[P.n - 1])


@njit(cache=True, nogil=True)
def _all(P, qs, best, cells, levels, visits):
    for i in range(qs.shape[0]):
        visits[i] = _one(P, qs[i], best[i], cells[i], levels[i])


def brute_force(q: np.ndarray, s: Settings):
    """(best metric values (m, n), cells (m, n, d), levels (m, n), oracle visits (m,))."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    m, d = q.shape
    n = n_searched(s.feature)
    best = np.empty((m, n))
    cells = np.empty((m, n, d), np.int64)
    levels = np.empty((m, n), np.int64)
    visits = np.empty(m, np.int64)
    kernels.in_threads(_all, kernels.params(s, n), q, outputs=(best, cells, levels, visits))
    return best, cells, levels, visits
