"""Compare a render with a reference the way Blender's own render tests do, and report.

OpenImageIO's ``idiff`` runs in its own process (never next to bpy, see docs/design.md#openimageio-clash):
a pixel fails when a channel differs by more than FAIL_THRESHOLD, the image fails when
more than FAIL_PERCENT of its pixels fail. On failure an HTML page shows the new image,
the reference and their difference amplified DIFF_GAIN times.
"""
from __future__ import annotations

import html
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from renders.figure import find_oiio_tool, oiiotool

FAIL_THRESHOLD = 0.016   # as Blender's tests/python/modules/render_report.py
FAIL_PERCENT = 1.0
DIFF_GAIN = 16

IDIFF_PASS_CODES = (0, 1)  # 0 identical within warn, 1 warning only; 2 fail, 3 size, 4 file


@dataclass
class Comparison:
    passed: bool
    failed_percent: float | None
    output: str

    def describe(self) -> str:
        share = "?" if self.failed_percent is None else f"{self.failed_percent:.2f}%"
        return (f"{share} of pixels differ by more than {FAIL_THRESHOLD} "
                f"(fails above {FAIL_PERCENT}%)")


def compare_images(new: Path, reference: Path) -> Comparison:
    result = subprocess.run([find_oiio_tool("idiff"), "-fail", str(FAIL_THRESHOLD),
                             "-failpercent", str(FAIL_PERCENT), str(reference), str(new)],
                            capture_output=True, text=True)
    output = result.stdout + result.stderr
    return Comparison(result.returncode in IDIFF_PASS_CODES, failed_percent(output), output)


def failed_percent(idiff_output: str) -> float | None:
    """The share of pixels over the fail threshold, from idiff's 'N pixels (P%) over T'."""
    over = re.findall(r"\(([\d.]+)%\) over ([\d.e-]+)", idiff_output)
    for percent, threshold in over:
        if abs(float(threshold) - FAIL_THRESHOLD) < 1e-9:
            return float(percent)
    return 0.0 if "PASS" in idiff_output and not over else None


def write_report(new: Path, reference: Path, comparison: Comparison, folder: Path) -> Path:
    """An HTML page beside copies of the new image, the reference and the amplified
    difference; returns its path."""
    folder.mkdir(parents=True, exist_ok=True)
    stem = new.stem
    copies = {"new": folder / f"{stem}.new.png", "reference": folder / f"{stem}.reference.png",
              "difference": folder / f"{stem}.diff.png"}
    shutil.copyfile(new, copies["new"])
    shutil.copyfile(reference, copies["reference"])
    oiiotool(str(new), "--ch", "R,G,B", str(reference), "--ch", "R,G,B", "--sub", "--abs",
             "--mulc", str(DIFF_GAIN), "-o", str(copies["difference"]))
    cells = "".join(f"<td><img src='{path.name}' width=384><br>{label}</td>"
                    for label, path in copies.items())
    page = folder / f"{stem}.html"
    page.write_text(f"<html><body><h2>{html.escape(stem)}: {html.escape(comparison.describe())}"
                    f"</h2><table><tr>{cells}</tr></table><p>difference x{DIFF_GAIN}</p>"
                    f"<pre>{html.escape(comparison.output)}</pre></body></html>")
    return page
