"""The benchmark's configurations: plain data, no bpy.

A configuration is a dict (it travels to the bpy worker as JSON):
  name      unique row label
  kind      'empty' | 'cellular' | 'blender' | 'materialx' | 'scene'
  system    'osl' | 'svm' (Cycles' shading system of the scene it renders in)
  dims, feature   dimension 2..4 and feature code of addon/vocabulary.py's FEATURE
            (0..3 = F1..F4, 5 Smooth F1, 6 Distance to Edge, 7 N-Sphere Radius; None
            where it does not apply)
  detail    Detail (octaves added on top) of kinds 'cellular' and 'blender', 0 = none
  output    the noise node's output summed: 'Distance', or 'Radius' for N-Sphere Radius
  inputs    Script-node inputs for kind 'cellular' (socket name -> value)
  nodes     how many noise nodes its material sums (fewer in 4D, whose JIT is costly)
"""
from __future__ import annotations

from pathlib import Path

from addon import vocabulary as vocab
from renders import catalogue
from renders.gray_png import ROCK_MASK

FEATURES = ("F1", "F2", "F3", "F4")
# Row labels of the other features (vocabulary codes) the benchmark times.
FEATURE_LABELS = {**dict(enumerate(FEATURES)), 5: "Smooth F1", 6: "Distance to Edge",
                  7: "N-Sphere Radius"}
HASHES = {c.identifier: c.code for c in vocab.HASH.choices}
TRAVERSALS = {c.identifier.lower(): c.code for c in vocab.TRAVERSAL.choices}
DEPTHS = (1, 2, 3)
# Compile + JIT is timed on renders of about 16 x 16 pixels, where shading adds next to
# nothing: this percentage of the timing resolution.
TINY_PIXELS = 16


# Compile + JIT is measured on this many copies of each configuration's material; the
# least counts (one measure moved by +-30 % between copies in one process).
JIT_COPIES = 3


def tiny_percentage(resolution: int) -> int:
    return min(100, -(-TINY_PIXELS * 100 // resolution))
# The shader settings the configurations vary: inputs of the benchmark's node group.
CELLULAR_INPUTS = ("Dimensions", "Feature", "Metric", "Exponent", "Traversal", "Hash", "Grid",
                   "MaxDepth", "SplitProbability", "Detail", "Density", "NoiseScale",
                   "NoiseDetail", "ImageScale", "ImageOffset")
assert set(CELLULAR_INPUTS) <= set(vocab.shader_defaults())
# What each peer offers: Blender's Voronoi F1/F2 in 2D-4D, MaterialX's
# mx_worleynoise2d/3d F1-F3 (float, vector2, vector3 outputs).
BLENDER_FEATURES = (0, 1)
# The new features (beyond the paper's F1-F4) against Blender's same feature: (feature code, Detail), in 2D
# and 3D, ours with PCG and with Blender 5's hash. One node each (they cost several
# times an F1: with 4 nodes the full run would outgrow its ~15 minutes).
NEW_FEATURES = ((5, 0), (6, 0), (7, 0), (0, 4))
NEW_FEATURE_DIMS = (2, 3)
NEW_FEATURE_HASHES = ("PCG", "BLENDER_5")
NEW_FEATURE_NODES = 1
# Blender's Voronoi feature of each code it shares with ours (its other is F2-F1, built
# from two nodes in the scenes; ours 2 and 3, F3 and F4, it has not).
BLENDER_FEATURE_IDS = {0: "F1", 1: "F2", 5: "SMOOTH_F1", 6: "DISTANCE_TO_EDGE",
                       7: "N_SPHERE_RADIUS"}
for _code, _identifier in BLENDER_FEATURE_IDS.items():
    assert vocab.FEATURE.code(_identifier) == _code
assert set(NEW_FEATURE_HASHES) <= set(HASHES)


def feature_label(feature: int, detail: float = 0) -> str:
    return FEATURE_LABELS[feature] + (f" Detail {detail:g}" if detail else "")


def output_of(feature: int) -> str:
    return "Radius" if feature == vocab.FEATURE.code("N_SPHERE_RADIUS") else "Distance"
MATERIALX_DIMS = (2, 3)
MATERIALX_FEATURES = (0, 1, 2)


def empty_name(system: str, nodes: int) -> str:
    return ("empty" if system == "osl" else "empty (SVM)") + f", {nodes} node" + "s" * (nodes != 1)


def _empty(system: str, nodes: int) -> dict:
    return dict(name=empty_name(system, nodes), kind="empty", system=system, dims=None,
                feature=None, nodes=nodes)


TARGET_PROCESS_SUFFIX = " (target rows)"


def variant_files(ap, values: list[str]) -> dict[str, str]:
    """--variant LABEL=FILE values as label -> absolute path; an argparse error (through
    `ap`) for a value without '=' or a missing file."""
    try:
        variants = {label: str(Path(path).resolve()) for label, path in
                    (v.split("=", 1) for v in values)}
    except ValueError:
        ap.error("--variant takes LABEL=FILE")
    for label, path in variants.items():
        if not Path(path).is_file():
            ap.error(f"--variant {label}: no file {path}")
    return variants


def with_variants(configs: list[dict], variants: dict[str, str]) -> list[dict]:
    """`configs` and, after each Cellular Noise configuration, a copy per variant (label ->
    OSL file) that runs that file instead: experiments side by side in one process."""
    out = []
    for cfg in configs:
        out.append(cfg)
        if cfg["kind"] == "cellular":
            out += [dict(cfg, name=f"{cfg['name']} [{label}]", source=path,
                         variant_of=cfg["name"], variant_label=f"[{label}]")
                    for label, path in variants.items()]
    return out


def in_processes(configs: list[dict], target_names: set) -> list[dict]:
    """The noise configurations, each with the worker process it renders in ('process': 0
    for the performance targets' rows, 1 for the rest) and the empty shader of that process it is
    netted against ('empty'). A render's fixed cost grows with the materials in its process
    (docs/performance.md, *Earlier runs*), so the target rows and their baselines render
    among few others, with empties of their own."""
    empties = {c["name"]: c for c in configs if c["kind"] == "empty"}
    others = [c for c in configs if c["kind"] != "empty"]
    targets = [c.get("variant_of", c["name"]) in target_names for c in others]
    groups = [[c for c, t in zip(others, targets) if t],
              [c for c, t in zip(others, targets) if not t]]
    out = []
    for process, members in enumerate(groups):
        suffix = TARGET_PROCESS_SUFFIX if process == 0 else ""
        for name in sorted({empty_name(c["system"], c["nodes"]) for c in members}):
            if name in empties:
                out.append(dict(empties[name], name=name + suffix, process=process,
                                empty=name + suffix))
        out += [dict(c, process=process, empty=empty_name(c["system"], c["nodes"]) + suffix)
                for c in members]
    return out


def metric_label(metric: str = "EUCLIDEAN", exponent: float | None = None) -> str:
    """'' for Euclidean (the rows that name no metric), else ' Manhattan', ' Minkowski 0.5'."""
    if metric == "EUCLIDEAN":
        return ""
    return f" {vocab.DISTANCE.choice(metric).label}" + (f" {exponent:g}" if exponent else "")


def cellular_name(dims: int, feature: int, traversal: str = "optimal", hash_: str = "PCG",
                  depth: int = 0, detail: float = 0, core: bool = False,
                  metric: str = "EUCLIDEAN", exponent: float | None = None,
                  density: str = "") -> str:
    """``density``: '' names no density (the Linear one of most rows), else its label."""
    grid = f" adaptive depth {depth}" if depth else ""
    if density:
        grid += f" {vocab.DENSITY.choice(density).label} density"
    return (f"Cellular {dims}D {feature_label(feature, detail)}{metric_label(metric, exponent)}"
            f" {traversal}{grid} {hash_}" + (" (core variant)" if core else ""))


def cellular(dims: int, feature: int, traversal: str = "optimal", hash_: str = "PCG",
             depth: int = 0, detail: float = 0, core: bool = False,
             metric: str = "EUCLIDEAN", exponent: float | None = None,
             density: str = "") -> dict:
    """`core`: run the core variant even where a node would run the uniform one (the
    variant Worley's order runs: optimal ÷ Worley compares orders, not variants).
    `metric`, `exponent`: addon/vocabulary.py's DISTANCE identifier, Minkowski's exponent.
    `density`: the adaptive grid's DENSITY identifier (DENSITY_INPUTS sets it up), named
    in the row; '' the Linear density, unnamed."""
    inputs = {"Dimensions": dims, "Feature": feature, "Traversal": TRAVERSALS[traversal],
              "Hash": HASHES[hash_],
              "Grid": vocab.GRID.code("ADAPTIVE" if depth else "UNIFORM")}
    if depth:
        inputs.update(MaxDepth=depth, SplitProbability=0.5)
    if detail:
        inputs.update(Detail=detail)
    if metric != "EUCLIDEAN":
        inputs.update(Metric=vocab.DISTANCE.code(metric))
        if exponent:
            inputs.update(Exponent=exponent)
    extra = {}
    if density:
        inputs.update(Density=vocab.DENSITY.code(density), **DENSITY_INPUTS.get(density, {}))
        if density == "IMAGE":
            extra["density_image"] = str(ROCK_MASK)
    return dict(name=cellular_name(dims, feature, traversal, hash_, depth, detail, core, metric,
                                   exponent, density), **extra,
                kind="cellular", system="osl", dims=dims, feature=feature, traversal=traversal,
                hash=hash_, depth=depth, detail=detail, output=output_of(feature), inputs=inputs,
                metric=metric, exponent=exponent,
                **({"shader_variant": "core"} if core else {}))


def blender_name(dims: int, feature: int, system: str = "osl", detail: float = 0,
                 metric: str = "EUCLIDEAN", exponent: float | None = None) -> str:
    return (f"Blender Voronoi {dims}D {feature_label(feature, detail)}"
            f"{metric_label(metric, exponent)} ({system.upper()})")


def blender(dims: int, feature: int, system: str, detail: float = 0,
            metric: str = "EUCLIDEAN", exponent: float | None = None) -> dict:
    return dict(name=blender_name(dims, feature, system, detail, metric, exponent),
                kind="blender", system=system, dims=dims, feature=feature, detail=detail,
                output=output_of(feature), metric=metric, exponent=exponent)


# The other metrics Blender's Voronoi has, (DISTANCE identifier, Minkowski exponent): the
# rows of the metric table, F1 ours (optimal order, uniform grid, PCG) beside Blender's
# with the same metric. Blender's 3^d window is inexact for Manhattan and Minkowski
# (docs/performance.md), ours exact.
METRIC_CASES = (("MANHATTAN", None), ("CHEBYCHEV", None), ("MINKOWSKI", 0.5), ("MINKOWSKI", 1.5))
METRIC_DIMS = (2, 3, 4)


# The directed densities against the Linear one on the adaptive grid (depth 2, Split
# Probability 0.5): the Noise Texture's defaults (Scale 5, Detail 2) at cell centres, the
# rock's painted mask over the planes' object coordinates (about -1..1 across).
DENSITY_INPUTS = {"NOISE": {"NoiseScale": 5.0, "NoiseDetail": 2.0},
                  "IMAGE": {"ImageScale": 0.5, "ImageOffset": (0.5, 0.5, 0.0)}}
DENSITY_ROWS = ((2, 0), (3, 0), (3, 1))  # (dimensions, feature)
DENSITY_DEPTH = 2


def density_configs(nodes: int = 1) -> list[dict]:
    """Each density (Linear, Noise, Image) on the adaptive grid, DENSITY_ROWS, named by
    their density: the Linear rows are the others' baseline in their process."""
    return [dict(cellular(d, f, depth=DENSITY_DEPTH, density=density.identifier), nodes=nodes)
            for d, f in DENSITY_ROWS for density in vocab.DENSITY.choices]


def metric_configs(nodes: int = 1, nodes_4d: int = 1) -> list[dict]:
    """F1 under each metric of METRIC_CASES, ours and Blender's Voronoi (OSL), 2D-4D, with
    the main table's node counts (one 2D node's time is within the host's noise of the
    empty shader's)."""
    out = []
    for d in METRIC_DIMS:
        for metric, exponent in METRIC_CASES:
            out += [dict(c, nodes=nodes_4d if d == 4 else nodes)
                    for c in (cellular(d, 0, metric=metric, exponent=exponent),
                              blender(d, 0, "osl", metric=metric, exponent=exponent))]
    return out


def materialx(dims: int, feature: int) -> dict:
    return dict(name=f"MaterialX mx_worleynoise{dims}d {FEATURES[feature]}", kind="materialx",
                system="osl", dims=dims, feature=feature)


def node_name(dims: int, feature: int, fallback: bool) -> str:
    inside = "Blender's Voronoi inside" if fallback else "no fallback inside"
    return f"Cellular Noise node {dims}D {FEATURES[feature]} ({inside})"


def node(dims: int, feature: int, fallback: bool) -> dict:
    """The add-on's node itself (its group, the variant it picks), with the fallback to
    Blender's Voronoi that engines without OSL render (addon/fallback.py), or a copy of
    its group whose outputs bypass it: what the fallback costs under OSL."""
    return dict(name=node_name(dims, feature, fallback), kind="node", system="osl", dims=dims,
                feature=feature, output=output_of(feature), fallback=fallback)


FALLBACK_ROWS = ((2, 0), (3, 0), (3, 1))  # (dimensions, feature) with and without the fallback


def noise_configs(nodes: int, nodes_4d: int) -> list[dict]:
    """Every configuration of the main table except the production scenes, each with its
    node count, and an empty shader per shading system and node count."""
    out = _noise_configs()
    for cfg in out:
        cfg["nodes"] = nodes_4d if cfg["dims"] == 4 else nodes
    for cfg in new_feature_configs():
        out.append(dict(cfg, nodes=min(nodes, NEW_FEATURE_NODES)))
    out += metric_configs(nodes, nodes_4d)
    out += density_configs(min(nodes, NEW_FEATURE_NODES))
    counts = sorted({c["nodes"] for c in out})
    return [_empty(s, n) for s in ("osl", "svm") for n in counts] + out


# Worley's order in 4D is a slow table loop of 608 entries (~10 µs a query): a quarter of
# the full run's CPU time went to its four rows, so only F1 and F2 are timed in 4D.
WORLEY_4D_FEATURES = (0, 1)


def has_worley_row(dims: int, feature: int) -> bool:
    return dims != 4 or feature in WORLEY_4D_FEATURES


def _noise_configs() -> list[dict]:
    dims_all, feats_all = (2, 3, 4), range(4)
    out = []
    for traversal in TRAVERSALS:
        out += [cellular(d, f, traversal) for d in dims_all for f in feats_all
                if has_worley_row(d, f) or traversal != "worley"]
    out += [cellular(3, f, t, "MCG") for t in TRAVERSALS for f in feats_all]
    out += [cellular(d, f, core=True) for d in dims_all for f in feats_all if has_worley_row(d, f)]
    out += [cellular(2, 0, "optimal", "MCG")]  # (4D: a JIT of seconds per node, skipped)
    out += [cellular(3, f, "optimal", "PERMUTATION") for f in (0, 1)]
    out += [cellular(3, 0, t, depth=k) for t in TRAVERSALS for k in DEPTHS]
    out += [blender(d, f, s) for s in ("osl", "svm") for d in dims_all for f in BLENDER_FEATURES]
    out += [materialx(d, f) for d in MATERIALX_DIMS for f in MATERIALX_FEATURES]
    out += [node(d, f, fallback) for d, f in FALLBACK_ROWS for fallback in (True, False)]
    return out


def new_feature_configs() -> list[dict]:
    """Each new feature (and F1 with Detail 4), ours with each hash beside
    Blender's Voronoi (OSL) with the same feature, 2D and 3D."""
    out = []
    for d in NEW_FEATURE_DIMS:
        for feature, detail in NEW_FEATURES:
            out += [cellular(d, feature, "optimal", h, detail=detail) for h in NEW_FEATURE_HASHES]
            out.append(blender(d, feature, "osl", detail))
    return out


# The paper's Table 2: every grid with both orders and the paper's hashes (PCG beside
# its MCG and permutation table; the Blender hashes are not the paper's question).
SCENE_VARIANTS = (("uniform", "worley"), ("uniform", "optimal"), ("adaptive", "worley"),
                  ("adaptive", "optimal"))
SCENE_HASHES = ("PCG", "MCG", "PERMUTATION")
assert set(SCENE_HASHES) <= set(HASHES)
# The paper's Arnold comparison (its Table 3), with Blender's Voronoi Texture in Arnold's
# place: each scene rebuilt with Blender's nodes ('voronoi') and with no noise at all
# ('empty', what the comparison subtracts), beside ours uniform and adaptive (optimal
# order, PCG). renders/voronoi_scenes.py builds them.
SCENE_NOISES = ("voronoi", "empty")
VORONOI_COMPARISON = (("uniform", "optimal", "PCG"), ("adaptive", "optimal", "PCG"))


def scene_name(scene: str, variant: str, traversal: str, hash_: str = "PCG") -> str:
    return f"{scene.capitalize()} scene, {variant} grid, {traversal} order, {hash_}"


def scene_noise_name(scene: str, noise: str) -> str:
    what = {"voronoi": "Blender Voronoi Texture", "empty": "empty (no noise)"}[noise]
    return f"{scene.capitalize()} scene, {what}"


def scene_configs(scene_list=catalogue.SCENES) -> list[dict]:
    """Paper Table 2 style: each scene on both grids with both orders and every hash of
    the paper; then each scene built with Blender's Voronoi Texture and with no noise."""
    out = [dict(name=scene_name(s, v, t, h), kind="scene", system="osl", scene=s, variant=v,
                traversal=t, hash=h, noise="cellular", dims=3, feature=None)
           for s in scene_list for h in SCENE_HASHES for v, t in SCENE_VARIANTS]
    out += [dict(name=scene_noise_name(s, n), kind="scene", system="osl", scene=s,
                 variant="uniform", traversal=None, hash=None, noise=n, dims=3, feature=None)
            for s in scene_list for n in SCENE_NOISES]
    return out


def in_voronoi_comparison(cfg: dict) -> bool:
    """Whether a scene configuration is a row of the Blender Voronoi comparison."""
    return cfg["noise"] != "cellular" or (
        (cfg["variant"], cfg["traversal"], cfg["hash"]) in VORONOI_COMPARISON)


def worley_counterpart(cfg: dict) -> str | None:
    """Name of the same Cellular configuration with Worley's order (the paper's baseline)."""
    if cfg["kind"] == "scene":
        return None if cfg["traversal"] in ("worley", None) else scene_name(
            cfg["scene"], cfg["variant"], "worley", cfg["hash"])
    if cfg["kind"] != "cellular" or cfg["traversal"] != "optimal":
        return None
    return cellular_name(cfg["dims"], cfg["feature"], "worley", cfg["hash"], cfg["depth"],
                         cfg.get("detail", 0))


def blender_counterpart(cfg: dict) -> str | None:
    """Name of Blender's Voronoi (OSL) with the same dimension and feature, if it has one."""
    if cfg["kind"] not in ("cellular", "blender", "materialx", "node") or (
            cfg["feature"] not in BLENDER_FEATURE_IDS):
        return None
    return blender_name(cfg["dims"], cfg["feature"], "osl", cfg.get("detail", 0),
                        cfg.get("metric", "EUCLIDEAN"), cfg.get("exponent"))

