"""The two showcase scenes of the paper's Figure 1, built by Python from an empty file.

* rock: a displaced, subdivided boulder whose mineral grains (F1 at three octaves) and
  cracks (F2-F1 at two octaves) drive its colour, roughness and bump;
* flake: a curved metallic-paint panel whose small cells tilt each flake's normal and
  tint it, under a glossy clear coat.

Each scene has a uniform and an adaptive variant that differ only in the Grid setting of
every Cellular Noise node (camera, light and materials are shared). Needs bpy; the node
comes from the repository's add-on package (``addon.new_node``), which builds a plain
node group around an internal OSL Script node, so saved files render without the add-on.

The farm's animations (``renders/catalogue.py``: ANIMATIONS) are these scenes with a
motion keyframed in the file: the rock turns on a turntable; the flake's cells are 4D
and their W advances, so the sparkle changes as the flakes move through the fourth axis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import bmesh
import bpy
from mathutils import Vector

import addon
from renders import cycles_scene
from renders.catalogue import ANIMATIONS, DENSITY_SCENE, DENSITY_VARIANTS, SCENES, VARIANTS
from renders.gray_png import ROCK_MASK

# Settings of the adaptive grid, shared by both scenes.
ADAPTIVE_INPUTS = {"Max Depth": 2, "Split Probability": 0.5, "Density Offset": 1.0}
# The directed densities of the rock's density variants: every cell splits where the
# density is 1 (Split Probability 1), none where it is 0. Noise: a large-scale Noise
# Texture of the object coordinates, its contrast raised; painted: renders/data/
# rock_mask.png over the object's X and Y (-1.25..1.25 across the rock onto 0..1).
DENSITY_INPUTS = {
    "noise": ("NOISE", {"Max Depth": 2, "Split Probability": 1.0, "Noise Scale": 1.0,
                        "Noise Detail": 2.0, "Noise Contrast": 5.0}),
    "painted": ("IMAGE", {"Max Depth": 2, "Split Probability": 1.0, "Image Scale": 0.4,
                          "Image Offset": (0.5, 0.5, 0.0)}),
}


# --- Cellular Noise and small node helpers ----------------------------------------------

@dataclass
class Nodes:
    """A material's node tree with the variant's grid and a counter for per-node seeds."""
    tree: bpy.types.NodeTree
    grid: str
    seed: int
    dimensions: str = "3D"
    count: int = 0
    density: str = ""   # a key of DENSITY_INPUTS, or '' for the Linear density

    def new(self, kind: str, **inputs):
        node = self.tree.nodes.new(kind)
        set_inputs(node, inputs)
        return node

    def link(self, output, input_socket):
        self.tree.links.new(output, input_socket)

    def cellular(self, feature: str, vector, scale: float, **inputs):
        """A Cellular Noise node on this variant's grid; each node gets its own seed."""
        node = addon.new_node(self.tree, dimensions=self.dimensions, feature=feature,
                              grid=self.grid, hash="PCG")  # the same picture under 4.x and 5.x
        values = {"Scale": scale, "Seed": self.seed + 17 * self.count, **inputs}
        if self.grid == "ADAPTIVE":
            values = {**ADAPTIVE_INPUTS, **values}
        if self.density:
            density, density_inputs = DENSITY_INPUTS[self.density]
            addon.set_settings(node, density=density)
            values.update(density_inputs)
            if density == "IMAGE":
                addon.set_density_image(node, str(ROCK_MASK))
        set_inputs(node, values)
        self.link(vector, node.inputs["Vector"])
        self.count += 1
        return node

    def math(self, operation: str, a, b=None):
        """A Math node; ``a``/``b`` are sockets or numbers. Returns its output socket."""
        return self.operation("ShaderNodeMath", operation, a, b).outputs[0]

    def vector_math(self, operation: str, a, b=None):
        """A Vector Math node; ``b`` may be a number for SCALE. Returns its vector output."""
        node = self.operation("ShaderNodeVectorMath", operation, a)
        if b is not None:
            second = node.inputs["Scale"] if operation == "SCALE" else node.inputs[1]
            self.feed(second, b)
        return node.outputs["Vector"]

    def operation(self, kind: str, operation: str, *values):
        node = self.new(kind)
        node.operation = operation
        for socket, value in zip(node.inputs, values):
            self.feed(socket, value)
        return node

    def map_range(self, value, from_min, from_max, to_min=0.0, to_max=1.0):
        node = self.new("ShaderNodeMapRange", **{"From Min": from_min, "From Max": from_max,
                                                 "To Min": to_min, "To Max": to_max})
        node.clamp = True
        self.link(value, node.inputs["Value"])
        return node.outputs["Result"]

    def mix_color(self, blend: str, factor, a, b):
        """A colour Mix node (ShaderNodeMix, RGBA) with sockets or constants."""
        node = self.new("ShaderNodeMix")
        node.data_type = "RGBA"
        node.blend_type = blend
        for name, value in (("Factor", factor), ("A", a), ("B", b)):
            socket = next(s for s in node.inputs if s.name == name and s.enabled)
            self.feed(socket, value)
        return next(s for s in node.outputs if s.name == "Result" and s.enabled)

    def color_ramp(self, factor, stops):
        node = self.new("ShaderNodeValToRGB")
        elements = node.color_ramp.elements
        while len(elements) < len(stops):
            elements.new(0.5)
        for element, (position, color) in zip(elements, stops):
            element.position = position
            element.color = (*color, 1.0)
        self.link(factor, node.inputs["Fac"])
        return node.outputs["Color"]

    def feed(self, socket, value):
        if value is None:
            return
        if isinstance(value, bpy.types.NodeSocket):
            self.link(value, socket)
        else:
            socket.default_value = value


def set_inputs(node, values: dict):
    for name, value in values.items():
        node.inputs[name].default_value = value


def principled(nodes: Nodes, **inputs):
    """A Principled BSDF wired to the material output; inputs are sockets or constants."""
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    for name, value in inputs.items():
        nodes.feed(bsdf.inputs[name], value)
    output = nodes.new("ShaderNodeOutputMaterial")
    nodes.link(bsdf.outputs["BSDF"], output.inputs["Surface"])
    return bsdf


def new_material(name: str, grid: str, seed: int, dimensions: str = "3D",
                 density: str = "") -> tuple[bpy.types.Material, Nodes]:
    material = bpy.data.materials.new(name)
    if hasattr(material, "use_nodes") and not material.node_tree:
        material.use_nodes = True  # Blender 4.5; new materials already have a tree in 5.x
    material.node_tree.nodes.clear()
    return material, Nodes(material.node_tree, grid, seed, dimensions, density=density)


def object_coordinates(nodes: Nodes):
    return nodes.new("ShaderNodeTexCoord").outputs["Object"]


# --- rock -------------------------------------------------------------------------------

MINERAL_PALETTE = [  # granite: dark biotite, grey quartz, pink and white feldspar
    (0.00, (0.02, 0.018, 0.017)), (0.30, (0.16, 0.155, 0.15)),
    (0.60, (0.36, 0.18, 0.12)), (0.85, (0.55, 0.52, 0.48))]
GRAIN_SCALES = (4.0, 9.0, 21.0)   # three octaves of mineral grains (F1)
CRACK_SCALES = (2.5, 6.0)         # two octaves of cracks (F2-F1)


def rock_material(grid: str, seed: int, dimensions: str = "3D",
                  density: str = "") -> bpy.types.Material:
    material, nodes = new_material("Rock", grid, seed, dimensions, density)
    coords = object_coordinates(nodes)
    grains = [nodes.cellular("F1", coords, scale) for scale in GRAIN_SCALES]
    cracks = [nodes.cellular("F2_F1", coords, scale) for scale in CRACK_SCALES]
    crack = crack_mask(nodes, cracks)
    color = mineral_color(nodes, grains, crack)
    roughness = nodes.math("MAXIMUM", nodes.map_range(grains[1].outputs["Random"], 0, 1, 0.35, 0.8),
                           crack)
    bump = nodes.new("ShaderNodeBump", Strength=0.6, Distance=0.03)
    nodes.link(rock_height(nodes, grains, crack), bump.inputs["Height"])
    principled(nodes, **{"Base Color": color, "Roughness": roughness,
                         "Normal": bump.outputs["Normal"]})
    return material


def crack_mask(nodes: Nodes, cracks) -> bpy.types.NodeSocket:
    """1 on the thin borders between cells (small F2-F1), 0 inside; octaves combined."""
    masks = [nodes.map_range(c.outputs["Distance"], 0.0, 0.05 + 0.02 * i, 1.0, 0.0)
             for i, c in enumerate(cracks)]
    return nodes.math("MAXIMUM", masks[0], nodes.math("MULTIPLY", masks[1], 0.6))


def mineral_color(nodes: Nodes, grains, crack):
    """Each coarse grain picks a mineral; finer octaves vary it; cracks darken it."""
    base = nodes.color_ramp(grains[0].outputs["Random"], MINERAL_PALETTE)
    speckle = nodes.color_ramp(grains[1].outputs["Random"], MINERAL_PALETTE)
    color = nodes.mix_color("MIX", 0.3, base, speckle)
    fine = nodes.map_range(grains[2].outputs["Random"], 0, 1, 0.75, 1.1)
    color = nodes.mix_color("MULTIPLY", 1.0, color, fine)
    return nodes.mix_color("MIX", crack, color, (0.02, 0.018, 0.016, 1.0))


def rock_height(nodes: Nodes, grains, crack):
    """Grains bulge (1 - F1 at falling amplitudes) and cracks cut grooves."""
    height = None
    for octave, grain in enumerate(grains):
        bulge = nodes.math("MULTIPLY", nodes.math("SUBTRACT", 1.0, grain.outputs["Distance"]),
                           0.5 ** octave)
        height = bulge if height is None else nodes.math("ADD", height, bulge)
    return nodes.math("SUBTRACT", height, nodes.math("MULTIPLY", crack, 0.8))


def rock_object(material) -> bpy.types.Object:
    """An icosphere flattened and displaced by a cloud texture, subdivided smooth."""
    mesh = bpy.data.meshes.new("Rock")
    bm = bmesh.new()
    bmesh.ops.create_icosphere(bm, subdivisions=5, radius=1.0)
    bm.to_mesh(mesh)
    bm.free()
    rock = new_object("Rock", mesh, material, location=(0, 0, 0.55), scale=(1.25, 1.0, 0.7))
    texture = bpy.data.textures.new("RockShape", type="CLOUDS")
    texture.noise_scale = 0.7
    texture.noise_depth = 4
    displace = rock.modifiers.new("Displace", "DISPLACE")
    displace.texture = texture
    displace.texture_coords = "LOCAL"
    displace.strength = 0.45
    displace.mid_level = 0.5
    rock.modifiers.new("Smooth", "SUBSURF").levels = 1
    return rock


# --- flake ------------------------------------------------------------------------------

PAINT_COLOR = (0.35, 0.02, 0.015, 1.0)   # deep red metallic
FLAKE_SCALE = 45.0                       # cells per metre of the panel
FLAKE_TILT = 0.35                        # how far a flake's normal leans


def flake_material(grid: str, seed: int, dimensions: str = "3D") -> bpy.types.Material:
    material, nodes = new_material("Flake", grid, seed, dimensions)
    flakes = nodes.cellular("F1", object_coordinates(nodes), FLAKE_SCALE)
    principled(nodes, **{"Base Color": flake_tint(nodes, flakes), "Metallic": 1.0,
                         "Roughness": 0.3, "Normal": flake_normal(nodes, flakes),
                         "Coat Weight": 1.0, "Coat Roughness": 0.02, "Coat IOR": 1.5})
    return material


def flake_normal(nodes: Nodes, flakes):
    """The surface normal leaned towards the flake's random direction (Color - 0.5)."""
    centred = nodes.vector_math("SUBTRACT", flakes.outputs["Color"], (0.5, 0.5, 0.5))
    lean = nodes.vector_math("SCALE", centred, 2.0 * FLAKE_TILT)
    normal = nodes.new("ShaderNodeNewGeometry").outputs["Normal"]
    return nodes.vector_math("NORMALIZE", nodes.vector_math("ADD", normal, lean))


def flake_tint(nodes: Nodes, flakes):
    """Each flake shifts the paint's hue and brightness a little."""
    tint = nodes.new("ShaderNodeHueSaturation", Color=PAINT_COLOR)
    nodes.link(nodes.map_range(flakes.outputs["Random"], 0, 1, 0.47, 0.53), tint.inputs["Hue"])
    nodes.link(nodes.map_range(flakes.outputs["Random"], 0, 1, 0.5, 1.4), tint.inputs["Value"])
    return tint.outputs["Color"]


def flake_object(material) -> bpy.types.Object:
    """A curved panel: a quarter cylinder seen from outside, smooth shaded."""
    radius, angle, height, segments = 1.4, math.radians(110), 1.5, 96
    verts = []
    for i in range(segments + 1):
        a = -angle / 2 + angle * i / segments
        verts += [(radius * math.sin(a), -radius * math.cos(a), z) for z in (0.0, height)]
    faces = [(2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1) for i in range(segments)]
    mesh = bpy.data.meshes.new("Panel")
    mesh.from_pydata(verts, [], faces)
    return new_object("Panel", mesh, material, location=(0, 0.9, 0.05))


# --- shared stage: ground, sky, sun, camera, render settings ----------------------------

@dataclass(frozen=True)
class SceneSpec:
    material: Callable[[str, int, str], bpy.types.Material]  # (grid, seed, dimensions)
    subject: Callable[[bpy.types.Material], bpy.types.Object]
    camera_location: tuple[float, float, float]
    camera_target: tuple[float, float, float]
    focal_length: float


SPECS = {
    "rock": SceneSpec(rock_material, rock_object, (3.2, -3.6, 2.1), (0, 0, 0.45), 55.0),
    "flake": SceneSpec(flake_material, flake_object, (2.4, -4.6, 2.2), (0, 0.4, 0.7), 50.0),
}


def build(scene_name: str, variant: str, seed: int = 0,
          dimensions: str = "3D") -> bpy.types.Scene:
    """Empty the file and build ``scene_name`` ('rock' | 'flake') in ``variant``, its
    Cellular Noise nodes in ``dimensions`` (the stills are 3D)."""
    density_still = scene_name == DENSITY_SCENE and variant in DENSITY_VARIANTS
    if scene_name not in SPECS or not (variant in VARIANTS or density_still):
        raise ValueError(f"unknown scene/variant {scene_name!r}/{variant!r}: "
                         f"scenes {SCENES}, variants {VARIANTS} (and {DENSITY_VARIANTS} "
                         f"of the {DENSITY_SCENE})")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.name = f"{scene_name}_{variant}"
    spec = SPECS[scene_name]
    grid = "UNIFORM" if variant == "uniform" else "ADAPTIVE"
    extra = {"density": variant} if density_still else {}
    spec.subject(spec.material(grid, seed, dimensions, **extra))
    add_ground()
    add_sky(scene)
    add_sun()
    add_camera(scene, spec)
    return scene


def new_object(name, mesh, material, location=(0, 0, 0), scale=(1, 1, 1)):
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    obj.scale = scale
    bpy.context.scene.collection.objects.link(obj)
    for polygon in mesh.polygons:
        polygon.use_smooth = True
    return obj


def add_ground():
    mesh = bpy.data.meshes.new("Ground")
    size = 30.0
    mesh.from_pydata([(-size, -size, 0), (size, -size, 0), (size, size, 0), (-size, size, 0)],
                     [], [(0, 1, 2, 3)])
    material, nodes = new_material("Ground", "UNIFORM", 0)
    principled(nodes, **{"Base Color": (0.09, 0.085, 0.08, 1.0), "Roughness": 0.9})
    new_object("Ground", mesh, material)


def sky_type() -> str:
    """A physical sky both versions have: Nishita (4.5) or its successors (5.x)."""
    available = [item.identifier for item in
                 bpy.types.ShaderNodeTexSky.bl_rna.properties["sky_type"].enum_items]
    for name in ("NISHITA", "MULTIPLE_SCATTERING", "SINGLE_SCATTERING", "HOSEK_WILKIE"):
        if name in available:
            return name
    return available[0]


SUN_ELEVATION = math.radians(35)
SUN_AZIMUTH = math.radians(-40)


def add_sky(scene):
    world = bpy.data.worlds.new("Sky")
    scene.world = world
    if hasattr(world, "use_nodes") and not world.node_tree:
        world.use_nodes = True
    tree = world.node_tree
    tree.nodes.clear()
    sky = tree.nodes.new("ShaderNodeTexSky")
    sky.sky_type = sky_type()
    for name, value in (("sun_disc", False), ("sun_elevation", SUN_ELEVATION),
                        ("sun_rotation", SUN_AZIMUTH)):
        if hasattr(sky, name):
            setattr(sky, name, value)
    background = tree.nodes.new("ShaderNodeBackground")
    background.inputs["Strength"].default_value = 0.06
    output = tree.nodes.new("ShaderNodeOutputWorld")
    tree.links.new(sky.outputs["Color"], background.inputs["Color"])
    tree.links.new(background.outputs["Background"], output.inputs["Surface"])


def add_sun():
    sun = bpy.data.lights.new("Sun", "SUN")
    sun.energy = 4.5
    sun.angle = math.radians(1.5)
    sun.color = (1.0, 0.95, 0.88)
    obj = bpy.data.objects.new("Sun", sun)
    obj.rotation_euler = (math.pi / 2 - SUN_ELEVATION, 0.0, SUN_AZIMUTH + math.pi / 2)
    bpy.context.scene.collection.objects.link(obj)


def add_camera(scene, spec: SceneSpec):
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    camera.data.lens = spec.focal_length
    camera.location = spec.camera_location
    direction = Vector(spec.camera_target) - Vector(spec.camera_location)
    camera.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(camera)
    scene.camera = camera


def configure_render(scene, width: int, height: int, samples: int):
    """Cycles on the CPU with OSL, fixed sampling seed, no denoising, AgX (or Filmic)."""
    cycles_scene.configure(scene, width, height, samples=samples)
    cycles = scene.cycles
    cycles.seed = 0
    cycles.use_animated_seed = False
    cycles.max_bounces = 4
    scene.frame_start = scene.frame_end = scene.frame_current = 1  # a still: -a renders one
    transforms = [i.identifier for i in
                  scene.view_settings.bl_rna.properties["view_transform"].enum_items]
    scene.view_settings.view_transform = "AgX" if "AgX" in transforms else "Filmic"
    scene.view_settings.look = "None"
    cycles_scene.image_output(scene, "PNG", "8")


# --- animations for the farm ------------------------------------------------------------

def build_animation(name: str, seed: int = 0) -> bpy.types.Scene:
    """Empty the file and build the animation ``name`` of catalogue.ANIMATIONS, its
    motion keyframed; call ``configure_render`` and then ``set_frame_range`` on it."""
    if name not in ANIMATIONS:
        raise ValueError(f"unknown animation {name!r}: animations {tuple(ANIMATIONS)}")
    animation = ANIMATIONS[name]
    scene = build(animation.scene, animation.variant, seed, animation.dimensions)
    scene.name = name
    MOTIONS[name](scene, animation)
    return scene


def set_frame_range(scene, name: str):
    """The animation's frames and rate (``configure_render`` makes every scene a still)."""
    animation = ANIMATIONS[name]
    scene.frame_start, scene.frame_end = animation.first_frame, animation.last_frame
    scene.frame_current = animation.first_frame
    scene.render.fps, scene.render.fps_base = animation.fps, 1.0


def turn_rock(scene, animation):
    """One turn about the vertical axis; the frame after the last equals the first, so
    the turntable loops without a repeated frame."""
    rock = bpy.data.objects["Rock"]
    end = animation.last_frame + 1
    for frame, angle in ((animation.first_frame, 0.0), (end, 2 * math.pi)):
        rock.rotation_euler.z = angle
        rock.keyframe_insert("rotation_euler", index=2, frame=frame)
    set_linear(rock.animation_data)


W_CELLS_PER_SECOND = 1.0  # how fast the flakes move through W


def advance_w(scene, animation):
    """The W input of every Cellular Noise node of the panel advances steadily (W is in
    the node's scaled units: Scale cells per unit, as Vector)."""
    material = bpy.data.materials["Flake"]
    nodes = [n for n in material.node_tree.nodes if n.bl_idname == "ShaderNodeGroup"
             and "W" in n.inputs]
    if not nodes:
        raise RuntimeError("the flake material has no Cellular Noise node with a W input")
    seconds = (animation.last_frame + 1 - animation.first_frame) / animation.fps
    for node in nodes:
        socket = node.inputs["W"]
        scale = node.inputs["Scale"].default_value
        for frame, w in ((animation.first_frame, 0.0),
                         (animation.last_frame + 1, W_CELLS_PER_SECOND * seconds / scale)):
            socket.default_value = w
            socket.keyframe_insert("default_value", frame=frame)
    set_linear(material.node_tree.animation_data)


def set_linear(animation_data):
    """Linear interpolation on every keyframe of an action (steady motion), whether the
    action keeps its curves directly (4.5) or in layered channel bags (5.x)."""
    action = animation_data.action
    for curve in action_fcurves(action, animation_data):
        for key in curve.keyframe_points:
            key.interpolation = "LINEAR"


def action_fcurves(action, animation_data):
    slot = getattr(animation_data, "action_slot", None)
    if slot is not None and getattr(action, "layers", None):
        from bpy_extras import anim_utils
        return anim_utils.action_get_channelbag_for_slot(action, slot).fcurves
    return action.fcurves


MOTIONS = {"rock": turn_rock, "flake": advance_w}
