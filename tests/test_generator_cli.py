"""python -m generator: deterministic output, --check catches stale files, safe OSL."""
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from generator import cli, emit_osl

REPO = Path(__file__).resolve().parent.parent


def _run(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "generator", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_committed_osl_is_what_the_generator_writes():
    result = _run("--check")
    assert result.returncode == 0, result.stdout + result.stderr


def test_check_names_a_stale_file(tmp_path):
    shutil.copytree(REPO / "osl", tmp_path / "osl")
    path = tmp_path / "osl" / emit_osl.OSL_FILE
    path.write_text(path.read_text().replace("1664525", "1664527", 1))
    assert cli.stale(tmp_path / "osl") == [emit_osl.OSL_FILE]
    (tmp_path / "osl" / "old.osl").write_text("shader old() {}")
    assert "old.osl" in cli.stale(tmp_path / "osl")


def _generated_in_fresh_process(hash_seed: str, cwd=REPO) -> str:
    code = "import json; from generator import emit_osl; print(json.dumps(emit_osl.generate()))"
    result = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                            timeout=120, env={**os.environ, "PYTHONHASHSEED": hash_seed})
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_output_does_not_depend_on_the_process():
    """Two interpreters with different string hashing (set and dict-of-set orders) write
    the same bytes; --check alone would only turn such a dependence into a flaky failure."""
    assert _generated_in_fresh_process("1") == _generated_in_fresh_process("2")


def test_osl_is_self_contained_and_never_trips_the_compiler():
    for name, text in emit_osl.generate().items():
        includes = re.findall(r'^\s*#\s*include\s+"([^"]+)"', text, flags=re.M)
        assert includes == ["stdosl.h"], name
        assert not re.search(r"^\s*#\s*pragma", text, flags=re.M), name
        assert "GENERATED FILE, DO NOT EDIT" in text.splitlines()[3]


def test_tables_in_the_osl_are_the_generator_tables():
    """The optimal order the shader reads is tables.py's: 4D's canonical order_4d, and in
    2D and 3D the first row of region_order_Nd, the canonical region's (identity
    permutation, positive signs), whose real offsets are the canonical ones."""
    from generator.tables import tables
    text = emit_osl.generate()[emit_osl.OSL_FILE]
    for d in (2, 3, 4):
        T = tables(d)
        region = d in emit_osl.REGION_TABLE_DIMENSIONS
        name = f"region_order_{d}d" if region else f"order_{d}d"
        body = re.search(rf"int {name}\(int i\)\n\{{\n    int table\[(\d+)\] = \{{([^}}]*)\}}", text)
        count, values = int(body.group(1)), [int(v) for v in body.group(2).replace("\n", " ").split(",")]
        rows = math.factorial(d) << d if region else 1
        assert count == rows * T.n_neighbors == len(values)
        values = values[:T.n_neighbors]
        ids = [(v >> emit_osl.NEIGHBOR_ID_SHIFT) & 1023 for v in values]
        assert ids == [int(n) for n in T.canonical_order]
        primary = [(v >> emit_osl.PRIMARY_BIT) & 1 for v in values]
        assert primary == [int(T.is_primary(n)) for n in T.canonical_order]
        offsets = [[((v >> (3 * k)) & 7) - 2 for k in range(d)] for v in values]
        assert offsets == [list(T.neighbors[n]) for n in T.canonical_order]


def test_stats_prints_one_json_object_with_zero_wrong():
    import json
    result = _run("stats", "--json", "--queries", "60", "--dimensions", "2", "3")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["neighbors"] == {"2": 20, "3": 116, "4": 608}
    assert data["regions"] == {"2": 8, "3": 48, "4": 384}
    assert data["primaries"] == {"2": 8, "3": 12, "4": 16}
    assert set(data["visits"]) == {"2", "3"}
    for d in ("2", "3"):
        for grid in ("uniform", "adaptive"):
            for n in ("F1", "F2", "F3", "F4"):
                case = data["visits"][d][grid][n]
                assert case["wrong"] == 0
                # any exact method computes at least the oracle's cells; Worley's
                # box test may compute fewer than the optimal order (docs/performance.md)
                assert case["oracle"] <= case["optimal"] + 1e-9
                assert case["oracle"] <= case["worley"] + 1e-9
