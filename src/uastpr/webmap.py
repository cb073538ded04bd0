"""A self-contained interactive HTML map of one scenario (Bokeh, its JavaScript inlined).

One page, no network needed to open it: Bokeh's own JavaScript is written into the file
(:data:`bokeh.resources.INLINE`, only the bundles the page uses), the data as the document's
JSON.  Bokeh rather than Leaflet because it is a Python package with its JavaScript in the
wheel (Leaflet would have to be vendored into the repository), it draws rasters as images
with log colour maps, and its legend toggles each layer without a widget bundle.  Web
Mercator tiles need the network, so there is no basemap: everything is drawn in the grid's
CRS (metres, the axes say which), where the rasters need no reprojection.

Layers (each a renderer with a ``name``, :data:`LAYER_NAMES` and :func:`route_layer` /
:func:`footprint_layer`; a click on its legend entry hides or shows it):

* ``ir`` — the annual IR raster (Blom 2021), block-averaged to :data:`MAP_CELL_M` m cells
  (the 5 m grid's IR is a per-cell rate; the block mean is the IR of the coarser cell),
  log colour scale from :data:`IR_LOW` to the grid maximum, zero cells transparent;
* ``ir_contour <level>`` — the IR contours of ``ir_contours.gpkg`` (1e-6, 1e-5, 1e-4 per
  year), one layer per level, outlines at full resolution simplified by a quarter of a cell;
* ``population`` — residents per km², block sums of the population raster (hidden at first);
* ``hub`` — the hub(s);
* ``routes <ratio>`` — the He 2022 routes of each risk-weight ratio (``routes.geojson``),
  coloured by CGRfh on one log scale for all ratios, with a hover of each route's flights per
  year, UA type, CGRfh with its 95 % interval, CGRf, share of the annual CGR and length;
* ``sora <ratio>`` — optional SORA ground-risk footprints (GeoJSON polygons with ``route``,
  ``igrc``, ``density``), with a hover.

This module knows nothing of Snakemake; :func:`uastpr.stages.map.map_scenario` reads the
files and calls :func:`scenario_map` and :func:`write_map`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

#: Cell side (m) of the rasters drawn on the map: 25 m keeps a 8 × 9 km scenario near 1 MB a raster.
MAP_CELL_M = 25.0
#: Lower end (per year) of the IR colour scale; smaller IR is drawn in its lowest colour.
IR_LOW = 1e-9
#: Names of the fixed layers (renderers) of the map; the others are :func:`contour_layer`,
#: :func:`route_layer` and :func:`footprint_layer`.
LAYER_NAMES = ("ir", "population", "hub")
#: Route properties shown in the hover (and kept in the page's data), from routes.geojson.
ROUTE_FIELDS = ("route_id", "ratio", "dest_id", "flights_per_year", "ua_type", "length_m", "cgrf", "cgrf_ci95_lo",
                "cgrf_ci95_hi", "cgrfh", "cgrfh_ci95_lo", "cgrfh_ci95_hi", "annual_cgr_share")
#: Footprint properties shown in the hover.
FOOTPRINT_FIELDS = ("route", "igrc", "density")
_CONTOUR_STYLE = {1e-6: ("#1f3a93", "dashed"), 1e-5: ("#000000", "solid"), 1e-4: ("#d4007a", "solid")}


def route_layer(ratio: str) -> str:
    """The name of the routes layer of ``ratio`` ("1:4")."""
    return f"routes {ratio}"


def contour_layer(level: float) -> str:
    """The name of the IR contour layer of ``level`` (per year): ``"ir_contour 1e-06"``."""
    return f"ir_contour {float(level):.0e}"


def footprint_layer(ratio: str) -> str:
    """The name of the SORA footprint layer of ``ratio``."""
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
    """Outline rings (x, y arrays) of a Polygon / MultiPolygon, simplified by ``tol_m``."""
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


def footprint_columns(fc: Mapping, crs) -> dict[str, list]:
    """SORA footprints (GeoJSON Polygons / MultiPolygons, EPSG:4326) as Bokeh multi-polygon
    columns ``xs``, ``ys`` (feature → polygon → ring → vertices, in ``crs``) and :data:`FOOTPRINT_FIELDS`."""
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
                px.append(np.round(x, 1).tolist())
                py.append(np.round(y, 1).tolist())
            fx.append(px)
            fy.append(py)
        cols["xs"].append(fx)
        cols["ys"].append(fy)
        for k in FOOTPRINT_FIELDS:
            cols[k].append(f["properties"][k])
    return cols


def scenario_map(ir, ir_grid, contours, population, pop_grid, routes: Mapping[str, Mapping],
                 hub_xy: Sequence[float] | Sequence[Sequence[float]], *, label: str,
                 footprints: Mapping[str, Mapping] | None = None, cell_m: float = MAP_CELL_M):
    """The Bokeh layout of the scenario map (see the module doc for the layers).

    ``ir`` (rows, cols) annual IR per year on ``ir_grid``; ``contours``: GeoDataFrame of the
    IR contours (``level``, polygons in the grid CRS); ``population`` persons per cell on
    ``pop_grid``; ``routes``: ratio ("1:4") → routes.geojson feature collection; ``hub_xy``
    one (x, y) or several, m in the grid CRS; ``footprints``: ratio → SORA footprint
    feature collection, or None.
    """
    from bokeh.layouts import column
    from bokeh.models import (
        BoxZoomTool,
        ColorBar,
        ColumnDataSource,
        Div,
        HoverTool,
        Legend,
        LegendItem,
        LinearColorMapper,
        LogColorMapper,
        PanTool,
        ResetTool,
        SaveTool,
        WheelZoomTool,
    )
    from bokeh.palettes import Greys256, Plasma256, YlOrRd9
    from bokeh.plotting import figure

    from .grid import crs_label

    crs = ir_grid.crs
    if pop_grid.crs != crs:
        raise ValueError(f"population raster is in {pop_grid.crs}, the IR raster in {crs}: expected one grid CRS")
    hubs = np.atleast_2d(np.asarray(hub_xy, dtype=float))
    if hubs.shape[1] != 2:
        raise ValueError(f"hub_xy must be (x, y) or a list of them (m), got {hub_xy!r}")
    x0, y0, x1, y1 = ir_grid.bounds
    p = figure(title=f"{label}: IR, population, He routes",
               x_range=(x0, x1), y_range=(y0, y1), match_aspect=True, width=900, height=860,
               x_axis_label=f"x (m, {crs_label(crs)})", y_axis_label=f"y (m, {crs_label(crs)})",
               tools=[PanTool(), WheelZoomTool(), BoxZoomTool(match_aspect=True), ResetTool(), SaveTool()],
               output_backend="canvas")
    p.xaxis.formatter.use_scientific = False
    p.yaxis.formatter.use_scientific = False
    items = []

    # population (persons per km², block sums), under the IR
    f = _factor(pop_grid, cell_m)
    dens = block_reduce(population, f, "sum") / (pop_grid.cell * f) ** 2 * 1e6
    dens[dens <= 0] = np.nan
    pop_max = float(np.nanmax(dens)) if np.isfinite(dens).any() else 1.0
    pop_mapper = LinearColorMapper(palette=Greys256[::-1][40:], low=0.0, high=pop_max, nan_color=(0, 0, 0, 0))
    r_pop = p.image(image=[np.flipud(dens).astype(np.float32)], x=pop_grid.xmin, y=pop_grid.ymin,
                    dw=pop_grid.xmax - pop_grid.xmin, dh=pop_grid.ymax - pop_grid.ymin, color_mapper=pop_mapper,
                    name="population", visible=False)
    items.append(LegendItem(label=f"population (residents/km², {f * pop_grid.cell:g} m cells)", renderers=[r_pop]))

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
    items.append(LegendItem(label=f"annual IR (Blom 2021, {f * ir_grid.cell:g} m cells)", renderers=[r_ir]))

    # IR contours: one layer per level (its own legend entry and style)
    for level, geom in zip(contours["level"], contours.geometry):
        color, dash = _CONTOUR_STYLE.get(float(level), ("#555555", "dotted"))
        rings = _rings(geom, ir_grid.cell / 4)
        name = contour_layer(float(level))
        csrc = ColumnDataSource({"xs": [r[0] for r in rings], "ys": [r[1] for r in rings]}, name=f"{name} data")
        r_con = p.multi_line("xs", "ys", source=csrc, line_color=color, line_dash=dash, line_width=1.6, name=name)
        items.append(LegendItem(label=f"IR = {float(level):.0e} per year", renderers=[r_con]))

    # routes per ratio, one CGRfh scale
    all_h = [float(h) for fc in routes.values() for h in (ft["properties"].get("cgrfh") for ft in fc["features"])
             if h is not None and h > 0]
    lo = min(all_h) if all_h else 1e-9
    hi = max(all_h) if all_h else 1e-6
    route_mapper = LogColorMapper(palette=Plasma256, low=lo, high=hi if hi > lo else lo * 10)
    route_renderers = []
    for ratio, fc in routes.items():
        src = ColumnDataSource(route_columns(fc, crs), name=f"{route_layer(ratio)} data")
        r = p.multi_line("xs", "ys", source=src, line_width=2.2, line_alpha=0.85,
                         line_color={"field": "cgrfh", "transform": route_mapper}, name=route_layer(ratio),
                         hover_line_width=4.5, hover_line_color="#00c0ff")
        route_renderers.append(r)
        items.append(LegendItem(label=f"He routes, ratio {ratio} ({len(fc['features'])})", renderers=[r]))
    if route_renderers:
        p.add_tools(HoverTool(renderers=route_renderers, line_policy="interp", tooltips=[
            ("route", "@route_id (ratio @ratio)"),
            ("flights per year", "@flights_per_year{0,0.0}"),
            ("UA type", "@ua_type"),
            ("CGRfh (per flight h)", "@cgrfh{%.3e} [@cgrfh_ci95_lo{%.3e}, @cgrfh_ci95_hi{%.3e}]"),
            ("CGRf (per flight)", "@cgrf{%.3e} [@cgrf_ci95_lo{%.3e}, @cgrf_ci95_hi{%.3e}]"),
            ("share of annual CGR", "@annual_cgr_share{0.00%}"),
            ("length", "@length_m{0,0} m"),
        ], formatters={f"@{k}": "printf" for k in ("cgrfh", "cgrfh_ci95_lo", "cgrfh_ci95_hi", "cgrf",
                                                    "cgrf_ci95_lo", "cgrf_ci95_hi")}))

    # SORA footprints (optional)
    fp_renderers = []
    for ratio, fc in (footprints or {}).items():
        src = ColumnDataSource(footprint_columns(fc, crs), name=f"{footprint_layer(ratio)} data")
        r = p.multi_polygons("xs", "ys", source=src, fill_color="#2ca02c", fill_alpha=0.18, line_color="#1b6e1b",
                             line_width=1.0, name=footprint_layer(ratio))
        fp_renderers.append(r)
        items.append(LegendItem(label=f"SORA footprints, ratio {ratio} ({len(fc['features'])})", renderers=[r]))
    if fp_renderers:
        p.add_tools(HoverTool(renderers=fp_renderers, tooltips=[("footprint of", "@route"), ("iGRC", "@igrc"),
                                                                  ("density", "@density")]))

    hsrc = ColumnDataSource({"x": hubs[:, 0].tolist(), "y": hubs[:, 1].tolist()}, name="hub data")
    r_hub = p.scatter("x", "y", source=hsrc, marker="star", size=18, fill_color="#00e0ff", line_color="black",
                      name="hub")
    items.append(LegendItem(label="hub", renderers=[r_hub]))

    legend = Legend(items=items, click_policy="hide", location="top_left", label_text_font_size="9pt",
                    name="legend")
    p.add_layout(legend, "below")
    p.add_layout(ColorBar(color_mapper=ir_mapper, title="annual IR (per year)", name="ir colour bar", width=12),
                 "right")
    if route_renderers:
        p.add_layout(ColorBar(color_mapper=route_mapper, title="route CGRfh (per flight hour)",
                              name="cgrfh colour bar", width=12), "right")
    note = Div(text=("Click a legend entry to hide or show its layer; hover a route for its numbers. "
                     "No basemap (the page works offline); coordinates in metres of the analysis CRS."),
               name="help")
    return column(p, note, name="map")


def write_map(layout, path, *, title: str) -> int:
    """Write ``layout`` as one self-contained HTML file (Bokeh's JavaScript inlined); returns its size in bytes."""
    from bokeh.embed import file_html
    from bokeh.resources import INLINE

    from .io import atomic_path

    html = file_html(layout, INLINE, title=title)
    with atomic_path(path) as tmp:
        tmp.write_text(html, encoding="utf-8")
    return len(html.encode("utf-8"))
