"""The bpy side of the benchmark: build every configuration, then time them.

One scene per shading system holds one plane per configuration, with persistent data on;
the camera moves from plane to plane. The planes are added one at a time, each followed
by two tiny renders of it: with persistent data, Cycles optimizes and JITs only the new
material in the first, so first minus second is the configuration's compile + JIT, what
a user's first render (and every farm frame) pays over the shading. After that nothing
compiles again, and every configuration is timed once per round at full resolution,
the rounds interleaving all configurations.
"""
from __future__ import annotations

import sys
import time

import bpy

from renders.bench import graph
from renders.bench.configs import JIT_COPIES, tiny_percentage


def _log(msg: str) -> None:
    print("[bench] " + msg, file=sys.stderr, flush=True)


def _timed_render(scene) -> dict:
    """Wall time and CPU time (all threads of this process) of one render. On a shared
    machine the CPU time is the steadier measure: it does not count waiting for a core."""
    wall, cpu = time.perf_counter(), time.process_time()
    bpy.ops.render.render(scene=scene.name)
    return {"wall": time.perf_counter() - wall, "cpu": time.process_time() - cpu}


class TimingScene:
    """Persistent-data scene; `render(name)` times the plane of that configuration."""

    def __init__(self, system: str, spec: dict):
        self.scene = graph.bench_scene("bench_" + system, system, spec["resolution"],
                                       spec["samples"], persistent=True)
        self.slots: dict[str, int] = {}

    def add(self, name: str, material) -> None:
        self.slots[name] = len(self.slots)
        graph.plane(name, self.scene, material, x=graph.PLANE_SPACING * self.slots[name])

    def render(self, name: str, percentage: int = 100) -> dict:
        self.scene.camera.location.x = graph.PLANE_SPACING * self.slots[name]
        self.scene.render.resolution_percentage = percentage
        return _timed_render(self.scene)

    def first_renders(self, name: str) -> tuple[dict, dict]:
        """A new configuration's first render and the one after it, both tiny: the
        difference is its compile + JIT, with next to no shading noise in it."""
        tiny = tiny_percentage(self.scene.render.resolution_x)
        first = self.render(name, tiny)
        return first, self.render(name, tiny)


def _rotated(items: list, r: int) -> list:
    """Round r starts at a different configuration, so no one always follows another."""
    k = r % len(items) if items else 0
    return items[k:] + items[:k]


def run(spec: dict) -> dict:
    """Build and time `spec["configs"]` (all of one shading system); return per
    configuration its first render ('first') and its timed renders ('times')."""
    graph.prepare_script_compiler()
    configs = spec["configs"]
    scenes = {s: TimingScene(s, spec) for s in sorted({c["system"] for c in configs})}
    results = {}
    for cfg in configs:
        scene = scenes[cfg["system"]]
        scene.add(cfg["name"], graph.noise_material(cfg, cfg["nodes"]))
        first, warm = scene.first_renders(cfg["name"])
        results[cfg["name"]] = {"first": [first], "warm_tiny": [warm], "times": []}
        # compile + JIT again on copies of the material: noise only ever adds time, so
        # the report takes the least of them
        for copy in range(1, JIT_COPIES):
            name = f"{cfg['name']} (copy {copy})"
            scene.add(name, graph.noise_material(dict(cfg, name=name), cfg["nodes"]))
            first, warm = scene.first_renders(name)
            results[cfg["name"]]["first"].append(first)
            results[cfg["name"]]["warm_tiny"].append(warm)
        _log(f"first render {cfg['name']}: {results[cfg['name']]['first'][0]}")
    for r in range(spec["rounds"]):
        for cfg in _rotated(configs, r):
            results[cfg["name"]]["times"].append(scenes[cfg["system"]].render(cfg["name"]))
        _log(f"round {r + 1}/{spec['rounds']} done")
    return {"results": results, "blender": bpy.app.version_string}
