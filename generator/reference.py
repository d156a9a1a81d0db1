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
3. Exactness: if F_n exceeds the metric value of the gap to everything outside the
   radius-2 neighborhood (the 2^d far corners, +-2 on every axis, and the slabs at +-3;
   until 1.3.0 a Chebychev bound of it), search level-0 cells ring by ring (with the
   metric's own box distance) until the ring's lower bound reaches F_n. Each level-0
   cell holds at least one point, so F_n < 2 d^(1/p) and at most floor(2 d^(1/p)) + 2
   rings are needed: the search is bounded.

Distances are kept in "metric value" form (squared for Euclidean, sum of |x|^p for
Minkowski; ``metrics``), and thresholds are converted to it, so the loop needs no roots.
"""
from __future__ import annotations

from dataclasses import dataclass, field, make_dataclass, replace

import numpy as np
from numba import njit

from . import kernels, metrics
from .kernels import MAX_D, box_value, insert, point_value, splits, level_size
from .metrics import EUCLIDEAN, MANHATTAN, Metric
from .tables import tables

from addon import vocabulary as vocab
from addon.vocabulary import COORD_LIMIT

F2_MINUS_F1 = vocab.FEATURE.code("F2_F1")
SMOOTH_F1 = vocab.FEATURE.code("SMOOTH_F1")
DISTANCE_TO_EDGE = vocab.FEATURE.code("DISTANCE_TO_EDGE")
N_SPHERE_RADIUS = vocab.FEATURE.code("N_SPHERE_RADIUS")
# Features computed from a second pass after the n nearest (docs/features.md).
TWO_PASS_FEATURES = (SMOOTH_F1, DISTANCE_TO_EDGE, N_SPHERE_RADIUS)
EUCLIDEAN_ONLY = tuple(vocab.FEATURE.code(f) for f in vocab.EUCLIDEAN_ONLY_FEATURES)
BLENDER_HASHES = tuple(c.code for c in vocab.HASH.choices if c.identifier.startswith("BLENDER"))
# Blender's Distance to Edge ignores a point this close to the nearest (squared, cells).
BLENDER_EDGE_SEPARATION = 1e-4
ADAPTIVE = vocab.GRID.code("ADAPTIVE")
WORLEY = vocab.TRAVERSAL.code("WORLEY")

# The search context (ctx, int64) and accumulators (acc, float64) of one query, indices
# (MODE: 0 the n nearest, 1 a fixed-radius pass, 2 the nearest but p1):
MODE, PHASE, FEATURE, QUERY_LEVEL, QUERY_LEAF, P1_LEVEL, P1_CELL, ONCE = 0, 1, 2, 3, 4, 8, 9, 13
CTX_SIZE = 14
# F1 distance (Smooth F1) or d1 (Distance to Edge), smoothness s, E, p1's point, then the
# Smooth F1 sums: weight, colour, position, random.
A_F1, A_S, A_EDGE, A_P1, A_WEIGHT, A_COLOR, A_POSITION, A_RANDOM, A_SEPARATION = (
    0, 1, 2, 3, 7, 8, 11, 15, 16)
A_VALUE_P1 = 17  # |q - p1|^2 as found (Distance to Edge subtracts it)
ACC_SIZE = 18


def _settings_fields():
    """(field name, type, default) per shader setting: the OSL parameters, snake_case."""
    for name, default in vocab.shader_defaults().items():
        kind = {"int": int, "float": float, "string": str}.get(vocab.shader_type(name), tuple)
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
    if clean["dimensions"] == 1 and clean["feature"] not in EUCLIDEAN_ONLY:
        clean["metric"] = MANHATTAN  # one axis: every metric is |dx| (Manhattan's value is exact)
    if clean["feature"] in EUCLIDEAN_ONLY:
        clean["metric"] = EUCLIDEAN
    return replace(s, **clean)


def n_searched(feature: int) -> int:
    """How many nearest points the first pass finds: p1 alone for the second-pass features
    (N-Sphere Radius's second pass: the one point nearest p1 but p1)."""
    if feature in (SMOOTH_F1, DISTANCE_TO_EDGE, N_SPHERE_RADIUS):
        return 1
    if feature == F2_MINUS_F1:
        return 2
    return feature + 1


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


# The largest float32 below 1: the shader's LOCAL_MAX.
LOCAL_MAX = float(np.nextafter(np.float32(1.0), np.float32(0.0)))


def located(q: np.ndarray) -> np.ndarray:
    """Query points (cell units) where the shader puts them: in the level-0 cell floor(q)
    at the local coordinate q - floor(q) rounded to float32, as the shader subtracts, and
    kept below 1 (in float32 it is exactly 1.0 for -2^-25 < q < 0, a renderer's coordinate
    a hair below an integer plane). The traversal and its tables need local in [0, 1)."""
    q = np.asarray(q, dtype=np.float64)
    cell = np.floor(q)
    local = np.minimum((q - cell).astype(np.float32), np.float32(LOCAL_MAX))
    return cell + local.astype(np.float64)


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
def _point_cell(P, x, level, L, out):
    """The level-L cell that holds the feature point of leaf (x, level), into out[:d]."""
    if level >= L:
        for k in range(P.d):
            out[k] = x[k] >> (level - L)
        return
    point = np.zeros(MAX_D)
    kernels.feature_point(P, x, level, point)
    for k in range(P.d):
        out[k] = np.int64(np.floor(point[k] * (1 << L)))


@njit(cache=True)
def _in_neighborhood(P, cell, ctx):
    """Whether a cell at the query's leaf level is the own leaf or one of its neighbors
    (offsets -2..2, not a corner)."""
    far, corner = 0, True
    for k in range(P.d):
        o = abs(cell[k] - ctx[QUERY_LEAF + k])
        far = max(far, o)
        corner = corner and o == 2
    return far <= 2 and not (corner and P.d > 1)


@njit(cache=True)
def _radius_visit(P, q, x, level, value, B):
    """A point of the fixed-radius pass (Smooth F1, Distance to Edge): within the bound
    (best[n - 1]) and not the nearest point p1."""
    best, best_cells, best_levels, visits, ctx, acc = B
    if value >= best[P.n - 1]:
        return
    if level == ctx[P1_LEVEL]:
        same = True
        for k in range(P.d):
            same = same and x[k] == ctx[P1_CELL + k]
        if same:
            return
    point = np.zeros(MAX_D)
    kernels.feature_point(P, x, level, point)
    if ctx[FEATURE] == DISTANCE_TO_EDGE:
        separation = 0.0
        for k in range(P.d):
            separation += (point[k] - acc[A_P1 + k]) ** 2
        if separation <= acc[A_SEPARATION]:
            return
        edge = max(value - acc[A_VALUE_P1], 0.0) / (2.0 * np.sqrt(separation))
        if edge < acc[A_EDGE]:
            acc[A_EDGE] = edge
            bound = acc[A_F1] + 2.0 * edge
            best[P.n - 1] = bound * bound
        return
    # Smooth F1: on the adaptive grid a coarse leaf is reached through several cells;
    # it counts once, through the cell that holds its point (see _visit_neighbor).
    if P.depth > 0 and ctx[PHASE] == 1 and ctx[ONCE]:
        cell = np.zeros(MAX_D, np.int64)
        _point_cell(P, x, level, ctx[QUERY_LEVEL], cell)
        if _in_neighborhood(P, cell, ctx):
            return  # counted in the neighborhood
    t = (metrics.distance(P, value) - acc[A_F1]) / acc[A_S]
    weight = max(0.0, 1.0 - t) ** 2
    color = np.zeros(3)
    random = kernels.leaf_color_random(P, x, level, color)
    acc[A_WEIGHT] += weight
    for k in range(3):
        acc[A_COLOR + k] += weight * color[k]
    for k in range(P.d):
        acc[A_POSITION + k] += weight * point[k]
    acc[A_RANDOM] += weight * random


@njit(cache=True)
def _candidate(P, q, x, level, B):
    """Compute the point of leaf (x, level): insert it among the n best, or (fixed-radius
    pass) accumulate it."""
    best, best_cells, best_levels, visits, ctx, acc = B
    visits[0] += 1
    value = point_value(P, q, x, level)
    if ctx[MODE] == 2 and level == ctx[P1_LEVEL]:  # N-Sphere Radius's second query: not p1
        same = True
        for k in range(P.d):
            same = same and x[k] == ctx[P1_CELL + k]
        if same:
            return
    if ctx[MODE] != 1:
        insert(best, best_cells, best_levels, value, x, level, P.d)
    else:
        _radius_visit(P, q, x, level, value, B)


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
            ctx = B[4]
            if ctx[MODE] == 1 and ctx[FEATURE] == SMOOTH_F1 and ctx[ONCE]:
                # count a coarse leaf once: through the cell that holds its point
                cell = np.zeros(MAX_D, np.int64)
                _point_cell(P, ancestor, k, level, cell)
                for i in range(P.d):
                    if cell[i] != x[i]:
                        return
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
    ctx = B[4]
    ctx[PHASE] = 0
    ctx[QUERY_LEVEL] = level
    for k in range(d):
        ctx[QUERY_LEAF + k] = cell[k]
    _candidate(P, q, cell, level, B)
    _canonical_frame(P, u, perm, signs, a, frame)

    # 2. the radius-2 neighborhood at the leaf level, but where the window replaces it
    # (metrics.window_walk) or one block enumerates the cells (star_walk)
    star = exact and not worley and metrics.star_walk(P)
    window = not worley and metrics.window_walk(P)
    if window:  # the 3^d window, x fastest, offsets 0, 1, -1 per axis: own leaf first
        for i in range(1, 3 ** d):
            digits = i
            for k in range(d):
                x[k] = cell[k] + (digits % 3 if digits % 3 < 2 else -1)
                digits //= 3
            _visit_cell(P, q, x, 0, identity_order, identity_frame, B, path, next_child)
    elif worley:
        for nid in worley_order:
            gap = 0.0
            for k in range(d):  # the gap to the neighbor's box, in leaf sizes, then in cells
                g = metrics.axis_gap(u[k], neighbors[nid, k], 1.0)
                gap = metrics.add_axis(P, gap, g * size)
            if best[P.n - 1] <= gap:
                continue
            for k in range(d):
                x[k] = cell[k] + neighbors[nid, k]
            _visit_neighbor(P, q, x, level, identity_order, identity_frame, B, path,
                            next_child, ancestor)
    elif not star:
        for nid in canonical_order:
            if nid < n_primaries:  # stop before a primary once F_n <= its threshold
                k = 0
                while neighbors[nid, k] == 0:
                    k += 1
                o = neighbors[nid, k]
                t = abs(o) - 0.5 + (a[k] if o < 0 else -a[k])
                if best[P.n - 1] <= metrics.from_chebychev(P, t * size):
                    break
            elif metrics.box_tests_neighbors(P):  # skip a neighbor no nearer than F_n
                gap = 0.0
                for k in range(d):
                    g = metrics.axis_gap(u[perm[k]], signs[perm[k]] * neighbors[nid, k], 1.0)
                    gap = metrics.add_axis(P, gap, g * size)
                if best[P.n - 1] <= gap:
                    continue
            for k in range(d):  # canonical offset to real: r[perm[k]] = s * o[k]
                x[perm[k]] = cell[perm[k]] + signs[perm[k]] * neighbors[nid, k]
            _visit_neighbor(P, q, x, level, depth_orders[nid], frame, B, path,
                            next_child, ancestor)

    # 3. exactness: level-0 cells ring by ring, once F_n exceeds the metric value below
    # which nothing outside the neighborhood is: the slabs at offset +-3 of some axis, and
    # (not in 1D, where the neighborhood is all of -2..2) the far corners, +-2 on every axis
    outside = metrics.term(P, (2.5 - a[0]) * size)
    if d > 1:
        corners = 0.0
        for k in range(d):  # the nearer of the corners' gaps (2 - u or 1 + u) on each axis
            corners = min(metrics.add_axis(P, corners, (1.0 + u[k]) * size),
                          metrics.add_axis(P, corners, (2.0 - u[k]) * size))
        outside = min(outside, corners)
    if not exact or not (star or window or best[P.n - 1] > outside):
        return
    ctx[PHASE] = 1
    m0 = 1.0
    for k in range(d):
        cell[k] = np.int64(np.floor(q[k]))
        m0 = min(m0, min(q[k] - cell[k], 1.0 - (q[k] - cell[k])))
    # (_block's int arguments typed alike at both calls: numba's cache of a recursive
    # function compiled for two signatures crashed when loaded)
    if star:  # every cell out to the ring limit whose box is nearer than F_n, axis by axis
        _block(P, q, cell, u, np.int64(1), np.int64(2 * P.ring_limit + 1), identity_order,
               identity_frame, B, path, next_child, x, offset, d - 1, 0.0)
        return
    if window:  # the rest of the 5^d block, then the rings from ring 3
        if best[P.n - 1] <= metrics.from_chebychev(P, 1.0 + m0):
            return
        _block(P, q, cell, u, np.int64(3), np.int64(5), identity_order, identity_frame, B,
               path, next_child, x, offset, d - 1, 0.0)
    for r in range(3 if window else 0, P.ring_limit + 1):
        if r >= 1 and best[P.n - 1] <= metrics.from_chebychev(P, r - 1 + m0):
            return
        _ring(P, q, cell, r, level == 0 and not window, identity_order,
              identity_frame, B, path, next_child, x, offset)


@njit(cache=True)
def _block_offset(step, u):
    """Offset of an axis' step in a block around the query's cell: 0, 1 and -1 (the query's
    nearer side first: u >= 0.5 is +1), then 2 and -2 likewise, and so on: gaps ascending."""
    near = 1 if u >= 0.5 else -1
    return ((step + 1) >> 1) * (near if step & 1 else -near)


@njit(cache=True)
def _block(P, q, cell, u, inner, steps, child_order, frame, B, path, next_child, x, o, k,
           partial):
    """The level-0 cells of the block of `steps` offsets per axis (_block_offset) around
    the query's cell but its inner `inner`^d (visited already: the own cell, inner 1, or
    the 3^d window, inner 3), axis k and those below it, as the OSL's visit_block: each
    axis' steps in order, an axis left once the gaps so far reach F_n (partial: those of
    the axes above k)."""
    best = B[0]
    for step in range(steps):
        o[k] = _block_offset(step, u[k])
        x[k] = cell[k] + o[k]
        value = metrics.add_axis(P, partial, metrics.axis_gap(u[k], o[k], 1.0))
        if value >= best[P.n - 1]:
            return  # the later offsets of this axis are no nearer
        if k > 0:
            _block(P, q, cell, u, inner, steps, child_order, frame, B, path, next_child, x, o,
                   k - 1, value)
            continue
        outside = False
        for i in range(P.d):
            outside = outside or 2 * abs(o[i]) >= inner
        if outside:
            _visit_cell(P, q, x, 0, child_order, frame, B, path, next_child)


@njit(cache=True)
def _ring(P, q, cell, r, inner_visited, child_order, frame, B, path, next_child, x, o):
    """Level-0 cells cell + o with max |o_k| = r, in the OSL's order (axis 0 fastest),
    visited when their box is nearer than F_n (partial[0] is its box value). The offsets
    are enumerated axis by axis from the last, skipping a whole block once the value of
    its gaps on the axes chosen so far reaches F_n, and the rest of an axis once that
    happens on its positive side (box_value sums in the same order, and F_n only shrinks,
    so this skips only cells whose boxes are no nearer than F_n, as the OSL's
    next_ring_cell does). inner_visited: the query's leaf is level 0, so its radius-2
    neighborhood (without the corners) was visited already (not by the window walk,
    which visits no neighborhood)."""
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
        partial[k] = metrics.box_axis(P, partial[k + 1], q, x, k, 1.0)
        if partial[k] >= best[P.n - 1]:
            if o[k] > 0:
                o[k] = r  # the gap only grows from here on: this axis is done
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


@njit(cache=True)
def _scratch(P):
    frame = np.zeros((2, MAX_D), np.int64)
    identity_frame = np.zeros((2, MAX_D), np.int64)
    for k in range(MAX_D):
        identity_frame[0, k] = k
    identity_order = np.arange(1 << P.d)
    return (np.zeros(MAX_D, np.int64), np.zeros(MAX_D, np.int64), np.zeros(MAX_D),
            np.zeros(MAX_D, np.int64), np.zeros(MAX_D, np.int64), np.zeros(MAX_D), frame,
            identity_frame, identity_order, np.zeros((P.depth + 2, MAX_D), np.int64),
            np.zeros(P.depth + 2, np.int64), np.zeros(MAX_D, np.int64),
            np.zeros(MAX_D, np.int64))


@njit(cache=True, nogil=True)
def _search_all(P, qs, worley, exact, T, best, cells, levels, visits):
    for i in range(qs.shape[0]):
        counter = np.zeros(1, np.int64)
        B = (best[i], cells[i], levels[i], counter, np.zeros(CTX_SIZE, np.int64),
             np.zeros(ACC_SIZE))
        _search_one(P, qs[i], worley, exact, T, B, _scratch(P))
        visits[i] = counter[0]


@njit(cache=True)
def _leaf_of(B, slot, x):
    best, best_cells, best_levels = B[0], B[1], B[2]
    for k in range(best_cells.shape[1]):
        x[k] = best_cells[slot, k]
    return best_levels[slot]


@njit(cache=True, nogil=True)
def _features_all(P, qs, worley, exact, T, feature, smoothness, separation, once, distance,
                  color, point, random, radius, visits):
    """Smooth F1, Distance to Edge, N-Sphere Radius: the n nearest (pass 1), then the
    second pass (docs/features.md). Outputs per query; point in level-0 cell units."""
    d = P.d
    x = np.zeros(MAX_D, np.int64)
    p1 = np.zeros(MAX_D)
    for i in range(qs.shape[0]):
        q = qs[i]
        counter = np.zeros(1, np.int64)
        ctx = np.zeros(CTX_SIZE, np.int64)
        acc = np.zeros(ACC_SIZE)
        ctx[FEATURE] = feature
        ctx[ONCE] = once
        B = (np.full(P.n, np.inf), np.zeros((P.n, d), np.int64), np.full(P.n, -1, np.int64),
             counter, ctx, acc)
        S = _scratch(P)
        _search_one(P, q, worley, exact, T, B, S)
        level1 = _leaf_of(B, 0, x)
        kernels.feature_point(P, x, level1, p1)
        random[i] = kernels.leaf_color_random(P, x, level1, color[i])
        for k in range(d):
            point[i, k] = p1[k]
        ctx[P1_LEVEL] = level1
        for k in range(d):
            ctx[P1_CELL + k] = x[k]
        first = B[0][0]
        radius[i] = 0.0
        if feature == N_SPHERE_RADIUS:
            # the nearest point to p1 other than p1: a second query centred at p1
            ctx2 = np.zeros(CTX_SIZE, np.int64)
            ctx2[MODE] = 2
            ctx2[P1_LEVEL] = level1
            for k in range(d):
                ctx2[P1_CELL + k] = x[k]
            B2 = (np.full(P.n, np.inf), np.zeros((P.n, d), np.int64),
                  np.full(P.n, -1, np.int64), counter, ctx2, np.zeros(ACC_SIZE))
            _search_one(P, p1[:d].copy(), worley, exact, T, B2, S)
            radius[i] = np.sqrt(B2[0][0]) / 2.0
            distance[i] = 0.0
        elif feature == DISTANCE_TO_EDGE:
            d1 = np.sqrt(first)
            acc[A_F1] = d1
            acc[A_VALUE_P1] = first
            acc[A_SEPARATION] = separation
            for k in range(d):
                acc[A_P1 + k] = p1[k]
            acc[A_EDGE] = np.inf
            ctx[MODE] = 1
            bound = np.full(P.n, np.inf)
            # no bound until the walk meets a point other than p1 (as the OSL)
            B2 = (bound, B[1], B[2], counter, ctx, acc)
            _search_one(P, q, worley, exact, T, B2, S)
            distance[i] = acc[A_EDGE]
        else:  # Smooth F1
            f1 = metrics.distance(P, first)
            distance[i] = f1
            if smoothness > 0.0:
                acc[A_F1] = f1
                acc[A_S] = smoothness
                acc[A_WEIGHT] = 1.0
                for k in range(3):
                    acc[A_COLOR + k] = color[i, k]
                for k in range(d):
                    acc[A_POSITION + k] = p1[k]
                acc[A_RANDOM] = random[i]
                ctx[MODE] = 1
                bound = np.full(P.n, metrics.term(P, f1 + smoothness))
                _search_one(P, q, worley, exact, T, (bound, B[1], B[2], counter, ctx, acc), S)
                weight = acc[A_WEIGHT]
                distance[i] = f1 - smoothness / 4.0 * (weight - 1.0)
                for k in range(3):
                    color[i, k] = acc[A_COLOR + k] / weight
                for k in range(d):
                    point[i, k] = acc[A_POSITION + k] / weight
                random[i] = acc[A_RANDOM] / weight
        visits[i] = counter[0]


def search(q: np.ndarray, s: Settings, *, exact: bool = True, n: int | None = None) -> Search:
    """Run the traversal of settings s (already sanitised) for query points q (m, d);
    n: how many nearest points (default: the feature's). Each query is searched from
    where the shader puts it (``located``)."""
    q = np.ascontiguousarray(located(q))
    m, d = q.shape
    n = n or n_searched(s.feature)
    P = kernels.params(s, n)
    table_arrays = _table_arrays(d)
    found = Search(np.full((m, n), np.inf), np.zeros((m, n, d), np.int64),
                   np.full((m, n), -1, np.int64), np.zeros(m, np.int64), P)
    kernels.in_threads(_search_all, P, q, s.traversal == WORLEY, exact, table_arrays,
                       outputs=(found.best, found.cells, found.levels, found.visits))
    return found


def _table_arrays(d: int):
    T = tables(d)
    return (T.canonical_order.astype(np.int64), T.neighbors.astype(np.int64),
            int(T.n_primaries), T.depth_orders.astype(np.int64),
            T.worley_order.astype(np.int64))


def two_pass(q: np.ndarray, s: Settings, *, exact: bool = True,
             count_coarse_leaves_once: bool = True) -> dict:
    """Smooth F1, Distance to Edge or N-Sphere Radius of settings s (sanitised) at q:
    distance, color, point (level-0 cell units), random, radius, visits.
    count_coarse_leaves_once=False drops the rule that counts a coarse leaf of the
    adaptive grid once in Smooth F1's fixed-radius pass (a test shows it matters).
    Each query is searched from where the shader puts it (``located``)."""
    q = np.ascontiguousarray(located(q))
    m, d = q.shape
    P = kernels.params(s, n_searched(s.feature))
    out = {"distance": np.zeros(m), "color": np.zeros((m, 3)), "point": np.zeros((m, d)),
           "random": np.zeros(m), "radius": np.zeros(m), "visits": np.zeros(m, np.int64)}
    separation = BLENDER_EDGE_SEPARATION if s.hash in BLENDER_HASHES else 0.0
    kernels.in_threads(_features_all, P, q, s.traversal == WORLEY, exact, _table_arrays(d),
                       s.feature, s.smoothness / 2.0, separation,
                       int(count_coarse_leaves_once), outputs=tuple(out.values()))
    return out


def tie_margin(q: np.ndarray, s: Settings) -> np.ndarray:
    """Per query, how far (in distance) the points the feature reports are from a tie:
    the gaps between F_n and F_(n-1), F_(n+1) (F1 and F2 for the second-pass features).
    Below the shader's float32 rounding, the shader may choose the other point."""
    if s.feature in TWO_PASS_FEATURES:
        n, slots = 2, (0,)
    elif s.feature == F2_MINUS_F1:
        n, slots = 3, (0, 1)
    else:
        n, slots = s.feature + 2, (s.feature,)
    dist = Metric(s.metric, s.exponent).distance(search(q, s, n=n).best)
    gaps = np.diff(dist, axis=1)
    return np.min([gaps[:, k] for slot in slots for k in (slot - 1, slot) if 0 <= k < n - 1],
                  axis=0)


def octave(q: np.ndarray, s: Settings, *, exact: bool = True, margins: bool = False) -> dict:
    """One octave's outputs at q (cell units): distance, color, point (cell units),
    random, radius (and tie_margin if margins)."""
    if margins:
        out = octave(q, s, exact=exact)
        out["tie_margin"] = tie_margin(q, s)
        return out
    if (s.feature == SMOOTH_F1 and kernels.is_blender(s.hash) and s.grid != ADAPTIVE
            and s.smoothness > 0.0):
        return blender_smooth_f1(q, s)
    if s.feature in TWO_PASS_FEATURES:
        return two_pass(q, s, exact=exact)
    found = search(q, s, exact=exact)
    distance, points, color, rand = _reported(found, s)
    return {"distance": distance, "color": color, "point": points, "random": rand,
            "radius": np.zeros(len(q)), "visits": found.visits}


def max_distance(s: Settings) -> float:
    """What Normalize divides the distance by (docs/features.md#normalize): Blender's
    scale, the distance of the vector (0.5 + 0.5 Randomness) (1, .., 1) in the metric,
    times n for F_n; 0.5 + 0.5 Randomness for Distance to Edge."""
    half = 0.5 + 0.5 * s.randomness
    if s.feature == DISTANCE_TO_EDGE:
        return half
    metric = Metric(s.metric, s.exponent)
    base = float(metric.distance(metric.value(np.full((1, s.dimensions), half)))[0])
    factor = {vocab.FEATURE.code(f"F{n}"): float(n) for n in (2, 3, 4)}.get(s.feature, 1.0)
    return base * factor


def _lerp(a, b, t):  # OSL's mix, on arrays
    return a * (1.0 - t) + b * t


def _safe_divide(a, b):
    return a / b if b != 0.0 else a * 0.0


def fractal(q: np.ndarray, s: Settings, *, exact: bool = True, margins: bool = False) -> dict:
    """Octaves of settings s at q (cell units), combined as Blender's Fractal Voronoi
    (node_fractal_voronoi.h): outputs in cell units of the first octave but Position."""
    f32 = np.float32
    detail, roughness, lacunarity = float(s.detail), float(s.roughness), float(s.lacunarity)
    zero_input = detail == 0.0 or roughness == 0.0 or s.feature == N_SPHERE_RADIUS
    last = 0 if zero_input else int(np.ceil(detail))
    edge = s.feature == DISTANCE_TO_EDGE
    max_dist = max_distance(s)
    m, d = q.shape
    distance = np.full(m, 8.0 if edge else 0.0)
    color, random = np.zeros((m, 3)), np.zeros(m)
    point = np.zeros((m, d))
    amplitude, max_amplitude, color_amplitude = 1.0, (max_dist if edge else 0.0), 0.0
    octave_scale = f32(1.0)
    q32 = q.astype(f32)
    radius = np.zeros(m)
    margin = np.full(m, np.inf)
    for i in range(last + 1):
        qi = q32 * octave_scale
        qi = np.where(np.isfinite(qi), qi, f32(0.0))
        qi = np.clip(qi, -COORD_LIMIT, COORD_LIMIT).astype(np.float64)
        scaled = f32(f32(s.scale) * octave_scale)
        o = octave(qi, replace(s, scale=float(scaled)), exact=exact, margins=margins)
        radius = o["radius"]
        if margins:
            margin = np.minimum(margin, o["tie_margin"])
        position = _safe_divide(o["point"], float(octave_scale))
        if zero_input:
            distance, color, random, point = o["distance"], o["color"], o["random"], o["point"]
            max_amplitude = color_amplitude = 1.0
            if edge:
                max_amplitude = max_dist
            break
        if i <= detail:
            t = 1.0
            next_amplitude = amplitude
        else:
            t = detail - np.floor(detail)
            if t == 0.0:
                continue
        if edge:
            lerp_amplitude = _lerp(max_amplitude, _safe_divide(max_dist, float(octave_scale)),
                                  amplitude)
            max_amplitude = _lerp(max_amplitude, lerp_amplitude, t)
            lerp = _lerp(distance, np.minimum(distance, _safe_divide(o["distance"], float(octave_scale))),
                        amplitude)
            distance = _lerp(distance, np.minimum(distance, lerp), t) if t != 1.0 else lerp
        else:
            max_amplitude = _lerp(max_amplitude, max_amplitude + amplitude, t)
            distance = _lerp(distance, distance + o["distance"] * amplitude, t)
        color_amplitude = _lerp(color_amplitude, color_amplitude + amplitude, t)
        color = _lerp(color, color + o["color"] * amplitude, t)
        random = _lerp(random, random + o["random"] * amplitude, t)
        point = _lerp(point, _lerp(point, position, amplitude), t)
        if i <= detail:
            octave_scale = f32(octave_scale * f32(lacunarity))
            amplitude *= roughness
    if s.normalize:
        distance = _safe_divide(distance, max_amplitude if edge else max_amplitude * max_dist)
        color = color / color_amplitude
        random = random / color_amplitude
    out = {"distance": distance, "color": color, "point": point, "random": random,
           "radius": radius}
    if margins:
        out["tie_margin"] = margin
    return out


def _reported(found: Search, s: Settings):
    """(distance, point in cell units, color, random) of the feature a search reports:
    F_n's leaf, or F1's for F2-F1."""
    dist = Metric(s.metric, s.exponent).distance(found.best)
    if s.feature == F2_MINUS_F1:
        distance, slot = dist[:, 1] - dist[:, 0], 0
    else:
        distance, slot = dist[:, -1], -1
    points, color, rand = kernels.leaf_outputs(
        found.params, np.ascontiguousarray(found.cells[:, slot]),
        np.ascontiguousarray(found.levels[:, slot]))
    return distance, points, color, rand


def outputs(found: Search, s: Settings) -> dict:
    """Shader outputs from the n best of a search."""
    distance, points, color, rand = _reported(found, s)
    point = points * found.params.inv_scale
    d = s.dimensions
    position = np.zeros((len(point), 3))
    if d == 1:  # Blender's 1D: the point is on W, Position (0, 0, 0)
        return {"distance": distance, "color": color, "position": position,
                "w": point[:, 0].copy(), "random": rand}
    position[:, : min(d, 3)] = point[:, : min(d, 3)]
    w = point[:, 3] if d == 4 else np.zeros(len(point))
    return {"distance": distance, "color": color, "position": position, "w": w,
            "random": rand}


def has_octaves(s: Settings) -> bool:
    """Whether sanitised settings s search more than one octave."""
    return not (s.detail == 0.0 or s.roughness == 0.0 or s.feature == N_SPHERE_RADIUS)


def evaluate(vectors, w, settings: Settings, *, exact: bool = True,
             margins: bool = False) -> dict:
    """Shader outputs for Vector inputs (N, 3) and W inputs (N,), like the OSL node.
    margins: also "tie_margin", the smallest tie_margin over the octaves."""
    s = sanitize(settings)
    q = query_points(vectors, w, s)
    f = fractal(q, s, exact=exact, margins=margins)
    d = s.dimensions
    point = _safe_divide(f["point"], float(np.float32(s.scale)))
    position = np.zeros((len(q), 3))
    if d == 1:  # Blender's 1D: the point is on W, Position (0, 0, 0)
        w_out = point[:, 0].copy()
    else:
        position[:, : min(d, 3)] = point[:, : min(d, 3)]
        w_out = point[:, 3] if d == 4 else np.zeros(len(q))
    out = {"distance": f["distance"], "color": f["color"], "position": position,
           "w": w_out, "random": f["random"], "radius": f["radius"]}
    if margins:
        out["tie_margin"] = f["tie_margin"]
    if s.hash in BLENDER_HASHES and s.feature in (DISTANCE_TO_EDGE, N_SPHERE_RADIUS):
        # Blender sets only Distance (Distance to Edge) or Radius (N-Sphere Radius); the
        # others keep their defaults (Position: the shading point, here the Vector).
        out["color"] = np.zeros((len(q), 3))
        out["position"] = np.asarray(vectors, dtype=np.float64).reshape(-1, 3).copy()
        out["w"] = np.zeros(len(q))
        out["random"] = np.zeros(len(q))
    if s.feature == N_SPHERE_RADIUS:
        out["distance"] = np.zeros(len(q))
    return out


# ------------------------------------------------- Blender's Smooth F1, replayed --------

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
            dist = metrics.distance(P, metrics.value(P, delta))  # Blender's voronoi_distance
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
            position[i, k] = cell[k] + smooth_position[k]  # cells, as an octave's point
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
    return {"distance": distance, "color": color, "point": position[:, :d].copy(),
            "random": random, "radius": np.zeros(m), "visits": np.zeros(m, np.int64)}
