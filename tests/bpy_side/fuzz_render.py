"""Render fuzzed settings through the Cellular Noise node (bpy side of test_fuzz_settings.py).

``render_cases(job_dir)`` reads ``job.json`` (a list of cases), builds one material per
case around ``addon.new_node`` (the node group a user adds), renders every case in ONE
Cycles image and saves the pixels as ``render.npy``. A case is::

    {"menus": {"feature": "F2", ...},          # dropdowns, through addon.new_node
     "inputs": {"Scale": {"typed": 0.0},       # a socket's default value, as typed
                "Seed": {"linked": 1e20},      # from a Value / Math node
                "Vector": {"linked": [x, y, z]},                  # from Combine XYZ
                "Vector": {"coordinates": [scale, dx, dy, dz]}}}  # Object coords * s + d

Values may be NaN or +-Inf (JSON's NaN/Infinity): Math nodes make them (1e30 * 1e30 = inf,
inf * 0 = NaN), as no Value node, image or attribute would. On 4.5, where the dropdowns
are Int sockets, ``inputs`` may also link a menu socket (an out-of-range code).

The layout, the selector that codes NaN/Inf as finite sentinels before the film, and the
tiles are the probe's (tests/probe/), so the test decodes the image with its ``decode``.
Called in a fresh bpy process through renders.bpy_process.run_bpy_function.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import sys
from pathlib import Path

import bpy

import addon
from renders import cycles_scene
from tests.probe import bpy_side as probe_scene
from tests.probe.encoding import GROUPS, SELECTOR_OSL, layout

# Each case is shaded in a square of this many pixels per selector group.
PIXELS_PER_CASE = 16
PRINTED_DURING_RENDER = "printed_during_render.txt"


def render_cases(job_dir: str) -> dict:
    job = Path(job_dir)
    cases = json.loads((job / "job.json").read_text())
    lay = layout(len(cases), PIXELS_PER_CASE)
    scene = probe_scene.tiles_scene(lay)
    selector = probe_scene.text_datablock("probe_select.osl", SELECTOR_OSL)
    built = [_case_material(f"fuzz_{i}", case, selector) for i, case in enumerate(cases)]
    faces = {"cn_group": [float(g) for _ in cases for g in range(len(GROUPS))]}
    probe_scene.tiles_object(scene, lay, faces, [material for material, _ in built], len(GROUPS))

    def render():
        with _output_to(job / PRINTED_DURING_RENDER):
            bpy.ops.render.render(write_still=True, scene=scene.name)

    render_seconds = probe_scene.render_tiles(scene, lay, job, render=render)
    return {"render_seconds": render_seconds, "layout": lay,
            "typed_read_back": [typed for _, typed in built],
            "printed": (job / PRINTED_DURING_RENDER).read_text(errors="replace")}


@contextlib.contextmanager
def _output_to(path: Path):
    """Send fds 1 and 2 (Cycles and OSL print from C) to a file for the duration."""
    sys.stdout.flush(), sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    target = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    os.dup2(target, 1), os.dup2(target, 2)
    os.close(target)
    try:
        yield
    finally:
        sys.stdout.flush(), sys.stderr.flush()
        for fd, fd_saved in zip((1, 2), saved):
            os.dup2(fd_saved, fd)
            os.close(fd_saved)


def _case_material(name, case, selector_text):
    """Material: fuzzed sources -> Cellular Noise node -> selector -> emission."""
    material, tree, emitted = cycles_scene.emission_material(name)
    node = addon.new_node(tree, **{"hash": "PCG", **case.get("menus", {})})  # the reference's default
    select = probe_scene.select_node_outputs(tree, node, selector_text, emitted)
    typed = {}
    for socket_name, spec in case.get("inputs", {}).items():
        socket = probe_scene.node_input(node, socket_name)
        if "typed" in spec:
            socket.default_value = spec["typed"]
            read = socket.default_value
            typed[socket_name] = list(read) if hasattr(read, "__len__") else read
            continue
        source = (_coordinates(tree, *spec["coordinates"]) if "coordinates" in spec
                  else _constant_vector(tree, spec["linked"]) if isinstance(spec["linked"], list)
                  else _constant(tree, spec["linked"]))
        tree.links.new(source, socket)
        if socket_name in ("Vector", "W"):  # echo the query the node saw
            tree.links.new(source, select.inputs[socket_name + "In"])
    return material, typed


def _constant(tree, value: float):
    """A float output of ``value``; NaN and +-Inf made with Math nodes."""
    nodes = tree.nodes
    if math.isfinite(value):
        node = nodes.new("ShaderNodeValue")
        node.outputs[0].default_value = value
        return node.outputs[0]
    inf = nodes.new("ShaderNodeMath")
    inf.operation = "MULTIPLY"
    inf.inputs[0].default_value = inf.inputs[1].default_value = 1e30
    factor = nodes.new("ShaderNodeMath")
    factor.operation = "MULTIPLY"
    tree.links.new(inf.outputs[0], factor.inputs[0])
    factor.inputs[1].default_value = 0.0 if math.isnan(value) else math.copysign(1.0, value)
    return factor.outputs[0]


def _constant_vector(tree, components):
    combine = tree.nodes.new("ShaderNodeCombineXYZ")
    for axis, value in enumerate(components):
        tree.links.new(_constant(tree, value), combine.inputs[axis])
    return combine.outputs[0]


def _coordinates(tree, scale, dx, dy, dz):
    """Object coordinates (they vary over the case's pixels) * scale + (dx, dy, dz)."""
    coords = tree.nodes.new("ShaderNodeTexCoord")
    scaled = tree.nodes.new("ShaderNodeVectorMath")
    scaled.operation = "SCALE"
    tree.links.new(coords.outputs["Object"], scaled.inputs[0])
    tree.links.new(_constant(tree, scale), scaled.inputs["Scale"])
    moved = tree.nodes.new("ShaderNodeVectorMath")
    moved.operation = "ADD"
    tree.links.new(scaled.outputs["Vector"], moved.inputs[0])
    tree.links.new(_constant_vector(tree, [dx, dy, dz]), moved.inputs[1])
    return moved.outputs["Vector"]
