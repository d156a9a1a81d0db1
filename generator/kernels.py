"""Compiled (numba) building blocks of the reference model and the oracle: the hashes,
the grid (splits, feature points, boxes) and the metrics, one query at a time.

The hashes are not written again here: each ``hashes.HashDef``'s statement text is
translated into a numba function with the same 32-bit semantics (every operation wraps
to int32, ``/`` and ``%`` truncate like C), so a hash added to ``hashes.HASHES`` works
here without any change. The translation is written to a file (numba caches only
functions that have a source file) in a cache folder keyed by the generator's sources:
``build/numba-cache/<digest>/`` in the repository, or ``$NUMBA_CACHE_DIR/<digest>/``.
Compiled code is cached there too, so only the first run after a change compiles.

Distances are "metric values" (squared for Euclidean, sum of |x|^p for Minkowski):
``metrics`` defines them, the boxes' values and the roots.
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

from . import density_image, hashes, metrics, perlin

_REPO = Path(__file__).resolve().parent.parent


# The sources compiled code depends on: numba notices a change of the file that holds a
# function, not of the functions and constants it uses from other files.
COMPILED_SOURCES = ("generator/kernels.py", "generator/hashes.py", "generator/metrics.py",
                    "generator/reference.py", "generator/oracle.py", "generator/perlin.py",
                    "generator/density_image.py", "addon/vocabulary.py")


def _digest() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for source in COMPILED_SOURCES:
        h.update(source.encode() + (_REPO / source).read_bytes())
    return h.hexdigest()[:16]


CACHE_DIR = Path(os.environ.get("NUMBA_CACHE_DIR") or _REPO / "build" / "numba-cache") / _digest()
numba.config.CACHE_DIR = str(CACHE_DIR)  # the cache locator reads it when a function compiles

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
    last coordinate by xor (PCG4D in 4D), as the hashes docstring says."""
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
    for hdef in [*dict.fromkeys(offered.values()), *hashes.BLENDER5_HASHES.values()]:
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


_hash_module = _load_hash_module()
cell_hash = _hash_module.cell_hash
blender5_2d, blender5_3d, blender5_4d = (_hash_module.blender5_2d, _hash_module.blender5_3d,
                                         _hash_module.blender5_4d)

# ------------------------------------------------------------------ OSL's hashnoise -----
# hashnoise(float | float, float | point | point, float) of OSL (oslnoise.h): Bob Jenkins'
# lookup3 (bjmix, bjfinal) over the float32 bit patterns of 1-4 floats, a = b = c =
# 0xdeadbeef + (n << 2) + 13 to start, the result bits * float32(1 / (2^32 - 1)) in float32.
# Unsigned 32-bit arithmetic on int64 values masked to 32 bits.

PCG, BLENDER_5, BLENDER_4 = (vocab.HASH.code(name) for name in ("PCG", "BLENDER_5", "BLENDER_4"))
M32 = 0xFFFFFFFF
HASHNOISE_SCALE = float(np.float32(1.0 / 4294967295.0))
BLENDER_SCALE = hashes.BLENDER_SCALE
BLENDER_OFFSET_MASK = hashes.BLENDER_OFFSET_MASK
SEED_OFFSET_MUL = np.array(hashes.SEED_OFFSET_MUL, dtype=np.int64)
LEVEL_OFFSET_MUL = np.array(hashes.LEVEL_OFFSET_MUL, dtype=np.int64)


@njit(cache=True)
def _rot(x, k):
    return ((x << k) | (x >> (32 - k))) & M32


@njit(cache=True)
def _mix_step(x, y, z, k):
    """One step of lookup3's mix: x -= y; x ^= rot(y, k); y += z."""
    x = ((x - y) & M32) ^ _rot(y, k)
    return x, (y + z) & M32


@njit(cache=True)
def _bjmix(a, b, c):
    a, c = _mix_step(a, c, b, 4)
    b, a = _mix_step(b, a, c, 6)
    c, b = _mix_step(c, b, a, 8)
    a, c = _mix_step(a, c, b, 16)
    b, a = _mix_step(b, a, c, 19)
    c, b = _mix_step(c, b, a, 4)
    return a, b, c


@njit(cache=True)
def _final_step(x, y, k):
    """One step of lookup3's final: x ^= y; x -= rot(y, k)."""
    return ((x ^ y) - _rot(y, k)) & M32


@njit(cache=True)
def _bjfinal(a, b, c):
    c = _final_step(c, b, 14)
    a = _final_step(a, c, 11)
    b = _final_step(b, a, 25)
    c = _final_step(c, b, 16)
    a = _final_step(a, c, 4)
    b = _final_step(b, a, 14)
    c = _final_step(c, b, 24)
    return c


@njit(cache=True)
def float_bits(x):
    """The IEEE bits of float32(x) (finite x)."""
    v = np.float64(np.float32(x))
    if v == 0.0:
        return np.int64(0x80000000) if math.copysign(1.0, v) < 0 else np.int64(0)
    sign = np.int64(0x80000000) if v < 0 else np.int64(0)
    m, e = math.frexp(abs(v))  # |v| = m 2^e, 1/2 <= m < 1
    if e <= -125:  # subnormal float32
        return sign | np.int64(abs(v) * 2.0 ** 149)
    return sign | (np.int64(e + 126) << 23) | (np.int64(m * 2.0 ** 24) - (1 << 23))


@njit(cache=True)
def _bits_to_01(c):
    return np.float64(np.float32(np.float64(np.float32(np.float64(c))) * HASHNOISE_SCALE))


@njit(cache=True)
def hashnoise1(x):
    s = (0xDEADBEEF + (1 << 2) + 13) & M32
    return _bits_to_01(_bjfinal((s + float_bits(x)) & M32, s, s))


@njit(cache=True)
def hashnoise2(x, y):
    s = (0xDEADBEEF + (2 << 2) + 13) & M32
    return _bits_to_01(_bjfinal((s + float_bits(x)) & M32, (s + float_bits(y)) & M32, s))


@njit(cache=True)
def hashnoise3(x, y, z):
    s = (0xDEADBEEF + (3 << 2) + 13) & M32
    return _bits_to_01(_bjfinal((s + float_bits(x)) & M32, (s + float_bits(y)) & M32,
                                (s + float_bits(z)) & M32))


@njit(cache=True)
def hashnoise4(x, y, z, w):
    s = (0xDEADBEEF + (4 << 2) + 13) & M32
    a, b, c = _bjmix((s + float_bits(x)) & M32, (s + float_bits(y)) & M32,
                     (s + float_bits(z)) & M32)
    return _bits_to_01(_bjfinal((a + float_bits(w)) & M32, b, c))


@njit(cache=True)
def _blender5_unit(h):
    return np.float64(np.float32(np.float64(h))) * BLENDER_SCALE


@njit(cache=True)
def blender_key(x, k, level, seed):
    """Axis k of the key of cell x under a Blender hash: the cell translated by the seed's
    and level's offset (hashes.SEED_OFFSET_MUL, LEVEL_OFFSET_MUL; 0 for seed 0 at level 0)."""
    offset = (wrap32(seed * SEED_OFFSET_MUL[k]) + wrap32(level * LEVEL_OFFSET_MUL[k])) \
        & BLENDER_OFFSET_MASK
    return wrap32(x[k] + offset)


@njit(cache=True)
def wrap32(a):
    return ((a + 2147483648) & 4294967295) - 2147483648


@njit(cache=True)
def blender_fractions(code, x, d, level, seed, color):
    """Blender's hash of cell x (int64[4]): its point's fractions, or with color its
    Color, as 4 floats (padded with 0), as node_hash.h and node_voronoi.h of Blender 5.3
    (BLENDER_5) and 4.5 (BLENDER_4) compute them."""
    k0 = blender_key(x, 0, level, seed)
    k1 = blender_key(x, 1, level, seed) if d > 1 else 0
    k2 = blender_key(x, 2, level, seed) if d > 2 else 0
    k3 = blender_key(x, 3, level, seed) if d > 3 else 0
    if d == 1:  # both versions: hash_float_to_float, hash_float_to_color
        f = np.float64(np.float32(k0))
        if color:
            return hashnoise1(f), hashnoise2(f, 1.0), hashnoise2(f, 2.0), 0.0
        return hashnoise1(f), 0.0, 0.0, 0.0
    if code == BLENDER_5:
        if d == 2:
            if color:  # hash_int2_to_color: hash_int3_to_vector3(x, y, 0)
                h = blender5_3d(k0, k1, 0)
                return _blender5_unit(h[0]), _blender5_unit(h[1]), _blender5_unit(h[2]), 0.0
            h2 = blender5_2d(k0, k1)
            return _blender5_unit(h2[0]), _blender5_unit(h2[1]), 0.0, 0.0
        if d == 3:  # the Color is the point's hash
            h = blender5_3d(k0, k1, k2)
            return _blender5_unit(h[0]), _blender5_unit(h[1]), _blender5_unit(h[2]), 0.0
        h4 = blender5_4d(k0, k1, k2, k3)
        if color:  # hash_int4_to_color: the first three
            return _blender5_unit(h4[0]), _blender5_unit(h4[1]), _blender5_unit(h4[2]), 0.0
        return (_blender5_unit(h4[0]), _blender5_unit(h4[1]), _blender5_unit(h4[2]),
                _blender5_unit(h4[3]))
    fx, fy = np.float64(np.float32(k0)), np.float64(np.float32(k1))
    fz, fw = np.float64(np.float32(k2)), np.float64(np.float32(k3))
    if d == 2:  # hash_vector2_to_vector2 / hash_vector2_to_color
        first = hashnoise2(fx, fy)
        second = hashnoise3(fx, fy, 1.0)
        return first, second, hashnoise3(fx, fy, 2.0) if color else 0.0, 0.0
    if d == 3:  # hash_vector3_to_vector3 = hash_vector3_to_color
        return hashnoise3(fx, fy, fz), hashnoise4(fx, fy, fz, 1.0), \
            hashnoise4(fx, fy, fz, 2.0), 0.0
    if color:  # hash_vector4_to_color
        return hashnoise4(fx, fy, fz, fw), hashnoise4(fz, fx, fw, fy), \
            hashnoise4(fw, fz, fy, fx), 0.0
    return hashnoise4(fx, fy, fz, fw), hashnoise4(fw, fx, fy, fz), \
        hashnoise4(fz, fw, fx, fy), hashnoise4(fy, fz, fw, fx)

# ------------------------------------------------------------------ settings ------------

# The sanitised settings as the kernels take them (like the OSL's CellularParams).
Params = namedtuple("Params", "d n metric p hash depth split_probability gradient "
                    "density_offset randomness inv_scale seed ring_limit density noise_scale "
                    "noise_detail noise_roughness noise_lacunarity noise_offset noise_contrast "
                    "image image_found image_closest image_scale image_offset")

DENSITY_LINEAR, DENSITY_NOISE, DENSITY_IMAGE = (vocab.DENSITY.code(c)
                                                for c in ("LINEAR", "NOISE", "IMAGE"))
NO_IMAGE = np.zeros((1, 1), dtype=np.float32)


def ring_limit(metric: int, p: float, d: int) -> int:
    """Rings of level-0 cells the exactness search may need: each level-0 cell holds a
    point, so F_n < 2 d^(1/p) (the diagonal of a 2-cell block in the metric)."""
    return int(math.floor(2.0 * d ** (1.0 / metrics.exponent(metric, p)))) + 2


_PIXELS: dict = {}


def _density_pixels(path: str):
    """The density image's pixels (density_image.load), None when the file is missing:
    then the shader, as gettextureinfo finds no file, takes the Linear density."""
    if not path or not os.path.isfile(path):
        return None
    key = (path, os.stat(path).st_mtime_ns)
    if key not in _PIXELS:
        _PIXELS[key] = np.ascontiguousarray(density_image.load(path), dtype=np.float32)
    return _PIXELS[key]


def params(s, n: int) -> Params:
    """Params of sanitised settings s (reference.Settings) searching the n nearest."""
    image = None
    if s.max_depth > 0 and s.density == DENSITY_IMAGE:
        image = _density_pixels(s.density_image)
    return Params(d=s.dimensions, n=n, metric=s.metric, p=float(s.exponent), hash=s.hash,
                  depth=s.max_depth, split_probability=float(s.split_probability),
                  gradient=tuple(float(c) for c in s.density_gradient),
                  density_offset=float(s.density_offset), randomness=float(s.randomness),
                  inv_scale=1.0 / s.scale if s.scale != 0.0 else 0.0, seed=s.seed,
                  ring_limit=ring_limit(s.metric, s.exponent, s.dimensions),
                  density=s.density if s.max_depth > 0 else DENSITY_LINEAR,
                  noise_scale=np.float32(s.noise_scale), noise_detail=np.float32(s.noise_detail),
                  noise_roughness=np.float32(s.noise_roughness),
                  noise_lacunarity=np.float32(s.noise_lacunarity),
                  noise_offset=np.float32(s.noise_offset),
                  noise_contrast=np.float32(s.noise_contrast),
                  image=image if image is not None else NO_IMAGE, image_found=image is not None,
                  image_closest=s.image_interpolation == vocab.IMAGE_INTERPOLATION.code("CLOSEST"),
                  image_scale=np.float32(s.image_scale),
                  image_offset=tuple(np.float32(c) for c in s.image_offset[:2]))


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


# ------------------------------------------------------------------ grid ----------------


@njit(cache=True)
def level_size(level):
    return 1.0 / (1 << level)


@njit(cache=True)
def is_blender(code):
    return code == BLENDER_5 or code == BLENDER_4


@njit(cache=True)
def cell_fractions(P, x, level, salt):
    """What the hash gives cell x (int64[4]) at level for a salt, as 4 floats in [0, 1]:
    the fractions of its feature point (SALT_POINT, placed by ``place``), its Color
    (SALT_COLOR) or its Random value (SALT_RANDOM, the first). Our hashes: ints in
    [0, 2^24) times 2^-24. Blender's hashes: Blender's point and Color (blender_fractions);
    Random is PCG's with the seed, as under PCG."""
    if is_blender(P.hash):
        if salt == SALT_RANDOM:
            h = cell_hash(PCG, x, P.d, level, P.seed, salt)
            return h[0] * UNIT, h[1] * UNIT, h[2] * UNIT, h[3] * UNIT
        return blender_fractions(P.hash, x, P.d, level, P.seed, salt == SALT_COLOR)
    h = cell_hash(P.hash, x, P.d, level, P.seed, salt)
    return h[0] * UNIT, h[1] * UNIT, h[2] * UNIT, h[3] * UNIT


@njit(cache=True)
def place(P, fraction):
    """Position in its cell (in cell sizes) of a feature point from a hash fraction: ours
    centred, 0.5 + Randomness (f - 1/2); Blender's Randomness * f, as its Voronoi."""
    if is_blender(P.hash):
        return P.randomness * fraction
    return 0.5 + P.randomness * (fraction - 0.5)


@njit(cache=True)
def splits(P, x, level):
    """Whether cell x (int64[4]) at level splits into 2^d children (under a Blender hash
    with PCG's split hash)."""
    if level >= P.depth:
        return False
    chance = cell_hash(PCG if is_blender(P.hash) else P.hash, x, P.d, level, P.seed,
                       SALT_SPLIT)[0] * UNIT
    if chance >= P.split_probability:  # density <= 1: no split whatever it is
        return False
    return chance < P.split_probability * cell_density(P, x, level)


@njit(cache=True)
def _unit(value):
    return min(max(value, np.float32(0.0)), np.float32(1.0))


@njit(cache=True)
def cell_density(P, x, level):
    """The density (0..1) that scales the split probability of cell x (int64[4]) at level:
    a function of the cell alone, at its centre in the input space; the Noise and Image
    densities in float32, as the shader computes them."""
    if P.density == DENSITY_NOISE:
        size = np.float32(level_size(level)) * np.float32(P.inv_scale)
        p = np.zeros(4, dtype=np.float32)
        for k in range(P.d):
            p[k] = (np.float32(x[k]) + np.float32(0.5)) * size * P.noise_scale
        value = np.float32(perlin.fbm(P.d, p, P.noise_detail, P.noise_roughness,
                                      P.noise_lacunarity))
        return _unit(np.float32(0.5) + P.noise_offset + P.noise_contrast * (value - np.float32(0.5)))
    if P.density == DENSITY_IMAGE and P.image_found:
        size = np.float32(level_size(level)) * np.float32(P.inv_scale)
        u = (np.float32(x[0]) + np.float32(0.5)) * size * P.image_scale + P.image_offset[0]
        centre_y = (np.float32(x[1]) + np.float32(0.5)) * size if P.d > 1 else np.float32(0.0)
        v = centre_y * P.image_scale + P.image_offset[1]
        return _unit(np.float32(density_image.sample(P.image, u, v, P.image_closest)))
    size = level_size(level) * P.inv_scale
    dot = 0.0
    for k in range(min(P.d, 3)):
        dot += (x[k] + 0.5) * size * P.gradient[k]
    return min(max(P.density_offset + dot, 0.0), 1.0)


@njit(cache=True)
def feature_point(P, x, level, out):
    """Feature point of leaf (x, level), in level-0 cell units, into out[:d]."""
    f = cell_fractions(P, x, level, SALT_POINT)
    size = level_size(level)
    for k in range(P.d):
        out[k] = (x[k] + place(P, f[k])) * size


@njit(cache=True)
def point_value(P, q, x, level):
    """Metric value from q to the feature point of leaf (x, level)."""
    f = cell_fractions(P, x, level, SALT_POINT)
    size = level_size(level)
    acc = 0.0
    for k in range(P.d):
        point = (x[k] + place(P, f[k])) * size
        acc = metrics.add_axis(P, acc, abs(point - q[k]))
    return acc


@njit(cache=True)
def box_value(P, q, x, level):
    """Metric value from q to the box of cell (x, level)."""
    return metrics.box_value(P, q, x, level_size(level))


@njit(cache=True)
def leaf_color_random(P, x, level, color):
    """Colour of leaf (x, level) into color[:3]; returns its random value."""
    f = cell_fractions(P, x, level, SALT_COLOR)
    color[0], color[1], color[2] = f[0], f[1], f[2]
    return cell_fractions(P, x, level, SALT_RANDOM)[0]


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
def fractions_of_cells(P, cells, level, salt):
    """cell_fractions over cells (m, d) at levels (m,): (m, 4) floats."""
    out = np.zeros((cells.shape[0], 4))
    x = np.zeros(MAX_D, np.int64)
    for i in range(cells.shape[0]):
        x[:cells.shape[1]] = cells[i]
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = cell_fractions(P, x, level[i], salt)
    return out


@njit(cache=True)
def hash_cells(code, cells, level, seed, salt):
    """cell_hash over cells (m, d) at levels (m,): (m, 4) ints, padded with 0."""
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
