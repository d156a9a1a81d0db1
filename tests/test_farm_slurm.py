"""The farm through a real one-node Slurm cluster (renders/farm/cluster.py: munged,
slurmctld, slurmd on loopback, from a temporary folder), against the local pool.

Four frames of each animation are rendered small by the local pool and by Slurm (one
job array per pass); the first attempt at one flake frame is killed in mid-render and
must be re-run. Where a cluster cannot run (packages missing, not root) the tests are
skipped with the reason, or fail with it under ``make test-slurm``, which runs them
(``CELLULAR_REQUIRE_SLURM=1``: CI does not count a skip as a pass).
Per-frame times of both engines are written to tests/out/farm/timings.json.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import statistics
import time
from pathlib import Path

import pytest

from renders import compare
from renders.bpy_process import REPO
from renders.catalogue import ANIMATIONS
from renders.farm import cli, cluster as one_node
from renders.farm.frames import frame_path, parse_frames
from renders.farm.task import state_folder

pytestmark = [pytest.mark.slurm, pytest.mark.slow]

FRAMES = "1-55:18"          # 1, 19, 37, 55: spread over the animation
KILLED = ("flake", 19)      # the frame whose first Slurm attempt is killed
SMALL = ["--resolution", "64x48", "--samples", "2", "--poll", "1"]
TIMINGS = REPO / "tests" / "out" / "farm" / "timings.json"


def render(out: Path, scene: str, engine: str) -> dict:
    """cli.main in this process (its tasks are fresh processes), output captured."""
    printed = io.StringIO()
    start = time.monotonic()
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
        status = cli.main(["--scene", scene, "--frames", FRAMES, "--out", str(out),
                            "--engine", engine, *SMALL])
    return {"status": status, "output": printed.getvalue(), "out": out,
            "wall": time.monotonic() - start, "records": cli.frame_records(out, scene)}


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict:
    """Every render of this module, with the cluster up only while Slurm renders."""
    reason = one_node.why_unavailable()
    if reason:
        message = f"no one-node Slurm cluster here: {reason}"
        if os.environ.get("CELLULAR_REQUIRE_SLURM") == "1":
            pytest.fail(message + " (make test-slurm needs one)")
        pytest.skip(message)
    folder = tmp_path_factory.mktemp("farm")
    results = {}
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("BLENDER_USER_RESOURCES", str(folder / "user"))
        for scene in ANIMATIONS:
            results["local", scene] = render(folder / "local", scene, "local")
        with one_node.OneNodeCluster(cpus=2) as cluster:
            for name, value in cluster.env.items():
                patch.setenv(name, value)
            patch.setenv("CELLULAR_FARM_KILL_FRAME", str(KILLED[1]))
            results["slurm", KILLED[0]] = render(folder / "slurm", KILLED[0], "slurm")
            patch.delenv("CELLULAR_FARM_KILL_FRAME")
            for scene in ANIMATIONS:
                if scene != KILLED[0]:
                    results["slurm", scene] = render(folder / "slurm", scene, "slurm")
            daemons = list(cluster.processes)
        results["daemons still running"] = [p.args[0] for p in daemons if p.poll() is None]
    write_timings(results)
    return results


def write_timings(results: dict):
    table = {}
    for (engine, scene), run in ((k, v) for k, v in results.items() if isinstance(k, tuple)):
        done = [r for r in run["records"] if r["outcome"] == "done"]
        table[f"{engine} {scene}"] = {
            "frames": len(done), "wall_s": round(run["wall"], 1),
            **{f"median_frame_{key}": round(statistics.median(r[key] for r in done), 2)
               for key in ("seconds", "cpu_seconds") if done}}
    TIMINGS.parent.mkdir(parents=True, exist_ok=True)
    TIMINGS.write_text(json.dumps(table, indent=1))


def done_records(run: dict, frame: int) -> list[dict]:
    return [r for r in run["records"] if r["frame"] == frame and r["outcome"] == "done"]


@pytest.mark.parametrize("engine", ["local", "slurm"])
@pytest.mark.parametrize("scene", list(ANIMATIONS))
def test_every_frame_is_rendered(runs, engine, scene):
    run = runs[engine, scene]
    assert run["status"] == 0, run["output"]
    assert "contact sheet" in run["output"] and (run["out"] / f"{scene}_contact.png").is_file()


@pytest.mark.parametrize("scene", list(ANIMATIONS))
def test_slurm_ran_the_frames_as_tasks_of_one_job_array(runs, scene):
    run = runs["slurm", scene]
    first_pass = [f for f in parse_frames(FRAMES) if (scene, f) != KILLED]
    records = [done_records(run, f) for f in first_pass]
    assert all(len(r) == 1 for r in records), run["records"]
    tasks = [r[0] for r in records]
    assert [t["slurm_array_task_id"] for t in tasks] == [str(f) for f in first_pass]
    assert len({t["slurm_array_job_id"] for t in tasks}) == 1 and tasks[0]["slurm_array_job_id"]
    assert len({t["slurm_job_id"] for t in tasks}) == len(tasks)  # one Slurm job per task
    assert "submitted Slurm job array" in run["output"]


def test_a_task_killed_mid_render_is_reported_and_rerun(runs):
    scene, frame = KILLED
    run = runs["slurm", scene]
    attempts = [r for r in run["records"] if r["frame"] == frame]
    killed = [r for r in attempts if r["outcome"] == "running"]
    redone = done_records(run, frame)
    assert len(killed) == 1 and len(redone) == 1, attempts
    assert killed[0]["slurm_array_job_id"] != redone[0]["slurm_array_job_id"]
    assert redone[0]["slurm_array_task_id"] == str(frame)
    assert f"frames {frame} failed; re-running them" in run["output"]
    assert f"frame {frame}: attempt {killed[0]['attempt']} ended before finishing" in run["output"]
    log = next((state_folder(run["out"]) / "logs").glob(
        f"{scene}_{frame:04d}.slurm{killed[0]['slurm_array_job_id']}_*.log")).read_text()
    assert "Read blend" in log and "killing this attempt" in log and "Saved" not in log


@pytest.mark.parametrize("scene", list(ANIMATIONS))
def test_slurm_frames_equal_the_local_pools(runs, scene):
    for frame in parse_frames(FRAMES):
        new = frame_path(runs["slurm", scene]["out"], scene, frame)
        local = frame_path(runs["local", scene]["out"], scene, frame)
        comparison = compare.compare_images(new, local)
        if not comparison.passed:
            page = compare.write_report(new, local, comparison, TIMINGS.parent / "report")
            pytest.fail(f"{new.name} from Slurm differs from the local one: "
                        f"{comparison.describe()}; report: {page}", pytrace=False)


@pytest.mark.parametrize("scene", list(ANIMATIONS))
def test_the_animation_moves(runs, scene):
    out = runs["local", scene]["out"]
    comparison = compare.compare_images(frame_path(out, scene, 37), frame_path(out, scene, 1))
    assert not comparison.passed, f"{scene} frames 1 and 37 look alike: {comparison.describe()}"


def test_every_daemon_the_test_started_is_stopped(runs):
    assert runs["daemons still running"] == []
