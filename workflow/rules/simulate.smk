# Crash Monte Carlo: one job per chunk of Blom flights, one per He ratio; each writes a Zarr store.


rule simulate_blom_chunk:
    input:
        flights="results/{scenario}/blom2021/demand/flights.parquet",
        population="results/{scenario}/inputs/population.tif",
    output:
        directory("results/{scenario}/blom2021/sim/chunk_{chunk}.zarr"),
    params:
        cfg=sim_config(),
    threads: 2
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/simulate_blom_chunk/{scenario}_{chunk}.log",
    benchmark:
        "benchmarks/simulate_blom_chunk/{scenario}_{chunk}.tsv"
    script:
        "../../scripts/simulate_blom_chunk.py"


rule simulate_he_ratio:
    input:
        paths="results/{scenario}/he2022/plans/paths.gpkg",
        od="results/{scenario}/he2022/demand/od_destinations.parquet",
        population="results/{scenario}/inputs/population.tif",
        wind="results/{scenario}/inputs/wind_120m.parquet",
    output:
        directory("results/{scenario}/he2022/risk_ratio~{ratio}/sim.zarr"),
    params:
        cfg=sim_config(),
    threads: 2
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/simulate_he_ratio/{scenario}_{ratio}.log",
    benchmark:
        "benchmarks/simulate_he_ratio/{scenario}_{ratio}.tsv"
    script:
        "../../scripts/simulate_he_ratio.py"
