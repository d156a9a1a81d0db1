"""Fixtures shared by test files (imports: pytest.ini's pythonpath puts the repository
first, so tests import ``addon``, ``renders``, ``tests.probe`` and so on from there)."""
import subprocess
import sys
from pathlib import Path

import pytest

from renders.bpy_process import REPO


@pytest.fixture(scope="session")
def built_zip(tmp_path_factory) -> Path:
    """The extension zip as `make package` builds it, validated by Blender's blender_ext.py."""
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run([sys.executable, "-m", "scripts.build_extension", "--output-dir", str(out)],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success parsing TOML" in proc.stdout  # blender_ext.py validate ran on the zip
    [zip_path] = out.glob("cellular_noise-*.zip")
    return zip_path
