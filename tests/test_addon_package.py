"""The extension as a user gets it: built and validated by Blender's own tool, installed
from the zip with package_install_files, used from Python, rendered, removed again."""
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from bpy_runner import REPO
from test_addon_common import run_scene

pytestmark = pytest.mark.bpy45

SHIPPED = {"__init__.py", "blender_manifest.toml", "osl/cellular_noise.osl", "addon/generated_fallback.osl",
           *(f"addon/{p.name}" for p in (REPO / "addon").glob("*.py"))}


@pytest.fixture(scope="module")
def built_zip(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "build_extension.py"), "--output-dir", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success parsing TOML" in proc.stdout  # blender_ext.py validate ran on the zip
    [zip_path] = out.glob("cellular_noise-*.zip")
    return zip_path


def test_zip_ships_the_addon_and_shader_only(built_zip):
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert manifest["id"] == "cellular_noise" and manifest["blender_version_min"] == "4.2.0"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert built_zip.name == f"cellular_noise-{manifest['version']}.zip"
    with zipfile.ZipFile(built_zip) as archive:
        names = set(archive.namelist())
        assert names == SHIPPED
        assert archive.read("osl/cellular_noise.osl") == (REPO / "osl" / "cellular_noise.osl").read_bytes()


@pytest.mark.slow
def test_install_use_render_disable_uninstall(built_zip):
    [r] = run_scene(f"ZIP = {str(built_zip)!r}\n" + r'''
import importlib, sys
scene, plane = setup_scene()   # factory settings first: they would disable extensions
module_name = "bl_ext.user_default.cellular_noise"
bpy.ops.extensions.package_install_files(filepath=ZIP, repo='user_default', enable_on_install=True)
package = importlib.import_module(module_name)
repo_dir = bpy.utils.user_resource('EXTENSIONS', path="user_default")

def ours(functions):
    return sum(getattr(f, "__module__", "").startswith(module_name) for f in functions)

def footprint():
    return {"menu": ours(bpy.types.NODE_MT_category_shader_texture._dyn_ui_initialize()),
            "handlers": ours(bpy.app.handlers.load_post) + ours(bpy.app.handlers.render_pre)
                        + ours(bpy.app.handlers.depsgraph_update_post),
            "operator": hasattr(bpy.types, "NODE_OT_cellular_noise_add")}

out = {"enabled": module_name in bpy.context.preferences.addons, "installed": footprint(),
       "shader_from_install": str(package.addon.shader_source.shader_path()).startswith(repo_dir)}
tree, color_in = emission_material(plane)
node = package.addon.new_node(tree, dimensions='2D', feature='F1', distance='EUCLIDEAN', grid='UNIFORM')
tree.links.new(node.outputs['Color'], color_in)
out["stats"] = stats(render_pixels(scene, "installed"))
bpy.ops.preferences.addon_disable(module=module_name)
out["disabled"] = footprint()
repo_index = next(i for i, repo in enumerate(bpy.context.preferences.extensions.repos)
                  if repo.module == "user_default")
bpy.ops.extensions.package_uninstall(repo_index=repo_index, pkg_id="cellular_noise")
out["removed"] = not os.path.exists(os.path.join(repo_dir, "cellular_noise"))
out["still_enabled"] = module_name in bpy.context.preferences.addons
report(out)
''')
    assert r["enabled"] and r["shader_from_install"]
    assert r["installed"] == {"menu": 1, "handlers": 3, "operator": True}
    assert r["stats"]["finite"] and r["stats"]["std"] > 0.01 and r["stats"]["mean"] > 0.01
    assert r["disabled"] == {"menu": 0, "handlers": 0, "operator": False}
    assert r["removed"] and not r["still_enabled"]
