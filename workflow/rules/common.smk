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
from uastpr.inputs.routes_in import hubs_xy
from uastpr.resources import job_mem_mb
from uastpr.risk.reuse import HE_SENSITIVITY_RESIMULATED, HE_SENSITIVITY_REUSED
from uastpr.stages.indicators import REDUCE_KEYS, ROUTE_KEYS
from uastpr.stages.operation import OPERATION_KEYS
from uastpr.stages.simulate import BLOM_SIM_KEYS, HE_SIM_KEYS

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


#: The scenario's files that many rules read, named once: rules take them from here.
POPULATION = "results/{scenario}/inputs/population.tif"  # residents per cell (rule rasterize_census)
WIND = "results/{scenario}/inputs/wind_120m.parquet"  # the hourly wind at 120 m (rule ingest_wind)
BLOM_FLIGHTS = "results/{scenario}/blom2021/demand/flights.parquet"  # Blom's sampled flights (checkpoint sample_blom_demand)
HE_OD = "results/{scenario}/he2022/demand/od_destinations.parquet"  # He's OD destinations (rule build_he_destinations)
HE_PATHS = "results/{scenario}/he2022/plans/paths.gpkg"  # He's planned paths of every ratio (rule plan_he_paths)


def repo_path(p):
    """A config path (relative to the repository root) as an absolute path."""
    return str((REPO / p).resolve())


def census_input(wildcards):
    """The census file(s) of rasterize_census: ``census`` (the population file), for the
    dasymetric source ``landcover``, and ``supplement`` (census.supplement_path) if set."""
    if config["census"]["source"] == "synthetic":
        return {"census": f"results/{wildcards.scenario}/inputs/synthetic_census_100m.gpkg"}
    return {role: repo_path(p) for role, p in census_input_files(config["census"]).items()}


from uastpr.inputs import shelter as ushelter

#: Whether model.shelter is spatial (a land cover or a P(S) raster, rule rasterize_shelter);
#: a constant adds no input, so the rule is in no job's DAG.
SPATIAL_SHELTER = not ushelter.is_constant(config["model"]["shelter"])


def shelter_source(wildcards):
    """The land cover or P(S) raster of a spatial model.shelter (null land cover: census.landcover_path)."""
    return repo_path(ushelter.spec(config["model"]["shelter"], config["census"]["landcover_path"])["path"])


def shelter_input(wildcards):
    """``shelter``: inputs/shelter.tif for a spatial model.shelter (the simulations then take the
    exposed population); nothing for a constant, whose jobs keep their inputs."""
    if not SPATIAL_SHELTER:
        return {}
    return {"shelter": f"results/{wildcards.scenario}/inputs/shelter.tif"}


def wind_input(wildcards):
    src = config["wind"]["source"]
    if src == "synthetic":
        return f"results/{wildcards.scenario}/inputs/synthetic_knmi_hourly.txt"
    if src in ("knmi", "csv", "era5"):
        return repo_path(config["wind"]["path"])
    return []


def inputs_targets():
    return expand(
        [
            POPULATION,
            WIND,
            "results/{scenario}/figures/population_map.png",
            "results/{scenario}/figures/wind_speed_120m.png",
            "results/{scenario}/figures/wind_rose_120m.png",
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
    return {"service_areas": f"results/{wildcards.scenario}/inputs/service_areas.tif"}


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
            "results/{scenario}/operation/indicators.json",
            "results/{scenario}/operation/routes.geojson",
            "results/{scenario}/operation/sora.csv",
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
    return {"operation_routes": f"results/{wildcards.scenario}/operation/routes.geojson",
            "operation_footprints": f"results/{wildcards.scenario}/operation/sora_footprints.geojson"}


def operation_required_targets(wildcards):
    """The ``operation`` target's inputs (an input function, so that only that target needs a route file)."""
    return operation_targets(required=True)


def cfg_keys(*keys):
    """The part of the config under the dotted ``keys``: a rule's params name only what its job
    reads (uastpr.config.config_subset), so a change elsewhere does not rerun it.  Its strings
    travel as uastpr.names.param_text (inert in the HTML report), which uastpr.stages.run turns
    back into the text."""
    return param_text(config_subset(config, keys))


def blom_chunk_stores(wildcards, pattern="results/{scenario}/blom2021/sim/chunk_{chunk}.zarr"):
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
            f"results/{wildcards.scenario}/he2022/risk_ratio~{ratio_tag(r)}/{name}"
            for r in config["plan"]["ratios"]
        ]

    return files


def he_sweep_file(name):
    """A file of the ratio that He Experiment II sweeps the volume over (an input function)."""

    def file(wildcards):
        tag = ratio_tag(config["demand"]["he"]["volume_sweep_ratio"])
        return f"results/{wildcards.scenario}/he2022/risk_ratio~{tag}/{name}"

    return file


def he_sensitivity_files(name):
    """``name`` in every He Experiment III variant directory, parameter by parameter (input function)."""

    def files(wildcards):
        sens = config["demand"]["he"]["sensitivity"]
        return [
            f"results/{wildcards.scenario}/he2022/experiment3/{p}~{v:g}/{name}"
            for p, values in sens.items()
            for v in values
        ]

    return files


def blom2021_targets():
    return expand(
        [
            "results/{scenario}/blom2021/indicators.json",
            "results/{scenario}/blom2021/comparison.csv",
            "results/{scenario}/blom2021/figures/fig4_flight_profiles.png",
            "results/{scenario}/blom2021/figures/fig5_cgrfh_histogram.png",
        ],
        scenario=SCENARIO,
    )


def he2022_targets():
    return expand(
        [
            "results/{scenario}/he2022/experiment1/tables_2_3.csv",
            "results/{scenario}/he2022/experiment2/volume_sweep.csv",
            "results/{scenario}/he2022/experiment3/tables_5_A2.csv",
            "results/{scenario}/he2022/figures/paths_by_ratio.png",
        ],
        scenario=SCENARIO,
    ) + expand(
        "results/{scenario}/he2022/risk_ratio~{ratio}/routes.geojson",
        scenario=SCENARIO,
        ratio=[ratio_tag(r) for r in config["plan"]["ratios"]],
    )


def map_targets():
    """The scenario's interactive map and the risk profiles of the He routes of every ratio (map.smk)."""
    return expand("results/{scenario}/map.html", scenario=SCENARIO) + expand(
        [
            "results/{scenario}/he2022/risk_ratio~{ratio}/route_profiles.csv",
            "results/{scenario}/he2022/risk_ratio~{ratio}/route_profiles.png",
        ],
        scenario=SCENARIO,
        ratio=[ratio_tag(r) for r in config["plan"]["ratios"]],
    )


# ---------------------------------------------------------------- a user experiment (experiment.smk)

from uastpr.studies import experiment as uexp

EXPERIMENT = config["experiment"]["name"]
if EXPERIMENT:
    POINTS = uexp.paramspace(config)
    EXPERIMENT_REUSES = uexp.reuses_runs(config)
    EXP_DIR = f"results/{{scenario}}/{EXPERIMENT}"


def experiment_targets():
    if not EXPERIMENT:
        return []
    return expand("results/{scenario}/{experiment}/summary.csv", scenario=SCENARIO, experiment=EXPERIMENT)


def experiment_variant_config(wildcards):
    """A variant's config, narrowed like a He simulation's (a change elsewhere does not rerun it)."""
    return param_text(config_subset(uexp.point_config(config, POINTS.instance(wildcards)), HE_SIM_KEYS))


def experiment_variant_values(wildcards):
    return {k: float(v) for k, v in POINTS.instance(wildcards).items()}


def experiment_variant_inputs(wildcards):
    """The base He simulation's stored runs (reusable parameters only), else the He inputs."""
    s = wildcards.scenario
    # the variant's own shelter: a constant model.shelter variant of a spatial base needs no raster
    point = uexp.point_config(config, POINTS.instance(wildcards))
    shelter = {} if ushelter.is_constant(point["model"]["shelter"]) else {"shelter": f"results/{s}/inputs/shelter.tif"}
    if EXPERIMENT_REUSES:
        return {"base": he_sweep_file("sim.zarr")(wildcards), "population": f"results/{s}/inputs/population.tif",
                **shelter}
    return {"paths": f"results/{s}/he2022/plans/paths.gpkg",
            "od": f"results/{s}/he2022/demand/od_destinations.parquet",
            "population": f"results/{s}/inputs/population.tif",
            "wind": f"results/{s}/inputs/wind_120m.parquet", **shelter}


# ---------------------------------------------------------------- the convergence study (convergence.smk)

from uastpr.studies import convergence as uconv

CONV_DIR = "results/{scenario}/convergence"


def convergence_blom_chunk_stores(wildcards):
    """The chunk stores of the Blom simulation at run count ``wildcards.runs``."""
    return blom_chunk_stores(wildcards, f"{CONV_DIR}/blom2021/runs_per_second~{{runs}}/sim/chunk_{{chunk}}.zarr")


def convergence_sim_config(study, keys):
    """A params function: the ``keys`` of the config with ``study``'s run count set to ``wildcards.runs``."""

    def cfg(wildcards):
        return param_text(config_subset(uconv.runs_config(config, study, float(wildcards.runs)), keys))

    return cfg


def convergence_indicators(wildcards):
    """The indicators.json of every run count: the default target's at the config's own count,
    else the convergence study's (``blom``: one per count; ``he``: per count, then per ratio)."""
    errs = uconv.check(config)
    if errs:
        raise WorkflowError("\n".join(errs))
    s = wildcards.scenario

    def path(study, runs, sub):
        if runs == uconv.default_runs(config, study):
            return f"results/{s}/{study.split('_')[0]}/{sub}indicators.json"
        return f"results/{s}/convergence/{study}/runs_per_second~{uconv.run_tag(runs)}/{sub}indicators.json"

    return {"blom": [path("blom2021", r, "") for r in uconv.study_runs(config, "blom2021")],
            **{key: [path(study, r, f"risk_ratio~{ratio_tag(q)}/")
                     for r in uconv.study_runs(config, study) for q in config["plan"]["ratios"]]
               for key, study in (("he", "he2022"), ("he_histogram", "he2022_histogram"))}}


def convergence_targets():
    return expand(
        [f"{CONV_DIR}/convergence.csv", f"{CONV_DIR}/blom2021.png", f"{CONV_DIR}/he2022_experiment1.png"],
        scenario=SCENARIO,
    )


# ---------------------------------------------------------------- the mitigations study (mitigations.smk)

from uastpr.studies import mitigations as umit

MIT_DIR = "results/{scenario}/mitigations"
MIT_VARIANTS = list(config["mitigations"]["variants"])


def _variant_errors(cfg):
    try:
        validate_config(cfg, repo=REPO)
    except ConfigError as exc:
        return [str(exc)]
    return []


def mitigation_config(keys, study):
    """A params function: the ``keys`` of mitigation variant ``wildcards.mitigation``'s config for ``study``."""

    def cfg(wildcards):
        return param_text(config_subset(umit.variant_config(config, wildcards.mitigation, study), keys))

    return cfg


def _variant_shelter(wildcards):
    return umit.variant_config(config, wildcards.mitigation)["model"]["shelter"]


def mitigation_shelter_source(wildcards):
    """The land cover or P(S) raster of mitigation variant ``wildcards.mitigation``'s spatial shelter."""
    return repo_path(ushelter.spec(_variant_shelter(wildcards), config["census"]["landcover_path"])["path"])


def mitigation_shelter_input(wildcards):
    """``shelter``: the variant's own P(S) raster when its model.shelter is spatial, else nothing."""
    if ushelter.is_constant(_variant_shelter(wildcards)):
        return {}
    return {"shelter": f"results/{wildcards.scenario}/mitigations/{wildcards.mitigation}/shelter.tif"}


def mitigation_blom_chunk_stores(wildcards):
    """The chunk stores of the Blom simulation of mitigation variant ``wildcards.mitigation``."""
    return blom_chunk_stores(wildcards, f"{MIT_DIR}/{{mitigation}}/blom2021/sim/chunk_{{chunk}}.zarr")


def mitigation_files(blom_name, he_name):
    """An input function: per scenario (Blom, then He's ``mitigations.he_ratio`` plan) and variant
    the file ``blom_name`` / ``he_name``: the default target's for a variant that changes nothing.
    Checks every variant's config first (the message names the variant)."""

    def files(wildcards):
        errs = umit.check(config, _variant_errors)
        if errs:
            raise WorkflowError("\n".join(errs))
        s = wildcards.scenario
        he = f"risk_ratio~{ratio_tag(config['mitigations']['he_ratio'])}/"
        out = []
        for study, name in (("blom2021", blom_name), ("he2022", he + he_name)):
            for v in MIT_VARIANTS:
                root = f"results/{s}/" if umit.is_default(config, v, study) else f"results/{s}/mitigations/{v}/"
                out.append(f"{root}{study}/{name}")
        return out

    return files


def mitigations_targets():
    names = ["summary.csv", "summary.png", "ir_maps.png", "cgrfh_blom.png", "descent_modes.csv"]
    return expand([f"{MIT_DIR}/{n}" for n in names], scenario=SCENARIO)


# ---------------------------------------------------------------- risk by time of day (time_of_day.smk)

from uastpr.stages.time_of_day import POPULATION_KEYS as TOD_POPULATION_KEYS

TOD_DIR = "results/{scenario}/time_of_day"
TOD_FLIGHTS = f"{TOD_DIR}/blom2021/demand/flights.parquet"  # the Blom flights at their clock hours
#: A time-of-day chunk reads the Blom chunk's keys and the time of day's (its store records both).
TOD_SIM_KEYS = (*BLOM_SIM_KEYS, "time_of_day", "demand.hourly_profile")


def time_of_day_population_input(wildcards):
    """The files population_by_period reads: one raster per period (``raster_<period>``), or the
    model's location shares, areas, residential land use and the census land cover."""
    pop = config["time_of_day"]["population"]
    if pop["source"] == "rasters":
        return {f"raster_{p}": repo_path(f) for p, f in pop["rasters"].items()}
    m = pop["model"]
    files = {"location_shares": repo_path(m["location_shares"]), "areas": repo_path(m["areas_path"]),
             "residential_landuse": repo_path(m["residential_landuse_path"])}
    if config["census"]["landcover_path"]:
        files["landcover"] = repo_path(config["census"]["landcover_path"])
    return files


def time_of_day_chunk_stores(wildcards):
    return blom_chunk_stores(wildcards, f"{TOD_DIR}/blom2021/sim/chunk_{{chunk}}.zarr")


#: A time-of-day reuse of a path simulation's runs reads He's simulation keys and the time of day's.
TOD_PATH_KEYS = (*HE_SIM_KEYS, "time_of_day", "demand.hourly_profile")


def time_of_day_he_files(name):
    """One time-of-day file per configured ratio, in config order (an input function)."""

    def files(wildcards):
        return [f"{TOD_DIR.format(scenario=wildcards.scenario)}/he2022/risk_ratio~{ratio_tag(r)}/{name}"
                for r in config["plan"]["ratios"]]

    return files


def time_of_day_targets():
    """Blom's per-period table, figure and summary, He's ratios per period, and the operator's
    routes per period when operation.routes.path is set."""
    names = ["by_period.csv", "residents_above_contours.csv", "summary.json", "cgr_by_hour.png"]
    files = [f"{TOD_DIR}/blom2021/{n}" for n in names] + [f"{TOD_DIR}/he2022/by_period.csv"]
    if config["operation"]["routes"]["path"] is not None:
        files.append(f"{TOD_DIR}/operation/by_period.csv")
    return expand(files, scenario=SCENARIO)


# ---------------------------------------------------------------- volume-aware planning (volume_aware.smk)

from uastpr.planning.plan import ratio_label

VA_DIR = "results/{scenario}/he2022/volume_aware"


VA_EXTRA = [r for r in config["volume_aware"]["extra_ratios"]
            if ratio_label(r) not in {ratio_label(q) for q in config["plan"]["ratios"]}]
VA_CANDIDATES = [*config["plan"]["ratios"], *VA_EXTRA]


def va_candidate_stores(wildcards):
    """The candidates' stores: the ratio sweep's, then the extra ratios' (an input function)."""
    return [*he_variant_files("sim.zarr")(wildcards),
            *(f"results/{wildcards.scenario}/he2022/volume_aware/candidates/risk_ratio~{ratio_tag(r)}/sim.zarr"
              for r in VA_EXTRA)]


def volume_aware_targets():
    return expand([f"{VA_DIR}/comparison.csv", f"{VA_DIR}/surrogate_error.csv", f"{VA_DIR}/max_volume.csv",
                   f"{VA_DIR}/tradeoff.png", f"{VA_DIR}/paths.png"], scenario=SCENARIO)


# ---------------------------------------------------------------- resources (cluster runs)


def mem_mb(rule):
    """mem_mb for `resources:`, from the memory model of uastpr.resources (the same model the
    validation uses to refuse a grid that cannot fit), times the attempt on a retry."""

    def mem(wildcards, attempt):
        return job_mem_mb(rule, config, attempt)

    return mem


def runtime_min(base, per_chunk_flight=0.0):
    """runtime (minutes) for `resources:`, doubled on a retry."""

    def runtime(wildcards, attempt):
        return int(attempt * (base + per_chunk_flight * config["simulation"]["chunk_size_flights"]))

    return runtime
