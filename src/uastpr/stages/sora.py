"""SORA stage (``workflow/rules/sora.smk``): the SORA 2.5 intrinsic ground-risk class beside the
TPR indicators, per He route (``assess_he_sora``) and for Blom's service area
(``assess_blom_sora``); the model is :mod:`uastpr.studies.sora`."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pandas as pd

from ..io import atomic_path, read_raster, write_csv
from ..physics.ua import FlightHeights
from ..risk.indicators import CGRFH_THRESHOLD
from ..risk.simulate import ModelParams
from ..settings import he_ua_type, heights, model_params, ua_named, ua_types
from ..studies import sora

log = logging.getLogger(__name__)


#: Columns of ``sora.csv``, in order.
SORA_COLUMNS = ("route_id", "ua_type", "flights_per_year", "length_m", "characteristic_dimension_m", "max_speed_ms",
                "ua_column", "max_height_m", "density_cell_m", "footprint_half_width_m", "buffer_rule",
                "buffer_used_m", "buffer_sim_m", "buffer_sim_ci95_lo_m", "buffer_sim_ci95_hi_m", "buffer_one_to_one_m",
                "footprint_area_km2", "footprint_persons", "footprint_density_max_per_km2",
                "footprint_density_mean_per_km2", "density_band", "igrc", "igrc_buffer_sim_ci95_hi",
                "igrc_one_to_one", "cgrfh", "cgrfh_ci95_lo", "cgrfh_ci95_hi", "meets_1e-6_per_fh")


def _params(cfg) -> ModelParams:
    return dataclasses.replace(model_params(cfg, fn_max=cfg["simulation"]["fn_max"]), runs_per_flight=None)


def _buffers(ua, cfg, h: FlightHeights, grid, wind_uv, payload_kg) -> dict:
    """The simulated and the 1:1 buffer of UA type ``ua`` flying at heights ``h``, and the one
    the config uses."""
    s = cfg["sora"]
    sim = sora.simulated_buffer(ua, h, _params(cfg), cfg["seed"], cfg["scenario"]["hub_xy"], wind_uv,
                                grid, payload_kg=payload_kg, share=s["buffer_share"], n_runs=s["buffer_runs"],
                                n_headings=s["buffer_headings"], length_m=s["reference_length_m"])
    dim, _ = sora.ua_values(ua)
    one = sora.one_to_one_buffer(h.max_height_m, dim)
    used = sim["buffer_m"] if s["buffer_rule"] == "simulation" else one
    log.info("UA type %s: ground-risk buffer from %d crash runs (%.2f of impacts within) %.1f m [%.1f, %.1f]; "
             "1:1 rule %.1f m; using %s", ua.name, sim["n_runs"], sim["share"], sim["buffer_m"], sim["ci95_lo"],
             sim["ci95_hi"], one, s["buffer_rule"])
    return {"sim": sim, "one_to_one": one, "used": used}


#: The iGRC of a compared buffer whose footprint leaves the population raster (its density unknown).
OUTSIDE_RASTER = "footprint leaves the raster"


def _compared(geom, population, grid, buffer_m, kw) -> dict:
    """The assessment with a buffer shown for comparison (the interval's upper end, the 1:1 rule):
    where its wider footprint leaves the population raster, its iGRC is :data:`OUTSIDE_RASTER`
    instead of an error (the buffer in use must fit: its error names the footprint and the raster)."""
    try:
        return sora.assess_footprint(geom, population, grid, buffer_m=buffer_m, **kw)
    except ValueError as exc:
        if "reaches outside the population raster" not in str(exc):
            raise
        log.warning("a compared footprint (buffer %.1f m) leaves the population raster: %s", buffer_m, exc)
        return {"igrc": OUTSIDE_RASTER}


def _assess(geom, population, grid, ua, buffers, cfg, heights_m: FlightHeights) -> dict:
    """One row of ``sora.csv`` (without the route and CGRfh columns) and the footprint."""
    s = cfg["sora"]
    dim, speed = sora.ua_values(ua)
    col = sora.ua_column(dim, speed)
    small = sora.is_small_ua(ua.mass_kg + ua.payload_max_kg, speed)
    h = heights_m.max_height_m
    cell = s["density_cell_m"] or sora.density_cell_m(h)
    kw = {"column": col, "half_width_m": s["operational_volume_half_width_m"], "cell_m": cell,
          "controlled": s["controlled_ground_area"], "small_ua": small}
    used = sora.assess_footprint(geom, population, grid, buffer_m=buffers["used"], **kw)
    hi = _compared(geom, population, grid, buffers["sim"]["ci95_hi"], kw)
    one = _compared(geom, population, grid, buffers["one_to_one"], kw)
    row = {"ua_type": ua.name, "characteristic_dimension_m": dim, "max_speed_ms": speed,
           "ua_column": sora.column_label(col), "max_height_m": h, "density_cell_m": cell,
           "footprint_half_width_m": s["operational_volume_half_width_m"], "buffer_rule": s["buffer_rule"],
           "buffer_used_m": buffers["used"], "buffer_sim_m": buffers["sim"]["buffer_m"],
           "buffer_sim_ci95_lo_m": buffers["sim"]["ci95_lo"], "buffer_sim_ci95_hi_m": buffers["sim"]["ci95_hi"],
           "buffer_one_to_one_m": buffers["one_to_one"], "footprint_area_km2": used["area_km2"],
           "footprint_persons": used["persons"], "footprint_density_max_per_km2": used["max_per_km2"],
           "footprint_density_mean_per_km2": used["mean_per_km2"], "density_band": used["band"],
           "igrc": used["igrc"], "igrc_buffer_sim_ci95_hi": hi["igrc"], "igrc_one_to_one": one["igrc"]}
    return row, used["footprint"]


def _volumes(geom, row, cfg) -> list[dict]:
    """SORA's three volumes of a route (:func:`uastpr.studies.sora.volumes`) for its row of ``sora.csv``
    (its maximum height and the ground-risk buffer in use)."""
    s = cfg["sora"]
    return sora.volumes(geom, flight_geography_half_width_m=s["flight_geography_half_width_m"],
                        operational_volume_half_width_m=s["operational_volume_half_width_m"],
                        buffer_m=row["buffer_used_m"], max_height_m=row["max_height_m"],
                        contingency_height_m=s["contingency_height_m"])


def _write_volumes(vols, crs, outputs, what: str) -> None:
    """``sora_volumes.geojson`` (RFC 7946: one Polygon per route and volume with ``route``,
    ``volume``, ``half_width_m``, ``floor_m_agl``, ``ceiling_m_agl``) and ``sora_volumes.kml``
    (:func:`uastpr.outputs.kml.sora_volumes_kml`: a folder per volume), both in WGS 84."""
    import geopandas as gpd

    from ..outputs.kml import FIELDS, sora_volumes_kml

    frame = gpd.GeoDataFrame({"route": [v["route"] for v in vols], "volume": [v["volume"] for v in vols],
                              "half_width_m": [v["half_width_m"] for v in vols],
                              "floor_m_agl": [v["floor_m"] for v in vols],
                              "ceiling_m_agl": [v["ceiling_m"] for v in vols]},
                             geometry=[v["geometry"] for v in vols], crs=crs).to_crs("EPSG:4326")
    with atomic_path(outputs["volumes_geojson"]) as tmp:
        tmp.write_text(frame[[*FIELDS, "geometry"]].to_json(drop_id=True))
    kml = sora_volumes_kml(({**v, "geometry": g} for v, g in zip(vols, frame.geometry)),
                           f"uastpr SORA volumes: {what}")
    with atomic_path(outputs["volumes_kml"]) as tmp:
        tmp.write_bytes(kml)


def _write_sora_csv(rows, path) -> pd.DataFrame:
    df = pd.DataFrame(rows, columns=list(SORA_COLUMNS))
    write_csv(df, path, "%.6g")
    return df


def _assess_routes(routes, pop, grid, cfg, heights_of, buffers_of, outputs, what: str) -> pd.DataFrame:
    """``sora.csv`` and ``sora_footprints.geojson`` of a route table (``route_id``, ``ua_type``,
    ``flights_per_year``, ``length_m``, CGRfh with its interval; LineStrings): each route at the
    heights ``heights_of(row)`` with the buffers ``buffers_of(row, ua, those heights)``."""
    import geopandas as gpd

    types = ua_types(cfg)
    rows, polys, vols = [], [], []
    for row, geom in zip(routes.itertuples(index=False), routes.geometry):
        ua = ua_named(types, row.ua_type)[1]
        sora.ua_values(ua)
        h = heights_of(row)
        out, fp = _assess(geom, pop, grid, ua, buffers_of(row, ua, h), cfg, h)
        vols += [{"route": row.route_id, **v} for v in _volumes(geom, out, cfg)]
        out.update(route_id=row.route_id, flights_per_year=row.flights_per_year, length_m=row.length_m,
                   cgrfh=row.cgrfh, cgrfh_ci95_lo=row.cgrfh_ci95_lo, cgrfh_ci95_hi=row.cgrfh_ci95_hi)
        out["meets_1e-6_per_fh"] = sora.meets_target(row.cgrfh_ci95_lo, row.cgrfh_ci95_hi, CGRFH_THRESHOLD)
        rows.append(out)
        polys.append(fp)
    df = _write_sora_csv(rows, outputs["csv"])
    # properties as the interactive map reads them: igrc an int, or "not in SORA"; density in persons/km²
    fps = gpd.GeoDataFrame({"route": df["route_id"], "igrc": pd.Series(list(df["igrc"]), dtype=object),
                            "density": df["footprint_density_max_per_km2"],
                            "density_band": df["density_band"], "buffer_m": df["buffer_used_m"]},
                           geometry=polys, crs=routes.crs).to_crs("EPSG:4326")
    with atomic_path(outputs["footprints"]) as tmp:
        tmp.write_text(fps.to_json(drop_id=True))
    _write_volumes(vols, routes.crs, outputs, what)
    log.info("%s: %d routes; iGRC %s; CGRfh meets 1e-6/fh: %s", what, len(df),
             df["igrc"].astype(str).value_counts().to_dict(), df["meets_1e-6_per_fh"].value_counts().to_dict())
    return df


def assess_he_sora(inputs, outputs, *, cfg: dict, ratio: str) -> pd.DataFrame:
    """One He ratio's SORA 2.5 iGRC per route: ``sora.csv`` (columns :data:`SORA_COLUMNS`: the
    footprint density, band, UA column, iGRC with the simulated buffer, at its interval's upper
    end and with the 1:1 buffer, CGRfh with its 95 % interval, whether it meets 1e-6 per
    flight hour) and ``sora_footprints.geojson`` (EPSG:4326 footprint polygons with route,
    iGRC and density); wildcard ``ratio`` is the ratio's tag ("1-4")."""

    from ..outputs import routes_io
    from ..planning.paths_io import read_paths
    from ..planning.plan import ratio_from_tag
    from .simulate import he_wind_hours

    r = ratio_from_tag(ratio)
    pop, grid, _ = read_raster(inputs["population"])
    he = cfg["demand"]["he"]
    ua = he_ua_type(cfg)[1]
    sora.ua_values(ua)
    routes = routes_io.route_table(read_paths(inputs["paths"]), pd.read_parquet(inputs["table"]), r,
                                   ua_names=[u.name for u in ua_types(cfg)], ua_type=he["ua_type"])
    if str(routes.crs) != str(grid.crs) and not routes.crs.equals(grid.crs):
        raise ValueError(f"{inputs['paths']}: paths in {routes.crs}, population raster in {grid.crs}")
    hours = he_wind_hours(pd.read_parquet(inputs["wind"]), cfg["wind"])
    h = heights(cfg["profile"])
    buffers = _buffers(ua, cfg, h, grid, hours, he["payload_kg"])
    return _assess_routes(routes, pop, grid, cfg, lambda row: h, lambda row, ua, h: buffers, outputs,
                          f"ratio {r}")


def assess_operation_sora(inputs, outputs, *, cfg: dict) -> pd.DataFrame:
    """The operator's routes' SORA 2.5 iGRC (``operation.routes``), as :func:`assess_he_sora` for a
    He ratio: ``sora.csv`` and ``sora_footprints.geojson``; each route with its own UA type and
    heights, the ground-risk buffer simulated once per (UA type, payload, cruise height)."""
    import geopandas as gpd

    from ..outputs import routes_io
    from .simulate import he_wind_hours

    pop, grid, _ = read_raster(inputs["population"])
    routes = routes_io.operation_route_table(gpd.read_file(inputs["routes"], layer="routes", engine="pyogrio"),
                                             pd.read_parquet(inputs["table"]))
    hours = he_wind_hours(pd.read_parquet(inputs["wind"]), cfg["wind"])
    cache: dict = {}
    base = heights(cfg["profile"])

    def heights_of(row):  # the route's own cruise height
        return base.with_cruise(row.cruise_height_m)

    def buffers_of(row, ua, h):  # one buffer simulation per (UA type, payload, cruise height)
        key = (row.ua_type, float(row.payload_kg), h.cruise_height_m)
        if key not in cache:
            cache[key] = _buffers(ua, cfg, h, grid, hours, float(row.payload_kg))
        return cache[key]

    return _assess_routes(routes, pop, grid, cfg, heights_of, buffers_of, outputs, "operation")


def blom_cgrfh_by_type(table: pd.DataFrame) -> dict[str, dict]:
    """Per UA type of the Blom flights (``ua_name``, ``cgrfh``; one row per sampled flight):
    the mean CGRfh with its whole-Monte-Carlo 95 % interval (the spread of the iid per-flight
    estimates, as ``cgrfh_mean_ci95_whole_mc`` of indicators.json), the largest, and the share
    of flights above 1e-6 per flight hour."""
    out = {}
    for name, g in table.groupby(table["ua_name"].astype(str), observed=True):
        fh = g["cgrfh"].to_numpy(dtype=float)
        mean = float(fh.mean())
        se = float(fh.std(ddof=1) / np.sqrt(fh.size)) if fh.size > 1 else float("nan")
        out[name] = {"n_flights": int(fh.size), "cgrfh": mean, "cgrfh_ci95_lo": mean - 1.96 * se,
                     "cgrfh_ci95_hi": mean + 1.96 * se, "cgrfh_max": float(fh.max()),
                     "share_above": float((fh > CGRFH_THRESHOLD).mean())}
    return out


def assess_blom_sora(inputs, outputs, *, cfg: dict) -> pd.DataFrame:
    """The SORA 2.5 iGRC of Blom's service area (the disc of ``scenario.service_radius_m``
    around the hub), one row per UA type flown: ``sora.csv`` (columns :data:`SORA_COLUMNS`,
    route ``service_area``; the buffer from runs of the type's flights' mean payload and
    winds; CGRfh the mean over the type's flights with its 95 % interval)."""
    import shapely

    pop, grid, _ = read_raster(inputs["population"])
    flights = pd.read_parquet(inputs["flights"], columns=["ua_name", "payload_kg", "distance_m", "wind_u120_ms",
                                                          "wind_v120_ms", "served"])
    flights = flights[flights["served"].to_numpy(dtype=bool)]
    risk = blom_cgrfh_by_type(pd.read_parquet(inputs["table"], columns=["ua_name", "cgrfh"]))
    hub = cfg["scenario"]["hub_xy"]
    area = shapely.Point(float(hub[0]), float(hub[1])).buffer(float(cfg["scenario"]["service_radius_m"]), quad_segs=64)
    rows = []
    types, h = ua_types(cfg), heights(cfg["profile"])
    for name, f in flights.groupby(flights["ua_name"].astype(str), observed=True):
        ua = ua_named(types, name)[1]
        sora.ua_values(ua)
        wind = f[["wind_u120_ms", "wind_v120_ms"]].to_numpy(dtype=float)
        buffers = _buffers(ua, cfg, h, grid, wind, float(f["payload_kg"].mean()))
        out, _ = _assess(area, pop, grid, ua, buffers, cfg, h)
        fh = risk[name]
        out.update(route_id="service_area", flights_per_year=float(len(f)), length_m=float(f["distance_m"].mean()),
                   cgrfh=fh["cgrfh"], cgrfh_ci95_lo=fh["cgrfh_ci95_lo"], cgrfh_ci95_hi=fh["cgrfh_ci95_hi"])
        out["meets_1e-6_per_fh"] = sora.meets_target(fh["cgrfh_ci95_lo"], fh["cgrfh_ci95_hi"], CGRFH_THRESHOLD)
        log.info("UA type %s: %d flights, CGRfh mean %.3g [%.3g, %.3g], max %.3g, %.1f %% of flights above 1e-6/fh",
                 name, fh["n_flights"], fh["cgrfh"], fh["cgrfh_ci95_lo"], fh["cgrfh_ci95_hi"], fh["cgrfh_max"],
                 100 * fh["share_above"])
        rows.append(out)
    df = _write_sora_csv(rows, outputs["csv"])
    log.info("Blom service area: iGRC %s", dict(zip(df["ua_type"], df["igrc"])))
    return df
