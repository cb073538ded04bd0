#!/usr/bin/env python
"""Probe the volume-aware planner (uastpr.planning.volume_plan) on a finished He Experiment I run.

    .venv/bin/python tools/volume_plan_probe.py [results/<scenario>] [--config OVERLAY] [--hub-zone-m 100] [--plan]

Builds the candidates from the five ratios' stored runs (each OD pair may fly any ratio's
path), then prints, per fixed ratio, its annual CGR, the area and residents of the populated
cells outside the hub zone with IR > 1e-6 (sum form), its largest IR there and the largest
volume factor at which it meets both criteria (IR ≤ 1e-6 there, CGR ≤ C·ζ(2)); and the
volume-aware plan's largest volume factor (max_volume).  With ``--plan`` also the
least-exceedance plan at the base volume with the 1:1 plan's CGR as cap (a large linear
programme: about 20 min on 2 shared cores for real Delft).  Surrogate figures (the candidates'
own runs), not an independent Monte Carlo.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import yaml

from uastpr.config import validate_config
from uastpr.io import read_raster
from uastpr.planning import volume_plan as vp
from uastpr.planning.plan import ratio_tag
from uastpr.risk.indicators import cgr_threshold
from uastpr.schema import merge_config
from uastpr.settings import estimator_model

RATIOS = ("0:1", "1:4", "1:1", "4:1", "1:0")


def candidates(root: Path, grid, model: dict):
    """The five ratios' candidates and the OD pairs' flights a year
    (uastpr.planning.volume_plan.candidates_from_stores)."""
    stores = {r: root / "he2022" / f"risk_ratio~{ratio_tag(r)}" / "sim.zarr" for r in RATIOS}
    c, weight, _, _ = vp.candidates_from_stores(stores, grid, model)
    return c, weight


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("root", nargs="?", default="results/delft")
    ap.add_argument("--hub-zone-m", type=float, default=100.0)
    ap.add_argument("--plan", action="store_true")
    ap.add_argument("--config", default=None, help="the run's overlay config (default: config/config.yaml alone)")
    a = ap.parse_args()
    root = Path(a.root)
    pop, grid, _ = read_raster(root / "inputs" / "population.tif")
    cfg = validate_config(merge_config(yaml.safe_load(open("config/config.yaml")),
                                 yaml.safe_load(open(a.config)) if a.config else {}))
    hub = cfg["scenario"]["hub_xy"]
    t0 = time.perf_counter()
    c, w = candidates(root, grid, estimator_model(cfg))
    cells = vp.constrained_cells(pop, grid, hub, a.hub_zone_m)
    print(f"{c.od.size} candidates ({c.n_od} OD pairs), {c.ir.nnz} cell contributions, {cells.size} populated cells "
          f"outside {a.hub_zone_m:g} m of the hub; built in {time.perf_counter() - t0:.1f} s")
    C = cgr_threshold()
    flat = pop.ravel()
    print("plan   annual_cgr  area_km2>1e-6  residents>1e-6  ir_max  max_volume_factor")
    for r in RATIOS:
        x = (c.name == r).astype(float)
        ir = vp.plan_ir(c, w, x)[cells]
        cgr = vp.plan_cgr(c, w, x)
        over = ir > vp.IR_LIMIT
        print(f"{r:6s} {cgr:.4g}  {over.sum() * grid.cell_area / 1e6:.4f}  {flat[cells][over].sum():.0f}  "
              f"{ir.max():.3g}  {vp.fixed_max_volume(ir, cgr, cgr_limit=C):.4f}")
    t0 = time.perf_counter()
    top = vp.max_volume(c, w, cells, cgr_limit=C)
    print(f"volume-aware max_volume_factor {top.volume:.4f} ({time.perf_counter() - t0:.1f} s); "
          f"{int((top.share > 1e-6).sum())} paths with flights")
    if a.plan:
        cap = vp.plan_cgr(c, w, (c.name == "1:1").astype(float))
        t0 = time.perf_counter()
        p = vp.plan_volume_aware(c, w, cells, cgr_cap=cap)
        over = p.ir[cells] > vp.IR_LIMIT
        print(f"volume-aware at base volume, CGR cap {cap:.4g}: annual CGR {p.annual_cgr:.4g}, "
              f"{over.sum() * grid.cell_area / 1e6:.4f} km², {flat[cells][over].sum():.0f} residents above 1e-6 "
              f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
