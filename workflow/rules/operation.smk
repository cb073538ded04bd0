# The operator's own network (config key operation; README, "Your own routes"): routes in,
# their crash Monte Carlo, indicators and routes out, under results/{scenario}/operation/.
# The route file is checked in full when the config is validated, before any job.


rule ingest_routes:
    localrule: True
    input:
        routes=operation_route_input,
        population=POPULATION,
    output:
        routes=result("operation/routes.gpkg"),
    params:
        cfg=cfg_keys(*OPERATION_KEYS),
        repo=str(REPO),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/ingest_routes/{scenario}.log",
    benchmark:
        "benchmarks/ingest_routes/{scenario}.tsv"
    script:
        "../../scripts/ingest_routes.py"


rule simulate_operation:
    resources:
        mem_mb=mem_mb("simulate_operation"),
        runtime=runtime_min(30),
    input:
        unpack(shelter_input),
        routes=result("operation/routes.gpkg"),
        population=POPULATION,
        wind=WIND,
    output:
        store=directory(result("operation/sim.zarr")),
    params:
        cfg=cfg_keys(*OPERATION_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/simulate_operation/{scenario}.log",
    benchmark:
        "benchmarks/simulate_operation/{scenario}.tsv"
    script:
        "../../scripts/simulate_operation.py"


rule reduce_operation:
    resources:
        mem_mb=mem_mb("reduce_operation"),
        runtime=runtime_min(20),
    input:
        unpack(service_area_input),
        store=result("operation/sim.zarr"),
        population=POPULATION,
    output:
        ir_tif=result("operation/ir.tif"),
        ir_zarr=directory(result("operation/ir.zarr")),
        table=result("operation/route_risk.parquet"),
        indicators=report(result("operation/indicators.json"), caption="../report/operation.rst",
                          category="Operation"),
        contours=result("operation/ir_contours.gpkg"),
    params:
        store_cfg=cfg_keys(*OPERATION_KEYS),
        cfg=cfg_keys(*REDUCE_KEYS),
        service_radius_m=config["scenario"]["service_radius_m"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/reduce_operation/{scenario}.log",
    benchmark:
        "benchmarks/reduce_operation/{scenario}.tsv"
    script:
        "../../scripts/reduce_operation.py"


rule export_operation_routes:
    resources:
        mem_mb=mem_mb("export_operation_routes"),
        runtime=runtime_min(10),
    input:
        routes=result("operation/routes.gpkg"),
        table=result("operation/route_risk.parquet"),
    output:
        geojson=report(result("operation/routes.geojson"), caption="../report/operation_routes.rst",
                       category="Operation"),
        plans=directory(result("operation/plans")),
        intents=directory(result("operation/intents")),
    params:
        cfg=cfg_keys("ua_types", "profile", "intents", "sora.flight_geography_half_width_m"),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/export_operation_routes/{scenario}.log",
    benchmark:
        "benchmarks/export_operation_routes/{scenario}.tsv"
    script:
        "../../scripts/export_operation_routes.py"
