# SPDX-License-Identifier: GPL-3.0-or-later
"""Application handlers: upgrade files on load, explain black renders, hide unused sockets."""
from __future__ import annotations

import sys

import bpy
from bpy.app.handlers import persistent

from . import density_image, diagnostics, group_builder, recognise, shader_source
from .node_settings import sync_visibility

LOG_PREFIX = "Cellular Noise:"


def log(message: str):
    print(f"{LOG_PREFIX} {message}", file=sys.stderr, flush=True)


def upgrade_file() -> list[str]:
    """Bring every Cellular Noise group of the open file up to the installed add-on.

    Older groups get the shipped shader (settings and links kept); a missing Text is
    restored; groups made by a newer add-on are left alone. Returns what was done.
    """
    done = []
    installed = shader_source.addon_version()
    for tree in [t for t in bpy.data.node_groups if recognise.is_cellular_tree(t)]:
        if newer := recognise.newer_version_problem(tree):
            done.append(f"'{tree.name}' was {newer}; left unchanged")
            continue
        made_by = recognise.tree_version(tree)
        script = recognise.script_node(tree)
        coordinates = recognise.coordinates_node(tree)
        texts_present = script is not None and script.script is not None \
            and coordinates is not None and coordinates.script is not None
        lagging = group_builder.out_of_date(tree) if made_by == installed else ""
        if made_by == installed and texts_present and not lagging:
            continue
        if made_by != installed:
            why = f"upgraded from {shader_source.version_string(made_by)}"
        else:
            why = "shader text was missing" if not texts_present else f"rebuilt: {lagging}"
        ok, message = group_builder.refresh_tree(tree)
        done.append(f"'{tree.name}': {why}" + ("" if ok else f"; the shader failed to compile: {message}"))
    for node in recognise.iter_cellular_nodes():
        sync_visibility(node)
    return done + density_image.problems_of_file()


@persistent
def on_load_post(*_args):
    for message in upgrade_file():
        log(message)


@persistent
def on_render_pre(scene, *_args):
    """A render that does not run the node's shader says in the log what it shows instead."""
    if not diagnostics.scene_uses_cellular_noise(scene):
        return
    for message in density_image.problems_of_file():
        log(f"scene '{scene.name}': {message}")
    for _level, message in diagnostics.scene_problems(scene):
        log(f"scene '{scene.name}': {message}. For the node's own shader: Render Properties, or "
            "the 'Use Cycles OSL' button in the shader editor's sidebar (Node tab)")


@persistent
def on_depsgraph_update_post(_scene, depsgraph):
    """Keep hidden sockets in step with the dropdowns after any edit in the UI."""
    trees = set()
    for update in depsgraph.updates:
        datablock = update.id
        tree = getattr(datablock, "node_tree", None) if not isinstance(datablock, bpy.types.NodeTree) else datablock
        if isinstance(tree, bpy.types.ShaderNodeTree):
            trees.add(tree.original if hasattr(tree, "original") else tree)
    for node in recognise.iter_cellular_nodes(trees):
        sync_visibility(node)


HANDLERS = (
    (bpy.app.handlers.load_post, on_load_post),
    (bpy.app.handlers.render_pre, on_render_pre),
    (bpy.app.handlers.depsgraph_update_post, on_depsgraph_update_post),
    # an append of a material that carries the node folds its copy of the group into ours
    (bpy.app.handlers.blend_import_post, group_builder.on_blend_import_post),
)


def register_handlers():
    for handler_list, function in HANDLERS:
        if function not in handler_list:
            handler_list.append(function)


def unregister_handlers():
    for handler_list, function in HANDLERS:
        while function in handler_list:
            handler_list.remove(function)
