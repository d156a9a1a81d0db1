"""The farm's Blender side, one fresh process per call (never next to pip's OpenImageIO):

    python -m renders.farm.bpy_task build NAME FOLDER WxH SAMPLES SEED  # NAME.blend of an animation
    python -m renders.farm.bpy_task info FILE.blend                     # its frame range, as JSON
    python -m renders.farm.bpy_task frame FILE.blend N OUTPUT THREADS   # as `blender -b FILE -o OUTPUT -t THREADS -f N`
    blender -b --python renders/farm/bpy_task.py -- <the same>          # with a real Blender

``frame`` opens the saved file and nothing else: the add-on is never imported, as on a
farm where stock Blender renders the .blend.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

# `blender --python renders/farm/bpy_task.py` runs this file by path and puts no folder
# of ours on sys.path: the repository goes first, for `renders`.
REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from renders.render import import_bpy, save_blend, script_arguments  # noqa: E402

INFO_PREFIX = "FARM-INFO:"


def build(name: str, folder: str, resolution: str, samples: str, seed: str):
    """Build animation ``name`` and save it as a farm-ready FOLDER/NAME.blend."""
    bpy = import_bpy()
    from renders import scenes
    width, height = (int(side) for side in resolution.split("x"))
    scene = scenes.build_animation(name, seed=int(seed))
    scenes.configure_render(scene, width, height, int(samples))
    scenes.set_frame_range(scene, name)
    save_blend(bpy, Path(folder) / f"{name}.blend")


def info(blend: str):
    """Print the file's scene, frame range, resolution and output path as one JSON line."""
    bpy = import_bpy()
    bpy.ops.wm.open_mainfile(filepath=blend)
    scene = bpy.context.scene
    print(INFO_PREFIX + json.dumps({
        "scene": scene.name, "frame_start": scene.frame_start, "frame_end": scene.frame_end,
        "resolution": [scene.render.resolution_x, scene.render.resolution_y],
        "samples": scene.cycles.samples, "output": scene.render.filepath}), flush=True)


def frame(blend: str, number: str, output: str, threads: str):
    """Render one frame of the saved file to OUTPUT (#### becomes the frame number),
    exactly what ``blender -b FILE -o OUTPUT -t THREADS -f N`` does."""
    bpy = import_bpy()
    bpy.ops.wm.open_mainfile(filepath=blend)
    scene = bpy.context.scene
    scene.render.filepath = output
    scene.render.threads_mode = "FIXED"
    scene.render.threads = int(threads)
    scene.frame_start = scene.frame_end = int(number)
    bpy.ops.render.render(animation=True)


COMMANDS = {"build": build, "info": info, "frame": frame}


def main(argv: list[str]) -> int:
    arguments = script_arguments(argv)
    if not arguments or arguments[0] not in COMMANDS:
        print(f"bpy_task.py: error: give one of {sorted(COMMANDS)}; see the docstring",
              file=sys.stderr)
        return 2
    COMMANDS[arguments[0]](*arguments[1:])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
