# Constants and input functions of volume-aware planning (volume_aware.smk), included by common.smk: they share
# its names (config, SCENARIO, the path constants, cfg_keys, he_variant_files ...).

from uastpr.planning.plan import ratio_label

VA_DIR = result("he2022/volume_aware")


VA_EXTRA = [r for r in config["volume_aware"]["extra_ratios"]
            if ratio_label(r) not in {ratio_label(q) for q in config["plan"]["ratios"]}]
VA_CANDIDATES = [*config["plan"]["ratios"], *VA_EXTRA]


def va_candidate_stores(wildcards):
    """The candidates' stores: the ratio sweep's, then the extra ratios' (an input function)."""
    return [*he_variant_files("sim.zarr")(wildcards),
            *(result(f"he2022/volume_aware/candidates/risk_ratio~{ratio_tag(r)}/sim.zarr", wildcards.scenario)
              for r in VA_EXTRA)]


def volume_aware_targets():
    return expand([f"{VA_DIR}/comparison.csv", f"{VA_DIR}/surrogate_error.csv", f"{VA_DIR}/max_volume.csv",
                   f"{VA_DIR}/tradeoff.png", f"{VA_DIR}/paths.png"], scenario=SCENARIO)

