# SPDX-License-Identifier: GPL-3.0-or-later
"""The Cellular Noise node: a plain ShaderNodeGroup around an internal OSL Script node.

Why a plain group (see shared/NOTES.md): a node class registered by an add-on loads as
an undefined node where the add-on is missing, while a group holding a Script node in
INTERNAL mode (OSL in a Text datablock of the file) renders the same anywhere. All
settings are inputs of the group node, so they travel with the file as well.

The group tree carries three custom properties: the add-on version that built it, the
hash of the shader text it was built from (to tell user edits), and the last compile
error (shown by the UI).
"""
from __future__ import annotations

import contextlib
import glob
import os
import re
import sys
import tempfile
from functools import lru_cache

import bpy

from . import shader_source
from .vocabulary import MENU_BY_KEYWORD, MENU_SETTINGS, OUTPUTS, VALUE_INPUTS

NODE_LABEL = "Cellular Noise"
TREE_NAME = "Cellular Noise"
TEXT_NAME = "cellular_noise.osl"
SCRIPT_NODE_NAME = "Cellular Noise OSL"
COORDINATES_NODE_NAME = "Cellular Noise Coordinates"
COORDINATES_TEXT_NAME = "cellular_noise_coordinates.osl"
ADVANCED_PANEL = "Advanced"
VERSION_KEY = "cellular_noise_version"
TEXT_HASH_KEY = "cellular_noise_text_hash"
ERROR_KEY = "cellular_noise_compile_error"


class ShaderCompileError(RuntimeError):
    """The embedded OSL did not compile; ``message`` holds the compiler's errors."""

    def __init__(self, message: str, node=None):
        super().__init__(message)
        self.message = message
        self.node = node


# --- recognising our trees and nodes -------------------------------------------------

def is_cellular_tree(tree) -> bool:
    return tree is not None and tree.bl_idname == "ShaderNodeTree" and VERSION_KEY in tree


def is_cellular_node(node) -> bool:
    return node is not None and node.bl_idname == "ShaderNodeGroup" and is_cellular_tree(node.node_tree)


def tree_version(tree) -> tuple[int, ...]:
    return shader_source.parse_version(tree.get(VERSION_KEY, "0"))


def script_node(tree):
    """The group's main Script node (the one running the shipped shader)."""
    return next((n for n in tree.nodes if n.bl_idname == "ShaderNodeScript"
                 and n.name != COORDINATES_NODE_NAME), None)


def iter_user_trees():
    """Every shader node tree that may hold Cellular Noise nodes (not our own trees)."""
    for collection in (bpy.data.materials, bpy.data.worlds, bpy.data.lights):
        for datablock in collection:
            tree = getattr(datablock, "node_tree", None)
            if tree is not None:
                yield tree
    for tree in bpy.data.node_groups:
        if tree.bl_idname == "ShaderNodeTree" and not is_cellular_tree(tree):
            yield tree


def iter_cellular_nodes(trees=None):
    for tree in (iter_user_trees() if trees is None else trees):
        for node in tree.nodes:
            if is_cellular_node(node):
                yield node


@lru_cache(maxsize=1)
def has_menu_sockets() -> bool:
    """Whether shader groups take Menu sockets (Blender 5) or only Int ones (4.5)."""
    probe = bpy.data.node_groups.new(".cellular_noise_probe", "ShaderNodeTree")
    try:
        probe.interface.new_socket("probe", in_out="INPUT", socket_type="NodeSocketMenu")
        return True
    except (TypeError, RuntimeError):
        return False
    finally:
        bpy.data.node_groups.remove(probe)


def _find(sockets, name):
    # Iterate rather than index: names repeat across kinds and lookups by name skip
    # some sockets in 5.x.
    return next((s for s in sockets if s.name == name), None)


# --- compiling the embedded OSL ------------------------------------------------------

def _ensure_oslquery():
    """Cycles needs ``oslquery``; bpy as a Python module does not put it on sys.path."""
    try:
        import oslquery  # noqa: F401
    except ImportError:
        bundled = glob.glob(os.path.join(os.path.dirname(bpy.__file__), "[0-9]*.[0-9]*", "python",
                                         "lib", "python3*", "site-packages"))
        sys.path.extend(d for d in bundled if d not in sys.path)


def _flush_c_stdio():
    try:
        import ctypes
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):
        pass  # not on this platform: Python-level flushing is all we can do


@contextlib.contextmanager
def _captured_fds(result: list):
    """Capture what C code prints to stdout/stderr (the OSL compiler's errors)."""
    with tempfile.TemporaryFile() as sink:
        sys.stdout.flush(), sys.stderr.flush(), _flush_c_stdio()
        saved = os.dup(1), os.dup(2)
        os.dup2(sink.fileno(), 1), os.dup2(sink.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush(), sys.stderr.flush(), _flush_c_stdio()
            os.dup2(saved[0], 1), os.dup2(saved[1], 2)
            os.close(saved[0]), os.close(saved[1])
            sink.seek(0)
            result.append(sink.read().decode("utf-8", "replace"))


def compile_script_node(node) -> tuple[bool, str]:
    """Compile a Script node's Text with Cycles; return (ok, message for the user)."""
    text = node.script
    if text is None:
        return False, "The node has no shader text"
    if shader_source.PRAGMA_ONCE.search(text.as_string()):
        # Cycles' OSL compiler crashes Blender on this line in a main source file.
        return False, f"'{text.name}' contains '#pragma once', which crashes Cycles' OSL compiler; remove it"
    _ensure_oslquery()
    import cycles.osl
    reports, printed = [], []
    with _captured_fds(printed):
        ok = cycles.osl.update_script_node(node, lambda kind, msg: reports.append((set(kind), msg)))
    if printed[0]:
        sys.stderr.write(printed[0])  # keep the console log Blender users expect
    if ok:
        return True, ""
    errors = [line.strip() for line in printed[0].splitlines() if "error" in line.lower()]
    # The compiler names a temporary copy; name the Text the user can open instead.
    errors = [re.sub(r"^ERROR:\s*", "", re.sub(r"\S+\.osl:", f"{text.name}:", line)) for line in errors]
    errors += [msg for kind, msg in reports if "ERROR" in kind and "see console" not in msg]
    return False, "; ".join(errors) or "OSL compilation failed"


# --- building the group tree ---------------------------------------------------------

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
            socket.default_value = default
        if subtype != "NONE" and hasattr(socket, "subtype"):
            socket.subtype = subtype
        socket.hide_value = hide_value

    def add_menu(setting, parent=None):
        if menu_type == "NodeSocketMenu":  # items and default come from its Menu Switch
            add(setting.socket, menu_type, setting.description, parent=parent)
            return
        # 4.5: an Int socket whose tooltip lists the codes the sidebar dropdown writes.
        codes = "; ".join(f"{c.code} = {c.label}" for c in setting.choices)
        add(setting.socket, menu_type, f"{setting.description} ({codes})", setting.default_code,
            setting.min_code, setting.max_code, parent=parent)

    for output in OUTPUTS:
        if ("OUTPUT", output.socket) not in existing:
            _new_interface_socket(tree, output.socket, "OUTPUT", output.socket_type)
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


def _interface_socket(tree, name, in_out="INPUT"):
    return next((item for item in tree.interface.items_tree
                 if item.item_type == "SOCKET" and item.in_out == in_out and item.name == name), None)


def build_internals(tree) -> tuple[bool, str]:
    """(Re)create the nodes inside the group around its Text; returns the compile result.

    Callers keep instance settings with ``_keep_settings`` because Menu Switch items
    get new identifiers when rebuilt.
    """
    # The Script node stays: assigning its Text (or mode) makes Cycles compile at once,
    # outside our error capture, and a '#pragma once' text would crash Blender there.
    script = script_node(tree)
    coordinates = tree.nodes.get(COORDINATES_NODE_NAME)
    for node in [n for n in tree.nodes if n not in (script, coordinates)]:
        tree.nodes.remove(node)
    if script is None:
        script = tree.nodes.new("ShaderNodeScript")
    coordinates, coordinates_ok, coordinates_error = _coordinates_node(tree, coordinates)
    generated = tree.nodes.new("ShaderNodeTexCoord")
    generated.location = (-700, -450)
    group_in = tree.nodes.new("NodeGroupInput")
    group_in.location = (-700, 0)
    group_out = tree.nodes.new("NodeGroupOutput")
    group_out.location = (300, 0)
    script.name = script.label = SCRIPT_NODE_NAME
    script.width = 220
    # Menu Switches first: they give the group's Menu sockets their items, which the
    # instances' settings need even while the shader does not compile.
    setting_sources = {}
    for row, setting in enumerate(MENU_SETTINGS):
        source = _find(group_in.outputs, setting.socket)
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
        setting_sources[setting.parameter] = source
    ok, message = compile_script_node(script)
    if ok and not coordinates_ok:
        ok, message = False, coordinates_error
    tree[ERROR_KEY] = message
    if ok:
        for value in VALUE_INPUTS:
            if value.socket != "Vector":
                tree.links.new(_find(group_in.outputs, value.socket), script.inputs[value.parameter])
        # The Vector goes through the coordinates node, which falls back to Generated.
        tree.links.new(_find(group_in.outputs, "Vector"), coordinates.inputs["Vector"])
        tree.links.new(generated.outputs["Generated"], coordinates.inputs["Generated"])
        tree.links.new(coordinates.outputs["Coordinates"], script.inputs["Vector"])
        for script_input, source in setting_sources.items():
            tree.links.new(source, script.inputs[script_input])
        for output in OUTPUTS:
            tree.links.new(script.outputs[output.parameter], _find(group_out.inputs, output.socket))
    for setting in MENU_SETTINGS:
        socket = _interface_socket(tree, setting.socket)
        if socket.socket_type == "NodeSocketMenu":
            socket.default_value = setting.choice(setting.default).label
    return ok, message


def _coordinates_node(tree, node):
    """The small Script node choosing Vector or Generated; its OSL ships in addon/."""
    source = (shader_source.PACKAGE_ROOT / "addon" / "generated_fallback.osl").read_text(encoding="utf-8")
    text = node.script if node is not None else None
    if text is None:
        text = bpy.data.texts.get(COORDINATES_TEXT_NAME) or bpy.data.texts.new(COORDINATES_TEXT_NAME)
    if text.as_string().rstrip() != source.rstrip():
        text.from_string(source)
    if node is None:
        node = tree.nodes.new("ShaderNodeScript")
        node.name = node.label = COORDINATES_NODE_NAME
        node.location = (-350, -450)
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
    if shader_source.PRAGMA_ONCE.search(source):
        raise ShaderCompileError(f"{shader_source.shader_path()} contains '#pragma once', which crashes "
                                 "Cycles' OSL compiler")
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


def _reusable_tree():
    """A group of this file built from the current shipped shader, unedited and compiled.

    A group built from another shader keeps its look: new nodes get a new group.
    """
    current, shipped = shader_source.addon_version(), shader_source.shipped_hash()
    for tree in bpy.data.node_groups:
        script = script_node(tree) if is_cellular_tree(tree) else None
        if script is None or script.script is None or tree.get(ERROR_KEY) or tree_version(tree) != current:
            continue
        if tree.get(TEXT_HASH_KEY) == shipped == shader_source.text_hash(script.script.as_string()):
            return tree
    return None


# --- public API ----------------------------------------------------------------------

def new_node(node_tree, dimensions="3D", feature="F1", distance="EUCLIDEAN", grid="UNIFORM",
             *, hash="PCG", traversal="OPTIMAL"):
    """Add a Cellular Noise node to ``node_tree`` (a material's or a group's shader tree).

    Keywords take Blender-style enum spellings: dimensions '2D' | '3D' | '4D';
    feature 'F1' | 'F2' | 'F3' | 'F4' | 'F2_F1' (also 'F2-F1', the difference F2 - F1);
    distance 'EUCLIDEAN' | 'MANHATTAN' | 'CHEBYCHEV' | 'MINKOWSKI'; grid 'UNIFORM' |
    'ADAPTIVE'; hash 'PCG' | 'MCG'; traversal 'OPTIMAL' | 'WORLEY'. Value inputs are
    ordinary sockets: ``node.inputs['Scale'].default_value = 8``.

    Returns the ShaderNodeGroup. Raises ValueError for an unknown choice and
    ShaderCompileError (node attached, left in the tree) when the shader does not compile.
    """
    if getattr(node_tree, "bl_idname", None) != "ShaderNodeTree":
        raise TypeError(f"Cellular Noise: new_node needs a shader node tree (e.g. material.node_tree), "
                        f"not {node_tree!r}")
    requested = dict(dimensions=dimensions, feature=feature, distance=distance, grid=grid,
                     hash=hash, traversal=traversal)
    for keyword, name in requested.items():
        MENU_BY_KEYWORD[keyword].choice(name)  # validate before touching the file
    tree = _reusable_tree() or new_tree()
    node = node_tree.nodes.new("ShaderNodeGroup")
    node.node_tree = tree
    node.label = NODE_LABEL
    node.width = 170
    set_settings(node, **requested)
    if tree.get(ERROR_KEY):
        raise ShaderCompileError(f"Cellular Noise shader failed to compile: {tree[ERROR_KEY]}", node)
    return node


def get_settings(node) -> dict[str, str]:
    """The node's dropdown settings as {keyword: identifier}, e.g. {'distance': 'EUCLIDEAN', ...}."""
    settings = {}
    for setting in MENU_SETTINGS:
        socket = _find(node.inputs, setting.socket)
        choice = None
        if socket is not None and socket.type == "MENU":
            value = socket.default_value
            choice = next((c for c in setting.choices if c.label == value), None)
        elif socket is not None:
            choice = setting.by_code(int(socket.default_value))
        settings[setting.keyword] = (choice or setting.choice(setting.default)).identifier
    return settings


def set_settings(node, **settings):
    """Change dropdown settings by keyword (same names and spellings as ``new_node``)."""
    unknown = set(settings) - set(MENU_BY_KEYWORD)
    if unknown:
        raise TypeError(f"Cellular Noise: unknown setting(s) {sorted(unknown)}; "
                        f"known: {sorted(MENU_BY_KEYWORD)}")
    chosen = {kw: MENU_BY_KEYWORD[kw].choice(name) for kw, name in settings.items()}
    for keyword, choice in chosen.items():
        socket = _find(node.inputs, MENU_BY_KEYWORD[keyword].socket)
        if socket is None:
            continue
        wanted = choice.label if socket.type == "MENU" else choice.code
        if socket.default_value != wanted:
            socket.default_value = wanted
    sync_visibility(node)


def sync_visibility(node):
    """Hide the sockets the current settings do not use, as Voronoi does."""
    settings = get_settings(node)

    def apply(socket, shown_when):
        hide = shown_when is not None and settings[shown_when[0]] not in shown_when[1]
        if socket is not None and socket.hide != hide:
            socket.hide = hide

    for value in VALUE_INPUTS:
        apply(_find(node.inputs, value.socket), value.shown_when)
    for output in OUTPUTS:
        apply(_find(node.outputs, output.socket), output.shown_when)
