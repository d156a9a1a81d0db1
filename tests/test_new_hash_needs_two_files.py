"""A hash is added in two files: generator/hashes.py (its HashDef in HASHES) and
addon/vocabulary.py (its Hash menu choice). The shader's dispatch (emit_osl) and the
kernels' (kernels.hash_module_source) both follow from them: here a toy hash registered
in-process, no other file edited, appears in both."""
from __future__ import annotations

import dataclasses
import re

from addon import vocabulary as vocab
from generator import emit_osl, hashes, kernels
from renders.bpy_process import run_bpy_function


def _toy(d: int) -> hashes.HashDef:
    inputs = tuple(f"v{i}" for i in range(d + 1))  # the cell's coordinates and the key extra
    outputs = tuple(f"h{k}" for k in range(3 if d < 3 else 4))
    body = "\n".join([f"s = {' ^ '.join(inputs)};"]
                     + [f"h{k} = lsr(s * {2 * k + 3}, 8);" for k in range(len(outputs))])
    return hashes.HashDef(f"toy{d}d", inputs, outputs, body)


def _register_toy(monkeypatch) -> int:
    code = vocab.HASH.max_code + 1
    choice = vocab.Choice("TOY", "Toy", code, "A toy hash (tests only)")
    menu = dataclasses.replace(vocab.HASH, choices=(*vocab.HASH.choices, choice))
    monkeypatch.setattr(vocab, "HASH", menu)
    monkeypatch.setattr(vocab, "MENU_SETTINGS",
                        tuple(menu if m.parameter == "Hash" else m for m in vocab.MENU_SETTINGS))
    monkeypatch.setattr(vocab, "MENU_BY_PARAMETER", {**vocab.MENU_BY_PARAMETER, "Hash": menu})
    monkeypatch.setattr(hashes, "HASHES", {**hashes.HASHES, **{("TOY", d): _toy(d) for d in (1, 2, 3, 4)}})
    return code


def test_a_new_hash_reaches_the_shader_and_the_kernels(monkeypatch, tmp_path):
    code = _register_toy(monkeypatch)
    shader = emit_osl.generate()[emit_osl.OSL_FILE]
    assert f"#define HASH_TOY {code}" in shader
    assert "Hash <= HASH_TOY" in shader or "Hash == HASH_TOY" in shader  # the menu accepts it
    for d in (1, 2, 3, 4):
        assert f"void toy{d}d(int v0_in" in shader, d  # defined ...
        dispatch = re.search(rf"void cell_hash_{d}d\(.*?\n}}\n", shader, flags=re.S).group(0)
        assert re.search(rf"if \(hash == HASH_TOY\)\n\s+toy{d}d\(", dispatch), d  # ... and called
    path = tmp_path / "toy.osl"  # and the shader with it still compiles
    path.write_text(shader)
    assert run_bpy_function("tests.bpy_side.osl_shaders:compile_file", source=str(path))["ok"]
    source = kernels.hash_module_source()
    for d in (1, 2, 3, 4):
        assert f"def toy{d}d(" in source, d
        assert f"    if code == {code} and d == {d}:\n        h = toy{d}d(" in source, d


def test_without_it_neither_has_it():
    assert "toy2d" not in emit_osl.generate()[emit_osl.OSL_FILE]
    assert "toy2d" not in kernels.hash_module_source()
