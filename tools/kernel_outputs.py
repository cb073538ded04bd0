#!/usr/bin/env python
"""Save, or compare bit for bit, every output array of the crash kernel on fixed inputs.

    .venv/bin/python tools/kernel_outputs.py save    OUT.npz [n_flights]
    .venv/bin/python tools/kernel_outputs.py compare OUT.npz [n_flights]

For a refactoring of :mod:`uastpr.risk.simulate` that must not change any result: save before,
compare after.  Inputs are those of ``tools/bench_simulate.py`` (synthetic default city, a
Blom demand sample of ``n_flights``, 2,000 by default) plus six He-style polyline paths on
the same city.  Outputs: every ``ChunkResult`` array of ``simulate_chunk`` for the Blom
flights with 1 and 2 threads (per-flight wind; the histogram and the smoothed estimator), of
``simulate_chunk`` for the He paths (a wind hour drawn per run) with 1 and 2 threads, and every
column of ``crash_runs`` for each He path and for three Blom flights.  ``compare`` checks dtype,
shape and bytes of every array and exits non-zero on the first difference it reports.
"""

from __future__ import annotations

import sys

import numba
import numpy as np
from bench_simulate import blom_inputs, blom_profiles  # tools/ is on the path of a script run from it

from uastpr.physics.profile import build_profiles
from uastpr.risk.simulate import crash_runs, simulate_chunk
from uastpr.settings import heights, model_params, ua_types

_RESULT_ARRAYS = ("flight_id", "weight", "duration_s", "p_crash", "n_runs", "n_outside", "sum_pf", "cgrf", "cgrf_var",
                  "fn", "log1m_ir", "sum_ir", "group_ir")


def compute(n: int = 2000) -> dict[str, np.ndarray]:
    cfg, grid, pop, f, wind = blom_inputs(n)
    sc, ua = cfg["scenario"], ua_types(cfg)
    prof, frontal, planform = blom_profiles(cfg, f)
    params = model_params(cfg)
    ids = f["flight_id"].to_numpy()
    wu, wv = f["wind_u120_ms"].to_numpy(), f["wind_v120_ms"].to_numpy()
    out: dict[str, np.ndarray] = {}
    for threads in (1, 2):
        numba.set_num_threads(threads)
        res = simulate_chunk(prof, ids, np.ones(n), frontal, planform, pop, grid, params, 1, wind_u=wu, wind_v=wv,
                             threads=threads, progress_batches=3)
        out.update({f"blom_t{threads}/{k}": getattr(res, k) for k in _RESULT_ARRAYS})
        # the smoothed estimator of the same runs (simulation.estimator: smoothed)
        res = simulate_chunk(prof, ids, np.ones(n), frontal, planform, pop, grid, params, 1, wind_u=wu, wind_v=wv,
                             threads=threads, progress_batches=3, estimator="smoothed")
        out.update({f"blom_smoothed_t{threads}/{k}": getattr(res, k) for k in _RESULT_ARRAYS})
    for i in (0, 1, n - 1):
        runs = crash_runs(prof, i, int(ids[i]), frontal[i], planform[i], pop, grid, params, 1,
                          wind_uv=(wu[i], wv[i]))
        out.update({f"blom_runs{i}/{c}": runs[c].to_numpy() for c in runs.columns})
    # He-style paths: polylines with a corner, a wind hour drawn per run, weights = flights a year
    hx, hy = sc["hub_xy"]
    ang = np.linspace(0.0, 2 * np.pi, 6, endpoint=False)
    polylines = [np.array([[hx, hy], [hx + 900 * np.cos(a), hy + 900 * np.sin(a)],
                           [hx + 1600 * np.cos(a + 0.5), hy + 1600 * np.sin(a + 0.5)]]) for a in ang]
    he = ua[0]
    hprof = build_profiles(polylines, np.full(6, 1.0), he, heights(cfg["profile"]))
    hours = wind[["u120_ms", "v120_ms"]].to_numpy()[:500]
    hparams = model_params(cfg, fn_max=7)
    hids = np.arange(6) + 100
    for threads in (1, 2):
        numba.set_num_threads(threads)
        res = simulate_chunk(hprof, hids, np.arange(1.0, 7.0) * 50, np.full(6, he.frontal_area_m2),
                             np.full(6, he.planform_area_m2), pop, grid, hparams, 7, wind_hours_uv=hours,
                             threads=threads)
        out.update({f"he_t{threads}/{k}": getattr(res, k) for k in _RESULT_ARRAYS})
    for i in range(6):
        runs = crash_runs(hprof, i, int(hids[i]), he.frontal_area_m2, he.planform_area_m2, pop, grid, hparams,
                          7, wind_hours_uv=hours)
        out.update({f"he_runs{i}/{c}": runs[c].to_numpy() for c in runs.columns})
    return out


def compare(path: str, n: int) -> int:
    ref = dict(np.load(path))
    new = compute(n)
    bad = sorted(set(ref) ^ set(new))
    for k in sorted(set(ref) & set(new)):
        a, b = ref[k], np.asarray(new[k])
        if a.dtype != b.dtype or a.shape != b.shape or a.tobytes() != b.tobytes() or not np.array_equal(a, b):
            bad.append(k)
    print(f"{len(ref)} arrays saved, {len(new)} computed, {sum(a.size for a in ref.values()):,} values; "
          f"{len(bad)} differ{': ' + ', '.join(bad) if bad else ''}")
    return 1 if bad else 0


def main(argv) -> int:
    mode, path = argv[0], argv[1]
    n = int(argv[2]) if len(argv) > 2 else 2000
    if mode == "save":
        out = compute(n)
        np.savez(path, **out)
        print(f"saved {len(out)} arrays, {sum(np.asarray(a).size for a in out.values()):,} values to {path}")
        return 0
    if mode == "compare":
        return compare(path, n)
    raise SystemExit(__doc__)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
