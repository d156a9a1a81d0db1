"""Compiled (numba) building blocks of the reference model and the oracle: the hashes,
the grid (splits, feature points, boxes) and the metrics, one query at a time.

The hashes are not written again here: each ``hashes.HashDef``'s statement text is
translated into a numba function with the same 32-bit semantics (every operation wraps
to int32, ``/`` and ``%`` truncate like C), so a hash added to ``hashes.HASHES`` works
here without any change. The translation is written to a file (numba caches only
functions that have a source file) in a cache folder keyed by the generator's sources:
``build/numba-cache/<digest>/`` in the repository, or ``$NUMBA_CACHE_DIR/<digest>/``.
Compiled code is cached there too, so only the first run after a change compiles.

Distances are "metric values" (squared for Euclidean, sum of |x|^p for Minkowski).
Box values sum their axes from the last to the first, so that a partial sum over the
last axes never exceeds the full value: the ring and oracle searches prune on it.
"""
from __future__ import annotations

import ast
import hashlib
import importlib.util
import math
import os
import sys
from collections import namedtuple
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numba
import numpy as np
from numba import njit

from addon import vocabulary as vocab

from . import hashes

_REPO = Path(__file__).resolve().parent.parent


# The sources compiled code depends on: numba notices a change of the file that holds a
# function, not of the functions and constants it uses from other files.
COMPILED_SOURCES = ("generator/kernels.py", "generator/hashes.py", "generator/reference.py",
                    "generator/oracle.py", "addon/vocabulary.py")


def _digest() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for source in COMPILED_SOURCES:
        h.update(source.encode() + (_REPO / source).read_bytes())
    return h.hexdigest()[:16]


CACHE_DIR = Path(os.environ.get("NUMBA_CACHE_DIR") or _REPO / "build" / "numba-cache") / _digest()
numba.config.CACHE_DIR = str(CACHE_DIR)  # the cache locator reads it when a function compiles

EUCLIDEAN, MANHATTAN, CHEBYSHEV, MINKOWSKI = (vocab.DISTANCE.code(name) for name in (
    "EUCLIDEAN", "MANHATTAN", "CHEBYCHEV", "MINKOWSKI"))
SALT_POINT, SALT_SPLIT, SALT_COLOR, SALT_RANDOM = (
    hashes.SALT_POINT, hashes.SALT_SPLIT, hashes.SALT_COLOR, hashes.SALT_RANDOM)
UNIT = hashes.UNIT
MAX_D = 4  # cells are int64[4] arrays; axes d.. are unused

# ------------------------------------------------------------------ hash translation ----


class _Int32Arithmetic(ast.NodeTransformer):
    """Rewrites statement text so that int64 values behave like OSL's 32-bit ints."""

    def visit_AugAssign(self, node):
        target = ast.Name(node.target.id, ast.Load())
        return self.visit(ast.Assign([node.target], ast.BinOp(target, node.op, node.value)))

    def visit_BinOp(self, node):
        self.generic_visit(node)
        special = {ast.Div: "cdiv", ast.Mod: "cmod"}.get(type(node.op))
        if special:
            return ast.Call(ast.Name(special, ast.Load()), [node.left, node.right], [])
        return _wrapped(node)

    def visit_UnaryOp(self, node):
        self.generic_visit(node)
        return _wrapped(node)

    def visit_Compare(self, node):  # C comparisons are ints
        self.generic_visit(node)
        return ast.IfExp(node, ast.Constant(1), ast.Constant(0))


def _wrapped(node):
    return ast.Call(ast.Name("wrap", ast.Load()), [node], [])


def _hash_function(hdef: hashes.HashDef) -> tuple[str, set]:
    """numba source of one hash, and the module-level names its statements use."""
    tree = ast.parse("\n".join(hdef.statements()))
    tree = ast.fix_missing_locations(_Int32Arithmetic().visit(tree))
    assigned = {t.id for node in ast.walk(tree) if isinstance(node, ast.Assign)
                for t in node.targets}
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    free = used - assigned - set(hdef.inputs) - {"wrap", "cdiv", "cmod", "lsr", "perm"}
    body = "\n".join("    " + line for line in ast.unparse(tree).splitlines())
    return (f"@njit(cache=True)\ndef {hdef.name}({', '.join(hdef.inputs)}):\n{body}\n"
            f"    return {', '.join(hdef.outputs)}\n"), free


def _constant(name: str) -> str:
    value = getattr(hashes, name)
    if isinstance(value, (int, np.integer)):
        return f"{name} = {int(value)}"
    return f"{name} = np.array({np.asarray(value, dtype=np.int64).tolist()}, dtype=np.int64)"


def _dispatch(offered: dict) -> str:
    """cell_hash(hash code, x, d, level, seed, salt) -> 4 ints, padded with 0.

    A hash with d + 1 inputs takes (cells, extra); one with d inputs folds extra into the
    last coordinate by xor (PCG4D in 4D), as hashes.cell_hash does."""
    lines = ["@njit(cache=True)",
             "def cell_hash(code, x, d, level, seed, salt):",
             "    extra = key_extra(seed, level, salt)"]
    for (identifier, d), hdef in offered.items():
        cells = [f"wrap(x[{k}])" for k in range(d)]
        if len(hdef.inputs) == d:
            cells[-1] = f"wrap(x[{d - 1}]) ^ extra"
        else:
            cells.append("extra")
        outs = [f"h[{k}]" for k in range(len(hdef.outputs))] + ["0"] * (4 - len(hdef.outputs))
        lines += [f"    if code == {vocab.HASH.code(identifier)} and d == {d}:",
                  f"        h = {hdef.name}({', '.join(cells)})",
                  f"        return {', '.join(outs[:4])}"]
    lines.append("    return 0, 0, 0, 0")
    return "\n".join(lines) + "\n"


_SUPPORT = f'''\
"""Generated by generator/kernels.py from generator/hashes.py: do not edit."""
import numpy as np
from numba import njit


@njit(cache=True)
def wrap(a):
    return ((a + 2147483648) & 4294967295) - 2147483648


@njit(cache=True)
def cdiv(a, b):
    q = abs(a) // abs(b)
    return wrap(-q if (a < 0) != (b < 0) else q)


@njit(cache=True)
def cmod(a, b):
    return wrap(a - cdiv(a, b) * b)


@njit(cache=True)
def lsr(a, k):
    return (a >> k) & ((1 << (32 - k)) - 1)


PERMUTATION_TABLE = np.array({list(hashes.PERMUTATION_TABLE)}, dtype=np.int64)


@njit(cache=True)
def perm(i):  # the statements mask i to the table
    return PERMUTATION_TABLE[i]


@njit(cache=True)
def key_extra(seed, level, salt):
    return wrap(wrap(wrap(seed * {hashes.SEED_MUL}) + wrap(level * {hashes.LEVEL_MUL}))
                + wrap(salt * {hashes.SALT_MUL}))
'''


def hash_module_source() -> str:
    offered = {key: h for key, h in hashes.HASHES.items()
               if any(c.identifier == key[0] for c in vocab.HASH.choices)}
    functions, free = [], set()
    for hdef in dict.fromkeys(offered.values()):
        text, names = _hash_function(hdef)
        functions.append(text)
        free |= names
    constants = "\n".join(_constant(name) for name in sorted(free))
    return "\n\n".join([_SUPPORT, constants] + functions + [_dispatch(offered)])


def _load_hash_module():
    CACHE_DIR.mkdir(parents=True, exist_ok=True)
    path = CACHE_DIR / "cellular_hashes.py"
    source = hash_module_source()
    if not path.exists() or path.read_text() != source:
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(source)
        os.replace(partial, path)
    name = f"cellular_hashes_{CACHE_DIR.name}"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


cell_hash = _load_hash_module().cell_hash

# ------------------------------------------------------------------ settings ------------

# The sanitised settings as the kernels take them (like the OSL's CellularParams).
Params = namedtuple("Params", "d n metric p hash depth split_probability gradient "
                    "density_offset randomness inv_scale seed ring_limit")


def ring_limit(metric: int, p: float, d: int) -> int:
    """Rings of level-0 cells the exactness search may need: each level-0 cell holds a
    point, so F_n < 2 d^(1/p) (the diagonal of a 2-cell block in the metric)."""
    exponent = {EUCLIDEAN: 2.0, MANHATTAN: 1.0, CHEBYSHEV: math.inf}.get(metric, p)
    return int(math.floor(2.0 * d ** (1.0 / exponent))) + 2


def params(s, n: int) -> Params:
    """Params of sanitised settings s (reference.Settings) searching the n nearest."""
    return Params(d=s.dimensions, n=n, metric=s.metric, p=float(s.exponent), hash=s.hash,
                  depth=s.max_depth, split_probability=float(s.split_probability),
                  gradient=tuple(float(c) for c in s.density_gradient),
                  density_offset=float(s.density_offset), randomness=float(s.randomness),
                  inv_scale=1.0 / s.scale if s.scale != 0.0 else 0.0, seed=s.seed,
                  ring_limit=ring_limit(s.metric, s.exponent, s.dimensions))


def in_threads(kernel, P, queries, *args, outputs):
    """kernel(P, queries, *args, *outputs) over slices of the queries (and of the
    per-query outputs) in one thread per core: the kernels release the GIL."""
    m = len(queries)
    parts = min(os.cpu_count() or 1, max(1, m // 256))
    bounds = np.linspace(0, m, parts + 1).astype(int)
    slices = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]

    def run(part):
        kernel(P, queries[part], *args, *(out[part] for out in outputs))

    if parts == 1:
        return run(slice(0, m))
    with ThreadPoolExecutor(parts) as pool:
        list(pool.map(run, slices))


# ------------------------------------------------------------------ metric --------------


@njit(cache=True)
def term(P, x):
    """One axis' contribution to a metric value, for |x| = x >= 0."""
    if P.metric == EUCLIDEAN:
        return x * x
    if P.metric == MINKOWSKI:
        return x ** P.p
    return x


@njit(cache=True)
def combine(P, acc, t):
    return max(acc, t) if P.metric == CHEBYSHEV else acc + t


@njit(cache=True)
def from_chebyshev(P, t):
    """A lower bound, in metric-value form, for points at Chebyshev distance >= t."""
    return term(P, max(t, 0.0))


@njit(cache=True)
def metric_values(diff, metric, p):
    """Metric values of difference vectors (m, d), axes summed first to last."""
    P = Params(diff.shape[1], 1, metric, p, 0, 0, 0.0, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0, 0, 0)
    out = np.empty(diff.shape[0])
    for i in range(diff.shape[0]):
        acc = 0.0
        for k in range(diff.shape[1]):
            acc = combine(P, acc, term(P, abs(diff[i, k])))
        out[i] = acc
    return out


# ------------------------------------------------------------------ grid ----------------


@njit(cache=True)
def level_size(level):
    return 1.0 / (1 << level)


@njit(cache=True)
def splits(P, x, level):
    """Whether cell x (int64[4]) at level splits into 2^d children."""
    if level >= P.depth:
        return False
    h = cell_hash(P.hash, x, P.d, level, P.seed, SALT_SPLIT)[0]
    size = level_size(level) * P.inv_scale
    dot = 0.0
    for k in range(min(P.d, 3)):
        dot += (x[k] + 0.5) * size * P.gradient[k]
    density = min(max(P.density_offset + dot, 0.0), 1.0)
    return h * UNIT < P.split_probability * density


@njit(cache=True)
def feature_point(P, x, level, out):
    """Feature point of leaf (x, level), in level-0 cell units, into out[:d]."""
    h = cell_hash(P.hash, x, P.d, level, P.seed, SALT_POINT)
    size = level_size(level)
    for k in range(P.d):
        out[k] = (x[k] + 0.5 + P.randomness * (h[k] * UNIT - 0.5)) * size


@njit(cache=True)
def point_value(P, q, x, level):
    """Metric value from q to the feature point of leaf (x, level)."""
    h = cell_hash(P.hash, x, P.d, level, P.seed, SALT_POINT)
    size = level_size(level)
    acc = 0.0
    for k in range(P.d):
        point = (x[k] + 0.5 + P.randomness * (h[k] * UNIT - 0.5)) * size
        acc = combine(P, acc, term(P, abs(point - q[k])))
    return acc


@njit(cache=True)
def axis_gap(q, lo, size):
    return max(max(lo - q, q - (lo + size)), 0.0)


@njit(cache=True)
def box_value(P, q, x, level):
    """Metric value from q to the box of cell (x, level), last axis first."""
    size = level_size(level)
    acc = 0.0
    for k in range(P.d - 1, -1, -1):
        acc = combine(P, acc, term(P, axis_gap(q[k], x[k] * size, size)))
    return acc


@njit(cache=True)
def leaf_color_random(P, x, level, color):
    """Colour of leaf (x, level) into color[:3]; returns its random value."""
    h = cell_hash(P.hash, x, P.d, level, P.seed, SALT_COLOR)
    color[0], color[1], color[2] = h[0] * UNIT, h[1] * UNIT, h[2] * UNIT
    return cell_hash(P.hash, x, P.d, level, P.seed, SALT_RANDOM)[0] * UNIT


@njit(cache=True)
def leaf_outputs(P, cells, levels):
    """Feature points (m, d), colours (m, 3) and random values (m,) of leaves."""
    m = cells.shape[0]
    points = np.empty((m, P.d))
    colors = np.empty((m, 3))
    randoms = np.empty(m)
    x = np.zeros(MAX_D, np.int64)
    for i in range(m):
        x[:P.d] = cells[i]
        feature_point(P, x, levels[i], points[i])
        randoms[i] = leaf_color_random(P, x, levels[i], colors[i])
    return points, colors, randoms


@njit(cache=True)
def hash_cells(code, cells, level, seed, salt):
    """cell_hash over cells (m, d) at levels (m,): (m, 4) ints (tests compare it with
    hashes.cell_hash, the Python execution of the same statement text)."""
    out = np.zeros((cells.shape[0], 4), np.int64)
    x = np.zeros(MAX_D, np.int64)
    for i in range(cells.shape[0]):
        x[:cells.shape[1]] = cells[i]
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = cell_hash(
            code, x, cells.shape[1], level[i], seed, salt)
    return out


# ------------------------------------------------------------------ n best --------------


@njit(cache=True)
def insert(best, best_cells, best_levels, value, x, level, d):
    """Insert a point among the n best (values ascending), after equal values, unless
    that leaf is there already (a coarse leaf is reached through several neighbors)."""
    n = best.shape[0]
    if value >= best[n - 1]:
        return
    for j in range(n):
        if best_levels[j] == level:
            same = True
            for k in range(d):
                same = same and best_cells[j, k] == x[k]
            if same:
                return
    slot = n - 1
    while slot > 0 and best[slot - 1] > value:
        best[slot] = best[slot - 1]
        best_levels[slot] = best_levels[slot - 1]
        best_cells[slot, :] = best_cells[slot - 1, :]
        slot -= 1
    best[slot] = value
    best_levels[slot] = level
    best_cells[slot, :d] = x[:d]
