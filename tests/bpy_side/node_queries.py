"""Queries through the Cellular Noise node as a user has it (bpy side of
tests/test_node_near_integers.py).

``render(job_dir)``: the extension installed from its zip (``package_install_files``),
one material per case around the node its ``addon.new_node`` adds (the group and the
shader variant the group picks for the case's settings, typed in as a user types them),
every case in ONE image. The queries come from the probe's float image (one texel per
pixel, exact floats) and the outputs go through the probe's selector, so the test
decodes the render with ``tests.probe.encoding.decode``. A case is::

    {"menus": {"dimensions": "3D", "feature": "F1", ...}, "values": {"Scale": 4.0}}

``object_coordinates(job_dir)``: the Object coordinates Cycles computes on a plane
through the origin (rotated and offset as the job says), read back exactly: the
coordinates a renderer produces, for the test to feed the node with.
Called in a fresh bpy process through renders.bpy_process.run_bpy_function.
"""
from __future__ import annotations

import importlib
import json
from pathlib import Path

import bpy
import numpy as np

from renders import cycles_scene
from tests.probe import bpy_side as probe_scene
from tests.probe.encoding import GROUPS, SELECTOR_OSL

MODULE = "bl_ext.user_default.cellular_noise"


def install(zip_path: str):
    """The extension installed and enabled from its zip; its package module."""
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                             enable_on_install=True)
    return importlib.import_module(MODULE)


def render(job_dir: str) -> dict:
    job = Path(job_dir)
    spec = json.loads((job / "job.json").read_text())
    lay, cases = spec["layout"], spec["cases"]
    scene = probe_scene.tiles_scene(lay)  # factory settings first: they disable extensions
    package = install(spec["zip"])
    image = probe_scene.float_image("cn_queries", np.load(job / "queries.npy"))
    selector = probe_scene.text_datablock("probe_select.osl", SELECTOR_OSL)
    materials, variants = [], []
    for i, case in enumerate(cases):
        material, variant = _case_material(package, f"cn_{i}", image, selector, case)
        materials.append(material)
        variants.append(variant)
    faces = {"cn_group": [float(g) for _ in cases for g in range(len(GROUPS))]}
    probe_scene.tiles_object(scene, lay, faces, materials, len(GROUPS))
    return {"render_seconds": probe_scene.render_tiles(scene, lay, job), "variants": variants,
            "module": package.__name__}


def _case_material(package, name, image, selector_text, case):
    """Query image -> Cellular Noise node -> selector -> emission; and the file of the
    variant the group's choice takes for the case's settings."""
    addon = package.addon
    variants = importlib.import_module(f"{package.__name__}.addon.shader_variants")
    material, tree, emitted = cycles_scene.emission_material(name)
    node = addon.new_node(tree, **{"hash": "PCG", **case["menus"]})  # the reference's default
    for socket_name, value in case.get("values", {}).items():
        probe_scene.node_input(node, socket_name).default_value = value
    vector, w = probe_scene.query_sockets(tree.nodes, tree.links, image)
    tree.links.new(vector, probe_scene.node_input(node, "Vector"))
    tree.links.new(w, probe_scene.node_input(node, "W"))
    select = probe_scene.select_node_outputs(tree, node, selector_text, emitted)
    tree.links.new(vector, select.inputs["VectorIn"])
    tree.links.new(w, select.inputs["WIn"])
    settings = dict(addon.get_settings(node), detail=probe_scene.node_input(node, "Detail").default_value)
    variant = variants.variant_for(settings).file
    return material, variant


def object_coordinates(job_dir: str, size: int, rotation, offset) -> dict:
    """Render a 2 m plane through the origin, rotated by ``rotation`` (Euler XYZ), seen
    from +Z; save the Object coordinates + ``offset`` of each pixel it covers as
    coordinates.npy ((pixels, 3) float32) and the coverage mask."""
    job = Path(job_dir)
    scene = cycles_scene.configure(cycles_scene.empty_file(), size, exact=True)
    material, tree, emitted = cycles_scene.emission_material("coordinates")
    coords = tree.nodes.new("ShaderNodeTexCoord")
    moved = tree.nodes.new("ShaderNodeVectorMath")
    moved.operation = "ADD"
    moved.inputs[1].default_value = offset
    tree.links.new(coords.outputs["Object"], moved.inputs[0])
    tree.links.new(moved.outputs["Vector"], emitted)
    plane = cycles_scene.plane(scene, material)
    plane.rotation_euler = rotation
    # a marker plane behind it: pixels the rotated plane leaves uncovered read 1e6
    marker_material, marker_tree, marker_emitted = cycles_scene.emission_material("marker")
    marker_emitted.default_value = (1e6, 1e6, 1e6, 1.0)
    marker = cycles_scene.plane(scene, marker_material, name="marker", size=10.0)
    marker.location = (0.0, 0.0, -3.0)
    cycles_scene.ortho_camera(scene, ortho_scale=2.0, location=(0.0, 0.0, 5.0))
    pixels = cycles_scene.render_float_pixels(scene, str(job / "coordinates.exr"))
    covered = (np.abs(pixels) < 1e5).all(axis=2)
    np.save(job / "coordinates.npy", pixels[covered].astype(np.float32))
    return {"covered": int(covered.sum())}
