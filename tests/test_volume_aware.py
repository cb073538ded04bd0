"""The volume-aware stage (uastpr.stages.volume_aware) on a small synthetic city: the surrogate
plan keeps its caps, the plan GeoPackage has the paths_io layout, a one-candidate-per-OD plan
flown with the ratio's own keys reproduces that ratio's simulation and indicators exactly, fresh
keys draw other runs, and ``snakemake -n volume_aware`` resolves on the quick config."""

from __future__ import annotations

import json

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
import shapely
from he_case import write_od_and_wind

from conftest import QUICK, snakemake
from uastpr import CRS
from uastpr.config import config_subset, validate_config
from uastpr.io import read_json, write_raster
from uastpr.physics.grid import Grid
from uastpr.planning import volume_plan as vp
from uastpr.planning.paths_io import read_paths
from uastpr.risk import store
from uastpr.risk.indicators import cgr_threshold
from uastpr.settings import estimator_model
from uastpr.stages.indicators import reduce_he_variant
from uastpr.stages.keys import HE_SIM_KEYS, REDUCE_KEYS
from uastpr.stages.simulate import simulate_he_ratio
from uastpr.stages.volume_aware import plan_volume_aware, simulate_volume_aware
from uastpr.studies.volume_aware import PLAN_RATIO, PLANS, plan_rows

GRID = Grid(0.0, 0.0, 2000.0, 2000.0, 5.0)
HUB = [1000.0, 1000.0]
RATIOS = ["0:1", "1:0"]


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """Three OD pairs, each with a straight path (0:1) and a dog-leg round a dense block (1:0),
    both simulated at 5 runs/s."""
    d = tmp_path_factory.mktemp("va")
    pop = np.full(GRID.shape, 0.05)
    pop[130:180, 230:330] = 3.0  # a dense block at y 1100–1350 m, x 1150–1650 m: under the straight paths
    write_raster(d / "population.tif", pop, GRID, units="persons per cell", description="test")
    dest = np.array([[1600.0, 1250.0], [1500.0, 1500.0], [700.0, 400.0]])
    via = np.array([[1300.0, 700.0], [900.0, 1500.0], [500.0, 900.0]])
    rows = []
    for ratio, mid in (("0:1", None), ("1:0", via)):
        for i, p in enumerate(dest):
            pts = [HUB, list(p)] if mid is None else [HUB, list(mid[i]), list(p)]
            g = shapely.LineString(pts)
            rows.append({"dest_id": 10 + i, "ratio": ratio, "length_m": g.length, "risk_integral": 0.0,
                         "n_waypoints": len(pts), "geometry": g})
    gpd.GeoDataFrame(rows, geometry="geometry", crs=CRS).to_file(d / "paths.gpkg", layer="paths", driver="GPKG",
                                                                 engine="pyogrio")
    write_od_and_wind(d, dest, [15000.0, 20000.0, 10000.0])
    cfg = validate_config({"simulation": {"he_runs_per_second": 5}})
    inputs = {"paths": d / "paths.gpkg", "od": d / "od.parquet", "population": d / "population.tif",
              "wind": d / "wind.parquet"}
    for r in RATIOS:
        simulate_he_ratio(inputs, {"store": d / f"{r.replace(':', '-')}.zarr"}, cfg=config_subset(cfg, HE_SIM_KEYS),
                          ratio=r.replace(":", "-"))
    stores = [str(d / f"{r.replace(':', '-')}.zarr") for r in RATIOS]
    settings = {**cfg["volume_aware"], "hub_zone_m": 50.0, "cgr_cap_ratio": None, "residents_cap_ratio": None,
                "start_ratio": "1:0", "cgr_prices": [1e3, 1e4]}
    outputs = {"base": d / "base.gpkg", "max_volume": d / "max.gpkg", "surrogate": d / "surrogate.json"}
    sur = plan_volume_aware({**inputs, "stores": stores}, outputs, cfg=cfg, ratios=RATIOS, hub_xy=HUB,
                            settings=settings)
    return {"dir": d, "cfg": cfg, "inputs": inputs, "stores": stores, "settings": settings, "sur": sur,
            "outputs": outputs}


def test_surrogate_plan_keeps_its_caps_and_beats_the_start(case):
    sur, caps = case["sur"], case["sur"]["caps"]
    base, start, short = sur["base"], sur["ratios"]["1:0"], sur["ratios"]["0:1"]
    # the straight paths cross the block: least area, CGR above the criterion; the dog-legs below it
    assert caps["annual_cgr"] == pytest.approx(cgr_threshold(), rel=1e-12)
    assert short["annual_cgr"] > caps["annual_cgr"] > start["annual_cgr"]
    assert short["area_km2"] < start["area_km2"]
    # the plan moves flights onto the straight paths as far as the cap allows
    assert base["annual_cgr"] <= caps["annual_cgr"] * (1 + 1e-9)
    assert short["area_km2"] <= base["area_km2"] < start["area_km2"]
    with open(case["outputs"]["surrogate"]) as fh:
        assert json.load(fh)["base"]["area_km2"] == pytest.approx(base["area_km2"], rel=1e-12)


def test_plan_geopackage_has_the_paths_layout(case):
    gdf = read_paths(case["outputs"]["base"], PLAN_RATIO)
    assert {"dest_id", "ratio", "length_m", "risk_integral", "n_waypoints", "candidate", "share",
            "flights_per_year", "flight_id"} <= set(gdf.columns)
    share = gdf.groupby("dest_id")["share"].sum()
    assert share.to_numpy() == pytest.approx(np.ones(3), abs=1e-12)
    assert gdf.groupby("dest_id")["flights_per_year"].sum().to_numpy() == pytest.approx([15000, 20000, 10000])
    assert np.all(gdf["share"] > 0)
    assert np.allclose(gdf["share"] * 4, np.round(gdf["share"] * 4))  # the lattice of share_steps = 4
    slot = gdf["candidate"].map({r: i for i, r in enumerate(RATIOS)}).to_numpy()
    assert np.array_equal(gdf["flight_id"], gdf["dest_id"] + 10 ** 9 * (1 + slot))
    top = case["sur"]["max_volume"]
    assert top["max_volume_factor"] >= max(case["sur"]["ratios"][r]["max_volume_factor"] for r in RATIOS) * (1 - 1e-6)


def _reduce(cfg, d, name, population, tag=""):
    out = {k: d / f"{name}{tag}.{ext}" for k, ext in (("ir_tif", "tif"), ("ir_zarr", "ir.zarr"), ("table", "parquet"),
                                                 ("indicators", "json"), ("contours", "gpkg"))}
    reduce_he_variant({"store": d / f"{name}.zarr", "population": population}, out,
                      cfg={**config_subset(cfg, REDUCE_KEYS), "scenario": {"hub_xy": HUB}}, service_radius_m=900.0)
    return read_json(out["indicators"])


def test_one_candidate_plan_with_the_ratios_keys_reproduces_it(case):
    d, cfg = case["dir"], case["cfg"]
    cands, w, dest, _ = vp.candidates_from_stores(dict(zip(RATIOS, case["stores"])), GRID, estimator_model(cfg))
    paths = read_paths(case["inputs"]["paths"])
    gdf = plan_rows(paths, cands, dest, (cands.name == "1:0").astype(float), w, RATIOS, key_offset=0)
    gdf.to_file(d / "one.gpkg", layer="paths", driver="GPKG", engine="pyogrio")
    sim = config_subset(cfg, HE_SIM_KEYS)
    simulate_volume_aware({"plan": d / "one.gpkg", "population": case["inputs"]["population"],
                           "wind": case["inputs"]["wind"]}, {"store": d / "one.zarr"}, cfg=sim, plan="base")
    a, b = store.open_store(d / "one.zarr"), store.open_store(d / "1-0.zarr")
    for k in ("flight_id", "weight", "cgrf", "cgrf_var", "log1m_ir", "sum_ir"):
        assert np.array_equal(a[k][:], b[k][:]), k
    assert np.array_equal(a["runs"]["run_cell"][:], b["runs"]["run_cell"][:])
    ia, ib = _reduce(cfg, d, "one", case["inputs"]["population"]), _reduce(cfg, d, "1-0", case["inputs"]["population"])
    assert ia["annual_cgr"] == ib["annual_cgr"]
    assert ia["contours"] == ib["contours"]


def test_fresh_keys_draw_other_runs(case):
    d, cfg = case["dir"], case["cfg"]
    cands, w, dest, _ = vp.candidates_from_stores(dict(zip(RATIOS, case["stores"])), GRID, estimator_model(cfg))
    paths = read_paths(case["inputs"]["paths"])
    gdf = plan_rows(paths, cands, dest, (cands.name == "1:0").astype(float), w, RATIOS, key_offset=10 ** 9)
    gdf.to_file(d / "fresh.gpkg", layer="paths", driver="GPKG", engine="pyogrio")
    simulate_volume_aware({"plan": d / "fresh.gpkg", "population": case["inputs"]["population"],
                           "wind": case["inputs"]["wind"]}, {"store": d / "fresh.zarr"},
                          cfg=config_subset(cfg, HE_SIM_KEYS), plan="base")
    a, b = store.open_store(d / "fresh.zarr"), store.open_store(d / "1-0.zarr")
    assert np.array_equal(a["n_runs"][:], b["n_runs"][:])
    assert not np.array_equal(a["runs"]["run_cell"][:], b["runs"]["run_cell"][:])
    # the same paths: the CGR agrees within the two estimates' Monte Carlo errors
    ca, cb = float(np.sum(a["weight"][:] * a["cgrf"][:])), float(np.sum(b["weight"][:] * b["cgrf"][:]))
    se = np.sqrt(np.sum(a["weight"][:] ** 2 * (a["cgrf_var"][:] + b["cgrf_var"][:])))
    assert abs(ca - cb) < 5 * se


def test_two_rows_with_one_key_are_refused(case):
    cands, w, dest, _ = vp.candidates_from_stores(dict(zip(RATIOS, case["stores"])), GRID, estimator_model(case["cfg"]))
    paths = read_paths(case["inputs"]["paths"])
    with pytest.raises(ValueError, match="share a flight id"):
        plan_rows(paths, cands, dest, np.full(cands.od.size, 0.5), w, RATIOS, key_offset=0)


def test_dry_run_resolves_on_the_quick_config(tmp_path):
    proc = snakemake("-n", "volume_aware", "--configfile", str(QUICK), "-d", str(tmp_path))
    for rule in ("plan_volume_aware", "simulate_volume_aware", "reduce_volume_aware", "summarize_volume_aware"):
        assert rule in proc.stdout


def test_summary_agrees_with_the_reduction_and_reestimates_old_stores(case, monkeypatch):
    from uastpr.stages import volume_aware as va

    d, cfg = case["dir"], case["cfg"]
    pop_path = case["inputs"]["population"]
    sim = config_subset(cfg, HE_SIM_KEYS)
    for name in PLANS:
        simulate_volume_aware({"plan": case["outputs"][name], "population": pop_path, "wind": case["inputs"]["wind"]},
                              {"store": d / f"va_{name}.zarr"}, cfg=sim, plan=name)
    inds = {r: _reduce(cfg, d, r.replace(":", "-"), pop_path, "_s") for r in RATIOS}
    va_inds = {name: _reduce(cfg, d, f"va_{name}", pop_path) for name in PLANS}
    inputs = {"population": pop_path, "paths": case["inputs"]["paths"], "surrogate": case["outputs"]["surrogate"],
              "ratio_stores": case["stores"],
              "ratio_indicators": [str(d / f"{r.replace(':', '-')}_s.json") for r in RATIOS]}
    for name in PLANS:
        inputs.update({f"{name}_plan": case["outputs"][name], f"{name}_store": d / f"va_{name}.zarr",
                       f"{name}_indicators": d / f"va_{name}.json"})
    out = {k: d / f"sum_{k}.{ext}" for k, ext in (("table", "csv"), ("surrogate_error", "csv"), ("volume", "csv"),
                                                   ("figure", "png"), ("paths_map", "png"))}
    rows = va.summarize_volume_aware(inputs, out, cfg=cfg, ratios=RATIOS, hub_xy=HUB, settings=case["settings"],
                                     packages_per_person=1.0, label="test")
    # the summary's whole-grid area, residents and intervals are the reduction's contour at 1e-6
    for key, ind in [*inds.items(), *((f"volume_aware_{k}", v) for k, v in va_inds.items())]:
        c = ind["contours"][0]
        assert rows[key]["annual_cgr"] == ind["annual_cgr"]
        assert rows[key]["area_km2"] == pytest.approx(c["area_km2"], rel=1e-12)
        assert rows[key]["residents"] == pytest.approx(c["residents"], rel=1e-12)
        assert rows[key]["area_km2_ci95"] == pytest.approx(c["area_km2_ci95"], rel=1e-9)
    table = pd.read_csv(out["table"])
    assert list(table["plan"]) == [*RATIOS, "volume_aware_base", "volume_aware_max_volume"]
    err = pd.read_csv(out["surrogate_error"])
    assert set(err["indicator"]) == {"annual_cgr", "area_km2", "residents", "max_volume_factor"}
    vol = pd.read_csv(out["volume"])
    best = max(rows[r]["max_volume_factor"] for r in RATIOS)
    assert vol["max_volume_factor"].iloc[0] == pytest.approx(best, rel=1e-12)
    assert out["figure"].stat().st_size > 0 and out["paths_map"].stat().st_size > 0
    # an older store without replicate grids: re-estimated from its runs, the same grids
    pop, grid, _ = va.read_raster(pop_path)
    ir, sum_ir, groups = va.store_grids(case["stores"][0], pop, grid, cfg)
    root = store.open_store(case["stores"][0])
    monkeypatch.setattr(store, "open_store", lambda p: _NoGroups(root))
    ir2, sum_ir2, groups2 = va.store_grids(case["stores"][0], pop, grid, cfg)
    np.testing.assert_allclose(groups2, groups, rtol=1e-12, atol=1e-30)
    np.testing.assert_allclose(sum_ir2, sum_ir, rtol=1e-12, atol=1e-30)
    np.testing.assert_allclose(ir2, ir, rtol=1e-12, atol=1e-30)


class _NoGroups:
    """A store seen without its ``group_ir`` (as one written before the replicate groups)."""

    def __init__(self, root):
        self.root = root

    def __contains__(self, name):
        return name != "group_ir" and name in self.root

    def __getitem__(self, name):
        return self.root[name]

    @property
    def attrs(self):
        return self.root.attrs


@pytest.mark.parametrize("estimator", ["track", "histogram"])
def test_surrogate_ir_is_the_stores_ir_for_a_gliding_ua(tmp_path, case, estimator):
    """The planner's surrogate scores a store's runs as the store's own estimator does, a glide's
    crash area included: summed over a store's paths with their flights a year, the surrogate's
    IR per cell is the store's IR (sum form).  (Before the estimator core the surrogate dropped
    the crash area of a gliding impact.)"""
    cfg = validate_config({"simulation": {"he_runs_per_second": 5, "path_estimator": estimator},
                           "ua_types": [{**validate_config({})["ua_types"][0],
                                         "descent_modes": {"ballistic": 0.3, "gliding": 0.7},
                                         "glide": {"airspeed_ms": 14.0, "glide_ratio": 8.0}}]})
    path = tmp_path / "glide.zarr"
    simulate_he_ratio(case["inputs"], {"store": path}, cfg=config_subset(cfg, HE_SIM_KEYS), ratio="0-1")
    root = store.open_store(path)
    af = root["runs"]["run_area_factor"][:]
    assert np.mean(af != 1.0) > 0.5  # most runs glide, with their own crash area
    cands, weight, dest, index = vp.candidates_from_stores({"0:1": str(path)}, GRID, estimator_model(cfg))
    w = root["weight"][:]
    surrogate = np.asarray(cands.ir.T @ w[index]).reshape(GRID.shape)
    np.testing.assert_allclose(surrogate, root["sum_ir"][:], rtol=1e-12, atol=1e-24)


def test_volume_aware_monte_carlo_takes_the_population_at_risk(tmp_path, case):
    """A spatial shelter of the constant everywhere gives the volume-aware plan's Monte Carlo the
    constant's CGR: the stage reads the exposed population, as every other simulation does."""
    d = case["dir"]
    write_raster(tmp_path / "uniform.tif", np.full(GRID.shape, 0.9), GRID, units="probability", description="P(S)")
    cfg = config_subset(case["cfg"], HE_SIM_KEYS)
    spatial = {**cfg, "model": {**cfg["model"], "shelter": {"raster": "uniform.tif"}}}
    ins = {"plan": case["outputs"]["base"], "population": d / "population.tif", "wind": d / "wind.parquet"}
    simulate_volume_aware(ins, {"store": tmp_path / "const.zarr"}, cfg=cfg, plan="base")
    simulate_volume_aware({**ins, "shelter": tmp_path / "uniform.tif"}, {"store": tmp_path / "spatial.zarr"},
                          cfg=spatial, plan="base")
    a, b = store.open_store(tmp_path / "const.zarr"), store.open_store(tmp_path / "spatial.zarr")
    assert a["cgrf"][:].min() > 0
    np.testing.assert_allclose(b["cgrf"][:], a["cgrf"][:], rtol=1e-12)
