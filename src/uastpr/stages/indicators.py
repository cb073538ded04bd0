"""Indicators stage (``workflow/rules/indicators.smk``): chunk stores → IR raster and dataset,
per-flight table, TPR indicators and contours; the Blom figures and comparison; He
Experiments I–III tables and figures.

The figure modules (Matplotlib, ~0.5 s to import) are imported by the functions that draw: the
reductions and the route exports (most of this stage's jobs) do not draw."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from ..io import (
    atomic_path,
    parquet_row_groups,
    read_json,
    read_raster,
    read_service_areas,
    write_csv,
    write_json,
    write_raster,
)
from ..risk import indicators as ind
from ..risk import store
from ..settings import heights, hubs_xy, intent_settings, ua_type
from ..settings import ua_types as typed_ua_types
from ..studies.compare import (
    blom_comparison,
    he_experiment1,
    he_experiment2,
    he_experiment2_comparison,
    he_experiment3,
    he_experiment3_comparison,
    he_table6,
)

log = logging.getLogger(__name__)



#: He's figure of the IR maps per Experiment III parameter (He 2022 Fig 10 and Figs A5–A9).
HE_EXPERIMENT3_FIGURES = {"cd_mean": "fig10", "failure_rate_per_h": "figA5", "frontal_area_m2": "figA6",
                          "wind_speed_factor": "figA7", "fatality_a_j": "figA8", "fatality_b": "figA9"}


def reduce_simulation(chunk_paths, population_path, cfg: dict, service_radius_m: float, outputs,
                      service_areas_path=None) -> dict:
    """Reduce chunk stores to the IR raster/dataset and per-flight table; compute indicators and contours.

    Streams the chunks: memory holds the grids and one chunk, whatever the number of flights.
    ``outputs`` maps ``ir_tif``, ``ir_zarr``, ``table``, ``indicators``, ``contours`` to paths.
    ``service_areas_path``: the service-area grid (rule ``rasterize_service_areas``) whose areas
    replace the service discs of the shares, if any.
    """
    pop, grid, _ = read_raster(population_path)
    sums = store.ChunkSums(grid.shape, [u["name"] for u in cfg["ua_types"]])
    # chunk by chunk: grids summed, per-flight rows appended to the Parquet file (one row group
    # a chunk) and to the running sums of the indicators, so memory does not grow with N
    with atomic_path(outputs["table"]) as tmp, parquet_row_groups(tmp) as write:
        for chunk in store.iter_chunks(chunk_paths, grid, groups=True):
            write(sums.add(*chunk))
    ir = sums.ir
    meta = {"seed": cfg["seed"], "runs": sums.runs_done}
    write_raster(outputs["ir_tif"], ir, grid, units="1/year", description="annual individual risk",
                 tags={"seed": cfg["seed"]})
    store.write_ir_dataset(ir, sums.sum_ir, grid, outputs["ir_zarr"], meta)
    sh = read_service_areas({"service_areas": service_areas_path}, grid)
    # a smoothed chunk correlates neighbouring cells over the navigation error (docs/model.md §6.6)
    sigma = cfg["model"]["nav_sigma_h_m"] if "smoothed" in sums.estimators else 0.0
    result = ind.of_reduction(sums, ir, pop, grid, hubs_xy(cfg), service_radius_m, None if sh is None else sh >= 0,
                              sigma)
    write_json(result, outputs["indicators"])
    gdf = ind.contour_polygons(ir, pop, grid)
    with atomic_path(outputs["contours"]) as tmp:
        gdf.to_file(tmp, layer="ir_contours", driver="GPKG", engine="pyogrio")
    log.info("annual CGR %.4g (95%% CI %.4g-%.4g), %.1fx the threshold; IR max %.3g at %s; CGRfh mean %.3g",
             result["annual_cgr"], *result["annual_cgr_ci95"], result["annual_cgr_ratio_to_threshold"],
             result["ir_max"], result["ir_max_xy"], result["cgrfh_mean"])
    return result


def reduce_blom(inputs, outputs, *, cfg: dict, service_radius_m: float) -> dict:
    """The Blom simulation's chunk stores reduced to its IR map, flight table and indicators."""
    return reduce_simulation(list(inputs["chunks"]), inputs["population"], cfg, service_radius_m, outputs,
                             inputs.get("service_areas"))


def reduce_he_variant(inputs, outputs, *, cfg: dict, service_radius_m: float) -> dict:
    """One He simulation's store (a ratio or an Experiment III value) reduced to its indicators."""
    return reduce_simulation([inputs["store"]], inputs["population"], cfg, service_radius_m, outputs,
                             inputs.get("service_areas"))


def plot_blom_risk(inputs, outputs, *, hub_xy, label: str) -> None:
    """Blom Figs 5–8 and the FN curve."""
    from ..outputs import figures_risk as fr
    table = pd.read_parquet(inputs["table"])
    ir, grid, _ = read_raster(inputs["ir"])
    pop, _, _ = read_raster(inputs["population"])
    result = read_json(inputs["indicators"])
    fr.cgrfh_histogram(table, outputs["fig5"], label=label)
    fr.paths_above_threshold(pd.read_parquet(inputs["flights"]), table, hub_xy, pop, grid, outputs["fig6"],
                             label=label)
    fr.ir_map(ir, grid, outputs["fig7"], label=label, hub_xy=hub_xy)
    fr.contours_on_population(ir, pop, grid, hub_xy, outputs["fig8"], label=label, contours=result["contours"])
    fr.fn_curve(result, outputs["fn"], label=label)


def plot_flight_profiles(inputs, outputs, *, ua_types, profile: dict, label: str) -> None:
    """The nominal flight profile of each UA type (Blom Fig 4)."""
    from ..outputs.figures import flight_profiles
    flight_profiles([ua_type(u) for u in ua_types], heights(profile), outputs["figure"], label=label)


def compare_blom(inputs, outputs, *, label: str) -> None:
    """Blom's headline numbers against this run, with 95 % intervals."""
    table = blom_comparison(read_json(inputs["indicators"]), label)
    write_csv(table, outputs["table"])
    log.info("\n%s", table.to_string(index=False))


def summarize_he_experiment1(inputs, outputs, *, ratios, hub_xy, label: str) -> None:
    """He Experiment I: Tables 2–3, the comparison with He, Figs 6, 7 and A1."""
    from ..outputs import figures_risk as fr
    inds = {r: read_json(f) for r, f in zip(ratios, inputs["indicators"])}
    table, comparison = he_experiment1(inds, label)
    write_csv(table, outputs["table"])
    write_csv(comparison, outputs["comparison"])
    log.info("\n%s", table.to_string(index=False))
    irs = {f"ω_r:ω_l = {r}": read_raster(f)[0] for r, f in zip(ratios, inputs["irs"])}
    grid = read_raster(inputs["irs"][0])[1]
    fr.ir_maps_by_variant(irs, grid, outputs["fig6"], label=label, title="Annual IR per risk-weight ratio (He Fig 6)",
                          hub_xy=hub_xy)
    fr.tradeoff(table, outputs["fig7"], label=label)
    tables = {r: pd.read_parquet(f, columns=["weight", "cgrfh"]) for r, f in zip(ratios, inputs["tables"])}
    fr.cgrfh_histograms_by_variant(tables, outputs["figA1"], label=label,
                                   title="CGRfh per risk-weight ratio (He Fig A1)")


def summarize_he_experiment2(inputs, outputs, *, volumes, base_volume: float, label: str) -> None:
    """He Experiment II: the flight-volume sweep (from the swept ratio's runs: IR and CGR scale
    with the volume), its comparison, Figs 8a, 8b and A3."""
    from ..outputs import figures_risk as fr
    _, grid, _ = read_raster(inputs["population"])
    root = store.open_store(inputs["store"])
    log1m = root["log1m_ir"][:]
    groups = root["group_ir"][:] if "group_ir" in root else None
    table = pd.read_parquet(inputs["table"])
    sweep, irs = he_experiment2(log1m, table, grid, volumes, base_volume, label, group_ir=groups,
                                estimator=root.attrs.get("estimator", "histogram"))
    write_csv(sweep, outputs["table"])
    write_csv(he_experiment2_comparison(sweep, label), outputs["comparison"])
    log.info("\n%s", sweep.to_string(index=False))
    fr.volume_sweep(sweep, irs, outputs["fig8a"], outputs["fig8b"], label=label)
    tables = {f"{v:g} packages/person/year": table.assign(weight=table["weight"] * v / base_volume) for v in volumes}
    fr.cgrfh_histograms_by_variant(tables, outputs["figA3"], label=label, title="CGRfh per flight volume (He Fig A3)")


def summarize_he_experiment3(inputs, outputs, *, sensitivity: dict, he_frontal_area_m2: float, air_density_kgm3: float,
                             gravity_ms2: float, shear_exponent: float, hub_xy, label: str) -> None:
    """He Experiment III: Tables 5, A2 and 6, the comparison, Fig 9 and the IR maps per
    parameter (Figs 10, A5–A9)."""
    from ..outputs import figures_risk as fr
    keys = [(param, float(v)) for param, values in sensitivity.items() for v in values]
    table = he_experiment3({k: read_json(f) for k, f in zip(keys, inputs["indicators"])}, label)
    t6 = he_table6(he_frontal_area_m2, air_density_kgm3, shear_exponent, gravity_ms2)
    write_csv(table, outputs["table"])
    write_csv(t6, outputs["table6"])
    write_csv(he_experiment3_comparison(table, label), outputs["comparison"])
    log.info("\n%s\n%s", table.to_string(index=False), t6.to_string(index=False))
    ir_file = dict(zip(keys, inputs["irs"]))
    grid = read_raster(inputs["irs"][0])[1]
    lam = [k for k in keys if k[0] == "failure_rate_per_h"]
    lam_table = table[table["parameter"] == "failure_rate_per_h"].rename(
        columns={"value": "packages_per_person_per_year"})
    fr.volume_sweep(lam_table, {k[1]: read_raster(ir_file[k])[0] for k in lam}, outputs["fig9a"], outputs["fig9b"],
                    label=label, xlabel="failure rate λ (per flight hour)", title_what="failure rate", loglog=True)
    maps = Path(outputs["maps"])
    maps.mkdir(parents=True, exist_ok=True)
    for param, values in sensitivity.items():  # one parameter's grids in memory at a time
        fig = HE_EXPERIMENT3_FIGURES[param]
        fr.ir_maps_by_variant({f"{param} = {v:g}": read_raster(ir_file[(param, float(v))])[0] for v in values}, grid,
                              maps / f"{fig}_ir_by_{param}.png", label=label,
                              title=f"Annual IR per {param} (He {fig.replace('fig', 'Fig ')})", hub_xy=hub_xy)


def export_he_routes(inputs, outputs, *, cfg: dict, ratio: str) -> None:
    """One He ratio's routes out: ``routes.geojson`` (EPSG:4326, per route its flights, UA type,
    length, CGRf and CGRfh with 95 % intervals) and per route its two QGroundControl ``.plan``
    missions, ``plans/outbound/<route_id>.plan`` and ``plans/return/<route_id>.plan``, and its two
    ASTM F3548-21 operational intents, ``intents/<leg>/<route_id>.json`` (wildcard ``ratio`` is its
    tag, "1-4")."""
    from ..outputs import routes_io
    from ..outputs.intents import route_intents, write_intents
    from ..planning.paths_io import read_paths
    from ..planning.plan import ratio_from_tag

    r = ratio_from_tag(ratio)
    paths = read_paths(inputs["paths"])
    risk = pd.read_parquet(inputs["table"])
    types, h = typed_ua_types(cfg), heights(cfg["profile"])
    routes = routes_io.route_table(paths, risk, r, ua_names=[u.name for u in types],
                                   ua_type=cfg["demand"]["he"]["ua_type"])
    ua_by_name = {u.name: u for u in types}
    plans = {row.route_id: routes_io.route_plans(np.asarray(geom.coords)[:, :2], routes.crs, ua_by_name[row.ua_type], h)
             for row, geom in zip(routes.itertuples(index=False), routes.geometry)}
    routes_io.write_routes(routes, plans, outputs["geojson"], outputs["plans"])
    write_intents(route_intents(routes, intent_settings(cfg), ua_by_name, lambda row: h,
                                lambda row: routes_io.MISSION_LEGS), outputs["intents"])
    log.info("ratio %s: %d routes written (GeoJSON, QGroundControl plans, F3548 intents); CGRfh %.3g-%.3g per "
             "flight hour",
             r, len(routes), float(routes["cgrfh"].min()), float(routes["cgrfh"].max()))
