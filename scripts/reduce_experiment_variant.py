"""Rule reduce_experiment_variant (workflow/rules/experiment.smk): runs uastpr.stages.experiment.reduce_experiment_variant."""

from uastpr.stages import run
from uastpr.stages.experiment import reduce_experiment_variant

run(reduce_experiment_variant, snakemake)
