# SPDX-License-Identifier: GPL-3.0-or-later
"""The node's dropdown settings and value inputs, described once.

Everything else (group interface, Menu Switch nodes, 4.5 sidebar dropdowns, the
``new_node``/``get_settings``/``set_settings`` keywords, socket hiding) is derived from
these tables, so a setting is added in one place.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Choice:
    identifier: str   # Blender-style enum spelling used by the Python API, e.g. 'EUCLIDEAN'
    label: str        # what the dropdown shows, e.g. 'Euclidean'
    value: int        # the int the OSL shader expects
    description: str


@dataclass(frozen=True)
class MenuSetting:
    keyword: str        # new_node()/set_settings() keyword, e.g. 'distance'
    socket: str         # group input name, e.g. 'Distance'
    script_input: str   # OSL parameter it drives, e.g. 'Metric'
    choices: tuple[Choice, ...]
    default: str        # identifier of the default choice
    description: str
    advanced: bool = False   # sits in the collapsed "Advanced" panel

    def choice(self, name: str) -> Choice:
        """The choice named by identifier, label or a documented alias (case-insensitive)."""
        key = str(name).strip().upper().replace("-", "_").replace(" ", "_")
        key = CHOICE_ALIASES.get(key, key)
        for choice in self.choices:
            if key in (choice.identifier, choice.label.upper().replace("-", "_").replace(" ", "_")):
                return choice
        allowed = ", ".join(repr(c.identifier) for c in self.choices)
        raise ValueError(f"Cellular Noise: {self.keyword}={name!r} is not one of {allowed}")

    def by_value(self, value: int) -> Choice | None:
        return next((c for c in self.choices if c.value == value), None)

    @property
    def min_value(self) -> int:
        return min(c.value for c in self.choices)

    @property
    def max_value(self) -> int:
        return max(c.value for c in self.choices)


# Spellings accepted besides the identifiers: the difference feature and the other common
# transliteration of Chebyshev.
CHOICE_ALIASES = {"F2F1": "F2_F1", "F2_MINUS_F1": "F2_F1", "CHEBYSHEV": "CHEBYCHEV"}

MENU_SETTINGS: tuple[MenuSetting, ...] = (
    MenuSetting("dimensions", "Dimensions", "Dimensions", (
        Choice("2D", "2D", 2, "Cells on the plane of the vector's X and Y"),
        Choice("3D", "3D", 3, "Cells in space"),
        Choice("4D", "4D", 4, "Cells in space and W, e.g. for animation"),
    ), "3D", "Number of dimensions of the cell grid"),
    MenuSetting("feature", "Feature", "Feature", (
        Choice("F1", "F1", 0, "Distance to the closest feature point"),
        Choice("F2", "F2", 1, "Distance to the second closest feature point"),
        Choice("F3", "F3", 2, "Distance to the third closest feature point"),
        Choice("F4", "F4", 3, "Distance to the fourth closest feature point"),
        Choice("F2_F1", "F2-F1", 4, "F2 minus F1: dark thin cell borders"),
    ), "F1", "Which feature the Distance output reports"),
    MenuSetting("distance", "Distance", "Metric", (
        Choice("EUCLIDEAN", "Euclidean", 0, "Straight-line distance"),
        Choice("MANHATTAN", "Manhattan", 1, "Sum of the absolute coordinate differences"),
        Choice("CHEBYCHEV", "Chebychev", 2, "Largest absolute coordinate difference"),
        Choice("MINKOWSKI", "Minkowski", 3, "Minkowski distance with the Exponent input"),
    ), "EUCLIDEAN", "Distance metric between the shading point and feature points"),
    MenuSetting("grid", "Grid", "Grid", (
        Choice("UNIFORM", "Uniform", 0, "One feature point per unit cell"),
        Choice("ADAPTIVE", "Adaptive", 1, "Cells split recursively where the density is high"),
    ), "UNIFORM", "Uniform cells or an adaptive, recursively split grid"),
    MenuSetting("hash", "Hash", "Hash", (
        Choice("PCG", "PCG", 0, "PCG3D/PCG4D integer hash (as Blender's Voronoi)"),
        Choice("MCG", "Park-Miller MCG", 1, "Park-Miller multiplicative congruential generator"),
    ), "PCG", "Hash that places feature points (for benchmarks)", advanced=True),
    MenuSetting("traversal", "Traversal", "Traversal", (
        Choice("OPTIMAL", "Optimal Order", 0, "The paper's optimal cell visiting order"),
        Choice("WORLEY", "Worley's Order", 1, "Worley's original visiting order (for benchmarks)"),
    ), "OPTIMAL", "Order in which neighbouring cells are searched", advanced=True),
)
MENU_BY_KEYWORD = {m.keyword: m for m in MENU_SETTINGS}


@dataclass(frozen=True)
class ValueInput:
    socket: str          # group input name
    script_input: str    # OSL parameter
    socket_type: str
    default: object
    description: str
    min_value: float | None = None
    max_value: float | None = None
    subtype: str = "NONE"
    hide_value: bool = False
    # (menu keyword, identifiers) for which the socket is shown; None = always shown.
    shown_when: tuple[str, tuple[str, ...]] | None = None


ADAPTIVE_ONLY = ("grid", ("ADAPTIVE",))

VALUE_INPUTS: tuple[ValueInput, ...] = (
    ValueInput("Vector", "Vector", "NodeSocketVector", (0.0, 0.0, 0.0),
               "Texture coordinate; unconnected means the object's generated coordinates",
               hide_value=True),
    ValueInput("W", "W", "NodeSocketFloat", 0.0, "Fourth coordinate (4D only)",
               shown_when=("dimensions", ("4D",))),
    ValueInput("Scale", "Scale", "NodeSocketFloat", 5.0, "Cells per unit of the vector",
               -1000.0, 1000.0),
    ValueInput("Randomness", "Randomness", "NodeSocketFloat", 1.0,
               "How far feature points stray from the cell centres", 0.0, 1.0, "FACTOR"),
    ValueInput("Exponent", "Exponent", "NodeSocketFloat", 0.5, "Exponent of the Minkowski distance",
               0.0, 32.0, shown_when=("distance", ("MINKOWSKI",))),
    ValueInput("Seed", "Seed", "NodeSocketInt", 0, "Changes the random placement of points"),
    ValueInput("Max Depth", "MaxDepth", "NodeSocketInt", 2, "Most times a cell may split (adaptive)",
               0, 4, shown_when=ADAPTIVE_ONLY),
    ValueInput("Split Probability", "SplitProbability", "NodeSocketFloat", 0.5,
               "Chance that a cell splits at each depth (adaptive)", 0.0, 1.0, "FACTOR",
               shown_when=ADAPTIVE_ONLY),
    ValueInput("Density Gradient", "DensityGradient", "NodeSocketVector", (0.0, 0.0, 0.0),
               "Split probability changes along this direction of the input space (adaptive)",
               shown_when=ADAPTIVE_ONLY),
    ValueInput("Density Offset", "DensityOffset", "NodeSocketFloat", 1.0,
               "Split probability scale at the origin, clamped to 0..1 (adaptive)",
               shown_when=ADAPTIVE_ONLY),
)

# Group output name -> OSL output name, and when the output is shown.
OUTPUTS: tuple[tuple[str, str, str, tuple | None], ...] = (
    ("Distance", "Distance", "NodeSocketFloat", None),
    ("Color", "Color", "NodeSocketColor", None),
    ("Position", "Position", "NodeSocketVector", None),
    ("W", "OutW", "NodeSocketFloat", ("dimensions", ("4D",))),
    ("Random", "Random", "NodeSocketFloat", None),
)
