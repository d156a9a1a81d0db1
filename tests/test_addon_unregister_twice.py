"""unregister() may run twice, and Blender's exit prints nothing (issue 12, item 5).

Under bpy as a module the add-on unregisters itself from an exit hook (bpy 4.5 hangs at
exit otherwise, see addon.register); Blender's own ``disable_all`` at exit then calls
``unregister()`` a second time. Seen as a user would: install the zip, reset to factory
settings (which disables the extension), enable it again, quit.
"""
import pytest

from renders.bpy_process import run_bpy

pytestmark = pytest.mark.bpy45

# Where the scripts send everything printed after their report (the exit), so that the
# test can read it: fds 1 and 2 are redirected, which also catches Blender's C output.
AFTER_REPORT = "after_report.txt"
REDIRECT_OUTPUT = f'''
sys.stdout.flush(); sys.stderr.flush()
_after = os.open({AFTER_REPORT!r}, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
os.dup2(_after, 1); os.dup2(_after, 2)
'''


def _printed_at_exit(code: str, tmp_path) -> tuple[list, str]:
    """Run ``code`` (it reports, then output is redirected) and return what it reported
    and what was printed from then on, the interpreter's exit included."""
    reports = run_bpy(code + REDIRECT_OUTPUT, cwd=tmp_path, timeout=180)
    return reports, (tmp_path / AFTER_REPORT).read_text(errors="replace")


def test_reinstalled_extension_exits_silently(built_zip, tmp_path):
    reports, printed = _printed_at_exit(f"ZIP = {str(built_zip)!r}\n" + r'''
module = "bl_ext.user_default.cellular_noise"
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.extensions.package_install_files(filepath=ZIP, repo='user_default', enable_on_install=True)
bpy.ops.wm.read_factory_settings(use_empty=True)   # disables the extension
disabled = module not in bpy.context.preferences.addons
bpy.ops.preferences.addon_enable(module=module)
package = sys.modules[module]
report({"disabled_by_reset": disabled, "enabled_again": module in bpy.context.preferences.addons,
        "registered": package.addon.is_registered()})
''', tmp_path)
    assert reports == [{"disabled_by_reset": True, "enabled_again": True, "registered": True}]
    assert printed == "", f"printed at exit:\n{printed}"


def test_unregister_twice_is_harmless(tmp_path):
    reports, printed = _printed_at_exit(r'''
from tests.bpy_side.common import register_addon
addon = register_addon()
addon.unregister()
addon.unregister()   # what Blender's disable does after the exit hook
after_two = {"registered": addon.is_registered(),
             "operator": hasattr(bpy.types, "NODE_OT_cellular_noise_add"),
             "dropdown": hasattr(bpy.types.ShaderNodeGroup, "cellular_noise_feature")}
addon.register()     # and the add-on can come back (its exit hook with it)
report({"after_two": after_two, "registered_again": addon.is_registered(),
        "operator_again": hasattr(bpy.types, "NODE_OT_cellular_noise_add")})
''', tmp_path)
    assert reports == [{"after_two": {"registered": False, "operator": False, "dropdown": False},
                        "registered_again": True, "operator_again": True}]
    assert printed == "", f"printed at exit:\n{printed}"
