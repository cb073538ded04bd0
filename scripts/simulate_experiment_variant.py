"""Rule simulate_experiment_variant (workflow/rules/experiment.smk): runs uastpr.stages.experiment.simulate_experiment_variant."""

from uastpr.stages import run
from uastpr.stages.experiment import simulate_experiment_variant

run(simulate_experiment_variant, snakemake)
