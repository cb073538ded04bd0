"""User sweeps as config files: the variants of an ``experiment`` section (Paramspace layout).

An experiment file (``config/experiments/*.yaml``, passed with ``--configfile``) sets
``experiment.name`` and ``experiment.vary``: config keys (``model.<key>``, ``wind.shear_exponent``, a UA type's
``ua_types.<name>.parachute.<key>`` or ``ua_types.<name>.glide.<key>``, ``*`` for every type that
has the block) with lists of values.  The variants are every combination, in file order; each is named
``<key>~<value>_<key>~<value>…`` by :class:`snakemake.utils.Paramspace` (the last part of each
key), which is its results directory.  A variant's config is the base config with its values
set, validated like any config, so a bad value stops the run before any job.
"""

from __future__ import annotations

import copy
import itertools

import pandas as pd

from ..risk.reuse import REUSABLE_MODEL_KEYS
from .compare import ci95_columns

#: Keys whose variants reuse the stored crash runs of the base simulation (they change no
#: descent: P(e|i), P(F|E) and the shelter factor are applied to stored impacts; the runs store
#: impact cells, not densities, so a constant model.shelter variant of a base with a spatial
#: shelter takes the constant everywhere, the population read again).
REUSABLE = tuple(f"model.{k}" for k in REUSABLE_MODEL_KEYS)
#: Folders the rules write under results/<scenario>/ (tests/test_names.py reads them from the rules).
RESERVED_NAMES = ("inputs", "figures", "blom2021", "he2022", "experiment", "mitigations", "operation", "convergence",
                  "map", "time_of_day")
#: Model keys a He simulation does not read (its runs per path come from
#: ``simulation.he_runs_per_second``): varying them would give identical variants.
UNUSED_BY_HE = {"model.runs_per_second": "simulation.he_runs_per_second sets the runs of a He path",
                "model.runs_per_flight": "He paths take simulation.he_runs_per_second runs per second"}


def _numeric(sub: dict) -> bool:
    """Whether a schema entry takes a number (``model.shelter``: its constant form)."""
    return sub.get("type") in ("number", "integer") or any(_numeric(b) for b in sub.get("oneOf", []))


#: The blocks of a UA type whose numeric keys a sweep may vary (``ua_types.<name or *>.<block>.<key>``).
UA_BLOCKS = ("parachute", "glide")


def _ua_key(key: str):
    """``(type name or '*', block, key)`` of a ``ua_types.<name>.<block>.<key>`` sweep key, else None."""
    parts = key.split(".")
    if len(parts) == 4 and parts[0] == "ua_types" and parts[2] in UA_BLOCKS:
        return parts[1], parts[2], parts[3]
    return None


def _ua_targets(cfg: dict, name: str, block: str) -> list[dict]:
    """The UA types a ``ua_types.<name>.<block>`` key sets: the named one, or (``*``) every type
    with the block."""
    return [u for u in cfg["ua_types"] if (name == "*" and block in u) or u["name"] == name]


def check(cfg: dict, schema: dict) -> list[str]:
    """Problems with the experiment section (names the key and what was expected)."""
    exp = cfg["experiment"]
    errs = []
    if not exp["name"]:
        if exp["vary"]:
            errs.append("config key 'experiment.name': a name is required when experiment.vary is set")
        return errs
    if exp["name"] in RESERVED_NAMES:
        errs.append(f"config key 'experiment.name': '{exp['name']}' is reserved ({', '.join(RESERVED_NAMES)})")
    if not exp["vary"]:
        errs.append("config key 'experiment.vary': expected at least one parameter with a list of values")
    model_keys = schema["properties"]["model"]["properties"]
    numeric = [k for k, v in model_keys.items() if _numeric(v)]
    short = []
    ua_props = schema["properties"]["ua_types"]["items"]["properties"]
    for key in exp["vary"]:
        section, _, name = key.partition(".")
        ok = (section == "model" and name in model_keys and _numeric(model_keys[name])) \
            or key == "wind.shear_exponent"
        ua = _ua_key(key)
        if ua:
            t, block, name = ua
            sub = ua_props[block]["properties"].get(name, {})
            ok = _numeric(sub)
            if ok and not _ua_targets(cfg, t, block):
                errs.append(f"config key 'experiment.vary.{key}': no UA type "
                            f"{'has a ' + block + ' block' if t == '*' else 'named ' + repr(t)}")
                short.append(name)
                continue
        if key in UNUSED_BY_HE:
            errs.append(f"config key 'experiment.vary.{key}': has no effect in a he2022 experiment "
                        f"({UNUSED_BY_HE[key]})")
        elif not ok:
            errs.append(f"config key 'experiment.vary.{key}': cannot be varied; expected 'model.<numeric key>' "
                        f"(one of {', '.join(numeric)}) "
                        "or 'wind.shear_exponent' or 'ua_types.<name or *>.<parachute or glide>.<numeric key>'")
        short.append(name)
    if len(set(short)) != len(short):
        errs.append("config key 'experiment.vary': two parameters share a name")
    return errs


def points(cfg: dict) -> pd.DataFrame:
    """One row per variant (columns: the varied keys' last parts), every combination in file order."""
    vary = cfg["experiment"]["vary"]
    names = [k.rpartition(".")[2] for k in vary]
    rows = list(itertools.product(*vary.values()))
    return pd.DataFrame(rows, columns=names, dtype=float)


def paramspace(cfg: dict):
    from snakemake.utils import Paramspace

    return Paramspace(points(cfg), filename_params="*", param_sep="~", filename_sep="_", single_wildcard="point")


def point_config(cfg: dict, values: dict) -> dict:
    """The base config with one variant's values set (``values``: last part of key → value)."""
    out = copy.deepcopy(cfg)
    for key in cfg["experiment"]["vary"]:
        ua = _ua_key(key)
        if ua:
            for u in _ua_targets(out, ua[0], ua[1]):
                u[ua[1]][ua[2]] = float(values[ua[2]])
            continue
        section, _, name = key.partition(".")
        v = float(values[name])
        out[section][name] = int(v) if isinstance(cfg[section][name], int) and v.is_integer() else v
    return out


def reuses_runs(cfg: dict) -> bool:
    """True when every varied key only rescales stored runs (see :data:`REUSABLE`)."""
    return all(k in REUSABLE for k in cfg["experiment"]["vary"])


def summary_table(points_rows: list[dict], names: list[str], indicators: list[dict], *, reused: bool,
                  label: str) -> pd.DataFrame:
    """One row per variant: its parameters, then annual CGR (95 % CI), IR and CGRfh indicators."""
    rows = []
    for values, name, ind in zip(points_rows, names, indicators):
        c = {x["level"]: x for x in ind["contours"]}
        rows.append({
            "variant": name, **{k: float(v) for k, v in values.items()},
            "annual_cgr": ind["annual_cgr"], "annual_cgr_ci95_low": ind["annual_cgr_ci95"][0],
            "annual_cgr_ci95_high": ind["annual_cgr_ci95"][1],
            "annual_cgr_ratio_to_threshold": ind["annual_cgr_ratio_to_threshold"],
            "ir_max": ind["ir_max"], **ci95_columns("ir_max", ind.get("ir_max_ci95")),
            "ir_gt_1e-6_area_km2": c[1e-6]["area_km2"],
            **ci95_columns("ir_gt_1e-6_area_km2", c[1e-6].get("area_km2_ci95")),
            "ir_gt_1e-6_residents": c[1e-6]["residents"],
            **ci95_columns("ir_gt_1e-6_residents", c[1e-6].get("residents_ci95")),
            "cgrfh_mean": ind["cgrfh_mean"], "cgrfh_mean_ci95_low": ind["cgrfh_mean_ci95"][0],
            "cgrfh_mean_ci95_high": ind["cgrfh_mean_ci95"][1],
            "cgrfh_share_above_1e-6": ind["cgrfh_share_above_1e-6"],
            "n_runs": ind["n_runs"], "reused_runs": reused, "scenario": label,
        })
    return pd.DataFrame(rows)
