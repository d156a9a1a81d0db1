"""generator/perlin.py reproduces Cycles' Perlin noise under OSL.

1. OSL's built-in noise("snoise", ...) in 1D..4D, output by a Script node at the queries it
   sees, equals ``perlin.snoise`` bit for bit.
2. Blender's own Noise Texture node (fBM, Normalize on, Distortion 0), 1D..4D, a few
   settings, equals ``perlin.fbm`` at query * Scale (measured: bit for bit; asserted
   within FBM_TOLERANCE, float32 rounding).
Both come from ONE Cycles render of a bpy subprocess (tests/bpy_side/blender_noise.py),
under bpy 5.3 and, marker bpy45, 4.5.
3. Without bpy: properties of the model that need no Cycles.
"""
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from generator import perlin
from renders.bpy_process import run_bpy_function
from tests.probe.encoding import GROUPS, SELECTOR_OSL, decode, layout, query_image

# The Script node: the probe selector's output interface, each output a snoise of the
# query's coordinates in 1D..4D (argument orders vary so that every axis is exercised).
SNOISE_OSL = """#include "stdosl.h"
shader snoise_probe(vector Vector = 0, float W = 0,
    output float Distance = 0.0, output color Color = 0, output point Position = 0,
    output float OutW = 0.0, output float Radius = 0.0, output float Random = 0.0)
{
    Distance = noise("snoise", W);
    Random = noise("snoise", Vector[0], Vector[1]);
    OutW = noise("snoise", Vector);
    Radius = noise("snoise", Vector, W);
    Color = color(noise("snoise", Vector[2]), noise("snoise", Vector[2], W),
                  noise("snoise", point(Vector[1], Vector[2], W)));
    Position = point(noise("snoise", point(W, Vector[0], Vector[1]), Vector[2]),
                     noise("snoise", Vector[1]), noise("snoise", W, Vector[0]));
}
"""

FBM_TOLERANCE = 1e-6
# The Noise Texture settings: (Scale, Detail, Roughness, Lacunarity), in each of 1D..4D.
NOISE_SETTINGS = ((5.0, 2.0, 0.6, 2.1), (1.7, 2.5, 0.6, 2.0), (5.0, 0.0, 0.5, 2.0),
                  (5.0, 17.0, 1.3, 1.9))  # the last: the shader clamps Detail to 15


def noise_cases() -> list:
    return [{"dimensions": f"{d}D", "d": d,
             "inputs": {"Scale": s, "Detail": det, "Roughness": r, "Lacunarity": lac,
                        "Distortion": 0.0}}
            for d in (1, 2, 3, 4) for (s, det, r, lac) in NOISE_SETTINGS]


def queries(n: int = 400) -> np.ndarray:
    """Integers, halves, random floats, negative, large (to 1e5) and beyond 1e6: x, y, z, w."""
    rng = np.random.default_rng(7)
    q = rng.uniform(-50.0, 50.0, (n, 4))
    q[: n // 4] = np.floor(q[: n // 4])                                  # lattice points
    q[n // 4: 3 * n // 8] = rng.uniform(-1e5, 1e5, (n // 8, 4))          # large
    q[3 * n // 8: n // 2] = np.floor(q[3 * n // 8: n // 2]) * 100003.0 + 0.25  # beyond 1e6
    q[n // 2: 5 * n // 8] = np.round(q[n // 2: 5 * n // 8] * 2.0) / 2.0  # halves
    q[:10] = [[0, 0, 0, 0], [1, 1, 1, 1], [-1, -1, -1, -1], [0.5, -0.5, 1.5, -2.5],
              [1e-3, -1e-3, 1e-7, -1e-7], [99999.5, -99999.5, 100000.25, 1e6 - 0.5],
              [1e6, -1e6, 2e6 + 0.5, 5e6], [2 ** 22 + 0.5, -2 ** 21 - 0.25, 7.75, 1e7],
              [-0.999, 0.999, -1e5, 1e5], [3.3, -4.4, 5.5, -6.6]]
    return q.astype(np.float32)


def render_noise(cases: list, q: np.ndarray, timeout: float = 600) -> tuple:
    """One render: the snoise Script node (combination 0) and each Noise Texture case."""
    combos = [{"script": True}] + cases
    lay = layout(len(combos), len(q))
    # the only face attribute read: which selector group a quad shows
    groups = [float(group) for _ in combos for group in range(len(GROUPS))]
    with tempfile.TemporaryDirectory(prefix="blender-noise-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", query_image(q, len(combos), lay))
        (job / "job.json").write_text(json.dumps({
            "layout": lay, "faces": {"cn_group": groups}, "cases": combos,
            "selector": SELECTOR_OSL, "script": SNOISE_OSL}))
        info = run_bpy_function("tests.bpy_side.blender_noise:render", job_dir=str(job),
                                timeout=timeout)
        pixels = np.load(job / "render.npy")
    return tuple(info["version"]), decode(pixels, len(combos), len(q), lay)


@pytest.fixture(scope="module")
def rendered():
    start = time.perf_counter()
    q = queries()
    version, values = render_noise(noise_cases(), q)
    print(f"Blender {version}: Noise Texture + snoise render {time.perf_counter() - start:.1f} s")
    return version, q, values


def _snoise_expected(seen) -> dict:
    """Ours for each Script output, at the query components the node saw."""
    x, y, z = (seen["Vector"][:, k] for k in range(3))
    w = seen["W"]

    def s(*args):
        return np.array([perlin.snoise(len(a), np.array(a + (0.0,) * (4 - len(a)), np.float32))
                         for a in zip(*args)], dtype=np.float32)

    return {"Distance": s(w), "Random": s(x, y), "OutW": s(x, y, z), "Radius": s(x, y, z, w),
            "Color": np.stack([s(z), s(z, w), s(y, z, w)], axis=1),
            "Position": np.stack([s(w, x, y, z), s(y), s(w, x)], axis=1)}


@pytest.mark.bpy45
@pytest.mark.slow
def test_osl_snoise_is_reproduced(rendered):
    version, q, values = rendered
    seen = values[0]
    assert np.array_equal(seen["Vector"], q[:, :3]) and np.array_equal(seen["W"], q[:, 3])
    worst, unequal = {}, {}
    for name, ours in _snoise_expected(seen).items():
        theirs = np.asarray(seen[name], dtype=np.float32)
        worst[name] = float(np.max(np.abs(ours.astype(np.float64) - theirs)))
        # + 0 makes -0 into 0: the render shows 0 where ours is -0 (at some lattice
        # points); the film adds each sample to a zeroed pixel, and 0 + -0 = 0
        unequal[name] = int(np.count_nonzero((ours + np.float32(0.0)).view(np.uint32)
                                             != theirs.view(np.uint32)))
        print(f"Blender {version} snoise {name}: max |error| {worst[name]:.3g}, "
              f"{unequal[name]} of {theirs.size} values not bit-equal")
    assert max(worst.values()) == 0.0 and not any(unequal.values()), (worst, unequal)
    # the values are not trivially equal (e.g. all 0): 4D snoise spreads over [-1, 1]
    assert seen["Radius"].std() > 0.1 and np.ptp(seen["Radius"]) > 0.8


@pytest.mark.bpy45
@pytest.mark.slow
def test_noise_texture_node_is_reproduced(rendered):
    version, q, values = rendered
    failures = []
    for case, seen in zip(noise_cases(), values[1:]):
        d, inputs = case["d"], case["inputs"]
        scale = np.float32(inputs["Scale"])
        p = np.concatenate([seen["Vector"], seen["W"][:, None]], axis=1).astype(np.float32)
        # the node scales the vector and W by Scale (float32); 1D noise is of W alone
        p = p[:, [3, 0, 1, 2]] * scale if d == 1 else p * scale
        ours = np.array([perlin.fbm(d, row, inputs["Detail"], inputs["Roughness"],
                                    inputs["Lacunarity"]) for row in p])
        theirs = seen["Distance"].astype(np.float64)
        error = float(np.max(np.abs(ours - theirs)))
        print(f"Blender {version} Noise {d}D {inputs}: max |error| {error:.3g}, "
              f"{np.count_nonzero(ours != theirs)} of {len(theirs)} not equal, "
              f"Fac in [{theirs.min():.3f}, {theirs.max():.3f}]")
        # Measured: bit for bit in 5.3 and 4.5. The bound allows float32 rounding of a
        # differently ordered or FMA-contracted build (a few ulps of Fac in [0, 1], ulp
        # 6e-8 at 0.5, over at most 16 octaves); a wrong octave, weight, clamp or Scale
        # moves Fac by 1e-3 or more.
        if error > FBM_TOLERANCE:
            failures.append(f"{d}D {inputs}: {error:.3g}")
        if np.ptp(theirs) < 0.2:  # a constant (e.g. unconnected) node would pass otherwise
            failures.append(f"{d}D {inputs}: Fac spread only {np.ptp(theirs):.3g}")
    assert not failures, failures


# ---------------------------------------------------------------- without bpy ----------

def _rows(rng, n, low=-20.0, high=20.0):
    return rng.uniform(low, high, (n, 4)).astype(np.float32)


def test_snoise_is_zero_on_the_lattice():
    rng = np.random.default_rng(1)
    for row in np.floor(_rows(rng, 200, -1e4, 1e4)):
        for d in (1, 2, 3, 4):
            assert perlin.snoise(d, row) == 0.0


def test_fbm_detail_0_is_half_snoise_plus_half():
    rng = np.random.default_rng(2)
    for row in _rows(rng, 200):
        for d in (1, 2, 3, 4):
            s = np.float32(perlin.safe_snoise(d, row))
            want = np.float32(np.float32(0.5) * s / np.float32(1.0) + np.float32(0.5))
            assert np.float32(perlin.fbm(d, row, 0.0, 0.6, 2.0)) == want


def test_fbm_clamps_detail_and_roughness():
    row = np.array([1.3, -2.7, 0.4, 5.1], np.float32)
    for d in (1, 2, 3, 4):
        assert perlin.fbm(d, row, 40.0, 0.5, 2.0) == perlin.fbm(d, row, 15.0, 0.5, 2.0)
        assert perlin.fbm(d, row, -3.0, 0.5, 2.0) == perlin.fbm(d, row, 0.0, 0.5, 2.0)
        assert perlin.fbm(d, row, 3.0, -1.0, 2.0) == perlin.fbm(d, row, 3.0, 0.0, 2.0)


def test_snoise_is_continuous_and_bounded():
    """Small steps change the value a little (the gradient is at most a few units per
    cell), across cell borders too, and |snoise| stays within 1."""
    rng = np.random.default_rng(3)
    step = np.float32(1e-3)
    for row in np.concatenate([_rows(rng, 100), np.floor(_rows(rng, 50)) - step / 2]):
        for d in (1, 2, 3, 4):
            here = perlin.snoise(d, row)
            assert abs(here) <= 1.0
            for axis in range(d):
                moved = row.copy()
                moved[axis] += step
                assert abs(perlin.snoise(d, moved) - here) < 20 * step


def test_safe_snoise_repeats_every_100000():
    rng = np.random.default_rng(4)
    for row in np.round(_rows(rng, 100, 0.0, 1000.0) * 4) / 4:  # exact after + 1e5
        shifted = (row + np.float32(100000.0)).astype(np.float32)
        for d in (1, 2, 3, 4):
            assert perlin.safe_snoise(d, shifted) == perlin.safe_snoise(d, row)
