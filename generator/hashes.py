"""Integer hashes, each defined once as a few lines of C-like statements.

The same statement text is translated into numba functions with exact 32-bit signed
wraparound (``kernels``, for the reference model) and emitted verbatim into the OSL
(which has only 32-bit signed ints). Each hash maps a key (cell ints, level, seed,
salt) to integers in [0, 2^24), turned into floats in [0, 1) by an exact division by
2^24.

Keys. ``S = seed * 805306457 + level * 12582917 + salt * 402653189`` (wrapping) folds the
parts that are not cell coordinates; ``salt`` separates the uses of one cell:
0 feature point, 1 split decision, 2 colour, 3 random output.

* ``PCG``: PCG3D / PCG4D of Jarzynski and Olano (JCGT 2020), with logical shifts.
  2D hashes (x, y, S) with PCG3D; 3D hashes (x, y, z, S) with PCG4D; 4D hashes
  (x, y, z, w ^ S) with PCG4D: a 4D key has five integers, so S is folded into w.
* ``MCG``: the paper's Park-Miller MCG (a = 48271, m = 2^31 - 1), seeded as the paper
  says by multiplying the inputs by large primes and xor-ing them (primes of Teschner et
  al. 2003 and of the classic hash-table prime list), then one MCG step per output,
  computed with Schrage's method so no product overflows 32 bits.
* ``PERMUTATION``: the paper's third option, Perlin's permutation-table hash (Perlin
  1985, 2002): a byte is a chain of lookups perm(perm(perm(x + t) + y) + z), every
  index masked to the table, so the pattern repeats every 256 cells along an axis. An
  output takes three bytes. S is first mixed by Mueller's integer finalizer (the key
  multipliers leave S's middle bytes equal for small seeds and salts); byte j of the
  mix is the shift t_j of x for byte j of every output, and a tweak distinct per output
  and byte is xor-ed into the first lookup, so no byte is a copy of another at a
  neighbouring cell (an offset added to a coordinate would be one). The table is
  ``PERMUTATION_TABLE``: range(256) shuffled by a fixed LCG.
* 1D (Dimensions 1D: cells along W) hashes (x, S): PCG with PCG3D over (x, S, 0), MCG and
  PERMUTATION with the same construction on one coordinate (PERMUTATION looks up a
  constant second coordinate 0, so that its outputs are not one byte xor-ed apart).

Blender's own hashes (docs/blender_pattern.md) place points as Blender's Voronoi Texture
does, not as the three above (which only give ints the callers centre):
* ``BLENDER_5``: Blender 5.x's ``hash_int2_to_vector2`` / ``hash_int3_to_vector3`` /
  ``hash_int4_to_vector4`` (a PCG on signed ints with arithmetic shifts): ``BLENDER5_HASHES``
  below, outputs in [0, 2^31) that are turned into fractions by float32(h) * 2^-31; its 1D is
  OSL's ``hashnoise(float)``, which these statements cannot express (no bit cast in OSL).
* ``BLENDER_4``: Blender 4.x's ``hash_vectorN_to_vectorN``, OSL's ``hashnoise`` of the cell
  coordinates as floats (``kernels`` reproduces it bit for bit: Bob Jenkins' lookup3).
"""
from __future__ import annotations

from dataclasses import dataclass

SALT_POINT, SALT_SPLIT, SALT_COLOR, SALT_RANDOM = 0, 1, 2, 3
UNIT = 1.0 / 16777216.0  # 2^-24: unit(h) = h * UNIT is exact in float32 and float64

# S = seed * SEED_MUL + level * LEVEL_MUL + salt * SALT_MUL: primes of the hash-table list
SEED_MUL, LEVEL_MUL, SALT_MUL = 805306457, 12582917, 402653189



def _shuffled(n: int, state: int) -> tuple[int, ...]:
    """range(n) shuffled by Fisher-Yates, driven by the LCG of Numerical Recipes
    (state -> 1664525 state + 1013904223 mod 2^32, its high 16 bits used): written out
    so the table is fixed by this text alone."""
    table = list(range(n))
    for i in range(n - 1, 0, -1):
        state = (state * 1664525 + 1013904223) % 2 ** 32
        j = (state >> 16) % (i + 1)
        table[i], table[j] = table[j], table[i]
    return tuple(table)


# Thomas Mueller's 32-bit integer finalizer (x ^= x >> 16; x *= M, twice; x ^= x >> 16)
MUELLER_MUL = 0x45D9F3B
PERMUTATION_SIZE = 256  # a power of two: an index is masked with & (size - 1)
PERMUTATION_TABLE = _shuffled(PERMUTATION_SIZE, state=2019)

# Helper functions the statements may call; their OSL text is emitted once (the
# permutation table's accessor ``perm`` by emit_osl, which writes every table).
HELPERS_OSL = f"""\
// Logical shift right of a 32-bit int (OSL's >> is arithmetic), 0 < bits < 32. A macro:
// the mask of a constant shift folds when the shader compiles, and no call is inlined
// (hundreds of sites: a function made the shader a tenth bigger to optimise per node).
#define lsr(value, bits) (((value) >> (bits)) & ((1 << (32 - (bits))) - 1))

// Fold the non-coordinate parts of a key into one int.
int key_extra(int seed, int level, int salt)
{{
    return seed * {SEED_MUL} + level * {LEVEL_MUL} + salt * {SALT_MUL};
}}
"""


@dataclass(frozen=True)
class HashDef:
    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    body: str  # C-like statements, one per line, valid in OSL (kernels translates them)

    def statements(self):
        for line in self.body.strip().splitlines():
            line = line.strip().rstrip(";")
            if line and not line.startswith("//"):
                yield line


def _pcg(name: str, mix: tuple) -> HashDef:
    """PCG3D/PCG4D: an LCG step per lane, a mix, a xorshift, the mix again."""
    n = len(mix)
    lanes = range(n)
    mix_lines = [f"v{i} += v{a} * v{b};" for i, (a, b) in zip(lanes, mix)]
    body = ([f"v{i} = v{i} * 1664525 + 1013904223;" for i in lanes] + mix_lines
            + [f"v{i} ^= lsr(v{i}, 16);" for i in lanes] + mix_lines
            + [f"h{i} = lsr(v{i}, 8);" for i in lanes])
    return HashDef(name, tuple(f"v{i}" for i in lanes), tuple(f"h{i}" for i in lanes),
                   "\n".join(body))


# lane i += lane a * lane b, in this order (Jarzynski and Olano 2020)
PCG3D = _pcg("pcg3d", ((1, 2), (2, 0), (0, 1)))
PCG4D = _pcg("pcg4d", ((1, 3), (2, 0), (0, 1), (1, 2)))

# One Park-Miller step s -> 48271 s mod (2^31 - 1) by Schrage: q = m / a, r = m % a.
_MCG_STEP = """
t = 48271 * (s % 44488) - 3399 * (s / 44488);
s = t + 2147483647 * (t <= 0);
"""


def _mcg(name: str, n_in: int, n_out: int) -> HashDef:
    primes = (73856093, 19349663, 83492791, 50331653)
    inputs = tuple(f"v{i}" for i in range(n_in))
    seed_expr = " ^ ".join(f"v{i} * {primes[i]}" for i in range(n_in - 1))
    # the last input is the folded key extra S
    body = [f"s = {seed_expr} ^ v{n_in - 1};",
            "s = (s & 2147483647) % 2147483646 + 1;"]
    for k in range(n_out):
        body += [_MCG_STEP, f"h{k} = lsr(s, 7);"]
    return HashDef(name, inputs, tuple(f"h{k}" for k in range(n_out)), "\n".join(body))


MCG2D = _mcg("mcg2d", 3, 3)
MCG3D = _mcg("mcg3d", 4, 4)
MCG4D = _mcg("mcg4d", 5, 4)



def _permutation(name: str, n_in: int, n_out: int) -> HashDef:
    mask = PERMUTATION_SIZE - 1
    coords, extra = [f"v{i}" for i in range(n_in - 1)], f"v{n_in - 1}"
    lookups = coords if len(coords) > 1 else coords + ["0"]  # 1D: one more lookup
    # S mixed so that each of its bytes depends on all of S; byte j shifts x by t_j
    body = [f"s = (lsr({extra}, 16) ^ {extra}) * {MUELLER_MUL};",
            f"s = (lsr(s, 16) ^ s) * {MUELLER_MUL};",
            "s ^= lsr(s, 16);"]
    body += [f"t{j} = lsr(s, {8 * j}) & {mask};" if j else f"t0 = s & {mask};" for j in range(3)]
    for k in range(n_out):
        parts = []
        for j in range(3):  # byte j of output k, told apart by an xor after the first lookup
            tweak = (37 * (3 * k + j)) % PERMUTATION_SIZE
            chain = f"perm((v0 + t{j}) & {mask})"
            chain = f"({chain} ^ {tweak})" if tweak else chain
            for c in lookups[1:]:
                chain = f"perm(({chain} + {c}) & {mask})"
            parts.append(f"({chain} << {16 - 8 * j})" if j < 2 else chain)
        body.append(f"h{k} = {' | '.join(parts)};")
    return HashDef(name, tuple(coords + [extra]), tuple(f"h{k}" for k in range(n_out)),
                   "\n".join(body))


PERMUTATION2D = _permutation("permutation2d", 3, 3)
PERMUTATION3D = _permutation("permutation3d", 4, 4)
PERMUTATION4D = _permutation("permutation4d", 5, 4)

# 1D: (x, S) -> 3 outputs (feature point, colour; random uses the first)
PCG1D = HashDef("pcg1d", ("v0", "v1"), PCG3D.outputs, "v2 = 0;\n" + PCG3D.body)
MCG1D = _mcg("mcg1d", 2, 3)
PERMUTATION1D = _permutation("permutation1d", 2, 3)

# per Hash setting (its identifier in addon/vocabulary.py) and dimension: the function
HASHES = {
    ("PCG", 2): PCG3D, ("PCG", 3): PCG4D, ("PCG", 4): PCG4D,
    ("MCG", 2): MCG2D, ("MCG", 3): MCG3D, ("MCG", 4): MCG4D,
    ("PERMUTATION", 2): PERMUTATION2D, ("PERMUTATION", 3): PERMUTATION3D,
    ("PERMUTATION", 4): PERMUTATION4D,
    ("PCG", 1): PCG1D, ("MCG", 1): MCG1D, ("PERMUTATION", 1): PERMUTATION1D,
}


# ---- Blender 5.x's integer point hash (node_hash.h of the 5.3 wheel) -------------------
# v = k * 1664525 + 1013904223 per lane; a mix; v ^= v >> 16 (arithmetic: signed ints); the
# mix again; h = v & 0x7FFFFFFF. 2D mixes with the constant 1664525, 3D and 4D with lanes.

BLENDER_MASK = 2147483647  # 0x7FFFFFFF
BLENDER_SCALE = 2.0 ** -31  # OSL's 1.0 / (float)0x7FFFFFFF: (float)0x7FFFFFFF is 2^31


def _blender5(name: str, mix: tuple) -> HashDef:
    n = len(mix)
    lanes = range(n)
    mix_lines = [f"v{i} += v{a} * {b};" if isinstance(b, int) else f"v{i} += v{a} * v{b};"
                 for i, (a, b) in zip(lanes, mix)]
    body = ([f"v{i} = v{i} * 1664525 + 1013904223;" for i in lanes] + mix_lines
            + [f"v{i} ^= v{i} >> 16;" for i in lanes] + mix_lines
            + [f"h{i} = v{i} & {BLENDER_MASK};" for i in lanes])
    return HashDef(name, tuple(f"v{i}" for i in lanes), tuple(f"h{i}" for i in lanes),
                   "\n".join(body))


# lane i += lane a * (lane b | constant), in Blender's order
BLENDER5_2D = _blender5("blender5_2d", ((1, 1664525), (0, 1664525)))
BLENDER5_3D = _blender5("blender5_3d", ((1, "2"), (2, "0"), (0, "1")))
BLENDER5_4D = _blender5("blender5_4d", ((1, "3"), (2, "0"), (0, "1"), (1, "2")))
BLENDER5_HASHES = {2: BLENDER5_2D, 3: BLENDER5_3D, 4: BLENDER5_4D}

# Seed and level under a Blender hash: the key is the cell translated by an integer offset
# per axis, (seed * SEED_OFFSET_MUL[a] + level * LEVEL_OFFSET_MUL[a]) & BLENDER_OFFSET_MASK,
# 0 for seed 0 at level 0 (Blender's own pattern); < 2^20, so keys of cells below 2^23 stay
# exact floats (BLENDER_4 hashes float coordinates).
BLENDER_OFFSET_MASK = (1 << 20) - 1
SEED_OFFSET_MUL = (73856093, 19349663, 83492791, 50331653)
LEVEL_OFFSET_MUL = (334214459, 217645199, 479001599, 694847533)
