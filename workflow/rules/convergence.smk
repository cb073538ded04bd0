# The convergence study (target `convergence`, not part of `all`): the Blom scenario and He
# Experiment I at each run count of the `convergence` config section, then one table and a figure
# per study.  The simulations and reductions are the Blom and He rules themselves (`use rule`),
# with the run count set in their `cfg` param and the outputs under convergence/; the demand and
# plans are the default target's.  A run count equal to the config's own is not simulated again:
# its row is the default target's indicators.json (common.smk: convergence_indicators).


use rule simulate_blom_chunk as simulate_convergence_blom_chunk with:
    output:
        store=directory(f"{CONV_DIR}/blom2021/runs_per_second~{{runs}}/sim/chunk_{{chunk}}.zarr"),
    params:
        cfg=convergence_sim_config("blom2021", BLOM_SIM_KEYS),
    log:
        "logs/simulate_convergence_blom_chunk/{scenario}/{runs}_{chunk}.log",
    benchmark:
        "benchmarks/simulate_convergence_blom_chunk/{scenario}/{runs}_{chunk}.tsv"


use rule reduce_blom as reduce_convergence_blom with:
    input:
        chunks=convergence_blom_chunk_stores,
        population=POPULATION,
    output:
        ir_tif=f"{CONV_DIR}/blom2021/runs_per_second~{{runs}}/ir.tif",
        ir_zarr=directory(f"{CONV_DIR}/blom2021/runs_per_second~{{runs}}/ir.zarr"),
        table=f"{CONV_DIR}/blom2021/runs_per_second~{{runs}}/flight_risk.parquet",
        indicators=f"{CONV_DIR}/blom2021/runs_per_second~{{runs}}/indicators.json",
        contours=f"{CONV_DIR}/blom2021/runs_per_second~{{runs}}/ir_contours.gpkg",
    log:
        "logs/reduce_convergence_blom/{scenario}/{runs}.log",
    benchmark:
        "benchmarks/reduce_convergence_blom/{scenario}/{runs}.tsv"
    params:
        cfg=cfg_keys(*REDUCE_KEYS),
        store_cfg=convergence_sim_config("blom2021", BLOM_SIM_KEYS),
        service_radius_m=config["scenario"]["service_radius_m"],


use rule simulate_he_ratio as simulate_convergence_he_ratio with:
    output:
        store=directory(f"{CONV_DIR}/he2022/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/sim.zarr"),
    params:
        cfg=convergence_sim_config("he2022", HE_SIM_KEYS),
    log:
        "logs/simulate_convergence_he_ratio/{scenario}/{runs}_{ratio}.log",
    benchmark:
        "benchmarks/simulate_convergence_he_ratio/{scenario}/{runs}_{ratio}.tsv"


use rule reduce_he_variant as reduce_convergence_he_variant with:
    input:
        store=f"{CONV_DIR}/he2022/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/sim.zarr",
        population=POPULATION,
    output:
        ir_tif=f"{CONV_DIR}/he2022/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/ir.tif",
        ir_zarr=directory(f"{CONV_DIR}/he2022/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/ir.zarr"),
        table=f"{CONV_DIR}/he2022/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/path_risk.parquet",
        indicators=f"{CONV_DIR}/he2022/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/indicators.json",
        contours=f"{CONV_DIR}/he2022/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/ir_contours.gpkg",
    log:
        "logs/reduce_convergence_he_variant/{scenario}/{runs}_{ratio}.log",
    benchmark:
        "benchmarks/reduce_convergence_he_variant/{scenario}/{runs}_{ratio}.tsv"
    params:
        cfg=cfg_keys(*REDUCE_KEYS),
        store_cfg=convergence_sim_config("he2022", HE_SIM_KEYS),
        service_radius_m=config["demand"]["he"]["service_radius_m"],


use rule simulate_he_ratio as simulate_convergence_he_histogram_ratio with:
    output:
        store=directory(f"{CONV_DIR}/he2022_histogram/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/sim.zarr"),
    params:
        cfg=convergence_sim_config("he2022_histogram", HE_SIM_KEYS),
    log:
        "logs/simulate_convergence_he_histogram_ratio/{scenario}/{runs}_{ratio}.log",
    benchmark:
        "benchmarks/simulate_convergence_he_histogram_ratio/{scenario}/{runs}_{ratio}.tsv"


use rule reduce_he_variant as reduce_convergence_he_histogram_variant with:
    input:
        store=f"{CONV_DIR}/he2022_histogram/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/sim.zarr",
        population=POPULATION,
    output:
        ir_tif=f"{CONV_DIR}/he2022_histogram/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/ir.tif",
        ir_zarr=directory(f"{CONV_DIR}/he2022_histogram/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/ir.zarr"),
        table=f"{CONV_DIR}/he2022_histogram/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/path_risk.parquet",
        indicators=f"{CONV_DIR}/he2022_histogram/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/indicators.json",
        contours=f"{CONV_DIR}/he2022_histogram/runs_per_second~{{runs}}/risk_ratio~{{ratio}}/ir_contours.gpkg",
    log:
        "logs/reduce_convergence_he_histogram_variant/{scenario}/{runs}_{ratio}.log",
    benchmark:
        "benchmarks/reduce_convergence_he_histogram_variant/{scenario}/{runs}_{ratio}.tsv"
    params:
        cfg=cfg_keys(*REDUCE_KEYS),
        store_cfg=convergence_sim_config("he2022_histogram", HE_SIM_KEYS),
        service_radius_m=config["demand"]["he"]["service_radius_m"],


rule summarize_convergence:
    localrule: True
    input:
        unpack(convergence_indicators),
    output:
        table=report(f"{CONV_DIR}/convergence.csv", caption="../report/convergence_table.rst",
                     category="Convergence"),
        blom_figure=report(f"{CONV_DIR}/blom2021.png", caption="../report/convergence_blom.rst",
                           category="Convergence"),
        he_figure=report(f"{CONV_DIR}/he2022_experiment1.png", caption="../report/convergence_he.rst",
                         category="Convergence"),
    params:
        blom_runs=uconv.study_runs(config, "blom2021"),
        he_runs=uconv.study_runs(config, "he2022"),
        he_histogram_runs=uconv.study_runs(config, "he2022_histogram"),
        he_histogram_default=uconv.default_runs(config, "he2022_histogram"),
        estimators={s: uconv.study_estimator(config, s) for s in uconv.STUDIES},
        ratios=config["plan"]["ratios"],
        blom_default=uconv.default_runs(config, "blom2021"),
        he_default=uconv.default_runs(config, "he2022"),
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/summarize_convergence/{scenario}.log",
    benchmark:
        "benchmarks/summarize_convergence/{scenario}.tsv"
    script:
        "../../scripts/summarize_convergence.py"
