"""A shelter that depends on the ground (``model.shelter``, :mod:`uastpr.inputs.shelter`).

The config's three forms and their errors; the P(S) raster of a small land cover (class
values, ``other``, ``outside``, water 1); a uniform P(S) raster gives the constant's CGRf and FN
to 1e-12 (Blom chunk, He paths, reused runs); a two-zone raster gives the closed-form CGRf of
the stored runs; IR is the same bit for bit whatever the shelter; a constant passes the
kernel exactly what it was passed before (the population array itself and the constant).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
import rasterio
from affine import Affine
from he_case import write_od_and_wind, write_straight_paths
from naive import track_density

from uastpr.config import ConfigError, config_subset, validate_config
from uastpr.inputs.shelter import (
    ESA_WORLDCOVER_SHELTER,
    exposed_population,
    population_at_risk,
    shelter_grid,
)
from uastpr.io import read_raster, write_raster
from uastpr.physics.fatality import p_fatality
from uastpr.physics.grid import Grid
from uastpr.risk import store
from uastpr.risk.estimator import nav_errors
from uastpr.risk.simulate import p_crash
from uastpr.settings import heights, model_params, shelter, ua_types
from uastpr.stages.experiment import reuse_experiment_runs
from uastpr.stages.inputs import rasterize_shelter
from uastpr.stages.keys import BLOM_SIM_KEYS, HE_SIM_KEYS
from uastpr.stages.simulate import simulate_blom_chunk, simulate_he_ratio

GRID = Grid(0.0, 0.0, 2000.0, 2000.0, 5.0)
HUB = [1000.0, 1000.0]
TABLE = [{"class": k, "probability": p} for k, p, _ in ESA_WORLDCOVER_SHELTER]


def _tif(path, arr, *, x0=0.0, y0=2000.0, cell=5.0, crs="EPSG:28992", nodata=None):
    arr = np.asarray(arr)
    with rasterio.open(path, "w", driver="GTiff", height=arr.shape[0], width=arr.shape[1], count=1,
                       dtype=arr.dtype, crs=crs, transform=Affine(cell, 0.0, x0, 0.0, -cell, y0), nodata=nodata) as dst:
        dst.write(arr, 1)
    return path


def _errors(shelter, **extra):
    with pytest.raises(ConfigError) as err:
        validate_config({"model": {"shelter": shelter}, **extra})
    return str(err.value)


# ---------------------------------------------------------------- config


def test_the_three_forms_validate(tmp_path):
    assert validate_config({})["model"]["shelter"] == 0.9
    assert validate_config({"model": {"shelter": 0.7}})["model"]["shelter"] == 0.7
    lc = _tif(tmp_path / "lc.tif", np.full((4, 4), 50, dtype=np.uint8))
    ps = _tif(tmp_path / "ps.tif", np.full((4, 4), 0.3))
    validate_config({"model": {"shelter": {"landcover": {"path": str(lc), "classes": TABLE}}}})
    validate_config({"model": {"shelter": {"raster": str(ps), "outside": 0.2}}})


def test_config_errors_name_the_key_and_file(tmp_path):
    lc = _tif(tmp_path / "lc.tif", np.full((4, 4), 50, dtype=np.uint8))
    text = tmp_path / "notes.tif"
    text.write_text("not a raster")
    with pytest.raises(ConfigError, match=r"'model.shelter_probability' was renamed to 'model.shelter'"):
        validate_config({"model": {"shelter_probability": 0.8}})
    with pytest.raises(ConfigError, match=r"'experiment.vary.model.shelter_probability' was renamed"):
        validate_config({"experiment": {"name": "x", "vary": {"model.shelter_probability": [0.8]}}})
    assert "config key 'model.shelter': expected a value <= 1, got 1.2" in _errors(1.2)
    missing = tmp_path / "nope.tif"
    assert f"config key 'model.shelter.raster': file not found: {missing}" in _errors({"raster": str(missing)})
    assert f"config key 'model.shelter.landcover.path': file not found: {missing}" in _errors(
        {"landcover": {"path": str(missing), "classes": TABLE}})
    assert f"config key 'model.shelter.raster': {text}: cannot read as a raster" in _errors({"raster": str(text)})
    nocrs = _tif(tmp_path / "nocrs.tif", np.full((4, 4), 0.5), crs=None)
    assert f"config key 'model.shelter.raster': {nocrs} has no CRS" in _errors({"raster": str(nocrs)})
    high = np.full((4, 4), 0.5)
    high[2, 3] = 1.5
    bad = _tif(tmp_path / "high.tif", high)
    assert (f"config key 'model.shelter.raster': {bad} has P(S) 1.5 at row 2, column 3 (1 cells outside [0, 1])"
            in _errors({"raster": str(bad)}))
    floats = _tif(tmp_path / "floats.tif", np.full((4, 4), 50.0))
    assert "expected integer land-cover class codes" in _errors({"landcover": {"path": str(floats), "classes": []}})
    twice = [{"class": 50, "probability": 0.9}, {"class": 50, "probability": 0.5}]
    assert "config key 'model.shelter.landcover.classes[1].class': class 50 is listed twice" in _errors(
        {"landcover": {"path": str(lc), "classes": twice}})
    assert "config key 'model.shelter.landcover.classes[0].probability': expected a value <= 1, got 1.9" in _errors(
        {"landcover": {"path": str(lc), "classes": [{"class": 50, "probability": 1.9}]}})
    assert "config key 'model.shelter.landcover.path': null and census.landcover_path is not set" in _errors(
        {"landcover": {"classes": TABLE}})
    assert "config key 'model.shelter': expected a number in [0, 1]" in _errors({"roof": 1})


def test_null_landcover_path_is_the_census_land_cover(tmp_path):
    s = shelter({"landcover": {"path": None, "classes": TABLE}}, "resources/x.tif")
    assert s.path == "resources/x.tif" and dict(s.classes)[50] == 0.9 and dict(s.classes)[80] == 1.0
    assert s.other == 0.0 and s.outside == 0.0 and s.kind == "landcover"


def test_constant_passes_the_kernel_what_it_passed_before():
    """A constant: the population array itself and ModelParams.shelter_probability = the constant
    (what the code before model.shelter passed, so its results are bit-identical)."""
    pop = np.full(GRID.shape, 0.3)
    assert population_at_risk(pop, GRID, shelter(0.9)) is pop
    cfg = validate_config({"model": {"shelter": 0.9}})
    assert model_params(cfg).shelter_probability == 0.9
    assert shelter(0.9).kernel_constant == 0.9 and shelter({"raster": "x.tif"}).kernel_constant == 0.0
    assert model_params({**cfg, "model": {**cfg["model"], "shelter": {"raster": "x"}}}
                                   ).shelter_probability == 0.0


# ---------------------------------------------------------------- the P(S) raster


def test_landcover_shelter_per_cell(tmp_path):
    """A 10 m land cover over part of a 5 m grid: each grid cell its class's P(S), ``other`` for an
    unlisted class, ``outside`` off the land cover and on its nodata, water 1."""
    grid = Grid(0.0, 0.0, 40.0, 40.0, 5.0)
    lc = np.array([[50, 10, 30, 80],
                   [60, 255, 99, 50]], dtype=np.uint8)  # 255 nodata, 99 not listed
    path = _tif(tmp_path / "lc.tif", lc, x0=0.0, y0=40.0, cell=10.0, nodata=255)
    ps = shelter_grid(shelter({"landcover": {"classes": TABLE, "other": 0.25, "outside": 0.6}}), grid, path)
    expect = np.full((8, 8), 0.6)  # rows 4..7 (y < 20 m): off the land cover
    lookup = {50: 0.9, 10: 0.5, 30: 0.0, 80: 1.0, 60: 0.0, 255: 0.6, 99: 0.25}
    for r in range(2):
        for c in range(4):
            expect[2 * r:2 * r + 2, 2 * c:2 * c + 2] = lookup[int(lc[r, c])]
    np.testing.assert_allclose(ps, expect, rtol=0, atol=1e-15)


def test_landcover_shelter_is_the_area_weighted_mean(tmp_path):
    """A land cover offset by half a grid cell: each grid cell the area-weighted mean of the
    classes it overlaps (the dasymetric census's exact area weights)."""
    grid = Grid(0.0, 0.0, 10.0, 5.0, 5.0)
    path = _tif(tmp_path / "lc.tif", np.array([[50, 30, 10]], dtype=np.uint8), x0=-2.5, y0=5.0, cell=5.0)
    ps = shelter_grid(shelter({"landcover": {"classes": TABLE}}), grid, path)
    np.testing.assert_allclose(ps, [[0.45, 0.25]], rtol=1e-12)



def test_raster_shelter_cells_partly_off_the_raster_take_outside_for_the_rest(tmp_path):
    """A P(S) raster of 1 and 0 (both valid) shifted 1 m east over a row of four 5 m cells, with
    ``outside`` 0.6: each cell is its covered share's area-weighted P(S) plus its uncovered share
    times 0.6: 0.8·1 + 0.2·0.6, 0.2·1 + 0.8·0, 0.2·0 + 0.8·0.6, and 0.6 off the raster."""
    grid = Grid(0.0, 0.0, 20.0, 5.0, 5.0)
    path = _tif(tmp_path / "ps.tif", np.array([[1.0, 0.0]]), x0=1.0, y0=5.0, cell=5.0)
    ps = shelter_grid(shelter({"raster": str(path), "outside": 0.6}), grid, path)
    np.testing.assert_allclose(ps, [[0.92, 0.2, 0.48, 0.6]], rtol=1e-12)

def test_rasterize_shelter_stage_writes_the_population_grid(tmp_path):
    write_raster(tmp_path / "pop.tif", np.full(GRID.shape, 1.0), GRID, units="persons per cell", description="t")
    src = _tif(tmp_path / "ps.tif", np.full((20, 20), 0.4), cell=100.0)
    rasterize_shelter({"population": tmp_path / "pop.tif", "source": str(src)}, {"raster": tmp_path / "s.tif"},
                      shelter={"raster": str(src)})
    ps, grid, tags = read_raster(tmp_path / "s.tif")
    assert grid == GRID and tags["shelter"] == "raster"
    np.testing.assert_allclose(ps, 0.4, rtol=1e-12)


def test_exposed_population_checks_the_grid(tmp_path):
    np.testing.assert_array_equal(exposed_population(np.full((2, 2), 2.0), np.array([[0, 0.5], [1, 0.25]])),
                                  [[2.0, 1.0], [0.0, 1.5]])
    write_raster(tmp_path / "s.tif", np.zeros((4, 4)), Grid(0.0, 0.0, 20.0, 20.0, 5.0), units="p", description="t")
    with pytest.raises(ValueError, match="is not the population's"):
        population_at_risk(np.ones(GRID.shape), GRID, shelter({"raster": "x"}), tmp_path / "s.tif")


# ---------------------------------------------------------------- the estimators


@pytest.fixture(scope="module")
def city(tmp_path_factory):
    """A small He city simulated with the constant 0.9 (``base.zarr``), with a uniform 0.9 and a
    two-zone P(S) raster on its grid."""
    d = tmp_path_factory.mktemp("shelter")
    pop = np.full(GRID.shape, 0.1)
    pop[100:200, 250:300] = 2.0
    write_raster(d / "population.tif", pop, GRID, units="persons per cell", description="test")
    write_raster(d / "uniform.tif", np.full(GRID.shape, 0.9), GRID, units="probability", description="P(S)")
    two = np.full(GRID.shape, 0.9)
    two[:, 200:] = 0.2  # east of x = 1000 m: mostly unsheltered
    write_raster(d / "two.tif", two, GRID, units="probability", description="P(S)")
    dest = np.array([[1600.0, 1300.0], [700.0, 400.0], [1200.0, 1700.0]])
    write_straight_paths(d, HUB, dest)
    write_od_and_wind(d, dest, [500.0, 800.0, 200.0])
    cfg = config_subset(validate_config({"simulation": {"he_runs_per_second": 2}}), HE_SIM_KEYS)
    inputs = {"paths": d / "paths.gpkg", "od": d / "od.parquet", "population": d / "population.tif",
              "wind": d / "wind.parquet"}
    simulate_he_ratio(inputs, {"store": d / "base.zarr"}, cfg=cfg, ratio="1-1")
    return d, cfg, inputs, pop, two


def _spatial(cfg, name):
    return {**cfg, "model": {**cfg["model"], "shelter": {"raster": name}}}


def _arrays(path):
    root = store.open_store(path)
    return {k: root[k][:] for k in ("cgrf", "cgrf_var", "fn", "log1m_ir", "sum_ir", "group_ir", "p_crash")}


def test_uniform_raster_equals_the_constant_on_he_paths(city):
    d, cfg, inputs, _, _ = city
    simulate_he_ratio({**inputs, "shelter": d / "uniform.tif"}, {"store": d / "uniform.zarr"},
                      cfg=_spatial(cfg, "uniform.tif"), ratio="1-1")
    a, b = _arrays(d / "base.zarr"), _arrays(d / "uniform.zarr")
    assert a["cgrf"].min() > 0 and a["fn"][:, 0].min() > 0
    for name in ("cgrf", "cgrf_var", "fn"):
        np.testing.assert_allclose(b[name], a[name], rtol=1e-12, atol=0, err_msg=name)
    for name in ("log1m_ir", "sum_ir", "group_ir", "p_crash"):  # IR: no shelter, bit for bit
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)


def test_two_zone_raster_gives_the_closed_form_cgrf(city):
    """CGRf_i = P(e|i)|A_i| mean_k[P(F_k) ρ(s_k)(1 − P_S(s_k))] over the stored runs; IR unchanged."""
    d, cfg, inputs, pop, two = city
    simulate_he_ratio({**inputs, "shelter": d / "two.tif"}, {"store": d / "two.zarr"},
                      cfg=_spatial(cfg, "two.tif"), ratio="1-1")
    base, var = store.open_store(d / "base.zarr"), store.open_store(d / "two.zarr")
    runs = {k: base["runs"][k][:] for k in base["runs"]}
    np.testing.assert_array_equal(var["runs"]["run_cell"][:], runs["run_cell"])  # the same descents
    m = cfg["model"]
    pf = p_fatality(runs["run_energy_j"], m["fatality_a_j"], m["fatality_b"])
    inside = runs["run_cell"] >= 0
    c = runs["run_cell"][inside]
    # the store's estimator (track: the density averaged over each run's piece of footprint)
    assert dict(var.attrs)["estimator"] == cfg["simulation"]["path_estimator"] == "track"
    # (a run failing in a hover, climb or descent: the density around it by its navigation error)
    K = base["n_runs"][:]
    path = runs["run_path"].astype(np.int64)
    k = np.arange(path.size) - np.concatenate([[0], np.cumsum(K)[:-1]])[path]
    sigma = m["nav_sigma_h_m"]
    dx, dy = nav_errors(cfg["seed"], base["flight_id"][:][path], k, sigma)
    x = pf * track_density(runs, pop * (1 - two) / GRID.cell_area, GRID, cfg["simulation"]["track_piece_m"],
                           sigma, dx, dy)
    expect = (p_crash(m["failure_rate_per_h"], base["duration_s"][:]) * base["planform_m2"][:]
              * np.bincount(runs["run_path"], weights=x, minlength=K.size) / K)
    np.testing.assert_allclose(var["cgrf"][:], expect, rtol=1e-9)  # the kernel's 7.2 σ truncation
    # both zones are hit, and the two-zone result lies between the uniform 0.9 and 0.2 ones
    assert {0.9, 0.2} <= set(np.unique(two.ravel()[c]))
    total = float(np.sum(var["weight"][:] * var["cgrf"][:]))
    total_09 = float(np.sum(base["weight"][:] * base["cgrf"][:]))
    assert total_09 < total < 8 * total_09
    for name in ("log1m_ir", "sum_ir", "group_ir"):
        np.testing.assert_array_equal(var[name][:], base[name][:], err_msg=name)


def test_reused_runs_take_the_exposed_population(city):
    """Stored runs hold impact cells: reusing the constant base's runs with the two-zone raster
    equals simulating with it, and a constant variant of the spatial store equals the constant base."""
    d, cfg, _, _, _ = city
    if not (d / "two.zarr").exists():
        pytest.skip("needs test_two_zone_raster_gives_the_closed_form_cgrf")
    reuse_experiment_runs({"base": d / "base.zarr", "population": d / "population.tif", "shelter": d / "two.tif"},
                          {"store": d / "reused_two.zarr"}, cfg=_spatial(cfg, "two.tif"), values={})
    a, b = _arrays(d / "two.zarr"), _arrays(d / "reused_two.zarr")
    for name in a:
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)
    reuse_experiment_runs({"base": d / "two.zarr", "population": d / "population.tif"},
                          {"store": d / "reused_09.zarr"}, cfg=cfg, values={"shelter": 0.9})
    a, b = _arrays(d / "base.zarr"), _arrays(d / "reused_09.zarr")
    for name in a:
        np.testing.assert_array_equal(b[name], a[name], err_msg=name)


def test_blom_chunk_uniform_raster_equals_the_constant(tmp_path, city):
    d = city[0]
    r = np.random.default_rng(2)
    n = 12
    ang = r.uniform(0, 2 * np.pi, n)
    pd.DataFrame({"flight_id": np.arange(n), "dest_x_m": HUB[0] + 400 * np.cos(ang),
                  "dest_y_m": HUB[1] + 400 * np.sin(ang), "payload_kg": r.uniform(0.1, 1.0, n),
                  "ua_type": np.zeros(n, dtype=np.int64), "served": True, "wind_u120_ms": np.full(n, 2.0),
                  "wind_v120_ms": np.full(n, -1.0)}).to_parquet(tmp_path / "flights.parquet")
    cfg = validate_config({"model": {"runs_per_flight": 300}})
    cfg["scenario"]["hub_xy"] = HUB
    cfg = config_subset(cfg, BLOM_SIM_KEYS)
    inputs = {"flights": tmp_path / "flights.parquet", "population": d / "population.tif"}
    c = simulate_blom_chunk(inputs, {"store": tmp_path / "c.zarr"}, cfg=cfg, chunk=0)
    u = simulate_blom_chunk({**inputs, "shelter": d / "uniform.tif"}, {"store": tmp_path / "u.zarr"},
                            cfg=_spatial(cfg, "uniform.tif"), chunk=0)
    t = simulate_blom_chunk({**inputs, "shelter": d / "two.tif"}, {"store": tmp_path / "t.zarr"},
                            cfg=_spatial(cfg, "two.tif"), chunk=0)
    assert c.cgrf.min() > 0
    for name in ("cgrf", "cgrf_var", "fn"):
        np.testing.assert_allclose(getattr(u, name), getattr(c, name), rtol=1e-12, atol=0, err_msg=name)
    assert not np.allclose(t.cgrf, c.cgrf)
    for res in (u, t):
        for name in ("log1m_ir", "sum_ir", "group_ir", "sum_pf", "n_outside"):
            np.testing.assert_array_equal(getattr(res, name), getattr(c, name), err_msg=name)


def test_the_kernel_sees_the_exposed_population(city):
    """simulate_chunk with the population and P(S) 0.9 against the exposed population and 0."""
    from uastpr.physics.profile import build_straight_profiles
    from uastpr.risk.simulate import simulate_chunk

    cfg = validate_config({"model": {"runs_per_flight": 200}})
    params = model_params(cfg)
    ua = ua_types(cfg)
    prof = build_straight_profiles(HUB, np.array([1500.0, 700.0]), np.array([1200.0, 600.0]), np.array([0.5, 1.0]),
                                   ua, heights(cfg["profile"]), np.array([0, 0]))
    pop = city[3]
    args = (np.array([1, 2]), np.ones(2), np.full(2, ua[0].frontal_area_m2), np.full(2, ua[0].planform_area_m2))
    a = simulate_chunk(prof, *args, pop, GRID, params, 5, wind_u=np.zeros(2), wind_v=np.zeros(2))
    b = simulate_chunk(prof, *args, exposed_population(pop, np.full(GRID.shape, 0.9)), GRID,
                       dataclasses.replace(params, shelter_probability=0.0), 5, wind_u=np.zeros(2), wind_v=np.zeros(2))
    np.testing.assert_allclose(b.cgrf, a.cgrf, rtol=1e-12)
    np.testing.assert_allclose(b.fn, a.fn, rtol=1e-12)
    np.testing.assert_array_equal(b.sum_ir, a.sum_ir)


#: The He city's per-path CGRf, P(N ≥ 1) and Σ IR as the code before model.shelter computed them
#: (commit 984e404, model.shelter_probability: 0.9), exact (float.hex).
BEFORE = {"cgrf": ("0x1.5ace7476a0dc5p-25", "0x1.93bc404eab35cp-28", "0x1.ad315a088df65p-28"),
          "fn1": ("0x1.596e3172a8dd0p-25", "0x1.93a59a53df0bcp-28", "0x1.ad195b59f737ep-28"),
          "sum_ir": "0x1.d1f02b938b53bp-11"}


def test_constant_reproduces_the_code_before_model_shelter(city):
    """The histogram estimator (the papers', ``simulation.path_estimator: histogram``) of the estimator
    core gives the He city's numbers of the code before it, bit for bit."""
    d, cfg, inputs, _, _ = city
    hist = {**cfg, "simulation": {**cfg["simulation"], "path_estimator": "histogram"}}
    simulate_he_ratio(inputs, {"store": d / "histogram.zarr"}, cfg=hist, ratio="1-1")
    a = _arrays(d / "histogram.zarr")
    assert [float(x).hex() for x in a["cgrf"]] == list(BEFORE["cgrf"])
    assert [float(x).hex() for x in a["fn"][:, 0]] == list(BEFORE["fn1"])
    assert float(a["sum_ir"].sum()).hex() == BEFORE["sum_ir"]
