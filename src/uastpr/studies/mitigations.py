"""The mitigations study (target ``mitigations``; He 2022 §5's closing question): do parachutes, and
shelter that depends on the ground, lower the societal third-party risk, and by how much?

Each variant of the ``mitigations.variants`` config section is an overlay on the config: its
``ua_types`` entry maps a UA type's name to the keys it changes (``descent_modes``,
``parachute``, ``glide``, …), every other section is merged key by key.  The Blom scenario and He's
``mitigations.he_ratio`` plan are simulated with each variant's config; the demand, the plans and
the random keys are the default run's, so the variants compare with common random numbers (a run
draws its mode from keys of its own, docs/model.md §7).  The Blom simulations take
``mitigations.blom_runs_per_second`` runs per second of flight (a parachute descent costs about
eight ballistic ones, so the study's default is a quarter of Blom's one per second; every
variant takes the same count, the ballistic one included).  A variant whose overlay is empty,
at the config's own run count, is the default target itself (its ``indicators.json``), not a
second simulation.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd

from ..schema import merge_config

#: The scenarios of the study, with the directory of their results.
SCENARIOS = {"blom2021": "Blom 2021", "he2022": "He 2022"}
#: The IR levels of the table: above the criterion (1e-6, 1e-5) and below it, where a drifting
#: descent spreads the risk (1e-8, 1e-7; ``indicators.LOW_LEVELS``).
LEVELS = ((1e-8, "1e-8"), (1e-7, "1e-7"), (1e-6, "1e-6"), (1e-5, "1e-5"))
#: The config keys of the descent-mode statistics (``descent_mode_statistics``).
MODE_STAT_KEYS = ("seed", "model", "wind", "ua_types", "profile", "scenario.hub_xy")


def blom_runs(cfg: dict) -> float:
    """The runs per second of the study's Blom simulations (``mitigations.blom_runs_per_second``;
    null: the config's ``model.runs_per_second``)."""
    r = cfg["mitigations"]["blom_runs_per_second"]
    return float(cfg["model"]["runs_per_second"] if r is None else r)


def variant_config(cfg: dict, name: str, study: str = "he2022") -> dict:
    """The config of mitigation variant ``name``: its overlay (``mitigations.variants[name]``)
    merged over ``cfg`` (UA types by name), the ``mitigations`` section itself unchanged; for
    ``study`` ``blom2021`` with the study's Blom run count (:func:`blom_runs`)."""
    out = _variant(cfg, name)
    if study == "blom2021":
        out["model"]["runs_per_second"] = blom_runs(cfg)
    return out


def _variant(cfg: dict, name: str) -> dict:
    # both sides are fresh copies, so schema.merge_config (which shares the overlay's values) is safe
    overlay = copy.deepcopy(cfg["mitigations"]["variants"][name])
    out = copy.deepcopy(cfg)
    types = overlay.pop("ua_types", {})
    names = [u["name"] for u in out["ua_types"]]
    for t, keys in types.items():
        out["ua_types"][names.index(t)] = merge_config(out["ua_types"][names.index(t)], keys)
    return merge_config(out, overlay)


def is_default(cfg: dict, name: str, study: str) -> bool:
    """Whether variant ``name`` of ``study`` changes nothing (its results are the default target's):
    an empty overlay, and for Blom the config's own run count."""
    same_runs = study != "blom2021" or blom_runs(cfg) == float(cfg["model"]["runs_per_second"])
    return not cfg["mitigations"]["variants"][name] and same_runs


def check(cfg: dict, validate) -> list[str]:
    """Problems of the ``mitigations`` section: unknown UA types in an overlay, and each variant's
    merged config validated by ``validate`` (a function of a config returning its errors), every
    message naming the variant."""
    errs = []
    m = cfg["mitigations"]
    names = [u["name"] for u in cfg["ua_types"]]
    for v, overlay in m["variants"].items():
        where = f"config key 'mitigations.variants.{v}'"
        if not isinstance(overlay, dict):
            errs.append(f"{where}: expected a mapping of config keys, got {overlay!r}")
            continue
        types = overlay.get("ua_types", {})
        if not isinstance(types, dict):
            errs.append(f"{where}.ua_types: expected a mapping of UA type names to the keys they change")
            continue
        bad = [t for t in types if t not in names]
        if bad:
            errs.append(f"{where}.ua_types: {bad} not among ua_types {names}")
            continue
        if "mitigations" in overlay:
            errs.append(f"{where}: an overlay may not change the mitigations section")
            continue
        errs += [f"{where}: {e}" for e in validate(variant_config(cfg, v, "blom2021"))]
    if m["he_ratio"] not in cfg["plan"]["ratios"]:
        errs.append(f"config key 'mitigations.he_ratio': '{m['he_ratio']}' is not one of plan.ratios "
                    f"{cfg['plan']['ratios']}")
    return errs


def _interval(ind: dict, key: str):
    lo, hi = ind.get(f"{key}_ci95", (math.nan, math.nan))
    return float(ind[key]), float(lo), float(hi)


def _contour(ind: dict, level: float) -> dict:
    for c in ind["contours"] + ind.get("contours_low", []):
        if abs(c["level"] - level) <= 1e-12 * level:
            return c
    return {}


def _contour_interval(ind: dict, level: float, quantity: str):
    """A contour quantity and its 95 % interval (from the replicate groups), NaN where absent."""
    c = _contour(ind, level)
    lo, hi = c.get(f"{quantity}_ci95", (math.nan, math.nan))
    return float(c.get(quantity, math.nan)), float(lo), float(hi)


def summary_table(indicators: dict[tuple[str, str], dict], variants: list[str]) -> pd.DataFrame:
    """One row per (scenario, variant): annual CGR, the CGR per flight hour by UA type, the area
    and residents above each of :data:`LEVELS` per year, each with its 95 % interval where the
    indicators have one; ``indicators[(scenario, variant)]`` is the variant's indicators.json."""
    rows = []
    for scen in SCENARIOS:
        for v in variants:
            ind = indicators[(scen, v)]
            cgr, lo, hi = _interval(ind, "annual_cgr")
            row = {"scenario": scen, "variant": v, "annual_cgr": cgr, "annual_cgr_ci95_low": lo,
                   "annual_cgr_ci95_high": hi, "cgrfh_mean": ind.get("cgrfh_mean", math.nan)}
            for t, d in ind.get("cgrfh_by_ua_type", {}).items():
                row[f"cgrfh_mean_{t}"] = d["cgrfh_mean"]
                row[f"cgrfh_max_{t}"] = d["cgrfh_max"]
            for level, tag in LEVELS:
                for q in ("area_km2", "residents"):
                    val, qlo, qhi = _contour_interval(ind, level, q)
                    row[f"ir_gt_{tag}_{q}"] = val
                    row[f"ir_gt_{tag}_{q}_ci95_low"] = qlo
                    row[f"ir_gt_{tag}_{q}_ci95_high"] = qhi
            row["ir_max"] = ind["ir_max"]
            rows.append(row)
    return pd.DataFrame(rows)


def mode_statistics(runs: pd.DataFrame, mode_names: dict[int, str]) -> pd.DataFrame:
    """Per UA type and descent mode of a sample of crash runs (columns ``ua_type``, ``mode``,
    ``energy_j``, ``drift_m``): the share of the runs, the mean impact energy and the mean drift
    (horizontal distance from the failure point to the impact), each mean with its 95 %
    interval (± 1.96 s/√n)."""
    rows = []
    for (t, md), g in runs.groupby(["ua_type", "mode"], sort=True):
        n = len(g)
        row = {"ua_type": t, "mode": mode_names.get(int(md), str(md)), "n_runs": n,
               "share": n / int((runs["ua_type"] == t).sum())}
        for col in ("energy_j", "drift_m"):
            x = g[col].to_numpy(dtype=float)
            half = 1.96 * x.std(ddof=1) / np.sqrt(n) if n > 1 else math.nan
            row[f"{col}_mean"] = float(x.mean())
            row[f"{col}_ci95_low"] = float(x.mean() - half)
            row[f"{col}_ci95_high"] = float(x.mean() + half)
        rows.append(row)
    return pd.DataFrame(rows)
