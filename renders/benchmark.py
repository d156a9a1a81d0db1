"""`make bench`: Cellular Noise against Worley's order, Blender's Voronoi and MaterialX,
side by side in one Cycles run, and the project's performance targets.

    .venv/bin/python -m renders.benchmark [--quick] [--json] [--only TEXT] [--rounds N]

Prints a markdown table (median shading time with persistent data after a warm-up,
time net of the empty shader, ratios to Worley's order and to Blender's Voronoi, and
compile + JIT of a first render), a scaling table, and the performance targets (ours
against Blender's Voronoi: speed-ups, the adaptive grid's cost, compile + JIT). With
--json, prints the same numbers as JSON instead. No number here is a pass/fail test.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

from renders.bpy_process import REPO, BpyScriptError, run_bpy
from renders.bench import configs as C
from renders.bench import report

WORKLOADS = {
    # 4 nodes (1 in 4D), not 16: compile + JIT grows with the node count (one 4D Cellular
    # node takes many seconds) and the whole run must stay within ~20 minutes on 2 cores.
    # target_rounds: of the process of the performance targets' rows (15 rows: ~15 s a round)
    "full": dict(resolution=512, samples=4, nodes=4, nodes_4d=1, rounds=3, target_rounds=9,
                 scene_resolution=(320, 180), scene_samples={"rock": 4, "flake": 1},
                 scene_rounds=1, scene_renders=2, scene_compare_rounds=3, scene_compare_renders=4),
    "quick": dict(resolution=16, samples=1, nodes=1, nodes_4d=1, rounds=1, target_rounds=1,
                  scene_resolution=(16, 9),
                  scene_samples={"rock": 1, "flake": 1}, scene_rounds=0, scene_renders=1,
                  scene_compare_rounds=0, scene_compare_renders=1),
}
# The scene rows of the Blender Voronoi comparison (configs.in_voronoi_comparison) get
# more rounds and renders: they are compared net of the empty scene, a small difference
# of two whole renders.
WORKER_CODE = """
import json, os
from renders.bench import {module}
report({module}.run(json.load(open(os.environ["CELLULAR_BENCH_SPEC"]))))
"""


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny workload: checks only that "
                    "every configuration renders and the tables print")
    ap.add_argument("--json", action="store_true", help="print JSON instead of markdown")
    ap.add_argument("--save", type=Path, metavar="FILE", help="also write the JSON to FILE")
    ap.add_argument("--from-json", type=Path, metavar="FILE",
                    help="print the tables of a run saved with --save, without rendering")
    ap.add_argument("--only", action="append", default=[], metavar="TEXT",
                    help="keep configurations whose name contains TEXT (repeatable); "
                    "the empty shaders and the baselines of those kept always run")
    for key in ("resolution", "samples", "nodes", "nodes_4d", "rounds", "target_rounds",
                "scene_rounds", "scene_compare_rounds"):
        ap.add_argument("--" + key.replace("_", "-"), type=int, dest=key)
    ap.add_argument("--cellular-osl", type=Path, help="benchmark this Cellular Noise "
                    "source for every configuration instead of the variant of osl/ each needs "
                    "(for experiments)")
    ap.add_argument("--variant", action="append", default=[], metavar="LABEL=FILE",
                    help="also time every selected Cellular Noise row with this OSL file, "
                    "in the same process, as a row named '... [LABEL]' (repeatable; "
                    "for ablations)")
    args = ap.parse_args(argv)
    args.variants = C.variant_files(ap, args.variant)
    return args


def select(configs: list[dict], only: list[str]) -> list[dict]:
    """Configurations matching `only`, plus the empties and the baselines they need."""
    if not only:
        return configs
    keep = {c["name"] for c in configs if any(t in c["name"] for t in only)}
    for cfg in configs:
        if cfg["name"] in keep:
            keep |= {C.worley_counterpart(cfg), C.blender_counterpart(cfg)}
    for cfg in [c for c in configs if c["name"] in keep and c["kind"] != "scene"]:
        keep.add(C.empty_name(cfg["system"], cfg["nodes"]))
    # a Blender Voronoi comparison row needs the others of its scene (the empty one first)
    compared = {c["scene"] for c in configs if c["name"] in keep and c["kind"] == "scene"
                and C.in_voronoi_comparison(c)}
    keep |= {c["name"] for c in configs if c["kind"] == "scene" and c["scene"] in compared
             and C.in_voronoi_comparison(c)}
    return [c for c in configs if c["name"] in keep]


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} threads, {platform.system()} {platform.release()}"


def run_worker(spec: dict, module: str = "worker") -> dict:
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(spec, f)
    try:
        return run_bpy(WORKER_CODE.format(module=module), timeout=7200, capture_stderr=False,
                       env={"CELLULAR_BENCH_SPEC": f.name})[-1]
    finally:
        os.unlink(f.name)


def run_all(spec: dict) -> dict:
    """One worker process per shading system and per process of configs.in_processes:
    rendering a scene of the other system in the same process drops the persistent data,
    so everything would compile again."""
    merged = {"results": {}}
    for system in ("osl", "svm"):
        for process in (0, 1):
            part = [c for c in spec["configs"]
                    if c["system"] == system and c.get("process", 0) == process]
            if part:
                # the target rows: more rounds (the performance targets read their medians)
                rounds = spec.get("target_rounds", spec["rounds"]) if process == 0 else spec["rounds"]
                out = run_worker(dict(spec, configs=part, rounds=rounds))
                merged["results"].update(out["results"])
                merged["blender"] = out["blender"]
    return merged


def scene_plan(spec: dict, cfg: dict) -> tuple[int, int]:
    """(rounds, renders per round) of a scene configuration."""
    if C.in_voronoi_comparison(cfg):
        return spec["scene_compare_rounds"], spec["scene_compare_renders"]
    return spec["scene_rounds"], spec["scene_renders"]


def run_scenes(spec: dict, scene_cfgs: list[dict]) -> tuple[dict, str]:
    """Each scene variant in a fresh process per round (scenes.build empties the file),
    the variants interleaved round by round. Returns results and a note for the table."""
    results = {c["name"]: {"times": [], "first": []} for c in scene_cfgs}
    rounds = max((scene_plan(spec, c)[0] for c in scene_cfgs), default=0)
    if rounds == 0:  # --quick: each scene compiles for seconds
        return results, "not run (scene rounds 0, as in --quick)."
    try:
        for r in range(rounds):
            for cfg in scene_cfgs:
                cfg_rounds, renders = scene_plan(spec, cfg)
                if r >= cfg_rounds:
                    continue
                out = run_worker(dict(spec, **cfg, scene_renders=renders, configs=[]),
                                 module="scene_worker")
                results[cfg["name"]]["times"] += out["times"]
                results[cfg["name"]]["first"].append(out["first"])
                results[cfg["name"]]["blender"] = out["blender"]
                results[cfg["name"]]["census"] = out["census"]
                print(f"[bench] scene round {r + 1}: {cfg['name']}: {out['times']}",
                      file=sys.stderr, flush=True)
    except BpyScriptError as err:
        return {}, "Rock and flake scenes: not benchmarked, their build failed: " + \
            str(err).splitlines()[0]
    w, h = spec["scene_resolution"]
    return results, (f"{w}×{h}, samples {spec['scene_samples']}, whole render time (not net; ratio of CPU times), "
                     f"median of {spec['scene_rounds'] * spec['scene_renders']} renders with "
                     "persistent data after a first render, each variant in its own process "
                     f"(the rows of the Blender Voronoi comparison: {spec['scene_compare_rounds']} "
                     f"interleaved rounds of {spec['scene_compare_renders']} renders).")


def workload(args) -> dict:
    spec = dict(WORKLOADS["quick" if args.quick else "full"])
    spec.update({k: getattr(args, k) for k in spec if getattr(args, k, None) is not None})
    if args.cellular_osl:
        spec["cellular_osl"] = str(args.cellular_osl.resolve())
    return spec


def describe(spec: dict, blender: str) -> str:
    queries = spec["resolution"] ** 2 * spec["samples"] * spec["nodes"]
    return (f"Blender {blender} (bpy), Cycles CPU, OSL; {machine()}. Workload: "
            f"{spec['resolution']}×{spec['resolution']} orthographic plane, {spec['samples']} "
            f"spp, {spec['nodes']} noise nodes summed = {queries / 1e6:.1f} M queries per "
            f"render ({spec['nodes_4d']} node(s) in 4D, all peers alike; "
            f"{min(spec['nodes'], C.NEW_FEATURE_NODES)} "
            f"node(s) for the new features against Blender's); persistent data, warm-up render, median of {spec['rounds']} interleaved "
            f"rounds ({spec.get('target_rounds', spec['rounds'])} for the performance targets' rows and their "
            f"baselines, which render in a process of their own; SVM rows in another). CPU s = CPU time of all render threads (the "
            f"steady measure on a shared machine; wall s is shown too); net = CPU s minus the "
            f"empty shader's (same graph and node count, no noise) of the same process; ratios "
            f"are of net CPU times; compile+JIT = CPU time of the configuration's first render "
            f"minus its second, both tiny (about {C.TINY_PIXELS}² pixels), for all its "
            f"nodes (so per node instance it is this divided by the node count), the least "
            f"of {C.JIT_COPIES} copies of its material.")


def scenes_available() -> bool:
    return (REPO / "renders" / "scenes.py").exists()


def shader_identity(spec: dict) -> str:
    """Which Cellular Noise sources were measured: their last commit and a content digest
    (osl/, whose variants each configuration picks as the add-on does, or one file)."""
    if spec.get("cellular_osl"):
        paths = [Path(spec["cellular_osl"])]
    else:
        paths = sorted((REPO / "osl").glob("*.osl"))
    digest = hashlib.sha1(b"".join(p.read_bytes() for p in paths)).hexdigest()[:10]
    names = [str(p) for p in paths]
    log = subprocess.run(["git", "log", "-1", "--format=%h", "--", *names], cwd=REPO,
                         capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "diff", "--quiet", "--", *names], cwd=REPO).returncode
    what = paths[0].name if len(paths) == 1 else "osl/*.osl (the variant each configuration needs)"
    return f"{what} (last commit {log or '?'}{', modified' if dirty else ''}, sha1 {digest})"


def _bpy_version() -> str:
    """The bpy version this Python would import, without importing it."""
    from renders.bpy_process import bpy_version
    return ".".join(map(str, bpy_version()))


def measure(args) -> dict:
    """Render everything and return the payload that --json prints and --save writes."""
    spec = workload(args)
    shader = shader_identity(spec)
    scene_cfgs = C.scene_configs() if scenes_available() else []
    chosen = select(C.noise_configs(spec["nodes"], spec["nodes_4d"]) + scene_cfgs, args.only)
    noise = [dict(c, source=spec["cellular_osl"]) if c["kind"] == "cellular" and spec.get("cellular_osl")
             else c for c in chosen if c["kind"] != "scene"]
    noise = C.with_variants(noise, args.variants)
    spec["configs"] = C.in_processes(noise, report.target_rows())
    out = run_all(spec)
    scene_results, scene_note = run_scenes(spec, [c for c in chosen if c["kind"] == "scene"])
    if not scenes_available():
        scene_note = "Rock and flake scenes: not benchmarked, renders/scenes.py is missing."
    table_rows = report.rows(spec["configs"], out["results"],
                             spec["resolution"] ** 2 * spec["samples"])
    scene_rows = report.scene_rows([c for c in chosen if c["kind"] == "scene"], scene_results)
    # Blender's version from whichever worker ran (a scenes-only run has no noise worker)
    blender = out.get("blender") or next(
        (r["blender"] for r in scene_results.values() if "blender" in r), _bpy_version())
    return dict(about=describe(spec, blender) + " Shader: " + shader + ".",
                workload={k: v for k, v in spec.items() if k != "configs"},
                blender=blender, machine=machine(), rows=table_rows, scenes=scene_rows,
                scenes_note=scene_note, targets=report.targets(table_rows),
                voronoi_scenes=report.voronoi_comparison(scene_rows), commit=commit())


def markdown(payload: dict) -> str:
    return "\n\n".join([
        payload["about"], report.main_table(payload["rows"]),
        report.scaling_tables(payload["rows"]),
        "Performance targets, same run:\n" + report.targets_text(payload["targets"]),
        report.new_features_table(payload["rows"]),
        report.metric_table(payload["rows"]),
        report.density_table(payload["rows"]),
        report.fallback_table(payload["rows"]),
        "Production scenes (paper Table 2 style): " + payload["scenes_note"],
        report.scene_table(payload["scenes"]) if payload["scenes"] else "",
        voronoi_section(payload)])


def voronoi_section(payload: dict) -> str:
    rows = payload.get("voronoi_scenes")
    if not rows:
        return ""
    return ("Production scenes against Blender's Voronoi Texture (the paper's Arnold "
            f"comparison), commit {payload.get('commit', '?')}: each scene rebuilt with "
            "Blender's Voronoi Texture nodes (F2-F1 as an F1 and an F2 node and a Subtract, "
            "Seed as a Mapping offset) and with no noise; ours with the optimal order and "
            "PCG. CPU s, medians; net = minus the empty scene's.\n\n"
            + report.voronoi_table(rows))


def commit() -> str:
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                          capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--", "renders", "osl", "addon"],
                           cwd=REPO).returncode
    return (head or "?") + (" (renders/osl/addon modified)" if dirty else "")


def main(argv=None) -> int:
    args = parse_args(argv)
    payload = json.loads(args.from_json.read_text()) if args.from_json else measure(args)
    if args.save:
        args.save.write_text(json.dumps(payload, indent=1))
    print(json.dumps(payload, indent=1) if args.json else markdown(payload))
    return 0


if __name__ == "__main__":
    sys.exit(main())
