# Demand (Step 0 of both papers): the Blom flights table and the He OD destinations.


checkpoint sample_blom_demand:
    resources:
        mem_mb=mem_mb("sample_blom_demand"),
        runtime=runtime_min(20),
    input:
        unpack(service_area_input),
        population=POPULATION,
        wind=WIND,
    output:
        flights=BLOM_FLIGHTS,
        summary=result("blom2021/demand/summary.json"),
    params:
        seed=config["seed"],
        hubs_xy=HUBS_XY,
        service_radius_m=config["scenario"]["service_radius_m"],
        blom=config["demand"]["blom"],
        ua_types=config["ua_types"],
        cutoff_ms=config["wind"]["cutoff_speed_ms"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/sample_blom_demand/{scenario}.log",
    benchmark:
        "benchmarks/sample_blom_demand/{scenario}.tsv"
    script:
        "../../scripts/sample_blom_demand.py"


rule build_he_destinations:
    resources:
        mem_mb=mem_mb("build_he_destinations"),
        runtime=runtime_min(10),
    input:
        unpack(service_area_input),
        population=POPULATION,
    output:
        od=HE_OD,
        summary=result("he2022/demand/summary.json"),
    params:
        hubs_xy=HUBS_XY,
        he=cfg_keys(*(f"demand.he.{k}" for k in ("service_radius_m", "od_cell_m", "density_threshold_per_km2",
                                                  "packages_per_person_per_year")))["demand"]["he"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/build_he_destinations/{scenario}.log",
    benchmark:
        "benchmarks/build_he_destinations/{scenario}.tsv"
    script:
        "../../scripts/build_he_destinations.py"
