"""The mitigations study's library (uastpr.studies.mitigations): variant configs, their checks, the tables."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from uastpr.config import ConfigError, validate_config
from uastpr.studies import mitigations as umit

CHUTE = {"canopy_cd_area_m2": 2.37, "deploy_delay_s": 0.5}


def _cfg(variants, **m):
    return validate_config({"mitigations": {"variants": variants, **m}})


def _errors(c):
    try:
        validate_config(c)
    except ConfigError as exc:
        return [str(exc)]
    return []


def test_a_variant_merges_ua_types_by_name_and_sections_key_by_key():
    cfg = _cfg({"base": {}, "chute": {"ua_types": {"large": {"descent_modes": {"parachute": 1.0},
                                                            "parachute": CHUTE}},
                                      "model": {"shelter": 0.5}}})
    v = umit.variant_config(cfg, "chute")
    small, large = v["ua_types"]
    assert "parachute" not in small and large["parachute"] == CHUTE and large["mass_kg"] == 6.0
    assert v["model"]["shelter"] == 0.5 and v["model"]["failure_rate_per_h"] == cfg["model"]["failure_rate_per_h"]
    assert cfg["ua_types"][1].get("parachute") is None  # the base config is not changed
    assert umit.variant_config(cfg, "chute", "blom2021")["model"]["runs_per_second"] == 0.25
    assert umit.variant_config(cfg, "chute")["model"]["runs_per_second"] == 1.0
    # an empty overlay is the default target: for He always, for Blom at the config's own run count
    assert umit.is_default(cfg, "base", "he2022") and not umit.is_default(cfg, "base", "blom2021")
    assert not umit.is_default(cfg, "chute", "he2022")
    assert umit.is_default(_cfg({"base": {}}, blom_runs_per_second=None), "base", "blom2021")


@pytest.mark.parametrize("variants, he_ratio, message", [
    ({"v": {"ua_types": {"medium": {}}}}, "1:1", "mitigations.variants.v'.ua_types: ['medium'] not among"),
    ({"v": {"ua_types": {"small": {"descent_modes": {"parachute": 1.0}}}}}, "1:1", "has no 'parachute' block"),
    ({"v": {"model": {"shelter": 1.5}}}, "1:1", "mitigations.variants.v'"),
    ({"v": {"mitigations": {}}}, "1:1", "may not change the mitigations section"),
    ({"v": {}}, "2:3", "'mitigations.he_ratio': '2:3' is not one of plan.ratios"),
])
def test_bad_variants_are_named(variants, he_ratio, message):
    errs = umit.check(_cfg(variants, he_ratio=he_ratio), _errors)
    assert any(message in e for e in errs), errs


def test_mode_statistics_are_the_means_with_their_intervals():
    runs = pd.DataFrame({"ua_type": ["a"] * 5 + ["b"] * 2, "mode": [0, 0, 0, 1, 1, 1, 1],
                         "energy_j": [1.0, 2.0, 3.0, 10.0, 20.0, 5.0, 7.0], "drift_m": [0.0] * 5 + [4.0, 8.0]})
    t = umit.mode_statistics(runs, {0: "ballistic", 1: "parachute"})
    a0 = t[(t.ua_type == "a") & (t["mode"] == "ballistic")].iloc[0]
    assert a0.n_runs == 3 and a0.share == pytest.approx(0.6) and a0.energy_j_mean == pytest.approx(2.0)
    assert a0.energy_j_ci95_high - a0.energy_j_mean == pytest.approx(1.96 * 1.0 / np.sqrt(3))
    b1 = t[t.ua_type == "b"].iloc[0]
    assert b1.share == 1.0 and b1.drift_m_mean == 6.0


def test_the_summary_takes_each_indicator_and_its_interval():
    def ind(cgr):
        return {"annual_cgr": cgr, "annual_cgr_ci95": [cgr * 0.9, cgr * 1.1], "cgrfh_mean": 1e-7, "ir_max": 1e-4,
                "cgrfh_by_ua_type": {"small": {"cgrfh_mean": 2e-7, "cgrfh_max": 5e-7}},
                "contours": [{"level": 1e-6, "area_km2": 2.0, "area_km2_ci95": [1.5, 2.5], "residents": 100.0,
                              "residents_ci95": [90.0, 110.0]},
                             {"level": 1e-5, "area_km2": 0.2, "residents": 10.0}]}
    t = umit.summary_table({(s, v): ind(c) for s in umit.SCENARIOS for v, c in (("a", 1e-3), ("b", 2e-3))},
                           ["a", "b"])
    assert list(t["variant"]) == ["a", "b", "a", "b"] and list(t["scenario"]) == ["blom2021"] * 2 + ["he2022"] * 2
    row = t.iloc[1]
    assert row.annual_cgr == 2e-3 and row.annual_cgr_ci95_high == pytest.approx(2.2e-3)
    assert row["ir_gt_1e-6_area_km2_ci95_low"] == 1.5 and row["ir_gt_1e-6_residents"] == 100.0
    assert np.isnan(row["ir_gt_1e-5_area_km2_ci95_low"]) and row["cgrfh_mean_small"] == 2e-7
