# Nominal paths per risk-weight ratio (He 2022 §3.2): one search from the hub per ratio.


rule plan_he_paths:
    resources:
        mem_mb=mem_mb("plan_he_paths"),
        runtime=runtime_min(30),
    input:
        unpack(service_area_input),
        population=POPULATION,
        od=HE_OD,
    output:
        paths=HE_PATHS,
        summary=result("he2022/plans/summary.csv"),
    params:
        hubs_xy=HUBS_XY,
        plan=config["plan"],
        he_radius_m=config["demand"]["he"]["service_radius_m"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/plan_he_paths/{scenario}.log",
    benchmark:
        "benchmarks/plan_he_paths/{scenario}.tsv"
    script:
        "../../scripts/plan_he_paths.py"


rule plot_he_paths:
    localrule: True
    input:
        population=POPULATION,
        paths=HE_PATHS,
    output:
        figure=report(
            result("he2022/figures/paths_by_ratio.png"),
            caption="../report/paths_by_ratio.rst",
            category="He 2022",
        ),
    params:
        hub_xy=config["scenario"]["hub_xy"],
        ratios=config["plan"]["ratios"],
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/plot_he_paths/{scenario}.log",
    benchmark:
        "benchmarks/plot_he_paths/{scenario}.tsv"
    script:
        "../../scripts/plot_he_paths.py"
