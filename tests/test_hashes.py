"""The hashes, as the reference model runs them (the numba translation of their statement
text, generator/kernels.py): 32-bit exact, equal to independent textbook implementations."""
import numpy as np
import pytest

from addon import vocabulary as vocab
from generator import hashes, kernels
from generator.reference import Settings

M32 = 2 ** 32


def _hash(kind, cells, level, seed, salt):
    """The compiled hash (kernels.hash_cells) of cells (list of d int arrays) at levels
    (an int or an array): its outputs, a list of int arrays."""
    stacked = np.ascontiguousarray(np.stack(np.broadcast_arrays(*cells), 1), dtype=np.int64)
    levels = np.broadcast_to(np.asarray(level, dtype=np.int64), (len(stacked),)).copy()
    out = kernels.hash_cells(vocab.HASH.code(kind), stacked, levels, seed, salt)
    return list(out[:, :len(hashes.HASHES[(kind, len(cells))].outputs)].T)


def _hash_ints(kind, cell, level, seed, salt):
    """The compiled hash of one cell (ints): its outputs as ints."""
    return [int(h[0]) for h in _hash(kind, [np.array([c]) for c in cell], level, seed, salt)]


def _pcg_textbook(v):
    """PCG3D/PCG4D of Jarzynski & Olano on unsigned 32-bit ints, in plain Python."""
    v = [(x * 1664525 + 1013904223) % M32 for x in v]
    n = len(v)
    pairs = {3: [(0, 1, 2), (1, 2, 0), (2, 0, 1)], 4: [(0, 1, 3), (1, 2, 0), (2, 0, 1), (3, 1, 2)]}[n]

    def mix(v):
        for i, a, b in pairs:
            v[i] = (v[i] + v[a] * v[b]) % M32
        return v
    v = mix(v)
    v = [x ^ (x >> 16) for x in v]
    v = mix(v)
    return [x >> 8 for x in v]


def _park_miller_textbook(seed_terms, outputs):
    m = 2 ** 31 - 1
    s = 0
    for t in seed_terms:
        s ^= t % M32
    s = (s & 0x7FFFFFFF) % (m - 1) + 1
    out = []
    for _ in range(outputs):
        s = (48271 * s) % m
        out.append(s >> 7)
    return out


def _permutation_textbook(coords, extra, outputs):
    """Perlin's lookup chain on plain Python ints, as hashes.py's docstring describes it."""
    table = hashes.PERMUTATION_TABLE
    mixed = extra % M32
    for _ in range(2):  # Mueller's finalizer
        mixed = (((mixed >> 16) ^ mixed) * 0x45D9F3B) % M32
    mixed ^= mixed >> 16
    shifts = [(mixed >> (8 * j)) % 256 for j in range(3)]
    out = []
    for k in range(outputs):
        value = 0
        for j in range(3):
            byte = table[(coords[0] + shifts[j]) % 256] ^ (37 * (3 * k + j)) % 256
            for c in coords[1:]:
                byte = table[(byte + c) % 256]
            value = value * 256 + byte
        out.append(value)
    return out


def _extra(seed, level, salt):
    return (seed * 805306457 + level * 12582917 + salt * 402653189) % M32


KEYS = [((0, 0, 0, 0), 0, 0, 0), ((-1, 5, -7, 3), 2, 9, 1), ((123456, -654321, 77, -1), 4, -3, 3),
        ((2 ** 26, -2 ** 26, 1, 0), 1, 2 ** 31 - 1, 2)]


@pytest.mark.parametrize("cell, level, seed, salt", KEYS)
@pytest.mark.parametrize("d", (2, 3, 4))
def test_pcg_equals_the_unsigned_reference(cell, level, seed, salt, d):
    got = _hash_ints("PCG", cell[:d], level, seed, salt)
    key = [c % M32 for c in cell[:d]]
    extra = _extra(seed, level, salt)
    want = _pcg_textbook(key[:3] + [key[3] ^ extra] if d == 4 else key + [extra])
    assert got == want


@pytest.mark.parametrize("cell, level, seed, salt", KEYS)
@pytest.mark.parametrize("d", (2, 3, 4))
def test_mcg_equals_park_miller_with_big_integers(cell, level, seed, salt, d):
    primes = (73856093, 19349663, 83492791, 50331653)
    got = _hash_ints("MCG", cell[:d], level, seed, salt)
    terms = [c * p for c, p in zip(cell[:d], primes)] + [_extra(seed, level, salt)]
    assert got == _park_miller_textbook(terms, len(got))


@pytest.mark.parametrize("cell, level, seed, salt", KEYS)
@pytest.mark.parametrize("d", (2, 3, 4))
def test_permutation_hash_equals_the_lookup_chain_on_python_ints(cell, level, seed, salt, d):
    got = _hash_ints("PERMUTATION", cell[:d], level, seed, salt)
    assert got == _permutation_textbook(cell[:d], _extra(seed, level, salt), len(got))


def test_permutation_table_is_a_shuffle_of_its_indices():
    table = hashes.PERMUTATION_TABLE
    assert len(table) == hashes.PERMUTATION_SIZE == 256
    assert sorted(table) == list(range(256))
    assert sum(v == i for i, v in enumerate(table)) < 8  # shuffled, not the identity


@pytest.mark.parametrize("d", (2, 3, 4))
def test_permutation_hash_repeats_every_256_cells_and_not_sooner(d):
    x = np.arange(-300, 300)
    cells = [x, 7 * x + 3, x // 3, -x][:d]
    base = _hash("PERMUTATION", cells, 1, 5, 0)
    for axis in range(d):
        for shift, same in ((256, True), (128, False), (1, False)):
            moved = [c + shift * (k == axis) for k, c in enumerate(cells)]
            other = _hash("PERMUTATION", moved, 1, 5, 0)
            assert all(np.array_equal(a, b) for a, b in zip(base, other)) == same


@pytest.mark.parametrize("d", (2, 3, 4))
def test_permutation_outputs_are_not_copies_of_each_other_at_neighbouring_cells(d):
    """A byte of one output is no copy of the same byte of another output one cell over
    (it would equal it always if outputs differed by a coordinate offset). They agree at
    a few cells in 256: where perm(i) ^ perm(i + 1) happens to equal the tweaks' xor."""
    rng = np.random.default_rng(2)
    cells = list(rng.integers(-1000, 1000, (d, 4000)))
    outputs = _hash("PERMUTATION", cells, 0, 0, 0)
    for axis in range(d):
        for delta in (-1, 0, 1):
            moved = [c + delta * (k == axis) for k, c in enumerate(cells)]
            shifted = _hash("PERMUTATION", moved, 0, 0, 0)
            for i, a in enumerate(outputs):
                for j, b in enumerate(shifted):
                    if i == j and delta == 0:
                        continue
                    for byte in range(3):
                        equal = ((a >> 8 * byte) & 255) == ((b >> 8 * byte) & 255)
                        assert np.mean(equal) < 0.05, (axis, delta, i, j, byte)


@pytest.mark.parametrize("kind, x", (("PCG", np.arange(-500, 500)), ("MCG", np.arange(-500, 500)),
                                     ("PERMUTATION", np.arange(-128, 128))))  # its period
def test_hash_values_fill_24_bits_and_vary(kind, x):
    values = np.concatenate(_hash(kind, [x, 3 * x + 1, x // 2], 0, 0, 0))
    assert values.min() >= 0 and values.max() < 2 ** 24
    units = values * hashes.UNIT
    assert abs(units.mean() - 0.5) < 0.03 and len(np.unique(values)) > 0.99 * len(values)


@pytest.mark.parametrize("kind", ("PCG", "MCG", "PERMUTATION"))
def test_seed_level_and_salt_change_the_hash(kind):
    """Every byte changes, not only the whole value (the permutation hash's bytes each
    take one byte of the mixed key)."""
    x = np.arange(100)
    base = _hash(kind, [x, x, x], 0, 0, 0)[0]
    for args in ((1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 256, 0)):
        level, seed, salt = args
        other = _hash(kind, [x, x, x], level, seed, salt)[0]
        for byte in range(3):
            equal = ((other >> 8 * byte) & 255) == ((base >> 8 * byte) & 255)
            assert np.mean(equal) < 0.05, (args, byte)


# ---- 1D (cells along W) -------------------------------------------------------------

@pytest.mark.parametrize("cell, level, seed, salt", KEYS)
def test_1d_pcg_is_pcg3d_of_the_cell_the_key_and_zero(cell, level, seed, salt):
    got = _hash_ints("PCG", cell[:1], level, seed, salt)
    assert got == _pcg_textbook([cell[0] % M32, _extra(seed, level, salt), 0])


@pytest.mark.parametrize("cell, level, seed, salt", KEYS)
def test_1d_mcg_equals_park_miller_with_big_integers(cell, level, seed, salt):
    got = _hash_ints("MCG", cell[:1], level, seed, salt)
    assert got == _park_miller_textbook([cell[0] * 73856093, _extra(seed, level, salt)], 3)


@pytest.mark.parametrize("cell, level, seed, salt", KEYS)
def test_1d_permutation_looks_up_a_second_coordinate_zero(cell, level, seed, salt):
    got = _hash_ints("PERMUTATION", cell[:1], level, seed, salt)
    assert got == _permutation_textbook([cell[0], 0], _extra(seed, level, salt), 3)


@pytest.mark.parametrize("kind", ("PCG", "MCG", "PERMUTATION"))
def test_1d_outputs_vary_and_are_not_copies_of_each_other(kind):
    x = np.arange(-128, 128)
    outputs = _hash(kind, [x], 0, 0, 0)
    assert len(outputs) == 3
    for a in outputs:
        assert a.min() >= 0 and a.max() < 2 ** 24 and len(np.unique(a)) > 0.95 * len(a)
    for i in range(3):
        for j in range(i + 1, 3):
            for byte in range(3):
                equal = ((outputs[i] >> 8 * byte) & 255) == ((outputs[j] >> 8 * byte) & 255)
                assert np.mean(equal) < 0.05, (i, j, byte)


# ---- every hash, at extreme keys ---------------------------------------------------

def _textbook(kind, cell, level, seed, salt):
    """The textbook value of a hash at one key (ints), as the tests above build it."""
    extra, n = _extra(seed, level, salt), len(hashes.HASHES[(kind, len(cell))].outputs)
    if kind == "PCG":
        key = [c % M32 for c in cell]
        if len(cell) == 4:
            return _pcg_textbook(key[:3] + [key[3] ^ extra])
        return _pcg_textbook(key + [extra] + [0] * (len(cell) == 1))
    if kind == "MCG":
        primes = (73856093, 19349663, 83492791, 50331653)
        return _park_miller_textbook([c * p for c, p in zip(cell, primes)] + [extra], n)
    return _permutation_textbook(list(cell) + [0] * (len(cell) == 1), extra, n)


@pytest.mark.parametrize("kind, d", sorted(hashes.HASHES))
def test_compiled_hashes_equal_the_textbook_at_extreme_keys(kind, d):
    """Every hash the Hash menu offers, in every dimension, for every salt: random keys
    over all 32-bit cells and seeds, levels 0..MAX_DEPTH, and the extreme cells."""
    rng = np.random.default_rng(4)
    cells = np.concatenate([rng.integers(-2 ** 31, 2 ** 31, (500, d)),
                            np.array([[-2 ** 31] * d, [2 ** 31 - 1] * d, [0] * d])])
    levels = rng.integers(0, vocab.MAX_DEPTH + 1, len(cells))
    for salt in (hashes.SALT_POINT, hashes.SALT_SPLIT, hashes.SALT_COLOR, hashes.SALT_RANDOM):
        seed = int(rng.integers(-2 ** 31, 2 ** 31))
        compiled = np.stack(_hash(kind, list(cells.T), levels, seed, salt), 1)
        for cell, level, got in zip(cells.tolist(), levels.tolist(), compiled.tolist()):
            assert got == _textbook(kind, cell, level, seed, salt), (cell, level, seed, salt)


# ---- Blender 5's integer hash -------------------------------------------------------

def _wrap(v):
    return (v + 2 ** 31) % M32 - 2 ** 31


def _blender5_textbook(key):
    """hash_int{2,3,4}_to_vector{2,3,4} of node_hash.h (Blender 5.3) on Python ints: signed
    32-bit wraparound, arithmetic shifts, fractions float32(h & 0x7FFFFFFF) 2^-31."""
    mix = {2: ((0, 1, None), (1, 0, None)), 3: ((0, 1, 2), (1, 2, 0), (2, 0, 1)),
           4: ((0, 1, 3), (1, 2, 0), (2, 0, 1), (3, 1, 2))}[len(key)]
    v = [_wrap(c * 1664525 + 1013904223) for c in key]
    for round_ in range(2):
        for i, a, b in mix:  # 2D multiplies by the constant, 3D and 4D by a lane
            v[i] = _wrap(v[i] + v[a] * (1664525 if b is None else v[b]))
        if round_ == 0:
            v = [c ^ (c >> 16) for c in v]
    return [float(np.float32(c & 0x7FFFFFFF)) * 2.0 ** -31 for c in v]


def _blender_offset(seed, level, k):
    """The key offset of axis k (hashes' comment), on Python ints."""
    return (seed * hashes.SEED_OFFSET_MUL[k] + level * hashes.LEVEL_OFFSET_MUL[k]) \
        & hashes.BLENDER_OFFSET_MASK


def test_blender5_compiled_equals_node_hash_text():
    """kernels' BLENDER_5 fractions (the numba translation, the key offset of seed and
    level, the float32 scaling) equal Blender's hash of the offset keys."""
    rng = np.random.default_rng(9)
    for d in (2, 3, 4):
        cells = np.concatenate([rng.integers(-2 ** 31, 2 ** 31, (300, d)),
                                np.array([[-2 ** 31] * d, [2 ** 31 - 1] * d, [0] * d]),
                                np.array([[0, 0, 0, 0], [1, -1, 5, 2], [-7, 123456, -98765, 3],
                                          [2 ** 25, -2 ** 25, 3, -2 ** 25]])[:, :d]])
        levels = rng.integers(0, 5, len(cells))
        for seed in (0, 7, -123456789):
            P = kernels.params(Settings(dimensions=d, hash=vocab.HASH.code("BLENDER_5"),
                                        seed=seed), 1)
            compiled = kernels.fractions_of_cells(P, cells, levels, hashes.SALT_POINT)
            for cell, level, got in zip(cells.tolist(), levels.tolist(), compiled.tolist()):
                key = [_wrap(c + _blender_offset(seed, level, k)) for k, c in enumerate(cell)]
                assert got[:d] == _blender5_textbook(key), (d, seed, cell, level)
            assert np.all((compiled[:, :d] >= 0) & (compiled[:, :d] <= 1))
            if seed:  # another seed moves the points
                assert np.mean(compiled[:, 0] != previous[:, 0]) > 0.99
            previous = compiled


def test_blender_key_offset_is_zero_for_seed_0_at_level_0_only():
    origin = np.zeros(kernels.MAX_D, np.int64)
    for k in range(4):
        assert kernels.blender_key(origin, k, 0, 0) == 0
        assert 0 < kernels.blender_key(origin, k, 0, 1) <= hashes.BLENDER_OFFSET_MASK
        assert 0 < kernels.blender_key(origin, k, 1, 0) <= hashes.BLENDER_OFFSET_MASK
