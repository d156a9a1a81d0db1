"""What a reviewer of the emitted shaders asks for (issue 22, item 2): no function a
variant never calls, no table row of zeros, lines of at most 100 characters, no struct
initialised by position."""
from __future__ import annotations

import re

import pytest

from generator import emit_osl

WRITTEN = emit_osl.generate()


@pytest.mark.parametrize("name", sorted(WRITTEN))
def test_every_function_is_called(name):
    text = WRITTEN[name]
    assert emit_osl.without_uncalled_functions(text) == text
    # Independently of the emitter's own pruning: every name defined is called somewhere.
    defined = re.findall(r"^(?!shader\b|struct\b)\w+ (\w+)\(", text, flags=re.M)
    uncalled = [f for f in defined if len(re.findall(rf"\b{f}\s*\(", text)) < 2]
    assert defined and not uncalled, uncalled


@pytest.mark.parametrize("name", sorted(WRITTEN))
def test_lines_are_at_most_100_characters(name):
    long = [line for line in WRITTEN[name].splitlines() if len(line) > emit_osl.LINE_WIDTH]
    assert not long, long[:3]


@pytest.mark.parametrize("name", sorted(WRITTEN))
def test_no_positional_struct_initialiser(name):
    assert not re.search(r"^\s+(Nearest|Walk|Query) \w+ = \{", WRITTEN[name], flags=re.M)


@pytest.mark.parametrize("d", (1, 2, 3))
def test_region_tables_have_no_row_of_zeros(d):
    rows = emit_osl._region_rows(d)
    n = emit_osl.tables(d).n_neighbors
    assert all(any(rows[i:i + n]) for i in range(0, len(rows), n))
