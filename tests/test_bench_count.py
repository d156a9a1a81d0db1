"""`make bench-count` (renders/bench/count.py): callgrind's counts inside OSL's execute.

The slow test runs the command on one tiny case (2D F1, 16x16 pixels, one node: the
empty shader, ours and Blender's Voronoi) and checks that what the table reads can mean
something: counts positive, each noise well above the empty shader, ours not Blender's,
and the same instruction and branch counts in two renders of the same material (the
point of counting: a time here moves by 2-4x between runs; across processes the counts
agreed as well, within 0.1 per query in the runs of make bench-count). Without valgrind it fails, saying how to install it.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from renders.bench import configs as C
from renders.bench import count as K

REPO = Path(__file__).resolve().parent.parent
# 16x16 pixels, not 4x4: glibc's malloc inside execute takes paths of ~80 instructions
# more or less from one render to the next (its heap's state), 0.7 % of a 4x4 render.
TINY = ["--only", "2D F1", "--resolution", "16", "--samples", "1", "--nodes", "1"]
OURS, BLENDER, EMPTY = C.cellular_name(2, 0), C.blender_name(2, 0), C.empty_name("osl", 1)
# Counts of one build agree between renders and across processes within 0.5 % (seen:
# 0.09 % of instructions, 0.22 % of conditional branches, from those malloc paths). Not the mispredictions,
# simulated: one branch of liboslexec, once per query, was mispredicted at every query
# of a render and at none of the next (4D F2 read 10.8, 11.8 and 12.8 per query in three
# runs), so they are only checked to be mispredictions of branches that ran.
REPEATABLE, RELATIVE = ("Ir", "Bc", "Bi"), 0.005


def _run() -> dict:
    proc = subprocess.run([sys.executable, "-m", "renders.bench.count", "--json", *TINY],
                          capture_output=True, text=True, timeout=1200, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return {row["name"]: row for row in json.loads(proc.stdout)["rows"]}


@pytest.mark.slow
def test_counts_are_positive_net_of_the_empty_shader_and_repeat():
    for tool in ("valgrind", "callgrind_control"):
        if shutil.which(tool) is None:
            pytest.fail(f"no {tool} on PATH. " + K.MISSING)
    first = _run()
    assert set(first) == {EMPTY, OURS, BLENDER}
    for name, row in first.items():
        counted = row["renders"][K.MEASURED]
        assert counted["Ir"] > 0 and counted["Bc"] > 0, (name, counted)
    for name in (OURS, BLENDER):
        net = first[name]["per_query"]["Ir"]
        assert net > 50, f"{name}: {net} instructions per query over the empty shader's"
    assert first[OURS]["per_query"]["Ir"] != first[BLENDER]["per_query"]["Ir"]
    assert first[OURS]["vs_blender"]["Ir"] > 0
    for name in first:
        a, b = first[name]["renders"][K.MEASURED], first[name]["renders"][K.REPEAT]
        for event in REPEATABLE:
            assert abs(a[event] - b[event]) <= RELATIVE * max(a[event], b[event]), (
                f"{name} {event}: {b[event]} then {a[event]} in the next render")
        assert 0 <= a["Bcm"] <= a["Bc"] and 0 <= a["Bim"] <= a["Bi"], (name, a)


def test_missing_valgrind_is_an_error_that_says_how_to_install_it(monkeypatch, capsys):
    monkeypatch.setattr(K.shutil, "which", lambda tool: None)
    assert K.main(TINY) == 2
    err = capsys.readouterr().err
    assert "valgrind is not installed" in err and "setup_env.sh" in err


def test_read_dump_takes_the_summary_by_event(tmp_path):
    dump = tmp_path / "callgrind.out.3"
    dump.write_text("# callgrind format\nevents: Ir Bc Bcm Bi Bim\nsummary: 10 4 1 2 0\n"
                    "fn=(1) f\n0 10 4 1 2 0\ntotals: 10 4 1 2 0\n")
    assert K.read_dump(dump) == {"Ir": 10, "Bc": 4, "Bcm": 1, "Bi": 2, "Bim": 0}


def test_every_case_is_one_configuration_beside_blenders_with_its_metric():
    """Counts are kept by configuration name: two configurations of one name (a metric
    row listed twice with different node counts) gave one another's counts."""
    cases = K.CASES + K.METRIC_CASES + K.FEATURE_CASES
    configs = K.case_configs(cases, 4, 1)
    names = [c["name"] for c in configs]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)
    ours = [c for c in configs if c["kind"] == "cellular"]
    assert len(ours) == len(cases)
    by_name = {c["name"]: c for c in configs}
    for cfg in ours:
        peer = by_name[C.blender_counterpart(cfg)]
        assert (peer["metric"], peer["exponent"], peer["dims"], peer["feature"]) == (
            cfg["metric"], cfg["exponent"], cfg["dims"], cfg["feature"])
        # netted of the empty shader with its node count (--features' rows have one node)
        assert C.empty_name("osl", cfg["nodes"]) in by_name
    assert {c["nodes"] for c in ours if c["feature"] >= 5} == {1}


def test_a_variant_is_counted_beside_ours_against_the_same_blender_row(tmp_path):
    """--variant LABEL=FILE: a prototype's row after ours, running FILE, netted of the same
    empty shader and divided by the same Blender row; the ratio table names it."""
    prototype = tmp_path / "prototype.osl"
    prototype.write_text("shader prototype() {}\n")
    configs = K.case_configs(K.QUICK_CASES[:1], 1, 1, variants={"proto": str(prototype)})
    names = [c["name"] for c in configs]
    assert names.index(OURS + " [proto]") == names.index(OURS) + 1
    variant = configs[names.index(OURS + " [proto]")]
    assert variant["source"] == str(prototype) and variant["variant_of"] == OURS
    # invented counts: each row's total over the empty shader's, per query of 10
    totals = {EMPTY: 1000, OURS: 3000, OURS + " [proto]": 2000, BLENDER: 5000}
    counts = {name: {render: {e: totals[name] for e in K.EVENTS}
                     for render in (K.MEASURED, K.REPEAT)} for name in names}
    rows = {r["name"]: r for r in K.rows(configs, counts, 10)}
    assert rows[OURS + " [proto]"]["per_query"]["Ir"] == 100
    assert rows[OURS + " [proto]"]["vs_blender"]["Ir"] == 100 / 400
    assert rows[OURS]["vs_blender"]["Ir"] == 200 / 400
    table = K.ratio_table(list(rows.values()))
    assert "| 2D F1 [proto] | 0.25 |" in table and "| 2D F1 | 0.50 |" in table


def test_the_other_features_rows_are_netted_of_their_empty_shader_and_named():
    """--features: Distance to Edge (one node) against the one-node empty shader, its
    ratio row named by the feature (the table once read F1-F4 only)."""
    case = next(c for c in K.FEATURE_CASES if c[:2] == (2, 6))
    configs = K.case_configs([case], 4, 1)
    ours, blender = C.cellular_name(2, 6), C.blender_name(2, 6)
    totals = {C.empty_name("osl", 1): 1000, ours: 3000, blender: 2000}
    assert {c["name"] for c in configs} == set(totals)
    counts = {name: {render: {e: totals[name] for e in K.EVENTS}
                     for render in (K.MEASURED, K.REPEAT)} for name in totals}
    rows = {r["name"]: r for r in K.rows(configs, counts, 10)}
    assert rows[ours]["per_query"]["Ir"] == 200 and rows[ours]["vs_blender"]["Ir"] == 2.0
    assert "| 2D Distance to Edge | 2.00 |" in K.ratio_table(list(rows.values()))
