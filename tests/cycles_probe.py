"""Probe the cellular_noise OSL shader inside Cycles at chosen query positions.

The public names of the probe, which lives in tests/probe/: ``runner`` (``probe``: one
render in a fresh bpy process), ``encoding`` (what goes in and comes out, as arrays),
``bpy_side`` (the scene, inside bpy), ``compare`` (against the reference model) and
``cache`` (reference results on disk, computed in parallel).
"""
from probe.cache import REFERENCE_CACHE, compare_all  # noqa: F401
from probe.compare import Comparison, compare, reference_outputs, reference_settings, tie_queries  # noqa: F401
from probe.encoding import DEFAULTS, SELECTOR_OSL, SENTINELS, SETTINGS, settings_of  # noqa: F401
from probe.runner import SHADER_PATH, ProbeResult, probe  # noqa: F401
