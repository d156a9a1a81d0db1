# SPDX-License-Identifier: GPL-3.0-or-later
"""Replacing a Voronoi Texture node by a Cellular Noise node that renders the same.

``replace_voronoi(node)`` carries over the Voronoi node's settings, input values, links,
look in the editor (label, name, frame, location, width, mute), its texture mapping (as
a Mapping node) and the keyframes and drivers on its inputs, and picks the hash of this
Blender's Voronoi (Blender 5 on 5.x, Blender 4 on 4.x). What cannot be carried over
unchanged is reported in words, never changed silently; what cannot be converted at all
is refused before the file changes (``VoronoiConversionError``).
"""
from __future__ import annotations

import math

import bpy

from .osl_compiler import ShaderCompileError
from .recognise import find_socket
from .vocabulary import VALUE_BY_PARAMETER, ValueInput, is_shown

VORONOI_IDNAME = "ShaderNodeTexVoronoi"
# Voronoi's inputs and outputs by name; ours carry the same names.
INPUTS = ("Vector", "W", "Scale", "Detail", "Roughness", "Lacunarity", "Smoothness", "Exponent",
          "Randomness")
OUTPUTS = ("Distance", "Color", "Position", "W", "Radius")
# What Blender's Voronoi clamps an input to before use (Cycles' node_voronoi_texture.osl,
# 4.5 and 5.3); the inputs not named here it takes as they are.
BLENDER_CLAMPS = {"Detail": (0.0, 15.0), "Roughness": (0.0, 1.0), "Smoothness": (0.0, 1.0),
                  "Randomness": (0.0, 1.0)}
# Node properties besides the input sockets that may be animated and have a socket of ours.
PROPERTY_SOCKETS = {"normalize": "Normalize"}


class VoronoiConversionError(ValueError):
    """The node cannot be converted faithfully; nothing was changed."""


def is_voronoi_node(node) -> bool:
    return node is not None and node.bl_idname == VORONOI_IDNAME


def blender_hash() -> str:
    """The hash of this Blender's own Voronoi Texture."""
    return "BLENDER_5" if bpy.app.version[0] >= 5 else "BLENDER_4"


def replace_voronoi(node, changes: list | None = None):
    """Put a Cellular Noise node in the place of the Voronoi Texture ``node``; return it.

    Every value that renders differently in Cellular Noise (e.g. an Exponent below 0.5,
    which it clamps) and everything that is dropped is described in a sentence appended
    to ``changes`` (a list, if given). Raises VoronoiConversionError (nothing changed)
    for what cannot be converted, ShaderCompileError if the shader does not compile.
    """
    if not is_voronoi_node(node):
        raise TypeError(f"Cellular Noise: replace_voronoi needs a Voronoi Texture node "
                        f"({VORONOI_IDNAME}), not {getattr(node, 'bl_idname', node)!r}")
    notes = [] if changes is None else changes
    tree = node.id_data
    refusal = _mapping_refusal(node)
    if refusal:
        raise VoronoiConversionError(f"Cellular Noise: cannot convert '{node.name}': {refusal}")
    from . import api  # imports this module
    settings = dict(dimensions=node.voronoi_dimensions, feature=node.feature,
                    distance=node.distance, hash=blender_hash())
    try:
        new = api.new_node(tree, **settings)
    except ShaderCompileError as error:
        if error.node is not None:
            tree.nodes.remove(error.node)
        raise
    try:
        _carry_over(node, new, tree, notes)
    except Exception:
        tree.nodes.remove(new)
        raise
    name, active = node.name, tree.nodes.active == node
    select = node.select
    notes.extend(_retarget_animation(tree, node, new))
    temporary = _new_paths(new)
    tree.nodes.remove(node)
    new.name = name  # a rename moves the node's animation paths with it (not all readers')
    if tree.animation_data is not None:
        _retarget_readers(tree, tree.animation_data, dict(zip(temporary, _new_paths(new))))
    new.select = select
    if active:
        tree.nodes.active = new
    return new


# Inputs that matter only with octaves (Detail above 0 or linked).
OCTAVE_INPUTS = ("Roughness", "Lacunarity")


def _carry_over(old, new, tree, notes):
    from .node_settings import get_settings
    used = get_settings(new)
    detail = find_socket(old.inputs, "Detail")
    octaves = detail.is_linked or detail.default_value > 0.0
    normalize = find_socket(new.inputs, "Normalize")
    normalize.default_value = bool(old.normalize)
    for name in INPUTS:
        source, target = find_socket(old.inputs, name), find_socket(new.inputs, name)
        value = VALUE_BY_PARAMETER[name]
        if source.is_linked:
            note = _linked_note(value, used) if octaves or name not in OCTAVE_INPUTS else ""
        else:
            target.default_value = source.default_value
            note = _value_note(value, _plain(source.default_value), used)
        if note:
            notes.append(f"'{old.name}': {note}")
        for from_socket, muted in [(link.from_socket, link.is_muted) for link in source.links]:
            _link(tree, from_socket, target, muted)
    _texture_mapping(old, new, tree, notes)
    if _color_mapping_changed(old.color_mapping):
        notes.append(f"'{old.name}': its Color Mapping is not carried over (Cycles does not apply "
                     "a texture node's color mapping, so the render does not change)")
    for name in OUTPUTS:
        source, target = find_socket(old.outputs, name), find_socket(new.outputs, name)
        # Read every link first: linking into an input that holds one frees the old link.
        for to_socket, muted in [(link.to_socket, link.is_muted) for link in source.links]:
            _link(tree, target, to_socket, muted)
    if old.label:  # else ours keeps its label, "Cellular Noise"
        new.label = old.label
    new.parent = old.parent
    new.location = old.location
    new.width = old.width
    for attribute in ("mute", "hide", "use_custom_color", "color"):
        setattr(new, attribute, getattr(old, attribute))


def _link(tree, from_socket, to_socket, muted):
    new = tree.links.new(from_socket, to_socket)
    if muted:
        new.is_muted = True


def _plain(value):
    return tuple(value) if hasattr(value, "__len__") else value


def _shown(value: ValueInput, settings) -> bool:
    return is_shown(value.shown_when, settings)


def _unused(value: ValueInput, settings) -> str:
    return "" if _shown(value, settings) else " (unused by the node's settings: no visible change)"


def _value_note(value: ValueInput, given, settings) -> str:
    """How Cellular Noise's use of an input value differs from Voronoi's, or ''."""
    if value.osl_type in ("vector", "point"):
        return ""
    ours = value.sanitize(given)
    lo, hi = BLENDER_CLAMPS.get(value.socket, (-math.inf, math.inf))
    theirs = min(max(given, lo), hi)
    if ours == theirs or (math.isnan(ours) and math.isnan(theirs)):
        return ""
    return (f"{value.socket} {given:g} is used as {ours:g} by Cellular Noise (Voronoi uses "
            f"{theirs:g}){_unused(value, settings)}")


def _linked_note(value: ValueInput, settings) -> str:
    """A linked input whose values Cellular Noise clamps where Voronoi does not."""
    if value.clamp is None or not _shown(value, settings):
        return ""
    if BLENDER_CLAMPS.get(value.socket) == tuple(float(v) for v in value.clamp):
        return ""
    lo, hi = value.clamp
    return (f"{value.socket} is linked: Cellular Noise clamps its values to {lo:g}..{hi:g}, "
            "Voronoi does not")


# --- texture and colour mapping (set in the Properties editor's texture tab)

def _mapping_changed(mapping) -> bool:
    return (mapping.vector_type != "POINT" or tuple(mapping.translation) != (0.0, 0.0, 0.0)
            or tuple(mapping.rotation) != (0.0, 0.0, 0.0) or tuple(mapping.scale) != (1.0, 1.0, 1.0)
            or (mapping.mapping_x, mapping.mapping_y, mapping.mapping_z) != ("X", "Y", "Z"))


def _mapping_refusal(node) -> str:
    mapping = node.texture_mapping
    if node.voronoi_dimensions == "1D" or not _mapping_changed(mapping):
        return ""
    if mapping.vector_type == "NORMAL":
        return ("its Texture Mapping is of type Normal, which has no equivalent Mapping node here; "
                "set the mapping to Point, Texture or Vector (or to none) first")
    return ""


def _color_mapping_changed(mapping) -> bool:
    return (mapping.brightness != 1.0 or mapping.contrast != 1.0 or mapping.saturation != 1.0
            or mapping.use_color_ramp or mapping.blend_factor != 0.0)


def _texture_mapping(old, new, tree, notes):
    """Voronoi's Texture Mapping as nodes before our Vector (axis swaps, then a Mapping)."""
    mapping = old.texture_mapping
    if mapping.use_min or mapping.use_max:
        notes.append(f"'{old.name}': its Texture Mapping's Min/Max clipping is not carried over "
                     "(Cycles does not apply it, so the render does not change)")
    if old.voronoi_dimensions == "1D" or not _mapping_changed(mapping):
        return
    vector_in = find_socket(new.inputs, "Vector")
    old_vector = find_socket(old.inputs, "Vector")
    x, y = old.location.x - 200.0, old.location.y

    def add(idname, dx):
        added = tree.nodes.new(idname)
        added.parent = old.parent
        added.location = (x + dx, y)
        added.label = f"{old.label or old.name} Mapping"
        added.hide = idname != "ShaderNodeMapping"
        return added

    if old_vector.is_linked:
        source = old_vector.links[0].from_socket
    else:  # an unlinked Vector means Generated coordinates, as our node takes them
        source = add("ShaderNodeTexCoord", -600.0).outputs["Generated"]
    for link in list(vector_in.links):
        tree.links.remove(link)
    if (mapping.mapping_x, mapping.mapping_y, mapping.mapping_z) != ("X", "Y", "Z"):
        separate, combine = add("ShaderNodeSeparateXYZ", -400.0), add("ShaderNodeCombineXYZ", -200.0)
        tree.links.new(source, separate.inputs[0])
        for axis, chosen in zip("XYZ", (mapping.mapping_x, mapping.mapping_y, mapping.mapping_z)):
            if chosen != "NONE":  # NONE: the axis is 0, Combine's default
                tree.links.new(separate.outputs[chosen], combine.inputs[axis])
        source = combine.outputs[0]
    node = add("ShaderNodeMapping", 0.0)
    node.vector_type = mapping.vector_type
    sockets = {s.identifier: s for s in node.inputs}
    if mapping.vector_type in ("POINT", "TEXTURE"):
        sockets["Location"].default_value = mapping.translation
    sockets["Rotation"].default_value = mapping.rotation
    sockets["Scale"].default_value = mapping.scale
    tree.links.new(source, sockets["Vector"])
    tree.links.new(node.outputs[0], vector_in)
    notes.append(f"'{old.name}': its Texture Mapping became a Mapping node before Vector")


# --- keyframes and drivers on the node's inputs

def _channelbag_fcurves(anim):
    """The F-Curves of the action assigned to ``anim`` (layered actions of 4.4+ and 5.x
    through its slot; the legacy list where the slot API is missing)."""
    action = anim.action
    if action is None:
        return None
    try:
        from bpy_extras import anim_utils
        getter = anim_utils.action_get_channelbag_for_slot
    except (ImportError, AttributeError):
        getter = None
    if getter is not None and hasattr(anim, "action_slot"):
        channelbag = getter(action, anim.action_slot)
        if channelbag is not None:
            return channelbag.fcurves
        if hasattr(action, "fcurves") and not getattr(action, "is_action_layered", False):
            return action.fcurves
        return None
    return action.fcurves


def _old_paths(old) -> list[str]:
    return [*(find_socket(old.inputs, name).path_from_id("default_value") for name in INPUTS),
            *(old.path_from_id(prop) for prop in PROPERTY_SOCKETS)]


def _new_paths(new) -> list[str]:
    """Our data paths in the order of ``_old_paths``."""
    return [find_socket(new.inputs, name).path_from_id("default_value")
            for name in (*INPUTS, *PROPERTY_SOCKETS.values())]


def _path_map(old, new) -> dict[str, str]:
    """Voronoi data path -> ours, for every input value and animatable property."""
    return dict(zip(_old_paths(old), _new_paths(new)))


def _retarget_animation(tree, old, new) -> list[str]:
    """Point the keyframes and drivers of ``old``'s inputs at ``new``'s sockets.

    Animation of anything else of ``old`` (its dropdowns) is dropped with the node: said."""
    anim = tree.animation_data
    if anim is None:
        return []
    paths = _path_map(old, new)
    prefix = old.path_from_id()
    notes = []
    collections = [c for c in (_channelbag_fcurves(anim), anim.drivers) if c is not None]
    for curves in collections:
        for curve in list(curves):
            path = curve.data_path
            if path in paths:
                curve.data_path = paths[path]
            elif path.startswith(prefix + "."):
                kind = "driver" if curves == anim.drivers else "animation"
                notes.append(f"'{old.name}': the {kind} of {path[len(prefix) + 1:]} is not carried "
                             "over (Cellular Noise has no such socket)")
    _retarget_readers(tree, anim, paths)
    return notes


def _retarget_readers(tree, anim, paths):
    """Drivers of the tree that read the old node's inputs, through the tree itself or
    the material (world, light) it belongs to, read the new node's."""
    owners = {tree: ""}
    for collection in (bpy.data.materials, bpy.data.worlds, bpy.data.lights):
        owners.update({owner: "node_tree." for owner in collection if owner.node_tree == tree})
    for driver_curve in anim.drivers:
        for variable in driver_curve.driver.variables:
            for target in variable.targets:
                prefix = owners.get(target.id)
                if prefix is None or not target.data_path.startswith(prefix):
                    continue
                path = target.data_path[len(prefix):]
                if path in paths:
                    target.data_path = prefix + paths[path]

