"""Queries a hair off an integer plane give the right cell, through the node as a user
installs it: the extension from its zip, the group and the shader variant it picks.

In float32, x - floor(x) is exactly 1.0 for -2^-25 < x < 0, and a renderer's coordinates
of a flat object through the origin are such values (a rotated plane's z comes out within
a few 1e-8 of 0). A shader that takes that 1.0 as the query's place in its cell starts its
walk from the wrong region and reports a point up to 0.65 cells too far (54dec20 until
the fix). Two checks:

* against the reference model: every variant of the group, 1D-4D, queries within a few
  ulps below and above every integer of [-3, 3] (tests/near_integers.py), on one axis or
  on all (corners), and the full shader with that fix undone must fail the same check;
* with no reference at all: the Object coordinates Cycles computes on a plane through the
  origin (rotated, or moved 1e-9 below z = 0) fed to the node, F1 to F4 at every pixel:
  each reported F_n must be the n-th smallest distance from its query to the union of the
  points the node reports anywhere in the image (a wrong walk shows up as a nearer point
  that a neighbouring pixel reports); the same renders agree with the reference too.
"""
from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest

from addon import shader_variants as sv
from addon import vocabulary as vocab
from renders.bpy_process import REPO, bpy_version, run_bpy_function
from tests.near_integers import near_integers
from tests.probe.cache import compare_all
from tests.probe.encoding import decode, layout, query_image
from tests.probe.runner import ProbeResult, probe

pytestmark = [pytest.mark.bpy45, pytest.mark.slow]

SCALE = 4.0            # a power of two: the near-integer cell coordinates stay exact
QUERIES = 256
BLENDER_HASH = "BLENDER_5" if bpy_version() >= (5, 0) else "BLENDER_4"
# Which axes of the probe's (x, y, z, w) a dimension reads.
AXES = {1: [3], 2: [0, 1], 3: [0, 1, 2], 4: [0, 1, 2, 3]}


def _cases() -> list:
    """Per dimension, settings that make the group pick each of its variants there."""
    cases = []
    for d in (1, 2, 3, 4):
        dims = f"{d}D"
        menus = [dict(feature="F1"), dict(feature="F3", distance="MANHATTAN"),
                 dict(feature="F2", grid="ADAPTIVE"), dict(feature="F2_F1", hash=BLENDER_HASH),
                 dict(feature="N_SPHERE_RADIUS"), dict(feature="F1", distance="MINKOWSKI")]
        if d == 1:  # one core and one full variant; every metric is |dx| there
            menus = [menus[0], menus[2], dict(feature="SMOOTH_F1"), menus[-1]]
        for k, menu in enumerate(menus):
            values = {"Scale": SCALE, "Seed": 3 * d + k, "Exponent": 1.5, "Smoothness": 0.8,
                      "Max Depth": 3, "Split Probability": 0.6}
            if k == len(menus) - 1:  # octaves: Lacunarity 2 keeps them near the integers
                values.update({"Detail": 2.5, "Roughness": 0.6, "Lacunarity": 2.0})
            cases.append({"menus": dict(dimensions=dims, **menu), "values": values})
    # Minkowski at Exponent 0.5 (the default): a square root per axis, and one block
    # enumerates the cells (generator/metrics.py: star_walk)
    for d in (2, 3, 4):
        cases.append({"menus": dict(dimensions=f"{d}D", feature="F2", distance="MINKOWSKI"),
                      "values": {"Scale": SCALE, "Seed": 40 + d, "Exponent": 0.5}})
    # Distance to Edge: p1 from an F1 pass, then the shrinking-bound pass
    for d in (2, 3, 4):
        cases.append({"menus": dict(dimensions=f"{d}D", feature="DISTANCE_TO_EDGE"),
                      "values": {"Scale": SCALE, "Seed": 50 + d}})
    return cases


def parameters(case) -> dict:
    """A case's settings named as the shader's parameters (the reference's input)."""
    settings = {vocab.MENU_BY_KEYWORD[k].parameter: vocab.MENU_BY_KEYWORD[k].code(v)
                for k, v in case["menus"].items()}
    sockets = {v.socket: v.parameter for v in vocab.VALUE_INPUTS}
    settings.update({sockets[name]: value for name, value in case["values"].items()})
    return settings


def case_queries(d: int, seed: int) -> np.ndarray:
    """(QUERIES, 4) inputs: near-integer cell coordinates on the dimension's axes / Scale."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-3.0, 3.0, (QUERIES, 4)).astype(np.float32)
    q[:, AXES[d]] = near_integers(rng, QUERIES, d) / np.float32(SCALE)
    return q


def node_probe(zip_path: Path, cases: list, queries: np.ndarray) -> tuple[ProbeResult, dict]:
    """Render every case through the installed node at ``queries`` ((cases, n, 4))."""
    lay = layout(len(cases), queries.shape[1])
    with tempfile.TemporaryDirectory(prefix="cellular-node-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", query_image(queries, len(cases), lay))
        (job / "job.json").write_text(json.dumps({"layout": lay, "cases": cases,
                                                  "zip": str(zip_path)}))
        side = run_bpy_function("tests.bpy_side.node_queries:render", job_dir=str(job),
                                timeout=600)
        pixels = np.load(job / "render.npy")
    values = decode(pixels, len(cases), queries.shape[1], lay)
    combos = [parameters(case) for case in cases]
    return ProbeResult(combos, values, 0.0, side["render_seconds"]), side


@pytest.fixture(scope="module")
def near_integer_render(built_zip):
    cases = _cases()
    queries = np.stack([case_queries(int(c["menus"]["dimensions"][0]), seed=i)
                        for i, c in enumerate(cases)])
    result, side = node_probe(built_zip, cases, queries)
    return cases, queries, result, side


def _failures(result: ProbeResult) -> list:
    failures = []
    for combo, comparison in zip(result.combinations, compare_all(result)):
        if comparison.failing.any():
            failures.append(f"{combo}: {int(comparison.failing.sum())} of "
                            f"{len(comparison.ties)} wrong\n" + comparison.example(2))
    return failures


def test_near_integer_queries_reach_the_installed_node_and_pick_every_variant(near_integer_render):
    cases, queries, result, side = near_integer_render
    assert side["module"] == "bl_ext.user_default.cellular_noise"
    assert set(side["variants"]) == {v.file for v in sv.GROUP_VARIANTS}
    for case, values, sent in zip(cases, result.values, queries):
        d = int(case["menus"]["dimensions"][0])
        seen = np.concatenate([values["Vector"], values["W"][:, None]], axis=1)
        assert np.array_equal(seen.view(np.int32), sent.view(np.int32))  # bit for bit
        cells = seen[:, AXES[d]] * np.float32(SCALE)
        # a renderer's tiny negatives (x - floor(x) rounds to 1) and integers +- ulps
        assert ((cells < 0) & (cells > -2.0 ** -25)).any()
        assert ((cells != np.round(cells)) & (np.abs(cells - np.round(cells)) < 1e-6)
                & (np.round(cells) != 0)).any()


def test_near_integer_queries_agree_with_the_reference_through_the_node(near_integer_render):
    _cases_, _queries, result, _side = near_integer_render
    failures = _failures(result)
    assert not failures, f"{len(failures)} of {len(result.combinations)} cases:\n" + "\n".join(failures)


def test_a_shader_that_lets_the_local_coordinate_reach_1_is_caught(tmp_path):
    """The same queries and check, on the full shader with the fix undone (54dec20's
    local = coord - floor(coord)): it must fail, or the check above proves nothing."""
    source = (REPO / "osl" / sv.FULL.file).read_text()
    undone, count = re.subn(r"min\((coord_[xyzw] - float\(home_[xyzw]\)), LOCAL_MAX\)", r"\1",
                            source)
    assert count == 1 + 2 + 3 + 4, "the query's local coordinate is no longer computed so"
    shader = tmp_path / "local_reaches_1.osl"
    shader.write_text(undone)
    combos = [parameters(c) for c in _cases() if c["menus"]["feature"] in ("F1", "F2")
              and "Detail" not in c["values"]]
    queries = np.stack([case_queries(c["Dimensions"], seed=50 + i) for i, c in enumerate(combos)])
    failing = {c["Dimensions"]: 0 for c in combos}
    for combo, comparison in zip(combos, compare_all(probe(combos, queries, shader_path=shader))):
        failing[combo["Dimensions"]] += int(comparison.failing.sum())
    assert all(failing[d] > 0 for d in (2, 3, 4)), failing


# ---- no reference: the union of the points the node reports ---------------------------

# A plane through the origin as Cycles sees it: rotated (its z a few 1e-8 off 0), and
# flat but moved 1e-9 below z = 0.
PLANES = {"rotated": ((0.3, 0.2, 0.1), (0.0, 0.0, 0.0)), "below": ((0.0, 0.0, 0.0), (0.0, 0.0, -1e-9))}
PLANE_PIXELS = 64
# the settings of the reproduction: the uniform and core variants, 3D and 4D
PLANE_SETTINGS = [dict(dimensions="3D"), dict(dimensions="3D", distance="CHEBYCHEV"),
                  dict(dimensions="3D", distance="MANHATTAN"),
                  dict(dimensions="3D", distance="MANHATTAN", grid="ADAPTIVE"),
                  dict(dimensions="4D"), dict(dimensions="4D", distance="MANHATTAN"),
                  dict(dimensions="4D", distance="MANHATTAN", grid="ADAPTIVE")]
FEATURES = ("F1", "F2", "F3", "F4")
UNION_TOLERANCE = 1e-4  # cell units: float32 distances of points a few cells away


@pytest.fixture(scope="module")
def plane_coordinates(tmp_path_factory) -> dict:
    out = {}
    for name, (rotation, offset) in PLANES.items():
        job = tmp_path_factory.mktemp(f"plane-{name}")
        side = run_bpy_function("tests.bpy_side.node_queries:object_coordinates", job_dir=str(job),
                                size=PLANE_PIXELS, rotation=list(rotation), offset=list(offset),
                                timeout=300)
        coords = np.load(job / "coordinates.npy")
        assert side["covered"] == len(coords) > PLANE_PIXELS ** 2 // 2
        out[name] = coords
    return out


def test_the_planes_give_the_coordinates_of_the_regression(plane_coordinates):
    """Cycles' Object coordinates: z within a few 1e-8 of 0 on the rotated plane, some
    of them negative; exactly -1e-9 (float32) on the moved one."""
    z = plane_coordinates["rotated"][:, 2]
    assert np.abs(z).max() < 1e-6 and ((z < 0) & (z * SCALE > -2.0 ** -25)).any()
    assert (plane_coordinates["below"][:, 2] == np.float32(-1e-9)).all()


def _metric(diff: np.ndarray, distance: str) -> np.ndarray:
    a = np.abs(diff)
    return {"EUCLIDEAN": lambda: np.sqrt((a * a).sum(-1)), "MANHATTAN": lambda: a.sum(-1),
            "CHEBYCHEV": lambda: a.max(-1)}[distance]()


def test_each_f_n_is_the_nth_nearest_of_the_points_the_node_reports(built_zip, plane_coordinates):
    """Both planes' pixels in one case per settings and feature; the union of the points
    reported for F1-F4 at all of them holds each query's four nearest, if they are right."""
    coords = np.concatenate(list(plane_coordinates.values()))
    queries = np.zeros((len(coords), 4), np.float32)
    queries[:, :3] = coords  # W = 0
    cases = [{"menus": dict(settings, feature=feature), "values": {"Scale": SCALE, "Max Depth": 2}}
             for settings in PLANE_SETTINGS for feature in FEATURES]
    result, _side = node_probe(built_zip, cases, np.broadcast_to(queries, (len(cases),) + queries.shape))
    wrong = {}
    for s, settings in enumerate(PLANE_SETTINGS):
        d = int(settings["dimensions"][0])
        distance = settings.get("distance", "EUCLIDEAN")
        values = result.values[s * len(FEATURES):(s + 1) * len(FEATURES)]
        assert all(np.array_equal(v["Vector"], coords) for v in values)
        q = queries[:, :d]
        points = np.unique(np.concatenate([
            np.concatenate([v["Position"], v["OutW"][:, None]], axis=1)[:, :d] for v in values]),
            axis=0)
        # cell units: the node's Position is the point / Scale, its Distance in cells
        nth = np.sort(_metric((q[:, None, :] - points[None, :, :]).astype(np.float64) * SCALE,
                              distance), axis=1)
        for f, v in enumerate(values):
            bad = np.abs(v["Distance"].astype(np.float64) - nth[:, f]) > UNION_TOLERANCE
            wrong[f"{distance} {settings.get('grid', 'UNIFORM')} {d}D F{f + 1}"] = int(bad.sum())
    assert len(wrong) == len(cases) and len(coords) > PLANE_PIXELS ** 2
    assert not any(wrong.values()), {k: v for k, v in wrong.items() if v}
    # and the same renders against the reference model
    failures = _failures(result)
    assert not failures, f"{len(failures)} of {len(cases)} cases:\n" + "\n".join(failures)
