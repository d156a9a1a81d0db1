"""The hashes: 32-bit exact, equal to independent textbook implementations."""
import numpy as np
import pytest

from generator import hashes

M32 = 2 ** 32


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


def _extra(seed, level, salt):
    return (seed * 805306457 + level * 12582917 + salt * 402653189) % M32


KEYS = [((0, 0, 0, 0), 0, 0, 0), ((-1, 5, -7, 3), 2, 9, 1), ((123456, -654321, 77, -1), 4, -3, 3),
        ((2 ** 26, -2 ** 26, 1, 0), 1, 2 ** 31 - 1, 2)]


@pytest.mark.parametrize("cell, level, seed, salt", KEYS)
@pytest.mark.parametrize("d", (2, 3, 4))
def test_pcg_equals_the_unsigned_reference(cell, level, seed, salt, d):
    got = [int(h) for h in hashes.cell_hash("PCG", [np.int64(c) for c in cell[:d]], level, seed, salt)]
    key = [c % M32 for c in cell[:d]]
    extra = _extra(seed, level, salt)
    want = _pcg_textbook(key[:3] + [key[3] ^ extra] if d == 4 else key + [extra])
    assert got == want


@pytest.mark.parametrize("cell, level, seed, salt", KEYS)
@pytest.mark.parametrize("d", (2, 3, 4))
def test_mcg_equals_park_miller_with_big_integers(cell, level, seed, salt, d):
    primes = (73856093, 19349663, 83492791, 50331653)
    got = [int(h) for h in hashes.cell_hash("MCG", [np.int64(c) for c in cell[:d]], level, seed, salt)]
    terms = [c * p for c, p in zip(cell[:d], primes)] + [_extra(seed, level, salt)]
    assert got == _park_miller_textbook(terms, len(got))


@pytest.mark.parametrize("kind", ("PCG", "MCG"))
def test_hash_values_fill_24_bits_and_vary(kind):
    x = np.arange(-500, 500)
    values = np.concatenate(hashes.cell_hash(kind, [x, 3 * x + 1, x // 2], 0, 0, 0))
    assert values.min() >= 0 and values.max() < 2 ** 24
    units = values * hashes.UNIT
    assert abs(units.mean() - 0.5) < 0.03 and len(np.unique(values)) > 0.99 * len(values)


def test_seed_level_and_salt_change_the_hash():
    x = np.arange(100)
    base = hashes.cell_hash("PCG", [x, x, x], 0, 0, 0)[0]
    for args in ((1, 0, 0), (0, 1, 0), (0, 0, 1)):
        level, seed, salt = args
        other = hashes.cell_hash("PCG", [x, x, x], level, seed, salt)[0]
        assert np.mean(other == base) < 0.05
