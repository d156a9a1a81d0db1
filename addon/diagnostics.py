# SPDX-License-Identifier: GPL-3.0-or-later
"""What can keep a Cellular Noise node from rendering right, in words for the artist.

Used by the node editor's sidebar panel and header, by the render_pre log, and by tests.
Each function returns a list of (level, message), level 'ERROR' | 'WARNING' | 'INFO'.
"""
from __future__ import annotations

import bpy

from . import density_image, shader_source
from .node_settings import get_settings
from .osl_compiler import pragma_once_problem
from .recognise import (ERROR_KEY, TEXT_HASH_KEY, find_socket, iter_cellular_nodes, newer_version_problem,
                        script_node, tree_version)

# Cycles GPU back ends that run OSL (the others silently skip Script nodes).
OSL_GPU_BACKENDS = {"OPTIX"}


def _compute_device_type(context) -> str:
    cycles = context.preferences.addons.get("cycles")
    return getattr(getattr(cycles, "preferences", None), "compute_device_type", "NONE") or "NONE"


# What a scene without OSL renders in the node's place (addon/fallback.py).
FALLBACK_SHOWN = "Cellular Noise renders Blender's Voronoi Texture (approximate)"


def scene_problems(scene, context=None) -> list[tuple[str, str]]:
    """Why this scene renders Blender's Voronoi in the node's place (no OSL); empty
    when it runs the node's shader. Notices, not errors: the render is not black."""
    context = context or bpy.context
    problems = []
    if scene.render.engine != "CYCLES":
        engine = scene.render.engine.replace("BLENDER_", "").replace("_NEXT", "").title()
        shows = FALLBACK_SHOWN if "EEVEE" in scene.render.engine else "it renders no textures"
        problems.append(("INFO", f"Render engine is {engine}, which does not run OSL: {shows}"))
        return problems
    if not scene.cycles.shading_system:
        problems.append(("INFO", f"Cycles' Open Shading Language is off: {FALLBACK_SHOWN}"))
    backend = _compute_device_type(context)
    if scene.cycles.device == "GPU" and backend not in OSL_GPU_BACKENDS | {"NONE"}:
        problems.append(("INFO", f"GPU rendering with {backend}: OSL runs only on the CPU and with "
                                 f"OptiX; {FALLBACK_SHOWN}"))
    return problems


def fix_scene(scene, context=None) -> list[str]:
    """Make the scene able to run OSL; returns what was changed (for the report)."""
    context = context or bpy.context
    changes = []
    if scene.render.engine != "CYCLES":
        scene.render.engine = "CYCLES"
        changes.append("render engine set to Cycles")
    if not scene.cycles.shading_system:
        scene.cycles.shading_system = True
        changes.append("Open Shading Language turned on")
    if scene.cycles.device == "GPU" and _compute_device_type(context) not in OSL_GPU_BACKENDS | {"NONE"}:
        scene.cycles.device = "CPU"
        changes.append("device set to CPU")
    return changes


def tree_problems(tree) -> list[tuple[str, str]]:
    """Problems of a Cellular Noise group tree (its embedded shader)."""
    problems = []
    installed = shader_source.addon_version()
    made_by = tree_version(tree)
    if newer := newer_version_problem(tree):
        problems.append(("WARNING", f"This group was {newer}: it is left unchanged; update the extension to edit it"))
    script = script_node(tree)
    text = script.script if script is not None else None
    if text is None:
        problems.append(("ERROR", "The embedded shader text is missing: click Restore Shader"))
        return problems
    if pragma := pragma_once_problem(text.name, text.as_string()):
        problems.append(("ERROR", pragma))
    elif tree.get(ERROR_KEY):
        problems.append(("ERROR", f"Shader failed to compile: {tree[ERROR_KEY]}"))
    if shader_source.text_hash(text.as_string()) != tree.get(TEXT_HASH_KEY):
        problems.append(("WARNING", f"The shader text '{text.name}' was edited in this file; "
                                    "Recompile to use it, Restore Shader to undo"))
    elif made_by < installed:
        problems.append(("INFO", f"Made by the older Cellular Noise {shader_source.version_string(made_by)}: "
                                 "Restore Shader updates it"))
    elif made_by == installed and tree.get(TEXT_HASH_KEY) != shader_source.shipped_hash():
        problems.append(("INFO", "The installed add-on ships a different build of the shader: "
                                 "Restore Shader updates this node"))
    return problems


def node_problems(node) -> list[tuple[str, str]]:
    """Problems of one Cellular Noise node: its group, its links and its values."""
    problems = tree_problems(node.node_tree)
    for socket in node.inputs:
        for link in socket.links:
            source = link.from_socket
            wrong = (not link.is_valid or (source.type == "SHADER" and socket.type != "SHADER")
                     or (socket.type == "MENU" and source.type != "MENU"))
            if wrong:
                problems.append(("WARNING", f"Input '{socket.name}' is linked from a {source.type.title()} "
                                            f"socket ('{link.from_node.name}'), which cannot drive it: "
                                            "Blender ignores that link"))
    settings = get_settings(node)
    if settings["grid"] == "ADAPTIVE" and settings["density"] == "IMAGE":
        if message := density_image.problem(node.node_tree):
            problems.append(("WARNING", message))
    scale = find_socket(node.inputs, "Scale")
    if scale is not None and not scale.is_linked and scale.default_value == 0.0:
        problems.append(("WARNING", "Scale is 0: all points fall in one cell, so the pattern is flat"))
    return problems


def scene_uses_cellular_noise(scene) -> bool:
    """Whether any material of the scene's objects, or its world, holds the node."""
    trees = set()
    if scene.world is not None and scene.world.node_tree is not None:
        trees.add(scene.world.node_tree)
    for obj in scene.objects:
        for slot in getattr(obj, "material_slots", ()):
            if slot.material is not None and slot.material.node_tree is not None:
                trees.add(slot.material.node_tree)
    trees |= _nested_groups(trees)
    return any(True for _ in iter_cellular_nodes(trees))


def _nested_groups(trees) -> set:
    found, todo = set(), list(trees)
    while todo:
        for node in todo.pop().nodes:
            inner = getattr(node, "node_tree", None)
            if node.bl_idname == "ShaderNodeGroup" and inner is not None and inner not in found:
                found.add(inner)
                todo.append(inner)
    return found
