"""Under the Blender hash of the running version, Cellular Noise's octaves (Detail,
Roughness, Lacunarity, Normalize), Distance to Edge and N-Sphere Radius give Blender's own
Voronoi Texture's values (issue 11: a drop-in), wherever Blender's search is right.

Blender's Voronoi is rendered at the probe's queries (tests/bpy_side/blender_fractal.py)
and compared with the reference at the queries the node saw:
* octaves of F1 (Euclidean: Blender's 3^d search is exact for it) and of Smooth F1 (its
  fold, replayed), with and without Normalize: every query, Distance, Color and the point;
* Distance to Edge (Blender: the border within its 3^d window) and N-Sphere Radius
  (Blender: the nearest point to p1 within a 3^d window around p1's cell), with octaves
  for Distance to Edge: ours is exact, so Blender's is never below ours, and equal on
  nearly every query.
"""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest

from addon import vocabulary as vocab
from generator.reference import Settings, evaluate
from renders.bpy_process import run_bpy_function
from tests.probe.encoding import SELECTOR_OSL, decode, face_attributes, layout, query_image

pytestmark = [pytest.mark.bpy45, pytest.mark.slow]

SCALE = 5.0
FEATURES = {0: "F1", 1: "F2", 5: "SMOOTH_F1", 6: "DISTANCE_TO_EDGE", 7: "N_SPHERE_RADIUS"}
OCTAVES = {"Detail": 2.5, "Roughness": 0.6, "Lacunarity": 2.2}
MATCHED = 0.97  # Distance to Edge and N-Sphere Radius: Blender's window is right this often


def cases() -> list:
    out = []
    for d in (1, 2, 3, 4):
        for normalize in (0, 1):
            out.append({"Dimensions": d, "Feature": 0, "Normalize": normalize, **OCTAVES})
        out.append({"Dimensions": d, "Feature": 5, "Normalize": d % 2, "Smoothness": 0.6,
                    **OCTAVES})
        out.append({"Dimensions": d, "Feature": 6, "Normalize": d % 2, **OCTAVES})
        out.append({"Dimensions": d, "Feature": 6, "Detail": 0.0})
        out.append({"Dimensions": d, "Feature": 7})
    return out


def _settings(case: dict, hash_code: int) -> Settings:
    return Settings(dimensions=case["Dimensions"], feature=case["Feature"], scale=SCALE,
                    detail=case.get("Detail", 0.0), roughness=case.get("Roughness", 0.5),
                    lacunarity=case.get("Lacunarity", 2.0), normalize=case.get("Normalize", 0),
                    smoothness=case.get("Smoothness", 1.0), hash=hash_code)


def render_blender(all_cases: list, queries: np.ndarray) -> tuple:
    n = len(queries)
    lay = layout(len(all_cases), n)
    voronoi = [{"dimensions": f"{c['Dimensions']}D", "feature": FEATURES[c["Feature"]],
                "distance": "EUCLIDEAN", "normalize": c.get("Normalize", 0),
                "inputs": {"Scale": SCALE, "Randomness": 1.0,
                           "Smoothness": c.get("Smoothness", 1.0),
                           **{k: c[k] for k in ("Detail", "Roughness", "Lacunarity") if k in c}}}
               for c in all_cases]
    with tempfile.TemporaryDirectory(prefix="blender-fractal-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", query_image(queries, len(all_cases), lay))
        (job / "job.json").write_text(json.dumps({
            "layout": lay, "faces": face_attributes([{}] * len(all_cases)), "voronoi": voronoi,
            "selector": SELECTOR_OSL}))
        info = run_bpy_function("tests.bpy_side.blender_fractal:render", job_dir=str(job),
                                timeout=600)
        pixels = np.load(job / "render.npy")
    return tuple(info["version"]), decode(pixels, len(all_cases), n, lay)


@pytest.fixture(scope="module")
def rendered():
    rng = np.random.default_rng(23)
    queries = rng.uniform(-3.0, 3.0, (300, 4)).astype(np.float32)
    version, values = render_blender(cases(), queries)
    hash_code = vocab.HASH.code("BLENDER_5" if version[0] >= 5 else "BLENDER_4")
    return version, values, hash_code


def _point(values: dict, d: int, ours: bool) -> np.ndarray:
    position = np.asarray(values["position" if ours else "Position"], dtype=np.float64)
    w = np.asarray(values["w" if ours else "OutW"], dtype=np.float64)
    return w[:, None] if d == 1 else np.concatenate([position, w[:, None]], axis=1)[:, :d]


def compare(case: dict, seen: dict, hash_code: int) -> str:
    """'' if the case agrees, else a description."""
    ref = evaluate(seen["Vector"], seen["W"], _settings(case, hash_code))
    d, feature = case["Dimensions"], case["Feature"]
    if feature == 7:
        ours, theirs = ref["radius"], seen["Radius"].astype(np.float64)
    else:
        ours, theirs = ref["distance"], seen["Distance"].astype(np.float64)
    close = np.abs(theirs - ours) <= 5e-5 * np.maximum(1.0, np.abs(ours))
    if feature in (6, 7):  # Blender's window: never nearer than exact, nearly always equal
        below = theirs < ours - 5e-5 * np.maximum(1.0, ours)
        if below.any() or close.mean() < MATCHED:
            i = int(np.argmin(close))
            return (f"{case}: {int(below.sum())} below ours, {close.mean():.1%} equal, e.g. "
                    f"Blender {theirs[i]} vs ours {ours[i]}")
        return ""
    colour = np.all(np.abs(ref["color"] - seen["Color"]) <= 5e-5 * np.maximum(1.0, np.abs(ref["color"])), axis=1)
    point = np.all(np.abs(_point(ref, d, True) - _point(seen, d, False))
                   <= 5e-5 * np.maximum(1.0, np.abs(_point(ref, d, True))), axis=1)
    bad = ~(close & colour & point)
    if bad.any():
        i = int(np.nonzero(bad)[0][0])
        return (f"{case}: {int(bad.sum())} of {len(bad)} differ, e.g. Distance Blender "
                f"{theirs[i]} vs {ours[i]}, Color {seen['Color'][i].tolist()} vs "
                f"{ref['color'][i].tolist()}, point {_point(seen, d, False)[i].tolist()} vs "
                f"{_point(ref, d, True)[i].tolist()}")
    return ""


def test_octaves_edge_and_radius_are_blenders(rendered):
    version, values, hash_code = rendered
    failures = [text for case, seen in zip(cases(), values)
                if (text := compare(case, seen, hash_code))]
    assert not failures, f"Blender {version}:\n" + "\n".join(failures)


def test_the_comparison_notices_other_octaves(rendered):
    """Compared with other Detail or Lacunarity, the octave cases disagree."""
    version, values, hash_code = rendered
    for case, seen in zip(cases(), values):
        if case.get("Detail", 0.0) > 0 and case["Feature"] == 0:
            for change in ({"Detail": 1.5}, {"Lacunarity": 2.0}):
                assert compare({**case, **change}, seen, hash_code), (case, change)
