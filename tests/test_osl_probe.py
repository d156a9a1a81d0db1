"""The probe reads back exactly what the Script node saw and returned.

A test shader with the cellular_noise interface copies its inputs to its outputs, so the
expected read-back is known independently of any noise code.
"""
from __future__ import annotations

import numpy as np
import pytest

from addon import vocabulary as vocab
from generator import emit_osl
from tests.probe.encoding import settings_of
from tests.probe.runner import probe

# The shipped shader's parameters (from addon/vocabulary.py, as the generator writes
# them), for the test shaders below that stand in for it.
SIGNATURE = (emit_osl._code_constants() + "shader cellular_noise(\n"
             + "\n".join(emit_osl._parameter_declaration(name) for name in vocab.SHADER_INPUTS)
             + """
    output float Distance = 0.0, output color Color = color(0.0),
    output point Position = point(0.0), output float OutW = 0.0, output float Radius = 0.0,
    output float Random = 0.0)
""")

ECHO_OSL = SIGNATURE + """{
    Distance = Scale;
    Color = color(Vector[0], Vector[1], Vector[2]);
    Position = point(Randomness, Exponent, SplitProbability) + DensityGradient * 1000.0;
    OutW = W * DensityOffset;
    // dyadic test values: every sum below is exact in float32
    Radius = Detail + 16.0 * Lacunarity + 256.0 * Smoothness + 4096.0 * Roughness + 65536.0 * Normalize;
    Random = Seed + 16 * (Metric + 4 * (Grid + 2 * (MaxDepth + 8 * (Hash + 2 * Traversal))));
}
"""

COMBOS = [
    {},
    {"Scale": -3.25, "Randomness": 0.125, "Exponent": 7.5, "Seed": 12345, "Metric": 3,
     "Grid": 1, "MaxDepth": 4, "Hash": 1, "Traversal": 1, "Dimensions": 4, "Feature": 4,
     "SplitProbability": 0.3, "DensityGradient": (0.5, -0.25, 2.0), "DensityOffset": -2.0,
     "Detail": 2.5, "Roughness": 0.75, "Lacunarity": 3.0, "Smoothness": 0.25, "Normalize": 1},
    {"Dimensions": -1, "Feature": 99, "Scale": 0.0},
]
# Exact float32 values, including signed zero, tiny, huge and non-dyadic ones.
QUERIES = np.array([[-1.5, 2.25, -0.0, -7.0], [1e7, -1e7, 3e-30, 0.1],
                    [np.nextafter(np.float32(1), np.float32(2)), 1 / 3, -2 / 3, 1e-38],
                    [123456.789, -0.3, 0.7, 5.0]], dtype=np.float32)


def echo_path(tmp_path):
    path = tmp_path / "echo.osl"
    path.write_text(ECHO_OSL)
    return path


def expected_outputs(settings: dict, queries: np.ndarray) -> dict:
    s = {k: np.float32(v) for k, v in settings.items() if not isinstance(v, str)}
    code = s["Seed"] + 16 * (s["Metric"] + 4 * (s["Grid"] + 2 * (s["MaxDepth"] + 8 * (
        s["Hash"] + 2 * s["Traversal"]))))
    position = (np.array([s["Randomness"], s["Exponent"], s["SplitProbability"]], np.float32)
                + s["DensityGradient"] * np.float32(1000.0))
    n = len(queries)
    return {"Vector": queries[:, :3], "W": queries[:, 3],
            "Distance": np.full(n, s["Scale"]), "Color": queries[:, :3],
            "Position": np.tile(position, (n, 1)), "OutW": queries[:, 3] * s["DensityOffset"],
            "Random": np.full(n, code, np.float32),
            "Radius": np.full(n, s["Detail"] + 16 * s["Lacunarity"] + 256 * s["Smoothness"]
                              + 4096 * s["Roughness"] + 65536 * s["Normalize"], np.float32),
            "Dimensions": np.full(n, s["Dimensions"]), "Feature": np.full(n, s["Feature"])}


def assert_exact(values: dict, expected: dict, label: str) -> None:
    for name, want in expected.items():
        got = values[name]
        same = np.array_equal(np.asarray(got, np.float32).view(np.int32),
                              np.asarray(want, np.float32).view(np.int32))
        assert same or np.array_equal(got, want), f"{label} {name}: read {got}, expected {want}"


@pytest.mark.bpy45
@pytest.mark.parametrize("constant_settings", [False, True])
def test_probe_reads_back_inputs_and_outputs_exactly(tmp_path, constant_settings):
    result = probe(COMBOS, QUERIES, shader_path=echo_path(tmp_path),
                   constant_settings=constant_settings)
    for combo, values in zip(COMBOS, result.values):
        assert_exact(values, expected_outputs(settings_of(combo), QUERIES), str(combo))


@pytest.mark.bpy45
def test_probe_reports_non_finite_values(tmp_path):
    """Inf and NaN made with math nodes reach the node and are read back as such."""
    poison = {"x": "nan", "y": "inf", "w": "-inf"}
    result = probe([{"poison": poison}], QUERIES[:2], shader_path=echo_path(tmp_path))
    values = result.values[0]
    assert np.isnan(values["Vector"][:, 0]).all() and np.isnan(values["Color"][:, 0]).all()
    assert (values["Vector"][:, 1] == np.inf).all() and (values["W"] == -np.inf).all()
    assert np.array_equal(values["Vector"][:, 2], QUERIES[:2, 2])


def test_probe_distinguishes_per_query_positions(tmp_path):
    """Many queries per tile, several tiles: each pixel reads its own query."""
    rng = np.random.default_rng(7)
    queries = rng.normal(size=(500, 4)).astype(np.float32)
    result = probe([{}, {"Seed": 1}, {"Seed": 2}], queries, shader_path=echo_path(tmp_path))
    for values in result.values:
        assert np.array_equal(values["Vector"], queries[:, :3])
        assert np.array_equal(values["W"], queries[:, 3])


COPY_OSL = SIGNATURE + """{
    // each float setting copied to one output: no arithmetic, so any value reads back
    Distance = Lacunarity;
    Random = Roughness;
    Color = color(Detail, Smoothness, Randomness);
    Position = point(Exponent, SplitProbability, DensityOffset);
    Radius = Scale;
}
"""
# Float settings that (x + x + x) * 0.33333334 in float32 does not give back: what the
# Attribute node's Fac makes of a FLOAT attribute (the average of the three channels it
# fills with it). Lacunarity 2.2 came to the shader as 2.2000003 that way, and moved the
# 4th octave's coordinates of a 4D query by 3e-5 cells (make test-exhaustive's case).
NOT_EXACT_IN_THIRDS = {"Lacunarity": 2.2, "Roughness": 0.4, "Detail": 3.7, "Smoothness": 0.8,
                       "Randomness": 0.1, "Exponent": 1.7, "SplitProbability": 0.2,
                       "DensityOffset": 0.1, "Scale": 4.4}


def test_the_thirds_rule_holds_for_the_test_values():
    """Each value is one the Attribute node's Fac would change (the test below can fail)."""
    f = np.float32
    for name, value in NOT_EXACT_IN_THIRDS.items():
        x = f(value)
        assert f(f(f(x + x) + x) * f(1.0 / 3.0)) != x, name


@pytest.mark.bpy45
def test_probe_passes_float_settings_exactly(tmp_path):
    """Settings from face attributes reach the node as the float32 of the setting."""
    path = tmp_path / "copy.osl"
    path.write_text(COPY_OSL)
    values = probe([NOT_EXACT_IN_THIRDS], QUERIES, shader_path=path).values[0]
    s = {k: np.float32(v) for k, v in NOT_EXACT_IN_THIRDS.items()}
    expected = {"Distance": s["Lacunarity"], "Random": s["Roughness"],
                "Color": [s["Detail"], s["Smoothness"], s["Randomness"]],
                "Position": [s["Exponent"], s["SplitProbability"], s["DensityOffset"]],
                "Radius": s["Scale"]}
    n = len(QUERIES)
    assert_exact(values, {k: np.asarray(np.broadcast_to(np.float32(v), (n,) + np.shape(v)))
                          for k, v in expected.items()}, "float settings")
