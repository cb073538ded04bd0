# Shared set-up: validate the configuration (before any job) and the input functions.
import sys
from pathlib import Path

from snakemake.exceptions import WorkflowError

REPO = Path(workflow.basedir)
# The package, for the Snakefile itself; rules' scripts import it from the environment
# (.venv/ has it through a .pth file, see tools/venv.sh).
sys.path.insert(0, str(REPO / "src"))

from uastpr.config import ConfigError, census_column, validate_config  # noqa: E402

try:
    _validated = validate_config(config, repo=REPO)
except ConfigError as exc:
    raise WorkflowError(str(exc)) from None
config.clear()
config.update(_validated)

SCENARIO = config["scenario"]["name"]


wildcard_constraints:
    scenario=r"[A-Za-z0-9_-]+",
    chunk=r"\d+",
    ratio=r"[0-9.]+-[0-9.]+",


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


def sim_config():
    """The config sections a simulation depends on (a change reruns exactly these jobs)."""
    keys = ("seed", "scenario", "model", "profile", "ua_types", "wind", "simulation", "demand")
    return {k: config[k] for k in keys}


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


def blom2021_targets():
    return expand(
        [
            "results/{scenario}/blom2021/indicators.json",
            "results/{scenario}/blom2021/comparison.csv",
            "results/{scenario}/blom2021/figures/fig5_cgrfh_histogram.png",
        ],
        scenario=SCENARIO,
    )


def he2022_targets():
    return expand(
        [
            "results/{scenario}/he2022/experiment1/tables_2_3.csv",
            "results/{scenario}/he2022/experiment2/volume_sweep.csv",
            "results/{scenario}/he2022/figures/paths_by_ratio.png",
        ],
        scenario=SCENARIO,
    )
