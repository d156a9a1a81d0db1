"""Statistics and tables of a benchmark run: plain Python, no bpy."""
from __future__ import annotations

import math
import statistics

from addon import vocabulary as vocab
from renders.bench import configs as C

# The performance targets of issue 23: (label, numerator row, denominator row, bound,
# sense, quantity). 'min': the ratio must reach the bound; 'max': it must not exceed it.
# quantity 'net' is the ratio of net CPU times, 'jit' of compile + JIT per node instance.
SPEED_TARGETS = ((3, 0, 1.0), (3, 1, 1.0), (4, 0, 1.75), (4, 1, 1.2), (2, 0, 1.0), (2, 1, 1.0))
ADAPTIVE_BOUND = 2.0  # the adaptive grid (depth 2) 3D F1 ÷ Blender's uniform 3D F1
TARGETS = tuple(
    [(f"{d}D {C.FEATURES[f]} speed-up over Blender Voronoi (OSL)", C.blender_name(d, f),
      C.cellular_name(d, f), bound, "min", "net") for d, f, bound in SPEED_TARGETS]
    + [("3D F1 adaptive (depth 2) ÷ Blender Voronoi 3D F1 uniform (OSL)",
        C.cellular_name(3, 0, depth=2), C.blender_name(3, 0), ADAPTIVE_BOUND, "max", "net")]
    + [(f"{d}D {C.FEATURES[f]} compile + JIT per node, ours ÷ Blender's", C.cellular_name(d, f),
        C.blender_name(d, f), 1.25, "max", "jit") for d in (2, 3, 4) for f in C.BLENDER_FEATURES])
# Measurements, not targets: optimal ÷ Worley's order (net time), beside the paper's
# Table 1 (3D, 16 M queries). Both orders in the core variant (a node with the optimal
# order runs the leaner uniform one), in the same process: the ratio compares orders.
PAPER_OPTIMAL_OVER_WORLEY_3D = (0.83, 0.86, 0.81, 0.79)
MEASUREMENTS = tuple(
    (f"{d}D {C.FEATURES[f]} optimal ÷ Worley order, core variant"
     + (f" (paper {PAPER_OPTIMAL_OVER_WORLEY_3D[f]:.2f})" if d == 3 else ""),
     C.cellular_name(d, f, core=True), C.cellular_name(d, f, "worley"), None, None, "net")
    for d in (2, 3, 4) for f in range(4) if C.has_worley_row(d, f))


def _median(samples: list[dict], key: str) -> float:
    return statistics.median(sample[key] for sample in samples)


def rows(configs: list[dict], results: dict, queries_per_node: int) -> list[dict]:
    """One row per configuration: median wall and CPU times; CPU time net of the empty
    shader with the same system and node count; ratios of net CPU times."""
    out = []
    for cfg in configs:
        res = results[cfg["name"]]
        out.append(dict(cfg, median_s=_median(res["times"], "wall"),
                        cpu_s=_median(res["times"], "cpu"),
                        compile_s=min(f["cpu"] - w["cpu"] for f, w in zip(res["first"], res["warm_tiny"])),
                        samples=res))
    cpu = {r["name"]: r["cpu_s"] for r in out}
    for row in out:
        empty = row.get("empty") or C.empty_name(row["system"], row["nodes"])  # of its process
        row["net_s"] = row["cpu_s"] - cpu.get(empty, 0.0)
        row["ns_per_query"] = row["net_s"] / (queries_per_node * row["nodes"]) * 1e9
    by_name = {r["name"]: r for r in out}
    for row in out:
        row["vs_worley"] = _ratio(row, by_name.get(C.worley_counterpart(row)))
        row["vs_blender_osl"] = _ratio(row, by_name.get(C.blender_counterpart(row)))
    return out


def target_rows() -> set:
    """Names of the configurations the performance targets compare (rendered in a process of
    their own: configs.in_processes)."""
    return {name for target in TARGETS for name in target[1:3]}


def _ratio(row: dict, base: dict | None) -> float | None:
    if base is None or row["kind"] == "empty" or base["net_s"] <= 0:
        return None
    return row["net_s"] / base["net_s"]


def _fmt(value: float | None, digits: int = 2) -> str:
    if value is None:
        return ""
    return f"{value:.{digits}f}" if math.isfinite(value) else "n/a"


def markdown_table(header: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cells) + " |" for cells in body]
    return "\n".join(lines)


def main_table(table_rows: list[dict]) -> str:
    header = ["Configuration", "nodes", "compile+JIT s", "wall s", "CPU s", "net CPU s",
              "ns/query", "÷ Worley order", "÷ Blender Voronoi OSL"]
    body = [[r["name"], str(r["nodes"]), _fmt(r["compile_s"]), _fmt(r["median_s"], 3),
             _fmt(r["cpu_s"], 3), _fmt(r["net_s"], 3),
             _fmt(r["ns_per_query"], 1), _fmt(r["vs_worley"]), _fmt(r["vs_blender_osl"])]
            for r in table_rows]
    return markdown_table(header, body)


def _grid_table(by_name: dict, title: str, row_keys: list, name_of, col_labels: list[str]) -> str:
    """Net ns per query for each (row, column) name, with the ratio to the first column."""
    body = []
    for label, keys in row_keys:
        cells, first = [label], None
        for key in keys:
            row = by_name.get(name_of(*key))
            if row is None:
                cells.append("")
                continue
            first = first if first is not None else row["ns_per_query"]
            ratio = row["ns_per_query"] / first if first else float("nan")
            cells.append(f"{_fmt(row['ns_per_query'], 1)} ({_fmt(ratio)}×)")
        body.append(cells)
    return f"{title}\n\n" + markdown_table(["", *col_labels], body)


def fallback_table(table_rows: list[dict]) -> str:
    """The add-on's node with Blender's Voronoi inside ÷ the same node without it, under
    OSL, one process (net CPU time): what the fallback of engines without OSL costs."""
    by_name = {r["name"]: r for r in table_rows}
    body = []
    for dims, feature in C.FALLBACK_ROWS:
        with_it = by_name.get(C.node_name(dims, feature, True))
        without = by_name.get(C.node_name(dims, feature, False))
        if with_it is None or without is None:
            continue
        body.append([f"{dims}D {C.FEATURES[feature]}", _fmt(with_it["net_s"], 3), _fmt(without["net_s"], 3),
                     _fmt(_ratio(with_it, without), 3), _fmt(with_it["compile_s"]), _fmt(without["compile_s"])])
    if not body:
        return ""
    return ("The fallback under OSL: the add-on's node with Blender's Voronoi inside and without "
            "it (net CPU s; compile + JIT s)\n\n" + markdown_table(
                ["", "with", "without", "with ÷ without", "compile with", "compile without"], body))


def scaling_tables(table_rows: list[dict]) -> str:
    by_name = {r["name"]: r for r in table_rows}
    parts = []
    for traversal in C.TRAVERSALS:
        parts.append(_grid_table(
            by_name, f"Cellular Noise, {traversal} order, PCG: net ns per query against n "
            "(ratio to F1 of the same d)",
            [(f"{d}D", [(d, f, traversal) for f in range(4)]) for d in (2, 3, 4)],
            C.cellular_name, list(C.FEATURES)))
        parts.append(_grid_table(
            by_name, f"Cellular Noise, {traversal} order, PCG: net ns per query against d "
            "(ratio to 2D of the same n)",
            [(C.FEATURES[f], [(d, f, traversal) for d in (2, 3, 4)]) for f in range(4)],
            C.cellular_name, ["2D", "3D", "4D"]))
    parts.append(_grid_table(
        by_name, "Blender Voronoi (OSL): net ns per query against d (ratio to 2D)",
        [(C.FEATURES[f], [(d, f) for d in (2, 3, 4)]) for f in C.BLENDER_FEATURES],
        C.blender_name, ["2D", "3D", "4D"]))
    parts.append(_grid_table(
        by_name, "Adaptive grid, 3D F1, PCG: net ns per query against depth (ratio to uniform)",
        [(t, [(3, 0, t, "PCG", k) for k in (0, *C.DEPTHS)]) for t in C.TRAVERSALS],
        C.cellular_name, ["uniform", *(f"depth {k}" for k in C.DEPTHS)]))
    return "\n\n".join(parts)


# Ours ÷ Blender's Voronoi with the same metric must not exceed this (net time).
METRIC_BOUND = 1.5


def metric_table(table_rows: list[dict]) -> str:
    """F1 under each other metric Blender's Voronoi has, ours (exact) against Blender's
    (a 3^d window, inexact for Manhattan and Minkowski), net ns per query and the ratio
    beside its bound."""
    by_name = {r["name"]: r for r in table_rows}
    body = []
    for d in C.METRIC_DIMS:
        for metric, exponent in C.METRIC_CASES:
            ours = by_name.get(C.cellular_name(d, 0, metric=metric, exponent=exponent))
            blender = by_name.get(C.blender_name(d, 0, "osl", metric=metric, exponent=exponent))
            if ours is None or blender is None:
                continue
            ratio = ours["vs_blender_osl"]
            body.append([f"{d}D F1{C.metric_label(metric, exponent)}", _fmt(ours["ns_per_query"], 1),
                         _fmt(blender["ns_per_query"], 1), _fmt(ratio), f"≤ {METRIC_BOUND:g}",
                         "" if ratio is None else ("met" if ratio <= METRIC_BOUND else "NOT met")])
    if not body:
        return ""
    return ("Other metrics, F1, ours ÷ Blender's Voronoi (OSL) with the same metric, net CPU "
            "time\n\n" + markdown_table(["", "ours ns", "Blender ns", "ours ÷ Blender", "bound",
                                           ""], body))


def density_table(table_rows: list[dict]) -> str:
    """What the Noise and the Image density cost over the Linear one, adaptive grid, in one
    process: net ns per query, their ratio and compile + JIT per node."""
    by_name = {r["name"]: r for r in table_rows}
    body = []
    for d, f in C.DENSITY_ROWS:
        linear = by_name.get(C.cellular_name(d, f, depth=C.DENSITY_DEPTH, density="LINEAR"))
        for density in ("NOISE", "IMAGE"):
            row = by_name.get(C.cellular_name(d, f, depth=C.DENSITY_DEPTH, density=density))
            if row is None or linear is None:
                continue
            body.append([f"{d}D {C.feature_label(f)}, {vocab.DENSITY.choice(density).label}",
                         _fmt(row["ns_per_query"], 1), _fmt(linear["ns_per_query"], 1),
                         _fmt(_ratio(row, linear)),
                         f"{_per_node_jit(row):.3f} / {_per_node_jit(linear):.3f} s"])
    if not body:
        return ""
    return (f"Directed densities, adaptive grid depth {C.DENSITY_DEPTH}, against the Linear "
            "density, net CPU time\n\n" + markdown_table(
                ["", "ns", "Linear ns", "÷ Linear", "compile + JIT per node, this / Linear"], body))


def new_features_table(table_rows: list[dict]) -> str:
    """Each new feature (beyond the paper's F1-F4) against Blender's same feature, net ns per query, with
    ours ÷ Blender's net time (below 1: ours is faster) and compile + JIT per node."""
    by_name = {r["name"]: r for r in table_rows}
    body = []
    for d in C.NEW_FEATURE_DIMS:
        for feature, detail in C.NEW_FEATURES:
            blender = by_name.get(C.blender_name(d, feature, "osl", detail))
            ours = [by_name.get(C.cellular_name(d, feature, "optimal", h, detail=detail))
                    for h in C.NEW_FEATURE_HASHES]
            if blender is None and not any(ours):
                continue
            cells = [f"{d}D {C.feature_label(feature, detail)}"]
            for row in ours:
                cells.append(_fmt(row["ns_per_query"], 1) if row else "")
            cells.append(_fmt(blender["ns_per_query"], 1) if blender else "")
            for row in ours:
                cells.append(_fmt(row["vs_blender_osl"]) if row else "")
            jit = [_fmt(_per_node_jit(r), 3) if r else "" for r in (*ours, blender)]
            body.append(cells + [" / ".join(jit)])
    hashes = [h.replace("_", " ").title().replace("Pcg", "PCG") for h in C.NEW_FEATURE_HASHES]
    header = (["Feature"] + [f"ours {h} ns" for h in hashes] + ["Blender ns"]
              + [f"ours {h} ÷ Blender" for h in hashes]
              + ["compile+JIT s per node (" + " / ".join([*hashes, "Blender"]) + ")"])
    return ("New features against Blender's same feature (Blender Voronoi OSL; "
            f"{C.NEW_FEATURE_NODES} node each, net ns per query; ÷ = net time ratio):\n\n"
            + markdown_table(header, body))


def _per_node_jit(row: dict) -> float:
    return row["compile_s"] / row["nodes"]


def targets(table_rows: list[dict]) -> list[dict]:
    """Each target and measurement whose rows ran: its ratio and, for targets, met."""
    by_name = {r["name"]: r for r in table_rows}
    out = []
    for label, num, den, bound, sense, quantity in TARGETS + MEASUREMENTS:
        if num not in by_name or den not in by_name:
            continue
        top, bottom = by_name[num], by_name[den]
        if quantity == "jit":
            top_value, bottom_value = _per_node_jit(top), _per_node_jit(bottom)
        else:
            top_value, bottom_value = top["net_s"], bottom["net_s"]
        # a ratio needs a positive denominator (tiny --quick runs can measure <= 0)
        value = top_value / bottom_value if bottom_value > 0 else math.nan
        met = None if bound is None or math.isnan(value) else (
            value <= bound if sense == "max" else value >= bound)
        out.append(dict(target=label, value=value, bound=bound, sense=sense, met=met,
                        quantity=quantity, numerator=top_value, denominator=bottom_value))
    return out


def targets_text(checks: list[dict]) -> str:
    lines = []
    for t in checks:
        unit = "s per node" if t["quantity"] == "jit" else "net CPU s"
        parts = f"{t['numerator']:.3f} / {t['denominator']:.3f} {unit}"
        value = "n/a" if math.isnan(t["value"]) else f"{t['value']:.2f}"
        if t["bound"] is None:
            lines.append(f"- {t['target']}: {value} ({parts}; a measurement)")
            continue
        rel = "≤" if t["sense"] == "max" else "≥"
        verdict = {True: "met", False: "MISSED", None: "not measurable"}[t["met"]]
        lines.append(f"- {t['target']}: {value} ({parts}; target {rel} {t['bound']:.2f}) {verdict}")
    return "\n".join(lines)


def scene_rows(scene_cfgs: list[dict], results: dict) -> list[dict]:
    """Whole render times of the production scenes (not net: paper Table 2 style)."""
    out = [dict(cfg, median_s=_median(results[cfg["name"]]["times"], "wall"),
                cpu_s=_median(results[cfg["name"]]["times"], "cpu"),
                first_render_s=_median(results[cfg["name"]]["first"], "wall"),
                first_cpu_s=_median(results[cfg["name"]]["first"], "cpu"),
                samples=results[cfg["name"]])
           for cfg in scene_cfgs if results.get(cfg["name"], {}).get("times")]
    by_name = {r["name"]: r for r in out}
    for row in out:
        base = by_name.get(C.worley_counterpart(row))
        row["vs_worley"] = row["cpu_s"] / base["cpu_s"] if base else None
    return out


def scene_table(table_rows: list[dict]) -> str:
    header = ["Scene configuration", "first render s", "wall s", "CPU s",
              "÷ Worley order, same grid and hash"]
    body = [[r["name"], _fmt(r["first_render_s"]), _fmt(r["median_s"], 3), _fmt(r["cpu_s"], 3),
             _fmt(r["vs_worley"])] for r in table_rows]
    return markdown_table(header, body)


VORONOI_VARIANTS = (("Blender Voronoi Texture", "voronoi", None),
                    ("ours, uniform grid", "cellular", "uniform"),
                    ("ours, adaptive grid (depth 2)", "cellular", "adaptive"))


def voronoi_comparison(scene_table_rows: list[dict]) -> list[dict]:
    """The paper's Arnold comparison with Blender's Voronoi Texture: per scene, Blender's
    and ours uniform and adaptive (optimal order, PCG): whole-render CPU s, CPU s net of
    the scene with no noise, both as ratios to Blender's, and compile + JIT net of the
    empty scene's (first render minus the median of the later ones, minus the same of
    the empty scene: the empty scene's first render builds the BVH, the sky and so on)."""
    rows = {}
    for row in scene_table_rows:
        if C.in_voronoi_comparison(row):
            key = (row["noise"], None if row["noise"] != "cellular" else row["variant"])
            rows[(row["scene"], key)] = row
    out = []
    for scene in dict.fromkeys(r["scene"] for r in scene_table_rows):
        empty = rows.get((scene, ("empty", None)))
        blender = rows.get((scene, ("voronoi", None)))
        for label, noise, variant in VORONOI_VARIANTS:
            row = rows.get((scene, (noise, variant)))
            if row is None:
                continue
            entry = dict(scene=scene, variant=label, whole_s=row["cpu_s"],
                         renders=len(row["samples"]["times"]), spread=_spread(row),
                         compile_s=row["first_cpu_s"] - row["cpu_s"])
            entry["net_s"] = row["cpu_s"] - empty["cpu_s"] if empty else None
            if empty:
                entry["compile_s"] -= empty["first_cpu_s"] - empty["cpu_s"]
            else:
                entry["compile_s"] = None
            if blender:
                entry["whole_vs_blender"] = row["cpu_s"] / blender["cpu_s"]
                blender_net = blender["cpu_s"] - empty["cpu_s"] if empty else None
                entry["net_vs_blender"] = (entry["net_s"] / blender_net
                                           if blender_net and blender_net > 0 else None)
            out.append(entry)
        if empty:
            out.append(dict(scene=scene, variant="empty (no noise)", whole_s=empty["cpu_s"],
                            renders=len(empty["samples"]["times"]), spread=_spread(empty),
                            net_s=None, compile_s=None))
    return out


def _spread(row: dict) -> tuple[float, float]:
    """The middle half of a scene row's timed renders (CPU s): first and third quartile."""
    cpu = sorted(t["cpu"] for t in row["samples"]["times"])
    if len(cpu) < 4:
        return cpu[0], cpu[-1]
    quartiles = statistics.quantiles(cpu, n=4)
    return quartiles[0], quartiles[2]


def voronoi_table(comparison: list[dict]) -> str:
    header = ["Scene", "Variant", "whole render CPU s", "middle half of the renders",
              "net of empty CPU s", "whole ÷ Blender's", "net ÷ Blender's",
              "compile+JIT s (net of empty)"]
    body = [[r["scene"], r["variant"], _fmt(r["whole_s"], 3),
             "–".join(_fmt(v, 3) for v in r["spread"]) if r.get("spread") else "",
             _fmt(r.get("net_s"), 3),
             _fmt(r.get("whole_vs_blender")), _fmt(r.get("net_vs_blender")),
             _fmt(r.get("compile_s"))] for r in comparison]
    return markdown_table(header, body)
