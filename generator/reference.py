"""The reference model: exact F1-F4 on the uniform and adaptive grids, one query at a time.

It follows, step for step, the traversal the OSL shader runs (so it also counts the cells
whose feature point is computed), and uses the same tables (``tables``) and hashes
(``hashes``, compiled by ``kernels``). The settings are sanitised exactly as in the
shader (``sanitize``). The traversal is scalar code per query, compiled with numba
(``kernels`` explains the cache), in the order of the steps below.

Traversal of one query q (in cell units, q = Vector * Scale):
1. Locate the leaf (cell c, level l) that holds q: descend while the cell splits.
2. Visit the own leaf, then the level-l neighbors, either in the *optimal order* of
   q's region (stop before a primary neighbor once F_n <= its threshold) or in
   *Worley's* fixed order (skip a neighbor once F_n <= the metric value of its box:
   per-axis gaps 0 for offset 0, |o| - 1 + u for o < 0, o - u for o > 0, times the leaf
   size). A neighbor whose ancestor is a coarser leaf contributes that leaf's point (once:
   a point already among the n best is not inserted again); a neighbor that splits is
   searched depth first, children in depth order, skipping boxes farther than F_n.
3. Exactness: if F_n exceeds the Chebyshev distance to everything outside the radius-2
   neighborhood (the 2^d corners and ring 3), search level-0 cells ring by ring (with the
   metric's own box distance) until the ring's lower bound reaches F_n. Each level-0
   cell holds at least one point, so F_n < 2 d^(1/p) and at most floor(2 d^(1/p)) + 2
   rings are needed: the search is bounded.

Distances are kept in "metric value" form (squared for Euclidean, sum of |x|^p for
Minkowski), and thresholds are converted to it, so the loop needs no roots.
"""
from __future__ import annotations

from dataclasses import dataclass, field, make_dataclass, replace

import numpy as np
from numba import njit

from . import kernels
from .kernels import (MAX_D, box_value, from_chebyshev, insert, point_value, splits,
                      level_size)
from .tables import tables

from addon import vocabulary as vocab
from addon.vocabulary import COORD_LIMIT, EXPONENT_RANGE, MAX_DEPTH  # noqa: F401 (re-exported)

EUCLIDEAN, MANHATTAN, CHEBYSHEV, MINKOWSKI = (kernels.EUCLIDEAN, kernels.MANHATTAN,
                                              kernels.CHEBYSHEV, kernels.MINKOWSKI)
F2_MINUS_F1 = vocab.FEATURE.code("F2_F1")
SMOOTH_F1 = vocab.FEATURE.code("SMOOTH_F1")
ADAPTIVE = vocab.GRID.code("ADAPTIVE")
WORLEY = vocab.TRAVERSAL.code("WORLEY")


def _settings_fields():
    """(field name, type, default) per shader setting: the OSL parameters, snake_case."""
    for name, default in vocab.shader_defaults().items():
        kind = {"int": int, "float": float}.get(vocab.shader_type(name), tuple)
        yield vocab.snake(name), kind, field(default=default)


Settings = make_dataclass("Settings", list(_settings_fields()), frozen=True)
Settings.__doc__ = ("Shader inputs, named as the OSL parameters in snake_case (menus as "
                    "codes); fields and defaults come from addon/vocabulary.py.")


def sanitize(s) -> "Settings":
    """Out-of-range settings become defined values (the shader does the same, see the
    rules in addon/vocabulary.py); MaxDepth is 0 unless the grid is adaptive."""
    clean = {vocab.snake(name): vocab.sanitize(name, getattr(s, vocab.snake(name)))
             for name in vocab.shader_defaults()}
    if clean["grid"] != ADAPTIVE:
        clean["max_depth"] = 0
    if clean["dimensions"] == 1:  # one axis: every metric is |dx| (Manhattan's value is exact)
        clean["metric"] = MANHATTAN
    return replace(s, **clean)


def n_searched(feature: int) -> int:
    return 2 if feature == F2_MINUS_F1 else feature + 1


def query_points(vectors, w, s: Settings) -> np.ndarray:
    """Query points in cell units, as float32 like the shader: (N, d) float64 array."""
    v = np.asarray(vectors, dtype=np.float32).reshape(-1, 3)
    if s.dimensions == 1:  # W alone, as Blender's 1D
        comps = [np.broadcast_to(np.asarray(w, dtype=np.float32).reshape(-1), (len(v),))]
        q = np.stack(comps, axis=1) * np.float32(s.scale)
        q = np.where(np.isfinite(q), q, np.float32(0.0))
        return np.clip(q, -COORD_LIMIT, COORD_LIMIT).astype(np.float64)
    comps = [v[:, 0], v[:, 1]]
    if s.dimensions >= 3:
        comps.append(v[:, 2])
    if s.dimensions == 4:
        comps.append(np.asarray(w, dtype=np.float32).reshape(-1))
    q = np.stack(comps, axis=1) * np.float32(s.scale)
    q = np.where(np.isfinite(q), q, np.float32(0.0))
    return np.clip(q, -COORD_LIMIT, COORD_LIMIT).astype(np.float64)


class Metric:
    """Distances of difference vectors in a metric, and metric values back to distances."""

    def __init__(self, code: int, exponent: float):
        self.code, self.p = code, float(exponent)  # code: the Metric setting

    def value(self, diff: np.ndarray) -> np.ndarray:
        diff = np.asarray(diff, dtype=np.float64)
        flat = np.ascontiguousarray(diff.reshape(-1, diff.shape[-1]))
        return kernels.metric_values(flat, self.code, self.p).reshape(diff.shape[:-1])

    def distance(self, value):
        if self.code == EUCLIDEAN:
            return np.sqrt(value)
        if self.code == MINKOWSKI:
            return value ** (1.0 / self.p)
        return value


@dataclass
class Search:
    """The n best (metric value, leaf) per query, with visit counts."""
    best: np.ndarray     # (m, n) metric values, ascending
    cells: np.ndarray    # (m, n, d) leaf cells
    levels: np.ndarray   # (m, n) leaf levels (-1: none)
    visits: np.ndarray   # (m,) cells whose feature point was computed
    params: kernels.Params

    @property
    def fn(self) -> np.ndarray:
        return self.best[:, -1]


# ------------------------------------------------------------- one query, compiled ------

@njit(cache=True)
def _candidate(P, q, x, level, B):
    """Compute the point of leaf (x, level) and insert it among the n best."""
    best, best_cells, best_levels, visits = B
    visits[0] += 1
    insert(best, best_cells, best_levels, point_value(P, q, x, level), x, level, P.d)


@njit(cache=True)
def _child_bit(c, k, frame):
    """Bit on real axis k of canonical child c: the canonical axis of k, maybe flipped."""
    canonical_axis, flip = frame[0, k], frame[1, k]
    return ((c >> canonical_axis) & 1) ^ flip


@njit(cache=True)
def _visit_cell(P, q, x, level, child_order, frame, B, path, next_child):
    """Cell (x, level) whose ancestors all split: its leaf, or its subtree depth first.
    Children in child_order (canonical child ids, mapped by frame), boxes farther than
    F_n skipped. path and next_child are the explicit stack, as in the OSL."""
    if not splits(P, x, level):
        _candidate(P, q, x, level, B)
        return
    best = B[0]
    path[0, :] = x
    next_child[0] = 0
    top = 0
    while top >= 0:
        j = next_child[top]
        if j == len(child_order):  # subtree done: back to the parent
            top -= 1
            continue
        next_child[top] = j + 1
        child = path[top + 1]
        for k in range(P.d):
            child[k] = 2 * path[top, k] + _child_bit(child_order[j], k, frame)
        lev = level + top + 1
        if box_value(P, q, child, lev) >= best[P.n - 1]:
            continue
        if splits(P, child, lev):
            top += 1
            next_child[top] = 0
        else:
            _candidate(P, q, child, lev, B)


@njit(cache=True)
def _visit_neighbor(P, q, x, level, child_order, frame, B, path, next_child, ancestor):
    """Neighbor x at the query's leaf level: a coarser leaf, a leaf, or a subtree."""
    for k in range(level):
        for i in range(P.d):
            ancestor[i] = x[i] >> (level - k)
        if not splits(P, ancestor, k):
            _candidate(P, q, ancestor, k, B)
            return
    _visit_cell(P, q, x, level, child_order, frame, B, path, next_child)


@njit(cache=True)
def _canonical_frame(P, u, perm, signs, a, frame):
    """Axes sorted by |u - 1/2| descending (ties: lower axis first): perm[k] is the real
    axis of canonical axis k, a[k] its |u - 1/2|; signs per real axis (-1 below 1/2);
    frame[0, real axis] = canonical axis, frame[1, real axis] = 1 where flipped."""
    for k in range(P.d):
        perm[k] = k
        signs[k] = -1 if u[k] < 0.5 else 1
    for k in range(1, P.d):  # insertion sort: stable
        j = k
        while j > 0 and abs(u[perm[j]] - 0.5) > abs(u[perm[j - 1]] - 0.5):
            perm[j], perm[j - 1] = perm[j - 1], perm[j]
            j -= 1
    for k in range(P.d):
        a[k] = abs(u[perm[k]] - 0.5)
        frame[0, perm[k]] = k
        frame[1, perm[k]] = 1 if signs[perm[k]] < 0 else 0


@njit(cache=True)
def _search_one(P, q, worley, exact, T, B, S):
    canonical_order, neighbors, n_primaries, depth_orders, worley_order = T
    best = B[0]
    x, cell, u, perm, signs, a, frame, identity_frame, identity_order, path, next_child, \
        ancestor, offset = S
    d = P.d
    # 1. the leaf that holds q
    level = 0
    for k in range(d):
        cell[k] = np.int64(np.floor(q[k]))
    while level < P.depth and splits(P, cell, level):
        level += 1
        for k in range(d):
            cell[k] = np.int64(np.floor(q[k] * (1 << level)))
    size = level_size(level)
    for k in range(d):
        u[k] = q[k] * (1 << level) - cell[k]
    _candidate(P, q, cell, level, B)
    _canonical_frame(P, u, perm, signs, a, frame)

    # 2. the radius-2 neighborhood at the leaf level
    if worley:
        for nid in worley_order:
            gap = 0.0
            for k in range(d):
                o = neighbors[nid, k]
                g = o - u[k] if o > 0 else (-o - 1 + u[k] if o < 0 else 0.0)
                gap = kernels.combine(P, gap, kernels.term(P, g * size))
            if best[P.n - 1] <= gap:
                continue
            for k in range(d):
                x[k] = cell[k] + neighbors[nid, k]
            _visit_neighbor(P, q, x, level, identity_order, identity_frame, B, path,
                            next_child, ancestor)
    else:
        for nid in canonical_order:
            if nid < n_primaries:  # stop before a primary once F_n <= its threshold
                k = 0
                while neighbors[nid, k] == 0:
                    k += 1
                o = neighbors[nid, k]
                t = abs(o) - 0.5 + (a[k] if o < 0 else -a[k])
                if best[P.n - 1] <= from_chebyshev(P, t * size):
                    break
            for k in range(d):  # canonical offset to real: r[perm[k]] = s * o[k]
                x[perm[k]] = cell[perm[k]] + signs[perm[k]] * neighbors[nid, k]
            _visit_neighbor(P, q, x, level, depth_orders[nid], frame, B, path,
                            next_child, ancestor)

    # 3. exactness: level-0 cells ring by ring (1D: the neighborhood is all of -2..2)
    outside = (2.5 - a[0] if d == 1 else min(1.5 - a[d - 1], 2.5 - a[0])) * size
    if not exact or best[P.n - 1] <= from_chebyshev(P, outside):
        return
    m0 = 1.0
    for k in range(d):
        cell[k] = np.int64(np.floor(q[k]))
        m0 = min(m0, min(q[k] - cell[k], 1.0 - (q[k] - cell[k])))
    for r in range(P.ring_limit + 1):
        if r >= 1 and best[P.n - 1] <= from_chebyshev(P, r - 1 + m0):
            return
        _ring(P, q, cell, r, level == 0, identity_order, identity_frame, B, path,
              next_child, x, offset)


@njit(cache=True)
def _ring(P, q, cell, r, inner_visited, child_order, frame, B, path, next_child, x, o):
    """Level-0 cells cell + o with max |o_k| = r, in the OSL's order (axis 0 fastest),
    visited when their box is nearer than F_n (partial[0] is its box value). The offsets are enumerated axis by axis
    from the last, skipping a whole block once the value of its gaps on the axes chosen
    so far reaches F_n (box_value sums in the same order, and F_n only shrinks, so this
    skips only cells the OSL skips too). inner_visited: the query's leaf is level 0, so
    its radius-2 neighborhood (without the corners) was visited already."""
    d = P.d
    best = B[0]
    partial = np.zeros(MAX_D + 1)  # partial[k]: value of the gaps on axes k..d-1
    on_ring = np.zeros(MAX_D + 1, np.bool_)  # on_ring[k]: some |o_i| = r, i >= k
    k = d - 1
    o[k] = -r - 1
    while k < d:
        o[k] += 1
        if k == 0 and not on_ring[1] and -r < o[0] < r:
            o[0] = r  # the last axis must put the cell on the ring
        if o[k] > r:  # this axis is done: back to the next outer one
            k += 1
            continue
        on_ring[k] = on_ring[k + 1] or abs(o[k]) == r
        x[k] = cell[k] + o[k]
        gap = kernels.axis_gap(q[k], float(x[k]), 1.0)
        partial[k] = kernels.combine(P, partial[k + 1], kernels.term(P, gap))
        if partial[k] >= best[P.n - 1]:
            continue
        if k > 0:
            k -= 1
            o[k] = -r - 1
            continue
        corner = d > 1  # 1D has no corners left out of the neighborhood
        for i in range(d):
            corner = corner and abs(o[i]) == 2
        if not (inner_visited and r <= 2 and not corner):
            _visit_cell(P, q, x, 0, child_order, frame, B, path, next_child)


@njit(cache=True, nogil=True)
def _search_all(P, qs, worley, exact, T, best, cells, levels, visits):
    d = P.d
    for i in range(qs.shape[0]):
        counter = np.zeros(1, np.int64)
        frame = np.zeros((2, MAX_D), np.int64)
        identity_frame = np.zeros((2, MAX_D), np.int64)
        for k in range(MAX_D):
            identity_frame[0, k] = k
        identity_order = np.arange(1 << d)
        S = (np.zeros(MAX_D, np.int64), np.zeros(MAX_D, np.int64), np.zeros(MAX_D),
             np.zeros(MAX_D, np.int64), np.zeros(MAX_D, np.int64), np.zeros(MAX_D), frame,
             identity_frame, identity_order, np.zeros((P.depth + 2, MAX_D), np.int64),
             np.zeros(P.depth + 2, np.int64), np.zeros(MAX_D, np.int64),
             np.zeros(MAX_D, np.int64))
        B = (best[i], cells[i], levels[i], counter)
        _search_one(P, qs[i], worley, exact, T, B, S)
        visits[i] = counter[0]


def search(q: np.ndarray, s: Settings, *, exact: bool = True) -> Search:
    """Run the traversal of settings s (already sanitised) for query points q (m, d)."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    m, d = q.shape
    n = n_searched(s.feature)
    P = kernels.params(s, n)
    T = tables(d)
    table_arrays = (T.canonical_order.astype(np.int64), T.neighbors.astype(np.int64),
                    int(T.n_primaries), T.depth_orders.astype(np.int64),
                    T.worley_order.astype(np.int64))
    found = Search(np.full((m, n), np.inf), np.zeros((m, n, d), np.int64),
                   np.full((m, n), -1, np.int64), np.zeros(m, np.int64), P)
    kernels.in_threads(_search_all, P, q, s.traversal == WORLEY, exact, table_arrays,
                       outputs=(found.best, found.cells, found.levels, found.visits))
    return found


def outputs(found: Search, s: Settings) -> dict:
    """Shader outputs from the n best of a search."""
    metric = Metric(s.metric, s.exponent)
    dist = metric.distance(found.best)
    if s.feature == F2_MINUS_F1:
        distance, slot = dist[:, 1] - dist[:, 0], 0
    else:
        distance, slot = dist[:, -1], -1
    cells = np.ascontiguousarray(found.cells[:, slot])
    points, color, rand = kernels.leaf_outputs(found.params, cells,
                                               np.ascontiguousarray(found.levels[:, slot]))
    point = points * found.params.inv_scale
    d = s.dimensions
    position = np.zeros((len(cells), 3))
    if d == 1:  # Blender's 1D: the point is on W, Position (0, 0, 0)
        return {"distance": distance, "color": color, "position": position,
                "w": point[:, 0].copy(), "random": rand}
    position[:, : min(d, 3)] = point[:, : min(d, 3)]
    w = point[:, 3] if d == 4 else np.zeros(len(cells))
    return {"distance": distance, "color": color, "position": position, "w": w,
            "random": rand}


def evaluate(vectors, w, settings: Settings, *, exact: bool = True) -> dict:
    """Shader outputs for Vector inputs (N, 3) and W inputs (N,), like the OSL node."""
    s = sanitize(settings)
    q = query_points(vectors, w, s)
    if s.feature == SMOOTH_F1 and kernels.is_blender(s.hash) and s.grid != ADAPTIVE:
        return blender_smooth_f1(q, s)
    return outputs(search(q, s, exact=exact), s)


# ------------------------------------------------- Blender's Smooth F1, replayed --------

@njit(cache=True)
def _blender_distance(P, delta):
    """Blender's voronoi_distance of a difference (its metric, not a metric value)."""
    d = P.d
    if d == 1:
        return abs(delta[0])
    acc = 0.0
    for k in range(d):
        if P.metric == CHEBYSHEV:
            acc = max(acc, abs(delta[k]))
        elif P.metric == MANHATTAN:
            acc += abs(delta[k])
        elif P.metric == MINKOWSKI:
            acc += abs(delta[k]) ** P.p
        else:
            acc += delta[k] * delta[k]
    if P.metric == EUCLIDEAN:
        return np.sqrt(acc)
    if P.metric == MINKOWSKI:
        return acc ** (1.0 / P.p)
    return acc


@njit(cache=True)
def _mix(a, b, h):  # OSL's mix
    return a * (1.0 - h) + b * h


@njit(cache=True)
def _smoothstep(edge0, edge1, x):
    if x < edge0:
        return 0.0
    if x >= edge1:
        return 1.0
    t = (x - edge0) / (edge1 - edge0)
    return (3.0 - 2.0 * t) * t * t


@njit(cache=True, nogil=True)
def _blender_smooth_all(P, qs, smoothness, distance, color, position, random):
    """Blender's voronoi_smooth_f1 (node_voronoi.h, 5.3 and 4.5 alike): the 5^d window in
    its loop order (axis 0 fastest), smoothDistance from 0 with h = 1 first, then
    h = smoothstep(0, 1, 1/2 + (smoothDistance - distance) / (2 smoothness)), the
    correction smoothness h (1 - h), divided by 1 + 3 smoothness for the Color and the
    position. Random mixes like the Color."""
    d = P.d
    x = np.zeros(MAX_D, np.int64)
    cell = np.zeros(MAX_D, np.int64)
    local = np.zeros(MAX_D)
    delta = np.zeros(MAX_D)
    point = np.zeros(MAX_D)
    for i in range(qs.shape[0]):
        for k in range(d):
            cell[k] = np.int64(np.floor(qs[i, k]))
            local[k] = qs[i, k] - cell[k]
        smooth_distance = 0.0
        smooth_color = np.zeros(3)
        smooth_position = np.zeros(MAX_D)
        smooth_random = 0.0
        h = -1.0
        for b in range(5 ** d):
            for k in range(d):
                x[k] = cell[k] + (b // 5 ** k) % 5 - 2
            f = kernels.cell_fractions(P, x, 0, kernels.SALT_POINT)
            for k in range(d):
                point[k] = (x[k] - cell[k]) + kernels.place(P, f[k])
                delta[k] = point[k] - local[k]
            dist = _blender_distance(P, delta)
            if h == -1.0:
                h = 1.0
            else:
                h = _smoothstep(0.0, 1.0, 0.5 + 0.5 * (smooth_distance - dist) / smoothness)
            correction = smoothness * h * (1.0 - h)
            smooth_distance = _mix(smooth_distance, dist, h) - correction
            correction /= 1.0 + 3.0 * smoothness
            c = kernels.cell_fractions(P, x, 0, kernels.SALT_COLOR)
            for j in range(3):
                smooth_color[j] = _mix(smooth_color[j], c[j], h) - correction
            for k in range(d):
                smooth_position[k] = _mix(smooth_position[k], point[k], h) - correction
            r = kernels.cell_fractions(P, x, 0, kernels.SALT_RANDOM)[0]
            smooth_random = _mix(smooth_random, r, h) - correction
        distance[i] = smooth_distance
        color[i, :] = smooth_color
        for k in range(d):
            position[i, k] = (cell[k] + smooth_position[k]) * P.inv_scale
        random[i] = smooth_random


def blender_smooth_f1(q: np.ndarray, s: Settings) -> dict:
    """Smooth F1 under a Blender hash on the uniform grid: Blender's own fold (its
    smoothness is Smoothness / 2, as node_voronoi_texture.osl clamps it to 0..0.5)."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    m, d = q.shape
    P = kernels.params(s, 1)
    distance, color = np.empty(m), np.empty((m, 3))
    position, random = np.zeros((m, 4)), np.empty(m)
    kernels.in_threads(_blender_smooth_all, P, q, float(s.smoothness) / 2.0,
                       outputs=(distance, color, position, random))
    if d == 1:
        return {"distance": distance, "color": color, "position": np.zeros((m, 3)),
                "w": position[:, 0].copy(), "random": random}
    return {"distance": distance, "color": color, "position": position[:, :3].copy(),
            "w": position[:, 3].copy() if d == 4 else np.zeros(m), "random": random}
