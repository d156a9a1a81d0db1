"""Where farm tasks run: a Slurm job array, or a pool of local processes (the default on
one machine). Both run the same task command (renders/farm/task.py) and answer the same
question while they work: which frames are still queued or running. No bpy here.
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable

from renders.farm.frames import compact, parse_frames

TaskCommand = Callable[[int | None], list[str]]  # frame (None: from the array index) -> argv
QUEUED, RUNNING = "queued", "running"


class EngineError(RuntimeError):
    pass


class LocalPool:
    """``workers`` processes at a time on this machine, each task logged to a file and
    started in ``workdir`` (None: this process's folder)."""

    name = "local pool"

    def __init__(self, workers: int, logs: Path, stem: str, workdir: Path | None = None):
        self.workers, self.logs, self.stem, self.workdir = workers, logs, stem, workdir
        self.states: dict[int, str] = {}
        self.processes: dict[int, subprocess.Popen] = {}
        self.lock = threading.Lock()
        self.stopping = False
        self.executor: ThreadPoolExecutor | None = None

    def describe(self) -> str:
        return f"{self.workers} local worker process(es)"

    def start(self, frames: list[int], command: TaskCommand):
        self.logs.mkdir(parents=True, exist_ok=True)
        self.states = {frame: QUEUED for frame in frames}
        self.executor = ThreadPoolExecutor(self.workers)
        for frame in frames:
            self.executor.submit(self.run, frame, command(frame))
        self.executor.shutdown(wait=False)

    def run(self, frame: int, argv: list[str]):
        with self.lock:
            if self.stopping:
                self.states.pop(frame, None)
                return
            self.states[frame] = RUNNING
            log = open(self.logs / f"{self.stem}_{frame:04d}.local-{os.getpid()}.log", "a")
            self.processes[frame] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                                     cwd=self.workdir)
        try:
            self.processes[frame].wait()
        finally:
            log.close()
            with self.lock:
                self.processes.pop(frame, None)
                self.states.pop(frame, None)

    def active(self) -> dict[int, str]:
        with self.lock:
            return dict(self.states)

    def stop(self):
        with self.lock:
            self.stopping = True
            for process in self.processes.values():
                process.kill()


class Slurm:
    """One job array per pass: array index = frame number, so a task knows its frame
    from $SLURM_ARRAY_TASK_ID and squeue/sacct name frames directly. Its jobs (the
    shared-folder probe too) start in ``workdir`` (sbatch --chdir), which the nodes must
    see at the same path."""

    name = "Slurm"

    def __init__(self, logs: Path, stem: str, threads: int, partition: str | None = None,
                 time_limit: str | None = None, extra: list[str] | None = None,
                 workdir: Path | None = None):
        self.logs, self.stem = logs, stem
        self.options = [f"--cpus-per-task={threads}", f"--job-name=cellular-{stem}"]
        if workdir:
            self.options.append(f"--chdir={workdir}")
        if partition:
            self.options.append(f"--partition={partition}")
        if time_limit:
            self.options.append(f"--time={time_limit}")
        self.options += extra or []
        self.job_id: str | None = None
        self.last_states: dict[int, str] = {}
        self.squeue_failures = 0

    @staticmethod
    def available() -> tuple[bool, str]:
        """(True, '') when sbatch is on PATH and a controller answers sinfo."""
        if not shutil.which("sbatch"):
            return False, "sbatch is not on PATH"
        result = run(["sinfo", "-h", "-o", "%P %a %D %t"])
        if result.returncode != 0:
            return False, f"sbatch is on PATH but no Slurm controller answers (sinfo: " \
                          f"{(result.stderr or result.stdout).strip()})"
        return True, result.stdout.strip()

    def describe(self) -> str:
        return f"Slurm job array ({' '.join(self.options)})"

    def sbatch(self, *arguments: str) -> str:
        result = run(["sbatch", "--parsable", *self.options, *arguments])
        if result.returncode != 0:
            raise EngineError(f"sbatch refused the job: {(result.stderr or result.stdout).strip()}")
        return result.stdout.strip().split(";")[0]

    def start(self, frames: list[int], command: TaskCommand):
        self.logs.mkdir(parents=True, exist_ok=True)
        self.job_id = self.sbatch(f"--array={compact(frames)}",
                                  f"--output={self.logs}/{self.stem}_%4a.slurm%A_%a.log",
                                  "--wrap", shlex.join(command(None)))
        self.last_states = {frame: QUEUED for frame in frames}
        print(f"submitted Slurm job array {self.job_id} over frames {compact(frames)}", flush=True)

    def active(self) -> dict[int, str]:
        result = run(["squeue", "-h", "-r", "-j", self.job_id, "-o", "%K|%T|%r"])
        if result.returncode != 0:
            if "Invalid job id" in result.stderr:  # the whole array has left the queue
                return {}
            self.squeue_failures += 1
            if self.squeue_failures > 20:
                raise EngineError(f"squeue keeps failing: {result.stderr.strip()}")
            return self.last_states  # a busy controller: ask again at the next poll
        self.squeue_failures = 0
        states = {}
        for line in result.stdout.split():
            index, state, _reason = (line.split("|") + ["", ""])[:3]
            index = index.strip("[]").split("%")[0]
            if index and index != "N/A":
                for frame in parse_frames(index):
                    states[frame] = RUNNING if state in ("RUNNING", "COMPLETING") else QUEUED
        self.last_states = states
        return states

    def stop(self):
        if self.job_id:
            run(["scancel", self.job_id])

    def check_shared_folder(self, folder: Path, task_python: list[str], timeout: float):
        """Run a tiny job that must see a token written here, and write one back, so a
        missing shared filesystem is found before any frame is submitted."""
        folder.mkdir(parents=True, exist_ok=True)
        token = folder / f"probe-{uuid.uuid4().hex}"
        token.write_text("written on the submit host")
        seen = token.with_name(token.name + ".seen")
        argv = [*task_python, "probe", str(token)]
        try:
            result = run(["sbatch", "--parsable", "--wait", *self.options,
                          "--job-name=cellular-farm-probe",
                          f"--output={folder}/probe.%A.log", "--wrap", shlex.join(argv)],
                         timeout=timeout)
        except subprocess.TimeoutExpired as timed_out:
            output = timed_out.stdout or ""
            output = output.decode(errors="replace") if isinstance(output, bytes) else output
            job = output.strip().split(";")[0]
            if job:
                run(["scancel", job])
            raise EngineError(f"the shared-folder probe job did not finish within {timeout:.0f} s "
                              f"(is the partition busy or down? see `squeue`); "
                              f"--probe-timeout to wait longer, --skip-shared-check to skip it")
        finally:
            token.unlink(missing_ok=True)
        if result.returncode != 0 or not seen.is_file():
            raise EngineError(
                f"no shared folder between this host and the Slurm nodes: a job could not "
                f"see {token} (or run {task_python[0]}), or its answer did not come back. "
                f"The .blend, this repository, its Python and the output folder must be "
                f"on a filesystem mounted at the same path everywhere (e.g. NFS). "
                f"sbatch said: {(result.stderr or result.stdout).strip() or 'nothing'}")
        seen.unlink()


def run(argv: list[str], timeout: float | None = 60) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(argv, capture_output=True, text=True, timeout=timeout)
    except FileNotFoundError as error:
        return subprocess.CompletedProcess(argv, 127, "", str(error))


def wait_until_idle(engine, poll: float, on_poll: Callable[[dict[int, str]], None]):
    """Poll ``engine`` until nothing is queued or running, calling ``on_poll`` each time."""
    while True:
        states = engine.active()
        on_poll(states)
        if not states:
            return
        time.sleep(poll)
