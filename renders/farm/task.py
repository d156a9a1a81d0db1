"""One farm task: render one frame of a saved .blend in a fresh process and publish it
only when it is complete. Runs on a render node (a Slurm array task, or a worker of the
local pool) with nothing but Python; no bpy is imported here.

    python -m renders.farm.task frame BLEND OUT_FOLDER STEM THREADS RENDERER [N]
    python -m renders.farm.task probe TOKEN

(run from the repository: the engines start tasks there, renders/farm/engines.py).

RENDERER is a Blender binary (run as ``blender -b BLEND -o ... -t THREADS -f N``) or
``bpy:<python>`` (that Python runs renders/farm/bpy_task.py, the pip bpy module). N defaults
to $SLURM_ARRAY_TASK_ID: the array index is the frame number.

Each attempt writes a record OUT_FOLDER/.farm/records/STEM_####.<attempt>.json (host,
Slurm ids, seconds, outcome); the frame itself goes to .partial-<attempt>-STEM_####.png
and is renamed to STEM_####.png once frames.png_is_complete says so.

Test hook: with CELLULAR_FARM_KILL_FRAME=N the first attempt at frame N is killed with
SIGKILL in mid-render (renderer and task, shortly after Blender has read the file), as a
node failure would; later attempts run.
"""
from __future__ import annotations

import json
import os
import resource
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from renders.farm.frames import frame_path, partial_name, publish

REPO = Path(__file__).resolve().parents[2]
BPY_TASK = Path(__file__).with_name("bpy_task.py")
BPY_PREFIX = "bpy:"
KILL_FRAME_VARIABLE = "CELLULAR_FARM_KILL_FRAME"
RENDER_STARTED = "Read blend:"   # Blender's line once the file is open; rendering follows
KILL_AFTER_SECONDS = 0.5         # after that line: compiling shaders or sampling
SLURM_IDS = ("SLURM_JOB_ID", "SLURM_ARRAY_JOB_ID", "SLURM_ARRAY_TASK_ID")


def state_folder(out: Path) -> Path:
    """Where the farm keeps its records, logs and markers, beside the frames."""
    return Path(out) / ".farm"


def record_path(out: Path, stem: str, frame: int, attempt: str) -> Path:
    return state_folder(out) / "records" / f"{stem}_{frame:04d}.{attempt}.json"


def write_record(path: Path, record: dict):
    """Write a record whole or not at all: the submit host polls the records while tasks
    write them, and a file it opens between create and write would be empty."""
    partial = path.with_name(f".partial-{path.name}")  # outside the records' *.json glob
    partial.write_text(json.dumps(record))
    os.replace(partial, path)


def bpy_task_command(renderer: str, *arguments: str) -> list[str]:
    """renders/farm/bpy_task.py with ``arguments``: a module of the pip bpy's Python (run
    from the repository), or a script of a Blender binary (which takes it by path)."""
    if renderer.startswith(BPY_PREFIX):
        return [renderer[len(BPY_PREFIX):], "-m", "renders.farm.bpy_task", *arguments]
    return [renderer, "-b", "--factory-startup", "--python", str(BPY_TASK), "--", *arguments]


def renderer_command(renderer: str, blend: str, output: str, threads: int, frame: int) -> list[str]:
    if renderer.startswith(BPY_PREFIX):
        return bpy_task_command(renderer, "frame", blend, str(frame), output, str(threads))
    return [renderer, "-b", blend, "-o", output, "-t", str(threads), "-f", str(frame)]


def attempt_id() -> str:
    """Unique per attempt: the Slurm job id of this array task, or host and process."""
    job = os.environ.get("SLURM_JOB_ID")
    return f"slurm{job}" if job else f"{socket.gethostname()}-{os.getpid()}"


def kill_is_armed(out: Path, stem: str, frame: int) -> bool:
    """The test hook: armed once per frame (a marker file remembers the first attempt)."""
    if os.environ.get(KILL_FRAME_VARIABLE) != str(frame):
        return False
    marker = state_folder(out) / f"killed-{stem}_{frame:04d}"
    try:
        marker.open("x").close()
    except FileExistsError:
        return False
    return True


def kill_attempt(process: subprocess.Popen, frame: int):
    print(f"farm task: {KILL_FRAME_VARIABLE}={frame}: killing this attempt", flush=True)
    process.kill()
    os.kill(os.getpid(), signal.SIGKILL)


def render_frame(blend: str, out: str, stem: str, threads: str, renderer: str,
                 frame: str | None = None) -> int:
    number = int(frame if frame is not None else os.environ["SLURM_ARRAY_TASK_ID"])
    out_folder = Path(out)
    final = frame_path(out_folder, stem, number)
    attempt = attempt_id()
    partial = partial_name(final, attempt)
    # Blender replaces #### by the frame number and adds .png, giving `partial`.
    pattern = str(partial.with_name(partial.name.replace(f"{number:04d}.png", "####")))
    record = {"frame": number, "attempt": attempt, "host": socket.gethostname(),
              **{key.lower(): os.environ.get(key) for key in SLURM_IDS}, "outcome": "running"}
    path = record_path(out_folder, stem, number, attempt)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_record(path, record)
    start = time.monotonic()
    command = renderer_command(renderer, blend, pattern, int(threads), number)
    print("farm task:", " ".join(command), flush=True)
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, errors="replace", cwd=REPO)
    armed = kill_is_armed(out_folder, stem, number)
    for line in process.stdout:  # relayed to the task's log
        print(line, end="", flush=True)
        if armed and RENDER_STARTED in line:
            armed = False
            threading.Timer(KILL_AFTER_SECONDS, kill_attempt, (process, number)).start()
    status = process.wait()
    record["seconds"] = round(time.monotonic() - start, 3)
    # CPU time of the renderer: steady on a shared machine, where wall time is not.
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    record["cpu_seconds"] = round(usage.ru_utime + usage.ru_stime, 3)
    try:
        publish(partial, final)
        record["outcome"] = "done"
    except RuntimeError as error:
        record["outcome"] = f"failed: renderer exit status {status}; {error}"
        partial.unlink(missing_ok=True)
    write_record(path, record)
    print(f"farm task: frame {number}: {record['outcome']} in {record['seconds']} s", flush=True)
    return 0 if record["outcome"] == "done" else 1


def probe(token: str) -> int:
    """Prove the node sees the submit host's folder: read TOKEN, write TOKEN.seen."""
    token_path = Path(token)
    if not token_path.is_file():
        print(f"probe: {token_path} is not visible on {socket.gethostname()}", file=sys.stderr)
        return 1
    token_path.with_name(token_path.name + ".seen").write_text(token_path.read_text())
    return 0


COMMANDS = {"frame": render_frame, "probe": probe}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        sys.exit(f"renders.farm.task: give one of {sorted(COMMANDS)}; see the docstring")
    sys.exit(COMMANDS[sys.argv[1]](*sys.argv[2:]))
