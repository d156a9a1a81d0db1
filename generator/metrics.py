"""The Distance setting's metrics, written once for the reference model and the oracle.

Euclidean, Manhattan, Chebychev and Minkowski (named and coded in addon/vocabulary.py).
The searches compare "metric values", so that they need no roots: the squared distance
for Euclidean, the sum of |x|^p for Minkowski, the distance itself for the others.
- ``term``: the value of a distance along one axis (the inverse of ``distance``);
- ``add_axis``: a value with one more axis (the terms' sum, for Chebychev their maximum);
- ``value``: the value of a difference vector, axes added first to last;
- ``distance``: the distance of a value (its root);
- ``box_axis`` / ``box_value``: the value from a query to a cell's box, the pruning bound,
  axes added from the last to the first, so that a partial value over the last axes never
  exceeds the whole (the ring and oracle searches prune on it);
- ``from_chebychev``: a lower bound on the value of points at a Chebychev distance;
- ``exponent``: the metric's p;
- ``box_tests_neighbors``: whether the optimal order also box-tests the neighbors between
  its primary ones (p <= BOX_TEST_EXPONENT);
- ``star_walk``: whether the search enumerates the cells as one block out to the ring
  limit, each axis' offsets in gap order: a ball that is a star along the axes (p < 1) on
  the uniform grid, 2D-4D;
- ``window_walk``: whether the search visits the 3^d window straight through, then the
  rest of the 5^d block and the rings from ring 3 (Manhattan on the uniform grid, 2D-4D).
Adding a metric takes a choice in vocabulary.DISTANCE and its branches here (in Python;
the shader's are in osl/src/metric_axis.osl.j2 and metric.osl.j2).

The compiled functions take P, any tuple with the fields metric (the code), p (the
Minkowski exponent) and d (the dimensions): kernels.Params, or ``Metric``'s.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from addon import vocabulary as vocab

EUCLIDEAN, MANHATTAN, CHEBYCHEV, MINKOWSKI = (vocab.DISTANCE.code(name) for name in (
    "EUCLIDEAN", "MANHATTAN", "CHEBYCHEV", "MINKOWSKI"))


def exponent(metric: int, p: float) -> float:
    """p of the metric: the distance of (x, .., x) on d axes is x d^(1/p)."""
    return {EUCLIDEAN: 2.0, MANHATTAN: 1.0, CHEBYCHEV: math.inf}.get(metric, float(p))


# The optimal order's primary thresholds bound every metric by the Chebychev distance,
# which for small p is loose away from the axes: the ball is a star (Manhattan: an
# octahedron), so most cells of the radius-2 neighborhood are farther than F_n while the
# walk goes on (3D F1, Minkowski 0.5: 87 cells visited per query, 21 boxes nearer than
# F1). Up to this exponent the walk box-tests every neighbor, as Worley's order does.
BOX_TEST_EXPONENT = 1.5


@njit(cache=True)
def box_tests_neighbors(P):
    return P.metric == MANHATTAN or (P.metric == MINKOWSKI and P.p <= BOX_TEST_EXPONENT)


# For p < 1 the cells that can hold a nearer point lie along the axes, few of the radius-2
# neighborhood's (608 in 4D, each box-tested): on the uniform grid from 2D the search then
# visits the own cell, and the block of cells out to the ring limit axis by axis, each
# axis' offsets in the order of their gaps (0, the nearer side's 1, -1, 2, ...) and cut at
# the first whose gaps so far reach F_n, so it steps along the star's arms (3D F1 at
# p = 0.5: 23 cells a query, Blender's window 27; 3,162 instructions, ring by ring from
# ring 1 7,619; docs/performance.md).
STAR_WALK_DIMENSIONS = 2


@njit(cache=True)
def star_walk(P):
    return (P.metric == MINKOWSKI and P.p < 1.0 and P.depth == 0
            and P.d >= STAR_WALK_DIMENSIONS)


# Manhattan's ball is an octahedron, which the optimal order's Chebychev thresholds bound
# loosely: on the uniform grid its walk box-tests most of the radius-2 neighborhood before
# it may stop (2D F1: 38.6 conditional branches a query, Blender's 3). Where so, the walk
# visits the 3^d window around the query's cell straight through, as Blender's Voronoi
# does, and only when F_n exceeds the Chebychev distance to ring 2 the rest of the 5^d
# block (each axis' offsets in gap order, cut at F_n), then the rings from ring 3
# (docs/performance.md).
WINDOW_WALK_DIMENSIONS = 2


@njit(cache=True)
def window_walk(P):
    return P.metric == MANHATTAN and P.depth == 0 and P.d >= WINDOW_WALK_DIMENSIONS


@njit(cache=True)
def term(P, x):
    """The metric value of a distance x >= 0 along one axis (|x|^2, |x|^p, |x|)."""
    if P.metric == EUCLIDEAN:
        return x * x
    if P.metric == MINKOWSKI:
        return x ** P.p
    return x


@njit(cache=True)
def add_axis(P, acc, x):
    """The value acc of some axes with one more axis, whose difference is x >= 0."""
    t = term(P, x)
    return max(acc, t) if P.metric == CHEBYCHEV else acc + t


@njit(cache=True)
def value(P, diff):
    """The metric value of a difference vector diff[:P.d], axes added first to last."""
    acc = 0.0
    for k in range(P.d):
        acc = add_axis(P, acc, abs(diff[k]))
    return acc


@njit(cache=True)
def values(P, diffs):
    """``value`` of each row of diffs (m, P.d)."""
    out = np.empty(diffs.shape[0])
    for i in range(diffs.shape[0]):
        out[i] = value(P, diffs[i])
    return out


@njit(cache=True)
def distance(P, v):
    """The distance of a metric value v (a float or an array)."""
    if P.metric == EUCLIDEAN:
        return np.sqrt(v)
    if P.metric == MINKOWSKI:
        return v ** (1.0 / P.p)
    return v


@njit(cache=True)
def from_chebychev(P, t):
    """A lower bound, in metric-value form, for points at Chebychev distance >= t."""
    return term(P, max(t, 0.0))


@njit(cache=True)
def axis_gap(q, lo, size):
    """The distance from coordinate q to the interval [lo, lo + size]."""
    return max(max(lo - q, q - (lo + size)), 0.0)


@njit(cache=True)
def box_axis(P, acc, q, x, k, size):
    """The value acc of the box's axes after k with axis k added: the box of cell x
    (ints, in units of size) from query q."""
    return add_axis(P, acc, axis_gap(q[k], x[k] * size, size))


@njit(cache=True)
def box_value(P, q, x, size):
    """The metric value from q to the box of cell x (ints, in units of size), last axis
    first."""
    acc = 0.0
    for k in range(P.d - 1, -1, -1):
        acc = box_axis(P, acc, q, x, k, size)
    return acc


_Spec = namedtuple("_Spec", "metric p d")


class Metric:
    """A metric's values of difference vectors and distances of values, on arrays."""

    def __init__(self, code: int, exponent: float):
        self.code, self.p = code, float(exponent)  # code: the Metric setting

    def value(self, diff: np.ndarray) -> np.ndarray:
        diff = np.asarray(diff, dtype=np.float64)
        flat = np.ascontiguousarray(diff.reshape(-1, diff.shape[-1]))
        return values(_Spec(self.code, self.p, flat.shape[1]), flat).reshape(diff.shape[:-1])

    def distance(self, value):
        value = value if isinstance(value, np.ndarray) else float(value)
        return distance(_Spec(self.code, self.p, 0), value)
