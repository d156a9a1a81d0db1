"""Perlin noise as Cycles computes it under OSL, in float32: a reference for the kernels.

Reproduces
- ``snoise(d, p)``: OSL's built-in signed Perlin noise ``noise("snoise", ...)`` in 1-4
  dimensions (OSL's oslnoise.h): the integer lattice corners around p are hashed with
  Bob Jenkins' lookup3 (start value 0xdeadbeef + (N << 2) + 13, bjmix for the fourth key,
  bjfinal), each hash picks a gradient (``grad``), the corner dot products are blended
  with the quintic fade in OSL's order (3D and 4D take OSL's SIMD path: z first, then x,
  then y; 4D blends two such 3D results along w) and scaled per dimension.
- ``safe_snoise(d, p)``: Blender's wrapper (Cycles shader/node_noise.h): each coordinate
  becomes fmod(c, 100000) + 0.5 when |c| >= 1e6 (the "precision correction"), then snoise.
- ``fbm(d, p, detail, roughness, lacunarity)``: the Fac of Blender's Noise Texture node,
  type fBM, Normalize on, Distortion 0 (``noise_fbm`` of node_noise.h), at p already
  multiplied by the node's Scale. It clamps like the node's shader does: Detail to
  [0, 15], Roughness to >= 0 (the Roughness socket itself keeps values above 1).

p is a length-4 array: 1D uses p[0] (the node's W), 2D p[0:2], 3D p[0:3], 4D p[0:4]
(x, y, z, w). Every operation is done in float32 in OSL's order, so results are meant to
equal Cycles' bit for bit; tests/test_perlin_matches_cycles.py renders OSL's snoise and
Blender's Noise Texture node in Cycles (bpy 5.3 and 4.5) at chosen points and compares.
All functions are numba ``njit``: callable from other njit code and from Python.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

M32 = 0xFFFFFFFF
LOOKUP3_START = 0xDEADBEEF + 13           # + (number of keys << 2)

F0 = np.float32(0.0)
F_HALF = np.float32(0.5)
F1 = np.float32(1.0)
F2 = np.float32(2.0)
FADE_A, FADE_B, FADE_C = np.float32(6.0), np.float32(15.0), np.float32(10.0)
# OSL's per-dimension output scales (scale1 .. scale4)
SCALE_1D, SCALE_2D = np.float32(0.25), np.float32(0.6616)
SCALE_3D, SCALE_4D = np.float32(0.9820), np.float32(0.8344)

# Blender's safe_snoise: the period and the threshold of the precision correction
SAFE_PERIOD = 100000.0
SAFE_THRESHOLD = np.float32(1000000.0)
# The Noise Texture node's clamp of Detail
DETAIL_MAX = np.float32(15.0)


# ------------------------------------------------------------------ lookup3 inthash ----
# Unsigned 32-bit arithmetic on int64 values masked to 32 bits.

@njit(cache=True)
def _rot(x, k):
    return ((x << k) | (x >> (32 - k))) & M32


@njit(cache=True)
def _bjmix(a, b, c):
    a = ((a - c) & M32) ^ _rot(c, 4)
    c = (c + b) & M32
    b = ((b - a) & M32) ^ _rot(a, 6)
    a = (a + c) & M32
    c = ((c - b) & M32) ^ _rot(b, 8)
    b = (b + a) & M32
    a = ((a - c) & M32) ^ _rot(c, 16)
    c = (c + b) & M32
    b = ((b - a) & M32) ^ _rot(a, 19)
    a = (a + c) & M32
    c = ((c - b) & M32) ^ _rot(b, 4)
    b = (b + a) & M32
    return a, b, c


@njit(cache=True)
def _bjfinal(a, b, c):
    c = ((c ^ b) - _rot(b, 14)) & M32
    a = ((a ^ c) - _rot(c, 11)) & M32
    b = ((b ^ a) - _rot(a, 25)) & M32
    c = ((c ^ b) - _rot(b, 16)) & M32
    a = ((a ^ c) - _rot(c, 4)) & M32
    b = ((b ^ a) - _rot(a, 14)) & M32
    c = ((c ^ b) - _rot(b, 24)) & M32
    return c


@njit(cache=True)
def _start(n):
    return (LOOKUP3_START + (n << 2)) & M32


@njit(cache=True)
def inthash1(x):
    s = _start(1)
    return _bjfinal((s + x) & M32, s, s)


@njit(cache=True)
def inthash2(x, y):
    s = _start(2)
    return _bjfinal((s + x) & M32, (s + y) & M32, s)


@njit(cache=True)
def inthash3(x, y, z):
    s = _start(3)
    return _bjfinal((s + x) & M32, (s + y) & M32, (s + z) & M32)


@njit(cache=True)
def inthash4(x, y, z, w):
    s = _start(4)
    a, b, c = _bjmix((s + x) & M32, (s + y) & M32, (s + z) & M32)
    return _bjfinal((a + w) & M32, b, c)


# ------------------------------------------------------------------ Perlin pieces ------

@njit(cache=True)
def _floorfrac(x):
    """(floor(x) as int, x - floor(x)) of a float32, as OSL's floorfrac."""
    f = np.float32(math.floor(x))
    return np.int64(f), np.float32(x - f)


@njit(cache=True)
def _fade(t):
    return t * t * t * (t * (t * FADE_A - FADE_B) + FADE_C)


@njit(cache=True)
def _lerp(a, b, t):
    """OIIO's lerp: a * (1 - t) + b * t."""
    return a * (F1 - t) + b * t


@njit(cache=True)
def _negate_if(v, condition):
    return -v if condition else v


@njit(cache=True)
def grad1(h, x):
    h = h & 15
    g = np.float32(1 + (h & 7))
    return _negate_if(g, h & 8) * x


@njit(cache=True)
def grad2(h, x, y):
    h = h & 7
    u = x if h < 4 else y
    v = F2 * (y if h < 4 else x)
    return _negate_if(u, h & 1) + _negate_if(v, h & 2)


@njit(cache=True)
def grad3(h, x, y, z):
    h = h & 15
    u = x if h < 8 else y
    v = y if h < 4 else (x if (h == 12 or h == 14) else z)
    return _negate_if(u, h & 1) + _negate_if(v, h & 2)


@njit(cache=True)
def grad4(h, x, y, z, w):
    h = h & 31
    u = x if h < 24 else y
    v = y if h < 16 else z
    s = z if h < 8 else w
    return _negate_if(u, h & 1) + _negate_if(v, h & 2) + _negate_if(s, h & 4)


# ------------------------------------------------------------------ OSL snoise ---------

@njit(cache=True)
def snoise1(x):
    X, fx = _floorfrac(np.float32(x))
    g0 = grad1(inthash1(X & M32), fx)
    g1 = grad1(inthash1((X + 1) & M32), fx - F1)
    return SCALE_1D * _lerp(g0, g1, _fade(fx))


@njit(cache=True)
def snoise2(x, y):
    X, fx = _floorfrac(np.float32(x))
    Y, fy = _floorfrac(np.float32(y))
    X0, X1, Y0, Y1 = X & M32, (X + 1) & M32, Y & M32, (Y + 1) & M32
    u, v = _fade(fx), _fade(fy)
    bottom = _lerp(grad2(inthash2(X0, Y0), fx, fy), grad2(inthash2(X1, Y0), fx - F1, fy), u)
    top = _lerp(grad2(inthash2(X0, Y1), fx, fy - F1),
                grad2(inthash2(X1, Y1), fx - F1, fy - F1), u)
    return SCALE_2D * _lerp(bottom, top, v)


@njit(cache=True)
def _cube(X, Y, Z, W, fx, fy, fz, fw, u, v, t, four):
    """OSL's SIMD trilerp of one z-pair of cube layers: the four (x, y) corners blended
    along z first, then along x, then along y. ``four``: 4D corners (key W, offset fw)."""
    X0, X1, Y0, Y1 = X & M32, (X + 1) & M32, Y & M32, (Y + 1) & M32
    Z0, Z1 = Z & M32, (Z + 1) & M32
    gx, gy = fx - F1, fy - F1
    gz = fz - F1
    if four:
        Wk = W & M32
        c00 = _lerp(grad4(inthash4(X0, Y0, Z0, Wk), fx, fy, fz, fw),
                    grad4(inthash4(X0, Y0, Z1, Wk), fx, fy, gz, fw), t)
        c10 = _lerp(grad4(inthash4(X1, Y0, Z0, Wk), gx, fy, fz, fw),
                    grad4(inthash4(X1, Y0, Z1, Wk), gx, fy, gz, fw), t)
        c01 = _lerp(grad4(inthash4(X0, Y1, Z0, Wk), fx, gy, fz, fw),
                    grad4(inthash4(X0, Y1, Z1, Wk), fx, gy, gz, fw), t)
        c11 = _lerp(grad4(inthash4(X1, Y1, Z0, Wk), gx, gy, fz, fw),
                    grad4(inthash4(X1, Y1, Z1, Wk), gx, gy, gz, fw), t)
    else:
        c00 = _lerp(grad3(inthash3(X0, Y0, Z0), fx, fy, fz),
                    grad3(inthash3(X0, Y0, Z1), fx, fy, gz), t)
        c10 = _lerp(grad3(inthash3(X1, Y0, Z0), gx, fy, fz),
                    grad3(inthash3(X1, Y0, Z1), gx, fy, gz), t)
        c01 = _lerp(grad3(inthash3(X0, Y1, Z0), fx, gy, fz),
                    grad3(inthash3(X0, Y1, Z1), fx, gy, gz), t)
        c11 = _lerp(grad3(inthash3(X1, Y1, Z0), gx, gy, fz),
                    grad3(inthash3(X1, Y1, Z1), gx, gy, gz), t)
    return _lerp(_lerp(c00, c10, u), _lerp(c01, c11, u), v)


@njit(cache=True)
def snoise3(x, y, z):
    X, fx = _floorfrac(np.float32(x))
    Y, fy = _floorfrac(np.float32(y))
    Z, fz = _floorfrac(np.float32(z))
    return SCALE_3D * _cube(X, Y, Z, 0, fx, fy, fz, F0, _fade(fx), _fade(fy), _fade(fz),
                            False)


@njit(cache=True)
def snoise4(x, y, z, w):
    X, fx = _floorfrac(np.float32(x))
    Y, fy = _floorfrac(np.float32(y))
    Z, fz = _floorfrac(np.float32(z))
    W, fw = _floorfrac(np.float32(w))
    u, v, t, s = _fade(fx), _fade(fy), _fade(fz), _fade(fw)
    near = _cube(X, Y, Z, W, fx, fy, fz, fw, u, v, t, True)
    far = _cube(X, Y, Z, W + 1, fx, fy, fz, fw - F1, u, v, t, True)
    return SCALE_4D * _lerp(near, far, s)


@njit(cache=True)
def _snoise_xyzw(d, x, y, z, w):
    if d == 1:
        return snoise1(x)
    if d == 2:
        return snoise2(x, y)
    if d == 3:
        return snoise3(x, y, z)
    return snoise4(x, y, z, w)


@njit(cache=True)
def snoise(d, p):
    """OSL's noise("snoise", ...) of p[0:d] (float32); d in 1..4."""
    return _snoise_xyzw(d, np.float32(p[0]), np.float32(p[1]) if d > 1 else F0,
                        np.float32(p[2]) if d > 2 else F0, np.float32(p[3]) if d > 3 else F0)


# ------------------------------------------------------------------ Blender's wrappers --

@njit(cache=True)
def _safe(c):
    """fmod(c, 100000) + 0.5 * (|c| >= 1e6), in float32 (fmod is exact)."""
    correction = F_HALF if abs(c) >= SAFE_THRESHOLD else F0
    return np.float32(np.fmod(np.float64(c), SAFE_PERIOD)) + correction


@njit(cache=True)
def _safe_snoise_xyzw(d, x, y, z, w):
    return _snoise_xyzw(d, _safe(x), _safe(y), _safe(z), _safe(w))


@njit(cache=True)
def safe_snoise(d, p):
    """Blender's safe_snoise of p[0:d] (node_noise.h)."""
    return _safe_snoise_xyzw(d, np.float32(p[0]), np.float32(p[1]) if d > 1 else F0,
                             np.float32(p[2]) if d > 2 else F0,
                             np.float32(p[3]) if d > 3 else F0)


@njit(cache=True)
def _octave(d, x, y, z, w, fscale):
    return _safe_snoise_xyzw(d, fscale * x, fscale * y, fscale * z, fscale * w)


@njit(cache=True)
def fbm(d, p, detail, roughness, lacunarity):
    """Blender's Noise Texture Fac (fBM, Normalize on, Distortion 0) at p = the node's
    coordinates times its Scale; Detail clamped to [0, 15] and Roughness to >= 0 here."""
    x = np.float32(p[0])
    y = np.float32(p[1]) if d > 1 else F0
    z = np.float32(p[2]) if d > 2 else F0
    w = np.float32(p[3]) if d > 3 else F0
    detail = max(min(np.float32(detail), DETAIL_MAX), F0)
    roughness = max(np.float32(roughness), F0)
    lacunarity = np.float32(lacunarity)
    fscale, amp, maxamp, total = F1, F1, F0, F0
    for _ in range(int(detail) + 1):
        total += _octave(d, x, y, z, w, fscale) * amp
        maxamp += amp
        amp *= roughness
        fscale *= lacunarity
    whole = F_HALF * total / maxamp + F_HALF
    rmd = detail - np.float32(math.floor(detail))
    if rmd == F0:
        return whole
    total2 = total + _octave(d, x, y, z, w, fscale) * amp
    with_next = F_HALF * total2 / (maxamp + amp) + F_HALF
    return whole * (F1 - rmd) + with_next * rmd
