"""Paper values and comparison tables: this run against Blom 2021 and He 2022.

Every row: quantity, the paper's value, this run's value, its 95 % Monte Carlo intervals
where the quantity is a Monte Carlo estimate with a computed variance, and the scenario.
``ci95_low``/``ci95_high`` cover the crash-run sampling given the demand (the per-flight
variances for the annual CGR and the mean CGRfh; for the IR-grid indicators, per-cell
variances from the run groups for the contours and the jackknife over the groups for IR
max); ``ci95_whole_mc_low``/``ci95_whole_mc_high`` the whole Monte Carlo, the demand draws
included (empty where not computed: the Blom IR-grid indicators);
``ci95_method`` says how each was made (``docs/model.md`` §6.6).
"""

from __future__ import annotations

import pandas as pd

#: Blom 2021 §6 headline numbers (Table 2 and text).
BLOM_2021 = {
    "n_flights": 1_582_985,
    "annual_cgr": 0.063,
    "annual_cgr_ratio_to_threshold": 38.0,
    "ir_max": 0.023,
    "cgrfh_mean": 6.73e-7,
    "cgrfh_max": 1.93e-6,
    "cgrfh_share_above_1e-6": 0.314,
    "cgrfh_count_above_1e-6": 497_401,
    "ir_gt_1e-6_area_share": 0.645,
    "ir_gt_1e-6_residents_share": 0.815,
    "ir_gt_1e-5_area_share": 0.090,
    "ir_gt_1e-5_residents_share": 0.139,
    "ir_gt_1e-4_area_share": 0.001,
    "ir_gt_1e-4_residents_share": 0.00004,
}

#: He 2022 Experiment I (Tables 2 and 3, §4.1 text), by risk-weight ratio.
HE_2022_EXP1 = {
    "0:1": {"ir_gt_1e-6_area_km2": 0.75, "annual_cgr": 3.00e-3, "cgrfh_max": 5.34e-7, "cgrfh_mean": 2.72e-7},
    "1:4": {"ir_gt_1e-6_area_km2": 1.06, "annual_cgr": 2.11e-3},
    "1:1": {"ir_gt_1e-6_area_km2": 1.22, "annual_cgr": 1.96e-3},
    "4:1": {"ir_gt_1e-6_area_km2": 1.86, "annual_cgr": 1.87e-3},
    "1:0": {"ir_gt_1e-6_area_km2": 2.47, "annual_cgr": 1.57e-3, "cgrfh_max": 2.58e-7, "cgrfh_mean": 6.12e-8},
}


def _contour(ind: dict, level: float) -> dict:
    for c in ind["contours"]:
        if abs(c["level"] - level) < 1e-15:
            return c
    raise KeyError(level)


def _values(ind: dict) -> dict:
    v = {k: ind[k] for k in ("n_flights", "annual_cgr", "annual_cgr_ratio_to_threshold", "ir_max", "cgrfh_mean",
                             "cgrfh_max", "cgrfh_share_above_1e-6", "cgrfh_count_above_1e-6")}
    for level, tag in ((1e-6, "1e-6"), (1e-5, "1e-5"), (1e-4, "1e-4")):
        c = _contour(ind, level)
        v[f"ir_gt_{tag}_area_share"] = c["area_share"]
        v[f"ir_gt_{tag}_residents_share"] = c["residents_share"]
        v[f"ir_gt_{tag}_area_km2"] = c["area_km2"]
    return v


_JACKKNIFE = "jackknife over the run groups"
_CELLS = "per-cell variance from the run groups"
_HALF_SAMPLES = "delete-d jackknife over the run groups' half-samples"
_NORMAL = "normal, from the per-flight variances"


def _ci(ind: dict, key: str):
    """(low, high) given the demand, (low, high) of the whole Monte Carlo, method; None where absent."""
    none = [None, None]
    if key in ("annual_cgr", "cgrfh_mean"):
        whole = ind.get(f"{key}_ci95_whole_mc", none)
        return ind[f"{key}_ci95"], whole, _NORMAL
    if key == "annual_cgr_ratio_to_threshold":
        t = ind["annual_cgr_threshold"]
        whole = ind.get("annual_cgr_ci95_whole_mc")
        return [x / t for x in ind["annual_cgr_ci95"]], [x / t for x in whole] if whole else none, _NORMAL
    jk = ind.get("replicates")
    if key == "ir_max" and "ir_max_ci95" in ind:
        return ind["ir_max_ci95"], _whole_if_fixed(ind, ind["ir_max_ci95"]), _JACKKNIFE
    if key.startswith("ir_gt_") and jk:
        tag, stat = key[6:].split("_", 1)
        c = _contour(ind, float(tag))
        if f"{stat}_ci95" in c:
            from ..risk.indicators import CONTOUR_JACKKNIFE

            method = _HALF_SAMPLES if jk.get("contours") == CONTOUR_JACKKNIFE else _CELLS
            return c[f"{stat}_ci95"], _whole_if_fixed(ind, c[f"{stat}_ci95"]), method
    return none, none, None


def ci95_columns(name: str, ci) -> dict:
    """``{name}_ci95_low`` and ``{name}_ci95_high`` of an interval [low, high] (None for both without one)."""
    low, high = ci if ci is not None else (None, None)
    return {f"{name}_ci95_low": low, f"{name}_ci95_high": high}


def _whole_if_fixed(ind: dict, ci):
    """The whole-Monte-Carlo interval of an IR-grid indicator: the run groups' one where the
    demand is fixed (He), none where it is sampled (Blom)."""
    return [None, None] if ind.get("demand_sampled") else ci


def blom_comparison(ind: dict, scenario: str) -> pd.DataFrame:
    """One row per Blom 2021 headline quantity."""
    v = _values(ind)
    rows = []
    for key, paper in BLOM_2021.items():
        rows.append({"quantity": key, "paper": paper, "this_run": v[key], **_ci_columns(ind, key),
                     "scenario": scenario})
    return pd.DataFrame(rows)


def _ci_columns(ind: dict, key: str) -> dict:
    (lo, hi), (wlo, whi), method = _ci(ind, key)
    return {"ci95_low": lo, "ci95_high": hi, "ci95_whole_mc_low": wlo, "ci95_whole_mc_high": whi,
            "ci95_method": method}


def he_experiment1(indicators_by_ratio: dict[str, dict], scenario: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """He Tables 2 and 3 (area with IR > 1e-6 and annual CGR per ratio, change vs 0:1) and the comparison."""
    rows = []
    base = indicators_by_ratio.get("0:1")
    for ratio, ind in indicators_by_ratio.items():
        v = _values(ind)
        c = _contour(ind, 1e-6)
        row = {"ratio": ratio, "ir_gt_1e-6_area_km2": v["ir_gt_1e-6_area_km2"],
               **ci95_columns("ir_gt_1e-6_area_km2", c.get("area_km2_ci95")),
               "annual_cgr": ind["annual_cgr"],
               "annual_cgr_ci95_low": ind["annual_cgr_ci95"][0], "annual_cgr_ci95_high": ind["annual_cgr_ci95"][1],
               "cgrfh_mean": ind["cgrfh_mean"], "cgrfh_max": ind["cgrfh_max"], "scenario": scenario}
        if base is not None:
            a0 = _values(base)["ir_gt_1e-6_area_km2"]
            row["area_improvement_pct"] = 100.0 * (a0 - row["ir_gt_1e-6_area_km2"]) / a0 if a0 else None
            row["cgr_improvement_pct"] = 100.0 * (base["annual_cgr"] - row["annual_cgr"]) / base["annual_cgr"]
        rows.append(row)
    table = pd.DataFrame(rows)
    comp = []
    for ratio, ind in indicators_by_ratio.items():
        v = _values(ind)
        for key, paper in HE_2022_EXP1.get(ratio, {}).items():
            comp.append({"quantity": f"{key} @ {ratio}", "paper": paper, "this_run": v.get(key, ind.get(key)),
                         **_ci_columns(ind, key), "scenario": scenario})
    return table, pd.DataFrame(comp)


def he_experiment2(log1m_ir, table: pd.DataFrame, grid, volumes, base_volume: float, scenario: str,
                   group_ir=None, estimator: str = "histogram"):
    """He Experiment II from one simulation: every flight weight scales with the volume.

    With weights ``f·w_i`` the annual IR is ``−expm1(f Σ_i w_i log1p(−R_I^i))`` and the annual
    CGR ``f Σ_i w_i CGRf_i`` exactly, so no run is repeated.  Returns the table (per volume:
    annual CGR with its interval, area with IR > 1e-6, IR quantiles over the cells with
    IR > 0 for the box plots) and the IR grids.  With the store's replicate grids
    ``group_ir`` (scaled by the same factor), the area and IR max get their intervals: the area's
    as :func:`uastpr.risk.indicators.compute` makes it for the store's ``estimator``
    (:func:`uastpr.risk.intervals.level_se`: the half-sample jackknife for ``track``), IR max's
    by the jackknife.
    """
    import numpy as np

    from ..risk.intervals import cell_variance, interval, ir_max_interval, level_se

    rows, irs = [], {}
    w = table["weight"].to_numpy()
    var_sum = cell_variance(group_ir) if group_ir is not None and estimator != "track" else None
    cgrf = table["cgrf"].to_numpy()
    var = table["cgrf_var"].to_numpy()
    for v in volumes:
        f = v / base_volume
        ir = -np.expm1(f * log1m_ir)
        pos = ir[ir > 0]
        q = np.quantile(pos, [0.0, 0.25, 0.5, 0.75, 1.0]) if pos.size else [0.0] * 5
        cgr = float(f * np.sum(w * cgrf))
        se = float(f * np.sqrt(np.sum(w * w * var)))
        area = float((ir > 1e-6).sum() * grid.cell_area / 1e6)
        ci = {}
        if group_ir is not None:
            _, ci_max, _ = ir_max_interval(float(ir.max()), f * group_ir)
            se_a, t = level_se(ir, f * group_ir, 1e-6, {"a": np.full(ir.shape, grid.cell_area / 1e6)}, estimator,
                               None if var_sum is None else f * f * var_sum)
            ci = {**ci95_columns("ir_gt_1e-6_area_km2", interval(area, se_a["a"], t)),
                  **ci95_columns("ir_max", ci_max)}
        rows.append({"packages_per_person_per_year": v, "n_flights": float(f * w.sum()), "annual_cgr": cgr,
                     "annual_cgr_ci95_low": cgr - 1.96 * se, "annual_cgr_ci95_high": cgr + 1.96 * se,
                     "ir_gt_1e-6_area_km2": area,
                     "ir_max": float(ir.max()), "ir_min_pos": q[0], "ir_q25": q[1], "ir_median": q[2],
                     "ir_q75": q[3], **ci, "scenario": scenario})
        irs[v] = ir
    return pd.DataFrame(rows), irs


#: He 2022 Experiment III: Table 5, Table A2 and §4.3.1 (annual CGR per value; λ extremes).
HE_2022_EXP3 = {
    "cd_mean": {0.1: 1.74e-3, 0.4: 1.85e-3, 0.7: 1.96e-3, 1.0: 2.02e-3, 1.3: 2.07e-3},
    "frontal_area_m2": {0.1: 1.96e-3, 0.175: 2.06e-3, 0.25: 2.11e-3, 0.325: 2.13e-3, 0.4: 2.12e-3},
    "wind_speed_factor": {0.5: 1.79e-3, 0.75: 1.88e-3, 1.0: 1.96e-3, 1.25: 2.02e-3, 1.5: 2.08e-3},
    "fatality_a_j": {53: 1.96e-3, 103: 1.96e-3, 153: 1.95e-3, 203: 1.94e-3, 253: 1.93e-3},
    "fatality_b": {0.138: 1.96e-3, 0.338: 1.96e-3, 0.538: 1.96e-3, 0.738: 1.95e-3, 0.938: 1.94e-3},
    "failure_rate_per_h": {1.5e-3: 8.58e-3, 1.28e-6: 7.32e-6},
}

#: He 2022 Table 6: impact of one descent per mean C_D (initial state in the table's footer).
HE_2022_TABLE6 = {
    "initial": {"height_m": 187.3, "velocity_ms": (-1.6, -15.3, -0.8), "mass_kg": 3.7, "wind_ms": (7.9, 0.0)},
    "cd": [0.1, 0.4, 0.7, 1.0, 1.3],
    "vx": [1.9, 4.9, 5.7, 5.7, 5.5], "vy": [-9.5, -3.5, -1.3, -0.5, -0.2],
    "vz": [-50.6, -35.5, -28.7, -24.6, -21.7], "energy_j": [4719, 2402, 1584, 1182, 926],
}


def he_experiment3(indicators: dict[tuple[str, float], dict], scenario: str) -> pd.DataFrame:
    """He Tables 5 and A2: annual CGR (with interval), max IR and area with IR > 1e-6 per value, vs the paper."""
    rows = []
    for (param, value), ind in indicators.items():
        paper = HE_2022_EXP3.get(param, {})
        match = [p for v, p in paper.items() if abs(v - value) <= 1e-9 * max(abs(v), 1e-12) or f"{v:g}" == f"{value:g}"]
        c = _contour(ind, 1e-6)
        rows.append({"parameter": param, "value": value, "annual_cgr": ind["annual_cgr"],
                     "annual_cgr_ci95_low": ind["annual_cgr_ci95"][0],
                     "annual_cgr_ci95_high": ind["annual_cgr_ci95"][1],
                     "paper_annual_cgr": match[0] if match else None, "ir_max": ind["ir_max"],
                     **ci95_columns("ir_max", ind.get("ir_max_ci95")),
                     "ir_gt_1e-6_area_km2": c["area_km2"],
                     **ci95_columns("ir_gt_1e-6_area_km2", c.get("area_km2_ci95")),
                     "scenario": scenario})
    return pd.DataFrame(rows)


def he_table6(frontal_area_m2: float, air_density: float, shear_exponent: float, gravity: float) -> pd.DataFrame:
    """He Table 6 recomputed for the He UA type's frontal area: the stated initial state, wind
    7.9 m/s at 120 m with the configured shear."""
    from ..physics.descent import ballistic_impact

    t6 = HE_2022_TABLE6
    ini = t6["initial"]
    rows = []
    for i, cd in enumerate(t6["cd"]):
        r = ballistic_impact(ini["height_m"], ini["velocity_ms"], ini["mass_kg"], cd, frontal_area_m2,
                             ini["wind_ms"], air_density=air_density, shear_exponent=shear_exponent,
                             gravity=gravity)
        vx, vy, vz = r["velocity_ms"]
        rows.append({"cd": cd, "vx_ms": vx, "vy_ms": vy, "vz_ms": vz, "energy_j": r["energy_j"],
                     "paper_vx_ms": t6["vx"][i], "paper_vy_ms": t6["vy"][i], "paper_vz_ms": t6["vz"][i],
                     "paper_energy_j": t6["energy_j"][i], "frontal_area_m2": frontal_area_m2})
    return pd.DataFrame(rows)


def he_experiment2_comparison(sweep: pd.DataFrame, scenario: str) -> pd.DataFrame:
    """He Experiment II against the paper: He gives no number per volume, only that annual CGR
    grows linearly with it (§4.2, Fig 8b) from Table 3's 1.96e-3 at 1 package/person/year (1:1);
    the paper column is that line."""
    base = HE_2022_EXP1["1:1"]["annual_cgr"]
    return pd.DataFrame([{"quantity": f"annual_cgr @ {v:g} packages/person/year", "paper": base * v,
                          "this_run": r["annual_cgr"], "ci95_low": r["annual_cgr_ci95_low"],
                          "ci95_high": r["annual_cgr_ci95_high"], "scenario": scenario,
                          "paper_source": "He Table 3 (1:1) x volume (He 4.2: linear)"}
                         for v, (_, r) in zip(sweep["packages_per_person_per_year"], sweep.iterrows())])


def he_experiment3_comparison(table: pd.DataFrame, scenario: str) -> pd.DataFrame:
    """He Experiment III against the paper: the annual CGR of every value He reports (Tables 5, A2, 4.3.1)."""
    rows = [{"quantity": f"annual_cgr @ {r['parameter']} = {r['value']:g}", "paper": r["paper_annual_cgr"],
             "this_run": r["annual_cgr"], "ci95_low": r["annual_cgr_ci95_low"], "ci95_high": r["annual_cgr_ci95_high"],
             "scenario": scenario}
            for _, r in table.iterrows() if pd.notna(r["paper_annual_cgr"])]
    return pd.DataFrame(rows)
