"""Comparing what the shader returned in Cycles with the reference model."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from addon import vocabulary as vocab

DISTANCE_TOLERANCE = 1e-4   # absolute, in cell units
# OSL's pow() is a fast approximation (docs/design.md#approximate-pow): a Minkowski
# distance sums d powers and takes a 1/p power of the sum, so with p < 1 its error
# reached 1.6e-4 at distance 0.7 (measured).
MINKOWSKI_TOLERANCE = 5e-4  # relative to max(1, distance)
ROUNDING_TOLERANCE = 1e-5   # relative (absolute near 0) for Position, W, Color, Random
# reference output key -> probe result key
OUTPUT_KEYS = {"distance": "Distance", "color": "Color", "position": "Position",
               "w": "OutW", "random": "Random", "radius": "Radius", "tie_margin": "TieMargin"}


def reference_settings(settings: dict):
    from generator.reference import Settings
    return Settings(**{vocab.snake(name): (tuple(value) if isinstance(value, (list, tuple))
                                     else value) for name, value in settings.items()})


def reference_outputs(values: dict, settings: dict) -> dict:
    """The reference at the Vector and W the shader saw, keyed like the probe results."""
    from generator.reference import evaluate, has_octaves, sanitize
    s = reference_settings(settings)
    # with octaves, a tie in any octave can change the outputs: the reference says where
    out = evaluate(values["Vector"].astype(np.float64), values["W"].astype(np.float64), s,
                   margins=has_octaves(sanitize(s)))
    return {OUTPUT_KEYS[key]: np.asarray(value) for key, value in out.items()}


def _rows(mask: np.ndarray) -> np.ndarray:
    return mask if mask.ndim == 1 else mask.any(axis=1)


def differs(a: np.ndarray, b: np.ndarray, tolerance: float, relative: bool) -> np.ndarray:
    """Per query: a and b differ by more than tolerance (NaN differs from everything)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1.0) if relative else 1.0
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(a - b) <= tolerance * scale)
    return _rows(bad & ~(a == b))


def metric_distance(diff: np.ndarray, settings) -> np.ndarray:
    """Distance of difference vectors (n, d) in the (sanitised) metric of ``settings``."""
    from generator.metrics import Metric
    metric = Metric(settings.metric, settings.exponent)
    return metric.distance(metric.value(diff))


def tie_queries(values: dict, ref: dict, settings: dict) -> np.ndarray:
    """Queries where the shader's feature point is as close as the reference's: a tie.

    The shader's Position (and OutW) is a feature point; if its distance to the query
    equals the reference's distance to the point it chose (F_n, or F1 for F2-F1), both
    points are equally close and either is a correct answer."""
    from generator.reference import query_points, sanitize
    s = sanitize(reference_settings(settings))
    q = query_points(values["Vector"], values["W"], s)
    scale = np.float64(s.scale)
    def coordinates(outputs):  # the point's coordinates: 1D's is on W alone
        if s.dimensions == 1:
            return np.asarray(outputs["OutW"], dtype=np.float64)[:, None]
        both = np.concatenate([outputs["Position"], outputs["OutW"][:, None]], axis=1)
        return both[:, :s.dimensions]
    point, ref_point = coordinates(values), coordinates(ref)
    mine = metric_distance(point * scale - q, s)
    theirs = metric_distance(ref_point * scale - q, s)
    with np.errstate(invalid="ignore"):
        return np.abs(mine - theirs) <= DISTANCE_TOLERANCE


@dataclass
class Comparison:
    settings: dict
    bad: dict            # output name -> per-query mask of disagreements (ties excluded)
    ties: np.ndarray     # per-query mask: a different but equally close point was chosen
    values: dict
    reference: dict

    def __repr__(self):
        return f"Comparison({self.settings}, failing={int(self.failing.sum())})"

    @property
    def failing(self) -> np.ndarray:
        return np.any(list(self.bad.values()), axis=0)

    def example(self, limit: int = 3) -> str:
        lines = []
        for i in np.nonzero(self.failing)[0][:limit]:
            names = [name for name, mask in self.bad.items() if mask[i]]
            lines.append(f"  settings {self.settings}\n  Vector {self.values['Vector'][i].tolist()}"
                         f" W {float(self.values['W'][i])}: "
                         + "; ".join(f"{name} osl={np.asarray(self.values[name][i]).tolist()}"
                                     f" ref={np.asarray(self.reference[name][i]).tolist()}"
                                     for name in names))
        return "\n".join(lines)


EXACT_OUTPUTS = ("Position", "OutW", "Color", "Random")


def compare(values: dict, settings: dict, ref: dict | None = None) -> Comparison:
    """Compare one combination's probe values with the reference (or with ``ref``)."""
    ref = reference_outputs(values, settings) if ref is None else ref
    from generator.metrics import MINKOWSKI
    from generator.reference import SMOOTH_F1, sanitize
    s = sanitize(reference_settings(settings))
    tolerance = ROUNDING_TOLERANCE
    smooth = s.feature == SMOOTH_F1 and s.smoothness > 0.0
    if smooth:
        # weighted means whose weights (1 - t)^2 carry the distances' error times 2 / s
        base = MINKOWSKI_TOLERANCE if s.metric == MINKOWSKI else ROUNDING_TOLERANCE
        tolerance = base * 4.0 / (s.smoothness / 2.0)
    exact = {name: differs(values[name], ref[name], tolerance, True)
             for name in EXACT_OUTPUTS}
    from generator.reference import BLENDER_HASHES, DISTANCE_TO_EDGE, N_SPHERE_RADIUS
    if s.hash in BLENDER_HASHES and s.feature in (DISTANCE_TO_EDGE, N_SPHERE_RADIUS):
        # Blender leaves Position at its default, the shading point P: not the reference's
        # to know (it returns the Vector), so it is not compared
        exact["Position"] = np.zeros(len(exact["Position"]), bool)
    # A tie: another cell (other Color or Random) whose point is as close. A moved point
    # of the same cell is never a tie. Smooth F1 weighs both points of a tie alike.
    other_cell = exact["Color"] | exact["Random"]
    ties = other_cell & tie_queries(values, ref, settings) & (not smooth)
    if "TieMargin" in ref:  # octaves: a tie in one of them (the final Position tells none)
        moved = exact["Position"] | exact["OutW"] | other_cell
        ties = ties | (moved & (ref["TieMargin"] <= DISTANCE_TOLERANCE))
    if s.metric == MINKOWSKI:
        distance_bad = differs(values["Distance"], ref["Distance"], MINKOWSKI_TOLERANCE, True)
    else:
        distance_bad = differs(values["Distance"], ref["Distance"], DISTANCE_TOLERANCE, False)
    bad = {"Distance": distance_bad}
    bad.update({name: mask & ~ties for name, mask in exact.items()})
    # N-Sphere Radius: of the nearest point, so a tie of F1 may change it too
    bad["Radius"] = differs(values["Radius"], ref["Radius"], DISTANCE_TOLERANCE, False) & ~ties
    return Comparison(settings, bad, ties, values, ref)
