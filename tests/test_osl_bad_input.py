"""Bad input never breaks the shader (issue 3, item 5): NaN/Inf vectors (made with math
nodes, as a user could), coordinates of 1e7, Scale 0 or negative, NaN/Inf settings, menu
codes no menu offers (out of range, or reserved if any is), MaxDepth out of range,
Randomness outside [0, 1], Exponent <= 0, octaves out of range (Detail, Roughness,
Lacunarity, Normalize) and Smoothness out of range, for the second-pass features too.

All cases share one render. Each must finish quickly, give finite outputs, and equal
the reference, which documents the values (generator.reference.sanitize: out-of-range
settings fall back to defined ones; query_points: non-finite coordinates become 0). A
menu code must also render exactly as the code addon/vocabulary.py says it means."""
from __future__ import annotations

import numpy as np
import pytest

import generator.reference  # noqa: F401 (a broken reference fails this suite, never skips it)
from addon import vocabulary as vocab
from tests.probe.cache import compare_all
from tests.probe.runner import probe

QUERIES = 200
NAN, INF = float("nan"), float("inf")
RENDER_SECONDS_LIMIT = 120.0  # a hang detector: the render (mostly JIT) took 13.5 s here
OUTPUTS = ("Distance", "Color", "Position", "OutW", "Random", "Radius")

CASES = {
    "x NaN": {"poison": {"x": "nan"}},
    "y +Inf": {"poison": {"y": "inf"}},
    "z -Inf, 4D": {"poison": {"z": "-inf"}, "Dimensions": 4},
    "W NaN, 4D": {"poison": {"w": "nan"}, "Dimensions": 4},
    "all NaN, adaptive": {"poison": {a: "nan" for a in "xyzw"}, "Dimensions": 4, "Grid": 1},
    "coordinates 1e7": {"offset": 1e7},
    "coordinates -1e7, 4D adaptive": {"offset": -1e7, "Dimensions": 4, "Grid": 1},
    "Scale 0": {"Scale": 0.0},
    "Scale -5": {"Scale": -5.0},
    "Scale -5, adaptive": {"Scale": -5.0, "Grid": 1, "DensityGradient": (0.3, 0.0, 0.0)},
    # Non-finite settings, linked (from face attributes): each takes its if_not_finite.
    "Scale NaN, adaptive": {"Scale": NAN, "Grid": 1, "DensityGradient": (0.3, 0.0, 0.0)},
    "Scale +Inf": {"Scale": INF},
    "Randomness NaN": {"Randomness": NAN},
    "Exponent -Inf": {"Metric": 3, "Exponent": -INF},
    "SplitProbability NaN, DensityOffset +Inf": {"Grid": 1, "SplitProbability": NAN,
                                                 "DensityOffset": INF},
    "DensityGradient NaN, adaptive": {"Grid": 1, "DensityGradient": (NAN, INF, 0.0)},
    "MaxDepth -2": {"Grid": 1, "MaxDepth": -2},
    "MaxDepth 50": {"Grid": 1, "MaxDepth": 50, "SplitProbability": 1.0},
    "SplitProbability 3": {"Grid": 1, "SplitProbability": 3.0},
    "Randomness -0.5": {"Randomness": -0.5},
    "Randomness 1.5": {"Randomness": 1.5, "Feature": 3},
    "Exponent 0": {"Metric": 3, "Exponent": 0.0},
    "Exponent -2": {"Metric": 3, "Exponent": -2.0, "Feature": 4},
    "Exponent 1e-6, 4D": {"Metric": 3, "Exponent": 1e-6, "Dimensions": 4},
    "Exponent 1e6": {"Metric": 3, "Exponent": 1e6},
    "Detail NaN, Roughness -1": {"Detail": NAN, "Roughness": -1.0},
    "Detail 40, Lacunarity 0, Roughness 1, Normalize, edge": {
        "Detail": 40.0, "Lacunarity": 0.0, "Roughness": 1.0, "Normalize": 1, "Feature": 6},
    "Detail 15, Lacunarity 1e6, 2D": {"Detail": 15.0, "Lacunarity": 1e6, "Dimensions": 2},
    "Lacunarity NaN, Detail 2.5, F2": {"Lacunarity": NAN, "Detail": 2.5, "Feature": 1},
    "Roughness +Inf, Detail 1.5, smooth adaptive": {"Roughness": INF, "Detail": 1.5,
                                                    "Feature": 5, "Grid": 1},
    "Normalize 7, Detail 1.5": {"Normalize": 7, "Detail": 1.5, "Feature": 3},
    "Smoothness NaN": {"Feature": 5, "Smoothness": NAN},
    "Smoothness 9, 4D adaptive": {"Feature": 5, "Smoothness": 9.0, "Dimensions": 4,
                                  "Grid": 1},
    "Smoothness -3": {"Feature": 5, "Smoothness": -3.0},
    "N-Sphere Radius, Scale 0": {"Feature": 7, "Scale": 0.0},
    "Distance to Edge, Randomness 0": {"Feature": 6, "Randomness": 0.0},
    "N-Sphere Radius, Randomness 0, adaptive": {"Feature": 7, "Randomness": 0.0, "Grid": 1},
}


def menu_codes_to_try(setting: vocab.MenuSetting) -> list[int]:
    """Every reserved code (none is left), the codes just outside all named ones, and
    huge ones."""
    named = [c.code for c in setting.choices] + [r.code for r in setting.reserved]
    codes = sorted({*(r.code for r in setting.reserved), min(named) - 1, max(named) + 1,
                    -10 ** 9, 10 ** 9})
    assert len(codes) >= 4, setting.keyword
    return codes


# One case per code, the other settings at their defaults; MENU_MEANING names the case
# that sets the code the vocabulary says it means (itself once a reserved code is built).
MENU_CASES, MENU_MEANING = {}, {}
for _setting in vocab.MENU_SETTINGS:
    for _code in menu_codes_to_try(_setting):
        _name = f"{_setting.parameter} {_code}"
        MENU_CASES[_name] = {_setting.parameter: _code}
        _meaning = f"{_setting.parameter} means {_setting.sanitize(_code)}"
        CASES.setdefault(_meaning, {_setting.parameter: _setting.sanitize(_code)})
        MENU_MEANING[_name] = _meaning
CASES.update(MENU_CASES)


def case_queries(rng) -> np.ndarray:
    """(cases, n, 4): random queries in [-2, 2], shifted by a case's offset."""
    base = rng.uniform(-2.0, 2.0, size=(QUERIES, 4))
    return np.stack([base + case.get("offset", 0.0) for case in CASES.values()]).astype(np.float32)


@pytest.fixture(scope="module")
def bad_input():
    combos = [{k: v for k, v in case.items() if k != "offset"} for case in CASES.values()]
    result = probe(combos, case_queries(np.random.default_rng(3)), timeout=300)
    return result, compare_all(result)


@pytest.mark.slow
def test_render_finishes_quickly(bad_input):
    bad_input = bad_input[0]
    assert bad_input.render_seconds < RENDER_SECONDS_LIMIT, (
        f"{len(CASES)} bad-input cases took {bad_input.render_seconds:.1f} s to render")


@pytest.mark.slow
def test_non_finite_inputs_reach_the_node(bad_input):
    """The math-node trick really feeds NaN/Inf (else the NaN cases test nothing)."""
    for (name, case), values in zip(CASES.items(), bad_input[0].values):
        for axis, kind in case.get("poison", {}).items():
            seen = values["W"] if axis == "w" else values["Vector"][:, "xyz".index(axis)]
            want = np.isnan(seen) if kind == "nan" else seen == float(kind)
            assert want.all(), f"{name}: the node saw {seen[:3]} for {axis}, not {kind}"


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_outputs_are_finite(bad_input, name):
    values = bad_input[0].values[list(CASES).index(name)]
    bad = [out for out in OUTPUTS if not np.isfinite(values[out]).all()]
    assert not bad, f"{name}: non-finite {bad}, e.g. " + ", ".join(
        f"{out}={values[out][~np.isfinite(values[out]).reshape(len(values[out]), -1).all(1)][0]}"
        for out in bad)


# At |Vector * Scale| ~ 5e7 the float spacing is 4 cells: the shader's float32 cannot
# place a point inside a cell and the float64 reference does not model that. There only
# the documented behaviour is promised (README, Semantics: finite and deterministic):
# test_outputs_are_finite checks it here, tests/test_reference_bad_input.py for the reference.
FLOAT32_LIMITED = {"coordinates 1e7", "coordinates -1e7, 4D adaptive"}


@pytest.mark.slow
@pytest.mark.parametrize("name", [name for name in CASES if name not in FLOAT32_LIMITED])
def test_outputs_are_the_references(bad_input, name):
    comparison = bad_input[1][list(CASES).index(name)]
    failing = int(comparison.failing.sum())
    assert failing == 0, (
        f"{name}: {failing} of {QUERIES} queries differ from the "
        f"reference:\n{comparison.example(2)}")


@pytest.mark.slow
@pytest.mark.parametrize("name", list(MENU_CASES))
def test_menu_codes_render_as_the_code_they_mean(bad_input, name):
    """The shader follows addon/vocabulary.py: a code no choice has means the default."""
    values = bad_input[0].values
    given, meant = values[list(CASES).index(name)], values[list(CASES).index(MENU_MEANING[name])]
    differ = [out for out in OUTPUTS if not np.array_equal(given[out], meant[out], equal_nan=True)]
    assert not differ, f"{name} does not render as {MENU_MEANING[name]}: {differ} differ"
