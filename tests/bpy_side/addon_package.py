"""bpy side of tests/test_addon_package.py: the extension zip as a user installs it."""
from __future__ import annotations

import importlib
import os

import bpy

from .common import emission_material, render_pixels, setup_scene, stats

MODULE = "bl_ext.user_default.cellular_noise"


def _ours(functions) -> int:
    return sum(getattr(f, "__module__", "").startswith(MODULE) for f in functions)


def _footprint() -> dict:
    handlers = bpy.app.handlers
    return {"menu": _ours(bpy.types.NODE_MT_category_shader_texture._dyn_ui_initialize()),
            "handlers": _ours(handlers.load_post) + _ours(handlers.render_pre)
            + _ours(handlers.depsgraph_update_post),
            "operator": hasattr(bpy.types, "NODE_OT_cellular_noise_add")}


def install_use_uninstall(zip_path: str) -> dict:
    scene, plane = setup_scene()   # factory settings first: they would disable extensions
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo='user_default', enable_on_install=True)
    package = importlib.import_module(MODULE)
    repo_dir = bpy.utils.user_resource('EXTENSIONS', path="user_default")
    out = {"enabled": MODULE in bpy.context.preferences.addons, "installed": _footprint(),
           "shader_from_install": str(package.addon.shader_source.shader_path()).startswith(repo_dir)}
    tree, color_in = emission_material(plane)
    node = package.addon.new_node(tree, dimensions='2D', feature='F1', distance='EUCLIDEAN', grid='UNIFORM')
    tree.links.new(node.outputs['Color'], color_in)
    out["stats"] = stats(render_pixels(scene, "installed"))
    bpy.ops.preferences.addon_disable(module=MODULE)
    out["disabled"] = _footprint()
    repo_index = next(i for i, repo in enumerate(bpy.context.preferences.extensions.repos)
                      if repo.module == "user_default")
    bpy.ops.extensions.package_uninstall(repo_index=repo_index, pkg_id="cellular_noise")
    out["removed"] = not os.path.exists(os.path.join(repo_dir, "cellular_noise"))
    out["still_enabled"] = MODULE in bpy.context.preferences.addons
    return out
