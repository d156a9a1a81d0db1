"""The Figure 1 scenes rendered small and fast, compared with stored references.

References live in tests/references/<major.minor>/ of the bpy under test. With
CELLULAR_UPDATE_REFERENCES=1 (``make update-references``) the new renders replace them.
Renders go through render.main() with Blender's argv (``blender -b --python ... -- ...``),
so that path is tested too. The comparison (renders/compare.py) is proven able to fail:
a changed seed, feature or grid must be reported as different.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from renders import catalogue, compare, figure
from renders.bpy_process import REPO, bpy_version, run_bpy

VERSION = "%d.%d" % bpy_version()
REFERENCES = REPO / "tests" / "references" / VERSION
OUT = REPO / "tests" / "out" / "render" / VERSION
UPDATE = os.environ.get("CELLULAR_UPDATE_REFERENCES") == "1"
RESOLUTION, SAMPLES, SEED = (128, 96), 4, 0
BLENDER_ARGV = ["blender", "-b", "--python", "renders/render.py", "--"]
CASES = list(catalogue.STILLS)  # Figure 1's four and the rock's two density variants
# Tests of the machinery itself; `make update-references` skips them to stay cheap.
not_when_updating = pytest.mark.skipif(UPDATE, reason="tests the comparison, not references")


def render_options(out: Path, *extra: str) -> list[str]:
    return [*BLENDER_ARGV, "--resolution", "%dx%d" % RESOLUTION, "--samples", str(SAMPLES),
            "--seed", str(SEED), "--out", str(out), "--no-figure", *extra]


@pytest.fixture(scope="module")
def rendered() -> Path:
    """All four scenes, rendered in one fresh bpy process through render.main()."""
    shutil.rmtree(OUT, ignore_errors=True)
    status = run_bpy(f"from renders import render\nreport(render.main({render_options(OUT)!r}))")
    assert status == [0]
    return OUT


def assert_same(new: Path, reference: Path, what: str):
    comparison = compare.compare_images(new, reference)
    if not comparison.passed:
        page = compare.write_report(new, reference, comparison, OUT / "report")
        pytest.fail(f"{what}: {comparison.describe()}; report: {page}", pytrace=False)


def check_against_reference(new: Path, references: Path):
    """Pass, fail (with an HTML report) or skip: the verdict for one rendered image."""
    reference = references / new.name
    if UPDATE:
        references.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(new, reference)
        return
    if not references.is_dir():
        pytest.skip(f"no references for Blender {VERSION} (no folder {references}): "
                    f"create them with `make update-references` to compare on this version")
    if not reference.is_file():
        pytest.fail(f"missing reference {reference}: create it with `make update-references` "
                    f"(CELLULAR_UPDATE_REFERENCES=1), look at it, and commit it", pytrace=False)
    assert_same(new, reference, f"{new.name} differs from its reference")


@pytest.mark.bpy45
@pytest.mark.slow
@pytest.mark.parametrize("scene, variant", CASES, ids=[f"{s}_{v}" for s, v in CASES])
def test_render_matches_reference(rendered, scene, variant):
    check_against_reference(rendered / figure.image_name(scene, variant), REFERENCES)


@pytest.mark.bpy45
@not_when_updating
def test_missing_reference_fails_and_says_how_to_create_it(tmp_path):
    new = tmp_path / "rock_uniform.png"
    (tmp_path / "refs").mkdir()
    with pytest.raises(pytest.fail.Exception, match="make update-references"):
        check_against_reference(new, tmp_path / "refs")


@pytest.mark.bpy45
@not_when_updating
def test_version_without_references_is_skipped_with_the_reason(tmp_path):
    with pytest.raises(pytest.skip.Exception, match=f"no references for Blender {VERSION}"):
        check_against_reference(tmp_path / "rock_uniform.png", tmp_path / "no-such-folder")


@not_when_updating
@pytest.mark.bpy45
@pytest.mark.slow
def test_saved_blend_renders_the_same_without_the_addon(rendered, tmp_path):
    """Farm path: the .blend alone, in a fresh process that never imports the add-on."""
    name = "flake_adaptive"
    shutil.copyfile(rendered / f"{name}.blend", tmp_path / f"{name}.blend")
    facts = run_bpy(f"""
        import sys
        bpy.ops.wm.open_mainfile(filepath={str(tmp_path / (name + '.blend'))!r})
        bpy.ops.render.render(animation=True)  # as `blender -b file.blend -a` on a farm
        report({{"addon_modules": [m for m in sys.modules if m == "addon"
                                   or m.startswith("addon.") or "cellular" in m],
                "addons": [a.module for a in bpy.context.preferences.addons],
                "output": bpy.context.scene.render.filepath}})
    """)[0]
    assert facts["addon_modules"] == [] and not any("cellular" in a for a in facts["addons"])
    assert facts["output"] == f"//{name}_####"
    assert_same(tmp_path / f"{name}_0001.png", rendered / f"{name}.png",
                "the saved .blend renders differently in a fresh process")


@pytest.fixture(scope="module")
def changed(rendered) -> Path:
    """flake_uniform again with another seed, and with feature F2 instead of F1."""
    out = OUT / "changed"
    shutil.rmtree(out, ignore_errors=True)
    run_bpy(f"""
        import addon
        from pathlib import Path
        from renders import render, scenes
        argv = {render_options(out / "seed", "--scene", "flake", "--variant", "uniform",
                               "--seed", str(SEED + 7), "--no-blend")!r}
        assert render.main(argv) == 0
        scene = scenes.build("flake", "uniform", seed={SEED})
        scenes.configure_render(scene, {RESOLUTION[0]}, {RESOLUTION[1]}, {SAMPLES})
        for material in bpy.data.materials:
            for node in material.node_tree.nodes:
                if addon.is_cellular_node(node):
                    addon.set_settings(node, feature="F2")
        render.render_still(bpy, Path({str(out / 'feature' / 'flake_uniform.png')!r}), "F2")
    """)
    return out


@not_when_updating
@pytest.mark.slow
@pytest.mark.parametrize("change", ["seed", "feature"])
def test_comparison_reports_a_changed_setting(rendered, changed, change):
    comparison = compare.compare_images(changed / change / "flake_uniform.png",
                                        rendered / "flake_uniform.png")
    assert not comparison.passed, f"a changed {change} went unnoticed: {comparison.describe()}"


@not_when_updating
@pytest.mark.slow
@pytest.mark.parametrize("scene", figure.SCENES)
def test_comparison_reports_a_changed_grid(rendered, scene):
    comparison = compare.compare_images(rendered / f"{scene}_adaptive.png",
                                        rendered / f"{scene}_uniform.png")
    assert not comparison.passed, f"uniform and adaptive {scene} look alike: {comparison.describe()}"


@not_when_updating
@pytest.mark.slow
@pytest.mark.parametrize("variant", catalogue.DENSITY_VARIANTS)
def test_comparison_reports_a_directed_density(rendered, variant):
    """The Noise and the painted density change the rock's cells (the linear one's
    picture would pass for them otherwise)."""
    scene = catalogue.DENSITY_SCENE
    comparison = compare.compare_images(rendered / f"{scene}_{variant}.png",
                                        rendered / f"{scene}_adaptive.png")
    assert not comparison.passed, f"{variant} density looks like the linear one: {comparison.describe()}"


@not_when_updating
@pytest.mark.slow
def test_density_figure_has_three_captioned_tiles(rendered, tmp_path):
    scene = catalogue.DENSITY_SCENE
    stills = [(scene, v) for v in ("adaptive", *catalogue.DENSITY_VARIANTS)]
    out = figure.compose_row({s: rendered / figure.image_name(*s) for s in stills},
                             tmp_path / "density.png")
    width, height = figure.image_size(out)
    assert width > 3 * RESOLUTION[0] and RESOLUTION[1] + 18 <= height < 2 * RESOLUTION[1]


@not_when_updating
@pytest.mark.slow
def test_failed_comparison_writes_an_html_report(rendered, tmp_path):
    new, reference = rendered / "rock_adaptive.png", rendered / "rock_uniform.png"
    page = compare.write_report(new, reference, compare.compare_images(new, reference), tmp_path)
    text = page.read_text()
    for image in ("rock_adaptive.new.png", "rock_adaptive.reference.png", "rock_adaptive.diff.png"):
        assert image in text and (tmp_path / image).stat().st_size > 0


@not_when_updating
@pytest.mark.slow
def test_figure_has_four_captioned_tiles(rendered, tmp_path):
    images = {case: rendered / figure.image_name(*case) for case in CASES}
    out = figure.compose_figure(images, tmp_path / "figure1.png")
    width, height = figure.image_size(out)
    assert width > 2 * RESOLUTION[0] and height > 2 * RESOLUTION[1] + 2 * 18
