"""The reference model: exact F1-F4 on the uniform and adaptive grids, vectorised over queries.

It follows, step for step, the traversal the OSL shader runs (so it also counts the cells
whose feature point is computed), and uses the same tables (``tables``) and hashes
(``hashes``). The settings are sanitised exactly as in the shader (``sanitize``).

Traversal of one query q (in cell units, q = Vector * Scale):
1. Locate the leaf (cell c, level l) that holds q: descend while the cell splits.
2. Visit the own leaf, then the level-l neighbors, either in the *optimal order* of
   q's region (stop before a primary neighbor once F_n <= its threshold) or in
   *Worley's* fixed order (skip a cell once F_n <= the Chebyshev distance to its box).
   A neighbor whose ancestor is a coarser leaf contributes that leaf's point (once: a
   point already among the n best is not inserted again); a neighbor that splits is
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

import itertools
import math
from dataclasses import field, make_dataclass, replace
from functools import lru_cache

import numpy as np

from . import hashes
from .tables import tables

from addon import vocabulary as vocab
from addon.vocabulary import COORD_LIMIT, EXPONENT_RANGE, MAX_DEPTH  # noqa: F401 (re-exported)

EUCLIDEAN, MANHATTAN, CHEBYSHEV, MINKOWSKI = (vocab.DISTANCE.code(name) for name in (
    "EUCLIDEAN", "MANHATTAN", "CHEBYCHEV", "MINKOWSKI"))
F2_MINUS_F1 = vocab.FEATURE.code("F2_F1")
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
    return replace(s, **clean)


def n_searched(feature: int) -> int:
    return 2 if feature == F2_MINUS_F1 else feature + 1


def query_points(vectors, w, s: Settings) -> np.ndarray:
    """Query points in cell units, as float32 like the shader: (N, d) float64 array."""
    v = np.asarray(vectors, dtype=np.float32).reshape(-1, 3)
    comps = [v[:, 0], v[:, 1]]
    if s.dimensions >= 3:
        comps.append(v[:, 2])
    if s.dimensions == 4:
        comps.append(np.asarray(w, dtype=np.float32).reshape(-1))
    q = np.stack(comps, axis=1) * np.float32(s.scale)
    q = np.where(np.isfinite(q), q, np.float32(0.0))
    return np.clip(q, -COORD_LIMIT, COORD_LIMIT).astype(np.float64)


class Metric:
    """Distances in metric-value form, and conversions of Chebyshev bounds to it."""

    def __init__(self, code: int, exponent: float):
        self.code, self.p = code, exponent  # code: the Metric setting

    def value(self, diff: np.ndarray) -> np.ndarray:
        a = np.abs(diff)
        if self.code == EUCLIDEAN:
            return (a * a).sum(axis=-1)
        if self.code == MANHATTAN:
            return a.sum(axis=-1)
        if self.code == CHEBYSHEV:
            return a.max(axis=-1)
        return (a ** self.p).sum(axis=-1)

    def from_chebyshev(self, t):
        """A lower bound, in metric-value form, for points at Chebyshev distance >= t."""
        t = np.maximum(t, 0.0)
        if self.code == EUCLIDEAN:
            return t * t
        if self.code == MINKOWSKI:
            return t ** self.p
        return t

    def distance(self, value):
        if self.code == EUCLIDEAN:
            return np.sqrt(value)
        if self.code == MINKOWSKI:
            return value ** (1.0 / self.p)
        return value

    def ring_limit(self, d: int) -> int:
        """Rings of level-0 cells the exactness search may need (see module doc)."""
        p = {EUCLIDEAN: 2.0, MANHATTAN: 1.0, CHEBYSHEV: math.inf}.get(self.code, self.p)
        return int(math.floor(2.0 * d ** (1.0 / p))) + 2


class Grid:
    """Leaves, split decisions and feature points of the (adaptive) grid."""

    def __init__(self, s: Settings):
        self.s = s
        self.d = s.dimensions
        self.hash_name = vocab.HASH.by_code(s.hash).identifier  # a key of hashes.HASHES
        self.depth = s.max_depth if s.grid == 1 else 0
        self.inv_scale = 1.0 / s.scale if s.scale != 0.0 else 0.0

    def splits(self, cells: np.ndarray, level: np.ndarray) -> np.ndarray:
        """Whether cells (m, d) at levels (m,) split into 2^d children."""
        level = np.broadcast_to(np.asarray(level), cells.shape[:1])
        out = level < self.depth
        if not out.any():
            return out
        h = hashes.cell_units(self.hash_name, list(cells.T), level, self.s.seed, hashes.SALT_SPLIT)[0]
        size = np.ldexp(1.0, -level)
        centre = (cells + 0.5) * size[:, None] * self.inv_scale
        g = np.array(self.s.density_gradient, dtype=np.float64)[: min(self.d, 3)]
        density = np.clip(self.s.density_offset + centre[:, : len(g)] @ g, 0.0, 1.0)
        return out & (h < self.s.split_probability * density)

    def points(self, cells: np.ndarray, level: np.ndarray) -> np.ndarray:
        """Feature points (m, d), in level-0 cell units, of leaves (cells, level)."""
        h = np.stack(hashes.cell_units(self.hash_name, list(cells.T), level, self.s.seed,
                                       hashes.SALT_POINT)[: self.d], axis=1)
        size = np.ldexp(1.0, -np.asarray(level))
        return (cells + 0.5 + self.s.randomness * (h - 0.5)) * np.reshape(size, (-1, 1))

    def locate(self, q: np.ndarray):
        """Leaf (cells, levels) containing each query point."""
        level = np.zeros(len(q), dtype=np.int64)
        cells = np.floor(q).astype(np.int64)
        pending = np.arange(len(q))
        for k in range(self.depth):
            split = self.splits(cells[pending], k)
            pending = pending[split]
            if not len(pending):
                break
            level[pending] = k + 1
            cells[pending] = np.floor(np.ldexp(q[pending], k + 1)).astype(np.int64)
        return cells, level


class Search:
    """The n best (metric value, leaf) per query, with visit counts."""

    def __init__(self, q: np.ndarray, n: int, grid: Grid, metric: Metric):
        m = len(q)
        self.q, self.n, self.grid, self.metric = q, n, grid, metric
        self.best = np.full((m, n), np.inf)
        self.cells = np.zeros((m, n, q.shape[1]), dtype=np.int64)
        self.levels = np.full((m, n), -1, dtype=np.int64)
        self.visits = np.zeros(m, dtype=np.int64)

    @property
    def fn(self) -> np.ndarray:
        return self.best[:, -1]

    def candidate(self, idx: np.ndarray, cells: np.ndarray, level: np.ndarray) -> None:
        """Consider the points of leaves (cells, level) for queries idx."""
        if not len(idx):
            return
        level = np.broadcast_to(np.asarray(level), idx.shape)
        self.visits[idx] += 1
        value = self.metric.value(self.grid.points(cells, level) - self.q[idx])
        better = value < self.best[idx, -1]
        idx, cells, level, value = idx[better], cells[better], level[better], value[better]
        # a coarse leaf reached through several neighbors is inserted once
        same = (self.levels[idx] == level[:, None]) & (self.cells[idx] == cells[:, None, :]).all(-1)
        fresh = ~same.any(axis=1)
        idx, cells, level, value = idx[fresh], cells[fresh], level[fresh], value[fresh]
        slot = (self.best[idx] <= value[:, None]).sum(axis=1)  # after equal values
        for j in range(self.n - 1, 0, -1):
            move = slot < j
            rows = idx[move]
            self.best[rows, j] = self.best[rows, j - 1]
            self.cells[rows, j] = self.cells[rows, j - 1]
            self.levels[rows, j] = self.levels[rows, j - 1]
        self.best[idx, slot] = value
        self.cells[idx, slot] = cells
        self.levels[idx, slot] = level

    def box_value(self, idx, cells, level) -> np.ndarray:
        """Metric value of the distance from q to the boxes of cells at level."""
        size = np.ldexp(1.0, -np.asarray(level)).reshape(-1, 1)
        lo = cells * size
        q = self.q[idx]
        gap = np.maximum(np.maximum(lo - q, q - (lo + size)), 0.0)
        return self.metric.value(gap)

    def visit_cell(self, idx, cells, level, child_bits) -> None:
        """Cell (cells, level) whose ancestors all split: its leaf, or its subtree.

        child_bits (m, 2^d, d): the real child offsets in visiting order per query."""
        if not len(idx):
            return
        split = self.grid.splits(cells, level)
        self.candidate(idx[~split], cells[~split], level[~split])
        if not split.any():
            return
        idx, cells, level, child_bits = idx[split], cells[split], level[split], child_bits[split]
        for c in range(child_bits.shape[1]):
            child = 2 * cells + child_bits[:, c]
            near = self.box_value(idx, child, level + 1) < self.best[idx, -1]
            self.visit_cell(idx[near], child[near], level[near] + 1, child_bits[near])

    def visit_neighbor(self, idx, cells, level, child_bits) -> None:
        """Neighbor cells at the query's leaf level: a coarser leaf, a leaf or a subtree."""
        pending = np.ones(len(idx), dtype=bool)
        for k in range(int(level.max(initial=0))):
            rows = np.nonzero(pending & (level > k))[0]
            if not len(rows):
                break
            ancestor = cells[rows] >> (level[rows] - k)[:, None]
            leaf = ~self.grid.splits(ancestor, k)
            self.candidate(idx[rows[leaf]], ancestor[leaf], k)
            pending[rows[leaf]] = False
        self.visit_cell(idx[pending], cells[pending], level[pending], child_bits[pending])


def _canonical_frame(u: np.ndarray):
    """Per query: perm (m, d), signs (m, d) and a (m, d) = |u - 1/2| by canonical axis."""
    w = u - 0.5
    perm = np.argsort(-np.abs(w), axis=1, kind="stable")
    signs = np.where(w < 0, -1, 1)
    a = np.take_along_axis(np.abs(w), perm, axis=1)
    return perm, signs, a


def _to_real(offsets_can: np.ndarray, perm, signs) -> np.ndarray:
    """Canonical offsets (d,) or (m, d) to real offsets (m, d) per query."""
    m, d = perm.shape
    o = np.broadcast_to(offsets_can, (m, d))
    real = np.zeros((m, d), dtype=np.int64)
    rows = np.arange(m)
    for k in range(d):
        axis = perm[:, k]
        real[rows, axis] = signs[rows, axis] * o[:, k]
    return real


def _child_bits(order: np.ndarray, perm, signs) -> np.ndarray:
    """Canonical child indices in visiting order -> real child bit offsets (m, 2^d, d)."""
    d = perm.shape[1]
    bits = (np.asarray(order)[:, None] >> np.arange(d)[None]) & 1       # (2^d, d) canonical
    sign_can = np.take_along_axis(signs, perm, axis=1)[:, None, :]       # (m, 1, d)
    real_can = np.where(sign_can > 0, bits[None], 1 - bits[None])        # by canonical axis
    inverse = np.argsort(perm, axis=1)[:, None, :]                       # real axis -> k
    return np.take_along_axis(real_can, np.broadcast_to(inverse, real_can.shape), axis=2)


def _no_children(m: int, d: int) -> np.ndarray:
    return np.zeros((m, 0, d), dtype=np.int64)


def _identity_child_bits(m: int, d: int) -> np.ndarray:
    bits = np.array([[(c >> k) & 1 for k in range(d)] for c in range(1 << d)], dtype=np.int64)
    return np.broadcast_to(bits, (m, 1 << d, d))


def _neighborhood_optimal(search: Search, cells, level, u):
    T = tables(search.q.shape[1])
    perm, signs, a = _canonical_frame(u)
    size = np.ldexp(1.0, -level)
    active = np.arange(len(cells))
    for nid in T.canonical_order:
        o = T.neighbors[nid]
        if T.is_primary(nid):
            k = int(np.nonzero(o)[0][0])
            ring = abs(int(o[k]))
            t = ring - 0.5 + (a[active, k] if o[k] < 0 else -a[active, k])
            keep = search.fn[active] > search.metric.from_chebyshev(t * size[active])
            active = active[keep]
            if not len(active):
                break
        real = _to_real(o, perm[active], signs[active])
        bits = (_child_bits(T.depth_orders[nid], perm[active], signs[active])
                if search.grid.depth else _no_children(len(active), len(o)))
        search.visit_neighbor(active, cells[active] + real, level[active], bits)
    return a


def _neighborhood_worley(search: Search, cells, level, u):
    T = tables(search.q.shape[1])
    size = np.ldexp(1.0, -level)
    everyone = np.arange(len(cells))
    for nid in T.worley_order:
        o = T.neighbors[nid]
        gap = np.where(o > 0, o - u, np.where(o < 0, u - o - 1, 0.0)).max(axis=1)
        bound = search.metric.from_chebyshev(gap * size)
        idx = everyone[search.fn > bound]
        bits = _identity_child_bits(len(idx), len(o))
        search.visit_neighbor(idx, cells[idx] + o, level[idx], bits)
    return _canonical_frame(u)[2]


@lru_cache(maxsize=None)
def _ring_offsets(d: int, r: int) -> np.ndarray:
    """Offsets of Chebyshev norm r, in the OSL's loop order (axis 0 fastest)."""
    block = (tuple(reversed(o)) for o in itertools.product(range(-r, r + 1), repeat=d))
    return np.array([o for o in block if max(abs(c) for c in o) == r],
                    dtype=np.int64).reshape(-1, d)


def _extend(search: Search, level, a) -> None:
    """Exactness search over rings of level-0 cells (module doc, step 3)."""
    d = search.q.shape[1]
    size = np.ldexp(1.0, -level)
    outside = np.minimum(1.5 - a[:, -1], 2.5 - a[:, 0]) * size
    idx = np.nonzero(search.fn > search.metric.from_chebyshev(outside))[0]
    if not len(idx):
        return
    q = search.q[idx]
    c0 = np.floor(q).astype(np.int64)
    u0 = q - c0
    m0 = np.minimum(u0, 1.0 - u0).min(axis=1)
    visited_here = level[idx] == 0  # their radius-2 neighborhood was level-0 cells
    for r in range(search.metric.ring_limit(d) + 1):
        if r >= 1:
            keep = search.fn[idx] > search.metric.from_chebyshev(r - 1 + m0)
            idx, c0, m0, visited_here = idx[keep], c0[keep], m0[keep], visited_here[keep]
        if not len(idx):
            return
        ring = _ring_offsets(d, r)
        # cells farther than F_n now stay farther (F_n only shrinks): filter them at once
        cells = c0[:, None, :] + ring[None]
        box = search.box_value(np.repeat(idx, len(ring)), cells.reshape(-1, d),
                               np.zeros(len(idx) * len(ring), np.int64)).reshape(len(idx), -1)
        needed = box < search.fn[idx][:, None]
        inner = (np.abs(ring).max(axis=1) <= 2) & ~(np.abs(ring) == 2).all(axis=1)
        needed &= ~(visited_here[:, None] & inner[None])
        for j in np.nonzero(needed.any(axis=0))[0]:
            todo = needed[:, j] & (box[:, j] < search.fn[idx])
            rows = np.nonzero(todo)[0]
            search.visit_cell(idx[rows], cells[rows, j], np.zeros(len(rows), np.int64),
                              _identity_child_bits(len(rows), d))


def search(q: np.ndarray, s: Settings, *, exact: bool = True) -> Search:
    """Run the traversal of settings s (already sanitised) for query points q (m, d)."""
    grid, metric = Grid(s), Metric(s.metric, s.exponent)
    result = Search(q, n_searched(s.feature), grid, metric)
    cells, level = grid.locate(q)
    u = np.ldexp(q, level[:, None]) - cells
    everyone = np.arange(len(q))
    result.candidate(everyone, cells, level)
    neighborhood = _neighborhood_worley if s.traversal == WORLEY else _neighborhood_optimal
    a = neighborhood(result, cells, level, u)
    if exact:
        _extend(result, level, a)
    return result


def outputs(found: Search, s: Settings) -> dict:
    """Shader outputs from the n best of a search."""
    metric, grid = found.metric, found.grid
    dist = metric.distance(found.best)
    if s.feature == F2_MINUS_F1:
        distance, slot = dist[:, 1] - dist[:, 0], 0
    else:
        distance, slot = dist[:, -1], -1
    cells = found.cells[:, slot]
    level = found.levels[:, slot]
    point = grid.points(cells, level) * grid.inv_scale
    color = np.stack(hashes.cell_units(grid.hash_name, list(cells.T), level, s.seed,
                                       hashes.SALT_COLOR)[:3], axis=1)
    rand = hashes.cell_units(grid.hash_name, list(cells.T), level, s.seed, hashes.SALT_RANDOM)[0]
    d = s.dimensions
    position = np.zeros((len(cells), 3))
    position[:, : min(d, 3)] = point[:, : min(d, 3)]
    w = point[:, 3] if d == 4 else np.zeros(len(cells))
    return {"distance": distance, "color": color, "position": position, "w": w,
            "random": rand}


def evaluate(vectors, w, settings: Settings, *, exact: bool = True) -> dict:
    """Shader outputs for Vector inputs (N, 3) and W inputs (N,), like the OSL node."""
    s = sanitize(settings)
    q = query_points(vectors, w, s)
    return outputs(search(q, s, exact=exact), s)
