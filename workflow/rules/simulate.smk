# Crash Monte Carlo: one job per chunk of Blom flights, one per He ratio; each writes a Zarr store.


rule simulate_blom_chunk:
    resources:
        mem_mb=mem_mb("simulate_blom_chunk"),
        runtime=runtime_min(10, per_chunk_flight=1 / 20000),
    input:
        unpack(shelter_input),
        flights=BLOM_FLIGHTS,
        population=POPULATION,
    output:
        store=directory(result("blom2021/sim/chunk_{chunk}.zarr")),
    params:
        cfg=cfg_keys(*BLOM_SIM_KEYS),
    threads: 1
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/simulate_blom_chunk/{scenario}_{chunk}.log",
    benchmark:
        "benchmarks/simulate_blom_chunk/{scenario}_{chunk}.tsv"
    script:
        "../../scripts/simulate_blom_chunk.py"


rule simulate_he_ratio:
    resources:
        mem_mb=mem_mb("simulate_he_ratio"),
        runtime=runtime_min(30),
    input:
        unpack(shelter_input),
        paths=HE_PATHS,
        od=HE_OD,
        population=POPULATION,
        wind=WIND,
    output:
        store=directory(result("he2022/risk_ratio~{ratio}/sim.zarr")),
    params:
        cfg=cfg_keys(*HE_SIM_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/simulate_he_ratio/{scenario}_{ratio}.log",
    benchmark:
        "benchmarks/simulate_he_ratio/{scenario}_{ratio}.tsv"
    script:
        "../../scripts/simulate_he_ratio.py"


rule simulate_he_sensitivity:
    resources:
        mem_mb=mem_mb("simulate_he_sensitivity"),
        runtime=runtime_min(30),
    input:
        unpack(shelter_input),
        paths=HE_PATHS,
        od=HE_OD,
        population=POPULATION,
        wind=WIND,
    output:
        store=directory(result("he2022/experiment3/{param}~{value}/sim.zarr")),
    wildcard_constraints:
        param="|".join(HE_SENSITIVITY_RESIMULATED),
    params:
        cfg=cfg_keys(*HE_SIM_KEYS),
        ratio=config["demand"]["he"]["volume_sweep_ratio"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/simulate_he_sensitivity/{scenario}/{param}~{value}.log",
    benchmark:
        "benchmarks/simulate_he_sensitivity/{scenario}/{param}~{value}.tsv"
    script:
        "../../scripts/simulate_he_sensitivity.py"


rule reuse_he_runs:
    resources:
        mem_mb=mem_mb("reuse_he_runs"),
        runtime=runtime_min(20),
    input:
        unpack(shelter_input),
        base=he_sweep_file("sim.zarr"),
        population=POPULATION,
    output:
        store=directory(result("he2022/experiment3/{param}~{value}/sim.zarr")),
    wildcard_constraints:
        param="|".join(HE_SENSITIVITY_REUSED),
    params:
        store_cfg=cfg_keys(*HE_SIM_KEYS),
        cfg=cfg_keys(*HE_SIM_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/reuse_he_runs/{scenario}/{param}~{value}.log",
    benchmark:
        "benchmarks/reuse_he_runs/{scenario}/{param}~{value}.tsv"
    script:
        "../../scripts/reuse_he_runs.py"
