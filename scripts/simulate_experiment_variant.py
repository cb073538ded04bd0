"""Rule simulate_experiment_variant of workflow/rules/experiment.smk."""

from uastpr.stages import run
from uastpr.stages.experiment import simulate_experiment_variant

run(simulate_experiment_variant, snakemake)
