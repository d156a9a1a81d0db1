"""A Script-node source for MaterialX's Worley noise, from the OSL library in the bpy wheel.

MaterialX's headers start with `#pragma once`, which crashes Cycles' OSL compiler in a
main source (docs/design.md#pragma-once), so the headers are inlined here with those lines and the
`#include` lines removed.
"""
from __future__ import annotations

import importlib.util
import os
import re

HEADERS = ("color4.h", "vector2.h", "vector4.h", "matrix33.h", "mx_funcs.h")
_DROP = re.compile(r'^\s*#\s*(pragma\s+once|include\s+").*$', re.MULTILINE)

# F1 is mx_worleynoise{2,3}d_float, F2 the .y of _vector2, F3 the [2] of _vector3:
# the same calls those MaterialX nodes make (style 0 = distance, metric 0 = Euclidean).
WRAPPER = """
shader mx_worley_bench(point Vector = P, float W = 0.0, float Scale = 5.0,
                       float Jitter = 1.0, int Dimensions = 3, int Feature = 0,
                       output float Distance = 0.0)
{
    point p = Vector * Scale;
    vector2 t = vector2(p[0], p[1]);
    vector2 d2;
    vector d3;
    if (Dimensions == 2) {
        if (Feature == 0) Distance = mx_worley_noise_float(t, Jitter, 0, 0);
        else if (Feature == 1) { d2 = mx_worley_noise_vector2(t, Jitter, 0, 0); Distance = d2.y; }
        else { d3 = mx_worley_noise_vector3(t, Jitter, 0, 0); Distance = d3[2]; }
    } else {
        if (Feature == 0) Distance = mx_worley_noise_float(p, Jitter, 0, 0);
        else if (Feature == 1) { d2 = mx_worley_noise_vector2(p, Jitter, 0, 0); Distance = d2.y; }
        else { d3 = mx_worley_noise_vector3(p, Jitter, 0, 0); Distance = d3[2]; }
    }
}
"""


def genosl_include_dir() -> str:
    """The genosl/include folder of the MaterialX package shipped inside the bpy wheel
    (its site-packages folder is on sys.path in a bpy worker, see addon/bpy_env.py)."""
    spec = importlib.util.find_spec("MaterialX")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("the MaterialX package of the bpy wheel is not on sys.path")
    path = os.path.join(list(spec.submodule_search_locations)[0], "libraries", "stdlib",
                        "genosl", "include")
    if not os.path.isdir(path):
        raise FileNotFoundError("MaterialX genosl library not found at " + path)
    return path


def worley_source(include_dir: str) -> str:
    """One self-contained OSL source: the inlined headers and the wrapper shader."""
    parts = []
    for header in HEADERS:
        with open(os.path.join(include_dir, header), encoding="utf-8") as f:
            parts.append(f"// ---- MaterialX {header}\n" + _DROP.sub("", f.read()))
    return "\n".join(parts) + WRAPPER
