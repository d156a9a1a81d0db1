# SPDX-License-Identifier: GPL-3.0-or-later
"""The shaders the generator writes, and which one a node's settings need.

OSL's runtime optimizer reads a shader's whole code before it folds the settings that are
constants away, so compile + JIT follows the size of the shader, not of the path taken
(docs/performance.md). The generator therefore writes, besides the one shader that does
everything (``cellular_noise.osl``, for a Script node of one's own and the tests), one
shader per dimension and a smaller *core* one per dimension with only F1-F4 and F2-F1
without octaves. Every variant gives the full shader's outputs bit for bit wherever it is
chosen.

The add-on's group holds one Script node per variant of ``GROUP_VARIANTS`` and picks one
with Math and Mix nodes from the instance's settings (``addon/group_builder.py``). When the
settings are constants, Cycles folds that choice and drops the Script nodes not taken, so
each node instance compiles one variant; when a deciding setting is linked to something
that varies, the variants it may need all run (slower, never wrong).

No bpy here: the generator, the benchmark and the tests import it as plain Python.
"""
from __future__ import annotations

from dataclasses import dataclass

from . import vocabulary as vocab

# The features a core variant computes (no second pass, one octave).
CORE_FEATURES = ("F1", "F2", "F3", "F4", "F2_F1")


@dataclass(frozen=True)
class ShaderVariant:
    file: str                    # in osl/, and the name of its Text in a .blend
    shader: str                  # the OSL shader's name
    dimensions: tuple[int, ...]  # the dimensions it computes
    core: bool                   # only CORE_FEATURES, Detail 0 (no octaves)
    label: str                   # of its Script node in the group

    def handles(self, settings: dict) -> bool:
        """Whether this variant computes `settings` (keyword -> identifier or code /
        value, as node_settings.get_settings gives them) exactly as the full shader."""
        dims = vocab.DIMENSIONS.sanitize(_code(vocab.DIMENSIONS, settings.get("dimensions", "3D")))
        if dims not in self.dimensions:
            return False
        return not self.core or not needs_extras(settings)


def _code(menu, value) -> int:
    return value if isinstance(value, int) else menu.code(value)


def needs_extras(settings: dict) -> bool:
    """Whether `settings` need more than a core variant: a feature beyond F1-F4 and F2-F1,
    or octaves (Detail above 0; a NaN Detail is 0, an infinite one takes the full variant,
    which gives the same as the core there)."""
    feature = vocab.FEATURE.sanitize(_code(vocab.FEATURE, settings.get("feature", "F1")))
    detail = float(settings.get("detail", vocab.DETAIL.default))
    return vocab.FEATURE.by_code(feature).identifier not in CORE_FEATURES or detail > 0.0


FULL = ShaderVariant("cellular_noise.osl", "cellular_noise", (1, 2, 3, 4), False,
                     "Cellular Noise")
PER_DIMENSION = tuple(ShaderVariant(f"cellular_noise_{d}d.osl", f"cellular_noise_{d}d", (d,),
                                    False, f"Cellular Noise {d}D") for d in (1, 2, 3, 4))
CORE = tuple(ShaderVariant(f"cellular_noise_{d}d_core.osl", f"cellular_noise_{d}d_core", (d,),
                           True, f"Cellular Noise {d}D F1-F4") for d in (1, 2, 3, 4))
VARIANTS = (FULL,) + PER_DIMENSION + CORE
GROUP_VARIANTS = PER_DIMENSION + CORE
# Features the core variants leave out, as codes (for the group's choice)
EXTRA_FEATURE_CODES = tuple(c.code for c in vocab.FEATURE.choices if c.identifier not in CORE_FEATURES)


def variant_for(settings: dict) -> ShaderVariant:
    """The smallest group variant that computes `settings`."""
    return next((v for v in CORE + PER_DIMENSION if v.handles(settings)), FULL)
