"""make test leaves out what has a target of its own (EEVEE, Slurm, the exhaustive runs),
and CI runs those targets. make test's second pass (bpy 4.5) selects its tests with a
marker expression of its own, which replaces pytest.ini's: it must still leave them out
(the EEVEE tests ran twice, four minutes in make test, while it said only `-m bpy45`)."""
from __future__ import annotations

import re
import subprocess
import sys

from renders.bpy_process import REPO


def _collected(expression: str) -> list[str]:
    proc = subprocess.run([sys.executable, "-m", "pytest", "tests", "--collect-only", "-q",
                           "-p", "no:cacheprovider", "-m", expression],
                          capture_output=True, text=True, cwd=REPO, timeout=300)
    assert proc.returncode in (0, 5), proc.stdout[-2000:] + proc.stderr[-2000:]  # 5: none
    return [line for line in proc.stdout.splitlines() if "::" in line]


def test_the_bpy45_pass_leaves_out_eevee_and_exhaustive_tests():
    makefile = (REPO / "Makefile").read_text()
    expression = re.search(r"^BPY45_TESTS := (.+)$", makefile, flags=re.M).group(1)
    assert '-m "$(BPY45_TESTS)"' in makefile
    assert _collected(expression), "the bpy45 pass selects nothing"
    assert _collected(f"({expression}) and (eevee or exhaustive or slurm)") == []
    # the check can fail: the marks it excludes do occur among the bpy45 tests
    assert _collected("bpy45 and (eevee or exhaustive)")


def test_the_bpy45_pass_leaves_the_quick_benchmark_to_its_target_and_ci_runs_it():
    makefile = (REPO / "Makefile").read_text()
    expression = re.search(r"^BPY45_TESTS := (.+)$", makefile, flags=re.M).group(1)
    assert _collected("bench45"), "no bench45 test: the check below proves nothing"
    assert _collected(f"({expression}) and bench45") == []
    assert re.search(r"^test-bench45:.*\n\t\$\(PY45\) -m pytest .* -m bench45$", makefile, flags=re.M)
    assert re.search(r"^make test-bench45$", (REPO / ".ci" / "run").read_text(), flags=re.M)


def test_the_first_pass_leaves_out_the_own_targets_tests_and_ci_runs_them():
    ini = (REPO / "pytest.ini").read_text()
    expression = re.search(r'^addopts = .*-m "([^"]+)"', ini, flags=re.M).group(1)
    assert _collected(expression), "the first pass selects nothing"
    for mark, target in (("eevee", "test-eevee"), ("slurm", "test-slurm")):
        assert _collected(mark), f"no {mark} test: the check below proves nothing"
        assert _collected(f"({expression}) and {mark}") == [], f"make test runs the {mark} tests"
        assert re.search(rf"^make {target}$", (REPO / ".ci" / "run").read_text(), flags=re.M), (
            f".ci/run does not run make {target}")
