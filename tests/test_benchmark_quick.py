"""`make bench QUICK=1` runs every configuration and prints complete tables.

A tiny workload: this checks that each configuration builds and renders, that the
tables hold a finite number in each cell and that every performance target and measurement
is printed with its ratio. It asserts no speed.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from renders.bench import configs as C
from renders.bench import report
from renders.benchmark import WORKLOADS

REPO = Path(__file__).resolve().parent.parent
NUMERIC_COLUMNS = slice(1, 7)  # nodes, compile+JIT, wall, CPU, net CPU, ns/query


def _table_rows(markdown: str) -> dict[str, list[str]]:
    """Rows of the main markdown table, by their first cell. (The production scenes are
    not in --quick: each compiles for about a minute.)"""
    lines = markdown.split("\n\n| Configuration |", 1)[1].split("\n\n", 1)[0].splitlines()
    rows = {}
    for line in lines[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        rows[cells[0]] = cells
    return rows


@pytest.mark.bench45
@pytest.mark.slow
def test_quick_benchmark_renders_every_configuration():
    proc = subprocess.run([sys.executable, "-m", "renders.benchmark", "--quick"],
                          capture_output=True, text=True, timeout=300, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-4000:]
    rows = _table_rows(proc.stdout)
    quick = WORKLOADS["quick"]
    for cfg in C.noise_configs(quick["nodes"], quick["nodes_4d"]):
        assert cfg["name"] in rows, f"missing row {cfg['name']}"
        values = [float(v) for v in rows[cfg["name"]][NUMERIC_COLUMNS]]
        assert all(math.isfinite(v) for v in values), rows[cfg["name"]]
    assert "net ns per query against n" in proc.stdout
    new_features = proc.stdout.split("New features against Blender's same feature", 1)[1]
    for d in C.NEW_FEATURE_DIMS:
        for feature, detail in C.NEW_FEATURES:
            label = f"| {d}D {C.feature_label(feature, detail)} |"
            line = next((l for l in new_features.splitlines() if l.startswith(label)), None)
            assert line is not None, f"new-feature row {label} not printed"
            cells = [c.strip() for c in line.strip().strip("|").split("|")][1:]
            # ns per query of ours with each hash and of Blender's, and compile + JIT (a
            # ratio may be empty: a tiny run can measure a net time <= 0)
            numbers = cells[:len(C.NEW_FEATURE_HASHES) + 1] + cells[-1].split(" / ")
            assert all(math.isfinite(float(c)) for c in numbers), line
    assert "against depth" in proc.stdout
    densities = proc.stdout.split("Directed densities", 1)[1]
    for d, f in C.DENSITY_ROWS:
        for label in ("Noise", "Image"):
            row = f"| {d}D {C.feature_label(f)}, {label} |"
            line = next((l for l in densities.splitlines() if l.startswith(row)), None)
            assert line is not None, f"density row {row} not printed"
            cells = [c.strip() for c in line.strip().strip("|").split("|")][1:]
            assert all(math.isfinite(float(c)) for c in cells[:2] + cells[-1][:-2].split(" / ")), line
    targets = proc.stdout.split("Performance targets, same run:\n", 1)[1]
    for label, *_ in report.TARGETS + report.MEASUREMENTS:
        line = next((l for l in targets.splitlines() if l.startswith(f"- {label}: ")), None)
        assert line is not None, f"target {label!r} not printed"
        value = line.split(": ", 1)[1].split()[0]  # n/a where a tiny run measures <= 0
        assert value == "n/a" or math.isfinite(float(value)), line


def test_a_scenes_only_run_prints_its_tables():
    """--only naming just the scenes runs no noise worker: the report must not need one."""
    proc = subprocess.run([sys.executable, "-m", "renders.benchmark", "--quick",
                           "--only", " scene"], capture_output=True, text=True, timeout=300,
                          cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "Production scenes (paper Table 2 style)" in proc.stdout
