"""An independent model of Blender's Voronoi Texture: its points, and the exact answer.

Written for the parity tests (tests/test_voronoi_parity.py) from what Blender's Cycles
OSL sources say (node_hash.h, node_voronoi.h, node_fractal_voronoi.h and the
node_voronoi_texture shader, read in each bpy wheel), and from OSL's definition of
``hashnoise`` (oslnoise.h: HashNoise = Bob Jenkins' lookup3 ``inthash`` of the floats'
bits, ``bits_to_01`` = bits * float(1 / (2^32 - 1))). It imports nothing from
generator/: it is the referee between Blender and our shader, not a copy of either.

What is modelled:
* Blender's points. 5.x: the signed-int PCG-style ``hash_int{2,3,4}_to_vector*`` of the
  cell, 1D through ``hashnoise``; 4.x: ``hash_vector*_to_vector*`` built on hashnoise of
  the cell's float coordinates. The point of a cell is ``cell + Randomness * hash``, its
  Color another hash of the cell (``point_hash``, ``color_hash``).
* The exact answer, by brute force over a window of cells that grows until it provably
  holds the answer (every point lies inside its own cell, so a cell at Chebychev ring
  k >= 1 of the query's cell is farther than k - 1 in every metric offered):
  F1, F2 (nearest and second nearest in the chosen metric), Distance to Edge (Euclidean
  distance to the nearest bisector of the query's nearest point with any other point),
  N-Sphere Radius (half the distance from the query's nearest point, Euclidean, to the
  point nearest to it). Smooth F1 is defined by Blender as its own fold over its 5^d
  window, so that fold is replayed (in float64) over that window.
* Detail > 0: each octave exact, combined with Blender's fractal arithmetic
  (FRACTAL_VORONOI_X_FX and FRACTAL_VORONOI_DISTANCE_TO_EDGE_FUNCTION), Normalize too.

Everything after the hash is float64; inputs (coordinates times Scale, octave
coordinates) are formed in float32 as Blender forms them. ``evaluate`` returns, per query,
the outputs and an ``ambiguous`` mask: queries where two points are within TIE of being
the chosen one at some octave, so that Color/Position (and Radius) are not decided by
the distance alone.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

TIE = 1e-5          # distances closer than this (relative, at least absolute) are a tie
MAX_WINDOW = 24     # farthest reach searched, in cells (a query needing more is an error)
FEATURES = ("f1", "f2", "smooth_f1", "distance_to_edge", "n_sphere_radius")
METRICS = ("euclidean", "manhattan", "chebychev", "minkowski")


# ---------------------------------------------------------------------------------------
# OSL's hashnoise: lookup3 inthash of the float bits

def _rot(x, k):
    return (x << np.uint32(k)) | (x >> np.uint32(32 - k))


def _bjmix(a, b, c):
    a = a - c; a ^= _rot(c, 4); c = c + b
    b = b - a; b ^= _rot(a, 6); a = a + c
    c = c - b; c ^= _rot(b, 8); b = b + a
    a = a - c; a ^= _rot(c, 16); c = c + b
    b = b - a; b ^= _rot(a, 19); a = a + c
    c = c - b; c ^= _rot(b, 4); b = b + a
    return a, b, c


def _bjfinal(a, b, c):
    c ^= b; c = c - _rot(b, 14)
    a ^= c; a = a - _rot(c, 11)
    b ^= a; b = b - _rot(a, 25)
    c ^= b; c = c - _rot(b, 16)
    a ^= c; a = a - _rot(c, 4)
    b ^= a; b = b - _rot(a, 14)
    c ^= b; c = c - _rot(b, 24)
    return c


def inthash(*keys) -> np.ndarray:
    """lookup3 hash of 1-4 uint32 words (OSL's unrolled ``inthash``)."""
    keys = [np.asarray(k, dtype=np.uint32) for k in keys]
    shape = np.broadcast_shapes(*(k.shape for k in keys))
    start = np.full(shape, (0xDEADBEEF + (len(keys) << 2) + 13) & 0xFFFFFFFF, dtype=np.uint32)
    a, b, c = start.copy(), start.copy(), start.copy()
    a = a + keys[0]
    if len(keys) > 1:
        b = b + keys[1]
    if len(keys) > 2:
        c = c + keys[2]
    if len(keys) == 4:
        a, b, c = _bjmix(a, b, c)
        a = a + keys[3]
    return _bjfinal(a, b, c)


BITS_TO_01 = np.float32(1.0 / 4294967295.0)


def hashnoise(*values) -> np.ndarray:
    """OSL ``hashnoise(x)``, ``(x, y)``, ``(point)``, ``(point, w)``: float32 in [0, 1]."""
    bits = [np.ascontiguousarray(np.asarray(v, dtype=np.float32)).view(np.uint32) for v in values]
    with np.errstate(over="ignore"):
        return inthash(*bits).astype(np.float32) * BITS_TO_01


# ---------------------------------------------------------------------------------------
# Blender 5.x: signed-int PCG-style hashes (int32 arithmetic wraps)

_INV31 = np.float32(1.0) / np.float32(0x7FFFFFFF)


def _to01(v):
    return (v & np.int32(0x7FFFFFFF)).astype(np.float32) * _INV31


def hash_int(cells: np.ndarray) -> np.ndarray:
    """hash_int{2,3,4}_to_vector{2,3,4} of integer cells (..., d), d = 2..4: float32."""
    k = np.asarray(cells).astype(np.int64).astype(np.int32)
    with np.errstate(over="ignore"):
        v = [k[..., i] * np.int32(1664525) + np.int32(1013904223) for i in range(k.shape[-1])]
        d = len(v)

        def mix(v):
            if d == 2:
                v[0] = v[0] + v[1] * np.int32(1664525)
                v[1] = v[1] + v[0] * np.int32(1664525)
            elif d == 3:
                v[0] = v[0] + v[1] * v[2]
                v[1] = v[1] + v[2] * v[0]
                v[2] = v[2] + v[0] * v[1]
            else:
                v[0] = v[0] + v[1] * v[3]
                v[1] = v[1] + v[2] * v[0]
                v[2] = v[2] + v[0] * v[1]
                v[3] = v[3] + v[1] * v[2]
        mix(v)
        v = [x ^ (x >> np.int32(16)) for x in v]
        mix(v)
    return np.stack([_to01(x) for x in v], axis=-1)


# ---------------------------------------------------------------------------------------
# Point and color hashes of a cell, per Blender version

def point_hash(cells: np.ndarray, version: int) -> np.ndarray:
    """(..., d) hash in [0, 1] of integer cells (..., d): the point is cell + r * hash."""
    d = cells.shape[-1]
    if d == 1 or version < 5:
        f = np.asarray(cells, dtype=np.float32)
        c = [f[..., i] for i in range(d)]
        one, two = np.float32(1.0), np.float32(2.0)
        if d == 1:
            out = [hashnoise(c[0])]
        elif d == 2:
            out = [hashnoise(c[0], c[1]), hashnoise(c[0], c[1], np.full_like(c[0], one))]
        elif d == 3:
            out = [hashnoise(*c), hashnoise(*c, np.full_like(c[0], one)),
                   hashnoise(*c, np.full_like(c[0], two))]
        else:
            x, y, z, w = c
            out = [hashnoise(x, y, z, w), hashnoise(w, x, y, z), hashnoise(z, w, x, y),
                   hashnoise(y, z, w, x)]
        return np.stack(out, axis=-1)
    return hash_int(cells)


def color_hash(cells: np.ndarray, version: int) -> np.ndarray:
    """(..., 3) Color of integer cells (..., d)."""
    d = cells.shape[-1]
    if d == 1 or version < 5:
        f = np.asarray(cells, dtype=np.float32)
        c = [f[..., i] for i in range(d)]
        one, two = (np.full_like(c[0], np.float32(v)) for v in (1.0, 2.0))
        if d == 1:
            out = [hashnoise(c[0]), hashnoise(c[0], one), hashnoise(c[0], two)]
        elif d == 2:
            out = [hashnoise(c[0], c[1]), hashnoise(c[0], c[1], one), hashnoise(c[0], c[1], two)]
        elif d == 3:
            out = [hashnoise(*c), hashnoise(*c, one), hashnoise(*c, two)]
        else:
            x, y, z, w = c
            out = [hashnoise(x, y, z, w), hashnoise(z, x, w, y), hashnoise(w, z, y, x)]
        return np.stack(out, axis=-1)
    if d == 2:
        cells = np.concatenate([cells, np.zeros(cells.shape[:-1] + (1,), cells.dtype)], axis=-1)
    return hash_int(cells)[..., :3]


# ---------------------------------------------------------------------------------------
# Metrics and windows

def metric_distance(diff: np.ndarray, metric: str, exponent: float) -> np.ndarray:
    """Distance of difference vectors (..., d) in float64."""
    a = np.abs(diff)
    if a.shape[-1] == 1 or metric == "euclidean":
        return np.sqrt((a * a).sum(-1))
    if metric == "manhattan":
        return a.sum(-1)
    if metric == "chebychev":
        return a.max(-1)
    if metric == "minkowski":
        return (a ** exponent).sum(-1) ** (1.0 / exponent)
    raise ValueError(metric)


def window_offsets(d: int, radius: int) -> np.ndarray:
    """(W, d) integer offsets, x fastest (Blender's loop order: for u, k, j, i)."""
    r = range(-radius, radius + 1)
    return np.array([tuple(reversed(o)) for o in itertools.product(r, repeat=d)], dtype=np.int64)


@dataclass
class Points:
    """The points of a window of cells around each query, relative to the query's cell."""
    base: np.ndarray      # (n, d) int64: the query's cell
    local: np.ndarray     # (n, d) float64: query - base (exact)
    offsets: np.ndarray   # (W, d) int64
    rel: np.ndarray       # (n, W, d) float64: point - base
    radius: int


def window_points(coord: np.ndarray, randomness: float, version: int, radius: int,
                  offsets: np.ndarray | None = None) -> Points:
    """The points of the cells at ``offsets`` (default: the cube of ``radius``) around
    each query's cell."""
    coord = np.asarray(coord, dtype=np.float32)
    base_f = np.floor(coord)
    base = base_f.astype(np.int64)
    local = (coord - base_f).astype(np.float64)  # exact in float32
    if offsets is None:
        offsets = window_offsets(coord.shape[-1], radius)
    cells = base[:, None, :] + offsets[None, :, :]
    h = point_hash(cells, version).astype(np.float64)
    rel = offsets[None, :, :] + h * np.float64(np.float32(randomness))
    return Points(base, local, offsets, rel, radius)


def lower_bound(offsets: np.ndarray, metric: str, exponent: float) -> np.ndarray:
    """A lower bound of the distance from any query in cell 0 to any point of the cell at
    each offset: every point lies inside its cell, so along an axis the gap is at least
    |offset| - 1."""
    gap = np.maximum(0, np.abs(offsets) - 1).astype(np.float64)
    return metric_distance(gap, metric, exponent)


def _tie(d):
    return TIE * np.maximum(1.0, np.abs(d))


# ---------------------------------------------------------------------------------------
# One octave, exact

@dataclass
class Octave:
    distance: np.ndarray
    color: np.ndarray       # (n, 3)
    position: np.ndarray    # (n, d) in octave coordinates
    radius: np.ndarray
    ambiguous: np.ndarray   # (n,) bool
    window: np.ndarray = field(default=None)   # (n,) reach of the search that proved it


def _select(coord, randomness, version, solve, metric="euclidean", exponent=1.0):
    """Run ``solve(points) -> (values, reach)`` until each query's answer is provably
    exact: ``reach`` is the distance within which a cell's points could still change the
    answer, so the answer holds once every cell whose lower bound (``lower_bound``) is
    below it was searched. First the 5^d cube (every cell outside it is at least 2 away),
    then, for the queries that reach farther, grouped by reach in steps of 1/2, every cell
    whose lower bound is below their group's reach."""
    n, d = coord.shape
    result = None
    used = np.zeros(n)
    pending = [(np.arange(n), window_offsets(d, 2), 2.0)]
    while pending:
        todo, offsets, bound = pending.pop()
        pts = window_points(coord[todo], randomness, version, 0, offsets)
        values, reach = solve(pts)
        ok = reach <= bound
        if result is None:
            result = [np.zeros((n,) + v.shape[1:], v.dtype) for v in values]
        for r, v in zip(result, values):
            r[todo[ok]] = v[ok]
        used[todo[ok]] = bound
        todo, reach = todo[~ok], reach[~ok]
        if not len(todo):
            continue
        if reach.max() > MAX_WINDOW:
            raise RuntimeError(f"{len(todo)} queries reach beyond {MAX_WINDOW} cells")
        level = np.maximum(np.ceil(reach * 2.0) / 2.0, bound + 0.5)
        for value in np.unique(level):
            cube = window_offsets(d, int(np.ceil(value)) + 1)
            pending.append((todo[level == value],
                            cube[lower_bound(cube, metric, exponent) < value], float(value)))
    return result, used


def exact_fn(coord, n_th, metric, exponent, randomness, version) -> Octave:
    """F1 (n_th=1) or F2 (n_th=2) at octave coordinates (n, d) float32."""
    d = coord.shape[-1]

    def solve(pts):
        dist = metric_distance(pts.rel - pts.local[:, None, :], metric, exponent)
        order = np.argsort(dist, axis=1, kind="stable")
        rows = np.arange(len(dist))[:, None]
        ds = dist[rows, order]
        pick = order[:, n_th - 1]
        chosen = ds[:, n_th - 1]
        amb = np.abs(ds[:, n_th] - chosen) < _tie(chosen)
        if n_th > 1:
            amb |= np.abs(ds[:, n_th - 2] - chosen) < _tie(chosen)
        cell = pts.base + pts.offsets[pick]
        color = color_hash(cell, version).astype(np.float64)
        position = pts.base + pts.rel[np.arange(len(dist)), pick]
        # a cell can hold a nearer point only if its lower bound is below the chosen one
        return (chosen, color, position, amb), chosen

    (distance, color, position, amb), used = _select(coord, randomness, version, solve,
                                                     metric if d > 1 else "euclidean", exponent)
    return Octave(distance, color, position, np.zeros(len(coord)), amb, used)


def _nearest_euclidean(pts):
    dist = np.sqrt(((pts.rel - pts.local[:, None, :]) ** 2).sum(-1))
    order = np.argsort(dist, axis=1, kind="stable")
    rows = np.arange(len(dist))
    i0 = order[:, 0]
    f1 = dist[rows, i0]
    amb = np.abs(dist[rows, order[:, 1]] - f1) < _tie(f1)
    return dist, i0, f1, amb


def exact_distance_to_edge(coord, randomness, version) -> Octave:
    def solve(pts):
        dist, i0, f1, amb = _nearest_euclidean(pts)
        rows = np.arange(len(dist))
        vc = pts.rel[rows, i0] - pts.local              # query -> closest
        vp = pts.rel - pts.local[:, None, :]            # query -> each point
        perp = vp - vc[:, None, :]
        length = np.sqrt((perp * perp).sum(-1))
        length[rows, i0] = np.inf
        edge = (((vc[:, None, :] + vp) / 2.0) * perp).sum(-1) / length
        edge[rows, i0] = np.inf
        dte = edge.min(axis=1)
        # a point outside has |p - x| > R, so its bisector is farther than (R - F1) / 2
        return (dte,), f1 + 2 * dte

    (dte,), used = _select(coord, randomness, version, solve)
    n = len(coord)
    return Octave(dte, np.zeros((n, 3)), np.zeros(coord.shape), np.zeros(n), np.zeros(n, bool), used)


def exact_n_sphere_radius(coord, randomness, version) -> Octave:
    def solve(pts):
        dist, i0, f1, amb = _nearest_euclidean(pts)
        rows = np.arange(len(dist))
        c = pts.rel[rows, i0]
        to_c = np.sqrt(((pts.rel - c[:, None, :]) ** 2).sum(-1))
        to_c[rows, i0] = np.inf
        nn = to_c.min(axis=1)
        return (nn / 2.0, amb), f1 + nn

    (radius, amb), used = _select(coord, randomness, version, solve)
    n = len(coord)
    return Octave(np.zeros(n), np.zeros((n, 3)), np.zeros(coord.shape), radius, amb, used)


def _smoothstep(x):
    t = np.clip(x, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def smooth_f1_fold(coord, smoothness, metric, exponent, randomness, version) -> Octave:
    """Blender's Smooth F1: its fold over its own 5^d window, in its order, in float64.
    ``smoothness`` is Blender's params.smoothness (the socket / 2, clamped to 0..0.5)."""
    pts = window_points(coord, randomness, version, 2)
    n, w, d = pts.rel.shape
    dist = metric_distance(pts.rel - pts.local[:, None, :], metric, exponent)
    colors = color_hash(pts.base[:, None, :] + pts.offsets[None], version).astype(np.float64)
    sd = np.zeros(n)
    sc = np.zeros((n, 3))
    sp = np.zeros((n, d))
    for i in range(w):
        di = dist[:, i]
        if i == 0:
            h = np.ones(n)
        else:
            h = _smoothstep(0.5 + 0.5 * (sd - di) / smoothness)
        corr = smoothness * h * (1.0 - h)
        sd = sd * (1.0 - h) + di * h - corr
        corr = corr / (1.0 + 3.0 * smoothness)
        sc = sc * (1.0 - h)[:, None] + colors[:, i] * h[:, None] - corr[:, None]
        sp = sp * (1.0 - h)[:, None] + pts.rel[:, i] * h[:, None] - corr[:, None]
    return Octave(sd, sc, pts.base + sp, np.zeros(n), np.zeros(n, bool), np.full(n, 2))


# ---------------------------------------------------------------------------------------
# The node

@dataclass(frozen=True)
class Case:
    dimensions: int            # 1..4
    feature: str               # FEATURES
    metric: str = "euclidean"  # METRICS
    exponent: float = 1.0
    detail: float = 0.0
    roughness: float = 0.5
    lacunarity: float = 2.0
    smoothness: float = 1.0    # the socket value
    randomness: float = 1.0
    normalize: bool = False
    scale: float = 5.0


def _as4(position, d):
    """voronoi_position: (n, d) -> (n, 4) with Blender's placement of the components."""
    n = len(position)
    out = np.zeros((n, 4))
    if d == 1:
        out[:, 3] = position[:, 0]
    else:
        out[:, :d] = position
    return out


def _f32(x):
    return np.asarray(x, dtype=np.float32)


def _max_distance(case: Case, randomness: float) -> float:
    half = 0.5 + 0.5 * randomness
    if case.feature == "distance_to_edge":
        return half
    factor = 2.0 if case.feature == "f2" else 1.0
    if case.dimensions == 1:
        return half * factor
    return float(metric_distance(np.full((1, case.dimensions), half), case.metric,
                                 case.exponent)[0]) * factor


def node_coordinates(case: Case, vector: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The (n, d) float32 coordinates the node searches: Vector * Scale, W * Scale."""
    s = np.float32(case.scale)
    v = _f32(vector) * s
    ws = _f32(w) * s
    if case.dimensions == 1:
        return ws[:, None]
    if case.dimensions == 4:
        return np.concatenate([v, ws[:, None]], axis=1)
    return v[:, :case.dimensions]


def evaluate(case: Case, vector: np.ndarray, w: np.ndarray, version: int) -> dict:
    """Exact outputs of the Voronoi Texture node for ``case`` at queries (Vector (n, 3),
    W (n,)), Blender major ``version`` (4 or 5): Distance, Color (n, 3), Position (n, 3),
    W, Radius, ambiguous (n,) and window (largest window radius used per query)."""
    coord = node_coordinates(case, vector, w)
    n, d = coord.shape
    randomness = float(np.clip(np.float32(case.randomness), 0.0, 1.0))
    detail = float(np.clip(np.float32(case.detail), 0.0, 15.0))
    roughness = float(np.clip(np.float32(case.roughness), 0.0, 1.0))
    lacunarity = np.float32(case.lacunarity)
    smoothness = float(np.clip(np.float32(case.smoothness) / np.float32(2.0), 0.0, 0.5))
    out = {"Distance": np.zeros(n), "Color": np.zeros((n, 3)), "Position": np.zeros((n, 3)),
           "W": np.zeros(n), "Radius": np.zeros(n), "ambiguous": np.zeros(n, bool),
           "window": np.zeros(n, int)}
    if case.feature == "n_sphere_radius":
        octave = exact_n_sphere_radius(coord, randomness, version)
        out.update(Radius=octave.radius, ambiguous=octave.ambiguous, window=octave.window)
        return out

    def octave_at(scale32):
        c = (coord * np.float32(scale32)).astype(np.float32)
        if case.feature == "distance_to_edge":
            return exact_distance_to_edge(c, randomness, version)
        if case.feature == "f2":
            return exact_fn(c, 2, case.metric, case.exponent, randomness, version)
        if case.feature == "smooth_f1" and smoothness != 0.0:
            return smooth_f1_fold(c, smoothness, case.metric, case.exponent, randomness, version)
        return exact_fn(c, 1, case.metric, case.exponent, randomness, version)

    zero_input = detail == 0.0 or roughness == 0.0
    max_distance = _max_distance(case, randomness)
    amplitude, scale = 1.0, np.float32(1.0)
    ambiguous = np.zeros(n, bool)
    window = np.zeros(n, int)
    steps = int(np.ceil(detail)) + 1
    if case.feature == "distance_to_edge":
        max_amplitude = max_distance
        distance = np.full(n, 8.0)
        for i in range(steps):
            octave = octave_at(scale)
            window = np.maximum(window, octave.window)
            od = octave.distance
            if zero_input:
                distance = od
                break
            if i <= detail:
                max_amplitude = max_amplitude + (max_distance / scale - max_amplitude) * amplitude
                distance = distance + (np.minimum(distance, od / scale) - distance) * amplitude
                scale = np.float32(scale * lacunarity)
                amplitude *= roughness
            else:
                remainder = detail - np.floor(detail)
                if remainder != 0.0:
                    lerp_amplitude = max_amplitude + (max_distance / scale - max_amplitude) * amplitude
                    max_amplitude = max_amplitude + (lerp_amplitude - max_amplitude) * remainder
                    lerp_distance = distance + (np.minimum(distance, od / scale) - distance) * amplitude
                    distance = distance + (np.minimum(distance, lerp_distance) - distance) * remainder
        if case.normalize:
            distance = distance / max_amplitude
        out.update(Distance=distance, window=window)
        return out

    max_amplitude = 0.0
    dist_acc = np.zeros(n)
    color_acc = np.zeros((n, 3))
    pos_acc = np.zeros((n, 4))
    for i in range(steps):
        octave = octave_at(scale)
        window = np.maximum(window, octave.window)
        pos = _as4(octave.position, d)
        if zero_input:
            max_amplitude = 1.0
            dist_acc, color_acc, pos_acc = octave.distance, octave.color, pos
            ambiguous |= octave.ambiguous
            break
        if i <= detail:
            max_amplitude += amplitude
            dist_acc = dist_acc + octave.distance * amplitude
            color_acc = color_acc + octave.color * amplitude
            pos_acc = pos_acc + (pos / scale - pos_acc) * amplitude
            ambiguous |= octave.ambiguous & (amplitude > 0)
            scale = np.float32(scale * lacunarity)
            amplitude *= roughness
        else:
            remainder = detail - np.floor(detail)
            if remainder != 0.0:
                max_amplitude = max_amplitude + amplitude * remainder
                dist_acc = dist_acc + octave.distance * amplitude * remainder
                color_acc = color_acc + octave.color * amplitude * remainder
                mixed = pos_acc + (pos / scale - pos_acc) * amplitude
                pos_acc = pos_acc + (mixed - pos_acc) * remainder
                ambiguous |= octave.ambiguous
    if case.normalize:
        dist_acc = dist_acc / (max_amplitude * max_distance)
        color_acc = color_acc / max_amplitude
    pos_acc = pos_acc / case.scale if case.scale != 0 else np.zeros_like(pos_acc)
    out.update(Distance=dist_acc, Color=color_acc, Position=pos_acc[:, :3], W=pos_acc[:, 3],
               ambiguous=ambiguous, window=window)
    return out


def compared_outputs(case: Case) -> tuple[str, ...]:
    """The outputs Blender's node shows for a case (the ones compared)."""
    if case.feature == "n_sphere_radius":
        return ("Radius",)
    if case.feature == "distance_to_edge":
        return ("Distance",)
    names = ["Distance", "Color"]
    if case.dimensions > 1:
        names.append("Position")
    if case.dimensions in (1, 4):
        names.append("W")
    return tuple(names)
