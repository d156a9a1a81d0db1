"""`make bench-count` (issue 23): what a query costs, counted instead of timed.

    .venv/bin/python -m renders.bench.count [--quick] [--only TEXT] [--metrics] [--features] [--json]
                                            [--resolution N] [--samples N] [--nodes N] [--nodes-4d N]
                                            [--variant LABEL=FILE ...]

Times on a shared machine move by 2-4x between runs; instruction and branch counts do
not. Callgrind (valgrind) runs one bpy process with Cycles on the CPU, OSL and one
render thread, and counts only inside OSL's ShadingContext::execute (where every shaded
sample runs its material): instructions (Ir), conditional and indirect branches (Bc,
Bi) and the mispredictions of its simulated branch predictor (Bcm, Bim). Each
configuration of the speed table (renders/bench/configs.py, the benchmark's graph and
scene) renders three times with persistent data: the first (compile + JIT) uninstrumented,
the third counted, the second checked against it (renders/bench/count_worker.py). Per query:

    (count of a configuration - count of the empty shader) / (pixels x samples x nodes)

and ours ÷ Blender's Voronoi (OSL) per case. The same build counts the same again, to
tens of instructions a render (tests/test_bench_count.py: within 0.5 % on 16x16 pixels;
the default workload's per-query counts move by about 0.01), so a 1 % change is a change.
Not so the mispredictions, which callgrind simulates (2-bit counters indexed by address
and recent history): a branch that OSL's own code (liboslexec) takes once per query was
mispredicted at every query in one render and at none in the next, after a different
malloc path early on, so they move by up to 1 per query between renders and runs (4D F2
read 10.8, 11.8 and 12.8): a guide, not a measure.
"""
from __future__ import annotations

import argparse
import json
import re
import shlex
import shutil
import sys
import tempfile
import time
from pathlib import Path

from renders.bench import configs as C
from renders.bench.report import _fmt, markdown_table
from renders.benchmark import WORKER_CODE, WORKLOADS as BENCH_WORKLOADS, commit, machine, select
from renders.bpy_process import run_bpy

EVENTS = ("Ir", "Bc", "Bcm", "Bi", "Bim")
EVENT_NAMES = {"Ir": "instructions", "Bc": "conditional branches",
               "Bcm": "conditional mispredicted", "Bi": "indirect branches",
               "Bim": "indirect mispredicted"}
# (dimensions, feature, metric, exponent) of the speed table's cases, Euclidean, uniform
# grid, optimal order, PCG (configs.cellular's defaults) against Blender's Voronoi under
# OSL; --metrics adds F1 under the metric table's other metrics (configs.METRIC_CASES).
CASES = tuple((d, f, "EUCLIDEAN", None)
              for d, f in ((2, 0), (2, 1), (3, 0), (3, 1), (4, 0), (4, 1)))
QUICK_CASES = ((2, 0, "EUCLIDEAN", None), (3, 0, "EUCLIDEAN", None))
METRIC_CASES = tuple((d, 0, metric, exponent) for d in C.METRIC_DIMS
                     for metric, exponent in C.METRIC_CASES)
# --features: Blender's other features of make bench's table (its node count, 1)
FEATURE_CASES = tuple((d, f, "EUCLIDEAN", None) for d in (2, 3) for f in (5, 6, 7))
# The speed table's graph (make bench's node counts: 4, and 1 in 4D). Shading is cheap
# next to bpy's start and each JIT, even under callgrind: 64² pixels x 1 sample.
WORKLOADS = {"full": dict(resolution=64, samples=1, nodes=BENCH_WORKLOADS["full"]["nodes"],
                          nodes_4d=BENCH_WORKLOADS["full"]["nodes_4d"]),
             "quick": dict(resolution=8, samples=1, nodes=1, nodes_4d=1)}
# A ratio to Blender's count is shown only where Blender's is at least this per query
# (its indirect branches: none; its mispredicted ones: 0.0002).
MIN_DENOMINATOR = 0.05
COUNTED = "*ShadingContext::execute(*"  # callgrind --toggle-collect
DUMP_AT = "getloadavg"  # the worker calls os.getloadavg() after each render
# Of count_worker.COUNTED_RENDERS: the one the table reads, and the one checked against it.
# They differ by tens of instructions a render (glibc's malloc inside execute takes longer
# or shorter paths with its heap's state): 0.005 % of the default workload's counts.
MEASURED, REPEAT = "third", "second"
MISSING = ("valgrind is not installed: make bench-count and tests/test_bench_count.py "
           "count with its callgrind. scripts/setup_env.sh installs it (as root, with "
           "apt-get); or: apt-get install valgrind")


class ValgrindMissing(RuntimeError):
    pass


def valgrind(tool: str = "valgrind") -> str:
    path = shutil.which(tool)
    if path is None:
        raise ValgrindMissing(MISSING + ("" if tool == "valgrind" else f" (no {tool} on PATH)"))
    return path


def callgrind_args(out_file: Path) -> list[str]:
    return [valgrind(), "--tool=callgrind", "--branch-sim=yes", "--instr-atstart=no",
            "--collect-atstart=no",
            f"--toggle-collect={COUNTED}", f"--dump-before={DUMP_AT}",
            f"--callgrind-out-file={out_file}"]


def case_configs(cases, nodes: int, nodes_4d: int, only: list[str] = (),
                 variants: dict[str, str] | None = None) -> list[dict]:
    """The speed table's configurations of `cases` (ours and Blender's Voronoi under
    OSL), selected like make bench's --only, after the empty shader they are netted of;
    after each of ours, a copy per variant (label -> OSL file) counted in the same process."""
    wanted = set()
    for d, f, metric, exponent in cases:
        wanted |= {C.cellular_name(d, f, metric=metric, exponent=exponent),
                   C.blender_name(d, f, metric=metric, exponent=exponent)}
    every = C.noise_configs(nodes, nodes_4d)
    # the empty shader of each case's node count (the other features' rows have fewer)
    wanted |= {C.empty_name("osl", c["nodes"]) for c in every if c["name"] in wanted}
    out = C.with_variants([c for c in select(every, list(only)) if c["name"] in wanted],
                          variants or {})
    assert len({c["name"] for c in out}) == len(out), "counts are kept by name: one each"
    return out


def read_dump(path: Path) -> dict[str, int]:
    """The totals of one callgrind dump, by event."""
    text = path.read_text()
    events = re.search(r"^events: (.*)$", text, re.M).group(1).split()
    totals = re.search(r"^(?:summary|totals): (.*)$", text, re.M).group(1).split()
    counts = dict.fromkeys(EVENTS, 0)
    counts.update(zip(events, map(int, totals)))
    return counts


def count(configs: list[dict], resolution: int, samples: int) -> tuple[dict, str]:
    """Render `configs` in one bpy process under callgrind; per configuration name and
    render ('second', 'third': count_worker.COUNTED_RENDERS), its counts; and Blender's
    version. Raises ValgrindMissing without valgrind."""
    with tempfile.TemporaryDirectory(prefix="cellular-count-") as tmp:
        out_file = Path(tmp) / "callgrind.out"
        wrapper = Path(tmp) / "python-under-callgrind"
        wrapper.write_text("#!/bin/sh\nexec " + shlex.join(callgrind_args(out_file) + [sys.executable])
                           + ' "$@"\n')
        wrapper.chmod(0o755)
        spec_file = Path(tmp) / "spec.json"
        spec_file.write_text(json.dumps(dict(resolution=resolution, samples=samples,
                                             configs=configs,
                                             callgrind_control=valgrind("callgrind_control"))))
        result = run_bpy(WORKER_CODE.format(module="count_worker"), python=str(wrapper),
                        timeout=7200, capture_stderr=False,
                        env={"CELLULAR_BENCH_SPEC": str(spec_file)})[-1]
        dumps = result["dumps"]
        files = sorted(Path(tmp).glob("callgrind.out.*"), key=lambda p: int(p.suffix[1:]))
        if len(files) != len(dumps):
            raise RuntimeError(f"{len(dumps)} renders but {len(files)} callgrind dumps")
        out: dict = {}
        for (name, render), path in zip(dumps, files):
            out.setdefault(name, {})[render] = read_dump(path)
        return out, result["blender"]


def rows(configs: list[dict], counts: dict, queries_per_node: int) -> list[dict]:
    """Per configuration, its MEASURED render's counts per query net of the
    empty shader's (the empty shader's own row: gross, what the graph around the noise
    costs); ratios to Blender's Voronoi of the same case."""
    out = []
    for cfg in configs:
        measured = counts[cfg["name"]][MEASURED]
        base = (dict.fromkeys(EVENTS, 0) if cfg["kind"] == "empty"
                else counts[C.empty_name("osl", cfg["nodes"])][MEASURED])
        queries = queries_per_node * cfg["nodes"]
        out.append(dict(name=cfg["name"], kind=cfg["kind"], dims=cfg["dims"],
                        feature=cfg["feature"], metric=cfg.get("metric", "EUCLIDEAN"),
                        exponent=cfg.get("exponent"), nodes=cfg["nodes"],
                        variant=cfg.get("variant_label", ""),
                        renders=counts[cfg["name"]],
                        per_query={e: (measured[e] - base[e]) / queries for e in EVENTS}))
    blender = {_case(r): r for r in out if r["kind"] == "blender"}
    for row in out:
        peer = blender.get(_case(row)) if row["kind"] == "cellular" else None
        row["vs_blender"] = None if peer is None else {
            e: row["per_query"][e] / peer["per_query"][e]
            if peer["per_query"][e] >= MIN_DENOMINATOR else None
            for e in EVENTS}
    return out


def _case(row: dict) -> tuple:
    return row["dims"], row["feature"], row.get("metric", "EUCLIDEAN"), row.get("exponent")


def repeat_spread(table_rows: list[dict], event: str = "Ir") -> float:
    """Largest relative difference of `event` between a configuration's two counted
    renders: how far the same count moves when it is taken again."""
    return max(abs(r["renders"][REPEAT][event] - r["renders"][MEASURED][event])
               / r["renders"][MEASURED][event] for r in table_rows)


def _per_query(value: float) -> str:
    return f"{value:,.1f}" if round(value, 1) != 0 else "0.0"  # no "-0.0"


def counts_table(table_rows: list[dict]) -> str:
    header = ["Configuration"] + [f"{e} ({EVENT_NAMES[e]})" for e in EVENTS]
    body = [[r["name"] + (" (gross)" if r["kind"] == "empty" else "")]
            + [_per_query(r["per_query"][e]) for e in EVENTS] for r in table_rows]
    return markdown_table(header, body)


def ratio_table(table_rows: list[dict]) -> str:
    header = ["Ours ÷ Blender's Voronoi (OSL)"] + list(EVENTS)
    body = [[f"{r['dims']}D {C.feature_label(r['feature'])}{C.metric_label(r['metric'], r['exponent'])}"
             + (f" {r['variant']}" if r.get("variant") else "")]
            + [_fmt(r["vs_blender"][e]) for e in EVENTS]
            for r in table_rows if r.get("vs_blender")]
    return markdown_table(header, body)


def describe(spec: dict, payload: dict) -> str:
    return (f"Blender {payload['blender']} (bpy), Cycles CPU, OSL, one render thread, under "
            f"callgrind (valgrind, --branch-sim=yes), counting only inside OSL's "
            f"ShadingContext::execute; commit {payload['commit']}; {machine()}. Workload: "
            f"{spec['resolution']}×{spec['resolution']} orthographic plane, "
            f"{spec['samples']} spp, {spec['nodes']} noise node(s) summed ({spec['nodes_4d']} in "
            f"4D; make bench's graph), "
            f"persistent data, the third render counted (the first compiles). Per query: "
            f"(count − the empty shader's) / (pixels × samples × nodes); ours with the "
            f"optimal order, uniform grid, PCG; Blender's Voronoi Texture in OSL. The second "
            f"render of each counts within {100 * payload['repeat_spread']:.4f} % of the "
            f"third's instructions. Mispredictions are simulated (2-bit counters indexed by "
            f"address and history) and move by up to 1 per query between renders and runs "
            f"(one branch of liboslexec, once per query, predicted or not). Wall time "
            f"{payload['wall_s']:.0f} s.")


def measure(spec: dict, cases, only: list[str], variants: dict[str, str] | None = None) -> dict:
    configs = case_configs(cases, spec["nodes"], spec["nodes_4d"], only, variants)
    start = time.perf_counter()
    counts, blender = count(configs, spec["resolution"], spec["samples"])
    table_rows = rows(configs, counts, spec["resolution"] ** 2 * spec["samples"])
    return dict(workload=spec, rows=table_rows, commit=commit(), blender=blender,
                repeat_spread=repeat_spread(table_rows),
                wall_s=time.perf_counter() - start)


def markdown(payload: dict) -> str:
    return "\n\n".join([describe(payload["workload"], payload),
                        "Per query, net of the empty shader:\n\n" + counts_table(payload["rows"]),
                        ratio_table(payload["rows"]) + f"\n\n(No ratio where Blender's count "
                        f"is below {MIN_DENOMINATOR} per query.)"])


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="2D and 3D F1 at "
                    f"{WORKLOADS['quick']['resolution']}² pixels")
    ap.add_argument("--only", action="append", default=[], metavar="TEXT",
                    help="keep configurations whose name contains TEXT (repeatable), "
                    "with their Blender counterpart and the empty shader")
    for key in ("resolution", "samples", "nodes", "nodes_4d"):
        ap.add_argument("--" + key.replace("_", "-"), type=int, dest=key)
    ap.add_argument("--metrics", action="store_true", help="also F1 under the other metrics "
                    "of Blender's Voronoi, 2D-4D (renders/bench/configs.py: METRIC_CASES)")
    ap.add_argument("--features", action="store_true", help="also Smooth F1, Distance to "
                    "Edge and N-Sphere Radius in 2D and 3D (make bench's rows, one node)")
    ap.add_argument("--json", action="store_true", help="print JSON (every render's counts) "
                    "instead of markdown")
    ap.add_argument("--variant", action="append", default=[], metavar="LABEL=FILE",
                    help="also count every selected Cellular Noise row with this OSL file, in "
                    "the same process, as a row named '... [LABEL]' (repeatable; for prototypes)")
    args = ap.parse_args(argv)
    args.variants = C.variant_files(ap, args.variant)
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    spec = dict(WORKLOADS["quick" if args.quick else "full"])
    spec.update({k: getattr(args, k) for k in spec if getattr(args, k) is not None})
    cases = ((QUICK_CASES if args.quick else CASES) + (METRIC_CASES if args.metrics else ())
             + (FEATURE_CASES if args.features else ()))
    if not case_configs(cases, spec["nodes"], spec["nodes_4d"], args.only)[1:]:
        print(f"error: no noise configuration of the {len(cases)} cases matches --only "
              f"{args.only}", file=sys.stderr)
        return 2
    try:
        payload = measure(spec, cases, args.only, args.variants)
    except ValgrindMissing as err:
        print("error: " + str(err), file=sys.stderr)
        return 2
    print(json.dumps(payload, indent=1) if args.json else markdown(payload))
    return 0


if __name__ == "__main__":
    sys.exit(main())
