"""Rule simulate_experiment_point: one variant of a user experiment (reused runs or a new simulation)."""

from uastpr.io import script_logging
from uastpr.pipeline import experiment_point

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
experiment_point(p.cfg, p.values, snakemake.input, snakemake.output[0], reuse=p.reuse, ratio=p.ratio)  # noqa: F821
