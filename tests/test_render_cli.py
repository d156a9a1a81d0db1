"""renders/render.py's command line: Blender's argv convention and bad input (no render)."""
from pathlib import Path

import pytest

from renders import render

pytestmark = pytest.mark.bpy45

BLENDER_ARGV = ["blender", "-b", "--python", "renders/render.py", "--"]


def test_options_after_double_dash_are_the_scripts():
    args = render.parse_args([*BLENDER_ARGV, "--scene", "rock", "--variant", "adaptive",
                              "--resolution", "64x32", "--samples", "3", "--seed", "5"])
    assert (args.scenes, args.variants) == (("rock",), ("adaptive",))
    assert (args.resolution, args.samples, args.seed) == ((64, 32), 3, 5)


def test_blender_without_double_dash_gives_the_defaults():
    args = render.parse_args(["blender", "-b", "--python", "renders/render.py"])
    assert args.scenes == ("rock", "flake") and args.variants == ("uniform", "adaptive")
    assert args.resolution == render.parse_resolution(render.DEFAULT_RESOLUTION)


def test_plain_python_argv_skips_the_program_name():
    assert render.parse_args(["render.py", "--resolution", "48"]).resolution == (48, 48)


@pytest.mark.parametrize("options, message", [
    (["--scene", "marble"], "invalid choice: 'marble'"),
    (["--variant", "voronoi"], "invalid choice: 'voronoi'"),
    (["--resolution", "0"], "must be > 0"),
    (["--resolution", "640x0"], "must be > 0"),
    (["--resolution", "big"], "is not WIDTHxHEIGHT"),
    (["--samples", "0"], "must be > 0"),
])
def test_bad_options_fail_with_a_message(options, message, capsys, tmp_path):
    status = render.main([*BLENDER_ARGV, "--out", str(tmp_path), *options])
    assert status != 0
    assert message in capsys.readouterr().err


def test_unwritable_output_folder_fails_with_a_message(capsys, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    status = render.main([*BLENDER_ARGV, "--out", str(blocker / "out")])
    assert status != 0
    assert f"output folder {blocker / 'out'} cannot be written" in capsys.readouterr().err
    assert not Path(blocker / "out").exists()


def test_progress_estimates_samples_and_time_left(monkeypatch):
    clock = iter([100.0, 105.0, 110.0, 112.0, 116.0])  # start, line, sample 0, sample 1, line
    monkeypatch.setattr(render.time, "monotonic", lambda: next(clock))
    progress = render.Progress("rock_uniform")
    assert "rock_uniform: preparing (compiling shaders), 5 s elapsed" in progress.line()
    progress.on_stats("Mem: 1M | Sample 0/10")
    progress.on_stats("Remaining: 00:00.01 | Mem: 1M | Sample 1/10")
    assert "rock_uniform: about 3/10 samples, 16 s elapsed, about 14 s left" in progress.line()
