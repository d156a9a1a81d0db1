# SPDX-License-Identifier: GPL-3.0-or-later
"""Replacing a Voronoi Texture node by a Cellular Noise node that renders the same.

``replace_voronoi(node)`` carries over the Voronoi node's settings, input values, links,
look in the editor (label, name, frame, location, width, mute), its texture mapping (as
a Mapping node) and the keyframes and drivers on its inputs, and picks the hash of this
Blender's Voronoi (Blender 5 on 5.x, Blender 4 on 4.x). What cannot be carried over
unchanged is reported in words, never changed silently; what cannot be converted at all
is refused before the file changes (``VoronoiConversionError``): a node of a tree that is
not a shader tree (Geometry Nodes, Compositor) or that is linked from a library.

Where the picture does change although every value carries over, that is said too: the
points where Blender's 3^d search misses a nearer point (Minkowski, Manhattan, F2; an
estimate of how many, ``blender_miss_share``), which Cellular Noise gets right, and the
settings it renders much slower than Blender's node.
"""
from __future__ import annotations

import functools
import itertools
import math

import bpy

from .node_settings import running_blender_hash
from .osl_compiler import ShaderCompileError
from .recognise import find_socket
from .vocabulary import DISTANCE, EXPONENT_RANGE, VALUE_BY_PARAMETER, ValueInput, is_shown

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


def replace_voronoi(node, changes: list | None = None, *, make_local: bool = False):
    """Put a Cellular Noise node in the place of the Voronoi Texture ``node``; return it.

    Every value that renders differently in Cellular Noise (e.g. an Exponent below 0.5,
    which it clamps), everything that is dropped, the share of points where Blender's
    3^d search was wrong (the converted node, exact, differs there) and a much slower
    render (Minkowski, Manhattan) are described in sentences appended to ``changes`` (a
    list, if given). Raises VoronoiConversionError (nothing changed) for what cannot be
    converted (a node outside a shader tree, a tree linked from a library, a Normal
    texture mapping), ShaderCompileError if the shader does not compile.

    ``make_local``: a material, world, light or group linked from a library is copied
    into this file, its users here moved to the copy (the library file is not touched),
    and the node converted there.
    """
    if not is_voronoi_node(node):
        raise TypeError(f"Cellular Noise: replace_voronoi needs a Voronoi Texture node "
                        f"({VORONOI_IDNAME}), not {getattr(node, 'bl_idname', node)!r}")
    notes = [] if changes is None else changes
    if make_local:
        node = _in_local_copy(node, notes)
    tree = node.id_data
    refusal = _tree_refusal(tree) or _mapping_refusal(node)
    if refusal:
        raise VoronoiConversionError(f"Cellular Noise: replace_voronoi cannot convert '{node.name}': "
                                     f"{refusal}")
    search_notes = [f"'{node.name}': {note}" for note in (_miss_note(node), _speed_note(node)) if note]
    from . import api  # imports this module
    settings = dict(dimensions=node.voronoi_dimensions, feature=node.feature,
                    distance=node.distance, hash=running_blender_hash())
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
    notes.extend(search_notes)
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


# --- what cannot be converted at all

TREE_KINDS = {"GeometryNodeTree": "Geometry Nodes", "CompositorNodeTree": "Compositor",
              "TextureNodeTree": "texture"}


def _tree_refusal(tree) -> str:
    """Why no node of ``tree`` can be converted (not a shader tree; read-only), or ''."""
    if tree.bl_idname != "ShaderNodeTree":
        kind = TREE_KINDS.get(tree.bl_idname, tree.bl_idname)
        return (f"it is a node of the {kind} tree '{tree.name}'; Cellular Noise is a shader node "
                "(Cycles OSL): replace_voronoi converts the Voronoi Texture nodes of shader trees "
                "only (materials, worlds, lights and shader node groups)")
    for datablock in (*_owners(tree), tree):
        what = f"{_kind(datablock)} '{datablock.name}'"
        if datablock.library is not None:
            return (f"the {what} is linked from the library '{_library_path(datablock)}' and "
                    "read-only here (a change would be lost when the file is saved); convert it in "
                    "that file, or convert a local copy (replace_voronoi(node, make_local=True), "
                    "or the operator's Make Local option)")
        if not datablock.is_editable:
            return f"the {what} is not editable here (a library override?); make it local first"
    return ""


def _kind(datablock) -> str:
    return "node group" if datablock.id_type == "NODETREE" else datablock.id_type.lower()


def _library_path(datablock) -> str:
    library = datablock.library
    return bpy.path.abspath(library.filepath, library=library.parent)


def linked_datablock(tree):
    """The material, world, light or group of ``tree`` that is linked from a library, or None."""
    return next((d for d in (*_owners(tree), tree) if d.library is not None), None)


def _in_local_copy(node, notes: list):
    """``node`` itself, or, when its tree belongs to data linked from a library, the same
    node in a local copy of that data (noted), which takes the linked data's name and
    its users in this file. (``ID.make_local`` leaves data that nothing uses yet, as
    ``bpy.data.libraries.load`` links it, linked.)"""
    tree = node.id_data
    linked = linked_datablock(tree) if tree.bl_idname == "ShaderNodeTree" else None
    if linked is None:
        return node
    library, kind, name = _library_path(linked), _kind(linked), node.name
    local = linked.copy()
    linked.user_remap(local)
    local.name = linked.name  # a local name may equal a linked one
    unused = local.users == 0
    if unused:
        local.use_fake_user = True  # saved although nothing uses it yet
    local_tree = local if local.id_type == "NODETREE" else local.node_tree
    notes.append(f"'{name}': converted in a local copy of the {kind} '{local.name}' (this file keeps "
                 f"it now{', with a fake user, as nothing here uses it' if unused else ''}; "
                 f"the library '{library}' is unchanged)")
    return local_tree.nodes[name]


# --- where the picture changes although every value carries over

# Blender's Voronoi finds F1 and F2 among the 3^d cells around the query's cell; where a
# nearer point lies farther out (Minkowski below 1 most, Manhattan, F2), ours, exact,
# differs. How often is estimated by ``blender_miss_share``; said from this share on
# (Euclidean F2 stays below it: about 1e-4 in 3D, 8.5e-5 in 2D, by tests/voronoi_truth.py).
REPORTED_SHARE = 1e-4
NTH = {"F1": 1, "F2": 2}
WINDOWS = {2: "3×3", 3: "3×3×3", 4: "3×3×3×3"}
# Estimate: queries per dimension (a 4D Minkowski 0.5 estimate takes ~0.5 s, cached), the
# seed (the same estimate every time), far cells per numpy step.
SHARE_QUERIES = {2: 40000, 3: 12000, 4: 4000}
SHARE_SEED = 2026
SHARE_CHUNK = 128


def _metric(differences, distance: str, exponent: float):
    """Distances of |difference| vectors (..., d), in the Voronoi metric ``distance``."""
    if distance == "MANHATTAN":
        return differences.sum(-1)
    if distance == "CHEBYCHEV":
        return differences.max(-1)
    if distance == "MINKOWSKI":
        return (differences ** exponent).sum(-1) ** (1.0 / exponent)
    return ((differences * differences).sum(-1)) ** 0.5


def _far_cells(dimensions: int, distance: str, exponent: float, reach: float):
    """Offsets of the cells outside the 3^d window whose least distance from any query in
    cell 0 (per axis the gap |offset| - 1, in the metric) is below ``reach``, with that
    bound, nearest first."""
    import numpy as np
    span = min(math.ceil(reach), 24) + 1
    gaps = np.array(list(itertools.product(range(span), repeat=dimensions)), np.float32)
    bounds = _metric(gaps, distance, exponent)
    offsets, offset_bounds = [], []
    for gap, bound in zip(gaps.astype(int), bounds):
        if bound < reach and gap.any():
            axes = [(-1, 0, 1) if g == 0 else (-g - 1, g + 1) for g in gap]
            for offset in itertools.product(*axes):
                offsets.append(offset)
                offset_bounds.append(bound)
    order = np.argsort(np.array(offset_bounds, np.float32), kind="stable")
    return (np.array(offsets, np.float32).reshape(-1, dimensions)[order],
            np.array(offset_bounds, np.float32)[order])


@functools.lru_cache(maxsize=64)
def blender_miss_share(dimensions: int, nth: int, distance: str, exponent: float = 1.0,
                       randomness: float = 1.0) -> float:
    """Estimated share of lookups (one octave) for which Blender's Voronoi, searching the
    3^d cells around the query's cell, gets F1 (``nth`` 1) or F2 (2) wrong: a nearer
    point lies farther out. ``distance`` is a Voronoi metric identifier, ``exponent``
    Minkowski's. Monte Carlo (fixed seed) over uniform points ``cell + randomness * U``,
    made exact by visiting the far cells nearest first until none can hold a nearer one.
    tests/test_replace_voronoi_reports.py checks it against a brute force on Blender's
    own points (tests/voronoi_truth.py)."""
    import numpy as np
    rng = np.random.default_rng(SHARE_SEED)
    spread = np.float32(min(max(randomness, 0.0), 1.0))

    def distances(cells, queries):
        points = cells[None] + spread * rng.random((len(queries), len(cells), dimensions), np.float32)
        return _metric(np.abs(points - queries[:, None]), distance, exponent)

    def nearest(candidates):
        return np.sort(np.partition(candidates, nth - 1, axis=1)[:, :nth], axis=1)

    queries = rng.random((SHARE_QUERIES[dimensions], dimensions), np.float32)
    window = np.array(list(itertools.product((-1, 0, 1), repeat=dimensions)), np.float32)
    found = nearest(distances(window, queries))
    blender = found[:, -1].copy()
    cells, bounds = _far_cells(dimensions, distance, exponent, float(blender.max()))
    pending = np.arange(len(queries))
    for start in range(0, len(cells), SHARE_CHUNK):
        pending = pending[found[pending, -1] > bounds[start]]
        if not len(pending):
            break
        near = distances(cells[start:start + SHARE_CHUNK], queries[pending])
        found[pending] = nearest(np.concatenate([found[pending], near], axis=1))
    return float(np.mean(found[:, -1] < blender * np.float32(1.0 - 1e-6)))


def _percent(share: float) -> str:
    return f"{100.0 * share:.2g}%"


def _input(node, name):
    """(value, linked) of one of the Voronoi node's inputs."""
    socket = find_socket(node.inputs, name)
    return socket.default_value, socket.is_linked


def _octaves(node):
    """How many octaves Blender's node evaluates (Blender's rule), None when Detail is linked."""
    detail, detail_linked = _input(node, "Detail")
    roughness, roughness_linked = _input(node, "Roughness")
    lacunarity, lacunarity_linked = _input(node, "Lacunarity")
    if detail_linked or not math.isfinite(detail):
        return None
    detail = min(max(detail, 0.0), 15.0)
    if detail == 0.0 or (not roughness_linked and roughness <= 0.0) or (
            not lacunarity_linked and lacunarity == 1.0):  # Lacunarity 1: every octave the same
        return 1
    return math.ceil(detail) + 1


def _miss_note(node) -> str:
    """Where Blender's 3^d search is not exact for the node's settings, and so the
    converted node, which is, renders differently: how often, or ''."""
    dimensions, nth, distance = int(node.voronoi_dimensions[0]), NTH.get(node.feature), node.distance
    if dimensions == 1 or nth is None:
        return ""
    exponent, exponent_linked = _input(node, "Exponent")
    randomness, randomness_linked = _input(node, "Randomness")
    assumed = []
    if distance != "MINKOWSKI":
        exponent = 1.0
    elif exponent_linked:
        exponent = EXPONENT_RANGE[0]
        assumed.append(f"Exponent as {exponent:g}")
    elif not EXPONENT_RANGE[0] <= exponent <= EXPONENT_RANGE[1]:
        return ""  # clamped: the picture changes everywhere, which its own note says
    if randomness_linked:
        randomness = 1.0
        assumed.append("Randomness as 1")
    elif not math.isfinite(randomness):
        return ""
    randomness = min(max(randomness, 0.0), 1.0)
    share = blender_miss_share(dimensions, nth, distance, float(exponent), float(randomness))
    octaves = _octaves(node)
    total = share if octaves in (None, 1) else 1.0 - (1.0 - share) ** octaves
    if total < REPORTED_SHARE:
        return ""
    label = DISTANCE.choice(distance).label + (f", Exponent {exponent:g}" if distance == "MINKOWSKI" else "")
    settings = f"{dimensions}D {node.feature}, {label}, Randomness {randomness:g}"
    if octaves is None:
        where = (f"in about {_percent(share)} of the lookups of each octave (Detail is linked: "
                 "the more octaves, the more such points)")
    elif octaves == 1:
        where = f"at about {_percent(share)} of shading points"
    else:
        where = (f"in about {_percent(share)} of the lookups of each octave, so at about "
                 f"{_percent(total)} of shading points over its {octaves} octaves")
    if assumed:
        where += f" (taking the linked {' and the linked '.join(assumed)})"
    return (f"Blender's Voronoi searches only the {WINDOWS[dimensions]} cells around each point, which "
            f"with these settings ({settings}) misses a nearer point {where}; Cellular Noise finds "
            "the exact one, so the picture changes there")


# How much longer Cellular Noise renders than Blender's Voronoi where its exact search
# computes more cells than Blender's 3^d window: measured by `make bench`'s harness (bpy
# 5.3, Cycles CPU OSL, 512^2, 4 spp, net CPU time, least of 5 rounds side by side in one
# process; this host's readings drift by +-50 %). Minkowski at Exponent 0.5 (both nodes
# take a square root there), on d6969c4: 2D F1 1.8x, F2 2.0x; 3D F1 2.1x, F2 2.6x; 4D
# F1 3.1x, F2 4.1x; Smooth F1 1.1x, 0.75x, 0.65x (nothing to say). On 33e075c, just above
# 0.5, where both take pow: 3D F1 1.1x at 0.55, 0.7x at 0.75; Manhattan (and Minkowski
# 1): 2D F1 1.9x, F2 1.6x; 3D F1 2.1x, F2 2.2x; 4D F1 2.4x, F2 3.8x; Smooth F1 in 3D 0.9x.
# Minkowski 1.5: faster than Blender's (0.4x).
SLOWER_AT_HALF = {2: "about 2×", 3: "about 2-2.5×", 4: "about 3-4×"}
SLOWER_MANHATTAN = {2: "about 2×", 3: "about 2×", 4: "about 2.5-4×"}


def _slowdown(dimensions: int, feature: str, distance: str, exponent: float, exponent_linked: bool) -> str:
    if feature == "SMOOTH_F1":  # about as fast as Blender's, or faster
        return ""
    if distance == "MANHATTAN" or (distance == "MINKOWSKI" and exponent == 1.0 and not exponent_linked):
        return SLOWER_MANHATTAN[dimensions]
    if distance != "MINKOWSKI":
        return ""
    at_half = SLOWER_AT_HALF[dimensions]
    if exponent_linked:
        return f"up to {at_half}"
    return at_half if exponent <= EXPONENT_RANGE[0] else ""


def _speed_note(node) -> str:
    """That the converted node renders much slower than Blender's, and about how much, or ''."""
    settings = dict(dimensions=node.voronoi_dimensions, feature=node.feature)
    if not is_shown(DISTANCE.shown_when, settings):  # the metric is not used
        return ""
    exponent, exponent_linked = _input(node, "Exponent")
    dimensions = int(node.voronoi_dimensions[0])
    factor = _slowdown(dimensions, node.feature, node.distance, exponent, exponent_linked)
    if not factor:
        return ""
    label, measured = DISTANCE.choice(node.distance).label, "measured on the CPU in Blender 5.3"
    if node.distance == "MINKOWSKI" and exponent_linked:
        label, measured = f"{label} with a linked Exponent", f"at Exponent 0.5; {measured}"
    elif node.distance == "MINKOWSKI":
        label += f" at Exponent {max(exponent, EXPONENT_RANGE[0]):g}"
    return (f"Cellular Noise renders {dimensions}D {label} {factor} slower than Blender's Voronoi "
            f"({measured}): its search is exact, also beyond Blender's "
            f"{WINDOWS[dimensions]} window")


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


def _owners(tree) -> list:
    """The materials, worlds and lights whose node tree ``tree`` is (none for a group)."""
    return [owner for collection in (bpy.data.materials, bpy.data.worlds, bpy.data.lights)
            for owner in collection if owner.node_tree == tree]


def _retarget_readers(tree, anim, paths):
    """Drivers of the tree that read the old node's inputs, through the tree itself or
    the material (world, light) it belongs to, read the new node's."""
    owners = {tree: "", **{owner: "node_tree." for owner in _owners(tree)}}
    for driver_curve in anim.drivers:
        for variable in driver_curve.driver.variables:
            for target in variable.targets:
                prefix = owners.get(target.id)
                if prefix is None or not target.data_path.startswith(prefix):
                    continue
                path = target.data_path[len(prefix):]
                if path in paths:
                    target.data_path = prefix + paths[path]

