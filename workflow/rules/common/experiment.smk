# Constants and input functions of a user experiment (experiment.smk), included by common.smk: they share
# its names (config, SCENARIO, the path constants, cfg_keys, he_variant_files ...).

from uastpr.studies import experiment as uexp

EXPERIMENT = config["experiment"]["name"]
if EXPERIMENT:
    POINTS = uexp.paramspace(config)
    EXPERIMENT_REUSES = uexp.reuses_runs(config)
    EXP_DIR = result(f"{EXPERIMENT}")


def experiment_targets():
    if not EXPERIMENT:
        return []
    return expand(result("{experiment}/summary.csv"), scenario=SCENARIO, experiment=EXPERIMENT)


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
    shelter = {} if ushelter.is_constant(point["model"]["shelter"]) else {"shelter": result("inputs/shelter.tif", s)}
    if EXPERIMENT_REUSES:
        return {"base": he_sweep_file("sim.zarr")(wildcards), "population": POPULATION.format(scenario=s),
                **shelter}
    return {"paths": HE_PATHS.format(scenario=s),
            "od": HE_OD.format(scenario=s),
            "population": POPULATION.format(scenario=s),
            "wind": WIND.format(scenario=s), **shelter}

