# SPDX-License-Identifier: GPL-3.0-or-later
"""Compiling a Script node's Text with Cycles, with the compiler's messages for the user.

Cycles' OSL compiler prints its errors from C to stdout/stderr, so they are caught at the
file-descriptor level. A ``#pragma once`` line in a main OSL source crashes it (and the
whole process: docs/design.md#pragma-once), so a text holding one is never compiled.

No bpy import at module level (Cycles' Python module is imported on first compile).
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile

from . import bpy_env

PRAGMA_ONCE = re.compile(r"^\s*#\s*pragma\s+once\b", re.MULTILINE)


class ShaderCompileError(RuntimeError):
    """The embedded OSL did not compile; ``message`` holds the compiler's errors."""

    def __init__(self, message: str, node=None):
        super().__init__(message)
        self.message = message
        self.node = node


def pragma_once_problem(name: str, source: str) -> str:
    """Why ``source`` (named ``name``) must not be compiled, or an empty string."""
    if PRAGMA_ONCE.search(source):
        return (f"'{name}' contains '#pragma once', which crashes Cycles' OSL compiler "
                "(and Blender with it); remove it")
    return ""


def _ensure_oslquery():
    """Cycles needs ``oslquery``; bpy as a Python module does not put it on sys.path."""
    try:
        import oslquery  # noqa: F401
    except ImportError:
        bpy_env.add_bundled_site_packages()


def _flush_c_stdio():
    try:
        import ctypes
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):
        pass  # not on this platform: Python-level flushing is all we can do


@contextlib.contextmanager
def _captured_fds(result: list):
    """Capture what C code prints to stdout/stderr (the OSL compiler's errors)."""
    with tempfile.TemporaryFile() as sink:
        sys.stdout.flush(), sys.stderr.flush(), _flush_c_stdio()
        saved = os.dup(1), os.dup(2)
        os.dup2(sink.fileno(), 1), os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush(), sys.stderr.flush(), _flush_c_stdio()
            os.dup2(saved[0], 1), os.dup2(saved[1], 2)
            os.close(saved[0]), os.close(saved[1])
            sink.seek(0)
            result.append(sink.read().decode("utf-8", "replace"))


def compile_script_node(node) -> tuple[bool, str]:
    """Compile a Script node's Text with Cycles; return (ok, message for the user)."""
    text = node.script
    if text is None:
        return False, "The node has no shader text"
    if problem := pragma_once_problem(text.name, text.as_string()):
        return False, problem
    _ensure_oslquery()
    import cycles.osl
    reports, printed = [], []
    with _captured_fds(printed):
        ok = cycles.osl.update_script_node(node, lambda kind, msg: reports.append((set(kind), msg)))
    if printed[0]:
        sys.stderr.write(printed[0])  # keep the console log Blender users expect
    if ok:
        return True, ""
    errors = [line.strip() for line in printed[0].splitlines() if "error" in line.lower()]
    # The compiler names a temporary copy; name the Text the user can open instead.
    errors = [re.sub(r"^ERROR:\s*", "", re.sub(r"\S+\.osl:", f"{text.name}:", line)) for line in errors]
    errors += [msg for kind, msg in reports if "ERROR" in kind and "see console" not in msg]
    return False, "; ".join(errors) or "OSL compilation failed"


def compile_or_raise(node) -> None:
    """compile_script_node for scripts that build scenes: a failure is an exception."""
    ok, message = compile_script_node(node)
    if not ok:
        raise ShaderCompileError(f"OSL compile of {getattr(node.script, 'name', node.name)} failed: {message}",
                                 node)
