"""Risk profile along a route (uastpr.risk.route_profile, rule profile_he_routes)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
from shapely.geometry import LineString, Point

from uastpr.config import validate_config
from uastpr.physics.fatality import p_fatality
from uastpr.physics.grid import Grid
from uastpr.physics.profile import build_profiles, build_straight_profiles, reference_state
from uastpr.risk import route_profile as rp
from uastpr.risk.simulate import crash_runs, simulate_chunk
from uastpr.settings import heights, model_params, ua_types

CFG = validate_config({})
SMALL = ua_types(CFG)[0]
GRID = Grid(0.0, 0.0, 6000.0, 4000.0, 5.0)
HUB = (1000.0, 2000.0)


def _params(**kw):
    return dataclasses.replace(model_params(CFG), **kw)


def _x(runs, pop, params):
    """X_k = P(F_k) ρ(s_k) of crash_runs' table (as the kernel scores it)."""
    cell = runs["cell"].to_numpy()
    dens = np.where(cell >= 0, pop.ravel()[np.maximum(cell, 0)] / GRID.cell_area, 0.0)
    return p_fatality(runs["energy_j"].to_numpy(), params.fatality_a_j, params.fatality_b) * dens


def test_failure_times_are_the_kernels():
    """With no navigation or velocity error the failure state is the nominal state at t_k."""
    params = _params(nav_sigma_h_m=0.0, nav_sigma_v_m=0.0, vel_sigma_h_ms=0.0, vel_sigma_v_ms=0.0, runs_per_flight=300)
    line = np.array([HUB, (1800.0, 2600.0), (2600.0, 2500.0)])
    prof = build_profiles([line], np.array([1.0]), SMALL, heights(CFG["profile"]))
    runs = crash_runs(prof, 0, 17, 0.1, 1.1, np.zeros(GRID.shape), GRID, params, 9)
    t = rp.failure_times(9, [17], prof.duration, [300])
    assert t.shape == (300,) and np.all((t > 0) & (t < prof.duration[0]))
    nominal = np.array([prof.state_at(0, tk)[:2] for tk in t])
    np.testing.assert_allclose(runs[["x0_m", "y0_m"]].to_numpy(), nominal, rtol=0, atol=1e-9)
    # another flight id draws other times
    assert not np.allclose(rp.failure_times(9, [18], prof.duration, [300]), t)


def test_track_distance_is_the_distance_along_the_path():
    """Against the slow reference profile: the nominal point at t, projected on the polyline."""
    line = np.array([HUB, (1500.0, 2400.0), (1500.0, 3100.0), (900.0, 3300.0)])
    prof = build_profiles([line], np.array([1.5]), SMALL, heights(CFG["profile"]))
    T = float(prof.duration[0])
    t = np.linspace(0.0, T, 997)
    d = rp.track_distance(prof, 0, t)
    path = LineString(line)
    want = [path.project(Point(reference_state(line, 1.5, SMALL, heights(CFG["profile"]), tk)[:2])) for tk in t]
    np.testing.assert_allclose(d, want, atol=1e-6)
    assert d[0] == 0.0 and d[-1] == pytest.approx(0.0, abs=1e-6)
    assert d.max() == pytest.approx(path.length, abs=1e-9)


def test_bin_edges():
    np.testing.assert_array_equal(rp.bin_edges(350.0), [0, 100, 200, 300, 350])
    np.testing.assert_array_equal(rp.bin_edges(300.0), [0, 100, 200, 300])
    np.testing.assert_array_equal(rp.bin_edges(40.0), [0, 40])
    with pytest.raises(ValueError, match="must be > 0 m"):
        rp.bin_edges(0.0)


def test_shares_sum_to_one_and_contributions_to_the_kernels_cgrf():
    params = _params(runs_per_flight=4000)
    pop = np.random.default_rng(2).uniform(0.0, 1.0, GRID.shape)
    prof = build_straight_profiles(HUB, np.array([3400.0]), np.array([2900.0]), np.array([1.0]), SMALL, heights(CFG["profile"]))
    res = simulate_chunk(prof, np.array([5]), np.ones(1), np.array([0.1]), np.array([1.1]), pop, GRID, params, 4,
                         wind_u=np.array([2.0]), wind_v=np.array([-1.0]))
    runs = crash_runs(prof, 0, 5, 0.1, 1.1, pop, GRID, params, 4, wind_uv=(2.0, -1.0))
    x = _x(runs, pop, params)
    d = rp.track_distance(prof, 0, rp.failure_times(4, [5], prof.duration, [4000]))
    L = float(np.hypot(2400.0, 900.0))
    out = rp.profile_of_runs(d, x, L, p_crash=float(res.p_crash[0]), planform_m2=1.1,
                             shelter_probability=params.shelter_probability)
    assert out["bin_start_m"].size == 26 and out["bin_end_m"][-1] == L
    assert out["share"].sum() == pytest.approx(1.0, rel=1e-12)
    assert out["n_runs"].sum() == 4000
    assert out["cgrf"].sum() == pytest.approx(float(res.cgrf[0]), rel=1e-12)
    assert out["cgrf_route"][0] == pytest.approx(float(res.cgrf[0]), rel=1e-14)
    np.testing.assert_allclose(out["cgrf"] / out["cgrf_route"], out["share"], rtol=1e-12)
    # the delta-method standard error against its definition, bin by bin
    b = np.clip(np.searchsorted(out["bin_end_m"], d, side="right"), 0, out["share"].size - 1)
    for j in (0, 7, 25):
        slow = np.sqrt(np.sum((x * ((b == j) - out["share"][j])) ** 2)) / x.sum()
        assert out["share_se"][j] == pytest.approx(slow, rel=1e-9)


def test_uniform_population_level_cruise_is_flat():
    """Uniform population, a straight route whose cruise is level: every bin inside the cruise
    holds the same share within its Monte Carlo error; the hover bins at both ends hold more."""
    params = _params(runs_per_flight=40_000)
    pop = np.full(GRID.shape, 0.5)
    L = 3000.0
    prof = build_straight_profiles(HUB, np.array([HUB[0] + L]), np.array([HUB[1]]), np.array([1.0]), SMALL,
                                   heights(CFG["profile"]))
    runs = crash_runs(prof, 0, 3, 0.1, 1.1, pop, GRID, params, 21)
    assert (runs["cell"] >= 0).all()
    d = rp.track_distance(prof, 0, rp.failure_times(21, [3], prof.duration, [40_000]))
    out = rp.profile_of_runs(d, _x(runs, pop, params), L, p_crash=1e-4, planform_m2=1.1,
                             shelter_probability=params.shelter_probability)
    # climb and descent reach (m along the track) of both legs at this UA's speeds
    h = heights(CFG["profile"])
    climb = SMALL.cruise_speed_ms * (h.cruise_height_m + h.inbound_extra_height_m - h.hover_height_m)
    ramp = climb * max(1 / SMALL.ascent_speed_ms, 1 / SMALL.descent_speed_ms)
    inner = (out["bin_start_m"] >= ramp) & (out["bin_end_m"] <= L - ramp)
    assert inner.sum() >= 10
    s, se = out["share"][inner], out["share_se"][inner]
    mean = s.mean()
    assert np.all(np.abs(s - mean) < 4 * se), np.max(np.abs(s - mean) / se)
    chi2 = float(np.sum(((s - mean) / se) ** 2))
    assert chi2 < inner.sum() + 5 * np.sqrt(2 * inner.sum())     # no excess scatter over the MC error
    assert out["share"][0] > mean + 4 * out["share_se"][0]       # the hover climb and descent at the hub
    assert out["share"][-1] > mean + 4 * out["share_se"][-1]     # and at the destination


def test_route_profiles_of_stored_runs_equal_the_reuse_estimates():
    from uastpr.risk.estimator import estimate_runs as estimate_from_runs

    params = _params()
    lines = [np.array([HUB, (1600.0, 2500.0), (2500.0, 2500.0)]), np.array([HUB, (400.0, 1200.0)]),
             np.array([HUB, (2000.0, 1400.0), (3100.0, 900.0), (3300.0, 400.0)])]
    prof = build_profiles(lines, np.full(3, 1.0), SMALL, heights(CFG["profile"]))
    pop = np.random.default_rng(8).uniform(0.0, 0.6, GRID.shape)
    hours = np.array([[3.0, 1.0], [-2.0, 4.0]])
    ids = np.array([4, 9, 13])
    runs = [crash_runs(prof, i, ids[i], 0.1, 1.1, pop, GRID, params, 8, wind_hours_uv=hours) for i in range(3)]
    run_path = np.concatenate([np.full(len(r), i) for i, r in enumerate(runs)])
    cell = np.concatenate([r["cell"] for r in runs])
    energy = np.concatenate([r["energy_j"] for r in runs])
    K = np.array([len(r) for r in runs])
    model = {k: getattr(params, k) for k in ("failure_rate_per_h", "fatality_a_j", "fatality_b",
                                             "shelter_probability")}
    est = estimate_from_runs(run_path, cell, energy, 3, prof.duration, K, np.ones(3), np.full(3, 1.1), pop, GRID,
                             fn_max=2, **model)
    lengths = [LineString(pl).length for pl in lines]
    table = rp.route_profiles(prof, ["a", "b", "c"], ids, "1:1", lengths, run_path, cell, energy, ids, prof.duration,
                              K, np.full(3, 1.1), pop, GRID, seed=8, **model)
    assert list(table.columns) == list(rp.PROFILE_COLUMNS)
    g = table.groupby("route_id")
    np.testing.assert_allclose(g["cgrf"].sum().to_numpy(), est["cgrf"], rtol=1e-12)
    np.testing.assert_allclose(g["share"].sum().to_numpy(), 1.0, rtol=1e-12)
    np.testing.assert_array_equal(g["n_runs"].sum().to_numpy(), K)
    np.testing.assert_allclose(g["bin_end_m"].max().to_numpy(), lengths)
    assert (table.loc[table["route_id"] == "b", "dest_id"] == 9).all()
    # the profiles must be those the runs were flown on
    other = build_profiles([lines[1], lines[0], lines[2]], np.full(3, 1.0), SMALL, heights(CFG["profile"]))
    with pytest.raises(ValueError, match=r"path 0 \(route a\): profile duration"):
        rp.route_profiles(other, ["a", "b", "c"], ids, "1:1", lengths, run_path, cell, energy, ids, prof.duration,
                          K, np.full(3, 1.1), pop, GRID, seed=8, **model)
    with pytest.raises(ValueError, match="in path order with n_runs runs per path"):
        rp.route_profiles(prof, ["a", "b", "c"], ids, "1:1", lengths, run_path, cell, energy, ids, prof.duration,
                          K + 1, np.full(3, 1.1), pop, GRID, seed=8, **model)


def test_profile_he_routes_stage(tmp_path):
    """The rules' functions on a real He store: CSV sums equal the store's CGRf; the figure."""
    import geopandas as gpd

    from uastpr.io import write_raster
    from uastpr.outputs.figures_routes import route_profiles_figure
    from uastpr.risk import store
    from uastpr.stages.keys import PROFILE_KEYS
    from uastpr.stages.map import plot_route_profiles, profile_he_routes
    from uastpr.stages.simulate import chunk_from_runs, path_runs

    params = _params()
    lines = [np.array([HUB, (1600.0, 2500.0), (2500.0, 2500.0)]), np.array([HUB, (400.0, 1200.0)])]
    prof = build_profiles(lines, np.full(2, CFG["demand"]["he"]["payload_kg"]), SMALL, heights(CFG["profile"]))
    pop = np.random.default_rng(3).uniform(0.0, 0.6, GRID.shape)
    ids = np.array([2, 5])
    K = np.ceil(prof.duration * 2.0 - 1e-9).astype(int)
    runs = [path_runs(prof, i, ids[i], SMALL, pop, GRID, params, CFG["seed"], None, 0, K[i]) for i in range(2)]
    per_run = {k: np.concatenate([r[k] for r in runs]) for k in runs[0]}
    per_run["run_path"] = np.concatenate([np.full(K[i], i, dtype=np.int32) for i in range(2)])
    per_path = {"flight_id": ids, "weight": np.array([120.0, 40.0]), "duration_s": prof.duration,
                "n_runs": K, "planform_m2": np.full(2, SMALL.planform_area_m2),
                "ua_type": np.zeros(2, dtype=np.int8)}
    res = chunk_from_runs(per_run, per_path, pop, GRID, CFG)
    store.write_chunk(res, tmp_path / "sim.zarr", GRID, extra={k: per_path[k] for k in ("ua_type", "planform_m2")},
                      attrs={"ratio": "1:1", "kind": "he2022"}, runs=per_run)
    gpd.GeoDataFrame({"dest_id": ids, "ratio": "1:1", "length_m": [LineString(pl).length for pl in lines]},
                     geometry=[LineString(pl) for pl in lines], crs=GRID.crs).to_file(tmp_path / "paths.gpkg",
                                                                                       engine="pyogrio")
    write_raster(tmp_path / "population.tif", pop, GRID, units="persons", description="population")
    cfg = {k: CFG[k] for k in ("seed", "model", "profile", "ua_types")}
    cfg["demand"] = {"he": {k: CFG["demand"]["he"][k] for k in ("ua_type", "payload_kg")}}
    assert set(PROFILE_KEYS) == {"seed", "model", "profile", "ua_types", "demand.he.ua_type", "demand.he.payload_kg"}
    outputs = {"table": tmp_path / "route_profiles.csv"}
    profile_he_routes({"store": tmp_path / "sim.zarr", "paths": tmp_path / "paths.gpkg",
                       "population": tmp_path / "population.tif"}, outputs, cfg=cfg, ratio="1-1")
    table = pd.read_csv(outputs["table"])
    # a uniform shelter raster of the constant: the same profiles (exposed population, constant 0)
    write_raster(tmp_path / "shelter.tif", np.full(GRID.shape, cfg["model"]["shelter"]), GRID, units="probability",
                 description="P(S)")
    sheltered = {"table": tmp_path / "sheltered.csv"}
    profile_he_routes({"store": tmp_path / "sim.zarr", "paths": tmp_path / "paths.gpkg",
                       "population": tmp_path / "population.tif", "shelter": tmp_path / "shelter.tif"}, sheltered,
                      cfg={**cfg, "model": {**cfg["model"], "shelter": {"raster": "shelter.tif"}}}, ratio="1-1")
    other = pd.read_csv(sheltered["table"])
    np.testing.assert_allclose(other["cgrf"], table["cgrf"], rtol=1e-8)  # CSV: 9 significant digits
    np.testing.assert_allclose(other["share"], table["share"], rtol=1e-8, atol=1e-12)
    assert sorted(table["route_id"].unique()) == ["r1-1_d2", "r1-1_d5"]
    g = table.groupby("dest_id")
    # the profiles score each run at its drawn impact (the histogram's X, whatever the store's
    # estimator): their sum is the histogram's CGRf of the same runs, and the store's track CGRf
    # lies within the two estimates' errors
    hist = chunk_from_runs(per_run, per_path, pop, GRID, {**CFG, "simulation": {**CFG["simulation"],
                                                                                "path_estimator": "histogram"}})
    np.testing.assert_allclose(g["cgrf"].sum().to_numpy(), hist.cgrf, rtol=1e-7)   # CSV: 9 significant digits
    assert np.all(np.abs(hist.cgrf - res.cgrf) < 4 * np.sqrt(hist.cgrf_var + res.cgrf_var))
    np.testing.assert_allclose(g["share"].sum().to_numpy(), 1.0, rtol=1e-7)
    # the figure, panels ordered by the routes' share of the annual CGR (routes.geojson)
    routes = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"route_id": rid, "annual_cgr_share": sh}, "geometry": None}
        for rid, sh in (("r1-1_d2", 0.25), ("r1-1_d5", 0.75))]}
    (tmp_path / "routes.geojson").write_text(json.dumps(routes))
    fig = tmp_path / "route_profiles.png"
    plot_route_profiles({"table": outputs["table"], "routes": tmp_path / "routes.geojson"}, {"figure": fig},
                        ratio="1-1", label="t")
    assert fig.stat().st_size > 10_000
    assert route_profiles_figure(table, tmp_path / "f.png", label="t", ratio="1:1",
                                 annual_cgr_share={"r1-1_d2": 0.25, "r1-1_d5": 0.75}) == ["r1-1_d5", "r1-1_d2"]
    assert route_profiles_figure(table, tmp_path / "f.png", label="t", ratio="1:1", max_panels=1) == ["r1-1_d2"]
    routes["features"].pop()
    (tmp_path / "routes.geojson").write_text(json.dumps(routes))
    with pytest.raises(ValueError, match=r"no routes \['r1-1_d5'\]"):
        plot_route_profiles({"table": outputs["table"], "routes": tmp_path / "routes.geojson"}, {"figure": fig},
                            ratio="1-1", label="t")
