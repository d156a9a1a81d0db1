"""The OSL shader, rendered by Cycles, agrees with generator.reference (issue 3, item 3).

Every combination dimension x feature x metric x grid x traversal (240), plus the MCG
and permutation-table hashes on subsets, is rendered in ONE image (see tests/probe/) at a few hundred random
queries; the exhaustive run renders >= 10,000 queries per combination. The reference is
evaluated at the Vector and W read back from the render, so float rounding of the query
positions cannot cause a disagreement. The render takes ~20 s (one JIT); the reference
~210 s on a cold cache (2 processes), so its results are cached under tests/out/,
keyed by the reference's sources (tests/probe/cache.py: REFERENCE_CACHE).
"""
from __future__ import annotations

import dataclasses
import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import generator.reference  # noqa: F401 (a broken reference fails this suite, never skips it)
from renders.bpy_process import REPO
from tests.near_integers import near_integers
from tests.probe.cache import compare_all
from tests.probe.compare import compare
from tests.probe.encoding import settings_of
from tests.probe.runner import SHADER_PATH, probe

EXHAUSTIVE = os.environ.get("CELLULAR_EXHAUSTIVE") == "1"
SAMPLE_QUERIES = 200
EXHAUSTIVE_QUERIES = 10_000
# the hard places (faces, corners, large coordinates): the same tests, more queries
HARD_QUERIES = EXHAUSTIVE_QUERIES if EXHAUSTIVE else SAMPLE_QUERIES
RESULTS = Path(__file__).resolve().parent / "out" / "exhaustive"
EXHAUSTIVE_BATCH = 24          # combinations per render in the exhaustive run
# Queries whose chosen point differs from the reference's but is equally close (see
# tests/probe/compare.py: tie_queries) are accepted, up to this fraction of all queries.
MAX_TIE_FRACTION = 1e-3


def fractal_combinations() -> list:
    """Octaves (Detail with a fractional last octave, Roughness, Lacunarity, Normalize)
    for every feature, dimension and grid, a few metrics; Detail 0 with Roughness 0.5
    and Detail 3 with Roughness 0 take Blender's single-octave rule."""
    from addon import vocabulary as vocab
    combos = []
    for i, (dim, feature) in enumerate(itertools.product(
            [c.code for c in vocab.DIMENSIONS.choices], [c.code for c in vocab.FEATURE.choices])):
        combos.append({"Dimensions": dim, "Feature": feature, "Grid": i % 2,
                       "Metric": (i // 2) % 4, "Exponent": 1.5, "Detail": (2.5, 1.0, 3.7)[i % 3],
                       "Roughness": (0.6, 0.8, 0.4)[i % 3], "Lacunarity": (2.2, 1.7, 3.0)[i % 3],
                       "Normalize": i % 2, "Smoothness": 0.8, "Seed": i % 5})
    combos.append({"Dimensions": 3, "Feature": 0, "Detail": 3.0, "Roughness": 0.0})
    # Smoothness 0 is F1, under a Blender hash too (its replay divides by the smoothness)
    combos += [{"Dimensions": d, "Feature": 5, "Smoothness": 0.0, "Hash": h}
               for d in (1, 3) for h in (0, vocab.HASH.code("BLENDER_5"))]
    combos.append({"Dimensions": 2, "Feature": 6, "Detail": 0.0, "Normalize": 1})
    return combos


def combinations() -> list:
    """Every dimension x feature x metric x grid x traversal (Distance to Edge and N-Sphere
    Radius: Euclidean only), then MCG on a subset and PERMUTATION on a smaller one, then
    the octaves and the Blender hashes.

    Seeds and Minkowski exponents vary between settings (the same for both traversals).
    Exponent 0.5 (the default) is left to the MCG subset (its Minkowski cases), the
    uniform grid's rings-only search in 3D and 4D and the bad-input cases."""
    from addon import vocabulary as vocab
    combos = []
    dims = [c.code for c in vocab.DIMENSIONS.choices]
    euclidean_only = [vocab.FEATURE.code(f) for f in vocab.EUCLIDEAN_ONLY_FEATURES]
    for i, (dim, feature, metric, grid) in enumerate(itertools.product(
            dims, [c.code for c in vocab.FEATURE.choices], range(4), (0, 1))):
        if feature in euclidean_only and metric:
            continue
        for traversal in (0, 1):
            combos.append({"Dimensions": dim, "Feature": feature, "Metric": metric,
                           "Grid": grid, "Traversal": traversal, "Seed": i % 7,
                           "Exponent": (1.5, 3.0, 0.8)[i % 3],
                           "Smoothness": (1.0, 0.3, 0.7)[i % 3]})
    for dim, feature in itertools.product((2, 3, 4), range(5)):
        combos.append({"Dimensions": dim, "Feature": feature, "Metric": (dim + feature) % 4,
                       "Grid": (dim + feature) % 2, "Hash": vocab.HASH.code("MCG"), "Seed": 3})
    for dim, feature in itertools.product((2, 3, 4), (0, 1, 4)):
        combos.append({"Dimensions": dim, "Feature": feature, "Metric": (dim + feature + 1) % 4,
                       "Grid": (dim + feature + 1) % 2, "Exponent": 1.5,
                       "Hash": vocab.HASH.code("PERMUTATION"), "Seed": dim + feature})
    # Minkowski below 1 on the uniform grid, 2D-4D: one block out to the ring limit, axis
    # by axis (generator/metrics.py: star_walk), also with every point on its cell's centre
    # (ties)
    for dim, feature in itertools.product((2, 3, 4), (0, 3)):
        combos.append({"Dimensions": dim, "Feature": feature, "Metric": 3, "Exponent": 0.5,
                       "Grid": 0, "Seed": dim + feature})
    for dim in (2, 3):
        combos.append({"Dimensions": dim, "Feature": 1, "Metric": 3, "Exponent": 0.6,
                       "Grid": 0, "Randomness": 0.0})
    # Manhattan on the uniform grid visits the 3^d window in a fixed order, own cell first
    # (generator/metrics.py: window_walk): every point on its cell's centre, where the
    # order decides the ties
    for dim in (2, 4):
        combos.append({"Dimensions": dim, "Feature": 1, "Metric": 1, "Grid": 0,
                       "Randomness": 0.0, "Seed": 20 + dim})
    for dim, feature, hash_name in itertools.product(
            dims, [c.code for c in vocab.FEATURE.choices], ("BLENDER_5", "BLENDER_4")):
        combos.append({"Dimensions": dim, "Feature": feature, "Hash": vocab.HASH.code(hash_name),
                       "Metric": (dim + feature) % 4, "Exponent": 1.5, "Seed": 0})
    return combos + fractal_combinations()


def random_queries(n: int, seed: int = 0) -> np.ndarray:
    """Vector in [-2, 2]^3 (10 cells across at Scale 5) and W in [-2, 2]."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-2.0, 2.0, size=(n, 4)).astype(np.float32)


def assert_all_agree(result, record: str = "", max_tie_fraction=MAX_TIE_FRACTION) -> None:
    """Each combination of a probe result agrees with the reference. In the exhaustive
    run, ``record`` names the result file (queries, wrong, worst error, time)."""
    failures, ties, total, wrong, worst = [], 0, 0, 0, 0.0
    for combo, comparison in zip(result.combinations, compare_all(result)):
        ties += int(comparison.ties.sum())
        total += len(comparison.ties)
        wrong += int(comparison.failing.sum())
        with np.errstate(invalid="ignore"):
            error = np.abs(comparison.values["Distance"] - comparison.reference["Distance"])
        worst = max(worst, float(np.nanmax(np.where(comparison.ties, 0.0, error))))
        if comparison.failing.any():
            counts = {k: int(m.sum()) for k, m in comparison.bad.items() if m.any()}
            failures.append(f"{combo}: {counts} of {len(comparison.ties)}\n"
                            + comparison.example(2))
    if EXHAUSTIVE and record:
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / f"osl-{record}.json").write_text(json.dumps(
            {"kind": "osl", "name": record, "queries": total, "wrong": wrong, "worst": worst,
             "ties": ties, "seconds": result.seconds}))
    assert not failures, (f"{len(failures)} of {len(result.combinations)} combinations "
                          "disagree:\n" + "\n".join(failures[:10]))
    assert ties <= max_tie_fraction * total, f"{ties} of {total} queries are ties"


@pytest.fixture(scope="module")
def sample():
    return probe(combinations(), random_queries(SAMPLE_QUERIES))


@pytest.mark.slow
def test_every_combination_agrees_with_reference(sample):
    print(f"probe: {len(sample.combinations)} combinations x {SAMPLE_QUERIES} queries in "
          f"{sample.seconds:.1f} s (render {sample.render_seconds:.1f} s)")
    assert_all_agree(sample)


@pytest.mark.slow
def test_both_traversals_give_the_same_results(sample):
    by_settings = {}
    for combo, values in zip(sample.combinations, sample.values):
        key = tuple(sorted((k, v) for k, v in combo.items() if k != "Traversal"))
        by_settings.setdefault(key, []).append(values)
    failures, pairs = [], 0
    for key, runs in by_settings.items():
        if len(runs) != 2:
            continue
        pairs += 1
        comparison = compare(runs[1], dict(key), ref=runs[0])
        if comparison.failing.any():
            failures.append(comparison.example(1))
    assert pairs == sum(1 for c in sample.combinations if c.get("Traversal") == 1) > 0
    assert not failures, "Worley's traversal differs from the optimal one:\n" + "\n".join(failures)


@pytest.mark.slow
@pytest.mark.parametrize("feature,change", [
    (0, {"Seed": 1}), (0, {"Feature": 1}), (0, {"Metric": 2}), (0, {"Randomness": 0.999}),
    (5, {"Smoothness": 0.9}), (6, {"Feature": 0}), (6, {"Randomness": 0.999}),
    (7, {"Seed": 1}), (7, {"Randomness": 0.999})])
def test_the_comparison_detects_other_settings(sample, feature, change):
    """Compare renders with the reference of slightly different settings: must fail."""
    checked = 0
    for combo, values in zip(sample.combinations, sample.values):
        if (combo["Dimensions"] != 3 or combo.get("Feature", 0) != feature
                or combo.get("Metric") != 0 or "Detail" in combo or "Hash" in combo):
            continue
        other = {**settings_of(combo), **change}
        comparison = compare(values, other)
        assert comparison.failing.mean() > 0.5, (
            f"rendered {combo} but compared with {change}: only "
            f"{int(comparison.failing.sum())} queries reported different")
        checked += 1
    assert checked > 0


@pytest.mark.bpy45
@pytest.mark.slow
def test_constant_settings_agree_with_reference():
    """Settings typed into the node (constant-folded, as a user has them) agree too, the
    second-pass features and octaves included."""
    combos = [c for c in combinations() if c.get("Metric", 0) == c.get("Feature", 0) % 4
              and c.get("Traversal", 0) == 0][:12]
    combos += [c for c in combinations() if c.get("Feature", 0) >= 5 and c.get("Metric") == 0
               and c.get("Grid") == 1 and c.get("Traversal", 0) == 0][:3]
    combos += [c for c in fractal_combinations() if c["Dimensions"] == 3][:3]
    assert_all_agree(probe(combos, random_queries(100, seed=1), constant_settings=True))


@pytest.mark.exhaustive
@pytest.mark.skipif(os.environ.get("CELLULAR_EXHAUSTIVE") != "1",
                    reason="set CELLULAR_EXHAUSTIVE=1 (make test-exhaustive)")
@pytest.mark.parametrize("batch", range(0, len(combinations()), EXHAUSTIVE_BATCH))
def test_exhaustive_agreement(batch):
    combos = combinations()[batch:batch + EXHAUSTIVE_BATCH]
    result = probe(combos, random_queries(EXHAUSTIVE_QUERIES, seed=100 + batch))
    print(f"{len(combos)} combinations x {EXHAUSTIVE_QUERIES} in {result.seconds:.1f} s")
    assert_all_agree(result, record=f"batch-{batch:03d}")


# make test-exhaustive's one disagreement (batch 528): the 4th point of octave 3 at a
# near-tie of F3 and F4 (1.16e-4 apart). The probe had passed Lacunarity 2.2 as 2.2000003
# (the Attribute node's Fac averages three float32 copies of it), which moves that
# octave's coordinates by up to 3e-5 cells and brings F3 and F4 within 3e-5 of each other
# the other way round; the settings now reach the node exactly.
OCTAVE_NEAR_TIE = {"Dimensions": 4, "Feature": 3, "Grid": 1, "Metric": 1, "Exponent": 1.5,
                   "Detail": 2.5, "Roughness": 0.6, "Lacunarity": 2.2, "Normalize": 1,
                   "Smoothness": 0.8, "Seed": 2}
OCTAVE_NEAR_TIE_QUERY = [[-1.5093193, -0.8117281, -0.5606122, 1.9879568]]


def test_the_octave_near_tie_case_is_a_case_of_the_suite():
    assert OCTAVE_NEAR_TIE in fractal_combinations()


@pytest.mark.slow
def test_octave_near_tie_agrees_with_reference():
    """The case: its feature points agree with the reference's (the margin of that
    octave, 1.16e-4, is no tie: no other point is accepted). Its query 4 times: a
    1-query, 1-combination probe (a 3 x 2 image) reads its pixels misplaced."""
    queries = np.repeat(np.array(OCTAVE_NEAR_TIE_QUERY, np.float32), 4, axis=0)
    result = probe([OCTAVE_NEAR_TIE], queries)
    (comparison,) = compare_all(result, workers=1)
    assert np.array_equal(comparison.values["Vector"], queries[:, :3])
    assert (comparison.reference["TieMargin"] > 1e-4).all()
    assert_all_agree(result, max_tie_fraction=0.0)


def hard_combinations() -> list:
    """Randomness 0 and 1, Scale below 1 and a power of two, every dimension and grid."""
    return [{"Dimensions": d, "Grid": g, "Feature": f, "Metric": m, "Randomness": r,
             "Scale": scale, "MaxDepth": 3, "Seed": 11}
            for d in (2, 3, 4) for g in (0, 1) for r in (0.0, 1.0) for scale in (0.5, 4.0)
            for f, m in ((0, 0), (3, (d + g) % 4), (5 + (d + g) % 3, 0))]


def on_faces_and_corners(n: int, seed: int) -> np.ndarray:
    """Vector and W on faces and corners of cells of every level (at Scale 0.5 and 4, a
    multiple of 1/64 is a face of a level-4 cell), exact in float32."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2.0, 2.0, size=(n, 4))
    corner = rng.random(n) < 0.5
    axis = rng.integers(0, 4, n)
    snapped = np.round(q * 64.0) / 64.0
    q[corner] = snapped[corner]
    rows = np.nonzero(~corner)[0]
    q[rows, axis[rows]] = snapped[rows, axis[rows]]
    return q.astype(np.float32)


LARGE_COORDINATES = 1e5  # cells


def far_from_the_origin(n: int, seed: int) -> np.ndarray:
    """Vector and W at up to 10^5 cells from the origin (Scale 5), in float32."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-LARGE_COORDINATES / 5, LARGE_COORDINATES / 5, (n, 4)).astype(np.float32)


def far_combinations() -> list:
    return [{"Dimensions": d, "Grid": g, "Feature": f, "Metric": m, "Seed": 5}
            for d in (2, 3, 4) for g in (0, 1) for f, m in ((0, 0), (1, 1), (3, 2), (4, 0),
                                                             (5 + (d + g) % 3, 0))]


def off_integers(n: int, seed: int, scale: float) -> np.ndarray:
    """Vector and W whose cell coordinates (times ``scale``, a power of two) are a few
    float32 ulps off an integer, on one axis or all (tests/near_integers.py)."""
    return near_integers(np.random.default_rng(seed), n, 4) / np.float32(scale)


@pytest.fixture(scope="module")
def hard_places():
    """One render: the hard combinations on faces and corners, then the far queries,
    then the hard combinations a few ulps off the integers."""
    near, far = hard_combinations(), far_combinations()
    queries = np.concatenate([
        np.broadcast_to(on_faces_and_corners(HARD_QUERIES, seed=21), (len(near), HARD_QUERIES, 4)),
        np.broadcast_to(far_from_the_origin(HARD_QUERIES, seed=22), (len(far), HARD_QUERIES, 4)),
        np.stack([off_integers(HARD_QUERIES, 23, c["Scale"]) for c in near])])
    result = probe(near + far + near, queries)

    def part(rows: slice):
        return dataclasses.replace(result, combinations=result.combinations[rows],
                                   values=result.values[rows])
    return (part(slice(0, len(near))), part(slice(len(near), len(near) + len(far))),
            part(slice(len(near) + len(far), None)))


@pytest.mark.slow
def test_the_fractal_comparison_detects_other_octaves(sample):
    """The octave combinations notice a changed Detail, Roughness or Lacunarity."""
    checked = 0
    for combo, values in zip(sample.combinations, sample.values):
        if ("Detail" not in combo or combo["Detail"] < 1.5 or combo.get("Feature") == 7
                or combo.get("Roughness") == 0.0):  # Roughness 0: one octave (Blender's rule)
            continue
        for change in ({"Detail": combo["Detail"] - 0.3}, {"Roughness": 0.5},
                       {"Lacunarity": 2.0}):
            comparison = compare(values, {**settings_of(combo), **change})
            assert comparison.failing.mean() > 0.3, (combo, change)
        checked += 1
    assert checked >= 4


@pytest.mark.slow
def test_faces_corners_and_extreme_randomness_agree_with_reference(hard_places):
    """Equal distances are common there (Randomness 0: cell centres), so any of the
    equally near points is accepted (a tie); the distance itself must agree."""
    assert_all_agree(hard_places[0], record="faces-corners", max_tie_fraction=1.0)


@pytest.mark.slow
def test_queries_a_few_ulps_off_an_integer_agree_with_reference(hard_places):
    """Where x - floor(x) rounds to 1 in float32 (-2^-25 < x < 0, a renderer's coordinate
    of a flat object through the origin) and around every other integer."""
    assert_all_agree(hard_places[2], record="off-integers", max_tie_fraction=1.0)


@pytest.mark.slow
def test_distances_stay_exact_at_1e5_cells(hard_places):
    """At 10^5 cells a float32 coordinate has a step of 0.008 cells: the shader is exact
    to 1e-4 there only if it computes distances relative to the cell, not the origin."""
    assert_all_agree(hard_places[1], record="large-coordinates")


def _uniform_variants():
    from addon import shader_variants
    return shader_variants.UNIFORM


@pytest.mark.slow
@pytest.mark.parametrize("variant", _uniform_variants(), ids=lambda v: v.file)
def test_uniform_variant_agrees_with_reference_wherever_a_node_runs_it(variant):
    """A uniform variant has no exactness rings (shader_variants.rings_unneeded): every
    combination of this suite that a node would run with it, at random queries, on faces
    and corners of cells and at 10^5 cells from the origin, against the reference."""
    from addon.shader_variants import variant_for_parameters
    combos = [c for c in combinations() + hard_combinations() + far_combinations()
              if variant_for_parameters(c) == variant]
    assert len(combos) >= 10
    queries = np.concatenate([random_queries(HARD_QUERIES, seed=31),
                              on_faces_and_corners(HARD_QUERIES, seed=32),
                              far_from_the_origin(HARD_QUERIES, seed=33),
                              off_integers(HARD_QUERIES, seed=34, scale=4.0)])
    result = probe(combos, queries, shader_path=REPO / "osl" / variant.file)
    # Randomness 0 on faces and corners: equally near points (ties) are common there
    assert_all_agree(result, record=f"uniform-{variant.dimensions[0]}d", max_tie_fraction=1.0)


def test_a_broken_reference_fails_this_suite_instead_of_skipping():
    """If generator.reference cannot be imported, importing this module must fail
    (an error pytest reports), not skip: a skip would hide a broken reference."""
    code = "\n".join([  # run from the repository: `python -c` imports from there
        "import importlib, sys",
        "sys.modules['generator.reference'] = None  # importing it raises ImportError",
        "import pytest",
        "try:",
        f"    importlib.import_module('tests.{Path(__file__).stem}')",
        "except ImportError:",
        "    print('fails')",
        "except pytest.skip.Exception:",
        "    print('skips')",
        "else:",
        "    print('imports')"])
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, cwd=REPO)
    assert run.stdout.strip() == "fails", run.stdout + run.stderr


# ---- the directed densities (Noise, Image) of the adaptive grid

def density_combinations(image: str) -> list:
    """The Noise density in 1D-4D, the Image density (both interpolations) in 1D-4D, on
    the adaptive grid: F1, F2 and Smooth F1, settings that split often (Split Probability
    0.9, Noise Contrast 3) so the density decides many cells."""
    from addon import vocabulary as vocab
    adaptive, combos = vocab.GRID.code("ADAPTIVE"), []
    for dim in (1, 2, 3, 4):
        for k, feature in enumerate((0, 1, 5)):
            combos.append({"Dimensions": dim, "Feature": feature, "Grid": adaptive,
                           "MaxDepth": 2 + k % 2, "SplitProbability": 0.9,
                           "Density": vocab.DENSITY.code("NOISE"), "NoiseScale": 1.3 + k,
                           "NoiseDetail": (0.0, 2.0, 1.5)[k], "NoiseRoughness": 0.6,
                           "NoiseLacunarity": 2.1, "NoiseOffset": -0.1 * k,
                           "NoiseContrast": 3.0, "DensityImage": image, "Seed": k})
        for closest in (0, 1):
            combos.append({"Dimensions": dim, "Feature": closest, "Grid": adaptive,
                           "MaxDepth": 3, "SplitProbability": 0.9,
                           "Density": vocab.DENSITY.code("IMAGE"), "DensityImage": image,
                           "ImageInterpolation": closest, "ImageScale": 0.23,
                           "ImageOffset": [0.45, 0.52, 0.0], "Seed": 3})
    return combos


@pytest.fixture(scope="module")
def density_sample(tmp_path_factory):
    from tests.density_images import density_test_image
    image = density_test_image(tmp_path_factory.mktemp("density") / "mask.png")
    return probe(density_combinations(str(image)), random_queries(HARD_QUERIES, seed=41))


@pytest.mark.slow
def test_noise_and_image_densities_agree_with_reference(density_sample):
    assert_all_agree(density_sample, record="density")


@pytest.mark.slow
@pytest.mark.parametrize("change", [{"Density": 0}, {"NoiseScale": 1.6}, {"NoiseDetail": 1.0},
                                    {"ImageInterpolation": "the other"},
                                    {"ImageOffset": [0.5, 0.52, 0.0]},
                                    {"DensityImage": "/nonexistent.png"}])
def test_the_comparison_detects_another_density(density_sample, change):
    """The reference of other density settings disagrees with the render: the density
    field reaches the pattern (else the agreement above would prove nothing)."""
    name = next(iter(change))
    image_setting = name in ("ImageInterpolation", "ImageOffset", "DensityImage")
    failing = []
    for combo, values in zip(density_sample.combinations, density_sample.values):
        if (combo["Density"] == 2) != image_setting or combo["Dimensions"] < 2:
            continue
        if name == "NoiseDetail" and combo["NoiseDetail"] == 1.0:
            continue
        other = {name: 1 - combo[name]} if name == "ImageInterpolation" else change
        failing.append(compare(values, {**settings_of(combo), **other}).failing.mean())
    assert failing and min(failing) > 0.02, failing
