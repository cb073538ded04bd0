# Volume-aware planning (target `volume_aware`, not part of `all`; docs/model.md §9.2): the
# plans chosen from the ratio sweep's stored runs (the surrogate), their crash Monte Carlo with
# fresh random keys, its reduction (the He reduction itself, `use rule`), and the comparison
# with the fixed ratios.  The candidates are the ratio sweep's paths and those of
# volume_aware.extra_ratios, planned and simulated by He's own rules (`use rule`).
# The constants and input functions are in common.smk (VA_DIR, VA_EXTRA, va_candidate_stores).


# the extra ratios' paths and simulations: He's own planning and simulation rules
use rule plan_he_paths as plan_volume_aware_candidates with:
    output:
        paths=f"{VA_DIR}/candidates/paths.gpkg",
        summary=f"{VA_DIR}/candidates/summary.csv",
    params:
        hubs_xy=HUBS_XY,
        plan={**config["plan"], "ratios": VA_EXTRA},
        he_radius_m=config["demand"]["he"]["service_radius_m"],
    log:
        "logs/plan_volume_aware_candidates/{scenario}.log",
    benchmark:
        "benchmarks/plan_volume_aware_candidates/{scenario}.tsv"


use rule simulate_he_ratio as simulate_volume_aware_candidate with:
    input:
        paths=f"{VA_DIR}/candidates/paths.gpkg",
        od=HE_OD,
        population=POPULATION,
        wind=WIND,
    output:
        store=directory(f"{VA_DIR}/candidates/risk_ratio~{{ratio}}/sim.zarr"),
    log:
        "logs/simulate_volume_aware_candidate/{scenario}_{ratio}.log",
    benchmark:
        "benchmarks/simulate_volume_aware_candidate/{scenario}_{ratio}.tsv"


rule plan_volume_aware:
    resources:
        mem_mb=mem_mb("plan_volume_aware"),
        runtime=runtime_min(60),
    input:
        paths=[HE_PATHS, *([f"{VA_DIR}/candidates/paths.gpkg"] if VA_EXTRA else [])],
        population=POPULATION,
        stores=va_candidate_stores,
    output:
        base=f"{VA_DIR}/plans/base.gpkg",
        max_volume=f"{VA_DIR}/plans/max_volume.gpkg",
        surrogate=f"{VA_DIR}/plans/surrogate.json",
    params:
        store_cfg=cfg_keys(*HE_SIM_KEYS),
        cfg=cfg_keys("model"),
        ratios=VA_CANDIDATES,
        hub_xy=config["scenario"]["hub_xy"],
        settings=config["volume_aware"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/plan_volume_aware/{scenario}.log",
    benchmark:
        "benchmarks/plan_volume_aware/{scenario}.tsv"
    script:
        "../../scripts/plan_volume_aware.py"


rule simulate_volume_aware:
    resources:
        mem_mb=mem_mb("simulate_volume_aware"),
        runtime=runtime_min(30),
    input:
        unpack(shelter_input),
        plan=f"{VA_DIR}/plans/{{plan}}.gpkg",
        population=POPULATION,
        wind=WIND,
    output:
        store=directory(f"{VA_DIR}/{{plan}}/sim.zarr"),
    wildcard_constraints:
        plan="base|max_volume",
    params:
        cfg=cfg_keys(*HE_SIM_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/simulate_volume_aware/{scenario}_{plan}.log",
    benchmark:
        "benchmarks/simulate_volume_aware/{scenario}_{plan}.tsv"
    script:
        "../../scripts/simulate_volume_aware.py"


use rule reduce_he_variant as reduce_volume_aware with:
    input:
        store=f"{VA_DIR}/{{plan}}/sim.zarr",
        population=POPULATION,
    output:
        ir_tif=f"{VA_DIR}/{{plan}}/ir.tif",
        ir_zarr=directory(f"{VA_DIR}/{{plan}}/ir.zarr"),
        table=f"{VA_DIR}/{{plan}}/path_risk.parquet",
        indicators=f"{VA_DIR}/{{plan}}/indicators.json",
        contours=f"{VA_DIR}/{{plan}}/ir_contours.gpkg",
    wildcard_constraints:
        plan="base|max_volume",
    log:
        "logs/reduce_volume_aware/{scenario}/{plan}.log",
    benchmark:
        "benchmarks/reduce_volume_aware/{scenario}/{plan}.tsv"


rule summarize_volume_aware:
    localrule: True
    resources:
        mem_mb=mem_mb("summarize_volume_aware"),
    input:
        unpack(shelter_input),
        population=POPULATION,
        paths=HE_PATHS,
        surrogate=f"{VA_DIR}/plans/surrogate.json",
        ratio_stores=he_variant_files("sim.zarr"),
        ratio_indicators=he_variant_files("indicators.json"),
        base_plan=f"{VA_DIR}/plans/base.gpkg",
        base_store=f"{VA_DIR}/base/sim.zarr",
        base_indicators=f"{VA_DIR}/base/indicators.json",
        max_volume_plan=f"{VA_DIR}/plans/max_volume.gpkg",
        max_volume_store=f"{VA_DIR}/max_volume/sim.zarr",
        max_volume_indicators=f"{VA_DIR}/max_volume/indicators.json",
    output:
        table=report(f"{VA_DIR}/comparison.csv", caption="../report/volume_aware.rst", category="Volume-aware"),
        surrogate_error=report(f"{VA_DIR}/surrogate_error.csv", caption="../report/volume_aware.rst",
                               category="Volume-aware"),
        volume=report(f"{VA_DIR}/max_volume.csv", caption="../report/volume_aware.rst", category="Volume-aware"),
        figure=report(f"{VA_DIR}/tradeoff.png", caption="../report/volume_aware.rst", category="Volume-aware"),
        paths_map=report(f"{VA_DIR}/paths.png", caption="../report/volume_aware.rst", category="Volume-aware"),
    params:
        store_cfg=cfg_keys(*HE_SIM_KEYS),
        cfg=cfg_keys("model", "simulation.fn_max", "simulation.path_estimator", "seed"),
        ratios=config["plan"]["ratios"],
        hub_xy=config["scenario"]["hub_xy"],
        settings=config["volume_aware"],
        packages_per_person=config["demand"]["he"]["packages_per_person_per_year"],
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/summarize_volume_aware/{scenario}.log",
    benchmark:
        "benchmarks/summarize_volume_aware/{scenario}.tsv"
    script:
        "../../scripts/summarize_volume_aware.py"
