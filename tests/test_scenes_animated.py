"""The farm's animations (renders/scenes.py build_animation): what moves, saved in the
file so that a fresh Blender without the add-on plays it; the stills stay stills."""
from __future__ import annotations

import math

import pytest

from renders.bpy_process import run_bpy
from renders.catalogue import ANIMATIONS

pytestmark = pytest.mark.bpy45


@pytest.fixture(scope="module")
def played(tmp_path_factory) -> dict:
    """Each animation built and saved in one process, then opened in another (which
    never imports the add-on) and evaluated at a few frames."""
    folder = tmp_path_factory.mktemp("animations")
    built = run_bpy(f"""
        from pathlib import Path
        from renders import render, scenes
        for name in {list(ANIMATIONS)!r}:
            scene = scenes.build_animation(name)
            scenes.configure_render(scene, 64, 48, 1)
            scenes.set_frame_range(scene, name)
            render.save_blend(bpy, Path({str(folder)!r}) / (name + ".blend"))
        still = scenes.build("flake", "uniform")
        report({{"still_actions": len(bpy.data.actions),
                "still_w_inputs": sum(1 for m in bpy.data.materials for n in m.node_tree.nodes
                                      if n.bl_idname == "ShaderNodeGroup" and "W" in n.inputs
                                      and not n.inputs["W"].hide)}})
    """)
    facts = run_bpy(f"""
        import sys
        out = {{}}
        for name in {list(ANIMATIONS)!r}:
            bpy.ops.wm.open_mainfile(filepath={str(folder)!r} + "/" + name + ".blend")
            scene = bpy.context.scene
            values = {{}}
            for frame in (1, 37, 73):
                scene.frame_set(frame)
                if name == "rock":
                    values[frame] = bpy.data.objects["Rock"].matrix_world.to_euler().z
                else:
                    node = next(n for n in bpy.data.materials["Flake"].node_tree.nodes
                                if n.bl_idname == "ShaderNodeGroup")
                    values[frame] = [node.inputs["W"].default_value, node.inputs["Scale"].default_value]
            out[name] = {{"values": values, "range": [scene.frame_start, scene.frame_end],
                         "fps": scene.render.fps, "output": scene.render.filepath}}
        out["addon_imported"] = any(m == "addon" or m.startswith("addon.") for m in sys.modules)
        report(out)
    """)[0]
    return {**built[0], **facts}


def test_animations_are_three_seconds_at_24_fps_with_frames_beside_the_file(played):
    for name, animation in ANIMATIONS.items():
        assert played[name]["range"] == [animation.first_frame, animation.last_frame] == [1, 72]
        assert played[name]["fps"] == 24 and played[name]["output"] == f"//{name}_####"


def test_rock_turns_once_steadily(played):
    angles = played["rock"]["values"]
    assert angles["1"] == pytest.approx(0.0, abs=1e-5)
    assert abs(angles["37"]) == pytest.approx(math.pi, abs=1e-4)  # half way: linear
    assert math.cos(angles["73"]) == pytest.approx(1.0, abs=1e-6)  # full turn: loops


def test_flake_moves_through_w_one_cell_per_second(played):
    values = played["flake"]["values"]
    (w1, scale), (w37, _), (w73, _) = values["1"], values["37"], values["73"]
    assert w1 == pytest.approx(0.0, abs=1e-7)
    assert w37 * scale == pytest.approx(1.5, rel=1e-4)   # 36 frames = 1.5 s = 1.5 cells
    assert w73 * scale == pytest.approx(3.0, rel=1e-4)


def test_animated_files_play_without_the_addon_and_stills_stay_still(played):
    assert played["addon_imported"] is False
    assert played["still_actions"] == 0 and played["still_w_inputs"] == 0
