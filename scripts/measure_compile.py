"""Measure the cost of the OSL shaders in Cycles: compile time and first-render latency.

Prints, for bpy as a module (this interpreter's):
- the compile time of each osl/*.osl with Cycles' compiler (``_cycles.osl_compile``),
  median of several runs in one process;
- the first-render latency of a small scene (16x16 pixels, 1 sample) whose material sums
  the Distance of 1 or 16 Script-node instances (different Seeds): the time of the first
  ``render()`` in a fresh process, which pays Cycles' OSL optimisation and JIT, next to a
  second render of the same scene with persistent data (shading only). Median of fresh
  processes.

Usage: python -m scripts.measure_compile [--runs N] [--shader osl/x.osl]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from renders.bpy_process import REPO, run_bpy_function

BPY_SIDE = "scripts.measure_compile"  # this module, imported in the bpy subprocess

# --- inside bpy (called through run_bpy_function) ---------------------------------------

def bpy_compile_times(source: str, runs: int) -> dict:
    """``_cycles.osl_compile`` of ``source``, ``runs`` times in this process."""
    import _cycles
    times, ok = [], True
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            ok = _cycles.osl_compile(source, os.path.join(tmp, "out.oso")) and ok
            times.append(time.perf_counter() - start)
    return {"ok": bool(ok), "times": times}


def bpy_first_render(source: str, instances: int) -> dict:
    """A 16x16 plane whose emission sums the Distance of ``instances`` Script nodes
    (Seeds 0, 1, ...): the time to add the nodes, of the first render and of a second one
    with persistent data."""
    import bpy
    from renders import cycles_scene
    scene = cycles_scene.configure(cycles_scene.empty_file(), 16, persistent_data=True)
    cycles_scene.ortho_camera(scene)
    material, tree, _ = cycles_scene.emission_material("m")
    nodes, links = tree.nodes, tree.links
    emission = next(node for node in nodes if node.bl_idname == "ShaderNodeEmission")
    cycles_scene.plane(scene, material)
    text = bpy.data.texts.load(source)
    start = time.perf_counter()
    total = None
    for i in range(instances):
        node = nodes.new("ShaderNodeScript")
        node.mode = "INTERNAL"
        node.script = text
        node.inputs["Seed"].default_value = i
        if total is None:
            total = node.outputs["Distance"]
        else:
            add = nodes.new("ShaderNodeMath")
            links.new(total, add.inputs[0])
            links.new(node.outputs["Distance"], add.inputs[1])
            total = add.outputs[0]
    setup = time.perf_counter() - start
    links.new(total, emission.inputs["Strength"])
    times = []
    for _ in range(2):
        start = time.perf_counter()
        bpy.ops.render.render()
        times.append(time.perf_counter() - start)
    return {"setup": setup, "first": times[0], "second": times[1]}


# --- outside ------------------------------------------------------------------------------

def compile_times(source: Path, runs: int) -> list:
    result = run_bpy_function(f"{BPY_SIDE}:bpy_compile_times", source=str(source), runs=runs)
    if not result["ok"]:
        raise SystemExit(f"{source}: Cycles' OSL compiler reported errors")
    return result["times"]


def first_render(source: Path, instances: int, runs: int) -> dict:
    samples = [run_bpy_function(f"{BPY_SIDE}:bpy_first_render", source=str(source), instances=instances)
               for _ in range(runs)]
    return {key: statistics.median(s[key] for s in samples) for key in samples[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--shader", type=Path, action="append")
    args = parser.parse_args()
    shaders = args.shader or sorted((REPO / "osl").glob("*.osl"))
    print(f"python {sys.version.split()[0]}, median of {args.runs} runs")
    for source in shaders:
        times = compile_times(source, args.runs)
        print(f"{source.name}: compile {statistics.median(times) * 1000:.0f} ms "
              f"(min {min(times) * 1000:.0f}, max {max(times) * 1000:.0f})")
        for instances in (1, 16):
            t = first_render(source, instances, args.runs)
            print(f"  {instances:2d} node(s): node setup (add-on compile) {t['setup']:.2f} s, "
                  f"first render (optimise + JIT + shade) {t['first']:.2f} s, "
                  f"second render (persistent data) {t['second']:.3f} s")


if __name__ == "__main__":
    main()
