"""The scenario map (uastpr.outputs.webmap, uastpr.stages.map.map_scenario): layers, offline page, hover data."""

from __future__ import annotations

import json
import re

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
from shapely.geometry import LineString, Point

from uastpr.io import write_raster
from uastpr.outputs import routes_io, webmap
from uastpr.physics.grid import Grid, lonlat_transformer
from uastpr.stages.map import map_scenario

HUB = (84500.0, 446500.0)
GRID = Grid(83500.0, 445500.0, 85500.0, 447500.0, 5.0, "EPSG:28992")
RATIOS = ("1:1", "1:0")


def _ir_and_population():
    y, x = np.mgrid[0:GRID.nrows, 0:GRID.ncols]
    cx = (x + 0.5) * GRID.cell + GRID.xmin - HUB[0]
    cy = GRID.ymax - (y + 0.5) * GRID.cell - HUB[1]
    ir = 1e-3 * np.exp(-np.hypot(cx, cy) / 120.0)
    ir[:, :20] = 0.0                                           # a strip with no IR (drawn transparent)
    pop = np.where(np.hypot(cx + 300, cy) < 400, 2.0, 0.1)     # persons per 5 m cell
    return ir, pop


def _contours():
    levels = [1e-6, 1e-5, 1e-4]
    # the disc where 1e-3 exp(-r/120) >= level, with a hole in the 1e-6 one
    radii = [120.0 * np.log(1e-3 / v) for v in levels]
    geoms = [Point(HUB).buffer(r) for r in radii]
    geoms[0] = geoms[0].difference(Point(HUB[0] + 200, HUB[1]).buffer(30))
    return gpd.GeoDataFrame({"level": levels, "area_km2": [g.area / 1e6 for g in geoms]}, geometry=geoms,
                            crs=GRID.crs)


def _routes(ratio: str, seed: int) -> dict:
    r = np.random.default_rng(seed)
    n = 4
    lines, ids = [], np.arange(n) * 3 + 1
    for k in range(n):
        a = 2 * np.pi * k / n + 0.3
        end = (HUB[0] + 700 * np.cos(a), HUB[1] + 700 * np.sin(a))
        mid = (HUB[0] + 350 * np.cos(a + 0.2), HUB[1] + 350 * np.sin(a + 0.2))
        lines.append(LineString([HUB, mid, end]))
    paths = gpd.GeoDataFrame({"dest_id": ids, "ratio": ratio, "length_m": [g.length for g in lines]},
                             geometry=lines, crs=GRID.crs)
    cgrf = r.uniform(1e-9, 1e-7, n)
    risk = pd.DataFrame({"flight_id": ids, "weight": r.uniform(10, 500, n), "duration_s": r.uniform(200, 400, n),
                         "cgrf": cgrf, "cgrf_var": (0.1 * cgrf) ** 2, "n_runs": 1000})
    return routes_io.routes_feature_collection(routes_io.route_table(paths, risk, ratio, ua_type="small"))


def _footprints(ratio: str) -> dict:
    tr = lonlat_transformer(GRID.crs)
    ring = [(HUB[0] - 100, HUB[1] - 50), (HUB[0] + 100, HUB[1] - 50), (HUB[0] + 100, HUB[1] + 50),
            (HUB[0] - 100, HUB[1] + 50)]
    hole = [(HUB[0] - 20, HUB[1] - 10), (HUB[0] + 20, HUB[1] - 10), (HUB[0], HUB[1] + 10)]

    def ll(pts):
        lon, lat = tr.transform(*np.array(pts).T)
        return [[float(a), float(b)] for a, b in zip(lon, lat)] + [[float(lon[0]), float(lat[0])]]

    feats = [{"type": "Feature", "properties": {"route": f"r{ratio}_d1", "igrc": 5, "density": 1800.0},
              "geometry": {"type": "Polygon", "coordinates": [ll(ring), ll(hole)]}},
             {"type": "Feature", "properties": {"route": f"r{ratio}_d4", "igrc": 3, "density": 120.0},
              "geometry": {"type": "MultiPolygon", "coordinates": [[ll([(x + 300, y) for x, y in ring])],
                                                                   [ll([(x - 300, y) for x, y in ring])]]}}]
    return {"type": "FeatureCollection", "features": feats}


@pytest.fixture(scope="module")
def scenario():
    ir, pop = _ir_and_population()
    routes = {r: _routes(r, k) for k, r in enumerate(RATIOS)}
    return ir, pop, _contours(), routes


def _docs_json(html: str) -> dict:
    blocks = re.findall(r'<script type="application/json" id="[^"]+">\s*(.*?)\s*</script>', html, re.S)
    assert len(blocks) == 1
    return json.loads(blocks[0])


def _models_named(obj, name: str, out=None) -> list[dict]:
    out = [] if out is None else out
    if isinstance(obj, dict):
        if obj.get("attributes", {}).get("name") == name:
            out.append(obj)
        for v in obj.values():
            _models_named(v, name, out)
    elif isinstance(obj, list):
        for v in obj:
            _models_named(v, name, out)
    return out


def _source_data(docs: dict, name: str) -> dict:
    (src,) = _models_named(docs, name)
    data = src["attributes"]["data"]
    assert data["type"] == "map"
    return dict(data["entries"])


def _write(scenario, tmp_path, footprints=None) -> str:
    ir, pop, contours, routes = scenario
    layout = webmap.scenario_map(ir, GRID, contours, pop, GRID, routes, HUB, label="test $town$",
                                 footprints=footprints)
    path = tmp_path / "map.html"
    size = webmap.write_map(layout, path, title="test map")
    assert path.stat().st_size == size
    return path.read_text(encoding="utf-8")


def test_block_reduce_equals_naive_blocks():
    a = np.arange(7 * 5, dtype=float).reshape(7, 5)
    mean = webmap.block_reduce(a, 3, "mean")
    total = webmap.block_reduce(a, 3, "sum")
    assert mean.shape == total.shape == (3, 2)
    for i in range(3):
        for j in range(2):
            block = a[3 * i:3 * i + 3, 3 * j:3 * j + 3]          # edge blocks hold fewer cells
            assert total[i, j] == block.sum()
            assert mean[i, j] == pytest.approx(block.mean(), rel=1e-15)
    assert np.array_equal(webmap.block_reduce(a, 1, "mean"), a)
    with pytest.raises(ValueError, match="how must be"):
        webmap.block_reduce(a, 2, "max")


def test_map_has_every_layer_by_name_and_no_external_script(scenario, tmp_path):
    html = _write(scenario, tmp_path, footprints={"1:1": _footprints("1:1")})
    docs = _docs_json(html)
    names = [*webmap.LAYER_NAMES, *(webmap.contour_layer(v) for v in (1e-6, 1e-5, 1e-4)),
             *(webmap.route_layer(r) for r in RATIOS), webmap.footprint_layer("1:1")]
    for name in names:
        (model,) = _models_named(docs, name)
        assert model["name"] == "GlyphRenderer", name
    assert not _models_named(docs, webmap.footprint_layer("1:0"))
    # the page runs the selector's callback when it loads: only the shown set stays visible
    assert '"document_ready"' in html or "document_ready" in json.dumps(docs)
    # self-contained: every script inline, no stylesheet or script fetched from anywhere
    assert not re.findall(r"<script[^>]*\bsrc=", html, re.I)
    assert not re.findall(r"<link[^>]*\bhref=", html, re.I)
    assert "Bokeh" in html and "test $town$: IR, population, routes" in html
    # the legend toggles layers, population hidden at first
    (legend,) = _models_named(docs, "legend")
    assert legend["attributes"]["click_policy"] == "hide"
    (pop,) = _models_named(docs, "population")
    assert pop["attributes"]["visible"] is False


def test_hover_data_equal_the_routes_geojson(scenario, tmp_path):
    _, _, _, routes = scenario
    docs = _docs_json(_write(scenario, tmp_path))
    to_grid = webmap._to_grid(GRID.crs)
    for ratio, fc in routes.items():
        data = _source_data(docs, f"{webmap.route_layer(ratio)} data")
        feats = fc["features"]
        for field in webmap.ROUTE_FIELDS:
            assert data[field] == [f["properties"][field] for f in feats], (ratio, field)
        for xs, ys, f in zip(data["xs"], data["ys"], feats):
            lon, lat = np.array(f["geometry"]["coordinates"]).T
            x, y = to_grid.transform(lon, lat)
            assert np.max(np.abs(np.array(xs) - x)) <= 0.05 and np.max(np.abs(np.array(ys) - y)) <= 0.05
    # the hover tool covers every route layer and shows the interval
    text = json.dumps(docs)
    assert "@cgrfh{%.3e} [@cgrfh_ci95_lo{%.3e}, @cgrfh_ci95_hi{%.3e}]" in text
    assert "@flights_per_year" in text and "@ua_type" in text and "@length_m" in text


def test_rasters_are_block_aggregates_on_25_m_cells(scenario):
    ir, pop, contours, routes = scenario
    layout = webmap.scenario_map(ir, GRID, contours, pop, GRID, routes, HUB, label="t")
    doc_ir = layout.select_one({"name": "ir"}).data_source.data["image"][0]
    doc_pop = layout.select_one({"name": "population"}).data_source.data["image"][0]
    f = int(webmap.MAP_CELL_M / GRID.cell)
    assert doc_ir.shape == (GRID.nrows // f, GRID.ncols // f) and doc_ir.dtype == np.float32
    want = np.flipud(ir.reshape(GRID.nrows // f, f, GRID.ncols // f, f).mean(axis=(1, 3)))  # north row last
    finite = np.isfinite(doc_ir)
    assert np.array_equal(finite, want > 0)                    # zero IR drawn transparent (NaN)
    assert np.allclose(doc_ir[finite], want[finite], rtol=1e-6)
    dens = np.flipud(pop.reshape(GRID.nrows // f, f, GRID.ncols // f, f).sum(axis=(1, 3))) / (f * 5.0) ** 2 * 1e6
    assert np.allclose(doc_pop, dens, rtol=1e-6)               # residents per km²
    assert float(np.nansum(doc_pop)) * (f * 5.0) ** 2 / 1e6 == pytest.approx(pop.sum(), rel=1e-6)


def test_footprint_columns_keep_holes_and_parts():
    cols = webmap.footprint_columns(_footprints("1:1"), GRID.crs)
    assert cols["route"] == ["r1:1_d1", "r1:1_d4"] and cols["igrc"] == [5, 3]
    assert [len(p) for p in cols["xs"]] == [1, 2]              # a polygon, a two-part multipolygon
    assert [len(r) for r in cols["xs"][0][0]] == [5, 4]        # exterior and its hole, closed rings
    assert cols["xs"][0][0][0][0] == pytest.approx(HUB[0] - 100, abs=0.05)
    assert cols["ys"][1][1][0][2] == pytest.approx(HUB[1] + 50, abs=0.05)


def test_bad_route_feature_names_the_property():
    fc = _routes("1:1", 0)
    del fc["features"][2]["properties"]["cgrfh"]
    with pytest.raises(ValueError, match=r"feature 2 lacks properties \['cgrfh'\]"):
        webmap.route_columns(fc, GRID.crs)
    fc["features"][1]["geometry"] = {"type": "Point", "coordinates": [4.3, 52.0]}
    with pytest.raises(ValueError, match="feature 1 is a Point, expected a LineString"):
        webmap.route_columns(fc, GRID.crs)


def test_map_scenario_from_files(scenario, tmp_path):
    ir, pop, contours, routes = scenario
    write_raster(tmp_path / "ir.tif", ir, GRID, units="1/year", description="IR")
    write_raster(tmp_path / "population.tif", pop, GRID, units="persons", description="population")
    contours.to_file(tmp_path / "ir_contours.gpkg", engine="pyogrio")
    files = []
    for k, fc in enumerate(routes.values()):
        files.append(tmp_path / f"routes_{k}.geojson")
        files[-1].write_text(routes_io.dumps(fc))
    fp = tmp_path / "fp.geojson"
    fp.write_text(json.dumps(_footprints("x")))
    inputs = {"ir": tmp_path / "ir.tif", "contours": tmp_path / "ir_contours.gpkg",
              "population": tmp_path / "population.tif", "routes": [str(f) for f in files]}
    out = tmp_path / "out" / "map.html"
    map_scenario(inputs, {"html": out}, ratios=list(RATIOS), hub_xy=list(HUB), label="files")
    docs = _docs_json(out.read_text())
    assert _models_named(docs, webmap.route_layer("1:0")) and not _models_named(docs, webmap.footprint_layer("1:1"))
    data = _source_data(docs, f"{webmap.route_layer('1:1')} data")
    assert data["cgrfh"] == [f["properties"]["cgrfh"] for f in routes["1:1"]["features"]]
    map_scenario({**inputs, "footprints": [str(fp), str(fp)]}, {"html": out}, ratios=list(RATIOS), hub_xy=list(HUB),
                 label="files")
    docs = _docs_json(out.read_text())
    assert _source_data(docs, f"{webmap.footprint_layer('1:0')} data")["density"] == [1800.0, 120.0]
    with pytest.raises(ValueError, match=r"1 routes files for 2 ratios \['1:1', '1:0'\]"):
        map_scenario({**inputs, "routes": [str(files[0])]}, {"html": out}, ratios=list(RATIOS), hub_xy=list(HUB),
                     label="files")


# ------------------------------------------------------------------------------ a map a planner can read


def test_one_route_set_shown_footprints_off_and_a_sortable_table(scenario, tmp_path):
    """The first ratio's routes shown, the others hidden; footprints off; the selector lists every
    set; the table holds the shown set's routes and sorts."""
    ir, pop, contours, routes = scenario
    layout = webmap.scenario_map(ir, GRID, contours, pop, GRID, routes, HUB, label="t",
                                 footprints={"1:1": _footprints("1:1")})
    cb = layout.select_one({"name": "show route set"})
    assert "r.visible = (k === v)" in cb.code and set(cb.args["routes"]) == set(RATIOS)
    sel = layout.select_one({"name": "route selector"})
    assert sel.options == list(RATIOS) and sel.value == "1:1"
    assert layout.select_one({"name": "footprint toggle"}).active == []
    table = layout.select_one({"name": webmap.route_table("1:1")})
    assert table.sortable is True and table.visible is True
    assert layout.select_one({"name": webmap.route_table("1:0")}).visible is False
    fields = [c.field for c in table.columns]
    assert "cgrfh" in fields and set(fields) <= set(webmap.TABLE_FIELDS)
    data = table.source.data
    props = [f["properties"] for f in routes["1:1"]["features"]]
    assert list(data["route_id"]) == [q["route_id"] for q in props]
    assert list(data["cgrfh"]) == [q["cgrfh"] for q in props]
    # the operator's network, when there is one, is the set shown first
    layout = webmap.scenario_map(ir, GRID, contours, pop, GRID, {**routes, "operator": routes["1:0"]}, HUB,
                                 label="t")
    assert layout.select_one({"name": "route selector"}).value == "operator"

    with pytest.raises(ValueError, match="default_routes '2:1' is not one of the route sets"):
        webmap.scenario_map(ir, GRID, contours, pop, GRID, routes, HUB, label="t", default_routes="2:1")


def test_the_plot_fills_the_window_at_one_scale(scenario):
    """Sized to the window; the data ranges follow the IR raster (not fixed), so match_aspect can
    keep one scale on both axes; the legend inside the frame."""
    from bokeh.models import DataRange1d

    ir, pop, contours, routes = scenario
    layout = webmap.scenario_map(ir, GRID, contours, pop, GRID, routes, HUB, label="t", service_radius_m=800.0)
    p = layout.select_one({"name": "plot"})
    assert layout.sizing_mode == "stretch_both" and p.sizing_mode == "stretch_both"
    assert p.match_aspect is True and p.aspect_scale == 1.0
    assert isinstance(p.x_range, DataRange1d) and isinstance(p.y_range, DataRange1d)
    assert np.isnan(p.x_range.start) and np.isnan(p.x_range.end)  # not set: fitted in the page
    assert [r.name for r in p.x_range.renderers] == ["ir"]
    assert layout.select_one({"name": "legend"}) in p.center
    assert layout.select_one({"name": "cursor"}).render_as_text is True  # the CRS name is text, not markup
    circle = layout.select_one({"name": "service area data"}).data
    r = np.hypot(np.array(circle["x"]) - HUB[0], np.array(circle["y"]) - HUB[1])
    assert np.allclose(r, 800.0, atol=0.01)


@pytest.mark.parametrize("crs, bounds", [("EPSG:28992", (80500, 442000, 88500, 451000)),
                                         ("EPSG:32631", (580000, 5750000, 600000, 5770000))])
def test_lonlat_fit_is_the_crs_inverse_within_1e_7_degrees(crs, bounds):
    fit = webmap.lonlat_fit(crs, bounds)
    assert fit["max_error_deg"] < 1e-7
    tr = lonlat_transformer(crs)
    rng = np.random.default_rng(3)
    x = rng.uniform(bounds[0], bounds[2], 200)
    y = rng.uniform(bounds[1], bounds[3], 200)
    lon, lat = webmap.lonlat_eval(fit, x, y)
    want_lon, want_lat = tr.transform(x, y)
    assert np.max(np.abs(lon - want_lon)) < 1e-7 and np.max(np.abs(lat - want_lat)) < 1e-7
    assert webmap.lonlat_fit(crs, bounds, degree=1)["max_error_deg"] > 1e-6  # a plane would not do


def test_a_basemap_is_a_bbox_tile_layer_under_the_rest_with_its_attribution_as_text(scenario, tmp_path):
    """No basemap by default (no tile layer: the page needs no network); with a URL a tile layer
    named 'basemap' whose source fills the tile's bounds in the grid's CRS, drawn under every
    other layer, its attribution escaped (Bokeh renders it as HTML); a URL that is not http(s)
    or lacks a placeholder is refused."""
    from bokeh.models import BBoxTileSource, TileRenderer

    ir, pop, contours, routes = scenario
    plain = webmap.scenario_map(ir, GRID, contours, pop, GRID, routes, HUB, label="t")
    assert not list(plain.select({"type": TileRenderer}))
    url = ("https://example.org/wms?SERVICE=WMS&REQUEST=GetMap&CRS=EPSG:28992&BBOX={XMIN},{YMIN},{XMAX},{YMAX}"
           "&WIDTH=256&HEIGHT=256")
    hostile = '<img src=x onerror="alert(1)">Kadaster & co'
    layout = webmap.scenario_map(ir, GRID, contours, pop, GRID, routes, HUB, label="t",
                                 basemap={"url": url, "attribution": hostile})
    (tiles,) = layout.select({"type": TileRenderer})
    assert tiles.name == "basemap" and tiles.level == "image"   # drawn before the glyph layers
    src = tiles.tile_source
    assert isinstance(src, BBoxTileSource) and src.url == url and src.use_latlon is False
    assert src.attribution == "&lt;img src=x onerror=&quot;alert(1)&quot;&gt;Kadaster &amp; co"
    p = layout.select_one({"name": "plot"})
    assert p.renderers[0] is tiles
    assert "basemap's tiles come from its service" in layout.select_one({"name": "help"}).text
    html = (tmp_path / "map.html")
    webmap.write_map(layout, html, title="t")
    assert "onerror=\\\"" not in html.read_text(encoding="utf-8")
    from uastpr.schema import load_schema

    assert load_schema()["properties"]["map"]["properties"]["basemap_url"]["pattern"] == \
        f"^{webmap.BASEMAP_URL_PATTERN}$"
    for bad, msg in [("javascript:alert(1)//{XMIN}{YMIN}{XMAX}{YMAX}", "expected an http"),
                     ("https://example.org/wms?BBOX={XMIN},{YMIN},{XMAX}", "it lacks {YMAX}")]:
        with pytest.raises(ValueError, match=re.escape(msg)):
            webmap.basemap_source(bad)


def test_a_contour_level_no_cell_reaches_draws_an_empty_layer(scenario, tmp_path):
    """A small run may reach no 1e-4 cell: the contour file then holds an empty (or no) geometry
    for that level, and the map draws its layer with no outline instead of failing."""
    from shapely.geometry import Polygon

    ir, pop, contours, routes = scenario
    c = contours.copy()
    c.loc[2, "geometry"] = None
    c.loc[1, "geometry"] = Polygon()
    layout = webmap.scenario_map(ir, GRID, c, pop, GRID, routes, HUB, label="t")
    for level, n in ((1e-6, 2), (1e-5, 0), (1e-4, 0)):   # the 1e-6 disc has a hole: two rings
        data = layout.select_one({"name": webmap.contour_layer(level) + " data"}).data
        assert len(data["xs"]) == n, level


def test_map_context_areas_and_water(tmp_path):
    """Census areas clipped to the map; water the land cover's class-80 cells, exactly."""
    from uastpr.outputs.map_layers import map_context

    areas = gpd.GeoDataFrame({"n": [1, 2, 3]}, geometry=[
        Point(HUB).buffer(300), Point(HUB[0] + 5000, HUB[1]).buffer(300),  # the second outside the map
        Point(HUB[0] - 950, HUB[1]).buffer(200)], crs=GRID.crs).to_crs("EPSG:4326")
    areas.to_file(tmp_path / "areas.geojson", driver="GeoJSON", engine="pyogrio")
    lc = np.full((40, 40), 50, dtype=np.uint8)      # 50 m cells over the grid
    lc[10:14, 5:25] = 80                            # a 200 m × 1 km canal
    lc[30, 30] = 80                                 # a pond of one cell
    lgrid = Grid(GRID.xmin, GRID.ymin, GRID.xmax, GRID.ymax, 50.0, GRID.crs)
    write_raster(tmp_path / "lc.tif", lc.astype(float), lgrid, units="class", description="land cover")
    ctx = map_context(tmp_path / "areas.geojson", tmp_path / "lc.tif", GRID.bounds, GRID.crs)
    assert len(ctx["areas"]) == 2 and ctx["areas"].crs == GRID.crs
    assert ctx["areas"].geometry.total_bounds[0] >= GRID.xmin - 1e-6      # clipped to the map
    assert ctx["water"].geometry.area.sum() == pytest.approx(81 * 50.0 ** 2, rel=1e-9)
    assert len(ctx["water"]) == 2
    assert map_context(None, None, GRID.bounds, GRID.crs) == {}
