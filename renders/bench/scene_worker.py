"""The bpy side of the production-scene benchmark (paper Table 2 style).

`renders/scenes.py` builds the rock or the flake scene into an emptied file, so each
variant renders in a process of its own: build, set every Cellular Noise node's traversal
and hash, one first render (compile + JIT + shading), then timed renders with persistent
data. A variant whose noise is 'voronoi' or 'empty' is the scene rebuilt with Blender's
Voronoi Texture or with no noise (`renders/voronoi_scenes.py`), timed the same way.
"""
from __future__ import annotations

import bpy

import addon
from renders import scenes, voronoi_scenes
from renders.bench.worker import _timed_render


def _set_every_cellular_node(**settings) -> int:
    count = 0
    for material in bpy.data.materials:
        for node in material.node_tree.nodes if material.node_tree else ():
            if addon.is_cellular_node(node):
                addon.set_settings(node, **settings)
                count += 1
    return count


def run(spec: dict) -> dict:
    """Render `spec["scene"]` / `spec["variant"]` with `spec["traversal"]` and `spec["hash"]`,
    or (`spec["noise"]` 'voronoi' | 'empty') the scene rebuilt without Cellular Noise."""
    noise = spec.get("noise", "cellular")
    if noise == "cellular":
        scene = scenes.build(spec["scene"], spec["variant"])
        nodes = _set_every_cellular_node(traversal=spec["traversal"].upper(),
                                         hash=spec["hash"].upper())
    else:
        scene = voronoi_scenes.build(spec["scene"], noise)
        nodes = 0
    width, height = spec["scene_resolution"]
    scenes.configure_render(scene, width, height, spec["scene_samples"][spec["scene"]])
    scene.render.use_persistent_data = True
    first = _timed_render(scene)
    times = [_timed_render(scene) for _ in range(spec["scene_renders"])]
    return {"first": first, "times": times, "cellular_nodes": nodes,
            "census": voronoi_scenes.node_census(), "blender": bpy.app.version_string}
