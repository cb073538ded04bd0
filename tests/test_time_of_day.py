"""Risk by time of day (uastpr.studies.time_of_day, docs/model.md §14): the flights' clock hours, the
population of each period, the kernel scoring each flight against its period's population, and
the checks that refuse bad inputs before any job."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from affine import Affine

from uastpr.config import ConfigError, validate_config
from uastpr.physics.grid import Grid
from uastpr.physics.profile import build_straight_profiles
from uastpr.planning.demand import draw_wind_hours, sample_blom_flights
from uastpr.risk.simulate import simulate_chunk
from uastpr.settings import heights, model_params, ua_types
from uastpr.studies import time_of_day as tod

REPO = Path(__file__).resolve().parents[1]
CFG = validate_config({})
GRID = Grid(0.0, 0.0, 4000.0, 4000.0, 20.0, "EPSG:28992")
HUB = (2000.0, 2000.0)
SMALL, LARGE = ua_types(CFG)
PERIODS = {"night": list(range(0, 10)), "day": list(range(10, 24))}


def _wind_table(days: int = 4, start="2018-03-01") -> pd.DataFrame:
    """Hourly winds of whole UTC days (the shape of uastpr.inputs.wind.wind_table's output)."""
    t = pd.date_range(start, periods=24 * days, freq="h") + pd.Timedelta(hours=1)  # KNMI: end of the hour block
    g = np.random.default_rng(3)
    u, v = g.normal(0, 4, t.size), g.normal(0, 4, t.size)
    return pd.DataFrame({"time_utc": t, "u120_ms": u, "v120_ms": v, "speed120_ms": np.hypot(u, v),
                         "above_cutoff": np.zeros(t.size, dtype=bool)})


def _flights(n=300, hour_weights=None, wind=None):
    pop = np.full(GRID.shape, 2.0)
    return sample_blom_flights(pop, GRID, HUB, 1500.0, n, (0.1, 2.2), ua_types(CFG),
                               _wind_table() if wind is None else wind, None, 7, hour_weights=hour_weights)


def _chunk(flights, pop, **kw):
    t = flights["ua_type"].to_numpy()
    prof = build_straight_profiles(HUB, flights["dest_x_m"].to_numpy(), flights["dest_y_m"].to_numpy(),
                                   flights["payload_kg"].to_numpy(), ua_types(CFG), heights(CFG["profile"]), t)
    frontal = np.array([SMALL.frontal_area_m2, LARGE.frontal_area_m2])[t]
    planform = np.array([SMALL.planform_area_m2, LARGE.planform_area_m2])[t]
    params = model_params(CFG)
    return simulate_chunk(prof, flights["flight_id"].to_numpy(), np.ones(len(flights)), frontal, planform, pop, GRID,
                          params, 11, wind_u=flights["wind_u120_ms"].to_numpy(),
                          wind_v=flights["wind_v120_ms"].to_numpy(), **kw), planform, params


# ----------------------------------------------------------------------------- clock hours, draws


def test_clock_hours_are_local_and_follow_summer_time():
    # KNMI HH 13 is 12:00-13:00 UT: 13:00 local in winter (CET), 14:00 in summer (CEST)
    stamps = pd.to_datetime(["2018-01-15 13:00", "2018-07-15 13:00", "2018-01-15 00:00"])
    assert tod.clock_hours(stamps, "Europe/Amsterdam").tolist() == [13, 14, 0]
    assert tod.clock_hours(stamps, "UTC").tolist() == [12, 12, 23]


def test_a_flat_profile_on_a_complete_record_is_the_papers_draw_bit_for_bit():
    wind = _wind_table()
    clock = tod.clock_hours(wind["time_utc"], "Europe/Amsterdam")
    assert np.bincount(clock, minlength=24).tolist() == [4] * 24
    w = tod.hour_weights(clock, [1 / 24] * 24)
    assert np.all(w == w[0])
    pd.testing.assert_frame_equal(_flights(hour_weights=w), _flights())
    assert tod.hour_weights(clock, None) is None


def test_the_profile_sets_the_clock_hours_of_the_flights():
    wind = _wind_table(days=30)
    clock = tod.clock_hours(wind["time_utc"], "Europe/Amsterdam")
    profile = np.zeros(24)
    profile[[9, 12, 17]] = [0.5, 0.3, 0.2]
    f = _flights(n=20000, hour_weights=tod.hour_weights(clock, profile), wind=wind)
    share = np.bincount(clock[f["wind_hour"].to_numpy()], minlength=24) / len(f)
    assert set(np.flatnonzero(share)) == {9, 12, 17}
    # multinomial shares: within 4 standard deviations
    np.testing.assert_allclose(share[[9, 12, 17]], [0.5, 0.3, 0.2], atol=4 * np.sqrt(0.25 / 20000))
    # the other random numbers of the flights are untouched
    base = _flights(n=20000, wind=wind)
    for c in ("dest_x_m", "dest_y_m", "payload_kg", "ua_type"):
        pd.testing.assert_series_equal(f[c], base[c])


def test_the_profile_holds_on_a_record_with_missing_hours():
    """A record missing some rows at one clock hour: that hour still gets its profile share
    (its rows weigh more), not a share cut by the gap."""
    wind = _wind_table(days=20)
    clock = tod.clock_hours(wind["time_utc"], "UTC")
    wind = wind[~((clock == 12) & (np.arange(len(wind)) < 24 * 15))].reset_index(drop=True)  # 15 of 20 days lack 12
    clock = tod.clock_hours(wind["time_utc"], "UTC")
    profile = np.zeros(24)
    profile[[11, 12]] = 0.5
    f = _flights(n=20000, hour_weights=tod.hour_weights(clock, profile), wind=wind)
    share = np.bincount(clock[f["wind_hour"].to_numpy()], minlength=24) / len(f)
    np.testing.assert_allclose(share[[11, 12]], [0.5, 0.5], atol=4 * np.sqrt(0.25 / 20000))


def test_draw_wind_hours_never_draws_a_zero_weight_hour():
    hours = np.arange(10)
    w = np.zeros(10)
    w[[0, 9]] = 1.0
    u = np.linspace(0, 1, 1001, endpoint=False)
    assert set(draw_wind_hours(u, hours, w).tolist()) == {0, 9}


# ----------------------------------------------------------------------------- the kernel


@pytest.mark.parametrize("estimator", ["histogram", "smoothed"])
def test_a_time_invariant_population_reproduces_the_residents_only_outputs_exactly(estimator):
    flights = _flights(n=40)
    pop = np.random.default_rng(1).uniform(0, 3, GRID.shape)
    base, _, _ = _chunk(flights, pop, estimator=estimator)
    layer = np.random.default_rng(2).integers(0, 3, len(flights))
    same, _, _ = _chunk(flights, np.zeros(GRID.shape), estimator=estimator, pop_layers=np.stack([pop] * 3),
                        pop_layer=layer)
    for name in ("cgrf", "cgrf_var", "fn", "sum_pf", "n_outside", "log1m_ir", "sum_ir", "group_ir"):
        np.testing.assert_array_equal(getattr(same, name), getattr(base, name), err_msg=name)


def test_two_periods_all_flights_in_one_give_that_periods_cgr_on_a_uniform_city():
    """Uniform city of ρ_day by day and ρ_night by night, every flight by day: each flight's CGRf is
    P(e|i)|A_i|(1 − P(S)) ρ_day · ΣP(F)/K_i (the closed form), the night period has no flight and
    no risk, and the IR is the residents-only run's."""
    wind = _wind_table(days=10)
    clock = tod.clock_hours(wind["time_utc"], "Europe/Amsterdam")
    profile = np.zeros(24)
    profile[10:18] = 1 / 8
    f = _flights(n=60, hour_weights=tod.hour_weights(clock, profile), wind=wind)
    period = tod.period_of_hour(PERIODS)[clock[f["wind_hour"].to_numpy()]]
    assert set(period.tolist()) == {1}
    rho_night, rho_day = 0.004, 0.0015  # persons per m²
    layers = np.stack([np.full(GRID.shape, rho_night * GRID.cell_area), np.full(GRID.shape, rho_day * GRID.cell_area)])
    res, planform, params = _chunk(f, np.full(GRID.shape, 1.0), pop_layers=layers, pop_layer=period)
    assert res.n_outside.sum() == 0
    expected = res.p_crash * planform * (1 - params.shelter_probability) * rho_day * res.sum_pf / res.n_runs
    np.testing.assert_allclose(res.cgrf, expected, rtol=1e-12)
    table = pd.DataFrame({"cgrf": res.cgrf, "cgrf_var": res.cgrf_var, "duration_s": res.duration_s,
                          **{f"fn_ge_{n + 1}": res.fn[:, n] for n in range(res.fn.shape[1])}})
    by = tod.cgr_by_period(table, period, list(PERIODS)).set_index("period")
    assert by.loc["night", "flights"] == 0 and by.loc["night", "annual_cgr"] == 0.0
    assert by.loc["day", "annual_cgr"] == pytest.approx(expected.sum(), rel=1e-12)
    assert by.loc["whole day", "annual_cgr"] == pytest.approx(expected.sum(), rel=1e-12)
    residents, _, _ = _chunk(f, np.full(GRID.shape, 1.0))
    np.testing.assert_array_equal(res.log1m_ir, residents.log1m_ir)


def test_the_whole_day_row_is_the_indicators_whole_monte_carlo_cgr():
    from uastpr.risk import indicators as ind

    g = np.random.default_rng(8)
    n = 500
    table = pd.DataFrame({"cgrf": g.exponential(1e-9, n), "cgrf_var": g.exponential(1e-20, n),
                          "duration_s": g.uniform(300, 900, n), "weight": np.ones(n), "n_runs": np.full(n, 10),
                          "n_outside": np.zeros(n, dtype=int), "fn_ge_1": g.uniform(0, 1e-9, n)})
    period = g.integers(0, 2, n)
    by = tod.cgr_by_period(table, period, list(PERIODS)).set_index("period")
    ref = ind.compute(np.zeros(GRID.shape), table, np.ones(GRID.shape), GRID, HUB, 500.0, demand_sampled=True)
    assert by.loc["whole day", "annual_cgr"] == pytest.approx(ref["annual_cgr"], rel=1e-12)
    low, high = ref["annual_cgr_ci95_whole_mc"]
    assert by.loc["whole day", "annual_cgr_ci95_low"] == pytest.approx(low, rel=1e-9)
    assert by.loc["whole day", "annual_cgr_ci95_high"] == pytest.approx(high, rel=1e-9)
    assert by.loc["whole day", "annual_cgr_se_given_flights"] == pytest.approx(ref["annual_cgr_se_given_demand"])
    assert by.loc[["night", "day"], "annual_cgr"].sum() == pytest.approx(ref["annual_cgr"], rel=1e-12)
    assert by.loc["whole day", "r_fn_ge_1"] == pytest.approx(ref["fn"][0]["r_fn"], rel=1e-12)


def test_the_runs_wind_hours_made_again_are_the_kernels():
    from uastpr.risk.simulate import crash_runs

    hours = np.random.default_rng(9).normal(0, 5, (37, 2))
    prof = build_straight_profiles(HUB, np.array([3100.0]), np.array([2500.0]), np.array([1.0]), SMALL, heights(CFG["profile"]))
    params = model_params(CFG)
    runs = crash_runs(prof, 0, 4242, SMALL.frontal_area_m2, SMALL.planform_area_m2, np.ones(GRID.shape), GRID,
                      params, 11, wind_hours_uv=hours, n_runs=200, first_run=50)
    idx = tod.run_wind_hours(11, np.full(200, 4242), np.arange(50, 250), len(hours))
    np.testing.assert_array_equal(runs["wind_u_ms"].to_numpy(), hours[idx, 0] * params.wind_speed_factor)
    np.testing.assert_array_equal(runs["wind_v_ms"].to_numpy(), hours[idx, 1] * params.wind_speed_factor)


def test_the_kernel_refuses_layer_indices_out_of_range():
    flights = _flights(n=5)
    with pytest.raises(ValueError, match="indices into the 2 pop_layers"):
        _chunk(flights, np.ones(GRID.shape), pop_layers=np.ones((2, *GRID.shape)), pop_layer=np.full(5, 2))


# ----------------------------------------------------------------------------- the populations


def test_the_model_moves_people_and_never_creates_them():
    shares = tod.read_location_shares(REPO / CFG["time_of_day"]["population"]["model"]["location_shares"],
                                      {g: v["columns"] for g, v in CFG["time_of_day"]["population"]["model"]
                                       ["groups"].items()})
    np.testing.assert_allclose(shares.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    assert shares.loc[3, "home"] == pytest.approx(0.97) and shares.loc[12, "home"] == pytest.approx(0.45, abs=0.02)
    residents = np.random.default_rng(4).uniform(0, 5, GRID.shape)
    work = np.random.default_rng(5).uniform(0, 1, GRID.shape)
    layers = {c: work / work.sum() for c in ("aantal_bedrijfsvestigingen", "aantal_bedrijven_handel_en_horeca",
                                             "aantal_bedrijven_overheid_onderwijs_en_zorg")}
    places = {g: v["place"] for g, v in CFG["time_of_day"]["population"]["model"]["groups"].items()}
    out = tod.model_population(residents, layers, shares, places, CFG["time_of_day"]["periods"], None)
    np.testing.assert_allclose(out.sum(axis=(1, 2)), residents.sum(), rtol=1e-12)
    totals = tod.hourly_totals(shares, residents.sum())
    np.testing.assert_allclose(totals["total"], residents.sum(), rtol=1e-12)
    # at night nearly everyone is at home: the night layer is close to the residents
    night = list(CFG["time_of_day"]["periods"]).index("night")
    assert np.abs(out[night] - residents).sum() / residents.sum() < 0.1


def test_a_period_meets_the_population_of_its_flights_hours():
    """A period's raster is the mean of its hours' populations weighted by the delivery profile:
    with every flight of the period at one hour, that hour's population."""
    shares = pd.DataFrame({"home": np.linspace(0.2, 0.9, 24), "away": 1 - np.linspace(0.2, 0.9, 24)})
    residents = np.full(GRID.shape, 2.0)
    away = np.zeros(GRID.shape)
    away[0, 0] = 1.0
    profile = np.zeros(24)
    profile[12] = 1.0
    out = tod.model_population(residents, {"jobs": away}, shares, {"home": "residents", "away": "jobs"}, PERIODS,
                               profile)
    total = residents.sum()
    assert out[1, 0, 0] == pytest.approx(shares.loc[12, "home"] * 2.0 + shares.loc[12, "away"] * total)
    # the night has no flights: the plain mean of its hours
    assert out[0, 5, 5] == pytest.approx(shares.loc[0:9, "home"].mean() * 2.0)


def test_the_activity_layer_spreads_each_areas_count_on_its_non_residential_built_up_land():
    import geopandas as gpd
    from shapely.geometry import box

    areas = gpd.GeoDataFrame({"jobs": [300.0, -99997.0], "geometry": [box(0, 0, 2000, 4000), box(2000, 0, 4000, 4000)]},
                             crs="EPSG:28992")
    built = np.zeros(GRID.shape)
    built[:, :50] = 1.0   # the west half is built up
    residential = np.zeros(GRID.shape)
    residential[:100, :] = 1.0  # the north half is residential
    density = tod.activity_density(built, residential)
    w, total = tod.activity_layer(areas, "jobs", GRID, density, np.ones(GRID.shape), np.ones(GRID.shape), "areas")
    assert total == pytest.approx(300.0)  # CBS's confidential code counts as 0
    assert w.sum() == pytest.approx(1.0)
    assert w[100:, :50].sum() == pytest.approx(1.0)  # the south-west: built up, not residential


def _write_tif(path, array, transform, crs="EPSG:28992"):
    import rasterio

    with rasterio.open(path, "w", driver="GTiff", height=array.shape[0], width=array.shape[1], count=1,
                       dtype="float64", crs=crs, transform=transform) as dst:
        dst.write(array, 1)


def test_the_user_raster_path_conserves_each_rasters_total(tmp_path):
    g = np.random.default_rng(6)
    paths = {}
    for name in PERIODS:  # 72.3 m pixels on an origin of their own, inside the analysis extent
        a = g.uniform(0, 40, (40, 45))
        paths[name] = tmp_path / f"{name}.tif"
        _write_tif(paths[name], a, Affine(72.3, 0, 211.7, 0, -72.3, 3710.3))
    layers, info = tod.raster_population({k: str(v) for k, v in paths.items()}, GRID)
    for j, name in enumerate(PERIODS):
        assert layers[j].sum() == pytest.approx(info[name]["residents_in_file"], rel=1e-9)


# ----------------------------------------------------------------------------- bad inputs


def _refused(overrides, match):
    with pytest.raises(ConfigError, match=match):
        validate_config(overrides, repo=REPO)


def test_bad_time_of_day_inputs_are_refused_naming_the_key_or_file(tmp_path):
    _refused({"time_of_day": {"periods": {"am": list(range(12)), "pm": list(range(12, 23))}}},
             r"time_of_day.periods': hours \[23\] are in no period")
    _refused({"demand": {"hourly_profile": [0.05] * 24}}, r"demand.hourly_profile': the 24 shares sum to 1.2")
    a, b = tmp_path / "a.tif", tmp_path / "b.tif"
    _write_tif(a, np.ones((10, 10)), Affine(100, 0, 0, 0, -100, 1000))
    _write_tif(b, np.ones((10, 10)), Affine(50, 0, 0, 0, -50, 1000))
    _refused({"time_of_day": {"periods": PERIODS, "population": {"source": "rasters", "rasters": {"night": str(a)}}}},
             r"time_of_day.population.rasters': no raster for the periods \['day'\]")
    _refused({"time_of_day": {"periods": PERIODS, "population": {"source": "rasters",
                                                                 "rasters": {"night": str(a), "day": str(b)}}}},
             r"time_of_day.population.rasters.day': .*b.tif is on another grid .* than .*a.tif")
    shares = pd.read_csv(REPO / CFG["time_of_day"]["population"]["model"]["location_shares"])
    shares.loc[5, "office_factory"] += 0.3
    shares.to_csv(tmp_path / "shares.csv", index=False)
    _refused({"time_of_day": {"population": {"model": {"location_shares": str(tmp_path / "shares.csv")}}}},
             r"location_shares': .*shares.csv: hour 5: the groups' shares sum to 1.3")
    _refused({"time_of_day": {"population": {"model": {"groups": {"all": {"columns": ["row_sum"], "place": "jobs"}}}}}},
             r"groups.all.place': column 'jobs' not in")


def test_snakemake_refuses_a_bad_profile_before_any_job(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("demand:\n  hourly_profile: [" + ", ".join(["0.05"] * 24) + "]\n")
    snakemake = shutil.which("snakemake") or str(Path(sys.executable).with_name("snakemake"))
    out = subprocess.run([snakemake, "-n", "time_of_day", "--configfile", str(bad), "-d", str(tmp_path / "w"),
                          "-s", str(REPO / "Snakefile")], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert out.returncode != 0
    assert "demand.hourly_profile" in out.stdout + out.stderr and "sum to 1.2" in out.stdout + out.stderr
    assert not (tmp_path / "w" / "results").exists()


# ----------------------------------------------------------------------------- path simulations


def _path_runs(n_paths=4, k=300, seed=12):
    g = np.random.default_rng(seed)
    n_runs = np.full(n_paths, k)
    run_path = np.repeat(np.arange(n_paths), k)
    run_cell = g.integers(-1, GRID.nrows * GRID.ncols, run_path.size)
    run_energy = g.uniform(10, 500, run_path.size)
    return n_runs, run_path, run_cell, run_energy


def _estimator(n_runs, populations=None, pop=None):
    from uastpr.risk.estimator import PathEstimator

    n = n_runs.size
    return PathEstimator(n, np.full(n, 600.0), n_runs, np.arange(1.0, n + 1) * 100, np.full(n, 1.1),
                         np.full(GRID.shape, 3.0) if pop is None else pop, GRID, failure_rate_per_h=3.42e-4,
                         fatality_a_j=1e6, fatality_b=0.25, shelter_probability=0.9, fn_max=3,
                         flight_id=np.arange(n) + 7, seed=5, populations=populations)


def test_path_runs_scored_per_period_with_one_population_are_the_residents_only_ones():
    n_runs, run_path, run_cell, run_energy = _path_runs()
    pop = np.random.default_rng(3).uniform(0, 4, GRID.shape)
    base = _estimator(n_runs, pop=pop)
    base.add(run_path, run_cell, run_energy)
    ref = base.result()
    est = _estimator(n_runs, populations=np.stack([pop] * 3), pop=np.zeros(GRID.shape))
    est.add(run_path, run_cell, run_energy, run_layer=np.random.default_rng(4).integers(0, 3, run_path.size))
    got = est.result()
    for k in ("cgrf", "cgrf_var", "fn", "log1m_ir", "sum_ir", "group_ir", "sum_pf", "n_outside"):
        np.testing.assert_array_equal(got[k], ref[k], err_msg=k)
    np.testing.assert_allclose(got["cgrf_by_layer"].sum(axis=1), ref["cgrf"], rtol=1e-12)
    np.testing.assert_allclose(got["fn_by_layer"].sum(axis=1), ref["fn"], rtol=1e-12)


def test_weighted_path_runs_meet_their_periods_population_closed_form():
    """Runs weighted for a profile that flies only by day, on a uniform city of ρ_night, ρ_day:
    CGRf_i = P(e|i)|A|(1 − P(S)) ρ_day mean_k(v_k P(F_k) 1[run k by day] 1[inside]), the night
    period carries nothing, and the weights average 1 over the record's rows."""
    from uastpr.risk.estimator import p_crash, run_p_fatality

    n_runs, run_path, run_cell, run_energy = _path_runs(k=500)
    clock = np.tile(np.arange(24), 10)  # a record of 10 whole days
    rows = np.arange(clock.size)
    profile = np.zeros(24)
    profile[10:18] = 1 / 8
    v_row = tod.run_weights(tod.hour_weights(clock, profile), rows)
    assert v_row.mean() == pytest.approx(1.0) and set(np.unique(v_row)) == {0.0, 3.0}
    hour = np.random.default_rng(6).integers(0, rows.size, run_path.size)
    period = tod.period_of_hour(PERIODS)[clock[hour]]
    rho = {"night": 0.004, "day": 0.0015}
    layers = np.stack([np.full(GRID.shape, rho[p] * GRID.cell_area) for p in PERIODS])
    est = _estimator(n_runs, populations=layers)
    est.add(run_path, run_cell, run_energy, run_layer=period, run_weight=v_row[hour])
    got = est.result()
    pf = run_p_fatality(run_energy, None, 1e6, 0.25) * v_row[hour] * (run_cell >= 0)
    c = p_crash(3.42e-4, np.full(4, 600.0)) * 1.1 * (1 - 0.9)
    expected = c * rho["day"] * np.bincount(run_path, weights=pf * (period == 1)) / n_runs
    np.testing.assert_allclose(got["cgrf"], expected, rtol=1e-12)
    np.testing.assert_allclose(got["cgrf_by_layer"][:, 1], expected, rtol=1e-12)
    assert np.all(got["cgrf_by_layer"][:, 0] == 0.0)
    shares = tod.period_shares(period_row := tod.period_of_hour(PERIODS)[clock], v_row, 2)
    assert shares.tolist() == [0.0, 1.0] and period_row.size == rows.size


def test_the_path_table_per_period_adds_up_to_the_whole_day():
    from uastpr.risk import indicators as ind

    g = np.random.default_rng(10)
    n = 30
    a, b = g.exponential(1e-9, n), g.exponential(1e-9, n)
    va, vb = g.exponential(1e-20, n), g.exponential(1e-20, n)
    fa, fb = g.uniform(0, 1e-9, n), g.uniform(0, 1e-9, n)
    table = pd.DataFrame({"weight": g.uniform(10, 500, n), "duration_s": g.uniform(300, 900, n), "cgrf": a + b,
                          "cgrf_var": va + vb, "fn_ge_1": fa + fb, "n_runs": np.full(n, 100),
                          "n_outside": np.zeros(n, dtype=int), "period_night_cgrf": a, "period_day_cgrf": b,
                          "period_night_cgrf_var": va, "period_day_cgrf_var": vb, "period_night_p_fn_ge_1": fa,
                          "period_day_p_fn_ge_1": fb})
    by = tod.cgr_by_period_paths(table, list(PERIODS), [0.25, 0.75]).set_index("period")
    ref = ind.compute(np.zeros(GRID.shape), table, np.ones(GRID.shape), GRID, HUB, 500.0)
    assert by.loc["whole day", "annual_cgr"] == pytest.approx(ref["annual_cgr"], rel=1e-12)
    assert by.loc[["night", "day"], "annual_cgr"].sum() == pytest.approx(ref["annual_cgr"], rel=1e-12)
    assert [by.loc["whole day", "annual_cgr_ci95_low"], by.loc["whole day", "annual_cgr_ci95_high"]] == \
        pytest.approx(ref["annual_cgr_ci95"], rel=1e-12)
    assert by.loc[["night", "day"], "flight_hours"].sum() == pytest.approx(ref["flight_hours"], rel=1e-12)
    assert by.loc["whole day", "r_fn_ge_1"] == pytest.approx(ref["fn"][0]["r_fn"], rel=1e-12)
