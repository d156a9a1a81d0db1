"""Builds the benchmark's materials and scenes in bpy (runs inside a bpy worker).

Every configuration renders the same graph: N noise nodes, each fed Object coordinates
plus its own offset (and its own W), summed and averaged into an Emission strength, on a
2x2 plane under an orthographic camera. Only the noise node differs between
configurations; the "empty" configuration replaces it by a Separate XYZ, so its time is
everything but the noise.
"""
from __future__ import annotations

import bpy

from addon import osl_compiler
from addon import vocabulary as vocab
from addon.fallback import math as node_math
from renders import cycles_scene
from renders.bench.configs import BLENDER_FEATURE_IDS, CELLULAR_INPUTS, FEATURES
from renders.bench.materialx import genosl_include_dir, worley_source
from renders.bench.sources import cellular_source

CELLULAR_SETTINGS = CELLULAR_INPUTS
MATERIALX_SETTINGS = ("Dimensions", "Feature")
PLANE_SPACING = 10.0


def script_group(name: str, source: str, settings: tuple[str, ...]):
    """A node group around one INTERNAL Script node: inputs Vector, W and `settings`,
    output Distance. Compiled once; every instance of the group shares the bytecode."""
    group = bpy.data.node_groups.new(name, "ShaderNodeTree")
    text = bpy.data.texts.new(name + ".osl")
    text.from_string(source)
    script = group.nodes.new("ShaderNodeScript")
    script.mode = "INTERNAL"
    script.script = text
    osl_compiler.compile_or_raise(script)
    g_in, g_out = group.nodes.new("NodeGroupInput"), group.nodes.new("NodeGroupOutput")
    for socket_name in ("Vector", "W") + settings:
        socket = script.inputs[socket_name]
        group.interface.new_socket(socket_name, in_out="INPUT", socket_type=socket.bl_idname)
        group.links.new(g_in.outputs[socket_name], socket)
    for output in ("Distance", "Radius"):  # Radius: our N-Sphere Radius (not MaterialX's)
        if output in script.outputs:
            group.interface.new_socket(output, in_out="OUTPUT", socket_type="NodeSocketFloat")
            group.links.new(script.outputs[output], g_out.inputs[output])
    return group


_GROUPS: dict = {}  # by kind, or by source file for Cellular Noise


def _group(cfg: dict):
    kind = cfg["kind"]
    if kind == "cellular":
        source, image = cellular_source(cfg), cfg.get("density_image", "")
        if (source, image) not in _GROUPS:
            group = script_group("bench_" + source.stem, source.read_text(), CELLULAR_SETTINGS)
            for node in group.nodes:  # the Image density's file: typed on the Script node
                if node.bl_idname == "ShaderNodeScript":
                    node.inputs[vocab.DENSITY_IMAGE.parameter].default_value = image
            _GROUPS[source, image] = group
        return _GROUPS[source, image]
    if kind not in _GROUPS:
        _GROUPS[kind] = script_group("bench_materialx", worley_source(genosl_include_dir()),
                                     MATERIALX_SETTINGS)
    return _GROUPS[kind]


def _group_node(nt, cfg: dict):
    node = nt.nodes.new("ShaderNodeGroup")
    values = cfg.get("inputs") or {"Dimensions": cfg["dims"], "Feature": cfg["feature"]}
    node.node_tree = _group(cfg)
    for name, value in values.items():
        node.inputs[name].default_value = value
    return node.inputs["Vector"], node.inputs["W"], node.outputs[cfg.get("output", "Distance")]


def _voronoi_node(nt, cfg: dict):
    node = nt.nodes.new("ShaderNodeTexVoronoi")
    node.voronoi_dimensions = f"{cfg['dims']}D"
    node.feature = BLENDER_FEATURE_IDS[cfg["feature"]]
    node.inputs["Scale"].default_value = 5.0
    if cfg.get("detail"):
        node.inputs["Detail"].default_value = cfg["detail"]
    node.distance = cfg.get("metric", "EUCLIDEAN")
    if cfg.get("exponent"):
        node.inputs["Exponent"].default_value = cfg["exponent"]
    w = next((s for s in node.inputs if s.identifier == "W"), None)
    output = cfg.get("output", "Distance")
    return node.inputs["Vector"], w, next(s for s in node.outputs if s.name == output and s.enabled)


def _without_fallback(tree):
    """A copy of the add-on's group whose outputs come straight from its shaders: each
    output's last Mix (Blender's Voronoi where OSL does not run) bypassed."""
    from addon.fallback import MIX_SOCKETS
    bare = tree.copy()
    bare.name = tree.name + " (no fallback)"
    group_out = next(n for n in bare.nodes if n.bl_idname == "NodeGroupOutput")
    for socket in group_out.inputs:
        for link in list(socket.links):
            mix = link.from_node
            b_index = MIX_SOCKETS[{"FLOAT": "float", "VECTOR": "point", "RGBA": "color"}[mix.data_type]][2]
            bare.links.new(mix.inputs[b_index].links[0].from_socket, socket)
    return bare


def _addon_node(nt, cfg: dict):
    import addon
    if not addon.is_registered():
        addon.register()
    node = addon.new_node(nt, dimensions=f"{cfg['dims']}D", feature=FEATURES[cfg["feature"]])
    if not cfg["fallback"]:
        if "node-bare" not in _GROUPS:
            _GROUPS["node-bare"] = _without_fallback(node.node_tree)
        node.node_tree = _GROUPS["node-bare"]
        addon.set_settings(node, dimensions=f"{cfg['dims']}D", feature=FEATURES[cfg["feature"]])
    node.inputs["Scale"].default_value = 5.0
    return node.inputs["Vector"], node.inputs["W"], node.outputs[cfg.get("output", "Distance")]


def _empty_node(nt, cfg: dict):
    node = nt.nodes.new("ShaderNodeSeparateXYZ")
    return node.inputs[0], None, node.outputs[0]


NOISE_NODES = {"cellular": _group_node, "materialx": _group_node,
               "blender": _voronoi_node, "empty": _empty_node, "node": _addon_node}


def noise_material(cfg: dict, n_nodes: int):
    """The benchmark graph of `cfg` with `n_nodes` noise nodes summed."""
    mat = bpy.data.materials.new(cfg["name"])
    if mat.node_tree is None:  # Blender 4.x: no node tree until use_nodes (deprecated in 5)
        mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    coords = nt.nodes.new("ShaderNodeTexCoord").outputs["Object"]
    total = None
    for k in range(n_nodes):
        vec_in, w_in, dist_out = NOISE_NODES[cfg["kind"]](nt, cfg)
        offset = nt.nodes.new("ShaderNodeVectorMath")
        offset.inputs[1].default_value = (0.37 * k, 0.71 * k, 0.13 * k + 0.5)
        nt.links.new(coords, offset.inputs[0])
        nt.links.new(offset.outputs[0], vec_in)
        if w_in is not None:
            w_in.default_value = 0.29 * k + 0.2
        total = dist_out if total is None else node_math(nt, "ADD", total, dist_out)
    emission = nt.nodes.new("ShaderNodeEmission")
    nt.links.new(node_math(nt, "MULTIPLY", total, 1.0 / n_nodes), emission.inputs["Strength"])
    nt.links.new(emission.outputs[0], nt.nodes.new("ShaderNodeOutputMaterial").inputs[0])
    return mat


def plane(name: str, scene, material, x: float = 0.0):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [], [(0, 1, 2, 3)])
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    obj.location.x = x
    scene.collection.objects.link(obj)
    return obj


def bench_scene(name: str, system: str, resolution: int, samples: int, persistent: bool):
    """An empty Cycles CPU scene with an orthographic camera framing one plane at x=0."""
    scene = bpy.data.scenes.new(name)
    cycles_scene.configure(scene, resolution, samples=samples, osl=system == "osl",
                           persistent_data=persistent)
    cycles_scene.ortho_camera(scene, name=name + "_camera")
    return scene


def prepare_script_compiler() -> None:
    """Script nodes compile through the render engine of the context scene."""
    bpy.context.scene.render.engine = "CYCLES"
