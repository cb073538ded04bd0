# Reduction of the chunk stores and the TPR indicators (IR, CGR, CGRfh, FN) of each simulation.


rule reduce_blom:
    resources:
        mem_mb=mem_mb("reduce_blom"),
        runtime=runtime_min(30),
    input:
        unpack(service_area_input),
        chunks=blom_chunk_stores,
        population=POPULATION,
    output:
        ir_tif=result("blom2021/ir.tif"),
        ir_zarr=directory(result("blom2021/ir.zarr")),
        table=result("blom2021/flight_risk.parquet"),
        indicators=result("blom2021/indicators.json"),
        contours=result("blom2021/ir_contours.gpkg"),
    params:
        cfg=cfg_keys(*REDUCE_KEYS),
        store_cfg=cfg_keys(*BLOM_SIM_KEYS),
        service_radius_m=config["scenario"]["service_radius_m"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/reduce_blom/{scenario}.log",
    benchmark:
        "benchmarks/reduce_blom/{scenario}.tsv"
    script:
        "../../scripts/reduce_blom.py"


rule reduce_he_variant:
    resources:
        mem_mb=mem_mb("reduce_he_variant"),
        runtime=runtime_min(20),
    input:
        unpack(service_area_input),
        store=result("he2022/{variant}/sim.zarr"),
        population=POPULATION,
    output:
        ir_tif=result("he2022/{variant}/ir.tif"),
        ir_zarr=directory(result("he2022/{variant}/ir.zarr")),
        table=result("he2022/{variant}/path_risk.parquet"),
        indicators=result("he2022/{variant}/indicators.json"),
        contours=result("he2022/{variant}/ir_contours.gpkg"),
    params:
        cfg=cfg_keys(*REDUCE_KEYS),
        store_cfg=cfg_keys(*HE_SIM_KEYS),
        service_radius_m=config["demand"]["he"]["service_radius_m"],
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/reduce_he_variant/{scenario}/{variant}.log",
    benchmark:
        "benchmarks/reduce_he_variant/{scenario}/{variant}.tsv"
    script:
        "../../scripts/reduce_he_variant.py"


rule export_he_routes:
    resources:
        mem_mb=mem_mb("export_he_routes"),
        runtime=runtime_min(10),
    input:
        paths=HE_PATHS,
        table=result("he2022/risk_ratio~{ratio}/path_risk.parquet"),
    output:
        geojson=report(result("he2022/risk_ratio~{ratio}/routes.geojson"),
                       caption="../report/he_routes.rst", category="He 2022"),
        plans=directory(result("he2022/risk_ratio~{ratio}/plans")),
        intents=directory(result("he2022/risk_ratio~{ratio}/intents")),
    params:
        cfg=cfg_keys(*ROUTE_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/export_he_routes/{scenario}_{ratio}.log",
    benchmark:
        "benchmarks/export_he_routes/{scenario}_{ratio}.tsv"
    script:
        "../../scripts/export_he_routes.py"


rule plot_blom_risk:
    localrule: True
    input:
        table=result("blom2021/flight_risk.parquet"),
        flights=BLOM_FLIGHTS,
        ir=result("blom2021/ir.tif"),
        indicators=result("blom2021/indicators.json"),
        population=POPULATION,
    output:
        fig5=report(result("blom2021/figures/fig5_cgrfh_histogram.png"),
                    caption="../report/fig5.rst", category="Blom 2021"),
        fig6=report(result("blom2021/figures/fig6_paths_above_threshold.png"),
                    caption="../report/fig6.rst", category="Blom 2021"),
        fig7=report(result("blom2021/figures/fig7_ir_surface.png"),
                    caption="../report/fig7.rst", category="Blom 2021"),
        fig8=report(result("blom2021/figures/fig8_ir_contours_population.png"),
                    caption="../report/fig8.rst", category="Blom 2021"),
        fn=report(result("blom2021/figures/fn_curve.png"),
                  caption="../report/fn.rst", category="Blom 2021"),
    params:
        hub_xy=config["scenario"]["hub_xy"],
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/plot_blom_risk/{scenario}.log",
    benchmark:
        "benchmarks/plot_blom_risk/{scenario}.tsv"
    script:
        "../../scripts/plot_blom_risk.py"


rule plot_flight_profiles:
    localrule: True
    output:
        figure=report(result("blom2021/figures/fig4_flight_profiles.png"), caption="../report/fig4.rst",
                      category="Blom 2021"),
    params:
        ua_types=config["ua_types"],
        profile=config["profile"],
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/plot_flight_profiles/{scenario}.log",
    benchmark:
        "benchmarks/plot_flight_profiles/{scenario}.tsv"
    script:
        "../../scripts/plot_flight_profiles.py"


rule compare_blom:
    localrule: True
    input:
        indicators=result("blom2021/indicators.json"),
    output:
        table=report(result("blom2021/comparison.csv"), caption="../report/comparison_blom.rst",
                     category="Blom 2021"),
    params:
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/compare_blom/{scenario}.log",
    benchmark:
        "benchmarks/compare_blom/{scenario}.tsv"
    script:
        "../../scripts/compare_blom.py"


rule summarize_he_experiment1:
    localrule: True
    input:
        indicators=he_variant_files("indicators.json"),
        tables=he_variant_files("path_risk.parquet"),
        irs=he_variant_files("ir.tif"),
    output:
        table=report(result("he2022/experiment1/tables_2_3.csv"), caption="../report/he_tables23.rst",
                     category="He 2022"),
        comparison=report(result("he2022/experiment1/comparison.csv"),
                          caption="../report/he_comparison1.rst", category="He 2022"),
        fig6=report(result("he2022/experiment1/fig6_ir_by_ratio.png"), caption="../report/he_fig6.rst",
                    category="He 2022"),
        fig7=report(result("he2022/experiment1/fig7_tradeoff.png"), caption="../report/he_fig7.rst",
                    category="He 2022"),
        figA1=report(result("he2022/experiment1/figA1_cgrfh_by_ratio.png"),
                     caption="../report/he_figA1.rst", category="He 2022"),
    params:
        ratios=config["plan"]["ratios"],
        hub_xy=config["scenario"]["hub_xy"],
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/summarize_he_experiment1/{scenario}.log",
    benchmark:
        "benchmarks/summarize_he_experiment1/{scenario}.tsv"
    script:
        "../../scripts/summarize_he_experiment1.py"


rule summarize_he_experiment2:
    localrule: True
    input:
        store=he_sweep_file("sim.zarr"),
        table=he_sweep_file("path_risk.parquet"),
        population=POPULATION,
    output:
        table=report(result("he2022/experiment2/volume_sweep.csv"), caption="../report/he_exp2.rst",
                     category="He 2022"),
        comparison=report(result("he2022/experiment2/comparison.csv"),
                          caption="../report/he_comparison23.rst", category="He 2022"),
        fig8a=report(result("he2022/experiment2/fig8a_ir_boxplots.png"),
                     caption="../report/he_fig8a.rst", category="He 2022"),
        fig8b=report(result("he2022/experiment2/fig8b_cgr_by_volume.png"),
                     caption="../report/he_fig8b.rst", category="He 2022"),
        figA3=report(result("he2022/experiment2/figA3_cgrfh_by_volume.png"),
                     caption="../report/he_figA3.rst", category="He 2022"),
    params:
        store_cfg=cfg_keys(*HE_SIM_KEYS),
        volumes=config["demand"]["he"]["volume_sweep_packages_per_person"],
        base_volume=config["demand"]["he"]["packages_per_person_per_year"],
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/summarize_he_experiment2/{scenario}.log",
    benchmark:
        "benchmarks/summarize_he_experiment2/{scenario}.tsv"
    script:
        "../../scripts/summarize_he_experiment2.py"


rule summarize_he_experiment3:
    localrule: True
    input:
        indicators=he_sensitivity_files("indicators.json"),
        irs=he_sensitivity_files("ir.tif"),
    output:
        table=report(result("he2022/experiment3/tables_5_A2.csv"), caption="../report/he_exp3.rst",
                     category="He 2022"),
        comparison=report(result("he2022/experiment3/comparison.csv"),
                          caption="../report/he_comparison23.rst", category="He 2022"),
        table6=report(result("he2022/experiment3/table6_single_descent.csv"),
                      caption="../report/he_table6.rst", category="He 2022"),
        fig9a=report(result("he2022/experiment3/fig9a_ir_boxplots_failure_rate.png"),
                     caption="../report/he_fig9.rst", category="He 2022"),
        fig9b=report(result("he2022/experiment3/fig9b_cgr_by_failure_rate.png"),
                     caption="../report/he_fig9.rst", category="He 2022"),
        maps=directory(result("he2022/experiment3/ir_maps")),
    params:
        sensitivity=config["demand"]["he"]["sensitivity"],
        he_frontal_area_m2=settings.he_ua_type(config)[1].frontal_area_m2,
        air_density_kgm3=config["model"]["air_density_kgm3"],
        gravity_ms2=config["model"]["gravity_ms2"],
        shear_exponent=config["wind"]["shear_exponent"],
        hub_xy=config["scenario"]["hub_xy"],
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/summarize_he_experiment3/{scenario}.log",
    benchmark:
        "benchmarks/summarize_he_experiment3/{scenario}.tsv"
    script:
        "../../scripts/summarize_he_experiment3.py"
