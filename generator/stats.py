"""Visit statistics: cells whose feature point is computed per query, by method.

``oracle`` counts the leaves whose box lies nearer to the query (in its metric) than the
true F_n: any exact method must compute those. ``wrong`` counts queries where a
traversal differs from brute force (must be 0); ``wrong_without_extension`` is the same
for the optimal order without the exactness ring search (what the paper's loop gives).
"""
from __future__ import annotations

import os
from dataclasses import replace
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from addon import vocabulary as vocab

from .oracle import brute_force
from .reference import Settings, query_points, sanitize, search
from .tables import PAPER_DIMENSIONS, tables

GRIDS = {choice.identifier.lower(): choice.code for choice in vocab.GRID.choices}


def random_queries(n: int, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-50.0, 50.0, (n, 3)), rng.uniform(-50.0, 50.0, n)


def compare_case(settings: Settings, vectors, w) -> dict:
    s = sanitize(settings)
    q = query_points(vectors, w, s)
    truth, _, _, oracle_visits = brute_force(q, s)
    row = {"oracle": float(oracle_visits.mean())}
    for name, traversal, exact in (("optimal", 0, True), ("worley", 1, True),
                                   ("optimal_without_extension", 0, False)):
        found = search(q, replace(s, traversal=traversal), exact=exact)
        wrong = int((found.best != truth).any(axis=1).sum())
        if exact:
            row[name] = float(found.visits.mean())
            row.setdefault("wrong", 0)
            row["wrong"] += wrong
        else:
            row["wrong_without_extension"] = wrong
    return row


def feature_visits(settings: Settings, vectors, w) -> dict:
    """Smooth F1, Distance to Edge, N-Sphere Radius: mean points computed per query by
    both passes, and the queries where they differ from the brute force (must be 0)."""
    from .oracle import brute_force_feature
    from .reference import two_pass
    s = sanitize(settings)
    q = query_points(vectors, w, s)
    found, truth = two_pass(q, s), brute_force_feature(q, s)
    wrong = np.zeros(len(q), bool)
    for key in ("distance", "color", "point", "random", "radius"):
        diff = np.abs(found[key] - truth[key]).reshape(len(q), -1).max(axis=1)
        wrong |= diff > 1e-9
    return {"visits": float(found["visits"].mean()), "wrong": int((wrong & ~truth["tie"]).sum())}


def _case(args) -> dict:
    d, grid, n, metric, queries = args
    vectors, w = random_queries(queries)
    return compare_case(Settings(dimensions=d, feature=n - 1, grid=grid, metric=metric,
                                 max_depth=2), vectors, w)


def visit_statistics(queries: int = 1000, metric: int = 0, dimensions=PAPER_DIMENSIONS) -> dict:
    result = {"queries": queries, "metric": metric, "visits": {}, "neighbors": {},
              "primaries": {}, "regions": {}}
    cases = [(d, grid, n, metric, queries) for d in dimensions for grid in GRIDS.values()
             for n in range(1, 5)]
    # the slow 4D cases first, spread over the cores
    ordered = sorted(cases, reverse=True)
    with ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        rows = dict(zip(ordered, pool.map(_case, ordered)))
    for d in PAPER_DIMENSIONS:
        T = tables(d)
        result["neighbors"][str(d)] = T.n_neighbors
        result["primaries"][str(d)] = T.n_primaries
        result["regions"][str(d)] = T.n_regions
        if d not in dimensions:
            continue
        result["visits"][str(d)] = {
            grid_name: {f"F{n}": rows[(d, grid, n, metric, queries)] for n in range(1, 5)}
            for grid_name, grid in GRIDS.items()}
    return result


def format_table(result: dict) -> str:
    lines = [f"Mean cells whose feature point is computed per query ({result['queries']} queries, "
             "Euclidean, adaptive max depth 2, split probability 0.5)", "",
             "| d | grid | n | optimal | worley | oracle | optimal/worley | wrong | wrong w/o extension |",
             "|---|---|---|---|---|---|---|---|---|"]
    for d, grids in result["visits"].items():
        for grid, cases in grids.items():
            for n, c in cases.items():
                lines.append(f"| {d} | {grid} | {n} | {c['optimal']:.2f} | {c['worley']:.2f} | "
                             f"{c['oracle']:.2f} | {c['optimal'] / c['worley']:.2f} | {c['wrong']} | "
                             f"{c['wrong_without_extension']} |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------
# The table of make test-exhaustive (tests write one JSON result per case or render)

def exhaustive_rows(folder) -> list[dict]:
    """Results in folder summed per dimension x grid (reference against the oracle) and
    per kind of render (OSL in Cycles against the reference)."""
    import json
    from pathlib import Path
    rows = {}
    for path in sorted(Path(folder).glob("*.json")):
        r = json.loads(path.read_text())
        if r["kind"] == "reference" and "density" in r:
            density = vocab.DENSITY.by_code(r["density"]).label
            key = (f"reference = oracle, adaptive, {density} density", "1D-4D, features rotated")
            queries = r["queries"]
        elif r["kind"] == "reference":
            grid = vocab.GRID.by_code(r["grid"]).label.lower()
            key = (f"reference = oracle, {r['d']}D {grid}",
                   f"{len(vocab.FEATURE.choices)} features x {len(vocab.DISTANCE.choices)} metrics")
            queries = r["queries"]
        else:
            name = "every combination" if r["name"].startswith("batch") else r["name"]
            key = (f"OSL = reference, {name}", "renders")
            queries = r["queries"]
        row = rows.setdefault(key, {"what": key[0], "cases": 0, "queries": 0, "wrong": 0,
                                    "worst": 0.0, "seconds": 0.0})
        row["cases"] += 1
        row["queries"] += queries
        row["wrong"] += r["wrong"]
        row["worst"] = max(row["worst"], r["worst"])
        row["seconds"] += r["seconds"]
    return sorted(rows.values(), key=lambda row: not row["what"].startswith("reference"))


def format_exhaustive_table(rows: list[dict]) -> str:
    lines = ["| check | cases | queries | wrong | worst error | seconds |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['what']} | {r['cases']} | {r['queries']:,} | {r['wrong']} | "
                     f"{r['worst']:.2g} | {r['seconds']:.0f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    import sys
    print(format_exhaustive_table(exhaustive_rows(sys.argv[1])))
