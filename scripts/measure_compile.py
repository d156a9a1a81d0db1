"""Measure the cost of the OSL shaders in Cycles (issue 3, item 4).

Prints, for bpy as a module (this interpreter's):
- the compile time of each osl/*.osl with Cycles' compiler (``_cycles.osl_compile``),
  median of several runs in one process;
- the first-render latency of a small scene (16x16 pixels, 1 sample) whose material sums
  the Distance of 1 or 16 Script-node instances (different Seeds): the time of the first
  ``render()`` in a fresh process, which pays Cycles' OSL optimisation and JIT, next to a
  second render of the same scene with persistent data (shading only). Median of fresh
  processes.

Usage: python scripts/measure_compile.py [--runs N] [--shader osl/x.osl]
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from renders.bpy_process import run_bpy  # noqa: E402

COMPILE = r'''
import _cycles, tempfile, time, os
times, ok = [], True
for _ in range({runs}):
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        ok = _cycles.osl_compile({source!r}, os.path.join(tmp, "out.oso")) and ok
        times.append(time.perf_counter() - start)
report({{"ok": ok, "times": times}})
'''

FIRST_RENDER = r'''
import time
from renders import cycles_scene
scene = cycles_scene.configure(cycles_scene.empty_file(), 16, persistent_data=True)
cycles_scene.ortho_camera(scene)
plane = cycles_scene.plane(scene)
material = bpy.data.materials.new("m")
if not material.node_tree:
    material.use_nodes = True
nodes, links = material.node_tree.nodes, material.node_tree.links
nodes.clear()
text = bpy.data.texts.load({source!r})
start = time.perf_counter()
total = None
for i in range({instances}):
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
emission = nodes.new("ShaderNodeEmission")
links.new(total, emission.inputs["Strength"])
output = nodes.new("ShaderNodeOutputMaterial")
links.new(emission.outputs[0], output.inputs["Surface"])
plane.data.materials.append(material)
times = []
for _ in range(2):
    start = time.perf_counter()
    bpy.ops.render.render()
    times.append(time.perf_counter() - start)
report({{"setup": setup, "first": times[0], "second": times[1]}})
'''


def compile_times(source: Path, runs: int) -> list:
    result = run_bpy(COMPILE.format(source=str(source), runs=runs))[-1]
    if not result["ok"]:
        raise SystemExit(f"{source}: Cycles' OSL compiler reported errors")
    return result["times"]


def first_render(source: Path, instances: int, runs: int) -> dict:
    samples = [run_bpy(FIRST_RENDER.format(source=str(source), instances=instances))[-1]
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
