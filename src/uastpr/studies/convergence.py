"""The convergence study: the headline indicators against the number of crash runs per flight.

The Blom scenario is simulated at each ``convergence.blom_runs_per_second`` (its
``model.runs_per_second``) and He Experiment I at each ``convergence.he_runs_per_second`` (its
``simulation.he_runs_per_second``).  Only K_i = ⌈T_i × runs per second⌉ changes: the sampled
demand (Blom's flights, He's OD paths and plans) is the default run's, and the runs are
counter-based (``rng.run_key(seed, flight_id, k)``, replicate group ``(o_i + k) mod G``), so
the runs of a lower count are the first K_i runs of a higher one: the estimates at the
different counts are nested, not independent.  A count equal to the config's own value is the
default target's result (its ``indicators.json``), not a second simulation.
"""

from __future__ import annotations

import copy

import pandas as pd

from .compare import blom_comparison, he_experiment1

#: Per study: the config key its run count sets, and the ``convergence`` key listing the counts.
#: ``he2022`` runs He with the config's ``simulation.path_estimator``, ``he2022_histogram`` with the
#: papers' histogram (docs/model.md §6.9), so that the study shows both estimators side by side.
STUDIES = {"blom2021": ("model", "runs_per_second"), "he2022": ("simulation", "he_runs_per_second"),
           "he2022_histogram": ("simulation", "he_runs_per_second")}
STUDY_KEYS = {"blom2021": "blom_runs_per_second", "he2022": "he_runs_per_second",
              "he2022_histogram": "he_histogram_runs_per_second"}
#: The He studies, and the estimator each one fixes (None: the config's).
HE_STUDIES = {"he2022": None, "he2022_histogram": "histogram"}

#: Blom 2021 Table 2 quantities the study follows (the ``quantity`` names of comparison.csv).
BLOM_INDICATORS = ("annual_cgr", "ir_max", "ir_gt_1e-6_area_share", "ir_gt_1e-6_residents_share",
                   "ir_gt_1e-5_area_share", "ir_gt_1e-5_residents_share", "ir_gt_1e-4_area_share",
                   "ir_gt_1e-4_residents_share")
#: He 2022 Tables 2 and 3 quantities (per risk-weight ratio).
HE_INDICATORS = ("ir_gt_1e-6_area_km2", "annual_cgr")

#: The interval columns, as in comparison.csv (what each covers: compare's module docstring).
CI_COLUMNS = ("ci95_low", "ci95_high", "ci95_whole_mc_low", "ci95_whole_mc_high", "ci95_method")


def study_runs(cfg: dict, study: str) -> list[float]:
    """The run counts (runs per second) of ``study`` in the study, ascending."""
    return sorted(float(v) for v in cfg["convergence"][STUDY_KEYS[study]])


def run_tag(runs: float) -> str:
    """The directory tag of a run count (``runs_per_second~<tag>``): ``0.25``, ``1``, ``100``."""
    return f"{float(runs):g}"


def default_runs(cfg: dict, study: str) -> float | None:
    """The config's own runs per second of ``study`` (the default target's); None when the study
    fixes an estimator other than the config's (no default-target result is its)."""
    section, key = STUDIES[study]
    fixed = HE_STUDIES.get(study)
    if fixed is not None and fixed != cfg["simulation"]["path_estimator"]:
        return None
    return float(cfg[section][key])


def study_estimator(cfg: dict, study: str) -> str:
    """The estimator of ``study``'s rows: the Blom chunks' ``simulation.estimator``, the config's
    ``simulation.path_estimator`` for he2022, histogram for he2022_histogram."""
    if study == "blom2021":
        return cfg["simulation"]["estimator"]
    return HE_STUDIES[study] or cfg["simulation"]["path_estimator"]


def runs_config(cfg: dict, study: str, runs: float) -> dict:
    """A copy of ``cfg`` with ``study``'s runs per second set to ``runs`` (nothing else changes)."""
    section, key = STUDIES[study]
    out = copy.deepcopy(cfg)
    out[section][key] = float(runs)
    if HE_STUDIES.get(study):
        out["simulation"]["path_estimator"] = HE_STUDIES[study]
    return out


def check(cfg: dict) -> list[str]:
    """Problems that make the study meaningless (each names the key and what was expected)."""
    errs = []
    if cfg["model"]["runs_per_flight"] is not None:
        errs.append("config key 'model.runs_per_flight': the convergence study varies model.runs_per_second, "
                    "which a fixed runs_per_flight overrides; expected null")
    for key in STUDY_KEYS.values():
        tags = [run_tag(v) for v in cfg["convergence"][key]]
        if len(set(tags)) != len(tags):
            errs.append(f"config key 'convergence.{key}': expected distinct values, got {tags}")
    return errs


def _rows(comparison: pd.DataFrame, study: str, runs: float, n_runs: int, reused: bool) -> pd.DataFrame:
    out = comparison.rename(columns={"this_run": "estimate"})
    out.insert(0, "study", study)
    out.insert(3, "runs_per_second", float(runs))
    out["n_runs"] = int(n_runs)
    out["default_target"] = reused
    return out


def convergence_table(blom: dict[float, dict], he: dict[float, dict[str, dict]], *, blom_default: float,
                      he_default: float, scenario: str, he_histogram: dict[float, dict[str, dict]] | None = None,
                      he_histogram_default: float | None = None, estimators: dict | None = None) -> pd.DataFrame:
    """One row per (study, indicator, ratio, runs per second): the estimate, its 95 % intervals
    (columns :data:`CI_COLUMNS`, as in comparison.csv), the paper's value, the crash runs (of the
    whole Blom simulation; of the He ratio), whether
    the row is the default target's result, and the change from the highest run count with
    whether that estimate lies in the row's interval given the demand.

    ``blom``: runs per second → Blom indicators.json; ``he``: runs per second → {ratio "1:4" →
    He indicators.json}; ``he_histogram`` the same with the histogram estimator (study
    he2022_histogram); ``estimators``: study → its estimator (column ``estimator``).
    """
    parts = []
    for runs, ind in sorted(blom.items()):
        comp = blom_comparison(ind, scenario)
        comp = comp[comp["quantity"].isin(BLOM_INDICATORS)].rename(columns={"quantity": "indicator"})
        comp.insert(1, "ratio", "")
        parts.append(_rows(comp, "blom2021", runs, ind["n_runs"], runs == blom_default))
    for study, results, default in (("he2022", he, he_default),
                                     ("he2022_histogram", he_histogram or {}, he_histogram_default)):
        for runs, by_ratio in sorted(results.items()):
            _, comp = he_experiment1(by_ratio, scenario)
            split = comp["quantity"].str.split(" @ ", n=1, expand=True)
            comp = comp.drop(columns="quantity")
            comp.insert(0, "indicator", split[0])
            comp.insert(1, "ratio", split[1])
            comp = comp[comp["indicator"].isin(HE_INDICATORS)]
            rows = _rows(comp, study, runs, 0, runs == default)
            rows["n_runs"] = [int(by_ratio[q]["n_runs"]) for q in rows["ratio"]]
            parts.append(rows)
    cols = ["study", "estimator", "indicator", "ratio", "runs_per_second", "estimate", *CI_COLUMNS, "paper", "n_runs",
            "default_target", "scenario"]
    table = pd.concat(parts, ignore_index=True)
    table["estimator"] = [str((estimators or {}).get(st, "")) for st in table["study"]]
    table = table[cols]
    key = ["study", "indicator", "ratio"]
    top = table.loc[table.groupby(key, sort=False)["runs_per_second"].idxmax()].set_index(key)["estimate"]
    ref = table.set_index(key).index.map(top)
    table["change_from_highest_runs"] = table["estimate"] - ref
    table["highest_runs_in_ci95"] = (table["ci95_low"] <= ref) & (ref <= table["ci95_high"])
    order = {c: pd.Categorical(table[c], categories=list(dict.fromkeys(table[c]))).codes for c in key}
    return table.iloc[pd.DataFrame({**order, "r": table["runs_per_second"]}).sort_values(
        [*key, "r"], kind="stable").index].reset_index(drop=True)
