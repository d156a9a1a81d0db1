"""Proven against Blender itself (issue 11, item 4): our node equals Blender's Voronoi
Texture wherever Blender's value is right.

Blender's Voronoi Texture and our cellular_noise Script node (Hash = BLENDER_5 under
bpy 5.3, BLENDER_4 under 4.5, every other setting the same) are rendered side by side in
Cycles at the same shading points, many cases per render (tests/bpy_side/voronoi_parity.py;
exact float read-back as the probe does it). An independent checker
(tests/voronoi_truth.py: Blender's points and a brute force over a window that provably
holds the answer; nothing from generator/) decides per query and output whether
Blender's value is right. Then, per case:
  (a) Blender wrong: Blender's output differs from the exact one by > TOL (reported; it
      is nonzero where Blender's 3^d search is not enough, e.g. Minkowski 0.5 F2);
  (b) ours differs from Blender's by > TOL where Blender is right: must be 0;
  (c) ours differs from the exact value by > TOL: must be 0.
Queries where two points are within voronoi_truth.TIE of being chosen leave Color,
Position, W and Radius undecided; they are counted (ties) and left out of those outputs.

``make test`` runs SAMPLE_CASES (a spread over dimension x feature x metric x Detail x
Randomness) under both bpy versions; ``make test-parity`` (CELLULAR_PARITY_ALL=1) runs
every case, writes tests/out/parity/<blender>.json and prints the markdown table
(tests/out/parity/parity.md): ``python -m tests.test_voronoi_parity``.
"""
from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from addon import vocabulary as vocab
from renders.bpy_process import REPO, bpy_version, run_bpy_function
from tests import voronoi_truth as truth
from tests.probe.encoding import block_origin, tile_query_index

TOL = 1e-4
FOLD_TOL = 1e-3   # Blender's float32 Smooth F1 fold vs its float64 replay (see below)
ALL = os.environ.get("CELLULAR_PARITY_ALL") == "1"
SAMPLE_QUERIES = 256
ALL_QUERIES = int(os.environ.get("CELLULAR_PARITY_QUERIES", "1024"))
RESULTS = Path(__file__).resolve().parent / "out" / "parity"
# CELLULAR_PARITY_SHADER=path compares another shader file (e.g. a branch's, before it merges).
SHADER = Path(os.environ.get("CELLULAR_PARITY_SHADER", REPO / "osl" / "cellular_noise.osl"))

# What the selector emits per tile: (source, output, component) x 3.
GROUPS = (
    (("Q", "Vector", 0), ("Q", "Vector", 1), ("Q", "Vector", 2)),
    (("Q", "W", 0), ("B", "Distance", 0), ("B", "Radius", 0)),
    (("B", "Color", 0), ("B", "Color", 1), ("B", "Color", 2)),
    (("B", "Position", 0), ("B", "Position", 1), ("B", "Position", 2)),
    (("B", "W", 0), ("O", "Distance", 0), ("O", "Radius", 0)),
    (("O", "Color", 0), ("O", "Color", 1), ("O", "Color", 2)),
    (("O", "Position", 0), ("O", "Position", 1), ("O", "Position", 2)),
    (("O", "W", 0), None, None),
)
WIDTH = {"Vector": 3, "W": 1, "Distance": 1, "Radius": 1, "Color": 3, "Position": 3}
SENTINELS = {"nan": 3.0e30, "inf": 5.0e30, "-inf": -5.0e30}

SELECTOR_OSL = """
float code(float x)
{
    if (isnan(x)) return %r;
    if (isinf(x)) return x > 0 ? %r : %r;
    return x;
}
color coded(float a, float b, float c) { return color(code(a), code(b), code(c)); }

shader vp_select(float Group = 0, vector VectorIn = 0, float WIn = 0,
    float BDistance = 0, color BColor = 0, point BPosition = 0, float BW = 0, float BRadius = 0,
    float ODistance = 0, color OColor = 0, point OPosition = 0, float OW = 0, float ORadius = 0,
    output color Out = 0)
{
    if (Group < 0.5) Out = coded(VectorIn[0], VectorIn[1], VectorIn[2]);
    else if (Group < 1.5) Out = coded(WIn, BDistance, BRadius);
    else if (Group < 2.5) Out = coded(BColor[0], BColor[1], BColor[2]);
    else if (Group < 3.5) Out = coded(BPosition[0], BPosition[1], BPosition[2]);
    else if (Group < 4.5) Out = coded(BW, ODistance, ORadius);
    else if (Group < 5.5) Out = coded(OColor[0], OColor[1], OColor[2]);
    else if (Group < 6.5) Out = coded(OPosition[0], OPosition[1], OPosition[2]);
    else Out = coded(OW, 0, 0);
}
""" % (SENTINELS["nan"], SENTINELS["inf"], SENTINELS["-inf"])

BLENDER_FEATURE = {"f1": "F1", "f2": "F2", "smooth_f1": "SMOOTH_F1",
                   "distance_to_edge": "DISTANCE_TO_EDGE", "n_sphere_radius": "N_SPHERE_RADIUS"}
METRIC_CASES = (("euclidean", 1.0), ("manhattan", 1.0), ("chebychev", 1.0),
                ("minkowski", 0.5), ("minkowski", 1.5))


# ---------------------------------------------------------------------------------------
# Cases

def all_cases() -> list:
    """dimension x feature x metric (where it applies) x Detail (0, 2.5) x Randomness
    (1, 0.5); N-Sphere Radius has no Detail. Plus Normalize on a few."""
    cases = []
    for d in (1, 2, 3, 4):
        for feature in truth.FEATURES:
            metrics = (METRIC_CASES if d > 1 and feature in ("f1", "f2", "smooth_f1")
                       else (("euclidean", 1.0),))
            details = (0.0,) if feature == "n_sphere_radius" else (0.0, 2.5)
            for (metric, exponent) in metrics:
                for detail in details:
                    for randomness in (1.0, 0.5):
                        cases.append(truth.Case(d, feature, metric, exponent, detail,
                                                randomness=randomness))
    for d, feature in ((1, "f2"), (2, "f1"), (3, "distance_to_edge"), (4, "f2")):
        cases.append(truth.Case(d, feature, "euclidean", 1.0, 2.5, randomness=0.75,
                                normalize=True))
    return cases


SAMPLE_CASES = [
    truth.Case(1, "f1"), truth.Case(1, "f2", randomness=0.5, detail=2.5),
    truth.Case(1, "smooth_f1"), truth.Case(1, "distance_to_edge", randomness=0.5),
    truth.Case(1, "n_sphere_radius"),
    truth.Case(2, "f1"), truth.Case(2, "f1", randomness=0.5),
    truth.Case(2, "f2", "minkowski", 0.5),
    truth.Case(2, "smooth_f1", "manhattan", randomness=0.5, detail=2.5),
    truth.Case(2, "distance_to_edge", detail=2.5), truth.Case(2, "n_sphere_radius", randomness=0.5),
    truth.Case(3, "f1"), truth.Case(3, "f1", "chebychev", randomness=0.5, detail=2.5),
    truth.Case(3, "f2", "manhattan"), truth.Case(3, "smooth_f1", "minkowski", 1.5),
    truth.Case(3, "distance_to_edge", randomness=0.5), truth.Case(3, "n_sphere_radius"),
    truth.Case(4, "f1", randomness=0.5), truth.Case(4, "f1", "minkowski", 0.5),
    truth.Case(4, "f2", randomness=0.5, detail=2.5), truth.Case(4, "smooth_f1", "chebychev"),
    truth.Case(4, "distance_to_edge"), truth.Case(4, "n_sphere_radius", randomness=0.5),
]


def case_name(case: truth.Case) -> str:
    metric = case.metric if case.metric != "minkowski" else f"minkowski {case.exponent:g}"
    if case.dimensions == 1 or case.feature in ("distance_to_edge", "n_sphere_radius"):
        metric = "-"
    name = f"{case.dimensions}D {BLENDER_FEATURE[case.feature]} {metric} detail {case.detail:g} " \
           f"randomness {case.randomness:g}"
    return name + (" normalize" if case.normalize else "")


def family(case: truth.Case) -> dict:
    """The settings that are properties of Blender's node (one material each)."""
    metric = case.metric if case.dimensions > 1 else "euclidean"
    return {"dimensions": f"{case.dimensions}D", "feature": BLENDER_FEATURE[case.feature],
            "metric": metric.upper(), "normalize": int(case.normalize),
            "ours": {"Dimensions": case.dimensions,
                     "Feature": vocab.FEATURE.code(BLENDER_FEATURE[case.feature]),
                     "Metric": vocab.DISTANCE.code(metric.upper()),
                     "Normalize": int(case.normalize)}}


def queries(n: int, seed: int) -> np.ndarray:
    """(n, 4) float32: Vector in [-2, 2]^3 and W in [-2, 2] (20 cells across at Scale 5)."""
    return np.random.default_rng(seed).uniform(-2.0, 2.0, (n, 4)).astype(np.float32)


def blender_major(python: str | None = None) -> int:
    return bpy_version()[0] if python is None else int(python)


def hash_for(major: int) -> int:
    return vocab.HASH.code("BLENDER_5" if major >= 5 else "BLENDER_4")


# ---------------------------------------------------------------------------------------
# Render

def layout(blocks: int, n_queries: int) -> dict:
    tile = max(1, math.ceil(math.sqrt(n_queries)))
    columns = max(1, math.ceil(math.sqrt(blocks)))
    rows = math.ceil(blocks / columns)
    return {"tile": tile, "columns": columns, "rows": rows,
            "width": columns * tile, "height": rows * tile}


def _query_image(per_block: list, lay: dict) -> np.ndarray:
    image = np.zeros((lay["height"], lay["width"], 4), dtype=np.float32)
    for block, q in enumerate(per_block):
        index = tile_query_index(lay, len(q))
        x0, y0 = block_origin(block, lay)
        image[y0:y0 + lay["tile"], x0:x0 + lay["tile"]] = q[index]
    return image


def _tiles(pixels: np.ndarray, block: int, n: int, lay: dict) -> np.ndarray:
    ys, xs = np.divmod(np.arange(n), lay["tile"])
    x0, y0 = block_origin(block, lay)
    return pixels[y0 + ys, x0 + xs]


def _decode_pixels(pixels):
    pixels = np.array(pixels, dtype=np.float32)
    for name, code in SENTINELS.items():
        pixels[pixels == np.float32(code)] = float(name)
    return pixels


def render_cases(cases: list, qs: np.ndarray, shader: Path = SHADER, major: int | None = None,
                 timeout: float = 1800) -> dict:
    """Render Blender's node and ours for every case at the queries qs (n, 4).

    Returns {"cases": [{"Q": {...}, "B": {...}, "O": {...}}], "render_seconds", ...}."""
    major = blender_major() if major is None else major
    families, family_index, case_family = [], {}, []
    for case in cases:
        fam = family(case)
        key = json.dumps(fam, sort_keys=True)
        if key not in family_index:
            family_index[key] = len(families)
            families.append(fam)
        case_family.append(family_index[key])
    n = len(qs)
    lay = layout(len(cases) * len(GROUPS), n)
    faces = {"cn_group": []}
    faces.update({f"vp_{name}": [] for name in ("Scale", "Detail", "Roughness", "Lacunarity",
                                                "Smoothness", "Exponent", "Randomness")})
    for case in cases:
        for group in range(len(GROUPS)):
            faces["cn_group"].append(float(group))
            for name in ("Scale", "Detail", "Roughness", "Lacunarity", "Smoothness",
                         "Exponent", "Randomness"):
                faces[f"vp_{name}"].append(float(getattr(case, name.lower())))
    with tempfile.TemporaryDirectory(prefix="cellular-parity-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", _query_image([qs] * (len(cases) * len(GROUPS)), lay))
        (job / "job.json").write_text(json.dumps({
            "layout": lay, "families": families, "case_family": case_family, "faces": faces,
            "groups": len(GROUPS), "hash": hash_for(major), "shader": Path(shader).read_text(),
            "selector": SELECTOR_OSL}))
        info = run_bpy_function("tests.bpy_side.voronoi_parity:render", job_dir=str(job),
                                timeout=timeout)
        pixels = _decode_pixels(np.load(job / "render.npy"))
    out = []
    for c in range(len(cases)):
        values = {"Q": {}, "B": {}, "O": {}}
        for source in values:
            for key, width in WIDTH.items():
                values[source][key] = np.zeros((n, width), np.float32)
        for g, channels in enumerate(GROUPS):
            block = _tiles(pixels, c * len(GROUPS) + g, n, lay)
            for ch, target in enumerate(channels):
                if target is not None:
                    source, key, comp = target
                    values[source][key][:, comp] = block[:, ch]
        for source in values:
            values[source] = {k: (v[:, 0] if v.shape[1] == 1 else v)
                              for k, v in values[source].items()}
        out.append(values)
    return {"cases": out, "major": major, "blender": info["blender"], "families": len(families),
            "render_seconds": info["render_seconds"], "build_seconds": info["build_seconds"]}


# ---------------------------------------------------------------------------------------
# Compare

def _error(a, b):
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    err = np.abs(a - b)
    if err.ndim > 1:
        err = err.max(axis=1)
    bad = ~np.isfinite(a)
    if bad.ndim > 1:
        bad = bad.any(axis=1)
    return np.where(bad, np.inf, err)


def compare_case(case: truth.Case, values: dict, major: int) -> dict:
    """Counts (a), (b), (c) for one case; the truth is evaluated at the Vector and W the
    nodes saw (read back), so float rounding of the queries cannot cause a difference."""
    exact = truth.evaluate(case, values["Q"]["Vector"], values["Q"]["W"], major)
    n = len(exact["Distance"])
    blender_wrong = np.zeros(n, bool)
    ours_wrong = np.zeros(n, bool)
    ours_differ = np.zeros(n, bool)
    per_output = {}
    # Smooth F1's truth is Blender's float32 fold (with OSL's pow); its float64 replay can
    # only decide it to FOLD_TOL (a Minkowski 0.5 query reached 1.006e-4 in Color in 4.5,
    # where our value equals Blender's). Every other truth is exact to TOL.
    exact_tol = FOLD_TOL if case.feature == "smooth_f1" else TOL
    for name in truth.compared_outputs(case):
        decided = np.ones(n, bool) if name == "Distance" else ~exact["ambiguous"]
        b = values["B"][name]
        o = values["O"][name]
        e_b = decided & (_error(b, exact[name]) > exact_tol)
        e_o = decided & (_error(o, exact[name]) > exact_tol)
        d_ob = decided & (_error(o, b) > TOL)
        blender_wrong |= e_b
        ours_wrong |= e_o
        ours_differ |= d_ob
        per_output[name] = {"blender_wrong": int(e_b.sum()), "ours_wrong": int(e_o.sum()),
                            "worst_blender": float(np.max(_error(b, exact[name])[decided], initial=0)),
                            "worst_ours": float(np.max(_error(o, exact[name])[decided], initial=0))}
    ours_vs_blender = ours_differ & ~blender_wrong
    example = ""
    bad = np.nonzero(ours_wrong | ours_vs_blender)[0]
    if len(bad):
        q = bad[0]
        example = "; ".join(
            f"{name}: blender {np.round(values['B'][name][q], 6).tolist()} ours "
            f"{np.round(values['O'][name][q], 6).tolist()} exact "
            f"{np.round(exact[name][q], 6).tolist()}" for name in truth.compared_outputs(case))
        example = f"query {values['Q']['Vector'][q].tolist()} W {float(values['Q']['W'][q])}: " + example
    return {"case": case_name(case), "queries": n, "ties": int(exact["ambiguous"].sum()),
            "blender_wrong": int(blender_wrong.sum()), "ours_vs_blender": int(ours_vs_blender.sum()),
            "ours_wrong": int(ours_wrong.sum()), "outputs": per_output,
            "window": float(exact["window"].max()), "example": example}


def compare_all(cases, rendered) -> list:
    return [compare_case(case, values, rendered["major"])
            for case, values in zip(cases, rendered["cases"])]


def summary_table(runs: list) -> str:
    """Per dimension x feature, summed over metrics, Detail, Randomness and Normalize:
    Blender wrong / ours differ from Blender where it is right / ours wrong, per version."""
    head = "| dimension, feature | " + " | ".join(
        f"Blender {run['blender']}: Blender wrong | ours ≠ Blender (right) | ours wrong"
        for run in runs) + " |"
    lines = [head, "| --- |" + " ---: | ---: | ---: |" * len(runs)]
    keys = []
    for row in runs[0]["rows"]:
        key = " ".join(row["case"].split()[:2])
        if key not in keys:
            keys.append(key)
    for key in keys:
        cells = []
        for run in runs:
            rows = [r for r in run["rows"] if " ".join(r["case"].split()[:2]) == key]
            total = sum(r["queries"] for r in rows)
            cells.append(f"{sum(r['blender_wrong'] for r in rows)} of {total} | "
                         f"{sum(r['ours_vs_blender'] for r in rows)} | "
                         f"{sum(r['ours_wrong'] for r in rows)}")
        lines.append(f"| {key} ({len(rows)} cases) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def markdown_table(runs: list) -> str:
    """runs: [{"blender": "5.3", "commit": ..., "rows": [compare_case results]}]."""
    lines = [summary_table(runs)]
    for run in runs:
        rows = run["rows"]
        lines += [f"**Blender {run['blender']}** (our hash {run['hash']}; {rows[0]['queries']} "
                  f"queries per case; shader of commit {run['commit']}; render "
                  f"{run['render_seconds']:.0f} s, checker {run['check_seconds']:.0f} s)", "",
                  "| case | Blender wrong | ours ≠ Blender where Blender right | ours wrong | ties |",
                  "| --- | ---: | ---: | ---: | ---: |"]
        for r in rows:
            wrong_outputs = ", ".join(f"{k} {v['blender_wrong']}" for k, v in r["outputs"].items()
                                      if v["blender_wrong"])
            lines.append(f"| {r['case']} | {r['blender_wrong']}"
                         f"{' (' + wrong_outputs + ')' if wrong_outputs else ''} | "
                         f"{r['ours_vs_blender']} | {r['ours_wrong']} | {r['ties']} |")
        total = {k: sum(r[k] for r in rows) for k in ("queries", "blender_wrong",
                                                      "ours_vs_blender", "ours_wrong", "ties")}
        lines += [f"| **all {len(rows)} cases** | {total['blender_wrong']} of {total['queries']} | "
                  f"{total['ours_vs_blender']} | {total['ours_wrong']} | {total['ties']} |", ""]
    return "\n".join(lines)


def _commit() -> str:
    import subprocess
    if SHADER != REPO / "osl" / "cellular_noise.osl":
        folder = str(Path(SHADER).resolve().parent)
        head = subprocess.run(["git", "-C", folder, "log", "-1", "--format=%h %D", "--", "."],
                              capture_output=True, text=True).stdout.strip()
        return f"{SHADER} ({head or 'not in git'})"
    run = subprocess.run(["git", "-C", str(REPO), "log", "-1", "--format=%h", "--", "osl/"],
                         capture_output=True, text=True)
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True)
    dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--", "osl/"],
                           capture_output=True, text=True).stdout.strip()
    return f"{head.stdout.strip()} (osl/ last changed in {run.stdout.strip()}" \
           f"{', modified' if dirty else ''})"


# ---------------------------------------------------------------------------------------
# Tests

HASHNOISE_GROUPS = 2


def test_hashnoise_model_is_lookup3_of_the_float_bits():
    """OSL's lookup3 inthash, known values: hashing is deterministic and spreads."""
    x = np.arange(-64, 64, dtype=np.float32)
    h = truth.hashnoise(x)
    assert h.dtype == np.float32 and np.all((h >= 0) & (h <= 1))
    assert len(np.unique(h)) == len(x)
    assert truth.hashnoise(np.float32(0.0)) != truth.hashnoise(np.float32(-0.0))  # bits, not values


@pytest.mark.bpy45
@pytest.mark.slow
def test_hashnoise_model_equals_cycles_bit_for_bit():
    """Cycles' hashnoise (rendered by a Script node) equals voronoi_truth.hashnoise for
    1, 2, 3 and 4 floats: integers (as Blender's cells) and arbitrary floats."""
    rng = np.random.default_rng(3)
    q = np.concatenate([rng.integers(-40, 40, (200, 4)).astype(np.float32),
                        rng.uniform(-100, 100, (200, 4)).astype(np.float32)])
    lay = layout(HASHNOISE_GROUPS, len(q))
    with tempfile.TemporaryDirectory(prefix="cellular-hashnoise-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", _query_image([q] * HASHNOISE_GROUPS, lay))
        (job / "job.json").write_text(json.dumps({
            "layout": lay, "groups": HASHNOISE_GROUPS,
            "faces": {"cn_group": [float(g) for g in range(HASHNOISE_GROUPS)]}}))
        run_bpy_function("tests.bpy_side.voronoi_parity:hashnoise", job_dir=str(job))
        pixels = np.load(job / "hashnoise.npy")
    g0, g1 = (_tiles(pixels, g, len(q), lay) for g in range(2))
    x, y, z, w = q.T
    expected = {"hashnoise(x)": (g0[:, 0], truth.hashnoise(x)),
                "hashnoise(x, y)": (g0[:, 1], truth.hashnoise(x, y)),
                "hashnoise(point)": (g0[:, 2], truth.hashnoise(x, y, z)),
                "hashnoise(point, w)": (g1[:, 0], truth.hashnoise(x, y, z, w)),
                "hashnoise(point(w, x, y), z)": (g1[:, 1], truth.hashnoise(w, x, y, z))}
    for name, (cycles, model) in expected.items():
        differ = np.nonzero(cycles.view(np.uint32) != model.view(np.uint32))[0]
        assert len(differ) == 0, (f"{name}: {len(differ)} of {len(q)} differ, e.g. at "
                                  f"{q[differ[0]].tolist()}: Cycles {cycles[differ[0]]!r} "
                                  f"model {model[differ[0]]!r}")


@pytest.fixture(scope="module")
def parity():
    cases = all_cases() if ALL else SAMPLE_CASES
    qs = queries(ALL_QUERIES if ALL else SAMPLE_QUERIES, seed=7)
    import time
    rendered = render_cases(cases, qs)
    start = time.perf_counter()
    rows = compare_all(cases, rendered)
    check_seconds = time.perf_counter() - start
    print(f"parity: {len(cases)} cases ({rendered['families']} materials) x {len(qs)} queries, "
          f"render {rendered['render_seconds']:.1f} s, checker {check_seconds:.1f} s")
    run = {"blender": ".".join(map(str, rendered["blender"][:2])),
           "hash": "BLENDER_5" if rendered["major"] >= 5 else "BLENDER_4",
           "commit": _commit(), "render_seconds": rendered["render_seconds"],
           "check_seconds": check_seconds, "rows": rows}
    if ALL:
        RESULTS.mkdir(parents=True, exist_ok=True)
        (RESULTS / f"blender-{run['blender']}.json").write_text(json.dumps(run, indent=1))
    return cases, rendered, rows


def _rows_where(cases, rows, predicate):
    return [(c, r) for c, r in zip(cases, rows) if predicate(c)]


@pytest.mark.bpy45
@pytest.mark.slow
def test_checker_reproduces_blender_where_blender_searches_enough(parity):
    """Where Blender's own search is exact (Euclidean F1 in 2D-4D, F1 in 1D) the checker
    must agree with Blender within TOL on every query and output; where the truth is
    Blender's own fold (Smooth F1) within FOLD_TOL: Blender folds in float32 with OSL's
    pow, whose error on a Minkowski 0.5 distance (seen: 8.6e-6 at 3.75, where a float32
    replay errs by 1e-7) the fold's 5^d steps amplify to about 1e-4 in Color (counted as
    Blender wrong in the table when above TOL). A wrong hash or placement errs by 0.1-1.
    This proves the checker's point and colour hashes per version and dimension, and the
    harness's read-back."""
    cases, _, rows = parity
    exact = _rows_where(cases, rows, lambda c: c.feature == "f1" and c.metric == "euclidean")
    fold = _rows_where(cases, rows, lambda c: c.feature == "smooth_f1")
    assert len(exact) >= 4 and len(fold) >= 4
    bad = [r for _, r in exact if r["blender_wrong"]]
    bad += [r for _, r in fold if any(o["worst_blender"] > FOLD_TOL for o in r["outputs"].values())]
    assert not bad, "\n".join(f"{r['case']}: {r['blender_wrong']} wrong {r['outputs']}" for r in bad)


@pytest.mark.bpy45
@pytest.mark.slow
def test_checker_finds_where_blender_is_wrong(parity):
    """Blender's 3^d search misses nearer points for Minkowski 0.5 F2 (docs/NOTES): the
    checker must find some; and with the other Blender version's hash it must call
    Blender wrong almost everywhere (so agreement above is not vacuous)."""
    cases, rendered, rows = parity
    wrong = [r for c, r in zip(cases, rows) if c.feature == "f2" and c.metric == "minkowski"
             and c.exponent == 0.5 and c.dimensions == 2]
    assert wrong and all(r["blender_wrong"] > 0 for r in wrong), wrong
    other = 4 if rendered["major"] >= 5 else 5
    for case, values in zip(cases, rendered["cases"]):
        if case.feature == "f1" and case.metric == "euclidean" and case.dimensions > 1:
            swapped = compare_case(case, values, other)
            assert swapped["blender_wrong"] > 0.9 * swapped["queries"], (case, swapped)


@pytest.mark.bpy45
@pytest.mark.slow
def test_ours_equals_blender_wherever_blender_is_right(parity):
    """(b): within TOL on every compared output of every query where Blender is right."""
    cases, _, rows = parity
    bad = [r for r in rows if r["ours_vs_blender"]]
    assert not bad, f"{len(bad)} of {len(rows)} cases differ:\n" + "\n".join(
        f"{r['case']}: {r['ours_vs_blender']} of {r['queries']}; {r['example']}" for r in bad[:12])


@pytest.mark.bpy45
@pytest.mark.slow
def test_ours_equals_the_exact_value_everywhere(parity):
    """(c): within TOL of the checker's exact value on every query (ties aside)."""
    cases, _, rows = parity
    bad = [r for r in rows if r["ours_wrong"]]
    assert not bad, f"{len(bad)} of {len(rows)} cases wrong:\n" + "\n".join(
        f"{r['case']}: {r['ours_wrong']} of {r['queries']} {r['outputs']}" for r in bad[:12])


def main(folder: Path = RESULTS) -> int:
    """Print (and write parity.md) the table of every blender-*.json in ``folder``."""
    runs = [json.loads(p.read_text()) for p in sorted(Path(folder).glob("blender-*.json"),
                                                       reverse=True)]
    if not runs:
        print(f"no results in {folder}: run make test-parity")
        return 1
    table = markdown_table(runs)
    (Path(folder) / "parity.md").write_text(table + "\n")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else RESULTS))
