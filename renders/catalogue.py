"""What scenes exist: the stills of Figure 1 and the animations the farm renders.

The one list of scenes, owned by the scenes side and free of bpy, so that the command
lines (render.py, farm/cli.py), the figure and the tests can name scenes without Blender.
``renders/scenes.py`` builds what is listed here.
"""
from __future__ import annotations

from dataclasses import dataclass

SCENES = ("rock", "flake")          # the stills: Figure 1's rows
VARIANTS = ("uniform", "adaptive")  # Figure 1's columns: the Grid of every node
# The rock's adaptive grid with a directed density (issue 24): its cells split where a
# Noise Texture is high, or where a painted mask (renders/data/rock_mask.png) is white.
DENSITY_SCENE = "rock"
DENSITY_VARIANTS = ("noise", "painted")
STILLS = tuple((s, v) for s in SCENES for v in VARIANTS) + tuple(
    (DENSITY_SCENE, v) for v in DENSITY_VARIANTS)


def still_name(scene: str, variant: str) -> str:
    """'rock_adaptive': the stem of a still's image and .blend."""
    return f"{scene}_{variant}"


@dataclass(frozen=True)
class Animation:
    """An animated version of a still scene, for the farm (``make farm SCENE=...``)."""
    scene: str       # which still it animates (its subject, materials, camera, light)
    variant: str     # the Grid of its nodes
    motion: str      # what moves, for people
    dimensions: str = "3D"  # of its Cellular Noise nodes
    first_frame: int = 1
    last_frame: int = 72
    fps: int = 24

    @property
    def frames(self) -> range:
        return range(self.first_frame, self.last_frame + 1)


ANIMATIONS = {
    "rock": Animation("rock", "adaptive", "a turntable: one turn of the rock about its "
                      "vertical axis"),
    "flake": Animation("flake", "uniform", "the sparkle moving through W: 4D cells whose "
                       "fourth coordinate advances one cell per second", dimensions="4D"),
}
