# The mitigations study (target `mitigations`, not part of `all`; uastpr.studies.mitigations): the Blom
# scenario and He's plan of ratio mitigations.he_ratio under each variant of mitigations.variants
# (an overlay on the config: parachutes, descent-mode mixes, shelter), then one table and the
# figures.  The simulations and reductions are the Blom and He rules themselves (`use rule`)
# with the variant's config in their `cfg` param and the outputs under mitigations/<variant>/;
# the demand and plans are the default target's.  A variant that changes nothing is the default
# target's result (common.smk: mitigation_files), not a second simulation.


wildcard_constraints:
    mitigation="|".join(MIT_VARIANTS) or "^$",


use rule rasterize_shelter as rasterize_mitigation_shelter with:
    input:
        source=mitigation_shelter_source,
        population=POPULATION,
    output:
        raster=f"{MIT_DIR}/{{mitigation}}/shelter.tif",
    params:
        shelter=_variant_shelter,
    log:
        "logs/rasterize_mitigation_shelter/{scenario}/{mitigation}.log",
    benchmark:
        "benchmarks/rasterize_mitigation_shelter/{scenario}/{mitigation}.tsv"


use rule simulate_blom_chunk as simulate_mitigation_blom_chunk with:
    input:
        unpack(mitigation_shelter_input),
        flights=BLOM_FLIGHTS,
        population=POPULATION,
    output:
        store=directory(f"{MIT_DIR}/{{mitigation}}/blom2021/sim/chunk_{{chunk}}.zarr"),
    params:
        cfg=mitigation_config(BLOM_SIM_KEYS, "blom2021"),
    log:
        "logs/simulate_mitigation_blom_chunk/{scenario}/{mitigation}_{chunk}.log",
    benchmark:
        "benchmarks/simulate_mitigation_blom_chunk/{scenario}/{mitigation}_{chunk}.tsv"


use rule reduce_blom as reduce_mitigation_blom with:
    input:
        chunks=mitigation_blom_chunk_stores,
        population=POPULATION,
    output:
        ir_tif=f"{MIT_DIR}/{{mitigation}}/blom2021/ir.tif",
        ir_zarr=directory(f"{MIT_DIR}/{{mitigation}}/blom2021/ir.zarr"),
        table=f"{MIT_DIR}/{{mitigation}}/blom2021/flight_risk.parquet",
        indicators=f"{MIT_DIR}/{{mitigation}}/blom2021/indicators.json",
        contours=f"{MIT_DIR}/{{mitigation}}/blom2021/ir_contours.gpkg",
    log:
        "logs/reduce_mitigation_blom/{scenario}/{mitigation}.log",
    benchmark:
        "benchmarks/reduce_mitigation_blom/{scenario}/{mitigation}.tsv"
    params:
        cfg=cfg_keys(*REDUCE_KEYS),
        store_cfg=mitigation_config(BLOM_SIM_KEYS, "blom2021"),
        service_radius_m=config["scenario"]["service_radius_m"],


use rule simulate_he_ratio as simulate_mitigation_he_ratio with:
    input:
        unpack(mitigation_shelter_input),
        paths=HE_PATHS,
        od=HE_OD,
        population=POPULATION,
        wind=WIND,
    output:
        store=directory(f"{MIT_DIR}/{{mitigation}}/he2022/risk_ratio~{{ratio}}/sim.zarr"),
    params:
        cfg=mitigation_config(HE_SIM_KEYS, "he2022"),
    log:
        "logs/simulate_mitigation_he_ratio/{scenario}/{mitigation}_{ratio}.log",
    benchmark:
        "benchmarks/simulate_mitigation_he_ratio/{scenario}/{mitigation}_{ratio}.tsv"


use rule reduce_he_variant as reduce_mitigation_he_variant with:
    input:
        store=f"{MIT_DIR}/{{mitigation}}/he2022/risk_ratio~{{ratio}}/sim.zarr",
        population=POPULATION,
    output:
        ir_tif=f"{MIT_DIR}/{{mitigation}}/he2022/risk_ratio~{{ratio}}/ir.tif",
        ir_zarr=directory(f"{MIT_DIR}/{{mitigation}}/he2022/risk_ratio~{{ratio}}/ir.zarr"),
        table=f"{MIT_DIR}/{{mitigation}}/he2022/risk_ratio~{{ratio}}/path_risk.parquet",
        indicators=f"{MIT_DIR}/{{mitigation}}/he2022/risk_ratio~{{ratio}}/indicators.json",
        contours=f"{MIT_DIR}/{{mitigation}}/he2022/risk_ratio~{{ratio}}/ir_contours.gpkg",
    log:
        "logs/reduce_mitigation_he_variant/{scenario}/{mitigation}_{ratio}.log",
    benchmark:
        "benchmarks/reduce_mitigation_he_variant/{scenario}/{mitigation}_{ratio}.tsv"
    params:
        cfg=cfg_keys(*REDUCE_KEYS),
        store_cfg=mitigation_config(HE_SIM_KEYS, "he2022"),
        service_radius_m=config["demand"]["he"]["service_radius_m"],


rule descent_mode_statistics:
    resources:
        mem_mb=mem_mb("descent_mode_statistics"),
        runtime=runtime_min(20),
    input:
        flights=BLOM_FLIGHTS,
        population=POPULATION,
    output:
        table=report(f"{MIT_DIR}/descent_modes.csv", caption="../report/mitigations.rst", category="Mitigations"),
    params:
        cfgs={v: param_text(config_subset(umit.variant_config(config, v), umit.MODE_STAT_KEYS)) for v in MIT_VARIANTS},
        n_flights=config["mitigations"]["sample_flights"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/descent_mode_statistics/{scenario}.log",
    benchmark:
        "benchmarks/descent_mode_statistics/{scenario}.tsv"
    script:
        "../../scripts/descent_mode_statistics.py"


rule summarize_mitigations:
    resources:
        mem_mb=mem_mb("summarize_mitigations"),
        runtime=runtime_min(20),
    input:
        indicators=mitigation_files("indicators.json", "indicators.json"),
        ir=mitigation_files("ir.tif", "ir.tif"),
        tables=mitigation_files("flight_risk.parquet", "path_risk.parquet"),
    output:
        table=report(f"{MIT_DIR}/summary.csv", caption="../report/mitigations.rst", category="Mitigations"),
        figure=report(f"{MIT_DIR}/summary.png", caption="../report/mitigations.rst", category="Mitigations"),
        ir_maps=report(f"{MIT_DIR}/ir_maps.png", caption="../report/mitigations.rst", category="Mitigations"),
        cgrfh=report(f"{MIT_DIR}/cgrfh_blom.png", caption="../report/mitigations.rst", category="Mitigations"),
    params:
        variants=MIT_VARIANTS,
        label=param_text(config["scenario"]["label"]),
        hub_xy=config["scenario"]["hub_xy"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/summarize_mitigations/{scenario}.log",
    benchmark:
        "benchmarks/summarize_mitigations/{scenario}.tsv"
    script:
        "../../scripts/summarize_mitigations.py"
