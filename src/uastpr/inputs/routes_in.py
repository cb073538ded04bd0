"""Routes in: the operator's own route network, read and checked before any simulation.

A route file is one of

* a GeoJSON or GeoPackage of LineStrings (any CRS the file declares; GeoJSON is WGS 84 by
  RFC 7946), one feature per route, with the attributes of :data:`ROUTE_FIELDS`;
* a folder of QGroundControl ``.plan`` missions and/or KML files (one route per file, the
  route named by the file's stem) with a ``routes.csv`` beside them giving the attributes,
  one row per file (column ``route`` = the file stem).

A route is flown as the pipeline's delivery round trip (:mod:`uastpr.physics.profile`): from its hub
(the first vertex) to the last vertex with payload, then back along the reversed line, or as
one of these legs (``legs``).  Its attributes:

``route``            the route's name, unique; its flight id is :func:`route_flight_id` of it,
                     so a route's runs do not change when routes are added or reordered;
``flights_per_year`` deliveries a year flown on it (> 0);
``ua_type``          a name from ``ua_types`` (or the file-wide default);
``cruise_height_m``  optional outbound cruise height (m above ground), else the profile's;
                     a ``.plan`` without the column takes the highest waypoint of its first leg;
``payload_kg``       optional outbound payload (kg), else the file-wide default;
``legs``             optional ``round_trip`` (the default), ``outbound`` (hub to destination with
                     the payload only) or ``return`` (destination to hub, empty, only);
``hub``              optional hub name: the route must start within ``hub_snap_m`` of it; without
                     it the route belongs to the hub within ``hub_snap_m`` of its first vertex.

The first vertex is moved onto its hub's position, every vertex must lie in the analysis
extent.  Every refusal names the file, the feature (index and name) and the field.

This module knows nothing of Snakemake.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely

from ..names import name_problem
from ..physics.profile import LEGS
from ..physics.ua import UAType
from .hubs import Hub
from .qgc_plan import MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT, validate_plan

#: The per-route attributes: name → (required, kind).
ROUTE_FIELDS = {
    "route": (True, "name"),
    "flights_per_year": (True, "positive"),
    "ua_type": (True, "name"),
    "cruise_height_m": (False, "positive"),
    "payload_kg": (False, "nonnegative"),
    "hub": (False, "name"),
    "legs": (False, "name"),
}
#: Columns of :func:`read_routes`' table, in order (the geometry follows).
ROUTE_TABLE_COLUMNS = ("route", "flight_id", "flights_per_year", "ua_type", "cruise_height_m", "payload_kg", "hub",
                       "legs", "length_m", "source")
#: The attribute table of a folder of .plan / KML files.
FOLDER_TABLE = "routes.csv"
#: File suffixes read as one route each in a folder.
FOLDER_SUFFIXES = (".plan", ".kml")
_NAV_COMMANDS = (MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LAND)


class RouteError(ValueError):
    """A route file that cannot be evaluated (the message names the file, feature and field)."""


def route_flight_id(name: str) -> int:
    """The flight id of route ``name``: 62 bits of its BLAKE2b hash, so a route's counter-based
    runs (``rng.run_key(seed, flight_id, k)``) depend on its name only, not on the other routes."""
    return int.from_bytes(hashlib.blake2b(name.encode("utf-8"), digest_size=8).digest(), "little") >> 2


def _where(source, index, name=None) -> str:
    label = f"feature {index}" + (f" ('{name}')" if name is not None else "")
    return f"{source}: {label}"


def _read_vector(path: Path, layer: str | None) -> gpd.GeoDataFrame:
    try:
        with np.errstate(invalid="ignore"):  # a NaN vertex is read, then refused by _check_raw_vertices
            gdf = gpd.read_file(path, layer=layer, engine="pyogrio")
    except Exception as exc:  # pyogrio raises DataSourceError, DataLayerError, ...
        raise RouteError(f"{path}: cannot be read as a route file ({exc})") from None
    if gdf.crs is None:
        raise RouteError(f"{path}: has no CRS; give the routes in a file that declares one (GeoJSON is WGS 84)")
    gdf["source"] = str(path)
    gdf["feature"] = np.arange(len(gdf))
    return gdf


def _plan_line(path: Path) -> tuple[list[tuple[float, float]], float | None]:
    """(lon, lat) vertices and the highest waypoint altitude of the first leg of a QGC plan."""
    try:
        plan = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise RouteError(f"{path}: not a JSON file ({exc})") from None
    try:
        validate_plan(plan, str(path))
    except ValueError as exc:
        raise RouteError(str(exc)) from None
    home = plan["mission"]["plannedHomePosition"]
    pts: list[tuple[float, float]] = []
    alts: list[float] = []
    for k, item in enumerate(plan["mission"]["items"]):
        if item.get("type") != "SimpleItem" or item.get("command") not in _NAV_COMMANDS:
            continue
        lat, lon = item["params"][4], item["params"][5]
        if item["command"] == MAV_CMD_NAV_TAKEOFF and not pts and (not lat and not lon):
            lat, lon = home[0], home[1]  # a takeoff without a position takes off at home
        if lat is None or lon is None:
            raise RouteError(f"{path}: mission item {k + 1} (command {item['command']}) has no latitude/longitude")
        if not pts or (lon, lat) != pts[-1]:
            pts.append((float(lon), float(lat)))
        if item["command"] == MAV_CMD_NAV_WAYPOINT and item.get("Altitude") is not None:
            alts.append(float(item["Altitude"]))
        if item["command"] == MAV_CMD_NAV_LAND:
            break  # the first leg: a round-trip plan's return is the reversed route
    if not pts:
        raise RouteError(f"{path}: the mission has no takeoff, waypoint or land item with a position")
    return pts, (max(alts) if alts else None)


def _read_folder(path: Path) -> gpd.GeoDataFrame:
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in FOLDER_SUFFIXES)
    table_path = path / FOLDER_TABLE
    if not files:
        raise RouteError(f"{path}: no {' or '.join(FOLDER_SUFFIXES)} files in the route folder")
    if not table_path.is_file():
        raise RouteError(f"{path}: a folder of route files needs {FOLDER_TABLE} (columns route = file stem, "
                         "flights_per_year, ua_type[, cruise_height_m, hub])")
    try:
        table = pd.read_csv(table_path, dtype={"route": str, "ua_type": str, "hub": str})
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise RouteError(f"{table_path}: cannot be read as CSV ({exc})") from None
    if "route" not in table.columns:
        raise RouteError(f"{table_path}: no column 'route' (the file stem of each route)")
    dup = table["route"][table["route"].duplicated()].tolist()
    if dup:
        raise RouteError(f"{table_path}: route {dup[0]!r} has more than one row")
    stems = [p.stem for p in files]
    if len(set(stems)) != len(stems):
        raise RouteError(f"{path}: two route files share a stem (a .plan and a .kml of one route?)")
    missing = sorted(set(stems) - set(table["route"]))
    extra = sorted(set(table["route"]) - set(stems))
    if missing:
        raise RouteError(f"{table_path}: no row for route file(s) {missing[:5]} (column route = the file stem)")
    if extra:
        raise RouteError(f"{table_path}: rows {extra[:5]} name no .plan or .kml file in {path}")
    rows = table.set_index("route")
    frames = []
    for i, p in enumerate(files):
        attrs = rows.loc[p.stem].to_dict()
        if p.suffix.lower() == ".plan":
            pts, top = _plan_line(p)
            geom = shapely.LineString(pts) if len(pts) >= 2 else shapely.Point(pts[0])
            if top is not None and pd.isna(attrs.get("cruise_height_m", np.nan)):
                attrs["cruise_height_m"] = top
            g = gpd.GeoDataFrame([attrs], geometry=[geom], crs="EPSG:4326")
        else:
            g = _read_vector(p, None).iloc[:1].drop(columns=["source", "feature"])
            g = g[[g.geometry.name]].assign(**attrs)
        g["route"] = p.stem
        g["source"] = str(p)
        g["feature"] = i
        frames.append(g.to_crs("EPSG:4326"))
    return gpd.GeoDataFrame(pd.concat(frames, ignore_index=True), crs="EPSG:4326")


def _check_field(value, field: str, kind: str, where: str) -> object:
    if kind == "name":
        if value is None or (isinstance(value, float) and math.isnan(value)) or not str(value).strip():
            raise RouteError(f"{where}: field '{field}' is empty; expected a name")
        return str(value).strip()
    bound = ">= 0" if kind == "nonnegative" else "> 0"
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise RouteError(f"{where}: field '{field}' is {value!r}; expected a number {bound}") from None
    if not (math.isfinite(v) and (v >= 0 if kind == "nonnegative" else v > 0)):
        raise RouteError(f"{where}: field '{field}' is {value!r}; expected a finite number {bound}")
    return v


def _check_raw_vertices(raw: gpd.GeoDataFrame) -> None:
    """Every vertex a finite number, and in range where the file's CRS is longitude/latitude (a
    GeoJSON without a ``crs`` member is WGS 84 by RFC 7946: projected metres there are a mistake)."""
    geographic = bool(raw.crs is not None and raw.crs.is_geographic)
    for rec, geom in zip(raw[["source", "feature"] + (["route"] if "route" in raw else [])].to_dict("records"),
                         raw.geometry):
        if geom is None or geom.is_empty:
            continue
        xy = shapely.get_coordinates(geom)
        name = rec.get("route")
        where = _where(rec["source"], rec["feature"], None if name is None or pd.isna(name) else name)
        bad = np.flatnonzero(~np.isfinite(xy).all(axis=1))
        if bad.size:
            k = int(bad[0])
            raise RouteError(f"{where}: vertex {k} is ({xy[k, 0]}, {xy[k, 1]}); expected finite coordinates")
        if geographic:
            off = np.flatnonzero((np.abs(xy[:, 0]) > 180) | (np.abs(xy[:, 1]) > 90))
            if off.size:
                k = int(off[0])
                raise RouteError(
                    f"{where}: vertex {k} is ({xy[k, 0]:g}, {xy[k, 1]:g}), not a longitude/latitude; the file's CRS "
                    f"is {raw.crs.to_string()} (a GeoJSON without a crs member is WGS 84 longitude/latitude, RFC "
                    "7946): give the coordinates in degrees, or the routes in a file that declares their CRS "
                    "(e.g. a GeoPackage in EPSG:28992)")


def read_routes(path, crs, *, hubs: Sequence[Hub], ua_names: Sequence[str], extent, layer: str | None = None,
                default_ua_type: str | None = None, default_payload_kg: float = 1.0, hub_snap_m: float = 50.0,
                min_cruise_height_m: float = 0.0) -> gpd.GeoDataFrame:
    """The routes of ``path`` (file or folder, see the module docstring) in ``crs``, checked.

    ``hubs``: the operation's hubs; ``ua_names``: the known UA types; ``extent``: (xmin, ymin,
    xmax, ymax) of the analysis grid in ``crs``; ``default_ua_type``: for features without
    ``ua_type``; ``default_payload_kg``: for features without ``payload_kg``;
    ``min_cruise_height_m``: the lowest cruise height a route may ask (the profile's hover
    height).  Returns one row per route (columns :data:`ROUTE_TABLE_COLUMNS`,
    LineStrings in ``crs``, the first vertex on the hub), in file order.  Raises
    :class:`RouteError` naming the file, the feature and the field of the first problem.
    """
    path = Path(path)
    if not path.exists():
        raise RouteError(f"{path}: route file or folder does not exist")
    if not hubs:
        raise RouteError(f"{path}: no hubs to fly the routes from")
    raw = _read_folder(path) if path.is_dir() else _read_vector(path, layer)
    if raw.empty:
        raise RouteError(f"{path}: no routes (empty layer)")
    _check_raw_vertices(raw)
    gdf = raw.to_crs(crs)
    xmin, ymin, xmax, ymax = (float(v) for v in extent)
    hub_by_name = {h.name: h for h in hubs}
    known_ua = set(ua_names)
    rows, geoms, seen = [], [], {}
    for rec, geom in zip(gdf.to_dict("records"), gdf.geometry):
        src, idx = rec["source"], rec["feature"]
        name = rec.get("route")
        where = _where(src, idx, None if name is None or pd.isna(name) else name)
        out = {}
        for field, (required, kind) in ROUTE_FIELDS.items():
            value = rec.get(field)
            if field == "ua_type" and (value is None or pd.isna(value)) and default_ua_type is not None:
                value = default_ua_type
            if value is None or (not isinstance(value, str) and pd.isna(value)):
                if required:
                    raise RouteError(f"{where}: no field '{field}' (needed for every route)")
                out[field] = None
                continue
            out[field] = _check_field(value, field, kind, where)
        problem = name_problem(out["route"])
        if problem:  # the name becomes the route's plan file and its rows' key
            raise RouteError(f"{where}: field 'route': {problem}")
        where = _where(src, idx, out["route"])
        if out["route"] in seen:
            raise RouteError(f"{where}: field 'route': the name is also feature {seen[out['route']]}'s; route names "
                             "must be unique")
        seen[out["route"]] = idx
        if out["ua_type"] not in known_ua:
            raise RouteError(f"{where}: field 'ua_type' is '{out['ua_type']}'; expected one of {sorted(known_ua)}")
        if out["legs"] is not None and out["legs"] not in LEGS:
            raise RouteError(f"{where}: field 'legs' is '{out['legs']}'; expected one of {list(LEGS)}")
        if out["cruise_height_m"] is not None and out["cruise_height_m"] < min_cruise_height_m:
            raise RouteError(f"{where}: field 'cruise_height_m' is {out['cruise_height_m']:g} m; expected at least "
                             f"the hover height {min_cruise_height_m:g} m")
        if geom is None or geom.is_empty or geom.geom_type != "LineString":
            kind = "empty" if geom is None or geom.is_empty else f"a {geom.geom_type}"
            raise RouteError(f"{where}: geometry is {kind}; expected a LineString from the hub to the destination")
        xy = np.asarray(geom.coords)[:, :2]
        keep = np.r_[True, np.any(np.diff(xy, axis=0) != 0, axis=1)]
        xy = xy[keep]
        if len(xy) < 2:
            raise RouteError(f"{where}: geometry has fewer than two distinct vertices; expected a LineString")
        outside = np.flatnonzero((xy[:, 0] < xmin) | (xy[:, 0] > xmax) | (xy[:, 1] < ymin) | (xy[:, 1] > ymax))
        if outside.size:
            k = int(outside[0])
            raise RouteError(f"{where}: vertex {k} at ({xy[k, 0]:.1f}, {xy[k, 1]:.1f}) m leaves the analysis extent "
                             f"[{xmin:g}, {ymin:g}, {xmax:g}, {ymax:g}]")
        hub = _route_hub(out["hub"], xy[0], hub_by_name, hub_snap_m, where)
        xy[0] = (hub.x, hub.y)
        line = shapely.LineString(xy)
        rows.append({"route": out["route"], "flight_id": route_flight_id(out["route"]),
                     "flights_per_year": out["flights_per_year"], "ua_type": out["ua_type"],
                     "cruise_height_m": np.nan if out["cruise_height_m"] is None else out["cruise_height_m"],
                     "payload_kg": float(default_payload_kg) if out["payload_kg"] is None else out["payload_kg"],
                     "legs": out["legs"] or "round_trip",
                     "hub": hub.name, "length_m": float(line.length), "source": src})
        geoms.append(line)
    ids = [r["flight_id"] for r in rows]
    if len(set(ids)) != len(ids):  # 62-bit hashes: not expected in practice, but never silently merged
        raise RouteError(f"{path}: two route names hash to the same flight id; rename one")
    return gpd.GeoDataFrame(pd.DataFrame(rows, columns=list(ROUTE_TABLE_COLUMNS)), geometry=geoms, crs=crs)


def _route_hub(name, first, hub_by_name: Mapping[str, Hub], snap_m: float, where: str) -> Hub:
    if name is not None:
        if name not in hub_by_name:
            raise RouteError(f"{where}: field 'hub' is '{name}'; expected one of {sorted(hub_by_name)}")
        hub = hub_by_name[name]
        d = math.hypot(first[0] - hub.x, first[1] - hub.y)
        if d > snap_m:
            raise RouteError(f"{where}: field 'hub' is '{name}', but the route starts {d:.0f} m from it; a route "
                             f"starts at its hub (within {snap_m:g} m)")
        return hub
    dist = {h.name: math.hypot(first[0] - h.x, first[1] - h.y) for h in hub_by_name.values()}
    near = min(dist, key=dist.get)
    if dist[near] > snap_m:
        raise RouteError(f"{where}: no field 'hub' and the first vertex is {dist[near]:.0f} m from the nearest hub "
                         f"'{near}'; a route starts within {snap_m:g} m of a hub, or names its hub")
    return hub_by_name[near]


@dataclass(frozen=True)
class RouteSource:
    """The operator's route file (``operation.routes``) and what its routes are checked against
    (built by :func:`uastpr.settings.route_source`): the hubs, the UA types, the analysis CRS and
    extent, and the lowest cruise height a route may ask (the profile's hover height)."""

    path: Path
    layer: str | None
    crs: str
    extent: tuple[float, float, float, float]
    hubs: tuple[Hub, ...]
    ua_types: tuple[UAType, ...]
    default_ua_type: str | None
    default_payload_kg: float
    hub_snap_m: float
    min_cruise_height_m: float


def read_operation_routes(source: RouteSource) -> gpd.GeoDataFrame:
    """The routes of ``source``, checked against it: UA types, hubs, extent, the hover height
    and each UA type's payload capacity."""
    ua = {u.name: u for u in source.ua_types}
    routes = read_routes(source.path, source.crs, hubs=source.hubs, ua_names=list(ua), extent=source.extent,
                         layer=source.layer, default_ua_type=source.default_ua_type,
                         default_payload_kg=source.default_payload_kg, hub_snap_m=source.hub_snap_m,
                         min_cruise_height_m=source.min_cruise_height_m)
    for row in routes.itertuples(index=False):
        cap = ua[row.ua_type].payload_max_kg
        if row.payload_kg > cap:
            raise RouteError(f"{row.source}: route '{row.route}': field 'payload_kg' is {row.payload_kg:g} kg, above "
                             f"the payload capacity of UA type '{row.ua_type}' ({cap:g} kg)")
    return routes


def service_area_hubs(path, grid, hubs: Sequence[Hub], *, layer: str | None = None,
                      hub_field: str = "hub") -> np.ndarray:
    """The hub serving each cell of ``grid`` from a polygon layer of service areas: an int8 grid
    of the index into ``hubs`` of the polygon holding the cell's centre, −1 outside every polygon.

    Each feature is a Polygon or MultiPolygon whose ``hub_field`` names one of ``hubs``; several
    features may name one hub.  Refused, naming the file and the feature: no CRS, another
    geometry, a missing or unknown hub, a polygon holding no cell centre, two polygons sharing
    a cell centre.
    """
    from rasterio.enums import MergeAlg
    from rasterio.features import rasterize

    path = Path(path)
    if not path.exists():
        raise RouteError(f"{path}: service-area file does not exist")
    gdf = _read_vector(path, layer)
    if gdf.empty:
        raise RouteError(f"{path}: no service areas (empty layer)")
    if hub_field not in gdf.columns:
        raise RouteError(f"{path}: no field '{hub_field}' (the hub each service area belongs to)")
    gdf = gdf.to_crs(grid.crs)
    index = {h.name: k for k, h in enumerate(hubs)}
    shapes = []
    for rec, geom in zip(gdf.to_dict("records"), gdf.geometry):
        where = _where(path, rec["feature"])
        name = rec[hub_field]
        if name is None or (isinstance(name, float) and math.isnan(name)) or str(name) not in index:
            raise RouteError(f"{where}: field '{hub_field}' is {name!r}; expected one of {sorted(index)}")
        if geom is None or geom.is_empty or geom.geom_type not in ("Polygon", "MultiPolygon"):
            kind = "empty" if geom is None or geom.is_empty else f"a {geom.geom_type}"
            raise RouteError(f"{where}: geometry is {kind}; expected a Polygon or MultiPolygon service area")
        shapes.append((geom, index[str(name)], where))
    kw = {"out_shape": grid.shape, "transform": grid.transform}
    count = np.zeros(grid.shape, dtype=np.uint8)
    for geom, _, where in shapes:
        one = rasterize([(geom, 1)], fill=0, dtype="uint8", **kw)
        if not one.any():
            raise RouteError(f"{where}: the service area holds no cell centre of the {grid.cell:g} m grid")
        both = np.argwhere((one > 0) & (count > 0))
        if both.size:
            r, c = both[0]
            raise RouteError(f"{where}: overlaps an earlier service area at the cell centred on "
                             f"({grid.x_centres()[c]:.1f}, {grid.y_centres()[r]:.1f}); service areas must not overlap")
        count += one
    out = rasterize([(g, k) for g, k, _ in shapes], fill=-1, dtype="int16", merge_alg=MergeAlg.replace, **kw)
    return out.astype(np.int8)
