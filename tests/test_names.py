"""User text that becomes a path or a number: one rule each, applied everywhere.

Names (uastpr.names): every schema key whose value becomes part of a path has the one safe
pattern, the route reader applies it to route names, and ``child_path`` refuses a path out of
its folder.  Numbers: the config validator refuses NaN and ±infinity for every number key of
the schema (walked, not listed).
"""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path

import pytest
import yaml

from conftest import REPO
from uastpr.config import ConfigError, ConfigValidator, load_schema, validate_config
from uastpr.names import (
    PARAM_TEXT_MARK,
    SAFE_NAME_PATTERN,
    UnsafePathError,
    child_path,
    from_param_text,
    name_problem,
    param_text,
)
from uastpr.studies import experiment

QUICK = REPO / "config" / "quick.yaml"
HOSTILE = ["../../ESCAPED", "/tmp/ESCAPED", "a/b", "a\\b", "..", ".", ".hidden", "-rf", "a b", "a\nb", "", "é",
           "x" * 65, "a;rm -rf ~", "$(id)", "<script>", "a..b"]


@pytest.mark.parametrize("name", HOSTILE)
def test_hostile_names_are_not_safe(name):
    assert name_problem(name) is not None
    if len(name) <= 64:  # child_path also takes the pipeline's longer ids
        with pytest.raises(UnsafePathError):
            child_path("/tmp/folder", name, ".plan")


@pytest.mark.parametrize("name", ["centrum-noord", "hub", "r1-4_d17", "A0", "x" * 64])
def test_ordinary_names_are_safe(name):
    assert name_problem(name) is None
    assert child_path("/tmp/folder", name, ".plan") == Path("/tmp/folder") / f"{name}.plan"


def test_child_path_allows_the_pipelines_own_dotted_ids_but_not_dot_dot():
    assert child_path("/tmp/f", "r0.5-1_d3", ".plan").name == "r0.5-1_d3.plan"
    with pytest.raises(UnsafePathError):
        child_path("/tmp/f", "r0..5", ".plan")


def test_child_path_refuses_a_link_out_of_its_folder(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "link.plan").symlink_to(tmp_path / "elsewhere.plan")
    with pytest.raises(UnsafePathError, match="outside its folder"):
        child_path(tmp_path / "out", "link", ".plan")


def _name_keys(schema, path=""):
    """(key, pattern) of every string key named 'name' and of every map whose keys are names."""
    for key, sub in schema.get("properties", {}).items():
        here = f"{path}.{key}" if path else key
        if key == "name" and sub.get("type") == "string":
            yield here, sub.get("pattern")
        if "propertyNames" in sub:
            yield here + ".<key>", sub["propertyNames"].get("pattern")
        yield from _name_keys(sub, here)
    if isinstance(schema.get("items"), dict):
        yield from _name_keys(schema["items"], path + "[]")


@pytest.mark.parametrize("text", ['Delft {x}', '</script><b id="x">&amp;</b>', "50 %u2028 \\ \u2028 \t", "{XMIN},{YMAX}",
                                  "plain"])
def test_param_text_round_trips_and_holds_no_markup_quote_or_brace(text):
    """Free text reaches rule params as param_text: no character a report, a shell line or
    Snakemake's wildcard formatting (braces) would read, and back unchanged."""
    coded = param_text(text)
    assert coded.startswith(PARAM_TEXT_MARK)
    assert not re.search(r'[<>&"\\{}\x00-\x1f\x7f\u2028\u2029]', coded[len(PARAM_TEXT_MARK):]), coded
    assert from_param_text(coded) == text
    assert from_param_text({"a": [coded, 3, None]}) == {"a": [text, 3, None]}


def test_every_name_key_of_the_schema_has_the_safe_pattern():
    keys = dict(_name_keys(load_schema()))
    assert {"scenario.name", "ua_types[].name", "operation.hubs[].name", "mitigations.variants.<key>",
            "experiment.name"} <= set(keys)
    for key, pattern in keys.items():
        # experiment.name may also be empty (no experiment)
        assert pattern in (SAFE_NAME_PATTERN, SAFE_NAME_PATTERN.replace("^", "^(").replace("$", ")?$")), key


def test_the_reserved_experiment_names_cover_every_folder_the_rules_write_per_scenario():
    text = "".join(p.read_text() for p in [*(REPO / "workflow" / "rules").rglob("*.smk"), REPO / "Snakefile"])
    # every path under results/<scenario>/ is named by common.smk's result("<folder>/…")
    folders = set(re.findall(r'\bresult\(f?"([A-Za-z0-9_]+)', text))
    assert {"inputs", "he2022", "blom2021", "mitigations", "operation"} <= folders
    assert folders <= set(experiment.RESERVED_NAMES), folders - set(experiment.RESERVED_NAMES)


# ---------------------------------------------------------------- finite numbers


def _number_nodes(schema, path=""):
    """(key, schema) of every node of the schema whose type admits a number, through properties,
    items, additionalProperties and oneOf / anyOf branches."""
    t = schema.get("type")
    types = t if isinstance(t, list) else [t]
    if "number" in types or "integer" in types:
        yield path, schema
    for key, sub in schema.get("properties", {}).items():
        yield from _number_nodes(sub, f"{path}.{key}" if path else key)
    for part in ("items", "additionalProperties"):
        if isinstance(schema.get(part), dict):
            yield from _number_nodes(schema[part], f"{path}[]" if part == "items" else f"{path}.<key>")
    for part in ("oneOf", "anyOf"):
        for k, sub in enumerate(schema.get(part, [])):
            yield from _number_nodes(sub, f"{path}<{part}{k}>")


def test_every_number_node_of_the_schema_refuses_nan_and_infinity():
    nodes = list(_number_nodes(load_schema()))
    assert len(nodes) > 100
    for key, node in nodes:
        v = ConfigValidator(node)
        assert v.is_valid(node.get("default", 1)) or node.get("default") is None, key
        for bad in (math.nan, math.inf, -math.inf):
            assert not v.is_valid(bad), (key, bad)


def _plain_number_keys(schema, path=()):
    """Dotted paths of the number keys reached through properties alone (no arrays, no maps)."""
    for key, sub in schema.get("properties", {}).items():
        t = sub.get("type")
        types = t if isinstance(t, list) else [t]
        if "number" in types or "integer" in types:
            yield (*path, key)
        if "object" in types:
            yield from _plain_number_keys(sub, (*path, key))


def _set(cfg, keys, value):
    node = cfg
    for k in keys[:-1]:
        if not isinstance(node.get(k), dict):
            node[k] = {}
        node = node[k]
    node[keys[-1]] = value


def test_every_number_key_of_the_config_refuses_nan_and_infinity_naming_the_key():
    base = yaml.safe_load(QUICK.read_text())
    keys = list(_plain_number_keys(load_schema()))
    assert len(keys) > 60
    for keys_ in keys:
        for bad in (math.nan, math.inf):
            cfg = copy.deepcopy(base)
            _set(cfg, keys_, bad)
            with pytest.raises(ConfigError) as exc:
                validate_config(cfg, REPO)
            name = ".".join(keys_)
            assert f"config key '{name}': expected a finite number, got {bad!r}" in str(exc.value), name


@pytest.mark.parametrize("overlay, key", [
    ({"ua_types": [{"name": "small", "mass_kg": 3.0, "payload_max_kg": 1.0, "range_km": 10.0,
                    "cruise_speed_ms": 15.0, "descent_modes": {"ballistic": math.nan}}]},
     "ua_types[0].descent_modes.ballistic"),
    ({"experiment": {"name": "sweep", "vary": {"model.shelter": [0.5, math.nan]}}}, "experiment.vary.model.shelter[1]"),
])
def test_nan_in_a_list_or_a_map_is_refused_naming_the_key(overlay, key):
    cfg = yaml.safe_load(QUICK.read_text())
    cfg.update(overlay)
    with pytest.raises(ConfigError) as exc:
        validate_config(cfg, REPO)
    assert f"config key '{key}': expected a finite number, got nan" in str(exc.value)
