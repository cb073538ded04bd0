"""Rule simulate_he_sensitivity: He Experiment III variants that move the descents (C_D, area, wind)."""

from uastpr.io import script_logging
from uastpr.pipeline import sensitivity_config, simulate_he_paths

log = script_logging(snakemake)  # noqa: F821
i, w, p = snakemake.input, snakemake.wildcards, snakemake.params  # noqa: F821
cfg = sensitivity_config(p.cfg, w.param, float(w.value))
simulate_he_paths(i.paths, i.od, i.population, i.wind, p.ratio, cfg, snakemake.output[0])  # noqa: F821
