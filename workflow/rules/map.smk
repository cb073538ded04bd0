# The scenario's interactive map and the He routes' risk profiles (uastpr.stages.map).

from uastpr.stages.keys import PROFILE_KEYS


rule map_scenario:
    localrule: True
    input:
        unpack(operation_map_input),
        unpack(map_context_input),
        ir=rules.reduce_blom.output.ir_tif,
        contours=rules.reduce_blom.output.contours,
        population=POPULATION,
        routes=he_variant_files("routes.geojson"),
        footprints=he_variant_files("sora_footprints.geojson"),
    output:
        html=report(result("map.html"), caption="../report/map.rst", category="Maps"),
    params:
        ratios=config["plan"]["ratios"],
        hub_xy=HUBS_XY,
        service_radius_m=config["scenario"]["service_radius_m"],
        label=param_text(config["scenario"]["label"]),
        basemap_url=param_text(config["map"]["basemap_url"]),
        basemap_attribution=param_text(config["map"]["basemap_attribution"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/map_scenario/{scenario}.log",
    benchmark:
        "benchmarks/map_scenario/{scenario}.tsv"
    script:
        "../../scripts/map_scenario.py"


rule profile_he_routes:
    localrule: True
    input:
        unpack(shelter_input),
        store=result("he2022/risk_ratio~{ratio}/sim.zarr"),
        paths=HE_PATHS,
        population=POPULATION,
    output:
        table=report(result("he2022/risk_ratio~{ratio}/route_profiles.csv"),
                     caption="../report/map_route_profiles_table.rst", category="He 2022"),
    params:
        store_cfg=cfg_keys(*HE_SIM_KEYS),
        cfg=cfg_keys(*PROFILE_KEYS),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/profile_he_routes/{scenario}_{ratio}.log",
    benchmark:
        "benchmarks/profile_he_routes/{scenario}_{ratio}.tsv"
    script:
        "../../scripts/profile_he_routes.py"


rule plot_route_profiles:
    localrule: True
    input:
        table=rules.profile_he_routes.output.table,
        routes=rules.export_he_routes.output.geojson,
    output:
        figure=report(result("he2022/risk_ratio~{ratio}/route_profiles.png"),
                      caption="../report/map_route_profiles.rst", category="He 2022"),
    params:
        label=param_text(config["scenario"]["label"]),
    conda:
        "../envs/uastpr.yaml"
    log:
        "logs/plot_route_profiles/{scenario}_{ratio}.log",
    benchmark:
        "benchmarks/plot_route_profiles/{scenario}_{ratio}.tsv"
    script:
        "../../scripts/plot_route_profiles.py"
