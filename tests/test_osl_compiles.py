"""Every shader in osl/ compiles with Cycles' own OSL compiler and is self-contained
(issue 3, items 1 and 5): no ``#pragma`` (``#pragma once`` segfaults the compiler, see
shared/NOTES.md), no include but stdosl.h."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from bpy_runner import REPO, run_bpy

SHADERS = sorted((REPO / "osl").glob("*.osl"))
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', re.MULTILINE)

COMPILE = r'''
import _cycles, os, tempfile
with tempfile.TemporaryDirectory() as tmp:
    oso = os.path.join(tmp, "out.oso")
    ok = _cycles.osl_compile({source!r}, oso)
    report({{"ok": bool(ok), "oso": os.path.getsize(oso) if os.path.exists(oso) else 0}})
'''


def test_there_are_shaders():
    assert SHADERS, "osl/ holds no .osl file"


@pytest.mark.bpy45
@pytest.mark.parametrize("shader", SHADERS, ids=[s.name for s in SHADERS])
def test_compiles_with_cycles(shader: Path):
    # A subprocess: a compiler crash fails this test only.
    result = run_bpy(COMPILE.format(source=str(shader)))[-1]
    assert result["ok"], f"_cycles.osl_compile failed on {shader.name} (see its stderr)"
    assert result["oso"] > 0, f"{shader.name}: compiler reported success but wrote no .oso"


@pytest.mark.bpy45
@pytest.mark.parametrize("shader", SHADERS, ids=[s.name for s in SHADERS])
def test_is_self_contained(shader: Path):
    text = shader.read_text()
    assert not re.search(r"^\s*#\s*pragma", text, re.MULTILINE), f"{shader.name} has a #pragma"
    includes = INCLUDE.findall(text)
    assert set(includes) <= {"stdosl.h"}, f"{shader.name} includes {includes}"
