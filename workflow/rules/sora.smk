# SORA stage: the SORA 2.5 intrinsic ground-risk class (iGRC) beside the TPR indicators, per He
# route and for Blom's service area (docs/model.md §12; uastpr.studies.sora, uastpr.stages.sora).

from uastpr.stages.keys import SORA_KEYS


# the stage's targets (in rule all): every He ratio's routes and Blom's service area
SORA_TARGETS = expand(
    result("he2022/risk_ratio~{ratio}/sora.csv"),
    scenario=SCENARIO,
    ratio=[ratio_tag(r) for r in config["plan"]["ratios"]],
) + expand(result("blom2021/sora.csv"), scenario=SCENARIO)


rule assess_he_sora:
    resources:
        runtime=runtime_min(10),
    input:
        paths=rules.plan_he_paths.output.paths,
        table=result("he2022/risk_ratio~{ratio}/path_risk.parquet"),
        population=POPULATION,
        wind=WIND,
    output:
        csv=report(result("he2022/risk_ratio~{ratio}/sora.csv"), caption="../report/sora_he.rst",
                   category="SORA 2.5"),
        footprints=result("he2022/risk_ratio~{ratio}/sora_footprints.geojson"),
        volumes_geojson=result("he2022/risk_ratio~{ratio}/sora_volumes.geojson"),
        volumes_kml=result("he2022/risk_ratio~{ratio}/sora_volumes.kml"),
    params:
        cfg=cfg_keys(*SORA_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/assess_he_sora/{scenario}_{ratio}.log",
    benchmark:
        "benchmarks/assess_he_sora/{scenario}_{ratio}.tsv"
    script:
        "../../scripts/assess_he_sora.py"


rule assess_blom_sora:
    resources:
        runtime=runtime_min(10),
    input:
        flights=BLOM_FLIGHTS,
        table=result("blom2021/flight_risk.parquet"),
        population=POPULATION,
    output:
        csv=report(result("blom2021/sora.csv"), caption="../report/sora_blom.rst", category="SORA 2.5"),
    params:
        cfg=cfg_keys(*SORA_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/assess_blom_sora/{scenario}.log",
    benchmark:
        "benchmarks/assess_blom_sora/{scenario}.tsv"
    script:
        "../../scripts/assess_blom_sora.py"


rule assess_operation_sora:
    resources:
        runtime=runtime_min(10),
    input:
        routes=result("operation/routes.gpkg"),
        table=result("operation/route_risk.parquet"),
        population=POPULATION,
        wind=WIND,
    output:
        csv=report(result("operation/sora.csv"), caption="../report/sora_operation.rst",
                   category="Operation"),
        footprints=result("operation/sora_footprints.geojson"),
        volumes_geojson=result("operation/sora_volumes.geojson"),
        volumes_kml=result("operation/sora_volumes.kml"),
    params:
        cfg=cfg_keys(*SORA_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/assess_operation_sora/{scenario}.log",
    benchmark:
        "benchmarks/assess_operation_sora/{scenario}.tsv"
    script:
        "../../scripts/assess_operation_sora.py"
