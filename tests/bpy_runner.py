"""Moved to renders/bpy_process.py (production code: the benchmark uses it too); these
names stay importable from here for the tests that still use them."""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from renders.bpy_process import (  # noqa: E402,F401
    PREAMBLE, REPO, BpyScriptError, bpy_version, run_bpy, run_bpy_function, run_bpy_functions)
