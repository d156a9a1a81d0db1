# Entry points. Every target sets up what it needs (scripts/setup_env.sh).
PY   := .venv/bin/python
PY45 := .venv-bpy45/bin/python
ARGS ?=

.PHONY: venv generate check package test test-eevee test-bench45 test-slurm test-exhaustive render update-references bench bench-count farm clean

venv:
	@bash scripts/setup_env.sh

generate: venv
	$(PY) -m generator

check: venv
	$(PY) -m generator --check

package: venv
	$(PY) -m scripts.build_extension

# Test files run two at a time (pytest-xdist, one worker per core; a file stays in one
# worker, which shares its bpy process among its tests): most of their time is a bpy
# process starting, compiling shaders and rendering small images on one core.
XDIST := -n auto --dist loadfile
# The second pass's tests: a -m of its own replaces pytest.ini's, so it repeats its
# exclusions (the EEVEE and Slurm tests have targets of their own).
BPY45_TESTS := bpy45 and not exhaustive and not eevee and not slurm

test: venv check package
	$(PY) -m pytest tests $(XDIST)
	$(PY45) -m pytest tests -m "$(BPY45_TESTS)" $(XDIST)

# The fallback of engines without OSL in EEVEE (Mesa's software OpenGL here): a few
# minutes per Blender version, seconds per render. .ci/run runs it after make test.
test-eevee: venv package
	$(PY) -m pytest tests/test_fallback_without_osl.py -m eevee
	$(PY45) -m pytest tests/test_fallback_without_osl.py -m eevee

# The quick benchmark under bpy 4.5 (a minute; make test runs it under 5.3): out of make
# test's second pass to keep make test near 15 minutes. .ci/run runs it.
test-bench45: venv
	$(PY45) -m pytest tests/test_benchmark_quick.py -m bench45

# The farm through a real one-node Slurm cluster against the local pool (root, Debian's
# slurm-wlm and munge, which setup_env.sh installs): two minutes. .ci/run runs it.
test-slurm: venv
	CELLULAR_REQUIRE_SLURM=1 $(PY) -m pytest tests/test_farm_slurm.py -m slurm

# The exactness tests of make test with 10^5 queries per case (10^4 per OSL combination);
# prints the README table from tests/out/exhaustive/. CELLULAR_EXHAUSTIVE_QUERIES=N sizes it.
test-exhaustive: venv
	rm -rf tests/out/exhaustive
	start=$$(date +%s); CELLULAR_EXHAUSTIVE=1 $(PY) -m pytest tests/test_reference_exact.py \
	  tests/test_osl_agrees_with_reference.py -m "exhaustive or not exhaustive" --durations=5; \
	status=$$?; $(PY) -m generator.stats tests/out/exhaustive; \
	echo "wall time $$(( $$(date +%s) - start )) s"; exit $$status

# Blender's Voronoi Texture vs ours (Hash BLENDER_5 under bpy 5.3, BLENDER_4 under 4.5) on
# every case of tests/test_voronoi_parity.py; prints the mismatch table per case
# (tests/out/parity/parity.md). CELLULAR_PARITY_QUERIES=N queries per case (1024).
.PHONY: test-parity
test-parity: venv
	rm -rf tests/out/parity
	start=$$(date +%s); \
	CELLULAR_PARITY_ALL=1 $(PY) -m pytest tests/test_voronoi_parity.py -p no:cacheprovider; s1=$$?; \
	CELLULAR_PARITY_ALL=1 $(PY45) -m pytest tests/test_voronoi_parity.py -m bpy45 -p no:cacheprovider; s2=$$?; \
	$(PY) -m tests.test_voronoi_parity tests/out/parity; \
	echo "wall time $$(( $$(date +%s) - start )) s"; [ $$s1 -eq 0 ] && [ $$s2 -eq 0 ]

render: venv
	$(PY) renders/render.py $(ARGS)

update-references: venv
	CELLULAR_UPDATE_REFERENCES=1 $(PY) -m pytest tests/test_render_references.py
	CELLULAR_UPDATE_REFERENCES=1 $(PY45) -m pytest tests/test_render_references.py -m bpy45

bench: venv
	$(PY) -m renders.benchmark $(if $(QUICK),--quick,) $(ARGS)

# Instructions, branches and simulated mispredictions per query inside OSL's execute,
# net of the empty shader, ours and Blender's Voronoi (callgrind, one render thread):
# counts, not times, so a 1 % change shows on this shared machine (renders/bench/count.py).
bench-count: venv
	$(PY) -m renders.bench.count $(if $(QUICK),--quick,) $(ARGS)

# make farm SCENE=flake FRAMES=1-48 ARGS="--partition long --time 00:20:00" (docs/farm.md)
farm: venv
	$(PY) -m renders.farm $(if $(SCENE),--scene $(SCENE),) $(if $(FRAMES),--frames $(FRAMES),) $(ARGS)

clean:
	rm -rf dist build renders/out tests/out
