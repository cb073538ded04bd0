# Constants and input functions of a user experiment (experiment.smk), included by common.smk: they share
# its names (config, SCENARIO, the path constants, cfg_keys, he_variant_files ...).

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

