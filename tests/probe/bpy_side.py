"""The probe inside bpy: build the scene a job describes, render it, save the pixels.

Called in a fresh bpy process through renders.bpy_process.run_bpy_function.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import bpy
import numpy as np

from addon.osl_compiler import compile_or_raise
from renders import cycles_scene

from .encoding import GROUPS, SETTINGS, block_origin


def render(job_dir: str) -> dict:
    """Build the scene described by job.json, render it, save render.npy."""
    job = Path(job_dir)
    spec = json.loads((job / "job.json").read_text())
    lay = spec["layout"]
    scene = tiles_scene(lay)
    image = float_image("cn_queries", np.load(job / "queries.npy"))
    shader_text = text_datablock("cellular_noise.osl", spec["shader"])
    selector_text = text_datablock("probe_select.osl", spec["selector"])
    if spec["constant_settings"]:
        materials = [_material(f"cn_{i}", image, shader_text, selector_text, settings)
                     for i, settings in enumerate(spec["settings"])]
    else:
        materials = [_material("cn_all", image, shader_text, selector_text, None,
                               spec.get("strings", {}))]
    tiles_object(scene, lay, spec["faces"], materials, len(GROUPS))
    return {"render_seconds": render_tiles(scene, lay, job)}


def render_job(job_dir: str, materials_of) -> dict:
    """A probe job of other nodes than ours (Blender's Voronoi, its Noise Texture):
    ``materials_of(spec, image, selector_text)`` makes one material per case from the
    job's spec, the query image and the selector's Text; renders them as ``render``
    does."""
    job = Path(job_dir)
    spec = json.loads((job / "job.json").read_text())
    lay = spec["layout"]
    scene = tiles_scene(lay)
    image = float_image("cn_queries", np.load(job / "queries.npy"))
    selector_text = text_datablock("probe_select.osl", spec["selector"])
    tiles_object(scene, lay, spec["faces"], materials_of(spec, image, selector_text), len(GROUPS))
    return {"render_seconds": render_tiles(scene, lay, job), "version": list(bpy.app.version[:2])}


def tiles_scene(lay):
    """An exact-float Cycles scene of the layout's size."""
    return cycles_scene.configure(cycles_scene.empty_file(), lay["width"], lay["height"], exact=True)


def render_tiles(scene, lay, job: Path, stem: str = "render", render=None) -> float:
    """Frame the tiles (one pixel per unit), render to <stem>.exr, save the pixels as
    <stem>.npy; the render's seconds. ``render``: a callable doing the render instead."""
    cycles_scene.ortho_camera(scene, ortho_scale=max(lay["width"], lay["height"]),
                              location=(lay["width"] / 2, lay["height"] / 2, 10.0),
                              name=f"{stem}_camera")
    out_path = str(job / f"{stem}.exr")
    cycles_scene.float_exr_output(scene, out_path)
    start = time.perf_counter()
    (render or (lambda: bpy.ops.render.render(write_still=True, scene=scene.name)))()
    seconds = time.perf_counter() - start
    np.save(job / f"{stem}.npy", cycles_scene.read_float_pixels(out_path))
    return seconds


def query_sockets(nodes, links, image):
    """The query image read at each pixel: (Color = Vector, Alpha = W) sockets."""
    coords = nodes.new("ShaderNodeTexCoord")
    texture = nodes.new("ShaderNodeTexImage")
    texture.image = image
    texture.interpolation = "Closest"
    texture.extension = "EXTEND"
    links.new(coords.outputs["Window"], texture.inputs["Vector"])
    return texture.outputs["Color"], texture.outputs["Alpha"]


def float_image(name, texels):
    height, width, _ = texels.shape
    image = bpy.data.images.new(name, width, height, alpha=True, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    image.alpha_mode = "CHANNEL_PACKED"
    image.pixels.foreach_set(np.ascontiguousarray(texels, dtype=np.float32).ravel())
    image.pack()
    return image


def text_datablock(name, body):
    text = bpy.data.texts.new(name)
    text.write(body)
    return text


def script_node(nodes, text):
    node = nodes.new("ShaderNodeScript")
    node.mode = "INTERNAL"
    node.script = text
    compile_or_raise(node)
    return node


def attribute_node(nodes, name):
    node = nodes.new("ShaderNodeAttribute")
    node.attribute_type = "GEOMETRY"
    node.attribute_name = name
    return node


def attribute_value(nodes, links, name):
    """A FLOAT face attribute's value, exactly: the Attribute node fills its colour with
    three copies of it and its Fac is their average, (x + x + x) * 0.33333334 in float32,
    which is not x for many x (2.2 becomes 2.2000003); its Vector's X is x."""
    separate = nodes.new("ShaderNodeSeparateXYZ")
    links.new(attribute_node(nodes, name).outputs["Vector"], separate.inputs["Vector"])
    return separate.outputs["X"]


def _math(nodes, links, node_type, operation, a, b):
    node = nodes.new(node_type)
    node.operation = operation
    links.new(a, node.inputs[0])
    links.new(b, node.inputs[1])
    return node.outputs[0]


def _poisoned(nodes, links, value, prefix, vector):
    """value + (a * a) * m, from face attributes: + 0 normally, +-inf or NaN on demand."""
    kind, out = ("ShaderNodeVectorMath", "Vector") if vector else ("ShaderNodeMath", "Fac")
    a = attribute_node(nodes, prefix + ("a" if vector else "wa")).outputs[out]
    m = attribute_node(nodes, prefix + ("m" if vector else "wm")).outputs[out]
    square = _math(nodes, links, kind, "MULTIPLY", a, a)
    poison = _math(nodes, links, kind, "MULTIPLY", square, m)
    return _math(nodes, links, kind, "ADD", value, poison)


def _material(name, image, shader_text, selector_text, settings, strings=None):
    """Image -> (poison) -> cellular_noise -> selector -> emission."""
    material = bpy.data.materials.new(name)
    if hasattr(material, "use_nodes") and not material.node_tree:
        material.use_nodes = True
    tree = material.node_tree
    nodes, links = tree.nodes, tree.links
    nodes.clear()
    color, alpha = query_sockets(nodes, links, image)
    vector = _poisoned(nodes, links, color, "cn_poison_", True)
    w = _poisoned(nodes, links, alpha, "cn_poison_", False)
    noise = script_node(nodes, shader_text)
    links.new(vector, noise.inputs["Vector"])
    links.new(w, noise.inputs["W"])
    for input_name, kind in SETTINGS.items():
        socket = noise.inputs[input_name]
        if kind == "string":  # typed on the node (shared_strings when one material serves all)
            socket.default_value = (strings or {}).get(input_name, "") if settings is None \
                else settings[input_name]
        elif settings is None:
            links.new(attribute_node(nodes, f"cn_{input_name}").outputs["Vector"]
                      if kind == "vector" else attribute_value(nodes, links, f"cn_{input_name}"),
                      socket)
        else:
            socket.default_value = settings[input_name]
    select = script_node(nodes, selector_text)
    links.new(attribute_node(nodes, "cn_group").outputs["Fac"], select.inputs["Group"])
    links.new(vector, select.inputs["VectorIn"])
    links.new(w, select.inputs["WIn"])
    for output_name in ("Distance", "Color", "Position", "OutW", "Random", "Radius"):
        links.new(noise.outputs[output_name], select.inputs[output_name])
    for input_name in ("Dimensions", "Feature"):  # the ints the node saw, as floats
        seen = nodes.new("ShaderNodeMath")
        seen.operation = "ADD"
        seen.inputs[1].default_value = 0.0
        if settings is None:
            links.new(attribute_value(nodes, links, f"cn_{input_name}"), seen.inputs[0])
        else:
            seen.inputs[0].default_value = settings[input_name]
        links.new(seen.outputs[0], select.inputs[input_name])
    emit(nodes, links, select.outputs["Out"])
    return material


# Where each output of a Cellular Noise node goes on the selector (the group's "W" output
# is OutW there).
SELECTOR_INPUT = {"Distance": "Distance", "Color": "Color", "Position": "Position",
                  "W": "OutW", "Random": "Random", "Radius": "Radius"}


def node_input(node, name):
    """A group node's input by name, by iteration: names repeat between kinds and 5.x
    skips some in lookups by name."""
    return next(s for s in node.inputs if s.name == name)


def select_node_outputs(tree, node, selector_text, emitted):
    """The selector, fed by a Cellular Noise node's outputs and the face attribute of
    its group, into ``emitted``; returns it (its VectorIn and WIn are the caller's)."""
    select = script_node(tree.nodes, selector_text)
    for output in node.outputs:
        if output.name in SELECTOR_INPUT:
            tree.links.new(output, select.inputs[SELECTOR_INPUT[output.name]])
    tree.links.new(attribute_node(tree.nodes, "cn_group").outputs["Fac"], select.inputs["Group"])
    tree.links.new(select.outputs["Out"], emitted)
    return select


def emit(nodes, links, socket):
    """socket -> Emission (strength 1) -> Material Output: the colour read back exactly."""
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Strength"].default_value = 1.0
    links.new(socket, emission.inputs["Color"])
    output = nodes.new("ShaderNodeOutputMaterial")
    links.new(emission.outputs["Emission"], output.inputs["Surface"])


def tiles_object(scene, lay, faces, materials, groups):
    """One quad per (combination, group), pixel-aligned (1 pixel = 1 unit)."""
    tile = lay["tile"]
    n_faces = len(faces["cn_group"])
    verts, polys = [], []
    for block in range(n_faces):
        x0, y0 = block_origin(block, lay)
        base = len(verts)
        verts += [(x0, y0, 0), (x0 + tile, y0, 0), (x0 + tile, y0 + tile, 0), (x0, y0 + tile, 0)]
        polys.append((base, base + 1, base + 2, base + 3))
    mesh = bpy.data.meshes.new("cn_tiles")
    mesh.from_pydata(verts, [], polys)
    for name, values in faces.items():
        values = np.asarray(values, dtype=np.float32)
        is_vector = values.ndim == 2
        attr = mesh.attributes.new(name, "FLOAT_VECTOR" if is_vector else "FLOAT", "FACE")
        attr.data.foreach_set("vector" if is_vector else "value", values.ravel())
    for material in materials:
        mesh.materials.append(material)
    if len(materials) > 1:
        mesh.polygons.foreach_set("material_index", np.arange(n_faces) // groups)
    mesh.update()
    obj = bpy.data.objects.new("cn_tiles", mesh)
    scene.collection.objects.link(obj)
