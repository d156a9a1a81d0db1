"""bpy side of tests/test_osl_compiles.py: Cycles' own OSL compiler on a shader file."""
from __future__ import annotations

import os
import tempfile

import bpy

from addon.osl_compiler import compile_script_node


def compile_file(source: str) -> dict:
    """``_cycles.osl_compile`` on the file: did it succeed, and how big is the .oso."""
    import _cycles
    with tempfile.TemporaryDirectory() as tmp:
        oso = os.path.join(tmp, "out.oso")
        ok = _cycles.osl_compile(source, oso)
        return {"ok": bool(ok), "oso": os.path.getsize(oso) if os.path.exists(oso) else 0}


def _value(socket):
    value = getattr(socket, "default_value", None)
    return list(value) if hasattr(value, "__len__") and not isinstance(value, str) else value


def script_node_interface(source: str) -> dict:
    """The sockets a Script node running the file gets: (identifier, type, default)."""
    text = bpy.data.texts.new("shader.osl")
    with open(source) as file:
        text.from_string(file.read())
    tree = bpy.data.node_groups.new("g", "ShaderNodeTree")
    node = tree.nodes.new("ShaderNodeScript")
    node.mode = "INTERNAL"
    node.script = text
    ok, message = compile_script_node(node)
    return {"ok": ok, "message": message,
            "inputs": [(s.identifier, s.bl_idname, _value(s)) for s in node.inputs],
            "outputs": [(s.identifier, s.bl_idname) for s in node.outputs]}
