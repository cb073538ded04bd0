# Inputs stage: census -> population raster, wind record -> hourly wind at 120 m, a spatial
# model.shelter -> P(S) per cell (rasterize_shelter), and the figures of the scenario (Blom 2021 Figs 1-3).


rule generate_synthetic_census:
    resources:
        mem_mb=mem_mb("generate_synthetic_census"),
        runtime=runtime_min(10),
    output:
        census=result("inputs/synthetic_census_100m.gpkg"),
    params:
        seed=config["seed"],
        scenario=cfg_keys("scenario.crs", "scenario.hub_xy", "scenario.extent", "scenario.service_radius_m",
                          "scenario.square_side_m", "scenario.cell_size_m")["scenario"],
        synthetic=config["census"]["synthetic"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/generate_synthetic_census/{scenario}.log",
    benchmark:
        "benchmarks/generate_synthetic_census/{scenario}.tsv"
    script:
        "../../scripts/generate_synthetic_census.py"


rule generate_synthetic_wind:
    resources:
        mem_mb=mem_mb("generate_synthetic_wind"),
        runtime=runtime_min(10),
    output:
        wind=result("inputs/synthetic_knmi_hourly.txt"),
    params:
        seed=config["seed"],
        synthetic=config["wind"]["synthetic"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/generate_synthetic_wind/{scenario}.log",
    benchmark:
        "benchmarks/generate_synthetic_wind/{scenario}.tsv"
    script:
        "../../scripts/generate_synthetic_wind.py"


rule rasterize_census:
    resources:
        mem_mb=mem_mb("rasterize_census"),
        runtime=runtime_min(15),
    input:
        unpack(census_input),
    output:
        raster=POPULATION,
        summary=result("inputs/population_summary.json"),
    params:
        census=config["census"],
        column=census_column(config),
        scenario=cfg_keys("scenario.crs", "scenario.hub_xy", "scenario.extent", "scenario.cell_size_m",
                          "scenario.service_radius_m", "scenario.square_side_m")["scenario"],
        he_radius_m=config["demand"]["he"]["service_radius_m"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/rasterize_census/{scenario}.log",
    benchmark:
        "benchmarks/rasterize_census/{scenario}.tsv"
    script:
        "../../scripts/rasterize_census.py"


# P(S) per cell of a spatial model.shelter; with a constant nothing asks for it (the simulations
# then have no shelter input), but the mitigation variants reuse it for their own shelter.
rule rasterize_shelter:
    localrule: True
    input:
        source=shelter_source,
        population=POPULATION,
    output:
        raster=result("inputs/shelter.tif"),
    params:
        shelter=config["model"]["shelter"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/rasterize_shelter/{scenario}.log",
    benchmark:
        "benchmarks/rasterize_shelter/{scenario}.tsv"
    script:
        "../../scripts/rasterize_shelter.py"


rule rasterize_service_areas:
    localrule: True
    input:
        areas=service_area_file,
        population=POPULATION,
    output:
        raster=result("inputs/service_areas.tif"),
    params:
        cfg=cfg_keys("scenario.crs", "scenario.hub_xy", "operation.hubs", "operation.service_areas"),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/rasterize_service_areas/{scenario}.log",
    benchmark:
        "benchmarks/rasterize_service_areas/{scenario}.tsv"
    script:
        "../../scripts/rasterize_service_areas.py"


rule ingest_wind:
    resources:
        mem_mb=mem_mb("ingest_wind"),
        runtime=runtime_min(10),
    input:
        wind=wind_input,
    output:
        table=WIND,
        summary=result("inputs/wind_summary.json"),
    params:
        seed=config["seed"],
        wind=config["wind"],
        hub_xy=config["scenario"]["hub_xy"],
        crs=config["scenario"]["crs"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/ingest_wind/{scenario}.log",
    benchmark:
        "benchmarks/ingest_wind/{scenario}.tsv"
    script:
        "../../scripts/ingest_wind.py"


rule plot_population_map:
    localrule: True
    input:
        raster=POPULATION,
    output:
        figure=report(
            result("figures/population_map.png"),
            caption="../report/population_map.rst",
            category="Inputs",
        ),
    params:
        hub_xy=config["scenario"]["hub_xy"],
        service_radius_m=config["scenario"]["service_radius_m"],
        he_radius_m=config["demand"]["he"]["service_radius_m"],
        square_side_m=config["scenario"]["square_side_m"],
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/plot_population_map/{scenario}.log",
    benchmark:
        "benchmarks/plot_population_map/{scenario}.tsv"
    script:
        "../../scripts/plot_population_map.py"


rule plot_wind:
    localrule: True
    input:
        table=WIND,
    output:
        speed=report(
            result("figures/wind_speed_120m.png"),
            caption="../report/wind_speed.rst",
            category="Inputs",
        ),
        rose=report(
            result("figures/wind_rose_120m.png"),
            caption="../report/wind_rose.rst",
            category="Inputs",
        ),
    params:
        label=param_text(config["scenario"]["label"]),
        cutoff_ms=config["wind"]["cutoff_speed_ms"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/plot_wind/{scenario}.log",
    benchmark:
        "benchmarks/plot_wind/{scenario}.tsv"
    script:
        "../../scripts/plot_wind.py"
