"""Checks of the input files a configuration names, run by :func:`uastpr.config.validate_config`
before any job: the census file and its layer and column, the land-cover and shelter rasters,
the wind record (every KNMI row, a CSV header, an ERA5 grid point near the hub), the operator's
hubs, service areas and route file.  Each returns the problems it finds as messages naming the
config key and the file; none raises.  Kept apart from the schema validation of
:mod:`uastpr.config`, which knows nothing of file formats.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .inputs.worldcover import WATER_CLASS


def census_file_checks(census: dict, path: Path) -> list[str]:
    """A census file that cannot start a run: unreadable, no such layer, no features, or lines."""
    import pyogrio

    layer = census["layer"]
    try:
        layers = [str(name) for name, _ in pyogrio.list_layers(path)]
    except Exception as exc:  # pyogrio raises several error types for unreadable files
        return [f"config key 'census.path': {path}: cannot read as a vector file ({exc})"]
    if layer is not None and layer not in layers:
        return [f"config key 'census.layer': {path} has no layer '{layer}'; its layers are {layers}"]
    if not layers:
        return [f"config key 'census.path': {path} has no layers (no features); expected census areas or points"]
    try:
        info = pyogrio.read_info(path, layer=layer, force_feature_count=True)
    except Exception as exc:
        return [f"config key 'census.path': {path}: cannot read as a vector file ({exc})"]
    where = f"layer '{info.get('layer_name', layer)}'" if len(layers) > 1 or layer else "the file"
    if info["features"] == 0:
        return [f"config key 'census.path': {path} has no features ({where} is empty); "
                "expected census areas or points with a population column"]
    gtype = str(info.get("geometry_type") or "Unknown").split()[0]
    if gtype not in ("Unknown", "Point", "MultiPoint", "Polygon", "MultiPolygon"):
        return [f"config key 'census.path': {path} holds {gtype} geometries ({where}); expected areas "
                "(Polygon / MultiPolygon) or points (Point / MultiPoint) with a population each"]
    column = census.get("column_checked")
    fields = [str(f) for f in info.get("fields", [])]
    if column and column not in fields:
        shown = ", ".join(fields[:12]) + (f", … ({len(fields)} in all)" if len(fields) > 12 else "")
        return [f"config key '{census.get('column_key', 'census.column')}': {path} has no population column "
                f"'{column}' ({where}); its columns are {shown or 'none'}"]
    return []


def raster_file_checks(key: str, path: Path, *, integer: bool) -> list[str]:
    """A raster that cannot start a run: unreadable, several bands, no CRS (or not integer classes)."""
    import rasterio

    try:
        with rasterio.open(path) as ds:
            count, crs, dtype = ds.count, ds.crs, ds.dtypes[0]
    except Exception as exc:  # rasterio raises several error types for files it cannot read
        return [f"config key '{key}': {path}: cannot read as a raster ({exc}); expected a single-band GeoTIFF"]
    if count != 1:
        return [f"config key '{key}': {path} has {count} bands; expected a single-band raster"]
    if crs is None:
        return [f"config key '{key}': {path} has no CRS; expected a CRS, e.g. EPSG:28992 (RD New)"]
    if integer and not np.issubdtype(np.dtype(dtype), np.integer):
        return [f"config key '{key}': {path} has band type {dtype}; expected integer land-cover class codes"]
    return []


def landcover_checks(census: dict, repo: Path) -> list[str]:
    errs = []
    if not census["landcover_path"]:
        errs.append("config key 'census.landcover_path': required for census.source 'dasymetric'")
    elif not (repo / census["landcover_path"]).is_file():
        errs.append(f"config key 'census.landcover_path': file not found: {repo / census['landcover_path']}")
    else:
        errs += raster_file_checks("census.landcover_path", repo / census["landcover_path"], integer=True)
    seen = set()
    for i, item in enumerate(census["landcover_weights"]):
        k, w = item["class"], item["weight"]
        if k in seen:
            errs.append(f"config key 'census.landcover_weights[{i}].class': class {k} is listed twice")
        seen.add(k)
        if k == WATER_CLASS and w > 0:
            errs.append(f"config key 'census.landcover_weights[{i}].weight': permanent water (class {k}) always "
                        f"weighs 0, got {w}")
    return errs


def wind_csv_checks(wind: dict, path: Path) -> list[str]:
    """The header of a wind CSV must name the three configured columns."""
    try:
        with open(path, encoding="utf-8-sig") as fh:
            header = [c.strip() for c in fh.readline().split(",")]
    except (OSError, UnicodeDecodeError) as exc:
        return [f"config key 'wind.path': {path}: cannot read as a CSV ({exc})"]
    errs = []
    for role, name in wind["csv_columns"].items():
        if name not in header:
            errs.append(f"config key 'wind.csv_columns.{role}': column '{name}' not in the header of {path} "
                        f"({header})")
    return errs


def era5_checks(path: Path, hub_xy, crs, max_distance_km: float) -> list[str]:
    """The file has u10 and v10 on (time, latitude, longitude), and a grid point near the hub."""
    from .inputs.wind import WindError
    from .inputs.wind_sources import era5_grid_point, hub_lonlat, open_era5

    try:
        with open_era5(path) as ds:
            era5_grid_point(path, ds, *hub_lonlat(hub_xy, crs), max_distance_km=max_distance_km)
    except WindError as exc:
        return [f"config key 'wind.path': {exc}"]
    return []


def knmi_checks(path: Path) -> list[str]:
    """Every row of a KNMI record (0.4 s for six years): a bad row stops the run before any job."""
    from .inputs.wind import WindError, read_knmi

    try:
        read_knmi(path)
    except WindError as exc:
        return [f"config key 'wind.path': {exc}"]
    return []


def operation_checks(cfg: dict, repo: Path, ua_names: list[str]) -> list[str]:
    """The operator's hubs (inside the extent) and route file (read and checked in full: it is small)."""
    from . import settings
    from .inputs.routes_in import RouteError, read_operation_routes

    op = cfg["operation"]
    try:
        hubs = settings.hubs(cfg)
    except ValueError as exc:
        return [str(exc)]
    xmin, ymin, xmax, ymax = cfg["scenario"]["extent"]
    errs = [f"config key 'operation.hubs': hub '{h.name}' at [{h.x:.1f}, {h.y:.1f}] lies outside scenario.extent "
            f"{cfg['scenario']['extent']}" for h in hubs if not (xmin <= h.x < xmax and ymin <= h.y < ymax)]
    if op["hubs"] is not None and not errs and op["service_areas"]["path"] is None:
        # the service discs of every hub must lie in the grid, as the scenario hub's must
        radii = {"scenario.service_radius_m": cfg["scenario"]["service_radius_m"],
                 "demand.he.service_radius_m": cfg["demand"]["he"]["service_radius_m"]}
        for h in hubs:
            margin = min(h.x - xmin, xmax - h.x, h.y - ymin, ymax - h.y)
            errs += [f"config key '{key}': {r} m around hub '{h.name}' at [{h.x:.1f}, {h.y:.1f}] reaches outside "
                     f"scenario.extent {cfg['scenario']['extent']} (widen the extent)"
                     for key, r in radii.items() if r > margin + 1e-9]
    rc = op["routes"]
    if rc["ua_type"] is not None and rc["ua_type"] not in ua_names:
        errs.append(f"config key 'operation.routes.ua_type': '{rc['ua_type']}' is not one of ua_types {ua_names}")
    sa = op["service_areas"]
    if sa["path"] is not None:
        from .inputs.routes_in import service_area_hubs

        if not (repo / sa["path"]).exists():
            return errs + [f"config key 'operation.service_areas.path': {repo / sa['path']} does not exist"]
        try:
            service_area_hubs(repo / sa["path"], settings.grid(cfg["scenario"]), hubs, layer=sa["layer"],
                              hub_field=sa["hub_field"])
        except RouteError as exc:
            errs.append(f"config key 'operation.service_areas.path': {exc}")
    if errs or rc["path"] is None:
        return errs
    if not (repo / rc["path"]).exists():
        return [f"config key 'operation.routes.path': {repo / rc['path']} does not exist"]
    try:
        read_operation_routes(settings.route_source(cfg, repo))
    except RouteError as exc:
        return [f"config key 'operation.routes.path': {exc}"]
    return []


def shelter_checks(cfg: dict, repo: Path) -> list[str]:
    """A spatial ``model.shelter`` that cannot start a run: a file missing or not a raster, no
    CRS, a land cover not of integer classes, a class listed twice (:mod:`uastpr.inputs.shelter`)."""
    from . import settings

    s = settings.shelter(cfg["model"]["shelter"], cfg["census"]["landcover_path"])
    if s.is_constant:
        return []
    if s.kind == "landcover":
        key = "model.shelter.landcover.path"
        errs = []
        seen = set()
        for i, item in enumerate(cfg["model"]["shelter"]["landcover"]["classes"]):
            if item["class"] in seen:
                errs.append(f"config key 'model.shelter.landcover.classes[{i}].class': class {item['class']} "
                            "is listed twice")
            seen.add(item["class"])
        if not s.path:
            return errs + [f"config key '{key}': null and census.landcover_path is not set; expected a land-cover "
                           "raster"]
    else:
        key, errs = "model.shelter.raster", []
    path = repo / s.path
    if not path.is_file():
        return errs + [f"config key '{key}': file not found: {path}"]
    errs += raster_file_checks(key, path, integer=s.kind == "landcover")
    if not errs and s.kind == "raster":
        errs += shelter_raster_values(key, path)
    return errs


def shelter_raster_values(key: str, path: Path) -> list[str]:
    """A P(S) raster with a value outside [0, 1] (nodata and NaN aside)."""
    from .inputs.census_raster import open_single_band

    values, mask, *_ = open_single_band(path, "shelter raster")
    bad = ~mask & ((values < 0) | (values > 1))
    if bad.any():
        r, c = np.argwhere(bad)[0]
        return [f"config key '{key}': {path} has P(S) {values[r, c]:g} at row {r}, column {c} "
                f"({int(bad.sum())} cells outside [0, 1]); expected probabilities in [0, 1]"]
    return []


def time_of_day_checks(cfg: dict, repo: Path) -> list[str]:
    """The time-of-day section (:mod:`uastpr.studies.time_of_day`): periods covering each clock hour once,
    a delivery profile of 24 shares summing to 1, a known time zone, and the population inputs:
    one readable raster per period, all on one grid, or the model's tables, their columns and
    shares summing to 1 at every hour."""
    from zoneinfo import ZoneInfo

    from .studies import time_of_day as tod

    td = cfg["time_of_day"]
    errs = tod.period_errors(td["periods"]) + tod.profile_errors(cfg["demand"]["hourly_profile"])
    try:
        ZoneInfo(td["timezone"])
    except Exception:  # ZoneInfoNotFoundError, or a name the tz database cannot hold
        errs.append(f"config key 'time_of_day.timezone': unknown time zone '{td['timezone']}' (an IANA name, e.g. "
                    "Europe/Amsterdam)")
    pop = td["population"]
    if pop["source"] == "rasters":
        rasters = pop["rasters"]
        missing = [p for p in td["periods"] if p not in rasters]
        extra = [p for p in rasters if p not in td["periods"]]
        if missing:
            errs.append(f"config key 'time_of_day.population.rasters': no raster for the periods {missing} (every "
                        f"period of time_of_day.periods needs one)")
        if extra:
            errs.append(f"config key 'time_of_day.population.rasters': {extra} are not periods of time_of_day.periods")
        first = None
        for name, p in rasters.items():
            key, path = f"time_of_day.population.rasters.{name}", repo / p
            if not path.is_file():
                errs.append(f"config key '{key}': file not found: {path}")
                continue
            bad = raster_file_checks(key, path, integer=False)
            errs += bad
            if bad:
                continue
            g = tod.grid_key(path)
            if first is None:
                first = (key, path, g)
            elif g != first[2]:
                errs.append(f"config key '{key}': {path} is on another grid (CRS, transform or size) than {first[1]} "
                            f"({first[0]}); the period rasters must share one grid")
        return errs
    model = pop["model"]
    places = {g["place"] for g in model["groups"].values()} - {tod.RESIDENTS}
    for k in ("location_shares", "areas_path", "residential_landuse_path"):
        if not (repo / model[k]).is_file():
            errs.append(f"config key 'time_of_day.population.model.{k}': file not found: {repo / model[k]}")
    if (repo / model["location_shares"]).is_file():
        try:
            tod.read_location_shares(repo / model["location_shares"],
                                     {g: v["columns"] for g, v in model["groups"].items()})
        except ValueError as exc:
            errs.append(f"config key 'time_of_day.population.model.location_shares': {exc}")
    if places and (repo / model["areas_path"]).is_file():
        import pyogrio

        try:
            fields = set(pyogrio.read_info(repo / model["areas_path"])["fields"])
        except Exception as exc:  # pyogrio raises DataSourceError and others for unreadable files
            errs.append(f"config key 'time_of_day.population.model.areas_path': {repo / model['areas_path']}: cannot "
                        f"read as a vector file ({exc})")
        else:
            for g, v in model["groups"].items():
                if v["place"] != tod.RESIDENTS and v["place"] not in fields:
                    errs.append(f"config key 'time_of_day.population.model.groups.{g}.place': column '{v['place']}' "
                                f"not in {repo / model['areas_path']} (nor 'residents')")
    return errs
