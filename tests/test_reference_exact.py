"""The traversals equal brute force, for every dimension, feature, metric and grid.

One test per dimension x feature x metric x grid. Its queries come in batches; each
batch draws the other settings (stratified over the batches, so every range is covered:
Minkowski exponent 0.5-16, depth 1-4, split probability 0.1-0.9, with and without a
density gradient, every hash, Randomness 0 and 1 and between, Scale below and above 1,
seeds) and mixes the hard places into its queries (cell faces and corners at every
level, region boundaries, points just off a face, points a few float32 ulps off an integer
(tests/near_integers.py), |coordinates| up to 10^5 cells).
``make test`` runs a sample; ``make test-exhaustive`` (CELLULAR_EXHAUSTIVE=1) runs the
same tests with 10^5 queries each (CELLULAR_EXHAUSTIVE_QUERIES=N to size it) and
writes one result per case to tests/out/exhaustive/ for the README table.
"""
import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

import generator.kernels as kernels
import generator.metrics as metrics
import generator.reference as reference
from addon import vocabulary as vocab
from generator.oracle import brute_force, brute_force_feature
from generator.reference import Settings, query_points, sanitize, search
from generator.stats import random_queries
from generator.tables import tables
from tests.density_images import density_test_image
from tests.near_integers import near_integers

EXHAUSTIVE = os.environ.get("CELLULAR_EXHAUSTIVE") == "1"
QUERIES = int(os.environ.get("CELLULAR_EXHAUSTIVE_QUERIES", "100000")) if EXHAUSTIVE else 240
BATCHES = max(4, QUERIES // 5000)
RESULTS = Path(__file__).resolve().parent / "out" / "exhaustive"
HASH_CODES = [choice.code for choice in vocab.HASH.choices]
FEATURES = [choice.code for choice in vocab.FEATURE.choices]
METRICS = [choice.code for choice in vocab.DISTANCE.choices]
MINKOWSKI = metrics.MINKOWSKI
EUCLIDEAN_ONLY = [vocab.FEATURE.code(f) for f in vocab.EUCLIDEAN_ONLY_FEATURES]
# Distance to Edge and N-Sphere Radius are Euclidean whatever the metric: one case each.
DIMENSIONS = [c.code for c in vocab.DIMENSIONS.choices]
CASES = [(d, f, m, g) for d in DIMENSIONS for f in FEATURES for m in METRICS for g in (0, 1)
         if f not in EUCLIDEAN_ONLY or m == 0]


def _stratified(rng, batches: int) -> np.ndarray:
    """One value in [0, 1) per batch, one in each of `batches` equal strata, shuffled."""
    return (rng.permutation(batches) + rng.random(batches)) / batches


def batch_settings(case, batches: int, seed: int) -> list:
    """Settings per batch: the case's menus, the other settings drawn stratified."""
    d, feature, metric, grid = case
    rng = np.random.default_rng(seed)
    exponent = 0.5 * 32.0 ** _stratified(rng, batches)          # 0.5 .. 16, log-uniform
    exponent[:2] = (0.5, 16.0)                                   # the ends of the range
    split = 0.1 + 0.8 * _stratified(rng, batches)
    scale = 0.05 * 400.0 ** _stratified(rng, batches)            # 0.05 .. 20
    depth = 1 + rng.permutation(batches) % vocab.MAX_DEPTH
    out = []
    for b in range(batches):
        gradient = tuple(rng.uniform(-0.05, 0.05, 3)) if b % 2 else (0.0, 0.0, 0.0)
        randomness = (0.0, 1.0, rng.random())[min(b % 5, 2)]
        out.append(sanitize(Settings(
            dimensions=d, feature=feature, metric=metric, grid=grid,
            exponent=float(exponent[b]), max_depth=int(depth[b]),
            split_probability=float(split[b]), density_gradient=gradient,
            density_offset=float(rng.uniform(0.3, 1.0)) if b % 2 else 1.0,
            randomness=float(randomness), scale=float(scale[b]),
            smoothness=(0.0, 1.0, float(rng.random()))[b % 3],
            # rotated by the case: 4 batches still reach all 5 hashes over the cases
            hash=HASH_CODES[(b + seed) % len(HASH_CODES)], seed=int(rng.integers(-1000, 1000)))))
    return out


def hard_queries(rng, count: int, d: int, depth: int) -> np.ndarray:
    """Query points in cell units, float32 like the shader's, mixing the hard places."""
    q = rng.uniform(-40.0, 40.0, (count, d))
    kind = rng.integers(0, 7, count)
    step = 2.0 ** -rng.integers(0, depth + 1, count)[:, None]   # cell size of some level
    axis = rng.integers(0, d, count)
    rows = np.arange(count)
    snapped = np.round(q / step) * step
    face = kind == 1                                             # on a face of some level
    q[rows[face], axis[face]] = snapped[rows[face], axis[face]]
    q[kind == 2] = snapped[kind == 2]                            # on a corner
    near = kind == 3                                             # just off a face
    q[near] = np.round(q[near]) + rng.choice([-1e-5, 1e-5], (near.sum(), d))
    plane = kind == 4                                            # region boundaries
    frac = q[plane] - np.floor(q[plane])
    q[plane, 0] = np.floor(q[plane, 0]) + 0.5
    q[plane, 1:] = np.floor(q[plane, 1:]) + np.where(rng.random((plane.sum(), 1)) < 0.5,
                                                     frac[:, :1], 1.0 - frac[:, :1])
    huge = kind == 5                                             # far from the origin
    q[huge] = rng.uniform(-1e5, 1e5, (huge.sum(), d))
    q = q.astype(np.float32)
    ulps = kind == 6                      # a few float32 ulps off an integer (a renderer's)
    q[ulps] = near_integers(rng, int(ulps.sum()), d, -40, 40)
    return q.astype(np.float64)


# Blender's placement (Randomness x hash) at Randomness 0 puts points on cell corners,
# where a point and a box test compute the same distance with different float64 rounding:
# a point of a box pruned at equality may be one ulp nearer than the one kept, a tie.
TIE_ULPS = 1e-13


def wrong_queries(found, truth) -> np.ndarray:
    same = np.abs(found.best - truth) <= TIE_ULPS * np.maximum(np.abs(truth), 1e-300)
    return np.nonzero(~(same | (found.best == truth)).all(axis=1))[0]


# Smooth F1, Distance to Edge and N-Sphere Radius sum or compare in another order than
# the brute force: their outputs agree to this (float64, cell units).
FEATURE_TOLERANCE = 1e-9


def wrong_features(found: dict, truth: dict) -> tuple[np.ndarray, float]:
    """Queries whose second-pass outputs differ from brute force, and the worst distance
    error. A tie of F1 and F2 makes the nearest point ambiguous: N-Sphere Radius and the
    nearest point's outputs are then not compared."""
    bad = np.zeros(len(truth["tie"]), bool)
    for key in ("distance", "color", "point", "random", "radius"):
        diff = np.abs(found[key] - truth[key]).reshape(len(bad), -1).max(axis=1)
        bad |= ~(diff <= FEATURE_TOLERANCE * np.maximum(1.0, np.abs(truth[key]).reshape(
            len(bad), -1).max(axis=1)))
    bad &= ~truth["tie"]
    worst = float(np.abs(found["distance"] - truth["distance"])[bad].max()) if bad.any() else 0.0
    return np.nonzero(bad)[0], worst


def _check(s, q):
    """Both traversals equal brute force at q: (wrong count, worst distance error)."""
    truth = brute_force(q, s)[0]
    metric = metrics.Metric(s.metric, s.exponent)
    two_pass = s.feature in reference.TWO_PASS_FEATURES
    feature_truth = brute_force_feature(q, s) if two_pass else None
    wrong, worst, message = 0, 0.0, ""
    for traversal in (0, 1):
        found = search(q, dataclasses.replace(s, traversal=traversal))
        bad = wrong_queries(found, truth)
        if len(bad):
            error = np.abs(metric.distance(found.best[bad]) - metric.distance(truth[bad]))
            worst = max(worst, float(error.max()))
            wrong += len(bad)
            message = message or (f"traversal {traversal}, {s}: q={q[bad[0]].tolist()}: "
                                  f"{found.best[bad[0]]} != {truth[bad[0]]}")
        if two_pass:
            outputs = reference.two_pass(q, dataclasses.replace(s, traversal=traversal))
            bad, error = wrong_features(outputs, feature_truth)
            worst = max(worst, error)
            wrong += len(bad)
            if len(bad):
                i = bad[0]
                message = message or (
                    f"traversal {traversal}, {s}: q={q[i].tolist()}: "
                    + ", ".join(f"{k} {np.asarray(outputs[k][i]).tolist()} != "
                                f"{np.asarray(feature_truth[k][i]).tolist()}"
                                for k in ("distance", "color", "point", "random", "radius")))
    return wrong, worst, message


@pytest.mark.parametrize("case", CASES, ids=lambda c: "d{}-f{}-m{}-g{}".format(*c))
def test_traversals_equal_brute_force(case):
    start = time.process_time()
    case_seed = CASES.index(case)
    settings = batch_settings(case, BATCHES, seed=case_seed)
    wrong, worst, first = 0, 0.0, ""
    for b, s in enumerate(settings):
        count = QUERIES // BATCHES + (b < QUERIES % BATCHES)
        rng = np.random.default_rng((case_seed, b))
        w, e, message = _check(s, hard_queries(rng, count, s.dimensions, s.max_depth))
        wrong, worst, first = wrong + w, max(worst, e), first or message
    seconds = time.process_time() - start
    if EXHAUSTIVE:
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / "reference-d{}-f{}-m{}-g{}.json".format(*case)).write_text(json.dumps(
            {"kind": "reference", "d": case[0], "feature": case[1], "metric": case[2],
             "grid": case[3], "queries": QUERIES, "wrong": wrong, "worst": worst,
             "seconds": seconds}))
    assert wrong == 0, f"{wrong} of {2 * QUERIES} searches differ from brute force: {first}"


# The directed densities (Noise, Image) on the adaptive grid: one test per density x
# dimension, features and metrics rotated over the batches, the density's settings drawn.
DIRECTED = [vocab.DENSITY.code(c) for c in ("NOISE", "IMAGE")]
DENSITY_CASES = [(d, density) for d in DIMENSIONS for density in DIRECTED]


def density_settings(case, batches: int, seed: int, image: Path) -> list:
    d, density = case
    rng = np.random.default_rng((seed, 24))
    out = []
    for b, base in enumerate(batch_settings((d, FEATURES[0], METRICS[0], 1), batches, seed)):
        feature = FEATURES[b % len(FEATURES)]
        metric = 0 if feature in EUCLIDEAN_ONLY else METRICS[(b // 2) % len(METRICS)]
        out.append(sanitize(dataclasses.replace(
            base, feature=feature, metric=metric, density=density,
            noise_scale=float(0.3 * 60.0 ** rng.random()), noise_detail=float(rng.uniform(0, 4)),
            noise_roughness=float(rng.random()), noise_lacunarity=float(rng.uniform(1.5, 3.0)),
            noise_offset=float(rng.uniform(-0.3, 0.3)), noise_contrast=float(rng.uniform(1, 4)),
            density_image=str(image), image_interpolation=b % 2,
            image_scale=float(rng.uniform(0.01, 0.5)),
            image_offset=(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), 0.0))))
    return out


@pytest.mark.parametrize("case", DENSITY_CASES, ids=lambda c: "d{}-density{}".format(*c))
def test_directed_densities_equal_brute_force(case, tmp_path):
    """The split decision stays a function of the cell alone, so the traversal is exact
    whatever the density field; and the field does change the grid (else the test would
    prove nothing): the cells found differ from the Linear density's."""
    start = time.process_time()
    case_seed = 1000 + DENSITY_CASES.index(case)
    image = density_test_image(tmp_path / "mask.png")
    settings = density_settings(case, BATCHES, case_seed, image)
    wrong, worst, first, changed = 0, 0.0, "", 0
    for b, s in enumerate(settings):
        count = QUERIES // BATCHES + (b < QUERIES % BATCHES)
        rng = np.random.default_rng((case_seed, b))
        q = hard_queries(rng, count, s.dimensions, s.max_depth)
        w, e, message = _check(s, q)
        wrong, worst, first = wrong + w, max(worst, e), first or message
        linear = dataclasses.replace(s, density=vocab.DENSITY.code("LINEAR"))
        changed += int((search(q, s).best != search(q, linear).best).any(axis=1).sum())
    seconds = time.process_time() - start
    if EXHAUSTIVE:
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / "reference-d{}-density{}.json".format(*case)).write_text(json.dumps(
            {"kind": "reference", "d": case[0], "grid": 1, "density": case[1],
             "queries": QUERIES, "wrong": wrong, "worst": worst, "seconds": seconds}))
    assert wrong == 0, f"{wrong} of {2 * QUERIES} searches differ from brute force: {first}"
    assert changed > QUERIES // 20, f"the density changed only {changed} of {QUERIES} queries"


def test_every_offered_choice_has_cases():
    """No offered feature, metric or grid is left without a case (an empty list would
    pass silently); dimensions and hashes the reference does not have yet are listed."""
    assert {c[1] for c in CASES} == set(FEATURES)
    assert {c[2] for c in CASES} == set(METRICS) and {c[3] for c in CASES} == {0, 1}
    assert {c[1] for c in DENSITY_CASES} | {vocab.DENSITY.code("LINEAR")} == \
        {c.code for c in vocab.DENSITY.choices}
    assert DIMENSIONS and HASH_CODES
    missing = ({c.code for c in vocab.DIMENSIONS.choices} - set(DIMENSIONS),
               {c.code for c in vocab.HASH.choices} - set(HASH_CODES))
    print(f"not in the reference yet: dimensions {missing[0]}, hashes {missing[1]}")


def test_a_smooth_f1_that_counts_a_coarse_leaf_twice_is_caught(monkeypatch):
    """The brute force notices the adaptive grid's duplicate visits of a coarse leaf in
    the fixed-radius pass: a reference without the once-per-leaf rule (rings count every
    leaf) differs from it."""
    s = sanitize(Settings(dimensions=2, feature=reference.SMOOTH_F1, grid=1, max_depth=3,
                          split_probability=0.7, scale=1.0))
    q = query_points(*random_queries(400, 3), s)
    truth = brute_force_feature(q, s)
    assert len(wrong_features(reference.two_pass(q, s), truth)[0]) == 0
    doubled = reference.two_pass(q, s, count_coarse_leaves_once=False)
    assert len(wrong_features(doubled, truth)[0]) > 0


def test_the_draws_cover_every_range():
    """The stratified draws reach both ends of each range even in the sample."""
    drawn = [s for case in CASES for s in batch_settings(case, BATCHES, CASES.index(case))]
    assert {s.max_depth for s in drawn if s.grid} == set(range(1, vocab.MAX_DEPTH + 1))
    assert {s.hash for s in drawn} == set(HASH_CODES)
    assert {0.5, 16.0} <= {s.exponent for s in drawn}
    assert {0.0, 1.0} <= {s.randomness for s in drawn}
    assert min(s.scale for s in drawn) < 0.1 and max(s.scale for s in drawn) > 10
    splits = [s.split_probability for s in drawn]
    assert min(splits) < 0.2 and max(splits) > 0.8
    assert any(any(s.density_gradient) for s in drawn) and not all(any(s.density_gradient)
                                                                   for s in drawn)
    q = hard_queries(np.random.default_rng(0), 2000, 3, 4)
    assert np.abs(q).max() > 9e4
    assert (q * 16 == np.round(q * 16)).all(axis=1).sum() > 100  # corners of level-4 cells


def test_both_traversals_are_bit_identical():
    s = sanitize(Settings(dimensions=3, feature=3, grid=1))
    q = query_points(*random_queries(300, 5), s)
    a = search(q, s)
    b = search(q, dataclasses.replace(s, traversal=1))
    assert np.array_equal(a.best, b.best) and np.array_equal(a.cells, b.cells)
    assert a.visits.sum() < b.visits.sum()  # and the optimal order computes fewer points


def test_a_corrupted_order_is_caught(monkeypatch):
    """The comparison would fail if one table entry were wrong: move the first secondary
    neighbor of the canonical order to the end."""
    good = tables(2)
    order = good.optimal_orders.copy()
    row = list(order[0])
    first_secondary = next(n for n in row if not good.is_primary(n))
    row.remove(first_secondary)
    order[0] = row + [first_secondary]
    bad = dataclasses.replace(good, optimal_orders=order)
    monkeypatch.setattr(reference, "tables", lambda d: bad if d == 2 else tables(d))
    s = sanitize(Settings(dimensions=2, feature=1, scale=1.0))
    wrong, _, message = _check(s, query_points(*random_queries(2000, 3), s))
    assert wrong > 0 and "traversal 0" in message


def test_the_extension_search_is_what_makes_minkowski_exact():
    """With p = 0.5 the radius-2 neighborhood misses points (about 1% of 2D F4 queries)."""
    s = sanitize(Settings(dimensions=2, metric=3, exponent=0.5, feature=3, scale=1.0))
    q = query_points(*random_queries(2000, 9), s)
    truth = brute_force(q, s)[0]
    without = search(q, s, exact=False)
    assert (without.best != truth).any(axis=1).sum() > 0
    assert np.array_equal(search(q, s).best, truth)


def test_distance_to_edge_when_the_second_point_is_skipped():
    """Under a Blender hash Distance to Edge skips points within 0.01 of p1 (Blender's
    rule), so F2's bisector does not bound E: the brute force must search farther. Found by
    make test-exhaustive (3D, adaptive depth 4, Blender 4 hash, far from the origin): the
    oracle stopped at d1 + 2 e_2 and missed the nearest bisector the reference found."""
    s = sanitize(Settings(scale=0.13286860118978863, randomness=1.0, seed=483, dimensions=3,
                          feature=vocab.FEATURE.code("DISTANCE_TO_EDGE"),
                          grid=vocab.GRID.code("ADAPTIVE"), max_depth=4,
                          split_probability=0.8678886358040023,
                          hash=vocab.HASH.code("BLENDER_4")))
    q = np.array([[89029.4296875, 59016.5859375, -81456.265625]])
    f2 = dataclasses.replace(s, feature=vocab.FEATURE.code("F2"))
    _, cells, levels, _ = brute_force(q, f2)
    points = []
    for k in range(2):  # p1 and p2, in level-0 cell units
        x, point = np.zeros(kernels.MAX_D, np.int64), np.zeros(kernels.MAX_D)
        x[:3] = cells[0, k]
        kernels.feature_point(kernels.params(f2, 2), x, levels[0, k], point)
        points.append(point[:3])
    separation = float(np.sum((points[1] - points[0]) ** 2))
    assert separation <= reference.BLENDER_EDGE_SEPARATION, "the case no longer skips p2"
    truth = brute_force_feature(q, s)
    found = reference.two_pass(q, s)
    assert np.isclose(found["distance"][0], truth["distance"][0], rtol=1e-9, atol=1e-12), \
        (found["distance"][0], truth["distance"][0])


def test_the_reference_places_a_query_in_its_cell_as_the_shader_does():
    """In float32, x - floor(x) is 1.0 for -2^-25 < x < 0: the reference (and the oracle)
    search from where the shader puts such a query, in the cell floor(x) with its local
    coordinate kept below 1, at most a float32 ulp of 1 from x; elsewhere the float32
    difference is exact, and the query stays where it is."""
    rng = np.random.default_rng(12)
    q = np.concatenate([near_integers(rng, 4000, 4), rng.uniform(-50, 50, (4000, 4)).astype(np.float32)])
    q32 = q.astype(np.float32)
    rounds_to_one = (q32 - np.floor(q32)) == np.float32(1.0)
    assert rounds_to_one.any()  # the float32 fact the shader guards against
    placed = reference.located(q.astype(np.float64))
    cell, local = np.floor(placed), placed - np.floor(placed)
    assert np.array_equal(cell, np.floor(q32)) and (local >= 0).all() and (local < 1).all()
    assert np.array_equal(local[rounds_to_one], np.full(rounds_to_one.sum(), reference.LOCAL_MAX))
    assert np.abs(placed - q).max() <= 2.0 ** -24
    exact = q32 >= 0
    assert np.array_equal(placed[exact], q[exact].astype(np.float64))
