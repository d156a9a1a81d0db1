"""The one Cycles scene set-up for running OSL (runs inside bpy).

Used by the probe (tests/probe/), the add-on tests (tests/bpy_side/), the benchmark
(renders/bench/graph.py), scripts.measure_compile and the showcase scenes (renders/scenes.py): Cycles on the CPU with Open
Shading Language, a fixed sample count without adaptive sampling or denoising, and an
orthographic camera looking down at the XY plane.
"""
from __future__ import annotations

import bpy


def configure(scene, width: int, height: int | None = None, *, samples: int = 1,
              osl: bool = True, persistent_data: bool = False, exact: bool = False):
    """Make ``scene`` render with Cycles on the CPU, OSL on (or SVM), ``samples`` samples.

    ``persistent_data`` keeps the compiled shaders between renders: without it every
    render optimises and JIT-compiles the OSL again (docs/design.md#jit-per-render).
    ``exact`` makes an emission shader's value reach the film unchanged: no pixel
    filter, no dither, the Standard view transform, no bounces (read back from a 32-bit
    EXR, see ``float_exr_output``)."""
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    cycles.shading_system = osl
    cycles.samples = samples
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.max_bounces = 0
    scene.render.resolution_x = width
    scene.render.resolution_y = width if height is None else height
    scene.render.resolution_percentage = 100
    scene.render.use_persistent_data = persistent_data
    if exact:
        cycles.seed = 0
        cycles.filter_width = 0.01
        scene.render.dither_intensity = 0.0
        view = scene.view_settings
        view.view_transform, view.look, view.exposure, view.gamma = "Standard", "None", 0.0, 1.0
    return scene


def image_output(scene, file_format: str, color_depth: str, color_mode: str = "RGB"):
    """The scene's still-image output format; returns its image settings."""
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):
        settings.media_type = "IMAGE"  # Blender 5 asks for the media type first
    settings.file_format = file_format
    settings.color_depth = color_depth
    settings.color_mode = color_mode
    return settings


def float_exr_output(scene, path: str):
    """Renders with write_still go to ``path`` as a 32-bit float RGB EXR (exact floats)."""
    image_output(scene, "OPEN_EXR", "32").exr_codec = "ZIP"
    scene.render.filepath = path


def render_float_pixels(scene, path: str):
    """Render to the EXR ``path`` and return its (height, width, 3) float32 pixels."""
    float_exr_output(scene, path)
    bpy.ops.render.render(write_still=True, scene=scene.name)
    return read_float_pixels(path)


def read_float_pixels(path: str):
    """The (height, width, 3) float32 pixels of an EXR, as stored."""
    import numpy as np
    image = bpy.data.images.load(path)
    image.colorspace_settings.name = "Non-Color"
    pixels = np.empty(image.size[0] * image.size[1] * image.channels, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    pixels = pixels.reshape(image.size[1], image.size[0], image.channels)[:, :, :3]
    bpy.data.images.remove(image)
    return pixels


def ortho_camera(scene, *, ortho_scale: float = 2.0, location=(0.0, 0.0, 5.0), name: str = "camera"):
    """An orthographic camera looking down -Z, made the scene's camera."""
    camera = bpy.data.objects.new(name, bpy.data.cameras.new(name))
    camera.data.type = "ORTHO"
    camera.data.ortho_scale = ortho_scale
    camera.location = location
    scene.collection.objects.link(camera)
    scene.camera = camera
    return camera


def plane(scene, material=None, *, name: str = "plane", size: float = 2.0):
    """A square of side ``size`` centred at the origin in the XY plane."""
    h = size / 2
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(-h, -h, 0), (h, -h, 0), (h, h, 0), (-h, h, 0)], [], [(0, 1, 2, 3)])
    if material is not None:
        mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(obj)
    return obj


def emission_material(name: str = "Cellular"):
    """A material whose surface emits what is linked into the returned Color socket
    (returns the material, its node tree and that socket)."""
    material = bpy.data.materials.new(name)
    if material.node_tree is None:
        material.use_nodes = True  # 4.5; 5.x materials come with a tree
    tree = material.node_tree
    tree.nodes.clear()
    emission = tree.nodes.new("ShaderNodeEmission")
    output = tree.nodes.new("ShaderNodeOutputMaterial")
    tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
    return material, tree, emission.inputs["Color"]


def empty_file():
    """Factory settings with no objects; returns the scene."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene

