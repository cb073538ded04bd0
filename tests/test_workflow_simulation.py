"""The simulation stages end to end through Snakemake: quick config, rerun, and a killed job."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import QUICK, REPO, snakemake
from uastpr.io import read_raster

pytestmark = pytest.mark.slow  # end-to-end runs of the workflow (minutes)


def _finite(obj):
    if isinstance(obj, dict):
        return all(_finite(v) for v in obj.values())
    if isinstance(obj, list):
        return all(_finite(v) for v in obj)
    return not isinstance(obj, float) or math.isfinite(obj)


def test_quick_indicators(quick_run):
    res = quick_run / "results" / "quick"
    blom = json.loads((res / "blom2021/indicators.json").read_text())
    need = ["n_flights", "n_runs", "annual_cgr", "annual_cgr_ci95", "annual_cgr_threshold", "ir_max", "ir_max_xy",
            "cgrfh_mean", "cgrfh_max", "cgrfh_share_above_1e-6", "contours", "fn", "runs_outside_raster_share"]
    assert all(k in blom for k in need) and _finite(blom)
    assert blom["n_flights"] == 20000
    lo, hi = blom["annual_cgr_ci95"]
    assert lo < blom["annual_cgr"] < hi
    assert blom["fn_sum"] == pytest.approx(blom["annual_cgr"], rel=1e-3)
    assert blom["fn_sum_linear"] == pytest.approx(blom["annual_cgr"], rel=1e-9)
    assert blom["ir_max_distance_from_hub_m"] < 50          # the hub's climb/descent dominates IR (Blom §6.4)
    assert blom["cgrfh_by_ua_type"]["small"]["cgrfh_share_above_1e-6"] == 0
    # intervals (docs/model.md §6.6): every contour statistic, IR max, both CGR intervals
    assert blom["demand_sampled"] and blom["replicates"]["groups"] == 10
    for c in blom["contours"]:
        for k in ("area_km2", "area_share", "residents", "residents_share"):
            assert c[f"{k}_ci95"][0] <= c[k] <= c[f"{k}_ci95"][1], (c["level"], k)
    assert blom["contours"][0]["area_share_se"] > 0
    assert blom["ir_max_ci95"][0] <= blom["ir_max"] <= blom["ir_max_ci95"][1]
    lo, hi = blom["annual_cgr_ci95_whole_mc"]
    assert lo < blom["annual_cgr"] < hi and hi - lo > blom["annual_cgr_ci95"][1] - blom["annual_cgr_ci95"][0]
    ir, grid, _ = read_raster(res / "blom2021/ir.tif")
    assert ir.max() == pytest.approx(blom["ir_max"])
    table = pd.read_parquet(res / "blom2021/flight_risk.parquet")
    assert len(table) == 20000 and table["flight_id"].is_monotonic_increasing
    assert table["cgrf"].sum() == pytest.approx(blom["annual_cgr"])
    cgr = [json.loads((res / f"he2022/risk_ratio~{r}/indicators.json").read_text())["annual_cgr"]
           for r in ("0-1", "1-4", "1-1", "4-1", "1-0")]
    assert cgr[0] > cgr[-1]                                  # risk-aware paths lower the annual CGR (He Table 3)
    for f in ("fig4_flight_profiles", "fig5_cgrfh_histogram", "fig6_paths_above_threshold", "fig7_ir_surface",
              "fig8_ir_contours_population", "fn_curve"):
        assert (res / f"blom2021/figures/{f}.png").stat().st_size > 20_000


def test_quick_rerun_plans_nothing(quick_run):
    proc = snakemake("-n", "--configfile", str(QUICK), "-d", str(quick_run))
    assert "Nothing to be done" in proc.stdout + proc.stderr


def test_killed_chunk_job_leaves_nothing_trusted(tmp_path):
    cfg = tmp_path / "kill.yaml"
    cfg.write_text("scenario:\n  name: kill\ndemand:\n  blom:\n    n_flights: 6000\n"
                   "simulation:\n  chunk_size_flights: 2000\n")
    target = "results/kill/blom2021/flight_risk.parquet"
    ref = tmp_path / "ref"
    snakemake("--cores", "2", "--configfile", str(cfg), "-d", str(ref), target)

    wd = tmp_path / "killed"
    exe = Path(sys.executable).with_name("snakemake")
    # the same cores as the reference: chunk jobs get the same thread count, so even the IR
    # grid's rounding is the same and the results must be identical
    proc = subprocess.Popen([str(exe), "-s", str(REPO / "Snakefile"), "--cores", "2", "--configfile", str(cfg),
                             "-d", str(wd), target], cwd=REPO, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = wd / "logs/simulate_blom_chunk"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        logs = list(log.glob("kill_*.log")) if log.exists() else []
        if any("flights" in p.read_text() for p in logs):   # a chunk job is simulating
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the run finished before it could be killed"
    time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    chunks = wd / "results/kill/blom2021/sim"
    done = sorted(p.name for p in chunks.glob("chunk_*.zarr")) if chunks.exists() else []
    assert len(done) < 3                                     # the killed chunk left no store behind
    # the README's sequence after a killed run: the plain rerun meets the lock and says so,
    # --unlock removes it, --rerun-incomplete recomputes what the killed jobs left
    locked = snakemake("--cores", "2", "--configfile", str(cfg), "-d", str(wd), target, check=False)
    assert locked.returncode != 0 and "--unlock" in locked.stdout + locked.stderr
    snakemake("--unlock", "--configfile", str(cfg), "-d", str(wd))
    rerun = snakemake("--cores", "2", "--configfile", str(cfg), "-d", str(wd), "--rerun-incomplete", target)
    assert rerun.returncode == 0
    a = pd.read_parquet(ref / target)
    b = pd.read_parquet(wd / target)
    pd.testing.assert_frame_equal(a, b)
    ir_a, _, _ = read_raster(ref / "results/kill/blom2021/ir.tif")
    ir_b, _, _ = read_raster(wd / "results/kill/blom2021/ir.tif")
    np.testing.assert_array_equal(ir_a, ir_b)


def test_a_fatality_sweep_value_plans_no_crash_simulation(quick_run, tmp_path):
    """A new He Experiment III a-value reuses the stored runs: only reuse, reduce and summary jobs."""
    extra = tmp_path / "extra.yaml"
    extra.write_text("demand:\n  he:\n    sensitivity:\n      fatality_a_j: [53, 303]\n")
    proc = snakemake("-n", "--configfile", str(QUICK), str(extra), "-d", str(quick_run))
    out = proc.stdout + proc.stderr
    stats = out[out.index("Job stats:"):]
    assert "reuse_he_runs" in stats and "summarize_he_experiment3" in stats
    assert "simulate_" not in stats and "sample_blom_demand" not in stats


#: Rules that only draw figures or write tables: all a scenario label reaches.
PRESENTATION_RULES = {"plot_population_map", "plot_wind", "plot_he_paths", "plot_blom_risk", "plot_flight_profiles",
                      "compare_blom", "summarize_he_experiment1", "summarize_he_experiment2",
                      "summarize_he_experiment3", "map_scenario", "plot_route_profiles"}


def _planned_jobs(out: str) -> dict[str, int]:
    """Snakemake's dry-run job table as rule -> count, without the 'all' target and the total."""
    rows = []
    for line in out[out.index("Job stats:"):].splitlines()[3:]:   # after the title and the header rows
        if not line.strip():                                      # the table ends at a blank line
            break
        rows.append(line.split())
    return {r[0]: int(r[1]) for r in rows if len(r) == 2 and r[1].isdigit() and r[0] not in ("all", "total")}


def _planned_rules(out: str) -> set[str]:
    return set(_planned_jobs(out))


def test_a_sensitivity_value_of_the_config_is_the_sweep_ratio(quick_run):
    """He Experiment III's frontal_area_m2 = 0.1, the quick config's own value, is the volume-sweep
    ratio's simulation (the same bits: tests/test_stages.py): the default target neither simulates
    nor reduces it again, and its row of Table 5 is that ratio's."""
    he = quick_run / "results" / "quick" / "he2022"
    assert not (he / "experiment3" / "frontal_area_m2~0.1").exists()
    assert (he / "experiment3" / "frontal_area_m2~0.4" / "indicators.json").exists()
    base = json.loads((he / "risk_ratio~1-1" / "indicators.json").read_text())
    table = pd.read_csv(he / "experiment3" / "tables_5_A2.csv")
    row = table[(table["parameter"] == "frontal_area_m2") & (table["value"] == 0.1)].iloc[0]
    assert row["annual_cgr"] == pytest.approx(base["annual_cgr"], rel=1e-12)
    assert row["ir_max"] == pytest.approx(base["ir_max"], rel=1e-12)


def test_a_label_change_reruns_only_figures_and_tables(quick_run, tmp_path):
    """scenario.label is a title: after a finished run, changing it plans no census, demand,
    planning, simulation or reduction job."""
    extra = tmp_path / "label.yaml"
    extra.write_text('scenario:\n  label: "Delft, relabelled"\n')
    proc = snakemake("-n", "--configfile", str(QUICK), str(extra), "-d", str(quick_run))
    planned = _planned_rules(proc.stdout + proc.stderr)
    assert planned and planned <= PRESENTATION_RULES, planned - PRESENTATION_RULES
    assert {"plot_blom_risk", "compare_blom", "summarize_he_experiment1"} <= planned


#: What a change of one config key reruns after a finished quick run, job by job: a title reruns
#: the figures and tables it is shown in, the basemap only the map, a new He Experiment III
#: a-value one reuse of the stored runs and its reduction (no crash simulation).
RERUNS = {
    "scenario.label": ('scenario:\n  label: "Delft {x}, relabelled"\n',
                       {"compare_blom": 1, "map_scenario": 1, "plot_blom_risk": 1, "plot_flight_profiles": 1,
                        "plot_he_paths": 1, "plot_population_map": 1, "plot_route_profiles": 5, "plot_wind": 1,
                        "summarize_he_experiment1": 1, "summarize_he_experiment2": 1,
                        "summarize_he_experiment3": 1}),
    "map.basemap_url": ('map:\n  basemap_url: "https://example.org/wms?CRS=EPSG:28992&BBOX={XMIN},{YMIN},{XMAX},'
                        '{YMAX}&WIDTH=256&HEIGHT=256"\n', {"map_scenario": 1}),
    "demand.he.sensitivity.fatality_a_j": ("demand:\n  he:\n    sensitivity:\n      fatality_a_j: [53, 303]\n",
                                           {"reuse_he_runs": 1, "reduce_he_variant": 1,
                                            "summarize_he_experiment3": 1}),
}


@pytest.mark.parametrize("key", list(RERUNS))
def test_a_config_change_reruns_exactly_its_jobs(quick_run, tmp_path, key):
    """After a finished run, a change of one key plans exactly the jobs that read it (rule params
    carry only the keys each job reads); free text with braces is no wildcard."""
    text, expected = RERUNS[key]
    extra = tmp_path / "extra.yaml"
    extra.write_text(text)
    proc = snakemake("-n", "--configfile", str(QUICK), str(extra), "-d", str(quick_run))
    assert _planned_jobs(proc.stdout + proc.stderr) == expected


def test_user_experiment_file_reuses_runs_and_caches(quick_run):
    """config/experiments/shelter-failure.yaml: 8 variants from the stored runs, exact scalings, cached."""
    exp = REPO / "config" / "experiments" / "shelter-failure.yaml"
    args = ("experiment", "--configfile", str(QUICK), str(exp), "-d", str(quick_run))
    plan = snakemake("-n", *args)
    out = plan.stdout + plan.stderr
    stats = out[out.index("Job stats:"):]
    assert "reuse_experiment_runs" in stats and "summarize_experiment" in stats
    assert "simulate_experiment_variant" not in stats
    assert "simulate_he_ratio" not in stats and "simulate_blom_chunk" not in stats  # the base runs are reused
    assert snakemake("--cores", "2", *args).returncode == 0
    res = quick_run / "results" / "quick" / "shelter-failure"
    table = pd.read_csv(res / "summary.csv")
    assert len(table) == 8 and table["reused_runs"].all()
    assert (res / "shelter~0.8_failure_rate_per_h~3.42e-05" / "indicators.json").exists()
    cgr = table.set_index(["shelter", "failure_rate_per_h"])["annual_cgr"]
    # CGR is proportional to 1 - P(S); IR does not depend on P(S)
    assert cgr[(0.8, 3.42e-4)] / cgr[(0.9, 3.42e-4)] == pytest.approx(2.0, rel=1e-9)
    ir = table.set_index(["shelter", "failure_rate_per_h"])["ir_max"]
    assert ir[(0.8, 3.42e-4)] == pytest.approx(ir[(0.95, 3.42e-4)], rel=1e-12)
    # λ/10: P(e|i) = 1 - exp(-λT) scales by a little more than 1/10
    assert 0.1 < cgr[(0.9, 3.42e-5)] / cgr[(0.9, 3.42e-4)] < 0.1005
    assert (res / "summary.png").stat().st_size > 20_000
    again = snakemake("-n", *args)
    assert "Nothing to be done" in again.stdout + again.stderr


def test_user_experiment_bad_value_stops_before_any_job(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("experiment:\n  name: bad\n  vary:\n    model.shelter: [0.9, 1.2]\n")
    proc = snakemake("-n", "experiment", "--configfile", str(QUICK), str(bad), "-d", str(tmp_path), check=False)
    err = proc.stdout + proc.stderr
    assert proc.returncode != 0 and "model.shelter" in err and "<= 1" in err


def test_quick_comparison_tables(quick_run):
    """comparison.csv of Blom and of each He experiment: paper value, this run's value and interval, finite."""
    res = quick_run / "results" / "quick"
    for path, n_min in (("blom2021/comparison.csv", 14), ("he2022/experiment1/comparison.csv", 10),
                        ("he2022/experiment2/comparison.csv", 6), ("he2022/experiment3/comparison.csv", 12)):
        table = pd.read_csv(res / path)
        assert len(table) >= n_min, path
        assert {"quantity", "paper", "this_run", "ci95_low", "ci95_high", "scenario"} <= set(table.columns)
        assert np.isfinite(table[["paper", "this_run"]].to_numpy(dtype=float)).all(), path
        cgr = table[table["quantity"].str.startswith("annual_cgr @")]
        assert ((cgr["ci95_low"] < cgr["this_run"]) & (cgr["this_run"] < cgr["ci95_high"])).all(), path
        area = table[table["quantity"].str.startswith("ir_gt_")]
        assert ((area["ci95_low"] <= area["this_run"]) & (area["this_run"] <= area["ci95_high"])).all(), path
    t23 = pd.read_csv(res / "he2022/experiment1/tables_2_3.csv")
    a = t23["ir_gt_1e-6_area_km2"]
    assert ((t23["ir_gt_1e-6_area_km2_ci95_low"] <= a) & (a <= t23["ir_gt_1e-6_area_km2_ci95_high"])).all()
    assert (t23["ir_gt_1e-6_area_km2_ci95_high"] > t23["ir_gt_1e-6_area_km2_ci95_low"]).all()


def check_routes_out(ratio_dir: Path) -> int:
    """The routes out of one He ratio directory: one feature and one valid plan per simulated path,
    in Delft's longitude/latitude range, intervals around their estimates; returns the route count."""
    import jsonschema

    from uastpr.inputs import qgc_plan
    from uastpr.outputs import routes_io

    fc = json.loads((ratio_dir / "routes.geojson").read_text())
    risk = pd.read_parquet(ratio_dir / "path_risk.parquet")
    assert fc["type"] == "FeatureCollection" and len(fc["features"]) == len(risk) > 0
    validator = jsonschema.Draft202012Validator(json.loads(qgc_plan.PLAN_SCHEMA_PATH.read_text()))
    plans = sorted((ratio_dir / "plans").glob("*/*.plan"))
    assert len(plans) == 2 * len(risk)  # one mission per leg
    for f in fc["features"]:
        pr, xy = f["properties"], np.array(f["geometry"]["coordinates"])
        assert np.all((4.25 < xy[:, 0]) & (xy[:, 0] < 4.45) & (51.95 < xy[:, 1]) & (xy[:, 1] < 52.07))
        assert pr["cgrfh_ci95_lo"] <= pr["cgrfh"] <= pr["cgrfh_ci95_hi"] and pr["flights_per_year"] > 0
        assert pr["ratio"] == ratio_dir.name.split("~")[1]  # the tag, "1-4": no GIS reader takes it for a time
        for leg, start, end in (("outbound", xy[0], xy[-1]), ("return", xy[-1], xy[0])):
            plan = json.loads((ratio_dir / pr[f"plan_{leg}"]).read_text())
            assert not list(validator.iter_errors(plan)), pr[f"plan_{leg}"]
            routes_io.check_route_plan(plan, pr[f"plan_{leg}"])
            assert routes_io.px4_mission_errors(plan) == routes_io.ardupilot_copter_mission_errors(plan) == []
            items = plan["mission"]["items"]
            # outbound: takeoff at the route's first vertex (the hub), land at its last; return: back
            assert [items[0]["params"][5], items[0]["params"][4]] == pytest.approx(start.tolist(), abs=1e-7)
            assert [items[-1]["params"][5], items[-1]["params"][4]] == pytest.approx(end.tolist(), abs=1e-7)
    # each leg as an F3548-21 operational intent, and the SORA volumes as KML with a folder each
    from uastpr.outputs.intents import intent_errors
    from uastpr.outputs.kml import FOLDERS, kml_errors

    intents = sorted((ratio_dir / "intents").glob("*/*.json"))
    assert len(intents) == 2 * len(risk)
    for p in intents:
        assert intent_errors(json.loads(p.read_text())) == [], p
    if (ratio_dir / "sora.csv").exists():
        import pyogrio

        kml = ratio_dir / "sora_volumes.kml"
        assert kml_errors(kml.read_bytes()) == []
        assert [name for name, _ in pyogrio.list_layers(kml)] == list(FOLDERS)
    return len(plans)


def test_quick_routes_out(quick_run):
    res = quick_run / "results" / "quick" / "he2022"
    assert all(check_routes_out(res / f"risk_ratio~{r}") > 0 for r in ("0-1", "1-4", "1-1", "4-1", "1-0"))


def test_mitigations_study_runs_and_compares_like_with_like(quick_run, tmp_path):
    """Target mitigations on the quick run: the ballistic He variant is the default target's, the
    parachute lowers the annual CGR, the land-cover shelter changes CGR but not IR, the
    descent-mode shares follow the parachute's failure probability; a rerun plans nothing."""
    extra = tmp_path / "mitigations.yaml"
    extra.write_text("mitigations: {blom_runs_per_second: 0.05, sample_flights: 20}\n")
    args = ("mitigations", "--configfile", str(QUICK), str(extra), "-d", str(quick_run))
    assert snakemake("--cores", "2", *args).returncode == 0
    res = quick_run / "results" / "quick"
    table = pd.read_csv(res / "mitigations" / "summary.csv").set_index(["scenario", "variant"])
    assert len(table) == 6
    he = json.loads((res / "he2022" / "risk_ratio~1-1" / "indicators.json").read_text())
    assert table.loc[("he2022", "ballistic"), "annual_cgr"] == pytest.approx(he["annual_cgr"], rel=1e-5)
    for scen in ("blom2021", "he2022"):
        ball, chute = table.loc[(scen, "ballistic")], table.loc[(scen, "parachute")]
        assert chute["annual_cgr_ci95_high"] < ball["annual_cgr_ci95_low"]
        land = table.loc[(scen, "parachute-landcover")]
        assert land["ir_max"] == chute["ir_max"] and land["annual_cgr"] != chute["annual_cgr"]
    modes = pd.read_csv(res / "mitigations" / "descent_modes.csv")
    assert set(modes["variant"]) == {"ballistic", "parachute", "parachute-landcover"}
    failed = modes[(modes["variant"] == "parachute") & (modes["mode"] == "parachute failed to deploy")]
    n = modes[modes["variant"] == "parachute"].groupby("ua_type")["n_runs"].sum()
    for _, row in failed.iterrows():
        assert abs(row["share"] - 0.05) < 4 * math.sqrt(0.05 * 0.95 / n[row["ua_type"]])
    opened = modes[(modes["variant"] == "parachute") & (modes["mode"] == "parachute")]
    ball = modes[modes["variant"] == "ballistic"].set_index("ua_type")
    for _, row in opened.iterrows():
        assert row["energy_j_ci95_high"] < 0.2 * ball.loc[row["ua_type"], "energy_j_mean"]
        assert row["drift_m_mean"] > ball.loc[row["ua_type"], "drift_m_mean"]
    for name in ("summary.png", "ir_maps.png", "cgrfh_blom.png"):
        assert (res / "mitigations" / name).stat().st_size > 20_000
    again = snakemake("-n", *args)
    assert "Nothing to be done" in again.stdout + again.stderr


def test_volume_aware_keeps_its_caps_on_the_quick_run(quick_run):
    """Target volume_aware on the quick run: the surrogate plan keeps its caps (annual CGR ≤ the
    1:1 plan's, residents above 1e-6 outside the hub zone ≤ the 0:1 plan's), every plan is
    re-simulated with intervals, the surrogate's error and the largest volumes are tabled."""
    args = ("volume_aware", "--configfile", str(QUICK), "-d", str(quick_run))
    assert snakemake("--cores", "2", *args).returncode == 0
    va = quick_run / "results" / "quick" / "he2022" / "volume_aware"
    sur = json.loads((va / "plans" / "surrogate.json").read_text())
    assert sur["caps"]["annual_cgr"] == sur["ratios"]["1:1"]["annual_cgr"]
    assert sur["caps"]["residents"] == sur["ratios"]["0:1"]["residents"]
    assert sur["base"]["annual_cgr"] <= sur["caps"]["annual_cgr"] * (1 + 1e-12)
    assert sur["base"]["residents"] <= sur["caps"]["residents"] * (1 + 1e-12)
    assert sur["base"]["area_km2"] < min(r["area_km2"] for r in sur["ratios"].values() if r["annual_cgr"]
                                         <= sur["caps"]["annual_cgr"])
    table = pd.read_csv(va / "comparison.csv").set_index("plan")
    assert {"0:1", "1:1", "volume_aware_base", "volume_aware_max_volume"} <= set(table.index)
    for plan, row in table.iterrows():
        assert row["annual_cgr_ci95_lo"] < row["annual_cgr"] < row["annual_cgr_ci95_hi"], plan
        assert row["area_km2_ci95_lo"] <= row["area_km2"] <= row["area_km2_ci95_hi"], plan
    err = pd.read_csv(va / "surrogate_error.csv")
    assert set(err["indicator"]) >= {"annual_cgr", "area_km2", "residents", "max_volume_factor"}
    assert (err.loc[err["indicator"] == "annual_cgr", "relative_error"].abs() < 0.1).all()
    assert len(pd.read_csv(va / "max_volume.csv")) == 3
    for name in ("tradeoff.png", "paths.png"):
        assert (va / name).stat().st_size > 20_000
    again = snakemake("-n", *args)
    assert "Nothing to be done" in again.stdout + again.stderr
