"""Fuzzed settings (issue 12, item 4): random combinations of every setting and input,
rendered in Cycles, give finite outputs, crash nothing and end in bounded time.

Every setting of addon/vocabulary.py is fuzzed (a new one joins by being added there;
Lacunarity joins when fractal detail exists): the dropdowns, and each value input left
at its default, typed as a socket value (Blender clamps it to the socket's range) or
linked from Value / Math / Combine XYZ nodes carrying what typing cannot: NaN, +-Inf,
huge values, Scale 0 or negative, out-of-range integers, Exponent and Max Depth beyond
their clamps. Three renders, each in a fresh bpy process with a hard timeout:

* the node a user adds (``addon.new_node``), one material per case
  (tests/bpy_side/fuzz_render.py); on 4.5 the dropdowns are Int sockets, so some cases
  link out-of-range codes into them;
* the shader's Script node with every setting from face attributes (one material):
  out-of-range and non-finite values reach its int inputs through links, the path
  5.x's Menu sockets leave for them (tests/probe/);
* the Script node with out-of-range integers typed into its sockets.

The cases come from a seeded generator (the same cases on every run; a failure names
the case). No property-testing library: a render checks hundreds of cases at once, so a
library's one-example-per-call search and shrinking would cost a render per step, and the
edge values it would find are listed here from the vocabulary instead.
"""
from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from addon import vocabulary as vocab
from renders.bpy_process import bpy_version, run_bpy_function
from tests.probe.encoding import decode
from tests.probe.runner import probe
from tests.density_images import density_test_image

pytestmark = [pytest.mark.bpy45, pytest.mark.slow]

SEED = 20261214
NODE_CASES = 72           # render 1: one material each (compile + JIT per case)
ATTRIBUTE_CASES = 160     # render 2: one material, settings from face attributes
TYPED_SCRIPT_CASES = 8    # render 3: one material each
QUERIES = 16              # shading points per case and output group
RENDER_TIMEOUT = 300.0    # seconds per bpy process: a hang fails the test
RENDER_SECONDS_LIMIT = 150.0  # the render call itself (mostly compile + JIT)
OUTPUTS = ("Distance", "Color", "Position", "OutW", "Random", "Radius")
# The film cannot carry NaN/Inf; the selector codes them (tests/probe/encoding.py: SENTINELS) and
# decode() turns them back, so a non-finite output shows as one here.

NAN, INF = float("nan"), float("inf")
# Values every number is tried with, besides those its vocabulary entry names. Huge is
# 1e38, not float32's 3.4e38: the film zeroes a pixel whose channels' magnitudes add up
# past float32's range (seen in 4.5 and 5.3), which would hide a NaN beside them.
EDGE_FLOATS = (0.0, -0.0, 1e-30, -1e-30, 1.0, -1.0, 1e6, -1e6, 1e38, -1e38, NAN, INF, -INF)
EDGE_INTS = (0, -1, 1, 50, 2 ** 31 - 1, -2 ** 31, 1e20, NAN, INF, -INF)  # linked: float -> int
TYPED_INT_LIMIT = 2 ** 31 - 1
MENUS_ARE_INT_SOCKETS = bpy_version() < (5, 0)  # 4.5 shader groups have no Menu sockets
# A component of a vector input (Vector, Density Gradient): any float.
COMPONENT = vocab.ValueInput("component", "component", "float", 0.0, "a vector component")


def value_pool(value: vocab.ValueInput) -> list:
    """The edge values of one input: its default, range, clamp and NaN stand-in, each
    just inside and outside, and EDGE_FLOATS / EDGE_INTS."""
    named = [x for x in (value.min_value, value.max_value, *(value.clamp or ()),
                         value.if_not_finite) if x is not None]
    if value.osl_type in ("int", "bool"):
        return [value.default, *named, *(x + 1 for x in named), *(x - 1 for x in named), *EDGE_INTS]
    around = [x * f for x in named for f in (1.0, 0.999, 1.001)] + [x + d for x in named
                                                                     for d in (-1e-3, 1e-3)]
    default = value.default if isinstance(value.default, float) else 0.0
    return [default, *around, *EDGE_FLOATS]


def menu_codes(setting: vocab.MenuSetting) -> list:
    """Codes a linked menu input is tried with: offered (and any reserved), just outside,
    huge, NaN."""
    named = [c.code for c in setting.choices] + [r.code for r in setting.reserved]
    assert named, f"{setting.keyword}: no codes to try"
    return [*named, min(named) - 1, max(named) + 1, 10 ** 9, -10 ** 9, NAN, INF]


def _given(case: dict, name: str):
    """The value a case gives an input (Feature, Detail: the same name as parameter and
    socket), or None: shader cases name parameters, node cases sockets (typed or linked;
    on 4.5 a menu may be linked too)."""
    if "inputs" not in case:
        return case.get(name)
    spec = case["inputs"].get(name)
    if spec is None:
        return None
    return spec.get("typed", spec.get("linked"))


def feature_of(case: dict):
    """The Feature code a case renders with, or None when a non-finite code is linked."""
    code = _given(case, "Feature")
    if code is None and "menus" in case:
        code = vocab.FEATURE.code(case["menus"]["feature"])
    if code is None or not math.isfinite(code):
        return None if code is not None else vocab.FEATURE.default_code
    return vocab.FEATURE.sanitize(code)


def output_ranges(case: dict) -> dict:
    """What each case may output: Distance >= 0 but for Smooth F1 (F1 minus the smoothing
    term, negative where points are dense); Color and Random in [0, 1] times the octaves'
    amplitude sum (at most one per octave: Detail + 1, not normalised). Under a Blender
    hash, Smooth F1's Color is Blender's, which subtracts s h (1 - h) / (1 + 3 s) <= 1/16
    per octave (s <= 1/2, h in 0..1): down to -1/16 of the weight."""
    feature = feature_of(case)
    detail = _given(case, "Detail")
    detail = vocab.DETAIL.default if detail is None else vocab.DETAIL.sanitize(detail)
    smooth = feature in (None, vocab.FEATURE.code("SMOOTH_F1"))
    weight = math.ceil(detail) + 1.0
    return {"smooth": smooth, "weight": weight, "lowest": -weight / 16.0 if smooth else 0.0}


class CaseDrawer:
    """Seeded random cases drawn from the vocabulary."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)

    def pick(self, options):
        return options[int(self.rng.integers(len(options)))]

    def number(self, value: vocab.ValueInput, *, finite=False):
        """A value for ``value``; ``finite``: one that can be typed (an int for an int)."""
        pool = value_pool(value)
        if self.rng.random() < 0.3:  # a plain value in (a widened) range
            lo = value.min_value if value.min_value is not None else -10.0
            hi = value.max_value if value.max_value is not None else 10.0
            x = float(self.rng.uniform(lo - (hi - lo), hi + (hi - lo)))
        else:
            x = self.pick(pool)
        if finite and not math.isfinite(x):
            x = value.if_not_finite if value.if_not_finite is not None else 0.0
        if value.osl_type == "int" and finite:
            x = int(min(max(round(x), -TYPED_INT_LIMIT), TYPED_INT_LIMIT))
        if value.osl_type == "bool" and finite:  # a Bool socket takes 0 or 1 (Normalize)
            x = int(x != 0)
        return x

    def vector(self, *, finite=False):
        return [self.number(COMPONENT, finite=finite) for _ in range(3)]

    def menus(self) -> dict:
        return {m.keyword: self.pick(m.choices).identifier for m in vocab.MENU_SETTINGS}

    def node_case(self) -> dict:
        inputs = {}
        for value in vocab.VALUE_INPUTS:
            mode = self.pick(("default", "typed", "linked"))
            if value.socket == "Vector":
                mode = self.pick(("default", "linked", "coordinates", "coordinates"))
            if mode == "default":
                continue
            vector = value.osl_type in ("vector", "point")
            if mode == "coordinates":
                scale = self.number(vocab.SCALE)
                offset = self.vector() if self.rng.random() < 0.5 else [0.0, 0.0, 0.0]
                inputs[value.socket] = {"coordinates": [scale, *offset]}
            elif mode == "typed":
                typed = self.vector(finite=True) if vector else self.number(value, finite=True)
                inputs[value.socket] = {"typed": typed}
            else:
                inputs[value.socket] = {"linked": self.vector() if vector else self.number(value)}
        menus = self.menus()
        menus.update(self.relevant_menus([v for v in vocab.VALUE_INPUTS if v.socket in inputs]))
        if MENUS_ARE_INT_SOCKETS:
            for setting in vocab.MENU_SETTINGS:
                if self.rng.random() < 0.25:
                    inputs[setting.socket] = {"linked": float(self.pick(menu_codes(setting)))}
        return {"menus": menus, "inputs": inputs}

    def relevant_menus(self, fuzzed: list) -> dict:
        """For half of the menus that some fuzzed inputs depend on, a choice that uses them
        (e.g. Minkowski for Exponent): else most cases of such an input would test nothing."""
        wanted = {}
        for value in fuzzed:
            for keyword, identifiers in value.shown_when:
                wanted.setdefault(keyword, identifiers)
        return {keyword: self.pick(identifiers) for keyword, identifiers in wanted.items()
                if self.rng.random() < 0.5}

    def shader_case(self, *, typed: bool) -> dict:
        """Settings of the Script node (OSL parameter -> value); menus as raw codes."""
        case = {}
        for name in vocab.shader_defaults():
            setting = vocab.parameter(name)
            if isinstance(setting, vocab.TreeString):
                continue  # typed on the node, one per render: the fixture sets them
            if isinstance(setting, vocab.MenuSetting):
                # Mostly offered codes: every code no choice has means the same default.
                codes = ([c.code for c in setting.choices] if self.rng.random() < 0.75
                         else menu_codes(setting))
                case[name] = self.pick([c for c in codes if math.isfinite(c)] if typed else codes)
            elif setting.osl_type == "vector":
                case[name] = self.vector(finite=typed)
            else:
                case[name] = self.number(setting, finite=typed)
        for keyword, identifier in self.relevant_menus(list(vocab.VALUE_INPUTS)).items():
            menu = vocab.MENU_BY_KEYWORD[keyword]
            case[menu.parameter] = menu.code(identifier)
        if not typed and self.rng.random() < 0.5:
            case["poison"] = {axis: self.pick(("nan", "inf", "-inf"))
                              for axis in "xyzw" if self.rng.random() < 0.5}
        return case


def query_points(rng, n_cases: int) -> np.ndarray:
    """(cases, QUERIES, 4) queries: ordinary, at huge coordinates, near float32's limit."""
    magnitude = rng.choice([1.0, 1e3, 1e5, 1e7, 1e20, 1e38], size=(n_cases, 1, 1))
    return (rng.uniform(-1, 1, (n_cases, QUERIES, 4)) * magnitude).astype(np.float32)


def _render_node_cases(cases: list) -> tuple[dict, list]:
    with tempfile.TemporaryDirectory(prefix="cellular-fuzz-") as tmp:
        job = Path(tmp)
        (job / "job.json").write_text(json.dumps(cases))
        report = run_bpy_function("tests.bpy_side.fuzz_render:render_cases", job_dir=str(job),
                                  timeout=RENDER_TIMEOUT)
        pixels = np.load(job / "render.npy")
    return report, decode(pixels, len(cases), QUERIES, report["layout"])


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    drawer = CaseDrawer(SEED)
    node_cases = [drawer.node_case() for _ in range(NODE_CASES)]
    # Two cases surely link NaN/Inf into Vector and W (the draws alone may bring too few
    # for test_non_finite_links_reach_the_node to mean anything, e.g. under 4.5).
    for case, w in zip(node_cases[:2], (math.nan, -math.inf)):
        case["inputs"]["Vector"] = {"linked": [math.nan, math.inf, -math.inf]}
        case["inputs"]["W"] = {"linked": w}
    attribute_cases = [drawer.shader_case(typed=False) for _ in range(ATTRIBUTE_CASES)]
    typed_cases = [drawer.shader_case(typed=True) for _ in range(TYPED_SCRIPT_CASES)]
    # The Image density reads a file that exists in one render, one that does not (and
    # none) in the other; half the typed cases ask for the Image density on the adaptive grid.
    image = density_test_image(tmp_path_factory.mktemp("fuzz") / "mask.png")
    for case in attribute_cases:
        case[vocab.DENSITY_IMAGE.parameter] = str(image)
    for k, case in enumerate(typed_cases):
        case[vocab.DENSITY_IMAGE.parameter] = ("", str(image.with_name("missing.png")))[k % 2]
        if k % 4 < 2:
            case.update(Grid=vocab.GRID.code("ADAPTIVE"), Density=vocab.DENSITY.code("IMAGE"))
    rng = np.random.default_rng(SEED)
    start = time.perf_counter()
    report, node_values = _render_node_cases(node_cases)
    for case, typed in zip(node_cases, report["typed_read_back"]):
        case["typed_read_back"] = typed  # what the sockets hold (Blender clamps typed values)
    seconds = {"node": (time.perf_counter() - start, report["render_seconds"])}
    attribute = probe(attribute_cases, query_points(rng, ATTRIBUTE_CASES),
                                   timeout=RENDER_TIMEOUT)
    seconds["attributes"] = (attribute.seconds, attribute.render_seconds)
    typed = probe(typed_cases, query_points(rng, TYPED_SCRIPT_CASES),
                               constant_settings=True, timeout=RENDER_TIMEOUT)
    seconds["typed"] = (typed.seconds, typed.render_seconds)
    print("fuzz renders (process s, render s):", seconds)
    return {"node": (node_cases, node_values), "attributes": (attribute_cases, attribute.values),
            "typed": (typed_cases, typed.values), "seconds": seconds, "printed": report["printed"]}


def test_every_render_ends_in_bounded_time(renders):
    slow = {name: s for name, s in renders["seconds"].items() if s[1] > RENDER_SECONDS_LIMIT}
    assert not slow, f"renders over {RENDER_SECONDS_LIMIT} s (process s, render s): {slow}"


@pytest.mark.parametrize("render", ["node", "attributes", "typed"])
def test_every_output_is_finite_and_in_range(renders, render):
    cases, values = renders[render]
    bad = []
    for index, (case, out) in enumerate(zip(cases, values)):
        problems = [name for name in OUTPUTS if not np.isfinite(out[name]).all()]
        allowed = output_ranges(case)
        problems += ["Distance < 0"] if (out["Distance"] < 0).any() and not allowed["smooth"] else []
        problems += [f"{name} outside [{allowed['lowest']:g}, {allowed['weight']:g}]"
                     for name in ("Color", "Random")
                     if ((out[name] < allowed["lowest"]) | (out[name] > allowed["weight"])).any()]
        problems += ["Radius < 0"] if (out["Radius"] < 0).any() else []
        if problems:
            bad.append(f"case {index} {problems}: {json.dumps(case)}")
    assert not bad, f"{len(bad)} of {len(cases)} cases:\n" + "\n".join(bad[:5])


def test_non_finite_links_reach_the_node(renders):
    """The Math-node NaN/Inf really arrive (else those cases test nothing)."""
    cases, values = renders["node"]
    checked = 0
    for index, (case, out) in enumerate(zip(cases, values)):
        for socket in ("Vector", "W"):
            linked = case["inputs"].get(socket, {}).get("linked")
            wanted = linked if isinstance(linked, list) else [] if linked is None else [linked]
            seen = out[socket].reshape(len(out[socket]), -1)
            for axis, want in enumerate(wanted):
                if not math.isfinite(want):
                    same = np.isnan(seen[:, axis]) if math.isnan(want) else seen[:, axis] == want
                    assert same.all(), f"case {index}: {socket} was {seen[:2, axis]}, not {want}"
                    checked += 1
    assert checked >= 5, f"only {checked} non-finite Vector or W values were fuzzed"


def test_the_new_features_and_octaves_are_fuzzed(renders):
    """Every feature (Smooth F1, Distance to Edge, N-Sphere Radius too) and octaves
    (Detail > 0) occur among the cases: the ranges above are not vacuous."""
    features, octaves = set(), 0
    for render in ("node", "attributes", "typed"):
        for case in renders[render][0]:
            features.add(feature_of(case))
            octaves += output_ranges(case)["weight"] > 1.0
    assert features >= {c.code for c in vocab.FEATURE.choices}
    assert octaves >= 10
    # and every density on the adaptive grid, an existing image file among them
    densities = {(case.get("Grid"), case.get("Density")) for render in ("attributes", "typed")
                 for case in renders[render][0]}
    adaptive = vocab.GRID.code("ADAPTIVE")
    assert {(adaptive, c.code) for c in vocab.DENSITY.choices} <= densities
    nodes = {(case["menus"]["grid"], case["menus"]["density"]) for case in renders["node"][0]}
    assert {("ADAPTIVE", c.identifier) for c in vocab.DENSITY.choices} <= nodes


def test_nothing_is_printed_while_rendering(renders):
    """OSL reports run-time errors (e.g. an array index out of range, then clamped) on
    the console: a fuzzed setting must never trigger one."""
    errors = [line for line in renders["printed"].splitlines() if "error" in line.lower()]
    assert not errors, "\n".join(errors[:10])
