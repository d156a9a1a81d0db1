# SPDX-License-Identifier: GPL-3.0-or-later
"""Cellular Noise: a Voronoi-like shader node for Cycles OSL (JCGT 2019, fast and adaptive).

Public API (works without the add-on being registered, e.g. from render scripts)::

    import addon   # or bl_ext.user_default.cellular_noise.addon when installed
    node = addon.new_node(material.node_tree, dimensions='3D', feature='F1',
                          distance='EUCLIDEAN', grid='UNIFORM')
    addon.get_settings(node)            # {'dimensions': '3D', 'feature': 'F1', ...}
    addon.set_settings(node, feature='F2_F1', distance='MINKOWSKI')
    node.inputs['Scale'].default_value = 8.0   # value inputs are plain sockets
    changes = []
    node = addon.replace_voronoi(voronoi_node, changes)   # a Voronoi Texture -> Cellular Noise

The node is a plain node group holding an OSL Script node, so .blend files render
without the add-on (Cycles, Open Shading Language on; tested on the CPU, OptiX untested).
"""
import atexit

from .vocabulary import MENU_SETTINGS  # noqa: F401

# The public API lives in addon/api.py, which needs bpy. It is imported on first use, so
# that bpy-free modules of this package (the settings vocabulary) import without bpy.
_API = ("ShaderCompileError", "VoronoiConversionError", "get_settings", "is_cellular_node", "new_node",
        "replace_voronoi", "set_density_image", "set_settings")
__all__ = [*_API, "MENU_SETTINGS", "register", "unregister", "is_registered"]


def __getattr__(name):
    if name in _API:
        from . import api
        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_registered = False


def is_registered() -> bool:
    return _registered


def register():
    global _registered
    import bpy
    from . import density_image, handlers, ui
    density_image.register_property()
    ui.register_classes()
    ui.register_dropdowns()
    for menu, draw in ui.MENU_ENTRIES:
        getattr(bpy.types, menu).append(draw)
    bpy.types.NODE_HT_header.append(ui.draw_header_warning)
    handlers.register_handlers()
    if getattr(bpy.app, "module", False):
        # bpy as a Python module (4.5 seen) hangs at interpreter exit while Python handlers,
        # classes or menu entries are registered: take ours away first.
        atexit.register(unregister)
    _registered = True


def unregister():
    """Safe to call again: Blender's own disable at exit follows our exit hook."""
    global _registered
    if not _registered:
        return
    import bpy
    from . import density_image, handlers, ui
    handlers.unregister_handlers()
    bpy.types.NODE_HT_header.remove(ui.draw_header_warning)
    for menu, draw in reversed(ui.MENU_ENTRIES):
        getattr(bpy.types, menu).remove(draw)
    ui.unregister_dropdowns()
    ui.unregister_classes()
    density_image.unregister_property()
    atexit.unregister(unregister)
    _registered = False
