"""Run bpy code in a fresh subprocess and return what it reports.

Why a subprocess: a crash in Blender (e.g. the OSL compiler) must fail one test or one
benchmark worker, not the caller; each run gets factory settings and its own temporary
BLENDER_USER_RESOURCES; and pip's OpenImageIO never meets bpy's bundled one
(docs/design.md#openimageio-clash).

Two ways in:
- ``run_bpy_function("package.module:function", **kwargs)`` imports the module in the
  subprocess, calls the function with the JSON-able ``kwargs`` and returns what it
  returned (JSON). Code run this way is ordinary, importable Python.
  ``run_bpy_functions`` makes several such calls in one process.
- ``run_bpy(code)`` runs a script body, which reports by calling ``report(obj)``
  (injected: it prints one JSON line); it returns the list of reported objects.

In the subprocess the repository is on sys.path (PYTHONPATH, nothing else of the
caller's) and ``bpy`` is imported; the package ``addon`` is not (tests check that a
saved file renders without it).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

from addon import bpy_env  # bpy-free

REPO = Path(__file__).resolve().parent.parent

RESULT_PREFIX = "RESULT:"

# bpy's bundled site-packages first (addon/bpy_env.py, loaded by path so that the
# package `addon` stays unimported), then bpy.
PREAMBLE = r'''
import json, os, runpy, sys
runpy.run_path(os.path.join(os.environ["CELLULAR_REPO"], "addon", "bpy_env.py"))["add_bundled_site_packages"]()
import bpy
def report(obj):
    print("RESULT:" + json.dumps(obj), flush=True)
'''

CALLS = r'''
import importlib
for _target, _kwargs in json.loads({calls!r}):
    _module, _function = _target.split(":")
    report(getattr(importlib.import_module(_module), _function)(**_kwargs))
'''


class BpyScriptError(RuntimeError):
    pass


def run_bpy(code: str, *, python: str | None = None, timeout: float = 600,
            env: dict | None = None, cwd: Path | None = None,
            capture_stderr: bool = True) -> list:
    """Run ``code`` (a bpy script body) and return the list of objects it reported.

    ``python`` defaults to this interpreter, so the pytest run under .venv-bpy45 uses
    bpy 4.5 and the one under .venv uses bpy 5.3. ``cwd`` defaults to a temporary
    folder. ``capture_stderr=False`` lets the script's stderr (progress of a long run)
    through to this process's stderr.
    """
    with tempfile.TemporaryDirectory(prefix="cellular-bpy-") as tmp:
        script = Path(tmp) / "script.py"
        script.write_text(PREAMBLE + "\n" + textwrap.dedent(code))
        run_env = dict(os.environ)
        run_env["CELLULAR_REPO"] = str(REPO)
        run_env["PYTHONPATH"] = str(REPO)
        run_env["BLENDER_USER_RESOURCES"] = str(Path(tmp) / "user_resources")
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


def run_bpy_function(target: str, *, python: str | None = None, timeout: float = 600,
                     env: dict | None = None, cwd: Path | None = None,
                     capture_stderr: bool = True, **kwargs):
    """Call ``target`` ("package.module:function", importable from the repository) with
    ``kwargs`` in a fresh bpy process; return what it returned (through JSON)."""
    return run_bpy_functions([(target, kwargs)], python=python, timeout=timeout, env=env, cwd=cwd,
                             capture_stderr=capture_stderr)[0]


def run_bpy_functions(calls: list[tuple[str, dict]], **options) -> list:
    """Make several ``(target, kwargs)`` calls one after the other in ONE fresh bpy process
    (a start of bpy costs 1-2 s); return their results in order. Each function must
    start from a clean state (e.g. factory settings) and leave none of its own behind.
    ``options`` are those of ``run_bpy``."""
    results = run_bpy(CALLS.format(calls=json.dumps([list(call) for call in calls])), **options)
    if len(results) != len(calls):
        raise BpyScriptError(f"{len(calls)} calls but {len(results)} results")
    return results


def run_bpy_module(module: str, names: tuple[str, ...], **options) -> dict:
    """``run_bpy_functions`` of the functions ``names`` of one module, which take no
    arguments: name -> result."""
    return dict(zip(names, run_bpy_functions([(f"{module}:{name}", {}) for name in names],
                                             **options)))


def bpy_version() -> tuple[int, int]:
    """The major.minor of the bpy this interpreter would import, without importing it."""
    bpy_dir = bpy_env.bpy_package_dir()
    if bpy_dir is None:
        raise RuntimeError("bpy is not installed for " + sys.executable)
    for entry in Path(bpy_dir).iterdir():
        name = entry.name.split(".")
        if len(name) == 2 and all(part.isdigit() for part in name):
            return int(name[0]), int(name[1])
    raise RuntimeError("cannot tell the bpy version")
