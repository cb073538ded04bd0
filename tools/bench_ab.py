#!/usr/bin/env python
"""The crash kernel of this checkout against another commit's, alternating in one process.

    .venv/bin/python tools/bench_ab.py [commit=HEAD] [n_flights=20000] [repeats=10] [threads=1]

On a shared machine whose speed drifts from minute to minute, two processes run one after the
other (``tools/bench_before_after.sh``) can differ by more than the change being measured.
Here both versions are imported into one process: the commit's ``src/uastpr`` is exported
(``git archive``) to a temporary directory as the package ``uastpr_ref`` (the package imports
itself only relatively), both compile once, then ``simulate_chunk`` of each runs on the same
inputs (those of ``tools/bench_simulate.py``: the synthetic default city and a Blom demand
sample), one after the other, ``repeats`` times.  Prints, for the reference and for the working
tree, the best and the median rate over the repeats (M runs/s, and per core), their ratio, and
whether the two versions' outputs are bit-identical (else the largest relative difference).
"""

from __future__ import annotations

import dataclasses
import importlib
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

import numba
import numpy as np
from bench_simulate import blom_inputs, blom_profiles  # tools/ is on the path of a script run from it

from uastpr.settings import model_params

REPO = Path(__file__).resolve().parents[1]
_ARRAYS = ("n_outside", "sum_pf", "cgrf", "cgrf_var", "fn", "log1m_ir", "sum_ir", "group_ir")


def export_reference(commit: str, into: Path) -> str:
    """``src/uastpr`` of ``commit`` as the package ``uastpr_ref`` under ``into``; returns its name."""
    tar = subprocess.run(["git", "-C", str(REPO), "archive", commit, "src/uastpr"], check=True,
                         capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(tar)) as t:
        t.extractall(into, filter="data")
    (into / "src" / "uastpr").rename(into / "uastpr_ref")
    return "uastpr_ref"


def largest_difference(a, b) -> float:
    """Largest relative difference between the ``_ARRAYS`` of two chunk results (0: identical)."""
    worst = 0.0
    for name in _ARRAYS:
        x, y = np.asarray(getattr(a, name), dtype=float), np.asarray(getattr(b, name), dtype=float)
        scale = np.maximum(np.abs(x), np.abs(y))
        d = np.abs(x - y)[scale > 0] / scale[scale > 0]
        worst = max(worst, float(d.max()) if d.size else 0.0)
    return worst


def main(commit: str = "HEAD", n: int = 20000, repeats: int = 10, threads: int = 1) -> None:
    cfg, grid, pop, f, _ = blom_inputs(n)
    prof, frontal, planform = blom_profiles(cfg, f)
    numba.set_num_threads(threads)
    with tempfile.TemporaryDirectory() as tmp:
        sys.path.insert(0, tmp)
        ref = importlib.import_module(export_reference(commit, Path(tmp)) + ".risk.simulate")
        new = importlib.import_module("uastpr.risk.simulate")

        def call(mod):
            new_params = model_params(cfg)  # each kernel gets the same numbers in its own ModelParams
            fields = dataclasses.fields(mod.ModelParams)
            params = mod.ModelParams(**{f.name: getattr(new_params, f.name) for f in fields})
            return mod.simulate_chunk(prof, f["flight_id"].to_numpy(), np.ones(n), frontal, planform, pop, grid,
                                      params, 1, wind_u=f["wind_u120_ms"].to_numpy(),
                                      wind_v=f["wind_v120_ms"].to_numpy(), threads=threads, progress_batches=1)

        first = {"ref": call(ref), "new": call(new)}  # compiles both
        times = {"ref": [], "new": []}
        for _ in range(repeats):
            for key, mod in (("ref", ref), ("new", new)):
                t0 = time.perf_counter()
                call(mod)
                times[key].append(time.perf_counter() - t0)
    runs = first["new"].runs_done
    diff = largest_difference(first["ref"], first["new"])
    print(f"{n} Blom flights, {runs:,} runs a call, {threads} thread(s), {repeats} alternating repeats")
    rate = {}
    for key, label in (("ref", f"{commit} (reference)"), ("new", "working tree")):
        best, med = runs / min(times[key]) / 1e6, runs / statistics.median(times[key]) / 1e6
        rate[key] = med
        print(f"  {label}: best {best:.2f} M runs/s, median {med:.2f} M runs/s = {med / threads:.2f} per core")
    print(f"  median ratio working tree / reference: {rate['new'] / rate['ref']:.2f}; outputs "
          + ("bit-identical" if diff == 0.0 else f"differ by at most {diff:.1e} relative"))


if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[0] if args else "HEAD", *(int(a) for a in args[1:4]))
