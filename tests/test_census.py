"""Census ingestion and rasterisation: conservation, CBS codes, CRS handling, bad input."""

from __future__ import annotations

import logging

import geopandas as gpd
import numpy as np
import pytest
from shapely.geometry import LineString, MultiPoint, Point, Polygon, box

from conftest import CBS_WIJK_2017
from uastpr.inputs import census
from uastpr.inputs.census import CensusError, rasterize_population, read_census, residents_within, uniform_population
from uastpr.physics.grid import Grid

GRID = Grid(1000.0, 2000.0, 2000.0, 3000.0, 5.0)


def _squares(size, values, x0=1000.0, y0=2000.0):
    n = int(np.sqrt(len(values)))
    geoms = [box(x0 + i * size, y0 + j * size, x0 + (i + 1) * size, y0 + (j + 1) * size)
             for j in range(n) for i in range(n)]
    return gpd.GeoDataFrame({"aantal_inwoners": values}, geometry=geoms, crs="EPSG:28992")


def _read(tmp_path, gdf, column="aantal_inwoners", source="cbs_grid", name="c.gpkg", **kw):
    p = tmp_path / name
    gdf.to_file(p, driver="GPKG", engine="pyogrio")
    return read_census(p, column, source=source, **kw)


@pytest.mark.parametrize("size", [100.0, 500.0])
def test_grid_squares_conserved(tmp_path, size):
    n = int(1000 / size) ** 2
    vals = np.random.default_rng(1).integers(0, 400, n)
    gdf = _read(tmp_path, _squares(size, vals))
    pop = rasterize_population(gdf, GRID)
    assert pop.sum() == pytest.approx(vals.sum(), rel=1e-12)
    # each square's total is conserved in its own cells
    k = int(size / 5)
    blocks = pop[::-1].reshape(1000 // int(size), k, 1000 // int(size), k).sum(axis=(1, 3)).ravel()
    np.testing.assert_allclose(blocks, vals, rtol=1e-12)


def test_squares_on_a_wide_grid_land_in_their_own_cells(tmp_path):
    """A grid twice as wide as high (400 × 200 cells): each 100 m square's persons spread evenly
    over its 20 × 20 cells, also east of the 200th column, where rows and columns differ."""
    wide = Grid(1000.0, 2000.0, 3000.0, 3000.0, 5.0)
    geoms = [box(1000.0, 2000.0, 1100.0, 2100.0), box(2500.0, 2800.0, 2600.0, 2900.0),
             box(2900.0, 2900.0, 3000.0, 3000.0)]
    gdf = gpd.GeoDataFrame({"population": [400.0, 800.0, 1200.0]}, geometry=geoms, crs="EPSG:28992")
    pop = rasterize_population(gdf, wide)
    want = np.zeros(wide.shape)
    want[180:200, 0:20] = 1.0     # rows from the north edge (y 3000), columns from x 1000
    want[20:40, 300:320] = 2.0
    want[0:20, 380:400] = 3.0
    np.testing.assert_array_equal(pop, want)


def test_polygons_conserved_area_weighted(tmp_path):
    rng = np.random.default_rng(2)
    polys, vals = [], []
    xs = np.linspace(1023.3, 1997.1, 7)
    for i in range(6):
        polys.append(Polygon([(xs[i], 2011.7), (xs[i + 1], 2011.7), (xs[i + 1] - 17.3, 2988.9),
                              (xs[i] - 17.3, 2988.9)]))
        vals.append(float(rng.integers(100, 5000)))
    gdf = gpd.GeoDataFrame({"AANT_INW": vals}, geometry=polys, crs="EPSG:28992")
    g = _read(tmp_path, gdf, column="AANT_INW", source="cbs_polygons")
    pop = rasterize_population(g, GRID, supersample=5)
    assert abs(pop.sum() - sum(vals)) / sum(vals) < 1e-3
    # per polygon: cells whose centre lies inside it hold its count to within the cut cells
    from rasterio.features import geometry_mask

    for poly, v in zip(polys, vals):
        inside = geometry_mask([poly], GRID.shape, GRID.transform, invert=True)
        assert pop[inside].sum() == pytest.approx(v, rel=0.02)


def test_partly_outside_extent_keeps_in_extent_share(tmp_path):
    gdf = gpd.GeoDataFrame({"AANT_INW": [1000.0]}, geometry=[box(1500.0, 2500.0, 2500.0, 3500.0)], crs="EPSG:28992")
    pop = rasterize_population(_read(tmp_path, gdf, column="AANT_INW", source="cbs_polygons"), GRID)
    assert pop.sum() == pytest.approx(250.0, rel=1e-9)


def test_cbs_secret_codes_become_secret_value(tmp_path, caplog):
    vals = np.array([100, -99997, 50, -99998])
    with caplog.at_level(logging.WARNING):
        g = _read(tmp_path, _squares(500.0, vals))
    assert "2 areas carry a CBS secret" in caplog.text
    assert g["population"].tolist() == [100, 0, 50, 0]
    g2 = _read(tmp_path, _squares(500.0, vals), name="d.gpkg", secret_value=2)
    assert g2["population"].tolist() == [100, 2, 50, 2]


def test_polygon_no_data_code(tmp_path):
    gdf = gpd.GeoDataFrame({"AANT_INW": [10.0, -99999999.0]},
                           geometry=[box(1000, 2000, 1500, 2500), box(1500, 2000, 2000, 2500)], crs="EPSG:28992")
    g = _read(tmp_path, gdf, column="AANT_INW", source="cbs_polygons")
    assert g["population"].tolist() == [10.0, 0.0]


def test_negative_non_code_is_an_error(tmp_path):
    with pytest.raises(CensusError, match=r"c\.gpkg.*'aantal_inwoners'.*negative"):
        _read(tmp_path, _squares(500.0, np.array([100, -5, 50, 3])))


def test_nan_is_an_error(tmp_path):
    with pytest.raises(CensusError, match=r"'aantal_inwoners'.*missing \(NaN\)"):
        _read(tmp_path, _squares(500.0, np.array([100.0, np.nan, 50.0, 3.0])))


def test_missing_column(tmp_path):
    with pytest.raises(CensusError, match=r"c\.gpkg: population column 'AANT_INW' not found"):
        _read(tmp_path, _squares(500.0, np.array([1, 2, 3, 4])), column="AANT_INW")


def test_no_crs(tmp_path):
    gdf = _squares(500.0, np.array([1, 2, 3, 4])).set_crs(None, allow_override=True)
    with pytest.warns(UserWarning, match="crs"):  # geopandas warns when writing it
        gdf.to_file(tmp_path / "c.gpkg", driver="GPKG", engine="pyogrio")
    with pytest.raises(CensusError, match=r"c\.gpkg: the census has no CRS"):
        read_census(tmp_path / "c.gpkg", "aantal_inwoners", source="cbs_grid")


def test_geographic_census_is_reprojected(tmp_path, caplog):
    gdf = _squares(500.0, np.array([10, 20, 30, 40])).to_crs("EPSG:4326")
    with caplog.at_level(logging.WARNING):
        g = _read(tmp_path, gdf)
    assert "reprojecting" in caplog.text and g.crs.to_epsg() == 28992
    pop = rasterize_population(g, GRID, supersample=5)
    assert pop.sum() == pytest.approx(100.0, rel=1e-6)  # areas change ~1e-7 in the round trip


def test_no_overlap(tmp_path):
    g = _read(tmp_path, _squares(500.0, np.array([1, 2, 3, 4]), x0=50_000.0))
    with pytest.raises(CensusError, match="does not overlap the analysis extent"):
        rasterize_population(g, GRID, path="c.gpkg")


def test_points_put_their_persons_in_the_cell_holding_them(tmp_path):
    pts = [Point(1002.5, 2997.5), Point(1007.0, 2993.0), Point(1999.9, 2000.1), Point(1500.0, 2500.0)]
    gdf = gpd.GeoDataFrame({"AANT_INW": [3.0, 4.0, 5.0, 6.0]}, geometry=pts, crs="EPSG:28992")
    pop = rasterize_population(_read(tmp_path, gdf, column="AANT_INW", source="cbs_polygons"), GRID)
    assert pop.sum() == 18.0
    assert pop[0, 0] == 3.0 and pop[1, 1] == 4.0 and pop[-1, -1] == 5.0
    r, c = GRID.rowcol(1500.0, 2500.0)
    assert pop[r, c] == 6.0 and np.count_nonzero(pop) == 4


def test_points_on_cell_corners_are_not_lost(tmp_path):
    # address points at whole 5 m coordinates lie on grid lines (the original code kept none of them)
    xy = [(1500.0, 2500.0), (1005.0, 2995.0), (1995.0, 2005.0), (1250.0, 2250.0)]
    gdf = gpd.GeoDataFrame({"AANT_INW": [1.0, 2.0, 3.0, 4.0]}, geometry=[Point(p) for p in xy], crs="EPSG:28992")
    pop = rasterize_population(_read(tmp_path, gdf, column="AANT_INW", source="cbs_polygons"), GRID)
    assert pop.sum() == 10.0
    assert [pop[GRID.rowcol(x, y)] for x, y in xy] == [1.0, 2.0, 3.0, 4.0]


def test_polygons_and_points_together_keep_every_person(tmp_path):
    # 1,000 persons in a square and 100 at points: all 1,100 on the grid (the original code kept 100)
    geoms = [box(1000.0, 2000.0, 1500.0, 2500.0)] + [Point(1700.0 + 10 * i, 2700.0) for i in range(10)]
    gdf = gpd.GeoDataFrame({"AANT_INW": [1000.0] + [10.0] * 10}, geometry=geoms, crs="EPSG:28992")
    pop = rasterize_population(_read(tmp_path, gdf, column="AANT_INW", source="cbs_polygons"), GRID)
    assert pop.sum() == pytest.approx(1100.0, rel=1e-12)
    assert pop[GRID.rowcol(1700.0, 2700.0)] == 10.0 and pop[-1, 0] == pytest.approx(1000.0 / 100 ** 2)


def test_multipoint_shares_its_persons_and_outside_points_are_not_moved(tmp_path):
    geoms = [MultiPoint([(1100.0, 2100.0), (1200.0, 2200.0), (5000.0, 5000.0), (1300.0, 2300.0)]),
             Point(900.0, 2500.0)]
    gdf = gpd.GeoDataFrame({"AANT_INW": [8.0, 50.0]}, geometry=geoms, crs="EPSG:28992")
    pop = rasterize_population(_read(tmp_path, gdf, column="AANT_INW", source="cbs_polygons"), GRID)
    assert pop.sum() == 6.0  # 3 of the 4 points of 2 persons each; the lone point lies west of the extent
    assert pop[GRID.rowcol(1200.0, 2200.0)] == 2.0


def test_lines_are_refused_naming_the_file(tmp_path):
    gdf = gpd.GeoDataFrame({"AANT_INW": [5.0, 7.0]}, geometry=[box(1000, 2000, 1500, 2500),
                                                                 LineString([(1000, 2000), (1500, 2500)])],
                           crs="EPSG:28992")
    with pytest.raises(CensusError, match=r"c\.gpkg: the census holds 1 LineString feature\(s\) \(e\.g\. FID \[2\]\); "
                                          r"expected areas \(Polygon / MultiPolygon\) or points"):
        _read(tmp_path, gdf, column="AANT_INW", source="cbs_polygons")


def test_rasterisation_that_loses_persons_fails_with_the_numbers(tmp_path, monkeypatch):
    gdf = gpd.GeoDataFrame({"AANT_INW": [1000.0]}, geometry=[Polygon([(1000, 2000), (1990, 2010), (1500, 2900)])],
                           crs="EPSG:28992")
    g = _read(tmp_path, gdf, column="AANT_INW", source="cbs_polygons")
    real = census._rasterize_supersampled

    def lossy(*args):
        out = real(*args)
        out[out > 0] *= 1 - 1e-6
        return out

    monkeypatch.setattr(census, "_rasterize_supersampled", lossy)
    with pytest.raises(CensusError, match=r"c\.gpkg: rasterisation lost persons: 1000\.000000 persons in the features "
                                          r"inside the grid \(1 areas, 0 points\) but 999\.999000 on the grid"):
        rasterize_population(g, GRID, path=str(tmp_path / "c.gpkg"))


def test_a_census_without_features_is_an_error(tmp_path):
    empty = gpd.GeoDataFrame({"AANT_INW": []}, geometry=[], crs="EPSG:28992")
    with pytest.raises(CensusError, match=r"c\.gpkg: the census has no features"):
        _read(tmp_path, empty, column="AANT_INW", source="cbs_polygons")
    with pytest.raises(CensusError, match=r"census: the census has no features"):
        rasterize_population(empty.rename(columns={"AANT_INW": "population"}), GRID)


def test_bad_rows_are_named_by_plain_feature_ids(tmp_path):
    with pytest.raises(CensusError) as err:
        _read(tmp_path, _squares(500.0, np.array([100, -5, 50, -7])))
    assert "features with FID [2, 4]" in str(err.value) and "np." not in str(err.value)


def test_uniform_density():
    pop = uniform_population(GRID, 4000.0)
    assert pop.sum() == pytest.approx(4000.0)  # 1 km² extent
    np.testing.assert_array_equal(pop, 4000.0 * 25.0 / 1e6)  # persons per 25 m² cell
    assert residents_within(pop, GRID, (1500.0, 2500.0), 200.0) == pytest.approx(4000.0 * np.pi * 0.04, rel=0.01)


def test_residents_within_count_a_centre_on_the_circle():
    """Cells whose centre is at most the radius away: 13 cells within 10 m of a cell centre on a
    5 m grid (lattice points i² + j² <= 4), the four at exactly 10 m included."""
    pop = np.zeros(GRID.shape)
    r0, c0 = 100, 100                    # centre (1502.5, 2497.5)
    for dr in range(-3, 4):
        for dc in range(-3, 4):
            pop[r0 + dr, c0 + dc] = 1.0 + 100.0 * (dr * dr + dc * dc == 4)
    xy = (GRID.x_centres()[c0], GRID.y_centres()[r0])
    assert residents_within(pop, GRID, xy, 10.0) == 9.0 + 4 * 101.0
    assert residents_within(pop, GRID, xy, 9.99) == 9.0


def test_real_delft_wijken_sum_to_cbs_total():
    """All region wijken rasterised; the raster over the 13 Delft wijken gives their 101,355."""
    from rasterio.features import geometry_mask

    grid = Grid(80500.0, 442000.0, 88500.0, 451000.0, 5.0)
    gdf = read_census(CBS_WIJK_2017, "AANT_INW", source="cbs_polygons")
    pop = rasterize_population(gdf, grid)
    attrs = gpd.read_file(CBS_WIJK_2017)
    delft = attrs[attrs["GM_CODE"] == "GM0503"]
    assert len(delft) == 13 and delft["AANT_INW"].sum() == 101355
    inside = geometry_mask(list(delft.geometry), grid.shape, grid.transform, invert=True)
    assert pop[inside].sum() == pytest.approx(101355, rel=0.005)
