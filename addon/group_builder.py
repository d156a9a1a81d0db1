# SPDX-License-Identifier: GPL-3.0-or-later
"""Building the Cellular Noise group tree: its interface, Menu Switches and internals.

Inside: Group Input -> (Menu Switches on 5.x) -> one Script node per shader variant
(addon/shader_variants.py), each running its shipped source from a Text of the file ->
Math and Mix nodes that pick the variant the instance's settings need -> Group Output. The
main Script node runs the full shader; it alone feeds the outputs when its Text was edited
(or a development shader is in use). The Vector goes through a small helper Script node
that picks Generated coordinates when nothing is linked (docs/design.md#generated-coordinates).
"""
from __future__ import annotations

import contextlib
import os
import sys

import bpy
from bpy.app.handlers import persistent

from . import density_image, fallback, shader_source, shader_variants
from .fallback import equals, math, mix
from .node_settings import get_settings, new_node_choice, set_settings
from .osl_compiler import ShaderCompileError, compile_script_node, pragma_once_problem
from .recognise import (ADVANCED_PANEL, COORDINATES_NODE_NAME, COORDINATES_TEXT_NAME, ERROR_KEY,
                        RUNS_OSL_NODE_NAME,
                        SCRIPT_NODE_NAME, TEXT_HASH_KEY, TEXT_NAME, TREE_NAME, VERSION_KEY,
                        coordinates_node, find_socket, has_menu_sockets, interface_socket,
                        is_cellular_tree, iter_cellular_nodes, iter_user_trees, script_node,
                        tree_version, variant_nodes)
from .vocabulary import DETAIL, DIMENSIONS, FEATURE, MENU_SETTINGS, OUTPUTS, VALUE_INPUTS

# The helper shader's source, shipped next to this file; its Text in the file is named
# COORDINATES_TEXT_NAME, as the file itself.
COORDINATES_SOURCE = shader_source.PACKAGE_ROOT / "addon" / COORDINATES_TEXT_NAME


def _new_interface_socket(tree, name, in_out, socket_type, parent=None):
    kwargs = {"parent": parent} if parent is not None else {}
    return tree.interface.new_socket(name, in_out=in_out, socket_type=socket_type, **kwargs)


def ensure_interface(tree):
    """Add missing group sockets; existing ones stay, so links on the nodes survive."""
    existing = {(item.in_out, item.name) for item in tree.interface.items_tree if item.item_type == "SOCKET"}
    menu_type = "NodeSocketMenu" if has_menu_sockets() else "NodeSocketInt"

    def add(name, socket_type, description, default=None, lo=None, hi=None, subtype="NONE",
            hide_value=False, parent=None):
        if ("INPUT", name) in existing:
            return
        socket = _new_interface_socket(tree, name, "INPUT", socket_type, parent)
        socket.description = description
        if lo is not None:
            socket.min_value, socket.max_value = lo, hi
        if default is not None:
            socket.default_value = bool(default) if socket_type == "NodeSocketBool" else default
        if subtype != "NONE" and hasattr(socket, "subtype"):
            socket.subtype = subtype
        socket.hide_value = hide_value

    def add_menu(setting, parent=None):
        description = _int_menu_description(setting)
        if menu_type == "NodeSocketMenu":  # items and default come from its Menu Switch
            add(setting.socket, menu_type, setting.description, parent=parent)
        else:  # 4.5: an Int socket whose tooltip lists the codes the sidebar dropdown writes.
            add(setting.socket, menu_type, description, setting.default_code,
                setting.min_code, setting.max_code, parent=parent)
        socket = interface_socket(tree, setting.socket)
        # An Int socket of an older group (or of a 4.5 file in 5.x): its codes grow.
        if socket.socket_type == "NodeSocketInt":
            if (socket.min_value, socket.max_value) != (setting.min_code, setting.max_code):
                socket.min_value, socket.max_value = setting.min_code, setting.max_code
            if socket.description != description:
                socket.description = description

    for output in OUTPUTS:
        if ("OUTPUT", output.socket) not in existing:
            socket = _new_interface_socket(tree, output.socket, "OUTPUT", output.socket_type)
            socket.description = output.description
    for setting in MENU_SETTINGS:
        if not setting.advanced:
            add_menu(setting)
    for value in VALUE_INPUTS:
        add(value.socket, value.socket_type, value.description, value.default,
            value.min_value, value.max_value, value.subtype, value.hide_value)
    panel = next((item for item in tree.interface.items_tree
                  if item.item_type == "PANEL" and item.name == ADVANCED_PANEL), None)
    if panel is None:
        panel = tree.interface.new_panel(ADVANCED_PANEL, default_closed=True)
    for setting in MENU_SETTINGS:
        if setting.advanced:
            add_menu(setting, parent=panel)


def _int_menu_description(setting) -> str:
    codes = "; ".join(f"{c.code} = {c.label}" for c in setting.choices)
    return f"{setting.description} ({codes})"


def out_of_date(tree) -> str:
    """Why a group's interface or menus lag behind the vocabulary (a group built before
    a setting, socket or choice was added), or ''."""
    missing = [name for in_out, name in _vocabulary_sockets()
               if interface_socket(tree, name, in_out) is None]
    if missing:
        return "it lacked the socket(s) " + ", ".join(missing)
    for setting in MENU_SETTINGS:
        labels = [c.label for c in setting.choices]
        switch = next((n for n in tree.nodes if n.bl_idname == "GeometryNodeMenuSwitch"
                       and n.label == setting.socket), None)
        socket = interface_socket(tree, setting.socket)
        if switch is not None and [item.name for item in switch.enum_items] != labels:
            return f"its {setting.socket} menu lacked choices"
        if socket.socket_type == "NodeSocketInt" and socket.max_value != setting.max_code:
            return f"its {setting.socket} codes lacked choices"
    if uses_variants(tree) and len(variant_nodes(tree)) != len(shader_variants.GROUP_VARIANTS):
        return "it lacked the shader variants"
    return ""


def uses_variants(tree) -> bool:
    """Whether the group runs the shipped shader variants: its main Text is the shipped
    shader, unedited (an edited Text, or a development shader, runs alone)."""
    script = script_node(tree)
    if os.environ.get(shader_source.SHADER_ENV) or script is None or script.script is None:
        return False
    return shader_source.text_hash(script.script.as_string()) == shader_source.shipped_hash()


def _vocabulary_sockets():
    yield from (("OUTPUT", output.socket) for output in OUTPUTS)
    yield from (("INPUT", setting.socket) for setting in MENU_SETTINGS)
    yield from (("INPUT", value.socket) for value in VALUE_INPUTS)


def _menu_switches(tree, group_in) -> dict:
    """Per OSL parameter, the socket that feeds it: a Menu Switch from the group's Menu
    input (5.x), or the group's Int input itself (4.5)."""
    sources = {}
    for row, setting in enumerate(MENU_SETTINGS):
        source = find_socket(group_in.outputs, setting.socket)
        if source.type == "MENU":
            switch = tree.nodes.new("GeometryNodeMenuSwitch")
            switch.data_type = "INT"
            switch.label = setting.socket
            switch.location = (-350, 300 - 160 * row)
            switch.enum_items.clear()
            for index, choice in enumerate(setting.choices):
                item = switch.enum_items.new(choice.label)
                item.description = choice.description
                switch.inputs[index + 1].default_value = choice.code
            tree.links.new(source, switch.inputs[0])
            source = switch.outputs[0]
        sources[setting.parameter] = source
    return sources


def build_internals(tree) -> tuple[bool, str]:
    """(Re)create the nodes inside the group around its Text; returns the compile result.

    Callers keep instance settings with ``_keep_settings`` because Menu Switch items
    get new identifiers when rebuilt.
    """
    # The Script node stays: assigning its Text (or mode) makes Cycles compile at once,
    # outside our error capture, and a '#pragma once' text would crash Blender there.
    script = script_node(tree)
    coordinates, runs_osl_node = coordinates_node(tree), tree.nodes.get(RUNS_OSL_NODE_NAME)
    for node in [n for n in tree.nodes if n not in (script, coordinates, runs_osl_node)]:
        tree.nodes.remove(node)
    if script is None:
        script = tree.nodes.new("ShaderNodeScript")
    coordinates, coordinates_ok, coordinates_error = _coordinates_node(
        tree, coordinates, COORDINATES_NODE_NAME, (-350, -450))
    runs_osl_node, runs_ok, runs_error = _coordinates_node(tree, runs_osl_node, RUNS_OSL_NODE_NAME,
                                                           (-350, -750))
    generated = tree.nodes.new("ShaderNodeTexCoord")
    generated.location = (-700, -450)
    group_in = tree.nodes.new("NodeGroupInput")
    group_in.location = (-700, 0)
    group_out = tree.nodes.new("NodeGroupOutput")
    group_out.location = (1600, 0)
    script.name = script.label = SCRIPT_NODE_NAME
    script.width = 220
    # Menu Switches first: they give the group's Menu sockets their items, which the
    # instances' settings need even while the shader does not compile.
    setting_sources = _menu_switches(tree, group_in)
    ok, message = compile_script_node(script)
    if ok and not (coordinates_ok and runs_ok):
        ok, message = False, coordinates_error or runs_error
    tree[ERROR_KEY] = message
    variants = []
    if ok and uses_variants(tree):
        variants, ok, message = _variant_scripts(tree)
        tree[ERROR_KEY] = message
    if ok:
        # The Vector goes through the coordinates node, which falls back to Generated.
        tree.links.new(find_socket(group_in.outputs, "Vector"), coordinates.inputs["Vector"])
        tree.links.new(generated.outputs["Generated"], coordinates.inputs["Generated"])
        for node in [script] + [node for _variant, node in variants]:
            _link_inputs(tree, node, group_in, coordinates, setting_sources)
        if variants:
            outputs = _chosen_outputs(tree, variants, group_in, setting_sources)
        else:
            outputs = {output.parameter: script.outputs[output.parameter] for output in OUTPUTS}
        # Blender's Voronoi wherever OSL does not run (addon/fallback.py)
        inputs = {value.socket: find_socket(group_in.outputs, value.socket) for value in VALUE_INPUTS}
        # From a node whose every output is a constant: OSL puts the 1 into the Mix
        # Factors and folds them. Taken from the coordinates node, whose Coordinates vary,
        # it stayed a link (84 instructions a query more for a used output: docs/design.md).
        runs_osl = runs_osl_node.outputs["RunsOSL"]
        instead = fallback.build(tree, inputs, generated.outputs["Generated"], setting_sources,
                                 runs_osl, tree.get(VERSION_KEY, ""))
        for row, output in enumerate(OUTPUTS):
            chosen = mix(tree, output.osl_type, runs_osl, instead[output.parameter],
                         outputs[output.parameter], (1400, 600 - 200 * row))
            tree.links.new(chosen, find_socket(group_out.inputs, output.socket))
        for node in _instances(tree):
            _set_unlinked_vector(node)
    for setting in MENU_SETTINGS:  # what a node added as a plain group takes
        socket, choice = interface_socket(tree, setting.socket), setting.choice(new_node_choice(setting))
        wanted = choice.label if socket.socket_type == "NodeSocketMenu" else choice.code
        if socket.default_value != wanted:
            socket.default_value = wanted
    interface_socket(tree, "Vector").default_value = fallback.UNLINKED_VECTOR  # new instances
    density_image.apply(tree)  # the new Script nodes read the tree's density image
    return ok, message


def _set_unlinked_vector(node):
    """An instance's Vector holds fallback.UNLINKED_VECTOR, which the fallback reads as
    'nothing linked' (its value is hidden, so no one set another on purpose)."""
    socket = find_socket(node.inputs, "Vector")
    if socket is not None and tuple(socket.default_value) != fallback.UNLINKED_VECTOR:
        socket.default_value = fallback.UNLINKED_VECTOR


def _link_inputs(tree, script, group_in, coordinates, setting_sources):
    for value in VALUE_INPUTS:
        if value.socket != "Vector":
            tree.links.new(find_socket(group_in.outputs, value.socket), script.inputs[value.parameter])
    tree.links.new(coordinates.outputs["Coordinates"], script.inputs["Vector"])
    for script_input, source in setting_sources.items():
        tree.links.new(source, script.inputs[script_input])


def _variant_scripts(tree):
    """A Script node per group variant, its Text the shipped source; ([(variant, node)],
    ok, message)."""
    made = []
    for row, variant in enumerate(shader_variants.GROUP_VARIANTS):
        source = shader_source.variant_text(variant)
        text = bpy.data.texts.get(variant.file) or bpy.data.texts.new(variant.file)
        if text.as_string().rstrip() != source.rstrip():
            text.from_string(source)
        node = tree.nodes.new("ShaderNodeScript")
        node.name = node.label = variant.label
        node.location = (0, 900 - 260 * row)
        node.width = 220
        node.mode = "INTERNAL"
        node.script = text
        ok, message = compile_script_node(node)
        if not ok:
            return [], False, f"{variant.file}: {message}"
        made.append((variant, node))
    return made, True, ""


def _kind(variant) -> str:
    return "uniform" if variant.uniform else ("core" if variant.core else "full")


def _takes_uniform(tree, setting_sources, location):
    """shader_variants.takes_uniform as nodes: 1 where every menu's code is one it allows."""
    x, y = location
    result = None
    for row, (menu, allowed) in enumerate(shader_variants.UNIFORM_CHOICES):
        any_of = None
        for k, identifier in enumerate(allowed):
            equal = equals(tree, setting_sources[menu.parameter], menu.code(identifier),
                            (x + 180 * k, y - 180 * row))
            any_of = equal if any_of is None else math(tree, "MAXIMUM", any_of, equal,
                                                             (x + 180 * k + 90, y - 180 * row))
        result = any_of if result is None else math(tree, "MULTIPLY", result, any_of,
                                                          (x + 720, y - 180 * row))
    return result


def _chosen_outputs(tree, variants, group_in, setting_sources) -> dict:
    """Per output, the socket of the variant the settings need (shader_variants.variant_for
    as nodes): a dimension's core variant unless a feature beyond F2-F1 or Detail > 0 asks
    for its full one, and its uniform one where takes_uniform; 3D when Dimensions names no
    dimension, as the shader does."""
    dims = setting_sources[DIMENSIONS.parameter]
    feature = setting_sources[FEATURE.parameter]
    extra_codes = shader_variants.EXTRA_FEATURE_CODES
    assert list(extra_codes) == list(range(min(extra_codes), max(extra_codes) + 1))
    x = 500
    extra_feature = math(tree, "MULTIPLY",
                         math(tree, "GREATER_THAN", feature, min(extra_codes) - 0.5, (x, -700)),
                         math(tree, "LESS_THAN", feature, max(extra_codes) + 0.5, (x, -880)),
                         (x + 180, -760))
    detail = math(tree, "GREATER_THAN", find_socket(group_in.outputs, DETAIL.socket), 0.0, (x, -1060))
    extras = math(tree, "MAXIMUM", extra_feature, detail, (x + 360, -880))
    by_key = {(v.dimensions[0], _kind(v)): node for v, node in variants}
    default = DIMENSIONS.default_code  # also what a code naming no dimension means
    others = sorted({d for d, _kind_ in by_key} - {default})
    is_dimension = {d: equals(tree, dims, d, (x, -1240 - 180 * k)) for k, d in enumerate(others)}
    uniform = _takes_uniform(tree, setting_sources, (x, -2000))
    chosen = {}
    for row, output in enumerate(OUTPUTS):
        y = 900 - 220 * row

        def variant_output(d, kind):
            return by_key[(d, kind)].outputs[output.parameter]

        def core_or_uniform(d):
            if (d, "uniform") not in by_key:
                return variant_output(d, "core")
            return mix(tree, output.osl_type, uniform, variant_output(d, "core"),
                             variant_output(d, "uniform"), (x + 400, y - 40 * d))

        per_dimension = {
            d: mix(tree, output.osl_type, extras, core_or_uniform(d), variant_output(d, "full"),
                         (x + 600, y - 40 * d))
            for d in [default] + others}
        result = per_dimension[default]
        for k, d in enumerate(others):
            result = mix(tree, output.osl_type, is_dimension[d], result, per_dimension[d],
                               (x + 800 + 200 * k, y))
        chosen[output.parameter] = result
    return chosen


def _coordinates_node(tree, node, name: str, location):
    """A helper Script node of the shipped coordinates Text (``name``: the one choosing
    Vector or Generated, or the one whose RunsOSL feeds the fallback's Mix nodes)."""
    source = COORDINATES_SOURCE.read_text(encoding="utf-8")
    text = node.script if node is not None else None
    if text is None:
        text = bpy.data.texts.get(COORDINATES_TEXT_NAME) or bpy.data.texts.new(COORDINATES_TEXT_NAME)
    if text.as_string().rstrip() != source.rstrip():
        text.from_string(source)
    if node is None:
        node = tree.nodes.new("ShaderNodeScript")
        node.name = node.label = name
        node.location = location
        node.mode = "INTERNAL"
    if node.script != text:
        node.script = text
    ok, message = compile_script_node(node)
    return node, ok, message


def _instances(tree):
    return [node for node in iter_cellular_nodes() if node.node_tree == tree]


@contextlib.contextmanager
def _keep_settings(tree):
    kept = [(node, get_settings(node)) for node in _instances(tree)]
    try:
        yield
    finally:
        for node, settings in kept:
            set_settings(node, **settings)


def _stamp(tree, source_text: str):
    tree[VERSION_KEY] = shader_source.version_string(shader_source.addon_version())
    tree[TEXT_HASH_KEY] = shader_source.text_hash(source_text)


def _shipped_text_into(tree) -> str:
    """Write the shipped shader into the tree's Text (made anew if it was deleted)."""
    source = shader_source.shader_text()
    if problem := pragma_once_problem(str(shader_source.shader_path()), source):
        raise ShaderCompileError(problem)
    script = script_node(tree)
    if script is None:
        script = tree.nodes.new("ShaderNodeScript")
    text = script.script
    if text is None:
        text = bpy.data.texts.new(TEXT_NAME)
    text.from_string(source)  # before the assignment below, which compiles it
    if script.script != text or script.mode != "INTERNAL":
        script.script = None
        script.mode = "INTERNAL"
        script.script = text
    return source


def new_tree():
    """A new Cellular Noise group tree built from the shipped shader."""
    tree = bpy.data.node_groups.new(TREE_NAME, "ShaderNodeTree")
    source = _shipped_text_into(tree)
    _stamp(tree, source)
    ensure_interface(tree)
    build_internals(tree)
    return tree


def refresh_tree(tree) -> tuple[bool, str]:
    """Regenerate the embedded Text from the shipped shader and re-link (upgrade, repair).

    Keeps every instance's settings and the links around it.
    """
    with _keep_settings(tree):
        source = _shipped_text_into(tree)
        _stamp(tree, source)
        ensure_interface(tree)
        result = build_internals(tree)
    return result


def recompile_tree(tree) -> tuple[bool, str]:
    """Compile the tree's Text as it is now (e.g. after a user edit) and re-link."""
    with _keep_settings(tree):
        result = build_internals(tree)
    return result


def reusable_tree():
    """A group of this file built from the current shipped shader, unedited and compiled.

    A group built from another shader keeps its look: new nodes get a new group. Copies
    of a group that an append brought along are folded into it first (``merge_copies``).
    """
    merge_copies()
    current, shipped = shader_source.addon_version(), shader_source.shipped_hash()
    for tree in bpy.data.node_groups:
        script = script_node(tree) if is_cellular_tree(tree) else None
        if script is None or script.script is None or tree.get(ERROR_KEY) or tree_version(tree) != current:
            continue
        if density_image.typed_path(tree):  # its nodes' density image is not a new node's
            continue
        if tree.get(TEXT_HASH_KEY) == shipped == shader_source.text_hash(script.script.as_string()):
            return tree
    return None


# --- one group per file: the copies an append brings along go

def _script_texts(tree) -> set:
    return {node.script for node in tree.nodes if node.bl_idname == "ShaderNodeScript" and node.script}


def _signature(tree):
    """What makes two Cellular Noise groups interchangeable: the version and shader they
    were built from, their interface, inside and the source of each Script node's Text;
    None for a group with a missing or external Text (never merged)."""
    texts = []
    for node in tree.nodes:
        if node.bl_idname == "ShaderNodeScript":
            if node.mode != "INTERNAL" or node.script is None:
                return None
            texts.append((node.name, shader_source.text_hash(node.script.as_string())))
    interface = tuple((item.item_type, item.name, getattr(item, "in_out", ""),
                       getattr(item, "socket_type", ""), getattr(item, "identifier", ""))
                      for item in tree.interface.items_tree)
    return (tree.get(VERSION_KEY), tree.get(TEXT_HASH_KEY), bool(tree.get(ERROR_KEY)), interface,
            len(tree.nodes), len(tree.links), tuple(sorted(texts)), density_image.typed_path(tree))


def merge_copies(candidates=None) -> list[str]:
    """Fold each Cellular Noise group that is a copy of another group of the file into
    that one; return what was done.

    A copy has the same ``_signature`` and Texts of its own with the same source: what
    appending a converted material into a file that has the node brings along ('Cellular
    Noise.001' and all its Texts again, 'cellular_noise.osl.001', ...). Its nodes then use
    the other group, with their settings, values and links, and the copy and its Texts
    are removed. A group sharing its Texts (a duplicate made on purpose) stays, as do
    linked groups. ``candidates``: the groups that may go (default: any but the first by
    name of its kind); the others are kept first.
    """
    local = [tree for tree in bpy.data.node_groups if is_cellular_tree(tree) and tree.library is None]
    may_go = set(local) if candidates is None else set(candidates)
    originals, done = {}, []
    for tree in sorted(local, key=lambda t: (t in may_go, t.name)):
        signature = _signature(tree)
        original = originals.get(signature)
        if signature is None or original is None or tree not in may_go or (
                _script_texts(tree) & _script_texts(original)):
            originals.setdefault(signature, tree)
            continue
        done.append(_fold(tree, original))
    return done


def _fold(copy, original) -> str:
    name, texts = copy.name, _script_texts(copy)
    instances = [(node, get_settings(node)) for node in _instances(copy)]
    copy.user_remap(original)
    for node, settings in instances:  # Menu items may differ in identifier: set by label
        set_settings(node, **settings)
    bpy.data.node_groups.remove(copy)
    _remove_unused_fallback_parts()
    trees = [*iter_user_trees(), *(tree for tree in bpy.data.node_groups if is_cellular_tree(tree))]
    in_use = set().union(*(_script_texts(tree) for tree in trees))
    removed = sorted(text.name for text in texts - in_use)
    for text_name in removed:
        bpy.data.texts.remove(bpy.data.texts[text_name])
    return (f"'{name}' was a copy of '{original.name}' (same version and shader): its "
            f"{len(instances)} node(s) use '{original.name}' now; removed it and its {len(removed)} Texts")


def _remove_unused_fallback_parts():
    """The fallback's inner groups that no group uses any more (a folded copy's)."""
    while unused := [tree for tree in bpy.data.node_groups
                     if tree.get(fallback.PART_KEY) and tree.users == 0 and tree.library is None]:
        for tree in unused:
            bpy.data.node_groups.remove(tree)


@persistent
def on_blend_import_post(context, *_args):
    """After an append or link: the Cellular Noise groups it appended that copy one of the
    file are folded into that one (``merge_copies``), so the file keeps one group and one
    set of shader Texts."""
    appended = [item.id for item in context.import_items
                if item.id_type == "NODETREE" and item.id is not None and item.id.library is None]
    if not any(is_cellular_tree(tree) for tree in appended):
        return
    for message in merge_copies(appended):
        print(f"Cellular Noise: {message}", file=sys.stderr, flush=True)
