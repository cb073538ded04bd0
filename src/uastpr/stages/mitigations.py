"""The mitigations study (``workflow/rules/mitigations.smk``, :mod:`uastpr.studies.mitigations`): the Blom
scenario and He's plan of one ratio under each variant of ``mitigations.variants``, a sample of
crash runs per variant for the impact energy and drift of each descent mode, then one table and
the figures."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from ..io import read_json, read_raster, write_csv
from ..physics.profile import build_straight_profiles
from ..risk.simulate import MODE_NAMES, crash_runs, mode_row
from ..settings import heights, model_params, ua_types
from ..studies import mitigations as umit

log = logging.getLogger(__name__)


def descent_mode_statistics(inputs, outputs, *, cfgs: dict, n_flights: int) -> pd.DataFrame:
    """Every crash run of the first ``n_flights`` served Blom flights of each UA type, under each
    variant's config (``cfgs``: variant → config with ``seed``, ``model``, ``wind``, ``ua_types``,
    ``profile``, ``scenario``), summarised per variant, UA type and mode
    (:func:`uastpr.studies.mitigations.mode_statistics`) into ``outputs["table"]``."""
    flights = pd.read_parquet(inputs["flights"])
    flights = flights[flights["served"]]
    pop, grid, _ = read_raster(inputs["population"])
    parts = []
    for variant, cfg in cfgs.items():
        types = ua_types(cfg)
        params = model_params(cfg)
        for t, ua in enumerate(types):
            f = flights[flights["ua_type"] == t].iloc[:n_flights]
            if f.empty:
                continue
            hub = f[["hub_x_m", "hub_y_m"]].to_numpy() if "hub_x_m" in f.columns else cfg["scenario"]["hub_xy"]
            prof = build_straight_profiles(hub, f["dest_x_m"].to_numpy(), f["dest_y_m"].to_numpy(),
                                           f["payload_kg"].to_numpy(), types, heights(cfg["profile"]),
                                           np.full(len(f), t))
            for i, (fid, wu, wv) in enumerate(zip(f["flight_id"], f["wind_u120_ms"], f["wind_v120_ms"])):
                r = crash_runs(prof, i, int(fid), ua.frontal_area_m2, ua.planform_area_m2, pop, grid, params,
                               cfg["seed"], wind_uv=(wu, wv), modes=mode_row(ua))
                parts.append(pd.DataFrame({
                    "variant": variant, "ua_type": ua.name, "mode": r["mode"].to_numpy(),
                    "energy_j": r["energy_j"].to_numpy(),
                    "drift_m": np.hypot(r["x_m"] - r["x0_m"], r["y_m"] - r["y0_m"]).to_numpy()}))
    runs = pd.concat(parts, ignore_index=True)
    table = pd.concat([umit.mode_statistics(g, MODE_NAMES).assign(variant=v)
                       for v, g in runs.groupby("variant", sort=False)], ignore_index=True)
    table = table[["variant", *[c for c in table.columns if c != "variant"]]]
    write_csv(table, outputs["table"], "%.6g")
    log.info("\n%s", table.to_string(index=False))
    return table


def summarize_mitigations(inputs, outputs, *, variants: list[str], label: str, hub_xy) -> pd.DataFrame:
    """The study's table (``outputs["table"]``: :func:`uastpr.studies.mitigations.summary_table`) and its
    figures: annual CGR and the area and residents above 1e-6 with their intervals
    (``outputs["figure"]``), the IR maps side by side (``outputs["ir_maps"]``) and the CGR per
    flight hour by UA type (``outputs["cgrfh"]``)."""
    from ..outputs import figures_risk as fr
    keys = [(s, v) for s in umit.SCENARIOS for v in variants]
    indicators = {k: read_json(f) for k, f in zip(keys, inputs["indicators"])}
    table = umit.summary_table(indicators, variants)
    write_csv(table, outputs["table"], "%.6g")
    log.info("\n%s", table.to_string(index=False))
    fr.mitigations_summary(table, outputs["figure"], label=label)
    irs, grid = {}, None
    for (s, v), f in zip(keys, inputs["ir"]):
        ir, grid, _ = read_raster(f)
        irs[f"{umit.SCENARIOS[s]}, {v}"] = ir
    fr.ir_maps_by_variant(irs, grid, outputs["ir_maps"], label=label, hub_xy=hub_xy,
                          title="Annual individual risk per mitigation")
    groups = {}
    for (s, v), f in zip(keys, inputs["tables"]):
        if s != "blom2021":
            continue
        t = pd.read_parquet(f, columns=["cgrfh", "weight", "ua_name"])
        for name, g in t.groupby("ua_name", observed=True):
            groups[f"{v}, {name} UA"] = g
    fr.cgrfh_histograms_by_variant(groups, outputs["cgrfh"], label=label,
                                   title="Blom scenario: CGR per flight hour by mitigation and UA type")
    return table
