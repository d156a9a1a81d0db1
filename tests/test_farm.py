"""The farm (renders/farm/) without Slurm: frames, the proof that a PNG is finished, bad
input refused before anything runs, and the local pool rendering only what is missing.
(The same run through a real one-node Slurm cluster: tests/test_farm_slurm.py.)
"""
from __future__ import annotations

import json
import os
import stat
import struct
import zlib
from pathlib import Path

import pytest

from renders.farm import cli, engines, task
from renders.farm import frames as farm_frames  # `frames` names lists of frames here
from renders.farm.task import record_path, state_folder

SMALL = ["--resolution", "64x48", "--samples", "1", "--poll", "0.5"]


# --- frames -----------------------------------------------------------------------------

@pytest.mark.parametrize("text, frames", [
    ("1-4", [1, 2, 3, 4]), ("1-72:18", [1, 19, 37, 55]), ("7", [7]),
    ("9-10,1,3,3", [1, 3, 9, 10]),
])
def test_frame_specs_give_sorted_distinct_frames(text, frames):
    assert farm_frames.parse_frames(text) == frames


@pytest.mark.parametrize("text", ["", "a-b", "5-2", "1-4:0", "1--3"])
def test_bad_frame_specs_are_refused(text):
    with pytest.raises(farm_frames.FrameSpecError):
        farm_frames.parse_frames(text)


def test_frames_compact_to_slurm_array_syntax():
    assert farm_frames.compact([10, 1, 2, 3, 7, 9]) == "1-3,7,9-10"


# --- finished PNGs ----------------------------------------------------------------------

def png_bytes(width=5, height=3) -> bytes:
    """A valid 8-bit RGB PNG written by hand, so the check is tested against the format."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    rows = b"".join(b"\0" + bytes(range(width * 3)) for _ in range(height))
    return (farm_frames.PNG_SIGNATURE + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def test_a_complete_png_is_finished(tmp_path):
    path = tmp_path / "f_0001.png"
    path.write_bytes(png_bytes())
    assert farm_frames.png_is_complete(path)


@pytest.mark.parametrize("damage", ["cut in the image data", "no IEND", "flipped byte",
                                    "too few rows", "empty", "not a PNG"])
def test_a_partly_written_or_damaged_png_is_not_finished(tmp_path, damage):
    data = png_bytes()
    idat = data.index(b"IDAT")
    damaged = {"cut in the image data": data[:idat + 10], "no IEND": data[:-12],
               "flipped byte": data[:idat + 6] + bytes([data[idat + 6] ^ 1]) + data[idat + 7:],
               "too few rows": png_bytes(height=4)[:33] + data[33:],  # IHDR of 4 rows, 3 rows of data
               "empty": b"", "not a PNG": b"GIF89a" + data[6:]}[damage]
    path = tmp_path / "f_0001.png"
    path.write_bytes(damaged)
    assert not farm_frames.png_is_complete(path)


def test_missing_frames_lists_absent_and_damaged_frames(tmp_path):
    farm_frames.frame_path(tmp_path, "f", 1).write_bytes(png_bytes())
    farm_frames.frame_path(tmp_path, "f", 2).write_bytes(png_bytes()[:40])
    assert farm_frames.missing_frames(tmp_path, "f", [1, 2, 3]) == [2, 3]


def test_a_damaged_frame_is_never_published(tmp_path):
    final = farm_frames.frame_path(tmp_path, "f", 1)
    partial = farm_frames.partial_name(final, "a1")
    partial.write_bytes(png_bytes()[:-12])
    with pytest.raises(RuntimeError, match="not a complete PNG"):
        farm_frames.publish(partial, final)
    assert not final.exists()
    partial.write_bytes(png_bytes())
    farm_frames.publish(partial, final)
    assert farm_frames.png_is_complete(final) and not partial.exists()


# --- bad input, before anything runs ----------------------------------------------------

def run_farm(capsys, *options) -> tuple[int, str]:
    status = cli.main(list(options))
    captured = capsys.readouterr()
    return status, captured.out + captured.err


def test_frames_outside_the_animation_fail_before_anything_is_built(tmp_path, capsys):
    status, output = run_farm(capsys, "--scene", "rock", "--frames", "70-80", "--out",
                              str(tmp_path), "--engine", "local")
    assert status == 2
    assert "frames 73-80 are outside the rock animation's frame range 1-72" in output
    assert list(tmp_path.iterdir()) == []


def test_a_missing_blend_fails_with_a_message(tmp_path, capsys):
    status, output = run_farm(capsys, "--blend", str(tmp_path / "shot.blend"), "--out",
                              str(tmp_path / "out"), "--engine", "local")
    assert status == 2 and f"--blend {tmp_path / 'shot.blend'}: no such file" in output


def test_scene_settings_with_a_blend_are_refused(tmp_path, capsys):
    blend = tmp_path / "shot.blend"
    blend.write_bytes(b"BLENDER")
    status, output = run_farm(capsys, "--blend", str(blend), "--samples", "4", "--out",
                              str(tmp_path), "--engine", "local")
    assert status == 2 and "--samples set(s) the built scenes" in output


def test_frames_made_with_other_settings_are_never_mixed_in(tmp_path, capsys):
    record = state_folder(tmp_path) / "rock.settings.json"
    record.parent.mkdir()
    record.write_text(json.dumps({"scene": "rock", "resolution": [1280, 720], "samples": 64,
                                  "seed": 0}))
    (tmp_path / "rock.blend").write_bytes(b"BLENDER")
    frame = farm_frames.frame_path(tmp_path, "rock", 1)
    frame.write_bytes(png_bytes())
    status, output = run_farm(capsys, "--scene", "rock", "--frames", "1", "--out", str(tmp_path),
                              "--engine", "local", *SMALL)
    assert status == 2 and "holds 1 rock frames made with" in output and "--fresh" in output
    assert frame.read_bytes() == png_bytes()


def fake_slurm(folder: Path, sinfo_status: int) -> Path:
    """sbatch/sinfo stand-ins on PATH: sbatch logs its arguments and runs nothing, like a
    cluster whose nodes never see the submit host's folder."""
    folder.mkdir()
    scripts = {"sbatch": f'echo "$@" >> {folder}/sbatch.calls\necho 99',
               "sinfo": f'echo "debug up 1 idle"\nexit {sinfo_status}', "scancel": "true"}
    for name, body in scripts.items():
        path = folder / name
        path.write_text(f"#!/bin/sh\n{body}\n")
        path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return folder


def test_no_shared_folder_is_an_error_before_any_frame_is_submitted(tmp_path, capsys, monkeypatch):
    bin_folder = fake_slurm(tmp_path / "bin", sinfo_status=0)
    monkeypatch.setenv("PATH", f"{bin_folder}{os.pathsep}{os.environ['PATH']}")
    engine = engines.Slurm(tmp_path / "logs", "flake", threads=2, partition="render",
                                time_limit="00:10:00", extra=["--account=vis"])
    with pytest.raises(engines.EngineError, match="no shared folder between this host"):
        engine.check_shared_folder(tmp_path, ["python3", "-m", "renders.farm.task"], timeout=30)
    calls = (bin_folder / "sbatch.calls").read_text().splitlines()
    assert len(calls) == 1 and "--wait" in calls[0]
    for option in ("--partition=render", "--time=00:10:00", "--account=vis", "--cpus-per-task=2"):
        assert option in calls[0].split()
    assert "--array" not in calls[0]  # the probe only: no frame was submitted


def test_auto_engine_renders_locally_when_no_slurm_controller_answers(tmp_path, capsys, monkeypatch):
    bin_folder = fake_slurm(tmp_path / "bin", sinfo_status=1)
    monkeypatch.setenv("PATH", f"{bin_folder}{os.pathsep}{os.environ['PATH']}")
    args = cli.build_parser().parse_args(["--out", str(tmp_path)])
    args.stem = "rock"
    assert isinstance(cli.choose_engine(args, tmp_path), engines.LocalPool)
    assert "no Slurm controller answers" in capsys.readouterr().out
    args.engine = "slurm"
    with pytest.raises(cli.FarmError, match="--engine slurm: sbatch is on PATH but no Slurm"):
        cli.choose_engine(args, tmp_path)


# --- records ----------------------------------------------------------------------------

def test_a_record_being_written_is_never_read_half_done(tmp_path, monkeypatch):
    """The submit host reads the records while tasks write them (a CI run once read an
    empty one): at the moment a record lands, every record the farm can see is whole."""
    path = record_path(tmp_path, "flake", 1, "a1")
    path.parent.mkdir(parents=True)
    seen = []

    def replace(source, target):
        seen.append(cli.frame_records(tmp_path, "flake"))  # the partial file is written
        real_replace(source, target)

    real_replace = os.replace
    monkeypatch.setattr(task.os, "replace", replace)
    task.write_record(path, {"frame": 1, "outcome": "running"})
    task.write_record(path, {"frame": 1, "outcome": "done"})
    assert seen == [[], [{"frame": 1, "outcome": "running"}]]
    assert cli.frame_records(tmp_path, "flake") == [{"frame": 1, "outcome": "done"}]
    assert [p.name for p in path.parent.iterdir()] == [path.name]


# --- the local pool, for real -----------------------------------------------------------

def attempts(out: Path, frame: int) -> list[dict]:
    return [r for r in cli.frame_records(out, "flake") if r["frame"] == frame]


@pytest.mark.slow
def test_local_pool_reruns_only_missing_or_damaged_frames(tmp_path, capsys, monkeypatch):
    """A killed frame is named and left missing (no retry here); the same command then
    renders only that frame; a damaged finished frame is rendered again, the rest kept."""
    monkeypatch.setenv("BLENDER_USER_RESOURCES", str(tmp_path / "user"))
    monkeypatch.setenv("CELLULAR_FARM_KILL_FRAME", "13")
    out = tmp_path / "farm"
    command = ["--scene", "flake", "--frames", "1,13", "--out", str(out), "--engine", "local",
               "--retries", "0", *SMALL]
    status, output = run_farm(capsys, *command)
    assert status == 1, output
    assert "frames 13 of flake are still missing after 1 attempt(s); run the same command " \
           "again" in output
    assert "frame 13: attempt" in output and "ended before finishing" in output
    first = farm_frames.frame_path(out, "flake", 1)
    assert farm_frames.png_is_complete(first)
    assert not farm_frames.frame_path(out, "flake", 13).exists()
    assert not list(out.glob(".partial-*"))  # nothing left that could pass for a frame

    kept = first.stat().st_mtime_ns
    status, output = run_farm(capsys, *command)
    assert status == 0, output
    assert "1 already done; rendering 1" in output
    assert first.stat().st_mtime_ns == kept and len(attempts(out, 1)) == 1
    assert sorted(r["outcome"] for r in attempts(out, 13)) == ["done", "running"]  # killed, redone

    first.write_bytes(first.read_bytes()[:-20])  # as if a copy had been cut short
    status, output = run_farm(capsys, *command)
    assert status == 0 and "1 already done; rendering 1" in output
    assert farm_frames.png_is_complete(first) and len(attempts(out, 1)) == 2
    assert (out / "flake_contact.png").is_file()
    settings = json.loads((state_folder(out) / "flake.settings.json").read_text())
    assert settings["resolution"] == [64, 48] and settings["samples"] == 1

    status, output = run_farm(capsys, "--blend", str(out / "flake.blend"), "--frames", "70-80",
                              "--out", str(out), "--engine", "local")
    assert status == 2 and "frames 73-80 are outside flake.blend's frame range 1-72" in output

    from renders import compare
    moved = compare.compare_images(farm_frames.frame_path(out, "flake", 13), first)
    assert not moved.passed, f"flake frames 1 and 13 look alike: {moved.describe()}"


def test_progress_counts_frames_and_estimates_the_time_left(tmp_path, capsys, monkeypatch):
    clock = iter([100.0, 110.0, 130.0, 140.0])  # start, then three polls
    monkeypatch.setattr(cli.time, "monotonic", lambda: next(clock))
    progress = cli.ProgressLine(tmp_path, "f", [1, 2, 3, 4, 5])
    progress.update({f: engines.QUEUED for f in (1, 2, 3, 4, 5)})
    assert "0/5 frames done, 0 failed, 0 running, 5 queued; 10 s elapsed, time left " \
           "unknown until a frame is done" in capsys.readouterr().out
    for frame in (1, 2):
        farm_frames.frame_path(tmp_path, "f", frame).write_bytes(png_bytes())
    record = record_path(tmp_path, "f", 3, "a1")  # frame 3 started, then died
    record.parent.mkdir(parents=True)
    record.write_text(json.dumps({"frame": 3, "outcome": "running"}))
    # Frame 5 is missing from this answer but never started: listed late, not failed.
    # 2 frames done in 30 s: 15 s a frame, 2 frames pending.
    progress.update({4: engines.RUNNING})
    assert "2/5 frames done, 1 failed, 1 running, 0 queued; 30 s elapsed, time left about " \
           "30 s" in capsys.readouterr().out
    progress.update({4: engines.RUNNING, 5: engines.QUEUED})
    assert "1 running, 1 queued; 40 s elapsed, time left about 20 s" in capsys.readouterr().out
    assert progress.failed == [3]
