"""Run a bpy script in a fresh subprocess and return what it reports.

Why a subprocess: a crash in Blender (e.g. the OSL compiler) must fail one test, not
the whole pytest session; each script gets factory settings and its own temporary
BLENDER_USER_RESOURCES; and pip's OpenImageIO never meets bpy's bundled one
(see shared/NOTES.md).

The script reports by calling ``report(obj)`` (injected), which prints one JSON line.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RESULT_PREFIX = "RESULT:"

# Put bpy's bundled site-packages (oslquery, its OpenImageIO) first, then import bpy.
PREAMBLE = r'''
import glob, json, os, sys
_spec_dirs = []
for _p in list(sys.path):
    _spec_dirs += glob.glob(os.path.join(_p, "bpy", "[0-9]*.[0-9]*", "python", "lib", "python3*", "site-packages"))
for _d in _spec_dirs[:1]:
    sys.path.insert(0, _d)
sys.path.insert(0, os.environ["CELLULAR_REPO"])
import bpy
def report(obj):
    print("RESULT:" + json.dumps(obj), flush=True)
'''


class BpyScriptError(RuntimeError):
    pass


def run_bpy(code: str, *, python: str | None = None, timeout: float = 600,
            env: dict | None = None, cwd: Path | None = None,
            capture_stderr: bool = True) -> list:
    """Run ``code`` (a bpy script body) and return the list of objects it reported.

    ``python`` defaults to this interpreter, so the pytest run under .venv-bpy45 uses
    bpy 4.5 and the one under .venv uses bpy 5.3. ``capture_stderr=False`` lets the
    script's stderr (progress of a long run) through to this process's stderr.
    """
    with tempfile.TemporaryDirectory(prefix="cellular-bpy-") as tmp:
        script = Path(tmp) / "script.py"
        script.write_text(PREAMBLE + "\n" + textwrap.dedent(code))
        run_env = dict(os.environ)
        run_env["CELLULAR_REPO"] = str(REPO)
        run_env["BLENDER_USER_RESOURCES"] = str(Path(tmp) / "user_resources")
        run_env.pop("PYTHONPATH", None)
        if env:
            run_env.update(env)
        proc = subprocess.run([python or sys.executable, str(script)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE if capture_stderr else None,
                              text=True, timeout=timeout, env=run_env, cwd=cwd or tmp)
    results = [json.loads(line[len(RESULT_PREFIX):]) for line in proc.stdout.splitlines()
               if line.startswith(RESULT_PREFIX)]
    if proc.returncode != 0:
        raise BpyScriptError(f"bpy script exited with {proc.returncode}\n--- stdout\n"
                             f"{proc.stdout[-4000:]}\n--- stderr\n{(proc.stderr or '(not captured)')[-4000:]}")
    return results


def bpy_version() -> tuple[int, int]:
    """The major.minor of the bpy this interpreter would import, without importing it."""
    import importlib.util
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("bpy is not installed for " + sys.executable)
    for entry in Path(list(spec.submodule_search_locations)[0]).iterdir():
        name = entry.name.split(".")
        if len(name) == 2 and all(part.isdigit() for part in name):
            return int(name[0]), int(name[1])
    raise RuntimeError("cannot tell the bpy version")
