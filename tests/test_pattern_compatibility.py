"""The pattern of released settings never changes silently.

tests/data/pattern-1.json holds the reference outputs at fixed points for a set of
settings, written when version 1 was released. A change to the hash, the tables' use,
the feature-point formula or the sanitising of inputs that moves any value fails here.
If the change is meant (a new major version, said in the release notes), rewrite the
file with CELLULAR_UPDATE_PATTERN=1 and commit it with that explanation.
"""
import json
import os
from pathlib import Path

import numpy as np
import pytest

from generator.reference import Settings, evaluate

SNAPSHOT = Path(__file__).parent / "data" / "pattern-1.json"
SETTINGS = {
    "3D F1": Settings(),
    "2D F2 manhattan mcg seed 7": Settings(dimensions=2, feature=1, metric=1, hash=1, seed=7),
    "4D F4 minkowski": Settings(dimensions=4, feature=3, metric=3, exponent=1.5),
    "3D F2-F1 adaptive": Settings(feature=4, grid=1, max_depth=3, split_probability=0.6),
    "2D F3 adaptive density": Settings(dimensions=2, feature=2, grid=1, density_offset=0.3,
                                       density_gradient=(0.4, 0.0, 0.0), randomness=0.7),
}


def _points():
    rng = np.random.default_rng(20190117)  # fixed forever: part of the snapshot
    return rng.uniform(-4.0, 4.0, (64, 3)), rng.uniform(-4.0, 4.0, 64)


def _current() -> dict:
    vectors, w = _points()
    return {name: {key: np.round(np.asarray(value, dtype=np.float64), 9).tolist()
                   for key, value in evaluate(vectors, w, s).items()}
            for name, s in SETTINGS.items()}


def test_released_patterns_are_unchanged():
    current = _current()
    if os.environ.get("CELLULAR_UPDATE_PATTERN") == "1":
        SNAPSHOT.write_text(json.dumps(current, indent=0, sort_keys=True) + "\n")
        pytest.skip("pattern snapshot rewritten (CELLULAR_UPDATE_PATTERN=1)")
    assert SNAPSHOT.exists(), f"{SNAPSHOT} is missing: CELLULAR_UPDATE_PATTERN=1 writes it"
    stored = json.loads(SNAPSHOT.read_text())
    assert stored.keys() == current.keys()
    for name in stored:
        for key in stored[name]:
            np.testing.assert_allclose(current[name][key], stored[name][key], rtol=0,
                                       atol=1e-7, err_msg=f"{name}: {key} changed")
