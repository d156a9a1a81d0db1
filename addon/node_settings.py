# SPDX-License-Identifier: GPL-3.0-or-later
"""The dropdown settings of one Cellular Noise node, read and written on its sockets.

On Blender 5 they are Menu sockets (identifiers by label), on 4.5 Int sockets holding
the codes of addon/vocabulary.py (docs/design.md#menu-sockets).
"""
from __future__ import annotations

from .recognise import find_socket
from .vocabulary import HASH, MENU_BY_KEYWORD, MENU_SETTINGS, OUTPUTS, VALUE_INPUTS, MenuSetting, is_shown


def running_blender_hash() -> str:
    """The hash of the running Blender's own Voronoi Texture (its pattern)."""
    import bpy
    return "BLENDER_5" if bpy.app.version[0] >= 5 else "BLENDER_4"


def new_node_choice(setting: MenuSetting) -> str:
    """What a new node takes for ``setting``: the vocabulary's default, but the running
    Blender's hash, so that the fallback of engines without OSL and a converted Voronoi
    show the pattern of the final render. A socket a file lacks still reads as the
    vocabulary's default (the pattern the file was made with)."""
    return running_blender_hash() if setting is HASH else setting.default


def get_settings(node) -> dict[str, str]:
    """The node's dropdown settings as {keyword: identifier}, e.g. {'distance': 'EUCLIDEAN', ...}."""
    settings = {}
    for setting in MENU_SETTINGS:
        socket = find_socket(node.inputs, setting.socket)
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
        socket = find_socket(node.inputs, MENU_BY_KEYWORD[keyword].socket)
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
        hide = not is_shown(shown_when, settings)
        if socket is not None and socket.hide != hide:
            socket.hide = hide

    for setting in MENU_SETTINGS:
        apply(find_socket(node.inputs, setting.socket), setting.shown_when)
    for value in VALUE_INPUTS:
        apply(find_socket(node.inputs, value.socket), value.shown_when)
    for output in OUTPUTS:
        apply(find_socket(node.outputs, output.socket), output.shown_when)
