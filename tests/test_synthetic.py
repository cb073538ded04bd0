"""The synthetic scenario: calibrated city, KNMI-format wind with the Rotterdam statistics."""

from __future__ import annotations

import numpy as np
import pytest

from uastpr.config import validate_config
from uastpr.inputs.census import rasterize_population, read_census, residents_in_square, residents_within
from uastpr.inputs.synthetic import synthetic_city, synthetic_wind, write_cbs_grid, write_knmi
from uastpr.inputs.wind import ingest_knmi, read_knmi
from uastpr.settings import grid as settings_grid

CFG = validate_config({})
SC = CFG["scenario"]


@pytest.fixture(scope="module")
def city(tmp_path_factory):
    syn = CFG["census"]["synthetic"]
    gdf = synthetic_city(SC["hub_xy"], SC["extent"], seed=CFG["seed"], radius_m=SC["service_radius_m"],
                         residents_in_radius=syn["residents_in_radius"], square_side_m=SC["square_side_m"],
                         residents_in_square=syn["residents_in_square"])
    path = tmp_path_factory.mktemp("city") / "city.gpkg"
    write_cbs_grid(gdf, path)
    g = read_census(path, "aantal_inwoners", source="cbs_grid")
    grid = settings_grid(SC)
    return gdf, rasterize_population(g, grid), grid


def test_calibration_blom_and_he(city):
    _, pop, grid = city
    assert residents_within(pop, grid, SC["hub_xy"], 2500.0) == pytest.approx(120838, rel=0.005)
    assert residents_in_square(pop, grid, SC["hub_xy"], 6600.0) == pytest.approx(130000, rel=0.01)


def test_city_looks_like_a_dutch_city(city):
    gdf, pop, grid = city
    d = grid.distance_from(*SC["hub_xy"])
    dens = pop / grid.cell_area * 1e6
    hx, hy = SC["hub_xy"]
    core = np.hypot(grid.x_centres()[None, :] - (hx - 300), grid.y_centres()[:, None] - (hy + 1100)) < 500
    assert 10_000 <= dens[core].mean() <= 20_000            # dense historic core
    assert dens[d < 250].mean() < 500                        # industrial zone at the hub
    assert (gdf["aantal_inwoners"] > 0).all() and gdf.crs.to_epsg() == 28992
    assert np.allclose(gdf.geometry.area, 100 * 100)          # 100 m CBS-style squares
    assert (dens == 0).mean() > 0.2                          # parks, canals, polder


def test_city_is_deterministic():
    kw = dict(seed=5, radius_m=2500, residents_in_radius=1000, square_side_m=6600, residents_in_square=1100)
    a = synthetic_city(SC["hub_xy"], SC["extent"], **kw)
    b = synthetic_city(SC["hub_xy"], SC["extent"], **kw)
    c = synthetic_city(SC["hub_xy"], SC["extent"], **{**kw, "seed": 6})
    assert a["aantal_inwoners"].tolist() == b["aantal_inwoners"].tolist()
    assert a["aantal_inwoners"].tolist() != c["aantal_inwoners"].tolist()


def test_synthetic_wind_statistics(tmp_path):
    syn = CFG["wind"]["synthetic"]
    rows = synthetic_wind(seed=CFG["seed"], **syn)
    path = tmp_path / "knmi.txt"
    write_knmi(rows, path, seed=CFG["seed"], weibull_k=syn["weibull_k"], weibull_c_ms=syn["weibull_c_ms"],
               calm_share=syn["calm_share"])
    raw, _ = read_knmi(path)  # the real KNMI reader parses it
    assert len(raw) == 52584  # six years of hours, 2013-2018
    t, s = ingest_knmi(path, seed=CFG["seed"])
    assert s["calm_share"] == pytest.approx(0.016, abs=0.0005)
    assert s["weibull_k_10m"] == pytest.approx(1.86, abs=0.03)
    assert s["weibull_c_10m_ms"] == pytest.approx(4.9, abs=0.05)
    np.testing.assert_allclose(s["sector_shares_from"], syn["sector_shares"], atol=0.003)
    assert 0.9 < s["lag1_autocorrelation_10m"] < 0.98       # hour-to-hour persistence
    assert s["variable_hours"] == pytest.approx(0.003 * 52584, rel=0.05)
