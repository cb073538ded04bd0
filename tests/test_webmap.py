"""The scenario map (uastpr.webmap, uastpr.stages.map.map_scenario): layers, offline page, hover data."""

from __future__ import annotations

import json
import re

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
from shapely.geometry import LineString, Point

from uastpr import routes_io, webmap
from uastpr.grid import Grid, lonlat_transformer
from uastpr.io import write_raster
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
    # self-contained: every script inline, no stylesheet or script fetched from anywhere
    assert not re.findall(r"<script[^>]*\bsrc=", html, re.I)
    assert not re.findall(r"<link[^>]*\bhref=", html, re.I)
    assert "Bokeh" in html and "test $town$: IR, population, He routes" in html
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
