# SPDX-License-Identifier: GPL-3.0-or-later
"""What the artist touches: Add > Texture entry, sidebar panel, header warning, operators."""
from __future__ import annotations

import bpy
from bpy.props import BoolProperty, EnumProperty

from . import (api, density_image, diagnostics, fallback, group_builder, node_settings, recognise,
               voronoi_replace)
from .recognise import find_socket
from .vocabulary import (DIMENSIONS, MENU_SETTINGS, NOISE_DETAIL, NOISE_LACUNARITY,
                         NOISE_ROUGHNESS, NOISE_SCALE, is_shown)

ICONS = {"ERROR": "ERROR", "WARNING": "ERROR", "INFO": "INFO"}


def _edit_tree(context):
    space = context.space_data
    if space is None or space.type != "NODE_EDITOR" or space.tree_type != "ShaderNodeTree":
        return None
    return space.edit_tree


def _active_cellular_node(context):
    tree = _edit_tree(context)
    node = tree.nodes.active if tree is not None else None
    return node if recognise.is_cellular_node(node) else None


def _tree_uses_node(tree) -> bool:
    return tree is not None and any(True for _ in recognise.iter_cellular_nodes([tree]))


class CELLULAR_NOISE_OT_add_node(bpy.types.Operator):
    """Add a Cellular Noise texture node (fast, adaptive Voronoi in Cycles OSL)"""
    bl_idname = "node.cellular_noise_add"
    bl_label = "Cellular Noise"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _edit_tree(context) is not None

    def execute(self, context):
        tree = _edit_tree(context)
        for node in tree.nodes:
            node.select = False
        try:
            node = api.new_node(tree)
        except api.ShaderCompileError as error:
            self.report({"ERROR"}, error.message)
            node = error.node
        except (FileNotFoundError, ValueError) as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        node.location = context.space_data.cursor_location
        node.select = True
        tree.nodes.active = node
        for level, message in diagnostics.scene_problems(context.scene, context):
            self.report({"WARNING"}, message)
        return {"FINISHED"}

    def invoke(self, context, event):
        result = self.execute(context)
        if "FINISHED" in result:
            bpy.ops.node.translate_attach_remove_on_cancel("INVOKE_DEFAULT")
        return result


class CELLULAR_NOISE_OT_enable_osl(bpy.types.Operator):
    """Switch this scene to Cycles with Open Shading Language on the CPU, which runs Cellular Noise"""
    bl_idname = "scene.cellular_noise_enable_osl"
    bl_label = "Use Cycles OSL"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        changes = diagnostics.fix_scene(context.scene, context)
        self.report({"INFO"}, "Cellular Noise: " + (", ".join(changes) if changes else "the scene already runs OSL"))
        return {"FINISHED"}


class _ShaderRebuildOperator:
    """Shared part of Restore Shader and Recompile: find the group, rebuild, report."""
    bl_options = {"REGISTER", "UNDO"}

    group: bpy.props.StringProperty(
        name="Node Group", description="Cellular Noise node group to act on (empty: the active node's)")

    done_message = ""

    def rebuild(self, tree) -> tuple[bool, str]:
        raise NotImplementedError

    def refusal(self, tree) -> str:
        """Why this operator must leave the tree alone, or an empty string."""
        return ""

    def target_tree(self, context):
        if self.group:
            tree = bpy.data.node_groups.get(self.group)
            if not recognise.is_cellular_tree(tree):
                self.report({"ERROR"}, f"'{self.group}' is not a Cellular Noise node group")
                return None
            return tree
        node = _active_cellular_node(context)
        if node is None:
            self.report({"ERROR"}, "Select a Cellular Noise node first")
        return node.node_tree if node is not None else None

    def execute(self, context):
        tree = self.target_tree(context)
        if tree is None:
            return {"CANCELLED"}
        if refusal := self.refusal(tree):
            self.report({"ERROR"}, refusal)
            return {"CANCELLED"}
        try:
            ok, message = self.rebuild(tree)
        except (FileNotFoundError, api.ShaderCompileError) as error:
            ok, message = False, str(error)
        if ok:
            self.report({"INFO"}, self.done_message)
            return {"FINISHED"}
        self.report({"ERROR"}, f"Cellular Noise shader failed to compile: {message}")
        return {"CANCELLED"}


class CELLULAR_NOISE_OT_restore_shader(_ShaderRebuildOperator, bpy.types.Operator):
    """Replace the embedded shader text with the installed add-on's shader (undoes edits, restores a deleted text)"""
    bl_idname = "node.cellular_noise_restore_shader"
    bl_label = "Restore Shader"
    done_message = "Cellular Noise shader restored"

    def refusal(self, tree):
        if newer := recognise.newer_version_problem(tree):
            return f"This node was {newer}: update the extension instead of downgrading the node"
        return ""

    def rebuild(self, tree):
        return group_builder.refresh_tree(tree)


class CELLULAR_NOISE_OT_recompile(_ShaderRebuildOperator, bpy.types.Operator):
    """Compile the embedded shader text as it is now (after editing it) and re-link the node"""
    bl_idname = "node.cellular_noise_recompile"
    bl_label = "Recompile"
    done_message = "Cellular Noise shader compiled"

    def rebuild(self, tree):
        return group_builder.recompile_tree(tree)


# Noise Texture inputs that take the value (or the link) of the Cellular node's Noise inputs
PREVIEW_INPUTS = (("Vector", "Vector"), ("W", "W"), (NOISE_SCALE.socket, "Scale"),
                  (NOISE_DETAIL.socket, "Detail"), (NOISE_ROUGHNESS.socket, "Roughness"),
                  (NOISE_LACUNARITY.socket, "Lacunarity"))


def add_density_preview(node):
    """A Noise Texture beside ``node`` with its Noise density's settings and its Vector and
    W (values or links): its Fac is the noise the density is made of, at every point
    rather than at cell centres. Returns it."""
    tree = node.id_data
    noise = tree.nodes.new("ShaderNodeTexNoise")
    noise.label = f"{node.label or node.name}: Density Noise"
    noise.location = (node.location.x - 220, node.location.y + 260)
    noise.noise_dimensions = node_settings.get_settings(node)[DIMENSIONS.keyword]
    if hasattr(noise, "noise_type"):
        noise.noise_type = "FBM"
    if hasattr(noise, "normalize"):
        noise.normalize = True
    for ours, theirs in PREVIEW_INPUTS:
        source, target = find_socket(node.inputs, ours), noise.inputs.get(theirs)
        if source is None or target is None:
            continue
        if source.is_linked:
            tree.links.new(source.links[0].from_socket, target)
        elif ours != "Vector":  # an unlinked Vector: both take Generated coordinates
            target.default_value = source.default_value
    return noise


class CELLULAR_NOISE_OT_preview_density(bpy.types.Operator):
    """Add a Noise Texture with the Noise density's settings and inputs: view it to see where cells split"""
    bl_idname = "node.cellular_noise_preview_density"
    bl_label = "Add Density Preview"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _active_cellular_node(context) is not None

    def execute(self, context):
        node = _active_cellular_node(context)
        noise = add_density_preview(node)
        for other in node.id_data.nodes:
            other.select = False
        noise.select = True
        self.report({"INFO"}, "Added a Noise Texture with the density's settings (the density "
                              "is clamp(0.5 + Noise Offset + Noise Contrast x (Fac - 0.5)))")
        return {"FINISHED"}


def _draw_problems(layout, problems):
    for level, message in problems:
        row = layout.row()
        row.alert = level == "ERROR"
        row.label(text=message, icon=ICONS[level])


class CELLULAR_NOISE_PT_node(bpy.types.Panel):
    """Settings and health of the active Cellular Noise node (sidebar, Node tab)"""
    bl_idname = "NODE_PT_cellular_noise"
    bl_label = "Cellular Noise"
    bl_space_type = "NODE_EDITOR"
    bl_region_type = "UI"
    bl_category = "Node"

    @classmethod
    def poll(cls, context):
        return _tree_uses_node(_edit_tree(context))

    def draw(self, context):
        layout = self.layout
        scene_problems = diagnostics.scene_problems(context.scene, context)
        if scene_problems:
            box = layout.box()
            _draw_problems(box, scene_problems)
            box.operator(CELLULAR_NOISE_OT_enable_osl.bl_idname, icon="SHADING_RENDERED")
        node = _active_cellular_node(context)
        if node is None:
            layout.label(text="Select a Cellular Noise node to edit it")
            return
        column = layout.column()
        settings = node_settings.get_settings(node)
        for setting in MENU_SETTINGS:  # hidden as the node hides its socket (e.g. Distance in 1D)
            if is_shown(setting.shown_when, settings):
                column.prop(node, _prop_name(setting))
        if settings["grid"] == "ADAPTIVE" and settings["density"] == "IMAGE":
            column.prop(node.node_tree, density_image.KEY, text="Image")
            if node.node_tree.users > 1:
                column.label(text=f"Shared by the {node.node_tree.users} users of "
                                  f"'{node.node_tree.name}'", icon="INFO")
        if settings["grid"] == "ADAPTIVE" and settings["density"] == "NOISE":
            column.operator(CELLULAR_NOISE_OT_preview_density.bl_idname, icon="TEXTURE")
        if shown := fallback.differences(settings, bpy.app.version[0]):
            layout.label(text=shown, icon="INFO")  # what Material Preview and EEVEE show
        problems = diagnostics.node_problems(node)
        if problems:
            _draw_problems(layout.box(), problems)
        row = layout.row(align=True)
        row.operator(CELLULAR_NOISE_OT_recompile.bl_idname, icon="FILE_REFRESH")
        row.operator(CELLULAR_NOISE_OT_restore_shader.bl_idname, icon="LOOP_BACK")


HEADER_NOTICE = "Cellular Noise: Voronoi preview (no OSL)"


def draw_header_warning(self, context):
    """A notice in the shader editor's header while the scene shows Blender's Voronoi in
    the node's place; one click turns Cycles OSL on."""
    if not _tree_uses_node(_edit_tree(context)) or not diagnostics.scene_problems(context.scene, context):
        return
    row = self.layout.row()
    row.operator(CELLULAR_NOISE_OT_enable_osl.bl_idname, text=HEADER_NOTICE, icon="INFO")


def draw_add_menu_entry(self, context):
    self.layout.operator(CELLULAR_NOISE_OT_add_node.bl_idname, text="Cellular Noise", icon="TEXTURE")


OSL_WARNING = ("Cellular Noise runs its shader in Cycles with Open Shading Language on (CPU, or "
               "OptiX on the GPU); EEVEE, Material Preview and the other GPU back ends render "
               "Blender's Voronoi Texture in its place (approximate)")


def _selected_voronoi_nodes(tree) -> list:
    return [node for node in tree.nodes if node.select and voronoi_replace.is_voronoi_node(node)]


def replace_selected_voronoi(tree, make_local: bool = False) -> tuple[list, list[str], list[str]]:
    """Convert the selected Voronoi Texture nodes of ``tree`` (of a local copy of it, if it
    is linked and ``make_local``): (new nodes, changes, errors)."""
    converted, changes, errors = [], [], []
    for name in [node.name for node in _selected_voronoi_nodes(tree)]:
        node = tree.nodes[name]
        try:
            converted.append(voronoi_replace.replace_voronoi(node, changes, make_local=make_local))
            tree = converted[-1].id_data  # a local copy, once made, holds the other nodes
        except voronoi_replace.VoronoiConversionError as error:
            errors.append(str(error))  # it names the node
        except (api.ShaderCompileError, FileNotFoundError) as error:
            errors.append(getattr(error, "message", None) or f"'{name}': {error}")
    return converted, changes, errors


class CELLULAR_NOISE_OT_replace_voronoi(bpy.types.Operator):
    """Replace the selected Voronoi Texture nodes by Cellular Noise nodes with the same settings, values, links and look (Cycles OSL only)"""
    bl_idname = "node.cellular_noise_replace_voronoi"
    bl_label = "Replace with Cellular Noise"
    bl_options = {"REGISTER", "UNDO"}

    make_local: BoolProperty(
        name="Make Local", default=False,
        description="Convert a local copy of a material or node group linked from a library "
                    "(the library file is not changed); without it such nodes are refused")

    @classmethod
    def poll(cls, context):
        tree = _edit_tree(context)
        if tree is None or not _selected_voronoi_nodes(tree):
            cls.poll_message_set("Select a Voronoi Texture node in a shader editor")
            return False
        return True

    def execute(self, context):
        tree = _edit_tree(context)
        if tree is None:
            self.report({"ERROR"}, "Needs a shader editor")
            return {"CANCELLED"}
        converted, changes, errors = replace_selected_voronoi(tree, self.make_local)
        for message in errors:
            self.report({"ERROR"}, message)
        if not converted:
            return {"CANCELLED"}
        count = len(converted)
        self.report({"INFO"}, f"Converted {count} Voronoi Texture node{'s' * (count != 1)} to Cellular Noise")
        self.report({"WARNING"}, OSL_WARNING)
        for node in converted:
            if shown := fallback.differences(node_settings.get_settings(node), bpy.app.version[0]):
                self.report({"WARNING"}, f"'{node.name}': {shown}")
        for message in changes:
            self.report({"WARNING"}, message)
        return {"FINISHED"}

    def invoke(self, context, event):
        tree = _edit_tree(context)
        if tree is not None and not self.make_local and voronoi_replace.linked_datablock(tree) is not None:
            return context.window_manager.invoke_props_dialog(self)  # offers Make Local
        return self.execute(context)

    def draw(self, context):
        tree = _edit_tree(context)
        linked = voronoi_replace.linked_datablock(tree) if tree is not None else None
        if linked is not None:
            self.layout.label(text=f"'{linked.name}' is linked from a library (read-only here)")
        self.layout.prop(self, "make_local")


def draw_replace_menu_entry(self, context):
    """Node menu and node context menu of the shader editor."""
    if _edit_tree(context) is None:
        return
    self.layout.separator()
    self.layout.operator(CELLULAR_NOISE_OT_replace_voronoi.bl_idname, icon="TEXTURE")


# --- the sidebar dropdowns (the only dropdowns in 4.5, where groups have no Menu sockets)

def _prop_name(setting) -> str:
    return f"cellular_noise_{setting.keyword}"


def _dropdown(setting):
    items = [(c.identifier, c.label, c.description, c.code) for c in setting.choices]

    def get(node):
        if not recognise.is_cellular_node(node):
            return setting.default_code
        return setting.code(node_settings.get_settings(node)[setting.keyword])

    def set_(node, value):
        if recognise.is_cellular_node(node):
            node_settings.set_settings(node, **{setting.keyword: setting.by_code(value).identifier})

    return EnumProperty(name=setting.socket, description=setting.description, items=items, get=get, set=set_)


def register_dropdowns():
    for setting in MENU_SETTINGS:
        setattr(bpy.types.ShaderNodeGroup, _prop_name(setting), _dropdown(setting))


def unregister_dropdowns():
    for setting in MENU_SETTINGS:
        if hasattr(bpy.types.ShaderNodeGroup, _prop_name(setting)):
            delattr(bpy.types.ShaderNodeGroup, _prop_name(setting))


CLASSES = (
    CELLULAR_NOISE_OT_add_node,
    CELLULAR_NOISE_OT_enable_osl,
    CELLULAR_NOISE_OT_restore_shader,
    CELLULAR_NOISE_OT_recompile,
    CELLULAR_NOISE_OT_replace_voronoi,
    CELLULAR_NOISE_OT_preview_density,
    CELLULAR_NOISE_PT_node,
)
# In order, and in reverse order (as Blender's own add-ons register their classes).
register_classes, unregister_classes = bpy.utils.register_classes_factory(CLASSES)

# (menu, draw function) pairs appended on register
MENU_ENTRIES = (
    ("NODE_MT_category_shader_texture", draw_add_menu_entry),
    ("NODE_MT_node", draw_replace_menu_entry),
    ("NODE_MT_context_menu", draw_replace_menu_entry),
)
