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
# A uniform variant's metrics and dimensions (rings_unneeded says why); its features are
# the core ones.
UNIFORM_METRICS = ("EUCLIDEAN", "CHEBYCHEV")
UNIFORM_DIMENSIONS = (2, 3, 4)


def rings_unneeded(dimensions: int, metric: str, n: int) -> bool:
    """Whether, on the uniform grid, F_n never exceeds the distance from the query to the
    cells outside the radius-2 neighborhood (the ring-2 corners and everything at
    Chebychev offset >= 3), so that the exactness rings can find nothing.

    Why, for a query q in [0, 1)^d, its margins along the axes m_a = min(q_a, 1 - q_a)
    sorted m_1 <= m_2 <= ...: every point lies in its cell (Randomness is clamped to 0..1),
    so F_n (n <= 4) is at most the largest far-corner distance of four cells of the
    neighborhood: the own cell, its face neighbors on the near side of axes 1 and 2, and
    the edge neighbor between those. The edge neighbor's far corner is the largest, per
    axis 1 + m_1, 1 + m_2, then 1 - m_a. Per axis that is no larger than the gap to a
    ring-2 corner (1 + m_a or 2 - m_a), and a cell at offset +-3 along an axis is at least
    2 + m_1 away along it. Chebychev: 1 + m_2 <= 1.5 < 2. Euclidean: (1 + m_2)^2 +
    sum over a >= 3 of (1 - m_a)^2 <= (1 + m_2)^2 + 2 (1 - m_2)^2 <= 3 for d <= 4 (m_2 <=
    1/2), so the edge neighbor's far corner is within (2 + m_1)^2. Manhattan needs the
    rings (3D F1: the own point up to 3 away, a ring-3 cell from 2), and so may Minkowski;
    tests/test_shader_variants.py checks the inequality on a grid of queries.
    """
    return 2 <= dimensions <= 4 and 1 <= n <= 4 and metric in UNIFORM_METRICS


@dataclass(frozen=True)
class ShaderVariant:
    file: str                    # in osl/, and the name of its Text in a .blend
    shader: str                  # the OSL shader's name
    dimensions: tuple[int, ...]  # the dimensions it computes
    core: bool                   # only CORE_FEATURES, Detail 0 (no octaves)
    label: str                   # of its Script node in the group
    uniform: bool = False        # (core) only UNIFORM_METRICS, the uniform grid, the optimal
                                 # order: no exactness rings, no adaptive code

    def handles(self, settings: dict) -> bool:
        """Whether this variant computes `settings` (keyword -> identifier or code /
        value, as node_settings.get_settings gives them) exactly as the full shader."""
        dims = vocab.DIMENSIONS.sanitize(_code(vocab.DIMENSIONS, settings.get("dimensions", "3D")))
        if dims not in self.dimensions:
            return False
        if self.uniform and not takes_uniform(settings):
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


# What a uniform variant takes, per menu: the codes it allows (rings_unneeded says why)
UNIFORM_CHOICES = ((vocab.FEATURE, CORE_FEATURES), (vocab.DISTANCE, UNIFORM_METRICS),
                   (vocab.GRID, ("UNIFORM",)), (vocab.TRAVERSAL, ("OPTIMAL",)))


def takes_uniform(settings: dict) -> bool:
    """Whether a uniform variant computes `settings` (besides its dimension and Detail 0).
    The codes as given, as the group's Compare nodes test them: an out-of-range code takes
    the core variant, which sanitises it as the full shader does."""
    return all(_code(menu, settings.get(menu.keyword, menu.default)) in [menu.code(i) for i in allowed]
               for menu, allowed in UNIFORM_CHOICES)


FULL = ShaderVariant("cellular_noise.osl", "cellular_noise", (1, 2, 3, 4), False,
                     "Cellular Noise")
PER_DIMENSION = tuple(ShaderVariant(f"cellular_noise_{d}d.osl", f"cellular_noise_{d}d", (d,),
                                    False, f"Cellular Noise {d}D") for d in (1, 2, 3, 4))
CORE = tuple(ShaderVariant(f"cellular_noise_{d}d_core.osl", f"cellular_noise_{d}d_core", (d,),
                           True, f"Cellular Noise {d}D F1-F4") for d in (1, 2, 3, 4))
UNIFORM = tuple(ShaderVariant(f"cellular_noise_{d}d_uniform.osl", f"cellular_noise_{d}d_uniform",
                              (d,), True, f"Cellular Noise {d}D F1-F4 Uniform", uniform=True)
                for d in UNIFORM_DIMENSIONS)
assert all(rings_unneeded(d, metric, n) for d in UNIFORM_DIMENSIONS for metric in UNIFORM_METRICS
           for n in (1, 2, 3, 4))
VARIANTS = (FULL,) + PER_DIMENSION + CORE + UNIFORM
GROUP_VARIANTS = PER_DIMENSION + CORE + UNIFORM
# Features the core variants leave out, as codes (for the group's choice)
EXTRA_FEATURE_CODES = tuple(c.code for c in vocab.FEATURE.choices if c.identifier not in CORE_FEATURES)


def variant_for(settings: dict) -> ShaderVariant:
    """The smallest group variant that computes `settings`."""
    return next((v for v in UNIFORM + CORE + PER_DIMENSION if v.handles(settings)), FULL)


def variant_for_parameters(values: dict) -> ShaderVariant:
    """variant_for of settings named as the shader's parameters (codes under 'Dimensions',
    'Metric', ..., and 'Detail'), as the benchmark's and the probe's combinations give them;
    one left out takes its default."""
    settings = {menu.keyword: values.get(menu.parameter, menu.default) for menu in vocab.MENU_SETTINGS}
    settings["detail"] = values.get(vocab.DETAIL.parameter, vocab.DETAIL.default)
    return variant_for(settings)
