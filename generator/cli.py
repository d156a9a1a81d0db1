"""Command line: write osl/, check it is up to date, print visit statistics."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from . import emit_osl

OSL_DIR = Path(__file__).resolve().parent.parent / "osl"


def write(out_dir: Path = OSL_DIR) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in emit_osl.generate().items():
        path = out_dir / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
            written.append(path)
    return written


def stale(out_dir: Path = OSL_DIR) -> list[str]:
    """Files of out_dir that differ from what the generator writes (or are extra/missing)."""
    expected = emit_osl.generate()
    problems = [name for name, text in expected.items()
                if not (out_dir / name).exists() or (out_dir / name).read_text() != text]
    problems += [p.name for p in sorted(out_dir.glob("*.osl")) if p.name not in expected]
    return problems


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m generator",
                                     description="Generate the Cellular Noise OSL shader.")
    parser.add_argument("command", nargs="?", choices=["write", "stats"], default="write")
    parser.add_argument("--check", action="store_true",
                        help="exit 1, naming the files, when osl/ differs from the generator's output")
    parser.add_argument("--json", action="store_true", help="stats: print one JSON object")
    parser.add_argument("--queries", type=int, default=1000, help="stats: queries per case")
    parser.add_argument("--dimensions", type=int, nargs="+", default=[2, 3, 4],
                        choices=[2, 3, 4], help="stats: which dimensions to measure")
    args = parser.parse_args(argv)
    if args.command == "stats":
        from .stats import visit_statistics, format_table
        result = visit_statistics(args.queries, dimensions=tuple(args.dimensions))
        print(json.dumps(result, indent=1) if args.json else format_table(result))
        return 0 if all_zero_wrong(result) else 1
    if args.check:
        problems = stale()
        for name in problems:
            print(f"osl/{name} is stale: run `python -m generator` and commit it")
        return 1 if problems else 0
    for path in write():
        print(f"wrote {path}")
    return 0


def all_zero_wrong(result: dict) -> bool:
    return all(case["wrong"] == 0 for dim in result["visits"].values()
               for grid in dim.values() for case in grid.values())
