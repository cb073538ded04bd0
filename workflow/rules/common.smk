# Shared set-up: validate the configuration (before any job) and the input functions.
import sys
from pathlib import Path

from snakemake.exceptions import WorkflowError

REPO = Path(workflow.basedir)
# The package, for the Snakefile itself; rules' scripts import it from the environment
# (.venv/ has it through a .pth file, see tools/venv.sh).
sys.path.insert(0, str(REPO / "src"))

from uastpr.config import ConfigError, census_column, snakemake_sources, validate_config  # noqa: E402

try:
    _validated = validate_config(config, repo=REPO, **snakemake_sources(workflow))
except ConfigError as exc:
    raise WorkflowError(str(exc)) from None
config.clear()
config.update(_validated)

SCENARIO = config["scenario"]["name"]


wildcard_constraints:
    scenario=r"[A-Za-z0-9_-]+",
    chunk=r"\d+",
    ratio=r"[0-9.]+-[0-9.]+",
    variant=r"risk_ratio~[0-9.]+-[0-9.]+|experiment3/[a-z_0-9]+~[0-9.e+-]+",
    value=r"[0-9.e+-]+",


def repo_path(p):
    """A config path (relative to the repository root) as an absolute path."""
    return str((REPO / p).resolve())


def census_input(wildcards):
    src = config["census"]["source"]
    if src == "synthetic":
        return f"results/{wildcards.scenario}/inputs/synthetic_census_100m.gpkg"
    if src in ("cbs_grid", "cbs_polygons"):
        return repo_path(config["census"]["path"])
    return []


def wind_input(wildcards):
    src = config["wind"]["source"]
    if src == "synthetic":
        return f"results/{wildcards.scenario}/inputs/synthetic_knmi_hourly.txt"
    if src == "knmi":
        return repo_path(config["wind"]["path"])
    return []


def inputs_targets():
    return expand(
        [
            "results/{scenario}/inputs/population.tif",
            "results/{scenario}/inputs/wind_120m.parquet",
            "results/{scenario}/figures/population_map.png",
            "results/{scenario}/figures/wind_speed_120m.png",
            "results/{scenario}/figures/wind_rose_120m.png",
        ],
        scenario=SCENARIO,
    )


_SIM_SECTIONS = ("seed", "scenario", "model", "profile", "ua_types", "wind")


def blom_sim_config():
    """The config a Blom chunk job depends on (a change elsewhere does not rerun it)."""
    cfg = {k: config[k] for k in _SIM_SECTIONS}
    cfg["simulation"] = {k: config["simulation"][k] for k in ("chunk_size_flights", "fn_max")}
    return cfg


def he_sim_config(base=None):
    """The config a He simulation depends on (of ``base``, default the workflow's): not the
    sweep lists of Experiments II and III."""
    base = config if base is None else base
    cfg = {k: base[k] for k in _SIM_SECTIONS}
    cfg["simulation"] = {k: base["simulation"][k] for k in ("he_runs_per_second", "fn_max")}
    sweeps = ("sensitivity", "volume_sweep_packages_per_person")
    cfg["demand"] = {"he": {k: v for k, v in base["demand"]["he"].items() if k not in sweeps}}
    return cfg


def he_demand_config():
    """The He demand keys of the OD grid (not the sweeps, which only later stages use)."""
    keys = ("service_radius_m", "od_cell_m", "density_threshold_per_km2", "packages_per_person_per_year")
    return {k: config["demand"]["he"][k] for k in keys}


def reduce_config():
    """The config a reduction depends on."""
    return {k: config[k] for k in ("seed", "scenario", "ua_types")}


def blom_chunk_stores(wildcards):
    """All chunk stores of the Blom simulation; the flight count is known once demand is sampled."""
    import json

    summary = checkpoints.sample_blom_demand.get(scenario=wildcards.scenario).output.summary
    with open(summary) as fh:
        n = json.load(fh)["n_flights"]
    size = config["simulation"]["chunk_size_flights"]
    return expand(
        "results/{scenario}/blom2021/sim/chunk_{chunk}.zarr",
        scenario=wildcards.scenario,
        chunk=range(max(1, -(-n // size))),
    )


def ratio_tag(ratio):
    """Path-safe form of a ratio: '1:4' -> '1-4'."""
    return ratio.replace(":", "-")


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
    )


# ---------------------------------------------------------------- a user experiment (experiment.smk)

from uastpr import experiment as uexp  # noqa: E402

EXPERIMENT = config["experiment"]["name"]
if EXPERIMENT:
    POINTS = uexp.paramspace(config)
    EXPERIMENT_REUSES = uexp.reuses_runs(config)
    EXP_DIR = f"results/{{scenario}}/{EXPERIMENT}"


def experiment_targets():
    if not EXPERIMENT:
        return []
    return expand("results/{scenario}/{experiment}/summary.csv", scenario=SCENARIO, experiment=EXPERIMENT)


def experiment_point_config(wildcards):
    """A variant's config, narrowed like he_sim_config() (a change elsewhere does not rerun it)."""
    return he_sim_config(uexp.point_config(config, POINTS.instance(wildcards)))


def experiment_point_values(wildcards):
    return {k: float(v) for k, v in POINTS.instance(wildcards).items()}


def experiment_point_inputs(wildcards):
    """The base He simulation's stored runs (reusable parameters only), else the He inputs."""
    s = wildcards.scenario
    if EXPERIMENT_REUSES:
        return {"base": he_sweep_file("sim.zarr")(wildcards), "population": f"results/{s}/inputs/population.tif"}
    return {"paths": f"results/{s}/he2022/plans/paths.gpkg",
            "od": f"results/{s}/he2022/demand/od_destinations.parquet",
            "population": f"results/{s}/inputs/population.tif",
            "wind": f"results/{s}/inputs/wind_120m.parquet"}


# ---------------------------------------------------------------- resources (cluster runs)


def grid_mcells():
    """Cells of the analysis grid, in millions: the memory of grid-sized jobs scales with it."""
    x0, y0, x1, y1 = config["scenario"]["extent"]
    cell = config["scenario"]["cell_size_m"]
    return (x1 - x0) / cell * (y1 - y0) / cell / 1e6


def blom_flights_bound():
    """The Blom flight count when explicit, else a generous bound (it is known only after Step 0)."""
    n = config["demand"]["blom"]["n_flights"]
    return n if n is not None else 2_000_000


def mem_mb(base, per_mcell=0.0, per_chunk_flight=0.0, per_flight=0.0):
    """mem_mb for `resources:`: grows with the grid, the chunk size or N, doubles on a retry."""

    def mem(wildcards, attempt):
        chunk = config["simulation"]["chunk_size_flights"]
        size = base + per_mcell * grid_mcells() + per_chunk_flight * chunk + per_flight * blom_flights_bound()
        return int(attempt * size)

    return mem


def runtime_min(base, per_chunk_flight=0.0):
    """runtime (minutes) for `resources:`, doubled on a retry."""

    def runtime(wildcards, attempt):
        return int(attempt * (base + per_chunk_flight * config["simulation"]["chunk_size_flights"]))

    return runtime
