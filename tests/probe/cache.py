"""The reference model's results for probed queries, cached on disk and computed in
parallel processes."""
from __future__ import annotations

import json
import os

import numpy as np

from renders.bpy_process import REPO

from .compare import compare, reference_outputs
from .encoding import settings_of

# Reference results are cached here, keyed by the generator's sources, the settings and
# the queries: the reference takes seconds per call in 4D, the render milliseconds.
REFERENCE_CACHE = REPO / "tests" / "out" / "reference-cache"


def reference_sources() -> list:
    """The files the reference's results depend on: the generator but its OSL emitter
    (so shader work does not recompute the reference), and the settings vocabulary."""
    generator = [p for p in sorted((REPO / "generator").glob("*.py")) if p.name != "emit_osl.py"]
    return generator + [REPO / "addon" / "vocabulary.py"]


def _reference_key(values: dict, settings: dict) -> str:
    import hashlib
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
    for source in reference_sources():
        digest.update(source.read_bytes())
    digest.update(values["Vector"].tobytes() + values["W"].tobytes())
    return digest.hexdigest()[:32]


def _reference_job(job):
    values, settings = job
    path = REFERENCE_CACHE / (_reference_key(values, settings) + ".npz")
    if path.exists():
        with np.load(path) as cached:
            return dict(cached)
    ref = reference_outputs(values, settings)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(f".{os.getpid()}.npz")
    np.savez(partial, **ref)
    os.replace(partial, path)
    return ref


def compare_all(result, workers: int | None = None) -> list:
    """compare() for every combination of a ProbeResult, the reference evaluated in
    parallel processes, once per settings (the traversal does not change exact results)
    and query set."""
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing
    jobs, keys = {}, []
    for combo, values in zip(result.combinations, result.values):
        settings = settings_of(combo)
        key = (json.dumps({k: v for k, v in settings.items() if k != "Traversal"}),
               values["Vector"].tobytes(), values["W"].tobytes())
        jobs.setdefault(key, (values, settings))
        keys.append(key)
    workers = workers or min(len(jobs), os.cpu_count() or 1)
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        refs = dict(zip(jobs, pool.map(_reference_job, jobs.values())))
    return [compare(values, settings_of(combo), refs[key])
            for combo, values, key in zip(result.combinations, result.values, keys)]
