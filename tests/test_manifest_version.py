"""The extension promises the Blender versions the test suite runs under, no older.

``blender_version_min`` in blender_manifest.toml must be the oldest bpy that
scripts/setup_env.sh installs for ``make test`` (each pin gets a pytest pass), so the
promise and the tests cannot drift apart.
"""
import re
import tomllib

from renders.bpy_process import REPO


def pinned_blender_versions() -> list[tuple[int, int]]:
    """major.minor of every bpy pinned in scripts/setup_env.sh, oldest first."""
    pins = re.findall(r"\bbpy==(\d+)\.(\d+)\.\d+", (REPO / "scripts" / "setup_env.sh").read_text())
    return sorted({(int(major), int(minor)) for major, minor in pins})


def test_manifest_promises_the_oldest_tested_blender():
    tested = pinned_blender_versions()
    assert len(tested) >= 2, f"expected the 4.5 LTS and 5.x pins, found {tested}"
    promised = tomllib.loads((REPO / "blender_manifest.toml").read_text())["blender_version_min"]
    oldest = "{}.{}.0".format(*tested[0])
    assert promised == oldest, (f"blender_manifest.toml promises Blender {promised}, but the oldest "
                                f"tested is {oldest} (scripts/setup_env.sh)")
