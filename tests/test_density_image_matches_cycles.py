"""The Image density: generator/density_image.py's ``sample`` equals OSL_SAMPLE rendered
by Cycles (bpy 5.3 and, marker bpy45, 4.5) on small non-square, non-power-of-two images
(8-bit and 16-bit gray PNG, an RGB PNG, a float EXR), at texel centres, texel edges,
outside [0, 1] and random points, Closest and Linear; a missing file reads 0 and does
not crash; a Blender-relative "//" path works once the .blend is saved.

Also pinned: a gettextureinfo the optimizer can fold crashes Cycles 5.3; the raw ``texture(path, u, 1 - v, "interp", "closest", "wrap", "clamp")``
is the file's texel in 4.5 (OpenImageIO) but the image upside down, bilinear, in 5.3
(Cycles' own lookup ignores the options): why OSL_SAMPLE reads texel centres.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from generator import density_image
from renders.bpy_process import run_bpy_function

TOLERANCE = 1e-6

PROBE_OSL = density_image.OSL_SAMPLE + r"""
shader density_image_probe(color Query = 0, string Path = "", int Closest = 0, int Mode = 0,
                           output color Out = 0)
{
    float qu = Query[0], qv = Query[1];
    // "exists" with a data name the optimizer cannot fold (see density_image.py)
    string exists_name = (P[0] == 1e38) ? "" : "exists";
    int exists = 0;
    gettextureinfo(Path, exists_name, exists);
    float value = 0.0;
    if (Mode == 0)
        value = density_image(Path, qu, qv, Closest);
    else if (Mode == 1)
        value = texture(Path, qu, 1.0 - qv, "interp", "closest", "wrap", "clamp", "width", 0.0);
    else
        value = texture(Path, qu, 1.0 - qv, "interp", "linear", "wrap", "clamp", "width", 0.0);
    Out = color(value, exists, qv);
}
"""

# (file name, OIIO format, width, height, channels)
IMAGES = (("gray8.png", "uint8", 7, 5, 1), ("gray16.png", "uint16", 9, 6, 1),
          ("rgb8.png", "uint8", 6, 7, 3), ("float.exr", "float", 5, 3, 1))


def _stored_values(fmt, w, h, channels, seed):
    rng = np.random.default_rng(seed)
    if fmt == "uint8":
        values = rng.permutation(256)[: w * h * channels].astype(np.uint8)  # distinct
    elif fmt == "uint16":
        values = rng.permutation(65536)[: w * h * channels].astype(np.uint16)
    else:
        values = rng.uniform(-0.5, 3.0, w * h * channels).astype(np.float32)
    return values.reshape(h, w, channels)


def write_images(folder: Path) -> dict:
    """The test images, written with OpenImageIO in a separate process (the bundled or
    pip module, whichever density_image finds); name -> (path, first channel as
    stored in float32, top row first)."""
    folder.mkdir(parents=True, exist_ok=True)
    expected = {}
    for k, (name, fmt, w, h, channels) in enumerate(IMAGES):
        stored = _stored_values(fmt, w, h, channels, k)
        np.save(folder / f"{name}.npy", stored)
        scale = {"uint8": 255.0, "uint16": 65535.0, "float": 1.0}[fmt]
        expected[name] = (folder / name, (stored[:, :, 0].astype(np.float64) / scale))
    code = r"""
import sys, numpy as np
from pathlib import Path
from generator.density_image import _openimageio
oiio = _openimageio()
folder = Path(sys.argv[1])
for name, fmt in zip(sys.argv[2::2], sys.argv[3::2]):
    stored = np.load(folder / f"{name}.npy")
    h, w, c = stored.shape
    out = oiio.ImageOutput.create(str(folder / name))
    assert out.open(str(folder / name), oiio.ImageSpec(w, h, c, fmt)), oiio.geterror()
    assert out.write_image(np.ascontiguousarray(stored)), out.geterror()
    out.close()
"""
    args = [a for name, fmt, *_ in IMAGES for a in (name, fmt)]
    subprocess.run([sys.executable, "-c", code, str(folder), *args], check=True,
                   cwd=Path(__file__).resolve().parent.parent)
    return expected


def queries(w: int, h: int, n_random: int = 200, seed: int = 0) -> np.ndarray:
    """(n, 4) float32 (u, v, 0, 0): texel centres, texel edges and corners, beyond the
    image, and random points in [-0.3, 1.3]^2."""
    us = np.concatenate([(np.arange(w) + 0.5) / w, np.arange(w + 1) / w, [-0.4, -1e-7, 1.0 + 1e-7, 1.7]])
    vs = np.concatenate([(np.arange(h) + 0.5) / h, np.arange(h + 1) / h, [-0.4, -1e-7, 1.0 + 1e-7, 1.7]])
    grid = np.stack(np.meshgrid(us, vs), -1).reshape(-1, 2)
    rng = np.random.default_rng(seed)
    random = rng.uniform(-0.3, 1.3, (n_random, 2))
    uv = np.concatenate([grid, random, [[1e9, -1e9], [-3e38, 3e38]]])
    q = np.zeros((len(uv), 4), np.float32)
    q[:, :2] = uv
    return q


def at_centres(values: np.ndarray, w: int, h: int) -> np.ndarray:
    """The (h, w) values at the texel centres of ``queries(w, h)``, row 0 the bottom."""
    nu, nv = w + (w + 1) + 4, h + (h + 1) + 4
    return values[: nu * nv].reshape(nv, nu)[:h, :w]


def render(cases: list, q: np.ndarray, blend: Path | None = None) -> tuple[dict, np.ndarray]:
    """Cycles' Out (cases, n, 3) for PROBE_OSL with each case's inputs typed on the node."""
    with tempfile.TemporaryDirectory(prefix="density-image-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", q)
        (job / "job.json").write_text(json.dumps(
            {"shader": PROBE_OSL, "cases": cases, "blend": str(blend) if blend else None}))
        info = run_bpy_function("tests.bpy_side.density_image_side:render", job_dir=str(job))
        return info, np.load(job / "render.npy")


def _sampled(pixels, q, closest):
    return np.array([density_image.sample(pixels, u, v, closest) for u, v in q[:, :2]],
                    np.float64)


@pytest.fixture(scope="module")
def cycles(tmp_path_factory):
    folder = tmp_path_factory.mktemp("density_images")
    images = write_images(folder)
    per_image = {name: queries(w, h, seed=k) for k, (name, _, w, h, _) in enumerate(IMAGES)}
    n = max(len(q) for q in per_image.values())
    # one query set for all cases: each image's own set, padded with its first query
    cases, layout = [], []
    for name in images:
        for closest in (1, 0):
            for mode in (0, 1, 2) if closest else (0,):
                cases.append({"Path": str(images[name][0]), "Closest": closest, "Mode": mode})
                layout.append((name, closest, mode))
    cases.append({"Path": str(folder / "missing.png"), "Closest": 0, "Mode": 0})
    cases.append({"Path": "//gray8.png", "Closest": 1, "Mode": 0})
    cases.append({"Path": "", "Closest": 1, "Mode": 0})
    start = time.perf_counter()
    results = {}
    for name, q in per_image.items():  # one render per image: its own queries
        padded = np.concatenate([q, np.repeat(q[:1], n - len(q), 0)])
        these = [i for i, (lname, _, _) in enumerate(layout) if lname == name]
        saved = name != "float.exr"  # the last render: an unsaved file ("//" unresolved)
        info, out = render([cases[i] for i in these] + cases[len(layout):], padded,
                           blend=folder / "probe.blend" if saved else None)
        for i, o in zip(these, out):
            results[layout[i]] = o[: len(q)]
        results[("missing", name)] = out[len(these):, : len(q)]
        results[("saved", name)] = saved
    seconds = time.perf_counter() - start
    print(f"bpy {info['version']}: 4 renders, {seconds:.1f} s, render {info['render_seconds']:.2f} s")
    return {"images": images, "queries": per_image, "results": results,
            "version": tuple(info["version"]), "seen": info["seen"]}


@pytest.mark.slow
@pytest.mark.bpy45
def test_osl_sample_matches_reference(cycles):
    report, worst = [], 0.0
    for name, (path, _) in cycles["images"].items():
        pixels = density_image.load(path)
        q = cycles["queries"][name]
        for closest in (1, 0):
            seen = cycles["results"][(name, closest, 0)]
            assert np.array_equal(seen[:, 2], q[:, 1]), "the queries reached the shader"
            assert np.all(seen[:, 1] == 1), "gettextureinfo exists"
            ours = _sampled(pixels, q, closest)
            err = np.abs(seen[:, 0] - ours)
            worst = max(worst, float(err.max()))
            report.append(f"{name} closest={closest}: max |Cycles - sample| {err.max():.3g}, "
                          f"bit-equal {np.mean(seen[:, 0] == ours.astype(np.float32)):.0%}")
            assert err.max() <= TOLERANCE, report[-1]
    print(f"bpy {cycles['version']}:\n" + "\n".join(report))


@pytest.mark.slow
@pytest.mark.bpy45
def test_load_is_the_stored_first_channel_and_cycles_agrees(cycles):
    """load() is v / 255, v / 65535, the float; Cycles' Closest at texel centres too."""
    for name, (path, expected) in cycles["images"].items():
        pixels = density_image.load(path)
        assert pixels.dtype == np.float32 and pixels.shape == expected.shape
        assert np.max(np.abs(pixels - expected)) <= 1.2e-7, name
        h, w = pixels.shape
        seen = at_centres(cycles["results"][(name, 1, 0)][:, 0], w, h)  # row 0 the bottom
        assert np.array_equal(seen[::-1], pixels), name


@pytest.mark.slow
@pytest.mark.bpy45
def test_raw_texture_conventions_of_this_version(cycles):
    """4.5: texture(u, 1 - v) with "closest"/"clamp" is OIIO's texel lookup. 5.3: the
    same call reads the image upside down, bilinear, black outside: options ignored."""
    name = "gray8.png"
    pixels = density_image.load(cycles["images"][name][0])
    h, w = pixels.shape
    q = cycles["queries"][name]
    raw_closest = cycles["results"][(name, 1, 1)][:, 0]
    raw_linear = cycles["results"][(name, 1, 2)][:, 0]
    centres = at_centres(raw_closest, w, h)  # row 0 the bottom
    if cycles["version"] >= (5, 0):
        flipped = pixels[::-1]
        assert np.max(np.abs(centres[::-1] - flipped)) <= 1e-6  # t = 0 is the bottom row
        assert np.array_equal(raw_closest, raw_linear)          # "interp" ignored
        outside = (q[:, 0] < -0.1) | (q[:, 0] > 1.1)
        assert np.all(raw_closest[outside] == 0.0)              # Clip, not "clamp"
    else:
        assert np.array_equal(centres[::-1], pixels)            # t = 0 is the top row
        ours = _sampled(pixels, q, 1)
        linear = _sampled(pixels, q, 0)
        # OIIO's own arithmetic: not on a texel edge (Closest may round either way there)
        # and not at 1e9 or 3e38 (out of its range); elsewhere OIIO's texel or bilinear
        x, y = q[:, 0].astype(np.float64) * w, q[:, 1].astype(np.float64) * h
        on_edge = (np.abs(x - np.round(x)) < 1e-3) | (np.abs(y - np.round(y)) < 1e-3)
        moderate = np.all(np.abs(q[:, :2]) < 2.0, axis=1)
        bad = moderate & ((np.abs(raw_closest - ours) > TOLERANCE) & ~on_edge
                          | (np.abs(raw_linear - linear) > TOLERANCE))
        assert not bad.any(), (q[bad, :2], raw_closest[bad], ours[bad], raw_linear[bad], linear[bad])
        assert np.mean(moderate & ~on_edge) > 0.5


@pytest.mark.slow
@pytest.mark.bpy45
def test_missing_file_and_empty_path_read_zero_relative_path_needs_a_saved_file(cycles):
    """No crash (the renders above finished); density 0 and exists 0 for a missing file
    and for an empty path. Blender's "//gray8.png" typed on the node reaches the shader
    resolved against the saved .blend's folder (the gray8 image, exactly), and reads 0
    while the file is unsaved."""
    gray8, _ = cycles["images"]["gray8.png"]
    for name in cycles["images"]:
        missing, relative, empty = cycles["results"][("missing", name)]
        for out in (missing, empty):
            assert np.all(out[:, 0] == 0.0) and np.all(out[:, 1] == 0.0), name
        if cycles["results"][("saved", name)]:
            q = cycles["queries"][name]
            assert np.all(relative[:, 1] == 1.0), name
            assert np.array_equal(relative[:, 0],
                                  _sampled(density_image.load(gray8), q, 1).astype(np.float32))
        else:
            assert np.all(relative[:, 0] == 0.0) and np.all(relative[:, 1] == 0.0), name
    assert not cycles["results"][("saved", "float.exr")]
    assert cycles["seen"][-2]["Path"] == "//gray8.png"  # typed on the node as given


@pytest.mark.slow
@pytest.mark.bpy45
def test_foldable_gettextureinfo_crashes_cycles_5_only(cycles):
    """Why OSL_SAMPLE hides its data name from the optimizer: gettextureinfo with a
    constant file and data name kills the Cycles 5.3 process (segmentation fault) and
    works in 4.5."""
    from renders.bpy_process import BpyScriptError
    shader = PROBE_OSL.replace('string exists_name = (P[0] == 1e38) ? "" : "exists";',
                               'string exists_name = "exists";')
    assert shader != PROBE_OSL
    path = str(cycles["images"]["gray8.png"][0])
    q = queries(7, 5, n_random=0)
    with tempfile.TemporaryDirectory(prefix="density-image-") as tmp:
        job = Path(tmp)
        np.save(job / "queries.npy", q)
        (job / "job.json").write_text(json.dumps(
            {"shader": shader, "cases": [{"Path": path, "Closest": 1, "Mode": 0}]}))
        if cycles["version"] >= (5, 0):
            with pytest.raises(BpyScriptError, match="exited with -11"):
                run_bpy_function("tests.bpy_side.density_image_side:render", job_dir=str(job))
        else:
            run_bpy_function("tests.bpy_side.density_image_side:render", job_dir=str(job))
            assert np.all(np.load(job / "render.npy")[0, :, 1] == 1.0)


def test_sample_properties():
    """Pure Python: texel centres give the texel in both modes; the bilinear midpoint
    of two texels is their average; outside extends the edge; rows count from the
    bottom (v up)."""
    rng = np.random.default_rng(5)
    pixels = rng.uniform(0, 1, (5, 7)).astype(np.float32)
    h, w = pixels.shape
    for j in range(h):
        for i in range(w):
            u, v = (i + 0.5) / w, (j + 0.5) / h
            want = pixels[h - 1 - j, i]
            assert density_image.sample(pixels, u, v, 1) == want
            assert abs(density_image.sample(pixels, u, v, 0) - want) <= 1e-7
    # midpoints between horizontal and vertical neighbours
    for j in range(h):
        for i in range(w - 1):
            got = density_image.sample(pixels, (i + 1) / w, (j + 0.5) / h, 0)
            assert abs(got - (pixels[h - 1 - j, i] + pixels[h - 1 - j, i + 1]) / 2) <= 1e-6
    got = density_image.sample(pixels, 0.5 / w, 1.0 / h, 0)
    assert abs(got - (pixels[h - 1, 0] + pixels[h - 2, 0]) / 2) <= 1e-6
    # Extend: beyond every edge the edge texel (and its linear blend along the edge)
    assert density_image.sample(pixels, -3.0, -3.0, 0) == pixels[h - 1, 0]
    assert density_image.sample(pixels, 5.0, 5.0, 1) == pixels[0, w - 1]
    assert density_image.sample(pixels, 1e30, -1e30, 0) == pixels[h - 1, w - 1]
    assert density_image.sample(pixels, 0.0, 0.0, 0) == pixels[h - 1, 0]
    # Closest switches at texel edges, Linear is continuous there
    assert density_image.sample(pixels, 1 / w - 1e-6, 0.1, 1) == pixels[h - 1, 0]
    assert density_image.sample(pixels, 1 / w + 1e-6, 0.1, 1) == pixels[h - 1, 1]
    # the two modes differ off the centres
    assert density_image.sample(pixels, 0.3, 0.3, 0) != density_image.sample(pixels, 0.3, 0.3, 1)


def test_load_reads_what_was_written(tmp_path):
    images = write_images(tmp_path)
    for name, (path, expected) in images.items():
        pixels = density_image.load(path)
        assert pixels.shape == expected.shape and pixels.dtype == np.float32
        assert np.max(np.abs(pixels - expected)) <= 1.2e-7, name
    with pytest.raises(FileNotFoundError):
        density_image.load(tmp_path / "missing.png")
