"""The convergence study (uastpr.studies.convergence, rule summarize_convergence, target ``convergence``):
the table and figures on hand-made indicators, the nesting of the runs across run counts, and
the workflow on the quick config with two tiny run counts."""

from __future__ import annotations

import re
import shutil

import numpy as np
import pandas as pd
import pytest
from test_stages import he_inputs  # noqa: F401  (a module fixture: a small He city simulated at 2 runs/s)

from conftest import REPO, snakemake
from uastpr.config import ConfigError, config_subset, validate_config
from uastpr.io import read_json, write_json
from uastpr.risk import store
from uastpr.stages.convergence import summarize_convergence
from uastpr.stages.keys import HE_SIM_KEYS
from uastpr.stages.simulate import simulate_he_ratio
from uastpr.studies import convergence as conv
from uastpr.studies.compare import BLOM_2021, HE_2022_EXP1

LEVELS = (1e-6, 1e-5, 1e-4)


def _ind(cgr, ci, ir_max, area, *, n_runs=1000, sampled=True):
    """A minimal indicators.json: annual CGR with its interval, IR max, and contours whose shares
    and km² are ``area``/10**i with a ±10 % interval."""
    contours = []
    for i, level in enumerate(LEVELS):
        a = area / 10 ** i
        contours.append({"level": level, "area_km2": a, "area_km2_ci95": [0.9 * a, 1.1 * a],
                         "area_share": a / 20, "area_share_ci95": [0.9 * a / 20, 1.1 * a / 20],
                         "residents": 100 * a, "residents_share": a / 10,
                         "residents_share_ci95": [0.9 * a / 10, 1.1 * a / 10]})
    return {"n_flights": 100.0, "n_runs": n_runs, "annual_cgr": cgr, "annual_cgr_ci95": ci,
            "annual_cgr_ci95_whole_mc": [ci[0] - 0.01, ci[1] + 0.01], "annual_cgr_threshold": 1e-3,
            "annual_cgr_ratio_to_threshold": cgr / 1e-3, "ir_max": ir_max, "ir_max_ci95": [0.5 * ir_max, 2 * ir_max],
            "replicates": {"groups": 10}, "demand_sampled": sampled, "cgrfh_mean": 1e-7,
            "cgrfh_mean_ci95": [0.9e-7, 1.1e-7], "cgrfh_max": 1e-6, "cgrfh_share_above_1e-6": 0.1,
            "cgrfh_count_above_1e-6": 10, "contours": contours}


BLOM = {1.0: _ind(0.05, [0.04, 0.06], 0.02, 10.0), 4.0: _ind(0.055, [0.05, 0.06], 0.021, 12.0, n_runs=4000),
        0.25: _ind(0.08, [0.07, 0.09], 0.01, 4.0, n_runs=250)}
HE = {5.0: {"0:1": _ind(3e-3, [2e-3, 4e-3], 1e-3, 0.8, sampled=False),
            "1:0": _ind(1.5e-3, [1.4e-3, 1.6e-3], 5e-4, 2.0, sampled=False)},
      50.0: {"0:1": _ind(3.2e-3, [3.1e-3, 3.3e-3], 1e-3, 0.75, n_runs=10000, sampled=False),
             "1:0": _ind(1.6e-3, [1.55e-3, 1.65e-3], 5e-4, 2.5, n_runs=12000, sampled=False)}}


def test_convergence_table_rows_numbers_and_intervals():
    t = conv.convergence_table(BLOM, HE, blom_default=1.0, he_default=50.0, scenario="test")
    blom = t[t["study"] == "blom2021"]
    assert list(dict.fromkeys(blom["indicator"])) == list(conv.BLOM_INDICATORS)
    assert len(blom) == 8 * 3 and len(t[t["study"] == "he2022"]) == 2 * 2 * 2
    cgr = blom[blom["indicator"] == "annual_cgr"].set_index("runs_per_second")
    assert list(cgr.index) == [0.25, 1.0, 4.0]  # ascending within an indicator
    assert cgr.loc[1.0, "estimate"] == 0.05 and cgr.loc[1.0, "paper"] == BLOM_2021["annual_cgr"]
    assert (cgr.loc[1.0, "ci95_low"], cgr.loc[1.0, "ci95_high"]) == (0.04, 0.06)
    assert (cgr.loc[1.0, "ci95_whole_mc_low"], cgr.loc[1.0, "ci95_whole_mc_high"]) == pytest.approx((0.03, 0.07))
    assert cgr["change_from_highest_runs"].to_numpy() == pytest.approx([0.025, -0.005, 0.0])
    assert list(cgr["highest_runs_in_ci95"]) == [False, True, True]
    assert list(cgr["default_target"]) == [False, True, False] and list(cgr["n_runs"]) == [250, 1000, 4000]
    share = blom[(blom["indicator"] == "ir_gt_1e-5_area_share")].set_index("runs_per_second")
    assert share.loc[4.0, "estimate"] == pytest.approx(12.0 / 10 / 20)
    assert share.loc[4.0, "ci95_high"] == pytest.approx(1.1 * 12.0 / 10 / 20)
    # the Blom IR-grid indicators have no whole-Monte-Carlo interval (the demand is sampled)
    assert share["ci95_whole_mc_low"].isna().all() and share["ci95_method"].str.contains("per-cell").all()
    irmax = blom[blom["indicator"] == "ir_max"].set_index("runs_per_second")
    assert irmax.loc[0.25, "ci95_low"] == 0.005 and "jackknife" in irmax.loc[0.25, "ci95_method"]
    he = t[(t["study"] == "he2022") & (t["indicator"] == "ir_gt_1e-6_area_km2")].set_index(["ratio", "runs_per_second"])
    assert he.loc[("1:0", 5.0), "estimate"] == 2.0 and he.loc[("1:0", 5.0), "paper"] == HE_2022_EXP1["1:0"][
        "ir_gt_1e-6_area_km2"]
    assert he.loc[("1:0", 5.0), "change_from_highest_runs"] == pytest.approx(-0.5)
    assert not he.loc[("1:0", 5.0), "highest_runs_in_ci95"] and he.loc[("0:1", 5.0), "highest_runs_in_ci95"]
    assert he.loc[("1:0", 50.0), "n_runs"] == 12000 and he.loc[("0:1", 50.0), "n_runs"] == 10000 and he.loc[("0:1", 50.0), "default_target"]
    # every interval brackets its estimate
    ok = t["ci95_low"].notna()
    assert ((t.loc[ok, "ci95_low"] <= t.loc[ok, "estimate"]) & (t.loc[ok, "estimate"] <= t.loc[ok, "ci95_high"])).all()


def test_summarize_convergence_writes_table_and_figures(tmp_path):
    blom_runs, he_runs, ratios = [0.25, 1.0, 4.0], [5.0, 50.0], ["0:1", "1:0"]
    files = {"blom": [], "he": []}
    for r in blom_runs:
        files["blom"].append(tmp_path / f"b{r}.json")
        write_json(BLOM[r], files["blom"][-1])
    for r in he_runs:
        for q in ratios:
            files["he"].append(tmp_path / f"h{r}_{q.replace(':', '-')}.json")
            write_json(HE[r][q], files["he"][-1])
    out = {"table": tmp_path / "c.csv", "blom_figure": tmp_path / "b.png", "he_figure": tmp_path / "h.png"}
    summarize_convergence(files, out, blom_runs=blom_runs, he_runs=he_runs, ratios=ratios, blom_default=1,
                          he_default=50, label="test")
    table = pd.read_csv(out["table"], keep_default_na=False, na_values=[""])
    expected = conv.convergence_table(BLOM, HE, blom_default=1.0, he_default=50.0, scenario="test")
    assert table["estimate"].to_numpy() == pytest.approx(expected["estimate"].to_numpy())
    assert out["blom_figure"].stat().st_size > 30_000 and out["he_figure"].stat().st_size > 20_000
    with pytest.raises(ValueError, match="2 x 2 He indicator files"):
        summarize_convergence({"blom": files["blom"], "he": files["he"][:3]}, out, blom_runs=blom_runs,
                              he_runs=he_runs, ratios=ratios, blom_default=1, he_default=50, label="test")


def test_runs_config_changes_only_the_run_count_and_check_names_keys():
    cfg = validate_config({})
    assert conv.study_runs(cfg, "blom2021") == [0.25, 0.5, 1.0, 2.0, 4.0]
    assert conv.default_runs(cfg, "blom2021") == 1.0 and conv.default_runs(cfg, "he2022") == 50.0
    c = conv.runs_config(cfg, "he2022", 5)
    assert c["simulation"]["he_runs_per_second"] == 5.0 and cfg["simulation"]["he_runs_per_second"] == 50
    c["simulation"]["he_runs_per_second"] = cfg["simulation"]["he_runs_per_second"]
    assert c == cfg
    assert conv.run_tag(0.25) == "0.25" and conv.run_tag(4.0) == "4"
    assert conv.check(cfg) == []
    bad = validate_config({"model": {"runs_per_flight": 10}, "convergence": {"he_runs_per_second": [5, 5.0]}})
    errs = conv.check(bad)
    assert len(errs) == 2 and "model.runs_per_flight" in errs[0] and "convergence.he_runs_per_second" in errs[1]
    with pytest.raises(ConfigError, match="convergence"):
        validate_config({"convergence": {"blom_runs_per_second": [0]}})


def test_runs_at_a_lower_count_are_a_prefix_of_a_higher_one(he_inputs):  # noqa: F811
    """The base store has 2 runs/s; at 1 run/s each path's runs are the first K_i of those."""
    d, cfg, _ = he_inputs
    low = config_subset(conv.runs_config(cfg, "he2022", 1), HE_SIM_KEYS)
    simulate_he_ratio({"paths": d / "paths.gpkg", "od": d / "od.parquet", "population": d / "population.tif",
                       "wind": d / "wind.parquet"}, {"store": d / "low.zarr"}, cfg=low, ratio="1-1")
    hi, lo = store.open_store(d / "base.zarr"), store.open_store(d / "low.zarr")
    k_hi, k_lo = hi["n_runs"][:], lo["n_runs"][:]
    assert (k_lo < k_hi).all() and k_lo.sum() > 50
    for key in ("run_cell", "run_energy_j"):
        a, b = hi["runs"][key][:], lo["runs"][key][:]
        start_hi, start_lo = np.concatenate([[0], np.cumsum(k_hi)]), np.concatenate([[0], np.cumsum(k_lo)])
        for i in range(len(k_lo)):
            np.testing.assert_array_equal(b[start_lo[i]:start_lo[i + 1]], a[start_hi[i]:start_hi[i] + k_lo[i]])


@pytest.mark.slow
def test_quick_convergence_workflow(tmp_path, quick_run):
    """`snakemake convergence` on the quick config with two run counts per study, in a copy of the
    session's quick run: the row at the config's own count is the default target's indicators
    (its simulations are not run again), and intervals bracket the estimates."""
    wd = tmp_path / "wd"
    shutil.copytree(quick_run, wd, symlinks=True)  # copy2: the files' times, so nothing looks newer
    counts = tmp_path / "counts.yaml"
    counts.write_text("convergence:\n  blom_runs_per_second: [0.1, 1]\n  he_runs_per_second: [1, 5]\n"
                      "  he_histogram_runs_per_second: [5]\n")
    args = ("convergence", "--configfile", str(REPO / "config" / "quick.yaml"), str(counts), "-d", str(wd))
    plan = snakemake("-n", *args)
    stats = (plan.stdout + plan.stderr).split("Job stats:")[1]
    jobs = dict(re.findall(r"^(\w+)\s+(\d+)$", stats, flags=re.M))
    # the other counts are simulated; the default target's simulations, demand and plans are reused
    assert jobs.get("simulate_convergence_he_ratio") == "5" and jobs.get("simulate_convergence_blom_chunk") == "4"
    assert not {"sample_blom_demand", "simulate_blom_chunk", "simulate_he_ratio", "reduce_he_variant"} & set(jobs)
    snakemake("--cores", "2", *args, timeout=1800)  # about 1 min alone; far longer on a shared machine
    res = wd / "results" / "quick"
    t = pd.read_csv(res / "convergence" / "convergence.csv", keep_default_na=False, na_values=[""])
    assert set(t["runs_per_second"]) == {0.1, 1.0, 5.0}
    blom = read_json(res / "blom2021" / "indicators.json")
    own = t[(t["study"] == "blom2021") & (t["runs_per_second"] == 1.0)].set_index("indicator")
    assert own["default_target"].all()
    assert own.loc["annual_cgr", "estimate"] == blom["annual_cgr"]
    assert own.loc["ir_max", "estimate"] == blom["ir_max"]
    assert own.loc["annual_cgr", "ci95_low"] == blom["annual_cgr_ci95"][0]
    he = read_json(res / "he2022" / "risk_ratio~1-4" / "indicators.json")
    row = t[(t["study"] == "he2022") & (t["runs_per_second"] == 5.0) & (t["ratio"] == "1:4")].set_index("indicator")
    assert row.loc["annual_cgr", "estimate"] == he["annual_cgr"]
    # both estimators side by side: the config's (track) and the papers' histogram on the same runs
    assert set(t.loc[t["study"] == "he2022", "estimator"]) == {"track"}
    hist = t[(t["study"] == "he2022_histogram") & (t["ratio"] == "1:4")].set_index("indicator")
    assert set(hist["estimator"]) == {"histogram"} and not hist["default_target"].any()
    assert abs(hist.loc["annual_cgr", "estimate"] - row.loc["annual_cgr", "estimate"]) < (
        hist.loc["annual_cgr", "ci95_high"] - hist.loc["annual_cgr", "ci95_low"]
        + row.loc["annual_cgr", "ci95_high"] - row.loc["annual_cgr", "ci95_low"])
    low = read_json(res / "convergence" / "blom2021" / "runs_per_second~0.1" / "indicators.json")
    assert low["n_runs"] < blom["n_runs"] / 5 and low["n_flights"] == blom["n_flights"]  # same demand, fewer runs
    ok = t["ci95_low"].notna()
    assert ok.sum() > 0.8 * len(t)
    assert ((t.loc[ok, "ci95_low"] <= t.loc[ok, "estimate"]) & (t.loc[ok, "estimate"] <= t.loc[ok, "ci95_high"])).all()
    assert (res / "convergence" / "blom2021.png").stat().st_size > 30_000
    again = snakemake("-n", *args)
    assert "Nothing to be done" in again.stdout + again.stderr
