"""Rule reduce_experiment_variant of workflow/rules/experiment.smk."""

from uastpr.stages import run
from uastpr.stages.experiment import reduce_experiment_variant

run(reduce_experiment_variant, snakemake)
