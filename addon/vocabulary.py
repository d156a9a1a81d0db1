# SPDX-License-Identifier: GPL-3.0-or-later
"""The settings vocabulary of Cellular Noise, written once.

Every setting's name (Python keyword, socket, OSL parameter), integer code, default,
range, help text and the rule for values outside its range lives here, and nowhere
else: the generator emits the shader's parameters, their help and named constants for
the codes from these tables (``generator/emit_osl.py``); the reference model builds its
``Settings`` and ``sanitize`` from them (``generator/reference.py``); the add-on builds the
group interface, the Menu Switches, the 4.5 sidebar dropdowns and socket hiding from them;
the Cycles probe, the visit statistics and the benchmark name their settings through them.

No bpy here (and ``addon/__init__.py`` imports bpy only when the API is used), so the
generator and the tests import this module as plain Python.

Rules for values the menus do not offer (the shader and the reference do the same):
* a menu code that names no offered choice (out of range, or reserved below for a
  feature not built yet) means the menu's default choice;
* a number is clamped to its ``clamp`` range, and a NaN/Inf number is taken as its
  ``if_not_finite`` value first.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Choice:
    identifier: str   # Blender-style enum spelling used by the Python API, e.g. 'EUCLIDEAN'
    label: str        # what the dropdown shows, e.g. 'Euclidean'
    code: int         # the int the OSL parameter takes
    description: str


@dataclass(frozen=True)
class Reserved:
    """A code kept for a choice that is planned but not offered yet: never reused."""
    identifier: str
    code: int
    purpose: str


@dataclass(frozen=True)
class MenuSetting:
    keyword: str        # new_node()/set_settings() keyword, e.g. 'distance'
    socket: str         # group input name, e.g. 'Distance'
    parameter: str      # OSL parameter it drives, e.g. 'Metric'
    prefix: str         # of the OSL constants of its codes, e.g. 'METRIC' -> METRIC_EUCLIDEAN
    choices: tuple[Choice, ...]
    default: str        # identifier of the default choice
    description: str
    advanced: bool = False   # sits in the collapsed "Advanced" panel
    reserved: tuple[Reserved, ...] = ()
    # Conditions (menu keyword, identifiers), all of which must hold for the dropdown to
    # show; () = always shown.
    shown_when: tuple[tuple[str, tuple[str, ...]], ...] = ()

    def choice(self, name: str) -> Choice:
        """The choice named by identifier, label or a documented alias (case-insensitive)."""
        key = _spelling(name)
        key = CHOICE_ALIASES.get(key, key)
        for choice in self.choices:
            if key in (choice.identifier, _spelling(choice.label)):
                return choice
        allowed = ", ".join(repr(c.identifier) for c in self.choices)
        raise ValueError(f"Cellular Noise: {self.keyword}={name!r} is not one of {allowed}")

    def by_code(self, code: int) -> Choice | None:
        return next((c for c in self.choices if c.code == code), None)

    def code(self, name: str) -> int:
        return self.choice(name).code

    @property
    def default_code(self) -> int:
        return self.choice(self.default).code

    @property
    def min_code(self) -> int:
        return min(c.code for c in self.choices)

    @property
    def max_code(self) -> int:
        return max(c.code for c in self.choices)

    def sanitize(self, code) -> int:
        """The code the shader uses for ``code``: itself if offered, else the default."""
        try:
            code = int(code)
        except (TypeError, ValueError, OverflowError):
            return self.default_code
        return code if self.by_code(code) is not None else self.default_code

    def constant(self, identifier: str) -> str:
        """OSL constant name of a code, e.g. METRIC_EUCLIDEAN."""
        return f"{self.prefix}_{identifier}"

    def constants(self) -> list[tuple[str, int]]:
        """(OSL constant name, code) of every offered and reserved code, by code."""
        named = [(c.identifier, c.code) for c in self.choices]
        named += [(r.identifier, r.code) for r in self.reserved]
        return sorted(((self.constant(i), code) for i, code in named), key=lambda item: item[1])

    @property
    def help(self) -> str:
        codes = ", ".join(f"{c.code} {c.label}" for c in self.choices)
        return f"{self.description}. Codes: {codes}; any other: {self.choice(self.default).label}"


def _spelling(name) -> str:
    return str(name).strip().upper().replace("-", "_").replace(" ", "_")


# Spellings accepted besides the identifiers: the difference feature and the other common
# transliteration of Blender's Chebychev (CHEBYSHEV, accepted as input only).
CHOICE_ALIASES = {"F2F1": "F2_F1", "F2_MINUS_F1": "F2_F1", "CHEBYSHEV": "CHEBYCHEV"}

DIMENSIONS = MenuSetting("dimensions", "Dimensions", "Dimensions", "DIMENSIONS", (
    Choice("1D", "1D", 1, "Cells along W alone"),
    Choice("2D", "2D", 2, "Cells on the plane of the vector's X and Y"),
    Choice("3D", "3D", 3, "Cells in space"),
    Choice("4D", "4D", 4, "Cells in space and W, e.g. for animation"),
), "3D", "Number of dimensions of the cell grid")

FEATURE = MenuSetting("feature", "Feature", "Feature", "FEATURE", (
    Choice("F1", "F1", 0, "Distance to the closest feature point"),
    Choice("F2", "F2", 1, "Distance to the second closest feature point"),
    Choice("F3", "F3", 2, "Distance to the third closest feature point"),
    Choice("F4", "F4", 3, "Distance to the fourth closest feature point"),
    Choice("F2_F1", "F2-F1", 4, "F2 minus F1: dark thin cell borders"),
    Choice("SMOOTH_F1", "Smooth F1", 5, "A smoothed F1: no creases where cells meet"),
    Choice("DISTANCE_TO_EDGE", "Distance to Edge", 6,
           "Euclidean distance to the nearest border between two cells, exact"),
    Choice("N_SPHERE_RADIUS", "N-Sphere Radius", 7,
           "Radius of the largest sphere around the closest point that holds no other point"),
), "F1", "Which feature the Distance output reports")

# The features Blender measures with the Euclidean metric whatever the Distance menu says.
EUCLIDEAN_ONLY_FEATURES = ("DISTANCE_TO_EDGE", "N_SPHERE_RADIUS")
METRIC_FEATURES = tuple(c.identifier for c in FEATURE.choices
                        if c.identifier not in EUCLIDEAN_ONLY_FEATURES)

DISTANCE = MenuSetting("distance", "Distance", "Metric", "METRIC", (
    Choice("EUCLIDEAN", "Euclidean", 0, "Straight-line distance"),
    Choice("MANHATTAN", "Manhattan", 1, "Sum of the absolute coordinate differences"),
    Choice("CHEBYCHEV", "Chebychev", 2, "Largest absolute coordinate difference"),
    Choice("MINKOWSKI", "Minkowski", 3, "Minkowski distance with the Exponent input"),
), "EUCLIDEAN", "Distance metric between the shading point and feature points",
    # 1D has one distance; Distance to Edge and N-Sphere Radius are Euclidean.
    shown_when=(("dimensions", ("2D", "3D", "4D")), ("feature", METRIC_FEATURES)))

GRID = MenuSetting("grid", "Grid", "Grid", "GRID", (
    Choice("UNIFORM", "Uniform", 0, "One feature point per unit cell"),
    Choice("ADAPTIVE", "Adaptive", 1, "Cells split recursively where the density is high"),
), "UNIFORM", "Uniform cells or an adaptive, recursively split grid")

HASH = MenuSetting("hash", "Hash", "Hash", "HASH", (
    Choice("PCG", "PCG", 0, "PCG3D/PCG4D integer hash (as Blender's Voronoi)"),
    Choice("MCG", "Park-Miller MCG", 1, "Park-Miller multiplicative congruential generator"),
    Choice("PERMUTATION", "Permutation Table", 2,
           "Perlin-style permutation table hash (the paper's fastest)"),
    Choice("BLENDER_5", "Blender 5", 3,
           "Blender 5.x Voronoi Texture's hash and point placement: its pattern"),
    Choice("BLENDER_4", "Blender 4", 4,
           "Blender 4.x Voronoi Texture's hash and point placement: its pattern"),
), "PCG", "Hash that places feature points", advanced=True)

TRAVERSAL = MenuSetting("traversal", "Traversal", "Traversal", "TRAVERSAL", (
    Choice("OPTIMAL", "Optimal Order", 0, "The paper's optimal cell visiting order"),
    Choice("WORLEY", "Worley's Order", 1, "Worley's original visiting order (for benchmarks)"),
), "OPTIMAL", "Order in which neighbouring cells are searched", advanced=True)

ADAPTIVE_ONLY = (("grid", ("ADAPTIVE",)),)

DENSITY = MenuSetting("density", "Density", "Density", "DENSITY", (
    Choice("LINEAR", "Linear", 0,
           "Density Offset plus Density Gradient along a direction of the input space"),
    Choice("NOISE", "Noise", 1,
           "A Noise Texture (fBM) of the input space, shaped by Noise Offset and Contrast"),
    Choice("IMAGE", "Image", 2,
           "A grayscale image over the input space's X and Y (Linear while the file is missing)"),
), "LINEAR", "What scales the split probability across space (adaptive)",
    shown_when=ADAPTIVE_ONLY)

IMAGE_INTERPOLATION = MenuSetting(
    "image_interpolation", "Image Interpolation", "ImageInterpolation", "IMAGE_INTERPOLATION", (
        Choice("LINEAR", "Linear", 0, "Bilinear between the four nearest pixels"),
        Choice("CLOSEST", "Closest", 1, "The nearest pixel"),
    ), "LINEAR", "How the density image is sampled at a cell's centre (adaptive)",
    shown_when=(*ADAPTIVE_ONLY, ("density", ("IMAGE",))))

MENU_SETTINGS: tuple[MenuSetting, ...] = (DIMENSIONS, FEATURE, DISTANCE, GRID, DENSITY,
                                          IMAGE_INTERPOLATION, HASH, TRAVERSAL)
MENU_BY_KEYWORD = {m.keyword: m for m in MENU_SETTINGS}
MENU_BY_PARAMETER = {m.parameter: m for m in MENU_SETTINGS}


@dataclass(frozen=True)
class ValueInput:
    socket: str          # group input name
    parameter: str       # OSL parameter
    osl_type: str        # 'float' | 'int' | 'vector' | 'point'
    default: object
    description: str
    min_value: float | None = None   # the socket's range in the node editor
    max_value: float | None = None
    subtype: str = "NONE"
    hide_value: bool = False
    # Conditions (menu keyword, identifiers), all of which must hold for the socket to
    # show; () = always shown.
    shown_when: tuple[tuple[str, tuple[str, ...]], ...] = ()
    clamp: tuple[float, float] | None = None   # what the shader clamps the value to
    if_not_finite: float | None = None         # what the shader takes for NaN/Inf

    @property
    def socket_type(self) -> str:
        return SOCKET_TYPES[self.osl_type]

    def sanitize(self, value):
        """The value the shader uses (for vectors, per component)."""
        if self.osl_type in ("vector", "point"):
            return tuple(self._number(v) for v in value)
        if self.osl_type in ("int", "bool"):
            value = int(value)
            return value if self.clamp is None else int(min(max(value, self.clamp[0]), self.clamp[1]))
        return self._number(value)

    def _number(self, value) -> float:
        value = float(value)
        if self.if_not_finite is not None and not (abs(value) < float("inf")):
            value = self.if_not_finite
        if self.clamp is not None:
            value = min(max(value, self.clamp[0]), self.clamp[1])
        return value


SOCKET_TYPES = {"float": "NodeSocketFloat", "int": "NodeSocketInt", "bool": "NodeSocketBool",
                "string": "NodeSocketString",
                "vector": "NodeSocketVector", "point": "NodeSocketVector",
                "color": "NodeSocketColor"}

def is_shown(shown_when, settings: dict) -> bool:
    """Whether a socket with these conditions shows, for settings {keyword: identifier}."""
    return all(settings[keyword] in identifiers for keyword, identifiers in shown_when)


NOT_RADIUS = tuple(c.identifier for c in FEATURE.choices if c.identifier != "N_SPHERE_RADIUS")
FRACTAL = (("feature", NOT_RADIUS),)   # N-Sphere Radius has no octaves, as in Blender
MAX_DEPTH = 4                 # adaptive levels 0..4: level-4 cell indices fit 32-bit ints
EXPONENT_RANGE = (0.5, 16.0)  # Minkowski exponent clamp: bounded search, no float overflow
COORD_LIMIT = float(2 ** 26)  # |Vector * Scale| clamp, in cells (see MAX_DEPTH)

VECTOR = ValueInput("Vector", "Vector", "point", (0.0, 0.0, 0.0),
                    "Texture coordinate; unconnected means the object's generated coordinates",
                    hide_value=True, shown_when=(("dimensions", ("2D", "3D", "4D")),))
W = ValueInput("W", "W", "float", 0.0, "Fourth coordinate (4D), the only one in 1D",
               shown_when=(("dimensions", ("1D", "4D")),))
SCALE = ValueInput("Scale", "Scale", "float", 5.0, "Cells per unit of the vector",
                   -1000.0, 1000.0, if_not_finite=0.0)
DETAIL = ValueInput("Detail", "Detail", "float", 0.0,
                    "Octaves of cells at finer scales added on top (fractional: a blend)",
                    0.0, 15.0, shown_when=FRACTAL, clamp=(0.0, 15.0), if_not_finite=0.0)
ROUGHNESS = ValueInput("Roughness", "Roughness", "float", 0.5,
                       "Weight of each octave relative to the one before", 0.0, 1.0, "FACTOR",
                       shown_when=FRACTAL, clamp=(0.0, 1.0), if_not_finite=0.5)
LACUNARITY = ValueInput("Lacunarity", "Lacunarity", "float", 2.0,
                        "Scale of each octave relative to the one before", 0.0, 1000.0,
                        shown_when=FRACTAL, clamp=(0.0, 1000.0), if_not_finite=2.0)
SMOOTHNESS = ValueInput("Smoothness", "Smoothness", "float", 1.0,
                        "How far the smoothing of Smooth F1 reaches", 0.0, 1.0, "FACTOR",
                        shown_when=(("feature", ("SMOOTH_F1",)),), clamp=(0.0, 1.0),
                        if_not_finite=1.0)
RANDOMNESS = ValueInput("Randomness", "Randomness", "float", 1.0,
                        "How far feature points stray from the cell centres", 0.0, 1.0, "FACTOR",
                        clamp=(0.0, 1.0), if_not_finite=1.0)
EXPONENT = ValueInput("Exponent", "Exponent", "float", 0.5,
                      f"Exponent of the Minkowski distance, clamped to {EXPONENT_RANGE[0]}.."
                      f"{EXPONENT_RANGE[1]:g}", 0.0, 32.0,
                      shown_when=(("distance", ("MINKOWSKI",)), *DISTANCE.shown_when),
                      clamp=EXPONENT_RANGE, if_not_finite=1.0)
NORMALIZE = ValueInput("Normalize", "Normalize", "bool", 0,
                       "Divide by the largest possible value: the outputs stay within 0..1",
                       shown_when=FRACTAL, clamp=(0, 1))
SEED = ValueInput("Seed", "Seed", "int", 0, "Changes the random placement of points")
MAX_DEPTH_INPUT = ValueInput("Max Depth", "MaxDepth", "int", 2,
                             "Most times a cell may split (adaptive)", 0, MAX_DEPTH,
                             shown_when=ADAPTIVE_ONLY, clamp=(0, MAX_DEPTH))
SPLIT_PROBABILITY = ValueInput("Split Probability", "SplitProbability", "float", 0.5,
                               "Chance that a cell splits at each depth (adaptive)", 0.0, 1.0,
                               "FACTOR", shown_when=ADAPTIVE_ONLY, clamp=(0.0, 1.0),
                               if_not_finite=0.0)
LINEAR_DENSITY = (*ADAPTIVE_ONLY, ("density", ("LINEAR",)))
NOISE_DENSITY = (*ADAPTIVE_ONLY, ("density", ("NOISE",)))
IMAGE_DENSITY = (*ADAPTIVE_ONLY, ("density", ("IMAGE",)))
DENSITY_GRADIENT = ValueInput("Density Gradient", "DensityGradient", "vector", (0.0, 0.0, 0.0),
                              "Split probability changes along this direction of the input "
                              "space (adaptive)", shown_when=LINEAR_DENSITY, if_not_finite=0.0)
DENSITY_OFFSET = ValueInput("Density Offset", "DensityOffset", "float", 1.0,
                            "Split probability scale at the origin, clamped to 0..1 (adaptive)",
                            shown_when=LINEAR_DENSITY, if_not_finite=1.0)
# The Noise density: Blender's Noise Texture (fBM, normalized) with these settings, at the
# cell's centre in the input space (docs/features.md#density).
NOISE_SCALE = ValueInput("Noise Scale", "NoiseScale", "float", 5.0,
                         "Scale of the density's Noise Texture, in its input space (adaptive)",
                         -1000.0, 1000.0, shown_when=NOISE_DENSITY, if_not_finite=0.0)
NOISE_DETAIL = ValueInput("Noise Detail", "NoiseDetail", "float", 2.0,
                          "Octaves of the density's Noise Texture (adaptive)", 0.0, 15.0,
                          shown_when=NOISE_DENSITY, clamp=(0.0, 15.0), if_not_finite=0.0)
NOISE_ROUGHNESS = ValueInput("Noise Roughness", "NoiseRoughness", "float", 0.5,
                             "Roughness of the density's Noise Texture (adaptive)", 0.0, 1.0,
                             "FACTOR", shown_when=NOISE_DENSITY, clamp=(0.0, 1.0),
                             if_not_finite=0.5)
NOISE_LACUNARITY = ValueInput("Noise Lacunarity", "NoiseLacunarity", "float", 2.0,
                              "Lacunarity of the density's Noise Texture (adaptive)", 0.0, 1000.0,
                              shown_when=NOISE_DENSITY, clamp=(0.0, 1000.0), if_not_finite=2.0)
NOISE_OFFSET = ValueInput("Noise Offset", "NoiseOffset", "float", 0.0,
                          "Added to the noise before the clamp to 0..1: more cells split "
                          "everywhere (adaptive)", -1.0, 1.0, shown_when=NOISE_DENSITY,
                          if_not_finite=0.0)
NOISE_CONTRAST = ValueInput("Noise Contrast", "NoiseContrast", "float", 1.0,
                            "Stretches the noise about 0.5 before the clamp to 0..1 (adaptive)",
                            0.0, 100.0, shown_when=NOISE_DENSITY, if_not_finite=1.0)
# The Image density: the file's first channel at (X, Y) x Image Scale + Image Offset, as
# an Image Texture node with Extend reads it at that UV (docs/features.md#density).
IMAGE_SCALE = ValueInput("Image Scale", "ImageScale", "float", 1.0,
                         "Image widths per unit of the input space's X and Y (adaptive)",
                         -1000.0, 1000.0, shown_when=IMAGE_DENSITY, if_not_finite=0.0)
IMAGE_OFFSET = ValueInput("Image Offset", "ImageOffset", "vector", (0.0, 0.0, 0.0),
                          "Added to the scaled X and Y before the image is read; Z is unused "
                          "(adaptive)", shown_when=IMAGE_DENSITY, if_not_finite=0.0)

# In Voronoi Texture's order first, then ours.
VALUE_INPUTS: tuple[ValueInput, ...] = (VECTOR, W, SCALE, DETAIL, ROUGHNESS, LACUNARITY,
                                        SMOOTHNESS, EXPONENT, RANDOMNESS, NORMALIZE, SEED,
                                        MAX_DEPTH_INPUT, SPLIT_PROBABILITY, DENSITY_GRADIENT,
                                        DENSITY_OFFSET, NOISE_SCALE, NOISE_DETAIL, NOISE_ROUGHNESS,
                                        NOISE_LACUNARITY, NOISE_OFFSET, NOISE_CONTRAST, IMAGE_SCALE,
                                        IMAGE_OFFSET)
VALUE_BY_PARAMETER = {v.parameter: v for v in VALUE_INPUTS}
# The coordinates are the query, not settings.
QUERY_PARAMETERS = (VECTOR.parameter, W.parameter)


@dataclass(frozen=True)
class TreeString:
    """A string parameter of the shader that is no group socket (shader groups have no
    string sockets): the add-on keeps it per group tree, as a property of the tree, and
    writes it into the Script nodes (addon/density_image.py)."""
    parameter: str
    tree_key: str       # the tree's custom property (what the artist typed, e.g. //mask.png)
    default: str
    description: str
    osl_type: str = "string"
    socket_type: str = "NodeSocketString"   # the Script node's input

    def sanitize(self, value) -> str:
        return "" if value is None else str(value)


DENSITY_IMAGE = TreeString("DensityImage", "cellular_density_image", "",
                           "Path of the grayscale image of the Image density (adaptive)")
TREE_STRINGS: tuple[TreeString, ...] = (DENSITY_IMAGE,)
TREE_STRING_BY_PARAMETER = {t.parameter: t for t in TREE_STRINGS}


@dataclass(frozen=True)
class Output:
    socket: str        # group output name
    parameter: str     # OSL output parameter
    osl_type: str
    description: str
    shown_when: tuple[tuple[str, tuple[str, ...]], ...] = ()

    @property
    def socket_type(self) -> str:
        return SOCKET_TYPES[self.osl_type]


OUTPUTS: tuple[Output, ...] = (
    Output("Distance", "Distance", "float", "Distance of the chosen feature"),
    Output("Color", "Color", "color", "Random colour of the chosen point's cell"),
    Output("Position", "Position", "point", "Position of the chosen point, in Vector space"),
    Output("W", "OutW", "float", "W of the chosen point (1D, 4D)",
           (("dimensions", ("1D", "4D")),)),
    Output("Radius", "Radius", "float", "Radius of the N-Sphere (N-Sphere Radius)",
           (("feature", ("N_SPHERE_RADIUS",)),)),
    Output("Random", "Random", "float", "Random value of the chosen point's cell"),
)

# The shader's input parameters in declaration order (the Script node's socket order).
SHADER_INPUTS: tuple[str, ...] = (
    "Vector", "W", "Scale", "Detail", "Roughness", "Lacunarity", "Smoothness", "Exponent",
    "Randomness", "Normalize", "Seed", "Dimensions", "Feature", "Metric", "Grid", "MaxDepth",
    "SplitProbability", "DensityGradient", "DensityOffset", "Density", "NoiseScale",
    "NoiseDetail", "NoiseRoughness", "NoiseLacunarity", "NoiseOffset", "NoiseContrast",
    "DensityImage", "ImageInterpolation", "ImageScale", "ImageOffset", "Hash", "Traversal")
assert sorted(SHADER_INPUTS) == sorted([*MENU_BY_PARAMETER, *VALUE_BY_PARAMETER,
                                        *TREE_STRING_BY_PARAMETER]), \
    "SHADER_INPUTS must list every menu setting, value input and tree string once"


def parameter(name: str) -> MenuSetting | ValueInput | TreeString:
    """The menu setting, value input or tree string behind an OSL parameter name."""
    return (MENU_BY_PARAMETER.get(name) or VALUE_BY_PARAMETER.get(name)
            or TREE_STRING_BY_PARAMETER[name])


def shader_defaults() -> dict:
    """OSL parameter -> default value (menus as codes), every setting but the query."""
    return {name: (p.default_code if isinstance(p, MenuSetting) else p.default)
            for name in SHADER_INPUTS if name not in QUERY_PARAMETERS
            for p in (parameter(name),)}


def shader_type(name: str) -> str:
    """OSL type of a parameter: menus and booleans are ints."""
    p = parameter(name)
    return "int" if isinstance(p, MenuSetting) or p.osl_type == "bool" else p.osl_type


def snake(name: str) -> str:
    """'SplitProbability' -> 'split_probability' (the reference's Settings fields)."""
    return "".join("_" + c.lower() if c.isupper() and i else c.lower() for i, c in enumerate(name))


def sanitize(name: str, value):
    """What the shader makes of ``value`` for OSL parameter ``name``."""
    return parameter(name).sanitize(value)
