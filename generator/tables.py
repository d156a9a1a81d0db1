"""Traversal tables of the paper (sections 2-3), for d = 1, 2, 3, 4.

Numbering (a compatibility promise: the OSL embeds these ids):

* **Neighbors.** Offsets in {-2..2}^d without the origin and without the 2^d corners
  whose every coordinate is +-2 (20 / 116 / 608). Ids 0 .. 4d-1 are the *primary*
  neighbors (on an axis), ordered by ring (1, then 2), then axis, then sign (+ before -):
  2D: 0:(+1,0) 1:(-1,0) 2:(0,+1) 3:(0,-1) 4:(+2,0) ... 7:(0,-2). The *secondary* neighbors
  follow in lexicographic order of their offsets.
* **Regions.** The unit cell is cut by the planes u_i = 1/2, u_i = u_j and u_i = 1 - u_j.
  With w = u - 1/2, a region is given by the signs of w (bit i set when w_i < 0) and by
  the permutation that sorts the axes by |w_i| descending (ties: lower axis first).
  region id = permutation index * 2^d + sign bits, permutations in lexicographic order
  (itertools.permutations). Region 0 is the *canonical region*: 1/2 <= u_{d-1} <= ... <= u_0.
* **Canonical frame.** For region (perm, signs), canonical axis k is the real axis
  perm[k], flipped when its sign bit is set. A canonical offset o maps to the real offset
  r[perm[k]] = s[perm[k]] * o[k]. All regions' orders are the canonical order mapped so;
  the OSL stores only the canonical row and applies the map per query.
* **Children** of a cell are numbered by bits: bit k set = upper half along axis k.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

DIMENSIONS = (1, 2, 3, 4)
PAPER_DIMENSIONS = (2, 3, 4)  # the paper's (its visit statistics); 1D is ours


def _primary_offsets(d: int) -> list[tuple[int, ...]]:
    result = []
    for ring in (1, 2):
        for axis in range(d):
            for sign in (1, -1):
                o = [0] * d
                o[axis] = sign * ring
                result.append(tuple(o))
    return result


def _is_excluded_corner(o) -> bool:
    """The 2^d corners of the radius-2 block are left to the exactness rings (d >= 2; in 1D
    the neighborhood is the whole block -2..2, its "corners" +-2 being primaries)."""
    return len(o) > 1 and all(abs(c) == 2 for c in o)


@dataclass(frozen=True)
class Tables:
    d: int
    neighbors: np.ndarray          # (N, d) int offsets, by neighbor id
    n_primaries: int               # ids below this are primary
    permutations: tuple            # region permutation list, index = region id // 2^d
    optimal_orders: np.ndarray     # (2^d d!, N) neighbor ids, by region id
    worley_order: np.ndarray       # (N,) neighbor ids in Worley's order (see _worley_key)
    depth_orders: np.ndarray       # (N, 2^d) child indices nearest first, canonical region
    region_centres: np.ndarray     # (R, d) local coordinates u of each region's centroid

    @property
    def n_neighbors(self) -> int:
        return len(self.neighbors)

    @property
    def n_regions(self) -> int:
        return len(self.optimal_orders)

    @property
    def canonical_order(self) -> np.ndarray:
        return self.optimal_orders[0]

    def is_primary(self, neighbor_id) -> bool:
        return neighbor_id < self.n_primaries

    def neighbor_id(self, offset) -> int:
        return self._ids[tuple(int(c) for c in offset)]

    @cached_property
    def _ids(self) -> dict:
        return {tuple(int(c) for c in o): i for i, o in enumerate(self.neighbors)}


def region_of(u: np.ndarray) -> np.ndarray:
    """Region ids of local coordinates u (..., d) in [0, 1]^d."""
    u = np.asarray(u, dtype=np.float64)
    d = u.shape[-1]
    w = u - 0.5
    sign_bits = np.zeros(u.shape[:-1], dtype=np.int64)
    for i in range(d):
        sign_bits |= (w[..., i] < 0).astype(np.int64) << i
    # stable argsort of -|w|: ties keep the lower axis first, as the OSL's sorting network
    perm = np.argsort(-np.abs(w), axis=-1, kind="stable")
    perm_index = _permutation_index(perm, d)
    return perm_index * (1 << d) + sign_bits


def _permutation_index(perm: np.ndarray, d: int) -> np.ndarray:
    lookup = {p: i for i, p in enumerate(_permutations(d))}
    flat = perm.reshape(-1, d)
    idx = np.array([lookup[tuple(int(x) for x in row)] for row in flat], dtype=np.int64)
    return idx.reshape(perm.shape[:-1])


@lru_cache(maxsize=None)
def _permutations(d: int) -> tuple:
    return tuple(itertools.permutations(range(d)))


def region_transform(region: int, d: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(perm, signs) of a region: canonical axis k is real axis perm[k] with sign signs[perm[k]]."""
    perm = _permutations(d)[region >> d]
    signs = tuple(-1 if (region >> i) & 1 else 1 for i in range(d))
    return perm, signs


def canonical_to_real(offset, region: int, d: int) -> tuple[int, ...]:
    perm, signs = region_transform(region, d)
    real = [0] * d
    for k in range(d):
        real[perm[k]] = signs[perm[k]] * offset[k]
    return tuple(real)


def box_chebychev(u: np.ndarray, offset) -> float:
    """Chebychev distance from local point u to the box of the neighbor cell at offset."""
    gaps = [0.0]
    for ui, oi in zip(u, offset):
        if oi > 0:
            gaps.append(oi - ui)
        elif oi < 0:
            gaps.append(ui - oi - 1)
    return max(gaps)


def _base5(offsets: np.ndarray) -> np.ndarray:
    return ((offsets + 2) * 5 ** np.arange(offsets.shape[-1])).sum(axis=-1)


def _canonical_centre(d: int) -> np.ndarray:
    # centroid of the simplex 0 <= w_{d-1} <= ... <= w_0 <= 1/2: vertices (1/2,..,1/2,0,..,0)
    return np.array([0.5 + 0.5 * (d - k) / (d + 1) for k in range(d)])


def _sort_key(centre, offset, is_secondary, neighbor_id):
    return (round(box_chebychev(centre, offset), 12), is_secondary, neighbor_id)


def _worley_key(offset):
    # Worley's fixed shells: the 3^d - 1 ring-1 cells (faces, then edges, then corners: by
    # number of non-zero coordinates), then the ring-2 cells of the neighborhood grouped
    # the same way, then by sum of |offset|; lexicographic within a group.
    ring = max(abs(c) for c in offset)
    return (ring, sum(1 for c in offset if c), sum(abs(c) for c in offset), tuple(offset))


@lru_cache(maxsize=None)
def tables(d: int) -> Tables:
    if d not in DIMENSIONS:
        raise ValueError(f"dimension must be one of {DIMENSIONS}, got {d}")
    primaries = _primary_offsets(d)
    others = [o for o in itertools.product(range(-2, 3), repeat=d)
              if any(o) and not _is_excluded_corner(o) and o not in primaries]
    neighbors = primaries + sorted(others)
    n_prim = len(primaries)

    centre = _canonical_centre(d)
    canonical = sorted(range(len(neighbors)),
                       key=lambda i: _sort_key(centre, neighbors[i], i >= n_prim, i))
    perms = _permutations(d)
    n_regions = len(perms) << d
    orders = np.empty((n_regions, len(neighbors)), dtype=np.int64)
    centres = np.empty((n_regions, d))
    offsets = np.array(neighbors, dtype=np.int64)[canonical]
    id_of_code = np.full(5 ** d, -1, dtype=np.int64)  # offset -> id, offsets coded in base 5
    id_of_code[_base5(np.array(neighbors))] = np.arange(len(neighbors))
    for r in range(n_regions):
        perm, signs = region_transform(r, d)
        real = np.zeros_like(offsets)
        real_centre = np.zeros(d)
        for k in range(d):
            real[:, perm[k]] = signs[perm[k]] * offsets[:, k]
            real_centre[perm[k]] = signs[perm[k]] * (centre[k] - 0.5)
        orders[r] = id_of_code[_base5(real)]
        centres[r] = 0.5 + real_centre

    worley = sorted(range(len(neighbors)), key=lambda i: _worley_key(neighbors[i]))

    depth = np.empty((len(neighbors), 1 << d), dtype=np.int64)
    for i, o in enumerate(neighbors):
        def child_distance(c, o=o):
            # child box of the neighbor, in units of the parent cell, seen from the centre
            lo = [o[k] + 0.5 * ((c >> k) & 1) for k in range(d)]
            gaps = [max(lo[k] - centre[k], centre[k] - lo[k] - 0.5, 0.0) for k in range(d)]
            return (round(max(gaps), 12), round(sum(g * g for g in gaps), 12), c)
        depth[i] = sorted(range(1 << d), key=child_distance)

    return Tables(d=d, neighbors=np.array(neighbors, dtype=np.int64), n_primaries=n_prim,
                  permutations=perms, optimal_orders=orders,
                  worley_order=np.array(worley, dtype=np.int64), depth_orders=depth,
                  region_centres=centres)
