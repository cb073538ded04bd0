"""Config schema: defaults and descriptions everywhere, and bad values stop the run."""

from __future__ import annotations

import copy
import re

import pytest
import yaml

from uastpr.config import ConfigError, load_schema, validate_config

from conftest import REPO, snakemake


def _walk(schema, path="config"):
    for key, sub in schema.get("properties", {}).items():
        yield f"{path}.{key}", sub
        yield from _walk(sub, f"{path}.{key}")
    items = schema.get("items")
    if isinstance(items, dict):
        yield from _walk(items, f"{path}[]")


def test_every_key_has_description_and_default():
    missing = [(p, k) for p, sub in _walk(load_schema()) for k in ("description", "default") if k not in sub]
    assert missing == []


def test_every_object_rejects_unknown_keys():
    objs = [p for p, sub in _walk(load_schema()) if sub.get("type") == "object"]
    # experiment.vary is a map from config keys to values: its keys are checked by uastpr.experiment
    assert objs and all(sub.get("additionalProperties") is False
                        for p, sub in _walk(load_schema()) if sub.get("type") == "object" and p != "config.experiment.vary")


def test_defaults_fill_an_empty_config():
    cfg = validate_config({})
    assert cfg["model"]["failure_rate_per_h"] == pytest.approx(3.42e-4)
    assert cfg["model"]["shelter_probability"] == 0.9
    assert [u["name"] for u in cfg["ua_types"]] == ["small", "large"]
    assert cfg["scenario"]["cell_size_m"] == 5


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO / "config").glob("*.yaml")))
def test_shipped_configs_validate(name):
    """Every shipped config validates, its scenario is named, and each file it reads is in the
    repository."""
    with open(REPO / "config" / name) as fh:
        raw = yaml.safe_load(fh)
    cfg = validate_config(raw, repo=REPO)
    assert cfg["scenario"]["name"] == raw.get("scenario", {}).get("name", "synthetic-delft")
    for section in ("census", "wind"):
        path = cfg[section].get("path")
        if path:
            assert (REPO / path).resolve().is_relative_to(REPO) and (REPO / path).is_file(), path


@pytest.mark.parametrize(
    "patch, key, expect",
    [
        ({"bogus": 1}, "bogus", "unknown key"),
        ({"model": {"failure_rate_per_h": -1e-4}}, "model.failure_rate_per_h", ">= 0"),
        ({"model": {"shelter_probability": 1.2}}, "model.shelter_probability", "<= 1"),
        ({"model": {"shelter_probability": -0.1}}, "model.shelter_probability", ">= 0"),
        ({"model": {"cd_mean": "high"}}, "model.cd_mean", "expected number"),
        ({"wind": {"synthetic": {"calm_share": 2}}}, "wind.synthetic.calm_share", "<= 1"),
        ({"census": {"source": "osm"}}, "census.source", "expected one of"),
        ({"scenario": {"hub_xy": [1, 2, 3]}}, "scenario.hub_xy", "wrong number of items"),
        ({"model": {"typo_rate": 1}}, "typo_rate", "unknown key"),
        ({"scenario": {"hub_xy": [0, 0]}}, "scenario.hub_xy", "outside scenario.extent"),
        ({"scenario": {"service_radius_m": 9000}}, "scenario.service_radius_m", "reaches outside"),
        ({"scenario": {"extent": [81002, 443000, 88000, 450000]}}, "scenario.extent", "multiple"),
        ({"census": {"source": "cbs_grid"}}, "census.path", "required"),
        ({"census": {"source": "cbs_grid", "path": "nope.gpkg"}}, "census.path", "not found"),
        ({"wind": {"source": "knmi", "path": "nope.txt"}}, "wind.path", "not found"),
        ({"demand": {"blom": {"payload_min_kg": 5.0, "payload_max_kg": 6.0}}}, "demand.blom.payload_min_kg",
         "exceeds every UA type"),
        ({"plan": {"ratios": ["1:1", "-1:4"]}}, "plan.ratios[1]", "non-negative"),
        ({"plan": {"ratios": ["0:0"]}}, "plan.ratios[0]", "both weights 0"),
        ({"plan": {"cell_m": 33}}, "plan.cell_m", "not a multiple"),
        ({"demand": {"he": {"service_radius_m": 4000}}}, "demand.he.service_radius_m", "reaches outside"),
        ({"census": {"source": "uniform", "uniform_density_per_km2": 1500}}, "demand.he.density_threshold_per_km2",
         "no He destination"),
    ],
)
def test_bad_values_name_the_key(patch, key, expect):
    with pytest.raises(ConfigError) as err:
        validate_config(patch)
    msg = str(err.value)
    assert key in msg and expect in msg


def test_a_third_ua_type_is_configuration_not_code():
    cfg = validate_config({})
    extra = copy.deepcopy(cfg["ua_types"][1])
    extra.update(name="heavy", mass_kg=9.0, payload_max_kg=5.0)
    cfg2 = validate_config({"ua_types": cfg["ua_types"] + [extra]})
    assert [u["name"] for u in cfg2["ua_types"]] == ["small", "large", "heavy"]


def test_workflow_refuses_a_bad_config_before_any_job(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  shelter_probability: 1.5\n")
    proc = snakemake("-n", "--configfile", str(bad), "-d", str(tmp_path), check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "model.shelter_probability" in out and "<= 1" in out
    assert not (tmp_path / "results").exists()


def test_config_readme_is_current():
    import importlib.util

    spec = importlib.util.spec_from_file_location("config_docs", REPO / "tools" / "config_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert (REPO / "config" / "README.md").read_text() == mod.render(), "run: python tools/config_docs.py"


@pytest.mark.parametrize("exp, msg", [
    ({"name": "x", "vary": {"model.colour": [1]}}, "experiment.vary.model.colour': cannot be varied"),
    ({"name": "x", "vary": {"scenario.cell_size_m": [5]}}, "experiment.vary.scenario.cell_size_m"),
    ({"name": "he2022", "vary": {"model.cd_mean": [0.5]}}, "'experiment.name': 'he2022' is reserved"),
    ({"name": "x", "vary": {}}, "'experiment.vary': expected at least one parameter"),
    ({"name": "x", "vary": {"model.cd_mean": [-0.5]}}, "experiment variant cd_mean = -0.5: config key 'model.cd_mean'"),
    ({"name": "x", "vary": {"model.runs_per_second": [1, 2]}},
     "'experiment.vary.model.runs_per_second': has no effect in a he2022 experiment"),
])
def test_bad_experiment_names_the_key(exp, msg):
    with pytest.raises(ConfigError, match=re.escape(msg)):
        validate_config({"experiment": exp})
