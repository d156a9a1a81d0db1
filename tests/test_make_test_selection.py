"""make test's second pass (bpy 4.5) selects its tests with a marker expression of its own,
which replaces pytest.ini's: it must still leave out what has a target of its own (the
EEVEE tests ran twice, four minutes in make test, while it said only `-m bpy45`)."""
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
    assert _collected(f"({expression}) and (eevee or exhaustive)") == []
    # the check can fail: the marks it excludes do occur among the bpy45 tests
    assert _collected("bpy45 and (eevee or exhaustive)")
