"""Inside bpy: a custom OSL shader, with settings typed on the Script node, rendered by
Cycles at chosen (u, v) points (tests/test_density_image_matches_cycles.py).

job.json: {"shader": OSL source, "cases": [{input name: value typed on the node}, ...],
"tile": side of one case's square tile, "columns": tiles per row, "blend": optional
path to save the file to before the render (so that "//" paths have a folder)}.
queries.npy: (n, 4) float32, read by the shader's ``color Query`` input (x, y, z) and
``float QueryW`` (w) through a Closest lookup of a float image at Window coordinates
(exact floats, as in tests/probe). Each case's tile emits the shader's ``Out`` colour;
render.npy holds the (cases, n, 3) float32 values read back from a 32-bit EXR.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import bpy
import numpy as np

from renders import cycles_scene
from tests.probe.bpy_side import (emit, float_image, query_sockets, render_tiles, script_node,
                                  text_datablock, tiles_object)


def _query_texels(queries: np.ndarray, lay: dict, n_cases: int) -> np.ndarray:
    tile, n = lay["tile"], len(queries)
    index = np.minimum(np.arange(tile * tile), n - 1).reshape(tile, tile)
    texels = np.zeros((lay["height"], lay["width"], 4), np.float32)
    for case in range(n_cases):
        x0, y0 = (case % lay["columns"]) * tile, (case // lay["columns"]) * tile
        texels[y0:y0 + tile, x0:x0 + tile] = queries[index]
    return texels


def render(job_dir: str) -> dict:
    job = Path(job_dir)
    spec = json.loads((job / "job.json").read_text())
    queries = np.load(job / "queries.npy").astype(np.float32)
    cases = spec["cases"]
    n = len(queries)
    tile = max(4, math.ceil(math.sqrt(n)))  # Blender renders at least 4 pixels wide
    columns = max(1, math.ceil(math.sqrt(len(cases))))
    rows = math.ceil(len(cases) / columns)
    lay = {"tile": tile, "columns": columns, "rows": rows,
           "width": columns * tile, "height": rows * tile}
    scene = cycles_scene.configure(cycles_scene.empty_file(), lay["width"], lay["height"],
                                   exact=True)
    image = float_image("di_queries", _query_texels(queries, lay, len(cases)))
    shader_text = text_datablock("density_image_probe.osl", spec["shader"])
    materials, seen = [], []
    for i, case in enumerate(cases):
        material = bpy.data.materials.new(f"di_{i}")
        if hasattr(material, "use_nodes") and not material.node_tree:
            material.use_nodes = True
        nodes, links = material.node_tree.nodes, material.node_tree.links
        nodes.clear()
        color, alpha = query_sockets(nodes, links, image)
        node = script_node(nodes, shader_text)
        links.new(color, node.inputs["Query"])
        if "QueryW" in node.inputs:
            links.new(alpha, node.inputs["QueryW"])
        for name, value in case.items():
            node.inputs[name].default_value = value
        seen.append({name: node.inputs[name].default_value for name in case})
        emit(nodes, links, node.outputs["Out"])
        materials.append(material)
    tiles_object(scene, lay, {"cn_group": [float(i) for i in range(len(cases))]}, materials, 1)
    if spec.get("blend"):
        bpy.ops.wm.save_as_mainfile(filepath=spec["blend"])
    seconds = render_tiles(scene, lay, job)
    pixels = np.load(job / "render.npy")
    ys, xs = np.divmod(np.arange(n), tile)
    out = np.stack([pixels[(c // columns) * tile + ys, (c % columns) * tile + xs]
                    for c in range(len(cases))])
    np.save(job / "render.npy", out.astype(np.float32))
    return {"render_seconds": seconds, "version": list(bpy.app.version), "seen": seen}
