"""Which OSL file a benchmark configuration of Cellular Noise runs (no bpy)."""
from __future__ import annotations

from pathlib import Path

from addon.shader_variants import CORE, variant_for_parameters

REPO = Path(__file__).resolve().parents[2]


def cellular_source(cfg: dict) -> Path:
    """The shader a Cellular Noise configuration runs: its own file ('source': --variant,
    --cellular-osl), the core variant of its dimension where it asks for that
    ('shader_variant'), or else the variant a node with its Script-node inputs runs
    (addon/shader_variants.py), so that the benchmark times what artists get."""
    if cfg.get("source"):
        return Path(cfg["source"])
    if cfg.get("shader_variant") == "core":
        return REPO / "osl" / next(v.file for v in CORE if v.dimensions == (cfg["dims"],))
    return REPO / "osl" / variant_for_parameters(cfg["inputs"]).file
