"""Configuration: defaults, schema validation and cross-key checks, before any job runs.

The JSON Schema in ``workflow/schemas/config.schema.yaml`` is the single source of truth:
every key has a description and a default.  :func:`validate_config` fills the defaults,
validates, and raises :class:`ConfigError` with one line per problem, each naming the
key and what was expected.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import jsonschema
import yaml

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "workflow" / "schemas" / "config.schema.yaml"

CBS_DEFAULT_COLUMN = {"cbs_grid": "aantal_inwoners", "cbs_polygons": "AANT_INW", "synthetic": "aantal_inwoners"}


class ConfigError(ValueError):
    """A configuration that must not start a run. The message names every bad key."""


def load_schema(path: Path | str = SCHEMA_PATH) -> dict:
    with open(path) as fh:
        return yaml.safe_load(fh)


def fill_defaults(config: dict, schema: dict) -> dict:
    """Return a copy of ``config`` with every missing key set to the schema's default."""
    out = copy.deepcopy(config) if config is not None else {}
    _fill(out, schema)
    return out


def _fill(node: Any, schema: dict) -> None:
    if not isinstance(node, dict) or schema.get("type") != "object":
        return
    for key, sub in schema.get("properties", {}).items():
        if key not in node and "default" in sub:
            node[key] = copy.deepcopy(sub["default"])
        if key in node:
            _fill(node[key], sub)


def _key(path) -> str:
    parts = []
    for p in path:
        parts.append(f"[{p}]" if isinstance(p, int) else ("." if parts else "") + str(p))
    return "".join(parts) or "<top level>"


def _describe(error: jsonschema.ValidationError) -> str:
    key = _key(error.absolute_path)
    schema = error.schema if isinstance(error.schema, dict) else {}
    what = schema.get("description", "")
    inst = error.instance
    v = error.validator
    if v == "additionalProperties":
        allowed = sorted(schema.get("properties", {}))
        extra = sorted(set(inst) - set(allowed)) if isinstance(inst, dict) else []
        where = f"in '{key}'" if error.absolute_path else "at the top level"
        return f"unknown key(s) {extra} {where}; allowed keys: {allowed}"
    if v == "type":
        return f"config key '{key}': expected {error.validator_value}, got {inst!r} ({type(inst).__name__}). {what}"
    if v in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        sym = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}[v]
        return f"config key '{key}': expected a value {sym} {error.validator_value}, got {inst!r}. {what}"
    if v == "enum":
        return f"config key '{key}': expected one of {error.validator_value}, got {inst!r}. {what}"
    if v == "pattern":
        return f"config key '{key}': expected {what or 'a string matching ' + error.validator_value}, got {inst!r}"
    if v in ("minItems", "maxItems"):
        return f"config key '{key}': wrong number of items ({len(inst)}); {error.message}. {what}"
    return f"config key '{key}': {error.message}. {what}"


def _cross_checks(cfg: dict, repo: Path) -> list[str]:
    """Checks one key cannot express alone (units, geometry, files)."""
    errs: list[str] = []
    sc = cfg["scenario"]
    cell = sc["cell_size_m"]
    xmin, ymin, xmax, ymax = sc["extent"]
    for name, v in zip(("xmin", "ymin", "xmax", "ymax"), sc["extent"]):
        if abs(v / cell - round(v / cell)) > 1e-9:
            errs.append(f"config key 'scenario.extent': {name}={v} is not a multiple of scenario.cell_size_m={cell}")
    if not (xmax > xmin and ymax > ymin):
        errs.append(f"config key 'scenario.extent': expected xmin < xmax and ymin < ymax, got {sc['extent']}")
    hx, hy = sc["hub_xy"]
    if not (xmin <= hx < xmax and ymin <= hy < ymax):
        errs.append(f"config key 'scenario.hub_xy': hub {sc['hub_xy']} lies outside scenario.extent {sc['extent']}")
    else:
        margin = min(hx - xmin, xmax - hx, hy - ymin, ymax - hy)
        radii = {"scenario.service_radius_m": sc["service_radius_m"],
                 "demand.he.service_radius_m": cfg["demand"]["he"]["service_radius_m"],
                 "scenario.square_side_m (half)": sc["square_side_m"] / 2}
        for name, r in radii.items():
            if r > margin + 1e-9:
                errs.append(f"config key '{name}': {r} m reaches outside scenario.extent "
                            f"(the hub is {margin:g} m from its nearest edge)")
    census = cfg["census"]
    if census["source"] in ("cbs_grid", "cbs_polygons"):
        if not census["path"]:
            errs.append(f"config key 'census.path': required for census.source '{census['source']}'")
        elif not (repo / census["path"]).is_file():
            errs.append(f"config key 'census.path': file not found: {repo / census['path']}")
    if census["source"] == "synthetic":
        g = census["synthetic"]["grid_cell_m"]
        for name, v in zip(("xmin", "ymin", "xmax", "ymax"), sc["extent"]):
            if abs(v / g - round(v / g)) > 1e-9:
                errs.append(f"config key 'census.synthetic.grid_cell_m': {g} m does not divide scenario.extent {name}={v}")
        if abs(g / cell - round(g / cell)) > 1e-9:
            errs.append(f"config key 'census.synthetic.grid_cell_m': {g} m is not a multiple of scenario.cell_size_m={cell}")
        syn = census["synthetic"]
        if syn["residents_in_square"] < syn["residents_in_radius"] and sc["square_side_m"] / 2 >= sc["service_radius_m"]:
            errs.append("config key 'census.synthetic.residents_in_square': must be >= residents_in_radius "
                        "when the square contains the service circle")
    wind = cfg["wind"]
    if wind["source"] == "knmi":
        if not wind["path"]:
            errs.append("config key 'wind.path': required for wind.source 'knmi'")
        elif not (repo / wind["path"]).is_file():
            errs.append(f"config key 'wind.path': file not found: {repo / wind['path']}")
    if wind["source"] == "synthetic":
        syn = wind["synthetic"]
        s = sum(syn["sector_shares"])
        if not math.isclose(s, 1.0, abs_tol=2e-3):
            errs.append(f"config key 'wind.synthetic.sector_shares': expected shares summing to 1, got {s:.4f}")
        if syn["last_year"] < syn["first_year"]:
            errs.append("config key 'wind.synthetic.last_year': must be >= first_year")
        if syn["calm_share"] + syn["variable_share"] >= 1:
            errs.append("config keys 'wind.synthetic.calm_share' + 'variable_share': must sum to < 1")
    m = cfg["model"]
    if m["cd_min"] >= m["cd_mean"] + 5 * m["cd_sd"]:
        errs.append("config key 'model.cd_min': leaves (almost) no C_D draw above it; lower it or raise model.cd_mean")
    he = cfg["demand"]["he"]
    if census["source"] == "uniform" and census["uniform_density_per_km2"] <= he["density_threshold_per_km2"]:
        errs.append(f"config key 'demand.he.density_threshold_per_km2': no He destination can exist, the uniform "
                    f"census density {census['uniform_density_per_km2']} persons/km² does not exceed it")
    plan = cfg["plan"]
    for i, r in enumerate(plan["ratios"]):
        a, b = (float(v) for v in r.split(":"))
        if a == 0 and b == 0:
            errs.append(f"config key 'plan.ratios[{i}]': ratio '{r}' has both weights 0")
    if he["volume_sweep_ratio"] not in plan["ratios"]:
        errs.append(f"config key 'demand.he.volume_sweep_ratio': '{he['volume_sweep_ratio']}' is not one of "
                    f"plan.ratios {plan['ratios']}")
    pc = plan["cell_m"]
    if abs(pc / cell - round(pc / cell)) > 1e-9:
        errs.append(f"config key 'plan.cell_m': {pc} m is not a multiple of scenario.cell_size_m={cell}")
    for name, v in zip(("xmin", "ymin", "xmax", "ymax"), sc["extent"]):
        if abs(v / pc - round(v / pc)) > 1e-9:
            errs.append(f"config key 'plan.cell_m': {pc} m does not divide scenario.extent {name}={v}")
    names = [u["name"] for u in cfg["ua_types"]]
    if len(set(names)) != len(names):
        errs.append(f"config key 'ua_types': names must be unique, got {names}")
    blom = cfg["demand"]["blom"]
    if blom["payload_max_kg"] < blom["payload_min_kg"]:
        errs.append("config key 'demand.blom.payload_max_kg': must be >= payload_min_kg")
    if he["ua_type"] not in names:
        errs.append(f"config key 'demand.he.ua_type': '{he['ua_type']}' is not one of ua_types {names}")
    else:
        ua = cfg["ua_types"][names.index(he["ua_type"])]
        if he["payload_kg"] > ua["payload_max_kg"]:
            errs.append(f"config key 'demand.he.payload_kg': {he['payload_kg']} kg exceeds the payload capacity of "
                        f"'{ua['name']}' ({ua['payload_max_kg']} kg)")
    if m["cd_sd"] == 0 and m["cd_mean"] < m["cd_min"]:
        errs.append("config key 'model.cd_mean': below model.cd_min with model.cd_sd = 0, no C_D can be drawn")
    cap = max(u["payload_max_kg"] for u in cfg["ua_types"])
    if blom["payload_min_kg"] > cap:
        errs.append(f"config key 'demand.blom.payload_min_kg': {blom['payload_min_kg']} kg exceeds every UA type's "
                    f"payload capacity (largest {cap} kg)")
    return errs


def validate_config(config: dict | None, repo: Path | str | None = None, schema: dict | None = None) -> dict:
    """Fill defaults, validate against the schema and cross-check; return the full config.

    Raises :class:`ConfigError` listing every problem (key and expectation) at once.
    """
    schema = schema or load_schema()
    repo = Path(repo) if repo is not None else SCHEMA_PATH.parents[2]
    cfg = fill_defaults(config or {}, schema)
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(cfg), key=lambda e: [str(p) for p in e.absolute_path])
    msgs = [_describe(e) for e in errors]
    if not msgs:
        msgs = _cross_checks(cfg, repo)
    if not msgs:
        msgs = _check_experiment(cfg, repo, schema)
    if msgs:
        raise ConfigError("invalid configuration:\n  - " + "\n  - ".join(msgs))
    return cfg


def _check_experiment(cfg: dict, repo: Path, schema: dict) -> list[str]:
    """The experiment section, and every variant's config (validated as a config of its own)."""
    from . import experiment

    msgs = experiment.check(cfg, schema)
    if msgs or not cfg["experiment"]["name"]:
        return msgs
    for _, row in experiment.points(cfg).iterrows():
        point = experiment.point_config(cfg, row.to_dict())
        point["experiment"] = {}
        try:
            validate_config(point, repo, schema)
        except ConfigError as exc:
            label = ", ".join(f"{k} = {v:g}" for k, v in row.items())
            msgs.append(f"experiment variant {label}: " + str(exc).replace("invalid configuration:\n  - ", ""))
    return msgs


def census_column(cfg: dict) -> str | None:
    """The population column to read for the configured census source."""
    c = cfg["census"]
    return c["column"] or CBS_DEFAULT_COLUMN.get(c["source"])


def config_subset(cfg: dict, keys) -> dict:
    """The part of ``cfg`` under the dotted ``keys`` (``"scenario.hub_xy"``, ``"model"``), nested
    as in ``cfg``: a rule's params hold only what its job reads, so a change elsewhere (a
    label, a sweep list) does not rerun it."""
    out: dict = {}
    for key in keys:
        *parents, last = key.split(".")
        src, dst = cfg, out
        for p in parents:
            src = src[p]
            dst = dst.setdefault(p, {})
        dst[last] = src[last]
    return out
