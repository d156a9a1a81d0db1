"""The bpy side of `make bench-count`, run under callgrind (renders/bench/count.py).

Callgrind starts with its instrumentation off, so bpy's start and every compile + JIT
run at near native speed. Each configuration gets a plane in a persistent-data scene of
the timing benchmark (worker.TimingScene, Cycles CPU with OSL), rendered with one
thread: first with the instrumentation off (it compiles and JITs the material), then
with it on, twice (it only shades). After each counted render `os.getloadavg()` makes
callgrind (--dump-before=getloadavg) write what it counted since its last dump, so the
dumps come in the order `run` returns. (The first dump after the instrumentation is
switched on holds garbage, wrapped-around negative totals: one is made and dropped.)
"""
from __future__ import annotations

import os
import subprocess
import time

import bpy

from renders.bench import graph
from renders.bench.worker import TimingScene, _log

COUNTED_RENDERS = ("second", "third")


def one_thread(scene) -> None:
    scene.render.threads_mode = "FIXED"
    scene.render.threads = 1


def instrumentation(callgrind_control: str, on: bool) -> None:
    """Switch callgrind's instrumentation of this process (through vgdb)."""
    proc = subprocess.run([callgrind_control, "-i", "on" if on else "off", str(os.getpid())],
                          capture_output=True, text=True)
    if proc.returncode != 0 or "Error" in proc.stdout + proc.stderr:
        raise RuntimeError("callgrind_control failed (is this process under callgrind?): "
                           + proc.stdout + proc.stderr)


def run(spec: dict) -> dict:
    """Render each of `spec["configs"]` once, then twice counted; return [name, render]
    per dump."""
    start = time.perf_counter()
    graph.prepare_script_compiler()
    scenes, dumps = {}, []
    for cfg in spec["configs"]:
        if cfg["system"] not in scenes:
            scenes[cfg["system"]] = TimingScene(cfg["system"], spec)
            one_thread(scenes[cfg["system"]].scene)
        scene = scenes[cfg["system"]]
        scene.add(cfg["name"], graph.noise_material(cfg, cfg["nodes"]))
        scene.render(cfg["name"])  # compile + JIT, not counted
        instrumentation(spec["callgrind_control"], True)
        os.getloadavg()  # the first dump after switching on holds no valid count
        dumps.append([cfg["name"], "switched on"])
        for render in COUNTED_RENDERS:
            scene.render(cfg["name"])
            os.getloadavg()  # callgrind dumps here
            dumps.append([cfg["name"], render])
        instrumentation(spec["callgrind_control"], False)
        _log(f"counted {cfg['name']} ({time.perf_counter() - start:.0f} s)")
    return {"dumps": dumps, "blender": bpy.app.version_string}
