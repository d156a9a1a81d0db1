"""Probe the cellular_noise OSL shader inside Cycles at chosen query positions.

``probe(combinations, queries)`` renders ONE image in a fresh bpy subprocess and returns,
per settings combination, the inputs the Script node actually saw and all its outputs.

How it stays exact and fast (the pieces: encoding.py, bpy_side.py, compare.py, cache.py):
- One material serves every combination: the settings reach the Script node from
  face attributes of one mesh (one quad per combination and output group), so Cycles
  optimises and JIT-compiles the shader group once per render, not once per combination
  (docs/design.md#jit-per-render).
  ``constant_settings=True`` instead gives each combination its own material with the
  settings typed into the node (the path a user takes; one JIT per combination).
- The query positions come from a 32-bit float image looked up with Window
  coordinates and Closest interpolation: pixel (x, y) of the render reads texel (x, y).
- Each query is shaded in ``len(GROUPS)`` pixels; a small selector script (exact
  assignments, no arithmetic, so NaN/Inf pass through unchanged) emits one group of
  three floats per pixel: the Vector and W the node saw, then every output.
- Emission, 1 sample, filter width 0.01, view transform Standard, 32-bit float EXR:
  the EXR holds the shader's floats bit for bit (checked by ``test_osl_probe.py``).
- Non-finite inputs are made with Vector Math / Math nodes (1e30 * 1e30 = inf,
  inf * 0 = NaN), because Cycles replaces non-finite texels of an image by 0.
"""
from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from renders.bpy_process import REPO, run_bpy_function

from .encoding import (SELECTOR_OSL, decode, face_attributes, layout, query_image, settings_of,
                       shared_strings)

# CELLULAR_PROBE_SHADER=path probes another file (e.g. a deliberately corrupted copy).
SHADER_PATH = Path(os.environ.get("CELLULAR_PROBE_SHADER", REPO / "osl" / "cellular_noise.osl"))


@dataclass
class ProbeResult:
    """Per combination: dict of arrays (Vector (n,3), W (n,), outputs...)."""
    combinations: list
    values: list
    seconds: float          # wall time of the bpy subprocess
    render_seconds: float   # time of bpy.ops.render.render() alone

    def __repr__(self):
        return (f"ProbeResult({len(self.combinations)} combinations, {self.seconds:.1f} s, "
                f"render {self.render_seconds:.1f} s)")


def probe(combinations: list, queries, *, constant_settings: bool = False,
          shader_path: Path = SHADER_PATH, python: str | None = None,
          timeout: float = 900) -> ProbeResult:
    """Render every combination at ``queries`` ((n, 4): x, y, z, w) and read back."""
    combinations = [dict(combo) for combo in combinations]
    queries = np.asarray(queries, dtype=np.float32)
    n_queries = queries.shape[-2]
    lay = layout(len(combinations), n_queries)
    with tempfile.TemporaryDirectory(prefix="cellular-probe-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", query_image(queries, len(combinations), lay))
        job_spec = {"layout": lay, "faces": face_attributes(combinations),
                    "settings": [settings_of(c) for c in combinations],
                    "constant_settings": constant_settings,
                    "strings": {} if constant_settings else shared_strings(combinations),
                    "shader": Path(shader_path).read_text(), "selector": SELECTOR_OSL}
        (job / "job.json").write_text(json.dumps(job_spec))
        start = time.perf_counter()
        rendered = run_bpy_function("tests.probe.bpy_side:render", job_dir=str(job),
                                    python=python, timeout=timeout)
        seconds = time.perf_counter() - start
        pixels = np.load(job / "render.npy")
    values = decode(pixels, len(combinations), n_queries, lay)
    return ProbeResult(combinations, values, seconds, rendered["render_seconds"])
