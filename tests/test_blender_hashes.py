"""The Blender hashes give Blender's own pattern (docs/blender_pattern.md).

1. OSL's ``hashnoise`` (what BLENDER_4 and every 1D Blender hash are built on) is
   reproduced bit for bit by the reference (generator/kernels.py, Bob Jenkins' lookup3):
   a Script node returning hashnoise of the queries it sees, rendered by the probe.
2. Blender's own Voronoi Texture node, rendered at the same queries, equals the reference
   under the Blender hash of the running version (BLENDER_5 in bpy 5.x, BLENDER_4 in 4.5,
   marker bpy45): where Blender's 3^d search finds the nearest point (its Distance equals
   ours) the Color is equal bit for bit and Position / W to float rounding; Blender's
   Distance is never below ours (ours is exact); Smooth F1 (Blender's fold, replayed) equals
   it everywhere.
3. Seed 0 is Blender's pattern; other seeds translate the key by whole cells.
"""
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from addon import vocabulary as vocab
from generator import emit_osl, kernels
from generator.reference import Settings, evaluate
from renders.bpy_process import run_bpy_function
from tests.probe.encoding import SELECTOR_OSL, decode, face_attributes, layout, query_image
from tests.probe.runner import probe

HASHNOISE_OSL = (
    '#include "stdosl.h"\n' + emit_osl._code_constants() + "shader hash_probe(\n"
    + "\n".join(emit_osl._parameter_declaration(name) for name in vocab.SHADER_INPUTS) + """
    output float Distance = 0.0, output color Color = 0, output point Position = 0,
    output float OutW = 0.0, output float Radius = 0.0, output float Random = 0.0)
{
    Distance = hashnoise(W);
    Random = hashnoise(Vector[0], Vector[1]);
    Color = color(hashnoise(Vector), hashnoise(Vector, W), hashnoise(W, 2.0));
    Position = point(hashnoise(Vector[2]), hashnoise(point(Vector[0], Vector[1], 1.0)),
                     hashnoise(point(Vector[1], Vector[2], W), 1.0));
    OutW = hashnoise(Vector[1], W);
}
""")


def hash_queries(n: int = 400) -> np.ndarray:
    """Integers (cell coordinates, as Blender hashes them), halves, random floats, large
    and negative values: x, y, z, w."""
    rng = np.random.default_rng(4)
    q = rng.uniform(-50.0, 50.0, (n, 4))
    q[: n // 2] = np.floor(q[: n // 2])
    q[n // 4: n // 2] *= 100003.0
    q[n // 2: 3 * n // 4] = np.round(q[n // 2: 3 * n // 4] * 2.0) / 2.0
    q[:8] = [[0, 0, 0, 0], [1, 1, 1, 1], [-1, -1, -1, -1], [2, -2, 3, -3],
             [2 ** 23, -2 ** 23, 2 ** 24, 7], [0.5, -0.5, 1.0, 2.0], [1e-3, 3, -7, 1e6], [5, 6, 7, 8]]
    return q.astype(np.float32)


def _f32(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float32)


@pytest.mark.bpy45
@pytest.mark.slow
def test_hashnoise_is_reproduced_bit_for_bit(tmp_path):
    shader = tmp_path / "hash_probe.osl"
    shader.write_text(HASHNOISE_OSL)
    seen = probe([{}], hash_queries(), shader_path=shader).values[0]
    x, y, z = (seen["Vector"][:, k].astype(np.float64) for k in range(3))
    w = seen["W"].astype(np.float64)
    ours = {
        "Distance": [kernels.hashnoise1(a) for a in w],
        "Random": [kernels.hashnoise2(a, b) for a, b in zip(x, y)],
        "Color": [[kernels.hashnoise3(a, b, c), kernels.hashnoise4(a, b, c, t),
                   kernels.hashnoise2(t, 2.0)] for a, b, c, t in zip(x, y, z, w)],
        "Position": [[kernels.hashnoise1(c), kernels.hashnoise3(a, b, 1.0),
                      kernels.hashnoise4(b, c, t, 1.0)] for a, b, c, t in zip(x, y, z, w)],
        "OutW": [kernels.hashnoise2(b, t) for b, t in zip(y, w)],
    }
    for name, values in ours.items():
        assert np.array_equal(_f32(values).view(np.uint32), seen[name].view(np.uint32)), name
    # and the values are not trivially equal (e.g. all 0): they spread over [0, 1]
    assert 0.3 < seen["Distance"].std() * 12 ** 0.5 < 1.5


def test_hashnoise_is_lookup3_of_the_float_bits():
    """lookup3's published test value: hashword of {} with initval 0 is 0xdeadbeef's
    mix; here the one-float case written out from the algorithm's text, independently."""
    def rot(x, k):
        return ((x << k) | (x >> (32 - k))) & 0xFFFFFFFF

    def final(a, b, c):
        for (p, q, r, k) in (("c", "b", "", 14), ("a", "c", "", 11), ("b", "a", "", 25),
                             ("c", "b", "", 16), ("a", "c", "", 4), ("b", "a", "", 14),
                             ("c", "b", "", 24)):
            v = {"a": a, "b": b, "c": c}
            v[p] = ((v[p] ^ v[q]) - rot(v[q], k)) & 0xFFFFFFFF
            a, b, c = v["a"], v["b"], v["c"]
        return c

    for x in (0.0, 1.0, -3.0, 0.25, 123456.0):
        bits = int(np.float32(x).view(np.uint32))
        start = (0xDEADBEEF + 4 + 13) & 0xFFFFFFFF
        c = final((start + bits) & 0xFFFFFFFF, start, start)
        want = np.float32(np.float32(c) * np.float32(1.0 / 4294967295.0))
        assert np.float32(kernels.hashnoise1(x)) == want


# ---------------------------------------------------------------- Blender's own node ----

FEATURES = {0: "F1", 1: "F2", 5: "SMOOTH_F1"}
METRICS = {0: "EUCLIDEAN", 1: "MANHATTAN", 2: "CHEBYCHEV", 3: "MINKOWSKI"}
SCALE = 5.0


def node_cases() -> list:
    cases = []
    for d in (1, 2, 3, 4):
        for feature in (0, 1, 5):
            metric = 0 if d == 1 else (d + feature) % 4
            cases.append({"Dimensions": d, "Feature": feature, "Metric": metric,
                          "Randomness": (1.0, 0.7)[(d + feature) % 2], "Exponent": 1.5,
                          "Smoothness": 0.6})
    return cases


def blender_voronoi(cases: list, queries: np.ndarray, timeout: float = 600) -> tuple:
    """Blender's Voronoi Texture of the running bpy at queries: (version, values per case)."""
    n = len(queries)
    lay = layout(len(cases), n)
    voronoi = [{"dimensions": f"{c['Dimensions']}D", "feature": FEATURES[c["Feature"]],
                "distance": METRICS[c["Metric"]],
                "inputs": {"Scale": SCALE, "Randomness": c["Randomness"], "Detail": 0.0,
                           "Exponent": c["Exponent"], "Smoothness": c["Smoothness"]}}
               for c in cases]
    with tempfile.TemporaryDirectory(prefix="blender-voronoi-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", query_image(queries, len(cases), lay))
        (job / "job.json").write_text(json.dumps({
            "layout": lay, "faces": face_attributes([{}] * len(cases)), "voronoi": voronoi,
            "selector": SELECTOR_OSL}))
        info = run_bpy_function("tests.bpy_side.blender_voronoi:render", job_dir=str(job),
                                timeout=timeout)
        pixels = np.load(job / "render.npy")
    return tuple(info["version"]), decode(pixels, len(cases), n, lay)


def node_queries(n: int = 300) -> np.ndarray:
    rng = np.random.default_rng(11)
    q = rng.uniform(-3.0, 3.0, (n, 4))
    q[: n // 4] *= 300.0  # far from the origin too
    return q.astype(np.float32)


@pytest.fixture(scope="module")
def node_render():
    start = time.perf_counter()
    version, values = blender_voronoi(node_cases(), node_queries())
    print(f"Blender {version} Voronoi: {time.perf_counter() - start:.1f} s")
    return version, values


def _reference(case, seen, hash_name):
    s = Settings(dimensions=case["Dimensions"], feature=case["Feature"], metric=case["Metric"],
                 randomness=case["Randomness"], exponent=case["Exponent"],
                 smoothness=case["Smoothness"], scale=SCALE, hash=vocab.HASH.code(hash_name))
    return evaluate(seen["Vector"], seen["W"], s)


def _point(values, d):
    """The chosen point: Position's axes, and W (1D: W alone)."""
    if d == 1:
        return np.asarray(values["OutW"] if "OutW" in values else values["w"])[:, None]
    position = values["Position"] if "Position" in values else values["position"]
    w = values["OutW"] if "OutW" in values else values["w"]
    return np.concatenate([position, np.asarray(w)[:, None]], axis=1)[:, :d] if d == 4 \
        else np.asarray(position)[:, :d]


def check_against_node(version, values, hash_name, cases=None):
    """Failures (strings) of the comparison of node values with the reference."""
    failures = []
    for case, seen in zip(cases or node_cases(), values):
        d = case["Dimensions"]
        ref = _reference(case, seen, hash_name)
        theirs = seen["Distance"].astype(np.float64)
        ours = ref["distance"]
        # float32 rounding (Minkowski's pow in float32 reaches 1e-5)
        tol = 5e-5 if case["Metric"] == 3 else 2e-5
        close = np.abs(theirs - ours) <= tol * np.maximum(1.0, np.abs(ours))
        color_equal = np.all(_f32(ref["color"]) == seen["Color"], axis=1)
        point_close = np.all(np.abs(_point(ref, d) - _point(seen, d))
                             <= 2e-5 * np.maximum(1.0, np.abs(_point(ref, d))), axis=1)
        if case["Feature"] == 5:  # Blender's fold, replayed: everywhere
            colour_close = np.all(np.abs(ref["color"] - seen["Color"]) <= 2e-5, axis=1)
            bad = ~(close & colour_close & point_close)
        else:
            below = theirs < ours - tol * np.maximum(1.0, ours)  # nearer than exact: wrong
            found = close
            bad = below | (found & ~(color_equal & point_close))
            if found.mean() < 0.97:
                failures.append(f"{case}: Blender's search matched only {found.mean():.1%}")
        if bad.any():
            i = int(np.nonzero(bad)[0][0])
            failures.append(f"{case}: {int(bad.sum())} of {len(bad)} differ, e.g. query "
                            f"{seen['Vector'][i].tolist()} W {float(seen['W'][i])}: Distance "
                            f"{theirs[i]} vs {ours[i]}, Color {seen['Color'][i].tolist()} vs "
                            f"{ref['color'][i].tolist()}, point {_point(seen, d)[i].tolist()} "
                            f"vs {_point(ref, d)[i].tolist()}")
    return failures


@pytest.mark.bpy45
@pytest.mark.slow
def test_blender_hash_is_the_voronoi_texture_of_this_version(node_render):
    version, values = node_render
    hash_name = "BLENDER_5" if version[0] >= 5 else "BLENDER_4"
    failures = check_against_node(version, values, hash_name)
    assert not failures, f"Blender {version} vs {hash_name}:\n" + "\n".join(failures)


@pytest.mark.bpy45
@pytest.mark.slow
def test_the_other_version_or_a_seed_is_not_this_pattern(node_render):
    """The comparison can fail: the other version's hash, or Seed 1, disagrees."""
    version, values = node_render
    other = "BLENDER_4" if version[0] >= 5 else "BLENDER_5"
    differing = [c for c in node_cases() if c["Dimensions"] > 1]  # 1D: one hash in both
    subset = [v for c, v in zip(node_cases(), values) if c["Dimensions"] > 1]
    failures = check_against_node(version, subset, other, differing)
    assert len({text.split("}")[0] for text in failures}) == len(differing)
    seeded = [{**c} for c in node_cases()]
    for case, seen in zip(seeded, values):
        s = Settings(dimensions=case["Dimensions"], feature=case["Feature"],
                     metric=case["Metric"], randomness=case["Randomness"],
                     exponent=case["Exponent"], smoothness=case["Smoothness"], scale=SCALE,
                     hash=vocab.HASH.code("BLENDER_5" if version[0] >= 5 else "BLENDER_4"),
                     seed=1)
        moved = evaluate(seen["Vector"], seen["W"], s)
        assert np.mean(np.abs(moved["distance"] - seen["Distance"]) > 1e-4) > 0.5, case


def test_seed_translates_the_key_by_whole_cells():
    """Under a Blender hash, Seed s places the points of cell c where Seed 0 places those
    of cell c + offset(s): Blender's pattern, translated (docs/blender_pattern.md)."""
    for hash_name in ("BLENDER_5", "BLENDER_4"):
        for d in (1, 2, 3, 4):
            seed = 12345
            origin = np.zeros(kernels.MAX_D, np.int64)
            offset = np.array([kernels.blender_key(origin, k, 0, seed) for k in range(d)])
            assert np.all(offset > 0)
            cells = np.random.default_rng(d).integers(-100, 100, (50, d))
            P = kernels.params(Settings(dimensions=d, hash=vocab.HASH.code(hash_name),
                                        seed=seed), 1)
            P0 = P._replace(seed=0)
            levels = np.zeros(len(cells), np.int64)
            for salt in (kernels.SALT_POINT, kernels.SALT_COLOR):
                seeded = kernels.fractions_of_cells(P, cells, levels, salt)
                shifted = kernels.fractions_of_cells(P0, cells + offset, levels, salt)
                assert np.array_equal(seeded, shifted)
                assert not np.array_equal(seeded, kernels.fractions_of_cells(P0, cells, levels, salt))


# ---------------------------------------------------------- the OSL under Blender's hashes ----

def osl_cases() -> list:
    """Blender 5 and 4 in 2D-4D: F1-F4, F2-F1 on both grids (metrics and seeds varied), and
    the Smooth F1 replay (1D is tests/test_one_dimension.py's)."""
    cases = []
    for i, (d, hash_name, feature, grid) in enumerate(
            (d, h, f, g) for d in (2, 3, 4) for h in ("BLENDER_5", "BLENDER_4")
            for f in (0, 1, 3, 4) for g in (0, 1)):
        cases.append({"Dimensions": d, "Hash": vocab.HASH.code(hash_name), "Feature": feature,
                      "Grid": grid, "Metric": i % 4, "Exponent": 1.5, "Seed": i % 3,
                      "Traversal": (i // 4) % 2, "Randomness": (1.0, 0.8)[i % 2]})
    for d in (1, 2, 3, 4):
        for hash_name in ("BLENDER_5", "BLENDER_4"):
            cases.append({"Dimensions": d, "Hash": vocab.HASH.code(hash_name), "Feature": 5,
                          "Smoothness": 0.7, "Metric": d % 3, "Seed": d % 2})
    return cases


@pytest.mark.slow
def test_osl_agrees_with_the_reference_under_blender_hashes():
    from tests.probe.cache import compare_all
    from test_osl_agrees_with_reference import random_queries
    result = probe(osl_cases(), random_queries(200, seed=21))
    failures, ties = [], 0
    for case, comparison in zip(result.combinations, compare_all(result)):
        ties += int(comparison.ties.sum())
        if comparison.failing.any():
            failures.append(f"{case}: {int(comparison.failing.sum())}\n" + comparison.example(2))
    assert not failures, "\n".join(failures[:10])
    assert ties <= 5, ties
