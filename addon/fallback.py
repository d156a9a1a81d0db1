# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender's Voronoi Texture inside the group, for the engines that do not run OSL.

EEVEE, Material Preview and Cycles without OSL (SVM on the CPU, CUDA, HIP, Metal,
oneAPI) drop the links that leave a Script node: an input fed by one keeps its own
default value. Each group output is therefore a Mix whose Factor (default 0) comes from
the constant ``RunsOSL`` output (1) of a coordinates helper with nothing linked: under
OSL it selects the shader's result, and OSL folds the constant and never evaluates the
other input;
elsewhere the Factor is 0 and the Mix passes what this module builds: Blender's Voronoi
Texture with the settings that map (docs/design.md#fallback-without-osl).

Dimensions, Feature, Distance and Normalize are node properties of Voronoi, not
sockets, so the group holds a Voronoi node for every combination that Blender has (64
nodes for 90 combinations: see NODE_FEATURE) and picks one with Math Compare and Mix
nodes fed by the group's settings. An instance's
settings are constants, which Cycles (SVM) and EEVEE fold before compiling: only the
chosen Voronoi is compiled (5.x; 4.5's EEVEE compiles all of them: README, Where it
renders).

What cannot match is said by ``differences`` (the sidebar shows it): F3 and F4 show
Blender's F2, F2-F1 is Blender's F2 minus its F1, the adaptive grid shows the uniform
one, only the Blender hashes are Blender's pattern, Random is the red of Color, and a
Seed moves Blender's pattern by whole cells (``SEED_CELLS``).
"""
from __future__ import annotations

from .vocabulary import DIMENSIONS, DISTANCE, EUCLIDEAN_ONLY_FEATURES, FEATURE, HASH, OUTPUTS

# Voronoi's Dimensions and Feature identifiers are ours; what each of our features shows.
BLENDER_FEATURE = {"F1": "F1", "F2": "F2", "F3": "F2", "F4": "F2", "F2_F1": "F2",
                   "SMOOTH_F1": "SMOOTH_F1", "DISTANCE_TO_EDGE": "DISTANCE_TO_EDGE",
                   "N_SPHERE_RADIUS": "N_SPHERE_RADIUS"}
# The Voronoi node that computes a Blender feature: its F1 is its Smooth F1 with Smoothness
# 0 (the same code in SVM and GLSL: a Smooth F1 of smoothness 0 runs voronoi_f1), so one
# node serves both, and EEVEE under 4.5, which compiles every Voronoi of the group, has
# 64 to compile instead of 90.
NODE_FEATURE = {"F1": "SMOOTH_F1"}
# A Seed s moves Blender's pattern by s * SEED_CELLS cells along X, Y, Z and W.
SEED_CELLS = (7.0, 11.0, 13.0, 17.0)
# The group's Vector input holds this while nothing is linked to it (its value is
# hidden): the fallback then uses Generated coordinates, as Blender's own textures do.
# No renderer's coordinate comes near it; UNLINKED_BELOW tells it with one comparison.
UNLINKED_VECTOR = (-1.0e30, -1.0e30, -1.0e30)
UNLINKED_BELOW = -1.0e29

# ShaderNodeMix data type and (A, B, result) socket indices, per OSL output type
MIX_SOCKETS = {"float": ("FLOAT", 2, 3, 0), "point": ("VECTOR", 4, 5, 1),
               "color": ("RGBA", 6, 7, 2)}
VORONOI_OUTPUT = {"Distance": "Distance", "Color": "Color", "Position": "Position",
                  "OutW": "W", "Radius": "Radius"}


def _operation(tree, idname, operation, a, b, location, output):
    """A Math or Vector Math node of a and b (sockets, or numbers and tuples); its output."""
    node = tree.nodes.new(idname)
    node.operation = operation
    node.location = location
    for socket, value in zip(node.inputs, (a, b)):
        if isinstance(value, (int, float, tuple)):
            socket.default_value = value
        else:
            tree.links.new(value, socket)
    return node.outputs[output]


def math(tree, operation, a, b, location=(0, 0)):
    """A Math node of a and b (sockets or numbers); its output."""
    return _operation(tree, "ShaderNodeMath", operation, a, b, location, 0)


def mix(tree, osl_type, factor, a, b, location=(0, 0)):
    """a where factor is 0, b where it is 1; the Factor's own value is 0, so an engine
    that drops the factor's link gets a."""
    data_type, a_index, b_index, result = MIX_SOCKETS[osl_type]
    node = tree.nodes.new("ShaderNodeMix")
    node.data_type = data_type
    node.blend_type = "MIX"
    node.clamp_factor = False
    node.clamp_result = False
    node.location = location
    node.inputs[0].default_value = 0.0
    tree.links.new(factor, node.inputs[0])
    tree.links.new(a, node.inputs[a_index])
    tree.links.new(b, node.inputs[b_index])
    return node.outputs[result]


def equals(tree, socket, code, location=(0, 0)):
    """1 where the socket's value is `code` (as ints), else 0."""
    equal = math(tree, "COMPARE", socket, code, location)
    equal.node.inputs[2].default_value = 0.5  # COMPARE's epsilon: equal as ints
    return equal


def leaf_key(dims: str, feature: str, metric: str, normalize: bool) -> tuple:
    """The Voronoi node that renders these settings of a Blender feature: its NODE_FEATURE,
    the metric only where Blender uses it (not in 1D, Distance to Edge, N-Sphere Radius),
    Normalize where it changes a value."""
    feature = NODE_FEATURE.get(feature, feature)
    if dims == "1D" or feature in EUCLIDEAN_ONLY_FEATURES:
        metric = DISTANCE.default
    return dims, feature, metric, bool(normalize) and feature != "N_SPHERE_RADIUS"


def leaves() -> list[tuple]:
    """(dimensions, Blender feature, metric, normalize) of every Voronoi node the group holds."""
    return list(dict.fromkeys(
        leaf_key(d.identifier, feature, m.identifier, n) for d in DIMENSIONS.choices
        for feature in node_features() for m in DISTANCE.choices for n in (False, True)))


def node_features() -> list[str]:
    """The Voronoi features the group's nodes have (one inner group per dimension each)."""
    return list(dict.fromkeys(NODE_FEATURE.get(f, f) for f in BLENDER_FEATURE.values()))


def _vector_math(tree, operation, a, b, location):
    return _operation(tree, "ShaderNodeVectorMath", operation, a, b, location, "Vector")


def _selector(tree, source, setting, x, y):
    """choice identifier -> a 0/1 socket, 1 where `source` holds its code; the default
    choice has none: it is what a chain starts from (what any other code means)."""
    return {c.identifier: equals(tree, source, c.code, (x, y - 160 * k))
            for k, c in enumerate(setting.choices) if c.identifier != setting.default}


def _chain(tree, osl_type, choices, pick, by_choice, x, y):
    """The chain of Mix nodes that passes by_choice[c] where pick[c] is 1, else the first."""
    result = by_choice[choices[0]]
    for k, choice in enumerate(choices[1:]):
        result = mix(tree, osl_type, pick[choice], result, by_choice[choice], (x + 40 * k, y))
    return result


# The inner groups' sockets: (name, socket type); Metric and Feature carry menu codes.
PART_INPUTS = (("Vector", "NodeSocketVector"), ("W", "NodeSocketFloat"),
               ("Scale", "NodeSocketFloat"), ("Detail", "NodeSocketFloat"),
               ("Roughness", "NodeSocketFloat"), ("Lacunarity", "NodeSocketFloat"),
               ("Smoothness", "NodeSocketFloat"), ("Exponent", "NodeSocketFloat"),
               ("Randomness", "NodeSocketFloat"), ("Normalize", "NodeSocketFloat"),
               ("Metric", "NodeSocketFloat"))
PART_OUTPUTS = tuple((VORONOI_OUTPUT[o.parameter], o.socket_type, o.osl_type)
                     for o in OUTPUTS if o.parameter in VORONOI_OUTPUT)
# Inner groups carry this key (the add-on version that built them): a group of another
# version is built again. Names begin with a dot, which keeps them out of Blender's menus.
PART_KEY = "cellular_noise_fallback"
PART_PREFIX = ".Cellular Noise Voronoi"


def _socket(sockets, name):
    """recognise.find_socket (which finds unavailable sockets too), imported when bpy runs:
    this module's tables are read by plain-Python tests."""
    from .recognise import find_socket
    return find_socket(sockets, name)


def _part(name: str, version: str, inputs, fill):
    """The inner group ``name`` of this add-on version: reused, or (re)built by
    fill(tree, group_input) -> {output name: socket}. Building groups of a few dozen
    nodes keeps bpy's per-edit tree update cheap (it grows with the tree's size)."""
    import bpy
    tree = bpy.data.node_groups.get(name)
    if tree is not None and tree.library is None and tree.get(PART_KEY) == version:
        return tree
    if tree is None or tree.library is not None:
        tree = bpy.data.node_groups.new(name, "ShaderNodeTree")
    tree.nodes.clear()
    tree.interface.clear()
    for socket_name, socket_type in inputs:
        tree.interface.new_socket(socket_name, in_out="INPUT", socket_type=socket_type)
    for socket_name, socket_type, _osl_type in PART_OUTPUTS:
        tree.interface.new_socket(socket_name, in_out="OUTPUT", socket_type=socket_type)
    group_in = tree.nodes.new("NodeGroupInput")
    group_out = tree.nodes.new("NodeGroupOutput")
    group_out.location = (1800, 0)
    for socket_name, socket in fill(tree, group_in).items():
        tree.links.new(socket, _socket(group_out.inputs, socket_name))
    tree[PART_KEY] = version
    return tree


def _group_node(tree, part, sources: dict, location):
    node = tree.nodes.new("ShaderNodeGroup")
    node.node_tree = part
    node.location = location
    for socket in node.inputs:
        tree.links.new(sources[socket.name], socket)
    return node


def _fill_feature(dims: str, feature: str):
    """One dimension and Blender feature: its Voronoi per metric and Normalize, picked
    by the Metric and Normalize inputs."""
    def fill(tree, group_in):
        sources = {name: _socket(group_in.outputs, name) for name, _type in PART_INPUTS}
        keys = [key for key in leaves() if key[:2] == (dims, feature)]
        nodes = {}
        for row, key in enumerate(keys):
            node = tree.nodes.new("ShaderNodeTexVoronoi")
            node.voronoi_dimensions, node.feature, node.distance = key[:3]
            node.normalize = key[3]
            node.location = (200, 600 - 280 * row)
            for socket in node.inputs:
                tree.links.new(sources[socket.name], socket)
            nodes[key] = node
        metrics = list(dict.fromkeys(key[2] for key in keys))
        pick_metric = _selector(tree, sources["Metric"], DISTANCE, 500, -900)
        outputs = {}
        for column, (name, _socket_type, osl_type) in enumerate(PART_OUTPUTS):
            x = 700 + 200 * column
            per_metric = {}
            for metric in metrics:
                plain = _socket(nodes[leaf_key(dims, feature, metric, False)].outputs, name)
                normal = _socket(nodes[leaf_key(dims, feature, metric, True)].outputs, name)
                per_metric[metric] = plain if plain.as_pointer() == normal.as_pointer() else mix(
                    tree, osl_type, sources["Normalize"], plain, normal, (x, 300))
            outputs[name] = _chain(tree, osl_type, metrics, pick_metric, per_metric, x, 0)
        return outputs
    return fill


def _fill_dimensions(dims: str, version: str):
    """One dimension: the Voronoi features' groups, picked by the Feature input (each
    of our features shows its BLENDER_FEATURE; F2-F1's Distance is F2 minus F1). The
    Smooth F1 group gets Smoothness 0 where the feature is not Smooth F1: Blender's F1."""
    def fill(tree, group_in):
        sources = {name: _socket(group_in.outputs, name) for name, _type in PART_INPUTS}
        feature_code = _socket(group_in.outputs, "Feature")
        is_smooth = equals(tree, feature_code, FEATURE.code("SMOOTH_F1"), (0, -1200))
        smooth_sources = dict(sources, Smoothness=math(tree, "MULTIPLY", sources["Smoothness"],
                                                       is_smooth, (100, -1200)))
        by_node_feature = {}
        for row, feature in enumerate(node_features()):
            part = _part(f"{PART_PREFIX} {dims} {feature}", version, PART_INPUTS,
                         _fill_feature(dims, feature))
            by_node_feature[feature] = _group_node(
                tree, part, smooth_sources if feature == "SMOOTH_F1" else sources, (200, 600 - 250 * row))
        shown = {f: by_node_feature[NODE_FEATURE.get(f, f)] for f in BLENDER_FEATURE.values()}
        order = [FEATURE.default] + [c.identifier for c in FEATURE.choices
                                     if c.identifier != FEATURE.default]
        pick = _selector(tree, feature_code, FEATURE, 500, -1000)
        outputs = {}
        for column, (name, _socket_type, osl_type) in enumerate(PART_OUTPUTS):
            per_feature = {ours: _socket(shown[BLENDER_FEATURE[ours]].outputs, name) for ours in order}
            if name == "Distance":
                per_feature["F2_F1"] = math(tree, "SUBTRACT", per_feature["F2_F1"],
                                            _socket(shown["F1"].outputs, name), (600, 400))
            else:
                per_feature["F2_F1"] = _socket(shown["F1"].outputs, name)
            outputs[name] = _chain(tree, osl_type, order, pick, per_feature, 800 + 200 * column, 0)
        return outputs
    return fill


def build(tree, inputs, generated, settings, runs_osl, version: str, x=-200, y=-2600) -> dict:
    """Blender's Voronoi for this group; {output parameter: socket}.

    ``inputs``: value socket name -> the socket that feeds it (the Group Input's);
    ``generated``: a Generated coordinates socket; ``settings``: menu parameter -> the
    socket holding its code (a Menu Switch's output or the 4.5 Int input); ``runs_osl``:
    the RunsOSL of a coordinates helper with nothing linked; ``version``:
    the add-on's, stamped on the inner groups (one per dimension, and one per dimension
    and Blender feature)."""
    scale, seed = inputs["Scale"], inputs["Seed"]
    cells_per_unit = math(tree, "DIVIDE", seed, scale, (x - 900, y))  # seed / Scale
    offset = _vector_math(tree, "SCALE", SEED_CELLS[:3], cells_per_unit, (x - 700, y))
    offset.node.inputs["Scale"].default_value = 0.0
    tree.links.new(cells_per_unit, offset.node.inputs["Scale"])
    w_offset = math(tree, "MULTIPLY", cells_per_unit, SEED_CELLS[3], (x - 700, y - 200))
    vector = inputs["Vector"]
    unlinked = math(tree, "LESS_THAN", _separate_x(tree, vector, (x - 900, y - 400)),
                    UNLINKED_BELOW, (x - 700, y - 400))
    coordinates = mix(tree, "point", unlinked, vector, generated, (x - 500, y - 400))
    # Under OSL the Voronoi gets constant inputs (times 1 - RunsOSL = 0), which OSL folds:
    # it has nothing to do there, should the Mix after it run. Elsewhere the gate is 1 (RunsOSL's
    # link dropped), which changes no value. Detail is clamped to Blender's 0..15 first,
    # as its own sockets are: a linked 1e38 would be as many octaves.
    gate = math(tree, "SUBTRACT", 1.0, runs_osl, (x - 900, y - 600))
    gate.node.inputs[1].default_value = 0.0  # what RunsOSL's input keeps where OSL does not run
    sources = {name: inputs.get(name) for name, _type in PART_INPUTS}
    sources["Vector"] = _vector_math(tree, "SCALE", _vector_math(
        tree, "ADD", coordinates, offset, (x - 300, y - 400)), (0.0, 0.0, 0.0), (x - 150, y - 400))
    tree.links.new(gate, sources["Vector"].node.inputs["Scale"])
    sources["W"] = math(tree, "MULTIPLY", math(tree, "ADD", inputs["W"], w_offset, (x - 300, y - 200)),
                        gate, (x - 150, y - 200))
    detail = math(tree, "MINIMUM", math(tree, "MAXIMUM", inputs["Detail"], 0.0, (x - 500, y - 800)),
                  15.0, (x - 300, y - 800))
    sources["Detail"] = math(tree, "MULTIPLY", detail, gate, (x - 150, y - 800))
    sources["Metric"] = settings[DISTANCE.parameter]
    sources["Feature"] = settings[FEATURE.parameter]
    dims_inputs = PART_INPUTS + (("Feature", "NodeSocketFloat"),)
    per_dims = {}
    for row, dims in enumerate(c.identifier for c in DIMENSIONS.choices):
        part = _part(f"{PART_PREFIX} {dims}", version, dims_inputs, _fill_dimensions(dims, version))
        per_dims[dims] = _group_node(tree, part, sources, (x, y - 300 * row))
    order = [DIMENSIONS.default] + [c.identifier for c in DIMENSIONS.choices
                                    if c.identifier != DIMENSIONS.default]
    pick = _selector(tree, settings[DIMENSIONS.parameter], DIMENSIONS, x + 300, y)
    outputs = {}
    for column, output in enumerate(o for o in OUTPUTS if o.parameter in VORONOI_OUTPUT):
        name, cx = VORONOI_OUTPUT[output.parameter], x + 500 + 300 * column
        chosen = _chain(tree, output.osl_type, order, pick,
                        {d: _socket(node.outputs, name) for d, node in per_dims.items()}, cx, y)
        if output.parameter == "Position":  # back to Vector space: the seed's move undone
            chosen = _vector_math(tree, "SUBTRACT", chosen, offset, (cx + 100, y))
        elif output.parameter == "OutW":
            chosen = math(tree, "SUBTRACT", chosen, w_offset, (cx + 100, y))
        outputs[output.parameter] = chosen
    separate = tree.nodes.new("ShaderNodeSeparateColor")
    separate.location = (x + 500 + 300 * len(outputs), y)
    tree.links.new(outputs["Color"], separate.inputs[0])
    outputs["Random"] = separate.outputs[0]
    assert set(outputs) == {o.parameter for o in OUTPUTS}
    return outputs


def _separate_x(tree, vector, location):
    node = tree.nodes.new("ShaderNodeSeparateXYZ")
    node.location = location
    tree.links.new(vector, node.inputs[0])
    return node.outputs["X"]


def differences(settings: dict, blender_major: int) -> str:
    """What the fallback shows in place of these settings ({keyword: identifier}) under
    Blender ``blender_major``, in one line, or '' where it is the same picture."""
    shown = []
    feature = settings.get("feature", FEATURE.default)
    if feature in ("F3", "F4"):
        shown.append(f"F2 in place of {FEATURE.choice(feature).label}")
    elif feature == "F2_F1":
        shown.append("Blender's F2 minus its F1")
    if settings.get("grid") == "ADAPTIVE":
        density = settings.get("density", "LINEAR")
        shown.append("uniform cells" if density == "LINEAR"
                     else f"uniform cells (no {density.title()} density)")
    hash_name = settings.get("hash", HASH.default)
    running = "BLENDER_5" if blender_major >= 5 else "BLENDER_4"
    if hash_name != running:
        shown.append(f"the {HASH.choice(running).label} pattern, not the "
                     f"{HASH.choice(hash_name).label} one")
    if not shown:
        return ""
    return "Without OSL it shows " + ", ".join(shown)
