"""Config schema: defaults and descriptions everywhere, and bad values stop the run."""

from __future__ import annotations

import copy
import re

import pytest
import yaml

from conftest import REPO, load_tool, snakemake
from uastpr.config import ConfigError, load_schema, validate_config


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
    # experiment.vary is a map from config keys to values: its keys are checked by uastpr.studies.experiment;
    # mitigations.variants maps names to config overlays, each validated merged (uastpr.studies.mitigations)
    # time_of_day.periods, .population.rasters and .population.model.groups map names (a propertyNames
    # pattern) to hours, files and groups, each checked by uastpr.config_files.time_of_day_checks
    maps = ("config.experiment.vary", "config.mitigations.variants", "config.time_of_day.periods",
            "config.time_of_day.population.rasters", "config.time_of_day.population.model.groups")
    assert objs and all(sub.get("additionalProperties") is False for p, sub in _walk(load_schema())
                        if sub.get("type") == "object" and p not in maps)


def test_defaults_fill_an_empty_config():
    cfg = validate_config({})
    assert cfg["model"]["failure_rate_per_h"] == pytest.approx(3.42e-4)
    assert cfg["model"]["shelter"] == 0.9
    assert [u["name"] for u in cfg["ua_types"]] == ["small", "large"]
    assert cfg["scenario"]["cell_size_m"] == 5


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO / "config").glob("*.yaml")))
def test_shipped_configs_validate(name):
    """Every shipped config validates as Snakemake reads it (an overlay merged over the default
    config/config.yaml), its scenario is named, and each file it reads is in the repository."""
    from snakemake.utils import update_config

    with open(REPO / "config" / "config.yaml") as fh:
        raw = yaml.safe_load(fh)
    with open(REPO / "config" / name) as fh:
        overlay = yaml.safe_load(fh)
    update_config(raw, overlay)
    cfg = validate_config(raw, repo=REPO, configfiles=[REPO / "config" / "config.yaml", REPO / "config" / name])
    assert cfg["scenario"]["name"] == overlay["scenario"]["name"]
    if overlay.get("census", {}).get("source", "dasymetric") != "dasymetric":
        # a changed census source starts the section afresh: none of the default's file keys remain
        assert cfg["census"]["supplement_path"] is None and cfg["census"]["landcover_path"] is None
        assert cfg["census"]["column"] == overlay["census"].get("column")
    for section in ("census", "wind"):
        path = cfg[section].get("path")
        if path:
            assert (REPO / path).resolve().is_relative_to(REPO) and (REPO / path).is_file(), path


@pytest.mark.parametrize(
    "patch, key, expect",
    [
        ({"bogus": 1}, "bogus", "unknown key"),
        ({"model": {"failure_rate_per_h": -1e-4}}, "model.failure_rate_per_h", ">= 0"),
        ({"model": {"shelter": 1.2}}, "model.shelter", "<= 1"),
        ({"model": {"shelter": -0.1}}, "model.shelter", ">= 0"),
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
        ({"map": {"basemap_url": "javascript:alert(1)//{XMIN}{YMIN}{XMAX}{YMAX}"}}, "map.basemap_url",
         "an http(s) URL holding the placeholders"),
        ({"map": {"basemap_url": 'https://x.org/wms?BBOX={XMIN},{YMIN},{XMAX},{YMAX}"><script>'}}, "map.basemap_url",
         "holds '>'"),
        ({"map": {"basemap_url": "https://x.org/wms?BBOX={XMIN},{YMIN},{XMAX}"}}, "map.basemap_url",
         "it lacks {YMAX}"),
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
    bad.write_text("model:\n  shelter: 1.5\n")
    proc = snakemake("-n", "--configfile", str(bad), "-d", str(tmp_path), check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "model.shelter" in out and "<= 1" in out
    assert not (tmp_path / "results").exists()


def test_config_readme_is_current():
    mod = load_tool("config_docs")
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


# ---------------------------------------------------------------- refused before any job: values that crash later


@pytest.mark.parametrize("patch, key, expect", [
    ({"demand": {"blom": {"n_flights": 0}}}, "demand.blom.n_flights", ">= 1"),
    ({"demand": {"blom": {"parcels_per_person_per_year": 0}}}, "demand.blom.parcels_per_person_per_year", "> 0"),
])
def test_a_blom_scenario_without_flights_is_refused(patch, key, expect):
    with pytest.raises(ConfigError) as err:
        validate_config(patch)
    assert f"config key '{key}'" in str(err.value) and expect in str(err.value)


def _gpkg(path, geoms, values, layer=None):
    import geopandas as gpd

    gpd.GeoDataFrame({"AANT_INW": values}, geometry=geoms, crs="EPSG:28992").to_file(
        path, layer=layer, driver="GPKG", engine="pyogrio")
    return path


def test_a_census_file_without_features_is_refused_naming_the_file(tmp_path):
    empty = _gpkg(tmp_path / "empty.gpkg", [], [])
    with pytest.raises(ConfigError) as err:
        validate_config({"census": {"source": "cbs_polygons", "path": str(empty)}})
    assert f"config key 'census.path': {empty} has no features" in str(err.value)


def test_a_census_of_lines_or_a_missing_layer_is_refused(tmp_path):
    from shapely.geometry import LineString, box

    lines = _gpkg(tmp_path / "lines.gpkg", [LineString([(84000, 446000), (84100, 446100)])], [10.0])
    with pytest.raises(ConfigError, match=r"'census.path': .*lines\.gpkg holds LineString geometries"):
        validate_config({"census": {"source": "cbs_polygons", "path": str(lines)}})
    ok = _gpkg(tmp_path / "ok.gpkg", [box(84000, 446000, 84100, 446100)], [10.0], layer="wijken")
    with pytest.raises(ConfigError,
                       match=r"'census.layer': .*ok\.gpkg has no layer 'buurten'; its layers are \['wijken'\]"):
        validate_config({"census": {"source": "cbs_polygons", "path": str(ok), "layer": "buurten"}})
    validate_config({"census": {"source": "cbs_polygons", "path": str(ok)}})


def test_a_grid_too_large_for_the_memory_is_refused_with_cells_and_gib():
    with pytest.raises(ConfigError) as err:
        validate_config({"scenario": {"cell_size_m": 0.1}})
    msg = str(err.value)
    assert "config key 'scenario.cell_size_m'" in msg and "4,900,000,000 cells" in msg
    # reduce_blom: 2000 MB + 500 MB per million cells + 0.001 MB per flight (2,000,000 while N is derived)
    need = (2000 + 500 * 4900 + 0.001 * 2_000_000) / 1024
    assert f"needs {need:,.1f} GiB" in msg and "GiB are available (the memory of this machine)" in msg


def test_the_memory_limit_comes_from_the_environment_or_the_machine(monkeypatch):
    from uastpr import resources

    cfg = validate_config({})
    rule, need = resources.largest_job(cfg)
    assert rule == "reduce_blom" and need == int(2000 + 500 * 1.96 + 0.001 * 2_000_000)
    assert resources.check_memory(cfg, need) == [] and resources.check_memory(cfg, need - 1)
    monkeypatch.setenv(resources.MEM_LIMIT_ENV, str(need - 1))
    with pytest.raises(ConfigError, match=r"set UASTPR_MEM_LIMIT_MB"):
        validate_config({})
    monkeypatch.setenv(resources.MEM_LIMIT_ENV, "10000000")
    validate_config({"scenario": {"cell_size_m": 1}})
    monkeypatch.delenv(resources.MEM_LIMIT_ENV)
    assert 0 < resources.machine_mem_mb() == resources.mem_limit_mb()[0]


def test_the_memory_model_is_the_one_the_rules_declare():
    """Every rule's mem_mb(...) in workflow/rules/*.smk has the figures of uastpr.resources.RULE_MEMORY."""
    from uastpr.resources import RULE_MEMORY, MemoryModel

    declared = {}
    for smk in (REPO / "workflow" / "rules").glob("*.smk"):
        text = smk.read_text()
        head = r"^\s*(?:rule|checkpoint|use rule \w+ as) (\w+)(?: with)?:"  # a derived rule may set its own
        for m in re.finditer(head + r"(.*?)(?=" + head.replace(r"(\w+)", r"\w+") + r"|\Z)", text, re.M | re.S):
            call = re.search(r"mem_mb=mem_mb\(([^)]*)\)", m.group(2))
            if call:
                declared[m.group(1)] = call.group(1)
    assert declared and set(declared) == set(RULE_MEMORY)
    for rule, args in declared.items():
        if args.strip().strip("\"'") == rule:  # mem_mb("rule"): the rules read the model itself
            continue
        model = eval(f"MemoryModel({args})", {"MemoryModel": MemoryModel})
        assert model == RULE_MEMORY[rule], rule


def test_a_number_yaml_reads_as_a_string_gets_a_hint():
    with pytest.raises(ConfigError, match=r"got '1e-3' \(str\)\. YAML 1\.1 reads 1e-3 as a string: .* write 1\.0e-3"):
        validate_config({"model": {"failure_rate_per_h": "1e-3"}})
    # PyYAML reads 2.5E4 (no exponent sign) and 5e+3 (no dot) as strings too
    for text, hint in (("2.5E4", "2.5E+4"), ("5e+3", "5.0e+3")):
        assert isinstance(yaml.safe_load(f"x: {text}")["x"], str)
        assert isinstance(yaml.safe_load(f"x: {hint}")["x"], float)
        with pytest.raises(ConfigError, match=f"write {re.escape(hint)}"):
            validate_config({"model": {"fatality_a_j": text}})
    with pytest.raises(ConfigError, match=r"YAML reads 1e3 as a string, not a number; write 1000\."):
        validate_config({"seed": "1e3"})
    with pytest.raises(ConfigError) as err:
        validate_config({"model": {"cd_mean": "high"}})
    assert "YAML" not in str(err.value)


# ---------------------------------------------------------------- where a key was set; YAML errors


def test_messages_name_the_file_and_line_that_set_the_key(tmp_path):
    from uastpr.config import KeyLocator

    base = tmp_path / "base.yaml"
    base.write_text("model:\n  failure_rate_per_h: 1e-3\n  cd_mean: 0.7\n")
    over = tmp_path / "over.yaml"
    over.write_text("# an overlay\nplan:\n  ratios: ['1:1', '0:0']\nmodel:\n\n  failure_rate_per_h: 2e-3\n")
    cfg = {"model": {"failure_rate_per_h": "2e-3"}, "plan": {"ratios": ["1:1", "0:0"]}}
    with pytest.raises(ConfigError) as err:
        validate_config(cfg, configfiles=[base, over])
    assert f"config key 'model.failure_rate_per_h' (at {over}:6): expected number, got '2e-3'" in str(err.value)
    with pytest.raises(ConfigError) as err:
        validate_config({"plan": {"ratios": ["1:1", "0:0"]}}, configfiles=[base, over])
    assert f"config key 'plan.ratios[1]' (at {over}:3): ratio '0:0' has both weights 0" in str(err.value)
    loc = KeyLocator([base, over], {"model": {"cd_mean": "x"}})
    assert loc.locate("model.cd_mean") == "set by --config"
    assert loc.locate("model.failure_rate_per_h") == f"at {over}:6"
    assert loc.locate("model.shelter") is None
    exp = tmp_path / "exp.yaml"
    exp.write_text("experiment:\n  name: x\n  vary:\n    model.colour: [1]\n")
    assert KeyLocator([exp]).locate("experiment.vary.model.colour") == f"at {exp}:4"
    _write(base, "model:\n  typo: 1\n")
    with pytest.raises(ConfigError, match=re.escape(f"unknown key(s) ['typo'] in 'model' (at {base}:2)")):
        validate_config({"model": {"typo": 1}}, configfiles=[base])


def _write(path, text):
    path.write_text(text)
    return path


def test_a_yaml_syntax_error_names_file_line_and_column(tmp_path):
    from uastpr.config import check_config_files, configfile_args, load_config_file, main

    bad = _write(tmp_path / "bad.yaml", "model:\n  failure_rate_per_h: 1.0e-3\n   cd_mean: 2\n")
    with pytest.raises(ConfigError,
                       match=re.escape(f"{bad}:3:11: not valid YAML: mapping values are not allowed here")):
        load_config_file(bad)
    good = _write(tmp_path / "good.json", '{"model": {"cd_mean": 0.5}}')
    assert load_config_file(good) == {"model": {"cd_mean": 0.5}}
    check_config_files([good])
    args = ["--cores", "2", "all", "--configfile", str(good), str(bad), "-n", f"--configfiles={good}"]
    assert configfile_args(args) == [str(good), str(bad), str(good)]
    assert main(args) == 1 and main(["--configfile", str(good)]) == 0


def test_a_bad_experiment_value_is_located_in_its_vary_list(tmp_path):
    base = _write(tmp_path / "base.yaml", "model:\n  cd_mean: 0.7\n")
    exp = _write(tmp_path / "exp.yaml", "experiment:\n  name: drag\n  vary:\n    model.cd_mean: [0.5, -0.5]\n")
    with pytest.raises(ConfigError) as err:
        validate_config({"model": {"cd_mean": 0.7},
                         "experiment": {"name": "drag", "vary": {"model.cd_mean": [0.5, -0.5]}}},
                        configfiles=[base, exp])
    assert f"experiment variant cd_mean = -0.5: config key 'model.cd_mean' (at {exp}:4)" in str(err.value)


def test_a_bad_memory_limit_in_the_environment_is_a_config_error(monkeypatch):
    monkeypatch.setenv("UASTPR_MEM_LIMIT_MB", "lots")
    with pytest.raises(ConfigError, match=r"UASTPR_MEM_LIMIT_MB='lots': expected a number of MB"):
        validate_config({})


@pytest.mark.parametrize("patch, key, fix", [
    ({"demand": {"blom": {"n_flights": 100_000_000}}}, "demand.blom.n_flights': 100,000,000 flights",
     "use fewer flights"),
    ({"simulation": {"chunk_size_flights": 20_000_000}}, "simulation.chunk_size_flights': 20,000,000 flights per chunk",
     "use smaller chunks"),
])
def test_the_memory_refusal_names_the_key_that_makes_the_job_large(patch, key, fix):
    with pytest.raises(ConfigError) as err:
        validate_config(patch, mem_limit_mb=50_000)
    assert f"config key '{key}" in str(err.value) and fix in str(err.value)
    assert "48.8 GiB are available (the given limit)" in str(err.value)


def test_a_layer_changing_a_source_starts_its_section_afresh(tmp_path):
    """restart_changed_sources: a later layer naming another census/wind source drops the keys of
    the layers below it; one naming the same source (or none) merges key by key as Snakemake does."""
    from uastpr.config import restart_changed_sources

    base = tmp_path / "base.yaml"
    base.write_text("census:\n  source: dasymetric\n  path: a.geojson\n  column: inw\n  supplement_path: b.geojson\n"
                    "wind:\n  source: knmi\n  path: w.txt\n  shear_exponent: 0.3\n")
    other = tmp_path / "other.yaml"
    other.write_text("census:\n  source: raster\n  path: p.tif\nwind:\n  shear_exponent: 0.2\n")
    merged = {"census": {"source": "raster", "path": "p.tif", "column": "inw", "supplement_path": "b.geojson"},
              "wind": {"source": "knmi", "path": "w.txt", "shear_exponent": 0.2}, "seed": 3}
    out = restart_changed_sources(merged, [base, other])
    assert out["census"] == {"source": "raster", "path": "p.tif"}
    assert out["wind"] == merged["wind"] and out["seed"] == 3
    # --config on the command line is the last layer; switching back restarts again
    cli = {**merged, "census": {**merged["census"], "source": "dasymetric", "path": "c.gpkg"}}
    out = restart_changed_sources(cli, [base, other], {"census": {"source": "dasymetric", "path": "c.gpkg"}})
    assert out["census"] == {"source": "dasymetric", "path": "c.gpkg"}
    assert restart_changed_sources(merged) is merged
    same = tmp_path / "same.yaml"
    same.write_text("census:\n  source: dasymetric\n  column: pop\n")
    m2 = {"census": {"source": "dasymetric", "path": "a.geojson", "column": "pop", "supplement_path": "b.geojson"}}
    assert restart_changed_sources(m2, [base, same])["census"] == m2["census"]


def test_a_key_of_a_restarted_section_is_not_located_in_the_layers_below(tmp_path):
    """KeyLocator: after a layer changes census.source, a census key is never traced to a file below it."""
    from uastpr.config import KeyLocator

    base = tmp_path / "base.yaml"
    base.write_text("census:\n  source: dasymetric\n  column: inw\nwind:\n  source: knmi\n  path: w.txt\n")
    other = tmp_path / "other.yaml"
    other.write_text("census:\n  source: cbs_grid\n  path: c.gpkg\n")
    loc = KeyLocator([base, other])
    assert loc.locate("census.column") is None
    assert loc.locate("census.path") == f"at {other}:3"
    assert loc.locate("wind.path") == f"at {base}:6"


def test_a_source_change_keeps_the_sections_model_keys(tmp_path):
    """Only the record keys (files, columns, layer, units, measurement height) are dropped on a
    source change; wind shear and cut-off, census supersampling set below stay (review R1)."""
    from uastpr.config import restart_changed_sources

    base = tmp_path / "base.yaml"
    base.write_text("census:\n  source: dasymetric\n  path: a.geojson\n  supersample: 9\n"
                    "wind:\n  source: csv\n  path: w.csv\n  measurement_height_m: 40\n  shear_exponent: 0.14\n"
                    "  cutoff_speed_ms: 12\n")
    cli = {"census": {"source": "synthetic"}, "wind": {"source": "synthetic"}}
    merged = {"census": {"source": "synthetic", "path": "a.geojson", "supersample": 9},
              "wind": {"source": "synthetic", "path": "w.csv", "measurement_height_m": 40, "shear_exponent": 0.14,
                       "cutoff_speed_ms": 12}}
    out = restart_changed_sources(merged, [base], cli)
    assert out["census"] == {"source": "synthetic", "supersample": 9}
    assert out["wind"] == {"source": "synthetic", "shear_exponent": 0.14, "cutoff_speed_ms": 12}


def test_the_census_sources_are_the_schemas():
    from uastpr.inputs.census_sources import SOURCES, input_files
    from uastpr.settings import census as typed

    enum = load_schema()["properties"]["census"]["properties"]["source"]["enum"]
    assert list(SOURCES) == enum
    from uastpr.config import load_config_file

    census = validate_config(load_config_file(REPO / "config" / "config.yaml"), REPO)["census"]
    assert census["source"] == "dasymetric" and census["supplement_path"]  # the default
    assert input_files(typed(census)) == {"census": census["path"], "landcover": census["landcover_path"],
                                          "supplement": census["supplement_path"]}
    assert input_files(typed({**census, "source": "raster"})) == {"census": census["path"]}
    assert input_files(typed({**census, "source": "uniform"})) == {}
