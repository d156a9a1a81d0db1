"""Kept while the last string scripts move to tests/bpy_side/ (no tests here).

``SCENE`` makes the helpers of tests/bpy_side/common.py (register_addon, setup_scene,
emission_material, render_pixels, stats) names of a ``run_bpy`` script.
"""
from bpy_runner import run_bpy

SCENE = "import os\nimport numpy as np\nfrom tests.bpy_side.common import *  # noqa: F401,F403\n"


def run_scene(code: str, timeout: float = 180, **kwargs) -> list:
    """run_bpy with SCENE's helpers defined (and a timeout that fails fast on a hang)."""
    return run_bpy(SCENE + "\n" + code, timeout=timeout, **kwargs)
