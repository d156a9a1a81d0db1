"""Every shader in osl/ compiles with Cycles' own OSL compiler and is self-contained
(issue 3, items 1 and 5): no ``#pragma`` (``#pragma once`` segfaults the compiler, see
docs/design.md#pragma-once), no include but stdosl.h. The bpy side is
tests/bpy_side/osl_shaders.py."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from renders.bpy_process import REPO, run_bpy_function

SHADERS = sorted((REPO / "osl").glob("*.osl"))
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', re.MULTILINE)


def test_there_are_shaders():
    assert SHADERS, "osl/ holds no .osl file"


@pytest.mark.bpy45
@pytest.mark.parametrize("shader", SHADERS, ids=[s.name for s in SHADERS])
def test_compiles_with_cycles(shader: Path):
    # A subprocess: a compiler crash fails this test only.
    result = run_bpy_function("tests.bpy_side.osl_shaders:compile_file", source=str(shader))
    assert result["ok"], f"_cycles.osl_compile failed on {shader.name} (see its stderr)"
    assert result["oso"] > 0, f"{shader.name}: compiler reported success but wrote no .oso"


@pytest.mark.bpy45
@pytest.mark.parametrize("shader", SHADERS, ids=[s.name for s in SHADERS])
def test_is_self_contained(shader: Path):
    text = shader.read_text()
    assert not re.search(r"^\s*#\s*pragma", text, re.MULTILINE), f"{shader.name} has a #pragma"
    includes = INCLUDE.findall(text)
    assert set(includes) <= {"stdosl.h"}, f"{shader.name} includes {includes}"


@pytest.mark.bpy45
def test_compiled_parameters_equal_the_vocabulary():
    """Names, order, socket types and defaults of the compiled shader are those of
    addon/vocabulary.py (the generator writes them from it)."""
    from addon import vocabulary as vocab
    shader = REPO / "osl" / "cellular_noise.osl"
    result = run_bpy_function("tests.bpy_side.osl_shaders:script_node_interface", source=str(shader))
    assert result["ok"], result["message"]
    defaults = vocab.shader_defaults()
    expected_inputs = []
    for name in vocab.SHADER_INPUTS:
        spec = vocab.parameter(name)
        socket = "NodeSocketInt" if isinstance(spec, vocab.MenuSetting) else spec.socket_type
        default = defaults.get(name)
        expected_inputs.append([name, socket, list(default) if isinstance(default, tuple) else default])
    got_inputs = [[n, t, v] for n, t, v in result["inputs"]]
    got_inputs[0][2] = None  # Vector defaults to P: no constant default
    expected_inputs[0][2] = None
    assert [i[:2] for i in got_inputs] == [i[:2] for i in expected_inputs]
    for (name, _t, got), (_n, _t2, want) in zip(got_inputs, expected_inputs):
        if isinstance(want, str):
            assert got == want, name
        elif want is not None:
            assert got == pytest.approx(want), name
    assert [tuple(o) for o in result["outputs"]] == [(o.parameter, o.socket_type) for o in vocab.OUTPUTS]
