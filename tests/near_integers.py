"""Coordinates a few float32 ulps off an integer: where a renderer puts a flat object
through an integer plane, and where `x - floor(x)` rounds (no bpy).

A renderer's coordinates of a plane at z = 0 come out within a few 1e-8 of 0 once the
object is rotated (its inverse transform rounds); in float32, x - floor(x) is exactly 1.0
for -2^-25 < x < 0. So every axis of a query is tried just below and just above every
integer of a range, on one axis at a time and on all of them (a corner).
"""
from __future__ import annotations

import numpy as np

# Beside 0, either sign: from a subnormal-free tiny value to a few float32 ulps of 1.
TINY = np.array([1e-30, 1e-12, 1e-9, 1e-8, 2.0 ** -26, 2.0 ** -25, 2.9e-8, 6e-8, 1e-7],
                dtype=np.float32)
ULP_STEPS = (1, 2, 3)


def offsets_of(n: int) -> np.ndarray:
    """float32 values within a few ulps below and above the integer n (n itself too)."""
    if n == 0:
        return np.concatenate([[np.float32(0.0)], -TINY, TINY]).astype(np.float32)
    values = [np.float32(n)]
    for direction in (-np.inf, np.inf):
        x = np.float32(n)
        for step in range(max(ULP_STEPS)):
            x = np.nextafter(x, np.float32(direction))
            if step + 1 in ULP_STEPS:
                values.append(x)
    return np.array(values, dtype=np.float32)


def near_integers(rng, count: int, dims: int, low: int = -3, high: int = 3) -> np.ndarray:
    """(count, dims) float32 coordinates: each row near an integer of [low, high] on one
    axis (the others uniform in [low, high)) or, one row in three, on every axis."""
    pool = np.concatenate([offsets_of(n) for n in range(low, high + 1)])
    q = rng.uniform(low, high, (count, dims)).astype(np.float32)
    snapped = rng.choice(pool, (count, dims))
    corner = rng.random(count) < 1.0 / 3.0
    axis = rng.integers(0, dims, count)
    mask = corner[:, None] | (np.arange(dims)[None, :] == axis[:, None])
    # every value of the pool, in order, on the first axis of the first rows
    first = min(count, len(pool))
    snapped[:first, 0], mask[:first, 0] = pool[:first], True
    return np.where(mask, snapped, q).astype(np.float32)
