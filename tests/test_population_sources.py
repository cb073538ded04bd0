"""Census sources 'raster' (gridded persons in any CRS, exact area weights) and 'dasymetric'
(census areas placed on land cover): conservation, water, fallback, errors."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from affine import Affine

from conftest import CBS_WIJK_2017, DELFT, REPO
from uastpr.config import ConfigError, validate_config
from uastpr.inputs.census import CONSERVATION_RTOL, CensusError, add_supplement, read_census
from uastpr.inputs.census_raster import rasterize_population_raster
from uastpr.inputs.dasymetric import dasymetric_population, landcover_densities
from uastpr.inputs.regrid import cell_quads, in_extent_totals, spread_totals
from uastpr.physics.grid import Grid
from uastpr.settings import grid as settings_grid

WORLDPOP = DELFT / "population" / "worldpop_delft_28992_72m.tif"
WORLDCOVER = DELFT / "landcover" / "esa_worldcover_delft_28992_7m.tif"
BUURTEN = DELFT / "population" / "cbs_buurt_2023_delft.geojson"


def write_raster(path, values, transform, crs, nodata=None, dtype=None):
    import rasterio

    values = np.asarray(values)
    with rasterio.open(path, "w", driver="GTiff", height=values.shape[0], width=values.shape[1], count=1,
                       dtype=dtype or values.dtype, crs=crs, transform=transform, nodata=nodata) as ds:
        ds.write(values.astype(dtype or values.dtype), 1)
    return path


def naive_spread(qx, qy, totals, grid):
    """Slow reference: each quadrilateral ∩ each cell by shapely."""
    import shapely

    out = np.zeros(grid.shape)
    for q in range(qx.reshape(-1, 4).shape[0]):
        t = totals.reshape(-1)[q]
        poly = shapely.Polygon(np.stack([qx.reshape(-1, 4)[q], qy.reshape(-1, 4)[q]], axis=-1))
        for r in range(grid.nrows):
            for c in range(grid.ncols):
                x0 = grid.xmin + c * grid.cell
                y1 = grid.ymax - r * grid.cell
                a = poly.intersection(shapely.box(x0, y1 - grid.cell, x0 + grid.cell, y1)).area
                out[r, c] += t * a / poly.area
    return out


# ---------------------------------------------------------------- raster


def test_worldpop_conserved_on_the_real_delft_grid():
    grid = Grid(80500, 442000, 88500, 451000, 10)
    pop, info = rasterize_population_raster(WORLDPOP, grid)
    assert info["residents_in_file"] == pytest.approx(99684.684, abs=1e-3)  # PROVENANCE: 99,685 persons
    assert info["nodata_cells"] == 4348
    assert abs(pop.sum() - info["residents_in_file"]) / info["residents_in_file"] < CONSERVATION_RTOL
    assert pop.min() >= 0


def test_worldpop_cropped_extent_conserves_its_in_extent_share():
    grid = Grid(83000, 445000, 86000, 448000, 5)  # cuts the 72.154 m cells on every side
    pop, info = rasterize_population_raster(WORLDPOP, grid)
    assert 0 < info["residents_in_extent"] < info["residents_in_file"]
    assert abs(pop.sum() - info["residents_in_extent"]) / info["residents_in_extent"] < CONSERVATION_RTOL
    # and the shared cell edges tile the source: no double counting along the cut
    assert info["residents_in_extent"] == pytest.approx(41_000, rel=0.25)


def test_utm_raster_with_an_odd_cell_size_is_conserved(tmp_path):
    """A raster in EPSG:32631 (UTM 31N) with 37.3 m cells on an arbitrary origin, some nodata."""
    rng = np.random.default_rng(7)
    vals = rng.uniform(0, 20, (30, 40)).astype("float32")
    vals[3:6, 10:14] = -9999
    path = write_raster(tmp_path / "utm.tif", vals, Affine(37.3, 0, 583001.3, 0, -37.3, 5762003.7), "EPSG:32631",
                        nodata=-9999)
    valid_total = float(vals[vals != -9999].astype(float).sum())
    qx, qy = cell_quads(Affine(37.3, 0, 583001.3, 0, -37.3, 5762003.7), vals.shape, "EPSG:32631")
    x0, y0 = np.floor(qx.min() / 5) * 5, np.floor(qy.min() / 5) * 5
    whole = Grid(x0 - 100, y0 - 100, x0 + 1800, y0 + 1400, 5)
    pop, info = rasterize_population_raster(path, whole)
    assert info["residents_in_file"] == pytest.approx(valid_total, rel=1e-12)
    assert abs(pop.sum() - valid_total) / valid_total < CONSERVATION_RTOL
    part = Grid(x0 + 300, y0 + 100, x0 + 1000, y0 + 800, 5)
    pop_p, info_p = rasterize_population_raster(path, part)
    assert 0.1 < info_p["residents_in_extent"] / valid_total < 0.5
    assert abs(pop_p.sum() - info_p["residents_in_extent"]) / info_p["residents_in_extent"] < CONSERVATION_RTOL


def test_kernel_equals_a_shapely_reference_cell_by_cell():
    rng = np.random.default_rng(3)
    vals = rng.uniform(0, 5, (3, 4))
    t = Affine(37.3, 0, 583001.3, 0, -37.3, 5762003.7)
    qx, qy = cell_quads(t, vals.shape, "EPSG:32631")
    x0, y0 = np.floor(qx.min() / 20) * 20 + 20, np.floor(qy.min() / 20) * 20
    grid = Grid(x0, y0, x0 + 160, y0 + 140, 20)
    fast = spread_totals(qx, qy, vals, grid)
    slow = naive_spread(qx, qy, vals, grid)
    np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-12)
    assert fast.sum() == pytest.approx(in_extent_totals(qx, qy, vals, grid), rel=1e-12)


def test_gdal_sum_resampling_conserves_only_without_reprojection():
    """Why uastpr.inputs.regrid exists: GDAL's sum resampling (the locked GDAL 3.10) conserves a total
    between grids of one CRS but not to CONSERVATION_RTOL when it reprojects."""
    from rasterio.warp import Resampling, reproject

    src = np.random.default_rng(1).uniform(0, 10, (20, 20))
    cases = {"EPSG:28992": Affine(72.154, 0, 84001.3, 0, -72.154, 447003.7),
             "EPSG:32631": Affine(37.3, 0, 583001.3, 0, -37.3, 5762003.7)}
    rel = {}
    for crs, st in cases.items():
        qx, qy = cell_quads(st, src.shape, crs)
        x0, y0 = np.floor(qx.min() / 5) * 5 + 300, np.floor(qy.min() / 5) * 5 + 100
        grid = Grid(x0, y0, x0 + 1000, y0 + 1500, 5)
        ref = in_extent_totals(qx, qy, src, grid)
        dst = np.zeros(grid.shape)
        reproject(src, dst, src_transform=st, src_crs=crs, dst_transform=grid.transform, dst_crs="EPSG:28992",
                  resampling=Resampling.sum)
        ours = spread_totals(qx, qy, src, grid).sum()
        rel[crs] = (abs(dst.sum() - ref) / ref, abs(ours - ref) / ref)
    assert rel["EPSG:28992"][0] < 1e-12
    assert rel["EPSG:32631"][0] > CONSERVATION_RTOL
    assert max(r[1] for r in rel.values()) < 1e-13


def test_density_units_give_persons_per_cell(tmp_path):
    path = write_raster(tmp_path / "dens.tif", np.full((4, 4), 2000.0), Affine(50, 0, 84000, 0, -50, 447000),
                        "EPSG:28992")
    grid = Grid(84000, 446800, 84200, 447000, 5)
    pop, info = rasterize_population_raster(path, grid, units="persons_per_km2")
    np.testing.assert_allclose(pop, 2000 * 25 / 1e6)
    assert info["residents_in_file"] == pytest.approx(2000 * 0.04)


def test_zero_nodata_and_nan_cells_hold_no_persons(tmp_path):
    """Zero persons is a valid value, nodata and NaN are zero persons: on a grid aligned with the
    raster every 50 m source cell's persons land, a 100th each, in its own 100 cells of 5 m."""
    vals = np.array([[0.0, 4.0, 0.0, 8.0], [2.0, -9999.0, np.nan, 0.0], [0.0, 0.0, 1.0, 0.0], [6.0, 0.0, 0.0, 0.0]],
                    dtype="float32")
    path = write_raster(tmp_path / "zeros.tif", vals, Affine(50, 0, 84000, 0, -50, 447000), "EPSG:28992",
                        nodata=-9999.0)
    grid = Grid(84000, 446800, 84200, 447000, 5)
    pop, info = rasterize_population_raster(path, grid)
    expect = np.where(np.isfinite(vals) & (vals >= 0), vals, 0.0)
    np.testing.assert_allclose(pop, np.kron(expect, np.ones((10, 10))) / 100.0, rtol=1e-12, atol=1e-15)
    assert info["residents_in_file"] == pytest.approx(21.0) and info["residents_in_extent"] == pytest.approx(21.0)


def test_a_raster_beside_the_extent_is_refused(tmp_path):
    """Persons in the file but none inside the extent: the raster is the wrong one (or the extent
    is), not an empty town."""
    path = write_raster(tmp_path / "away.tif", np.ones((4, 4)), Affine(50, 0, 90000, 0, -50, 447000), "EPSG:28992")
    with pytest.raises(CensusError, match=r"away\.tif: the raster does not overlap the analysis extent"):
        rasterize_population_raster(path, Grid(84000, 446800, 84200, 447000, 5))


def test_bad_rasters_are_named(tmp_path):
    grid = Grid(84000, 446800, 84200, 447000, 5)
    neg = np.ones((4, 4))
    neg[2, 1] = -3
    path = write_raster(tmp_path / "neg.tif", neg, Affine(50, 0, 84000, 0, -50, 447000), "EPSG:28992")
    with pytest.raises(CensusError, match=r"neg\.tif: band 1 has 1 negative values .* row 2, column 1"):
        rasterize_population_raster(path, grid)
    with pytest.raises(CensusError, match=r"cbs_buurt_2023_delft\.geojson: cannot read as a raster"):
        rasterize_population_raster(BUURTEN, grid)
    import rasterio

    two = tmp_path / "two.tif"
    with rasterio.open(two, "w", driver="GTiff", height=2, width=2, count=2, dtype="float32", crs="EPSG:28992",
                       transform=Affine(50, 0, 84000, 0, -50, 447000)) as ds:
        ds.write(np.ones((2, 2, 2), dtype="float32"))
    with pytest.raises(CensusError, match=r"two\.tif: 2 bands; expected a single-band raster"):
        rasterize_population_raster(two, grid)


# ---------------------------------------------------------------- dasymetric


WATER, BUILT, GRASS = 80, 50, 30


@pytest.fixture
def toy(tmp_path):
    """A 200 m × 100 m land cover of 10 m cells (west half built-up with a water block, east half
    grass) and two census areas on 10 m lines: A over the west half, B over the east half."""
    import geopandas as gpd
    from shapely.geometry import box

    lc = np.full((10, 20), GRASS, dtype="uint8")
    lc[:, :10] = BUILT
    lc[2:6, 2:6] = WATER
    path = write_raster(tmp_path / "lc.tif", lc, Affine(10, 0, 84000, 0, -10, 447100), "EPSG:28992", nodata=0)
    gdf = gpd.GeoDataFrame({"population": [1000.0, 37.0]},
                           geometry=[box(84000, 447000, 84100, 447100), box(84100, 447000, 84200, 447100)],
                           crs="EPSG:28992")
    return path, gdf, Grid(84000, 447000, 84200, 447100, 5)


def test_dasymetric_conserves_each_area_and_leaves_water_empty(toy, caplog):
    path, gdf, grid = toy
    density, dry, covered, _ = landcover_densities(path, grid, {BUILT: 1.0})
    assert covered.min() == 1.0
    with caplog.at_level(logging.WARNING, logger="uastpr.inputs.dasymetric"):
        pop, names = dasymetric_population(gdf, grid, density, dry, covered, supersample=2)
    west, east = pop[:, :20], pop[:, 20:]
    assert west.sum() == pytest.approx(1000.0, rel=1e-12)
    assert east.sum() == pytest.approx(37.0, rel=1e-12)
    water = pop[4:12, 4:12]
    assert water.max() == 0.0
    built = np.ones((20, 20), bool)
    built[4:12, 4:12] = False
    np.testing.assert_allclose(west[built], 1000.0 / built.sum())  # 336 built-up 5 m cells
    # B has no built-up cell: it falls back to uniform over its (dry) area, and the log names it
    assert names == {"areas_spread_uniformly": [1], "areas_outside_landcover": [],
                     "areas_mostly_outside_landcover": [], "areas_partly_outside_landcover": []}
    np.testing.assert_allclose(east, 37.0 / east.size)
    assert "area FID 1 (37.0 persons on the land cover) has no cell of positive land-cover weight" in caplog.text


@pytest.mark.parametrize("grass_weight", [0.0, 1.0])
def test_dasymetric_outside_the_land_cover_is_uniform(toy, grass_weight):
    import geopandas as gpd
    from shapely.geometry import box

    path, _, _ = toy
    grid = Grid(84000, 447000, 84400, 447100, 5)  # 200 m east of the land cover
    gdf = gpd.GeoDataFrame({"population": [60.0, 8.0]},
                           geometry=[box(84100, 447000, 84300, 447100), box(84300, 447000, 84400, 447100)],
                           crs="EPSG:28992")
    density, dry, covered, info = landcover_densities(path, grid, {GRASS: grass_weight})
    assert info["landcover_covered_share_of_extent"] == pytest.approx(0.5)
    pop, names = dasymetric_population(gdf, grid, density, dry, covered, supersample=2)
    assert pop.sum() == pytest.approx(68.0, rel=1e-12)
    # area 0: half on grass (its 30 persons uniform there, weighted or by fallback), half outside (30 uniform)
    np.testing.assert_allclose(pop[:, 20:40], 30.0 / 400)
    np.testing.assert_allclose(pop[:, 40:60], 30.0 / 400)
    np.testing.assert_allclose(pop[:, 60:], 8.0 / 400)
    assert names["areas_outside_landcover"] == [1]
    assert names["areas_partly_outside_landcover"] == [0]
    assert names["areas_spread_uniformly"] == ([] if grass_weight else [0])


@pytest.mark.parametrize("min_coverage", [0.0, 0.5])
def test_dasymetric_an_area_mostly_outside_the_land_cover_is_uniform(toy, min_coverage):
    """An area 1/4 on the land cover: below census.landcover_min_coverage it is spread uniformly
    over all of it; with 0, its covered quarter gets 1/4 of its residents on the built-up cells."""
    import geopandas as gpd
    from shapely.geometry import box

    path, _, _ = toy
    grid = Grid(84000, 447000, 84400, 447100, 5)  # the land cover covers x < 84200
    gdf = gpd.GeoDataFrame({"population": [80.0]}, geometry=[box(84150, 447000, 84350, 447100)], crs="EPSG:28992")
    density, dry, covered, _ = landcover_densities(path, grid, {BUILT: 1.0})
    pop, names = dasymetric_population(gdf, grid, density, dry, covered, supersample=2, min_coverage=min_coverage)
    assert pop.sum() == pytest.approx(80.0, rel=1e-12)
    inside = pop[:, 30:70]  # the area's 40 x 20 cells
    if min_coverage:
        np.testing.assert_allclose(inside, 80.0 / 800)
        assert names["areas_mostly_outside_landcover"] == [0] and names["areas_partly_outside_landcover"] == []
    else:
        np.testing.assert_allclose(pop[:, 40:70], 60.0 / 600)  # the uncovered 3/4, uniform
        assert pop[:, 30:40].sum() == pytest.approx(20.0, rel=1e-12)  # the covered 1/4, on built-up cells
        assert names["areas_mostly_outside_landcover"] == [] and names["areas_partly_outside_landcover"] == [0]


def test_dasymetric_an_area_without_a_weighted_cell_skips_its_water(toy):
    """Area A (built-up with a water block) weighs nothing when only grass weighs: its residents
    are spread uniformly over its non-water part, none on the water."""
    path, gdf, grid = toy
    density, dry, covered, _ = landcover_densities(path, grid, {GRASS: 1.0})
    pop, names = dasymetric_population(gdf, grid, density, dry, covered, supersample=2)
    west = pop[:, :20]
    built = np.ones((20, 20), bool)
    built[4:12, 4:12] = False
    assert west.sum() == pytest.approx(1000.0, rel=1e-12)
    np.testing.assert_allclose(west[built], 1000.0 / built.sum())
    assert west[~built].max() == 0.0
    np.testing.assert_allclose(pop[:, 20:], 37.0 / 400)  # B: on its grass, weighted uniformly
    assert names["areas_spread_uniformly"] == [0]


def test_landcover_densities_of_cells_half_on_the_land_cover(tmp_path):
    """A built-up land cover shifted half a 5 m cell east: the grid cells its edges cut in two are
    half covered, half weighted and half dry (shares of the cell area), the others 1 or 0."""
    path = write_raster(tmp_path / "lc.tif", np.full((4, 4), BUILT, dtype="uint8"),
                        Affine(10, 0, 84002.5, 0, -10, 447000), "EPSG:28992", nodata=0)
    grid = Grid(84000, 446960, 84050, 447000, 5)
    density, dry, covered, _ = landcover_densities(path, grid, {BUILT: 2.0})
    share = np.array([0.5, 1, 1, 1, 1, 1, 1, 1, 0.5, 0.0])
    np.testing.assert_allclose(covered, np.broadcast_to(share, grid.shape), atol=1e-12)
    np.testing.assert_allclose(dry, np.broadcast_to(share, grid.shape), atol=1e-12)
    np.testing.assert_allclose(density, np.broadcast_to(2.0 * share, grid.shape), atol=1e-12)


def test_dasymetric_points_stay_in_their_cell(toy):
    import geopandas as gpd
    import pandas as pd
    from shapely.geometry import Point

    path, gdf, grid = toy
    pts = gpd.GeoDataFrame({"population": [7.0]}, geometry=[Point(84032.5, 447062.5)], crs="EPSG:28992")
    both = gpd.GeoDataFrame(pd.concat([gdf, pts], ignore_index=True), crs="EPSG:28992")
    density, dry, covered, _ = landcover_densities(path, grid, {BUILT: 1.0})
    pop, _ = dasymetric_population(both, grid, density, dry, covered, supersample=2)
    assert pop[7, 6] == pytest.approx(7.0)  # a water cell: only the point's persons
    assert pop.sum() == pytest.approx(1044.0, rel=1e-12)


def test_dasymetric_delft_buurten_with_the_wijken_around():
    grid = Grid(80500, 442000, 88500, 451000, 10)
    density, dry, covered, info = landcover_densities(WORLDCOVER, grid, {BUILT: 1.0})
    assert info["landcover_classes"][BUILT] == 188134
    buurten = read_census(BUURTEN, "inw_2017_est")
    assert len(buurten) == 91
    pop, names = dasymetric_population(buurten, grid, density, dry, covered, supersample=3)
    assert pop.sum() == pytest.approx(101354.6, rel=CONSERVATION_RTOL)
    assert names["areas_spread_uniformly"] == [] and names["areas_outside_landcover"] == []
    on_lc = covered == 1.0
    assert pop[on_lc & (dry == 0)].sum() == 0.0  # no resident on a cell that is all water
    assert (on_lc & (dry == 0)).sum() > 100
    assert pop[on_lc & (density == 0)].sum() == 0.0  # nor on a covered cell without built-up land
    wijken = read_census(CBS_WIJK_2017, "AANT_INW")
    both, sup = add_supplement(buurten, wijken, "wijken")
    assert sup["supplement_areas_inside_primary"] == 13  # the Delft wijken
    assert sup["supplement_residents_inside_primary"] == 101355
    assert sup["supplement_areas_added"] == 62
    pop2, names2 = dasymetric_population(both, grid, density, dry, covered, supersample=3)
    # 9 neighbouring wijken in the extent lie wholly outside the land cover (clipped to Delft)
    assert len(names2["areas_outside_landcover"]) == 9
    # the 9 others in the extent overlap it in a strip (under 0.3 % of each): spread uniformly, not on the strip
    assert len(names2["areas_mostly_outside_landcover"]) == 9
    assert not any(str(f).startswith("wijken:") for f in names2["areas_partly_outside_landcover"])
    # the buurten are placed as before (a neighbour's wijk may share a boundary cell)
    assert pop2.sum() == pytest.approx(101354.6 + sup["supplement_residents_added"] - _outside_extent(both, grid),
                                       rel=1e-9)
    # no wijk piled onto a few boundary cells (with min_coverage 0 its strip reached 98,000 persons/km²)
    assert pop2.max() <= pop.max() * (1 + 1e-9)
    assert np.max(pop2[pop == 0]) / grid.cell_area * 1e6 < 10_000  # outside the buurten: wijk densities


def _outside_extent(gdf, grid):
    from shapely.geometry import box

    a = gdf.geometry.area.to_numpy()
    inside = gdf.geometry.intersection(box(*grid.bounds)).area.to_numpy()
    return float((gdf["population"].to_numpy() * (1 - inside / a)).sum())


def test_dasymetric_landcover_must_be_classes(tmp_path, toy):
    _, _, grid = toy
    path = write_raster(tmp_path / "float.tif", np.full((4, 4), 50.0), Affine(50, 0, 84000, 0, -50, 447100),
                        "EPSG:28992")
    with pytest.raises(CensusError, match=r"float\.tif: land-cover band has type float64; expected integer"):
        landcover_densities(path, grid, {BUILT: 1.0})


# ---------------------------------------------------------------- config


def _real(**census):
    import yaml

    with open(REPO / "config" / "config.yaml") as fh:
        cfg = yaml.safe_load(fh)
    cfg["census"].update(census)
    return cfg


@pytest.mark.parametrize("census, expect", [
    ({"landcover_path": None}, "'census.landcover_path': required for census.source 'dasymetric'"),
    ({"landcover_path": "resources/delft/population/worldpop_delft_28992_72m.tif"},
     "'census.landcover_path': .*worldpop_delft_28992_72m.tif has band type float32; expected integer"),
    ({"landcover_weights": [{"class": 80, "weight": 0.5}]},
     r"'census.landcover_weights\[0\].weight': permanent water \(class 80\) always weighs 0"),
    ({"source": "raster", "path": "resources/delft/population/cbs_buurt_2023_delft.geojson"},
     "'census.path': .*cbs_buurt_2023_delft.geojson: cannot read as a raster"),
    ({"path": "resources/delft/landcover/esa_worldcover_delft_28992_7m.tif"},
     "'census.path': .*esa_worldcover_delft_28992_7m.tif: cannot read as a vector file"),
    ({"supplement_path": "resources/delft/population/worldpop_delft_28992_72m.tif"},
     "'census.supplement_path': .*worldpop_delft_28992_72m.tif: cannot read as a vector file"),
    ({"source": "raster", "path": "resources/delft/population/worldpop_delft_28992_72m.tif"},
     "'census.supplement_path': only for census.source cbs_polygons or dasymetric, not 'raster'"),
])
def test_bad_census_config_is_refused_before_any_job(census, expect):
    with pytest.raises(ConfigError, match=expect):
        validate_config(_real(**census), repo=REPO)


# ---------------------------------------------------------------- the rule function


SCENARIO = {"hub_xy": [84500, 446500], "extent": [80500, 442000, 88500, 451000], "cell_size_m": 20,
            "service_radius_m": 2500, "square_side_m": 6600}


def _census(**kw):
    base = {"source": "cbs_polygons", "path": None, "column": None, "layer": None, "secret_value": 0,
            "uniform_density_per_km2": 5000, "supersample": 3, "raster_units": "persons_per_cell",
            "landcover_path": None, "landcover_min_coverage": 0.5, "landcover_weights": [{"class": 50, "weight": 1.0}],
            "supplement_path": None, "supplement_column": None}
    return {**base, **kw}


def test_rule_reports_raster_totals_before_and_after(tmp_path, caplog):
    from uastpr.io import read_json
    from uastpr.stages.inputs import rasterize_census

    out = {"raster": tmp_path / "pop.tif", "summary": tmp_path / "pop.json"}
    with caplog.at_level(logging.INFO):
        rasterize_census({"census": str(WORLDPOP)}, out, census=_census(source="raster"), column=None,
                         scenario=SCENARIO, he_radius_m=3100)
    s = read_json(out["summary"])
    assert s["residents_in_file"] == pytest.approx(99684.684, abs=1e-3)
    assert s["residents_in_extent"] == pytest.approx(s["residents_in_file"], rel=1e-12)
    assert s["residents_on_grid"] == pytest.approx(s["residents_in_file"], rel=CONSERVATION_RTOL)
    assert s["residents_within_service_radius"] == pytest.approx(84220, rel=2e-3)  # 5 m grid: 84,220
    assert "99684.684 persons in the file, 99684.684 inside the extent, 99684.684 on the grid" in caplog.text


def test_rule_adds_the_supplement_around_the_buurten(tmp_path):
    from uastpr.io import read_json
    from uastpr.stages.inputs import rasterize_census

    out = {"raster": tmp_path / "pop.tif", "summary": tmp_path / "pop.json"}
    rasterize_census({"census": str(BUURTEN), "supplement": str(CBS_WIJK_2017)}, out, census=_census(),
                     column="inw_2017_est", scenario=SCENARIO, he_radius_m=3100)
    s = read_json(out["summary"])
    assert s["residents_in_file"] == pytest.approx(101354.6)
    assert s["supplement_areas_inside_primary"] == 13 and s["supplement_areas_added"] == 62
    wijken = read_census(CBS_WIJK_2017, "AANT_INW")
    both, _ = add_supplement(read_census(BUURTEN, "inw_2017_est"), wijken, "w")
    expected = float(both["population"].sum()) - _outside_extent(both, settings_grid(SCENARIO))
    assert s["residents_on_grid"] == pytest.approx(expected, rel=CONSERVATION_RTOL)
    assert s["residents_on_grid"] == pytest.approx(176191, rel=1e-4)  # as the 5 m dasymetric run
