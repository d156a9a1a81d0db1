"""bpy side of tests/test_replace_voronoi_reports.py: what replace_voronoi says about the
points where Blender's 3^d search is wrong and about render speed."""
from __future__ import annotations

from types import SimpleNamespace

import bpy

from .common import emission_material, register_addon, setup_scene
from .replace_voronoi import _editor_context, _socket

# name: (dimensions, feature, distance, input values); every other input at Voronoi's default
CASES = {
    "minkowski_f1": ("3D", "F1", "MINKOWSKI", {}),  # Exponent 0.5, Voronoi's default
    "manhattan_f2": ("3D", "F2", "MANHATTAN", {}),
    "minkowski_2d_f2": ("2D", "F2", "MINKOWSKI", {"Randomness": 0.5}),
    "minkowski_f2_octaves": ("3D", "F2", "MINKOWSKI", {"Detail": 2.0}),
    "minkowski_4d_f2": ("4D", "F2", "MINKOWSKI", {}),
    "minkowski_2": ("3D", "F1", "MINKOWSKI", {"Exponent": 2.0}),
    "chebychev_f2": ("3D", "F2", "CHEBYCHEV", {}),
    "euclidean_f1": ("3D", "F1", "EUCLIDEAN", {}),
    "distance_to_edge": ("3D", "DISTANCE_TO_EDGE", "MINKOWSKI", {}),
}
# name: blender_miss_share arguments, for the test to check against a brute force
SHARES = {
    "minkowski_f1": (3, 1, "MINKOWSKI", 0.5, 1.0),
    "manhattan_f2": (3, 2, "MANHATTAN", 1.0, 1.0),
    "minkowski_2d_f2": (2, 2, "MINKOWSKI", 0.5, 0.5),
    "minkowski_f2": (3, 2, "MINKOWSKI", 0.5, 1.0),
    "minkowski_4d_f2": (4, 2, "MINKOWSKI", 0.5, 1.0),
}


def reports() -> dict:
    """Convert one Voronoi per case (its sentences), one with a linked Exponent, and one
    through the operator (what it shows); the estimates behind the sentences."""
    import addon
    from addon import ui, voronoi_replace
    register_addon()
    scene, plane = setup_scene()
    tree, _color_in = emission_material(plane)
    changes = {}
    for name, (dimensions, feature, distance, values) in CASES.items():
        voronoi = tree.nodes.new("ShaderNodeTexVoronoi")
        voronoi.name = name
        voronoi.voronoi_dimensions, voronoi.feature, voronoi.distance = dimensions, feature, distance
        for key, value in values.items():
            _socket(voronoi.inputs, key).default_value = value
        changes[name] = []
        addon.replace_voronoi(voronoi, changes[name])
    linked = tree.nodes.new("ShaderNodeTexVoronoi")
    linked.name, linked.feature, linked.distance = "linked_exponent", "F2", "MINKOWSKI"
    tree.links.new(tree.nodes.new("ShaderNodeValue").outputs[0], _socket(linked.inputs, "Exponent"))
    changes["linked_exponent"] = []
    addon.replace_voronoi(linked, changes["linked_exponent"])
    selected = tree.nodes.new("ShaderNodeTexVoronoi")
    selected.name, selected.distance = "selected", "MINKOWSKI"
    for node in tree.nodes:
        node.select = node == selected
    shown = []
    ui.CELLULAR_NOISE_OT_replace_voronoi.execute(
        SimpleNamespace(report=lambda kind, message: shown.append([sorted(kind)[0], message]),
                        make_local=False),
        _editor_context(scene, tree))
    return {"changes": changes, "operator": shown,
            "shares": {name: voronoi_replace.blender_miss_share(*args) for name, args in SHARES.items()},
            "share_arguments": SHARES,
            "queries": voronoi_replace.SHARE_QUERIES, "reported_share": voronoi_replace.REPORTED_SHARE,
            "version": list(bpy.app.version[:2])}
