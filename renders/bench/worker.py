"""The bpy side of the benchmark: build every configuration, then time them.

Shading time: one scene per shading system holds one plane per configuration, with
persistent data on; the camera moves from plane to plane, so after one warm-up render
(which compiles and JITs every material of the scene) nothing is compiled again, and
every configuration is timed once in each round, interleaved. Compile + JIT: a second scene per system with persistent data off and a tiny
resolution renders one plane whose material is switched per configuration; each of its
renders optimizes and JITs that material's shader group again, which is what a user's
first render (and every farm frame) pays.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import bpy

from renders.bench import graph


def _log(msg: str) -> None:
    print("[bench] " + msg, file=sys.stderr, flush=True)


def _timed_render(scene) -> float:
    start = time.perf_counter()
    bpy.ops.render.render(scene=scene.name)
    return time.perf_counter() - start


class TimingScene:
    """Persistent-data scene; `render(i)` times the plane of configuration slot i."""

    def __init__(self, system: str, spec: dict):
        self.scene = graph.bench_scene("bench_" + system, system, spec["resolution"],
                                       spec["samples"], persistent=True)
        self.slots: dict[str, int] = {}

    def add(self, name: str, material) -> None:
        self.slots[name] = len(self.slots)
        graph.plane(name, self.scene, material, x=graph.PLANE_SPACING * self.slots[name])

    def render(self, name: str) -> float:
        self.scene.camera.location.x = graph.PLANE_SPACING * self.slots[name]
        return _timed_render(self.scene)


class CompileScene:
    """Non-persistent tiny scene; `render(material)` is one compile + JIT + sync."""

    def __init__(self, system: str, spec: dict):
        self.scene = graph.bench_scene("compile_" + system, system, spec["compile_resolution"],
                                       1, persistent=False)
        self.plane = None

    def render(self, material) -> float:
        if self.plane is None:
            self.plane = graph.plane("compile_plane", self.scene, material)
        self.plane.data.materials[0] = material
        return _timed_render(self.scene)


def _rotated(items: list, r: int) -> list:
    """Round r starts at a different configuration, so no one always follows another."""
    k = r % len(items) if items else 0
    return items[k:] + items[:k]


def run(spec: dict) -> dict:
    """Build and time `spec["configs"]`; return per configuration its timed renders
    ('times') and its compile probes ('first')."""
    graph.prepare_script_compiler()
    if spec.get("cellular_osl"):
        graph.SOURCES["cellular"] = Path(spec["cellular_osl"])
    configs = spec["configs"]
    systems = sorted({c["system"] for c in configs})
    timing = {s: TimingScene(s, spec) for s in systems}
    compiling = {s: CompileScene(s, spec) for s in systems}
    materials = {}
    for cfg in configs:
        materials[cfg["name"]] = graph.noise_material(cfg, spec["nodes"])
        timing[cfg["system"]].add(cfg["name"], materials[cfg["name"]])
    results = {c["name"]: {"times": [], "first": [], "warmup": None} for c in configs}
    for system, scene in timing.items():  # compiles and JITs every material of the scene
        first = next(c["name"] for c in configs if c["system"] == system)
        results[first]["warmup"] = scene.render(first)
        _log(f"warm-up render of the {system} scene: {results[first]['warmup']:.2f} s")
    for r in range(spec["rounds"]):
        for cfg in _rotated(configs, r):
            results[cfg["name"]]["times"].append(timing[cfg["system"]].render(cfg["name"]))
        _log(f"round {r + 1}/{spec['rounds']} done")
    for r in range(spec["compile_rounds"]):
        for cfg in _rotated(configs, r):
            seconds = compiling[cfg["system"]].render(materials[cfg["name"]])
            results[cfg["name"]]["first"].append(seconds)
        _log(f"compile round {r + 1}/{spec['compile_rounds']} done")
    return {"results": results, "blender": bpy.app.version_string}
