# Constants and input functions of the mitigations study (mitigations.smk), included by common.smk: they share
# its names (config, SCENARIO, the path constants, cfg_keys, he_variant_files ...).

from uastpr.studies import mitigations as umit

MIT_DIR = result("mitigations")
MIT_VARIANTS = list(config["mitigations"]["variants"])


def _variant_errors(cfg):
    try:
        validate_config(cfg, repo=REPO)
    except ConfigError as exc:
        return [str(exc)]
    return []


def mitigation_config(keys, study):
    """A params function: the ``keys`` of mitigation variant ``wildcards.mitigation``'s config for ``study``."""

    def cfg(wildcards):
        return param_text(config_subset(umit.variant_config(config, wildcards.mitigation, study), keys))

    return cfg


def _variant_shelter(wildcards):
    return umit.variant_config(config, wildcards.mitigation)["model"]["shelter"]


def mitigation_shelter_source(wildcards):
    """The land cover or P(S) raster of mitigation variant ``wildcards.mitigation``'s spatial shelter."""
    return repo_path(settings.shelter(_variant_shelter(wildcards), config["census"]["landcover_path"]).path)


def mitigation_shelter_input(wildcards):
    """``shelter``: the variant's own P(S) raster when its model.shelter is spatial, else nothing."""
    if ushelter.is_constant(_variant_shelter(wildcards)):
        return {}
    return {"shelter": result(f"mitigations/{wildcards.mitigation}/shelter.tif", wildcards.scenario)}


def mitigation_blom_chunk_stores(wildcards):
    """The chunk stores of the Blom simulation of mitigation variant ``wildcards.mitigation``."""
    return blom_chunk_stores(wildcards, f"{MIT_DIR}/{{mitigation}}/blom2021/sim/chunk_{{chunk}}.zarr")


def mitigation_files(blom_name, he_name):
    """An input function: per scenario (Blom, then He's ``mitigations.he_ratio`` plan) and variant
    the file ``blom_name`` / ``he_name``: the default target's for a variant that changes nothing.
    Checks every variant's config first (the message names the variant)."""

    def files(wildcards):
        errs = umit.check(config, _variant_errors)
        if errs:
            raise WorkflowError("\n".join(errs))
        s = wildcards.scenario
        he = f"risk_ratio~{ratio_tag(config['mitigations']['he_ratio'])}/"
        out = []
        for study, name in (("blom2021", blom_name), ("he2022", he + he_name)):
            for v in MIT_VARIANTS:
                root = result("", s) if umit.is_default(config, v, study) else result(f"mitigations/{v}/", s)
                out.append(f"{root}{study}/{name}")
        return out

    return files


def mitigations_targets():
    names = ["summary.csv", "summary.png", "ir_maps.png", "cgrfh_blom.png", "descent_modes.csv"]
    return expand([f"{MIT_DIR}/{n}" for n in names], scenario=SCENARIO)

