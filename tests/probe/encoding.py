"""What the probe sends to Cycles and reads back, as plain arrays (no bpy).

The settings reach the Script node from face attributes of one mesh (one quad per
combination and output group); the query positions come from a 32-bit float image, one
texel per pixel; each query is shaded in ``len(GROUPS)`` pixels, each emitting three
floats, with non-finite values coded as sentinels by the selector shader.
"""
from __future__ import annotations

import math

import numpy as np

from addon import vocabulary as vocab

# Script-node inputs fed by the probe, with their OSL type ("int", "float", "vector"),
# and their defaults: every setting of the shader (addon/vocabulary.py).
SETTINGS = {name: vocab.shader_type(name) for name in vocab.shader_defaults()}
DEFAULTS = vocab.shader_defaults()
# The string inputs (the density image) are typed on the Script node, not face attributes:
# every combination of one probe render shares them (``shared_strings``).
STRINGS = tuple(name for name, kind in SETTINGS.items() if kind == "string")
# What each pixel group emits: three floats named (probe result key, component).
GROUPS = (
    (("Vector", 0), ("Vector", 1), ("Vector", 2)),
    (("W", 0), ("Distance", 0), ("Random", 0)),
    (("Color", 0), ("Color", 1), ("Color", 2)),
    (("Position", 0), ("Position", 1), ("Position", 2)),
    (("OutW", 0), ("Dimensions", 0), ("Feature", 0)),
    (("Radius", 0), ("Radius", 0), ("Radius", 0)),
)
RESULT_WIDTH = {"Vector": 3, "W": 1, "Distance": 1, "Random": 1, "Color": 3,
                "Position": 3, "OutW": 1, "Dimensions": 1, "Feature": 1, "Radius": 1}
# Multipliers of inf (1e30 * 1e30) that make a non-finite input component.
POISON = {"inf": 1.0, "-inf": -1.0, "nan": 0.0}
# Codes the selector emits for non-finite values (decoded back by ``decode``).
SENTINELS = {"nan": 3.0e30, "inf": 5.0e30, "-inf": -5.0e30}

SELECTOR_OSL = """
// The film writes non-finite values as 0: emit them as sentinel codes instead.
float code(float x)
{
    if (isnan(x)) return %r;
    if (isinf(x)) return x > 0 ? %r : %r;
    return x;
}
color coded(float a, float b, float c) { return color(code(a), code(b), code(c)); }

shader probe_select(float Group = 0, vector VectorIn = 0, float WIn = 0,
    float Distance = 0, color Color = 0, point Position = 0, float OutW = 0,
    float Random = 0, float Dimensions = 0, float Feature = 0, float Radius = 0,
    output color Out = 0)
{
    if (Group < 0.5) Out = coded(VectorIn[0], VectorIn[1], VectorIn[2]);
    else if (Group < 1.5) Out = coded(WIn, Distance, Random);
    else if (Group < 2.5) Out = coded(Color[0], Color[1], Color[2]);
    else if (Group < 3.5) Out = coded(Position[0], Position[1], Position[2]);
    else if (Group < 4.5) Out = coded(OutW, Dimensions, Feature);
    else Out = coded(Radius, Radius, Radius);
}
""" % (SENTINELS["nan"], SENTINELS["inf"], SENTINELS["-inf"])



def settings_of(combination: dict) -> dict:
    """The full settings of a combination: DEFAULTS overridden by its shader inputs."""
    unknown = set(combination) - set(SETTINGS) - {"poison"}
    if unknown:
        raise KeyError(f"unknown shader inputs {sorted(unknown)}")
    return {name: combination.get(name, DEFAULTS[name]) for name in SETTINGS}


def shared_strings(combinations: list) -> dict:
    """The string inputs of the combinations, which one material must share."""
    strings = {name: {settings_of(c)[name] for c in combinations} for name in STRINGS}
    for name, values in strings.items():
        if len(values) > 1:
            raise ValueError(f"the combinations of one probe render need one {name}: {values}")
    return {name: values.pop() if values else DEFAULTS[name] for name, values in strings.items()}


def layout(n_combinations: int, n_queries: int) -> dict:
    """Pixel layout: one square tile of side ``tile`` per (combination, group)."""
    tile = max(1, math.ceil(math.sqrt(n_queries)))
    blocks = n_combinations * len(GROUPS)
    columns = max(1, min(blocks, math.ceil(math.sqrt(blocks))))
    rows = math.ceil(blocks / columns)
    return {"tile": tile, "columns": columns, "rows": rows,
            "width": columns * tile, "height": rows * tile}


def block_origin(block: int, lay: dict) -> tuple[int, int]:
    return (block % lay["columns"]) * lay["tile"], (block // lay["columns"]) * lay["tile"]


def tile_query_index(lay: dict, n_queries: int) -> np.ndarray:
    """(tile, tile) index of the query shaded in each pixel of a tile (padding repeats)."""
    index = np.arange(lay["tile"] * lay["tile"]).reshape(lay["tile"], lay["tile"])
    return np.minimum(index, n_queries - 1)


def query_image(queries: np.ndarray, n_combinations: int, lay: dict) -> np.ndarray:
    """(height, width, 4) float32 texels: x, y, z, w of the query shaded in each pixel.

    ``queries`` is (n, 4) shared by all combinations or (combinations, n, 4)."""
    queries = np.asarray(queries, dtype=np.float32)
    if queries.ndim == 2:
        queries = np.broadcast_to(queries, (n_combinations,) + queries.shape)
    index = tile_query_index(lay, queries.shape[1])
    image = np.zeros((lay["height"], lay["width"], 4), dtype=np.float32)
    for combo in range(n_combinations):
        for group in range(len(GROUPS)):
            x0, y0 = block_origin(combo * len(GROUPS) + group, lay)
            image[y0:y0 + lay["tile"], x0:x0 + lay["tile"]] = queries[combo][index]
    return image


def face_attributes(combinations: list) -> dict:
    """Per-face attribute arrays (faces ordered combination-major, then group)."""
    rows = []
    for combo in combinations:
        settings = settings_of(combo)
        poison = combo.get("poison", {})
        for group in range(len(GROUPS)):
            row = {f"cn_{name}": settings[name] for name in SETTINGS if name not in STRINGS}
            row["cn_group"] = float(group)
            row["cn_poison_a"] = [1e30 if axis in poison else 0.0 for axis in "xyz"]
            row["cn_poison_m"] = [POISON[poison[axis]] if axis in poison else 1.0
                                  for axis in "xyz"]
            row["cn_poison_wa"] = 1e30 if "w" in poison else 0.0
            row["cn_poison_wm"] = POISON[poison["w"]] if "w" in poison else 1.0
            rows.append(row)
    return {key: [row[key] for row in rows] for key in rows[0]}


def decode(pixels: np.ndarray, n_combinations: int, n_queries: int, lay: dict) -> list:
    """Split the rendered (height, width, 3) image into per-combination arrays."""
    flat_index = np.arange(n_queries)
    ys, xs = np.divmod(flat_index, lay["tile"])
    pixels = np.array(pixels, dtype=np.float32)
    for name, code in SENTINELS.items():
        pixels[pixels == np.float32(code)] = float(name)
    values = []
    for combo in range(n_combinations):
        out = {key: np.zeros((n_queries, width), dtype=np.float32)
               for key, width in RESULT_WIDTH.items()}
        for group, channels in enumerate(GROUPS):
            x0, y0 = block_origin(combo * len(GROUPS) + group, lay)
            block = pixels[y0 + ys, x0 + xs]
            for channel, (key, component) in enumerate(channels):
                out[key][:, component] = block[:, channel]
        values.append({key: (array[:, 0] if array.shape[1] == 1 else array)
                       for key, array in out.items()})
    return values
