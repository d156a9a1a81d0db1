"""Render the paper's Figure 1 scenes (rock, flake; uniform and adaptive grid).

    .venv/bin/python renders/render.py [options]            # pip bpy (make render)
    blender -b --python renders/render.py -- [options]      # a real Blender

Writes <out>/<scene>_<variant>.png, <out>/<scene>_<variant>.blend (renders without the
add-on: the node is a plain group with the OSL embedded) and <out>/figure1.png (the four
images with captions, composed by oiiotool in a separate process). Options are checked
before Blender is touched; bad input prints an error and exits non-zero.
"""
from __future__ import annotations

import argparse
import re
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from renders import catalogue, figure  # noqa: E402  (after the path set-up above)

DEFAULT_OUT = REPO / "renders" / "out"
DEFAULT_RESOLUTION = "400x300"
DEFAULT_SAMPLES = 12
BLENDER_OPTIONS = {"-b", "--background", "-P", "--python"}


class UsageError(ValueError):
    pass


# --- command line -----------------------------------------------------------------------

def script_arguments(argv: list[str]) -> list[str]:
    """The script's own options: those after ``--`` (Blender's convention); with no
    ``--``, none when Blender's own options are present, else everything after argv[0]."""
    if "--" in argv:
        return argv[argv.index("--") + 1:]
    if BLENDER_OPTIONS.intersection(argv):
        return []
    return argv[1:]


def parse_resolution(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480); '256' -> (256, 256). Both sides must be positive."""
    match = re.fullmatch(r"\s*(\d+)\s*(?:[xX]\s*(\d+))?\s*", text)
    if not match:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT or SIZE, e.g. 640x480")
    width = int(match.group(1))
    height = int(match.group(2) or width)
    if width <= 0 or height <= 0:
        raise argparse.ArgumentTypeError(f"resolution {text!r}: width and height must be > 0")
    return width, height


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{value} must be > 0")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="render.py", description="Render the rock and flake scenes of Figure 1.")
    parser.add_argument("--scene", choices=[*catalogue.SCENES, "all"], default="all")
    parser.add_argument("--variant", choices=[*catalogue.VARIANTS, *catalogue.DENSITY_VARIANTS, "all"],
                        default="all", help="noise and painted: the rock's adaptive grid with a "
                                            "Noise or Image density")
    parser.add_argument("--resolution", type=parse_resolution, default=DEFAULT_RESOLUTION,
                        help=f"WIDTHxHEIGHT or SIZE (square); default {DEFAULT_RESOLUTION}")
    parser.add_argument("--samples", type=positive_int, default=DEFAULT_SAMPLES,
                        help=f"Cycles samples per pixel; default {DEFAULT_SAMPLES}")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the cellular noise (each node adds its own offset); "
                             "Cycles' sampling seed is fixed")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help="output folder (default renders/out)")
    parser.add_argument("--no-blend", action="store_true", help="do not save .blend files")
    parser.add_argument("--no-figure", action="store_true", help="do not compose figure1.png")
    return parser


def parse_args(argv: list[str]) -> argparse.Namespace:
    args = build_parser().parse_args(script_arguments(argv))
    args.scenes = catalogue.SCENES if args.scene == "all" else (args.scene,)
    args.variants = catalogue.VARIANTS if args.variant == "all" else (args.variant,)
    args.stills = [(s, v) for s, v in catalogue.STILLS
                   if args.scene in ("all", s) and args.variant in ("all", v)]
    if not args.stills:
        raise UsageError(f"no still is {args.scene} {args.variant}: the {', '.join(catalogue.DENSITY_VARIANTS)} "
                         f"variants are of the {catalogue.DENSITY_SCENE} only")
    args.out = writable_folder(args.out)
    return args


def writable_folder(path: Path) -> Path:
    """Create ``path`` if needed and prove a file can be written there."""
    path = path.expanduser().resolve()
    probe = path / ".write-test"
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe.write_text("ok")
        probe.unlink()
    except OSError as error:
        raise UsageError(f"output folder {path} cannot be written: {error}") from None
    return path


# --- Blender ----------------------------------------------------------------------------

def import_bpy():
    """Import bpy; as a pip module it first needs its bundled site-packages on sys.path
    (oslquery for Script nodes, and the OpenImageIO that bpy was built with)."""
    from addon import bpy_env
    bpy_env.add_bundled_site_packages()
    import bpy
    return bpy


class Progress:
    """Prints 'samples, elapsed, estimate' while Blender renders.

    Blender reports samples through render_stats rarely in background mode (sample 1,
    then the last), so a heartbeat thread prints every few seconds, estimating the
    samples done from the time the first sample took. Blender 4.5 as a module deadlocks
    when a Python render_stats handler runs during render(), and holds Python's lock
    while it renders: there Blender's own status lines ('Sample k/n') are the progress.
    """

    def __init__(self, label: str, every: float = 5.0):
        self.label, self.every = label, every
        self.start = time.monotonic()
        self.total = 0
        self.first_sample = None   # when sample 0 began (compile and set-up are done)
        self.seconds_per_sample = None
        self.done = threading.Event()

    def on_stats(self, stats, *_):
        match = re.search(r"Sample (\d+)/(\d+)", str(stats))
        if not match:
            return
        sample, self.total = int(match.group(1)), int(match.group(2))
        now = time.monotonic()
        if self.first_sample is None:
            self.first_sample = now
        elif sample > 0 and self.seconds_per_sample is None:
            self.seconds_per_sample = (now - self.first_sample) / sample

    def line(self) -> str:
        now = time.monotonic()
        elapsed = f"{now - self.start:.0f} s elapsed"
        if self.seconds_per_sample is None:
            return f"  {self.label}: preparing (compiling shaders), {elapsed}"
        spent = now - self.first_sample
        samples = min(self.total, int(spent / self.seconds_per_sample))
        left = max(0.0, self.total * self.seconds_per_sample - spent)
        return (f"  {self.label}: about {samples}/{self.total} samples, {elapsed}, "
                f"about {left:.0f} s left")

    def heartbeat(self):
        while not self.done.wait(self.every):
            print(self.line(), flush=True)

    def __enter__(self):
        threading.Thread(target=self.heartbeat, daemon=True).start()
        return self

    def __exit__(self, *_):
        self.done.set()


def render_still(bpy, path: Path, label: str) -> float:
    """Render the current scene to ``path``; returns the seconds it took."""
    scene = bpy.context.scene
    scene.render.filepath = str(path)
    handlers = bpy.app.handlers.render_stats
    use_handler = bpy.app.version >= (5, 0, 0)
    with Progress(label) as progress:
        if use_handler:
            handlers.append(progress.on_stats)
        try:
            bpy.ops.render.render(write_still=True)
        finally:
            if use_handler:
                handlers.remove(progress.on_stats)
    if not path.is_file():
        raise RuntimeError(f"Blender wrote no image to {path}")
    return time.monotonic() - progress.start


def save_blend(bpy, path: Path):
    """Save the scene for a farm, its output beside the file: ``//<name>_####`` gives
    <name>_0001.png for ``blender -b <name>.blend -f 1``."""
    bpy.context.scene.render.filepath = f"//{path.stem}_####"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)


@dataclass
class Timing:
    name: str
    build: float
    render: float


def render_scene(bpy, scene_name: str, variant: str, args) -> Timing:
    from renders import scenes
    start = time.monotonic()
    scene = scenes.build(scene_name, variant, seed=args.seed)
    scenes.configure_render(scene, *args.resolution, args.samples)
    built = time.monotonic() - start
    name = f"{scene_name}_{variant}"
    print(f"{name}: {args.resolution[0]}x{args.resolution[1]}, {args.samples} samples",
          flush=True)
    seconds = render_still(bpy, args.out / figure.image_name(scene_name, variant), name)
    if not args.no_blend:
        save_blend(bpy, args.out / f"{name}.blend")
    print(f"{name}: done in {seconds:.1f} s", flush=True)
    return Timing(name, built, seconds)


def print_summary(timings: list[Timing], total: float, out: Path):
    print("\nsummary (seconds):")
    print(f"  {'image':<16} {'build':>7} {'render':>8}")
    for t in timings:
        print(f"  {t.name:<16} {t.build:7.1f} {t.render:8.1f}")
    print(f"  {'total':<16} {'':>7} {total:8.1f}   -> {out}", flush=True)


def write_figure(args) -> Path | None:
    images = {(s, v): args.out / figure.image_name(s, v) for s in args.scenes for v in args.variants}
    if len(images) < len(catalogue.SCENES) * len(catalogue.VARIANTS):
        print("figure1.png not written: it needs all four images (--scene all --variant all)")
        return None
    return figure.compose_figure(images, args.out / "figure1.png")


def write_density_figure(args) -> Path | None:
    stills = [(catalogue.DENSITY_SCENE, v) for v in ("adaptive", *catalogue.DENSITY_VARIANTS)]
    if not all(still in args.stills for still in stills):
        return None
    return figure.compose_row({still: args.out / figure.image_name(*still) for still in stills},
                              args.out / "density.png")


def main(argv: list[str] | None = None) -> int:
    """Entry point; ``argv`` is a whole command line like sys.argv (options after ``--``
    when it is Blender's). Returns the exit status."""
    argv = sys.argv if argv is None else argv
    try:
        args = parse_args(argv)
    except UsageError as error:
        print(f"render.py: error: {error}", file=sys.stderr)
        return 2
    except SystemExit as exit_:  # argparse has printed its message
        return int(exit_.code or 0)
    start = time.monotonic()
    bpy = import_bpy()
    timings = [render_scene(bpy, s, v, args) for s, v in args.stills]
    if not args.no_figure:
        try:
            paths = [write_figure(args), write_density_figure(args)]
        except (figure.ToolMissing, RuntimeError) as error:
            print(f"render.py: error: {error}", file=sys.stderr)
            return 1
        for path in filter(None, paths):
            print(f"figure: {path}")
    print_summary(timings, time.monotonic() - start, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
