"""The extension as a user gets it: built and validated by Blender's own tool, installed
from the zip with package_install_files, used from Python, rendered, removed again."""
import tomllib
import zipfile

import pytest

from renders.bpy_process import REPO, run_bpy_function

pytestmark = pytest.mark.bpy45

SHIPPED = {"__init__.py", "blender_manifest.toml", "addon/cellular_noise_coordinates.osl",
           *(f"osl/{p.name}" for p in (REPO / "osl").glob("*.osl")),  # the shader and its variants
           *(f"addon/{p.name}" for p in (REPO / "addon").glob("*.py"))}


def test_zip_ships_the_addon_and_shader_only(built_zip):
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text())
    assert manifest["id"] == "cellular_noise"  # blender_version_min: tests/test_manifest_version.py
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert built_zip.name == f"cellular_noise-{manifest['version']}.zip"
    with zipfile.ZipFile(built_zip) as archive:
        names = set(archive.namelist())
        assert names == SHIPPED
        for name in (n for n in SHIPPED if n.startswith("osl/")):
            assert archive.read(name) == (REPO / name).read_bytes(), name


@pytest.mark.slow
def test_install_use_render_disable_uninstall(built_zip):
    r = run_bpy_function("tests.bpy_side.addon_package:install_use_uninstall", zip_path=str(built_zip),
                         timeout=180)
    assert r["enabled"] and r["shader_from_install"]
    assert r["installed"] == {"menu": 1, "handlers": 3, "operator": True}
    assert r["stats"]["finite"] and r["stats"]["std"] > 0.01 and r["stats"]["mean"] > 0.01
    assert r["disabled"] == {"menu": 0, "handlers": 0, "operator": False}
    assert r["removed"] and not r["still_enabled"]
