"""Render an animation's frames on a Slurm cluster, or with a local pool of processes.

    make farm SCENE=flake FRAMES=1-48 [ARGS="--partition long --time 00:20:00"]
    .venv/bin/python -m renders.farm --scene rock [--frames 1-72:6] [options]
    .venv/bin/python -m renders.farm --blend path/to/file.blend --frames 1-10

Each frame is one task that renders the saved .blend in a fresh process without the
add-on (``blender -b FILE -f N`` when a Blender binary is on PATH or given, else the pip
bpy module) and publishes <out>/<stem>_####.png only once the PNG is verified complete.
With ``sbatch`` on PATH and a controller answering, the tasks are one Slurm job array;
otherwise a local pool. Frames that fail are named and re-run once; running the same
command again renders only the frames still missing or damaged. At the end a contact
sheet <out>/<stem>_contact.png is composed by oiiotool. See docs/farm.md.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from renders import catalogue, figure
from renders.farm.bpy_task import INFO_PREFIX
from renders.farm.engines import QUEUED, RUNNING, EngineError, LocalPool, Slurm, wait_until_idle
from renders.farm.frames import PARTIAL_PREFIX, FrameSpecError, check_in_range, compact, \
    frame_path, missing_frames, parse_frames
from renders.farm.task import BPY_PREFIX, REPO, bpy_task_command, state_folder
from renders.render import DEFAULT_RESOLUTION, DEFAULT_SAMPLES, UsageError, \
    parse_resolution, positive_int, writable_folder

DEFAULT_OUT = REPO / "renders" / "out" / "farm"
# A task, on a render node: run as a module from the repository (the engines start
# tasks there: LocalPool's cwd, sbatch --chdir).
TASK_PYTHON = [sys.executable, "-m", "renders.farm.task"]
CONTACT_TILE_WIDTH = 160


class FarmError(RuntimeError):
    """Bad input or a farm that cannot run: reported before anything is submitted."""


# --- command line -----------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m renders.farm", description=__doc__.split("\n\n")[0])
    what = parser.add_mutually_exclusive_group()
    what.add_argument("--scene", choices=tuple(catalogue.ANIMATIONS), default="rock",
                      help="an animation of renders/catalogue.py (default rock)")
    what.add_argument("--blend", type=Path, help="render this saved .blend instead")
    parser.add_argument("--frames", help="N, A-B, A-B:STEP or a comma list "
                                         "(default: the scene's whole frame range)")
    # Settings of a built scene (a --blend keeps its own): None means the default.
    parser.add_argument("--resolution", type=parse_resolution,
                        help=f"of the built scene; default {DEFAULT_RESOLUTION}")
    parser.add_argument("--samples", type=positive_int,
                        help=f"of the built scene; default {DEFAULT_SAMPLES}")
    parser.add_argument("--seed", type=int, help="cellular noise seed of the built scene; default 0")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="default renders/out/farm")
    parser.add_argument("--engine", choices=("auto", "slurm", "local"), default="auto",
                        help="auto: Slurm when sbatch is on PATH and a controller answers")
    parser.add_argument("--threads", type=positive_int, default=1,
                        help="render threads per frame (Slurm: --cpus-per-task); default 1")
    parser.add_argument("--workers", type=positive_int,
                        help="local pool size; default: CPUs / threads")
    parser.add_argument("--partition", help="Slurm partition")
    parser.add_argument("--time", dest="time_limit", help="Slurm time limit per frame, e.g. 00:30:00")
    parser.add_argument("--sbatch-arg", action="append", default=[], metavar="OPTION",
                        help="any other sbatch option, e.g. --sbatch-arg=--account=vis (repeatable)")
    parser.add_argument("--blender", help="Blender binary for the tasks (default: `blender` "
                                          "on PATH, else the pip bpy module of this Python)")
    parser.add_argument("--retries", type=int, default=1, help="automatic re-runs of failed frames")
    parser.add_argument("--poll", type=float, default=5.0, help="seconds between progress lines")
    parser.add_argument("--fresh", action="store_true",
                        help="delete this scene's frames made with other settings")
    parser.add_argument("--skip-shared-check", action="store_true",
                        help="do not run the Slurm probe job that proves a shared folder")
    parser.add_argument("--probe-timeout", type=float, default=300.0,
                        help="seconds to wait for the probe job (default 300)")
    return parser


# --- Blender processes ------------------------------------------------------------------

def resolve_renderer(blender: str | None) -> str:
    """The tasks' renderer: a Blender binary, or 'bpy:<this Python>'."""
    if blender:
        found = shutil.which(blender)
        if not found:
            raise FarmError(f"--blender {blender}: no such executable")
        return found
    return shutil.which("blender") or BPY_PREFIX + sys.executable


def run_blender(renderer: str, *arguments: str) -> str:
    """Run renders/farm/bpy_task.py with the renderer's Blender (binary or pip module)."""
    result = subprocess.run(bpy_task_command(renderer, *arguments), capture_output=True,
                            text=True, cwd=REPO)
    if result.returncode != 0:
        raise FarmError(f"Blender failed on `bpy_task.py {' '.join(arguments)}` (exit "
                        f"{result.returncode}):\n{(result.stdout + result.stderr)[-3000:]}")
    return result.stdout


def blend_info(renderer: str, blend: Path) -> dict:
    output = run_blender(renderer, "info", str(blend))
    line = next((l for l in output.splitlines() if l.startswith(INFO_PREFIX)), None)
    if line is None:
        raise FarmError(f"could not read the scene of {blend}:\n{output[-2000:]}")
    return json.loads(line[len(INFO_PREFIX):])


def settings_of(args) -> dict:
    return {"scene": args.scene, "resolution": list(args.resolution),
            "samples": args.samples, "seed": args.seed}


def prepare_blend(args, renderer: str, out: Path) -> Path:
    """OUT/<scene>.blend for these settings: reused when its settings match, else built.
    Frames made with other settings are never silently mixed in: --fresh deletes them."""
    blend = out / f"{args.scene}.blend"
    record = state_folder(out) / f"{args.scene}.settings.json"
    wanted = settings_of(args)
    if blend.is_file() and record.is_file() and json.loads(record.read_text()) == wanted:
        return blend
    old_frames = sorted(out.glob(f"{args.scene}_[0-9][0-9][0-9][0-9].png"))
    if old_frames and record.is_file() and not args.fresh:
        raise FarmError(f"{out} holds {len(old_frames)} {args.scene} frames made with "
                        f"{record.read_text()}; this run asks for {json.dumps(wanted)}. "
                        f"Use another --out, or --fresh to delete those frames")
    for path in old_frames:
        path.unlink()
    print(f"building {blend.name}: {catalogue.ANIMATIONS[args.scene].motion}", flush=True)
    run_blender(renderer, "build", args.scene, str(out), "%dx%d" % args.resolution,
                str(args.samples), str(args.seed))
    record.parent.mkdir(parents=True, exist_ok=True)
    record.write_text(json.dumps(wanted))
    return blend


# --- progress and results ---------------------------------------------------------------

class ProgressLine:
    """'done, failed, running, queued, elapsed, time left' of one pass over frames."""

    def __init__(self, out: Path, stem: str, frames: list[int]):
        self.out, self.stem, self.frames = out, stem, frames
        self.start, self.started_at = time.monotonic(), time.time()
        self.failed: list[int] = []
        self.done, self.last_done = 0, self.start   # frames done, and when the last one was

    def update(self, states: dict[int, str]):
        # `states` was read before the files: a frame gone from it has finished writing.
        missing = set(missing_frames(self.out, self.stem, self.frames))
        done = len(self.frames) - len(missing)
        gone = missing - set(states)
        if states:  # a scheduler may list a task late: failed only once it has started
            started = {r["frame"] for r in frame_records(self.out, self.stem, self.started_at)}
            gone &= started
        self.failed = sorted(gone)
        running = sum(1 for s in states.values() if s == RUNNING)
        queued = sum(1 for s in states.values() if s == QUEUED)
        now = time.monotonic()
        if done > self.done:
            self.done, self.last_done = done, now
        left = "unknown until a frame is done"
        if done and states:
            # The pace so far (frames finish in parallel), less the time since the last.
            pace = (self.last_done - self.start) / done
            pending = len(missing) - len(self.failed)
            left = f"about {max(0.0, pace * pending - (now - self.last_done)):.0f} s"
        elif not states:
            left = "0 s"
        elapsed = now - self.start
        print(f"  {self.stem}: {done}/{len(self.frames)} frames done, {len(self.failed)} "
              f"failed, {running} running, {queued} queued; {elapsed:.0f} s elapsed, "
              f"time left {left}", flush=True)


def frame_records(out: Path, stem: str, since: float = 0.0) -> list[dict]:
    """The tasks' records (renders/farm/task.py) written since ``since`` (a time.time())."""
    records = []
    for path in sorted((state_folder(out) / "records").glob(f"{stem}_*.json")):
        if path.stat().st_mtime >= since:
            records.append(json.loads(path.read_text()))
    return records


def print_timings(records: list[dict], wall: float, engine_name: str):
    done = [r for r in records if r.get("outcome") == "done"]
    if not done:
        return
    seconds = [r["seconds"] for r in done]
    cpu = [r["cpu_seconds"] for r in done if "cpu_seconds" in r]
    print(f"timing ({engine_name}): {len(seconds)} frames in {wall:.1f} s wall; per frame "
          f"median {statistics.median(seconds):.1f} s, min {min(seconds):.1f}, "
          f"max {max(seconds):.1f}" + (f"; CPU time per frame median "
                                       f"{statistics.median(cpu):.1f} s" if cpu else ""),
          flush=True)


def contact_sheet(out: Path, stem: str, frames: list[int]) -> Path:
    """All finished frames as small captioned tiles, in frame order, by oiiotool."""
    paths = [(f, frame_path(out, stem, f)) for f in frames]
    width, height = figure.image_size(paths[0][1])
    tile = (min(width, CONTACT_TILE_WIDTH), round(height * min(width, CONTACT_TILE_WIDTH) / width))
    arguments = []
    for number, path in paths:
        arguments += [str(path), "--ch", "R,G,B", "--resize", "%dx%d" % tile,
                      f"--text:x=3:y={tile[1] - 4}:size={max(9, tile[1] // 8)}:color=1,1,1",
                      str(number)]
    columns = min(len(paths), 8)
    rows = -(-len(paths) // columns)
    sheet = out / f"{stem}_contact.png"
    result = figure.oiiotool(*arguments, "--mosaic:pad=2", f"{columns}x{rows}", "-o", str(sheet))
    if result.returncode != 0 or not sheet.is_file():
        raise FarmError(f"oiiotool could not compose {sheet}:\n{result.stderr}{result.stdout}")
    return sheet


# --- the run ----------------------------------------------------------------------------

def choose_engine(args, logs: Path):
    if args.engine != "local":
        available, why = Slurm.available()
        if available:
            return Slurm(logs, args.stem, args.threads, args.partition, args.time_limit,
                         args.sbatch_arg, workdir=REPO)
        if args.engine == "slurm":
            raise FarmError(f"--engine slurm: {why}")
        if shutil.which("sbatch"):
            print(f"note: {why}; rendering with the local pool", flush=True)
    workers = args.workers or max(1, (os.cpu_count() or 1) // args.threads)
    return LocalPool(workers, logs, args.stem, workdir=REPO)


def task_command(args, blend: Path, renderer: str):
    base = [*TASK_PYTHON, "frame", str(blend), str(args.out), args.stem, str(args.threads),
            renderer]
    return lambda frame: base if frame is None else [*base, str(frame)]


def remove_partials(out: Path, stem: str, frames: list[int]):
    """Temporary files of killed attempts at these frames (never a finished frame)."""
    for frame in frames:
        for path in out.glob(f"{PARTIAL_PREFIX}*-{frame_path(out, stem, frame).name}"):
            path.unlink(missing_ok=True)


def render_frames(engine, args, todo: list[int], command) -> list[int]:
    """Passes over ``todo`` until every frame is done or the retries are spent; returns
    the frames still missing."""
    for attempt in range(args.retries + 1):
        remove_partials(args.out, args.stem, todo)
        progress = ProgressLine(args.out, args.stem, todo)
        pass_started = time.time()
        engine.start(todo, command)
        wait_until_idle(engine, args.poll, progress.update)
        todo = missing_frames(args.out, args.stem, todo)
        if not todo:
            return []
        print(f"frames {compact(todo)} failed" + ("; re-running them" if attempt < args.retries
                                                  else ""), flush=True)
        for frame in todo:
            print(f"  frame {frame}: {why_failed(args.out, args.stem, frame, pass_started)}",
                  flush=True)
    return todo


def why_failed(out: Path, stem: str, frame: int, since: float) -> str:
    """What the task records and logs of this pass say about a frame that is missing."""
    records = [r for r in frame_records(out, stem, since) if r["frame"] == frame]
    logs = sorted((state_folder(out) / "logs").glob(f"{stem}_{frame:04d}.*"),
                  key=lambda path: path.stat().st_mtime)
    log = f"; log {logs[-1]}" if logs else ""
    if not records:
        return "no task started (see the scheduler's log)" + log
    outcome = records[-1]["outcome"]
    if outcome == "running":
        return f"attempt {records[-1]['attempt']} ended before finishing (killed, out of " \
               f"time, or its node failed)" + log
    return outcome + log


def resolve_inputs(args, renderer: str) -> tuple[Path, list[int]]:
    """The .blend and the frames, checked; raises FarmError before anything runs."""
    if args.blend is not None:
        blend = args.blend.expanduser().resolve()
        if not blend.is_file():
            raise FarmError(f"--blend {args.blend}: no such file")
        info = blend_info(renderer, blend)
        first, last = info["frame_start"], info["frame_end"]
        frames = parse_frames(args.frames) if args.frames else list(range(first, last + 1))
        check_in_range(frames, first, last, blend.name)
        return blend, frames
    animation = catalogue.ANIMATIONS[args.scene]
    frames = parse_frames(args.frames) if args.frames else list(animation.frames)
    check_in_range(frames, animation.first_frame, animation.last_frame, f"the {args.scene} animation")
    return prepare_blend(args, renderer, args.out), frames


SCENE_SETTINGS = {"resolution": parse_resolution(DEFAULT_RESOLUTION), "samples": DEFAULT_SAMPLES,
                  "seed": 0}


def fill_scene_settings(args):
    """Defaults for a built scene; for a --blend the settings are the file's own."""
    given = [f"--{name}" for name in SCENE_SETTINGS if getattr(args, name) is not None]
    if args.blend is not None and given:
        raise FarmError(f"{', '.join(given)} set(s) the built scenes; a --blend renders with "
                        f"its own settings (change them in the file)")
    for name, default in SCENE_SETTINGS.items():
        if getattr(args, name) is None:
            setattr(args, name, default)


def farm(args) -> int:
    fill_scene_settings(args)
    renderer = resolve_renderer(args.blender)
    logs = state_folder(args.out) / "logs"
    args.stem = args.blend.stem if args.blend else args.scene
    engine = choose_engine(args, logs)
    blend, frames = resolve_inputs(args, renderer)
    if isinstance(engine, Slurm) and not args.skip_shared_check:
        engine.check_shared_folder(state_folder(args.out), TASK_PYTHON,
                                   args.probe_timeout)
    todo = missing_frames(args.out, args.stem, frames)
    print(f"{args.stem}: {len(frames)} frames ({compact(frames)}), {len(frames) - len(todo)} "
          f"already done; rendering {len(todo)} with {engine.describe()}, renderer {renderer}",
          flush=True)
    start, started_at = time.monotonic(), time.time()
    try:
        missing = render_frames(engine, args, todo, task_command(args, blend, renderer)) if todo else []
    except KeyboardInterrupt:
        engine.stop()
        print(f"\ninterrupted: frames {compact(missing_frames(args.out, args.stem, frames)) or 'none'} "
              f"are not done; run the same command again to render them", file=sys.stderr)
        return 130
    print_timings(frame_records(args.out, args.stem, started_at), time.monotonic() - start,
                  engine.name)
    finished = [f for f in frames if f not in missing]
    if finished:
        print(f"frames: {frame_path(args.out, args.stem, finished[0]).parent}/{args.stem}_####.png; "
              f"contact sheet: {contact_sheet(args.out, args.stem, finished)}", flush=True)
    if missing:
        print(f"farm: error: frames {compact(missing)} of {args.stem} are still missing "
              f"after {args.retries + 1} attempt(s); run the same command again to render "
              f"only those", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        args.out = writable_folder(args.out)
        return farm(args)
    except SystemExit as exit_:  # argparse has printed its message
        return int(exit_.code or 0)
    except (UsageError, FarmError, FrameSpecError, EngineError, figure.ToolMissing) as error:
        print(f"farm: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
