# Shared set-up: validate the configuration (before any job) and the input functions.
import sys
from pathlib import Path

from snakemake.exceptions import WorkflowError

REPO = Path(workflow.basedir)
# The package, for the Snakefile itself; rules' scripts import it from the environment
# (.venv/ has it through a .pth file, see tools/venv.sh).
sys.path.insert(0, str(REPO / "src"))

from uastpr.inputs.census_sources import input_files as census_input_files
from uastpr.config import ConfigError, census_column, config_subset, snakemake_sources, validate_config
from uastpr.names import param_text
from uastpr.planning.plan import ratio_tag
from uastpr.resources import job_mem_mb
from uastpr import settings
from uastpr.settings import HE_SENSITIVITY_RESIMULATED, HE_SENSITIVITY_REUSED, hubs_xy
from uastpr.stages.keys import BLOM_SIM_KEYS, HE_SIM_KEYS, OPERATION_KEYS, REDUCE_KEYS, ROUTE_KEYS

try:
    _validated = validate_config(config, repo=REPO, **snakemake_sources(workflow))
except ConfigError as exc:
    raise WorkflowError(str(exc)) from None
config.clear()
config.update(_validated)

from uastpr.workdir import WorkdirError, check_output_folders, hold_run_lock, refuse_unlock_while_running

try:
    check_output_folders(Path.cwd(), write=False)  # Snakemake itself fails on a file named results
    if "--unlock" in sys.argv:  # --unlock while another snakemake runs here would remove its locks
        refuse_unlock_while_running(Path.cwd())
except WorkdirError as exc:
    raise WorkflowError(str(exc)) from None


onstart:
    # only when jobs are about to run (not for -n, --report, --unlock or nothing to do):
    # a folder that cannot be written, or another snakemake here, stops the run before any job
    try:
        check_output_folders(Path.cwd())
        hold_run_lock(Path.cwd())
    except WorkdirError as exc:
        raise WorkflowError(str(exc)) from None


SCENARIO = config["scenario"]["name"]
# The hubs the demand flies from (operation.hubs, or the one scenario.hub_xy), as [[x, y], ...]
HUBS_XY = hubs_xy(config)


wildcard_constraints:
    scenario=r"[A-Za-z0-9_-]+",
    chunk=r"\d+",
    ratio=r"[0-9.]+-[0-9.]+",
    variant=r"risk_ratio~[0-9.]+-[0-9.]+|experiment3/[a-z_0-9]+~[0-9.e+-]+",
    value=r"[0-9.e+-]+",
    runs=r"[0-9.e+-]+",


def result(path, scenario="{scenario}"):
    """The path of a scenario's output: every output lies under ``results/<scenario>/``, and the
    workflow names each by this helper, with the ``{scenario}`` wildcard in a pattern and with
    ``wildcards.scenario`` in an input function."""
    return f"results/{scenario}/{path}"


#: The scenario's files that many rules read, named once: rules take them from here.
POPULATION = result("inputs/population.tif")  # residents per cell (rule rasterize_census)
WIND = result("inputs/wind_120m.parquet")  # the hourly wind at 120 m (rule ingest_wind)
BLOM_FLIGHTS = result("blom2021/demand/flights.parquet")  # Blom's sampled flights (checkpoint sample_blom_demand)
HE_OD = result("he2022/demand/od_destinations.parquet")  # He's OD destinations (rule build_he_destinations)
HE_PATHS = result("he2022/plans/paths.gpkg")  # He's planned paths of every ratio (rule plan_he_paths)


def repo_path(p):
    """A config path (relative to the repository root) as an absolute path."""
    return str((REPO / p).resolve())


def census_input(wildcards):
    """The census file(s) of rasterize_census: ``census`` (the population file), for the
    dasymetric source ``landcover``, and ``supplement`` (census.supplement_path) if set."""
    if config["census"]["source"] == "synthetic":
        return {"census": result("inputs/synthetic_census_100m.gpkg", wildcards.scenario)}
    return {role: repo_path(p) for role, p in census_input_files(settings.census(config["census"])).items()}


from uastpr.inputs import shelter as ushelter

#: Whether model.shelter is spatial (a land cover or a P(S) raster, rule rasterize_shelter);
#: a constant adds no input, so the rule is in no job's DAG.
SPATIAL_SHELTER = not ushelter.is_constant(config["model"]["shelter"])


def shelter_source(wildcards):
    """The land cover or P(S) raster of a spatial model.shelter (null land cover: census.landcover_path)."""
    return repo_path(settings.shelter(config["model"]["shelter"], config["census"]["landcover_path"]).path)


def shelter_input(wildcards):
    """``shelter``: inputs/shelter.tif for a spatial model.shelter (the simulations then take the
    exposed population); nothing for a constant, whose jobs keep their inputs."""
    if not SPATIAL_SHELTER:
        return {}
    return {"shelter": result("inputs/shelter.tif", wildcards.scenario)}


def wind_input(wildcards):
    src = config["wind"]["source"]
    if src == "synthetic":
        return result("inputs/synthetic_knmi_hourly.txt", wildcards.scenario)
    if src in ("knmi", "csv", "era5"):
        return repo_path(config["wind"]["path"])
    return []


def inputs_targets():
    return expand(
        [
            POPULATION,
            WIND,
            result("figures/population_map.png"),
            result("figures/wind_speed_120m.png"),
            result("figures/wind_rose_120m.png"),
        ],
        scenario=SCENARIO,
    )


def service_area_file(wildcards):
    """The service-area polygon file (operation.service_areas.path)."""
    return repo_path(config["operation"]["service_areas"]["path"])


def service_area_input(wildcards):
    """``service_areas``: the service-area grid of a demand, planning or reduction job when
    operation.service_areas is set (the areas replace the service discs), else nothing."""
    if config["operation"]["service_areas"]["path"] is None:
        return {}
    return {"service_areas": result("inputs/service_areas.tif", wildcards.scenario)}


def operation_route_input(wildcards):
    """The operator's route file or folder (operation.routes.path)."""
    return repo_path(config["operation"]["routes"]["path"])


def operation_targets(required=False):
    """The operator's network outputs when operation.routes.path is set (``required``: an error
    otherwise, for the ``operation`` target)."""
    if config["operation"]["routes"]["path"] is None:
        if required:
            raise WorkflowError("target 'operation' needs config key operation.routes.path (a route file); see "
                                "config/examples/delft-operator.yaml")
        return []
    return expand(
        [
            result("operation/indicators.json"),
            result("operation/routes.geojson"),
            result("operation/sora.csv"),
        ],
        scenario=SCENARIO,
    )


def map_context_input(wildcards):
    """The map's context from the shipped data: ``areas``, the census file of an area source
    (cbs_polygons, dasymetric), and ``landcover``, its land cover (census.landcover_path)."""
    c = config["census"]
    out = {}
    if c["source"] in ("cbs_polygons", "dasymetric") and c.get("path"):
        out["areas"] = repo_path(c["path"])
    if c["source"] == "dasymetric" and c.get("landcover_path"):
        out["landcover"] = repo_path(c["landcover_path"])
    return out


def operation_map_input(wildcards):
    """The operator's routes and SORA footprints for the map, when operation.routes.path is set."""
    if config["operation"]["routes"]["path"] is None:
        return {}
    return {"operation_routes": result("operation/routes.geojson", wildcards.scenario),
            "operation_footprints": result("operation/sora_footprints.geojson", wildcards.scenario)}


def operation_required_targets(wildcards):
    """The ``operation`` target's inputs (an input function, so that only that target needs a route file)."""
    return operation_targets(required=True)


def cfg_keys(*keys):
    """The part of the config under the dotted ``keys``: a rule's params name only what its job
    reads (uastpr.config.config_subset), so a change elsewhere does not rerun it.  Its strings
    travel as uastpr.names.param_text (inert in the HTML report), which uastpr.stages.run turns
    back into the text."""
    return param_text(config_subset(config, keys))


def blom_chunk_stores(wildcards, pattern=result("blom2021/sim/chunk_{chunk}.zarr")):
    """All chunk stores of the Blom simulation; the flight count is known once demand is sampled.
    ``pattern``: the stores' path (the convergence study's have its run count in it)."""
    import json

    summary = checkpoints.sample_blom_demand.get(scenario=wildcards.scenario).output.summary
    with open(summary) as fh:
        n = json.load(fh)["n_flights"]
    size = config["simulation"]["chunk_size_flights"]
    return expand(
        pattern,
        **dict(wildcards.items()),
        chunk=range(max(1, -(-n // size))),
    )


def he_variant_files(name):
    """One file per configured ratio, in config order (an input function)."""

    def files(wildcards):
        return [
            result(f"he2022/risk_ratio~{ratio_tag(r)}/{name}", wildcards.scenario)
            for r in config["plan"]["ratios"]
        ]

    return files


def he_sweep_file(name):
    """A file of the ratio that He Experiment II sweeps the volume over (an input function)."""

    def file(wildcards):
        tag = ratio_tag(config["demand"]["he"]["volume_sweep_ratio"])
        return result(f"he2022/risk_ratio~{tag}/{name}", wildcards.scenario)

    return file


def he_sensitivity_files(name):
    """``name`` of every He Experiment III variant, parameter by parameter (input function): in its
    variant directory, or the volume-sweep ratio's where the value is the configured one (the same
    simulation, bit for bit: settings.sensitivity_is_base), which is then not simulated again."""

    def files(wildcards):
        sens = config["demand"]["he"]["sensitivity"]
        return [
            he_sweep_file(name)(wildcards)
            if settings.sensitivity_is_base(config, p, float(f"{v:g}"))
            else result(f"he2022/experiment3/{p}~{v:g}/{name}", wildcards.scenario)
            for p, values in sens.items()
            for v in values
        ]

    return files


def blom2021_targets():
    return expand(
        [
            result("blom2021/indicators.json"),
            result("blom2021/comparison.csv"),
            result("blom2021/figures/fig4_flight_profiles.png"),
            result("blom2021/figures/fig5_cgrfh_histogram.png"),
        ],
        scenario=SCENARIO,
    )


def he2022_targets():
    return expand(
        [
            result("he2022/experiment1/tables_2_3.csv"),
            result("he2022/experiment2/volume_sweep.csv"),
            result("he2022/experiment3/tables_5_A2.csv"),
            result("he2022/figures/paths_by_ratio.png"),
        ],
        scenario=SCENARIO,
    ) + expand(
        result("he2022/risk_ratio~{ratio}/routes.geojson"),
        scenario=SCENARIO,
        ratio=[ratio_tag(r) for r in config["plan"]["ratios"]],
    )


def map_targets():
    """The scenario's interactive map and the risk profiles of the He routes of every ratio (map.smk)."""
    return expand(result("map.html"), scenario=SCENARIO) + expand(
        [
            result("he2022/risk_ratio~{ratio}/route_profiles.csv"),
            result("he2022/risk_ratio~{ratio}/route_profiles.png"),
        ],
        scenario=SCENARIO,
        ratio=[ratio_tag(r) for r in config["plan"]["ratios"]],
    )


# ---------------------------------------------------------------- each study's constants and input functions

include: "common/experiment.smk"
include: "common/convergence.smk"
include: "common/mitigations.smk"
include: "common/time_of_day.smk"
include: "common/volume_aware.smk"
include: "common/resources.smk"
