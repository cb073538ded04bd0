"""The rule functions the workflow runs (uastpr.stages), called as the scripts call them.

A He simulation of a small city through ``simulate_he_ratio``, its reduction through
``reduce_he_variant``, and Experiment III variants through ``reuse_he_runs``: a variant of
the failure rate or the shelter reuses the stored runs and scales CGR exactly as the model
says; one with unchanged parameters reproduces the base store bit for bit.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from he_case import write_od_and_wind, write_straight_paths

from uastpr.config import config_subset, validate_config
from uastpr.io import read_json, write_raster
from uastpr.physics.grid import Grid
from uastpr.risk import store
from uastpr.risk.simulate import p_crash
from uastpr.settings import (
    HE_SENSITIVITY_PARAMETERS,
    HE_SENSITIVITY_RESIMULATED,
    HE_SENSITIVITY_REUSED,
    he_ua_type,
    sensitivity_is_base,
)
from uastpr.stages.experiment import reuse_experiment_runs
from uastpr.stages.indicators import reduce_he_variant
from uastpr.stages.keys import HE_SIM_KEYS, REDUCE_KEYS
from uastpr.stages.simulate import reuse_he_runs, simulate_he_ratio, simulate_he_sensitivity

GRID = Grid(0.0, 0.0, 2000.0, 2000.0, 5.0)
HUB = [1000.0, 1000.0]


@pytest.fixture(scope="module")
def he_inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("he")
    pop = np.full(GRID.shape, 0.1)
    pop[100:200, 250:300] = 2.0
    write_raster(d / "population.tif", pop, GRID, units="persons per cell", description="test")
    dest = np.array([[1600.0, 1300.0], [700.0, 400.0], [1200.0, 1700.0]])
    write_straight_paths(d, HUB, dest)
    write_od_and_wind(d, dest, [500.0, 800.0, 200.0])
    cfg = validate_config({"simulation": {"he_runs_per_second": 2}})
    sim_cfg = config_subset(cfg, HE_SIM_KEYS)
    base = {"paths": d / "paths.gpkg", "od": d / "od.parquet", "population": d / "population.tif",
            "wind": d / "wind.parquet"}
    simulate_he_ratio(base, {"store": d / "base.zarr"}, cfg=sim_cfg, ratio="1-1")
    return d, cfg, sim_cfg


def _reduce(d, name, cfg):
    out = {k: d / f"{name}_{f}" for k, f in (("ir_tif", "ir.tif"), ("ir_zarr", "ir.zarr"), ("table", "t.parquet"),
                                             ("indicators", "ind.json"), ("contours", "c.gpkg"))}
    reduce_he_variant({"store": d / f"{name}.zarr", "population": d / "population.tif"}, out,
                      cfg={**config_subset(cfg, REDUCE_KEYS), "scenario": {"hub_xy": HUB}}, service_radius_m=900.0)
    return read_json(out["indicators"]), pd.read_parquet(out["table"])


def test_sensitivity_parameters_split_into_reused_and_resimulated():
    assert set(HE_SENSITIVITY_REUSED) | set(HE_SENSITIVITY_RESIMULATED) == set(HE_SENSITIVITY_PARAMETERS)
    assert set(HE_SENSITIVITY_REUSED) == {"failure_rate_per_h", "fatality_a_j", "fatality_b"}
    assert set(HE_SENSITIVITY_RESIMULATED) == {"cd_mean", "frontal_area_m2", "wind_speed_factor"}


def test_he_simulation_reduces_to_its_stored_estimates(he_inputs):
    d, cfg, _ = he_inputs
    ind, table = _reduce(d, "base", cfg)
    root = store.open_store(d / "base.zarr")
    assert list(table["flight_id"]) == [10, 11, 12]
    assert ind["annual_cgr"] == pytest.approx(float(np.sum(root["weight"][:] * root["cgrf"][:])), rel=1e-12)
    assert ind["n_flights"] == 1500 and ind["n_runs"] == int(root["n_runs"][:].sum()) > 0
    assert ind["annual_cgr"] > 0


def test_failure_rate_variant_scales_cgr_by_p_crash(he_inputs):
    d, cfg, sim_cfg = he_inputs
    lam0, lam1 = cfg["model"]["failure_rate_per_h"], 1.5e-3
    reuse_he_runs({"base": d / "base.zarr", "population": d / "population.tif"}, {"store": d / "lam.zarr"},
                  cfg=sim_cfg, param="failure_rate_per_h", value=str(lam1))
    base = store.open_store(d / "base.zarr")
    var = store.open_store(d / "lam.zarr")
    T = base["duration_s"][:]
    np.testing.assert_allclose(var["cgrf"][:], base["cgrf"][:] * p_crash(lam1, T) / p_crash(lam0, T), rtol=1e-12)
    with pytest.raises(ValueError, match="re-simulated"):
        reuse_he_runs({"base": d / "base.zarr", "population": d / "population.tif"}, {"store": d / "x.zarr"},
                      cfg=sim_cfg, param="cd_mean", value="0.4")


def test_reused_runs_with_unchanged_model_equal_the_base(he_inputs):
    d, cfg, sim_cfg = he_inputs
    reuse_experiment_runs({"base": d / "base.zarr", "population": d / "population.tif"}, {"store": d / "same.zarr"},
                          cfg=sim_cfg, values={"shelter": cfg["model"]["shelter"]})
    a, b = store.open_store(d / "base.zarr"), store.open_store(d / "same.zarr")
    for name in ("cgrf", "cgrf_var", "fn", "log1m_ir", "sum_ir", "p_crash"):
        np.testing.assert_array_equal(a[name][:], b[name][:], err_msg=name)
    # a shelter of 0.8 instead of 0.9 doubles every CGRf (factor 1 − P(S))
    half = dict(sim_cfg, model={**sim_cfg["model"], "shelter": 0.8})
    reuse_experiment_runs({"base": d / "base.zarr", "population": d / "population.tif"}, {"store": d / "s8.zarr"},
                          cfg=half, values={"shelter": 0.8})
    np.testing.assert_allclose(store.open_store(d / "s8.zarr")["cgrf"][:], 2 * a["cgrf"][:], rtol=1e-12)


def test_a_sensitivity_value_of_the_config_simulates_the_base_bit_for_bit(he_inputs):
    """The workflow takes the volume-sweep ratio's files for an Experiment III value equal to the
    config's (sensitivity_is_base): that variant's simulation is the ratio's, every array the same."""
    d, cfg, sim_cfg = he_inputs
    cd = cfg["model"]["cd_mean"]
    assert sensitivity_is_base(cfg, "cd_mean", cd) and sensitivity_is_base(sim_cfg, "cd_mean", float(f"{cd:g}"))
    assert not sensitivity_is_base(cfg, "cd_mean", cd + 0.1)
    frontal = he_ua_type(cfg)[1].frontal_area_m2
    assert sensitivity_is_base(cfg, "frontal_area_m2", frontal) and not sensitivity_is_base(cfg, "frontal_area_m2", 0.4)
    assert sensitivity_is_base(cfg, "fatality_b", cfg["model"]["fatality_b"])
    inputs = {"paths": d / "paths.gpkg", "od": d / "od.parquet", "population": d / "population.tif",
              "wind": d / "wind.parquet"}
    simulate_he_sensitivity(inputs, {"store": d / "cd.zarr"}, cfg=sim_cfg, ratio=cfg["demand"]["he"]["volume_sweep_ratio"],
                            param="cd_mean", value=f"{cd:g}")
    a, b = store.open_store(d / "base.zarr"), store.open_store(d / "cd.zarr")
    for name in ("cgrf", "cgrf_var", "fn", "log1m_ir", "sum_ir", "group_ir", "flight_id", "n_runs"):
        np.testing.assert_array_equal(a[name][:], b[name][:], err_msg=name)
    for name in a["runs"]:
        np.testing.assert_array_equal(a["runs"][name][:], b["runs"][name][:], err_msg=name)


def test_he_wind_hours_follow_the_shear_exponent():
    """The hours a He run draws come from the measured record with the config's α: the
    table's own α reproduces its 120 m winds (rotated into the grid) exactly, another α scales
    them by 12^Δα."""
    from conftest import KNMI_RAW
    from uastpr.inputs.wind import ingest_knmi, rotate_to_grid
    from uastpr.planning.demand import eligible_hours
    from uastpr.stages.simulate import he_wind_hours

    table, _ = ingest_knmi(KNMI_RAW, seed=1, measurement_height_m=10.0, shear_exponent=0.27, cutoff_speed_ms=10.0)
    table = rotate_to_grid(table, -0.81)
    wind_cfg = {"measurement_height_m": 10.0, "shear_exponent": 0.27, "cutoff_speed_ms": 10.0}
    np.testing.assert_array_equal(he_wind_hours(table, wind_cfg),
                                  table[["u120_ms", "v120_ms"]].to_numpy()[eligible_hours(table, None)])
    hours = he_wind_hours(table, {**wind_cfg, "shear_exponent": 0.17})
    speed10 = table["speed10_ms"].to_numpy()
    ok = speed10 * 12 ** 0.17 <= 10.0
    assert len(hours) == ok.sum() > len(he_wind_hours(table, wind_cfg))
    np.testing.assert_allclose(np.hypot(*hours.T), speed10[ok] * 12 ** 0.17, rtol=1e-12)


def test_schema_text_names_the_same_reuse_split():
    """The schema's description of He Experiment III says which parameters reuse runs: the
    same split as the code derives from uastpr.risk.reuse.REUSABLE_MODEL_KEYS."""
    from uastpr.config import load_schema

    he = load_schema()["properties"]["demand"]["properties"]["he"]["properties"]
    reuse_part, _, resim_part = he["sensitivity"]["description"].partition("reuse the stored crash runs")
    assert {p for p in HE_SENSITIVITY_PARAMETERS if p in reuse_part} == set(HE_SENSITIVITY_REUSED)
    assert {p for p in HE_SENSITIVITY_PARAMETERS if p in resim_part} == set(HE_SENSITIVITY_RESIMULATED)
