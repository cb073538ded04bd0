"""A self-contained interactive HTML map of one scenario (Bokeh, its JavaScript inlined).

One page, no network needed to open it: Bokeh's own JavaScript is written into the file
(:data:`bokeh.resources.INLINE`, only the bundles the page uses), the data as the document's
JSON.  Bokeh rather than Leaflet because it is a Python package with its JavaScript in the
wheel (Leaflet would have to be vendored into the repository) and it draws rasters as images
with log colour maps.  The map is drawn in the grid's CRS (metres, the axes say which), where
the rasters need no reprojection, and its context comes from the shipped data (the census
areas' outlines, water from the land cover), so the page works offline; the cursor's position
is shown in that CRS and in longitude/latitude (:func:`lonlat_fit`, a polynomial fit of the
CRS's inverse over the map, within 1e-7°).  A basemap is optional (``basemap``, the config's
``map.basemap_url``): a tile service that takes each tile's bounding box in the grid's CRS
(:data:`BASEMAP_PLACEHOLDERS`, Bokeh's ``BBoxTileSource``; for example a WMS GetMap request
in that CRS), since Web Mercator tiles would not lie on a map in another CRS.

The plot fills the window and keeps one scale on both axes (a circle is drawn round).  One
route set is shown at a time (the operator's network if there is one, else the first ratio),
picked with the "routes" selector; the SORA footprints of the shown set are off until their
checkbox is ticked; beside the map a table of the shown routes sorts by any column (CGRfh
among them).

Layers (each a renderer with a ``name``, :data:`LAYER_NAMES` and :func:`route_layer` /
:func:`footprint_layer`; a click on its legend entry hides or shows the fixed ones):

* ``ir`` — the annual IR raster (Blom 2021), block-averaged to :data:`MAP_CELL_M` m cells
  (the 5 m grid's IR is a per-cell rate; the block mean is the IR of the coarser cell),
  log colour scale from :data:`IR_LOW` to the grid maximum, zero cells transparent;
* ``ir_contour <level>`` — the IR contours of ``ir_contours.gpkg`` (1e-6, 1e-5, 1e-4 per
  year), one layer per level, outlines at full resolution simplified by :data:`OUTLINE_TOL_M`;
* ``population`` — residents per km², block sums of the population raster (hidden at first);
* ``hub`` — the hub(s); ``service area`` — Blom's service disc (when given);
* ``areas`` — outlines of the census areas and ``water`` — the land cover's water (when given);
* ``basemap`` — the optional tiles (a ``TileRenderer``, under every other layer), its
  attribution shown as plain text in the plot's corner;
* ``routes <ratio>`` — the routes of each set: the He 2022 routes of one risk-weight ratio or
  the operator's network (``routes.geojson``), coloured by CGRfh on one log scale for all
  sets, with a hover of each route's flights per year, UA type, CGRfh with its 95 % interval,
  CGRf, share of the annual CGR and length; only the shown set visible;
* ``sora <ratio>`` — each set's optional SORA ground-risk footprints (GeoJSON polygons with
  ``route``, ``igrc``, ``density``), with a hover; only the shown set's, and only when ticked.

This module knows nothing of Snakemake; :func:`uastpr.stages.map.map_scenario` reads the
files and calls :func:`scenario_map` and :func:`write_map`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import numpy as np

#: Cell side (m) of the rasters drawn on the map: 25 m keeps a 8 × 9 km scenario near 1 MB a raster.
MAP_CELL_M = 25.0
#: Lower end (per year) of the IR colour scale; smaller IR is drawn in its lowest colour.
IR_LOW = 1e-9
#: Names of the fixed layers (renderers) of the map; the others are :func:`contour_layer`,
#: :func:`route_layer` and :func:`footprint_layer`, and the optional :data:`CONTEXT_LAYERS`.
LAYER_NAMES = ("ir", "population", "hub")
#: The optional layers: Blom's service disc and the context drawn from the shipped data.
CONTEXT_LAYERS = ("service area", "areas", "water")
#: The placeholders of a basemap URL, filled by the page with each tile's bounds (m in the grid's CRS).
BASEMAP_PLACEHOLDERS = ("{XMIN}", "{YMIN}", "{XMAX}", "{YMAX}")
#: The characters a basemap URL may hold (the schema's ``map.basemap_url`` pattern, tested): an
#: http(s) URL with no quote, space, backslash or angle bracket.
BASEMAP_URL_PATTERN = r"https?://[A-Za-z0-9._~:/?#@!$&()*+,;=%{}\[\]-]+"
#: Names of the widgets beside the map (and one :func:`route_table` per route set).
WIDGET_NAMES = ("route selector", "footprint toggle", "cursor")
#: Columns of the route table beside the map (from :data:`ROUTE_FIELDS`).
TABLE_FIELDS = ("route_id", "flights_per_year", "cgrfh", "cgrfh_ci95_lo", "cgrfh_ci95_hi", "annual_cgr_share",
                "length_m")
#: Route properties shown in the hover (and kept in the page's data), from routes.geojson.
ROUTE_FIELDS = ("route_id", "ratio", "dest_id", "flights_per_year", "ua_type", "length_m", "cgrf", "cgrf_ci95_lo",
                "cgrf_ci95_hi", "cgrfh", "cgrfh_ci95_lo", "cgrfh_ci95_hi", "annual_cgr_share")
#: Footprint properties shown in the hover.
FOOTPRINT_FIELDS = ("route", "igrc", "density")
_CONTOUR_STYLE = {1e-6: ("#1f3a93", "dashed"), 1e-5: ("#000000", "solid"), 1e-4: ("#d4007a", "solid")}


def route_layer(ratio: str) -> str:
    """The name of the routes layer of ``ratio`` ("1:4"); its data source is ``"<name> data"``."""
    return f"routes {ratio}"


def contour_layer(level: float) -> str:
    """The name of the IR contour layer of ``level`` (per year): ``"ir_contour 1e-06"``."""
    return f"ir_contour {float(level):.0e}"


def route_table(ratio: str) -> str:
    """The name of the route table of ``ratio`` beside the map."""
    return f"table {ratio}"


def footprint_layer(ratio: str) -> str:
    """The name of the SORA footprint layer of ``ratio``; its data source is ``"<name> data"``."""
    return f"sora {ratio}"


def block_reduce(array: np.ndarray, factor: int, how: str) -> np.ndarray:
    """``array`` (rows, cols) in ``factor`` × ``factor`` blocks: ``"mean"`` or ``"sum"`` of each block.

    Edge blocks that run past the array are the mean or sum of the cells they hold.
    """
    if factor < 1:
        raise ValueError(f"factor must be >= 1, got {factor}")
    a = np.asarray(array, dtype=float)
    if factor == 1:
        return a.copy()
    r, c = a.shape
    pr, pc = -r % factor, -c % factor
    a = np.pad(a, ((0, pr), (0, pc)), constant_values=np.nan)
    blocks = a.reshape(a.shape[0] // factor, factor, a.shape[1] // factor, factor)
    n = np.sum(np.isfinite(blocks), axis=(1, 3))
    s = np.nansum(blocks, axis=(1, 3))
    if how == "sum":
        return s
    if how == "mean":
        return s / np.maximum(n, 1)
    raise ValueError(f"how must be 'mean' or 'sum', got {how!r}")


def _factor(grid, cell_m: float) -> int:
    return max(1, int(round(cell_m / grid.cell)))


def _rings(geom, tol_m: float):
    """Outline rings (x, y arrays) of a Polygon / MultiPolygon, simplified by ``tol_m``; none for
    a missing or empty geometry (a contour level no cell reaches, stored as an empty geometry)."""
    if geom is None or geom.is_empty:
        return []
    g = geom.simplify(tol_m, preserve_topology=True) if tol_m > 0 else geom
    polys = getattr(g, "geoms", [g])
    out = []
    for p in polys:
        for ring in (p.exterior, *p.interiors):
            xy = np.asarray(ring.coords)[:, :2]
            out.append((np.round(xy[:, 0], 1).tolist(), np.round(xy[:, 1], 1).tolist()))
    return out


def _to_grid(crs):
    from pyproj import Transformer

    return Transformer.from_crs("EPSG:4326", crs, always_xy=True)


def route_columns(fc: Mapping, crs) -> dict[str, list]:
    """The routes of a feature collection (routes.geojson, EPSG:4326) as columns for the map:
    ``xs``, ``ys`` (each route's vertices in ``crs``, m) and the :data:`ROUTE_FIELDS`."""
    tr = _to_grid(crs)
    cols: dict[str, list] = {"xs": [], "ys": [], **{k: [] for k in ROUTE_FIELDS}}
    for i, f in enumerate(fc["features"]):
        geom = f.get("geometry") or {}
        if geom.get("type") != "LineString":
            raise ValueError(f"routes: feature {i} is a {geom.get('type')}, expected a LineString")
        missing = [k for k in ROUTE_FIELDS if k not in f["properties"]]
        if missing:
            raise ValueError(f"routes: feature {i} lacks properties {missing} (needs {list(ROUTE_FIELDS)})")
        lon, lat = np.asarray(geom["coordinates"], dtype=float)[:, :2].T
        x, y = tr.transform(lon, lat)
        cols["xs"].append(np.round(x, 1).tolist())
        cols["ys"].append(np.round(y, 1).tolist())
        for k in ROUTE_FIELDS:
            cols[k].append(f["properties"][k])
    return cols


#: Tolerance (m) of the outlines drawn: a pixel is about 10 m at the full view, and the SORA
#: footprints' round caps (32 segments a quarter) and the contours' cell steps would otherwise
#: make most of the page's data.
OUTLINE_TOL_M = 2.5


def footprint_columns(fc: Mapping, crs, tol_m: float = OUTLINE_TOL_M) -> dict[str, list]:
    """SORA footprints (GeoJSON Polygons / MultiPolygons, EPSG:4326) as Bokeh multi-polygon
    columns ``xs``, ``ys`` (feature → polygon → ring → vertices, in ``crs``, each ring
    simplified by ``tol_m``) and :data:`FOOTPRINT_FIELDS`."""
    import shapely
    from shapely.geometry import shape

    tr = _to_grid(crs)
    cols: dict[str, list] = {"xs": [], "ys": [], **{k: [] for k in FOOTPRINT_FIELDS}}
    for i, f in enumerate(fc["features"]):
        geom = shape(f["geometry"])
        if geom.geom_type not in ("Polygon", "MultiPolygon"):
            raise ValueError(f"footprints: feature {i} is a {geom.geom_type}, expected a Polygon or MultiPolygon")
        missing = [k for k in FOOTPRINT_FIELDS if k not in f["properties"]]
        if missing:
            raise ValueError(f"footprints: feature {i} lacks properties {missing} (needs {list(FOOTPRINT_FIELDS)})")
        fx, fy = [], []
        for p in getattr(geom, "geoms", [geom]):
            px, py = [], []
            for ring in (p.exterior, *p.interiors):
                lon, lat = np.asarray(ring.coords)[:, :2].T
                x, y = tr.transform(lon, lat)
                if tol_m > 0 and len(x) > 4:
                    x, y = np.asarray(shapely.simplify(shapely.LinearRing(np.column_stack([x, y])), tol_m).coords).T
                px.append(np.round(x, 1).tolist())
                py.append(np.round(y, 1).tolist())
            fx.append(px)
            fy.append(py)
        cols["xs"].append(fx)
        cols["ys"].append(fy)
        for k in FOOTPRINT_FIELDS:
            cols[k].append(f["properties"][k])
    return cols


#: Degree of the polynomial of :func:`lonlat_fit`.
LONLAT_DEGREE = 3


def _monomials(u: np.ndarray, v: np.ndarray, degree: int) -> np.ndarray:
    """Columns u^i v^j, i + j <= degree, in the order (i, j) of :func:`lonlat_fit`'s terms."""
    return np.column_stack([u ** i * v ** j for i in range(degree + 1) for j in range(degree + 1 - i)])


def lonlat_fit(crs, bounds, degree: int = LONLAT_DEGREE, n: int = 25) -> dict:
    """Longitude and latitude (degrees) over ``bounds`` (x0, y0, x1, y1, m in ``crs``) as
    polynomials of degree ``degree`` in u = (x − xc) / s, v = (y − yc) / s (least squares on an
    ``n`` × ``n`` grid of pyproj's transform): the cursor read-out of the page evaluates them.
    Returns ``xc``, ``yc``, ``s``, ``degree``, ``terms`` ([i, j] per coefficient), ``lon``,
    ``lat`` (coefficients) and ``max_error_deg`` (largest error on a grid 4× finer)."""
    from ..physics.grid import lonlat_transformer

    x0, y0, x1, y1 = (float(b) for b in bounds)
    xc, yc, sc = (x0 + x1) / 2, (y0 + y1) / 2, max(x1 - x0, y1 - y0) / 2
    tr = lonlat_transformer(crs)
    gx, gy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    lon, lat = tr.transform(gx.ravel(), gy.ravel())
    m = _monomials((gx.ravel() - xc) / sc, (gy.ravel() - yc) / sc, degree)
    c_lon = np.linalg.lstsq(m, lon, rcond=None)[0]
    c_lat = np.linalg.lstsq(m, lat, rcond=None)[0]
    fit = {"xc": xc, "yc": yc, "s": sc, "degree": degree,
           "terms": [[i, j] for i in range(degree + 1) for j in range(degree + 1 - i)],
           "lon": c_lon.tolist(), "lat": c_lat.tolist()}
    tx, ty = np.meshgrid(np.linspace(x0, x1, 4 * n), np.linspace(y0, y1, 4 * n))
    lo, la = tr.transform(tx.ravel(), ty.ravel())
    elo, ela = lonlat_eval(fit, tx.ravel(), ty.ravel())
    fit["max_error_deg"] = float(max(np.max(np.abs(elo - lo)), np.max(np.abs(ela - la))))
    return fit


def lonlat_eval(fit: Mapping, x, y) -> tuple[np.ndarray, np.ndarray]:
    """Longitude, latitude (degrees) of :func:`lonlat_fit` at ``x``, ``y`` (m)."""
    u = (np.asarray(x, dtype=float) - fit["xc"]) / fit["s"]
    v = (np.asarray(y, dtype=float) - fit["yc"]) / fit["s"]
    m = _monomials(np.atleast_1d(u), np.atleast_1d(v), fit["degree"])
    return m @ np.asarray(fit["lon"]), m @ np.asarray(fit["lat"])


#: The page's cursor read-out: evaluates the lon/lat polynomial of :func:`lonlat_fit` (``fit``).
_CURSOR_JS = """
const u = (cb_obj.x - fit.xc) / fit.s, v = (cb_obj.y - fit.yc) / fit.s;
let lon = 0, lat = 0;
for (let k = 0; k < fit.terms.length; k++) {
  const t = Math.pow(u, fit.terms[k][0]) * Math.pow(v, fit.terms[k][1]);
  lon += fit.lon[k] * t; lat += fit.lat[k] * t;
}
const f = (a) => Math.round(a).toLocaleString('en-US');
div.text = `x ${f(cb_obj.x)} m, y ${f(cb_obj.y)} m (${crs}) · ` +
           `${Math.abs(lat).toFixed(6)}° ${lat >= 0 ? 'N' : 'S'}, ${Math.abs(lon).toFixed(6)}° ${lon >= 0 ? 'E' : 'W'}`;
"""

#: The selector and the footprint checkbox (and the page when it loads): show one route set,
#: its table and, if ticked, its footprints; hide the others.
_SELECT_JS = """
const v = sel.value, on = tog.active.includes(0);
for (const [k, r] of Object.entries(routes)) r.visible = (k === v);
for (const [k, t] of Object.entries(tables)) t.visible = (k === v);
for (const [k, r] of Object.entries(fps)) r.visible = on && (k === v);
"""


def scenario_map(ir, ir_grid, contours, population, pop_grid, routes: Mapping[str, Mapping],
                 hub_xy: Sequence[float] | Sequence[Sequence[float]], *, label: str,
                 footprints: Mapping[str, Mapping] | None = None, cell_m: float = MAP_CELL_M,
                 service_radius_m: float | None = None, context: Mapping | None = None,
                 default_routes: str | None = None, basemap: Mapping | None = None):
    """The Bokeh layout of the scenario map (see the module doc for the layers and widgets).

    ``ir`` (rows, cols) annual IR per year on ``ir_grid``; ``contours``: GeoDataFrame of the
    IR contours (``level``, polygons in the grid CRS); ``population`` persons per cell on
    ``pop_grid``; ``routes``: route set ("1:4", "operator") → routes.geojson feature
    collection; ``hub_xy`` one (x, y) or several, m in the grid CRS; ``footprints``: route set
    → SORA footprint feature collection, or None; ``service_radius_m``: Blom's service disc
    around the first hub; ``context``: ``areas`` and/or ``water`` (GeoDataFrames of polygons
    in the grid CRS); ``default_routes``: the set shown first (default: ``operator`` if
    present, else the first); ``basemap``: ``url`` (a tile URL with :data:`BASEMAP_PLACEHOLDERS`)
    and ``attribution`` (plain text), or None for none.
    """
    from bokeh.layouts import column, row
    from bokeh.models import (
        BoxZoomTool,
        CheckboxGroup,
        ColorBar,
        ColumnDataSource,
        CustomJS,
        DataTable,
        Div,
        HoverTool,
        Legend,
        LegendItem,
        LinearColorMapper,
        LogColorMapper,
        NumberFormatter,
        PanTool,
        ResetTool,
        SaveTool,
        ScientificFormatter,
        Select,
        TableColumn,
        WheelZoomTool,
    )
    from bokeh.palettes import Greys256, Plasma256, YlOrRd9
    from bokeh.plotting import figure

    from ..physics.grid import crs_label

    crs = ir_grid.crs
    if pop_grid.crs != crs:
        raise ValueError(f"population raster is in {pop_grid.crs}, the IR raster in {crs}: expected one grid CRS")
    hubs = np.atleast_2d(np.asarray(hub_xy, dtype=float))
    if hubs.shape[1] != 2:
        raise ValueError(f"hub_xy must be (x, y) or a list of them (m), got {hub_xy!r}")
    if default_routes is None and routes:
        default_routes = "operator" if "operator" in routes else next(iter(routes))
    if routes and default_routes not in routes:
        raise ValueError(f"default_routes {default_routes!r} is not one of the route sets {list(routes)}")
    x0, y0, x1, y1 = ir_grid.bounds
    # data ranges fitted to the IR raster, so that match_aspect can widen one of them: one scale
    # on both axes, whatever the window's shape
    p = figure(title=f"{label}: IR, population, routes", match_aspect=True, aspect_scale=1.0,
               sizing_mode="stretch_both", min_width=400, min_height=400,
               x_axis_label=f"x (m, {crs_label(crs)})", y_axis_label=f"y (m, {crs_label(crs)})",
               tools=[PanTool(), WheelZoomTool(), BoxZoomTool(match_aspect=True), ResetTool(), SaveTool()],
               output_backend="canvas", name="plot")
    p.x_range.range_padding = p.y_range.range_padding = 0.0
    p.xaxis.formatter.use_scientific = False
    p.yaxis.formatter.use_scientific = False
    items = []
    tiles = basemap_source(basemap["url"], basemap.get("attribution", "")) if basemap and basemap.get("url") else None
    if tiles is not None:
        p.add_tile(tiles, name="basemap")

    # context: water, then census-area outlines, under everything else
    water = (context or {}).get("water")
    if water is not None and len(water):
        rings = [r for g in water.geometry for r in _polygons(g, 2.0)]
        wsrc = ColumnDataSource({"xs": [r[0] for r in rings], "ys": [r[1] for r in rings]}, name="water data")
        r_w = p.multi_polygons("xs", "ys", source=wsrc, fill_color="#9ecae1", fill_alpha=0.8, line_color=None,
                               name="water")
        items.append(LegendItem(label="water (land cover)", renderers=[r_w]))
    areas = (context or {}).get("areas")
    if areas is not None and len(areas):
        rings = [r for g in areas.geometry for r in _rings(g, 2.0)]
        asrc = ColumnDataSource({"xs": [r[0] for r in rings], "ys": [r[1] for r in rings]}, name="areas data")
        r_a = p.multi_line("xs", "ys", source=asrc, line_color="#7f7f7f", line_width=0.8, line_alpha=0.7,
                           name="areas")
        items.append(LegendItem(label=f"census areas ({len(areas)})", renderers=[r_a]))

    # population (persons per km², block sums), under the IR
    f = _factor(pop_grid, cell_m)
    dens = block_reduce(population, f, "sum") / (pop_grid.cell * f) ** 2 * 1e6
    dens[dens <= 0] = np.nan
    pop_max = float(np.nanmax(dens)) if np.isfinite(dens).any() else 1.0
    pop_mapper = LinearColorMapper(palette=Greys256[::-1][40:], low=0.0, high=pop_max, nan_color=(0, 0, 0, 0))
    r_pop = p.image(image=[np.flipud(dens).astype(np.float32)], x=pop_grid.xmin, y=pop_grid.ymin,
                    dw=pop_grid.xmax - pop_grid.xmin, dh=pop_grid.ymax - pop_grid.ymin, color_mapper=pop_mapper,
                    name="population", visible=False)
    items.append(LegendItem(label=f"residents/km² ({f * pop_grid.cell:g} m)", renderers=[r_pop]))

    # IR (block mean), log scale, zero transparent
    f = _factor(ir_grid, cell_m)
    irc = block_reduce(ir, f, "mean")
    irc[irc <= 0] = np.nan
    ir_max = float(np.nanmax(irc)) if np.isfinite(irc).any() else 10 * IR_LOW
    ir_mapper = LogColorMapper(palette=YlOrRd9[::-1], low=IR_LOW, high=max(ir_max, 10 * IR_LOW),
                               nan_color=(0, 0, 0, 0))
    r_ir = p.image(image=[np.flipud(irc).astype(np.float32)], x=ir_grid.xmin, y=ir_grid.ymin,
                   dw=ir_grid.xmax - ir_grid.xmin, dh=ir_grid.ymax - ir_grid.ymin, color_mapper=ir_mapper,
                   global_alpha=0.75, name="ir")
    items.append(LegendItem(label=f"annual IR (Blom, {f * ir_grid.cell:g} m)", renderers=[r_ir]))
    p.x_range.renderers = [r_ir]
    p.y_range.renderers = [r_ir]

    # IR contours: one layer per level (its own legend entry and style)
    for level, geom in zip(contours["level"], contours.geometry):
        color, dash = _CONTOUR_STYLE.get(float(level), ("#555555", "dotted"))
        rings = _rings(geom, OUTLINE_TOL_M)
        name = contour_layer(float(level))
        csrc = ColumnDataSource({"xs": [r[0] for r in rings], "ys": [r[1] for r in rings]}, name=f"{name} data")
        r_con = p.multi_line("xs", "ys", source=csrc, line_color=color, line_dash=dash, line_width=1.6, name=name)
        items.append(LegendItem(label=f"IR = {float(level):.0e}/yr", renderers=[r_con]))

    # routes per set, one CGRfh scale; one set visible (the selector picks it)
    all_h = [float(h) for fc in routes.values() for h in (ft["properties"].get("cgrfh") for ft in fc["features"])
             if h is not None and h > 0]
    lo = min(all_h) if all_h else 1e-9
    hi = max(all_h) if all_h else 1e-6
    route_mapper = LogColorMapper(palette=Plasma256, low=lo, high=hi if hi > lo else lo * 10)
    route_src = {ratio: ColumnDataSource(route_columns(fc, crs), name=f"{route_layer(ratio)} data")
                 for ratio, fc in routes.items()}
    # one renderer per set, all created visible (BokehJS does not hit-test a renderer created
    # hidden once it is shown, nor one whose data is replaced); the page hides all but the
    # shown set when it loads (:func:`write_map` runs the selector's callback then)
    route_r = {ratio: p.multi_line("xs", "ys", source=src, line_width=2.2, line_alpha=0.85,
                                   line_color={"field": "cgrfh", "transform": route_mapper},
                                   name=route_layer(ratio), hover_line_width=4.5, hover_line_color="#00c0ff")
               for ratio, src in route_src.items()}
    if route_r:
        p.add_tools(HoverTool(renderers=list(route_r.values()), line_policy="interp", tooltips=[
            ("route", "@route_id (ratio @ratio)"),
            ("flights per year", "@flights_per_year{0,0.0}"),
            ("UA type", "@ua_type"),
            ("CGRfh (per flight h)", "@cgrfh{%.3e} [@cgrfh_ci95_lo{%.3e}, @cgrfh_ci95_hi{%.3e}]"),
            ("CGRf (per flight)", "@cgrf{%.3e} [@cgrf_ci95_lo{%.3e}, @cgrf_ci95_hi{%.3e}]"),
            ("share of annual CGR", "@annual_cgr_share{0.00%}"),
            ("length", "@length_m{0,0} m"),
        ], formatters={f"@{k}": "printf" for k in ("cgrfh", "cgrfh_ci95_lo", "cgrfh_ci95_hi", "cgrf",
                                                    "cgrf_ci95_lo", "cgrf_ci95_hi")}))

    # SORA footprints (optional; off until ticked): one renderer per set, as the routes
    fp_src = {ratio: ColumnDataSource(footprint_columns(fc, crs), name=f"{footprint_layer(ratio)} data")
              for ratio, fc in (footprints or {}).items()}
    fp_r = {ratio: p.multi_polygons("xs", "ys", source=src, fill_color="#2ca02c", fill_alpha=0.18,
                                    line_color="#1b6e1b", line_width=1.0, name=footprint_layer(ratio))
            for ratio, src in fp_src.items()}
    if fp_r:
        p.add_tools(HoverTool(renderers=list(fp_r.values()), tooltips=[("footprint of", "@route"), ("iGRC", "@igrc"),
                                                                         ("density", "@density")]))

    if service_radius_m:
        t = np.linspace(0.0, 2 * np.pi, 361)
        cx, cy = hubs[0]
        ssrc = ColumnDataSource({"x": (cx + service_radius_m * np.cos(t)).round(2).tolist(),
                                 "y": (cy + service_radius_m * np.sin(t)).round(2).tolist()},
                                name="service area data")
        r_s = p.line("x", "y", source=ssrc, line_color="#1f77b4", line_dash="dotdash", line_width=1.4,
                     name="service area")
        items.append(LegendItem(label=f"service area ({service_radius_m / 1000:g} km)", renderers=[r_s]))

    hsrc = ColumnDataSource({"x": hubs[:, 0].tolist(), "y": hubs[:, 1].tolist()}, name="hub data")
    r_hub = p.scatter("x", "y", source=hsrc, marker="star", size=18, fill_color="#00e0ff", line_color="black",
                      name="hub")
    items.append(LegendItem(label="hub", renderers=[r_hub]))

    legend = Legend(items=items, click_policy="hide", location="top_left", label_text_font_size="8pt",
                    glyph_height=14, glyph_width=18, spacing=1, padding=4, background_fill_alpha=0.8,
                    name="legend")
    p.add_layout(legend)  # inside the frame, top left: the map keeps the page
    p.add_layout(ColorBar(color_mapper=ir_mapper, title="annual IR (per year)", name="ir colour bar", width=10),
                 "right")
    if route_src:
        p.add_layout(ColorBar(color_mapper=route_mapper, title="route CGRfh (per flight hour)",
                              name="cgrfh colour bar", width=10), "right")

    # cursor read-out in the CRS and in lon/lat
    fit = lonlat_fit(crs, (x0, y0, x1, y1))
    # render_as_text: the CRS's name is written as text, never read as markup
    cursor = Div(text=f"move the pointer over the map for its coordinates ({crs_label(crs)} and lon/lat)",
                 render_as_text=True, name="cursor")
    p.js_on_event("mousemove", CustomJS(args={"fit": {k: fit[k] for k in ("xc", "yc", "s", "terms", "lon", "lat")},
                                              "div": cursor, "crs": crs_label(crs)}, code=_CURSOR_JS))

    side = []
    if route_src:
        sci = ScientificFormatter(precision=3)
        tables = {}
        for ratio, src in route_src.items():  # one table per set, on its layer's data: shown with its set
            columns = [TableColumn(field="route_id", title="route", width=88),
                       TableColumn(field="flights_per_year", title="flights/yr", width=62,
                                   formatter=NumberFormatter(format="0,0")),
                       TableColumn(field="cgrfh", title="CGRfh", formatter=sci, width=70),
                       TableColumn(field="cgrfh_ci95_lo", title="95 % low", formatter=sci, width=70),
                       TableColumn(field="cgrfh_ci95_hi", title="95 % high", formatter=sci, width=70),
                       TableColumn(field="annual_cgr_share", title="CGR share", width=58,
                                   formatter=NumberFormatter(format="0.0%")),
                       TableColumn(field="length_m", title="length m", width=56,
                                   formatter=NumberFormatter(format="0,0"))]
            tables[ratio] = DataTable(source=src, columns=columns, sortable=True, index_position=None, width=480,
                                      sizing_mode="stretch_height", visible=ratio == default_routes,
                                      name=route_table(ratio))
        sel = Select(title="routes shown", options=list(routes), value=default_routes, width=200,
                     name="route selector")
        tog = CheckboxGroup(labels=["SORA footprints"], active=[], name="footprint toggle", disabled=not fp_src)
        cb = CustomJS(args={"sel": sel, "tog": tog, "routes": route_r, "fps": fp_r, "tables": tables},
                      code=_SELECT_JS, name="show route set")
        sel.js_on_change("value", cb)
        tog.js_on_change("active", cb)
        side = [row(sel, tog), *tables.values()]
    note = Div(text=("Pick the routes shown (and their SORA footprints) above the table; click a column head to "
                     "sort; click a legend entry to hide or show its layer; hover a route for its numbers. "
                     + ("The basemap's tiles come from its service; " if tiles is not None else
                        "No basemap (the page works offline): ")
                     + "the outlines are the census areas, the blue the land cover's water."), width=480, name="help")
    panel = column(*side, cursor, note, width=490, sizing_mode="stretch_height", name="panel")
    return row(p, panel, sizing_mode="stretch_both", name="map")


def basemap_url_problem(url: str) -> str | None:
    """What is wrong with a basemap URL (the check of the config's ``map.basemap_url`` and of
    :func:`basemap_source`), or None: it must be an http(s) URL of :data:`BASEMAP_URL_PATTERN`
    holding every one of :data:`BASEMAP_PLACEHOLDERS` (the tile's bounds in the map's CRS)."""
    missing = [k for k in BASEMAP_PLACEHOLDERS if k not in url]
    if re.fullmatch(BASEMAP_URL_PATTERN, url) and not missing:
        return None
    return (f"expected an http(s) URL holding the tile's bounding box in the map's CRS as "
            f"{', '.join(BASEMAP_PLACEHOLDERS)}" + (f"; it lacks {', '.join(missing)}" if missing else ""))


def basemap_source(url: str, attribution: str = ""):
    """A Bokeh tile source for ``url`` (:func:`basemap_url_problem` must find nothing);
    ``attribution`` is shown as text (Bokeh renders a source's attribution as HTML, so it is
    escaped here)."""
    import html

    from bokeh.models import BBoxTileSource

    problem = basemap_url_problem(url)
    if problem:
        raise ValueError(f"basemap URL {url!r}: {problem}")
    return BBoxTileSource(url=url, use_latlon=False, wrap_around=False, attribution=html.escape(attribution),
                          name="basemap source")


def _polygons(geom, tol_m: float):
    """Polygons of a Polygon / MultiPolygon as Bokeh multi-polygon entries (one polygon, its rings)."""
    g = geom.simplify(tol_m, preserve_topology=True) if tol_m > 0 else geom
    out = []
    for poly in getattr(g, "geoms", [g]):
        if poly.is_empty:
            continue
        rings = [np.asarray(r.coords)[:, :2] for r in (poly.exterior, *poly.interiors)]
        out.append(([[np.round(r[:, 0], 1).tolist() for r in rings]], [[np.round(r[:, 1], 1).tolist() for r in rings]]))
    return out


def write_map(layout, path, *, title: str) -> int:
    """Write ``layout`` as one self-contained HTML file (Bokeh's JavaScript inlined); returns its size in bytes."""
    from bokeh.document import Document
    from bokeh.embed import file_html
    from bokeh.resources import INLINE

    from ..io import atomic_path

    doc = Document()
    doc.add_root(layout)
    show = layout.select_one({"name": "route selector"})
    if show is not None:  # the page opens with only the shown set visible
        (cb,) = show.js_property_callbacks["change:value"]
        doc.js_on_event("document_ready", cb)
    html = file_html(doc, INLINE, title=title)
    with atomic_path(path) as tmp:
        tmp.write_text(html, encoding="utf-8")
    return len(html.encode("utf-8"))
