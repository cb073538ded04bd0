# A user's own sweep (an `experiment` section, from a config/experiments/*.yaml file): one
# directory per variant, named by its parameters (snakemake.utils.Paramspace), then a summary.
# A sweep of reusable parameters only (uastpr.risk.reuse.REUSABLE_MODEL_KEYS) takes the stored runs
# of the base He simulation; any other sweep simulates each variant.  The input functions are
# in common.smk.


if EXPERIMENT and EXPERIMENT_REUSES:

    rule reuse_experiment_runs:
        resources:
            mem_mb=mem_mb("reuse_experiment_runs"),
            runtime=runtime_min(20),
        input:
            unpack(experiment_variant_inputs),
        output:
            store=directory(f"{EXP_DIR}/{POINTS.wildcard_pattern}/sim.zarr"),
        params:
            store_cfg=cfg_keys(*HE_SIM_KEYS),
            cfg=experiment_variant_config,
            values=experiment_variant_values,
        conda:
            "../envs/uastpr.yaml"
        log:
            f"logs/reuse_experiment_runs/{{scenario}}/{EXPERIMENT}/{POINTS.wildcard_pattern}.log",
        script:
            "../../scripts/reuse_experiment_runs.py"


if EXPERIMENT and not EXPERIMENT_REUSES:

    rule simulate_experiment_variant:
        resources:
            mem_mb=mem_mb("simulate_experiment_variant"),
            runtime=runtime_min(30),
        input:
            unpack(experiment_variant_inputs),
        output:
            store=directory(f"{EXP_DIR}/{POINTS.wildcard_pattern}/sim.zarr"),
        params:
            cfg=experiment_variant_config,
            ratio=config["demand"]["he"]["volume_sweep_ratio"],
        conda:
            "../envs/uastpr.yaml"
        log:
            f"logs/simulate_experiment_variant/{{scenario}}/{EXPERIMENT}/{POINTS.wildcard_pattern}.log",
        script:
            "../../scripts/simulate_experiment_variant.py"


if EXPERIMENT:

    rule reduce_experiment_variant:
        resources:
            mem_mb=mem_mb("reduce_experiment_variant"),
            runtime=runtime_min(20),
        input:
            unpack(service_area_input),
            store=f"{EXP_DIR}/{POINTS.wildcard_pattern}/sim.zarr",
            population=POPULATION,
        output:
            ir_tif=f"{EXP_DIR}/{POINTS.wildcard_pattern}/ir.tif",
            ir_zarr=directory(f"{EXP_DIR}/{POINTS.wildcard_pattern}/ir.zarr"),
            table=f"{EXP_DIR}/{POINTS.wildcard_pattern}/path_risk.parquet",
            indicators=f"{EXP_DIR}/{POINTS.wildcard_pattern}/indicators.json",
            contours=f"{EXP_DIR}/{POINTS.wildcard_pattern}/ir_contours.gpkg",
        params:
            store_cfg=experiment_variant_config,
            cfg=cfg_keys(*REDUCE_KEYS),
            service_radius_m=config["demand"]["he"]["service_radius_m"],
        conda:
            "../envs/uastpr.yaml"
        log:
            f"logs/reduce_experiment_variant/{{scenario}}/{EXPERIMENT}/{POINTS.wildcard_pattern}.log",
        script:
            "../../scripts/reduce_experiment_variant.py"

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
            experiment=param_text(config["experiment"]),
            points=POINTS.dataframe.to_dict("records"),
            names=list(POINTS.instance_patterns),
            reuse=EXPERIMENT_REUSES,
            label=param_text(config["scenario"]["label"]),
        conda:
            "../envs/uastpr.yaml"
        log:
            f"logs/summarize_experiment/{{scenario}}/{EXPERIMENT}.log",
        script:
            "../../scripts/summarize_experiment.py"
