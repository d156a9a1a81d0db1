"""Brute force: every leaf whose box could hold one of the n nearest points.

Independent of the traversal tables, orders, thresholds and ring search; it shares only
the grid's definition (splits, feature points, box values in ``kernels``) with the
reference. For each query, placed where the shader places it (``reference.located``: the
local coordinate in its cell rounded to float32 and kept below 1, a shift of at most 6e-8
cells; the answer is exact for that point):
1. an upper bound U on F_n: the n-th smallest value of n actual points, one leaf in
   each level-0 cell of the 3^d block around q (in 1D the 5 cells around q);
2. every level-0 cell whose box value is <= U (the box of any nearer point is nearer
   still), enumerated over the block of Chebychev radius floor(distance(U)) + 2 axis by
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

from . import kernels, metrics
from .kernels import MAX_D, box_value, point_value, splits
from .reference import (BLENDER_EDGE_SEPARATION, BLENDER_HASHES, DISTANCE_TO_EDGE,
                        N_SPHERE_RADIUS, Settings, located, n_searched)


# A box's value and the value of a point on its boundary (Blender's placement puts points
# on cell corners at Randomness 0) are summed in other orders: the box may come out an ulp
# above the point. The brute force keeps boxes up to this factor above its bound.
SLACK = 1.0 + 1e-12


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
    """Level-0 cells (c, d) within Chebychev radius of c0 whose box value is <= bound."""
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
        gaps[k] = metrics.box_axis(P, gaps[k + 1], q, x, k, 1.0)
        if gaps[k] > bound * SLACK:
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
def _push_children(stack, stack_levels, top, parent, level, order):
    """Push the children of cell (parent, level) in ``order`` (the last pushed is popped
    first), the stack grown when full."""
    d = stack.shape[1]
    while top + len(order) > len(stack):
        stack = np.concatenate((stack, np.empty_like(stack)))
        stack_levels = np.concatenate((stack_levels, np.empty_like(stack_levels)))
    for c in order:
        for k in range(d):
            stack[top, k] = 2 * parent[k] + ((c >> k) & 1)
        stack_levels[top] = level + 1
        top += 1
    return stack, stack_levels, top


@njit(cache=True)
def _one(P, q, best, best_cells, best_levels):
    d = P.d
    c0 = np.floor(q).astype(np.int64)
    bound = _upper_bound(P, q, c0)
    reach = metrics.distance(P, bound)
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
        if box > nearest[P.n - 1] * SLACK:
            continue
        if splits(P, x, level):  # push the children, the nearest last (popped first)
            parent = x.copy()
            for c in range(1 << d):
                for k in range(d):
                    x[k] = 2 * parent[k] + ((c >> k) & 1)
                child_boxes[c] = box_value(P, q, x, level + 1)
            stack, stack_levels, top = _push_children(stack, stack_levels, top, parent, level,
                                                      np.argsort(child_boxes)[::-1])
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
    q = np.ascontiguousarray(located(q))
    m, d = q.shape
    n = n_searched(s.feature)
    best = np.empty((m, n))
    cells = np.empty((m, n, d), np.int64)
    levels = np.empty((m, n), np.int64)
    visits = np.empty(m, np.int64)
    kernels.in_threads(_all, kernels.params(s, n), q, outputs=(best, cells, levels, visits))
    return best, cells, levels, visits


# ---------------------------------------------------------------------------------------
# Smooth F1, Distance to Edge, N-Sphere Radius by brute force (docs/features.md): every
# leaf whose box is within the reach the feature needs, found from the brute-force F1
# and F2 above, each formula evaluated over all of them in plain loops.

@njit(cache=True)
def _leaves_within(P, q, bound):
    """Every leaf whose box value from q is <= bound: (cells (k, d), levels (k,))."""
    d = P.d
    c0 = np.floor(q).astype(np.int64)
    reach = metrics.distance(P, bound)
    roots = _level0_cells(P, q, c0, int(np.floor(reach)) + 2, bound)
    stack = roots.copy()
    stack_levels = np.zeros(len(roots), np.int64)
    top = len(roots)
    leaves = np.empty((64, d), np.int64)
    leaf_levels = np.empty(64, np.int64)
    count = 0
    x = np.zeros(MAX_D, np.int64)
    while top > 0:
        top -= 1
        x[:d] = stack[top]
        level = stack_levels[top]
        if box_value(P, q, x, level) > bound * SLACK:
            continue
        if splits(P, x, level):
            stack, stack_levels, top = _push_children(stack, stack_levels, top, x, level,
                                                      np.arange(1 << d))
            continue
        if count == len(leaves):
            leaves = np.concatenate((leaves, np.empty_like(leaves)))
            leaf_levels = np.concatenate((leaf_levels, np.empty_like(leaf_levels)))
        leaves[count] = x[:d]
        leaf_levels[count] = level
        count += 1
    return leaves[:count], leaf_levels[:count]


@njit(cache=True)
def _feature_one(P, q, feature, smoothness, separation, out_color, out_point):
    """(distance, random, radius, tie) of one query; colour and point into the outputs.
    tie: F1 and F2 are equal, so the nearest point (and N-Sphere Radius) is ambiguous."""
    d = P.d
    best = np.empty(2)
    best_cells = np.empty((2, d), np.int64)
    best_levels = np.empty(2, np.int64)
    _one(P, q, best, best_cells, best_levels)  # P.n == 2
    tie = best[1] - best[0] <= 1e-12 * max(1.0, best[1])
    x = np.zeros(MAX_D, np.int64)
    x[:d] = best_cells[0]
    p1 = np.zeros(MAX_D)
    kernels.feature_point(P, x, best_levels[0], p1)
    random = kernels.leaf_color_random(P, x, best_levels[0], out_color)
    out_point[:d] = p1[:d]
    point = np.zeros(MAX_D)
    if feature == N_SPHERE_RADIUS:
        around = np.empty(2)
        _one(P, p1[:d].copy(), around, best_cells, best_levels)
        # p1 itself is at 0; an exact tie at 0 (another point at p1) leaves 0 too
        return 0.0, random, np.sqrt(around[1]) / 2.0, tie
    f1 = metrics.distance(P, best[0])
    if feature == DISTANCE_TO_EDGE:
        x[:d] = best_cells[1]
        kernels.feature_point(P, x, best_levels[1], point)
        # A point p_i can only give a bisector nearer than E if d_i < d1 + 2 E. Start from
        # d1 + 2 e_2 >= d1 + 2 E (e_2 <= (d1 + d2) / 2); when the points found so far do
        # not bound E that tightly (under a Blender hash p_2 may be skipped as too close
        # to p1), search again farther, until the reach covers d1 + 2 E.
        reach = 2.0 * f1 + np.sqrt(best[1])
        while True:
            leaves, levels = _leaves_within(P, q, reach * reach * (1.0 + 1e-9))
            edge = np.inf
            for i in range(len(leaves)):
                x[:d] = leaves[i]
                kernels.feature_point(P, x, levels[i], point)
                gap = 0.0
                for k in range(d):
                    gap += (point[k] - p1[k]) ** 2
                if gap <= separation or (levels[i] == best_levels[0]
                                         and (leaves[i] == best_cells[0]).all()):
                    continue
                to_point = 0.0
                for k in range(d):
                    to_point += (point[k] - q[k]) ** 2
                edge = min(edge, max(to_point - best[0], 0.0) / (2.0 * np.sqrt(gap)))
            if f1 + 2.0 * edge <= reach:
                return edge, random, 0.0, tie
            reach = 2.0 * reach if edge == np.inf else f1 + 2.0 * edge
    # Smooth F1
    if smoothness == 0.0:
        return f1, random, 0.0, tie
    reach = f1 + smoothness
    leaves, levels = _leaves_within(P, q, metrics.term(P, reach) * (1.0 + 1e-9))
    weight_sum = 1.0
    color_sum = out_color.copy()
    point_sum = p1[:d].copy()
    random_sum = random
    color = np.zeros(3)
    diff = np.zeros(d)
    for i in range(len(leaves)):
        if levels[i] == best_levels[0] and (leaves[i] == best_cells[0]).all():
            continue
        x[:d] = leaves[i]
        kernels.feature_point(P, x, levels[i], point)
        for k in range(d):
            diff[k] = point[k] - q[k]
        t = (metrics.distance(P, metrics.value(P, diff)) - f1) / smoothness
        if t >= 1.0:
            continue
        weight = (1.0 - t) ** 2
        r = kernels.leaf_color_random(P, x, levels[i], color)
        weight_sum += weight
        color_sum += weight * color
        point_sum += weight * point[:d]
        random_sum += weight * r
    out_color[:] = color_sum / weight_sum
    out_point[:d] = point_sum / weight_sum
    return f1 - smoothness / 4.0 * (weight_sum - 1.0), random_sum / weight_sum, 0.0, tie


@njit(cache=True, nogil=True)
def _features(P, qs, feature, smoothness, separation, distance, color, point, random, radius,
              tie):
    for i in range(qs.shape[0]):
        distance[i], random[i], radius[i], tie[i] = _feature_one(
            P, qs[i], feature, smoothness, separation, color[i], point[i])


def brute_force_feature(q: np.ndarray, s: Settings) -> dict:
    """Smooth F1, Distance to Edge or N-Sphere Radius (settings s, sanitised) at q:
    distance, color, point (level-0 cell units), random, radius, and tie (F1 = F2)."""
    q = np.ascontiguousarray(located(q))
    m, d = q.shape
    out = {"distance": np.zeros(m), "color": np.zeros((m, 3)), "point": np.zeros((m, d)),
           "random": np.zeros(m), "radius": np.zeros(m), "tie": np.zeros(m, np.bool_)}
    separation = BLENDER_EDGE_SEPARATION if s.hash in BLENDER_HASHES else 0.0
    kernels.in_threads(_features, kernels.params(s, 2), q, s.feature, s.smoothness / 2.0,
                       separation, outputs=tuple(out.values()))
    return out
