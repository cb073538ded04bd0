"""The configuration as typed objects, built once: the one place that turns a validated config
(or a rule's ``cfg`` param, the config cut to the keys its job reads) into the frozen objects the
library takes, and the one home of each decision made on the way.

=========================  ==================================================================
builder                    typed object, and the decision it holds
=========================  ==================================================================
:func:`ua_type`            :class:`~uastpr.physics.ua.UAType`: a ``ua_types`` entry, its
                           ``descent_modes`` resolved (default all ballistic) and its
                           ``parachute`` / ``glide`` blocks with the schema's defaults (the
                           validation fills none inside array items)
:func:`ua_types`           every UA type, in the config's order (a flight's ``ua_type`` index)
:func:`he_ua_type`         the UA type every He OD flight flies (``demand.he.ua_type``)
:func:`heights`            :class:`~uastpr.physics.ua.FlightHeights` of ``profile``
:func:`model_params`       :class:`~uastpr.risk.simulate.ModelParams` of ``model`` and ``wind``
:func:`estimator_model`    the estimators' keywords of ``model`` (shelter as the kernel's constant)
:func:`shelter`            :class:`~uastpr.inputs.shelter.Shelter` of ``model.shelter``
:func:`grid`               :class:`~uastpr.physics.grid.Grid` of ``scenario``
:func:`census`             :class:`~uastpr.inputs.census_sources.Census` of ``census`` (its
                           source then decides the files and column: ``census_sources``)
:func:`hubs`, hubs_xy      :class:`~uastpr.inputs.hubs.Hub` of ``operation.hubs`` or the scenario's hub
:func:`route_source`       :class:`~uastpr.inputs.routes_in.RouteSource` of ``operation.routes``
:func:`intent_settings`    :class:`~uastpr.outputs.intents.IntentSettings` of ``intents``
:func:`volume_aware`       :class:`~uastpr.studies.volume_aware.Settings` of ``volume_aware``
HE_SENSITIVITY_REUSED      He Experiment III's parameters that reuse the stored runs, and the
                           rest (``HE_SENSITIVITY_RESIMULATED``), which re-simulate
sensitivity_config         the config of one He Experiment III value, and (sensitivity_is_base)
                           whether it is the config itself
=========================  ==================================================================

Below the stages nothing reads the config dict: the stages build what they hand down here.
The study overlays (:mod:`uastpr.studies.convergence`, ``.experiment``, ``.mitigations``) stay on
the dict on purpose: they derive whole configurations (a run count, a variant, a sweep point),
which the workflow cuts into the rules' params before any of these objects is built.

Light to import (0.1 s, the schema read once): the workflow's rule files call :func:`hubs_xy`
while Snakemake parses them, so the heavier modules are imported where they are used.
"""

from __future__ import annotations

import copy
import functools
import numbers
from collections.abc import Mapping

from .inputs.hubs import Hub
from .physics.ua import FlightHeights, Glide, Parachute, UAType
from .risk.reuse import REUSABLE_MODEL_KEYS


def _he_sensitivity_parameters() -> tuple[str, ...]:
    from .schema import load_schema

    he = load_schema()["properties"]["demand"]["properties"]["he"]["properties"]
    return tuple(he["sensitivity"]["properties"])


#: He Experiment III's parameters (the schema's ``demand.he.sensitivity`` keys), and the two
#: groups they fall in: those that reuse the base simulation's stored runs
#: (:data:`uastpr.risk.reuse.REUSABLE_MODEL_KEYS`) and those that re-simulate the descents
#: (rule ``reuse_he_runs`` / ``simulate_he_sensitivity``).
HE_SENSITIVITY_PARAMETERS = _he_sensitivity_parameters()
HE_SENSITIVITY_REUSED = tuple(p for p in HE_SENSITIVITY_PARAMETERS if p in REUSABLE_MODEL_KEYS)
HE_SENSITIVITY_RESIMULATED = tuple(p for p in HE_SENSITIVITY_PARAMETERS if p not in REUSABLE_MODEL_KEYS)


def sensitivity_config(cfg: Mapping, param: str, value: float) -> dict:
    """A copy of ``cfg`` with one He Experiment III parameter changed (``frontal_area_m2`` is
    the He UA type's, :func:`he_ua_type`; every other parameter is a ``model`` key)."""
    out = copy.deepcopy(dict(cfg))
    if param == "frontal_area_m2":
        out["ua_types"][he_ua_type(out)[0]]["frontal_area_m2"] = float(value)
    elif param in out["model"]:
        out["model"][param] = float(value)
    else:
        raise ValueError(f"unknown He Experiment III parameter '{param}'")
    return out


def sensitivity_is_base(cfg: Mapping, param: str, value: float) -> bool:
    """Whether He Experiment III's ``param`` = ``value`` is ``cfg`` itself (the value is the
    configured one, e.g. ``cd_mean`` 0.7 of the default): that variant's simulation and reduction
    are the volume-sweep ratio's, bit for bit, so the workflow takes that ratio's files for it."""
    return sensitivity_config(cfg, param, value) == dict(cfg)


@functools.cache
def block_defaults(block: str) -> dict:
    """The schema's defaults of the optional keys of a UA type's ``block`` (``parachute``,
    ``glide``): the validation fills in no defaults inside array items, so they are read here."""
    from .schema import load_schema

    spec = load_schema()["properties"]["ua_types"]["items"]["properties"][block]
    required = set(spec.get("required", ()))
    return {k: v["default"] for k, v in spec["properties"].items() if "default" in v and k not in required}


def _optional(entry: Mapping, key: str) -> float | None:
    v = entry.get(key)
    return None if v is None else float(v)


#: A UA type's descent modes when its entry gives none: all ballistic.
DEFAULT_DESCENT_MODES = {"ballistic": 1.0}


def descent_modes(entry: Mapping) -> dict:
    """The descent-mode mix of a ``ua_types`` entry (mode → probability), :data:`DEFAULT_DESCENT_MODES`
    when it gives none."""
    return dict(entry.get("descent_modes") or DEFAULT_DESCENT_MODES)


def ua_type(entry: Mapping) -> UAType:
    """The :class:`UAType` of one validated ``ua_types`` entry."""
    mix = descent_modes(entry)
    chute = glide = None
    if entry.get("parachute") is not None:
        pc = {**block_defaults("parachute"), **entry["parachute"]}
        delay = pc["deploy_delay_s"]
        lo, hi = (delay, delay) if isinstance(delay, numbers.Real) else delay
        chute = Parachute(float(pc["canopy_cd_area_m2"]), (float(lo), float(hi)), float(pc["inflation_s"]),
                          float(pc["failure_probability"]), float(pc["min_height_m"]))
    if entry.get("glide") is not None:
        g = {**block_defaults("glide"), **entry["glide"]}
        glide = Glide(float(g["airspeed_ms"]), float(g["glide_ratio"]), float(g["friction_coefficient"]))
    return UAType(name=str(entry["name"]), mass_kg=float(entry["mass_kg"]),
                  payload_max_kg=float(entry["payload_max_kg"]),
                  range_km=float(entry["range_km"]), cruise_speed_ms=float(entry["cruise_speed_ms"]),
                  ascent_speed_ms=float(entry["ascent_speed_ms"]), descent_speed_ms=float(entry["descent_speed_ms"]),
                  frontal_area_m2=float(entry["frontal_area_m2"]), planform_area_m2=float(entry["planform_area_m2"]),
                  characteristic_dimension_m=_optional(entry, "characteristic_dimension_m"),
                  max_speed_ms=_optional(entry, "max_speed_ms"), p_parachute=float(mix.get("parachute", 0.0)),
                  p_gliding=float(mix.get("gliding", 0.0)), parachute=chute, glide=glide)


def ua_types(cfg: Mapping) -> tuple[UAType, ...]:
    """Every UA type of ``cfg["ua_types"]``, in order (a flight's ``ua_type`` indexes them)."""
    return tuple(ua_type(u) for u in cfg["ua_types"])


def ua_named(types, name: str) -> tuple[int, UAType]:
    """The index in ``types`` and the UA type called ``name`` (an unknown name is an error
    naming the types there are)."""
    names = [u.name for u in types]
    if name not in names:
        raise ValueError(f"UA type '{name}' is not one of ua_types {names}")
    k = names.index(name)
    return k, types[k]


def he_ua_type(cfg: Mapping) -> tuple[int, UAType]:
    """The UA type every He OD flight flies (``demand.he.ua_type``): its index in
    ``ua_types`` and the type. The one place that decides it, for the ratio and sensitivity
    simulations, the volume-aware plans, the route profiles and SORA."""
    return ua_named(ua_types(cfg), cfg["demand"]["he"]["ua_type"])


def heights(profile: Mapping) -> FlightHeights:
    """The :class:`FlightHeights` of a ``profile`` section."""
    return FlightHeights(float(profile["hover_height_m"]), float(profile["cruise_height_m"]),
                         float(profile["inbound_extra_height_m"]))


def model_params(cfg: Mapping, fn_max: int = 10):
    """The :class:`~uastpr.risk.simulate.ModelParams` of ``model`` and ``wind.shear_exponent``:
    ``shelter_probability`` is ``model.shelter`` when it is a number, else 0 (a spatial
    shelter is in the exposed population, :func:`uastpr.inputs.shelter.population_at_risk`);
    ``fn_max`` the FN curve's largest N (the caller passes ``simulation.fn_max``)."""
    from .risk.simulate import ModelParams

    m = dict(cfg["model"])
    if "shelter" in m:
        m["shelter_probability"] = shelter(m.pop("shelter")).kernel_constant
    keys = [f for f in ModelParams.__dataclass_fields__ if f in m]
    return ModelParams(**{k: m[k] for k in keys}, shear_exponent=cfg["wind"]["shear_exponent"], fn_max=fn_max)


def estimator_model(cfg: Mapping) -> dict:
    """The keywords of the estimators (:class:`uastpr.risk.estimator.PathEstimator`,
    :func:`uastpr.risk.route_profile.route_profiles`) from the ``model`` section:
    ``shelter_probability`` is the kernel's constant of ``model.shelter`` (0 for a spatial
    shelter, whose P(S) is then in the exposed population the caller passes)."""
    model = cfg["model"]
    return {"failure_rate_per_h": model["failure_rate_per_h"], "fatality_a_j": model["fatality_a_j"],
            "fatality_b": model["fatality_b"], "shelter_probability": shelter(model["shelter"]).kernel_constant}


def shelter(value, landcover_path: str | None = None):
    """The :class:`~uastpr.inputs.shelter.Shelter` of a ``model.shelter`` value: a number, or
    ``{landcover: {path, classes, other, outside}}`` (a null ``path`` is ``landcover_path``,
    ``census.landcover_path``) or ``{raster: <path>, outside}``, with their defaults."""
    from .inputs.shelter import Shelter, is_constant

    if is_constant(value):
        return Shelter("constant", probability=float(value))
    if "landcover" in value:
        lc = value["landcover"]
        return Shelter("landcover", path=lc.get("path") or landcover_path,
                       classes=tuple((int(c["class"]), float(c["probability"])) for c in lc.get("classes", [])),
                       other=float(lc.get("other", 0.0)), outside=float(lc.get("outside", 0.0)))
    return Shelter("raster", path=value["raster"], outside=float(value.get("outside", 0.0)))


def grid(scenario: Mapping):
    """The :class:`~uastpr.physics.grid.Grid` of a validated ``scenario`` (its ``extent``
    resolved; ``crs`` optional)."""
    from .physics.grid import DEFAULT_CRS, Grid, normalize_crs

    xmin, ymin, xmax, ymax = scenario["extent"]
    crs = normalize_crs(scenario.get("crs") or DEFAULT_CRS)
    return Grid(float(xmin), float(ymin), float(xmax), float(ymax), float(scenario["cell_size_m"]), crs)


def census(section: Mapping):
    """The :class:`~uastpr.inputs.census_sources.Census` of a validated ``census`` section (the
    land-cover weights as (class, weight) pairs)."""
    from .inputs.census_sources import Census

    return Census(source=section["source"], path=section["path"], column=section["column"], layer=section["layer"],
                  secret_value=section["secret_value"], uniform_density_per_km2=section["uniform_density_per_km2"],
                  supersample=section["supersample"], supplement_path=section["supplement_path"],
                  supplement_column=section["supplement_column"], raster_units=section["raster_units"],
                  landcover_path=section["landcover_path"], landcover_min_coverage=section["landcover_min_coverage"],
                  landcover_weights=tuple((int(w["class"]), float(w["weight"])) for w in section["landcover_weights"]))


def hubs(cfg: Mapping) -> list[Hub]:
    """The hubs of ``operation.hubs`` in the analysis CRS (``lonlat`` transformed); null or
    absent: one hub named ``hub`` at ``scenario.hub_xy``.  Raises ``ValueError`` for a hub with
    neither or both of ``xy`` and ``lonlat``, or a repeated name."""
    sc = cfg["scenario"]
    spec = (cfg.get("operation") or {}).get("hubs")
    if spec is None:
        return [Hub("hub", float(sc["hub_xy"][0]), float(sc["hub_xy"][1]))]
    from .physics.grid import lonlat_to_xy

    out = []
    for k, h in enumerate(spec):
        xy, ll = h.get("xy"), h.get("lonlat")
        if (xy is None) == (ll is None):
            raise ValueError(f"config key 'operation.hubs[{k}]' ('{h['name']}'): give one of xy and lonlat")
        x, y = xy if xy is not None else lonlat_to_xy(sc["crs"], *ll)
        out.append(Hub(h["name"], float(x), float(y)))
    names = [h.name for h in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"config key 'operation.hubs': hub names must be unique, '{dup[0]}' repeats")
    return out


def hubs_xy(cfg: Mapping) -> list[list[float]]:
    """``[[x, y], …]`` (m) of the hubs the demand flies from (:func:`hubs`)."""
    return [[h.x, h.y] for h in hubs(cfg)]


def route_source(cfg: Mapping, repo):
    """The :class:`~uastpr.inputs.routes_in.RouteSource` of ``operation.routes`` (its path relative
    to ``repo``), with what the routes are checked against: the hubs, the UA types, the
    scenario's CRS and extent and the profile's hover height."""
    from pathlib import Path

    from .inputs.routes_in import RouteSource

    rc = cfg["operation"]["routes"]
    return RouteSource(path=Path(repo) / rc["path"], layer=rc["layer"], crs=cfg["scenario"]["crs"],
                       extent=tuple(float(v) for v in cfg["scenario"]["extent"]), hubs=tuple(hubs(cfg)),
                       ua_types=ua_types(cfg), default_ua_type=rc["ua_type"],
                       default_payload_kg=float(rc["payload_kg"]),
                       hub_snap_m=float(rc["hub_snap_m"]),
                       min_cruise_height_m=float(cfg["profile"]["hover_height_m"]))


def intent_settings(cfg: Mapping):
    """The :class:`~uastpr.outputs.intents.IntentSettings` of ``intents`` and
    ``sora.flight_geography_half_width_m`` (the intent's lateral half-width)."""
    from .outputs.intents import IntentSettings, parse_start_time

    ic = cfg["intents"]
    return IntentSettings(start_time=parse_start_time(ic["start_time_utc"]),
                          ground_wgs84_m=float(ic["ground_height_wgs84_m"]),
                          half_width_m=float(cfg["sora"]["flight_geography_half_width_m"]),
                          vertical_margin_m=float(ic["vertical_margin_m"]), time_margin_s=float(ic["time_margin_s"]))


def volume_aware(section: Mapping):
    """The :class:`~uastpr.studies.volume_aware.Settings` of a validated ``volume_aware`` section."""
    from .studies.volume_aware import Settings

    return Settings(hub_zone_m=float(section["hub_zone_m"]), method=str(section["method"]),
                    area_cells=str(section["area_cells"]), cgr_cap_ratio=section["cgr_cap_ratio"],
                    residents_cap_ratio=section["residents_cap_ratio"], start_ratio=section["start_ratio"],
                    cgr_prices=tuple(section["cgr_prices"]), share_steps=int(section["share_steps"]),
                    max_sweeps=int(section["max_sweeps"]), key_offset=int(section["key_offset"]))
