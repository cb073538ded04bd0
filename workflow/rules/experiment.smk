# A user's own sweep (an `experiment` section, from a config/experiments/*.yaml file): one
# directory per variant, named by its parameters (snakemake.utils.Paramspace), then a summary.
# The input functions are in common.smk.


if EXPERIMENT:

    rule simulate_experiment_point:
        resources:
            mem_mb=mem_mb(2000, per_mcell=300),
            runtime=runtime_min(30),
        input:
            unpack(experiment_point_inputs),
        output:
            directory(f"{EXP_DIR}/{POINTS.wildcard_pattern}/sim.zarr"),
        params:
            cfg=experiment_point_config,
            values=experiment_point_values,
            reuse=EXPERIMENT_REUSES,
            ratio=config["demand"]["he"]["volume_sweep_ratio"],
        conda:
            "../envs/uastpr.yaml"
        log:
            f"logs/simulate_experiment_point/{{scenario}}/{EXPERIMENT}/{POINTS.wildcard_pattern}.log",
        script:
            "../../scripts/simulate_experiment_point.py"

    rule reduce_experiment_point:
        resources:
            mem_mb=mem_mb(2000, per_mcell=300),
            runtime=runtime_min(20),
        input:
            chunks=[f"{EXP_DIR}/{POINTS.wildcard_pattern}/sim.zarr"],
            population="results/{scenario}/inputs/population.tif",
        output:
            ir_tif=f"{EXP_DIR}/{POINTS.wildcard_pattern}/ir.tif",
            ir_zarr=directory(f"{EXP_DIR}/{POINTS.wildcard_pattern}/ir.zarr"),
            table=f"{EXP_DIR}/{POINTS.wildcard_pattern}/path_risk.parquet",
            indicators=f"{EXP_DIR}/{POINTS.wildcard_pattern}/indicators.json",
            contours=f"{EXP_DIR}/{POINTS.wildcard_pattern}/ir_contours.gpkg",
        params:
            cfg=reduce_config(),
            service_radius_m=config["demand"]["he"]["service_radius_m"],
        conda:
            "../envs/uastpr.yaml"
        log:
            f"logs/reduce_experiment_point/{{scenario}}/{EXPERIMENT}/{POINTS.wildcard_pattern}.log",
        script:
            "../../scripts/reduce_simulation.py"

    rule summarize_experiment:
        localrule: True
        input:
            indicators=expand(f"{EXP_DIR}/{{point}}/indicators.json", point=POINTS.instance_patterns,
                              allow_missing=True),
        output:
            table=report(f"{EXP_DIR}/summary.csv", caption="../report/experiment_summary.rst",
                         category=f"Experiment {EXPERIMENT}"),
            figure=report(f"{EXP_DIR}/summary.png", caption="../report/experiment_summary.rst",
                          category=f"Experiment {EXPERIMENT}"),
        params:
            experiment=config["experiment"],
            points=POINTS.dataframe.to_dict("records"),
            names=list(POINTS.instance_patterns),
            reuse=EXPERIMENT_REUSES,
            label=config["scenario"]["label"],
        conda:
            "../envs/uastpr.yaml"
        log:
            f"logs/summarize_experiment/{{scenario}}/{EXPERIMENT}.log",
        script:
            "../../scripts/summarize_experiment.py"
