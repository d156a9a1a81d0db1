"""Probe the cellular_noise OSL shader inside Cycles at chosen query positions.

``probe(combinations, queries)`` renders ONE image in a fresh bpy subprocess and returns,
per settings combination, the inputs the Script node actually saw and all its outputs.

How it stays exact and fast (see shared/NOTES.md):
- One material serves every combination: the settings reach the Script node from
  face attributes of one mesh (one quad per combination and output group), so Cycles
  optimises and JIT-compiles the shader group once per render, not once per combination.
  ``constant_settings=True`` instead gives each combination its own material with the
  settings typed into the node (the path a user takes; one JIT per combination).
- The query positions come from a 32-bit float image looked up with Window
  coordinates and Closest interpolation: pixel (x, y) of the render reads texel (x, y).
- Each query is shaded in ``len(GROUPS)`` pixels; a small selector script (exact
  assignments, no arithmetic, so NaN/Inf pass through unchanged) emits one group of
  three floats per pixel: the Vector and W the node saw, then every output.
- Emission, 1 sample, filter width 0.01, view transform Standard, 32-bit float EXR:
  the EXR holds the shader's floats bit for bit (checked by ``test_osl_probe.py``).
- Non-finite inputs are made with Vector Math / Math nodes (1e30 * 1e30 = inf,
  inf * 0 = NaN), because Cycles replaces non-finite texels of an image by 0.
"""
from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bpy_runner import REPO, run_bpy  # noqa: E402

sys.path.insert(0, str(REPO))
from addon import vocabulary as vocab  # noqa: E402

# CELLULAR_PROBE_SHADER=path probes another file (e.g. a deliberately corrupted copy).
SHADER_PATH = Path(os.environ.get("CELLULAR_PROBE_SHADER", REPO / "osl" / "cellular_noise.osl"))

# Script-node inputs fed by the probe, with their OSL type ("int", "float", "vector"),
# and their defaults: every setting of the shader (addon/vocabulary.py).
SETTINGS = {name: vocab.shader_type(name) for name in vocab.shader_defaults()}
DEFAULTS = vocab.shader_defaults()
# What each pixel group emits: three floats named (probe result key, component).
GROUPS = (
    (("Vector", 0), ("Vector", 1), ("Vector", 2)),
    (("W", 0), ("Distance", 0), ("Random", 0)),
    (("Color", 0), ("Color", 1), ("Color", 2)),
    (("Position", 0), ("Position", 1), ("Position", 2)),
    (("OutW", 0), ("Dimensions", 0), ("Feature", 0)),
)
RESULT_WIDTH = {"Vector": 3, "W": 1, "Distance": 1, "Random": 1, "Color": 3,
                "Position": 3, "OutW": 1, "Dimensions": 1, "Feature": 1}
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
    float Random = 0, float Dimensions = 0, float Feature = 0, output color Out = 0)
{
    if (Group < 0.5) Out = coded(VectorIn[0], VectorIn[1], VectorIn[2]);
    else if (Group < 1.5) Out = coded(WIn, Distance, Random);
    else if (Group < 2.5) Out = coded(Color[0], Color[1], Color[2]);
    else if (Group < 3.5) Out = coded(Position[0], Position[1], Position[2]);
    else Out = coded(OutW, Dimensions, Feature);
}
""" % (SENTINELS["nan"], SENTINELS["inf"], SENTINELS["-inf"])


@dataclass
class ProbeResult:
    """Per combination: dict of arrays (Vector (n,3), W (n,), outputs...)."""
    combinations: list
    values: list
    seconds: float          # wall time of the bpy subprocess
    render_seconds: float   # time of bpy.ops.render.render() alone

    def __repr__(self):
        return (f"ProbeResult({len(self.combinations)} combinations, {self.seconds:.1f} s, "
                f"render {self.render_seconds:.1f} s)")


def settings_of(combination: dict) -> dict:
    """The full settings of a combination: DEFAULTS overridden by its shader inputs."""
    unknown = set(combination) - set(SETTINGS) - {"poison"}
    if unknown:
        raise KeyError(f"unknown shader inputs {sorted(unknown)}")
    return {name: combination.get(name, DEFAULTS[name]) for name in SETTINGS}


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
            row = {f"cn_{name}": settings[name] for name in SETTINGS}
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


def probe(combinations: list, queries, *, constant_settings: bool = False,
          shader_path: Path = SHADER_PATH, python: str | None = None,
          timeout: float = 900) -> ProbeResult:
    """Render every combination at ``queries`` ((n, 4): x, y, z, w) and read back."""
    combinations = [dict(combo) for combo in combinations]
    queries = np.asarray(queries, dtype=np.float32)
    n_queries = queries.shape[-2]
    lay = layout(len(combinations), n_queries)
    with tempfile.TemporaryDirectory(prefix="cellular-probe-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", query_image(queries, len(combinations), lay))
        job_spec = {"layout": lay, "faces": face_attributes(combinations),
                    "settings": [settings_of(c) for c in combinations],
                    "constant_settings": constant_settings,
                    "shader": Path(shader_path).read_text(), "selector": SELECTOR_OSL}
        (job / "job.json").write_text(json.dumps(job_spec))
        start = time.perf_counter()
        reports = run_bpy(f"import cycles_probe\nreport(cycles_probe.bpy_render({str(job)!r}))",
                          python=python, timeout=timeout,
                          env={"PYTHONPATH": str(Path(__file__).resolve().parent)})
        seconds = time.perf_counter() - start
        pixels = np.load(job / "render.npy")
    values = decode(pixels, len(combinations), n_queries, lay)
    return ProbeResult(combinations, values, seconds, reports[-1]["render_seconds"])


# ---------------------------------------------------------------- inside bpy -------------

def bpy_render(job_dir: str) -> dict:
    """Build the scene described by job.json, render it, save render.npy (bpy side)."""
    import bpy
    job = Path(job_dir)
    spec = json.loads((job / "job.json").read_text())
    lay = spec["layout"]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    _setup_render(scene, lay)
    image = _float_image("cn_queries", np.load(job / "queries.npy"))
    shader_text = _text("cellular_noise.osl", spec["shader"])
    selector_text = _text("probe_select.osl", spec["selector"])
    if spec["constant_settings"]:
        materials = [_material(f"cn_{i}", image, shader_text, selector_text, settings)
                     for i, settings in enumerate(spec["settings"])]
    else:
        materials = [_material("cn_all", image, shader_text, selector_text, None)]
    _tiles_object(scene, lay, spec["faces"], materials, len(GROUPS))
    _camera(scene, lay)
    out_path = str(job / "render.exr")
    scene.render.filepath = out_path
    start = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    render_seconds = time.perf_counter() - start
    np.save(job / "render.npy", _read_exr(out_path, lay))
    return {"render_seconds": render_seconds}


def _setup_render(scene, lay):
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.shading_system = True
    scene.cycles.samples = 1
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    scene.cycles.filter_width = 0.01
    scene.cycles.max_bounces = 0
    scene.cycles.seed = 0
    scene.render.resolution_x = lay["width"]
    scene.render.resolution_y = lay["height"]
    scene.render.resolution_percentage = 100
    scene.render.dither_intensity = 0.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):  # Blender 5
        settings.media_type = "IMAGE"
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.color_mode = "RGB"
    settings.exr_codec = "ZIP"


def _float_image(name, texels):
    import bpy
    height, width, _ = texels.shape
    image = bpy.data.images.new(name, width, height, alpha=True, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    image.alpha_mode = "CHANNEL_PACKED"
    image.pixels.foreach_set(np.ascontiguousarray(texels, dtype=np.float32).ravel())
    image.pack()
    return image


def _text(name, body):
    import bpy
    text = bpy.data.texts.new(name)
    text.write(body)
    return text


def _script_node(nodes, text):
    node = nodes.new("ShaderNodeScript")
    node.mode = "INTERNAL"
    node.script = text
    if not node.outputs:
        raise RuntimeError(f"script node for {text.name} has no sockets: compile failed")
    return node


def _attribute(nodes, name):
    node = nodes.new("ShaderNodeAttribute")
    node.attribute_type = "GEOMETRY"
    node.attribute_name = name
    return node


def _math(nodes, links, node_type, operation, a, b):
    node = nodes.new(node_type)
    node.operation = operation
    links.new(a, node.inputs[0])
    links.new(b, node.inputs[1])
    return node.outputs[0]


def _poisoned(nodes, links, value, prefix, vector):
    """value + (a * a) * m, from face attributes: + 0 normally, +-inf or NaN on demand."""
    kind, out = ("ShaderNodeVectorMath", "Vector") if vector else ("ShaderNodeMath", "Fac")
    a = _attribute(nodes, prefix + ("a" if vector else "wa")).outputs[out]
    m = _attribute(nodes, prefix + ("m" if vector else "wm")).outputs[out]
    square = _math(nodes, links, kind, "MULTIPLY", a, a)
    poison = _math(nodes, links, kind, "MULTIPLY", square, m)
    return _math(nodes, links, kind, "ADD", value, poison)


def _material(name, image, shader_text, selector_text, settings):
    """Image -> (poison) -> cellular_noise -> selector -> emission."""
    import bpy
    material = bpy.data.materials.new(name)
    if hasattr(material, "use_nodes") and not material.node_tree:
        material.use_nodes = True
    tree = material.node_tree
    nodes, links = tree.nodes, tree.links
    nodes.clear()
    coords = nodes.new("ShaderNodeTexCoord")
    texture = nodes.new("ShaderNodeTexImage")
    texture.image = image
    texture.interpolation = "Closest"
    texture.extension = "EXTEND"
    links.new(coords.outputs["Window"], texture.inputs["Vector"])
    vector = _poisoned(nodes, links, texture.outputs["Color"], "cn_poison_", True)
    w = _poisoned(nodes, links, texture.outputs["Alpha"], "cn_poison_", False)
    noise = _script_node(nodes, shader_text)
    links.new(vector, noise.inputs["Vector"])
    links.new(w, noise.inputs["W"])
    for input_name, kind in SETTINGS.items():
        socket = noise.inputs[input_name]
        if settings is None:
            attr = _attribute(nodes, f"cn_{input_name}")
            links.new(attr.outputs["Vector" if kind == "vector" else "Fac"], socket)
        else:
            socket.default_value = settings[input_name]
    select = _script_node(nodes, selector_text)
    links.new(_attribute(nodes, "cn_group").outputs["Fac"], select.inputs["Group"])
    links.new(vector, select.inputs["VectorIn"])
    links.new(w, select.inputs["WIn"])
    for output_name in ("Distance", "Color", "Position", "OutW", "Random"):
        links.new(noise.outputs[output_name], select.inputs[output_name])
    for input_name in ("Dimensions", "Feature"):  # the ints the node saw, as floats
        seen = nodes.new("ShaderNodeMath")
        seen.operation = "ADD"
        seen.inputs[1].default_value = 0.0
        if settings is None:
            links.new(_attribute(nodes, f"cn_{input_name}").outputs["Fac"], seen.inputs[0])
        else:
            seen.inputs[0].default_value = settings[input_name]
        links.new(seen.outputs[0], select.inputs[input_name])
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    links.new(select.outputs["Out"], emission.inputs["Color"])
    output = nodes.new("ShaderNodeOutputMaterial")
    links.new(emission.outputs["Emission"], output.inputs["Surface"])
    return material


def _tiles_object(scene, lay, faces, materials, groups):
    """One quad per (combination, group), pixel-aligned (1 pixel = 1 unit)."""
    import bpy
    tile = lay["tile"]
    n_faces = len(faces["cn_group"])
    verts, polys = [], []
    for block in range(n_faces):
        x0, y0 = block_origin(block, lay)
        base = len(verts)
        verts += [(x0, y0, 0), (x0 + tile, y0, 0), (x0 + tile, y0 + tile, 0), (x0, y0 + tile, 0)]
        polys.append((base, base + 1, base + 2, base + 3))
    mesh = bpy.data.meshes.new("cn_tiles")
    mesh.from_pydata(verts, [], polys)
    for name, values in faces.items():
        values = np.asarray(values, dtype=np.float32)
        is_vector = values.ndim == 2
        attr = mesh.attributes.new(name, "FLOAT_VECTOR" if is_vector else "FLOAT", "FACE")
        attr.data.foreach_set("vector" if is_vector else "value", values.ravel())
    for material in materials:
        mesh.materials.append(material)
    if len(materials) > 1:
        mesh.polygons.foreach_set("material_index", np.arange(n_faces) // groups)
    mesh.update()
    obj = bpy.data.objects.new("cn_tiles", mesh)
    scene.collection.objects.link(obj)


def _camera(scene, lay):
    import bpy
    camera = bpy.data.cameras.new("cn_camera")
    camera.type = "ORTHO"
    camera.ortho_scale = max(lay["width"], lay["height"])
    camera.clip_start, camera.clip_end = 0.1, 100.0
    obj = bpy.data.objects.new("cn_camera", camera)
    obj.location = (lay["width"] / 2, lay["height"] / 2, 10.0)
    scene.collection.objects.link(obj)
    scene.camera = obj


def _read_exr(path, lay):
    import bpy
    image = bpy.data.images.load(path)
    image.colorspace_settings.name = "Non-Color"
    pixels = np.empty(lay["width"] * lay["height"] * image.channels, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    return pixels.reshape(lay["height"], lay["width"], image.channels)[:, :, :3]


# ------------------------------------------------------- comparison with the reference ----

DISTANCE_TOLERANCE = 1e-4   # absolute, in cell units
# OSL's pow() is a fast approximation: a Minkowski distance sums d powers and takes a
# 1/p power of the sum, so with p < 1 its error reached 1.6e-4 at distance 0.7 (measured).
MINKOWSKI_TOLERANCE = 5e-4  # relative to max(1, distance)
ROUNDING_TOLERANCE = 1e-5   # relative (absolute near 0) for Position, W, Color, Random
# reference output key -> probe result key
OUTPUT_KEYS = {"distance": "Distance", "color": "Color", "position": "Position",
               "w": "OutW", "random": "Random"}


def reference_settings(settings: dict):
    from generator.reference import Settings
    return Settings(**{vocab.snake(name): (tuple(value) if isinstance(value, (list, tuple))
                                     else value) for name, value in settings.items()})


def reference_outputs(values: dict, settings: dict) -> dict:
    """The reference at the Vector and W the shader saw, keyed like the probe results."""
    from generator.reference import evaluate
    out = evaluate(values["Vector"].astype(np.float64), values["W"].astype(np.float64),
                   reference_settings(settings))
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
    from generator.reference import Metric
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
    point = np.concatenate([values["Position"], values["OutW"][:, None]], axis=1)[:, :s.dimensions]
    ref_point = np.concatenate([ref["Position"], ref["OutW"][:, None]], axis=1)[:, :s.dimensions]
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
    exact = {name: differs(values[name], ref[name], ROUNDING_TOLERANCE, True)
             for name in EXACT_OUTPUTS}
    # A tie: another cell (other Color or Random) whose point is as close. A moved point
    # of the same cell is never a tie.
    other_cell = exact["Color"] | exact["Random"]
    ties = other_cell & tie_queries(values, ref, settings)
    from generator.reference import MINKOWSKI, sanitize
    if sanitize(reference_settings(settings)).metric == MINKOWSKI:
        distance_bad = differs(values["Distance"], ref["Distance"], MINKOWSKI_TOLERANCE, True)
    else:
        distance_bad = differs(values["Distance"], ref["Distance"], DISTANCE_TOLERANCE, False)
    bad = {"Distance": distance_bad}
    bad.update({name: mask & ~ties for name, mask in exact.items()})
    return Comparison(settings, bad, ties, values, ref)


# Reference results are cached here, keyed by the generator's sources, the settings and
# the queries: the reference takes seconds per call in 4D, the render milliseconds.
REFERENCE_CACHE = REPO / "tests" / "out" / "reference-cache"


def _reference_key(values: dict, settings: dict) -> str:
    import hashlib
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
    for source in sorted((REPO / "generator").glob("*.py")):
        digest.update(source.read_bytes())
    digest.update(values["Vector"].tobytes() + values["W"].tobytes())
    return digest.hexdigest()[:32]


def _reference_job(job):
    values, settings = job
    path = REFERENCE_CACHE / (_reference_key(values, settings) + ".npz")
    if path.exists():
        with np.load(path) as cached:
            return dict(cached)
    ref = reference_outputs(values, settings)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(f".{os.getpid()}.npz")
    np.savez(partial, **ref)
    os.replace(partial, path)
    return ref


def compare_all(result: ProbeResult, workers: int | None = None) -> list:
    """compare() for every combination of a probe result, the reference evaluated in
    parallel processes, once per settings (the traversal does not change exact results)
    and query set."""
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing
    jobs, keys = {}, []
    for combo, values in zip(result.combinations, result.values):
        settings = settings_of(combo)
        key = (json.dumps({k: v for k, v in settings.items() if k != "Traversal"}),
               values["Vector"].tobytes(), values["W"].tobytes())
        jobs.setdefault(key, (values, settings))
        keys.append(key)
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        refs = dict(zip(jobs, pool.map(_reference_job, jobs.values())))
    return [compare(values, settings_of(combo), refs[key])
            for combo, values, key in zip(result.combinations, result.values, keys)]
