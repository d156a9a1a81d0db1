"""Shared bpy-script code for the add-on tests (no tests here).

``SCENE`` is prepended to test scripts: a tiny Cycles scene (orthographic camera on a
plane showing an emission shader) and a float read-back of the rendered pixels.
"""
from bpy_runner import run_bpy

SCENE = r'''
import os, numpy as np

def register_addon():
    """Register the add-on from the repository (it unregisters itself at exit, see
    addon.register: bpy 4.5 as a module would hang)."""
    import addon
    addon.register()
    return addon

def setup_scene(size=24):
    """A plane filling an orthographic view, Cycles CPU with OSL, few samples."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = 'CYCLES'
    scene.cycles.shading_system = True
    scene.cycles.device = 'CPU'
    scene.cycles.samples = 1
    scene.cycles.filter_width = 0.01
    scene.render.resolution_x = scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.view_settings.view_transform = 'Standard'
    bpy.ops.mesh.primitive_plane_add(size=2)
    plane = bpy.context.object
    bpy.ops.object.camera_add(location=(0, 0, 3))
    scene.camera = bpy.context.object
    scene.camera.data.type = 'ORTHO'
    scene.camera.data.ortho_scale = 2
    return scene, plane

def emission_material(obj, name="Cellular"):
    """A material on obj whose surface emits what gets linked into the returned socket."""
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True  # 4.5; 5.x materials come with a tree
    obj.data.materials.clear()
    obj.data.materials.append(mat)
    tree = mat.node_tree
    for node in list(tree.nodes):
        if node.bl_idname != 'ShaderNodeOutputMaterial':
            tree.nodes.remove(node)
    emit = tree.nodes.new('ShaderNodeEmission')
    tree.links.new(emit.outputs[0], tree.nodes['Material Output'].inputs['Surface'])
    return tree, emit.inputs['Color']

def render_pixels(scene, name="frame"):
    """Render and return the float RGB pixels (32-bit EXR, so exact comparisons hold)."""
    settings = scene.render.image_settings
    if hasattr(settings, 'media_type'):
        settings.media_type = 'IMAGE'  # Blender 5 asks for the media type first
    settings.file_format = 'OPEN_EXR'
    settings.color_depth = '32'
    scene.render.filepath = os.path.join(os.getcwd(), name + ".exr")
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(scene.render.filepath)
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(image.size[1], image.size[0], 4)[..., :3]
    bpy.data.images.remove(image)
    return pixels

def stats(pixels):
    return {"mean": float(pixels.mean()), "std": float(pixels.std()), "finite": bool(np.isfinite(pixels).all())}
'''


def run_scene(code: str, timeout: float = 180, **kwargs) -> list:
    """run_bpy with SCENE's helpers defined (and a timeout that fails fast on a hang)."""
    return run_bpy(SCENE + "\n" + code, timeout=timeout, **kwargs)
