"""Time-of-day stage (``workflow/rules/time_of_day.smk``, ``docs/model.md`` §14): the population of
each period, and the Blom scenario's indicators per period beside the residents-only ones."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from ..inputs.shelter import population_at_risk
from ..io import read_bands, read_json, read_raster, write_bands, write_csv, write_json
from ..risk import store
from ..settings import shelter
from ..studies import time_of_day as tod
from .simulate import HE_BLOCK_RUNS, HE_RUN_ARRAYS, chunk_result, he_wind_rows, read_population_at_risk, run_estimator

log = logging.getLogger(__name__)



def population_by_period(inputs, outputs, *, cfg: dict) -> dict:
    """The persons per cell of each period (``outputs["layers"]``, one band per period), the
    persons per location group at each clock hour (``outputs["by_hour"]``) and a summary."""
    residents, grid, _ = read_raster(inputs["population"])
    td = cfg["time_of_day"]
    periods = td["periods"]
    names = tod.period_names(periods)
    pop = td["population"]
    summary = {"source": pop["source"], "periods": {k: list(v) for k, v in periods.items()},
               "residents": float(residents.sum())}
    if pop["source"] == "rasters":
        layers, info = tod.raster_population({p: inputs[f"raster_{p}"] for p in names}, grid)
        summary["rasters"] = info
        by_hour = pd.DataFrame({"hour": range(tod.HOURS),
                                "total": [float(layers[j].sum()) for j in tod.period_of_hour(periods)]})
    else:
        model = pop["model"]
        groups = model["groups"]
        shares = tod.read_location_shares(inputs["location_shares"], {g: v["columns"] for g, v in groups.items()})
        places = {g: v["place"] for g, v in groups.items()}
        layer_grids, info = _activity_layers(inputs, grid, model, set(places.values()) - {tod.RESIDENTS})
        layers = tod.model_population(residents, layer_grids, shares, places, periods, cfg["demand"]["hourly_profile"])
        totals = tod.hourly_totals(shares, residents.sum())
        by_hour = totals.reset_index().rename(columns={"index": "hour"})
        summary["activity_layers"] = info
        summary["total_by_hour_max_relative_error"] = float(np.max(np.abs(totals["total"] / residents.sum() - 1.0)))
    summary["persons_by_period"] = {n: float(layers[j].sum()) for j, n in enumerate(names)}
    log.info("persons by period: %s (residents %.0f)",
             ", ".join(f"{n} {v:.0f}" for n, v in summary["persons_by_period"].items()), summary["residents"])
    write_bands(outputs["layers"], layers, grid, units="persons_per_cell", descriptions=names,
                tags={"source": pop["source"]})
    write_csv(by_hour, outputs["by_hour"])
    write_json(summary, outputs["summary"])
    return summary


def _activity_layers(inputs, grid, model: dict, columns) -> tuple[dict, dict]:
    """Weight grids (each summing to 1) of the activity columns: each area's count spread over
    its non-residential built-up land."""
    import geopandas as gpd

    from ..inputs.dasymetric import landcover_densities

    if not columns:
        return {}, {}
    areas = gpd.read_file(inputs["areas"]).to_crs(grid.crs)
    residential = gpd.read_file(inputs["residential_landuse"]).to_crs(grid.crs)
    res_share = tod.coverage_share(residential, grid)
    if inputs.get("landcover"):
        built, dry, covered, _ = landcover_densities(inputs["landcover"], grid, {model["built_up_class"]: 1.0})
    else:  # no land cover: all land is built-up land
        built = dry = covered = np.ones(grid.shape)
    density = tod.activity_density(built, res_share)
    out, info = {}, {}
    for c in sorted(columns):
        out[c], total = tod.activity_layer(areas, c, grid, density, dry, covered, str(inputs["areas"]))
        info[c] = {"in_extent_total": total}
    info["residential_landuse_share_of_extent"] = float(res_share.mean())
    return out, info


def summarize_time_of_day(inputs, outputs, *, periods: dict, timezone: str, label: str) -> pd.DataFrame:
    """The Blom scenario's annual CGR, CGR per flight hour and FN per period and for the whole
    day beside the residents-only run's (``outputs["table"]``), the residents above each IR contour
    per period (``outputs["residents"]``), the comparison with the residents-only run
    (``outputs["summary"]``) and the figure of CGR, flights and people by clock hour
    (``outputs["figure"]``).  The residents-only run's flights count in the period of their own
    clock hour; where they are the time-of-day run's flights (a flat profile), the difference of
    the two runs, flight by flight, gets its own interval."""
    from ..outputs.figures_risk import cgr_by_hour

    names = tod.period_names(periods)
    flights = pd.read_parquet(inputs["flights"], columns=["flight_id", "wind_hour", "clock_hour", "period"])
    table = tod.with_clock(pd.read_parquet(inputs["table"]), flights, inputs["table"])
    clock = tod.clock_hours(pd.read_parquet(inputs["wind"], columns=["time_utc"])["time_utc"], timezone)
    base = tod.at_clock_hours(pd.read_parquet(inputs["residents_flights"], columns=["flight_id", "wind_hour"]),
                              clock, periods)
    res_table = tod.with_clock(pd.read_parquet(inputs["residents_table"]), base, inputs["residents_table"])
    by_period, diff = tod.compare_periods(table, res_table, names)
    ir, _, _ = read_raster(inputs["ir"])
    layers, _, _ = read_bands(inputs["layers"])
    residents, _, _ = read_raster(inputs["population"])
    above = tod.residents_above(ir, np.concatenate([layers, residents[None]]), [*names, "residents"])
    summary = tod.comparison_summary(label, names, read_json(inputs["indicators"]),
                                     read_json(inputs["residents_only"]), by_period, diff)
    log.info("annual CGR with the population of the hour %.4g (95%% CI %.4g-%.4g), residents only %.4g: %.3f x",
             summary["annual_cgr_time_of_day"], *summary["annual_cgr_time_of_day_ci95"],
             summary["annual_cgr_residents_only"], summary["ratio"])
    write_csv(by_period, outputs["table"])
    write_csv(above, outputs["residents"])
    write_json(summary, outputs["summary"])
    hourly = tod.cgr_by_clock_hour(table, res_table, pd.read_csv(inputs["by_hour"]))
    cgr_by_hour(hourly, outputs["figure"], label=label)
    return by_period


def reuse_time_of_day_runs(inputs, outputs, *, cfg: dict) -> None:
    """A path simulation's stored runs (a He ratio, the operator's routes) scored again with the
    time of day (``docs/model.md`` §14): each run's wind hour (the kernel's draw, made again)
    gives its clock hour, so its period's population and its weight for the delivery profile;
    the store (``outputs["store"]``) holds the indicators of every path as the reductions read
    them, and per period its CGRf, variance and FN (columns ``period_<name>_cgrf`` …)."""
    root = store.open_store(inputs["store"])
    pop, grid = read_population_at_risk(inputs["population"], inputs.get("shelter"), cfg)
    layers, _, names = read_bands(inputs["periods"], grid.crs)
    for j in range(len(layers)):  # in place: one copy of the periods' grids in memory
        layers[j] = population_at_risk(layers[j], grid, shelter(cfg["model"]["shelter"]), inputs.get("shelter"))
    td = cfg["time_of_day"]
    wind = pd.read_parquet(inputs["wind"])
    rows, _ = he_wind_rows(wind, cfg["wind"])
    clock = tod.clock_hours(wind["time_utc"], td["timezone"])
    period = tod.period_of_hour(td["periods"])[clock]
    weights = tod.run_weights(tod.hour_weights(clock, cfg["demand"]["hourly_profile"]), rows)
    per_path = {k: root[k][:] for k in ("flight_id", "weight", "duration_s", "n_runs", "planform_m2", "ua_type")}
    est = run_estimator(per_path, pop, grid, cfg, populations=layers)
    runs = {k: root["runs"][k] for k in HE_RUN_ARRAYS if k in root["runs"]}
    start = np.concatenate([[0], np.cumsum(per_path["n_runs"])[:-1]]).astype(np.int64)
    fids = np.asarray(per_path["flight_id"], dtype=np.int64)
    total = runs["run_path"].shape[0]
    for lo in range(0, total, HE_BLOCK_RUNS):
        hi = min(lo + HE_BLOCK_RUNS, total)
        path = np.asarray(runs["run_path"][lo:hi], dtype=np.int64)
        hour = tod.run_wind_hours(cfg["seed"], fids[path], np.arange(lo, hi) - start[path], rows.size)
        est.add_stored(runs, lo, hi, run_layer=period[rows[hour]],
                       run_weight=None if weights is None else weights[hour])
    by = est.result()
    res = chunk_result(by, per_path)
    extra = {k: per_path[k] for k in ("ua_type", "planform_m2")}
    for j, name in enumerate(names):
        extra[f"period_{name}_cgrf"] = by["cgrf_by_layer"][:, j]
        extra[f"period_{name}_cgrf_var"] = by["cgrf_var_by_layer"][:, j]
        for n in range(min(3, by["fn_by_layer"].shape[2])):
            extra[f"period_{name}_p_fn_ge_{n + 1}"] = by["fn_by_layer"][:, j, n]
    shares = tod.period_shares(period[rows], weights, len(names))
    store.write_chunk(res, outputs["store"], grid, extra=extra,
                      attrs={"kind": f"{root.attrs.get('kind', 'paths')}-time-of-day", "base": str(inputs["store"]),
                             **est.store_attrs(), "periods": names,
                             "period_flight_shares": shares.tolist()})
    log.info("%s with the time of day: annual CGR %.4g (residents only %.4g); flights by period %s",
             inputs["store"], float(np.sum(res.weight * res.cgrf)), float(np.sum(root["weight"][:] * root["cgrf"][:])),
             dict(zip(names, np.round(shares, 4).tolist())))


def summarize_time_of_day_paths(inputs, outputs, *, variants, label: str) -> pd.DataFrame:
    """Per path simulation (``variants``: He's ratios, or the operator's routes) and period: the
    annual CGR with its 95 % interval (the paths are fixed: crash runs only), the CGR per flight
    hour, FN (n = 1), beside the residents-only run's whole-day CGR (``outputs["table"]``), and the
    people inside each IR contour in each period (``outputs["residents"]``)."""
    rows, above = [], []
    layers, _, names = read_bands(inputs["layers"])
    residents, _, _ = read_raster(inputs["population"])
    stack = np.concatenate([layers, residents[None]])
    for name, table_path, store_path, res_ind, ir_path in zip(variants, inputs["tables"], inputs["stores"],
                                                              inputs["residents_only"], inputs["irs"]):
        t = pd.read_parquet(table_path)
        meta = dict(store.open_store(store_path).attrs)
        by = tod.cgr_by_period_paths(t, meta["periods"], meta["period_flight_shares"])
        by.insert(0, "variant", name)
        by["annual_cgr_residents_only_whole_day"] = read_json(res_ind)["annual_cgr"]
        rows.append(by)
        a = tod.residents_above(read_raster(ir_path)[0], stack, [*names, "residents"])
        a.insert(0, "variant", name)
        above.append(a)
    out = pd.concat(rows, ignore_index=True)
    write_csv(out, outputs["table"])
    write_csv(pd.concat(above, ignore_index=True), outputs["residents"])
    log.info("\n%s", out[["variant", "period", "annual_cgr", "annual_cgr_ci95_low", "annual_cgr_ci95_high"]]
             .to_string(index=False))
    return out
