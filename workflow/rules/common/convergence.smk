# Constants and input functions of the convergence study (convergence.smk), included by common.smk: they share
# its names (config, SCENARIO, the path constants, cfg_keys, he_variant_files ...).

from uastpr.studies import convergence as uconv

CONV_DIR = result("convergence")


def convergence_blom_chunk_stores(wildcards):
    """The chunk stores of the Blom simulation at run count ``wildcards.runs``."""
    return blom_chunk_stores(wildcards, f"{CONV_DIR}/blom2021/runs_per_second~{{runs}}/sim/chunk_{{chunk}}.zarr")


def convergence_sim_config(study, keys):
    """A params function: the ``keys`` of the config with ``study``'s run count set to ``wildcards.runs``."""

    def cfg(wildcards):
        return param_text(config_subset(uconv.runs_config(config, study, float(wildcards.runs)), keys))

    return cfg


def convergence_indicators(wildcards):
    """The indicators.json of every run count: the default target's at the config's own count,
    else the convergence study's (``blom``: one per count; ``he``: per count, then per ratio)."""
    errs = uconv.check(config)
    if errs:
        raise WorkflowError("\n".join(errs))
    s = wildcards.scenario

    def path(study, runs, sub):
        if runs == uconv.default_runs(config, study):
            return result(f"{study.split('_')[0]}/{sub}indicators.json", s)
        return result(f"convergence/{study}/runs_per_second~{uconv.run_tag(runs)}/{sub}indicators.json", s)

    return {"blom": [path("blom2021", r, "") for r in uconv.study_runs(config, "blom2021")],
            **{key: [path(study, r, f"risk_ratio~{ratio_tag(q)}/")
                     for r in uconv.study_runs(config, study) for q in config["plan"]["ratios"]]
               for key, study in (("he", "he2022"), ("he_histogram", "he2022_histogram"))}}


def convergence_targets():
    return expand(
        [f"{CONV_DIR}/convergence.csv", f"{CONV_DIR}/blom2021.png", f"{CONV_DIR}/he2022_experiment1.png"],
        scenario=SCENARIO,
    )

