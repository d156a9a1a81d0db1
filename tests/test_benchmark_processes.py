"""make bench renders the performance targets' rows in a worker process of their own, each row
netted against the empty shader of its own process (renders/bench/configs.in_processes):
a render's fixed cost grows with the materials in its process (docs/performance.md)."""
from __future__ import annotations

from renders.bench import configs as C
from renders.bench import report, sources


def _planned():
    return C.in_processes(C.noise_configs(4, 1), report.target_rows())


def test_target_rows_and_their_baselines_render_in_a_process_of_their_own():
    planned = _planned()
    by_name = {c["name"]: c for c in planned}
    targets = report.target_rows()
    assert C.blender_name(3, 0) in targets and C.cellular_name(3, 0, depth=2) in targets
    assert {c["name"] for c in planned if c["process"] == 0 and c["kind"] != "empty"} == targets
    # every configuration is still planned once, and netted against an empty of its process
    assert {c["name"] for c in C.noise_configs(4, 1)} <= set(by_name)
    assert len(by_name) == len(planned)
    for cfg in planned:
        empty = by_name[cfg["empty"]]
        assert empty["kind"] == "empty" and empty["process"] == cfg["process"], cfg["name"]
        assert (empty["system"], empty["nodes"]) == (cfg["system"], cfg["nodes"])


def test_a_row_is_netted_against_the_empty_of_its_own_process():
    planned = [c for c in _planned() if c["system"] == "osl" and c["nodes"] == 4
               and (c["kind"] == "empty" or c["name"] in (C.cellular_name(3, 0), C.cellular_name(3, 2)))]
    cpu = {C.empty_name("osl", 4) + C.TARGET_PROCESS_SUFFIX: 1.0, C.empty_name("osl", 4): 3.0,
           C.cellular_name(3, 0): 1.5, C.cellular_name(3, 2): 3.25}
    sample = lambda t: {"wall": t, "cpu": t}  # noqa: E731
    results = {name: {"times": [sample(t)], "first": [sample(t)], "warm_tiny": [sample(t)]}
               for name, t in cpu.items()}
    net = {r["name"]: r["net_s"] for r in report.rows(planned, results, 1000)}
    assert net[C.cellular_name(3, 0)] == 0.5   # target row: its own process's empty (1.0)
    assert net[C.cellular_name(3, 2)] == 0.25  # the other rows: theirs (3.0)


def test_a_variant_row_runs_its_own_file_in_the_process_of_the_row_it_copies(tmp_path):
    osl = tmp_path / "experiment.osl"
    osl.write_text("shader experiment() {}")
    noise = C.with_variants(C.noise_configs(4, 1), {"try": str(osl)})
    planned = {c["name"]: c for c in C.in_processes(noise, report.target_rows())}
    copy, original = planned[C.cellular_name(3, 0) + " [try]"], planned[C.cellular_name(3, 0)]
    assert copy["process"] == original["process"] == 0 and copy["empty"] == original["empty"]
    assert sources.cellular_source(copy) == osl
    assert sources.cellular_source(original).name == "cellular_noise_3d_uniform.osl"
    # only Cellular Noise rows get copies; each copy sits after the row it copies
    assert all(planned[n]["kind"] == "cellular" for n in planned if n.endswith(" [try]"))
    names = [c["name"] for c in noise]
    assert names.index(C.cellular_name(3, 0) + " [try]") == names.index(C.cellular_name(3, 0)) + 1


def test_optimal_over_worley_compares_the_orders_in_one_variant_and_one_process():
    planned = {c["name"]: c for c in _planned()}
    measured = [m for m in report.MEASUREMENTS if m[1] in planned and m[2] in planned]
    assert len(measured) == len(report.MEASUREMENTS) == 10
    for _label, optimal, worley, *_ in measured:
        a, b = planned[optimal], planned[worley]
        assert a["process"] == b["process"] and a["empty"] == b["empty"]
        assert a["traversal"] == "optimal" and b["traversal"] == "worley"
        assert sources.cellular_source(a) == sources.cellular_source(b)
        assert sources.cellular_source(a).name.endswith("_core.osl")
