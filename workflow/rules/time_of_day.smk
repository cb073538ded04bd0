# Risk by time of day (target `time_of_day`, not part of `all`; uastpr.studies.time_of_day,
# docs/model.md §14): the population of each period of the day, the Blom flights on the
# delivery profile (demand.hourly_profile; the default flights when it is flat), their crash
# runs scored against the population of their period (the Blom rules themselves, `use rule`),
# and the indicators per period beside the residents-only run of the default target.


rule population_by_period:
    resources:
        mem_mb=mem_mb("population_by_period"),
        runtime=runtime_min(20),
    input:
        unpack(time_of_day_population_input),
        population=POPULATION,
    output:
        layers=f"{TOD_DIR}/population_by_period.tif",
        by_hour=f"{TOD_DIR}/population_by_hour.csv",
        summary=f"{TOD_DIR}/population_summary.json",
    params:
        cfg=cfg_keys(*TOD_POPULATION_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/population_by_period/{scenario}.log",
    benchmark:
        "benchmarks/population_by_period/{scenario}.tsv"
    script:
        "../../scripts/population_by_period.py"


use rule sample_blom_demand as sample_time_of_day_blom_demand with:
    output:
        flights=TOD_FLIGHTS,
        summary=f"{TOD_DIR}/blom2021/demand/summary.json",
    params:
        seed=config["seed"],
        hubs_xy=HUBS_XY,
        service_radius_m=config["scenario"]["service_radius_m"],
        blom=config["demand"]["blom"],
        ua_types=config["ua_types"],
        cutoff_ms=config["wind"]["cutoff_speed_ms"],
        schedule={"hourly_profile": config["demand"]["hourly_profile"],
                  "timezone": config["time_of_day"]["timezone"], "periods": config["time_of_day"]["periods"]},
    log:
        "logs/sample_time_of_day_blom_demand/{scenario}.log",
    benchmark:
        "benchmarks/sample_time_of_day_blom_demand/{scenario}.tsv"


use rule simulate_blom_chunk as simulate_time_of_day_blom_chunk with:
    resources:
        mem_mb=mem_mb("simulate_time_of_day_blom_chunk"),
        runtime=runtime_min(10, per_chunk_flight=1 / 20000),
    input:
        unpack(shelter_input),
        flights=TOD_FLIGHTS,
        population=POPULATION,
        periods=f"{TOD_DIR}/population_by_period.tif",
    output:
        store=directory(f"{TOD_DIR}/blom2021/sim/chunk_{{chunk}}.zarr"),
    params:
        cfg=cfg_keys(*TOD_SIM_KEYS),
    log:
        "logs/simulate_time_of_day_blom_chunk/{scenario}_{chunk}.log",
    benchmark:
        "benchmarks/simulate_time_of_day_blom_chunk/{scenario}_{chunk}.tsv"


use rule reduce_blom as reduce_time_of_day_blom with:
    input:
        unpack(service_area_input),
        chunks=time_of_day_chunk_stores,
        population=POPULATION,
    output:
        ir_tif=f"{TOD_DIR}/blom2021/ir.tif",
        ir_zarr=directory(f"{TOD_DIR}/blom2021/ir.zarr"),
        table=f"{TOD_DIR}/blom2021/flight_risk.parquet",
        indicators=f"{TOD_DIR}/blom2021/indicators.json",
        contours=f"{TOD_DIR}/blom2021/ir_contours.gpkg",
    params:
        cfg=cfg_keys(*REDUCE_KEYS),
        store_cfg=cfg_keys(*TOD_SIM_KEYS),
        service_radius_m=config["scenario"]["service_radius_m"],
    log:
        "logs/reduce_time_of_day_blom/{scenario}.log",
    benchmark:
        "benchmarks/reduce_time_of_day_blom/{scenario}.tsv"


rule summarize_time_of_day:
    resources:
        mem_mb=mem_mb("summarize_time_of_day"),
        runtime=runtime_min(20),
    input:
        table=f"{TOD_DIR}/blom2021/flight_risk.parquet",
        flights=TOD_FLIGHTS,
        indicators=f"{TOD_DIR}/blom2021/indicators.json",
        ir=f"{TOD_DIR}/blom2021/ir.tif",
        residents_only=result("blom2021/indicators.json"),
        residents_table=result("blom2021/flight_risk.parquet"),
        residents_flights=BLOM_FLIGHTS,
        wind=WIND,
        layers=f"{TOD_DIR}/population_by_period.tif",
        by_hour=f"{TOD_DIR}/population_by_hour.csv",
        population=POPULATION,
    output:
        table=report(f"{TOD_DIR}/blom2021/by_period.csv", caption="../report/time_of_day.rst", category="Time of day"),
        residents=f"{TOD_DIR}/blom2021/residents_above_contours.csv",
        summary=f"{TOD_DIR}/blom2021/summary.json",
        figure=report(f"{TOD_DIR}/blom2021/cgr_by_hour.png", caption="../report/time_of_day.rst",
                      category="Time of day"),
    params:
        periods=config["time_of_day"]["periods"],
        timezone=config["time_of_day"]["timezone"],
        label=config["scenario"]["label"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/summarize_time_of_day/{scenario}.log",
    benchmark:
        "benchmarks/summarize_time_of_day/{scenario}.tsv"
    script:
        "../../scripts/summarize_time_of_day.py"


# He's ratios and the operator's routes: their stored runs scored again (no new simulation)
rule reuse_time_of_day_runs:
    resources:
        mem_mb=mem_mb("reuse_time_of_day_runs"),
        runtime=runtime_min(30),
    input:
        unpack(shelter_input),
        store=result("he2022/risk_ratio~{ratio}/sim.zarr"),
        population=POPULATION,
        wind=WIND,
        periods=f"{TOD_DIR}/population_by_period.tif",
    output:
        store=directory(f"{TOD_DIR}/he2022/risk_ratio~{{ratio}}/sim.zarr"),
    params:
        cfg=cfg_keys(*TOD_PATH_KEYS),
        store_cfg=cfg_keys(*HE_SIM_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/reuse_time_of_day_runs/{scenario}_{ratio}.log",
    benchmark:
        "benchmarks/reuse_time_of_day_runs/{scenario}_{ratio}.tsv"
    script:
        "../../scripts/reuse_time_of_day_runs.py"


use rule reduce_he_variant as reduce_time_of_day_he_variant with:
    input:
        unpack(service_area_input),
        store=f"{TOD_DIR}/he2022/{{variant}}/sim.zarr",
        population=POPULATION,
    output:
        ir_tif=f"{TOD_DIR}/he2022/{{variant}}/ir.tif",
        ir_zarr=directory(f"{TOD_DIR}/he2022/{{variant}}/ir.zarr"),
        table=f"{TOD_DIR}/he2022/{{variant}}/path_risk.parquet",
        indicators=f"{TOD_DIR}/he2022/{{variant}}/indicators.json",
        contours=f"{TOD_DIR}/he2022/{{variant}}/ir_contours.gpkg",
    params:
        cfg=cfg_keys(*REDUCE_KEYS),
        store_cfg=cfg_keys(*TOD_PATH_KEYS),
        service_radius_m=config["demand"]["he"]["service_radius_m"],
    log:
        "logs/reduce_time_of_day_he_variant/{scenario}/{variant}.log",
    benchmark:
        "benchmarks/reduce_time_of_day_he_variant/{scenario}/{variant}.tsv"


rule summarize_time_of_day_paths:
    resources:
        mem_mb=mem_mb("summarize_time_of_day_paths"),
        runtime=runtime_min(10),
    input:
        tables=time_of_day_he_files("path_risk.parquet"),
        stores=time_of_day_he_files("sim.zarr"),
        irs=time_of_day_he_files("ir.tif"),
        residents_only=he_variant_files("indicators.json"),
        layers=f"{TOD_DIR}/population_by_period.tif",
        population=POPULATION,
    output:
        table=report(f"{TOD_DIR}/he2022/by_period.csv", caption="../report/time_of_day.rst", category="Time of day"),
        residents=f"{TOD_DIR}/he2022/residents_above_contours.csv",
    params:
        variants=config["plan"]["ratios"],
        label=config["scenario"]["label"],
        store_cfg=cfg_keys(*TOD_PATH_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/summarize_time_of_day_paths/{scenario}.log",
    benchmark:
        "benchmarks/summarize_time_of_day_paths/{scenario}.tsv"
    script:
        "../../scripts/summarize_time_of_day_paths.py"


use rule reuse_time_of_day_runs as reuse_time_of_day_operation_runs with:
    input:
        unpack(shelter_input),
        store=result("operation/sim.zarr"),
        population=POPULATION,
        wind=WIND,
        periods=f"{TOD_DIR}/population_by_period.tif",
    output:
        store=directory(f"{TOD_DIR}/operation/sim.zarr"),
    params:
        cfg=cfg_keys(*TOD_PATH_KEYS),
        store_cfg=cfg_keys(*OPERATION_KEYS),
    log:
        "logs/reuse_time_of_day_operation_runs/{scenario}.log",
    benchmark:
        "benchmarks/reuse_time_of_day_operation_runs/{scenario}.tsv"


use rule reduce_operation as reduce_time_of_day_operation with:
    input:
        unpack(service_area_input),
        store=f"{TOD_DIR}/operation/sim.zarr",
        population=POPULATION,
    output:
        ir_tif=f"{TOD_DIR}/operation/ir.tif",
        ir_zarr=directory(f"{TOD_DIR}/operation/ir.zarr"),
        table=f"{TOD_DIR}/operation/route_risk.parquet",
        indicators=f"{TOD_DIR}/operation/indicators.json",
        contours=f"{TOD_DIR}/operation/ir_contours.gpkg",
    params:
        store_cfg=cfg_keys(*TOD_PATH_KEYS),
        cfg=cfg_keys(*REDUCE_KEYS),
        service_radius_m=config["scenario"]["service_radius_m"],
    log:
        "logs/reduce_time_of_day_operation/{scenario}.log",
    benchmark:
        "benchmarks/reduce_time_of_day_operation/{scenario}.tsv"


use rule summarize_time_of_day_paths as summarize_time_of_day_operation with:
    input:
        tables=[f"{TOD_DIR}/operation/route_risk.parquet"],
        stores=[f"{TOD_DIR}/operation/sim.zarr"],
        irs=[f"{TOD_DIR}/operation/ir.tif"],
        residents_only=[result("operation/indicators.json")],
        layers=f"{TOD_DIR}/population_by_period.tif",
        population=POPULATION,
    output:
        table=report(f"{TOD_DIR}/operation/by_period.csv", caption="../report/time_of_day.rst",
                     category="Time of day"),
        residents=f"{TOD_DIR}/operation/residents_above_contours.csv",
    params:
        variants=["operation"],
        label=config["scenario"]["label"],
        store_cfg=cfg_keys(*TOD_PATH_KEYS),
    log:
        "logs/summarize_time_of_day_operation/{scenario}.log",
    benchmark:
        "benchmarks/summarize_time_of_day_operation/{scenario}.tsv"
