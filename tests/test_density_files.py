"""The Image density in files: a path relative to the .blend renders where the file goes
(without the add-on too), a missing file renders the Linear density and says so, and an
image belongs to a group of its own (tests/bpy_side/density_files.py)."""
import shutil

import pytest

from renders.bpy_process import run_bpy_function
from renders.gray_png import ROCK_MASK

pytestmark = [pytest.mark.slow, pytest.mark.bpy45]
SIDE = "tests.bpy_side.density_files"


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    folder = tmp_path_factory.mktemp("made")
    facts = run_bpy_function(f"{SIDE}:make_file", folder=str(folder), mask=str(ROCK_MASK),
                             timeout=300)
    return folder, facts


def test_the_image_directs_the_splits(made):
    _, facts = made
    assert facts["found"] == [] and facts["script_paths"] == ["//mask.png"]
    assert facts["image_differs"] > 0.1, "the image changed too few pixels"
    assert facts["stats"]["finite"] and facts["stats"]["std"] > 0.01


def test_a_missing_or_unset_image_renders_the_linear_density_and_says_so(made):
    _, facts = made
    assert facts["gone_is_linear"]
    assert any("'//gone.png' not found" in m and "Linear density" in m for m in facts["missing"])
    assert any("No density image set" in m for m in facts["unset"])


def test_the_file_renders_beside_its_image_elsewhere_without_the_addon(made, tmp_path):
    folder, _ = made
    for name in ("density.blend", "mask.png", "image.npy"):
        shutil.copyfile(folder / name, tmp_path / name)
    farm = run_bpy_function("tests.bpy_side.without_addon:render_density_file",
                            folder=str(tmp_path), timeout=300)
    assert not farm["addon_loaded"]
    assert farm["identical"], "the moved file must read its //mask.png where it is now"


def test_a_file_moved_without_its_image_logs_it(made, tmp_path):
    folder, _ = made
    for name in ("density.blend", "linear.npy"):
        shutil.copyfile(folder / name, tmp_path / name)
    moved = run_bpy_function(f"{SIDE}:open_without_mask", folder=str(tmp_path), timeout=300)
    assert moved["is_linear"]
    assert "'//mask.png' not found" in moved["log"], moved["log"]
    assert any("not found" in m for m in moved["problems"])


def test_an_image_belongs_to_its_own_group():
    facts = run_bpy_function(f"{SIDE}:two_images_two_groups", timeout=300)
    assert facts["shared_before"] and facts["second_own"] and facts["third_with_second"]
    assert facts["fourth_plain"] and facts["paths"] == ["", "//a.png", "//a.png", ""]


def test_the_density_preview_is_a_noise_texture_with_the_density_settings():
    facts = run_bpy_function(f"{SIDE}:preview_node", timeout=300)
    assert facts["settings"]["density"] == "NOISE"
    assert facts["type"] == "ShaderNodeTexNoise" and facts["dimensions"] == "4D"
    assert facts["fbm"] == "FBM" and facts["normalize"] is True
    assert facts["vector_from"] == ["Object"] and facts["vector_node"] == ["ShaderNodeTexCoord"]
    assert facts["values"] == {"Scale": 2.5, "Detail": 3.5, "Roughness": 0.3, "Lacunarity": 2.7,
                               "W": 0.75}
