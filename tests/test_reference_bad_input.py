"""Bad input gives defined, finite, documented results (the shader does the same)."""
import numpy as np
import pytest

from addon import vocabulary as vocab
from addon.vocabulary import EXPONENT_RANGE, MAX_DEPTH
from generator.reference import Settings, evaluate, sanitize

RNG = np.random.default_rng(2)
V = RNG.uniform(-3, 3, (200, 3))
W = RNG.uniform(-3, 3, 200)


def _finite(out):
    for name, value in out.items():
        assert np.all(np.isfinite(value)), name


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_coordinates_are_taken_as_the_origin(bad):
    v = V.copy()
    v[:50, 1] = bad
    for d in (2, 3, 4):
        s = Settings(dimensions=d, feature=2, grid=1)
        out = evaluate(v, W, s)
        _finite(out)
        fixed = v.copy()
        fixed[:50, 1] = 0.0
        assert np.array_equal(out["distance"], evaluate(fixed, W, s)["distance"])


def test_huge_coordinates_give_finite_deterministic_values():
    v = V + 1e7
    for d in (2, 3, 4):
        s = Settings(dimensions=d, feature=3)
        a, b = evaluate(v, W + 1e7, s), evaluate(v, W + 1e7, s)
        _finite(a)
        assert np.array_equal(a["distance"], b["distance"])


def test_scale_zero_is_the_value_at_the_origin_and_negative_scale_mirrors():
    out = evaluate(V, W, Settings(scale=0.0))
    _finite(out)
    assert np.all(out["distance"] == out["distance"][0])
    assert np.all(out["position"] == 0.0)
    mirrored = evaluate(-V, W, Settings(scale=5.0))["distance"]
    assert np.allclose(evaluate(V, W, Settings(scale=-5.0))["distance"], mirrored)


def test_randomness_zero_puts_points_at_cell_centres():
    q = V * 5.0
    nearest_centre = np.floor(q) + 0.5
    expected = np.linalg.norm(q - nearest_centre, axis=1)
    for r in (0.0, -1.0):
        out = evaluate(V, W, Settings(randomness=r))
        assert np.allclose(out["distance"], expected, atol=1e-6)
    assert np.array_equal(evaluate(V, W, Settings(randomness=7.0))["distance"],
                          evaluate(V, W, Settings(randomness=1.0))["distance"])


def _means_the_same(given: dict, means: dict) -> None:
    assert sanitize(Settings(**given)) == sanitize(Settings(**means))
    out = evaluate(V, W, Settings(**given))
    _finite(out)
    assert np.array_equal(out["distance"], evaluate(V, W, Settings(**means))["distance"])


def _not_offered() -> list:
    """Per menu, the codes just outside its offered ones and a huge one (no code is
    reserved any more; a reserved one would join here)."""
    cases = []
    for setting in vocab.MENU_SETTINGS:
        codes = [c.code for c in setting.choices]
        for code in (min(codes) - 1, max(codes) + 1, 10 ** 6,
                     *(r.code for r in setting.reserved)):
            cases.append({vocab.snake(setting.parameter): code})
    return cases


# Codes that no menu offers mean the menu's default (vocabulary rule).
@pytest.mark.parametrize("given", _not_offered(), ids=str)
def test_menu_codes_not_offered_mean_the_default(given):
    (name, code), = given.items()
    setting = vocab.MENU_BY_PARAMETER[next(p for p in vocab.MENU_BY_PARAMETER
                                           if vocab.snake(p) == name)]
    assert setting.by_code(code) is None, "the case must use a code the menu does not offer"
    _means_the_same(given, {name: setting.default_code})


@pytest.mark.parametrize("given, means", [
    (dict(grid=1, max_depth=40), dict(grid=1, max_depth=MAX_DEPTH)),
    (dict(grid=1, max_depth=-4), dict(grid=1, max_depth=0)),
    (dict(metric=3, exponent=0.0), dict(metric=3, exponent=EXPONENT_RANGE[0])),
    (dict(metric=3, exponent=-2.0), dict(metric=3, exponent=EXPONENT_RANGE[0])),
    (dict(metric=3, exponent=1e9), dict(metric=3, exponent=EXPONENT_RANGE[1])),
    (dict(grid=1, split_probability=3.0), dict(grid=1, split_probability=1.0)),
    (dict(detail=40.0), dict(detail=15.0)),
    (dict(detail=-2.0, roughness=0.7), dict(detail=0.0, roughness=0.7)),
    (dict(detail=np.nan), dict(detail=0.0)),
    (dict(detail=1.5, roughness=3.0), dict(detail=1.5, roughness=1.0)),
    (dict(detail=1.5, roughness=np.inf), dict(detail=1.5, roughness=0.5)),
    (dict(detail=1.5, lacunarity=-4.0), dict(detail=1.5, lacunarity=0.0)),
    (dict(detail=1.5, lacunarity=np.nan), dict(detail=1.5, lacunarity=2.0)),
    (dict(feature=5, smoothness=7.0), dict(feature=5, smoothness=1.0)),
    (dict(feature=5, smoothness=-1.0), dict(feature=5, smoothness=0.0)),
    (dict(feature=5, smoothness=np.nan), dict(feature=5, smoothness=1.0)),
    (dict(detail=1.5, normalize=9), dict(detail=1.5, normalize=1)),
    (dict(feature=6, metric=2), dict(feature=6, metric=0)),   # Euclidean only
    (dict(feature=7, metric=3), dict(feature=7, metric=0)),
])
def test_numbers_outside_their_range_are_clamped(given, means):
    _means_the_same(given, means)


@pytest.mark.parametrize("feature", range(8))
def test_degenerate_octaves_stay_finite(feature):
    """Lacunarity 0 (every octave after the first at the origin, octave scale 0) with
    Roughness 1 and Normalize, and Lacunarity 1000 (octave scales overflow float32):
    finite outputs, for every feature."""
    for lacunarity in (0.0, 1000.0):
        _finite(evaluate(V, W, Settings(feature=feature, detail=15.0, roughness=1.0,
                                        lacunarity=lacunarity, normalize=1)))


def test_seed_changes_the_pattern_and_settings_do_not_leak_between_calls():
    a = evaluate(V, W, Settings(seed=0))["distance"]
    b = evaluate(V, W, Settings(seed=1))["distance"]
    assert np.mean(a == b) < 0.1
    assert np.array_equal(a, evaluate(V, W, Settings(seed=0))["distance"])
