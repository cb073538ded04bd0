"""Configuration: defaults, schema validation and cross-key checks, before any job runs.

One module of over 600 lines, on purpose: validation of the merged configuration (the schema
check, the cross-key checks and the locator of the file and line that set a key) works on one
set of key paths; the checks of the files a config names are in :mod:`uastpr.config_files`,
the schema's reader in :mod:`uastpr.schema`.

The JSON Schema in ``workflow/schemas/config.schema.yaml`` is the single source of truth:
every key has a description and a default.  :func:`validate_config` fills the defaults,
validates, and raises :class:`ConfigError` with one line per problem, each naming the
key and what was expected and, when it is given the config files, the file and line that
set the key.  :func:`load_config_file` reads a config file as Snakemake does and names the
file, line and column of a YAML syntax error (Snakemake 9's own message names neither).
"""

from __future__ import annotations

import copy
import json
import math
import re
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from . import config_files as cf
from . import settings
from .inputs import census_sources
from .inputs.census_sources import SUPPLEMENT_SOURCES, census_source
from .schema import SCHEMA_PATH, load_schema, merge_config  # noqa: F401 (the schema's home; re-exported for callers of config)


class ConfigError(ValueError):
    """A configuration that must not start a run. The message names every bad key."""


def _finite_number(checker, instance) -> bool:
    """JSON Schema's "number", less NaN and the infinities (YAML's .nan and .inf): no number key
    of the config means anything at either."""
    return jsonschema.Draft202012Validator.TYPE_CHECKER.is_type(instance, "number") and math.isfinite(instance)


#: The config's validator: Draft 2020-12 whose "number" (and so "integer") is finite.
ConfigValidator = jsonschema.validators.extend(
    jsonschema.Draft202012Validator,
    type_checker=jsonschema.Draft202012Validator.TYPE_CHECKER.redefine("number", _finite_number))


#: The config's free text (shown in figure titles; it reaches rule params only as
#: :func:`uastpr.names.param_text`): any character.  Every other string of the config is a
#: path, a name, a column or a code, and may hold no '<', '>' or control character.
FREE_TEXT_KEYS = ("scenario.label", "experiment.description", "map.basemap_attribution")
_MARKUP = re.compile(r"[<>\x00-\x1f\x7f\u2028\u2029]")


def _markup_in_strings(node, path=()) -> list[str]:
    """A '<', '>' or control character in a config string other than :data:`FREE_TEXT_KEYS`."""
    if isinstance(node, dict):
        return [m for k, v in node.items() for m in _markup_in_strings(v, (*path, k))]
    if isinstance(node, list):
        return [m for i, v in enumerate(node) for m in _markup_in_strings(v, (*path, i))]
    if isinstance(node, str) and _key(path) not in FREE_TEXT_KEYS:
        bad = _MARKUP.search(node)
        if bad:
            return [f"config key '{_key(path)}': {node!r} holds {bad.group()!r}; expected a path, name or code without "
                    "'<', '>' or control characters (line breaks, tabs)"]
    return []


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
    if v == "type" and isinstance(inst, float) and not math.isfinite(inst):
        return f"config key '{key}': expected a finite number, got {inst!r}. {what}"
    if v == "type":
        return (f"config key '{key}': expected {error.validator_value}, got {inst!r} ({type(inst).__name__})."
                f"{_number_hint(inst, error.validator_value)} {what}")
    if v in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        sym = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}[v]
        return f"config key '{key}': expected a value {sym} {error.validator_value}, got {inst!r}. {what}"
    if v == "enum":
        return f"config key '{key}': expected one of {error.validator_value}, got {inst!r}. {what}"
    if v == "pattern":
        return f"config key '{key}': expected {what or 'a string matching ' + error.validator_value}, got {inst!r}"
    if v == "oneOf" and error.context:  # the error of the branch of the value's form (number, array, object)
        wanted = ("number" if isinstance(inst, (int, float)) and not isinstance(inst, bool)
                  else "array" if isinstance(inst, list) else "object")
        mine = [e for e in error.context if error.validator_value[e.schema_path[0]].get("type") == wanted
                and e.validator != "type"]
        if not key.endswith("shelter"):
            if mine:
                return _describe(jsonschema.exceptions.best_match(mine)).rstrip() + f" {what}"
            return f"config key '{key}': expected {what or 'one of the forms ' + error.message}, got {inst!r}"
        if isinstance(inst, dict):
            form = "landcover" if "landcover" in inst else "raster" if "raster" in inst else None
            branches = error.validator_value
            mine = [e for e in mine if form is not None and form in branches[e.schema_path[0]]["properties"]]
        if mine:
            return _describe(jsonschema.exceptions.best_match(mine))
        return (f"config key '{key}': expected a number in [0, 1], {{landcover: {{...}}}} or {{raster: <path>}}, "
                f"got {inst!r}. {what}")
    if v in ("minItems", "maxItems"):
        return f"config key '{key}': wrong number of items ({len(inst)}); {error.message}. {what}"
    return f"config key '{key}': {error.message}. {what}"


_YAML11_EXPONENT = re.compile(r"^([-+]?)([0-9]+)(?:\.([0-9]*))?([eE][-+]?[0-9]+)$")


def _number_hint(inst, expected) -> str:
    """A hint for a string that YAML 1.1 (PyYAML, Snakemake) did not read as the number it looks like."""
    wanted = expected if isinstance(expected, list) else [expected]
    if not isinstance(inst, str) or not {"number", "integer"} & set(wanted):
        return ""
    m = _YAML11_EXPONENT.match(inst.strip())
    if not m:
        return ""
    sign, whole, frac, exp = m.groups()
    value = float(inst)
    if "number" not in wanted and value.is_integer():
        return f" YAML reads {inst} as a string, not a number; write {int(value)}."
    letter, power = exp[0], exp[1:]
    if power[0] not in "+-":
        power = "+" + power
    return (f" YAML 1.1 reads {inst} as a string: a number in exponent form needs a dot and a signed exponent, "
            f"write {sign}{whole}.{frac or '0'}{letter}{power}.")


def _raw_scenario_nulls(config: dict | None) -> dict | None:
    """A hub given only as ``scenario.hub_lonlat`` leaves ``hub_xy`` and ``extent`` to be derived
    (their schema defaults are RD coordinates): set the keys the raw config omits to null."""
    sc = (config or {}).get("scenario")
    if not isinstance(sc, dict) or sc.get("hub_lonlat") is None:
        return config
    config = {**config, "scenario": dict(sc)}
    for key in ("hub_xy", "extent"):
        config["scenario"].setdefault(key, None)
    return config


def resolve_scenario(cfg: dict) -> list[str]:
    """Resolve the analysis CRS, the hub and the extent of ``cfg["scenario"]`` in place.

    ``crs`` must be a projected CRS in metres (:func:`uastpr.physics.grid.crs_problem`); it is
    normalised ('EPSG:32631').  ``hub_lonlat`` (WGS 84 degrees) gives ``hub_xy`` in that CRS; a
    ``hub_xy`` given beside it must be that point (to 0.01 m), so a resolved config resolves to
    itself.  A null ``extent`` becomes the square around the hub of half side the largest of
    ``service_radius_m``, ``demand.he.service_radius_m`` and ``square_side_m / 2``, plus
    ``extent_margin_m``, snapped outward to multiples of the cell size, ``plan.cell_m`` and (for
    the synthetic census) ``census.synthetic.grid_cell_m``.  Returns the problems found.
    """
    from .physics.grid import crs_problem, derived_extent, lonlat_to_xy, normalize_crs, snap_unit

    sc = cfg["scenario"]
    problem = crs_problem(sc["crs"])
    if problem:
        return [f"config key 'scenario.crs': {problem}"]
    sc["crs"] = normalize_crs(sc["crs"])
    ll = sc["hub_lonlat"]
    if ll is not None:
        lon, lat = ll
        if not (-180 <= lon <= 180 and -90 < lat < 90):
            return [f"config key 'scenario.hub_lonlat': expected [longitude, latitude] in degrees (WGS 84), "
                    f"longitude in [-180, 180] and latitude in (-90, 90), got {ll}"]
        x, y = lonlat_to_xy(sc["crs"], lon, lat)
        if not (math.isfinite(x) and math.isfinite(y)):
            return [f"config key 'scenario.hub_lonlat': {ll} has no coordinates in scenario.crs {sc['crs']}"]
        if sc["hub_xy"] is not None and math.hypot(sc["hub_xy"][0] - x, sc["hub_xy"][1] - y) > 0.01:
            return [f"config keys 'scenario.hub_xy' and 'scenario.hub_lonlat': give one of them; hub_lonlat {ll} "
                    f"is [{x:.2f}, {y:.2f}] in {sc['crs']}, hub_xy is {sc['hub_xy']} (a config merged over "
                    "config/config.yaml inherits its hub_xy and extent: set scenario.hub_xy: null, and "
                    "scenario.extent: null to derive the extent)"]
        sc["hub_xy"] = [x, y]
    elif sc["hub_xy"] is None:
        return ["config key 'scenario.hub_xy': the hub is required, as scenario.hub_xy (in scenario.crs) or "
                "scenario.hub_lonlat (degrees)"]
    if sc["extent"] is None:
        cell = sc["cell_size_m"]
        lengths = [cell, cfg["plan"]["cell_m"]]
        if cfg["census"]["source"] == "synthetic":
            lengths.append(cfg["census"]["synthetic"]["grid_cell_m"])
        reach = max(sc["service_radius_m"], cfg["demand"]["he"]["service_radius_m"], sc["square_side_m"] / 2)
        sc["extent"] = derived_extent(sc["hub_xy"], reach + sc["extent_margin_m"], snap_unit(*lengths))
    return []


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
        from .physics.grid import outside_area_of_use

        where = outside_area_of_use(sc["crs"], hx, hy)
        if where:
            errs.append(f"config key 'scenario.hub_xy': hub {sc['hub_xy']} in scenario.crs {sc['crs']} lies {where}; "
                        "is it in another CRS? (a config merged over config/config.yaml inherits its RD hub_xy and "
                        "extent: set them to null and give scenario.hub_lonlat, or give them in scenario.crs; "
                        "if the hub is right, choose a CRS whose area of use holds it, e.g. the UTM zone of its "
                        "longitude)")
        margin = min(hx - xmin, xmax - hx, hy - ymin, ymax - hy)
        radii = {"scenario.service_radius_m": sc["service_radius_m"],
                 "demand.he.service_radius_m": cfg["demand"]["he"]["service_radius_m"],
                 "scenario.square_side_m (half)": sc["square_side_m"] / 2}
        for name, r in radii.items():
            if r > margin + 1e-9:
                errs.append(f"config key '{name}': {r} m reaches outside scenario.extent "
                            f"(the hub is {margin:g} m from its nearest edge)")
    census = cfg["census"]
    typed = settings.census(census)
    source = census_source(typed)
    if source.path is not None:
        if not census["path"]:
            errs.append(f"config key 'census.path': required for census.source '{census['source']}'")
        elif not (repo / census["path"]).is_file():
            errs.append(f"config key 'census.path': file not found: {repo / census['path']}")
        elif source.path == "raster":
            errs += cf.raster_file_checks("census.path", repo / census["path"], integer=False)
        else:
            errs += cf.census_file_checks({**census, "column_checked": census_sources.census_column(typed)},
                                          repo / census["path"])
    if source.landcover:
        errs += cf.landcover_checks(census, repo)
    errs += cf.shelter_checks(cfg, repo)
    if census["supplement_path"]:
        sp = repo / census["supplement_path"]
        if not source.supplement:
            errs.append(f"config key 'census.supplement_path': only for census.source "
                        f"{' or '.join(SUPPLEMENT_SOURCES)}, not '{census['source']}'")
        elif not sp.is_file():
            errs.append(f"config key 'census.supplement_path': file not found: {sp}")
        else:
            column = census_sources.supplement_column(typed)
            errs += [e.replace("'census.path'", "'census.supplement_path'")
                     for e in cf.census_file_checks({**census, "layer": None, "column_key": "census.supplement_column",
                                                   "column_checked": column}, sp)]
    if census["source"] == "synthetic":
        g = census["synthetic"]["grid_cell_m"]
        for name, v in zip(("xmin", "ymin", "xmax", "ymax"), sc["extent"]):
            if abs(v / g - round(v / g)) > 1e-9:
                errs.append(f"config key 'census.synthetic.grid_cell_m': {g} m does not divide "
                            f"scenario.extent {name}={v}")
        if abs(g / cell - round(g / cell)) > 1e-9:
            errs.append(f"config key 'census.synthetic.grid_cell_m': {g} m is not a multiple of "
                        f"scenario.cell_size_m={cell}")
        syn = census["synthetic"]
        if (syn["residents_in_square"] < syn["residents_in_radius"]
                and sc["square_side_m"] / 2 >= sc["service_radius_m"]):
            errs.append("config key 'census.synthetic.residents_in_square': must be >= residents_in_radius "
                        "when the square contains the service circle")
    wind = cfg["wind"]
    if wind["source"] in ("knmi", "csv", "era5"):
        if not wind["path"]:
            errs.append(f"config key 'wind.path': required for wind.source '{wind['source']}'")
        elif not (repo / wind["path"]).is_file():
            errs.append(f"config key 'wind.path': file not found: {repo / wind['path']}")
        elif wind["source"] == "csv":
            errs += cf.wind_csv_checks(wind, repo / wind["path"])
        elif wind["source"] == "era5":
            errs += cf.era5_checks(repo / wind["path"], sc["hub_xy"], sc["crs"], wind["era5_max_distance_km"])
        else:
            errs += cf.knmi_checks(repo / wind["path"])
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
    # the SORA 2.5 iGRC keys (not schema-required, so that the message names the UA type)
    for i, u in enumerate(cfg["ua_types"]):
        for key, unit in (("characteristic_dimension_m", "m"), ("max_speed_ms", "m/s")):
            if key not in u:
                errs.append(f"config key 'ua_types[{i}]' (UA type '{u['name']}'): missing '{key}' ({unit}), needed "
                            f"by the SORA 2.5 iGRC (rules assess_he_sora, assess_blom_sora)")
    errs += _mode_checks(cfg["ua_types"])
    fg, ov = cfg["sora"]["flight_geography_half_width_m"], cfg["sora"]["operational_volume_half_width_m"]
    if fg > ov:
        errs.append(f"config key 'sora.flight_geography_half_width_m': {fg} m is wider than "
                    f"sora.operational_volume_half_width_m={ov} m, which holds it")
    try:
        from .outputs.intents import parse_start_time

        parse_start_time(cfg["intents"]["start_time_utc"])
    except ValueError as exc:
        errs.append(f"config key 'intents.start_time_utc': {exc}")
    dc = cfg["sora"]["density_cell_m"]
    if dc is not None and abs(dc / cell - round(dc / cell)) > 1e-9:
        errs.append(f"config key 'sora.density_cell_m': {dc} m is not a multiple of scenario.cell_size_m={cell}")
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
    if cfg["map"]["basemap_url"] is not None:
        from .outputs.webmap import basemap_url_problem

        problem = basemap_url_problem(cfg["map"]["basemap_url"])
        if problem:
            errs.append(f"config key 'map.basemap_url': {problem}")
    return errs + cf.operation_checks(cfg, repo, names) + cf.time_of_day_checks(cfg, repo)


def _mode_checks(ua_types: list[dict]) -> list[str]:
    """The descent modes of each UA type (``descent_modes``, ``parachute``, ``glide``)."""
    errs = []
    for i, u in enumerate(ua_types):
        where = f"config key 'ua_types[{i}]' (UA type '{u['name']}')"
        mix = settings.descent_modes(u)
        total = sum(mix.values())
        if abs(total - 1.0) > 1e-9:
            errs.append(f"{where}: descent_modes {mix} add up to {total:g}, expected 1")
        if mix.get("parachute", 0) > 0 and "parachute" not in u:
            errs.append(f"{where}: descent_modes has a parachute share but the type has no 'parachute' block")
        if mix.get("gliding", 0) > 0:
            if "glide" not in u:
                errs.append(f"{where}: descent_modes has a gliding share but the type has no 'glide' block")
            if "characteristic_dimension_m" not in u:
                errs.append(f"{where}: gliding needs characteristic_dimension_m (the span of its crash area)")
        delay = u.get("parachute", {}).get("deploy_delay_s")
        if isinstance(delay, list) and delay[0] > delay[1]:
            errs.append(f"{where}: parachute.deploy_delay_s {delay}: low above high")
    return errs


#: The keys of a source section that describe its input record (a file, its columns, layer,
#: units, measurement height): a layer that names another source drops these from the layers
#: below it; the model keys of the section (wind shear, cut-off, supersampling, weights) stay.
SOURCE_FILE_KEYS = {
    "census": ("path", "column", "layer", "supplement_path", "supplement_column", "raster_units", "landcover_path"),
    "wind": ("path", "measurement_height_m", "csv_columns"),
}
SOURCE_SECTIONS = tuple(SOURCE_FILE_KEYS)


def restart_changed_sources(config: dict, configfiles: Sequence[Path | str] = (),
                            cli_config: dict | None = None) -> dict:
    """``config`` with the input-record keys of ``census`` and ``wind`` dropped where a later layer changed the source.

    Snakemake merges the config layers (``configfiles``, lowest precedence first, then
    ``cli_config``) key by key, so an overlay that switches ``census.source`` from the
    default's ``dasymetric`` to ``raster`` would inherit the default's ``supplement_path``,
    ``column`` and ``landcover_path``.  Here, a layer whose ``<section>.source`` differs from
    the source merged so far drops the section's :data:`SOURCE_FILE_KEYS` (the record: files,
    columns, layer, units, measurement height) of the layers below it, which take the schema
    defaults; the section's other keys (model parameters such as ``wind.shear_exponent``) and
    a layer naming the same source, or none, merge as Snakemake merges them.  Without layers (a
    config given as a dict) ``config`` is returned unchanged.
    """
    layers = [load_config_file(f) for f in configfiles]
    if cli_config:
        layers.append(cli_config)
    if not layers:
        return config
    out = dict(config)
    for section, start in source_restarts(layers).items():
        if start == 0 or not isinstance(out.get(section), dict):
            continue
        merged = dict(out[section])
        for key in SOURCE_FILE_KEYS[section]:
            merged.pop(key, None)
            for layer in layers[start:]:
                part = layer.get(section) if isinstance(layer, dict) else None
                if isinstance(part, dict) and key in part:
                    merged[key] = merge_config(merged[key], part[key]) if isinstance(part[key], dict) and isinstance(
                        merged.get(key), dict) else part[key]
        out[section] = merged
    return out


def source_restarts(layers: Sequence[Any]) -> dict[str, int]:
    """Per source section, the index of the last layer that started it afresh (0: none did)."""
    starts = {}
    for section in SOURCE_SECTIONS:
        starts[section], source = 0, None
        for i, layer in enumerate(layers):
            part = layer.get(section) if isinstance(layer, dict) else None
            if not isinstance(part, dict) or "source" not in part:
                continue
            if source is not None and part["source"] != source:
                starts[section] = i
            source = part["source"]
    return starts


#: Config keys renamed: old key → new key (a config that still sets the old one is told so).
RENAMED_KEYS = {("model", "shelter_probability"): "model.shelter"}


def _renamed_keys(config: dict) -> list[str]:
    msgs = []
    for (section, name), new in RENAMED_KEYS.items():
        if isinstance(config.get(section), dict) and name in config[section]:
            msgs.append(f"config key '{section}.{name}' was renamed to '{new}' (a number is the constant P(S), "
                        f"as before); write {new}: {config[section][name]!r}")
        vary = (config.get("experiment") or {}).get("vary") or {}
        if isinstance(vary, dict) and f"{section}.{name}" in vary:
            msgs.append(f"config key 'experiment.vary.{section}.{name}' was renamed to 'experiment.vary.{new}'")
    return msgs


def validate_config(config: dict | None, repo: Path | str | None = None, schema: dict | None = None, *,
                    configfiles: Sequence[Path | str] = (), cli_config: dict | None = None,
                    mem_limit_mb: int | None = None) -> dict:
    """Fill defaults, validate against the schema and cross-check; return the full config.

    Raises :class:`ConfigError` listing every problem (key and expectation) at once.
    ``configfiles`` (lowest precedence first) and ``cli_config`` (Snakemake's ``--config``)
    are where the config came from: each message then names the file and line that set its
    key.  The largest job's memory must fit ``mem_limit_mb`` (default
    :func:`uastpr.resources.mem_limit_mb`).
    """
    from .resources import check_memory

    schema = schema or load_schema()
    repo = Path(repo) if repo is not None else SCHEMA_PATH.parents[2]
    config = restart_changed_sources(config or {}, configfiles, cli_config)
    cfg = fill_defaults(_raw_scenario_nulls(config) or {}, schema)
    validator = ConfigValidator(schema)
    msgs = _renamed_keys(config)
    if msgs:  # the old key would also be an unknown key: say only that it was renamed
        for (section, name) in RENAMED_KEYS:
            if isinstance(cfg.get(section), dict):
                cfg[section].pop(name, None)
    errors = sorted(validator.iter_errors(cfg), key=lambda e: [str(p) for p in e.absolute_path])
    msgs += [_describe(e) for e in errors if not (msgs and e.validator == "additionalProperties")]
    msgs += _markup_in_strings(cfg)
    if not msgs:
        msgs = resolve_scenario(cfg)
    if not msgs:
        msgs = _cross_checks(cfg, repo)
        if not msgs:
            msgs = check_memory(cfg, mem_limit_mb)
    if not msgs:
        msgs = _check_experiment(cfg, repo, schema)
    if msgs:
        locate = KeyLocator(configfiles, cli_config)
        msgs = [locate.annotate(m) for m in msgs]
        raise ConfigError("invalid configuration:\n  - " + "\n  - ".join(msgs))
    return cfg


# ---------------------------------------------------------------- where a key was set, YAML errors


def _key_tokens(key: str) -> list[str | int]:
    """'plan.ratios[1]' -> ['plan', 'ratios', 1]."""
    out: list[str | int] = []
    for part in key.split("."):
        m = re.fullmatch(r"([^\[]*)((?:\[\d+\])*)", part)
        name, idx = (m.group(1), m.group(2)) if m else (part, "")
        if name:
            out.append(name)
        out += [int(i) for i in re.findall(r"\[(\d+)\]", idx)]
    return out


class KeyLocator:
    """Finds the file and line (or ``--config``) that set a config key, highest precedence first."""

    _KEY = re.compile(r"config keys? '([^']+)'")

    def __init__(self, configfiles: Iterable[Path | str] = (), cli_config: dict | None = None):
        self.files = [Path(f) for f in configfiles]
        self.cli = cli_config or {}
        self._nodes: dict[Path, Any] = {}

    def _node(self, path: Path):
        if path not in self._nodes:
            try:
                with open(path, encoding="utf-8") as fh:
                    self._nodes[path] = yaml.compose(fh, Loader=yaml.SafeLoader)
            except (OSError, yaml.YAMLError):
                self._nodes[path] = None
        return self._nodes[path]

    @staticmethod
    def _walk(node, tokens):
        """The key node of ``tokens`` under ``node`` (a dotted key may be one mapping key), or None."""
        if not tokens:
            return None
        if isinstance(node, yaml.SequenceNode):
            if isinstance(tokens[0], int) and tokens[0] < len(node.value):
                item = node.value[tokens[0]]
                return item if len(tokens) == 1 else KeyLocator._walk(item, tokens[1:])
            return None
        if not isinstance(node, yaml.MappingNode):
            return None
        names = {k.value: (k, v) for k, v in node.value if isinstance(k, yaml.ScalarNode)}
        n = 0
        while n < len(tokens) and isinstance(tokens[n], str):
            n += 1
        for j in range(n, 0, -1):  # the longest dotted prefix that is a key (experiment.vary keys hold dots)
            joined = ".".join(tokens[:j])
            if joined in names:
                k, v = names[joined]
                return k if j == len(tokens) else KeyLocator._walk(v, tokens[j:])
        return None

    def locate(self, key: str) -> str | None:
        """Where the winning setting of ``key`` is: 'at FILE:LINE', 'set by --config', or None."""
        tokens = _key_tokens(key.split(" ")[0])
        node: Any = self.cli
        for t in tokens:
            if isinstance(node, dict) and t in node:
                node = node[t]
            elif isinstance(node, list) and isinstance(t, int) and t < len(node):
                node = node[t]
            else:
                break
        else:
            if tokens:
                return "set by --config"
        floor = 0
        if len(tokens) > 1 and tokens[1] in SOURCE_FILE_KEYS.get(tokens[0], ()):
            # layers below a source change do not set the section's record keys
            layers = [load_config_file(f) for f in self.files] + ([self.cli] if self.cli else [])
            floor = source_restarts(layers)[tokens[0]]
        for path in reversed(self.files[floor:]):
            root = self._node(path)
            found = self._walk(root, tokens) if root is not None else None
            if found is not None:
                return f"at {path}:{found.start_mark.line + 1}"
        return None

    def annotate(self, msg: str) -> str:
        """``msg`` with the file and line of its (first) config key after the key's name."""
        if not self.files and not self.cli:
            return msg
        m = self._KEY.search(msg)
        key = m.group(1) if m else None
        if key is not None and msg.startswith("experiment variant"):
            # the variant's value comes from experiment.vary, not from where the base config sets the key
            where = self.locate(f"experiment.vary.{key.split(' ')[0]}")
            return msg[:m.end()] + f" ({where})" + msg[m.end():] if where else msg
        if key is None:
            m2 = re.match(r"unknown key\(s\) \['([^']+)'.*?\] (?:in '([^']+)'|at the top level)", msg)
            if not m2:
                return msg
            key = f"{m2.group(2)}.{m2.group(1)}" if m2.group(2) else m2.group(1)
            where = self.locate(key)
            return msg[:m2.end()] + f" ({where})" + msg[m2.end():] if where else msg
        where = self.locate(key)
        if not where:
            return msg
        return msg[:m.end()] + f" ({where})" + msg[m.end():]


def snakemake_sources(workflow) -> dict:
    """Where Snakemake took the config from, as ``validate_config`` keywords (``configfiles``, ``cli_config``).

    ``workflow.configfiles`` lists the ``--configfile`` files first, then the Snakefile's
    ``configfile:`` files; the command-line files take precedence over the Snakefile's,
    and ``--config`` over both.
    """
    cli_files = [Path(f).absolute() for f in workflow.config_settings.configfiles]
    snakefile_files = [Path(f).absolute() for f in workflow.configfiles if Path(f).absolute() not in cli_files]
    return {"configfiles": snakefile_files + cli_files, "cli_config": dict(workflow.config_settings.config)}


def load_config_file(path: Path | str) -> Any:
    """A config file read as Snakemake reads it (JSON, else YAML); a YAML error names file, line and column."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"config file {path}: cannot read it ({exc.strerror})") from None
    try:
        return json.loads(text)
    except ValueError:
        pass
    try:
        return yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        what = exc.problem or "syntax error"
        cm = exc.context_mark
        if exc.context:
            what += f" ({exc.context}" + (f" at line {cm.line + 1}, column {cm.column + 1}" if cm else "") + ")"
        raise ConfigError(f"{where}: not valid YAML: {what}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from None


def check_config_files(paths: Iterable[Path | str]) -> None:
    """Raise :class:`ConfigError` naming file and line of every config file that is not valid YAML/JSON."""
    msgs = []
    for p in paths:
        try:
            load_config_file(p)
        except ConfigError as exc:
            msgs.append(str(exc))
    if msgs:
        raise ConfigError("invalid configuration file:\n  - " + "\n  - ".join(msgs))


def configfile_args(argv: Sequence[str]) -> list[str]:
    """The files of ``--configfile`` / ``--configfiles`` in a Snakemake command line."""
    files, taking = [], False
    for arg in argv:
        if arg in ("--configfile", "--configfiles"):
            taking = True
        elif arg.startswith(("--configfile=", "--configfiles=")):
            files.append(arg.partition("=")[2])
            taking = False
        elif arg.startswith("-"):
            taking = False
        elif taking:
            files.append(arg)
    return files


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m uastpr.config SNAKEMAKE-ARGS…``: check the YAML of the default config and every --configfile."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        check_config_files([SCHEMA_PATH.parents[2] / "config" / "config.yaml", *configfile_args(argv)])
    except ConfigError as exc:
        print(f"uastpr: {exc}", file=sys.stderr)
        return 1
    return 0


def _check_experiment(cfg: dict, repo: Path, schema: dict) -> list[str]:
    """The experiment section, and every variant's config (validated as a config of its own)."""
    from .studies import experiment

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
    """The population column to read for the configured census source
    (:func:`uastpr.inputs.census_sources.census_column`)."""
    return census_sources.census_column(settings.census(cfg["census"]))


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


if __name__ == "__main__":
    sys.exit(main())
